"""The disaster-sized maps of issue 34, as a user would bring them: a GeoJSON
map (search areas, launch sites, no-fly zones) and its settings file.

``flood-3km``: a 3 km x 3 km area at a 40 m footprint (about 8,900 points),
10 drones from 5 launch sites, a 6 m/s forecast with a 2 m/s error (8
members + the nominal).

``flood-10km``: a 10 km x 10 km area (about 97,000 points) with a priority
sub-area, 10 no-fly zones kept at 20 m, 30 drones from 6 launch sites, the
same wind.

Both lie around 47.0 N 8.0 E; every coordinate is derived from the seed, so
the same name always writes the same files. ``--calm`` writes the same map
without wind, ``--no-zones`` without its zones (the side-by-side baselines).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

LAT0, LON0 = 47.0, 8.0
M_PER_DEG_LAT = 111_320.0


def _lonlat(x: float, y: float) -> list[float]:
    """Planar metres from (LON0, LAT0) to lon/lat (a local approximation: the
    map is only drawn with it; earlybird projects it back exactly)."""
    lon = LON0 + x / (M_PER_DEG_LAT * math.cos(math.radians(LAT0)))
    return [round(lon, 7), round(LAT0 + y / M_PER_DEG_LAT, 7)]


def _polygon(xy: list[tuple[float, float]]) -> dict:
    ring = [_lonlat(x, y) for x, y in xy]
    return {"type": "Polygon", "coordinates": [ring + ring[:1]]}


def _feature(geometry: dict, **properties: object) -> dict:
    return {"type": "Feature", "properties": properties, "geometry": geometry}


def flood_map(name: str, *, zones: bool = True, seed: int = 34) -> dict:
    """The GeoJSON map ``name`` (module docstring)."""
    rng = np.random.default_rng(seed)
    side = {"flood-3km": 3000.0, "flood-10km": 10_000.0}[name]
    features = [_feature(_polygon([(0, 0), (side, 0), (side, side), (0, side)]),
                         role="area", id="flood", value=side * side / 1e4)]
    if name == "flood-3km":
        sites = [(side * (k + 0.5) / 5, -60.0) for k in range(5)]
        per_site = 2
    else:
        sites = [(side * (k + 0.5) / 3, -60.0) for k in range(3)] + [
            (side * (k + 0.5) / 3, side + 60.0) for k in range(3)]
        per_site = 5
        # the village in the middle: worth as much as the rest of its square kilometre
        c = side * 0.55
        features.append(_feature(_polygon([(c, c), (c + 1000, c), (c + 1000, c + 1000),
                                           (c, c + 1000)]), role="area", id="village",
                                 value=200.0))
    for s, (x, y) in enumerate(sites):
        for k in range(per_site):
            features.append(_feature({"type": "Point", "coordinates": _lonlat(x + 8 * k, y)},
                                     role="depot", id=f"site{s + 1}-{k + 1}", profile="quad"))
    if zones and name == "flood-10km":
        for z in range(10):  # hospitals, a power line, a refinery: 150-600 m across
            cx, cy = rng.uniform(0.1, 0.9, 2) * side
            r = rng.uniform(75, 300)
            sides = int(rng.integers(4, 8))
            turn = rng.uniform(0, 2 * math.pi)
            ring = [(cx + r * math.cos(turn + 2 * math.pi * j / sides),
                     cy + r * math.sin(turn + 2 * math.pi * j / sides)) for j in range(sides)]
            features.append(_feature(_polygon(ring), role="no-fly", id=f"zone-{z + 1}"))
    return {"type": "FeatureCollection", "features": features}


def settings(name: str, *, calm: bool = False) -> str:
    """The settings file (TOML) of map ``name``."""
    rounds = {"flood-3km": 6, "flood-10km": 12}[name]
    wind = "" if calm else "\n[wind]\nspeed_mps = 6.0\nfrom_deg = 250.0\nerror_mps = 2.0\n"
    return (f'rounds = {rounds}\nweights = "ac"\nrecharge_s = 900\nclearance_m = 20\n'
            "footprint_m = 40\n\n[energy]\nmodel = \"linear\"\nhover_cost = 8.0\n"
            "distance_cost = 1.0\n" + wind +
            "\n[profiles.quad]          # 30 minutes at 8 m/s\nbattery = 14400.0\n"
            "speed_mps = 8.0\nmax_airspeed_mps = 16.0\n")


def write(name: str, folder: Path, *, calm: bool = False, zones: bool = True) -> tuple[Path, Path]:
    """Write ``name``'s map and settings into ``folder``; returns their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    tag = name + ("-calm" if calm else "") + ("" if zones or name != "flood-10km" else
                                               "-nozones")
    geo, conf = folder / f"{tag}.geojson", folder / f"{tag}.toml"
    geo.write_text(json.dumps(flood_map(name, zones=zones)))
    conf.write_text(settings(name, calm=calm))
    return geo, conf


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("name", choices=["flood-3km", "flood-10km"])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--calm", action="store_true")
    ap.add_argument("--no-zones", action="store_true")
    a = ap.parse_args()
    for path in write(a.name, a.folder, calm=a.calm, zones=not a.no_zones):
        print(path)


if __name__ == "__main__":
    main()
