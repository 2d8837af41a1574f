"""What every command shares: reading scenarios and plans, the option
types and their limits, solver flags, the plan summary, bounds and
progress on a terminal."""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import fields
from typing import Any, NoReturn

from earlybird.errors import InputError, printable
from earlybird.io.formats import (
    plan_from_dict,
    read_plan_dict,
    read_scenario,
)
from earlybird.model.distances import _ZoneLegs
from earlybird.model.plan import Plan, Result, Status
from earlybird.model.scenario import Scenario, reach_hint
from earlybird.report.sentences import terrain_summary, tightest_flight_line, wind_summary
from earlybird.validate import parse_lon_lat

EXIT_BAD_INPUT = 2
EXIT_VIOLATIONS = 1


def _read(path: str, settings: str | None = None, rounds: int | None = None) -> Scenario:
    """A scenario from earlybird.scenario/1 or GeoJSON (with its settings)."""
    from earlybird.io.geo import is_geojson

    if is_geojson(path):
        from earlybird.io.geo import load_settings, read_geojson

        scenario = read_geojson(path, load_settings(settings), rounds=rounds)
        try:
            return with_area_points(scenario)
        except InputError as exc:  # (an area's error: the map it is drawn on)
            raise InputError(f"{path}: {exc}") from None
    if settings:
        raise InputError(f"--settings: applies to GeoJSON input only, and {path} is an "
                         "earlybird.scenario/1 file (edit it instead)")
    return read_scenario(path)


def with_area_points(scenario: Scenario) -> Scenario:
    """GeoJSON input: the search areas' points derived as it is read
    (:func:`earlybird.operations.areas.with_area_points`)."""
    if not scenario.areas:
        return scenario
    from earlybird.operations.areas import with_area_points as derive

    return derive(scenario)


def _scenario_arg(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="earlybird.scenario/1 JSON or GeoJSON")
    parser.add_argument("--settings", metavar="FILE",
                        help="GeoJSON input: rounds, weights, energy, profiles (JSON or TOML)")


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (argparse prints the whole usage
    first) and exits with the bad-input code; subcommands inherit it. A value
    that starts with a minus and a digit (``--wind -5,250``, ``--origin
    -70.6,-33.4``) is a value, never taken for an option."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        import re

        self._negative_number_matcher = re.compile(r"^-\d|^-\.\d")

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


FLAGS = {"round": "--round", "drone": "--drone", "inspect_radius": "--inspect-radius",
         "home_radius": "--home-radius", "energy_units": "--energy-units",
         "window_s": "--window", "wind": "--wind-from-logs",
         "wind_error_mps": "--wind-error-mps", "reserve": "--reserve", "stable": "--stable"}
"""Library fields (what the API calls them) and the command line's flags for them."""


def as_flags(message: str) -> str:
    """A library message that starts with a field name, with its flag instead
    (the library and the API speak of fields, the command line of flags)."""
    field, sep, rest = message.partition(": ")
    return f"{FLAGS[field]}: {rest}" if sep and field in FLAGS else message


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
    over_candidates = result.solver == "opt" and "candidates" in result.params
    if over_candidates and result.status is Status.OPTIMAL:
        status += " over its candidate tours"  # Problem 2, not every plan (docs/optimisation.md)
    if result.bound is not None and result.gap is not None:
        status += (f", bound {result.bound:.6g}" + (" over them" if over_candidates else "")
                   + f", gap {100 * result.gap:.3f} %")
    lines.append(status)
    if over_candidates and "all_tours_bound" not in result.bounds:
        lines.append("  bound over all plans not computed (earlybird bound SCENARIO PLAN "
                     "certifies one)")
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
        line = f"  candidates         {result.params['candidates']} maximal subtours"
        covers = result.params.get("candidate_targets")
        reachable = n - len(unreachable)
        if isinstance(covers, int) and covers < reachable:
            line += (f" over {covers} of the {reachable} reachable targets (the others need "
                     "flights that are not windows of the drones' orders: -a ils plans them)")
        lines.append(line)
    legs = scenario.legs
    if isinstance(legs, _ZoneLegs) and scenario.airspace is not None:
        zones = len(scenario.airspace.no_fly)
        lines.append(f"  airspace           {zones} no-fly zone{'s' if zones != 1 else ''}"
                     + (" and a boundary" if scenario.airspace.boundary else "")
                     + f": legs around them over {len(legs.corners)} corners, "
                     f"{legs.build_s:.3f} s")
    if scenario.windy:
        lines.append("  wind               " + wind_summary(scenario))
    if scenario.terrain is not None:
        lines.append("  terrain            " + terrain_summary(scenario, plan))
    tight = tightest_flight_line(scenario, plan)
    if tight:
        lines.append("  tightest flight    " + tight)
    phases = ", ".join(f"{k} {v:.3f} s" for k, v in plan.runtime_s.items())
    lines.append(f"  time               {phases}")
    return "\n".join(lines)


def _best_bound(scenario: Scenario, plan: Plan | None, time_limit: float | None, *,
                order: str = "2opt", candidates: bool = True, long: bool = True) -> Any:
    """:func:`earlybird.bounds.best_bound` (with, when asked, the LP over the
    ``order`` candidate tours first), its notes on stderr, its progress on a
    terminal."""
    from earlybird.bounds import best_bound
    from earlybird.stopping import Budget

    budget = Budget(time_limit)  # the limit covers every bound, the candidates' too
    extra = {}
    notes = []
    if candidates:
        from earlybird.solvers.opt import candidate_lp_bound
        from earlybird.tours.candidates import candidate_tours, drone_orders

        part = budget.share(0.2)
        try:
            orders = drone_orders(scenario, order, part)
            extra["candidate_lp_bound"] = candidate_lp_bound(
                scenario, candidate_tours(scenario, order, orders), time_limit=part.left())
        except RuntimeError:
            notes.append("no candidate LP bound: its LP was not solved in its share of "
                         "--time-limit")
    found = best_bound(scenario, plan, budget.left(), long=long,
                       progress=_bound_progress if sys.stderr.isatty() else None)
    found.bounds = {**extra, **found.bounds}  # the candidate LP first, as printed
    found.notes = notes + found.notes
    for note in found.notes:
        print(f"earlybird: note: {note}", file=sys.stderr)
    return found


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


def _origin(text: str) -> tuple[float, float]:
    try:
        return parse_lon_lat(text)
    except ValueError as exc:
        raise InputError(f"--origin: {exc}") from None


FINISH_S = 0.6
"""Seconds of ``--time-limit`` kept for what the planner's own clock does not
see: the imports before the command starts (0.2 s), and checking and writing
the plan. (Up to 2026-12-24 it was 1 s, which also hid the 0.4 s ``ils``
took to import numba before its clock started: a 5 s limit then took 5.2 s.)"""


def finish_reserve(time_limit: float) -> float:
    """The seconds of ``time_limit`` not given to the planner: :data:`FINISH_S`,
    or a tenth of a shorter limit."""
    return min(FINISH_S, 0.1 * time_limit)
