"""Wind: the forecast a plan must hold in, and the energy of legs flown in it.

The scenario's optional ``wind`` key (``formats.md``, "Optional keys: wind"):
a nominal wind, an ``ensemble`` of other winds every flight must also
survive, or one such forecast per round (``by_round``). A drone flies every
leg at its ground speed s along the leg's path (straight, or around the
no-fly zones); on a straight piece of length L and unit direction h, in air
moving with velocity W, it needs the air velocity v = s h - W. So it flies
L |v| / s metres through the air at airspeed |v|, and legs are directed:
a -> b and b -> a differ.

Energy in wind comes from the energy model's two rates
(:meth:`~earlybird.model.energy.LinearEnergy.hover_rate` and
:meth:`~earlybird.model.energy.LinearEnergy.ground_metre_rate`): a flight
costs ``hover_rate(|W|) * hover seconds + sum over pieces of L *
ground_metre_rate(|v|)``. For the linear model that is ``hover_cost * hover
+ distance_cost * metres through the air``, as the spec says.

:class:`WindCosts` computes, per drone class (speed, airspeed limit) and
round forecast, the directed leg energies over all stops under every member
(nominal first). Solvers plan against the member-wise maximum of each leg
(:meth:`WindCosts.plan_matrix`), which is conservative: a flight whose
energy with every leg at its worst member fits the battery fits it under
every member, so the plan passes the exact check (:meth:`flight_energy`,
every member separately). Bounds use a relaxation instead
(:meth:`WindCosts.relaxed`), so they stay above every feasible plan.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import short
from earlybird.stopping import check_stop
from earlybird.validate import is_finite_number as _finite

if TYPE_CHECKING:
    from earlybird.model.scenario import Scenario

ERROR_MEMBERS = 8
"""Ensemble members a forecast error adds (:meth:`RoundWind.spread`): every 45 degrees."""

MAX_ERROR_MPS = 50.0
"""The largest forecast error :meth:`RoundWind.spread` takes (a storm's worth)."""

MAX_WIND_MPS = 100.0
"""The strongest wind a forecast may name (m/s; the strongest gusts ever
measured are about 113 m/s, and no drone flies in a tenth of that): beyond
it a speed is a typo, and energies would overflow."""

MAX_WIND_MATRIX_BYTES = 3 * 2**30
"""Most memory the directed leg-energy matrices of a windy scenario may take:
per drone class and round forecast, one (S, S) matrix of float64 per member,
their maximum and the search kernels' copy (S stops)."""


@dataclass(frozen=True)
class WindVector:
    """A wind: its speed and the direction it blows FROM, degrees clockwise
    from north (+y), as weather reports give it."""

    speed_mps: float = 0.0
    from_deg: float = 0.0

    def __post_init__(self) -> None:
        if not _finite(self.speed_mps) or not 0 <= self.speed_mps <= MAX_WIND_MPS:
            raise ValueError(f"speed_mps: must be a number in [0, {MAX_WIND_MPS:g}] m/s, got "
                             f"{short(self.speed_mps)}")
        if not _finite(self.from_deg) or not 0 <= self.from_deg < 360:
            raise ValueError(f"from_deg: must be in [0, 360), got {short(self.from_deg)}")

    @property
    def velocity(self) -> tuple[float, float]:
        """W = -speed * (sin from, cos from): where the air moves (x east, y north)."""
        rad = math.radians(self.from_deg)
        return (-self.speed_mps * math.sin(rad), -self.speed_mps * math.cos(rad))

    @classmethod
    def from_velocity(cls, vx: float, vy: float) -> WindVector:
        """The wind whose air moves with velocity (vx, vy) (x east, y north)."""
        speed = math.hypot(vx, vy)
        if speed == 0:
            return cls(0.0, 0.0)
        degrees = math.degrees(math.atan2(-vx, -vy)) % 360.0
        return cls(speed, degrees if degrees < 360.0 else 0.0)  # -tiny % 360 is 360.0

    def to_dict(self) -> dict[str, float]:
        return {"speed_mps": self.speed_mps, "from_deg": self.from_deg}


@dataclass(frozen=True)
class RoundWind:
    """The forecast for one round: the nominal wind and its ensemble."""

    nominal: WindVector = WindVector()
    ensemble: tuple[WindVector, ...] = ()

    @property
    def members(self) -> tuple[WindVector, ...]:
        """The nominal wind first, then the ensemble."""
        return (self.nominal, *self.ensemble)

    @property
    def velocities(self) -> NDArray[np.float64]:
        """(members, 2) air velocities, the nominal first."""
        return np.array([m.velocity for m in self.members], dtype=float).reshape(-1, 2)

    @property
    def calm(self) -> bool:
        return all(m.speed_mps == 0 for m in self.members)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = self.nominal.to_dict()
        if self.ensemble:
            out["ensemble"] = [m.to_dict() for m in self.ensemble]
        return out

    def spread(self, error_mps: float, members: int = ERROR_MEMBERS,
               gust_mps: float = 0.0) -> RoundWind:
        """This forecast with ``members`` more winds, every 360 / ``members``
        degrees from north around the nominal one, on the polygon whose
        inscribed circle has radius ``error_mps + gust_mps``: its vertices lie
        (error + gust) / cos(180 deg / members) off the nominal wind (8:
        1.082 times).

        What it guarantees (docs/wind.md, "What a plan survives"): with the
        linear energy model a flight's energy is convex in a wind that holds
        for the whole flight (a sum of |s h - W|), so a flight that fits under
        the vertices fits under every such wind inside their polygon, hence
        under every wind within error + gust of the nominal one. A wind that
        changes during a flight (gusts from leg to leg) within that circle
        costs at most distance_cost * (error + gust) * (seconds along legs)
        more than the nominal wind (|s h - W| moves by at most |dW|)."""
        for name, value in (("error_mps", error_mps), ("gust_mps", gust_mps)):
            if not _finite(value) or value < 0:
                raise ValueError(f"{name}: must be a number >= 0, got {short(value)}")
            if value > MAX_ERROR_MPS:
                raise ValueError(f"{name}: at most {MAX_ERROR_MPS:g} m/s, got {short(value)}")
        radius = error_mps + gust_mps
        if radius == 0:
            return self
        if len(self.ensemble) + members > MAX_ENSEMBLE:
            raise ValueError(f"ensemble: at most {MAX_ENSEMBLE} members, got "
                             f"{len(self.ensemble)} and {members} more for the error")
        vertex = radius / math.cos(math.pi / members)  # the circle of the radius inside
        wx, wy = self.nominal.velocity
        extra = tuple(WindVector.from_velocity(
            wx + vertex * math.sin(2 * math.pi * k / members),
            wy + vertex * math.cos(2 * math.pi * k / members)) for k in range(members))
        return RoundWind(self.nominal, (*self.ensemble, *extra))


@dataclass(frozen=True)
class Wind:
    """A scenario's wind: one forecast for every round, or one per round."""

    nominal: RoundWind = RoundWind()
    by_round: tuple[RoundWind, ...] | None = None

    def at(self, round_index: int) -> RoundWind:
        """The forecast of round ``round_index + 1``."""
        if self.by_round is not None:
            return self.by_round[round_index]
        return self.nominal

    @property
    def calm(self) -> bool:
        """No wind in any member of any round."""
        rounds = self.by_round if self.by_round is not None else (self.nominal,)
        return all(r.calm for r in rounds)

    @property
    def max_speed_mps(self) -> float:
        rounds = self.by_round if self.by_round is not None else (self.nominal,)
        return max(m.speed_mps for r in rounds for m in r.members)

    def to_dict(self) -> dict[str, Any]:
        out = self.nominal.to_dict()
        if self.by_round is not None:
            out["by_round"] = [r.to_dict() for r in self.by_round]
        return out

    def spread(self, error_mps: float, members: int = ERROR_MEMBERS,
               gust_mps: float = 0.0) -> Wind:
        """Every round's forecast with its error members (:meth:`RoundWind.spread`)."""
        by_round = (None if self.by_round is None
                    else tuple(r.spread(error_mps, members, gust_mps) for r in self.by_round))
        return Wind(self.nominal.spread(error_mps, members, gust_mps), by_round)

    def with_rounds_from(self, after_round: int, forecast: Wind, rounds: int) -> Wind:
        """This wind for rounds 1..after_round, ``forecast`` for the later ones
        (a ``wind`` event): always carried as ``by_round``."""
        kept = [self.at(k) for k in range(after_round)]
        later = [forecast.at(k) if forecast.by_round is None else forecast.by_round[k]
                 for k in range(rounds - after_round)]
        return Wind(nominal=self.nominal, by_round=tuple(kept + later))


def _vector(data: Any, where: str) -> WindVector:
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: expected an object {{speed_mps, from_deg}}, got {short(data)}")
    unknown = set(data) - {"speed_mps", "from_deg", "ensemble", "by_round"}
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(sorted(unknown))} "
                         "(known: speed_mps, from_deg, ensemble, by_round)")
    speed = data.get("speed_mps", 0.0)
    if not _finite(speed) or not 0 <= speed <= MAX_WIND_MPS:
        raise ValueError(f"{where}.speed_mps: must be a number in [0, {MAX_WIND_MPS:g}] m/s, "
                         f"got {short(speed)}")
    if "from_deg" not in data and speed > 0:
        raise ValueError(f"{where}.from_deg: missing (the direction the wind blows from, "
                         "degrees clockwise from north)")
    direction = data.get("from_deg", 0.0)
    if not _finite(direction) or not 0 <= direction < 360:
        raise ValueError(f"{where}.from_deg: must be in [0, 360), got {short(direction)}")
    return WindVector(float(speed), float(direction))


def _round(data: Any, where: str) -> RoundWind:
    nominal = _vector(data, where)
    members = data.get("ensemble", [])
    if not isinstance(members, list):
        raise ValueError(f"{where}.ensemble: expected a list of winds, got {short(members)}")
    if len(members) > MAX_ENSEMBLE:
        raise ValueError(f"{where}.ensemble: at most {MAX_ENSEMBLE} members, got {len(members)}")
    ensemble = []
    for k, item in enumerate(members):
        if isinstance(item, Mapping) and ({"ensemble", "by_round"} & set(item)):
            raise ValueError(f"{where}.ensemble[{k}]: a member is {{speed_mps, from_deg}} only")
        ensemble.append(_vector(item, f"{where}.ensemble[{k}]"))
    return RoundWind(nominal, tuple(ensemble))


MAX_CLOSURE_STOPS = 1500
"""Up to this many stops, the bounds' relaxation takes the shortest-path
closure of the relaxed leg lengths (Dijkstra from every stop, O(S^3))."""

MAX_ENSEMBLE = 64
"""Most ensemble members a round's forecast may have."""


def wind_from_dict(data: Any, rounds: int) -> Wind:
    """The ``wind`` object of a scenario (``formats.md``), checked.

    Raises
    ------
    ValueError
        Naming the field (``wind.speed_mps``, ``wind.by_round[3].from_deg``...).
    """
    nominal = _round(data, "wind")
    by_round = None
    if "by_round" in data:
        items = data["by_round"]
        if not isinstance(items, list):
            raise ValueError(f"wind.by_round: expected a list of {rounds} winds, got "
                             f"{short(items)}")
        if len(items) != rounds:
            raise ValueError(f"wind.by_round: needs one wind per round ({rounds}), got "
                             f"{len(items)}")
        out = []
        for k, item in enumerate(items):
            if isinstance(item, Mapping) and "by_round" in item:
                raise ValueError(f"wind.by_round[{k}]: a round's wind has no by_round")
            out.append(_round(item, f"wind.by_round[{k}]"))
        by_round = tuple(out)
    return Wind(nominal, by_round)


def _visibility(legs: Any) -> tuple[Any, NDArray[np.intp]] | None:
    """(the visibility-graph legs, node indices into them) when ``legs``
    bend around zones (:class:`AirspaceLegs` or a subset of one); None when
    every leg is straight or its path is not known here."""
    from earlybird.model.distances import AirspaceLegs, SubsetLegs

    if isinstance(legs, AirspaceLegs):
        return legs, np.arange(legs.num_nodes)
    if isinstance(legs, SubsetLegs):
        return legs.parent, legs.nodes
    return None


def air_metres(pieces: NDArray[np.float64], speed_mps: float,
               velocities: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Airspeeds and ground lengths of straight pieces in each wind.

    ``pieces``: (..., 2) ground displacements; ``velocities``: (J, 2). Returns
    (airspeed (J, ...), length (...)): the airspeed |s h - W| each piece needs
    in each wind, and its ground length (metres through the air = length *
    airspeed / s).
    """
    length = np.hypot(pieces[..., 0], pieces[..., 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        hx = np.where(length > 0, pieces[..., 0] / length, 0.0)
        hy = np.where(length > 0, pieces[..., 1] / length, 0.0)
    wx = velocities[:, 0].reshape((-1,) + (1,) * length.ndim)
    wy = velocities[:, 1].reshape((-1,) + (1,) * length.ndim)
    airspeed = np.hypot(speed_mps * hx - wx, speed_mps * hy - wy)
    return airspeed, length


@dataclass(frozen=True)
class _Key:
    speed_mps: float
    max_airspeed_mps: float | None
    forecast: RoundWind


class WindCosts:
    """Directed leg energies of a windy scenario (module docstring).

    ``keys[u, n]`` names the cost class of drone u in round n + 1 (drones with
    the same speed and airspeed limit share one per forecast); the matrices
    are over all stops (:attr:`Scenario.legs` numbering), in the energy
    model's units, ``inf`` where a leg cannot be flown (no path, or an
    airspeed above the drone's limit).
    """

    def __init__(self, scenario: Scenario) -> None:
        wind = scenario.wind if scenario.wind is not None else Wind()
        self.scenario = scenario
        self.wind = wind
        # per class, computed when first asked: member matrices, their maximum, corner chains
        self._member_matrices: dict[int, NDArray[np.float64]] = {}
        self._matrices: dict[int, NDArray[np.float64]] = {}
        self._chains: dict[int, NDArray[np.float64]] = {}
        classes: dict[_Key, int] = {}
        keys = np.empty((scenario.num_drones, scenario.rounds), dtype=np.int64)
        self.drone_of_key: list[int] = []
        for u, drone in enumerate(scenario.drones):
            for n in range(scenario.rounds):
                key = _Key(drone.speed_mps, drone.max_airspeed_mps, wind.at(n))
                if key not in classes:
                    classes[key] = len(classes)
                    self.drone_of_key.append(u)
                keys[u, n] = classes[key]
        keys.setflags(write=False)
        self.keys = keys
        self._classes = list(classes)
        stops = scenario.num_targets + scenario.num_drones
        # per class: one matrix per member, their maximum, and the kernels' copy
        layers = sum(len(c.forecast.members) + 2 for c in classes)
        need = layers * stops * stops * 8
        if need > MAX_WIND_MATRIX_BYTES:
            from earlybird.errors import InputError

            raise InputError(
                f"wind: {len(classes)} drone speed and forecast classes over {stops:,} stops "
                f"need {need / 2**30:.1f} GiB of directed leg energies, more than "
                f"{MAX_WIND_MATRIX_BYTES / 2**30:.0f} GiB: a coarser footprint_m for the "
                "search areas, fewer ensemble members (a smaller error_mps count), fewer "
                "distinct by_round winds or drone speeds, or fewer targets")
        grounded = [n for n in range(scenario.rounds)
                    if all(d.max_airspeed_mps is not None
                           and max(m.speed_mps for m in wind.at(n).members) > d.max_airspeed_mps
                           for d in scenario.drones)]
        if len(grounded) == scenario.rounds:  # a storm in some rounds only grounds those
            n = grounded[0]
            where = "wind" if wind.by_round is None else f"wind.by_round[{n}]"
            fastest = max(m.speed_mps for m in wind.at(n).members)
            raise ValueError(
                f"{where}: {fastest:g} m/s (round {n + 1}) is faster than every drone can "
                "fly against (max_airspeed_mps)" + (" and so is every round's" if
                                                     scenario.rounds > 1 else "")
                + ": none could hold position over a target, let alone come back")

    @property
    def num_keys(self) -> int:
        return len(self._classes)

    def forecast(self, key: int) -> RoundWind:
        return self._classes[key].forecast

    # -- exact energies (the checker, metrics) -----------------------------

    def _rates(self, key: int) -> tuple[Any, Any]:
        drone = self.scenario.drones[self.drone_of_key[key]]
        energy = self.scenario.energy
        hover, metre = (getattr(energy, "hover_rate", None),
                        getattr(energy, "ground_metre_rate", None))
        if hover is None or metre is None:
            raise ValueError(f"energy.model: {energy.name!r} has no form in wind (it needs "
                             "hover_rate and ground_metre_rate)")
        return (lambda v: hover(v, drone)), (lambda v: metre(v, drone))

    def piece_energy(self, key: int, pieces: NDArray[np.float64]) -> NDArray[np.float64]:
        """(J, ...) energies of straight ground displacements ``pieces`` (..., 2)
        under each member of class ``key``; inf above the airspeed limit."""
        spec = self._classes[key]
        airspeed, length = air_metres(pieces, spec.speed_mps, spec.forecast.velocities)
        _, metre = self._rates(key)
        out = np.asarray(metre(airspeed), dtype=float) * length
        if spec.max_airspeed_mps is not None:
            out = np.where((airspeed > spec.max_airspeed_mps * (1 + 1e-12)) & (length > 0),
                           np.inf, out)
        return out

    def hover_rates(self, key: int) -> NDArray[np.float64]:
        """(J,) energy per hover second under each member (hover at airspeed |W|)."""
        hover, _ = self._rates(key)
        speeds = np.array([m.speed_mps for m in self._classes[key].forecast.members])
        return np.broadcast_to(np.asarray(hover(speeds), dtype=float), speeds.shape).copy()

    def leg_energy(self, key: int, a: Any, b: Any) -> NDArray[np.float64]:
        """(J, len) energies of the directed legs a[k] -> b[k] (node indices)."""
        a = np.atleast_1d(np.asarray(a, dtype=np.intp))
        b = np.atleast_1d(np.asarray(b, dtype=np.intp))
        legs = self.scenario.legs
        points = legs.points
        out = self.piece_energy(key, points[b] - points[a])
        if legs.restricted:
            lengths = legs.between(a, b)
            straight = np.hypot(*(points[b] - points[a]).T)
            bent = np.flatnonzero(~np.isclose(lengths, straight, rtol=1e-12, atol=1e-9))
            for k in bent:
                if not np.isfinite(lengths[k]):
                    out[:, k] = np.inf
                    continue
                path = legs.path(int(a[k]), int(b[k]))
                out[:, k] = self.piece_energy(key, np.diff(path, axis=0)).sum(axis=1)
        return out

    def flight_energy(self, drone: int, round_index: int, flight: Sequence[int] | NDArray[Any]
                      ) -> NDArray[np.float64]:
        """(J,) energy of drone ``drone``'s flight in round ``round_index + 1``
        under each member of its forecast (the nominal first)."""
        key = int(self.keys[drone, min(round_index, self.scenario.rounds - 1)])
        depot = self.scenario.depot_node(drone)
        nodes = np.concatenate(([depot], np.asarray(flight, dtype=np.intp), [depot]))
        hover = float(self.scenario.hover_s[np.asarray(flight, dtype=np.intp)].sum())
        if len(nodes) == 2:
            return np.zeros(len(self.forecast(key).members))
        if key in self._member_matrices:
            per_member = self._member_matrices[key][:, nodes[:-1], nodes[1:]].sum(axis=1)
        else:
            per_member = self.leg_energy(key, nodes[:-1], nodes[1:]).sum(axis=1)
        # a wind above the airspeed limit: no hover, no closed flight (some leg of
        # a closed flight needs an airspeed of at least the wind's speed)
        return np.where(self.grounded(key), np.inf, self.hover_rates(key) * hover + per_member)

    def grounded(self, key: int) -> NDArray[np.bool_]:
        """(J,) whether each member of class ``key`` blows faster than the
        drones' max airspeed: no flight can be flown in it."""
        spec = self._classes[key]
        speeds = np.array([m.speed_mps for m in spec.forecast.members])
        if spec.max_airspeed_mps is None:
            return np.zeros(len(speeds), dtype=bool)
        return speeds > spec.max_airspeed_mps

    # -- what solvers plan with --------------------------------------------

    def member_matrices(self, key: int) -> NDArray[np.float64]:
        """(J, S, S) directed leg energies under each member of class ``key``."""
        if key not in self._member_matrices:
            stops = self.scenario.legs.num_nodes
            out = np.empty((len(self.forecast(key).members), stops, stops))
            step = max(1, (1 << 20) // max(1, stops))  # rows per block: ~1M legs
            columns = np.arange(stops)
            around = _visibility(self.scenario.legs)
            for lo in range(0, stops, step):
                check_stop("computing the leg energies in wind", lo / stops)
                rows = np.arange(lo, min(stops, lo + step))
                a, b = np.repeat(rows, stops), np.tile(columns, len(rows))
                if around is None:
                    block = self.leg_energy(key, a, b)
                else:
                    block = self._around(key, around, a, b)
                out[:, rows, :] = block.reshape(-1, len(rows), stops)
            for j in range(len(out)):
                np.fill_diagonal(out[j], 0.0)
            out.setflags(write=False)
            self._member_matrices[key] = out
        return self._member_matrices[key]

    def _around(self, key: int, around: tuple[Any, NDArray[np.intp]], a: NDArray[np.intp],
                b: NDArray[np.intp]) -> NDArray[np.float64]:
        """:meth:`leg_energy` of many legs around zones at once: the straight
        ones directly, the bent ones as first piece + corner chain + last
        piece, choosing the corners exactly as :meth:`AirspaceLegs.path` does."""
        parent, nodes = around
        dist, pred, reach, via, direct, matrix = parent._graph
        corners, points = parent.corners, parent.points
        pa, pb = nodes[a], nodes[b]
        out = self.piece_energy(key, points[pb] - points[pa])
        bent = ~direct[pa, pb]
        out[:, bent & ~np.isfinite(matrix[pa, pb])] = np.inf
        bent &= np.isfinite(matrix[pa, pb])
        if not bent.any():
            return out
        chain = self._corner_chains(key, parent)  # (J, k, k)
        idx = np.flatnonzero(bent)
        for lo in range(0, len(idx), 4096):
            part = idx[lo:lo + 4096]
            sa, sb = pa[part], pb[part]
            last = np.argmin(via[sa] + reach[sb], axis=1)
            first = np.argmin(reach[sa] + dist[:, last].T, axis=1)
            out[:, part] = (self.piece_energy(key, corners[first] - points[sa])
                            + chain[:, first, last]
                            + self.piece_energy(key, points[sb] - corners[last]))
        return out

    def _corner_chains(self, key: int, parent: Any) -> NDArray[np.float64]:
        """(J, k, k): the energy of the shortest corner-to-corner paths of the
        visibility graph (the chains legs bend along), flown in wind; built
        along each source's shortest-path tree in order of distance."""
        cache = self._chains
        if key in cache:
            return cache[key]
        dist, pred = parent._graph[0], parent._graph[1]
        corners = parent.corners
        k = len(corners)
        members = len(self.forecast(key).members)
        step = self.piece_energy(key, corners[None, :, :] - corners[:, None, :])  # (J, k, k)
        out = np.zeros((members, k, k))
        order = np.argsort(dist, axis=1, kind="stable")
        rows = np.arange(k)
        for rank in range(1, k):
            j = order[:, rank]
            p = pred[rows, j]
            ok = p >= 0
            r, jj, pp = rows[ok], j[ok], p[ok]
            out[:, r, jj] = out[:, r, pp] + step[:, pp, jj]
            out[:, rows[~ok], j[~ok]] = np.inf
        cache[key] = out
        return out

    def matrix(self, key: int) -> NDArray[np.float64]:
        """(S, S) directed leg energies of class ``key``, each leg at its worst
        member: what solvers plan with (conservative, module docstring)."""
        if key not in self._matrices:
            out = self.member_matrices(key).max(axis=0)
            out.setflags(write=False)
            self._matrices[key] = out
        return self._matrices[key]

    def hover_rate(self, key: int) -> float:
        """The worst member's energy per hover second (planning)."""
        return float(self.hover_rates(key).max())

    def drone_keys(self, drone: int) -> NDArray[np.int64]:
        """The classes of the rounds drone ``drone`` may fly in (all if none)."""
        rounds = np.flatnonzero(self.scenario.available[drone])
        return np.unique(self.keys[drone, rounds if len(rounds) else slice(None)])

    def drone_matrix(self, drone: int) -> NDArray[np.float64]:
        """(S, S) leg energies a flight of drone ``drone`` fits in whichever
        round it is flown: the worst over its rounds (round-blind methods)."""
        keys = self.drone_keys(drone)
        out = self.matrix(int(keys[0]))
        for k in keys[1:]:
            out = np.maximum(out, self.matrix(int(k)))
        return out

    def drone_hover_rate(self, drone: int) -> float:
        return max(self.hover_rate(int(k)) for k in self.drone_keys(drone))

    # -- bounds ------------------------------------------------------------

    def relaxed(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """A calm relaxation for bounds: (metres (S, S), a (U,), b (U,)).

        Energy ``a[u] * hover + b[u] * sum of metres`` is at most the flight's
        nominal energy in any round, for every flight and order: ``a[u]`` is
        the least nominal hover rate over u's rounds, ``b[u]`` its calm rate
        per metre, and ``metres`` the shortest-path closure of the symmetric
        minimum over directions, classes and drones of the nominal leg
        energy divided by b. So every plan feasible in wind is feasible in
        the relaxation, and a bound on it bounds the windy optimum. The
        closure makes the metres a metric (triangle inequality), which the
        bounds' arguments use.
        """
        from scipy.sparse.csgraph import shortest_path

        scenario = self.scenario
        from earlybird.model.energy import linear_form

        _, b = linear_form(scenario)
        b = np.where(b > 0, b, 1.0)
        stops = scenario.legs.num_nodes
        metres = np.full((stops, stops), np.inf)
        a = np.empty(scenario.num_drones)
        for u in range(scenario.num_drones):
            keys = self.drone_keys(u)
            a[u] = min(float(self.hover_rates(int(k))[0]) for k in keys)
            for k in keys:
                nominal = self.member_matrices(int(k))[0] / b[u]
                metres = np.minimum(metres, np.minimum(nominal, nominal.T))
        np.fill_diagonal(metres, 0.0)
        finite = np.isfinite(metres)
        if stops <= MAX_CLOSURE_STOPS:
            graph = np.where(finite, np.maximum(metres, 1e-300), np.inf)
            np.fill_diagonal(graph, 0.0)
            metres = np.minimum(metres, shortest_path(graph, method="D", directed=False))
        else:  # too many stops for a closure: scaled ground lengths (a metric)
            ground = scenario.legs.rows(np.arange(stops), np.arange(stops))
            ok = finite & (ground > 0)
            factor = float((metres[ok] / ground[ok]).min(initial=1.0))
            metres = max(0.0, factor) * ground
        return metres, a, b


@dataclass(frozen=True)
class RelaxedEnergy:
    """A calm linear energy per drone (the bounds' relaxation of a windy
    scenario, :func:`calm_relaxation`): ``a[id] * hover_s + b[id] * metres``."""

    coefficients: tuple[tuple[str, float, float], ...]

    @property
    def name(self) -> str:
        return "linear"

    def linear_coefficients(self, drone: Any) -> tuple[float, float]:
        for drone_id, a, b in self.coefficients:
            if drone_id == drone.id:
                return a, b
        raise KeyError(drone.id)

    def tour_energy(self, distance_m: Any, hover_s: Any, drone: Any) -> NDArray[np.float64]:
        a, b = self.linear_coefficients(drone)
        return a * np.asarray(hover_s, dtype=float) + b * np.asarray(distance_m, dtype=float)

    def to_dict(self) -> dict[str, Any]:
        return {"model": "linear-relaxed"}


def calm_relaxation(scenario: Scenario) -> Scenario:
    """The still-air scenario every bound works on when ``scenario`` is windy
    (``scenario`` itself otherwise).

    Its legs are :meth:`WindCosts.relaxed`'s metres (a symmetric metric) and
    its energy a calm linear model per drone, so that each flight costs at
    most its nominal energy in wind in any round. Proof of validity: a plan
    feasible in wind has every flight's nominal energy within the battery,
    hence every flight's relaxed energy too, so it is feasible in the
    relaxation with the same weighted coverage; the optimum of the
    relaxation is then at least the windy optimum, and every bound on the
    relaxation (each valid for every plan of a still-air scenario, with a
    metric) is a bound on the windy scenario.
    """
    if not scenario.windy:
        return scenario
    cached = scenario.__dict__.get("_calm_relaxation")
    if cached is not None:
        return cached
    import dataclasses

    from earlybird.model.distances import FixedLegs

    metres, a, b = scenario.wind_costs.relaxed()
    energy = RelaxedEnergy(tuple((d.id, float(a[u]), float(b[u]))
                                 for u, d in enumerate(scenario.drones)))
    drones = tuple(dataclasses.replace(d, max_airspeed_mps=None) for d in scenario.drones)
    relaxed = dataclasses.replace(scenario, drones=drones, energy=energy, wind=None,
                                  airspace=None)
    relaxed.__dict__["legs"] = FixedLegs(scenario.legs.points, metres)
    scenario.__dict__["_calm_relaxation"] = relaxed
    return relaxed


def wind_summary(scenario: Scenario) -> str:
    """One line about the forecast a plan holds in."""
    wind = scenario.wind
    if wind is None:
        return "still air (airspeed limits only)"
    first = wind.at(0)
    members = len(first.ensemble)
    text = (f"{first.nominal.speed_mps:g} m/s from {first.nominal.from_deg:g} deg"
            + (f" and {members} ensemble member{'s' if members != 1 else ''}" if members else "")
            + (", by round" if wind.by_round is not None else "")
            + "; every flight fits its battery under each member")
    return text + "".join(f"; {g}" for g in grounded_by_wind(scenario))


def grounded_by_wind(scenario: Scenario) -> list[str]:
    """Each drone kept on the ground by a wind above its max airspeed (no closed
    flight can avoid a leg that needs more than the wind's speed), with the
    rounds: what the plan's empty flights are owed to."""
    wind = scenario.wind
    out = []
    for drone in scenario.drones:
        limit = drone.max_airspeed_mps
        if wind is None or limit is None:
            continue
        rounds = [n + 1 for n in range(scenario.rounds)
                  if max(m.speed_mps for m in wind.at(n).members) > limit]
        if rounds:
            span = (f"round {rounds[0]}" if len(rounds) == 1 else
                    f"rounds {rounds[0]}-{rounds[-1]}" if rounds[-1] - rounds[0] + 1 == len(rounds)
                    else f"{len(rounds)} rounds")
            out.append(f"{drone.id} cannot fly in {span} (a wind above its max airspeed "
                       f"{limit:g} m/s)")
    return out
