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
maximal candidate argument in :mod:`earlybird.candidates` rely on.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from earlybird.scenario import Drone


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
    """

    hover_cost: float = 1.0
    distance_cost: float = 1.0

    @property
    def name(self) -> str:
        return "linear"

    def __post_init__(self) -> None:
        for field in ("hover_cost", "distance_cost"):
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

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": "linear",
            "hover_cost": self.hover_cost,
            "distance_cost": self.distance_cost,
        }


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _linear_from_dict(spec: Mapping[str, Any]) -> LinearEnergy:
    kwargs: dict[str, float] = {}
    for field in ("hover_cost", "distance_cost"):
        if field in spec:
            value = spec[field]
            if not _is_number(value):
                raise ValueError(f"energy.{field}: must be a number, got {value!r}")
            kwargs[field] = float(value)
    return LinearEnergy(**kwargs)


ENERGY_MODELS = {"linear": _linear_from_dict}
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
