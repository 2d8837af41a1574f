"""Linear programmes for the bounds, on the HiGHS that scipy bundles.

No extra dependency, no banner, no global state: ``scipy.optimize.linprog``
with ``method="highs"``. A bound is only valid at the LP's optimum, so any
other outcome raises.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def maximise(cost: Any, matrix: Any, row_upper: Any, upper: Any,
             time_limit: float | None = None) -> float:
    """max cost.x  s.t.  matrix x <= row_upper,  0 <= x <= upper: the optimal value.
    (:func:`maximise_x` gives the optimal x too.)

    Raises
    ------
    RuntimeError
        When the LP is not solved to optimality (time limit, numerical trouble).
    """
    return maximise_x(cost, matrix, row_upper, upper, time_limit)[0]


def maximise_x(cost: Any, matrix: Any, row_upper: Any, upper: Any,
               time_limit: float | None = None) -> tuple[float, np.ndarray]:
    """:func:`maximise`'s optimal value and an optimal x."""
    from scipy.optimize import linprog

    options: dict[str, Any] = {"presolve": True}
    if time_limit is not None:
        options["time_limit"] = max(float(time_limit), 0.01)
    res = linprog(-np.asarray(cost, dtype=float), A_ub=matrix,
                  b_ub=np.asarray(row_upper, dtype=float),
                  bounds=np.column_stack([np.zeros(len(upper)), np.asarray(upper, dtype=float)]),
                  method="highs", options=options)
    if res.status != 0:
        raise RuntimeError(f"bound LP not solved to optimality: {res.message}")
    return float(-res.fun), np.asarray(res.x)
