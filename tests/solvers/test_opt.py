"""The exact solver against brute force, GaP's guarantee, and the bounds' validity."""

import itertools

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from earlybird.bounds.all_tours import all_tours_bound
from earlybird.check import check_plan
from earlybird.model.generate import generate_scenario
from earlybird.model.metrics import compute_metrics
from earlybird.model.plan import Status
from earlybird.solvers import SOLVERS, solve
from earlybird.solvers.gap import solve_gap
from earlybird.solvers.opt import candidate_flights, candidate_lp_bound, solve_opt
from earlybird.tours.candidates import candidate_tours
from tests.conftest import feasible_flights, make_scenario, random_scenario


def _tiny(seed, targets=6, drones=2, rounds=2, weights="ac", values=False):
    rng = np.random.default_rng(seed)
    xy = [tuple(p) for p in rng.uniform(0, 40, size=(targets, 2))]
    depots = [(10.0 * (k + 1), -5.0) for k in range(drones)]
    battery = [float(rng.uniform(60, 110)) for _ in range(drones)]
    vals = rng.integers(1, 4, size=targets).astype(float).tolist() if values else None
    return make_scenario(xy, depots, battery=battery, rounds=rounds, weights=weights,
                         hover_s=1.0, values=vals)


def _brute_force_over(s, flights):
    """Best W(N) over every choice of (flight or nothing) per drone and round."""
    options = [[None, *range(len(per))] for per in flights]
    slots = [(u, n) for u in range(s.num_drones) for n in range(s.rounds)]
    best = 0.0
    for choice in itertools.product(*[options[u] for u, _ in slots]):
        tours = [[[] for _ in range(s.rounds)] for _ in range(s.num_drones)]
        for (u, n), p in zip(slots, choice, strict=True):
            if p is not None:
                tours[u][n] = list(flights[u][p])
        best = max(best, compute_metrics(s, tours).weighted_coverage)
    return best


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("weights", ["ac", "tc", (3.0, 1.0)])
def test_opt_equals_brute_force_over_the_candidates(seed, weights):
    s = _tiny(seed, targets=6, drones=2, rounds=2, weights=weights, values=seed % 2 == 0)
    flights = candidate_flights(candidate_tours(s))
    result = solve_opt(s)
    assert result.status is Status.OPTIMAL
    assert result.objective == pytest.approx(_brute_force_over(s, flights))
    assert check_plan(s, result.plan).ok


weights_strategy = st.integers(1, 3).flatmap(
    lambda n: st.tuples(
        st.just(n),
        st.one_of(st.sampled_from(["ac", "tc"]),
                  st.lists(st.floats(0, 10, allow_nan=False), min_size=n, max_size=n)
                  .map(lambda w: tuple(sorted(w, reverse=True))))))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), weights_strategy, st.booleans())
@example(1620, (3, "ac"), True)  # HiGHS handed back its warm start after finding better
def test_opt_at_least_gap_at_least_half_opt(seed, rounds_weights, values):
    """Corollary IV.1: OPT >= GaP >= OPT / 2, for AC, TC and any non-increasing weights."""
    rounds, weights = rounds_weights
    s = random_scenario(seed, targets=10, drones=2, rounds=rounds, weights=weights,
                        values=values, heterogeneous=True)
    opt, gap = solve_opt(s), solve_gap(s)
    assert opt.status is Status.OPTIMAL
    assert opt.objective == pytest.approx(opt.bound, abs=1e-6)  # the plan is the optimum
    assert opt.objective >= gap.objective - 1e-9
    assert gap.objective >= opt.objective / 2 - 1e-9
    assert candidate_lp_bound(s) >= opt.objective - 1e-6
    assert opt.bound >= opt.objective - 1e-9


@pytest.mark.parametrize("seed", range(5))
def test_all_tours_bound_holds_against_the_true_optimum_over_all_tours(seed):
    s = _tiny(seed, targets=5, drones=2, rounds=2, values=seed % 2 == 1)
    true_opt = solve_opt(s, flights=feasible_flights(s))
    assert true_opt.status is Status.OPTIMAL
    bound = all_tours_bound(s).value
    assert bound >= true_opt.objective - 1e-9
    for method in SOLVERS:  # and above every plan any solver returns
        assert bound >= solve(s, method).objective - 1e-9
    # over all tours is never worse than over the candidates
    assert true_opt.objective >= solve_opt(s).objective - 1e-9


def test_all_tours_bound_single_target_tour_uses_the_leg_twice():
    # One target 10 m from the depot, its only neighbour 100 m away: the
    # one-target flight costs 20 m; a share of (10 + 100) / 2 would wrongly
    # exclude it with battery 25.
    s = make_scenario([(10, 0), (10, 100)], [(0, 0)], battery=25.0, rounds=1)
    assert all_tours_bound(s).value >= 1.0 - 1e-9


def test_all_tours_bound_is_valid_on_paper_instances(paper_small):
    bound = all_tours_bound(paper_small).value
    for method in SOLVERS:
        limit = {"time_limit": 20} if method == "opt" else {}
        assert bound >= solve(paper_small, method, **limit).objective - 1e-6
    assert bound <= paper_small.num_targets * paper_small.rounds + 1e-9


def test_time_limit_returns_best_plan_with_bound_and_gap():
    s = random_scenario(11, targets=60, drones=3, rounds=6)
    result = solve_opt(s, time_limit=0.3)
    assert result.status in (Status.TIME_LIMIT, Status.OPTIMAL)
    assert check_plan(s, result.plan).ok
    assert result.bound >= result.objective - 1e-9
    assert result.objective >= solve_gap(s).objective - 1e-9  # warm start from GaP
    assert result.gap == pytest.approx(
        (result.bound - result.objective) / result.bound)


def test_zero_weight_rounds_are_dropped_but_plan_is_still_valid():
    s = random_scenario(4, targets=12, drones=2, rounds=3, weights=(2.0, 0.0, 0.0))
    result = solve_opt(s)
    assert result.status is Status.OPTIMAL and check_plan(s, result.plan).ok
    assert all(len(rounds) <= 1 for rounds in result.plan.tours)


def test_a_model_slower_to_load_than_the_time_left_is_not_built(monkeypatch):
    from earlybird.solvers import opt

    monkeypatch.setattr(opt, "BUILD_RATE", 1.0)  # as if loading took hours
    s = random_scenario(3, targets=20)
    result = solve_opt(s, time_limit=5.0)
    assert result.status is Status.TIME_LIMIT
    assert result.plan.extras["model"].startswith("not built: loading")
    assert check_plan(s, result.plan).ok
    gap = solve_gap(s).plan.metrics.weighted_coverage
    assert result.plan.metrics.weighted_coverage >= gap - 1e-9  # the warm start at least
    assert solve_opt(s).status is Status.OPTIMAL  # no limit: built and solved


def test_a_model_far_too_large_is_refused_before_any_order(monkeypatch):
    from earlybird.errors import InputError
    from earlybird.solvers import opt

    s = generate_scenario("paper", seed=1, targets=300)
    monkeypatch.setattr(opt, "ESTIMATE_FROM_TARGETS", 100)
    monkeypatch.setattr(opt, "MAX_NONZEROS", 1000)
    monkeypatch.setattr(opt, "drone_orders", lambda *a, **k: pytest.fail("orders built"))
    with pytest.raises(InputError, match="far more than the 1,000 that fit in memory"):
        opt.solve_opt(s, time_limit=5)
