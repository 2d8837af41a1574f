"""Energy models: how much battery a flight consumes.

An energy model is anything with the :class:`EnergyModel` shape. Solvers and
the checker only ever call :meth:`EnergyModel.tour_energy` with the two
sufficient statistics of a closed flight (metres flown and seconds hovered),
vectorised over many flights at once.

Every model must be non-decreasing in both arguments. A model that is
linear in them for each drone may also offer
``linear_coefficients(drone) -> (a, b)`` (energy = a * hover_s + b * metres);
the ``ils`` solver needs that form. With Euclidean
distances (triangle inequality) this makes a flight's energy non-increasing
when targets are removed from it and the rest is flown in the same order
("shortcutting"), which pruning (Algorithm 1, line 9) and the inclusion-
maximal candidate argument in :mod:`earlybird.tours.candidates` rely on.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from earlybird.model.fleet import Drone

if TYPE_CHECKING:
    from earlybird.model.scenario import Scenario


@runtime_checkable
class EnergyModel(Protocol):
    """Energy of closed flights, vectorised.

    Implementations are immutable, non-decreasing in ``distance_m`` and
    ``hover_s``, and serialise to the scenario's ``energy`` object.
    """

    @property
    def name(self) -> str:
        """The scenario's ``energy.model`` value."""
        ...

    def tour_energy(
        self, distance_m: ArrayLike, hover_s: ArrayLike, drone: Drone
    ) -> NDArray[np.float64]:
        """Energy of flights that fly ``distance_m`` metres and hover ``hover_s`` s."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """The scenario JSON ``energy`` object for this model."""
        ...


@dataclass(frozen=True)
class LinearEnergy:
    """The paper's model (Sec. V-A): E(p) = a * sum(hover_s) + b * metres.

    Parameters
    ----------
    hover_cost
        ``a``, energy units per second of hovering at a target.
    distance_cost
        ``b``, energy units per metre flown.
    climb_cost, descent_cost
        Energy units per metre climbed and per metre descended over terrain
        (``formats.md``, "Optional keys: terrain"); nothing without terrain.
    """

    hover_cost: float = 1.0
    distance_cost: float = 1.0
    climb_cost: float = 0.0
    descent_cost: float = 0.0

    @property
    def name(self) -> str:
        return "linear"

    def __post_init__(self) -> None:
        for field in ("hover_cost", "distance_cost", "climb_cost", "descent_cost"):
            value = getattr(self, field)
            if not _is_number(value) or not math.isfinite(value) or value < 0:
                raise ValueError(f"energy.{field}: must be a number >= 0, got {value!r}")

    def tour_energy(
        self, distance_m: ArrayLike, hover_s: ArrayLike, drone: Drone
    ) -> NDArray[np.float64]:
        return self.hover_cost * np.asarray(hover_s, dtype=float) + (
            self.distance_cost * np.asarray(distance_m, dtype=float)
        )

    def linear_coefficients(self, drone: Drone) -> tuple[float, float]:
        """(a, b): the same for every drone."""
        return self.hover_cost, self.distance_cost

    def climb_costs(self, drone: Drone) -> tuple[float, float]:
        """(energy per metre climbed, per metre descended): the same for every drone."""
        return self.climb_cost, self.descent_cost

    def hover_rate(self, wind_speed_mps: ArrayLike, drone: Drone) -> NDArray[np.float64]:
        """Energy per second of hovering in a wind of this speed: ``hover_cost``."""
        return np.full(np.shape(wind_speed_mps), self.hover_cost)

    def ground_metre_rate(self, airspeed_mps: ArrayLike, drone: Drone) -> NDArray[np.float64]:
        """Energy per ground metre flown at the drone's ground speed s when that
        needs airspeed V: ``distance_cost * V / s`` (metres through the air)."""
        return self.distance_cost * np.asarray(airspeed_mps, dtype=float) / drone.speed_mps

    def to_dict(self) -> dict[str, Any]:
        climb = {key: getattr(self, key) for key in ("climb_cost", "descent_cost")
                 if getattr(self, key)}
        return {
            "model": "linear",
            "hover_cost": self.hover_cost,
            "distance_cost": self.distance_cost,
        } | climb


from earlybird.validate import is_number as _is_number  # noqa: E402


def _linear_from_dict(spec: Mapping[str, Any]) -> LinearEnergy:
    from earlybird.validate import check_keys

    names = ("hover_cost", "distance_cost", "climb_cost", "descent_cost")
    check_keys(spec, ("model", *names), "energy", strict=True)
    kwargs: dict[str, float] = {}
    for field in names:
        if field in spec:
            value = spec[field]
            if not _is_number(value):
                raise ValueError(f"energy.{field}: must be a number, got {value!r}")
            kwargs[field] = float(value)
    return LinearEnergy(**kwargs)


ENERGY_MODELS: dict[str, Callable[[Mapping[str, Any]], EnergyModel]] = {
    "linear": _linear_from_dict,
}
"""Known energy models by their scenario ``energy.model`` name."""


def energy_model_from_dict(spec: Mapping[str, Any] | None) -> EnergyModel:
    """Build the energy model a scenario's ``energy`` object names.

    Raises
    ------
    ValueError
        For an unknown model name or a bad parameter, naming the field.
    """
    if spec is None:
        return LinearEnergy()
    if not isinstance(spec, Mapping):
        raise ValueError(f"energy: must be an object, got {spec!r}")
    name = spec.get("model", "linear")
    if name not in ENERGY_MODELS:
        known = ", ".join(sorted(ENERGY_MODELS))
        raise ValueError(f"energy.model: unknown model {name!r} (known: {known})")
    return ENERGY_MODELS[name](spec)


@dataclass(frozen=True)
class RotaryWingEnergy:
    """Rotary-wing power model of Zeng, Xu and Zhang (IEEE Trans. Wireless
    Commun. 18(4), 2019, DOI 10.1109/TWC.2019.2902559, Eq. (12)), in Wh.

    Propulsion power at airspeed V (W)::

        P(V) = P0 (1 + 3 V^2 / U_tip^2)
             + Pi (sqrt(1 + V^4 / (4 v0^4)) - V^2 / (2 v0^2))^(1/2)
             + 1/2 d0 rho s A V^3

    with blade profile power P0 = delta / 8 rho s A Omega^3 R^3, induced
    power Pi = (1 + k) W^(3/2) / sqrt(2 rho A), tip speed U_tip = Omega R and
    mean induced velocity in hover v0 = sqrt(W / (2 rho A)). Hovering costs
    P(0) = P0 + Pi. A flight of ``distance_m`` at the drone's cruise speed V
    and ``hover_s`` seconds of hovering then takes
    (P(V) distance / V + P(0) hover) / efficiency joules of battery energy;
    the model reports it in watt-hours, divided by (1 - reserve) so that a
    flight is feasible when it leaves ``reserve`` of the battery unused.
    Batteries of scenarios using this model are in Wh.

    Parameters (SI units): ``mass_kg``, ``rotor_radius_m`` R, ``disc_area_m2``
    A (all rotors), ``rotor_speed_rad_s`` Omega, ``solidity`` s,
    ``profile_drag`` delta, ``fuselage_drag_ratio`` d0, ``induced_correction``
    k, ``air_density`` rho, ``efficiency`` (battery to rotor power),
    ``reserve`` (fraction of the battery kept back).
    """

    mass_kg: float = 1.388
    rotor_radius_m: float = 0.12
    disc_area_m2: float = 0.181
    rotor_speed_rad_s: float = 628.0
    solidity: float = 0.05
    profile_drag: float = 0.012
    fuselage_drag_ratio: float = 0.6
    induced_correction: float = 0.1
    air_density: float = 1.225
    efficiency: float = 0.5
    reserve: float = 0.2
    climb_efficiency: float | None = None
    """The efficiency of climbing (battery to potential energy), when it was
    fitted apart (``earlybird calibrate`` on logs that climb); None: ``efficiency``."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "climb_efficiency" and value is None:
                continue
            if not _is_number(value) or not math.isfinite(value):
                raise ValueError(f"energy.{f.name}: must be a number, got {value!r}")
            if f.name == "reserve":
                if not 0 <= value < 1:
                    raise ValueError(f"energy.reserve: must be in [0, 1), got {value!r}")
            elif f.name in ("efficiency", "climb_efficiency"):
                if not 0 < value <= 1:
                    raise ValueError(f"energy.{f.name}: must be in (0, 1], got {value!r}")
            elif f.name == "fuselage_drag_ratio":
                if value < 0:
                    raise ValueError(f"energy.{f.name}: must be >= 0, got {value!r}")
            elif value <= 0:
                raise ValueError(f"energy.{f.name}: must be > 0, got {value!r}")

    @property
    def name(self) -> str:
        return "rotary-wing"

    def power_w(self, speed_mps: Any) -> Any:
        """Propulsion power (W) at airspeed ``speed_mps`` (a number or an
        array), Eq. (12)."""
        rho, s, area = self.air_density, self.solidity, self.disc_area_m2
        omega, radius = self.rotor_speed_rad_s, self.rotor_radius_m
        weight = self.mass_kg * 9.80665
        p0 = self.profile_drag / 8 * rho * s * area * omega**3 * radius**3
        pi = (1 + self.induced_correction) * weight**1.5 / math.sqrt(2 * rho * area)
        tip = omega * radius
        v0 = math.sqrt(weight / (2 * rho * area))
        v = np.asarray(speed_mps, dtype=float)
        # sqrt(1 + x^2) - x with x = v^2 / (2 v0^2), written as 1 / (sqrt(1 + x^2) + x):
        # the same number without the cancellation at high airspeed
        x = v**2 / (2 * v0**2)
        induced = np.sqrt(1.0 / (np.sqrt(1 + x**2) + x))
        out = (p0 * (1 + 3 * v**2 / tip**2) + pi * induced
               + 0.5 * self.fuselage_drag_ratio * rho * s * area * v**3)
        return float(out) if out.ndim == 0 else out

    def hover_rate(self, wind_speed_mps: ArrayLike, drone: Drone) -> NDArray[np.float64]:
        """Wh per second of holding position in a wind of speed |W|: the power
        at airspeed |W| (a hovering drone flies through the moving air)."""
        return np.asarray(self.power_w(wind_speed_mps), dtype=float) * self._scale

    def ground_metre_rate(self, airspeed_mps: ArrayLike, drone: Drone) -> NDArray[np.float64]:
        """Wh per ground metre at the drone's ground speed s needing airspeed
        V: P(V) * (1 / s seconds a metre)."""
        return (np.asarray(self.power_w(airspeed_mps), dtype=float) / drone.speed_mps
                * self._scale)

    @property
    def _scale(self) -> float:
        """Watts over seconds to watt-hours of battery (efficiency, reserve)."""
        return 1.0 / (3600.0 * self.efficiency * (1.0 - self.reserve))

    def climb_costs(self, drone: Drone) -> tuple[float, float]:
        """(Wh per metre climbed, per metre descended) over terrain.

        Climbing at vertical speed v_c takes the power m g v_c / efficiency
        on top of the level flight's, for h / v_c seconds: m g h / efficiency
        joules for h metres whatever the speed (the potential energy gained,
        through the battery's efficiency, or ``climb_efficiency`` when one
        was fitted), in Wh of the battery after the reserve like the other
        terms. Descending is charged as level flight: no energy is
        recovered. Durations stay horizontal (formats.md).
        """
        efficiency = self.climb_efficiency or self.efficiency
        return self.mass_kg * 9.80665 / (3600.0 * efficiency * (1.0 - self.reserve)), 0.0

    def linear_coefficients(self, drone: Drone) -> tuple[float, float]:
        """(Wh per second of hover, Wh per metre at the drone's cruise speed)."""
        scale = self._scale
        return self.power_w(0.0) * scale, self.power_w(drone.speed_mps) / drone.speed_mps * scale

    def tour_energy(self, distance_m: ArrayLike, hover_s: ArrayLike, drone: Drone
                    ) -> NDArray[np.float64]:
        a, b = self.linear_coefficients(drone)
        return a * np.asarray(hover_s, dtype=float) + b * np.asarray(distance_m, dtype=float)

    def to_dict(self) -> dict[str, Any]:
        return {"model": "rotary-wing", **{f.name: getattr(self, f.name) for f in fields(self)
                                           if getattr(self, f.name) is not None}}


ROTARY_WING_PRESETS: dict[str, dict[str, float]] = {
    # A DJI Phantom 4 Pro class quadcopter: 1.388 kg, four 9.45-inch rotors,
    # about 180 W in hover with efficiency 0.5, so an 89 Wh battery lasts
    # about 30 minutes; 20 % reserve.
    "phantom4pro": {},
}


def _rotary_from_dict(spec: Mapping[str, Any]) -> RotaryWingEnergy:
    preset = spec.get("preset", "phantom4pro")
    if preset not in ROTARY_WING_PRESETS:
        raise ValueError(f"energy.preset: unknown preset {preset!r} "
                         f"(known: {', '.join(ROTARY_WING_PRESETS)})")
    known = {f.name for f in fields(RotaryWingEnergy)}
    unknown = set(spec) - known - {"model", "preset"}
    if unknown:
        raise ValueError(f"energy: unknown parameter(s) {', '.join(sorted(unknown))} "
                         f"(known: {', '.join(sorted(known))})")
    params = {**ROTARY_WING_PRESETS[preset], **{k: v for k, v in spec.items() if k in known}}
    return RotaryWingEnergy(**params)


ENERGY_MODELS["rotary-wing"] = _rotary_from_dict


def linear_form(scenario: Scenario) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per-drone (a, b) with energy = a * hover_s + b * metres, exactly.

    Raises
    ------
    ValueError
        When the scenario's model offers no ``linear_coefficients``.
    """
    coefficients = getattr(scenario.energy, "linear_coefficients", None)
    if coefficients is None:
        raise ValueError(
            f"energy.model: this method needs an energy model linear in hover seconds and "
            f"metres (with linear_coefficients), got {scenario.energy.name!r}")
    pairs = [coefficients(d) for d in scenario.drones]
    return (np.array([p[0] for p in pairs], dtype=float),
            np.array([p[1] for p in pairs], dtype=float))
