"""``earlybird`` replan and simulate: a mission in progress, and under faults."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from earlybird.cli._common import (
    _load_plan,
    _read,
    _scenario_arg,
    _seconds,
    _seed,
    _summary,
    as_flags,
    finish_reserve,
)
from earlybird.errors import InputError
from earlybird.io.files import check_output
from earlybird.io.formats import (
    write_plan,
    write_scenario,
)
from earlybird.stopping import graceful_interrupt, interrupted


def add_commands(sub: Any) -> None:
    """Register this module's commands on the ``earlybird`` parser."""
    from earlybird.solvers import SOLVERS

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
                          "new_targets_per_hour, new_target_value, reserve, wind_error_mps, "
                          "gust_mps (all default 0)")
    sim.add_argument("--policy", default="static,replan",
                     help="static, replan or both, comma-separated (default both)")
    sim.add_argument("--seeds", type=int, default=10, metavar="K")
    sim.add_argument("-a", "--algorithm", default="ils", choices=sorted(SOLVERS))
    sim.add_argument("--time-limit", type=_seconds, default=1.0, metavar="S",
                     help="per plan and replan (default 1)")
    sim.add_argument("--plan-wind", choices=["ignore", "forecast", "ensemble",
                                             "ensemble+gusts"],
                     default="forecast", help="what plans know of the wind: still air, the "
                     "scenario's forecast (default), its nominal wind plus eight members "
                     "covering every wind within wind_error_mps, or within wind_error_mps + "
                     "gust_mps (every flight guaranteed, shorter flights)")
    sim.add_argument("--plot", metavar="PNG", help="coverage per round and W(N) per policy")
    sim.add_argument("--json", metavar="OUT", help="every run and the summary as JSON")


def _cmd_replan(args: argparse.Namespace) -> int:
    from earlybird.operations.replan import (
        changes_text,
        default_stability_penalty,
        read_events,
        replan,
    )

    inputs = [p for p in (args.scenario, args.settings, args.plan, args.events) if p]
    check_output(args.output, inputs)
    check_output(args.scenario_out, inputs, option="--scenario-out",
                 outputs={"-o": args.output})
    events = read_events(args.events)  # (a bad events file: said before any work)
    scenario = _read(args.scenario, args.settings)
    plan = _load_plan(scenario, args.plan, can_force=False)
    stable = args.stable
    if stable is not None and stable < 0:
        stable = default_stability_penalty(scenario, events.after_round)
    try:
        with graceful_interrupt():
            done = replan(scenario, plan, events, method=args.algorithm,
                          time_limit=_left(args), seed=args.seed, stable=stable,
                          reserve=args.reserve, allow_unplanned=args.allow_unplanned)
    except ValueError as exc:
        message = as_flags(str(exc))
        raise InputError(message if message != str(exc) else f"replan: {exc}") from None
    write_scenario(done.scenario, args.scenario_out)
    write_plan(done.result, done.scenario, args.output)
    print(_summary(done.scenario, done.result))
    print(changes_text(done, events.after_round))
    print(f"wrote {args.scenario_out}, {args.output}")
    return 0


def _left(args: argparse.Namespace) -> float | None:
    """What is left of ``--time-limit`` for the solver, which covers the whole
    command (as ``plan``'s: reading, the legs around zones, the old plan's
    metrics), less a margin for writing the result."""
    if args.time_limit is None:
        return None
    import time

    spent = time.perf_counter() - args.started
    return max(args.time_limit - spent - finish_reserve(args.time_limit), 0.01)


def _cmd_simulate(args: argparse.Namespace) -> int:
    import json

    from earlybird.operations.simulate import (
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
                                         time_limit=args.time_limit, plan_wind=args.plan_wind)
                        for policy in policies]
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


COMMANDS = {"replan": _cmd_replan, "simulate": _cmd_simulate}
