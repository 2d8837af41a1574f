"""k-nearest-neighbour lists of points in the plane."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

_DENSE_LIMIT = 4000


def nearest_neighbours(xy: NDArray[np.float64], k: int,
                       matrix: NDArray[np.float64] | None = None
                       ) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Distances and indices of each point's k nearest points, itself first.

    Dense numpy blocks up to 4,000 points (no scipy.spatial import, which
    costs more than the search at that size), a k-d tree beyond. With
    ``matrix`` (n, n), nearest by its lengths (restricted airspace) instead
    of straight lines.
    """
    xy = np.asarray(xy, dtype=float)
    n = len(xy)
    k = min(k, n)
    if matrix is not None:
        return _from_matrix(np.asarray(matrix, dtype=float), k)
    if n > _DENSE_LIMIT:
        from scipy.spatial import cKDTree

        dist, idx = cKDTree(xy).query(xy, k=k)
        return np.asarray(dist).reshape(n, k), np.asarray(idx).reshape(n, k)
    def rows_of(lo: int) -> NDArray[np.float64]:
        block = xy[lo : lo + 512]
        return np.hypot(block[:, None, 0] - xy[None, :, 0], block[:, None, 1] - xy[None, :, 1])

    return _nearest_by_rows(rows_of, n, k)


def _from_matrix(matrix: NDArray[np.float64], k: int
                 ) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    return _nearest_by_rows(lambda lo: matrix[lo : lo + 512].copy(), len(matrix), k)


def _nearest_by_rows(rows_of: Callable[[int], NDArray[np.float64]], n: int, k: int
                     ) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """The k nearest of each point from its distance rows, 512 rows at a time
    (``rows_of(lo)``: a fresh array of rows lo..lo+511)."""
    dist_out = np.empty((n, k))
    idx_out = np.empty((n, k), dtype=np.intp)
    for lo in range(0, n, 512):
        d = rows_of(lo)
        rows = np.arange(len(d))[:, None]
        d[rows[:, 0], np.arange(lo, lo + len(d))] = -1.0  # itself first
        part = np.argpartition(d, k - 1, axis=1)[:, :k] if k < n else np.tile(
            np.arange(n), (len(d), 1))
        # sort the k by distance, ties by index (deterministic)
        order = np.lexsort((part, d[rows, part]), axis=1)
        idx = part[rows, order]
        dist = d[rows, idx]
        dist[:, 0] = 0.0
        dist_out[lo : lo + len(d)] = dist
        idx_out[lo : lo + len(d)] = idx
    return dist_out, idx_out
