"""The flight pool of ils and its recombination by integer programming."""

import itertools

import numpy as np
import pytest

from earlybird.check import check_plan
from earlybird.model.energy import linear_form
from earlybird.model.metrics import compute_metrics, flight_stats
from earlybird.model.plan import Plan, Status
from earlybird.solvers._pool import FlightPool
from earlybird.solvers.ils import solve_ils
from tests.conftest import make_scenario, random_scenario


def _state(scenario, tours, n_rounds):
    """Route arrays (nodes, length, metres, hover) of a plan, as the search holds them."""
    n_routes = scenario.num_drones * n_rounds
    nodes = np.zeros((n_routes, scenario.num_targets + 1), dtype=np.int64)
    length = np.zeros(n_routes, dtype=np.int64)
    rdist, rhover = np.zeros(n_routes), np.zeros(n_routes)
    for u, rounds in enumerate(tours):
        for k, flight in enumerate(rounds):
            r = u * n_rounds + k
            nodes[r, : len(flight)] = flight
            length[r] = len(flight)
            stats = flight_stats(scenario, u, flight)
            rdist[r], rhover[r] = stats.distance_m, stats.hover_s
    return nodes, length, rdist, rhover


def _recombine(scenario, plans, n_rounds):
    pool = FlightPool(scenario, n_rounds)
    for tours in plans:
        pool.add(*_state(scenario, tours, n_rounds))
    a, b = linear_form(scenario)
    return pool.recombine(scenario, scenario.values.astype(float),
                          scenario.round_weights[:n_rounds].astype(float), a, b)


def test_recombination_joins_overlapping_flights_of_different_plans():
    # Each plan flies one side and the top; the best plan flies both sides, the
    # top once (dropped from the later flight), which no disjoint choice reaches.
    xy = [(10, 0), (20, 0), (-10, 0), (-20, 0), (0, 15)]
    s = make_scenario(xy, [(0, 0), (0, 0)], battery=62.0, rounds=1, weights="tc",
                      values=[3, 3, 2, 2, 1])
    right, left = [[[0, 1, 4]], [[]]], [[[]], [[2, 3, 4]]]
    tours = _recombine(s, [right, left], 1)
    assert check_plan(s, _plan(s, tours)).ok
    assert compute_metrics(s, tours).weighted_coverage == 11.0
    assert sorted(len(f) for rounds in tours for f in rounds) == [2, 3]


def _plan(scenario, tours):
    return Plan.from_tours(scenario, tours, "pool")


@pytest.mark.parametrize("seed", range(4))
def test_recombination_is_optimal_over_the_pool(seed):
    # Small random pools, two drones with different batteries and depots, two
    # rounds with AC weights: the integer programme finds the brute-force best.
    rng = np.random.default_rng(seed)
    xy = [tuple(p) for p in rng.uniform(0, 60, size=(7, 2))]
    s = make_scenario(xy, [(0.0, 0.0), (60.0, 0.0)], battery=[110.0, 150.0], rounds=2,
                      values=rng.integers(1, 5, size=7).astype(float).tolist(), hover_s=1.0)
    plans, flights = [], []
    for _ in range(3):
        tours = [[[], []], [[], []]]
        for u, k in itertools.product(range(2), range(2)):
            flight = [int(t) for t in rng.permutation(7)[: rng.integers(1, 4)]]
            if flight_stats(s, u, flight).energy <= s.drones[u].battery:
                tours[u][k] = flight
                flights.append((u, flight))
        plans.append(tours)
    tours = _recombine(s, plans, 2)
    assert tours is not None and check_plan(s, _plan(s, tours)).ok
    # the depots differ, so each drone may fly its own flights only, in any round
    assert flights
    got = compute_metrics(s, tours).weighted_coverage
    assert got == pytest.approx(_brute_force(s, flights, 2))
    assert got >= max(compute_metrics(s, p).weighted_coverage for p in plans) - 1e-9


def _brute_force(scenario, flights, n_rounds):
    """Best W(N) over every choice of one pooled flight (or none) per drone and round."""
    slots = [(u, k) for u in range(scenario.num_drones) for k in range(n_rounds)]
    options = [[None] + [f for v, f in flights if v == u] for u, _ in slots]
    best = 0.0
    for pick in itertools.product(*options):
        tours = [[[] for _ in range(n_rounds)] for _ in range(scenario.num_drones)]
        for (u, k), f in zip(slots, pick, strict=True):
            if f is not None:
                tours[u][k] = list(f)
        seen: set[int] = set()
        for k in range(n_rounds):
            for u in range(scenario.num_drones):
                tours[u][k] = [t for t in tours[u][k] if t not in seen]
                seen.update(tours[u][k])
        best = max(best, compute_metrics(scenario, tours).weighted_coverage)
    return best


def test_recombination_never_lowers_ils_on_one_round():
    # The pool only adds a final step: same search, same seed, at least as good.
    s = random_scenario(5, targets=50, drones=3, rounds=1, weights="tc", values=True)
    plain = solve_ils(s, seed=2, iterations=1500, restarts=3, recombine=False)
    pooled = solve_ils(s, seed=2, iterations=1500, restarts=3, recombine=True)
    assert check_plan(s, pooled.plan).ok
    assert pooled.objective >= plain.objective - 1e-9
    assert "recombine" in pooled.plan.runtime_s


def test_recombined_plans_are_reproducible():
    s = random_scenario(8, targets=40, drones=2, rounds=1, weights="tc", values=True)
    a = solve_ils(s, seed=4, iterations=1000, restarts=2)
    b = solve_ils(s, seed=4, iterations=1000, restarts=2)
    assert "recombine" in a.plan.runtime_s
    assert a.plan.tours == b.plan.tours


def test_time_limit_holds_with_recombination():
    # The limit cuts the search: the plan is the best so far and the pool is
    # not solved after the limit.
    s = random_scenario(9, targets=80, drones=3, rounds=1, weights="tc", values=True)
    result = solve_ils(s, iterations=10**7, restarts=4, time_limit=0.5)
    assert result.status is Status.TIME_LIMIT
    assert "recombine" not in result.plan.runtime_s
    assert check_plan(s, result.plan).ok


def test_highs_is_asked_to_stop_its_grace_before_the_deadline(monkeypatch):
    # HiGHS may take GRACE_S to stop once asked: asked that long before the
    # recombination's deadline (here on a map of GRACE_TARGETS), it is done (or
    # left) by the deadline.
    import earlybird.engines.highs as highs
    import earlybird.solvers._pool as pool_module
    from earlybird.solvers._pool import GRACE_S

    monkeypatch.setattr(pool_module, "GRACE_TARGETS", 30)

    real, asked = highs.run_until, []

    def spy(h, budget, grace_s=1.0, **kwargs):
        asked.append((budget.left(), grace_s))
        return real(h, budget, grace_s=grace_s, **kwargs)

    monkeypatch.setattr(highs, "run_until", spy)
    s = random_scenario(3, targets=30, drones=2, rounds=1, weights="tc", values=True)
    plans = [solve_ils(s, iterations=2000, seed=seed).plan.tours for seed in range(3)]
    pool = FlightPool(s, 1)
    for tours in plans:
        pool.add(*_state(s, tours, 1))
    a, b = linear_form(s)
    for limit in (0.1, 0.6):
        tours = pool.recombine(s, s.values.astype(float), s.round_weights[:1].astype(float),
                               a, b, time_limit=limit)
        left, grace = asked[-1]
        assert grace == GRACE_S and left <= max(0.0, limit - GRACE_S) + 1e-9
        assert tours is None or check_plan(s, _plan(s, tours)).ok


def _undominated_by_brute_force(sets):
    return [not any(a < b for b in sets) for a in sets]


@pytest.mark.parametrize("seed", range(3))
def test_flights_inside_other_flights_are_found(seed):
    from earlybird.solvers._pool import _undominated

    rng = np.random.default_rng(seed)
    base = [frozenset(rng.choice(30, size=rng.integers(1, 12), replace=False).tolist())
            for _ in range(40)]
    halves = [frozenset(sorted(s)[: len(s) // 2]) for s in base[:15] if len(s) > 1]
    sets = list(dict.fromkeys(base + halves))  # distinct, as the pool keeps them
    assert _undominated(sets).tolist() == _undominated_by_brute_force(sets)
    assert not _undominated(sets).all()  # the halves are inside their flights
    # beyond its work limit, everything is kept (never a wrong drop)
    assert _undominated(sets, work=1.0).all()


def test_a_cut_recombination_hands_back_at_least_its_start():
    # A pool too large to solve in a millisecond: the start (the search's best
    # plan) comes back, or better; without it HiGHS had no plan to hand back.
    s = random_scenario(12, targets=80, drones=3, rounds=1, weights="tc", values=True)
    result = solve_ils(s, seed=1, iterations=4000, restarts=3, recombine=False)
    pool = FlightPool(s, 1)
    best = result.plan.tours
    pool.add(*_state(s, best, 1))
    rng = np.random.default_rng(0)
    for _ in range(300):  # many random flights besides the best plan's
        flights = [[int(t) for t in rng.permutation(80)[: rng.integers(1, 6)]] for _ in range(3)]
        pool.add(*_state(s, [[f if flight_stats(s, u, f).energy <= s.drones[u].battery else []]
                             for u, f in enumerate(flights)], 1))
    a, b = linear_form(s)
    got = pool.recombine(s, s.values.astype(float), s.round_weights[:1].astype(float), a, b,
                         time_limit=0.0, start=best)
    assert got is not None and check_plan(s, _plan(s, got)).ok
    assert compute_metrics(s, got).weighted_coverage >= result.objective - 1e-9
