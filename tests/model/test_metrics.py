"""Metrics as formats.md defines them, and the identities of Sec. II."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from earlybird.model.metrics import compute_metrics, flight_stats, inspection_rounds
from tests.conftest import make_scenario


def test_hand_computed_metrics_with_recharge():
    # Depot at (0,0), speed 2 m/s, hover 1 s, recharge 10 s, N = 3.
    # Round 1: t1 at (4,0) then t2 at (4,3): legs 4, 3, 5 = 12 m -> 6 s + 2 s.
    #   t1 reached at 2 s; t2 at 2 + 1 (hover) + 1.5 = 4.5 s; flight ends at 8 s.
    # Round 2: empty (takes no time). Round 3: t3 at (0,6): 12 m -> 6 s + 1 s;
    #   starts at 8 + 10 = 18 s, t3 reached at 21 s. t4 never inspected.
    s = make_scenario([(4, 0), (4, 3), (0, 6), (50, 50)], [(0, 0)], battery=1000,
                      rounds=3, hover_s=1.0, speed_mps=2.0, recharge_s=10.0)
    m = compute_metrics(s, [[[0, 1], [], [2]]])
    assert m.new_per_round == [2, 0, 1]
    assert m.total_coverage == 3 and m.completion_round == 3
    assert m.accumulative_coverage == 3 * 2 + 1 * 1
    assert m.weighted_coverage == 3 * 2 + 1 * 1  # "ac" weights, unit values
    assert math.isclose(m.avg_delay_rounds, (1 + 1 + 3 + 4) / 4)
    assert math.isclose(m.avg_delay_s, (2 + 4.5 + 21) / 3)
    assert math.isclose(m.energy_total, 12 + 2 + 12 + 1)
    assert math.isclose(m.flight_time_s, 8 + 7)


def test_empty_plan_has_zero_coverage_and_all_delays_n_plus_one():
    s = make_scenario([(1, 1), (2, 2)], [(0, 0)], rounds=4)
    m = compute_metrics(s, [[]])
    assert m.new_per_round == [] and m.completion_round == 0
    assert m.avg_delay_rounds == 5 and m.avg_delay_s == 0 and m.weighted_coverage == 0


def test_flight_arrival_times_include_earlier_hovers():
    s = make_scenario([(3, 4), (3, 0)], [(0, 0)], hover_s=2.0, speed_mps=1.0)
    stats = flight_stats(s, 0, [0, 1])
    np.testing.assert_allclose(stats.arrival_s, [5.0, 5.0 + 2.0 + 4.0])
    assert math.isclose(stats.duration_s, 12 + 4)


plans = st.integers(min_value=1, max_value=6).flatmap(
    lambda n_rounds: st.tuples(
        st.just(n_rounds),
        st.lists(st.integers(min_value=1, max_value=n_rounds), min_size=1, max_size=25),
        st.integers(min_value=1, max_value=3),
    )
)


@settings(max_examples=60, deadline=None)
@given(plans)
def test_theorem_II_1_and_observation_II_1(case):
    """Under full coverage A(N) = |Psi| (N + 1 - D(N)), and A(N) = sum_k Delta(k)."""
    n_rounds, rounds_of, n_drones = case
    n = len(rounds_of)
    s = make_scenario([(float(i), 1.0) for i in range(n)],
                      [(0.0, 0.0)] * n_drones, battery=1e9, rounds=n_rounds)
    tours = [[[] for _ in range(n_rounds)] for _ in range(n_drones)]
    for i, k in enumerate(rounds_of):
        tours[i % n_drones][k - 1].append(i)
    m = compute_metrics(s, tours)
    assert m.total_coverage == n
    assert math.isclose(m.accumulative_coverage, n * (n_rounds + 1 - m.avg_delay_rounds))
    cumulative = np.cumsum(np.bincount(np.array(rounds_of) - 1, minlength=n_rounds))
    assert m.accumulative_coverage == int(cumulative.sum())  # A(N) = sum_k Delta(k)
    assert m.weighted_coverage == m.accumulative_coverage  # Obs. II.1 with unit values


def test_first_round_counts_when_a_target_is_visited_twice():
    s = make_scenario([(1, 0), (2, 0)], [(0, 0), (0, 1)], rounds=3)
    tau = inspection_rounds(s, [[[0], [], [1]], [[1]]])
    assert tau.tolist() == [1, 1]
