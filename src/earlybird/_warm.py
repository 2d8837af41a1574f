"""Compile the ``ils`` kernels once, into numba's cache (``python -m earlybird._warm``).

Run while a wheel is built (``setup.py``'s ``build_py``), it leaves the
compiled kernels in the package's ``__pycache__``: numba keys its cache by
the source's content hash, the function's bytecode, the numba version and
the CPU, so after ``pip install .`` on the same machine the first plan
loads them instead of compiling for 20 s. Anywhere else the cache simply
does not match and the first run compiles (and says so).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from earlybird.model.wind import Wind


def compile_kernels() -> None:
    """Plan and replan tiny scenarios of every kind with ``ils`` and bound one:
    compiles every kernel with the types real runs use (the types do not
    depend on the size). In a wheel's build environment (numba and numpy
    only) the kinds that need an optional dependency are skipped: the
    others, plans in wind among them, still go into the wheel."""
    warm_kernels()
    try:
        from earlybird.bounds.route import route_bound
        from earlybird.model.generate import generate_scenario

        scenario = generate_scenario("fig1", seed=1, targets=12, drones=2, rounds=2)
        route_bound(scenario, time_limit=60.0)  # the pricing kernels (bounds/_labelling.py)
    except ImportError:  # (scipy or HiGHS not in the build environment)
        pass


def warm_kernels() -> None:
    """Every kernel variant a plan or a replan can need, loaded or compiled: in
    still air and in wind (an ensemble, a forecast per round, an airspeed
    limit; leg energies from matrices and, as on a large map, computed in
    the kernels), with and without no-fly zones (around them too as on a
    large map), over terrain, and a replan (flown rounds, a lost
    drone, new targets, a wind event), with straight legs read from a
    matrix (few stops) and computed. ``make``, the wheel build and the web
    planner's workers run this, so no first plan of a kind compiles while its
    time limit runs."""
    from earlybird.model.wind import RoundWind, Wind, WindVector

    gusty = RoundWind(WindVector(5.0, 250.0)).spread(1.0)
    winds = (None, Wind(gusty), Wind(by_round=(gusty, RoundWind(WindVector(3.0, 90.0)),
                                               gusty)))
    for no_fly in (0, 1):
        for wind in winds:
            try:
                _plan_and_replan(no_fly, wind)
            except ImportError:  # zones need shapely: not in a wheel's build environment
                continue
    from earlybird.model import wind_costs

    dense, wind_costs.DENSE_WIND_BYTES = wind_costs.DENSE_WIND_BYTES, 0
    try:  # wind on a large map: leg energies computed in the kernels
        for wind in winds[1:]:
            _plan_and_replan(0, wind)
    finally:
        wind_costs.DENSE_WIND_BYTES = dense
    from earlybird.model import distances

    most, distances.MAX_AIRSPACE_STOPS = distances.MAX_AIRSPACE_STOPS, 0
    try:  # zones on a large map: legs bent around them in the kernels
        for wind in winds[:2]:
            try:
                _plan_and_replan(1, wind)
            except ImportError:
                break
    finally:
        distances.MAX_AIRSPACE_STOPS = most
    for no_fly, wind in ((0, None), (1, winds[1])):  # over terrain (its own kernels too)
        try:
            _plan_and_replan(no_fly, wind, terrain=True)
        except ImportError:
            break
    from earlybird.solvers import ils

    few, ils.DENSE_STRAIGHT_STOPS = ils.DENSE_STRAIGHT_STOPS, 0
    try:  # straight legs computed in the kernels, as beyond DENSE_STRAIGHT_STOPS stops
        _plan_and_replan(0, None)
        _plan_and_replan(0, None, terrain=True)
    except ImportError:
        pass
    finally:
        ils.DENSE_STRAIGHT_STOPS = few


def _plan_and_replan(no_fly: int, wind: Wind | None, terrain: bool = False) -> None:
    """One kind of plan, and a replan of it (:func:`warm_kernels`)."""
    from dataclasses import replace

    from earlybird.model.generate import generate_scenario
    from earlybird.operations.planning import plan_mission
    from earlybird.operations.replan import Events, replan

    scenario = generate_scenario("fig1", seed=1, targets=12, drones=2, rounds=3,
                                 no_fly=no_fly)
    if wind is not None:
        scenario = replace(scenario, wind=wind, drones=tuple(
            replace(d, max_airspeed_mps=20.0) for d in scenario.drones))
    if terrain:
        import numpy as np

        from earlybird.model.energy import LinearEnergy
        from earlybird.model.terrain import Terrain

        x = np.arange(-300.0, 1000.0, 50.0)
        hills = 200.0 + 30.0 * np.sin(x[None, :] / 150.0) * np.cos(x[:, None] / 200.0)
        scenario = replace(scenario, energy=LinearEnergy(climb_cost=2.0),
                           terrain=Terrain((-300.0, -300.0), 50.0, hills, 40.0))
    first = plan_mission(scenario, "ils", iterations=300)
    events: tuple[dict, ...] = (
        {"type": "drone_lost", "drone": scenario.drones[1].id},
        {"type": "targets_added", "targets": [{"id": "warm", "xy": [10.0, 10.0]}]})
    if wind is not None:
        events += ({"type": "wind", "wind": {"speed_mps": 4.0, "from_deg": 180.0}},)
    replan(scenario, first.plan, Events(after_round=1, events=events), method="ils")


if __name__ == "__main__":
    compile_kernels()
