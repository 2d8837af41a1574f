"""Commands that read flight logs: ``calibrate`` (energy models fitted from
logs) and ``events --from-log`` (a round's logs to the events of replan)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from earlybird.cli._common import _read, as_flags
from earlybird.errors import InputError
from earlybird.io.files import check_output


def add_commands(sub: Any) -> None:
    """Register this module's commands on the ``earlybird`` parser."""
    cal = sub.add_parser("calibrate", help="fit an airframe's energy model from flight logs "
                                           "(.ulg, .tlog, .bin; needs earlybird[logs])")
    cal.add_argument("logs", nargs="+", metavar="LOG", help="PX4 ULog (.ulg), MAVLink "
                                                            "telemetry (.tlog) or ArduPilot "
                                                            "DataFlash (.bin) logs")
    cal.add_argument("-o", "--output", help="the profile JSON to write (its 'linear' and "
                                            "'rotary_wing' objects are scenario energy models)")
    cal.add_argument("--json", action="store_true", help="print the profile as JSON instead "
                                                         "of the report")
    cal.add_argument("--plot", metavar="PNG", help="measured against predicted power over time")
    cal.add_argument("--units", choices=["Wh", "J", "kJ"], default="Wh",
                     help="units of the linear model's coefficients (default Wh; the "
                          "rotary-wing model is in Wh)")
    cal.add_argument("--window", type=float, default=10.0, metavar="S",
                     help="seconds per fitted window (default 10)")
    for name, text in (("mass_kg", "take-off mass"), ("disc_area_m2", "rotor disc area, all "
                       "rotors"), ("rotor_radius_m", "rotor radius"),
                       ("rotor_speed_rad_s", "rotor speed"), ("air_density", "air density"),
                       ("efficiency", "battery-to-rotor efficiency")):
        cal.add_argument(f"--{name.replace('_', '-')}", dest=name, type=float, default=None,
                         help=f"the airframe's {text} for the rotary-wing fit (default: the "
                              "phantom4pro preset)")

    ev = sub.add_parser("events", help="a round's flight logs to the events replan needs "
                                       "(earlybird.events/1)")
    ev.add_argument("scenario", help="scenario JSON (or GeoJSON with --settings)")
    ev.add_argument("plan", help="the plan that was flown")
    ev.add_argument("--from-log", dest="logs", nargs="+", required=True, metavar="LOG",
                    help="the round's logs, one per drone (.ulg, .tlog, .bin)")
    ev.add_argument("--round", type=int, required=True, dest="round_",
                    help="the round the logs are of (after_round)")
    ev.add_argument("--drone", action="append", default=[], metavar="ID=LOG",
                    help="which drone flew which log (repeatable); other .tlog logs are "
                         "matched by MAVLink system id k = the scenario's k-th drone")
    ev.add_argument("--inspect-radius", type=float, default=10.0, metavar="M",
                    help="a target counts as inspected when the drone came within this many "
                         "metres and stayed its hover_s (default 10)")
    ev.add_argument("--home-radius", type=float, default=25.0, metavar="M",
                    help="a log that ends farther than this from the drone's depot is a lost "
                         "drone (default 25)")
    ev.add_argument("--energy-units", choices=["Wh", "J", "kJ"], default=None,
                    help="the scenario's energy units, for energy_used and battery (default: "
                         "Wh for a rotary-wing model; a linear model's units are unknown, and "
                         "without this those two are left out)")
    ev.add_argument("--wind-from-logs", action="store_true",
                    help="add a wind event: the wind the logs measured in the air becomes the "
                         "forecast of the rounds left")
    ev.add_argument("--wind-error-mps", type=float, default=0.0, metavar="E",
                    help="with --wind-from-logs: eight ensemble members E off the measured "
                         "wind, every 45 degrees (default 0; the report says how steady the "
                         "measured wind was)")
    ev.add_argument("--settings", help="settings for a GeoJSON scenario")
    ev.add_argument("-o", "--output", required=True, help="events JSON to write")


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from earlybird.io.flightlogs import read_log
    from earlybird.io.formats import write_json
    from earlybird.operations.calibrate import airframe_from, calibrate, plot, report

    started = time.perf_counter()
    if args.output:
        check_output(args.output, args.logs)
    if args.plot:
        check_output(args.plot, [*args.logs, *([args.output] if args.output else [])],
                     option="--plot", image=True)
    frame = airframe_from(vars(args))
    logs = [read_log(path) for path in args.logs]
    try:
        cal = calibrate(logs, window_s=args.window, airframe=frame)
    except InputError as exc:  # the library names fields; here they are flags
        raise InputError(as_flags(str(exc))) from None
    data = cal.to_dict(args.units)
    data["seconds"] = round(time.perf_counter() - started, 3)
    if args.output:
        write_json(data, args.output)
    if args.plot:
        plot(cal, args.plot)
    if args.json:
        print(json.dumps(data, indent=1))
    else:
        print(report(cal, args.units))
        if args.output:
            print(f"wrote {args.output}")
    return 0


def _cmd_events(args: argparse.Namespace) -> int:
    from earlybird.io.formats import read_plan_dict, write_json
    from earlybird.operations.from_logs import round_events

    check_output(args.output, [args.scenario, args.plan, *args.logs])
    scenario = _read(args.scenario, args.settings)
    plan_data = read_plan_dict(args.plan)
    from earlybird.io.formats import plan_from_dict

    plan = plan_from_dict(plan_data, scenario, args.plan)
    named: dict[str, str] = {}
    for item in args.drone:
        drone, sep, path = item.partition("=")
        if not sep or not drone or not path:
            raise InputError(f"--drone: expected ID=LOG, got {item!r}")
        named[path] = drone
    unknown = set(named) - set(args.logs)
    if unknown:
        raise InputError(f"--drone: {sorted(unknown)[0]!r} is not one of the --from-log logs")
    if args.wind_error_mps and not args.wind_from_logs:
        raise InputError("--wind-error-mps: needs --wind-from-logs (the wind it spreads)")
    try:
        found = round_events(scenario, plan, args.logs, args.round_, named=named,
                             inspect_radius=args.inspect_radius, home_radius=args.home_radius,
                             energy_units=args.energy_units, wind=args.wind_from_logs,
                             wind_error_mps=args.wind_error_mps)
    except InputError as exc:  # the library names fields; here they are flags
        raise InputError(as_flags(str(exc))) from None
    doc, measured = found.events, found.measured
    for note in found.notes:
        print(f"earlybird: note: {note}", file=sys.stderr)
    write_json(doc, args.output)
    kinds: dict[str, int] = {}
    for event in doc["events"]:
        kinds[event["type"]] = kinds.get(event["type"], 0) + 1
    print(f"wrote {args.output}: after round {args.round_}, "
          + (", ".join(f"{v} {k}" for k, v in kinds.items()) or "no events"))
    if measured is not None:
        print(f"  wind: {measured.text()}" + ("; the rounds left are planned in it"
                                              if args.wind_from_logs else
                                              " (--wind-from-logs plans the rounds left in it)"))
    return 0


COMMANDS = {"calibrate": _cmd_calibrate, "events": _cmd_events}
