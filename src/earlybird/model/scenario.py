"""The problem: drones with depots and batteries, targets, rounds, weights.

Everything is checked once, when built; a bad value raises ``ValueError``
naming the field and the value. Solvers refer to drones and targets by their
index in :attr:`Scenario.drones` and :attr:`Scenario.targets`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import short
from earlybird.model import distances, wind_costs
from earlybird.model.airspace import Airspace
from earlybird.model.areas import Area
from earlybird.model.distances import AirspaceLegs, CornerLegs, Legs
from earlybird.model.energy import EnergyModel, LinearEnergy
from earlybird.model.fleet import Drone, Target
from earlybird.model.limits import MAX_DRONES, MAX_ROUNDS, MAX_TARGETS
from earlybird.model.terrain import Terrain, climb_costs
from earlybird.model.wind import Wind
from earlybird.model.wind_costs import WindCosts, matrix_bytes
from earlybird.stopping import check_stop
from earlybird.validate import is_finite_number as _finite
from earlybird.validate import is_lon_lat

Weights = str | tuple[float, ...]


def round_weights(weights: Weights, rounds: int) -> NDArray[np.float64]:
    """The weights w(1..N) of Eq. (1) as an array of length ``rounds``.

    ``"ac"`` is accumulative coverage, w(k) = N - k + 1 (Obs. II.1, Eq. 3);
    ``"tc"`` is total coverage, w(k) = 1 (Eq. 2).
    """
    if weights == "ac":
        return np.arange(rounds, 0, -1, dtype=float)
    if weights == "tc":
        return np.ones(rounds)
    return np.asarray(weights, dtype=float)


@dataclass(frozen=True)
class Scenario:
    """A complete multi-round inspection problem (paper Sec. II and V-A).

    Parameters
    ----------
    drones, targets
        The squad and the target points; ids unique within each.
    rounds
        N, the number of consecutive flights each drone may make.
    weights
        ``"ac"``, ``"tc"`` or N non-negative, non-increasing numbers.
    energy
        The energy model every solver and the checker use.
    recharge_s
        Ground time between two flights of one drone.
    name
        Carried into plans so a plan names the scenario it answers.
    """

    drones: tuple[Drone, ...]
    targets: tuple[Target, ...]
    rounds: int
    weights: Weights = "ac"
    energy: EnergyModel = field(default_factory=LinearEnergy)
    recharge_s: float = 0.0
    name: str = ""
    geo_origin: tuple[float, float] | None = None
    """(lon, lat) of the origin of an azimuthal-equidistant projection when the
    planar coordinates came from a map (see :mod:`earlybird.io.geo`)."""
    airspace: Airspace | None = None
    """No-fly zones and the operating boundary (:mod:`earlybird.model.airspace`);
    None (or empty): the whole plane, straight legs."""
    wind: Wind | None = None
    """The forecast (:mod:`earlybird.model.wind`); None or calm: still air."""
    areas: tuple[Area, ...] = ()
    """Search areas (:mod:`earlybird.model.areas`); their points are targets."""
    terrain: Terrain | None = None
    """The ground flights follow (:mod:`earlybird.model.terrain`); None: flat."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "drones", tuple(self.drones))
        object.__setattr__(self, "targets", tuple(self.targets))
        if isinstance(self.rounds, bool) or not isinstance(self.rounds, int):
            raise ValueError(f"rounds: must be an integer >= 1, got {short(self.rounds)}")
        if self.rounds < 1:
            raise ValueError(f"rounds: must be an integer >= 1, got {short(self.rounds)}")
        for what, count, limit in (("rounds", self.rounds, MAX_ROUNDS),
                                   ("drones", len(self.drones), MAX_DRONES),
                                   ("targets", len(self.targets), MAX_TARGETS)):
            if count > limit:
                raise ValueError(f"{what}: at most {limit:,} (every solver's time and memory "
                                 f"grow with it), got {count:,}")
        if not self.drones:
            raise ValueError("drones: a scenario needs at least one drone, got none")
        if not self.targets and not self.areas:  # (areas: points still to derive)
            raise ValueError("targets: a scenario needs at least one target, got none")
        for kind, items in (("drone", self.drones), ("target", self.targets)):
            seen: set[str] = set()
            for item in items:
                if item.id in seen:
                    raise ValueError(f"{kind}s: duplicate id {item.id!r}")
                seen.add(item.id)
        for drone in self.drones:
            if drone.rounds_available is not None and drone.rounds_available[1] > self.rounds:
                raise ValueError(f"drone {short(drone.id)}: rounds_available "
                                 f"{list(drone.rounds_available)} ends after round {self.rounds}")
        for target in self.targets:
            if target.release_round > self.rounds:
                raise ValueError(f"target {short(target.id)}: release_round "
                                 f"{target.release_round} is after the last round {self.rounds}")
        if not _finite(self.recharge_s) or self.recharge_s < 0:
            raise ValueError(f"recharge_s: must be >= 0, got {short(self.recharge_s)}")
        if self.geo_origin is not None:
            lon, lat = self.geo_origin
            if not is_lon_lat(lon, lat):
                raise ValueError(f"geo.origin: must be [lon, lat] in range, got "
                                 f"{list(self.geo_origin)!r}")
        if not isinstance(self.energy, EnergyModel):
            raise ValueError(f"energy: not an energy model, got {short(self.energy)}")
        self._check_weights()
        if self.airspace is not None and not isinstance(self.airspace, Airspace):
            raise ValueError(f"airspace: not an Airspace, got {short(self.airspace)}")
        if self.airspace is not None and self.airspace.empty:
            object.__setattr__(self, "airspace", None)
        object.__setattr__(self, "areas", tuple(self.areas))
        if self.areas:
            known = {a.id for a in self.areas}
            if len(known) != len(self.areas):
                raise ValueError("areas: duplicate area id")
            for target in self.targets:
                if target.area is not None and target.area not in known:
                    raise ValueError(f"target {short(target.id)}: area {short(target.area)} "
                                     "is not one of the scenario's areas")
        if self.wind is not None:
            if not isinstance(self.wind, Wind):
                raise ValueError(f"wind: not a Wind, got {short(self.wind)}")
            if self.wind.by_round is not None and len(self.wind.by_round) != self.rounds:
                raise ValueError(f"wind.by_round: needs one wind per round ({self.rounds}), "
                                 f"got {len(self.wind.by_round)}")
            if self.windy:
                self.wind_costs  # noqa: B018 (checks the forecast against the drones)
        if self.terrain is not None:
            if not isinstance(self.terrain, Terrain):
                raise ValueError(f"terrain: not a Terrain, got {short(self.terrain)}")
            for drone in self.drones:
                climb_costs(self.energy, drone)  # (a model without a climb term: refused)
            ground = self.terrain.ground(self.depot_xy)
            for drone, height in zip(self.drones, ground, strict=True):
                if np.isnan(height):
                    x0, y0, x1, y1 = self.terrain.extent
                    raise ValueError(
                        f"drone {short(drone.id)}: depot {list(drone.depot)} has no ground "
                        f"height (the terrain covers x {x0:g}..{x1:g}, y {y0:g}..{y1:g}, "
                        "and no sample around the depot may be null)")
        if self.has_landing:
            if self.windy:
                raise ValueError("drones[].landing: flights that end away from the depot in "
                                 "wind come in a later version (planned without the wind, "
                                 "they could not come back against it)")
            if self.terrain is not None:
                ground = self.terrain.ground(self.landing_xy)
                for drone, height in zip(self.drones, ground, strict=True):
                    if drone.landing is not None and np.isnan(height):
                        x0, y0, x1, y1 = self.terrain.extent
                        raise ValueError(
                            f"drone {short(drone.id)}: landing {list(drone.landing)} has no "
                            f"ground height (the terrain covers x {x0:g}..{x1:g}, y "
                            f"{y0:g}..{y1:g}, and no sample around it may be null)")
            if self.airspace is not None:
                for drone, zone in zip(self.drones, self.airspace.blocking_zone(
                        self.landing_xy), strict=True):
                    if zone is not None and drone.landing is not None:
                        where = ("outside the boundary" if zone == "boundary"
                                 else f"inside no-fly zone {zone!r}")
                        raise ValueError(f"drone {short(drone.id)}: landing "
                                         f"{list(drone.landing)} is {where}")
        if self.airspace is not None:
            blocked = self.airspace.blocking_zone(self.depot_xy)
            for drone, zone in zip(self.drones, blocked, strict=True):
                if zone == "boundary":
                    raise ValueError(f"drone {short(drone.id)}: depot {list(drone.depot)} is "
                                     "outside the boundary")
                if zone is not None:
                    raise ValueError(f"drone {short(drone.id)}: depot {list(drone.depot)} is "
                                     f"inside no-fly zone {zone!r}")

    def _check_weights(self) -> None:
        weights: object = self.weights
        if isinstance(weights, str):
            if weights not in ("ac", "tc"):
                raise ValueError(
                    f"weights: must be 'ac', 'tc' or a list of numbers, got {short(weights)}"
                )
            return
        if not isinstance(weights, Sequence):
            raise ValueError(f"weights: must be 'ac', 'tc' or a list, got {short(weights)}")
        items = tuple(weights)
        if len(items) != self.rounds:
            raise ValueError(
                f"weights: needs one weight per round ({self.rounds}), got {len(items)}"
            )
        for k, w in enumerate(items):
            if not _finite(w) or w < 0:
                raise ValueError(f"weights[{k}]: must be a number >= 0, got {short(w)}")
            if k and w > items[k - 1]:
                raise ValueError(
                    f"weights[{k}]: weights must be non-increasing, got {short(w)} "
                    f"after {short(items[k - 1])}"
                )
        object.__setattr__(self, "weights", tuple(float(w) for w in items))

    @property
    def weights_label(self) -> str:
        """``"ac"``, ``"tc"`` or ``"custom"``: the prefix of plan algorithm names."""
        return self.weights if isinstance(self.weights, str) else "custom"

    @property
    def effective_rounds(self) -> int:
        """N' = the last round with a positive weight (later rounds add nothing)."""
        positive = np.flatnonzero(self.round_weights > 0)
        return int(positive[-1]) + 1 if len(positive) else 0

    @property
    def objective_scale(self) -> float:
        """The largest weight times the largest value (1 when that is 0): the
        scale of W(N), in which solver tolerances are absolute."""
        scale = float(self.round_weights.max(initial=0.0) * self.values.max(initial=0.0))
        return scale if scale > 0 else 1.0

    # Hot data, computed once (the dataclass is frozen, so caching is safe).

    @property
    def num_drones(self) -> int:
        return len(self.drones)

    @property
    def num_targets(self) -> int:
        return len(self.targets)

    @cached_property
    def target_xy(self) -> NDArray[np.float64]:
        """Target coordinates, shape (|Psi|, 2), read-only."""
        return _frozen(np.array([t.xy for t in self.targets], dtype=float).reshape(-1, 2))

    @cached_property
    def depot_xy(self) -> NDArray[np.float64]:
        """Depot coordinates, shape (|U|, 2), read-only."""
        return _frozen(np.array([d.depot for d in self.drones], dtype=float))

    @cached_property
    def hover_s(self) -> NDArray[np.float64]:
        return _frozen(np.array([t.hover_s for t in self.targets], dtype=float))

    @cached_property
    def values(self) -> NDArray[np.float64]:
        return _frozen(np.array([t.value for t in self.targets], dtype=float))

    @cached_property
    def batteries(self) -> NDArray[np.float64]:
        return _frozen(np.array([d.battery for d in self.drones], dtype=float))

    @cached_property
    def available(self) -> NDArray[np.bool_]:
        """available[u, k]: drone u may fly in round k + 1 (``rounds_available``)."""
        out = np.ones((self.num_drones, self.rounds), dtype=bool)
        for u, drone in enumerate(self.drones):
            if drone.rounds_available is not None:
                first, last = drone.rounds_available
                out[u, : first - 1] = False
                out[u, last:] = False
        return _frozen(out)

    @cached_property
    def release(self) -> NDArray[np.intp]:
        """release[i]: the first round (1-based) target i may be inspected in."""
        return _frozen(np.array([t.release_round for t in self.targets], dtype=np.intp))

    @property
    def in_progress(self) -> bool:
        """Whether any drone has a round window or any target a release round."""
        return bool((~self.available).any() or (self.release > 1).any())

    @cached_property
    def round_weights(self) -> NDArray[np.float64]:
        """w(1), ..., w(N) (Eq. 1)."""
        return _frozen(round_weights(self.weights, self.rounds))

    @property
    def has_landing(self) -> bool:
        """Whether some drone's flights end away from its depot (``landing``)."""
        return any(d.landing is not None for d in self.drones)

    @cached_property
    def landing_xy(self) -> NDArray[np.float64]:
        """(|U|, 2): where each drone's flights end (its depot without ``landing``)."""
        return _frozen(np.array([d.landing if d.landing is not None else d.depot
                                 for d in self.drones], dtype=float).reshape(-1, 2))

    def end_node(self, drone: int) -> int:
        """The node of :attr:`legs` where drone ``drone``'s flights end: its
        landing point's (|Psi| + |U| + u) when some drone lands elsewhere, else
        its depot's."""
        return self.num_targets + (self.num_drones if self.has_landing else 0) + int(drone)

    def flight_nodes(self, drone: int, flight: Sequence[int] | NDArray[np.intp]
                     ) -> NDArray[np.intp]:
        """The nodes a flight passes: its depot, its targets, where it ends."""
        return np.concatenate(([self.depot_node(drone)], np.asarray(flight, dtype=np.intp),
                               [self.end_node(drone)])).astype(np.intp)

    @cached_property
    def return_distance_m(self) -> NDArray[np.float64]:
        """Leg length from each target to where each drone's flights end, shape
        (|U|, |Psi|): :attr:`depot_distance_m` when every flight comes home on
        symmetric legs."""
        if not self.has_landing and not self.legs.directed:
            return self.depot_distance_m
        ends = [self.end_node(u) for u in range(self.num_drones)]
        return _frozen(np.ascontiguousarray(self.legs.rows(
            np.arange(self.num_targets), ends).T))

    @cached_property
    def legs(self) -> Legs:
        """Leg lengths between stops (:mod:`earlybird.model.distances`): nodes are the
        targets, then the depots (drone u's depot is node |Psi| + u), then, when
        some drone lands elsewhere, every drone's landing point (node |Psi| +
        |U| + u, its depot's place when it has none)."""
        points = np.vstack([self.target_xy, self.depot_xy]
                           + ([self.landing_xy] if self.has_landing else []))
        if self.airspace is None:
            return Legs(points)
        stops = len(points)
        if stops > distances.MAX_AIRSPACE_STOPS or (self.windy and matrix_bytes(
                self.drones, self.wind, self.rounds, stops) > wind_costs.DENSE_WIND_BYTES):
            return CornerLegs(points, self.airspace)  # a large map: no (S, S) matrix
        return AirspaceLegs(points, self.airspace)

    @property
    def windy(self) -> bool:
        """Whether legs are flown in wind (a forecast with a non-zero member, or
        an airspeed limit): energies then come from :attr:`wind_costs`."""
        if any(d.max_airspeed_mps is not None for d in self.drones):
            return True
        return self.wind is not None and not self.wind.calm

    @cached_property
    def wind_costs(self) -> WindCosts:
        """Directed leg energies in wind (:class:`earlybird.model.wind_costs.WindCosts`)."""
        return WindCosts(self.legs, self.drones, self.energy, self.wind, self.hover_s,
                         self.available)

    def depot_node(self, drone: int) -> int:
        """The node of drone ``drone``'s depot in :attr:`legs`."""
        return self.num_targets + int(drone)

    @cached_property
    def depot_distance_m(self) -> NDArray[np.float64]:
        """Leg length from each depot to each target, shape (|U|, |Psi|)."""
        return _frozen(np.ascontiguousarray(self.legs.rows(
            self.num_targets + np.arange(self.num_drones), np.arange(self.num_targets))))

    @cached_property
    def distance_m(self) -> NDArray[np.float64]:
        """Target-to-target leg lengths, shape (|Psi|, |Psi|), computed on first use.

        Only the exact and small-instance methods need the full matrix; the
        default pipeline works from neighbour lists and distances along orders.
        """
        n = np.arange(self.num_targets)
        return _frozen(np.ascontiguousarray(self.legs.rows(n, n)))

    @cached_property
    def blocked_targets(self) -> dict[int, str]:
        """Targets inside a no-fly zone (its id) or outside the boundary
        (``"boundary"``): unreachable whatever the battery."""
        if self.airspace is None:
            return {}
        found = self.airspace.blocking_zone(self.target_xy)
        return {i: zone for i, zone in enumerate(found) if zone is not None}

    @cached_property
    def reachable(self) -> NDArray[np.bool_]:
        """reachable[u, i]: no proof that every flight of drone u through target i
        exceeds its battery.

        In still air this is exact: depot -> i -> depot (or its landing point)
        is the cheapest flight through i (legs are shortest paths, the energy
        model is monotone), so i is reachable iff that flight fits.
        In wind (:meth:`_reachable_in_wind`) a longer flight may fit where the
        direct one does not (a leg that needs an airspeed above the limit, a
        power curve that is not convex), so a target is left out only when
        some member of each of u's rounds prices every flight through it
        above the battery. Bounds need this side: a
        target a plan may reach is never dropped from a relaxation, and no
        message calls a target a plan reaches unreachable.
        """
        if self.windy:
            out = self._reachable_in_wind()
            if self.terrain is not None:
                out &= self._terrain_reach(np.zeros_like(out, dtype=float))
            return _frozen(out)
        out = np.empty((self.num_drones, self.num_targets), dtype=bool)
        flat = np.empty((self.num_drones, self.num_targets))
        for u, drone in enumerate(self.drones):
            to_depot = self.depot_distance_m[u] + self.return_distance_m[u]
            finite = np.isfinite(to_depot)  # restricted airspace: no path at all
            energy = self.energy.tour_energy(
                np.where(finite, to_depot, 0.0), self.hover_s, drone
            )
            flat[u] = np.where(finite, energy, np.inf)
            out[u] = finite & (energy <= drone.battery)
        if self.terrain is not None:
            out = self._terrain_reach(flat)
        return _frozen(out)

    def _terrain_reach(self, flat: NDArray[np.float64]) -> NDArray[np.bool_]:
        """[u, i]: no proof over terrain that every flight of u through i
        exceeds its battery, when ``flat[u, i]`` is a lower bound on such a
        flight's energy on flat ground. Over terrain every flight through i
        also pays (c + d) (agl_m + |h(i) - h(depot)|) at least: a closed
        flight's metres climbed equal its metres descended (the increments
        telescope), and both are at least the difference of heights between
        the depot and i, which it visits (:mod:`earlybird.model.terrain`).
        A target with no ground height cannot be reached."""
        terrain = self.terrain
        assert terrain is not None
        ground = terrain.ground(self.target_xy)
        home = terrain.ground(self.depot_xy)
        out = np.zeros((self.num_drones, self.num_targets), dtype=bool)
        for u, drone in enumerate(self.drones):
            c, d = climb_costs(self.energy, drone)
            climb = (c + d) * (terrain.agl_m + np.abs(ground - home[u]))
            out[u] = np.isfinite(ground) & (flat[u] + climb <= drone.battery)
        return out

    @cached_property
    def round_trip_reachable(self) -> NDArray[np.bool_]:
        """[u, i]: drone u can fly depot -> i -> depot within its battery (in
        wind: under every member of one of its rounds). In still air this is
        :attr:`reachable`; in wind a subset of it (a longer flight may reach
        what the direct one cannot). For methods whose flights are built
        from out-and-back trips (the tree-cover baseline). Over terrain
        solvers read their planning view's
        (:func:`earlybird.solvers._view.planning_view`), exact; this
        scenario's own is then :attr:`reachable`'s lower-bound test."""
        if not self.windy:
            return self.reachable
        self.reachable  # noqa: B018 - (computes both)
        return self.__dict__["round_trip_reachable"]

    def _reachable_in_wind(self) -> NDArray[np.bool_]:
        """:attr:`reachable` in wind, round class by round class of each drone.

        Under one member j the cheapest flight through i costs at least
        out_j(i) + back_j(i): the shortest paths depot -> i and i -> depot in
        member j's directed leg energies, every stop on the way paying its
        hover (a flight through i splits into those two walks). When that
        exceeds the battery for some member of a round, no flight through i
        fits in that round. Where the direct flight fits under every member,
        that flight is the proof of the other side; only the targets in
        between need the shortest paths, and only when some member's direct
        flight fails (with a metric, as in uniform wind with the linear
        model, the direct flight is each member's cheapest: nothing is left
        to prove). On a large map (:attr:`WindCosts.dense` false) the walks are
        not computed: the targets they would rule out stay reachable (the
        side bounds need).
        """
        costs, n = self.wind_costs, self.num_targets
        out = np.zeros((self.num_drones, n), dtype=bool)
        direct_ok = np.zeros((self.num_drones, n), dtype=bool)
        for u, drone in enumerate(self.drones):
            depot = n + u
            limit = drone.battery * (1 + 1e-9)
            for key in costs.drone_keys(u):
                hover = costs.hover_rates(int(key))[:, None] * self.hover_s  # (J, n)
                if costs.has_matrices(int(key)):  # (a solver's: computed already)
                    m = costs.member_matrices(int(key))
                    direct = hover + m[:, depot, :n] + m[:, :n, depot]
                else:  # the 2n legs alone (the checker's: no matrix)
                    targets = np.arange(n)
                    legs = costs.leg_energy(int(key),
                                            np.concatenate([np.full(n, depot), targets]),
                                            np.concatenate([targets, np.full(n, depot)]))
                    direct = hover + legs[:, :n] + legs[:, n:]
                direct[costs.grounded(int(key))] = np.inf
                fits = (direct <= drone.battery).all(axis=0)
                direct_ok[u] |= fits
                unsure = ~fits & ~out[u]
                for j in np.flatnonzero((direct[:, unsure] > limit).any(axis=1)):
                    if not unsure.any() or not costs.dense:
                        break  # (a large map: no walks, the unsure stay reachable)
                    members = costs.member_matrices(int(key))  # (only where a walk may help)
                    stops = np.append(np.flatnonzero(unsure | fits | out[u]), depot)
                    low = cheapest_through(members[j], hover[j], stops)
                    unsure[stops[:-1][low > limit]] = False
                out[u] |= fits | unsure
        self.__dict__["round_trip_reachable"] = _frozen(direct_ok)
        return out

    @cached_property
    def unreachable_targets(self) -> NDArray[np.intp]:
        """Indices of targets no drone can visit and return from in one flight."""
        return _frozen(np.flatnonzero(~self.reachable.any(axis=0)))


def prepare(scenario: Scenario, time_limit: float | None = None) -> float:
    """Compute what every solver needs before its first plan and what cannot
    stop midway with anything to show: the leg lengths around no-fly zones,
    the leg energies in wind, the reachable targets. Ctrl-C and
    ``time_limit`` stop it (:class:`earlybird.stopping.Stopped`, saying how
    far it got) instead of running to its end. Returns the seconds it took."""
    import time

    from earlybird.stopping import part, preparing

    started = time.perf_counter()
    legs = 0.0 if not scenario.legs.restricted else 0.6 if scenario.windy else 0.95
    wind = 0.95 if scenario.windy else legs
    with preparing(time_limit):
        if scenario.legs.restricted:
            with part(0.0, legs):
                scenario.legs.build()
        if scenario.windy and scenario.wind_costs.dense:  # (large maps: computed when asked)
            costs = scenario.wind_costs
            step = (wind - legs) / max(1, costs.num_keys)
            for key in range(costs.num_keys):
                with part(legs + key * step, legs + (key + 1) * step):
                    costs.matrix(key)
        with part(wind, 1.0):
            _ = scenario.reachable
    return time.perf_counter() - started


def reach_hint(scenario: Scenario) -> str:
    """Why nothing is reachable, in one line: the cheapest round trip (in
    still air) against the battery, and the wind when there is one."""
    from earlybird.errors import printable

    best_energy, best_u, best_i = float("inf"), 0, 0
    for u, drone in enumerate(scenario.drones):
        energy = scenario.energy.tour_energy(2.0 * scenario.depot_distance_m[u],
                                             scenario.hover_s, drone)
        i = int(np.argmin(energy))
        if energy[i] < best_energy:
            best_energy, best_u, best_i = float(energy[i]), u, i
    drone = scenario.drones[best_u]
    units = ("Wh" if scenario.energy.name == "rotary-wing" else
             "hover_cost x hover_s + distance_cost x metres" if scenario.energy.name == "linear"
             else f"the {scenario.energy.name} model's units")
    text = (f"no target is reachable: the cheapest round trip (drone "
            f"{printable(drone.id, 30)} to target {printable(scenario.targets[best_i].id, 30)} "
            f"and back) needs {best_energy:.6g} in still air, its battery is "
            f"{drone.battery:.6g} ({units})")
    if scenario.wind is not None and not scenario.wind.calm and best_energy <= drone.battery:
        return (text + f": the wind grounds it (up to {scenario.wind.max_speed_mps:g} m/s "
                "in the forecast; is that the wind meant?)")
    return text + "; is the battery in the energy model's units?"


def cheapest_through(legs: NDArray[np.float64], hover: NDArray[np.float64],
                     stops: NDArray[np.intp]) -> NDArray[np.float64]:
    """For each target in ``stops[:-1]``, a lower bound on the energy of any
    flight from the depot ``stops[-1]`` through it and back, over the stops
    ``stops`` only: the shortest directed walk depot -> i plus i -> depot,
    each stop paying ``hover`` (per target, by target index) once per walk.

    ``legs``: directed leg energies over all nodes (inf: cannot be flown).
    Dijkstra on the dense graph, O(len(stops)^2).
    """
    sub = legs[np.ix_(stops, stops)]
    pay = np.append(hover[stops[:-1]], 0.0)  # the depot hovers for nothing
    weights = sub + pay[None, :]  # a -> b, then b's hover
    out_walk = _dense_dijkstra(weights, len(stops) - 1)
    back_walk = _dense_dijkstra(np.ascontiguousarray(weights.T), len(stops) - 1)
    # back_walk counts the hover of every stop after i, out_walk i's own
    return (out_walk + back_walk)[:-1]


def _dense_dijkstra(weights: NDArray[np.float64], source: int) -> NDArray[np.float64]:
    """Shortest distances from ``source`` along rows of the dense non-negative
    ``weights`` (inf: no edge); O(S^2) with one vector step per settled node."""
    dist = np.full(len(weights), np.inf)
    dist[source] = 0.0
    done = np.zeros(len(weights), dtype=bool)
    for step in range(len(weights)):
        if step % 512 == 0:
            check_stop("finding the targets some flight can reach in wind")
        v = int(np.argmin(np.where(done, np.inf, dist)))
        if done[v] or not np.isfinite(dist[v]):
            break
        done[v] = True
        np.minimum(dist, dist[v] + weights[v], out=dist)
    return dist


def _frozen(array: NDArray) -> NDArray:
    array.setflags(write=False)
    return array
