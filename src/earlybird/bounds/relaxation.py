"""The calm relaxation of a windy scenario, which every bound works on.

A bound must stay above every feasible plan. In wind a flight's energy
depends on its direction and its round, and the bounds' arguments need a
still-air scenario with a metric; :func:`calm_relaxation` builds one whose
every flight costs at most its nominal energy in wind in any round, so that
each plan feasible in wind is feasible in it (docs/wind.md).
"""

from __future__ import annotations

import dataclasses
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.model.distances import FixedLegs
from earlybird.model.energy import LinearEnergy, linear_form
from earlybird.model.scenario import Scenario

MAX_CLOSURE_STOPS = 1500
"""Up to this many stops, the bounds' relaxation takes the shortest-path
closure of the relaxed leg lengths (Dijkstra from every stop, O(S^3))."""


def relaxed_rates(scenario: Scenario) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                               NDArray[np.float64]]:
    """A calm relaxation of ``scenario``'s wind for bounds: (metres (S, S), a (U,), b (U,)).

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

    costs = scenario.wind_costs
    _, b = linear_form(scenario)
    b = np.where(b > 0, b, 1.0)
    stops = scenario.legs.num_nodes
    metres = np.full((stops, stops), np.inf)
    a = np.empty(scenario.num_drones)
    for u in range(scenario.num_drones):
        keys = costs.drone_keys(u)
        a[u] = min(float(costs.hover_rates(int(k))[0]) for k in keys)
        for k in keys:
            nominal = costs.member_matrices(int(k))[0] / b[u]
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
    (``scenario`` itself otherwise; a large map around zones first loses
    its zones, :func:`_zone_free`). For the linear model, the same map in
    still air (:func:`_calm`: its proof); for other models on a large map
    without zones, the map shrunk (:func:`_shrunk`); otherwise as follows.

    Its legs are :func:`relaxed_rates`' metres (a symmetric metric) and
    its energy a calm linear model per drone, so that each flight costs at
    most its nominal energy in wind in any round. Proof of validity: a plan
    feasible in wind has every flight's nominal energy within the battery,
    hence every flight's relaxed energy too, so it is feasible in the
    relaxation with the same weighted coverage; the optimum of the
    relaxation is then at least the windy optimum, and every bound on the
    relaxation (each valid for every plan of a still-air scenario, with a
    metric) is a bound on the windy scenario.
    """
    source = scenario.__dict__.get("terrain_source")
    if source is not None:  # a solver's planning view of a scenario over terrain
        return calm_relaxation(source)
    if not scenario.windy and not scenario.legs.large and scenario.terrain is None:
        return scenario  # (landing points too: the bounds price open flights)
    if scenario.has_landing and scenario.terrain is None:  # a large map (wind with
        held = _RELAXED.get(id(scenario))  # landing points is refused): flights that
        if held is not None and held[0]() is scenario:  # come home
            return held[1]
        relaxed = _landing_free(scenario)
        _RELAXED[id(scenario)] = (weakref.ref(scenario), relaxed)
        weakref.finalize(scenario, _RELAXED.pop, id(scenario), None)
        return relaxed
    held = _RELAXED.get(id(scenario))
    if held is not None and held[0]() is scenario:
        return held[1]
    original = scenario
    if scenario.terrain is not None:
        scenario = _terrain_free(scenario)
        if not scenario.windy and not scenario.legs.large:
            _RELAXED[id(original)] = (weakref.ref(original), scenario)
            weakref.finalize(original, _RELAXED.pop, id(original), None)
            return scenario
    if scenario.legs.large and scenario.airspace is not None:
        scenario = _zone_free(scenario)
        if not scenario.windy:
            _RELAXED[id(original)] = (weakref.ref(original), scenario)
            weakref.finalize(original, _RELAXED.pop, id(original), None)
            return scenario
    drones = tuple(dataclasses.replace(d, max_airspeed_mps=None) for d in scenario.drones)
    if isinstance(scenario.energy, LinearEnergy):
        relaxed = _calm(scenario, drones)
    elif not scenario.legs.restricted and scenario.legs.num_nodes > MAX_CLOSURE_STOPS:
        relaxed = _shrunk(scenario, drones)
    else:
        metres, a, b = relaxed_rates(scenario)
        energy = RelaxedEnergy(tuple((d.id, float(a[u]), float(b[u]))
                                     for u, d in enumerate(scenario.drones)))
        relaxed = dataclasses.replace(scenario, drones=drones, energy=energy, wind=None,
                                      airspace=None)
        relaxed.__dict__["legs"] = FixedLegs(scenario.legs.points, metres)
    _RELAXED[id(original)] = (weakref.ref(original), relaxed)
    weakref.finalize(original, _RELAXED.pop, id(original), None)
    return relaxed


def closed_relaxation(scenario: Scenario) -> Scenario:
    """:func:`calm_relaxation`, and then, when some flight ends at a landing
    point, flights that come home (:func:`_landing_free`): for a bound whose
    argument needs closed flights (the tour LP's 2-matching)."""
    relaxed = calm_relaxation(scenario)
    if not relaxed.has_landing:
        return relaxed
    held = _CLOSED.get(id(relaxed))
    if held is not None and held[0]() is relaxed:
        return held[1]
    closed = _landing_free(relaxed)
    _CLOSED[id(relaxed)] = (weakref.ref(relaxed), closed)
    weakref.finalize(relaxed, _CLOSED.pop, id(relaxed), None)
    return closed


def _landing_free(scenario: Scenario) -> Scenario:
    """A scenario whose flights end at landing points relaxed to flights that
    come home, on batteries larger by the way home from the landing point.

    Proof. Legs are a metric (straight lines, or shortest paths around
    zones). An open flight d -> t1 -> ... -> tk -> l of length L has its
    closed counterpart d -> t1 -> ... -> tk -> d, of length at most
    L + |l d| (the triangle inequality on its last leg), hovering the same.
    With energy a hover + b metres, the closed flight costs at most the open
    one plus b |l d|: every plan feasible with the landing points is
    feasible in the relaxation (batteries + b |l d|) with the same coverage,
    so a bound on the relaxation bounds the scenario. Its legs are the
    scenario's own (a metric), as the bounds' arguments need."""
    _, b = linear_form(scenario)
    legs = scenario.legs
    home = legs.between([scenario.end_node(u) for u in range(scenario.num_drones)],
                        [scenario.depot_node(u) for u in range(scenario.num_drones)])
    if not np.isfinite(home).all():
        k = int(np.flatnonzero(~np.isfinite(home))[0])
        raise ValueError(f"drone {scenario.drones[k].id!r}: no path joins its landing point "
                         "to its depot around the no-fly zones, which this relaxation needs")
    drones = tuple(dataclasses.replace(d, landing=None, battery=d.battery + float(b[k] * home[k]))
                   for k, d in enumerate(scenario.drones))
    relaxed = dataclasses.replace(scenario, drones=drones)
    relaxed.__dict__["legs"] = legs.subset(np.arange(scenario.num_targets + scenario.num_drones))
    return relaxed


def _terrain_free(scenario: Scenario) -> Scenario:
    """A scenario over terrain relaxed to flat ground with the climbs it
    cannot avoid.

    Proof. A closed flight's terrain energy is (c + d) (agl_m + V / 2),
    V the sum of its pieces' variations (:mod:`earlybird.model.terrain`,
    "Closed flights"). A leg's variation is at least |h(b) - h(a)|, the
    difference of the ground at its ends (the sampled increments include
    both ends, and the sum of their absolute values is at least their
    total). So every flight costs at least its flat energy plus (c + d)
    agl_m plus (c + d) / 2 times the sum over its legs of |h(b) - h(a)|
    (an open flight, to a landing point: plus (c - d) (h(l) - h(d)) / 2,
    :mod:`earlybird.model.terrain`, "Open flights").
    The relaxation charges exactly that: batteries less that constant, and
    in still air with an energy linear in metres each leg's length plus
    r |h(b) - h(a)|, with r the least (c + d) / (2 b) over the drones (b
    the energy per metre); otherwise (wind, other models) the flat legs
    alone, which charge less still. Every plan feasible over terrain is
    feasible in it with the same coverage. Its legs are a metric (a
    metric plus r times a pseudo-metric), as the bounds' arguments need,
    and a target with no ground height, which no plan reaches, is left
    unreachable by a leg of infinite length (still air) or kept (the
    relaxation only grows)."""
    from earlybird.model.terrain import climb_costs, flat_drones

    terrain = scenario.terrain
    assert terrain is not None
    rates = np.array([sum(climb_costs(scenario.energy, d)) for d in scenario.drones])
    drones = flat_drones(scenario)  # (c + d) agl, and the rise to a landing point
    relaxed = dataclasses.replace(scenario, terrain=None, drones=drones)
    legs = scenario.legs
    try:
        _, b = linear_form(scenario)
    except ValueError:
        b = np.zeros(scenario.num_drones)
    if scenario.windy or legs.large or not (b > 0).all():
        relaxed.__dict__["legs"] = legs
        return relaxed
    stops = np.arange(legs.num_nodes)
    height = terrain.ground(legs.points)
    ratio = float((rates / (2 * b)).min())
    lengths = legs.rows(stops, stops)
    climbs = np.abs(height[:, None] - height[None, :])
    matrix = np.where(np.isfinite(climbs), lengths + ratio * climbs, np.inf)
    np.fill_diagonal(matrix, 0.0)
    relaxed.__dict__["legs"] = FixedLegs(legs.points, matrix)
    return relaxed


def _zone_free(scenario: Scenario) -> Scenario:
    """A large map around no-fly zones (:class:`~earlybird.model.distances.CornerLegs`)
    relaxed to the same map without them, so that a bound builds nothing of
    the zones' legs (a minute on 97,000 stops). Proof: a leg around zones
    is a path in the plane, at least as long as the straight segment, and
    in wind it is flown piece by piece; every flight feasible with the
    zones is feasible without them with the same legs or shorter ones
    (in wind: the straight segment's air metres are not its bound, so the
    wind's relaxations below take over: the calm map for the linear model,
    whose proof holds for any closed flight of straight pieces, the shrunk
    map for the others, both over straight legs). A target inside a zone
    becomes reachable: the relaxation only grows."""
    return dataclasses.replace(scenario, airspace=None)


def _calm(scenario: Scenario, drones: tuple[Any, ...]) -> Scenario:
    """The linear model's relaxation: the same map in still air.

    Proof: under a uniform wind W a piece of ground length L flown at ground
    speed s along the unit direction h takes L / s seconds through air that
    moves W L / s, so it flies L |s h - W| / s metres through the air, at
    least L (s - W.h) / s (a vector is at least as long as its component
    along h). Summed over the straight pieces of a closed flight (legs bent
    around zones included) the W.h L terms add up to W times the flight's
    total displacement, zero: its air metres are at least its ground
    metres, under every member of every round. The linear model charges
    ``distance_cost`` per air metre and ``hover_cost`` per hover second in
    any wind, so a flight feasible in wind is feasible in still air, and
    the still-air optimum is at least the windy one. Nothing of size S x S
    is built: the legs are the scenario's own."""
    relaxed = dataclasses.replace(scenario, drones=drones, wind=None)
    relaxed.__dict__["legs"] = scenario.legs
    return relaxed


def _shrunk(scenario: Scenario, drones: tuple[Any, ...]) -> Scenario:
    """A large map's relaxation for a model other than the linear one: the
    map shrunk about the origin by the least nominal energy per ground metre
    over every direction, drone and round (over its calm rate per metre), so
    that each straight leg costs at most its energy in wind; in the
    calm linear model of :func:`relaxed_rates` (the least nominal hover
    rate). Straight legs over shrunk coordinates are a metric, and every
    bound reads the same coordinates (target_xy, depot_xy, legs), so each
    plan feasible in wind is feasible here. The least rate per metre is
    taken over :data:`DIRECTIONS` directions and lowered by
    :data:`DIRECTION_MARGIN` for the directions between them."""
    costs = scenario.wind_costs
    _, b = linear_form(scenario)
    b = np.where(b > 0, b, 1.0)
    angles = np.linspace(0.0, 2 * np.pi, DIRECTIONS, endpoint=False)
    unit = np.column_stack([np.cos(angles), np.sin(angles)])
    factor, a = np.inf, np.empty(scenario.num_drones)
    for u in range(scenario.num_drones):
        keys = costs.drone_keys(u)
        a[u] = min(float(costs.hover_rates(int(k))[0]) for k in keys)
        for k in keys:
            nominal = costs.piece_energy(int(k), unit, member=0)[0]  # per ground metre
            factor = min(factor, float(nominal.min()) / b[u])
    factor = max(0.0, factor * (1.0 - DIRECTION_MARGIN))
    energy = RelaxedEnergy(tuple((d.id, float(a[u]), float(b[u]))
                                 for u, d in enumerate(scenario.drones)))
    shrunk = tuple(dataclasses.replace(d, depot=(d.depot[0] * factor, d.depot[1] * factor))
                   for d in drones)
    targets = tuple(dataclasses.replace(t, xy=(t.xy[0] * factor, t.xy[1] * factor))
                    for t in scenario.targets)
    return dataclasses.replace(scenario, drones=shrunk, targets=targets, energy=energy,
                               wind=None, airspace=None)


DIRECTIONS = 7200
"""Directions :func:`_shrunk` prices a ground metre in."""

DIRECTION_MARGIN = 1e-3
"""How much lower than the least of those :func:`_shrunk` takes the least
rate (between two sampled directions 0.05 degrees apart the rate changes by
far less for any power curve with a bounded slope)."""


_RELAXED: dict[int, tuple[weakref.ref[Scenario], Scenario]] = {}
"""The relaxation of each live windy scenario, computed once (the bounds
share it); a scenario's entry goes with it."""

_CLOSED: dict[int, tuple[weakref.ref[Scenario], Scenario]] = {}
""":func:`closed_relaxation`'s flights that come home, per live relaxation."""
