"""Upper bounds on weighted coverage: how far any plan can go, and so how
close a plan is (its certified gap).

The family, from the quickest to the tightest (each module holds its
derivation and its validity proof):

- :mod:`~earlybird.bounds.all_tours`: the all-tours bound, a knapsack LP
  per round over every target (with a spanning-tree row per round);
- the candidate LP (:func:`earlybird.solvers.opt.candidate_lp_bound`, beside
  the exact model it relaxes): **not** a bound on every plan, only on plans
  made of the candidate tours, so not one of these;
- :mod:`~earlybird.bounds.route`: the LP over flights by column generation
  (ng-route labelling in :mod:`~earlybird.bounds._labelling`), up to
  :data:`~earlybird.bounds.route.LABELLING_LIMIT` reachable targets;
- :mod:`~earlybird.bounds.tour_lp`: each round's legs as a fractional
  2-matching with subtour cuts, beyond that;
- :mod:`~earlybird.bounds.lp`: the small LP helper they share.

:func:`best_bound` runs them as ``earlybird bound``, ``plan --bounds``,
``check`` and the web planner want them: the quick ones, then the route
bound or the tour LP, and the best valid value.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from earlybird.model.plan import Plan
from earlybird.model.scenario import Scenario

__all__ = ["BestBound", "best_bound", "VALID"]

VALID = ("all_tours_bound", "route_bound", "tour_lp_bound")
"""The bounds valid for every plan (the candidate LP bounds only plans of
its candidate tours)."""

Progress = Callable[[str], Callable[[int, float, float], None] | None]


@dataclass
class BestBound:
    """What :func:`best_bound` found."""

    bounds: dict[str, float] = field(default_factory=dict)
    """Each bound computed, by name (``candidate_lp_bound``, ``all_tours_bound``,
    ``route_bound``, ``tour_lp_bound``)."""
    runs: dict[str, dict[str, object]] = field(default_factory=dict)
    """The long bounds' run summaries (iterations, seconds, how it stopped)."""
    lines: list[str] = field(default_factory=list)
    """One line about each long bound's run, for a report."""
    notes: list[str] = field(default_factory=list)
    """Bounds that could not be computed, and why."""

    @property
    def best_key(self) -> str | None:
        """The name of the lowest valid bound (None: none was computed)."""
        valid = {k: v for k, v in self.bounds.items() if k in VALID}
        return min(valid, key=lambda k: valid[k]) if valid else None

    @property
    def value(self) -> float | None:
        key = self.best_key
        return None if key is None else self.bounds[key]


def best_bound(scenario: Scenario, plan: Plan | None = None, time_limit: float | None = 30.0,
               *, long: bool = True, progress: Progress | None = None) -> BestBound:
    """The valid bounds on ``scenario``'s weighted coverage, and the best.

    The all-tours bound, then (``long``) in ``time_limit`` seconds the bound
    that can do better than the all-tours one: the route bound (seeded with
    ``plan``'s flights) where its labelling applies; beyond
    :data:`~earlybird.bounds.route.LABELLING_LIMIT` reachable targets, where
    it would price by the knapsack alone and so never beat the all-tours
    bound (docs/optimisation.md), the tour LP. Ctrl-C (the
    :mod:`earlybird.stopping` flag) stops the long one with a valid bound.
    ``progress(name)`` may return a callback ``(iteration, bound, seconds)``.

    Parameters
    ----------
    scenario
        The scenario bounded (in wind, its calm relaxation is:
        :func:`earlybird.bounds.relaxation.calm_relaxation`).
    plan
        A plan whose flights seed the route bound's columns (optional).
    time_limit
        Seconds for the long bound (None: until it converges).
    long
        Run the route bound or the tour LP after the all-tours bound.
    progress
        ``progress(name)`` returns a callback or None for each bound run.

    Returns
    -------
    BestBound
        Every bound computed, the lowest (``value``), and how each run ended.
    """
    from earlybird.bounds.all_tours import LP_COLUMNS, all_tours_bound
    from earlybird.bounds.route import LABELLING_LIMIT
    from earlybird.stopping import Budget, interrupted

    budget = Budget(time_limit)  # one limit for them all
    out = BestBound()
    from earlybird.bounds.relaxation import calm_relaxation

    # (a large map around zones: its relaxation's, which builds no leg around a zone)
    reachable = (calm_relaxation(scenario) if scenario.legs.large else scenario).reachable
    columns = int(reachable.sum()) * scenario.effective_rounds  # the knapsack LP's, at most
    if long and int(reachable.any(axis=0).sum()) > LABELLING_LIMIT and columns > LP_COLUMNS:
        long = False  # the tour LP starts from the whole knapsack LP: no time for it
        out.lines.append(f"tour LP: not run: its knapsack LP would have up to {columns:,} "
                         f"columns (more than {LP_COLUMNS:,}); the all-tours bound had the "
                         "time")
    try:
        at = all_tours_bound(scenario, budget=budget.share(0.3) if long else budget)
        out.bounds["all_tours_bound"] = at.value
        if not at.converged:
            out.lines.append("all-tours bound: the best value of its LP's dual found ("
                             + ("Ctrl-C" if interrupted() else
                                "time limit" if budget.exhausted() else
                                f"an LP of more than {LP_COLUMNS:,} columns is not solved "
                                "exactly") + "; still valid)")
    except ValueError as exc:
        out.notes.append(f"no all-tours bound: {exc}")
    if long and not interrupted():
        _long(scenario, plan, budget.left(), out, progress or (lambda name: None))
    return out


def _long(scenario: Scenario, plan: Plan | None, time_limit: float | None, out: BestBound,
          progress: Progress) -> None:
    from earlybird.bounds.route import LABELLING_LIMIT, route_bound

    if int(scenario.reachable.any(axis=0).sum()) <= LABELLING_LIMIT:
        try:
            rb = route_bound(scenario, time_limit=time_limit,
                             plans=(plan.tours,) if plan is not None else (),
                             progress=progress("route bound"))
        except ValueError as exc:
            out.notes.append(f"no route bound: {exc}")
            return
        out.bounds["route_bound"] = rb.value
        out.runs["route_bound"] = {"iterations": rb.iterations, "columns": rb.columns,
                                   "seconds": round(rb.seconds, 3), "stopped": rb.stopped,
                                   "proven": rb.proven}
        out.lines.append(f"route bound: {rb.iterations} iterations, {rb.columns} columns, "
                         f"{rb.seconds:.1f} s, " + _how_it_stopped(rb.stopped, rb.proven))
        return
    from earlybird.bounds.tour_lp import tour_lp_bound

    out.lines.append(f"route bound: not run: more than {LABELLING_LIMIT} reachable targets, "
                     "where it prices by the knapsack alone and is never below the all-tours "
                     "bound (the tour LP instead)")
    try:
        tb = tour_lp_bound(scenario, time_limit=time_limit, progress=progress("tour LP"))
    except ValueError as exc:
        out.notes.append(f"no tour LP bound: {exc}")
        return
    out.bounds["tour_lp_bound"] = tb.value
    out.runs["tour_lp_bound"] = {"iterations": tb.iterations, "cuts": tb.cuts,
                                 "blocks": tb.blocks, "seconds": round(tb.seconds, 3),
                                 "stopped": tb.stopped}
    out.lines.append(f"tour LP: {tb.iterations} solves, {tb.cuts} cuts, {tb.blocks} rounds "
                     f"modelled, {tb.seconds:.1f} s, "
                     + _how_it_stopped(tb.stopped, tb.stopped == "converged"))


def _how_it_stopped(stopped: str, proven: bool) -> str:
    return "converged" if proven else f"stopped early ({stopped}; still valid)"


def __getattr__(name: str) -> Any:
    """The bound functions by their old names (``from earlybird.bounds import
    all_tours_bound``), loaded when first asked for."""
    homes = {"all_tours_bound": "all_tours", "knapsack_lp": "all_tours", "Bound": "all_tours",
             "round_capacity": "all_tours", "target_shares": "all_tours",
             "route_bound": "route", "tour_lp_bound": "tour_lp"}
    if name in homes:
        import importlib

        return getattr(importlib.import_module(f"earlybird.bounds.{homes[name]}"), name)
    raise AttributeError(f"module 'earlybird.bounds' has no attribute {name!r}")
