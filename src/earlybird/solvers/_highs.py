"""Lazy import of HiGHS (the ``opt`` extra)."""

from __future__ import annotations

from typing import Any


def import_highspy() -> Any:
    try:
        import highspy
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the exact solver and the bounds need HiGHS: pip install 'earlybird[opt]' "
            "(highspy==1.16.0)"
        ) from exc
    return highspy


_BANNER_SHOWN = [False]


def new_highs(time_limit: float | None = None, quiet: bool = True, seed: int = 0) -> Any:
    """A HiGHS instance, single-threaded and seeded; silent unless ``quiet`` is False."""
    highspy = import_highspy()
    if quiet and not _BANNER_SHOWN[0]:
        h = _without_stdout(highspy.Highs)  # the first instance prints a banner
    else:
        h = highspy.Highs()
    _BANNER_SHOWN[0] = True
    h.setOptionValue("output_flag", not quiet)
    h.setOptionValue("random_seed", int(seed) % 2_147_483_647)
    h.setOptionValue("threads", 1)  # deterministic: same seed, same plan
    if time_limit is not None:
        h.setOptionValue("time_limit", max(float(time_limit), 0.01))
    return h


def pass_model(h: Any, cost: Any, lower: Any, upper: Any, matrix: Any, row_lower: Any,
               row_upper: Any, integer: Any | None, maximise: bool = True) -> None:
    """Load ``max cost.x : row_lower <= matrix x <= row_upper, lower <= x <= upper``."""
    import numpy as np

    highspy = import_highspy()
    csc = matrix.tocsc()
    csc.sort_indices()
    lp = highspy.HighsLp()
    lp.num_col_ = csc.shape[1]
    lp.num_row_ = csc.shape[0]
    lp.col_cost_ = np.asarray(cost, dtype=float)
    lp.col_lower_ = np.asarray(lower, dtype=float)
    lp.col_upper_ = np.asarray(upper, dtype=float)
    lp.row_lower_ = np.asarray(row_lower, dtype=float)
    lp.row_upper_ = np.asarray(row_upper, dtype=float)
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


def _without_stdout(make: Any) -> Any:
    import os
    import sys

    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no file descriptor 1 (embedded use): let it print
        return make()
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            return make()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
