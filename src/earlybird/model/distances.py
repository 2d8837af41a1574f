"""Leg lengths: the one place earlybird asks how far apart two stops are.

The stops of a scenario are numbered as nodes: targets ``0 .. |Psi| - 1``,
then depots (drone u's depot is node ``|Psi| + u``). :attr:`Scenario.legs`
is one of:

:class:`StraightLegs`
    Straight lines (the paper's model, and the fast path): lengths computed
    when asked, O(1) memory.
:class:`AirspaceLegs`
    With restricted airspace (``no_fly``, ``boundary``): the length of the
    shortest path between two stops that never enters a zone's interior and
    never leaves the boundary (``formats.md``). Shortest paths among polygonal
    obstacles bend only at obstacle vertices, and only at those where the
    free space is reflex (a zone's convex corners, the boundary's concave
    ones); so the lengths come from a visibility graph over those vertices
    (Lozano-Perez and Wesley, CACM 22(10), 1979). Every pair of stops is
    computed once, when first asked: O(S^2) memory for S stops.
:class:`CornerLegs`
    The same lengths on a large map (beyond :data:`MAX_AIRSPACE_STOPS`
    stops, or in wind beyond the dense wind matrices): no (S, S) matrix.
    Each stop keeps its lengths to the k corners (straight to those it sees,
    shortest to all) and its clear radius (how far it is from every zone);
    a leg is straight when shorter than either end's radius or when its
    segment crosses no zone edge, else it bends at corners. O(S k) memory.

Solvers, metrics, bounds and the checker ask :meth:`Legs.between`,
:meth:`Legs.rows` or :meth:`Legs.along`; exports and pictures ask
:meth:`Legs.path` for the corner points a leg bends at.
"""

from __future__ import annotations

import time
import weakref
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import InputError
from earlybird.model.airspace import Airspace, shapely_module
from earlybird.stopping import check_stop

MAX_AIRSPACE_STOPS = 12_000
"""Most stops (targets and depots) whose legs around zones are kept in one
matrix (:class:`AirspaceLegs`: 1.2 GB at this size); beyond, they are
computed when asked (:class:`CornerLegs`)."""
MAX_CORNER_ROWS = MAX_AIRSPACE_STOPS ** 2
"""Most legs :meth:`CornerLegs.rows` computes at once (a method that needs
every leg of a large map is refused in one line instead)."""
MAX_CORNER_BYTES = 4 * 2**30
"""Most memory :class:`CornerLegs` may keep for the stops' lengths to the
corners (2 x 8 bytes per stop and corner)."""

_CHUNK = 100_000  # lines per shapely call
_EDGE_RUN = 16  # ring edges per bounding box in the crossing test


class Legs:
    """Straight-line leg lengths (see the module docstring for the numbering)."""

    restricted = False
    large = False
    """Whether legs are computed when asked, with no (S, S) matrix even
    around zones (:class:`CornerLegs`)."""
    directed = False
    """Whether a -> b and b -> a may differ (a landing view's
    :class:`FixedLegs`: legs into a depot end at its landing point)."""

    def __init__(self, points: NDArray[np.float64]) -> None:
        self.points = np.ascontiguousarray(points, dtype=float)
        self.points.setflags(write=False)

    @property
    def num_nodes(self) -> int:
        return len(self.points)

    def between(self, a: Any, b: Any) -> NDArray[np.float64]:
        """Lengths of the legs a[k] -> b[k] (arrays of node indices, broadcast)."""
        pa, pb = self.points[np.asarray(a)], self.points[np.asarray(b)]
        return np.hypot(pa[..., 0] - pb[..., 0], pa[..., 1] - pb[..., 1])

    def rows(self, a: Any, b: Any) -> NDArray[np.float64]:
        """The matrix of lengths from each node of ``a`` to each node of ``b``
        (the values of :meth:`between`, in blocks of rows: no (|a|, |b|, 2)
        array of coordinates on the way)."""
        a, b = np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp)
        pa, pb = self.points[a], self.points[b]
        out = np.empty((len(a), len(b)))
        step = max(1, (1 << 20) // max(1, len(b)))
        for lo in range(0, len(a), step):
            block = pa[lo:lo + step]
            np.hypot(block[:, None, 0] - pb[None, :, 0], block[:, None, 1] - pb[None, :, 1],
                     out=out[lo:lo + step])
        return out

    def along(self, nodes: Any) -> NDArray[np.float64]:
        """Lengths of the consecutive legs of the path through ``nodes``."""
        nodes = np.asarray(nodes, dtype=np.intp)
        return self.between(nodes[:-1], nodes[1:])

    def kernel_matrix(self) -> NDArray[np.float64]:
        """What compiled kernels read leg lengths from: an empty matrix means
        straight lines from the coordinates."""
        return np.zeros((0, 0))

    def build(self) -> None:
        """Compute what the legs are read from (nothing for straight lines): the
        part of :func:`earlybird.model.scenario.prepare` Ctrl-C may stop."""

    def path(self, a: int, b: int) -> NDArray[np.float64]:
        """The points of the leg a -> b, both ends included (straight: two)."""
        return self.points[[a, b]]

    def subset(self, nodes: Any) -> Legs:
        """The same lengths over ``nodes`` only (renumbered 0, 1, ...)."""
        return Legs(self.points[np.asarray(nodes, dtype=np.intp)])

    def polyline(self, nodes: Any) -> NDArray[np.float64]:
        """The points flown through ``nodes`` in order, corners included."""
        nodes = [int(v) for v in nodes]
        if len(nodes) < 2:
            return self.points[nodes]
        parts = [self.path(a, b)[:-1] for a, b in zip(nodes[:-1], nodes[1:], strict=True)]
        return np.vstack([*parts, self.points[nodes[-1:]]])


StraightLegs = Legs


def chain_sums(step: NDArray[np.float64], dist: NDArray[np.float64],
               pred: NDArray[np.intp]) -> NDArray[np.float64]:
    """(..., k, k): a per-piece cost ``step`` (..., k, k) summed along the
    corner graph's shortest paths (``dist`` and predecessors ``pred`` of
    :attr:`AirspaceLegs.corner_graph`), the chains legs around zones bend
    along: built along each source's shortest-path tree in order of
    distance; inf where no path joins two corners. The leading axes (wind
    members) are carried along."""
    k = len(dist)
    out = np.zeros(step.shape)
    order = np.argsort(dist, axis=1, kind="stable")
    rows = np.arange(k)
    for rank in range(1, k):
        j = order[:, rank]
        p = pred[rows, j]
        ok = p >= 0
        r, jj, pp = rows[ok], j[ok], p[ok]
        out[..., r, jj] = out[..., r, pp] + step[..., pp, jj]
        out[..., rows[~ok], j[~ok]] = np.inf
    return out


def finite_lengths(matrix: NDArray[np.float64], stops: int) -> NDArray[np.float64]:
    """``matrix`` with every infinite length (no path: restricted airspace)
    replaced by one longer than any tour over ``stops`` stops, for methods
    that need numbers (a TSP, a tree cover): such a leg is never worth flying."""
    finite = np.isfinite(matrix)
    if finite.all():
        return matrix
    return np.where(finite, matrix, 4.0 * float(matrix[finite].max(initial=1.0)) * stops)


class _MatrixLegs(Legs):
    """Leg lengths read from a matrix over the stops (``matrix``)."""

    restricted = True

    @property
    def matrix(self) -> NDArray[np.float64]:
        """Leg lengths between every two stops, read-only."""
        raise NotImplementedError

    def between(self, a: Any, b: Any) -> NDArray[np.float64]:
        return self.matrix[np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp)]

    def rows(self, a: Any, b: Any) -> NDArray[np.float64]:
        return self.matrix[np.ix_(np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp))]

    def kernel_matrix(self) -> NDArray[np.float64]:
        return self.matrix


class FixedLegs(_MatrixLegs):
    """Leg lengths given as a matrix (the bounds' calm relaxation of wind:
    :func:`earlybird.bounds.relaxation.calm_relaxation`; the solvers' planning
    views: :mod:`earlybird.solvers._view`). ``directed``: the matrix is not
    symmetric (legs into a depot end at its drone's landing point)."""

    def __init__(self, points: NDArray[np.float64], matrix: NDArray[np.float64],
                 directed: bool = False) -> None:
        super().__init__(points)
        self._matrix = np.ascontiguousarray(matrix, dtype=float)
        self._matrix.setflags(write=False)
        self.directed = directed

    @property
    def matrix(self) -> NDArray[np.float64]:
        return self._matrix

    def subset(self, nodes: Any) -> Legs:
        nodes = np.asarray(nodes, dtype=np.intp)
        return FixedLegs(self.points[nodes], self._matrix[np.ix_(nodes, nodes)], self.directed)


class _ZoneLegs(_MatrixLegs):
    """The geometry both ways of computing legs around zones share: the free
    region, segment visibility, the free stops, the corners shortest paths
    bend at, the corner graph's shortest paths, each stop's lengths to the
    corners, and the path of a bent leg. :class:`AirspaceLegs` (the solvers':
    every leg at once) and :class:`PairLegs` (the checker's: leg by leg)
    differ only in what they keep."""

    def __init__(self, points: NDArray[np.float64], airspace: Airspace) -> None:
        super().__init__(points)
        self.airspace = airspace
        self.build_s = 0.0

    # -- geometry (shapely) ------------------------------------------------

    @cached_property
    def _free(self) -> Any:
        return self.airspace.free_region(self.points)

    @cached_property
    def _rings(self) -> list[tuple[NDArray[np.float64], NDArray[np.float64], tuple]]:
        """The edges of the free region's rings in runs of at most
        :data:`_EDGE_RUN` consecutive edges: (starts, ends, bounding box) per
        run. A long ring (zones merged into one outline of hundreds of edges)
        then costs a segment only the runs near it, not all its edges."""
        shapely = shapely_module()
        out = []
        for polygon in shapely.get_parts(self._free):
            for ring in [polygon.exterior, *polygon.interiors]:
                xy = np.asarray(ring.coords)
                for first in range(0, len(xy) - 1, _EDGE_RUN):
                    run = xy[first:first + _EDGE_RUN + 1]
                    lo, hi = run.min(axis=0), run.max(axis=0)
                    out.append((run[:-1], run[1:], (lo[0], lo[1], hi[0], hi[1])))
        return out

    @cached_property
    def _extent(self) -> float:
        rings = [a for a, _, _ in self._rings]
        return max(1.0, float(np.ptp(np.vstack([self.points, *rings]), axis=0).max()))

    @cached_property
    def _tolerance(self) -> float:
        """Orientation determinants below this may have the wrong sign (round-off)."""
        return 1e-9 * self._extent ** 2

    @cached_property
    def _margin(self) -> float:
        """Boxes grow by this before the slab test: far above its round-off."""
        return 1e-6 * self._extent

    def _classify(self, p: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.int8]:
        """Per segment: 0 meets no edge of the free region (by a margin above
        round-off), 1 properly crosses one (so leaves the free region), 2
        neither for sure (touches, runs along or passes near a vertex): only
        shapely can tell."""
        out = np.zeros(len(p), dtype=np.int8)
        tol = self._tolerance
        lo, hi = np.minimum(p, q), np.maximum(p, q)
        for a, b, box in self._rings:
            x0, y0, x1, y1 = box
            near = (hi[:, 0] >= x0) & (lo[:, 0] <= x1) & (hi[:, 1] >= y0) & (lo[:, 1] <= y1)
            idx = np.flatnonzero(near & (out != 1))
            if len(idx):  # the segment itself must meet the (slightly grown) box
                idx = idx[_meets_box(p[idx], q[idx], box, self._margin)]
            for part in range(0, len(idx), 20_000):  # (lines x edges) arrays stay small
                sub = idx[part:part + 20_000]
                pp, qq = p[sub][:, None, :], q[sub][:, None, :]
                d = b - a  # (e, 2)
                o1 = d[:, 0] * (pp[..., 1] - a[:, 1]) - d[:, 1] * (pp[..., 0] - a[:, 0])
                o2 = d[:, 0] * (qq[..., 1] - a[:, 1]) - d[:, 1] * (qq[..., 0] - a[:, 0])
                e = qq - pp  # (c, 1, 2)
                o3 = e[..., 0] * (a[:, 1] - pp[..., 1]) - e[..., 1] * (a[:, 0] - pp[..., 0])
                o4 = e[..., 0] * (b[:, 1] - pp[..., 1]) - e[..., 1] * (b[:, 0] - pp[..., 0])
                apart = (((o1 > tol) & (o2 > tol)) | ((o1 < -tol) & (o2 < -tol))
                         | ((o3 > tol) & (o4 > tol)) | ((o3 < -tol) & (o4 < -tol)))
                cross = ((((o1 > tol) & (o2 < -tol)) | ((o1 < -tol) & (o2 > tol)))
                         & (((o3 > tol) & (o4 < -tol)) | ((o3 < -tol) & (o4 > tol))))
                blocked = cross.any(axis=1)
                unsure = ~(apart | cross).all(axis=1) & ~blocked
                out[sub[blocked]] = 1
                out[sub[unsure]] = np.maximum(out[sub[unsure]], 2)
        return out

    def visible(self, p: NDArray[np.float64], q: NDArray[np.float64],
                share: tuple[float, float] = (0.0, 0.0)) -> NDArray[np.bool_]:
        """Whether the straight segments p[k] -> q[k] stay in the free region
        (their ends must be in it: :attr:`free_stops`, or corners).

        Exact: a segment that meets no edge of the free region stays on one
        side of all of them, and one that properly crosses an edge leaves the
        region (both decided in numpy with a margin above round-off); every
        other segment (touching, along an edge, through a vertex) is decided
        by shapely (GEOS ``covers``, exact on these coordinates).
        ``share``: (start, size) of the whole build this call is, for
        :func:`~earlybird.stopping.check_stop`'s progress.
        """
        shapely = shapely_module()
        p, q = np.asarray(p, float).reshape(-1, 2), np.asarray(q, float).reshape(-1, 2)
        out = np.empty(len(p), dtype=bool)
        for lo in range(0, len(p), _CHUNK):
            check_stop("building the leg lengths around the no-fly zones",
                       share[0] + share[1] * lo / max(1, len(p)))
            a, b = p[lo:lo + _CHUNK], q[lo:lo + _CHUNK]
            kind = self._classify(a, b)
            result = kind == 0
            todo = np.flatnonzero(kind == 2)
            if len(todo):
                same = np.all(a[todo] == b[todo], axis=1)
                lines = shapely.linestrings(np.stack([a[todo], b[todo]], axis=1))
                hit = shapely.covers(self._free, lines)
                if same.any():  # a zero-length leg: its point must be free
                    pts = a[todo][same]
                    hit[same] = shapely.intersects_xy(self._free, pts[:, 0], pts[:, 1])
                result[todo] = hit
            out[lo:lo + _CHUNK] = result
        return out

    @cached_property
    def free_stops(self) -> NDArray[np.bool_]:
        """Stops in the free region (on a zone's edge counts as free)."""
        shapely = shapely_module()
        return shapely.intersects_xy(self._free, self.points[:, 0], self.points[:, 1])

    @cached_property
    def corners(self) -> NDArray[np.float64]:
        """The vertices shortest paths may bend at: reflex for the free space."""
        shapely = shapely_module()
        free = shapely.orient_polygons(self._free)  # exteriors CCW, holes CW
        found = []
        for polygon in shapely.get_parts(free):
            for ring in [polygon.exterior, *polygon.interiors]:
                xy = np.asarray(ring.coords)[:-1]
                if len(xy) < 3:
                    continue
                before, after = np.roll(xy, 1, axis=0), np.roll(xy, -1, axis=0)
                u, v = xy - before, after - xy
                turn = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
                found.append(xy[turn < 0])  # a right turn: free space on both sides
        return np.unique(np.vstack(found), axis=0) if found else np.zeros((0, 2))

    # -- the visibility graph ----------------------------------------------

    def _corner_paths(self, share: tuple[float, float] = (0.0, 0.0)
                      ) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        """(shortest corner-to-corner lengths, predecessors) over the corners
        that see each other."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import shortest_path

        corners = self.corners
        k = len(corners)
        ia, ib = np.triu_indices(k, 1)
        see = self.visible(corners[ia], corners[ib], share)
        length = np.hypot(*(corners[ia[see]] - corners[ib[see]]).T)
        graph = coo_matrix((np.maximum(length, 1e-300), (ia[see], ib[see])), shape=(k, k))
        if not k:
            return np.zeros((0, 0)), np.zeros((0, 0), dtype=np.int32)
        return shortest_path(graph.tocsr(), directed=False, return_predecessors=True)

    def _corner_rows(self, stops: NDArray[np.intp], dist: NDArray[np.float64],
                     share: tuple[float, float] = (0.0, 0.0)
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(straight lengths from each of ``stops`` to the corners it sees,
        shortest lengths from it to every corner): rows of ``len(stops)``."""
        corners, k = self.corners, len(self.corners)
        pts = self.points[stops]
        reach = np.full((len(stops), k), np.inf)
        if k:
            si, ci = np.repeat(np.arange(len(stops)), k), np.tile(np.arange(k), len(stops))
            ok = self.visible(pts[si], corners[ci], share) & self.free_stops[stops][si]
            reach[si[ok], ci[ok]] = np.hypot(*(pts[si[ok]] - corners[ci[ok]]).T)
        return reach, _min_plus(reach, dist)

    def _bent_path(self, a: int, b: int, dist: NDArray[np.float64], pred: NDArray[np.intp],
                   reach_a: NDArray[np.float64], via_a: NDArray[np.float64],
                   reach_b: NDArray[np.float64]) -> NDArray[np.float64]:
        """The polyline of the bent leg a -> b through the corners."""
        last = int(np.argmin(via_a + reach_b))  # the corner before b
        first = int(np.argmin(reach_a + dist[:, last]))  # the corner after a
        chain = [last]
        while chain[-1] != first:
            chain.append(int(pred[first, chain[-1]]))
        return np.vstack([self.points[a], self.corners[chain[::-1]], self.points[b]])


class AirspaceLegs(_ZoneLegs):
    """Obstacle-aware leg lengths over a visibility graph (module docstring).

    ``inf`` between stops no path joins (a stop inside a zone or outside the
    boundary, or zones that cut one off).
    """

    def __init__(self, points: NDArray[np.float64], airspace: Airspace) -> None:
        if len(points) > MAX_AIRSPACE_STOPS:
            raise InputError(
                f"no_fly: {len(points):,} stops (targets and depots) is more than the "
                f"{MAX_AIRSPACE_STOPS:,} whose leg lengths around the zones fit in memory: a "
                "coarser footprint_m for the search areas (their points grow with "
                "1 / footprint^2), or fewer targets")
        super().__init__(points, airspace)

    @cached_property
    def _graph(self) -> tuple[Any, ...]:
        """(corner distances D, predecessors, stop->corner straight lengths A,
        stop->corner shortest G, direct visibility, the stop matrix)."""
        started = time.perf_counter()
        pts, k = self.points, len(self.corners)
        s = len(pts)
        # the build's share of each phase, by its number of segments
        pairs = np.array([k * (k - 1) / 2, s * k, s * (s - 1) / 2], dtype=float)
        part = pairs / max(1.0, pairs.sum())
        dist, pred = self._corner_paths((0.0, part[0]))  # corners among themselves
        # stops to corners; via[s, b]: shortest s -> corner b
        reach, via = self._corner_rows(np.arange(s), dist, (part[0], part[1]))
        # stops among themselves
        matrix = np.full((s, s), np.inf)
        direct = np.zeros((s, s), dtype=bool)
        ia, ib = np.triu_indices(s, 1)
        what = "building the leg lengths around the no-fly zones"
        for lo in range(0, len(ia), 4 * _CHUNK):
            check_stop(what, part[0] + part[1] + 0.9 * part[2] * lo / max(1, len(ia)))
            a, b = ia[lo:lo + 4 * _CHUNK], ib[lo:lo + 4 * _CHUNK]
            ok = self.visible(pts[a], pts[b]) & self.free_stops[a] & self.free_stops[b]
            direct[a[ok], b[ok]] = True
            matrix[a[ok], b[ok]] = np.hypot(*(pts[a[ok]] - pts[b[ok]]).T)
        direct |= direct.T
        np.fill_diagonal(direct, True)
        if k:  # blocked pairs bend at corners: min_b via[s, b] + reach[t, b]
            for row in range(s):
                if row % 64 == 0:
                    check_stop(what, 1.0 - 0.1 * part[2] * (1 - row / s))
                if not self.free_stops[row]:
                    continue
                cols = np.flatnonzero(~direct[row, row + 1:]) + row + 1
                if len(cols):
                    matrix[row, cols] = (via[row][None, :] + reach[cols]).min(axis=1)
        matrix = np.minimum(matrix, matrix.T)
        np.fill_diagonal(matrix, 0.0)
        matrix.setflags(write=False)
        self.build_s = time.perf_counter() - started
        return dist, pred, reach, via, direct, matrix

    @property
    def matrix(self) -> NDArray[np.float64]:
        """Leg lengths between every two stops, shape (S, S), read-only."""
        return self._graph[5]

    def build(self) -> None:
        self._graph  # noqa: B018

    @property
    def corner_graph(self) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        """(shortest corner-to-corner lengths, predecessors)."""
        return self._graph[0], self._graph[1]

    def subset(self, nodes: Any) -> Legs:
        return SubsetLegs(self, np.asarray(nodes, dtype=np.intp))

    def path(self, a: int, b: int) -> NDArray[np.float64]:
        dist, pred, reach, via, direct, matrix = self._graph
        a, b = int(a), int(b)
        if direct[a, b] or not np.isfinite(matrix[a, b]):
            return self.points[[a, b]]
        return self._bent_path(a, b, dist, pred, reach[a], via[a], reach[b])


class PairLegs(_ZoneLegs):
    """Obstacle-aware leg lengths computed leg by leg when asked, never as a
    whole matrix (the checker's: what it flies, from the scenario alone).

    The same lengths as :class:`AirspaceLegs`, from the same definition
    (shortest paths bend at the free region's reflex corners) but other
    state: the corner graph once (its shortest paths), then for each stop a
    leg touches its straight lengths to the corners it sees and the
    shortest paths to every corner through them, and for each leg the
    straight segment's visibility. Memory O(k^2 + m k) for k corners and the
    m stops asked about, instead of O(S^2)."""

    def __init__(self, points: NDArray[np.float64], airspace: Airspace) -> None:
        super().__init__(points, airspace)  # no stop limit: nothing grows with S^2
        self._reach: dict[int, NDArray[np.float64]] = {}
        self._via: dict[int, NDArray[np.float64]] = {}

    @cached_property
    def _corner_graph(self) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        """(shortest corner-to-corner lengths, predecessors), once."""
        return self._corner_paths()

    def _rows(self, stops: NDArray[np.intp]) -> None:
        """The reach and via rows of ``stops`` not known yet."""
        todo = np.array([int(s) for s in np.unique(stops) if int(s) not in self._reach],
                        dtype=np.intp)
        if not len(todo):
            return
        reach, via = self._corner_rows(todo, self._corner_graph[0])
        for row, stop in enumerate(todo.tolist()):
            self._reach[stop], self._via[stop] = reach[row], via[row]

    def between(self, a: Any, b: Any) -> NDArray[np.float64]:
        a, b = np.broadcast_arrays(np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp))
        shape = a.shape
        a, b = a.ravel(), b.ravel()
        pa, pb = self.points[a], self.points[b]
        free = self.free_stops[a] & self.free_stops[b]
        out = np.full(len(a), np.inf)
        same = a == b
        out[same & free] = 0.0
        todo = np.flatnonzero(free & ~same)
        if len(todo):
            see = self.visible(pa[todo], pb[todo])
            out[todo[see]] = np.hypot(*(pa[todo[see]] - pb[todo[see]]).T)
            bent = todo[~see]
            if len(bent) and len(self.corners):
                self._rows(np.concatenate([a[bent], b[bent]]))
                for k in bent:  # the shorter of the two ways round (the matrix's min with
                    i, j = int(a[k]), int(b[k])  # its transpose)
                    out[k] = min(float((self._via[i] + self._reach[j]).min()),
                                 float((self._via[j] + self._reach[i]).min()))
        return out.reshape(shape)

    def rows(self, a: Any, b: Any) -> NDArray[np.float64]:
        a, b = np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp)
        return self.between(a[:, None], b[None, :])

    @property
    def matrix(self) -> NDArray[np.float64]:
        every = np.arange(self.num_nodes)
        return self.rows(every, every)

    def path(self, a: int, b: int) -> NDArray[np.float64]:
        a, b = int(a), int(b)
        length = float(self.between(a, b))
        straight = float(np.hypot(*(self.points[b] - self.points[a])))
        if not np.isfinite(length) or np.isclose(length, straight, rtol=1e-12, atol=1e-9):
            return self.points[[a, b]]
        self._rows(np.array([a, b]))
        dist, pred = self._corner_graph
        return self._bent_path(a, b, dist, pred, self._reach[a], self._via[a], self._reach[b])

    def subset(self, nodes: Any) -> Legs:
        nodes = np.asarray(nodes, dtype=np.intp)
        return FixedLegs(self.points[nodes], self.rows(nodes, nodes))


class CornerLegs(_ZoneLegs):
    """Obstacle-aware leg lengths of a large map, with no (S, S) matrix.

    The same lengths as :class:`AirspaceLegs` and :class:`PairLegs` (the
    shorter of the two ways round a bent leg, as the matrix's minimum with
    its transpose), kept per stop instead of per pair: the corner graph
    (k x k), each stop's straight lengths to the corners it sees and its
    shortest lengths to every corner (S x k each), and its clear radius, the
    distance to the nearest edge of the free region less a margin (-1: the
    stop is not free). A leg shorter than either end's clear radius lies in
    a disc of free airspace, so it is straight without a test; any other leg
    is straight when its segment is visible (:meth:`visible`, exact), and
    else bends at the corners: min over c of via[a, c] + reach[b, c].
    Memory O(S k + k^2); the search kernels read the same arrays
    (:meth:`kernel_geometry`)."""

    large = True

    def __init__(self, points: NDArray[np.float64], airspace: Airspace,
                 parent: tuple[CornerLegs, NDArray[np.intp]] | None = None) -> None:
        super().__init__(points, airspace)
        self._parent = parent

    @cached_property
    def _state(self) -> tuple[Any, ...]:
        """(corner distances, predecessors, reach (S, k), via (S, k), clear (S,))."""
        if self._parent is not None:
            whole, nodes = self._parent
            dist, pred, reach, via, clear = whole._state
            return dist, pred, reach[nodes], via[nodes], clear[nodes]
        started = time.perf_counter()
        s, k = self.num_nodes, len(self.corners)
        if 16 * s * k > MAX_CORNER_BYTES:
            raise InputError(
                f"no_fly: {s:,} stops and {k:,} zone corners need {16 * s * k / 2**30:.1f} GiB "
                f"of lengths to the corners, more than {MAX_CORNER_BYTES / 2**30:.0f} GiB: "
                "zones with fewer vertices (simplified outlines), a coarser footprint_m for "
                "the search areas, or fewer targets")
        donor = _BUILT.get(self.airspace)
        if donor is not None and donor is not self and "_state" in donor.__dict__:
            reused = self._reuse(donor)
            if reused is not None:
                self.build_s = time.perf_counter() - started
                _BUILT[self.airspace] = self
                return reused
        part = np.array([k * (k - 1) / 2, s * k], dtype=float)
        part /= max(1.0, part.sum())
        dist, pred = self._corner_paths((0.0, part[0]))
        reach = np.full((s, k), np.inf)
        via = np.full((s, k), np.inf)
        step = max(1, 200_000 // max(1, k))  # stops per block: ~200,000 segments
        for lo in range(0, s, step):
            stops = np.arange(lo, min(s, lo + step))
            reach[stops], via[stops] = self._corner_rows(
                stops, dist, (part[0] + part[1] * lo / s, part[1] * len(stops) / s))
        clear = self._clear_radius(np.arange(s))
        for array in (dist, pred, reach, via, clear):
            array.setflags(write=False)
        self.build_s = time.perf_counter() - started
        _BUILT[self.airspace] = self
        return dist, pred, reach, via, clear

    def _reuse(self, donor: CornerLegs) -> tuple[Any, ...] | None:
        """The state from ``donor``'s (the same airspace, built), when both
        have the same free region: its corner graph, and the rows of every
        stop at a point ``donor`` has too; the other stops' rows computed.
        A replan's scenarios (events applied, a reserve, the rounds left)
        differ in their drones and some targets, not in their airspace."""
        shapely = shapely_module()
        if not shapely.equals(donor._free, self._free) or len(donor.corners) != len(
                self.corners) or not np.array_equal(donor.corners, self.corners):
            return None
        dist, pred, reach0, via0, clear0 = donor._state
        old, new = _point_keys(donor.points), _point_keys(self.points)
        order = np.argsort(old, kind="stable")
        pos = np.minimum(np.searchsorted(old[order], new), len(old) - 1)
        found = old[order][pos] == new
        idx = order[pos[found]]
        s, k = self.num_nodes, len(self.corners)
        reach, via, clear = np.empty((s, k)), np.empty((s, k)), np.empty(s)
        reach[found], via[found], clear[found] = reach0[idx], via0[idx], clear0[idx]
        missing = np.flatnonzero(~found)
        if len(missing):
            reach[missing], via[missing] = self._corner_rows(missing, dist)
            clear[missing] = self._clear_radius(missing)
        for array in (reach, via, clear):
            array.setflags(write=False)
        return dist, pred, reach, via, clear

    def _clear_radius(self, stops: NDArray[np.intp]) -> NDArray[np.float64]:
        shapely = shapely_module()
        edges = shapely.boundary(self._free)
        far = shapely.distance(edges, shapely.points(self.points[stops]))
        return np.where(self.free_stops[stops], np.maximum(far - 4.0 * self._margin, 0.0),
                        -1.0)

    def build(self) -> None:
        self._state  # noqa: B018

    @cached_property
    def free_stops(self) -> NDArray[np.bool_]:
        if self._parent is not None:
            whole, nodes = self._parent
            return whole.free_stops[nodes]
        return super().free_stops

    def _straight_or_bent(self, a: NDArray[np.intp], b: NDArray[np.intp]
                          ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """(lengths, bent) of the legs a[k] -> b[k] (flat arrays)."""
        dist, pred, reach, via, clear = self._state
        pa, pb = self.points[a], self.points[b]
        length = np.hypot(pa[:, 0] - pb[:, 0], pa[:, 1] - pb[:, 1])
        free = (clear[a] >= 0) & (clear[b] >= 0)
        out = np.where(free & (a == b), 0.0, np.inf)
        bent = np.zeros(len(a), dtype=bool)
        todo = free & (a != b)
        quick = todo & (length <= np.maximum(clear[a], clear[b]))
        out[quick] = length[quick]
        rest = np.flatnonzero(todo & ~quick)
        if len(rest):
            see = self.visible(pa[rest], pb[rest])
            out[rest[see]] = length[rest[see]]
            hidden = rest[~see]
            bent[hidden] = True
            if len(self.corners):
                step = max(1, 1_000_000 // max(1, len(self.corners)))
                for lo in range(0, len(hidden), step):
                    h = hidden[lo:lo + step]
                    i, j = a[h], b[h]
                    out[h] = np.minimum((via[i] + reach[j]).min(axis=1),
                                        (via[j] + reach[i]).min(axis=1))
        return out, bent

    def between(self, a: Any, b: Any) -> NDArray[np.float64]:
        a, b = np.broadcast_arrays(np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp))
        out, _ = self._straight_or_bent(a.ravel(), b.ravel())
        return out.reshape(a.shape)

    def rows(self, a: Any, b: Any) -> NDArray[np.float64]:
        a, b = np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp)
        if len(a) * len(b) > MAX_CORNER_ROWS:
            return self.matrix  # (refused in one line)
        return self.between(a[:, None], b[None, :])

    def bends(self, a: NDArray[np.intp], b: NDArray[np.intp]
              ) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.intp],
                         NDArray[np.intp]]:
        """(lengths, the bent legs, their first and last corners) of the
        directed legs a[k] -> b[k] (flat arrays): a bent leg's corners as
        :meth:`path` chooses them (no path: infinite length, not bent)."""
        dist, pred, reach, via, clear = self._state
        length, bent = self._straight_or_bent(a, b)
        idx = np.flatnonzero(bent & np.isfinite(length))
        first = np.zeros(len(idx), dtype=np.intp)
        last = np.zeros(len(idx), dtype=np.intp)
        step = max(1, 1_000_000 // max(1, len(self.corners)))
        for lo in range(0, len(idx), step):
            h = idx[lo:lo + step]
            last[lo:lo + step] = np.argmin(via[a[h]] + reach[b[h]], axis=1)
            first[lo:lo + step] = np.argmin(reach[a[h]] + dist[:, last[lo:lo + step]].T,
                                            axis=1)
        return length, idx, first, last

    @property
    def corner_graph(self) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        """(shortest corner-to-corner lengths, predecessors)."""
        return self._state[0], self._state[1]

    @property
    def matrix(self) -> NDArray[np.float64]:
        raise InputError(
            f"no_fly: {self.num_nodes:,} stops around no-fly zones is more than the "
            f"{MAX_AIRSPACE_STOPS:,} whose leg lengths fit in one matrix, and this method "
            "needs every leg at once: ils or gap plan it (their legs are computed when "
            "asked), or a coarser footprint_m for the search areas")

    def kernel_matrix(self) -> NDArray[np.float64]:
        return self.matrix

    def kernel_geometry(self) -> tuple[Any, ...]:
        """What the search kernels test and bend legs with
        (``_ils_kernels.routes.zone_clear``): clear radii, reach, via, the
        corner distances, the corners' x and y, the free region's edges
        (x0, y0, x1, y1) in runs, each run's box grown by the margin, where
        each run starts, and the orientation tolerance. A kernel counts a
        segment it cannot decide (touching an edge) as blocked: its bent
        length is then a real path, at least the true one."""
        dist, pred, reach, via, clear = self._state
        edges, boxes, starts = [], [], [0]
        m = self._margin
        for a, b, (x0, y0, x1, y1) in self._rings:
            edges.append(np.hstack([a, b]))
            boxes.append((x0 - m, y0 - m, x1 + m, y1 + m))
            starts.append(starts[-1] + len(a))
        corners = self.corners
        return (clear, reach, via, np.ascontiguousarray(dist),
                np.ascontiguousarray(corners[:, 0]), np.ascontiguousarray(corners[:, 1]),
                np.ascontiguousarray(np.vstack(edges) if edges else np.zeros((0, 4))),
                np.ascontiguousarray(np.array(boxes, dtype=float).reshape(-1, 4)),
                np.array(starts, dtype=np.int64), float(self._tolerance))

    def path(self, a: int, b: int) -> NDArray[np.float64]:
        a, b = int(a), int(b)
        length, bent = self._straight_or_bent(np.array([a]), np.array([b]))
        if not bent[0] or not np.isfinite(length[0]):
            return self.points[[a, b]]
        dist, pred, reach, via, clear = self._state
        return self._bent_path(a, b, dist, pred, reach[a], via[a], reach[b])

    def subset(self, nodes: Any) -> Legs:
        nodes = np.asarray(nodes, dtype=np.intp)
        if self._parent is not None:
            whole, mine = self._parent
            return whole.subset(mine[nodes])
        out = CornerLegs(self.points[nodes], self.airspace, (self, nodes))
        for name in ("_free", "_rings", "_extent", "_tolerance", "_margin", "corners"):
            out.__dict__[name] = getattr(self, name)
        return out


_BUILT: weakref.WeakValueDictionary[Airspace, CornerLegs] = weakref.WeakValueDictionary()
"""The last :class:`CornerLegs` built for each airspace (while it lives):
the scenarios a replan derives from one map reuse its rows (:meth:`CornerLegs._reuse`)."""


def _point_keys(points: NDArray[np.float64]) -> NDArray[np.void]:
    """One comparable value per point (its two coordinates' bytes)."""
    xy = np.ascontiguousarray(points, dtype=float)
    return xy.view(np.dtype((np.void, 2 * xy.itemsize))).ravel()


def _meets_box(a: NDArray[np.float64], b: NDArray[np.float64], box: tuple,
               margin: float) -> NDArray[np.bool_]:
    """Whether each segment a[k] -> b[k] meets the box grown by ``margin`` (slab test)."""
    x0, y0, x1, y1 = box
    lo_t, hi_t = np.zeros(len(a)), np.ones(len(a))
    d = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, (bmin, bmax) in enumerate(((x0 - margin, x1 + margin),
                                             (y0 - margin, y1 + margin))):
            da, aa = d[:, axis], a[:, axis]
            t1, t2 = (bmin - aa) / da, (bmax - aa) / da
            flat = da == 0
            inside = (aa >= bmin) & (aa <= bmax)
            lo_t = np.maximum(lo_t, np.where(flat, np.where(inside, -np.inf, np.inf),
                                             np.minimum(t1, t2)))
            hi_t = np.minimum(hi_t, np.where(flat, np.where(inside, np.inf, -np.inf),
                                             np.maximum(t1, t2)))
    return lo_t <= hi_t


class SubsetLegs(_MatrixLegs):
    """The lengths of restricted airspace over some of its stops, read from the
    full matrix (a mission's future problem: no second computation)."""

    def __init__(self, parent: AirspaceLegs, nodes: NDArray[np.intp]) -> None:
        super().__init__(parent.points[nodes])
        self.parent, self.nodes = parent, np.asarray(nodes, dtype=np.intp)
        self.build_s = 0.0

    @cached_property
    def matrix(self) -> NDArray[np.float64]:
        out = self.parent.matrix[np.ix_(self.nodes, self.nodes)]
        out.setflags(write=False)
        return out

    @property
    def corners(self) -> NDArray[np.float64]:
        return self.parent.corners

    def path(self, a: int, b: int) -> NDArray[np.float64]:
        return self.parent.path(int(self.nodes[a]), int(self.nodes[b]))

    def subset(self, nodes: Any) -> Legs:
        return SubsetLegs(self.parent, self.nodes[np.asarray(nodes, dtype=np.intp)])


def _min_plus(left: NDArray[np.float64], right: NDArray[np.float64]) -> NDArray[np.float64]:
    """out[i, j] = min_k left[i, k] + right[k, j], in row blocks."""
    out = np.full((left.shape[0], right.shape[1]), np.inf)
    if right.shape[0] == 0:
        return out
    step = max(1, 4_000_000 // max(1, right.size))
    for lo in range(0, left.shape[0], step):
        out[lo:lo + step] = (left[lo:lo + step, :, None] + right[None, :, :]).min(axis=1)
    return out
