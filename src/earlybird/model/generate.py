"""Random scenarios in the settings of the paper's evaluation (Sec. V-D)."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from earlybird.model.airspace import Airspace, Zone
from earlybird.model.energy import LinearEnergy
from earlybird.model.scenario import Drone, Scenario, Target
from earlybird.model.terrain import Terrain
from earlybird.model.wind import RoundWind, Wind, WindVector


@dataclass(frozen=True)
class ScenarioParams:
    """Everything :func:`generate_scenario` varies; every field is overridable.

    Targets are uniform in a ``side_m`` x ``side_m`` square with its lower
    left corner at the origin; depots are evenly spaced along the bottom side,
    ``depot_offset_m`` below it (0: on the border). ``no_fly`` zones (from
    their own random stream: the same seed gives the same targets with and
    without them, but for those that fall inside a zone, drawn again) are
    polygons of 5-12 vertices and 60-300 m across, convex and star-shaped
    (non-convex) in turn, never over a depot.
    """

    targets: int = 650
    drones: int = 5
    side_m: float = 2000.0
    depot_offset_m: float = 100.0
    hover_s: float = 5.0
    rounds: int = 20
    speed_mps: float = 8.0
    battery: float = 7200.0
    hover_cost: float = 1.0
    distance_cost: float = 1.0
    weights: str = "ac"
    recharge_s: float = 0.0
    no_fly: int = 0
    wind: tuple[float, float] | None = None
    """(speed m/s, from degrees): a nominal wind for every round."""
    wind_error_mps: float = 0.0
    """The forecast's error: eight ensemble members around the nominal wind,
    every 45 degrees, so that every wind this far off it is covered
    (:meth:`RoundWind.spread`); needs ``wind``."""
    wind_gust_mps: float = 0.0
    """Gusts on top of the error: the members cover error + gust (:meth:`RoundWind.spread`)."""
    relief_m: float = 0.0
    """Synthetic hills and hollows (from their own random stream) this high
    from the lowest ground to the highest, flown ``agl_m`` above; 0: flat."""
    agl_m: float = 60.0
    """Over ``relief_m``: the height above the ground flights follow."""
    climb_cost: float = 0.0
    """Energy per metre climbed (the linear model's ``climb_cost``)."""
    descent_cost: float = 0.0
    """Energy per metre descended."""


PRESETS: dict[str, ScenarioParams] = {
    # Sec. V-D defaults: 5 drones, 2000 m square, depots 100 m outside one
    # side, hover 5 s, N = 20, 8 m/s, battery for 7200 m of flight.
    "paper": ScenarioParams(),
    # Figs. 1-3: 600 m square, 3 drones on the bottom border, 50 targets,
    # a battery for about 2000 m of flight.
    "fig1": ScenarioParams(targets=50, drones=3, side_m=600.0, depot_offset_m=0.0,
                           battery=2000.0),
    # Fig. 12: 10 drones, otherwise the defaults (50 to 300 targets).
    "fig12": ScenarioParams(targets=100, drones=10),
}


def preset_params(preset: str, **overrides: Any) -> ScenarioParams:
    """The parameters of ``preset`` with ``overrides``; an unknown preset or
    parameter is a ValueError that lists the known ones.
    """
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r} (known: {', '.join(PRESETS)})")
    known = {f.name for f in fields(ScenarioParams)}
    unknown = set(overrides) - known
    if unknown:
        raise ValueError(f"unknown scenario parameter(s): {', '.join(sorted(unknown))}")
    return replace(PRESETS[preset], **{k: v for k, v in overrides.items() if v is not None})


def generate_scenario(preset: str = "paper", seed: int = 0, **overrides: Any) -> Scenario:
    """A random scenario of ``preset`` with ``overrides`` (same seed, same scenario).

    Parameters
    ----------
    preset
        A name in :data:`PRESETS`: the paper's scenarios (``paper``, ``fig1``...).
    seed
        The random seed.
    **overrides
        Fields of :class:`ScenarioParams` (``targets``, ``drones``, ``rounds``,
        ``battery``, ``wind``, ``no_fly``...).

    Raises
    ------
    ValueError
        For an unknown preset or parameter, or a bad value, naming it.
    """
    p = preset_params(preset, **overrides)
    if p.targets < 1 or p.drones < 1:
        raise ValueError(f"targets and drones must be >= 1, got {p.targets}, {p.drones}")
    if not p.side_m > 0:
        raise ValueError(f"side_m: must be > 0, got {p.side_m}")
    if not (np.isfinite(p.relief_m) and 0 <= p.relief_m <= 9000):
        raise ValueError(f"relief_m: must be in [0, 9000] m, got {p.relief_m}")
    if p.no_fly < 0:
        raise ValueError(f"no_fly: must be >= 0, got {p.no_fly}")
    for name in ("wind_error_mps", "wind_gust_mps"):
        if getattr(p, name) and p.wind is None:
            raise ValueError(f"{name}: {getattr(p, name):g} needs a nominal wind to be "
                             "off (wind, --wind SPEED,FROM)")
    from earlybird.model.limits import MAX_DRONES, MAX_ROUNDS, MAX_TARGETS, MAX_ZONES

    for what, count, limit in (("targets", p.targets, MAX_TARGETS),
                               ("drones", p.drones, MAX_DRONES),
                               ("rounds", p.rounds, MAX_ROUNDS),
                               ("no_fly", p.no_fly, MAX_ZONES)):
        if count > limit:  # before anything is drawn
            raise ValueError(f"{what}: at most {limit:,}, got {count:,}")
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, p.side_m, size=(p.targets, 2))
    drones = tuple(
        Drone(
            id=f"u{k + 1}",
            depot=(float(p.side_m * (k + 0.5) / p.drones), -float(p.depot_offset_m)),
            battery=float(p.battery),
            speed_mps=float(p.speed_mps),
        )
        for k in range(p.drones)
    )
    airspace = None
    if p.no_fly:
        airspace, xy = _no_fly_zones(p, seed, xy.round(3), np.array([d.depot for d in drones]))
    targets = tuple(
        Target(id=f"t{i + 1}", xy=(float(x), float(y)), hover_s=float(p.hover_s))
        for i, (x, y) in enumerate(xy.round(3))
    )
    return Scenario(
        drones=drones,
        targets=targets,
        rounds=int(p.rounds),
        weights=p.weights,
        energy=LinearEnergy(hover_cost=float(p.hover_cost),
                            distance_cost=float(p.distance_cost),
                            climb_cost=float(p.climb_cost), descent_cost=float(p.descent_cost)),
        recharge_s=float(p.recharge_s),
        name=f"{preset}-{p.targets}-seed{seed}" + (f"-nofly{p.no_fly}" if p.no_fly else "")
        + (f"-wind{p.wind[0]:g}" if p.wind else "")
        + (f"-relief{p.relief_m:g}" if p.relief_m else ""),
        airspace=airspace,
        terrain=_hills(p, seed) if p.relief_m else None,
        wind=None if p.wind is None else _spread(_nominal(p.wind), p.wind_error_mps,
                                                  p.wind_gust_mps),
    )


def _hills(p: ScenarioParams, seed: int) -> Terrain:
    """Ground over the square and its depots (a margin of a tenth of the side
    around them): 300 m above sea level plus eight Gaussian hills and
    hollows from their own random stream, scaled to ``p.relief_m`` from the
    lowest sample to the highest; samples every side / 100 (at least 10 m)."""
    rng = np.random.default_rng([seed, 11])
    margin = max(0.1 * p.side_m, 2.0 * p.depot_offset_m)
    cell = max(10.0, p.side_m / 100.0)
    n = int(np.ceil((p.side_m + 2 * margin) / cell)) + 1
    x = -margin + np.arange(n) * cell
    xx, yy = np.meshgrid(x, x)
    h = np.zeros_like(xx)
    for _ in range(8):
        cx, cy = rng.uniform(0.0, p.side_m, size=2)
        r = rng.uniform(p.side_m / 12, p.side_m / 4)
        h += rng.uniform(-1.0, 1.0) * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * r * r))
    h = 300.0 + p.relief_m * (h - h.min()) / max(float(np.ptp(h)), 1e-12)
    return Terrain(origin=(-margin, -margin), cell_m=cell, heights=h.round(2), agl_m=p.agl_m)


def _nominal(wind: tuple[float, float]) -> Wind:
    """The same wind in every round, from (speed m/s, from degrees)."""
    try:
        return Wind(RoundWind(WindVector(float(wind[0]), float(wind[1]))))
    except ValueError as error:  # named as in a scenario file
        raise ValueError(f"wind.{error}") from None


def _spread(wind: Any, error: Any, gust: Any) -> Any:
    """``wind`` with the forecast error's members, errors named as the parameter."""
    try:
        return wind.spread(float(error), gust_mps=float(gust))
    except (TypeError, ValueError) as exc:
        text = str(exc)
        for field, param in (("error_mps: ", "wind_error_mps"), ("gust_mps: ", "wind_gust_mps")):
            if text.startswith(field):
                raise ValueError(f"{param}: {text.removeprefix(field)}") from None
        raise ValueError(text) from None


def _no_fly_zones(p: ScenarioParams, seed: int, xy: np.ndarray, depots: np.ndarray
                  ) -> tuple[Airspace, np.ndarray]:
    """``p.no_fly`` zones clear of the depots, and the targets moved out of them."""
    from earlybird.model.airspace import shapely_module

    shapely = shapely_module()
    rng = np.random.default_rng([seed, 7])  # its own stream: targets stay as without zones
    zones: list[Zone] = []
    while len(zones) < p.no_fly:
        centre = rng.uniform(0.0, p.side_m, size=2)
        m = int(rng.integers(5, 13))
        radius = rng.uniform(30.0, 150.0)  # 60-300 m across
        angles = np.sort(rng.uniform(0.0, 2 * np.pi, size=m))
        if np.diff(np.append(angles, angles[0] + 2 * np.pi)).min() < 0.05:
            continue  # nearly coincident vertices
        star = len(zones) % 2 == 1  # convex, star-shaped, convex, ...
        radii = radius * (rng.uniform(0.45, 1.0, size=m) if star else np.ones(m))
        ring = np.column_stack([centre[0] + radii * np.cos(angles),
                                centre[1] + radii * np.sin(angles)]).round(3)
        polygon = shapely.Polygon(ring)
        if not polygon.is_valid or shapely.intersects_xy(
                polygon.buffer(20.0), depots[:, 0], depots[:, 1]).any():
            continue
        zones.append(Zone(id=f"z{len(zones) + 1}", polygon=tuple(map(tuple, ring.tolist()))))
    airspace = Airspace(no_fly=tuple(zones))
    union = airspace.zones
    shapely.prepare(union)
    xy = xy.copy()
    inside = shapely.intersects_xy(union, xy[:, 0], xy[:, 1])
    while inside.any():  # on an edge counts: keep targets strictly clear
        xy[inside] = rng.uniform(0.0, p.side_m, size=(int(inside.sum()), 2)).round(3)
        inside = shapely.intersects_xy(union, xy[:, 0], xy[:, 1])
    return airspace, xy
