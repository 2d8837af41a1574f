"""HiGHS (highspy) for the exact solver: import, set-up, and a run that stops on time.

HiGHS checks for interrupts only at some points of its work; in presolve or
a long root LP it may not look for minutes. :func:`run_until` therefore
runs the solve in HiGHS's own thread and waits on it in short steps: when
the budget is exhausted (time limit or Ctrl-C) it asks HiGHS to stop, waits
``grace_s`` seconds, and if HiGHS has not stopped, returns what the
callbacks recorded so far (the best solution and the dual bound) and leaves
the solver thread to end with the process.

highspy (1.16) runs one solve at a time in a process: the lock that tells
whether a solve is running belongs to its ``Highs`` class, not to each
instance, so a second ``startSolve`` while another instance solves (in
another thread, or one left running) raises "Solver is already running",
and ``wait`` answers for whichever solve holds the lock. :func:`_start`
therefore starts a solve only when no other is running, waiting for it
within the caller's budget (ils recombines in several threads).
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from earlybird.stopping import Budget


def import_highspy() -> Any:
    """The ``highspy`` module, or an ImportError that says how to install it."""
    try:
        import highspy
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the exact solver needs HiGHS: pip install highspy==1.16.0 (a dependency of "
            "earlybird: reinstall it)"
        ) from exc
    return highspy


_BANNER_SHOWN = [False]


def _first_highs(highspy: Any) -> Any:
    """The process's first HiGHS instance, with its banner (two lines that
    HiGHS's C++ side writes to file descriptor 1 when the first instance is
    made, whatever the options) sent to /dev/null: ``bound --json`` keeps
    its stdout to the JSON, and ``plan -a opt`` prints its report alone."""
    import os
    import sys

    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):  # no file descriptor 1: nothing to protect
        return highspy.Highs()
    try:
        with open(os.devnull, "wb") as sink:
            os.dup2(sink.fileno(), 1)
            try:
                return highspy.Highs()
            finally:
                os.dup2(saved, 1)
    finally:
        os.close(saved)


def new_highs(time_limit: float | None = None, quiet: bool = True, seed: int = 0) -> Any:
    """A HiGHS instance, single-threaded and seeded; silent unless ``quiet`` is False
    (quiet, the first one's banner goes too: :func:`_first_highs`)."""
    highspy = import_highspy()
    if quiet and not _BANNER_SHOWN[0]:
        h = _first_highs(highspy)
    else:
        h = highspy.Highs()
    _BANNER_SHOWN[0] = True
    h.setOptionValue("output_flag", not quiet)
    h.setOptionValue("random_seed", int(seed) % 2_147_483_647)
    h.setOptionValue("threads", 1)  # deterministic: same seed, same plan
    if time_limit is not None:
        h.setOptionValue("time_limit", max(float(time_limit), 0.01))
    return h


LOAD_CHUNK_NONZEROS = 2_000_000
"""Rows are loaded in pieces of about this many nonzeros when the load may
be stopped (:func:`pass_model`'s ``stop``)."""


def pass_model(h: Any, cost: Any, lower: Any, upper: Any, matrix: Any, row_lower: Any,
               row_upper: Any, integer: Any | None, maximise: bool = True,
               stop: Any = None) -> bool:
    """Load ``max cost.x : row_lower <= matrix x <= row_upper, lower <= x <= upper``.

    ``stop`` (a function returning True to give up, for example a budget's
    ``exhausted``): the columns first, then the rows in pieces of
    :data:`LOAD_CHUNK_NONZEROS`, asking ``stop`` between pieces, since one
    ``passModel`` call of a huge model cannot be interrupted (Ctrl-C would
    wait for it). Returns whether the whole model was loaded.
    """
    import numpy as np

    highspy = import_highspy()
    chunked = stop is not None and matrix.nnz > LOAD_CHUNK_NONZEROS
    csc = (matrix[:0] if chunked else matrix).tocsc()
    csc.sort_indices()
    lp = highspy.HighsLp()
    lp.num_col_ = csc.shape[1]
    lp.num_row_ = csc.shape[0]
    lp.col_cost_ = np.asarray(cost, dtype=float)
    lp.col_lower_ = np.asarray(lower, dtype=float)
    lp.col_upper_ = np.asarray(upper, dtype=float)
    lp.row_lower_ = np.asarray(row_lower, dtype=float)[: csc.shape[0]]
    lp.row_upper_ = np.asarray(row_upper, dtype=float)[: csc.shape[0]]
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.num_col_ = csc.shape[1]
    lp.a_matrix_.num_row_ = csc.shape[0]
    lp.a_matrix_.start_ = csc.indptr.astype(np.int32)
    lp.a_matrix_.index_ = csc.indices.astype(np.int32)
    lp.a_matrix_.value_ = csc.data.astype(float)
    lp.sense_ = highspy.ObjSense.kMaximize if maximise else highspy.ObjSense.kMinimize
    if integer is not None:
        kinds = [highspy.HighsVarType.kContinuous, highspy.HighsVarType.kInteger]
        lp.integrality_ = [kinds[int(flag)] for flag in integer]
    h.passModel(lp)
    if not chunked:
        return True
    csr = matrix.tocsr()
    csr.sort_indices()
    lo_all, hi_all = np.asarray(row_lower, dtype=float), np.asarray(row_upper, dtype=float)
    row, rows = 0, csr.shape[0]
    while row < rows:
        if stop():
            return False
        end = int(np.searchsorted(csr.indptr, csr.indptr[row] + LOAD_CHUNK_NONZEROS,
                                  side="right")) - 1
        end = min(rows, max(end, row + 1))
        first, last = csr.indptr[row], csr.indptr[end]
        h.addRows(end - row, lo_all[row:end], hi_all[row:end], int(last - first),
                  (csr.indptr[row:end] - first).astype(np.int32),
                  csr.indices[first:last].astype(np.int32), csr.data[first:last].astype(float))
        row = end
    return True


_ABANDONED: list[Any] = []
"""Solvers left running by :func:`run_until` (kept alive until the process ends)."""


def abandoned() -> bool:
    """Whether a HiGHS solve was left running (the caller should exit promptly)."""
    return bool(_ABANDONED)


@dataclass
class RunOutcome:
    """How a HiGHS run ended."""

    finished: bool
    """HiGHS returned (its model status and solution are then readable)."""
    solution: np.ndarray | None
    """The best MIP solution the callbacks saw (None: none yet)."""
    dual_bound: float
    """The last MIP dual bound the callbacks saw (NaN: none yet)."""


_STARTING = threading.Lock()
"""Held while a solve starts (module docstring): no two start at once."""


def _start(h: Any, budget: Budget | None, poll_s: float = 0.01) -> Any:
    """``h.startSolve()`` once no other HiGHS solve runs in this process (its
    thread), or None when ``budget`` is exhausted (or, without one, Ctrl-C
    comes) first."""
    from earlybird.stopping import interrupted

    while True:
        with _STARTING:
            if not h.is_solver_running():  # (the class's lock: any instance's solve)
                return h.startSolve()
        if budget.exhausted() if budget is not None else interrupted():
            return None
        time.sleep(poll_s)


def run_interruptible(h: Any, grace_s: float = 1.0, poll_s: float = 0.05) -> bool:
    """``h.run()`` that Ctrl-C (the :mod:`earlybird.stopping` flag) cancels
    within ``poll_s``; for the LPs of the bounds, whose time limit HiGHS
    keeps itself. Returns whether HiGHS returned (a solver that would not
    stop is left running and kept alive until the process ends)."""
    from earlybird.stopping import interrupted

    thread = _start(h, None)
    if thread is None:
        return False
    try:
        while True:
            done, _ = h.wait(poll_s)
            if done:
                return True
            if interrupted():
                h.cancelSolve()
                done, _ = h.wait(grace_s)
                if not done:
                    _ABANDONED.append((h, thread))
                return bool(done)
    except BaseException:  # a second Ctrl-C: leave HiGHS, keep it alive until exit
        h.cancelSolve()
        _ABANDONED.append((h, thread))
        raise


def run_until(h: Any, budget: Budget, grace_s: float = 1.0, poll_s: float = 0.05
              ) -> RunOutcome:
    """Solve with HiGHS until it finishes or ``budget`` is exhausted (module docstring)."""
    seen: dict[str, Any] = {"solution": None, "dual": math.nan, "stop": False}

    def improving(event: Any) -> None:
        seen["solution"] = np.array(event.data_out.mip_solution, dtype=float, copy=True)

    def progress(event: Any) -> None:
        bound = float(event.data_out.mip_dual_bound)
        if math.isfinite(bound):
            seen["dual"] = bound
        if seen["stop"]:
            event.interrupt()

    def stopper(event: Any) -> None:
        if seen["stop"]:
            event.interrupt()

    h.cbMipImprovingSolution.subscribe(improving)
    h.cbMipInterrupt.subscribe(progress)
    h.cbSimplexInterrupt.subscribe(stopper)
    h.cbIpmInterrupt.subscribe(stopper)
    thread = _start(h, budget)
    if thread is None:  # another solve ran to the end of the budget
        return RunOutcome(False, None, math.nan)
    try:
        while True:
            done, _ = h.wait(poll_s)
            if done:
                return RunOutcome(True, seen["solution"], seen["dual"])
            if budget.exhausted():
                seen["stop"] = True
                h.cancelSolve()
                done, _ = h.wait(grace_s)
                if done:
                    return RunOutcome(True, seen["solution"], seen["dual"])
                _ABANDONED.append((h, thread))
                return RunOutcome(False, seen["solution"], seen["dual"])
    except BaseException:  # a second Ctrl-C: leave HiGHS, keep it alive until exit
        seen["stop"] = True
        h.cancelSolve()
        _ABANDONED.append((h, thread))
        raise
