"""Geographic scenarios: GeoJSON (RFC 7946, lon/lat WGS84) in, lon/lat out.

Targets and depots are GeoJSON Point features with a ``role`` property
(``target`` or ``depot``). Targets may carry ``id``, ``hover_s``,
``value``; depots ``id``, ``battery``, ``speed_mps`` or ``profile`` (a
drone profile of the settings). Scenario-wide settings (``rounds``,
``weights``, ``energy``, ``recharge_s``, ``hover_s`` default, ``profiles``)
come from a small JSON or TOML file and/or keyword overrides.

Search areas: ``Polygon``/``MultiPolygon`` features with ``role`` ``"area"``
and properties ``id``, ``name``, ``value`` (the area's total priority;
default 1 per hectare), ``footprint_m`` (default: the settings'
``footprint_m``, or altitude_m * sensor_width_mm / focal_length_mm from the
settings' flying height and camera), ``altitude_m`` (the height the
footprint holds at: default the settings' ``altitude_m``, unless the area
gives its own ``footprint_m``; missions fly the area's points there),
``hover_s`` (default 0). Reading a
file derives their inspection points (``earlybird areas``) unless its
targets already hold them (``area`` and ``radius_m`` properties).

Wind: the setting ``wind`` (``{speed_mps, from_deg, ensemble, by_round}``,
as the planar scenario's ``wind``; ``from_deg`` from true north, which is
the projection's grid north at its centre; ``error_mps``: the forecast's
error, eight more ensemble members around each nominal wind, every 45
degrees, covering every wind that far off it; ``gust_mps``: gusts on top,
the members then cover error + gust) and the depot property or profile
key ``max_airspeed_mps``.

Restricted airspace: ``Polygon`` or ``MultiPolygon`` features with ``role``
``"no-fly"`` (optional ``id``, ``name``; holes allowed) and at most one with
``role`` ``"boundary"``. The setting ``clearance_m`` (default
:data:`DEFAULT_CLEARANCE_M`) buffers every zone outwards and the boundary
inwards before planning (mitred corners: the margin is at least that
everywhere), so that drones keep it; the planar ``no_fly``/``boundary``
keys hold the buffered polygons.

Projection: a local azimuthal-equidistant projection (pyproj, WGS84)
centred on the mean of the points, with ``always_xy`` so that coordinates
are always (lon, lat) and (x east, y north): axes are never swapped.
Distances from the centre are exact; between two points the error grows
with their distance from the centre, about 1e-5 relative at 50 km. Points
farther than :data:`MAX_RADIUS_M` from the centre are refused.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from earlybird.errors import InputError, printable, short
from earlybird.model.camera import altitude_for, footprint_at, ground_sampling_cm, highest_altitude
from earlybird.model.energy import energy_model_from_dict
from earlybird.model.scenario import Drone, Scenario, Target
from earlybird.validate import is_finite_number

DEFAULT_CLEARANCE_M = 10.0
"""Margin kept from no-fly zones and the boundary, unless ``clearance_m`` says otherwise."""

AIRSPACE_ROLES = ("no-fly", "boundary")

MAX_RADIUS_M = 100_000.0
"""Largest distance from the projection centre accepted (relative error ~1e-4)."""


def _projection(lon_0: float, lat_0: float) -> tuple[Any, Any]:
    try:
        from pyproj import Transformer
    except ImportError as exc:
        raise ImportError("geographic input and map exports need pyproj: pip install "
                          "'earlybird[geo]' (pyproj==3.7.2)") from exc
    aeqd = f"+proj=aeqd +lat_0={lat_0!r} +lon_0={lon_0!r} +datum=WGS84 +units=m +no_defs"
    forward = Transformer.from_crs("EPSG:4326", aeqd, always_xy=True)
    inverse = Transformer.from_crs(aeqd, "EPSG:4326", always_xy=True)
    return forward, inverse


def to_lonlat(scenario: Scenario, xy: Any) -> np.ndarray:
    """Planar metres of ``scenario`` back to (lon, lat) degrees, shape (n, 2)."""
    if scenario.geo_origin is None:
        raise InputError("scenario has no geographic reference (geo.lon_0, geo.lat_0): "
                         "convert it from GeoJSON, or give --origin LON,LAT")
    _, inverse = _projection(*scenario.geo_origin)
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    lon, lat = inverse.transform(xy[:, 0], xy[:, 1])
    return np.column_stack([lon, lat])


SETTINGS_KEYS = ("rounds", "weights", "energy", "recharge_s", "hover_s", "profiles", "name",
                 "clearance_m", "footprint_m", "altitude_m", "sensor_width_mm",
                 "focal_length_mm", "image_width_px", "max_gsd_cm", "wind", "terrain",
                 "agl_m", "terrain_cell_m")
"""The settings a GeoJSON scenario reads (module docstring); any other key is refused."""
PROFILE_KEYS = ("battery", "speed_mps", "max_airspeed_mps")
WIND_SETTINGS_KEYS = ("speed_mps", "from_deg", "ensemble", "by_round", "error_mps", "gust_mps")


class Settings(dict[str, Any]):
    """Settings read from a file: the dict, and the file's name for messages."""

    source: str = "settings"


def check_settings(conf: Mapping[str, Any], source: str) -> None:
    """Refuse a settings key earlybird does not read, naming the nearest known
    one (``max_gsd`` for ``max_gsd_cm``): a misspelt limit must never be
    dropped silently."""
    from earlybird.validate import check_keys

    try:
        check_keys(conf, SETTINGS_KEYS, "settings", strict=True)
        profiles = conf.get("profiles", {})
        if isinstance(profiles, Mapping):
            for name, profile in profiles.items():
                check_keys(profile, PROFILE_KEYS, f"settings.profiles.{name}", strict=True)
        check_keys(conf.get("wind"), WIND_SETTINGS_KEYS, "settings.wind", strict=True)
    except ValueError as exc:
        raise InputError(f"{source}: {exc}") from None


def load_settings(path: str | os.PathLike[str] | None) -> dict[str, Any]:
    """Settings from a JSON or TOML file (by extension; JSON otherwise), their
    keys checked (:func:`check_settings`)."""
    if path is None:
        return {}
    from earlybird.io.inputs import load_json, load_toml

    source = str(path)
    data = load_toml(path) if source.endswith(".toml") else load_json(path)
    if not isinstance(data, dict):
        raise InputError(f"{source}: settings must be an object, got {short(data)}")
    check_settings(data, source)
    out = Settings(data)
    out.source = source
    return out


def read_geojson(path: str | os.PathLike[str], settings: Mapping[str, Any] | None = None,
                 **overrides: Any) -> Scenario:
    """A planar :class:`Scenario` from a GeoJSON FeatureCollection (module docstring)."""
    from earlybird.io.inputs import load_json

    source = str(path)
    data = load_json(path, "GeoJSON")
    return scenario_from_geojson(data, source, settings, **overrides)


def scenario_from_geojson(data: Any, source: str, settings: Mapping[str, Any] | None = None,
                          *, files: bool = True, terrain_file: str | None = None,
                          terrain_label: str | None = None, **overrides: Any) -> Scenario:
    """A scenario from a GeoJSON FeatureCollection in lon/lat (``formats.md``,
    "GeoJSON"): points with role target or depot, polygons with role no-fly,
    boundary or area, projected to metres around the centre of the data.

    Parameters
    ----------
    data
        The parsed GeoJSON document.
    source
        Its file name, for the messages.
    settings
        What the features do not say (rounds, weights, energy, drones'
        batteries and speeds...): a settings file's table.
    files
        Whether settings may name files to read (``terrain``: a DEM, relative
        to the file that names it). The server passes False: a path in an
        upload is never opened.
    terrain_file, terrain_label
        A DEM the caller wrote (the server's upload), and its name for the
        messages: the terrain, whatever ``files`` says.
    **overrides
        Settings given on the command line; they win over ``settings`` and
        over those embedded in the document.

    Raises
    ------
    InputError
        In one line naming the file, the feature and the bad value.
    """
    # Settings: those embedded by scenario_to_geojson (foreign member
    # "earlybird"), then the settings file, then the overrides.
    embedded = data.get("earlybird", {}) if isinstance(data, dict) else {}
    conf: dict[str, Any] = dict(embedded if isinstance(embedded, dict) else {})
    check_settings(conf, source)
    origin = {key: source for key in conf}  # which file each setting came from
    conf.update(settings or {})
    origin.update({key: getattr(settings, "source", source) for key in settings or {}})
    conf.update({k: v for k, v in overrides.items() if v is not None})
    origin.update({k: source for k, v in overrides.items() if v is not None})
    if terrain_file is not None:  # (the caller's DEM stands for a name in the settings)
        conf["terrain"] = terrain_file
    elif "terrain" in conf:
        where = origin.get("terrain", source)
        if not files:
            raise InputError(f"{where}: settings: terrain: a file name is not read here "
                             "(upload the DEM instead)")
        if not isinstance(conf["terrain"], str) or not conf["terrain"]:
            raise InputError(f"{where}: settings: terrain: expected the DEM's file name, got "
                             f"{short(conf['terrain'])}")
        conf["terrain"] = os.path.join(os.path.dirname(where), conf["terrain"])
    try:
        return _from_geojson(data, source, conf, terrain_label)
    except InputError as exc:  # a bad setting: name the file it came from
        raise InputError(_settings_source(str(exc), source, origin)) from None


def _settings_source(message: str, source: str, origin: Mapping[str, str]) -> str:
    """``message`` about ``source``'s settings, naming the settings file instead
    when the setting it names came from one."""
    import re

    found = re.match(rf"{re.escape(source)}: (?:settings(?:\.|: ))?(?:missing )?'?([a-z_]+)",
                     message)
    if found is None:
        return message
    key = found.group(1)
    where = origin.get(key)
    return message if where in (None, source) else where + message[len(source):]


def _from_geojson(data: Any, source: str, conf: dict[str, Any],
                  terrain_label: str | None = None) -> Scenario:
    if not isinstance(data, dict) or data.get("type") != "FeatureCollection":
        raise InputError(f"{source}: not valid GeoJSON: expected a FeatureCollection, got "
                         f"{_short(data)}")
    _check_crs(data.get("crs"), source)
    features = data.get("features")
    if not isinstance(features, list):
        raise InputError(f"{source}: features: expected a list, got {_short(features)}")
    points, roles, props = [], [], []
    areas: list[tuple[str, str, dict[str, Any], list[list[Any]]]] = []
    search: list[tuple[str, dict[str, Any], list[list[Any]]]] = []
    for k, feature in enumerate(features):
        where = f"features[{k}]"
        if not isinstance(feature, dict) or feature.get("type") != "Feature":
            raise InputError(f"{source}: {where}: expected a Feature, got {_short(feature)}")
        properties = feature.get("properties") or {}
        if not isinstance(properties, dict):
            raise InputError(f"{source}: {where}.properties: expected an object")
        if properties.get("id") is None:  # "id": null is no id
            properties = {k: v for k, v in properties.items() if k != "id"}
            if isinstance(feature.get("id"), (str, int)) and not isinstance(
                    feature.get("id"), bool) and str(feature["id"]):
                properties["id"] = feature["id"]  # RFC 7946's Feature id
        name = printable(str(properties.get("id", where)), 60)
        role = properties.get("role")
        if role == "area":
            search.append((where, properties,
                           _polygons(source, f"{where} ({name})", feature.get("geometry"))))
            continue
        if role in AIRSPACE_ROLES:
            areas.append((where, role, properties,
                          _polygons(source, f"{where} ({name})", feature.get("geometry"))))
            continue
        if role not in ("target", "depot", "landing"):
            raise InputError(f"{source}: {where} ({name}): role must be 'target', 'depot', "
                             f"'landing', 'no-fly', 'boundary' or 'area', got {short(role)}")
        geometry = feature.get("geometry")
        if not isinstance(geometry, dict) or geometry.get("type") != "Point":
            raise InputError(f"{source}: {where} ({name}): geometry must be a Point, got "
                             f"{_short(geometry)}")
        coords = geometry.get("coordinates")
        if (not isinstance(coords, list) or len(coords) < 2
                or not all(is_finite_number(c) for c in coords[:2])):
            raise InputError(f"{source}: {where} ({name}): coordinates must be [lon, lat], got "
                             f"{short(coords)}")
        lon, lat = float(coords[0]), float(coords[1])
        if not (-180 <= lon <= 180 and -90 <= lat <= 90):
            raise InputError(f"{source}: {where} ({name}): coordinates [{lon}, {lat}] outside "
                             "[-180, 180] x [-90, 90] (GeoJSON is [lon, lat])")
        points.append((lon, lat))
        roles.append(role)
        props.append((where, properties))
    if not points:
        raise InputError(f"{source}: features: no points")
    lonlat = np.array(points)
    corners = [c[:2] for _, _, polys in search for poly in polys for ring in poly for c in ring]
    lon_0, lat_0 = _centre(np.vstack([lonlat, np.array(corners, dtype=float).reshape(-1, 2)]))
    forward, _ = _projection(lon_0, lat_0)
    x, y = forward.transform(lonlat[:, 0], lonlat[:, 1])
    radius = np.hypot(x, y)
    if radius.max() > MAX_RADIUS_M:
        k = int(np.argmax(radius))
        raise InputError(f"{source}: {props[k][0]}: {radius[k] / 1000:.0f} km from the centre "
                         f"of the data; the local projection is accurate to "
                         f"{MAX_RADIUS_M / 1000:.0f} km: split the area")
    profiles = conf.get("profiles", {})
    if not isinstance(profiles, dict):
        raise InputError(f"{source}: settings.profiles: expected an object")
    default_hover = conf.get("hover_s", 0.0)
    drones: list[Drone] = []
    targets: list[Target] = []
    given = {str(p["id"]) for _, p in props if p.get("id") is not None}

    def new_id(prefix: str, count: int) -> str:
        """``prefix`` + the next number, never an id given in the file."""
        k = count + 1
        while f"{prefix}{k}" in given:
            k += 1
        given.add(f"{prefix}{k}")
        return f"{prefix}{k}"

    landings: list[tuple[str, dict[str, Any], tuple[float, float]]] = []
    for k, ((where, p), role) in enumerate(zip(props, roles, strict=True)):
        xy = (float(x[k]), float(y[k]))
        if role == "landing":  # a recovery point: its depot's flights end there
            landings.append((where, p, xy))
            continue
        if role == "depot":
            spec = dict(profiles.get(p["profile"], {})) if "profile" in p else {}
            if "profile" in p and p["profile"] not in profiles:
                raise InputError(f"{source}: {where}: unknown drone profile {short(p['profile'])} "
                                 f"(known: {', '.join(sorted(profiles)) or 'none'})")
            spec.update({key: p[key] for key in ("battery", "speed_mps", "max_airspeed_mps")
                         if key in p})
            for key in ("battery", "speed_mps"):
                if key not in spec:
                    raise InputError(f"{source}: {where}: depot needs {key} (or a profile)")
            battery = _num(source, where, "battery", spec["battery"])
            speed = _num(source, where, "speed_mps", spec["speed_mps"])
            limit = (_num(source, where, "max_airspeed_mps", spec["max_airspeed_mps"])
                     if "max_airspeed_mps" in spec else None)
            try:
                drones.append(Drone(id=str(p["id"]) if "id" in p else new_id("u", len(drones)),
                                    depot=xy, battery=battery, speed_mps=speed,
                                    max_airspeed_mps=limit))
            except ValueError as exc:
                raise InputError(f"{source}: {where}: {exc}") from None
        else:
            hover = _num(source, where, "hover_s", p.get("hover_s", default_hover))
            value = _num(source, where, "value", p.get("value", 1.0))
            try:
                targets.append(Target(id=str(p["id"]) if "id" in p
                                      else new_id("t", len(targets)), xy=xy,
                                      hover_s=hover, value=value,
                                      area=str(p["area"]) if p.get("area") is not None
                                      else None,
                                      radius_m=(_num(source, where, "radius_m", p["radius_m"])
                                                if p.get("radius_m") is not None else None)))
            except ValueError as exc:
                raise InputError(f"{source}: {where}: {exc}") from None
    drones = _with_landings(source, drones, landings)
    if "rounds" not in conf:
        raise InputError(f"{source}: settings: missing 'rounds' (a settings file or --rounds)")
    clearance = conf.get("clearance_m", DEFAULT_CLEARANCE_M)
    if not is_finite_number(clearance) or clearance < 0:  # (checked with zones or without)
        raise InputError(f"{source}: settings: clearance_m: expected a number >= 0, got "
                         f"{short(clearance)}")
    agl = _flying_height(source, conf)
    airspace = _airspace(source, areas, forward, conf) if areas else None
    search_areas = _search_areas(source, search, forward, conf) if search else ()
    if agl is not None:
        for area in search_areas:
            if area.altitude_m is not None and abs(area.altitude_m - agl) > 1e-9 * agl:
                raise InputError(f"{source}: area {short(area.id)}: altitude_m "
                                 f"{area.altitude_m:g} differs from agl_m {agl:g}: over "
                                 "terrain every flight is flown at agl_m above the ground")
    wind = None
    if "wind" in conf:  # degrees from grid north of the local projection: true north
        from earlybird.io.wind import wind_from_dict  # at its centre

        if not isinstance(conf["wind"], Mapping):
            raise InputError(f"{source}: settings.wind: expected an object "
                             f"{{speed_mps, from_deg, ensemble}}, got {short(conf['wind'])}")
        forecast = {k: v for k, v in conf["wind"].items() if k not in ("error_mps", "gust_mps")}
        try:
            wind = wind_from_dict(forecast, conf["rounds"])
        except (ValueError, TypeError) as exc:
            raise InputError(f"{source}: settings.{exc}") from None
        error = conf["wind"].get("error_mps", 0.0)  # the forecast's error: 8 more members
        try:
            wind = wind.spread(error, gust_mps=conf["wind"].get("gust_mps", 0.0))
        except (ValueError, TypeError) as exc:
            raise InputError(f"{source}: settings.wind.{exc}") from None
    terrain = None
    if agl is not None:
        from earlybird.io.dem import map_extent, terrain_from_raster

        cell = conf.get("terrain_cell_m")
        if cell is not None and (not is_finite_number(cell) or cell <= 0):
            raise InputError(f"{source}: settings: terrain_cell_m: expected a number > 0, got "
                             f"{short(cell)}")
        spread = [np.column_stack([x, y])]
        if airspace is not None:  # (legs bend round the zones' corners)
            spread += [np.asarray(zone.polygon, dtype=float) for zone in airspace.no_fly]
        spread += [np.asarray(area.polygon, dtype=float) for area in search_areas]
        terrain = terrain_from_raster(conf["terrain"], (lon_0, lat_0),
                                      map_extent(np.vstack(spread)), agl, cell, terrain_label)
    try:
        energy = energy_model_from_dict(conf.get("energy"))
        return Scenario(drones=tuple(drones), targets=tuple(targets), rounds=conf["rounds"],
                        weights=conf.get("weights", "ac"), energy=energy,
                        recharge_s=float(conf.get("recharge_s", 0.0)),
                        name=str(conf.get("name", Path(source).stem)),
                        geo_origin=(lon_0, lat_0), airspace=airspace, wind=wind,
                        areas=search_areas, terrain=terrain)
    except (ValueError, TypeError) as exc:
        raise InputError(f"{source}: {exc}") from None


def _with_landings(source: str, drones: list[Drone],
                   landings: list[tuple[str, dict[str, Any], tuple[float, float]]]
                   ) -> list[Drone]:
    """The drones with the landing points (Points with role ``landing`` and
    the ``depot`` id whose flights end there; one per depot at most)."""
    from dataclasses import replace

    index = {d.id: k for k, d in enumerate(drones)}
    seen: dict[str, str] = {}
    out = list(drones)
    for where, p, xy in landings:
        depot = p.get("depot")
        if depot is None:
            raise InputError(f"{source}: {where}: a landing point needs 'depot', the id of the "
                             "depot whose flights end there")
        key = str(depot)
        if key not in index:
            raise InputError(f"{source}: {where}: depot {short(depot)} is not a depot of the "
                             f"map (depots: {', '.join(sorted(index)) or 'none'})")
        if key in seen:
            raise InputError(f"{source}: {where}: depot {short(depot)} has a landing point "
                             f"already ({seen[key]})")
        seen[key] = where
        out[index[key]] = replace(out[index[key]], landing=xy)
    return out


def _flying_height(source: str, conf: dict[str, Any]) -> float | None:
    """Over terrain (the ``terrain`` setting), the height above the ground
    every flight follows: ``agl_m``, or the camera's ``altitude_m`` when only
    that is given (the same height: the camera looks down from the drone,
    ``agl_m`` above the ground); given both, they must agree. ``altitude_m``
    then follows from ``agl_m`` for the footprints (set in ``conf``). None
    without terrain; ``agl_m`` without terrain is refused."""
    if "terrain" not in conf:
        for key in ("agl_m", "terrain_cell_m"):
            if key in conf:
                raise InputError(f"{source}: settings: {key} needs terrain (the DEM's file "
                                 "name): over flat ground the flying height is altitude_m")
        return None
    agl, altitude = conf.get("agl_m"), conf.get("altitude_m")
    if agl is None and altitude is None:
        raise InputError(f"{source}: settings: terrain needs agl_m, the height above the "
                         "ground flights follow (or the camera's altitude_m, the same height)")
    for key, value in (("agl_m", agl), ("altitude_m", altitude)):
        if value is not None and (not is_finite_number(value) or value <= 0):
            raise InputError(f"{source}: settings: {key}: expected a number > 0, got "
                             f"{short(value)}")
    if agl is not None and altitude is not None and abs(agl - altitude) > 1e-9 * agl:
        raise InputError(f"{source}: settings: agl_m {agl:g} and altitude_m {altitude:g} "
                         "differ: over terrain the camera flies at agl_m above the ground "
                         "(give one of them)")
    height = float(agl) if agl is not None else float(altitude)  # type: ignore[arg-type]
    conf["altitude_m"] = height
    return height


def footprint_from_settings(conf: Mapping[str, Any], source: str
                            ) -> tuple[float | None, float | None]:
    """The sensor footprint (m) the settings give and the flying height it holds
    at: ``footprint_m`` (at ``altitude_m`` if given), or from the flying height
    and the camera: altitude_m * sensor_width_mm / focal_length_mm (the image's
    ground width, pinhole camera, nadir)."""
    altitude = None
    if "altitude_m" in conf:
        altitude = _num(source, "settings", "altitude_m", conf["altitude_m"])
        if altitude <= 0:
            raise InputError(f"{source}: settings: altitude_m must be > 0, got {altitude:g}")
    if "footprint_m" in conf:
        return _num(source, "settings", "footprint_m", conf["footprint_m"]), altitude
    keys = ("sensor_width_mm", "focal_length_mm")
    if altitude is not None and all(k in conf for k in keys):
        width, focal = (_num(source, "settings", k, conf[k]) for k in keys)
        if min(width, focal) <= 0:
            raise InputError(f"{source}: settings: sensor_width_mm and focal_length_mm "
                             "must be > 0")
        footprint = footprint_at(altitude, width, focal)
        _check_gsd(conf, source, footprint, altitude)
        return footprint, altitude
    return None, None


def camera_altitude(conf: Mapping[str, Any], source: str, footprint: float) -> float | None:
    """The height at which the settings' camera sees ``footprint`` metres
    across (footprint * focal_length_mm / sensor_width_mm), None without a
    camera: a footprint given in metres is flown where the camera sees it."""
    keys = ("sensor_width_mm", "focal_length_mm")
    if not all(k in conf for k in keys):
        return None
    width, focal = (_num(source, "settings", k, conf[k]) for k in keys)
    if min(width, focal) <= 0:
        raise InputError(f"{source}: settings: sensor_width_mm and focal_length_mm must be > 0")
    altitude = altitude_for(footprint, width, focal)
    _check_gsd(conf, source, footprint, altitude)
    return altitude


def _check_gsd(conf: Mapping[str, Any], source: str, footprint: float, altitude: float
               ) -> None:
    """With ``image_width_px`` and ``max_gsd_cm``: the ground sampling distance
    (footprint / image width) must be at most that, or the images would be too
    coarse to see what is searched for (a person needs a few cm a pixel)."""
    if "max_gsd_cm" not in conf:
        return
    if "image_width_px" not in conf:
        raise InputError(f"{source}: settings: max_gsd_cm needs image_width_px (the "
                         "image's width in pixels)")
    pixels = _num(source, "settings", "image_width_px", conf["image_width_px"])
    limit = _num(source, "settings", "max_gsd_cm", conf["max_gsd_cm"])
    if pixels < 1 or limit <= 0:
        raise InputError(f"{source}: settings: image_width_px must be >= 1 and max_gsd_cm "
                         "> 0")
    gsd = ground_sampling_cm(footprint, pixels)
    if gsd > limit * (1 + 1e-9):
        highest = highest_altitude(altitude, gsd, limit)
        raise InputError(f"{source}: settings: at altitude_m {altitude:g} the camera sees "
                         f"{gsd:.2f} cm a pixel, coarser than max_gsd_cm {limit:g}: fly at "
                         f"{highest:g} m or lower")


def _search_areas(source: str, found: list[tuple[str, dict[str, Any], list[list[Any]]]],
                  forward: Any, conf: Mapping[str, Any]) -> tuple[Any, ...]:
    """Planar search areas from ``role: "area"`` polygons (module docstring)."""
    from earlybird.model.areas import Area

    default, height = footprint_from_settings(conf, source)
    out = []
    for k, (where, props, polygons) in enumerate(found):
        name = printable(str(props.get("id", where)), 60)
        footprint = props.get("footprint_m", default)
        altitude = props.get("altitude_m", height if "footprint_m" not in props else None)
        if altitude is None and is_finite_number(footprint) and float(footprint or 0) > 0:
            altitude = camera_altitude(conf, source, float(footprint or 0))  # the camera's
        if footprint is None:
            raise InputError(f"{source}: {where} ({name}): footprint_m: give it on the area "
                             "or in the settings (footprint_m, or altitude_m with "
                             "sensor_width_mm and focal_length_mm)")
        for p, polygon in enumerate(polygons):
            rings = [_planar(ring, forward) for ring in polygon]
            base = str(props.get("id", f"area{k + 1}"))
            area_id = base if len(polygons) == 1 else f"{base}-{p + 1}"
            try:
                shell = Area(id=area_id, polygon=rings[0], value=0.0, footprint_m=1.0,
                             holes=tuple(rings[1:]))
                hectares = shell.geometry.area / 1e4
                value = props.get("value", hectares)  # default: 1 per hectare
                if len(polygons) > 1 and "value" in props:  # a multipolygon shares it
                    total = sum(Area(id="x", polygon=_planar(pp[0], forward), value=0.0,
                                     footprint_m=1.0).geometry.area for pp in polygons)
                    value = float(props["value"]) * shell.geometry.area / total
                out.append(Area(id=area_id, polygon=rings[0], holes=tuple(rings[1:]),
                                value=value, footprint_m=footprint,
                                name=str(props.get("name", "")),
                                hover_s=props.get("hover_s", 0.0), altitude_m=altitude))
            except ValueError as exc:
                raise InputError(f"{source}: {where} ({name}): {exc}") from None
    return tuple(out)


def _planar(ring: list[Any], forward: Any) -> tuple[tuple[float, float], ...]:
    """A GeoJSON ring of [lon, lat] positions in the scenario's planar metres."""
    lon = np.array([float(c[0]) for c in ring])
    lat = np.array([float(c[1]) for c in ring])
    x, y = forward.transform(lon, lat)
    return tuple(zip(np.asarray(x, float).tolist(), np.asarray(y, float).tolist(),
                     strict=True))


def _polygons(source: str, where: str, geometry: Any) -> list[list[Any]]:
    """The polygons of a Polygon or MultiPolygon geometry: lists of rings of [lon, lat]."""
    kind = geometry.get("type") if isinstance(geometry, dict) else None
    coords = geometry.get("coordinates") if isinstance(geometry, dict) else None
    if kind == "Polygon":
        polygons = [coords]
    elif kind == "MultiPolygon" and isinstance(coords, list):
        polygons = coords
    else:
        raise InputError(f"{source}: {where}: geometry must be a Polygon or MultiPolygon, got "
                         f"{_short(kind if kind else geometry)}")
    out = []
    for p, polygon in enumerate(polygons):
        if not isinstance(polygon, list) or not polygon:
            raise InputError(f"{source}: {where}: polygon {p}: expected a list of rings")
        for r, ring in enumerate(polygon):
            if not isinstance(ring, list) or len(ring) < 4:
                raise InputError(f"{source}: {where}: polygon {p} ring {r}: a closed ring needs "
                                 f"at least 4 positions, got {_short(ring)}")
            for position in ring:
                if (not isinstance(position, list) or len(position) < 2
                        or not all(is_finite_number(c) for c in position[:2])
                        or not (-180 <= position[0] <= 180 and -90 <= position[1] <= 90)):
                    raise InputError(f"{source}: {where}: polygon {p} ring {r}: position must "
                                     f"be [lon, lat] in range, got {short(position)}")
        out.append(polygon)
    return out


def _airspace(source: str, areas: list[tuple[str, str, dict[str, Any], list[list[Any]]]],
              forward: Any, conf: Mapping[str, Any]) -> Any:
    """Planar, buffered no-fly zones and boundary (module docstring)."""
    from earlybird.model.airspace import Airspace, Zone, grown_zone, shrunk_boundary

    clearance = conf.get("clearance_m", DEFAULT_CLEARANCE_M)
    if not is_finite_number(clearance) or clearance < 0:
        raise InputError(f"{source}: settings: clearance_m: expected a number >= 0, got "
                         f"{short(clearance)}")
    boundaries = [a for a in areas if a[1] == "boundary"]
    if len(boundaries) > 1:
        raise InputError(f"{source}: {boundaries[1][0]}: a second boundary (the first is "
                         f"{boundaries[0][0]}); give one operating area")

    zones: list[Any] = []
    boundary = None
    used: set[str] = set()
    for where, role, props, polygons in areas:
        name = printable(str(props.get("id", where)), 60)
        for p, polygon in enumerate(polygons):
            label = f"{where} ({name})" + (f" polygon {p}" if len(polygons) > 1 else "")
            try:
                rings = [_planar(ring, forward) for ring in polygon]
                if role == "boundary" and (len(polygons) > 1 or len(rings) > 1):
                    raise ValueError("the boundary must be one polygon without holes")
                # validate as given (ids, simple rings, holes inside), then buffer
                zone = Zone(id=str(props.get("id", f"zone{len(zones) + 1}")),
                            polygon=tuple(rings[0]), holes=tuple(tuple(r) for r in rings[1:]))
                if role == "boundary":
                    boundary = shrunk_boundary(zone, float(clearance))
                    continue
                for j, (shell, holes) in enumerate(grown_zone(zone, float(clearance))):
                    base = zone.id if len(polygons) == 1 else f"{zone.id}-{p + 1}"
                    zone_id = base if j == 0 else f"{base}-{j + 1}"
                    while zone_id in used:
                        zone_id += "'"
                    used.add(zone_id)
                    zones.append(Zone(id=zone_id, polygon=shell, holes=holes))
            except ValueError as exc:
                raise InputError(f"{source}: {label}: {exc}") from None
    try:
        return Airspace(no_fly=tuple(zones), boundary=boundary)
    except ValueError as exc:
        raise InputError(f"{source}: {exc}") from None


def scenario_to_geojson(scenario: Scenario) -> dict[str, Any]:
    """The scenario as a GeoJSON FeatureCollection (inverse of :func:`read_geojson`).

    No-fly zones and the boundary are written as the scenario holds them,
    already buffered: the settings say ``clearance_m`` 0, so that reading
    the file back does not buffer them twice."""
    depots = to_lonlat(scenario, scenario.depot_xy)
    targets = to_lonlat(scenario, scenario.target_xy)
    features = [_point(depots[u], {"role": "depot", "id": d.id, "battery": d.battery,
                                   "speed_mps": d.speed_mps}
                        | ({"max_airspeed_mps": d.max_airspeed_mps}
                           if d.max_airspeed_mps is not None else {}))
                for u, d in enumerate(scenario.drones)]
    if scenario.has_landing:
        ends = to_lonlat(scenario, scenario.landing_xy)
        features += [_point(ends[u], {"role": "landing", "depot": d.id})
                     for u, d in enumerate(scenario.drones) if d.landing is not None]
    features += [_point(targets[i], {"role": "target", "id": t.id, "hover_s": t.hover_s,
                                     "value": t.value}
                        | ({"area": t.area} if t.area is not None else {})
                        | ({"radius_m": t.radius_m} if t.radius_m is not None else {}))
                 for i, t in enumerate(scenario.targets)]

    def closed(ring: Any) -> list[list[float]]:
        lonlat = to_lonlat(scenario, ring).tolist()
        return [*lonlat, lonlat[0]]

    for area in scenario.areas:
        features.append({"type": "Feature", "properties": {
            "role": "area", "id": area.id, "value": area.value, "footprint_m": area.footprint_m}
            | ({"name": area.name} if area.name else {})
            | ({"hover_s": area.hover_s} if area.hover_s else {})
            | ({"altitude_m": area.altitude_m} if area.altitude_m is not None else {}),
            "geometry": {"type": "Polygon", "coordinates": [
                closed(r) for r in (area.polygon, *area.holes)]}})
    airspace = scenario.airspace
    if airspace is not None:
        for zone in airspace.no_fly:
            features.append({"type": "Feature", "properties": {"role": "no-fly", "id": zone.id},
                             "geometry": {"type": "Polygon", "coordinates": [
                                 closed(r) for r in (zone.polygon, *zone.holes)]}})
        if airspace.boundary is not None:
            features.append({"type": "Feature", "properties": {"role": "boundary"},
                             "geometry": {"type": "Polygon",
                                          "coordinates": [closed(airspace.boundary)]}})
    weights = scenario.weights
    settings = {"name": scenario.name, "rounds": scenario.rounds,
                "weights": weights if isinstance(weights, str) else list(weights),
                "energy": scenario.energy.to_dict(), "recharge_s": scenario.recharge_s}
    if airspace is not None:
        settings["clearance_m"] = 0.0  # the polygons above are buffered already
    if scenario.wind is not None:
        settings["wind"] = scenario.wind.to_dict()
    # RFC 7946 allows foreign members: the settings travel with the points.
    return {"type": "FeatureCollection", "features": features, "earlybird": settings}


def is_geojson(path: str | os.PathLike[str]) -> bool:
    """Whether a file holds GeoJSON rather than ``earlybird.scenario/1``."""
    if str(path).lower().endswith((".geojson", ".geo.json")):
        return True
    from earlybird.io.inputs import head

    start = head(path)  # '' when unreadable: the reader then says what is wrong
    return '"FeatureCollection"' in start and "earlybird.scenario/1" not in start


def _point(lonlat: np.ndarray, properties: dict[str, Any]) -> dict[str, Any]:
    return {"type": "Feature", "properties": properties,
            "geometry": {"type": "Point", "coordinates": [float(lonlat[0]), float(lonlat[1])]}}


def _centre(lonlat: np.ndarray) -> tuple[float, float]:
    # Mean on the unit sphere (robust across the antimeridian).
    lon, lat = np.radians(lonlat[:, 0]), np.radians(lonlat[:, 1])
    v = np.column_stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    m = v.mean(axis=0)
    return (float(np.degrees(np.arctan2(m[1], m[0]))),
            float(np.degrees(np.arctan2(m[2], np.hypot(m[0], m[1])))))


CAMERA_RANGES = {"sensor_width_mm": (0.5, 100.0), "focal_length_mm": (0.5, 2000.0),
                 "image_width_px": (16, 100_000), "altitude_m": (0.5, 10_000.0),
                 "footprint_m": (0.01, 100_000.0)}
"""What a camera setting may be (outside: a typo or the wrong unit, refused)."""


def _num(source: str, where: str, field: str, value: Any) -> float:
    if not is_finite_number(value):
        raise InputError(f"{source}: {where}: {field}: expected a finite number, got "
                         f"{short(value)}")
    if field in CAMERA_RANGES:
        lo, hi = CAMERA_RANGES[field]
        if field == "image_width_px" and float(value) != int(value):
            raise InputError(f"{source}: {where}: {field}: a number of pixels, got "
                             f"{short(value)}")
        if not lo <= float(value) <= hi:
            raise InputError(f"{source}: {where}: {field}: must be in [{lo:g}, {hi:g}], got "
                             f"{value:g} (the wrong unit?)")
    return float(value)


def _short(value: Any) -> str:
    return short(value, 60)


def _check_crs(crs: Any, source: str) -> None:
    """RFC 7946 dropped ``crs``: coordinates are lon/lat WGS84. An old-style
    member naming another system is refused, naming it (never reprojected
    silently: the points would land kilometres away)."""
    if crs is None:
        return
    name = crs.get("properties", {}).get("name") if isinstance(crs, dict) else None
    if not isinstance(name, str):
        raise InputError(f"{source}: crs: expected {{\"type\": \"name\", \"properties\": "
                         f"{{\"name\": ...}}}}, got {short(crs)}; GeoJSON must be lon/lat WGS84")
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    label = printable(name.strip(), 60)
    try:  # pyproj knows every spelling (URN, URL, EPSG:4326 with either axis order)
        declared = CRS.from_user_input(name.strip()[:1000])
    except CRSError:
        raise InputError(f"{source}: crs: declares {label}, not a coordinate system pyproj "
                         "knows; GeoJSON must be lon/lat WGS84 (CRS84)") from None
    if declared.equals(CRS.from_user_input("OGC:CRS84"), ignore_axis_order=True):
        return
    authority = declared.to_authority()
    if authority is not None:
        label = ":".join(authority)
    raise InputError(f"{source}: crs: declares {label}; GeoJSON must be lon/lat "
                     "WGS84 (CRS84): reproject it first (for example ogr2ogr -t_srs "
                     "EPSG:4326)")
