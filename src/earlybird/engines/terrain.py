"""Compiled terrain kernels: the variation of every leg at once.

The *variation* of a straight piece is the metres climbed plus the metres
descended along it, sampled as ``formats.md`` says (n + 1 evenly spaced
points, n = ceil(L / (cell_m / 2))): the same in both directions. The
solvers plan from the (S, S) matrix of it (:func:`variation_matrix`); the
metrics and the checker never read it (they sample each flight's pieces
themselves, :meth:`earlybird.model.terrain.Terrain.climb`).

The kernels are serial on purpose: a parallel kernel starts numba's
threading layer, whose idle workers then slowed the search that follows (the
serial ils kernels) by half on a 2-core machine (the example's plan took
5.9 s instead of 3.5 s), for a matrix that takes 0.4 s to compute serially.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from earlybird.engines.numba_cache import seed_user_cache
from earlybird.stopping import check_stop

seed_user_cache(__file__)


@njit(cache=True, fastmath=False)
def _variation(px: float, py: float, qx: float, qy: float, ox: float, oy: float,
               cell: float, h: NDArray[np.float64]) -> float:
    dx, dy = qx - px, qy - py
    n = int(math.ceil(math.hypot(dx, dy) / (cell / 2)))
    if n == 0:
        return 0.0
    rows, cols = h.shape
    # in grid units: sample i at (fx0 + i sx, fy0 + i sy)
    fx0, fy0 = (px - ox) / cell, (py - oy) / cell
    sx, sy = dx / cell / n, dy / cell / n
    last = 0.0
    total = 0.0
    for i in range(n + 1):
        fx = fx0 + i * sx
        fy = fy0 + i * sy
        if not (fx >= 0.0 and fx <= cols - 1 and fy >= 0.0 and fy <= rows - 1):
            return math.nan
        j = min(int(fx), cols - 2)
        k = min(int(fy), rows - 2)
        tx = fx - j
        ty = fy - k
        a = h[k, j] + (h[k, j + 1] - h[k, j]) * tx
        b = h[k + 1, j] + (h[k + 1, j + 1] - h[k + 1, j]) * tx
        now = a + (b - a) * ty
        if i:
            total += abs(now - last)
        last = now
    return total  # NaN when some sample has no ground


@njit(cache=True)
def _rows(points: NDArray[np.float64], lo: int, hi: int, ox: float, oy: float, cell: float,
          h: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    s = len(points)
    for a in range(lo, hi):
        for b in range(a + 1, s):
            out[a - lo, b] = _variation(points[a, 0], points[a, 1], points[b, 0],
                                        points[b, 1], ox, oy, cell, h)


@njit(cache=True)
def _pieces(p: NDArray[np.float64], q: NDArray[np.float64], ox: float, oy: float,
            cell: float, h: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    for k in range(len(p)):
        out[k] = _variation(p[k, 0], p[k, 1], q[k, 0], q[k, 1], ox, oy, cell, h)


def piece_variations(terrain: Any, p: NDArray[np.float64], q: NDArray[np.float64]
                     ) -> NDArray[np.float64]:
    """Variations of the straight pieces p[k] -> q[k] ((K, 2) each); inf
    where the ground is unknown."""
    p = np.ascontiguousarray(p, dtype=float).reshape(-1, 2)
    q = np.ascontiguousarray(q, dtype=float).reshape(-1, 2)
    out = np.empty(len(p))
    ox, oy = terrain.origin
    _pieces(p, q, ox, oy, terrain.cell_m, terrain.heights, out)
    return np.where(np.isnan(out), np.inf, out)


def variation_matrix(terrain: Any, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """(S, S) variations of the straight legs between every two points,
    symmetric; inf where a leg passes where the ground is unknown. Ctrl-C
    and a time limit stop it between blocks of rows."""
    points = np.ascontiguousarray(points, dtype=float)
    s = len(points)
    out = np.zeros((s, s))
    ox, oy = terrain.origin
    heights = np.ascontiguousarray(terrain.heights)
    # blocks of about the same number of legs (rows shorten down the triangle)
    done, total = 0, s * (s - 1) / 2
    lo = 0
    while lo < s:
        check_stop("computing the climbs over the terrain", done / max(total, 1.0))
        hi, legs = lo, 0
        while hi < s and legs < 2_000_000:
            legs += s - hi - 1
            hi += 1
        block = np.zeros((hi - lo, s))
        _rows(points, lo, hi, ox, oy, terrain.cell_m, heights, block)
        out[lo:hi] = block
        done += legs
        lo = hi
    upper = np.triu(out, 1)
    out = upper + upper.T
    out[np.isnan(out)] = np.inf
    return out
