"""Read and write ``earlybird.scenario/1`` and ``earlybird.plan/1`` JSON.

See ``shared/spec/formats.md``. Readers raise :class:`InputError` with one
line naming the file, the field and the bad value.
"""

from __future__ import annotations

import json
import os
from collections.abc import Collection, Mapping
from typing import Any

from earlybird.errors import InputError, short
from earlybird.io.files import atomic_write
from earlybird.io.wind import wind_from_dict
from earlybird.model.airspace import Airspace
from earlybird.model.areas import areas_from_dict
from earlybird.model.energy import energy_model_from_dict
from earlybird.model.plan import Plan, Result
from earlybird.model.scenario import Drone, Scenario, Target
from earlybird.model.terrain import terrain_from_dict
from earlybird.validate import is_finite_number, is_number

SCENARIO_FORMAT = "earlybird.scenario/1"
PLAN_FORMAT = "earlybird.plan/1"

_MISSING = object()


def _load_json(path: str | os.PathLike[str]) -> Any:
    from earlybird.io.inputs import load_json

    return load_json(path)


class _Reader:
    """Typed access to a JSON document with field paths in every error."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, message: str) -> InputError:
        return InputError(f"{self.source}: {where}: {message}")

    def get(self, obj: Mapping[str, Any], key: str, where: str, default: Any = _MISSING) -> Any:
        if key not in obj:
            if default is _MISSING:
                raise self.fail(where, f"missing key {key!r}")
            return default
        return obj[key]

    def number(self, value: Any, where: str) -> float:
        if not is_number(value):
            raise self.fail(where, f"expected a number, got {short(value)}")
        if not is_finite_number(value):
            raise self.fail(where, f"expected a finite number, got {short(value)}")
        return float(value)

    def point(self, value: Any, where: str) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(where, f"expected [x, y], got {short(value)}")
        return (self.number(value[0], f"{where}[0]"), self.number(value[1], f"{where}[1]"))

    def string(self, value: Any, where: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(where, f"expected a non-empty string, got {short(value)}")
        return value

    def obj(self, value: Any, where: str) -> Mapping[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(where, f"expected an object, got {short(value)}")
        return value

    def array(self, value: Any, where: str) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(where, f"expected a list, got {short(value)}")
        return value


SCENARIO_KEYS = ("format", "name", "rounds", "weights", "energy", "recharge_s", "drones",
                 "targets", "no_fly", "boundary", "wind", "areas", "geo", "terrain")
DRONE_KEYS = frozenset(("id", "depot", "battery", "speed_mps", "rounds_available",
                        "max_airspeed_mps", "landing"))
TARGET_KEYS = frozenset(("id", "xy", "hover_s", "value", "release_round", "area", "radius_m"))
NOT_YET: dict[str, str] = {}
"""Keys of formats.md this version cannot honour: refused, never dropped."""


def _keys(r: _Reader, obj: Mapping[str, Any], known: Collection[str], where: str) -> None:
    from earlybird.validate import check_keys

    try:
        check_keys(obj, known, where, unsupported=NOT_YET, source=r.source)
    except ValueError as exc:
        raise InputError(f"{r.source}: {exc}") from None


def scenario_from_dict(data: Any, source: str = "<scenario>") -> Scenario:
    """Build a :class:`Scenario` from its JSON object, checking every field.

    Keys formats.md defines that this version cannot honour (none now) and
    misspellings of known keys are refused; other
    unknown keys (another tool's) are ignored with an
    :class:`~earlybird.validate.InputWarning`."""
    r = _Reader(source)
    data = r.obj(data, "scenario")
    _keys(r, data, SCENARIO_KEYS, "")
    fmt = r.get(data, "format", "format")
    if fmt != SCENARIO_FORMAT:
        raise r.fail("format", f"expected {SCENARIO_FORMAT!r}, got {short(fmt)}")
    rounds = r.get(data, "rounds", "rounds")
    if isinstance(rounds, bool) or not isinstance(rounds, int):
        raise r.fail("rounds", f"expected an integer, got {short(rounds)}")
    weights = r.get(data, "weights", "weights", "ac")
    if isinstance(weights, list):
        weights = tuple(r.number(w, f"weights[{k}]") for k, w in enumerate(weights))
    elif not isinstance(weights, str):
        raise r.fail("weights", f"expected 'ac', 'tc' or a list, got {short(weights)}")
    drones = []
    for k, item in enumerate(r.array(r.get(data, "drones", "drones"), "drones")):
        where = f"drones[{k}]"
        item = r.obj(item, where)
        if not set(item) <= set(DRONE_KEYS):
            _keys(r, item, DRONE_KEYS, where)
        drones.append(_build(r, where, lambda item=item, where=where: Drone(
            id=r.string(r.get(item, "id", where), f"{where}.id"),
            depot=r.point(r.get(item, "depot", where), f"{where}.depot"),
            battery=r.number(r.get(item, "battery", where), f"{where}.battery"),
            speed_mps=r.number(r.get(item, "speed_mps", where), f"{where}.speed_mps"),
            rounds_available=_window(r, item, where),
            max_airspeed_mps=(r.number(item["max_airspeed_mps"], f"{where}.max_airspeed_mps")
                              if "max_airspeed_mps" in item else None),
            landing=(r.point(item["landing"], f"{where}.landing") if "landing" in item
                     else None),
        )))
    targets = []
    extra: dict[str, int] = {}  # an unknown target key, where it first appears
    for k, item in enumerate(r.array(r.get(data, "targets", "targets"), "targets")):
        where = f"targets[{k}]"
        item = r.obj(item, where)
        for key in item.keys() - TARGET_KEYS:  # (one check, one warning a key)
            extra.setdefault(key, k)
        targets.append(_build(r, where, lambda item=item, where=where: Target(
            id=r.string(r.get(item, "id", where), f"{where}.id"),
            xy=r.point(r.get(item, "xy", where), f"{where}.xy"),
            hover_s=r.number(r.get(item, "hover_s", where, 0.0), f"{where}.hover_s"),
            value=r.number(r.get(item, "value", where, 1.0), f"{where}.value"),
            release_round=_integer(r, item, "release_round", where, 1),
            area=r.string(item["area"], f"{where}.area") if "area" in item else None,
            radius_m=(r.number(item["radius_m"], f"{where}.radius_m") if "radius_m" in item
                      else None),
        )))
    for key, k in extra.items():
        _keys(r, {key: None}, TARGET_KEYS, f"targets[{k}]")
    try:
        energy = energy_model_from_dict(data.get("energy"))
    except ValueError as exc:
        raise InputError(f"{source}: {exc}") from None
    recharge = r.number(r.get(data, "recharge_s", "recharge_s", 0.0), "recharge_s")
    name = data.get("name", "")
    if not isinstance(name, str):
        raise r.fail("name", f"expected a string, got {short(name)}")
    geo_origin = None
    if "geo" in data:  # optional: where the planar frame sits on the map
        geo = r.obj(data["geo"], "geo")
        _keys(r, geo, ("projection", "lon_0", "lat_0"), "geo")
        if geo.get("projection") != "aeqd":
            raise r.fail("geo.projection", f"expected 'aeqd', got {short(geo.get('projection'))}")
        geo_origin = (r.number(r.get(geo, "lon_0", "geo"), "geo.lon_0"),
                      r.number(r.get(geo, "lat_0", "geo"), "geo.lat_0"))
    try:
        airspace = Airspace.from_dict(data)
    except ValueError as exc:
        raise InputError(f"{source}: {exc}") from None
    try:
        areas = areas_from_dict(data)
    except ValueError as exc:
        raise InputError(f"{source}: {exc}") from None
    wind = None
    if "wind" in data:
        forecast = r.obj(data["wind"], "wind")  # (an InputError naming the file already)
        try:
            wind = wind_from_dict(forecast, rounds)
        except ValueError as exc:
            raise InputError(f"{source}: {exc}") from None
    terrain = None
    if "terrain" in data:
        try:
            terrain = terrain_from_dict(data["terrain"])
        except ValueError as exc:
            raise InputError(f"{source}: {exc}") from None
    try:
        return Scenario(
            drones=tuple(drones),
            targets=tuple(targets),
            rounds=rounds,
            weights=weights,
            energy=energy,
            recharge_s=recharge,
            name=name,
            geo_origin=geo_origin,
            airspace=airspace,
            wind=wind,
            areas=areas,
            terrain=terrain,
        )
    except ValueError as exc:
        raise InputError(f"{source}: {exc}") from None


def _window(r: _Reader, item: Mapping[str, Any], where: str) -> tuple[int, int] | None:
    if "rounds_available" not in item:
        return None
    value = item["rounds_available"]
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
        raise r.fail(f"{where}.rounds_available", f"expected [first, last] (integers), got "
                                                  f"{short(value)}")
    return (value[0], value[1])


def _integer(r: _Reader, item: Mapping[str, Any], key: str, where: str, default: int) -> int:
    value = item.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise r.fail(f"{where}.{key}", f"expected an integer, got {short(value)}")
    return value


def _build(r: _Reader, where: str, make: Any) -> Any:
    try:
        return make()
    except InputError:
        raise
    except ValueError as exc:
        raise InputError(f"{r.source}: {where}: {exc}") from None


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The ``earlybird.scenario/1`` JSON object of a scenario."""
    weights = scenario.weights
    extra: dict[str, Any] = {}
    if scenario.geo_origin is not None:
        extra["geo"] = {"projection": "aeqd", "lon_0": scenario.geo_origin[0],
                        "lat_0": scenario.geo_origin[1]}
    return extra | {
        "format": SCENARIO_FORMAT,
        "name": scenario.name,
        "rounds": scenario.rounds,
        "weights": weights if isinstance(weights, str) else list(weights),
        "energy": scenario.energy.to_dict(),
        "recharge_s": scenario.recharge_s,
        "drones": [
            {"id": d.id, "depot": list(d.depot), "battery": d.battery,
             "speed_mps": d.speed_mps}
            | ({"rounds_available": list(d.rounds_available)} if d.rounds_available else {})
            | ({"max_airspeed_mps": d.max_airspeed_mps} if d.max_airspeed_mps is not None
               else {})
            | ({"landing": list(d.landing)} if d.landing is not None else {})
            for d in scenario.drones
        ],
        "targets": [
            {"id": t.id, "xy": list(t.xy), "hover_s": t.hover_s, "value": t.value}
            | ({"release_round": t.release_round} if t.release_round != 1 else {})
            | ({"area": t.area} if t.area is not None else {})
            | ({"radius_m": t.radius_m} if t.radius_m is not None else {})
            for t in scenario.targets
        ],
    } | (scenario.airspace.to_dict() if scenario.airspace is not None else {}) | (
        {"wind": scenario.wind.to_dict()} if scenario.wind is not None else {}) | (
        {"areas": [a.to_dict() for a in scenario.areas]} if scenario.areas else {}) | (
        {"terrain": scenario.terrain.to_dict()} if scenario.terrain is not None else {})


def read_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read an ``earlybird.scenario/1`` file (``formats.md``).

    Parameters
    ----------
    path
        The JSON file.

    Returns
    -------
    Scenario
        Checked: every field in range, every id unique.

    Raises
    ------
    InputError
        In one line naming the file, the field and the bad value.
    """
    return scenario_from_dict(_load_json(path), source=str(path))


def write_json(data: Any, path: str | os.PathLike[str]) -> None:
    """Write JSON atomically: a unique temporary file renamed over ``path``, so a
    crash never leaves half a file and two writers never mix their bytes."""
    atomic_write(path, json.dumps(data, indent=1, allow_nan=False) + "\n")


def write_scenario(scenario: Scenario, path: str | os.PathLike[str]) -> None:
    """Write ``scenario`` as a scenario file (``formats.md``) at ``path``, atomically."""
    write_json(scenario_to_dict(scenario), path)


def plan_to_dict(plan: Plan | Result, scenario: Scenario) -> dict[str, Any]:
    """The ``earlybird.plan/1`` JSON object of a plan (ids, not indices); of a
    :class:`Result`, with the run's facts (status, bound, gap...) as well."""
    if isinstance(plan, Result):
        return {**plan_to_dict(plan.plan, scenario), **plan.plan_keys()}
    target_ids = [t.id for t in scenario.targets]
    out: dict[str, Any] = {
        "format": PLAN_FORMAT,
        "scenario": scenario.name,
        "algorithm": plan.algorithm,
        "tours": [
            {"drone": drone.id,
             "rounds": [[target_ids[i] for i in flight] for flight in plan.tours[u]]}
            for u, drone in enumerate(scenario.drones)
        ],
        "metrics": plan.metrics.to_dict(),
        "runtime_s": dict(plan.runtime_s),
    }
    if plan.fixed_rounds:
        out["fixed_rounds"] = plan.fixed_rounds
    out.update(plan.extras)
    return out


def write_plan(plan: Plan | Result, scenario: Scenario, path: str | os.PathLike[str]) -> None:
    """Write ``plan`` (a :class:`Plan`, or a :class:`Result` with its run's
    facts) as a plan file of ``scenario`` (``formats.md``) at ``path``, atomically.
    """
    write_json(plan_to_dict(plan, scenario), path)


def read_plan_dict(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a plan file and check its shape (ids are checked by the checker)."""
    data = _load_json(path)
    r = _Reader(str(path))
    data = dict(r.obj(data, "plan"))
    fmt = r.get(data, "format", "format")
    if fmt != PLAN_FORMAT:
        raise r.fail("format", f"expected {PLAN_FORMAT!r}, got {short(fmt)}")
    for k, tour in enumerate(r.array(r.get(data, "tours", "tours"), "tours")):
        where = f"tours[{k}]"
        tour = r.obj(tour, where)
        r.string(r.get(tour, "drone", where), f"{where}.drone")
        for n, flight in enumerate(r.array(r.get(tour, "rounds", where), f"{where}.rounds")):
            for j, target in enumerate(r.array(flight, f"{where}.rounds[{n}]")):
                r.string(target, f"{where}.rounds[{n}][{j}]")
    if "metrics" in data:
        r.obj(data["metrics"], "metrics")
    fixed = data.get("fixed_rounds", 0)
    if isinstance(fixed, bool) or not isinstance(fixed, int) or fixed < 0:
        raise r.fail("fixed_rounds", f"expected an integer >= 0, got {short(fixed)}")
    return data


def plan_from_dict(data: Mapping[str, Any], scenario: Scenario, source: str = "<plan>") -> Plan:
    """Map a plan's ids onto the scenario's indices.

    Raises
    ------
    InputError
        If the plan names a drone or target the scenario does not have.
    """
    drone_index = {d.id: u for u, d in enumerate(scenario.drones)}
    target_index = {t.id: i for i, t in enumerate(scenario.targets)}
    tours: list[list[list[int]]] = [[] for _ in scenario.drones]
    seen: dict[str, int] = {}
    for k, tour in enumerate(data["tours"]):
        if tour["drone"] not in drone_index:
            raise InputError(f"{source}: tours[{k}].drone: unknown drone {short(tour['drone'])}")
        if tour["drone"] in seen:
            raise InputError(f"{source}: tours[{k}].drone: drone {short(tour['drone'])} already "
                             f"has an entry (tours[{seen[tour['drone']]}])")
        seen[tour["drone"]] = k
        flights = []
        for n, flight in enumerate(tour["rounds"]):
            ids = []
            for j, tid in enumerate(flight):
                if tid not in target_index:
                    raise InputError(
                        f"{source}: tours[{k}].rounds[{n}][{j}]: unknown target {short(tid)}"
                    )
                ids.append(target_index[tid])
            flights.append(ids)
        tours[drone_index[tour["drone"]]] = flights
    known = {"format", "scenario", "algorithm", "tours", "metrics", "runtime_s",
             "fixed_rounds"}
    fixed = data.get("fixed_rounds", 0)
    if isinstance(fixed, bool) or not isinstance(fixed, int) or not 0 <= fixed <= scenario.rounds:
        raise InputError(f"{source}: fixed_rounds: expected an integer in [0, {scenario.rounds}], "
                         f"got {short(fixed)}")
    return Plan.from_tours(
        scenario,
        tours,
        algorithm=str(data.get("algorithm", "")),
        runtime_s=data.get("runtime_s", {}),
        extras={k: v for k, v in data.items() if k not in known},
        fixed_rounds=fixed,
    )
