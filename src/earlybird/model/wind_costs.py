"""The energy of legs flown in wind (:mod:`earlybird.model.wind` for the model).

:class:`WindCosts` computes, per drone class (speed, airspeed limit) and
round forecast, the directed leg energies over all stops under every member
(nominal first). Solvers plan against the member-wise maximum of each leg
(:meth:`WindCosts.matrix`), which is conservative: a flight whose energy
with every leg at its worst member fits the battery fits it under every
member, so the plan passes the exact check (:meth:`WindCosts.flight_energy`,
every member separately). Bounds use a relaxation instead
(:func:`earlybird.bounds.relaxation.calm_relaxation`), so they stay above
every feasible plan.

Large maps (issue 34): (S, S) matrices per class and member grow as the
square of the stops (8,900 stops and 9 members: 6.5 GiB). Above
:data:`DENSE_WIND_BYTES` (:attr:`WindCosts.dense` false) nothing of that
size is built: :meth:`WindCosts.worst_energy` and
:meth:`WindCosts.member_energy` compute the legs asked for (a straight
piece's energy has a closed form), and the search kernels compute theirs
from :meth:`WindCosts.kernel_params`, where the battery test then sums each
member's legs apart (the exact test) instead of the legs' worst members.
Legs around no-fly zones keep their matrices (their limit is
:data:`earlybird.model.distances.MAX_AIRSPACE_STOPS`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import InputError
from earlybird.model.distances import (
    AirspaceLegs,
    CornerLegs,
    Legs,
    PairLegs,
    SubsetLegs,
    chain_sums,
)
from earlybird.model.energy import EnergyModel
from earlybird.model.fleet import Drone
from earlybird.model.wind import (
    MAX_WIND_MATRIX_BYTES,
    RoundWind,
    Wind,
    airspeeds_and_lengths,
)
from earlybird.stopping import check_stop

DENSE_WIND_BYTES = 512 * 2**20
"""Up to this much memory for a scenario's leg-energy matrices, solvers read
leg energies from them (:meth:`WindCosts.matrix`); above it they compute each
leg when they need it, in closed form (:meth:`WindCosts.worst_energy`, and
:meth:`WindCosts.kernel_params` inside the search kernels)."""

RATE_TABLE = 2048
"""Airspeeds at which :meth:`WindCosts.kernel_params` tabulates the energy per
ground metre (linear interpolation between them: exact for the linear model)."""


def _visibility(legs: Any) -> tuple[Any, NDArray[np.intp]] | None:
    """(the visibility-graph legs, node indices into them) when ``legs``
    bend around zones (:class:`AirspaceLegs` or a subset of one); None when
    every leg is straight or its path is not known here."""
    if isinstance(legs, AirspaceLegs):
        return legs, np.arange(legs.num_nodes)
    if isinstance(legs, SubsetLegs):
        return legs.parent, legs.nodes
    return None


@dataclass(frozen=True)
class _Key:
    speed_mps: float
    max_airspeed_mps: float | None
    forecast: RoundWind


def _classes(drones: Sequence[Drone], wind: Wind, rounds: int
             ) -> tuple[list[_Key], NDArray[np.int64], list[int]]:
    """(the cost classes, keys[u, n] of drone u in round n + 1, a drone of each
    class): drones with the same speed and airspeed limit share a class per
    forecast."""
    classes: dict[_Key, int] = {}
    keys = np.empty((len(drones), rounds), dtype=np.int64)
    drone_of_key: list[int] = []
    for u, drone in enumerate(drones):
        for n in range(rounds):
            key = _Key(drone.speed_mps, drone.max_airspeed_mps, wind.at(n))
            if key not in classes:
                classes[key] = len(classes)
                drone_of_key.append(u)
            keys[u, n] = classes[key]
    return list(classes), keys, drone_of_key


def matrix_bytes(drones: Sequence[Drone], wind: Wind | None, rounds: int, stops: int) -> int:
    """The memory of the dense leg-energy matrices of ``stops`` stops: per
    class one (S, S) matrix per member, their maximum and the kernels' copy."""
    classes, _, _ = _classes(drones, wind if wind is not None else Wind(), rounds)
    layers = sum(len(c.forecast.members) + 2 for c in classes)
    return layers * stops * stops * 8


class WindCosts:
    """Directed leg energies of a windy scenario (module docstring).

    ``keys[u, n]`` names the cost class of drone u in round n + 1 (drones with
    the same speed and airspeed limit share one per forecast); the matrices
    are over all stops (:attr:`Scenario.legs` numbering), in the energy
    model's units, ``inf`` where a leg cannot be flown (no path, or an
    airspeed above the drone's limit).
    """

    def __init__(self, legs: Legs, drones: Sequence[Drone], energy: EnergyModel,
                 wind: Wind | None, hover_s: NDArray[np.float64],
                 available: NDArray[np.bool_],
                 extra: NDArray[np.float64] | None = None) -> None:
        wind = wind if wind is not None else Wind()
        self.extra = extra
        """(S, S) energy added to every leg under every member (the climbs of
        a terrain planning view: :mod:`earlybird.solvers._view`), or None."""
        rounds = available.shape[1]
        self.legs = legs
        self.drones = tuple(drones)
        self.energy = energy
        self.rounds = rounds
        self.hover_s = hover_s
        self.available = available
        self.num_targets = len(hover_s)
        self.wind = wind
        # per class, computed when first asked: member matrices, their maximum, corner chains
        self._member_matrices: dict[int, NDArray[np.float64]] = {}
        self._matrices: dict[int, NDArray[np.float64]] = {}
        self._chains: dict[int, NDArray[np.float64]] = {}
        classes, keys, self.drone_of_key = _classes(self.drones, wind, rounds)
        keys.setflags(write=False)
        self.keys = keys
        self._classes = classes
        stops = self.num_targets + len(self.drones)
        need = matrix_bytes(self.drones, wind, rounds, stops)
        self.matrix_bytes = need
        matrix_legs = legs.restricted and not legs.large and not isinstance(legs, PairLegs)
        self.dense = (need <= DENSE_WIND_BYTES and not legs.large) or matrix_legs
        """Whether solvers read leg energies from (S, S) matrices (small maps,
        and legs around zones from a matrix: the fastest) or compute them when
        asked (:meth:`worst_energy`, :meth:`kernel_params`: memory linear in
        the stops; the checker's legs leg by leg, :class:`PairLegs`, too on a
        large map, so that it never builds what the solvers did not)."""
        if matrix_legs and need > MAX_WIND_MATRIX_BYTES:
            raise InputError(
                f"wind: {len(classes)} drone speed and forecast classes over {stops:,} stops "
                f"around no-fly zones need {need / 2**30:.1f} GiB of directed leg energies, "
                f"more than {MAX_WIND_MATRIX_BYTES / 2**30:.0f} GiB: a coarser footprint_m "
                "for the search areas, fewer ensemble members (a smaller error_mps count), "
                "fewer distinct by_round winds or drone speeds, or fewer targets")
        grounded = [n for n in range(rounds)
                    if all(d.max_airspeed_mps is not None
                           and max(m.speed_mps for m in wind.at(n).members) > d.max_airspeed_mps
                           for d in self.drones)]
        if len(grounded) == rounds:  # a storm in some rounds only grounds those
            n = grounded[0]
            where = "wind" if wind.by_round is None else f"wind.by_round[{n}]"
            fastest = max(m.speed_mps for m in wind.at(n).members)
            raise ValueError(
                f"{where}: {fastest:g} m/s (round {n + 1}) is faster than every drone can "
                "fly against (max_airspeed_mps)" + (" and so is every round's" if
                                                     rounds > 1 else "")
                + ": none could hold position over a target, let alone come back")

    @property
    def num_keys(self) -> int:
        return len(self._classes)

    def forecast(self, key: int) -> RoundWind:
        return self._classes[key].forecast

    # -- exact energies (the checker, metrics) -----------------------------

    def _rates(self, key: int) -> tuple[Any, Any]:
        drone = self.drones[self.drone_of_key[key]]
        energy = self.energy
        hover, metre = (getattr(energy, "hover_rate", None),
                        getattr(energy, "ground_metre_rate", None))
        if hover is None or metre is None:
            raise ValueError(f"energy.model: {energy.name!r} has no form in wind (it needs "
                             "hover_rate and ground_metre_rate)")
        return (lambda v: hover(v, drone)), (lambda v: metre(v, drone))

    def piece_energy(self, key: int, pieces: NDArray[np.float64], member: int | None = None
                     ) -> NDArray[np.float64]:
        """(J, ...) energies of straight ground displacements ``pieces`` (..., 2)
        under each member of class ``key`` (only ``member``'s: (1, ...)); inf
        above the airspeed limit."""
        spec = self._classes[key]
        velocities = spec.forecast.velocities
        if member is not None:
            velocities = velocities[member:member + 1]
        airspeed, length = airspeeds_and_lengths(pieces, spec.speed_mps, velocities)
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

    def leg_energy(self, key: int, a: Any, b: Any, member: int | None = None
                   ) -> NDArray[np.float64]:
        """(J, len) energies of the directed legs a[k] -> b[k] (node indices);
        (1, len) of ``member``'s alone."""
        a = np.atleast_1d(np.asarray(a, dtype=np.intp))
        b = np.atleast_1d(np.asarray(b, dtype=np.intp))
        legs = self.legs
        points = legs.points
        out = self.piece_energy(key, points[b] - points[a], member)
        if isinstance(legs, CornerLegs):  # around zones on a large map: bent legs at once
            lengths, bent, first, last = legs.bends(a, b)
            out[:, ~np.isfinite(lengths)] = np.inf
            if len(bent):
                corners = legs.corners
                chain = self._corner_chains(key, legs)
                if member is not None:
                    chain = chain[member:member + 1]
                out[:, bent] = (self.piece_energy(key, corners[first] - points[a[bent]], member)
                                + chain[:, first, last]
                                + self.piece_energy(key, points[b[bent]] - corners[last],
                                                    member))
        elif legs.restricted:
            lengths = legs.between(a, b)
            straight = np.hypot(*(points[b] - points[a]).T)
            bent = np.flatnonzero(~np.isclose(lengths, straight, rtol=1e-12, atol=1e-9))
            for k in bent:
                if not np.isfinite(lengths[k]):
                    out[:, k] = np.inf
                    continue
                path = legs.path(int(a[k]), int(b[k]))
                out[:, k] = self.piece_energy(key, np.diff(path, axis=0), member).sum(axis=1)
        if self.extra is not None:
            out += self.extra[a, b]
        return out

    def flight_energy(self, drone: int, round_index: int, flight: Sequence[int] | NDArray[Any]
                      ) -> NDArray[np.float64]:
        """(J,) energy of drone ``drone``'s flight in round ``round_index + 1``
        under each member of its forecast (the nominal first)."""
        key = int(self.keys[drone, min(round_index, self.rounds - 1)])
        depot = self.num_targets + int(drone)
        nodes = np.concatenate(([depot], np.asarray(flight, dtype=np.intp), [depot]))
        hover = float(self.hover_s[np.asarray(flight, dtype=np.intp)].sum())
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

    def has_matrices(self, key: int) -> bool:
        """Whether class ``key``'s member matrices are computed already."""
        return key in self._member_matrices

    def member_matrices(self, key: int) -> NDArray[np.float64]:
        """(J, S, S) directed leg energies under each member of class ``key``
        (refused in one line beyond :data:`MAX_WIND_MATRIX_BYTES`: the methods
        that need every leg at once, on a map that large)."""
        if key not in self._member_matrices:
            if self.matrix_bytes > MAX_WIND_MATRIX_BYTES:
                stops = self.legs.num_nodes
                raise InputError(
                    f"wind: the directed leg energies of {self.num_keys} drone speed and "
                    f"forecast classes over {stops:,} stops need "
                    f"{self.matrix_bytes / 2**30:.1f} GiB, more than "
                    f"{MAX_WIND_MATRIX_BYTES / 2**30:.0f} GiB, and this method needs them all "
                    "at once: ils or gap plan it (their legs are computed when asked), or a "
                    "coarser footprint_m, fewer ensemble members or fewer targets")
            stops = self.legs.num_nodes
            out = np.empty((len(self.forecast(key).members), stops, stops))
            step = max(1, (1 << 20) // max(1, stops))  # rows per block: ~1M legs
            columns = np.arange(stops)
            around = _visibility(self.legs)
            for lo in range(0, stops, step):
                check_stop("computing the leg energies in wind", lo / stops)
                rows = np.arange(lo, min(stops, lo + step))
                a, b = np.repeat(rows, stops), np.tile(columns, len(rows))
                if around is None:
                    block = self.leg_energy(key, a, b)
                else:
                    block = self._around(key, around, a, b)
                    if self.extra is not None:
                        block += self.extra[a, b]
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

    def corner_chains(self, key: int) -> NDArray[np.float64]:
        """(J, k, k) energies of the corner graph's shortest paths under each
        member of class ``key`` (legs around zones bend along them)."""
        around = _visibility(self.legs)
        parent = (self.legs if isinstance(self.legs, CornerLegs) else
                  None if around is None else around[0])
        if parent is None:
            raise ValueError("corner chains: the legs bend around no zone")
        return self._corner_chains(key, parent)

    def _corner_chains(self, key: int, parent: Any) -> NDArray[np.float64]:
        """(J, k, k): the energy of the shortest corner-to-corner paths of the
        visibility graph (the chains legs bend along), flown in wind; built
        along each source's shortest-path tree in order of distance."""
        cache = self._chains
        if key in cache:
            return cache[key]
        dist, pred = parent.corner_graph
        corners = parent.corners
        step = self.piece_energy(key, corners[None, :, :] - corners[:, None, :])  # (J, k, k)
        out = chain_sums(step, dist, pred)
        cache[key] = out
        return out

    def member_energy(self, key: int, a: Any, b: Any, member: int | None = None
                      ) -> NDArray[np.float64]:
        """(J, *shape) energies of the directed legs a -> b (node indices,
        broadcast to ``shape``) under each member of class ``key`` (``member``
        given: (*shape), under that one): read from the member matrices on a
        small map (:attr:`dense`) or when they are computed, else computed."""
        a, b = np.broadcast_arrays(np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp))
        if self.dense or key in self._member_matrices:
            self.member_matrices(key)
            matrices = self._member_matrices[key]
            return matrices[:, a, b] if member is None else matrices[member][a, b]
        members = len(self.forecast(key).members) if member is None else 1
        if a.size == 0:
            out = np.zeros((members, *a.shape))
        else:
            out = self.leg_energy(key, a.ravel(), b.ravel(), member)
            out[:, a.ravel() == b.ravel()] = 0.0
            out = out.reshape((members, *a.shape))
        return out if member is None else out[0]

    def worst_energy(self, key: int, a: Any, b: Any) -> NDArray[np.float64]:
        """Energies of the directed legs a -> b (broadcast) at their worst
        member of class ``key``: :meth:`matrix`'s entries, from the matrix on
        small maps (:attr:`dense`), computed on large ones."""
        if self.dense or key in self._matrices:
            a, b = np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp)
            return self.matrix(key)[a, b]
        return self.member_energy(key, a, b).max(axis=0)

    def drone_worst_energy(self, drone: int, a: Any, b: Any) -> NDArray[np.float64]:
        """:meth:`drone_matrix`'s entries for the legs a -> b (broadcast)."""
        if self.dense:
            a, b = np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp)
            return self.drone_matrix(drone)[a, b]
        keys = self.drone_keys(drone)
        out = self.worst_energy(int(keys[0]), a, b)
        for k in keys[1:]:
            out = np.maximum(out, self.worst_energy(int(k), a, b))
        return out

    def kernel_params(self, key: int, per_metre: float, members: int) -> NDArray[np.float64]:
        """What the search kernels compute class ``key``'s straight legs from
        (``_ils_kernels.routes.wind_leg``), in metres of ``per_metre``: the
        drone's ground speed, its airspeed limit (inf: none), the member
        count J, the step and length T of the rate table, the members' wind
        velocities (x then y, padded to ``members`` by repeating the nominal:
        a repeat changes no maximum) and the energy per ground metre over
        ``per_metre`` at T airspeeds 0, step, 2 step, ... (linear interpolation
        between them; exact for the linear model, whose rate is linear in the
        airspeed). Every airspeed a leg can need, up to the drone's speed plus
        the fastest member's, is in the table."""
        spec = self._classes[key]
        velocities = spec.forecast.velocities
        j = len(velocities)
        if j > members:
            raise ValueError(f"class {key} has {j} members, more than {members}")
        padded = np.vstack([velocities, np.repeat(velocities[:1], members - j, axis=0)])
        top = spec.speed_mps + float(np.hypot(*velocities.T).max())
        step = max(top, 1e-9) * (1 + 1e-9) / (RATE_TABLE - 1)
        _, metre = self._rates(key)
        rates = np.asarray(metre(np.arange(RATE_TABLE) * step), dtype=float)
        rates = np.broadcast_to(rates, (RATE_TABLE,)) / per_metre
        limit = np.inf if spec.max_airspeed_mps is None else spec.max_airspeed_mps * (1 + 1e-12)
        head = [spec.speed_mps, limit, float(members), step, float(RATE_TABLE)]
        return np.concatenate([head, padded[:, 0], padded[:, 1], rates])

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
        rounds = np.flatnonzero(self.available[drone])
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
