"""What solvers plan with over terrain or to landing points: a flat scenario with the same flights.

A closed flight's terrain energy is (c + d) (agl_m + V / 2), where V is the
sum of its pieces' variations (metres climbed + metres descended along
each) and c, d the climb and descent costs (:mod:`earlybird.model.terrain`,
"Closed flights"). So :func:`planning_view` gives the solvers a scenario
without terrain in which every flight costs what it costs over terrain:

- each battery less the take-off and landing, (c + d) agl_m;
- in still air, each leg's length plus (c + d) / (2 b) times its variation
  (b the energy per metre: a matrix of lengths, as around zones), the
  energy model unchanged; with drones whose b differ (the rotary-wing
  model at several cruise speeds) the largest ratio, which overcharges the
  others (their plans stay feasible);
- in wind, each leg's energy under every member plus (c + d) / 2 times its
  variation (:class:`~earlybird.model.wind_costs.WindCosts`' ``extra``).

Every solver, the candidate tours and the reachable targets then need no
change.

**Landing elsewhere** (``drones[].landing``, still air): the view has no
landing points and a directed matrix of lengths in which every leg into
drone u's depot is the leg into its landing point instead (depot nodes are
never passed through, only left and returned to): each closed flight of
the view is the open flight of the scenario, at the same energy. Over
terrain it is made from the flat view above, whose batteries also pay the
rise to the landing point, (c - d) (h(l) - h(d)) / 2
(:func:`~earlybird.model.terrain.fixed_climb_energy`).

A terrain view's legs do not obey the triangle inequality (a detour round a
hill can climb less than the straight leg over it), so skipping a target
may make a flight heavier: :func:`earlybird.solvers._result.solver_result`
trims such flights against the exact energy, as in wind, and reports the
plan on the scenario itself (metrics, energies and durations with the
ground), never on the view.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import InputError
from earlybird.model.distances import FixedLegs
from earlybird.model.energy import LinearEnergy, linear_form
from earlybird.model.scenario import Scenario
from earlybird.model.terrain import climb_costs, flat_drones
from earlybird.model.wind_costs import WindCosts, _visibility

MAX_VIEW_STOPS = 8_000
"""Above this many stops (targets and depots) terrain and landing points are
refused: the variations of every leg, or the directed leg lengths of the
landing view (an (S, S) matrix, 512 MB at the limit), are what the solvers
plan with."""


def planning_view(scenario: Scenario) -> Scenario:
    """The flat scenario the solvers plan ``scenario`` on (module docstring);
    ``scenario`` itself without terrain. Computed once per scenario.

    Raises
    ------
    InputError
        On a map too large for the variation matrix, or an energy model with
        no form the view can carry.
    """
    if scenario.terrain is None and not scenario.has_landing:
        return scenario
    held = scenario.__dict__.get("_planning_view")
    if held is not None:
        return held
    view = scenario if scenario.terrain is None else _view(scenario)
    if scenario.has_landing:  # (over terrain: the flat view's legs, to the landing points)
        view = _landing_view(view)
    view.__dict__["terrain_source"] = scenario  # (bounds relax the scenario itself)
    scenario.__dict__["_planning_view"] = view
    return view


def leg_variations(scenario: Scenario) -> NDArray[np.float64]:
    """(S, S) variation of every leg as flown (bent legs piece by piece);
    inf where the ground is unknown or no path joins the stops."""
    from earlybird.engines.terrain import piece_variations, variation_matrix

    terrain = scenario.terrain
    assert terrain is not None
    legs = scenario.legs
    stops = legs.num_nodes
    if legs.large or stops > MAX_VIEW_STOPS:
        raise InputError(
            f"terrain: {stops:,} stops (targets and depots) is more than the "
            f"{MAX_VIEW_STOPS:,} whose climbs over the terrain are planned from a matrix: "
            "a coarser footprint_m for the search areas, or fewer targets")
    legs.build()
    out = variation_matrix(terrain, legs.points)
    around = _visibility(legs)
    if around is not None:  # legs around zones: first piece + corner chain + last piece
        parent, nodes = around
        dist, pred, reach, via, direct, matrix = parent._graph
        corners, points = parent.corners, parent.points
        sub = np.ix_(nodes, nodes)
        finite = np.isfinite(matrix[sub])
        a, b = np.nonzero(~direct[sub] & finite)
        if len(a):
            chain = _corner_chains(terrain, corners, dist, pred)
            pa, pb = nodes[a], nodes[b]
            for lo in range(0, len(a), 4096):
                part = slice(lo, lo + 4096)
                sa, sb = pa[part], pb[part]
                last = np.argmin(via[sa] + reach[sb], axis=1)
                first = np.argmin(reach[sa] + dist[:, last].T, axis=1)
                out[a[part], b[part]] = (piece_variations(terrain, points[sa], corners[first])
                                         + chain[first, last]
                                         + piece_variations(terrain, corners[last],
                                                            points[sb]))
        out[~finite] = np.inf
    return out


def _corner_chains(terrain: Any, corners: NDArray[np.float64], dist: NDArray[np.float64],
                   pred: NDArray[np.intp]) -> NDArray[np.float64]:
    """(k, k) variations along the corner graph's shortest paths (the chains
    bent legs follow), built along each source's tree in order of distance."""
    from earlybird.engines.terrain import piece_variations
    from earlybird.model.distances import chain_sums

    k = len(corners)
    ia, ib = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    step = piece_variations(terrain, corners[ia.ravel()], corners[ib.ravel()]).reshape(k, k)
    return chain_sums(step, dist, pred)


def _landing_view(scenario: Scenario) -> Scenario:
    """The view of a scenario whose flights end at landing points (module
    docstring; over terrain, of its flat view; wind with landing points is
    refused when the scenario is made)."""
    legs = scenario.legs
    n, u = scenario.num_targets, scenario.num_drones
    if legs.large or n + u > MAX_VIEW_STOPS:
        raise InputError(
            f"drones[].landing: {n + u:,} stops (targets and depots) is more than the "
            f"{MAX_VIEW_STOPS:,} whose flights to a landing point are planned from a matrix "
            f"({(n + u) ** 2 * 8 / 2**30:.1f} GiB of leg lengths): a coarser footprint_m for "
            "the search areas, or fewer targets")
    stops = np.arange(n + u)
    matrix = np.array(legs.rows(stops, stops))
    ends = [scenario.end_node(k) for k in range(u)]
    matrix[:, n:n + u] = legs.rows(stops, ends)  # into depot k: into k's landing point
    np.fill_diagonal(matrix, 0.0)
    drones = tuple(dataclasses.replace(d, landing=None) for d in scenario.drones)
    view = dataclasses.replace(scenario, drones=drones)
    view.__dict__["legs"] = FixedLegs(legs.points[:n + u], matrix, directed=True)
    return view


def _view(scenario: Scenario) -> Scenario:
    terrain = scenario.terrain
    assert terrain is not None
    rates = np.array([sum(climb_costs(scenario.energy, d)) for d in scenario.drones])
    drones = flat_drones(scenario)  # (c + d) agl, and the rise to a landing point
    variation = leg_variations(scenario)
    view = dataclasses.replace(scenario, terrain=None, drones=drones)
    if scenario.windy:
        if len(set(rates.tolist())) > 1:
            raise InputError("terrain: drones whose climb costs differ, in wind")
        view.__dict__["legs"] = scenario.legs
        costs = WindCosts(scenario.legs, drones, scenario.energy, scenario.wind,
                          scenario.hover_s, scenario.available,
                          extra=rates[0] / 2 * variation)
        if not costs.dense:
            raise InputError(
                f"terrain: the leg energies in wind over {scenario.legs.num_nodes:,} stops "
                "are computed when asked on a map this large, and the climbs over the "
                "terrain need a matrix: fewer targets, members or drone classes")
        view.__dict__["wind_costs"] = costs
        return view
    try:
        _, b = linear_form(scenario)
    except ValueError as exc:
        raise InputError(f"terrain: {exc}") from None
    lengths = scenario.legs.rows(np.arange(scenario.legs.num_nodes),
                                 np.arange(scenario.legs.num_nodes))
    if (b > 0).all():
        ratio = float((rates / (2 * b)).max())
        matrix = lengths + ratio * variation
    elif isinstance(scenario.energy, LinearEnergy):  # no cost per metre: the climbs alone
        matrix = rates[0] / 2 * variation
        view = dataclasses.replace(view, energy=dataclasses.replace(
            scenario.energy, distance_cost=1.0, climb_cost=0.0, descent_cost=0.0))
    else:
        raise InputError(f"terrain: energy model {scenario.energy.name!r} charges nothing "
                         "per metre for some drone")
    matrix = np.where(np.isfinite(lengths), matrix, np.inf)
    np.fill_diagonal(matrix, 0.0)
    view.__dict__["legs"] = FixedLegs(scenario.legs.points, matrix)
    return view
