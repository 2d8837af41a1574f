"""Upper bounds: valid (>= every plan, the exact optimum included), 0 when nothing flies."""

import pytest

from earlybird.bounds.all_tours import all_tours_bound
from earlybird.bounds.lp import maximise
from earlybird.solvers import solve
from earlybird.solvers.opt import candidate_lp_bound
from tests.conftest import make_scenario, random_scenario


@pytest.mark.parametrize("seed", range(5))
def test_bounds_are_above_every_plan(seed):
    s = random_scenario(seed, targets=10, drones=2, rounds=3, values=True)
    best = max(solve(s, m).objective for m in ("gap", "ils", "opt"))
    assert all_tours_bound(s).value >= best - 1e-9
    assert candidate_lp_bound(s) >= solve(s, "opt").objective - 1e-9


def test_nothing_reachable_bounds_to_zero():
    s = make_scenario([(100.0, 0.0)], [(0.0, 0.0)], battery=50.0)
    assert all_tours_bound(s).value == 0.0


def test_one_target_one_round_is_exact():
    # One target within reach, AC weights over 2 rounds: W <= w(1) * 1 = 2.
    s = make_scenario([(10.0, 0.0)], [(0.0, 0.0)], battery=100.0, rounds=2)
    assert all_tours_bound(s).value == pytest.approx(2.0, rel=1e-6)


def test_an_lp_stopped_early_is_never_a_bound():
    import numpy as np
    import scipy.sparse as sp

    with pytest.raises(RuntimeError, match="not solved to optimality"):
        maximise(np.ones(2), sp.csr_matrix(np.ones((1, 2))), np.array([-1.0]), np.ones(2))


def test_the_spanning_tree_row_caps_a_round_where_the_shares_do_not():
    """Five tight clusters of three targets (1 m apart, along a radius, from
    40 m out) around the depot: each target's share is 1-1.5 m, so the
    knapsack rows let one 150-unit flight take all 15. But any flight that
    inspects k targets holds a forest of k edges, at least the k lightest
    MST edges (ten of 1 m, then five of 40 m to the depot):
    10 + 3 * 40 = 130 <= 150 < 170, so at most 13."""
    import math

    import numpy as np

    from earlybird.bounds.all_tours import round_capacity
    from earlybird.model.energy import linear_form

    targets = [((40.0 + dr) * math.cos(2 * math.pi * c / 5),
                (40.0 + dr) * math.sin(2 * math.pi * c / 5))
               for c in range(5) for dr in (0.0, 1.0, 2.0)]
    s = make_scenario(targets, [(0.0, 0.0)], battery=150.0, rounds=1, weights="tc")
    a, b = linear_form(s)
    assert round_capacity(s, np.arange(15), [0], a, b) == 13
    bound = all_tours_bound(s).value
    assert bound == pytest.approx(13.0, rel=1e-6)
    assert bound >= solve(s, "opt").objective - 1e-9  # (6: two neighbouring clusters)


@pytest.mark.parametrize("seed", range(6))
def test_round_capacity_is_never_below_what_one_round_can_hold(seed):
    """The most targets any round of any plan inspects (the exhaustive
    optimum of one round under total coverage) never exceeds k_n, with
    heterogeneous batteries and depots, hover time and short batteries."""
    import numpy as np

    from earlybird.bounds.all_tours import round_capacity
    from earlybird.model.energy import linear_form
    from tests.conftest import exhaustive_optimum

    s = random_scenario(seed, targets=8, drones=2, rounds=1, weights="tc",
                        heterogeneous=True)
    a, b = linear_form(s)
    most = exhaustive_optimum(s)
    reach = np.flatnonzero(s.reachable.any(axis=0))
    assert round_capacity(s, reach, [0, 1], a, b) >= most - 1e-9
    assert all_tours_bound(s).value >= most - 1e-9


def test_the_delaunay_edges_hold_a_minimum_spanning_tree():
    """Beyond 1500 points the tree is found over the Delaunay edges (duplicate
    points included): the same weight as over every pair."""
    import numpy as np
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import minimum_spanning_tree

    from earlybird.bounds.all_tours import _tree_edges

    rng = np.random.default_rng(7)
    xy = rng.uniform(0, 1000, (1600, 2))
    xy[1500:] = xy[:100]  # 100 duplicates
    xy[1400:1450, 1] = 500.0  # and some points on a line

    def weight(rows, cols):
        w = np.hypot(*(xy[rows] - xy[cols]).T) + 1e-9
        g = coo_matrix((w, (rows, cols)), shape=(len(xy), len(xy))).tocsr()
        tree = minimum_spanning_tree(g)
        assert tree.nnz == len(xy) - 1  # spanning
        return tree.sum() - 1e-9 * tree.nnz

    rows, cols = _tree_edges(xy)
    assert len(rows) < 20 * len(xy)  # the triangulation, not every pair
    every = np.triu_indices(len(xy), 1)
    assert weight(rows, cols) == pytest.approx(weight(*every), rel=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_missions_in_progress_tighten_the_all_tours_bound_and_it_still_holds(seed):
    """A drone that flies only rounds 2-3 and targets released late: the
    knapsack LP gives that drone no capacity in round 1 and those targets no
    weight before their release, and stays above the exhaustive optimum."""
    from dataclasses import replace

    from tests.conftest import exhaustive_optimum, random_scenario

    s = random_scenario(seed, targets=7, drones=2, rounds=3)
    drones = (replace(s.drones[0], rounds_available=(2, 3)), *s.drones[1:])
    targets = tuple(replace(t, release_round=1 + k % 3) for k, t in enumerate(s.targets))
    late = replace(s, drones=drones, targets=targets)
    best = exhaustive_optimum(late)
    bound = all_tours_bound(late).value
    assert bound >= best - 1e-6
    assert bound < all_tours_bound(s).value - 1e-6  # the windows count


@pytest.mark.parametrize("seed", range(4))
def test_every_dual_point_of_the_all_tours_lp_bounds_it(seed):
    # weak duality: D(mu, rho) >= the LP's optimum for any mu, rho >= 0, and
    # the descent gets within 1 % of it
    import numpy as np

    from earlybird.bounds import all_tours as at
    from earlybird.stopping import Budget

    s = random_scenario(seed, targets=25, drones=3, rounds=4, values=True)
    dual = at._KnapsackDual.of(s)
    exact = at._lp_value(s, dual, Budget())
    rng = np.random.default_rng(seed)
    for _ in range(20):
        mu = rng.exponential(0.01, dual.flying.shape) * rng.integers(0, 2, dual.flying.shape)
        rho = rng.exponential(0.5, len(dual.tree)) * rng.integers(0, 2, len(dual.tree))
        assert dual.value(mu, rho) >= exact - 1e-7
    found = at._dual_descent(dual, Budget())
    assert exact - 1e-7 <= found <= exact * 1.01 + 1e-9


def test_an_all_tours_bound_stopped_at_once_is_still_valid():
    from earlybird.stopping import Budget

    s = random_scenario(3, targets=12, drones=2, rounds=3, values=True)
    best = max(solve(s, m).objective for m in ("gap", "ils", "opt"))
    stopped = all_tours_bound(s, budget=Budget(0.0))
    assert not stopped.converged and stopped.value >= best - 1e-9
    assert stopped.value >= all_tours_bound(s).value - 1e-9


def test_an_lp_too_large_to_solve_gives_the_dual_bound_and_no_tour_lp(monkeypatch):
    from earlybird.bounds import all_tours as at
    from earlybird.bounds import best_bound

    s = random_scenario(5, targets=30, drones=2, rounds=3)
    exact = all_tours_bound(s)
    monkeypatch.setattr(at, "LP_COLUMNS", 10)
    monkeypatch.setattr("earlybird.bounds.route.LABELLING_LIMIT", 5)
    found = best_bound(s, time_limit=5.0)
    assert "tour_lp_bound" not in found.bounds
    assert any("tour LP: not run" in line for line in found.lines)
    assert exact.converged and found.bounds["all_tours_bound"] >= exact.value - 1e-9
