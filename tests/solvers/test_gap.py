"""Greedy-and-Prune against a literal, set-based transcription of Algorithm 1."""

import numpy as np
import pytest

from earlybird.model.metrics import flight_stats, inspection_rounds, weighted_coverage
from earlybird.solvers.gap import greedy_selection, prune, solve_gap
from earlybird.tours.candidates import candidate_tours, drone_orders
from tests.conftest import make_scenario, random_scenario


def _brute_force_maximal_windows(s, u, order):
    """All feasible cyclic windows of ``order``, keeping those no other contains."""
    m = len(order)
    feasible = []
    for i in range(m):
        for length in range(1, m + 1):
            targets = [order[(i + k) % m] for k in range(length)]
            if flight_stats(s, u, targets).energy <= s.drones[u].battery:
                feasible.append((i, targets))
    sets = [frozenset(t) for _, t in feasible]
    out, seen = [], set()
    for (i, targets), st_ in zip(feasible, sets, strict=True):
        if any(st_ < other for other in sets) or st_ in seen:
            continue
        seen.add(st_)
        out.append((i, targets))
    return out


def _reference_greedy(s):
    """Algorithm 1, lines 1-8, with Python sets over brute-force maximal windows.

    Ties: lowest drone, then earliest start on the order.
    """
    orders = drone_orders(s)
    chi = [_brute_force_maximal_windows(s, u, orders[u].tolist())
           for u in range(s.num_drones)]
    w = s.round_weights
    r = [1] * s.num_drones
    visited: set[int] = set()
    lists = [[] for _ in range(s.num_drones)]
    while any(ru <= s.rounds for ru in r):
        best = None
        for u in range(s.num_drones):
            if r[u] > s.rounds:
                continue
            for i, p in chi[u]:
                score = w[r[u] - 1] * sum(s.values[t] for t in p if t not in visited)
                key = (score, -u, -i)
                if best is None or key > best[0]:
                    best = (key, u, p)
        if best is None or best[0][0] <= 0:
            break
        _, u, p = best
        lists[u].append(p)
        r[u] += 1
        visited |= set(p)
    return lists


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("weights", ["ac", "tc", (5.0, 2.0, 2.0)])
def test_vectorised_greedy_equals_literal_algorithm_1(seed, weights):
    s = random_scenario(seed, targets=13, drones=2, rounds=3, weights=weights,
                        values=seed % 2 == 1, heterogeneous=seed % 3 == 0)
    cands = candidate_tours(s)
    fast = [[cands.per_drone[u].targets(c).tolist() for c in chosen]
            for u, chosen in enumerate(greedy_selection(s, cands))]
    assert fast == _reference_greedy(s)


@pytest.mark.parametrize("seed", range(8))
def test_pruning_keeps_weighted_coverage_and_never_raises_energy(seed):
    s = random_scenario(seed, targets=16, drones=3, rounds=3)
    cands = candidate_tours(s)
    selected = [[cands.per_drone[u].targets(c).tolist() for c in chosen]
                for u, chosen in enumerate(greedy_selection(s, cands))]
    pruned = prune(s, selected)
    flat = [t for fl in pruned for f in fl for t in f]
    assert len(flat) == len(set(flat))  # each target once
    assert weighted_coverage(s, inspection_rounds(s, pruned)) == weighted_coverage(
        s, inspection_rounds(s, selected))
    for u in range(s.num_drones):
        for before, after in zip(selected[u], pruned[u], strict=True):
            assert set(after) <= set(before)
            assert [t for t in before if t in after] == after  # same visiting order
            assert flight_stats(s, u, after).energy <= flight_stats(s, u, before).energy + 1e-9


def test_overlap_in_the_same_round_goes_to_the_lowest_drone():
    s = make_scenario([(1, 0)], [(0, 0), (2, 0)], rounds=1)
    assert prune(s, [[[0]], [[0]]]) == [[[0]], [[]]]


def test_overlap_across_rounds_stays_in_the_earliest_round():
    s = make_scenario([(1, 0), (2, 0)], [(0, 0), (3, 0)], rounds=2)
    # drone 1 flies t1, t2 in round 2; drone 2 flies t2 in round 1.
    assert prune(s, [[[], [0, 1]], [[1]]]) == [[[], [0]], [[1]]]


def test_two_drones_on_a_line_worked_example():
    # Depots at x = 0 and x = 10, targets at x = 1, 2, 8, 9; battery 5 m.
    # Drone 1 can fly {t1, t2} (0-1-2-0: 4 m); drone 2 {t3, t4} (10-9-8-10: 4 m);
    # neither can fly three targets or the other side. AC, N = 2: round 1
    # covers everything, W = 2 * 4 = 8, AC 8, delay 1 round.
    s = make_scenario([(1, 0), (2, 0), (8, 0), (9, 0)], [(0, 0), (10, 0)], battery=5.0)
    result = solve_gap(s)
    m = result.plan.metrics
    assert m.new_per_round == [4] and m.weighted_coverage == 8 and m.avg_delay_rounds == 1
    assert sorted(result.plan.tours[0][0]) == [0, 1]
    assert sorted(result.plan.tours[1][0]) == [2, 3]


def test_ac_weights_prefer_more_targets_earlier_than_tc():
    # One drone, depot at 0, targets at 1, 2 (one side) and -10 (far side),
    # battery 21: {t1, t2} costs 4 m, {t3} 20 m, {t3, t1} 22 m (too much).
    s = make_scenario([(1, 0), (2, 0), (-10, 0)], [(0, 0)], battery=21.0, rounds=2)
    m = solve_gap(s).plan.metrics
    assert m.new_per_round == [2, 1]
    assert m.accumulative_coverage == 2 * 2 + 1


def test_greedy_stops_when_nothing_is_left_to_gain():
    s = make_scenario([(1, 0)], [(0, 0)], rounds=5)
    assert solve_gap(s).plan.tours == (((0,),),)


def test_custom_zero_weights_stop_the_greedy():
    # w(2) = 0: covering t2 in round 2 is worth nothing, so GaP does not fly it.
    s = make_scenario([(1, 0), (-1, 0)], [(0, 0)], battery=3.0, rounds=2,
                      weights=(1.0, 0.0))
    assert solve_gap(s).plan.metrics.new_per_round == [1]


def test_unreachable_targets_are_reported_not_planned():
    s = make_scenario([(1, 0), (100, 0)], [(0, 0)], battery=10.0)
    plan = solve_gap(s).plan
    assert plan.extras["unreachable"] == ["t2"]
    assert plan.metrics.total_coverage == 1


def test_gap_scales_to_the_paper_default(paper_small):
    result = solve_gap(paper_small)
    assert result.plan.metrics.total_coverage == paper_small.num_targets
    assert np.isclose(result.objective, result.plan.metrics.weighted_coverage)


def _calm_then_storm():
    # Ten targets on a line east of the depot; round 1 calm, round 2 a 6 m/s wind
    # across the line: the battery holds the whole line out and back in calm
    # air, not in the storm (airspeed 10 m/s at 8 over the ground both ways).
    from earlybird.model.scenario import Drone, Scenario, Target
    from earlybird.model.wind import RoundWind, Wind, WindVector

    line = tuple(Target(f"t{k}", (50.0 * k, 0.0)) for k in range(1, 11))
    wind = Wind(by_round=(RoundWind(), RoundWind(WindVector(6.0, 0.0))))
    return Scenario(drones=(Drone("u1", (0.0, 0.0), 1100.0, 8.0),), targets=line,
                    rounds=2, wind=wind)


def test_windows_are_priced_in_the_round_they_are_flown():
    from earlybird.check import check_plan
    from earlybird.solvers import solve

    s = _calm_then_storm()
    storm = flight_stats(s, 0, list(range(10)), round_index=1).worst_energy
    calm = flight_stats(s, 0, list(range(10)), round_index=0).worst_energy
    assert calm <= 1100.0 < storm  # the whole line fits in round 1 only
    for method in ("gap", "opt"):
        result = solve(s, method)
        assert sorted(result.plan.tours[0][0]) == list(range(10)), method  # all in round 1
        assert check_plan(s, result.plan).ok


def test_a_storm_round_no_window_fits_is_skipped_not_the_end():
    from earlybird.model.scenario import Drone, Scenario, Target
    from earlybird.model.wind import RoundWind, Wind, WindVector
    from earlybird.solvers import solve

    # round 1: a wind above the drone's airspeed limit grounds it; rounds 2-3 calm
    line = tuple(Target(f"t{k}", (50.0 * k, 0.0)) for k in range(1, 5))
    wind = Wind(by_round=(RoundWind(WindVector(20.0, 90.0)), RoundWind(), RoundWind()))
    s = Scenario(drones=(Drone("u1", (0.0, 0.0), 1000.0, 8.0, max_airspeed_mps=15.0),),
                 targets=line, rounds=3, wind=wind)
    result = solve(s, "gap")
    assert not result.plan.tours[0][0] and sorted(result.plan.tours[0][1]) == [0, 1, 2, 3]
