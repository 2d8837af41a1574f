"""Team Orienteering Problem instances (Chao, Golden and Wasil 1996 format).

File: ``n N``, ``m M``, ``tmax T``, then N lines ``x y score``; the first
point is the start, the last the end (the same point in sets 1-3 and 7,
different ones in sets 4-6). As a scenario: one round, weights ``tc``,
target values = scores, hover 0, energy = metres flown (hover_cost 0,
distance_cost 1), M drones at the start with battery T, landing at the end
when it differs (``drones[].landing``).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from earlybird.errors import InputError
from earlybird.model.energy import LinearEnergy
from earlybird.model.scenario import Drone, Scenario, Target


def read_top(path: str | os.PathLike[str]) -> Scenario:
    """Read a TOP instance as a one-round ``tc`` scenario."""
    source = str(path)
    from earlybird.io.inputs import read_text

    lines = [ln.split() for ln in read_text(path, "TOP").splitlines() if ln.strip()]
    header: dict[str, float] = {}
    for k, key in enumerate(("n", "m", "tmax")):
        if k >= len(lines) or len(lines[k]) != 2 or lines[k][0] != key:
            raise InputError(f"{source}: line {k + 1}: expected '{key} VALUE', got "
                             f"{' '.join(lines[k]) if k < len(lines) else 'end of file'!r}")
        header[key] = _number(source, k + 1, key, lines[k][1])
    n, m, tmax = int(header["n"]), int(header["m"]), header["tmax"]
    from earlybird.model.limits import MAX_DRONES

    if not 1 <= m <= MAX_DRONES:
        raise InputError(f"{source}: m: the number of vehicles must be in 1..{MAX_DRONES:,}, "
                         f"got {m:,}")
    rows = lines[3:]
    if len(rows) != n or n < 3:
        raise InputError(f"{source}: n: the header says {n} points, the file has {len(rows)}")
    points = []
    for k, row in enumerate(rows, start=4):
        if len(row) != 3:
            raise InputError(f"{source}: line {k}: expected 'x y score', got {' '.join(row)!r}")
        points.append(tuple(_number(source, k, name, v) for name, v in zip("xys", row,
                                                                            strict=True)))
    start, end = points[0][:2], points[-1][:2]
    landing = None if start == end else (float(end[0]), float(end[1]))
    try:
        return Scenario(
            drones=tuple(Drone(f"v{j + 1}", (float(start[0]), float(start[1])), float(tmax),
                               1.0, landing=landing) for j in range(m)),
            targets=tuple(Target(f"c{i}", (float(x), float(y)), 0.0, float(score))
                          for i, (x, y, score) in enumerate(points[1:-1], start=1)),
            rounds=1,
            weights="tc",
            energy=LinearEnergy(hover_cost=0.0, distance_cost=1.0),
            name=Path(path).stem.removesuffix(".txt"),
        )
    except ValueError as exc:
        raise InputError(f"{source}: {exc}") from None


def _number(source: str, line: int, field: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(
            f"{source}: line {line}: {field}: expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise InputError(f"{source}: line {line}: {field}: expected a finite number, got {text!r}")
    return value
