"""Candidate windows: feasible, inclusion-maximal, and covering every feasible window."""

import numpy as np
import pytest

from earlybird.model.metrics import flight_stats
from earlybird.tours.candidates import (
    ORDER_METHODS,
    candidate_tours,
    drone_orders,
    maximal_subtours,
    window_stats,
)
from tests.conftest import make_scenario, random_scenario


def _fits(s, u, order, i, j):
    return flight_stats(s, u, order[i : j + 1]).energy <= s.drones[u].battery


@pytest.mark.parametrize("seed", range(6))
def test_windows_are_feasible_maximal_and_cover_every_feasible_window(seed):
    s = random_scenario(seed, targets=14, drones=2)
    for u in range(s.num_drones):
        order = drone_orders(s)[u]
        cand = maximal_subtours(s, u, order)
        m = len(order)
        windows = set(zip(cand.start.tolist(), cand.end.tolist(), strict=True))
        for i, j in windows:
            assert _fits(s, u, order, i, j)
            # maximal: one more target at either end no longer fits
            assert j + 1 >= m or not _fits(s, u, order, i, j + 1)
            assert i == 0 or not _fits(s, u, order, i - 1, j)
        for i in range(m):
            for j in range(i, m):
                if _fits(s, u, order, i, j):
                    assert any(a <= i and j <= b for a, b in windows), (i, j)


@pytest.mark.parametrize("seed", range(6))
def test_cyclic_windows_are_feasible_maximal_and_cover_every_cyclic_window(seed):
    s = random_scenario(seed, targets=12, drones=2)
    for u in range(s.num_drones):
        order = drone_orders(s)[u]
        cand = maximal_subtours(s, u, order, cyclic=True)
        m = len(order)
        sets = [frozenset(cand.targets(c).tolist()) for c in range(len(cand))]
        assert len(set(sets)) == len(sets)  # no window twice
        for c in range(len(cand)):
            targets = cand.targets(c).tolist()
            assert flight_stats(s, u, targets).energy <= s.drones[u].battery
            assert not any(sets[c] < other for other in sets)
        for i in range(m):
            for length in range(1, m + 1):
                window = [order[(i + k) % m] for k in range(length)]
                if flight_stats(s, u, window).energy <= s.drones[u].battery:
                    assert any(set(window) <= other for other in sets)


def test_energies_match_the_flight_model():
    s = random_scenario(1, targets=20, drones=3, heterogeneous=True)
    cands = candidate_tours(s)
    for u, cand in enumerate(cands.per_drone):
        for c in range(len(cand)):
            stats = flight_stats(s, u, cand.targets(c))
            assert np.isclose(cand.energy[c], stats.energy)
            assert np.isclose(cand.distance_m[c], stats.distance_m)


def test_unreachable_target_splits_the_order():
    # Depot at 0 on a line; battery 30 (1 per metre): t at x = 5, 10 reachable,
    # x = 20 is not (40 m out and back), so no window contains it.
    s = make_scenario([(5, 0), (10, 0), (20, 0)], [(0, 0)], battery=30.0)
    cand = candidate_tours(s).per_drone[0]
    covered = set(np.concatenate([cand.targets(c) for c in range(len(cand))]).tolist())
    assert covered == {0, 1}


@pytest.mark.parametrize("method", ORDER_METHODS)
def test_each_drone_order_is_a_permutation_of_the_targets(method):
    s = random_scenario(2, targets=15, drones=3)
    for order in drone_orders(s, method):
        assert sorted(order.tolist()) == list(range(15))


def test_window_stats_of_a_single_target_is_out_and_back():
    s = make_scenario([(3, 4)], [(0, 0)], hover_s=2.0)
    dist, hover = window_stats(s, 0, np.array([0]), np.array([0]), np.array([0]))
    assert dist.tolist() == [10.0] and hover.tolist() == [2.0]
