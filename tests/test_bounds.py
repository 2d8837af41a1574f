"""Upper bounds: valid (>= every plan, the exact optimum included), 0 when nothing flies."""

import pytest

from earlybird.bounds import all_tours_bound
from earlybird.lp import maximise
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
