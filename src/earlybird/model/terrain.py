"""Terrain: the ground under the flights, and the metres climbed over it.

The model of ``formats.md`` ("Optional keys: terrain"): ground heights on a
regular grid, interpolated bilinearly; every flight is flown at ``agl_m``
above the ground below it, taking off by climbing ``agl_m`` from its depot
and landing by descending ``agl_m``. The metres climbed (descended) along a
straight piece of length L are the sum of the positive (negative)
increments of ground + ``agl_m`` sampled at n + 1 evenly spaced points,
n = ceil(L / (cell_m / 2)), both ends included.

This module computes them exactly as written, piece by piece
(:meth:`Terrain.climb`): what the metrics and the independent checker use.
The solvers plan from a matrix of the same quantity computed elsewhere
(:mod:`earlybird.engines.terrain`), never from this module's results.

**Closed flights.** The increments of one flight telescope: it starts and
ends at its depot's ground + ``agl_m``, so over the flight the metres
climbed equal the metres descended, and both equal half the flight's sum of
the pieces' *variations* (climbed + descended along each piece, the same in
both directions). With climb cost c and descent cost d, the flight's
terrain energy is therefore (c + d) (agl_m + sum of variations / 2): a
symmetric cost per leg and a constant per flight, which is how the solvers
plan with it (:func:`earlybird.solvers._view.planning_view`).

**Open flights** (a landing point elsewhere, ``drones[].landing``). The
increments telescope to the ground at the landing point less the ground at
the depot, Delta = h(l) - h(d): climbed - descended = Delta, climbed +
descended = 2 agl_m + the sum of variations V. So the terrain energy is
(c + d) (agl_m + V / 2) + (c - d) Delta / 2: the same cost per leg, and a
constant per drone (:func:`fixed_climb_energy`), negative in part when the
landing point lies below the depot and descending costs less than climbing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import short
from earlybird.validate import is_finite_number

MAX_TERRAIN_SAMPLES = 25_000_000
"""The largest grid (samples) a scenario may carry: 200 MB of heights."""


@dataclass(frozen=True, eq=False)
class Terrain:
    """Ground heights on a grid and the flying height above them.

    Parameters
    ----------
    origin
        Planar (x, y) of ``heights[0, 0]``, the south-west sample.
    cell_m
        Spacing of the samples in x and in y (metres).
    heights
        (rows, cols) ground heights in metres above sea level, rows from
        south to north, columns west to east; NaN where there is no data.
    agl_m
        Height above the ground of every flight and inspection.
    """

    origin: tuple[float, float]
    cell_m: float
    heights: NDArray[np.float64] = field(repr=False)
    agl_m: float

    def __post_init__(self) -> None:
        ox, oy = self.origin
        if not (is_finite_number(ox) and is_finite_number(oy)):
            raise ValueError(f"terrain.origin: expected [x, y] (numbers), got "
                             f"{short(list(self.origin))}")
        object.__setattr__(self, "origin", (float(ox), float(oy)))
        if not is_finite_number(self.cell_m) or self.cell_m <= 0:
            raise ValueError(f"terrain.cell_m: must be a number > 0, got {short(self.cell_m)}")
        if not is_finite_number(self.agl_m) or self.agl_m < 0:
            raise ValueError(f"terrain.agl_m: must be a number >= 0, got {short(self.agl_m)}")
        heights = np.array(self.heights, dtype=float)
        if heights.ndim != 2 or heights.shape[0] < 2 or heights.shape[1] < 2:
            raise ValueError(f"terrain.heights: must be rows of heights, at least 2 x 2, got "
                             f"shape {heights.shape}")
        if heights.size > MAX_TERRAIN_SAMPLES:
            raise ValueError(f"terrain.heights: {heights.size:,} samples, more than "
                             f"{MAX_TERRAIN_SAMPLES:,}: a coarser cell_m")
        if np.isinf(heights).any():
            raise ValueError("terrain.heights: an infinite height (use null for no data)")
        if np.isnan(heights).all():
            raise ValueError("terrain.heights: every sample is null (no data)")
        heights.setflags(write=False)
        object.__setattr__(self, "heights", heights)
        object.__setattr__(self, "cell_m", float(self.cell_m))
        object.__setattr__(self, "agl_m", float(self.agl_m))

    @property
    def shape(self) -> tuple[int, int]:
        rows, cols = self.heights.shape
        return rows, cols

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x min, y min, x max, y max) of the grid."""
        rows, cols = self.shape
        ox, oy = self.origin
        return ox, oy, ox + (cols - 1) * self.cell_m, oy + (rows - 1) * self.cell_m

    @property
    def relief_m(self) -> float:
        """Highest minus lowest sample."""
        return float(np.nanmax(self.heights) - np.nanmin(self.heights))

    def ground(self, xy: Any) -> NDArray[np.float64]:
        """Ground heights (m above sea level) at points (..., 2): bilinear in
        the four samples around each; NaN outside the grid or next to a
        sample with no data."""
        xy = np.asarray(xy, dtype=float)
        rows, cols = self.shape
        fx = (xy[..., 0] - self.origin[0]) / self.cell_m
        fy = (xy[..., 1] - self.origin[1]) / self.cell_m
        inside = (fx >= 0) & (fx <= cols - 1) & (fy >= 0) & (fy <= rows - 1)
        fx = np.where(inside, fx, 0.0)
        fy = np.where(inside, fy, 0.0)
        j = np.minimum(np.floor(fx).astype(np.intp), cols - 2)
        i = np.minimum(np.floor(fy).astype(np.intp), rows - 2)
        tx, ty = fx - j, fy - i
        h = self.heights
        out = ((h[i, j] * (1 - tx) + h[i, j + 1] * tx) * (1 - ty)
               + (h[i + 1, j] * (1 - tx) + h[i + 1, j + 1] * tx) * ty)
        return np.where(inside, out, np.nan)

    def samples(self, length_m: float) -> int:
        """n, the number of intervals a straight piece of this length is sampled in."""
        return int(math.ceil(length_m / (self.cell_m / 2)))

    def climb(self, pieces: NDArray[np.float64]) -> tuple[float, float]:
        """(metres climbed, metres descended) along consecutive straight pieces
        given as the points of a path (P, 2), by the spec's sampling of each
        piece; NaN where the path passes where the ground is unknown."""
        pieces = np.asarray(pieces, dtype=float).reshape(-1, 2)
        if len(pieces) < 2:
            return 0.0, 0.0
        p, q = pieces[:-1], pieces[1:]
        lengths = np.hypot(q[:, 0] - p[:, 0], q[:, 1] - p[:, 1])
        n = np.ceil(lengths / (self.cell_m / 2)).astype(np.intp)
        # every piece's samples i / n, i = 0..n, one after the other
        piece = np.repeat(np.arange(len(n)), n + 1)
        start = np.concatenate(([0], np.cumsum(n + 1)[:-1]))
        i = np.arange(len(piece)) - start[piece]
        t = i / np.maximum(n[piece], 1)
        points = p[piece] + t[:, None] * (q - p)[piece]
        steps = np.diff(self.ground(points))
        steps = steps[piece[1:] == piece[:-1]]  # within a piece only
        if np.isnan(steps).any():
            return math.nan, math.nan
        return float(steps[steps > 0].sum()), float(-steps[steps < 0].sum())

    def to_dict(self) -> dict[str, Any]:
        """The scenario's ``terrain`` object."""
        rows = [[None if math.isnan(v) else float(v) for v in row] for row in self.heights]
        return {"origin": list(self.origin), "cell_m": self.cell_m, "agl_m": self.agl_m,
                "heights": rows}


def terrain_from_dict(spec: Any) -> Terrain:
    """A :class:`Terrain` from the scenario's ``terrain`` object.

    Raises
    ------
    ValueError
        Naming the field and the bad value.
    """
    from earlybird.validate import check_keys, is_number

    if not isinstance(spec, Mapping):
        raise ValueError(f"terrain: must be an object, got {short(spec)}")
    check_keys(spec, ("origin", "cell_m", "heights", "agl_m"), "terrain", strict=True)
    for key in ("origin", "cell_m", "heights", "agl_m"):
        if key not in spec:
            raise ValueError(f"terrain.{key}: required")
    origin = spec["origin"]
    if not isinstance(origin, list) or len(origin) != 2 or not all(is_number(v)
                                                                   for v in origin):
        raise ValueError(f"terrain.origin: expected [x, y], got {short(origin)}")
    heights = spec["heights"]
    if not isinstance(heights, list) or not heights or not all(isinstance(r, list)
                                                               for r in heights):
        raise ValueError(f"terrain.heights: expected rows of heights, got {short(heights)}")
    width = len(heights[0])
    for k, row in enumerate(heights):
        if len(row) != width:
            raise ValueError(f"terrain.heights[{k}]: {len(row)} samples, the first row has "
                             f"{width}")
        for j, v in enumerate(row):
            if v is not None and not is_number(v):
                raise ValueError(f"terrain.heights[{k}][{j}]: expected a number or null, got "
                                 f"{short(v)}")
    grid = np.array([[math.nan if v is None else float(v) for v in row] for row in heights],
                    dtype=float)
    for key in ("cell_m", "agl_m"):
        if not is_number(spec[key]):
            raise ValueError(f"terrain.{key}: expected a number, got {short(spec[key])}")
    return Terrain(origin=(float(origin[0]), float(origin[1])), cell_m=float(spec["cell_m"]),
                   heights=grid, agl_m=float(spec["agl_m"]))


def climb_costs(energy: Any, drone: Any) -> tuple[float, float]:
    """(energy per metre climbed, per metre descended) of ``energy``'s model
    for ``drone`` (its ``climb_costs``).

    Raises
    ------
    ValueError
        When the model has no climb term.
    """
    rates = getattr(energy, "climb_costs", None)
    if rates is None:
        raise ValueError(f"energy.model: {energy.name!r} has no climb term (climb_costs), "
                         "which a scenario with terrain needs")
    c, d = rates(drone)
    return float(c), float(d)


def fixed_climb_energy(scenario: Any) -> NDArray[np.float64]:
    """(|U|,): the part of each drone's terrain energy that every flight of it
    pays whatever its path (module docstring, "Closed flights" and "Open
    flights"): (c + d) agl_m + (c - d) (h(l) - h(d)) / 2, with h the ground at
    its depot d and where its flights end, l (its depot again, or its
    landing point)."""
    terrain = scenario.terrain
    assert terrain is not None
    rates = np.array([climb_costs(scenario.energy, d) for d in scenario.drones],
                     dtype=float).reshape(-1, 2)
    rise = terrain.ground(scenario.landing_xy) - terrain.ground(scenario.depot_xy)
    return (rates.sum(axis=1) * terrain.agl_m
            + (rates[:, 0] - rates[:, 1]) * np.where(np.isfinite(rise), rise, 0.0) / 2.0)


def flat_drones(scenario: Any) -> tuple[Any, ...]:
    """The drones with each battery less :func:`fixed_climb_energy` (what the
    flat view and the bounds' flat relaxation plan with; at least 1e-300)."""
    import dataclasses

    return tuple(dataclasses.replace(d, battery=max(d.battery - k, 1e-300))
                 for d, k in zip(scenario.drones, fixed_climb_energy(scenario), strict=True))
