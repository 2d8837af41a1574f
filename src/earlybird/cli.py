"""The ``earlybird`` command line.

Bad input ends with one line on stderr naming the file, field and value,
and exit code 2; a plan with violations makes ``check`` exit with 1.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import fields, replace
from typing import Any, NoReturn

from earlybird import __version__
from earlybird.candidates import ORDER_METHODS
from earlybird.distances import AirspaceLegs
from earlybird.errors import InputError, one_line, printable
from earlybird.generate import PRESETS, ScenarioParams, generate_scenario
from earlybird.io.files import check_output, check_output_folder
from earlybird.io.formats import (
    plan_from_dict,
    plan_to_dict,
    read_plan_dict,
    read_scenario,
    write_plan,
    write_scenario,
)
from earlybird.plan import Plan, Result
from earlybird.scenario import Scenario
from earlybird.stopping import graceful_interrupt, interrupted

EXIT_BAD_INPUT = 2
EXIT_VIOLATIONS = 1


def _read(path: str, settings: str | None = None, rounds: int | None = None) -> Scenario:
    """A scenario from earlybird.scenario/1 or GeoJSON (with its settings)."""
    from earlybird.io.geo import is_geojson

    if is_geojson(path):
        from earlybird.io.geo import load_settings, read_geojson

        return read_geojson(path, load_settings(settings), rounds=rounds)
    if settings:
        raise InputError(f"--settings: applies to GeoJSON input only, and {path} is an "
                         "earlybird.scenario/1 file (edit it instead)")
    return read_scenario(path)


def _scenario_arg(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="earlybird.scenario/1 JSON or GeoJSON")
    parser.add_argument("--settings", metavar="FILE",
                        help="GeoJSON input: rounds, weights, energy, profiles (JSON or TOML)")


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (argparse prints the whole usage
    first) and exits with the bad-input code; subcommands inherit it."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} -h)\n")


def _seed(text: str) -> int:
    """``--seed``: an integer in 0..2**63-1 (docs: the kernels use it mod 2**32)."""
    from earlybird.solvers.params import seed_ok

    try:
        return seed_ok(int(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("seed: ")
                                         if "seed:" in str(exc)
                                         else f"must be an integer, got {text!r}") from None


def _seconds(text: str) -> float:
    """``--time-limit``: a number of seconds in (0, a week]."""
    from earlybird.solvers.params import time_limit_ok

    try:
        value = float(text)
        time_limit_ok(value)
    except ValueError as exc:
        message = str(exc).removeprefix("time_limit: ")
        raise argparse.ArgumentTypeError(message if "time_limit" in str(exc)
                                         else f"must be a number of seconds, got {text!r}"
                                         ) from None
    return value


def _weights(text: str) -> str | tuple[float, ...]:
    """``--weights``: ac, tc, or one weight per round (``3,2,1`` or ``[3, 2, 1]``)."""
    if text.strip().lower() in ("ac", "tc"):
        return text.strip().lower()
    items = [item.strip() for item in text.strip().strip("[]").split(",") if item.strip()]
    try:
        return tuple(float(item) for item in items)
    except ValueError:
        raise InputError(f"--weights: expected ac, tc or numbers such as 3,2,1, got "
                         f"{text!r}") from None


@contextmanager
def _live_progress(method: str) -> Iterator[None]:
    """On a terminal, one status line on stderr while a solver runs: the time
    so far and the best W(N) it has reported (as the web planner shows);
    cleared at the end. Elsewhere (a pipe, a log, a test) nothing."""
    from earlybird.stopping import progress_listener

    if not sys.stderr.isatty():
        yield
        return
    started = time.perf_counter()
    best: list[float] = []
    done = threading.Event()

    def show() -> None:
        while not done.wait(0.5):
            w = f"best W(N) so far {best[-1]:.6g}" if best else "building the first plan"
            sys.stderr.write(f"\r\033[Kearlybird: {method}: {w}, "
                             f"{time.perf_counter() - started:.0f} s (Ctrl-C: stop with it)")
            sys.stderr.flush()

    shower = threading.Thread(target=show, daemon=True)
    with progress_listener(best.append):
        shower.start()
        try:
            yield
        finally:
            done.set()
            shower.join()
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()


def _seconds_or_zero(text: str) -> float:
    """``bound --time-limit``: 0 (the quick bounds only) or as :func:`_seconds`."""
    return 0.0 if text.strip() in ("0", "0.0") else _seconds(text)


def _parser() -> argparse.ArgumentParser:
    from earlybird.solvers import SOLVERS

    parser = _Parser(
        prog="earlybird",
        description="Plan multi-round drone inspection flights that see targets early.",
    )
    parser.add_argument("--version", action="version", version=f"earlybird {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    gen = sub.add_parser("generate", help="write a random scenario (paper presets)")
    gen.add_argument("--preset", choices=sorted(PRESETS), default="paper")
    gen.add_argument("--seed", type=_seed, default=0, help="random seed, 0..2**63-1 (default 0)")
    for f in fields(ScenarioParams):
        kind = str if f.name == "weights" else (int if f.type in ("int", int) else float)
        defaults = ", ".join(f"{name} {getattr(params, f.name)}"
                             for name, params in sorted(PRESETS.items()))
        gen.add_argument(f"--{f.name.replace('_', '-')}", dest=f.name, type=kind,
                         default=None, help=f"default: the preset's ({defaults})")
    gen.add_argument("-o", "--output", required=True, help="scenario JSON to write")

    plan = sub.add_parser("plan", help="plan a scenario and write the plan JSON")
    _scenario_arg(plan)
    plan.add_argument("-a", "--algorithm", default="ils", choices=sorted(SOLVERS),
                      help="ils (default: ruin-and-recreate search), gap, opt or tctpa")
    plan.add_argument("--objective", choices=["ac", "tc"], default=None,
                      help="override the scenario's weights (default: keep them)")
    _solver_flags(plan)
    plan.add_argument("--seed", type=_seed, default=0, help="random seed, 0..2**63-1 (default 0)")
    plan.add_argument("--time-limit", type=_seconds, default=None, metavar="S",
                      help="finish within about S seconds (everything included) with the "
                           "best plan so far")
    plan.add_argument("--bounds", action="store_true",
                      help="also compute the candidate LP and all-tours bounds, and in 30 s "
                           "the route bound (beyond 400 reachable targets the tour LP)")
    plan.add_argument("--reserve", type=float, default=0.0, metavar="F",
                      help="plan every flight to use at most (1 - F) of its battery")
    plan.add_argument("-o", "--output", required=True, help="plan JSON to write")
    plan.add_argument("--plot", metavar="PNG", help="also draw the plan")

    check = sub.add_parser("check", help="verify a plan and recompute its metrics")
    _scenario_arg(check)
    check.add_argument("plan")

    bound = sub.add_parser("bound", help="upper bounds on weighted coverage; a plan's gap")
    _scenario_arg(bound)
    bound.add_argument("plan", nargs="?")
    bound.add_argument("--candidates", action="store_true",
                       help="also the LP bound over the candidate tours (--tsp order)")
    bound.add_argument("--tsp", choices=ORDER_METHODS, default="2opt")
    bound.add_argument("--time-limit", type=_seconds_or_zero, default=30.0, metavar="S",
                       help="for the route bound's column generation, or beyond 400 "
                            "reachable targets the tour LP's cuts (default 30; valid "
                            "whenever they stop)")
    bound.add_argument("--no-routes", action="store_true",
                       help="skip the route bound (column generation) or the tour LP")
    bound.add_argument("--json", action="store_true",
                       help="one JSON object: bound (the best), bounds (by name), gap")
    _force_arg(bound)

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
    export.add_argument("--altitude", type=float, default=50.0, metavar="M",
                        help="flight altitude above the take-off point (default 50 m)")
    export.add_argument("--firmware", choices=["px4", "ardupilot", "generic"], default="px4")
    export.add_argument("--vehicle", choices=["multirotor", "fixed-wing", "vtol"],
                        default="multirotor")
    export.add_argument("--origin", metavar="LON,LAT",
                        help="place a planar scenario on the map: its (0, 0) at LON,LAT")
    export.add_argument("--heading", type=float, default=None, metavar="DEG",
                        help="yaw at take-off and every waypoint, degrees clockwise from north "
                             "(default: none, the vehicle keeps its yaw mode)")

    report = sub.add_parser("report", help="one self-contained interactive HTML map of a plan")
    _scenario_arg(report)
    report.add_argument("plan")
    report.add_argument("-o", "--output", required=True, metavar="HTML")
    _force_arg(report)

    timeline = sub.add_parser("timeline", help="take-off, landing and inspection times")
    _scenario_arg(timeline)
    timeline.add_argument("plan")
    timeline.add_argument("-o", "--output", metavar="CSV", help="write every event as CSV")
    timeline.add_argument("--gantt", metavar="PNG", help="draw a Gantt chart")
    _force_arg(timeline)

    rp = sub.add_parser("replan", help="after a round: apply what happened (events), plan the "
                                        "rest")
    _scenario_arg(rp)
    rp.add_argument("plan")
    rp.add_argument("events", help="earlybird.events/1: what happened up to after_round")
    rp.add_argument("-o", "--output", required=True, metavar="NEW_PLAN")
    rp.add_argument("--scenario-out", required=True, metavar="NEW_SCENARIO",
                    help="the updated scenario (rounds_available, release_round, new entries)")
    rp.add_argument("-a", "--algorithm", default="ils", choices=sorted(SOLVERS),
                    help="default ils, started from what is left of the old plan")
    rp.add_argument("--time-limit", type=_seconds, default=None, metavar="S",
                    help="finish within about S seconds with the best plan so far")
    rp.add_argument("--seed", type=_seed, default=0, help="random seed, 0..2**63-1 (default 0)")
    rp.add_argument("--stable", nargs="?", type=float, const=-1.0, default=None,
                    metavar="PENALTY",
                    help="keep each drone's next flight unless changing it gains more than "
                         "PENALTY per target added or removed (W units; default half a "
                         "target of mean value inspected next round)")
    rp.add_argument("--reserve", type=float, default=0.0, metavar="F",
                    help="plan every flight to use at most (1 - F) of its battery")
    rp.add_argument("--allow-unplanned", action="store_true",
                    help="accept flown events listing targets their flight did not plan")

    sim = sub.add_parser("simulate", help="fly the whole mission under faults, seed by seed: "
                                          "the plan as it is, or replanned after every round")
    _scenario_arg(sim)
    sim.add_argument("--faults", required=True, metavar="FAULTS.toml",
                     help="loss_per_flight, energy_sigma, inspection_failure, "
                          "new_targets_per_hour, new_target_value, reserve (all default 0)")
    sim.add_argument("--policy", default="static,replan",
                     help="static, replan or both, comma-separated (default both)")
    sim.add_argument("--seeds", type=int, default=10, metavar="K")
    sim.add_argument("-a", "--algorithm", default="ils", choices=sorted(SOLVERS))
    sim.add_argument("--time-limit", type=_seconds, default=1.0, metavar="S",
                     help="per plan and replan (default 1)")
    sim.add_argument("--plot", metavar="PNG", help="coverage per round and W(N) per policy")
    sim.add_argument("--json", metavar="OUT", help="every run and the summary as JSON")

    experiment = sub.add_parser("experiment", help="the paper's experiments: list, run, report")
    exp_sub = experiment.add_subparsers(dest="experiment_command", required=True)
    exp_sub.add_parser("list", help="the shipped experiment definitions")
    exp_run = exp_sub.add_parser("run", help="run (or resume) an experiment")
    exp_report = exp_sub.add_parser("report", help="figures and CSV of an experiment")
    for p_ in (exp_run, exp_report):
        p_.add_argument("name", help="a shipped experiment (see list) or a definition file")
        p_.add_argument("--store", default="results/experiments.sqlite",
                        help="SQLite results store (default results/experiments.sqlite)")
        p_.add_argument("--small", action="store_true",
                        help="the quick version: <= 30 targets, 2 seeds, 5 s limits")
    exp_run.add_argument("--seeds", type=int, default=None, metavar="K",
                         help="seeds 1..K of every scenario (default: the definition's)")
    exp_run.add_argument("--workers", type=int, default=None, metavar="W",
                         help="local processes (default and at most: the cores, and no more "
                              "than the runs left)")
    exp_run.add_argument("--dask", metavar="ADDRESS", help="tcp://host:8786: run on Dask")
    exp_run.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                         help="--dask: seconds to wait for the scheduler (default 10)")
    exp_run.add_argument("--retry-failed", action="store_true",
                         help="run again the runs stored as failed (default: keep them)")
    exp_run.add_argument("--baseline", action="store_true",
                         help="also run the VRP baseline pyvrp_rounds.py (1 s per round)")
    exp_run.add_argument("--peer", metavar="PATH",
                         help="--baseline: the pyvrp_rounds.py script (default: "
                              "$EARLYBIRD_PEER)")
    exp_report.add_argument("-o", "--output", required=True, metavar="DIR")

    srv = sub.add_parser("serve", help="the web planner and HTTP API (needs earlybird[serve])")
    srv.add_argument("--host", default="127.0.0.1",
                     help="address to listen on (default 127.0.0.1: this machine only; any "
                          "other address requires the API token)")
    srv.add_argument("--port", type=int, default=8765)
    srv.add_argument("--data", metavar="DIR", default=None,
                     help="where scenarios, jobs and plans are kept (default "
                          "~/.local/share/earlybird/serve)")
    srv.add_argument("--workers", type=int, default=1, metavar="W",
                     help="planning processes (default 1; more requests wait in a queue)")
    srv.add_argument("--max-upload-mb", type=float, default=20.0, metavar="MB",
                     help="largest request body (default 20 MiB; larger ones get 413)")
    srv.add_argument("--token", action="store_true",
                     help="require the API token on 127.0.0.1 too")
    srv.add_argument("--allowed-host", action="append", default=[], metavar="NAME[:PORT]",
                     help="also answer requests for this Host (a name the server is reached "
                          "by, e.g. behind a proxy); others get 421 (repeatable)")
    srv.add_argument("--max-time-limit", type=_seconds, default=3600.0, metavar="S",
                     help="the longest a job may plan (default 3600 s; also for jobs that "
                          "set no time limit)")

    plot = sub.add_parser("plot", help="draw a plan's flights and coverage curve")
    _scenario_arg(plot)
    plot.add_argument("plan")
    plot.add_argument("-o", "--output", required=True, help="PNG to write")
    _force_arg(plot)
    return parser


def _flag_table() -> dict[str, tuple[str, Any, list[str]]]:
    """Every solver option: flag -> (parameter name, its dataclass field, solvers)."""
    from earlybird.solvers.params import PARAMS

    table: dict[str, tuple[str, Any, list[str]]] = {}
    for method, cls in PARAMS.items():
        for f in fields(cls):
            flag = f.metadata.get("flag")
            if flag is None:
                continue
            if flag in table:
                table[flag][2].append(method)
            else:
                table[flag] = (f.name, f, [method])
    return table


def _solver_flags(parser: argparse.ArgumentParser) -> None:
    """``plan``'s solver options, made from the solvers' parameter classes."""
    for flag, (name, f, methods) in _flag_table().items():
        meta = f.metadata
        where = "-a " + "/".join(methods)
        kwargs: dict[str, Any] = {"dest": f"param_{name}", "default": None,
                                  "help": f"{where}: {meta['help']}"}
        if "choices" in meta:
            kwargs["choices"] = meta["choices"]
        elif "type" in meta:
            kwargs.update(type=meta["type"], metavar=meta.get("metavar"))
        else:  # a switch
            kwargs.update(action="store_const", const=True)
        parser.add_argument(flag, **kwargs)


def _solver_params(args: argparse.Namespace) -> dict[str, Any]:
    """The options given on the command line, as the chosen solver's parameters."""
    from earlybird.solvers.params import solver_params

    params: dict[str, Any] = {}
    flag_of = {}
    for flag, (name, f, methods) in _flag_table().items():
        value = getattr(args, f"param_{name}")
        if value is None:
            continue
        if args.algorithm not in methods:
            if flag == "--tsp" and args.bounds:
                continue  # the order of the candidate bound
            raise InputError(f"{flag}: applies to -a {' or '.join(methods)} only, got "
                             f"-a {args.algorithm}")
        params[name] = f.metadata.get("values", {}).get(value, value)
        flag_of[name] = flag
    try:
        solver_params(args.algorithm, **params)
    except ValueError as exc:
        name, _, rest = str(exc).partition(": ")
        raise InputError(f"{flag_of.get(name, name)}: {rest}") from None
    return params


def _force_arg(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--force", action="store_true",
                        help="read a plan that fails the checker anyway, to inspect it "
                             "(never for export)")


def _summary(scenario: Scenario, result: Result) -> str:
    plan, m = result.plan, result.plan.metrics
    n = scenario.num_targets
    lines = [
        f"{plan.algorithm} on {printable(scenario.name or 'scenario')}: {n} targets, "
        f"{scenario.num_drones} drones, N = {scenario.rounds}",
        f"  new per round      {m.new_per_round}",
        f"  covered            {m.total_coverage}/{n} "
        f"({100.0 * m.total_coverage / n:.1f} %) by round {m.completion_round}",
        f"  weighted coverage  {m.weighted_coverage:.6g}",
        f"  accumulative cov.  {m.accumulative_coverage} (max {n * scenario.rounds})",
        f"  avg delay          {m.avg_delay_rounds:.3f} rounds, {m.avg_delay_s:.1f} s",
        f"  energy / flight    {m.energy_total:.6g} / {m.flight_time_s:.1f} s",
    ]
    status = f"  status             {result.status.value}"
    if result.bound is not None and result.gap is not None:
        status += f", bound {result.bound:.6g}, gap {100 * result.gap:.3f} %"
    lines.append(status)
    for key, label in (("candidate_lp_bound", "over these candidates"),
                       ("all_tours_bound", "over all tours"),
                       ("tour_lp_bound", "tour LP"),
                       ("route_bound", "over flights (LP)")):
        if key in result.bounds:
            value = _clean_bound(result.bounds[key])
            lines.append(f"  bound {label:<21} {value:.6g} ("
                         f"{_gap_text(value, m.weighted_coverage, key)})")
    if isinstance(plan.extras.get("model"), str):
        lines.append(f"  model              {plan.extras['model']} (the GaP warm start is the "
                     "plan; give more time for the exact model)")
    if plan.extras.get("dropped"):
        lines.append(f"  dropped            {plan.extras['dropped']} targets left out: their "
                     "tree's flight exceeded the battery (try --split)")
    unreachable = plan.extras.get("unreachable", [])
    if unreachable:
        lines.append(f"  unreachable        {len(unreachable)} targets no drone can "
                     "reach and return from")
        blocked = scenario.blocked_targets
        if blocked:
            ids = ", ".join(f"{printable(scenario.targets[i].id, 20)} ({printable(zone, 20)})"
                            for i, zone in list(blocked.items())[:5])
            more = f" and {len(blocked) - 5} more" if len(blocked) > 5 else ""
            lines.append(f"  in no-fly airspace {len(blocked)} of them: {ids}{more}")
        if len(unreachable) == n:
            lines.append("  hint               " + reach_hint(scenario))
    if "candidates" in result.params:
        lines.append(f"  candidates         {result.params['candidates']} maximal subtours")
    legs = scenario.legs
    if isinstance(legs, AirspaceLegs) and scenario.airspace is not None:
        zones = len(scenario.airspace.no_fly)
        lines.append(f"  airspace           {zones} no-fly zone{'s' if zones != 1 else ''}"
                     + (" and a boundary" if scenario.airspace.boundary else "")
                     + f": legs around them over {len(legs.corners)} corners, "
                     f"{legs.build_s:.3f} s")
    phases = ", ".join(f"{k} {v:.3f} s" for k, v in plan.runtime_s.items())
    lines.append(f"  time               {phases}")
    return "\n".join(lines)


def reach_hint(scenario: Scenario) -> str:
    """Why nothing is reachable: the cheapest round trip against the battery."""
    best_energy, best_u, best_i = float("inf"), 0, 0
    for u, drone in enumerate(scenario.drones):
        energy = scenario.energy.tour_energy(2.0 * scenario.depot_distance_m[u],
                                             scenario.hover_s, drone)
        i = int(energy.argmin())
        if energy[i] < best_energy:
            best_energy, best_u, best_i = float(energy[i]), u, i
    drone = scenario.drones[best_u]
    units = ("Wh" if scenario.energy.name == "rotary-wing" else
             "hover_cost x hover_s + distance_cost x metres" if scenario.energy.name == "linear"
             else f"the {scenario.energy.name} model's units")
    return (f"no target is reachable: the cheapest round trip (drone "
            f"{printable(drone.id, 30)} to target {printable(scenario.targets[best_i].id, 30)} "
            f"and back) needs {best_energy:.6g}, its battery is {drone.battery:.6g} ({units}); "
            "is the battery in the energy model's units?")


def _cmd_generate(args: argparse.Namespace) -> int:
    check_output(args.output)
    overrides = {f.name: getattr(args, f.name) for f in fields(ScenarioParams)}
    if overrides["weights"] is not None:
        overrides["weights"] = _weights(overrides["weights"])
    try:
        scenario = generate_scenario(args.preset, seed=args.seed, **overrides)
    except ValueError as exc:
        raise InputError(f"generate: {exc}") from None
    write_scenario(scenario, args.output)
    print(f"wrote {args.output}: {scenario.num_targets} targets, "
          f"{scenario.num_drones} drones, N = {scenario.rounds}"
          + (f", {len(scenario.airspace.no_fly)} no-fly zones" if scenario.airspace else ""))
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from earlybird.check import check_plan

    started = time.perf_counter()
    inputs = [p for p in (args.scenario, args.settings) if p]
    check_output(args.output, inputs)
    if args.plot:
        check_output(args.plot, [*inputs, args.output], option="--plot", image=True)
    scenario = _read(args.scenario, args.settings)
    if args.objective is not None:
        scenario = replace(scenario, weights=args.objective)
    read_s = time.perf_counter() - started
    params = _solver_params(args)
    if args.time_limit is not None and not args.time_limit > 0:
        raise InputError(f"--time-limit: must be > 0, got {args.time_limit}")
    # The limit covers the whole command: what reading took is spent already,
    # and checking and writing the plan need a moment at the end.
    time_limit = (None if args.time_limit is None
                  else max(args.time_limit - (time.perf_counter() - args.started)
                           - min(1.0, 0.1 * args.time_limit), 0.01))
    from earlybird.replan import plan_mission, with_reserve

    try:
        with_reserve(scenario, args.reserve)  # a bad reserve: one line, before planning
    except ValueError as exc:
        raise InputError(str(exc)) from None
    with graceful_interrupt(), _live_progress(args.algorithm):  # Ctrl-C: the best so far
        result = plan_mission(scenario, args.algorithm, time_limit=time_limit,
                              seed=args.seed, reserve=args.reserve, **params)
    result = replace(result, plan=replace(result.plan,
                                          runtime_s={"read": read_s, **result.runtime_s}))
    if args.bounds:
        bounds = _bounds(scenario, args.param_order or "2opt")
        # the route bound from the plan's flights, or beyond the labelling's
        # reach the tour LP (docs/optimisation.md), in 30 s
        with graceful_interrupt():
            _long_bounds(scenario, 30.0, result.plan, bounds)
        result = replace(result, bounds=bounds)
    plan = result.plan
    report = check_plan(scenario, plan_to_dict(result, scenario), verify_bounds=False)
    if not report.ok:  # a solver bug, never bad input: refuse to write the plan
        for line in report.violations + report.mismatches:
            print(f"earlybird: internal error: {line}", file=sys.stderr)
        return 3
    write_plan(result, scenario, args.output)
    print(_summary(scenario, result))
    print(f"wrote {args.output}")
    if args.plot:
        from earlybird.plotting import save_plan_figure

        save_plan_figure(scenario, plan, args.plot)
        print(f"wrote {args.plot}")
    return 0


def _bounds(scenario: Scenario, order: str, candidates: bool = True) -> dict[str, float]:
    from earlybird.bounds import all_tours_bound
    from earlybird.solvers.opt import candidate_lp_bound

    out: dict[str, float] = {}
    if candidates:
        from earlybird.candidates import candidate_tours

        out["candidate_lp_bound"] = candidate_lp_bound(scenario,
                                                       candidate_tours(scenario, order))
    try:
        out["all_tours_bound"] = all_tours_bound(scenario).value
    except ValueError as exc:
        print(f"earlybird: note: no all-tours bound: {exc}", file=sys.stderr)
    return out


def _cmd_bound(args: argparse.Namespace) -> int:

    scenario = _read(args.scenario, args.settings)
    problems: list[str] = []
    plan = _load_plan(scenario, args.plan, args.force, problems=problems) if args.plan else None
    if args.time_limit is not None and not args.time_limit >= 0:
        raise InputError(f"--time-limit: must be >= 0, got {args.time_limit}")
    with graceful_interrupt():  # Ctrl-C: the bounds so far, all valid
        return _bound_report(args, scenario, plan, problems)


def _bound_report(args: argparse.Namespace, scenario: Scenario, plan: Plan | None,
                  problems: list[str]) -> int:
    import json

    bounds = _bounds(scenario, args.tsp, candidates=args.candidates)
    labels = {"candidate_lp_bound": f"LP over the candidate tours ({args.tsp})",
              "all_tours_bound": "all tours (knapsack LP, see earlybird.bounds)",
              "tour_lp_bound": "tour LP (legs of each round, cuts)",
              "route_bound": "LP over flights (column generation, ng-routes)"}
    runs: dict[str, dict[str, object]] = {}
    lines: list[str] = []
    if not args.no_routes and not interrupted():
        runs, lines = _long_bounds(scenario, args.time_limit, plan, bounds)
    valid = {k: v for k, v in bounds.items() if k != "candidate_lp_bound"}
    best_key = min(valid, key=lambda k: valid[k]) if valid else None
    if args.json:
        out: dict[str, object] = {"bounds": {k: _clean_bound(v) for k, v in bounds.items()}}
        if best_key is not None:
            out["bound"] = _clean_bound(valid[best_key])
            out["tight"] = best_key
        for key, run in runs.items():
            out[f"{key}_run"] = run
        if plan is not None:
            out["plan_feasible"] = not problems
        if plan is not None and best_key is not None:
            value = _clean_bound(valid[best_key])
            w = plan.metrics.weighted_coverage
            out["gap"] = None if problems else (0.0 if value <= 0
                                                else max(0.0, (value - w) / value))
        if interrupted():
            out["interrupted"] = True  # Ctrl-C: the bounds so far (each valid)
        print(json.dumps(out))
        return 0 if valid else EXIT_BAD_INPUT
    for key, value in bounds.items():
        value = _clean_bound(value)
        line = f"{labels[key]:<48} W <= {value:.6g}"
        if plan is not None:
            line += f"   plan W = {plan.metrics.weighted_coverage:.6g}, " + (
                "no gap (the plan is infeasible)" if problems
                else _gap_text(value, plan.metrics.weighted_coverage, key))
        print(line)
    for line in lines:
        print(f"  {line}")
    if best_key is not None:
        value = _clean_bound(valid[best_key])
        line = f"{'best bound (' + best_key + ')':<48} W <= {value:.6g}"
        if plan is not None:
            line += "   " + ("no gap: the plan is infeasible" if problems
                             else _gap_text(value, plan.metrics.weighted_coverage, best_key))
        print(line)
    if interrupted():
        print("interrupted (Ctrl-C): the bounds above are those computed so far, each valid")
    if not bounds:
        return EXIT_BAD_INPUT
    return 0


def _long_bounds(scenario: Scenario, time_limit: float | None, plan: Any,
                 bounds: dict[str, float]) -> tuple[dict[str, dict[str, object]], list[str]]:
    """The bound that can do better than the all-tours one, into ``bounds``:
    the route bound (from the plan's flights) where its labelling applies;
    beyond LABELLING_LIMIT reachable targets, where it would price by the
    knapsack alone and so never beat the all-tours bound (docs/optimisation.md),
    the tour LP. Returns each run's summary by bound name, and a line about
    each for the report."""
    from earlybird.route_bound import LABELLING_LIMIT, route_bound

    if int(scenario.reachable.any(axis=0).sum()) <= LABELLING_LIMIT:
        try:
            rb = route_bound(scenario, time_limit=time_limit,
                             plans=(plan.tours,) if plan is not None else (),
                             progress=_bound_progress("route bound")
                             if sys.stderr.isatty() else None)
        except ValueError as exc:
            print(f"earlybird: note: no route bound: {exc}", file=sys.stderr)
            return {}, []
        bounds["route_bound"] = rb.value
        run = {"iterations": rb.iterations, "columns": rb.columns,
               "seconds": round(rb.seconds, 3), "stopped": rb.stopped, "proven": rb.proven}
        return {"route_bound": run}, [
            f"route bound: {rb.iterations} iterations, {rb.columns} columns, "
            f"{rb.seconds:.1f} s, " + _how_it_stopped(rb.stopped, rb.proven)]
    from earlybird.tour_bound import tour_lp_bound

    lines = [f"route bound: not run: more than {LABELLING_LIMIT} reachable targets, where it "
             "prices by the knapsack alone and is never below the all-tours bound (the tour "
             "LP instead)"]
    try:
        tb = tour_lp_bound(scenario, time_limit=time_limit,
                           progress=_bound_progress("tour LP") if sys.stderr.isatty() else None)
    except ValueError as exc:
        print(f"earlybird: note: no tour LP bound: {exc}", file=sys.stderr)
        return {}, lines
    bounds["tour_lp_bound"] = tb.value
    run = {"iterations": tb.iterations, "cuts": tb.cuts, "blocks": tb.blocks,
           "seconds": round(tb.seconds, 3), "stopped": tb.stopped}
    return {"tour_lp_bound": run}, [
        *lines, f"tour LP: {tb.iterations} solves, {tb.cuts} cuts, {tb.blocks} rounds "
        f"modelled, {tb.seconds:.1f} s, "
        + _how_it_stopped(tb.stopped, tb.stopped == "converged")]


def _how_it_stopped(stopped: str, proven: bool) -> str:
    return "converged" if proven else f"stopped early ({stopped}; still valid)"


def _bound_progress(what: str) -> Any:
    """Every 5 s on a terminal: the bound so far (Ctrl-C keeps it)."""
    last = [time.perf_counter()]

    def show(iteration: int, bound: float, seconds: float) -> None:
        if time.perf_counter() - last[0] >= 5.0:
            last[0] = time.perf_counter()
            print(f"earlybird: {what} {bound:.6g} after {iteration} iterations, "
                  f"{seconds:.0f} s (Ctrl-C stops; still valid)", file=sys.stderr, flush=True)

    return show


def _clean_bound(value: float) -> float:
    """A bound inflated against round-off (1e-7) prints as 0 when it is 0."""
    return 0.0 if value <= 1e-6 else value


def _gap_text(bound: float, w: float, key: str) -> str:
    if bound <= 0:
        return "no gap (nothing can be inspected)"
    gap = 100 * (bound - w) / bound
    if gap < -1e-7 and key == "candidate_lp_bound":
        return (f"{-gap:.2f} % above the candidate bound (the plan flies tours beyond the "
                "candidates)")
    return f"certified gap {max(gap, 0.0):.2f} %"


def _load_plan(scenario: Scenario, path: str, force: bool = False,
               can_force: bool = True, problems: list[str] | None = None) -> Plan:
    """A plan file, checked against the scenario first: a plan that fails the
    checker is refused (one line, the first problem) unless ``force``; then
    a warning says so on stderr, and ``problems`` (when given) gets them."""
    from earlybird.check import check_plan

    data = read_plan_dict(path)
    plan = plan_from_dict(data, scenario, source=path)  # unknown ids: the field's path
    report = check_plan(scenario, data, verify_bounds=False)
    if report.problems and not force:
        more = len(report.problems) - 1
        raise InputError(f"{path}: refusing a plan that fails the checker: "
                         f"{report.problems[0]}" + (f" (and {more} more)" if more else "")
                         + "; see earlybird check"
                         + (", or --force to inspect it anyway" if can_force else ""))
    if report.problems:
        print(f"earlybird: warning: {path} is infeasible ({report.problems[0]}); shown "
              "anyway (--force)", file=sys.stderr)
        if problems is not None:
            problems.extend(str(p) for p in report.problems)
    return plan


def _cmd_check(args: argparse.Namespace) -> int:
    from earlybird.check import check_plan

    scenario = _read(args.scenario, args.settings)
    data = read_plan_dict(args.plan)
    report = check_plan(scenario, data)
    for line in report.violations:
        print(f"violation: {printable(line, 400)}")
    for line in report.mismatches:
        print(f"mismatch: {printable(line, 400)}")
    m = report.metrics
    assert m is not None
    status = "OK" if report.ok else (
        f"FAILED ({len(report.violations)} violations, {len(report.mismatches)} "
        "metric mismatches)")
    print(f"{printable(args.plan, 200)}: {status}; recomputed: covered {m.total_coverage}/"
          f"{scenario.num_targets}, AC {m.accumulative_coverage}, W {m.weighted_coverage:.6g}, "
          f"new per round {m.new_per_round}")
    if report.foreign:
        return EXIT_BAD_INPUT  # the plan is not about this scenario
    return 0 if report.ok else EXIT_VIOLATIONS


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
        scenario = read_geojson(args.input, load_settings(args.settings), rounds=args.rounds,
                                clearance_m=args.clearance)
    else:
        scenario = read_scenario(args.input)
    if args.target_format == "geojson":
        if args.origin:
            scenario = replace(scenario, geo_origin=_origin(args.origin))
        write_json(scenario_to_geojson(scenario), args.output)
        print(f"wrote {args.output}: {scenario.num_targets} targets, "
              f"{scenario.num_drones} depots")
        return 0
    write_scenario(scenario, args.output)
    print(f"wrote {args.output}: {scenario.num_targets} targets, {scenario.num_drones} drones, "
          f"N = {scenario.rounds}")
    return 0


def _origin(text: str) -> tuple[float, float]:
    try:
        lon, lat = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--origin: expected LON,LAT, got {text!r}") from None
    if not (-180 <= lon <= 180 and -90 <= lat <= 90):
        raise InputError(f"--origin: {text!r} is outside [-180, 180] x [-90, 90]")
    return lon, lat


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
                            heading_deg=args.heading)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    print(f"wrote {len(files)} file(s) to {args.output}"
          + (f" (rounds {plan.fixed_rounds + 1} on: 1..{plan.fixed_rounds} are flown)"
             if plan.fixed_rounds and args.format in ("qgc", "wpl") else ""))
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from earlybird.report import write_plan_report

    check_output(args.output, [p for p in (args.scenario, args.settings, args.plan) if p])
    scenario = _read(args.scenario, args.settings)
    problems: list[str] = []
    plan = _load_plan(scenario, args.plan, args.force, problems=problems)
    write_plan_report(scenario, plan, args.output, problems)
    print(f"wrote {args.output}")
    return 0


def _cmd_timeline(args: argparse.Namespace) -> int:
    from earlybird.timeline import timeline_text, write_timeline_csv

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


def _cmd_replan(args: argparse.Namespace) -> int:
    from earlybird.replan import (
        changes_text,
        default_stability_penalty,
        read_events,
        replan,
    )

    inputs = [p for p in (args.scenario, args.settings, args.plan, args.events) if p]
    check_output(args.output, inputs)
    check_output(args.scenario_out, [*inputs, args.output], option="--scenario-out")
    scenario = _read(args.scenario, args.settings)
    plan = _load_plan(scenario, args.plan, can_force=False)
    events = read_events(args.events)
    stable = args.stable
    if stable is not None and stable < 0:
        stable = default_stability_penalty(scenario, events.after_round)
    try:
        with graceful_interrupt():
            done = replan(scenario, plan, events, method=args.algorithm,
                          time_limit=args.time_limit, seed=args.seed, stable=stable,
                          reserve=args.reserve, allow_unplanned=args.allow_unplanned)
    except ValueError as exc:
        raise InputError(f"replan: {exc}") from None
    write_scenario(done.scenario, args.scenario_out)
    write_plan(done.result, done.scenario, args.output)
    print(_summary(done.scenario, done.result))
    print(changes_text(done, events.after_round))
    print(f"wrote {args.scenario_out}, {args.output}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    import json

    from earlybird.simulate import (
        POLICIES,
        read_faults,
        save_simulation_figure,
        simulate_mission,
        summarise,
        summary_text,
    )

    inputs = [p for p in (args.scenario, args.settings, args.faults) if p]
    for path, option in ((args.plot, "--plot"), (args.json, "--json")):
        if path:
            check_output(path, inputs, option=option, image=option == "--plot")
            inputs.append(path)  # two outputs are never one file
    policies = [p.strip() for p in args.policy.split(",") if p.strip()]
    bad = [p for p in policies if p not in POLICIES]
    if bad or not policies:
        raise InputError(f"--policy: expected static, replan or both, got {args.policy!r}")
    if args.seeds < 1:
        raise InputError(f"--seeds: must be >= 1, got {args.seeds}")
    scenario = _read(args.scenario, args.settings)
    faults = read_faults(args.faults)
    outcomes = []
    started = time.perf_counter()
    try:
        with graceful_interrupt():
            for seed in range(1, args.seeds + 1):
                runs = [simulate_mission(scenario, faults, policy, seed, method=args.algorithm,
                                         time_limit=args.time_limit) for policy in policies]
                if interrupted():  # a mission cut short by Ctrl-C is not a mission
                    raise KeyboardInterrupt
                outcomes += runs  # both policies of a seed, or neither: paired
                print(f"seed {seed}/{args.seeds} done, {time.perf_counter() - started:.0f} s",
                      file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        print(f"interrupted: the {len(outcomes)} runs done are summarised", file=sys.stderr)
    except ValueError as exc:
        raise InputError(f"simulate: {exc}") from None
    if not outcomes:
        return 130
    stats = summarise(outcomes)
    print(summary_text(stats))
    if args.plot:
        save_simulation_figure(stats, args.plot, scenario.name)
        print(f"wrote {args.plot}")
    if args.json:
        from earlybird.io.files import atomic_write

        atomic_write(args.json, json.dumps({"summary": stats, "runs": [
            o.to_dict() for o in outcomes]}, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0


def _cmd_experiment(args: argparse.Namespace) -> int:
    from earlybird.experiments import ResultStore, list_experiments, load_experiment

    if args.experiment_command == "list":
        for exp in list_experiments():
            n_tasks = len(exp.tasks())
            algorithms = ", ".join(a["name"] for a in exp.algorithms)
            print(f"{exp.name:<8} {n_tasks:>6} runs  {exp.title}\n{'':<16}algorithms: "
                  f"{algorithms}; seeds {exp.seeds}")
        return 0
    if args.experiment_command == "run":
        if args.workers is not None and args.workers < 1:
            raise InputError(f"--workers: must be >= 1, got {args.workers}")
        if args.seeds is not None and args.seeds < 1:
            raise InputError(f"--seeds: must be >= 1, got {args.seeds}")
        if not 0 < args.connect_timeout <= 600:
            raise InputError(f"--connect-timeout: must be in (0, 600] s, got "
                             f"{args.connect_timeout}")
        if args.dask:
            from earlybird.experiments.runner import dask_address

            args.dask = dask_address(args.dask)
        if args.baseline:
            import os

            peer = args.peer or os.environ.get("EARLYBIRD_PEER")
            if not peer or not os.path.isfile(peer):
                raise InputError(f"--peer: the baseline script pyvrp_rounds.py is needed for "
                                 f"--baseline, got {peer!r} (--peer PATH or EARLYBIRD_PEER)")
            os.environ["EARLYBIRD_PEER"] = os.path.abspath(peer)  # read by the workers
    exp = load_experiment(args.name)
    if args.small:
        exp = exp.small()
    store = ResultStore(args.store, create=args.experiment_command == "run")
    if args.experiment_command == "report":
        try:
            check_output_folder(args.output)
        except InputError:
            store.close()
            raise
    try:
        if args.experiment_command == "run":
            from earlybird.experiments.runner import pending_tasks, run_experiment

            todo = len(pending_tasks(exp, store, args.seeds, args.retry_failed, args.baseline))
            total = len(exp.tasks(args.seeds, args.baseline))
            print(f"{exp.name}: {total} runs, {total - todo} already in {args.store}, "
                  f"{todo} to run")
            try:
                done, failed = run_experiment(exp, store, seeds=args.seeds, workers=args.workers,
                                              dask=args.dask, retry_failed=args.retry_failed,
                                              with_baseline=args.baseline,
                                              connect_timeout=args.connect_timeout)
            except KeyboardInterrupt:
                print("earlybird: interrupted; finished runs are stored, run again to resume",
                      file=sys.stderr)
                return 130
            print(f"{exp.name}: {done} runs done now, {failed} failed"
                  + (" (see the store's error column; --retry-failed)" if failed else ""))
            return 1 if failed else 0
        from earlybird.experiments.report import report_experiment

        try:
            files = report_experiment(exp, store, args.output)
        except ValueError as exc:
            hint = ""
            if not args.small and store.rows(exp.small().name):
                hint = f" (the store has {exp.small().name}: add --small)"
            raise InputError(f"{exc}{hint}") from None
        for path in files:
            print(f"wrote {path}")
        return 0
    finally:
        store.close()


def _cmd_plot(args: argparse.Namespace) -> int:
    from earlybird.plotting import save_plan_figure

    check_output(args.output, [p for p in (args.scenario, args.settings, args.plan) if p],
                 image=True)
    scenario = _read(args.scenario, args.settings)
    plan = _load_plan(scenario, args.plan, args.force)
    save_plan_figure(scenario, plan, args.output)
    print(f"wrote {args.output}")
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    from earlybird.serve import serve

    serve(host=args.host, port=args.port, data=args.data, workers=args.workers,
          max_upload_mb=args.max_upload_mb, token=True if args.token else None,
          allowed=args.allowed_host, max_time_limit=args.max_time_limit)
    return 0


COMMANDS = {"generate": _cmd_generate, "plan": _cmd_plan, "check": _cmd_check,
            "plot": _cmd_plot, "bound": _cmd_bound, "convert": _cmd_convert,
            "export": _cmd_export, "timeline": _cmd_timeline, "report": _cmd_report,
            "replan": _cmd_replan, "simulate": _cmd_simulate,
            "experiment": _cmd_experiment, "serve": _cmd_serve}


def main(argv: Sequence[str] | None = None) -> int:
    code = _main(argv)
    if "earlybird.solvers._highs" in sys.modules:
        from earlybird.solvers._highs import abandoned

        if abandoned():  # a HiGHS thread that would not stop: end the process now
            import os

            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    return code


def _main(argv: Sequence[str] | None = None) -> int:
    started = time.perf_counter()  # --time-limit counts from here (imports: the reserve)
    args = _parser().parse_args(argv)
    args.started = started
    try:
        return COMMANDS[args.command](args)
    except InputError as exc:
        print(f"earlybird: error: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ImportError as exc:  # an optional dependency that is not installed
        print(f"earlybird: error: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # a write that failed late (disk full, a folder made read-only)
        if isinstance(exc, BrokenPipeError):
            return _broken_pipe()
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"earlybird: error: {one_line(where + (exc.strerror or str(exc)))}",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("earlybird: interrupted", file=sys.stderr)
        return 130


def _broken_pipe() -> int:
    """Output piped into ``head`` and the like: stop quietly."""
    import os

    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0




if __name__ == "__main__":
    sys.exit(main())
