"""The warm-up (``python -m earlybird._warm``, run by ``make``) compiles every
kernel variant a plan needs: a plan of a kind it covers adds no compiled
signature to any kernel (one it missed compiles for a minute or more at the
user's first plan, inside its time limit)."""

from __future__ import annotations

from numba.core.registry import CPUDispatcher

from earlybird._warm import warm_kernels
from earlybird.model.generate import generate_scenario
from earlybird.solvers import ils as ils_module
from earlybird.solvers import solve
from earlybird.solvers._ils_kernels import MODULES


def _signatures() -> dict[str, int]:
    return {f"{module.__name__}.{name}": len(obj.signatures)
            for module in MODULES for name, obj in vars(module).items()
            if isinstance(obj, CPUDispatcher)}


def test_a_plan_on_more_stops_than_the_dense_legs_compiles_nothing_new():
    warm_kernels()
    before = _signatures()
    assert sum(before.values()) > 0
    targets = ils_module.DENSE_STRAIGHT_STOPS + 20  # straight legs computed in the kernels
    scenario = generate_scenario("paper", seed=3, targets=targets, rounds=3)
    solve(scenario, "ils", iterations=200)
    after = _signatures()
    grown = {name: (before[name], count) for name, count in after.items()
             if count != before.get(name, 0)}
    assert not grown, f"kernels compiled after the warm-up: {grown}"
