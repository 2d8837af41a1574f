"""``earlybird`` generate, plan, check and bound: scenarios in, plans and their bounds out."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import fields, replace
from typing import Any

from earlybird.cli._common import (
    EXIT_BAD_INPUT,
    EXIT_VIOLATIONS,
    _best_bound,
    _clean_bound,
    _force_arg,
    _gap_text,
    _live_progress,
    _load_plan,
    _read,
    _scenario_arg,
    _seconds,
    _seconds_or_zero,
    _seed,
    _solver_flags,
    _solver_params,
    _summary,
    _weights,
    as_flags,
    finish_reserve,
)
from earlybird.errors import InputError, printable
from earlybird.io.files import check_output
from earlybird.io.formats import (
    plan_to_dict,
    read_plan_dict,
    write_plan,
    write_scenario,
)
from earlybird.model.generate import PRESETS, ScenarioParams, generate_scenario
from earlybird.model.plan import Plan, Status
from earlybird.model.scenario import Scenario
from earlybird.stopping import graceful_interrupt, interrupted
from earlybird.tours.candidates import ORDER_METHODS

FIRST_PLAN_S_PER_TARGET = {"gap": 3e-5, "ils": 8e-5}
"""What a solver needs per target before it has any plan, in phases that run
to their end: ``gap``'s visiting orders and candidate tours (measured on 2
cores: 1.6 s for 50,000 targets, 4.2 s for 200,000), and for ``ils`` also
its first construction (2.9 s for 50,000). A time limit well below it is
refused at once rather than overrun (README, "Limits")."""


def _wind_arg(text: str) -> tuple[float, float]:
    """``--wind SPEED,FROM``: checked like the scenario's wind (one line, exit 2)."""
    from earlybird.model.wind import WindVector

    parts = text.split(",")
    try:
        speed, direction = (float(p) for p in parts)
        vector = WindVector(speed, direction)
    except ValueError as exc:
        detail = str(exc) if len(parts) == 2 else f"expected SPEED,FROM, got {text!r}"
        raise argparse.ArgumentTypeError(detail) from None
    return vector.speed_mps, vector.from_deg


def add_commands(sub: Any) -> None:
    """Register this module's commands on the ``earlybird`` parser."""
    from earlybird.solvers import SOLVERS

    gen = sub.add_parser("generate", help="write a random scenario (paper presets)")
    gen.add_argument("--preset", choices=sorted(PRESETS), default="paper")
    gen.add_argument("--seed", type=_seed, default=0, help="random seed, 0..2**63-1 (default 0)")
    special = {  # parameters whose flags say more than "the preset's default"
        "wind": dict(type=_wind_arg, metavar="SPEED,FROM",
                     help="a nominal wind for every round: its speed (m/s) and the direction "
                          "it blows from (degrees clockwise from north), for example 6,250 "
                          "(default: still air)"),
        "wind_error_mps": dict(type=float, metavar="E",
                               help="the forecast's error (m/s): eight ensemble members around "
                                    "the --wind, every 45 degrees, so that every plan holds "
                                    "under every wind within E of it (default 0)"),
        "wind_gust_mps": dict(type=float, metavar="G",
                              help="gusts on top of the error (m/s): the members then cover "
                                   "every wind within E + G (default 0; docs/wind.md)"),
    }
    for f in fields(ScenarioParams):
        if f.name in special:
            gen.add_argument(f"--{f.name.replace('_', '-')}", dest=f.name, default=None,
                             **special[f.name])
            continue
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
    plan.add_argument("-o", "--output", required=True,
                      help="plan JSON to write (-: standard output, the report then on "
                           "standard error)")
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
          + (f", {len(scenario.airspace.no_fly)} no-fly zones" if scenario.airspace else "")
          + (f", wind {scenario.wind.nominal.nominal.speed_mps:g} m/s from "
             f"{scenario.wind.nominal.nominal.from_deg:g} deg" if scenario.wind else "")
          + (f" and {len(scenario.wind.nominal.ensemble)} ensemble members"
             if scenario.wind and scenario.wind.nominal.ensemble else "")
          + (f", {scenario.terrain.relief_m:.0f} m of relief flown "
             f"{scenario.terrain.agl_m:g} m above it" if scenario.terrain else ""))
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from earlybird.check import check_plan

    started = time.perf_counter()
    inputs = [p for p in (args.scenario, args.settings) if p]
    check_output(args.output, inputs)
    if args.plot:
        check_output(args.plot, [*inputs, args.output], option="--plot", image=True)
    scenario = _read(args.scenario, args.settings)
    bare = []
    if scenario.areas:
        from earlybird.operations.areas import areas_without_points

        bare = areas_without_points(scenario)
    if bare:
        raise InputError(f"{args.scenario}: areas: {printable(bare[0], 40)} has no inspection "
                         f"points yet: earlybird areas {args.scenario} -o SCENARIO2, then plan "
                         "SCENARIO2")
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
                           - finish_reserve(args.time_limit), 0.01))
    first = FIRST_PLAN_S_PER_TARGET.get(args.algorithm, 0.0) * scenario.num_targets
    if time_limit is not None and first > time_limit + 1.0:
        spent = time.perf_counter() - args.started
        raise InputError(
            f"--time-limit {args.time_limit:g}: {scenario.num_targets:,} targets need about "
            f"{first:.0f} s before -a {args.algorithm} has a first plan (phases that cannot "
            f"stop midway), and {time_limit:.1f} s are left after reading the "
            f"scenario ({spent:.1f} s): give at least {first + spent + 2:.0f} s")
    from earlybird.operations.planning import plan_mission, with_reserve

    try:
        with_reserve(scenario, args.reserve)  # a bad reserve: one line, before planning
    except ValueError as exc:
        raise InputError(as_flags(str(exc))) from None
    with graceful_interrupt(), _live_progress(args.algorithm):  # Ctrl-C: the best so far
        result = plan_mission(scenario, args.algorithm, time_limit=time_limit,
                              seed=args.seed, reserve=args.reserve, **params)
    result = replace(result, plan=replace(result.plan,
                                          runtime_s={"read": read_s, **result.runtime_s}))
    if args.bounds:
        # the route bound from the plan's flights, or beyond the labelling's
        # reach the tour LP (docs/optimisation.md), in 30 s
        with graceful_interrupt():
            found = _best_bound(scenario, result.plan, 30.0, order=args.param_order or "2opt")
        result = replace(result, bounds=found.bounds)
    elif args.algorithm == "opt":  # its bound holds over its candidates only: one over all
        result = _with_all_tours_bound(scenario, result, args)  # plans beside it
    # the total is the command's, reading and bounds included (what a user waited)
    result = replace(result, plan=replace(result.plan, runtime_s={
        **{k: v for k, v in result.plan.runtime_s.items() if k != "total"},
        "total": time.perf_counter() - args.started}))
    plan = result.plan
    report = check_plan(scenario, plan_to_dict(result, scenario), verify_bounds=False)
    if not report.ok:  # a solver bug, never bad input: refuse to write the plan
        for line in report.violations + report.mismatches:
            print(f"earlybird: internal error: {line}", file=sys.stderr)
        return 3
    write_plan(result, scenario, args.output)
    to_stdout = args.output == "-"  # the plan is standard output: the report goes to stderr
    print(_summary(scenario, result), file=sys.stderr if to_stdout else sys.stdout)
    if not to_stdout:
        print(f"wrote {args.output}")
    if args.plot:
        from earlybird.plotting import save_plan_figure

        save_plan_figure(scenario, plan, args.plot)
        print(f"wrote {args.plot}")
    return 0


def _with_all_tours_bound(scenario: Scenario, result: Any, args: argparse.Namespace) -> Any:
    """``result`` with the all-tours bound, in what is left of --time-limit
    (10 s without one): a certified bound over every plan beside opt's."""
    from earlybird.bounds.all_tours import all_tours_bound

    left = 10.0 if args.time_limit is None else (
        args.time_limit - (time.perf_counter() - args.started) - finish_reserve(args.time_limit))
    if left <= 0.05 or interrupted() or result.status is Status.INTERRUPTED:
        return result  # (after Ctrl-C: the plan, at once)
    try:
        with graceful_interrupt():
            bound = all_tours_bound(scenario, time_limit=left)
    except ValueError:  # an energy model with no linear form
        return result
    return replace(result, bounds={**result.bounds, "all_tours_bound": bound.value})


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

    found = _best_bound(scenario, plan, args.time_limit, order=args.tsp,
                        candidates=args.candidates, long=not args.no_routes)
    bounds, runs, lines = found.bounds, found.runs, found.lines
    labels = {"candidate_lp_bound": f"LP over the candidate tours ({args.tsp})",
              "all_tours_bound": "all tours (knapsack LP, see earlybird.bounds.all_tours)",
              "tour_lp_bound": "tour LP (legs of each round, cuts)",
              "route_bound": "LP over flights (column generation, ng-routes)"}
    best_key = found.best_key
    valid = {k: v for k, v in bounds.items() if k != "candidate_lp_bound"}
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


COMMANDS = {"generate": _cmd_generate, "plan": _cmd_plan, "check": _cmd_check, "bound": _cmd_bound}
