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
from earlybird.model.energy import linear_form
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
    (``scenario`` itself otherwise).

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
    if not scenario.windy:
        return scenario
    held = _RELAXED.get(id(scenario))
    if held is not None and held[0]() is scenario:
        return held[1]
    metres, a, b = relaxed_rates(scenario)
    energy = RelaxedEnergy(tuple((d.id, float(a[u]), float(b[u]))
                                 for u, d in enumerate(scenario.drones)))
    drones = tuple(dataclasses.replace(d, max_airspeed_mps=None) for d in scenario.drones)
    relaxed = dataclasses.replace(scenario, drones=drones, energy=energy, wind=None,
                                  airspace=None)
    relaxed.__dict__["legs"] = FixedLegs(scenario.legs.points, metres)
    _RELAXED[id(scenario)] = (weakref.ref(scenario), relaxed)
    weakref.finalize(scenario, _RELAXED.pop, id(scenario), None)
    return relaxed


_RELAXED: dict[int, tuple[weakref.ref[Scenario], Scenario]] = {}
"""The relaxation of each live windy scenario, computed once (the bounds
share it); a scenario's entry goes with it."""
