"""k-nearest-neighbour lists of points in the plane."""

from __future__ import annotations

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
    dist_out = np.empty((n, k))
    idx_out = np.empty((n, k), dtype=np.intp)
    for lo in range(0, n, 512):
        block = xy[lo : lo + 512]
        d = np.hypot(block[:, None, 0] - xy[None, :, 0], block[:, None, 1] - xy[None, :, 1])
        d[np.arange(len(block)), np.arange(lo, lo + len(block))] = -1.0  # itself first
        part = np.argpartition(d, k - 1, axis=1)[:, :k] if k < n else np.tile(
            np.arange(n), (len(block), 1))
        rows = np.arange(len(block))[:, None]
        # sort the k by distance, ties by index (deterministic)
        order = np.lexsort((part, d[rows, part]), axis=1)
        idx = part[rows, order]
        dist = d[rows, idx]
        dist[:, 0] = 0.0
        dist_out[lo : lo + len(block)] = dist
        idx_out[lo : lo + len(block)] = idx
    return dist_out, idx_out


def _from_matrix(matrix: NDArray[np.float64], k: int
                 ) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    n = len(matrix)
    dist_out = np.empty((n, k))
    idx_out = np.empty((n, k), dtype=np.intp)
    for lo in range(0, n, 512):
        d = matrix[lo : lo + 512].copy()
        rows = np.arange(len(d))[:, None]
        d[rows[:, 0], np.arange(lo, lo + len(d))] = -1.0  # itself first
        part = np.argpartition(d, k - 1, axis=1)[:, :k] if k < n else np.tile(
            np.arange(n), (len(d), 1))
        order = np.lexsort((part, d[rows, part]), axis=1)
        idx = part[rows, order]
        dist = d[rows, idx]
        dist[:, 0] = 0.0
        dist_out[lo : lo + len(d)] = dist
        idx_out[lo : lo + len(d)] = idx
    return dist_out, idx_out
