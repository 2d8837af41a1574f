"""Wind: the forecast a plan must hold in, and the wind triangle.

The scenario's optional ``wind`` key (``formats.md``, "Optional keys: wind"):
a nominal wind, an ``ensemble`` of other winds every flight must also
survive, or one such forecast per round (``by_round``). A drone flies every
leg at its ground speed s along the leg's path (straight, or around the
no-fly zones); on a straight piece of length L and unit direction h, in air
moving with velocity W, it needs the air velocity v = s h - W. So it flies
L |v| / s metres through the air at airspeed |v|, and legs are directed:
a -> b and b -> a differ.

Energy in wind comes from the energy model's two rates
(:meth:`~earlybird.model.energy.LinearEnergy.hover_rate` and
:meth:`~earlybird.model.energy.LinearEnergy.ground_metre_rate`): a flight
costs ``hover_rate(|W|) * hover seconds + sum over pieces of L *
ground_metre_rate(|v|)``. For the linear model that is ``hover_cost * hover
+ distance_cost * metres through the air``, as the spec says.

This module holds the forecast's value objects (:class:`WindVector`,
:class:`RoundWind`, :class:`Wind`) and the wind triangle
(:func:`airspeeds_and_lengths`). The energies of legs in wind are
:mod:`earlybird.model.wind_costs`'s; the JSON form is read by
:mod:`earlybird.io.wind`; the bounds' calm relaxation is
:mod:`earlybird.bounds.relaxation`'s; the sentences about a forecast are
:mod:`earlybird.report.sentences`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from earlybird.errors import short
from earlybird.validate import is_finite_number as _finite

ERROR_MEMBERS = 8
"""Ensemble members a forecast error adds (:meth:`RoundWind.spread`): every 45 degrees."""

MAX_ERROR_MPS = 50.0
"""The largest forecast error :meth:`RoundWind.spread` takes (a storm's worth)."""

MAX_WIND_MPS = 100.0
"""The strongest wind a forecast may name (m/s; the strongest gusts ever
measured are about 113 m/s, and no drone flies in a tenth of that): beyond
it a speed is a typo, and energies would overflow."""

MAX_ENSEMBLE = 64
"""Most ensemble members a round's forecast may have."""

MAX_WIND_MATRIX_BYTES = 3 * 2**30
"""Most memory the directed leg-energy matrices of a windy scenario may take:
per drone class and round forecast, one (S, S) matrix of float64 per member,
their maximum and the search kernels' copy (S stops)."""


@dataclass(frozen=True)
class WindVector:
    """A wind: its speed and the direction it blows FROM, degrees clockwise
    from north (+y), as weather reports give it."""

    speed_mps: float = 0.0
    from_deg: float = 0.0

    def __post_init__(self) -> None:
        if not _finite(self.speed_mps) or not 0 <= self.speed_mps <= MAX_WIND_MPS:
            raise ValueError(f"speed_mps: must be a number in [0, {MAX_WIND_MPS:g}] m/s, got "
                             f"{short(self.speed_mps)}")
        if not _finite(self.from_deg) or not 0 <= self.from_deg < 360:
            raise ValueError(f"from_deg: must be in [0, 360), got {short(self.from_deg)}")

    @property
    def velocity(self) -> tuple[float, float]:
        """W = -speed * (sin from, cos from): where the air moves (x east, y north)."""
        rad = math.radians(self.from_deg)
        return (-self.speed_mps * math.sin(rad), -self.speed_mps * math.cos(rad))

    @classmethod
    def from_velocity(cls, vx: float, vy: float) -> WindVector:
        """The wind whose air moves with velocity (vx, vy) (x east, y north)."""
        speed = math.hypot(vx, vy)
        if speed == 0:
            return cls(0.0, 0.0)
        degrees = math.degrees(math.atan2(-vx, -vy)) % 360.0
        return cls(speed, degrees if degrees < 360.0 else 0.0)  # -tiny % 360 is 360.0

    def to_dict(self) -> dict[str, float]:
        return {"speed_mps": self.speed_mps, "from_deg": self.from_deg}


@dataclass(frozen=True)
class RoundWind:
    """The forecast for one round: the nominal wind and its ensemble."""

    nominal: WindVector = WindVector()
    ensemble: tuple[WindVector, ...] = ()

    @property
    def members(self) -> tuple[WindVector, ...]:
        """The nominal wind first, then the ensemble."""
        return (self.nominal, *self.ensemble)

    @property
    def velocities(self) -> NDArray[np.float64]:
        """(members, 2) air velocities, the nominal first."""
        return np.array([m.velocity for m in self.members], dtype=float).reshape(-1, 2)

    @property
    def calm(self) -> bool:
        return all(m.speed_mps == 0 for m in self.members)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = self.nominal.to_dict()
        if self.ensemble:
            out["ensemble"] = [m.to_dict() for m in self.ensemble]
        return out

    def spread(self, error_mps: float, members: int = ERROR_MEMBERS,
               gust_mps: float = 0.0) -> RoundWind:
        """This forecast with ``members`` more winds, every 360 / ``members``
        degrees from north around the nominal one, on the polygon whose
        inscribed circle has radius ``error_mps + gust_mps``: its vertices lie
        (error + gust) / cos(180 deg / members) off the nominal wind (8:
        1.082 times).

        What it guarantees (docs/wind.md, "What a plan survives"): with the
        linear energy model a flight's energy is convex in a wind that holds
        for the whole flight (a sum of |s h - W|), so a flight that fits under
        the vertices fits under every such wind inside their polygon, hence
        under every wind within error + gust of the nominal one. A wind that
        changes during a flight (gusts from leg to leg) within that circle
        costs at most distance_cost * (error + gust) * (seconds along legs)
        more than the nominal wind (|s h - W| moves by at most |dW|)."""
        for name, value in (("error_mps", error_mps), ("gust_mps", gust_mps)):
            if not _finite(value) or value < 0:
                raise ValueError(f"{name}: must be a number >= 0, got {short(value)}")
            if value > MAX_ERROR_MPS:
                raise ValueError(f"{name}: at most {MAX_ERROR_MPS:g} m/s, got {short(value)}")
        radius = error_mps + gust_mps
        if radius == 0:
            return self
        if len(self.ensemble) + members > MAX_ENSEMBLE:
            raise ValueError(f"ensemble: at most {MAX_ENSEMBLE} members, got "
                             f"{len(self.ensemble)} and {members} more for the error")
        vertex = radius / math.cos(math.pi / members)  # the circle of the radius inside
        wx, wy = self.nominal.velocity
        extra = tuple(WindVector.from_velocity(
            wx + vertex * math.sin(2 * math.pi * k / members),
            wy + vertex * math.cos(2 * math.pi * k / members)) for k in range(members))
        return RoundWind(self.nominal, (*self.ensemble, *extra))


@dataclass(frozen=True)
class Wind:
    """A scenario's wind: one forecast for every round, or one per round."""

    nominal: RoundWind = RoundWind()
    by_round: tuple[RoundWind, ...] | None = None

    def at(self, round_index: int) -> RoundWind:
        """The forecast of round ``round_index + 1``."""
        if self.by_round is not None:
            return self.by_round[round_index]
        return self.nominal

    @property
    def calm(self) -> bool:
        """No wind in any member of any round."""
        rounds = self.by_round if self.by_round is not None else (self.nominal,)
        return all(r.calm for r in rounds)

    @property
    def max_speed_mps(self) -> float:
        rounds = self.by_round if self.by_round is not None else (self.nominal,)
        return max(m.speed_mps for r in rounds for m in r.members)

    def to_dict(self) -> dict[str, Any]:
        out = self.nominal.to_dict()
        if self.by_round is not None:
            out["by_round"] = [r.to_dict() for r in self.by_round]
        return out

    def spread(self, error_mps: float, members: int = ERROR_MEMBERS,
               gust_mps: float = 0.0) -> Wind:
        """Every round's forecast with its error members (:meth:`RoundWind.spread`)."""
        by_round = (None if self.by_round is None
                    else tuple(r.spread(error_mps, members, gust_mps) for r in self.by_round))
        return Wind(self.nominal.spread(error_mps, members, gust_mps), by_round)

    def with_rounds_from(self, after_round: int, forecast: Wind, rounds: int) -> Wind:
        """This wind for rounds 1..after_round, ``forecast`` for the later ones
        (a ``wind`` event): always carried as ``by_round``."""
        kept = [self.at(k) for k in range(after_round)]
        later = [forecast.at(k) if forecast.by_round is None else forecast.by_round[k]
                 for k in range(rounds - after_round)]
        return Wind(nominal=self.nominal, by_round=tuple(kept + later))


def airspeeds_and_lengths(pieces: NDArray[np.float64], speed_mps: float,
               velocities: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Airspeeds and ground lengths of straight pieces in each wind.

    ``pieces``: (..., 2) ground displacements; ``velocities``: (J, 2). Returns
    (airspeed (J, ...), length (...)): the airspeed |s h - W| each piece needs
    in each wind, and its ground length (metres through the air = length *
    airspeed / s).
    """
    length = np.hypot(pieces[..., 0], pieces[..., 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        hx = np.where(length > 0, pieces[..., 0] / length, 0.0)
        hy = np.where(length > 0, pieces[..., 1] / length, 0.0)
    wx = velocities[:, 0].reshape((-1,) + (1,) * length.ndim)
    wy = velocities[:, 1].reshape((-1,) + (1,) * length.ndim)
    airspeed = np.hypot(speed_mps * hx - wx, speed_mps * hy - wy)
    return airspeed, length
