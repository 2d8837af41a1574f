"""The exact fill after the ils search in wind (solvers/_wind_fill.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from earlybird.check import check_plan
from earlybird.model.generate import generate_scenario
from earlybird.model.metrics import compute_metrics, flight_stats
from earlybird.model.plan import Plan
from earlybird.model.scenario import Drone, Scenario, Target
from earlybird.model.wind import RoundWind, Wind, WindVector
from earlybird.solvers import solve
from earlybird.solvers._wind_fill import fill
from earlybird.stopping import Budget


def _opposite_winds() -> Scenario:
    # Ten targets due east of the depot, the wind 4 m/s from the east or from the
    # west. Out and back, each member costs a headwind one way and a tailwind the
    # other; each leg at its worst member is a headwind both ways: half as much
    # again. The battery holds the whole line under either member, not under both
    # worsts at once.
    line = tuple(Target(f"t{k}", (100.0 * k, 0.0)) for k in range(1, 11))
    wind = Wind(RoundWind(WindVector(4.0, 90.0), (WindVector(4.0, 270.0),)))
    s = Scenario(drones=(Drone("u1", (0.0, 0.0), 1.0, 8.0),), targets=line, rounds=2,
                 wind=wind)
    whole = flight_stats(s, 0, list(range(10))).worst_energy
    return replace(s, drones=(replace(s.drones[0], battery=whole * 1.01),))


def test_reachable_is_the_exact_test_not_each_leg_at_its_worst():
    s = _opposite_winds()
    assert len(s.unreachable_targets) == 0  # t10 and back fits under either member
    both_worst = s.wind_costs.matrix(0)
    depot = s.num_targets
    assert both_worst[depot, 9] + both_worst[9, depot] > s.drones[0].battery


def test_the_fill_uses_the_room_each_leg_at_its_worst_member_hides():
    s = _opposite_winds()
    conservative = solve(s, "ils", seed=0, wind_fill=False)
    assert len(conservative.plan.tours[0][0]) < 10  # the far end out of its reach
    filled = solve(s, "ils", seed=0)
    assert sorted(filled.plan.tours[0][0]) == list(range(10))  # all in round 1
    assert check_plan(s, filled.plan).ok
    assert filled.objective > conservative.objective


def _mission(seed: int, rotary: bool = False) -> Scenario:
    s = generate_scenario("fig1", seed=seed, targets=40, drones=3, rounds=3, battery=1500.0,
                          side_m=600.0)
    if rotary:  # power at the airspeed (not convex), batteries in Wh
        from earlybird.model.energy import RotaryWingEnergy

        s = replace(s, energy=RotaryWingEnergy(), drones=tuple(
            replace(d, battery=8.0) for d in s.drones))
    rng = np.random.default_rng(seed)
    targets = tuple(replace(t, release_round=int(rng.integers(1, 3))) for t in s.targets)
    drones = (replace(s.drones[0], rounds_available=(2, 3)), *s.drones[1:])
    members = (WindVector(6.0, (seed * 41.0) % 360), WindVector(2.0, (seed * 97.0) % 360))
    wind = Wind(RoundWind(WindVector(4.0, (seed * 67.0) % 360), members))
    return replace(s, targets=targets, drones=drones, wind=wind)


@pytest.mark.parametrize("seed, rotary", [(1, False), (2, False), (3, True), (4, True)])
def test_the_fill_only_gains_and_keeps_every_rule(seed, rotary):
    s = _mission(seed, rotary)
    start = solve(s, "gap").plan.tours
    tours = fill(s, start, s.rounds)
    plan = Plan.from_tours(s, tours, "filled")
    report = check_plan(s, plan)  # battery under every member, release, availability
    assert report.ok, report.problems
    before = compute_metrics(s, start).weighted_coverage
    assert plan.metrics.weighted_coverage >= before - 1e-9
    assert sum(map(len, tours[0][:1])) == 0  # drone u1 flies from round 2 only
    moved = [i for r in tours for f in r for i in f]
    assert len(moved) == len(set(moved))


def test_an_exhausted_budget_changes_nothing():
    s = _opposite_winds()
    start = solve(s, "ils", seed=0, wind_fill=False).plan.tours
    filled = fill(s, start, s.rounds, Budget(0.0))
    assert [f for f in filled[0] if f] == [list(f) for f in start[0] if f]
