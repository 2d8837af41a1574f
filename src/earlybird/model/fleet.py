"""The drones and the targets of a scenario: value objects, checked when
made, that every other model module may name (a leaf: it imports no other
model module, so the energy models can take a :class:`Drone` without a
cycle through :mod:`earlybird.model.scenario`, which re-exports both)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from earlybird.errors import short
from earlybird.validate import MAX_COORDINATE_M
from earlybird.validate import is_finite_number as _finite


def _check_point(owner: str, name: str, point: tuple[float, float]) -> None:
    if len(point) != 2 or not all(_finite(c) for c in point):
        raise ValueError(f"{owner}: {name} must be two finite numbers, got {short(list(point))}")
    if max(abs(point[0]), abs(point[1])) > MAX_COORDINATE_M:
        raise ValueError(f"{owner}: {name} {short(list(point))} is beyond the planar range "
                         f"of +-{MAX_COORDINATE_M:g} m (convert map coordinates with "
                         "earlybird convert --from geojson)")


@dataclass(frozen=True)
class Drone:
    """One drone: its home depot (metres), battery per flight, cruise speed."""

    id: str
    depot: tuple[float, float]
    battery: float
    speed_mps: float
    rounds_available: tuple[int, int] | None = None
    """[first, last] (1-based, inclusive): the rounds it may fly in (a mission
    in progress: lost after round k means last = k, joined in round k means
    first = k); None: every round. first = last + 1: no round at all."""
    max_airspeed_mps: float | None = None
    """The fastest it can fly through the air (wind); None: no limit."""
    landing: tuple[float, float] | None = None
    """Where each of its flights ends (a recovery point, formats.md "landing
    elsewhere"); the drone is carried back to its depot between flights.
    None: the depot."""

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not self.id:
            raise ValueError(f"drone id must be a non-empty string, got {short(self.id)}")
        owner = f"drone {short(self.id)}"
        limit = self.max_airspeed_mps
        if limit is not None and (not _finite(limit) or not _finite(self.speed_mps)
                                  or limit < self.speed_mps):
            raise ValueError(f"{owner}: max_airspeed_mps must be a number >= speed_mps "
                             f"({short(self.speed_mps)}), got {short(limit)}")
        _check_point(owner, "depot", self.depot)
        if self.landing is not None:
            if not isinstance(self.landing, (tuple, list)):
                raise ValueError(f"{owner}: landing must be [x, y], got {short(self.landing)}")
            point: Any = tuple(self.landing)
            _check_point(owner, "landing", point)
            object.__setattr__(self, "landing", (float(self.landing[0]),
                                                 float(self.landing[1])))
        window = self.rounds_available
        if window is not None:
            if (not isinstance(window, (tuple, list)) or len(window) != 2
                    or not all(isinstance(v, int) and not isinstance(v, bool) for v in window)
                    or window[0] < 1 or window[1] < window[0] - 1):
                raise ValueError(f"{owner}: rounds_available must be [first, last] with "
                                 f"1 <= first <= last + 1, got {short(window)}")
            object.__setattr__(self, "rounds_available", (int(window[0]), int(window[1])))
        for name in ("battery", "speed_mps"):
            value = getattr(self, name)
            if not _finite(value) or value <= 0:
                raise ValueError(f"{owner}: {name} must be > 0, got {short(value)}")


@dataclass(frozen=True)
class Target:
    """One target point (metres), its hover (inspection) time and its value."""

    id: str
    xy: tuple[float, float]
    hover_s: float = 0.0
    value: float = 1.0
    release_round: int = 1
    """The first round it may be inspected in (it became known during the mission)."""
    area: str | None = None
    """The search area this inspection point belongs to (:mod:`earlybird.model.areas`)."""
    radius_m: float | None = None
    """The radius of the ground disc its inspection sees."""

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not self.id:
            raise ValueError(f"target id must be a non-empty string, got {short(self.id)}")
        owner = f"target {short(self.id)}"
        if self.area is not None and (not isinstance(self.area, str) or not self.area):
            raise ValueError(f"{owner}: area must be a non-empty string, got {short(self.area)}")
        if self.radius_m is not None and (not _finite(self.radius_m) or self.radius_m <= 0):
            raise ValueError(f"{owner}: radius_m must be > 0, got {short(self.radius_m)}")
        _check_point(owner, "xy", self.xy)
        if (not isinstance(self.release_round, int) or isinstance(self.release_round, bool)
                or self.release_round < 1):
            raise ValueError(f"{owner}: release_round must be an integer >= 1, got "
                             f"{short(self.release_round)}")
        for name in ("hover_s", "value"):
            value = getattr(self, name)
            if not _finite(value) or value < 0:
                raise ValueError(f"{owner}: {name} must be >= 0, got {short(value)}")
