"""HiGHS solves from several threads at once (highspy runs one solve at a
time in a process: ``engines.highs`` module docstring)."""

from __future__ import annotations

import threading

import numpy as np
import scipy.sparse as sp

from earlybird.engines import highs
from earlybird.stopping import Budget


def _knapsacks(seed: int, n: int = 60):
    rng = np.random.default_rng(seed)
    weights = sp.csr_matrix(rng.uniform(1, 10, (3, n)))
    return rng.uniform(1, 10, n), weights, np.full(3, 2.0 * n)


def test_solves_started_from_several_threads_all_finish():
    # (before: "Solver is already running" from the second startSolve, ils's
    # recombinations in two threads)
    outcomes: dict[int, highs.RunOutcome] = {}
    failures: list[BaseException] = []

    def solve(seed: int) -> None:
        try:
            cost, a, upper = _knapsacks(seed)
            h = highs.new_highs(30.0, seed=seed)
            highs.pass_model(h, cost, np.zeros(len(cost)), np.ones(len(cost)), a,
                             np.full(3, -np.inf), upper, np.ones(len(cost), dtype=bool))
            outcomes[seed] = highs.run_until(h, Budget(30.0))
            outcomes[seed].solution = np.asarray(h.getSolution().col_value)
        except BaseException as exc:  # (re-raised below)
            failures.append(exc)

    threads = [threading.Thread(target=solve, args=(seed,)) for seed in range(6)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not failures, failures
    for seed, outcome in outcomes.items():
        cost, a, upper = _knapsacks(seed)
        x = outcome.solution
        assert outcome.finished and np.all(a @ x <= upper + 1e-6) and cost @ x > 0


def test_a_solve_that_cannot_start_in_time_gives_up():
    # another solve holds HiGHS past the budget: no solution, no error
    cost, a, upper = _knapsacks(0)
    h = highs.new_highs()
    highs.pass_model(h, cost, np.zeros(len(cost)), np.ones(len(cost)), a,
                     np.full(3, -np.inf), upper, None)
    other = highs.new_highs()
    other_thread = _hold(other)
    try:
        outcome = highs.run_until(h, Budget(0.05))
        assert not outcome.finished and outcome.solution is None
    finally:
        _release(other, other_thread)


def _hold(h):
    """A solve of ``h`` kept running (its callback waits) until :func:`_release`."""
    gate = threading.Event()
    h._earlybird_gate = gate
    cost, a, upper = _knapsacks(1, n=200)
    highs.pass_model(h, cost, np.zeros(len(cost)), np.ones(len(cost)), a,
                     np.full(3, -np.inf), upper, np.ones(len(cost), dtype=bool))
    h.cbMipInterrupt.subscribe(lambda event: gate.wait(30))
    h.cbSimplexInterrupt.subscribe(lambda event: gate.wait(30))
    return h.startSolve()


def _release(h, thread):
    h._earlybird_gate.set()
    h.wait(30)
