"""``earlybird`` convert, export, report, timeline and plot: formats, missions and pictures."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from typing import Any

from earlybird.cli._common import (
    _force_arg,
    _load_plan,
    _origin,
    _read,
    _scenario_arg,
)
from earlybird.errors import InputError, printable
from earlybird.io.files import check_output, check_output_folder
from earlybird.io.formats import (
    read_scenario,
    write_scenario,
)


def add_commands(sub: Any) -> None:
    """Register this module's commands on the ``earlybird`` parser."""
    areas = sub.add_parser("areas", help="split a scenario's search areas into inspection "
                                         "points (targets), lanes along each area")
    areas.add_argument("scenario", help="scenario JSON with an 'areas' key")
    areas.add_argument("-o", "--output", required=True, help="the scenario with the points")
    areas.add_argument("--priority", metavar="MAP",
                       help="a probability map that splits each area's value instead of its "
                            "surface: a GeoTIFF (band 1; needs earlybird[raster]) or GeoJSON "
                            "polygons with a 'value' each (lon/lat when the scenario has a map "
                            "origin, else its metres)")
    convert = sub.add_parser("convert", help="convert scenarios between formats")
    convert.add_argument("input")
    convert.add_argument("--from", dest="source_format", choices=["top", "geojson", "scenario"],
                         required=True,
                         help="top: Team Orienteering instance (Chao et al. 1996); geojson: "
                              "points with role target/depot, polygons with role no-fly/boundary; "
                              "scenario: earlybird.scenario/1")
    convert.add_argument("--to", dest="target_format", choices=["scenario", "geojson"],
                         default="scenario")
    convert.add_argument("--settings", metavar="FILE",
                         help="--from geojson: rounds, weights, energy, profiles (JSON/TOML)")
    convert.add_argument("--rounds", type=int, default=None, help="--from geojson: N")
    convert.add_argument("--clearance", type=float, default=None, metavar="METRES",
                         help="--from geojson: margin kept from no-fly zones and the boundary "
                              "(default: the settings' clearance_m, else 10)")
    convert.add_argument("--origin", metavar="LON,LAT",
                         help="--to geojson of a planar scenario: its (0, 0) at LON,LAT")
    convert.add_argument("-o", "--output", required=True, help="file to write")

    export = sub.add_parser("export", help="missions for ground stations (QGC, WPL, GeoJSON, KML)")
    _scenario_arg(export)
    export.add_argument("plan")
    export.add_argument("--format", required=True, choices=["qgc", "wpl", "geojson", "kml"])
    export.add_argument("-o", "--output", required=True, metavar="DIR")
    export.add_argument("--altitude", type=float, default=None, metavar="M",
                        help="flight altitude above the take-off point (default: the height "
                             "the search areas' footprints hold at, else 50 m); an area's "
                             "points are always flown at its own altitude_m")
    export.add_argument("--firmware", choices=["px4", "ardupilot", "generic"], default="px4")
    export.add_argument("--vehicle", choices=["multirotor", "fixed-wing", "vtol"],
                        default="multirotor")
    export.add_argument("--origin", metavar="LON,LAT",
                        help="place a planar scenario on the map: its (0, 0) at LON,LAT")
    export.add_argument("--heading", type=float, default=None, metavar="DEG",
                        help="yaw at take-off and every waypoint, degrees clockwise from north "
                             "(default: none, the vehicle keeps its yaw mode)")
    export.add_argument("--terrain-frame", choices=["amsl", "terrain"], default="amsl",
                        help="over terrain: heights above mean sea level at the ground + "
                             "agl_m, with waypoints along the ground (default), or in the "
                             "terrain frame for autopilots that follow the ground themselves")
    export.add_argument("--terrain-tolerance", type=float, default=5.0, metavar="M",
                        help="over terrain (amsl): how far the line between two waypoints may "
                             "leave agl_m above the ground (default 5 m)")

    report = sub.add_parser("report", help="one self-contained interactive HTML map of a plan")
    _scenario_arg(report)
    report.add_argument("plan")
    report.add_argument("-o", "--output", required=True, metavar="HTML")
    report.add_argument("--basemap", metavar="MBTILES",
                        help="an offline raster tile archive (MBTiles: png, jpg or webp) drawn "
                             "under the plan; no network")
    _force_arg(report)

    timeline = sub.add_parser("timeline", help="take-off, landing and inspection times")
    _scenario_arg(timeline)
    timeline.add_argument("plan")
    timeline.add_argument("-o", "--output", metavar="CSV", help="write every event as CSV")
    timeline.add_argument("--gantt", metavar="PNG", help="draw a Gantt chart")
    _force_arg(timeline)

    plot = sub.add_parser("plot", help="draw a plan's flights and coverage curve")
    _scenario_arg(plot)
    plot.add_argument("plan")
    plot.add_argument("-o", "--output", required=True, help="PNG to write")
    _force_arg(plot)


def _cmd_convert(args: argparse.Namespace) -> int:
    from earlybird.io.formats import write_json
    from earlybird.io.geo import load_settings, read_geojson, scenario_to_geojson
    from earlybird.io.top import read_top

    check_output(args.output, [p for p in (args.input, args.settings) if p])
    if args.origin and args.target_format != "geojson":
        raise InputError("--origin: applies to --to geojson only")
    if args.source_format == "top":
        scenario = read_top(args.input)
    elif args.source_format == "geojson":
        from earlybird.cli._common import with_area_points

        read = read_geojson(args.input, load_settings(args.settings), rounds=args.rounds,
                            clearance_m=args.clearance)
        try:
            scenario = with_area_points(read)
        except InputError as exc:  # (an area's error: the map it is drawn on)
            raise InputError(f"{args.input}: {exc}") from None
    else:
        scenario = read_scenario(args.input)
    if args.target_format == "geojson":
        if args.origin:
            scenario = replace(scenario, geo_origin=_origin(args.origin))
        write_json(scenario_to_geojson(scenario), args.output)
        print(f"wrote {args.output}: {scenario.num_targets} targets, "
              f"{scenario.num_drones} depots")
        if scenario.terrain is not None:
            print(f"earlybird: warning: {args.input}: its terrain (a grid of heights, not "
                  "features) is not carried into GeoJSON: convert it back with the DEM "
                  f"(settings terrain = \"DEM\" and agl_m = {scenario.terrain.agl_m:g})",
                  file=sys.stderr)
        return 0
    write_scenario(scenario, args.output)
    print(f"wrote {args.output}: {scenario.num_targets} targets, {scenario.num_drones} drones, "
          f"N = {scenario.rounds}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from earlybird.io.export import export_file_names, export_plan

    out = check_output_folder(args.output)
    scenario = _read(args.scenario, args.settings)
    if args.origin:
        scenario = replace(scenario, geo_origin=_origin(args.origin))
    elif scenario.geo_origin is None:
        raise InputError(f"{args.scenario}: has no geographic reference (geo.lon_0, "
                         "geo.lat_0) for map missions: give --origin LON,LAT, or convert it "
                         "from GeoJSON")
    plan = _load_plan(scenario, args.plan, can_force=False)  # never a mission of a bad plan
    inputs = [p for p in (args.scenario, args.settings, args.plan) if p]
    for name in export_file_names(scenario, plan, args.format):  # before any is written
        check_output(out / name, inputs)
    try:
        files = export_plan(scenario, plan, args.format, out, altitude_m=args.altitude,
                            firmware=args.firmware, vehicle=args.vehicle,
                            heading_deg=args.heading, terrain_frame=args.terrain_frame,
                            terrain_tolerance_m=args.terrain_tolerance)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    print(f"wrote {len(files)} file(s) to {args.output}"
          + (f" (rounds {plan.fixed_rounds + 1} on: 1..{plan.fixed_rounds} are flown)"
             if plan.fixed_rounds and args.format in ("qgc", "wpl") else ""))
    if args.format in ("qgc", "wpl") and scenario.terrain is not None:
        frame = ("above mean sea level, waypoints along the ground within "
                 f"{args.terrain_tolerance:g} m" if args.terrain_frame == "amsl"
                 else "in the terrain frame (the autopilot follows the ground)")
        print(f"  flying height {scenario.terrain.agl_m:g} m above the ground, {frame}")
    elif args.format in ("qgc", "wpl"):
        from earlybird.io.export import mission_altitude

        height = mission_altitude(scenario, args.altitude)
        own = sorted({(a.id, a.altitude_m) for a in scenario.areas
                      if a.altitude_m is not None and a.altitude_m != height})
        print(f"  flying height {height:g} m"
              + "".join(f"; area {printable(i, 40)} at {h:g} m (its footprint's height)"
                        for i, h in own))
        for area in scenario.areas:
            if area.altitude_m is None:
                print(f"earlybird: warning: area {printable(area.id, 40)}: no flying height "
                      f"for its {area.footprint_m:g} m footprint (altitude_m, or the camera "
                      f"in the settings): its points are flown at {height:g} m",
                      file=sys.stderr)
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from earlybird.report import write_plan_report

    check_output(args.output, [p for p in (args.scenario, args.settings, args.plan,
                                           args.basemap) if p])
    scenario = _read(args.scenario, args.settings)
    problems: list[str] = []
    plan = _load_plan(scenario, args.plan, args.force, problems=problems)
    write_plan_report(scenario, plan, args.output, problems, basemap=args.basemap)
    print(f"wrote {args.output}")
    return 0


def _cmd_timeline(args: argparse.Namespace) -> int:
    from earlybird.io.timeline import write_timeline_csv
    from earlybird.model.timeline import timeline_text

    inputs = [p for p in (args.scenario, args.settings, args.plan) if p]
    if args.output:
        check_output(args.output, inputs)
    if args.gantt:
        check_output(args.gantt, [*inputs, args.output or ""], option="--gantt",
                     image=True)
    scenario = _read(args.scenario, args.settings)
    plan = _load_plan(scenario, args.plan, args.force)
    print(timeline_text(scenario, plan))
    if args.output:
        write_timeline_csv(scenario, plan, args.output)
        print(f"wrote {args.output}")
    if args.gantt:
        from earlybird.plotting import save_gantt

        save_gantt(scenario, plan, args.gantt)
        print(f"wrote {args.gantt}")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from earlybird.plotting import save_plan_figure

    check_output(args.output, [p for p in (args.scenario, args.settings, args.plan) if p],
                 image=True)
    scenario = _read(args.scenario, args.settings)
    plan = _load_plan(scenario, args.plan, args.force)
    save_plan_figure(scenario, plan, args.output)
    print(f"wrote {args.output}")
    return 0


def _cmd_areas(args: argparse.Namespace) -> int:
    from earlybird.io.formats import read_scenario, write_scenario
    from earlybird.operations.areas import coverage, derive_points

    check_output(args.output, [p for p in (args.scenario, args.priority) if p])
    started = time.perf_counter()
    scenario = read_scenario(args.scenario)
    if not scenario.areas:
        raise InputError(f"{args.scenario}: areas: the scenario has no search areas")
    from earlybird.operations.areas import read_priority

    cells = read_priority(args.priority, scenario) if args.priority else None
    try:
        derived, report = derive_points(scenario, cells)
    except InputError as exc:  # (an area's error: the scenario file it is in)
        raise InputError(f"{args.scenario}: {exc}") from None
    write_scenario(derived, args.output)
    for item in report:
        seen = coverage(derived, item.area)
        print(f"area {printable(item.area, 40)}: {item.points} points for "
              f"{item.region_m2 / 1e4:.2f} ha ({item.points / max(item.ideal, 1e-9):.2f}x the "
              f"ideal lattice's {item.ideal:.0f}), discs cover {100 * seen:.2f} %")
        for note in item.notes:
            print(f"  note: {note}")
    print(f"wrote {args.output}: {derived.num_targets} targets "
          f"({time.perf_counter() - started:.2f} s)")
    return 0


COMMANDS = {"areas": _cmd_areas, "convert": _cmd_convert, "export": _cmd_export,
            "report": _cmd_report, "timeline": _cmd_timeline, "plot": _cmd_plot}
