"""Exact weighted-coverage optimisation over candidate tours (Problem 2), with HiGHS.

The model
---------
For drone u, round n = 1..N' and candidate flight p of u, a binary
z[u,n,p] says that u flies p in round n; a continuous y[i,n] in [0, 1] says
that target i is first inspected in round n::

    max   sum_i value_i sum_n w(n) y[i,n]
    s.t.  sum_p z[u,n,p] <= 1                       (one flight per drone and round)
          y[i,n] <= sum_{(u,p): i in p} z[u,n,p]    (inspected only if flown over)
          sum_n y[i,n] <= 1                         (counted once)
          sum_p z[u,n+1,p] <= sum_p z[u,n,p]        (a drone's rounds used in order)

Exactness. For fixed binary z the problem in y separates by target: y[i,.]
may put its unit mass on any round in which some chosen flight covers i,
and the weights are non-increasing, so an optimal y puts it on the first
such round tau_i (y is integral at an optimum without being declared so).
The optimum is therefore max_z sum_i value_i w(tau_i), which is W(N) of
Eq. (7) (Lemma IV.2); the paper's big-M constraints (b1)/(b2) are not
needed. The ordering constraint only removes symmetric copies: moving a
drone's flights to its earliest rounds keeps each target's first round or
makes it earlier. Only inclusion-maximal candidates are used: they lose
nothing (see :mod:`earlybird.tours.candidates`). Rounds with w(n) = 0 are dropped
(N' = the last round with a positive weight): no flight there adds value.

The LP relaxation (z in [0, 1]) bounds every plan over the same candidates
(:func:`candidate_lp_bound`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from earlybird.bounds.lp import maximise
from earlybird.engines.highs import import_highspy, new_highs, pass_model, run_until
from earlybird.errors import InputError
from earlybird.model.metrics import compute_metrics
from earlybird.model.mission import released_only
from earlybird.model.plan import OPTIMAL_GAP, Plan, Result, Status
from earlybird.model.scenario import Scenario
from earlybird.solvers._result import solver_result
from earlybird.solvers.gap import greedy_selection, prune
from earlybird.solvers.params import OptParams
from earlybird.stopping import Budget
from earlybird.tours.candidates import CandidateSet, candidate_tours, drone_orders

BUILD_RATE = 4e6
"""Nonzeros per second that building and loading the model takes (measured
on a 2-core machine: 4.1-6.3 million/s). With a time limit, a model that
would take longer to load than the time left is not built: the warm start
(GaP) is returned with status TIME_LIMIT and the trivial bound."""

MAX_NONZEROS = 50_000_000
"""Largest model ``opt`` builds (a few GB with HiGHS's copies); beyond it the
run is refused at once rather than after minutes of building."""

Flights = Sequence[Sequence[NDArray[np.intp]]]
"""flights[u][p]: target indices of drone u's candidate p."""


@dataclass(frozen=True)
class CoverageModel:
    """Column layout of the model: z[n, c] then y[n, i] (c: candidate over all drones)."""

    drone_of: NDArray[np.intp]
    local_index: NDArray[np.intp]
    rounds: int
    num_targets: int

    @property
    def num_candidates(self) -> int:
        return len(self.drone_of)

    def z(self, n: int, c: int | NDArray[np.intp]) -> Any:
        return n * self.num_candidates + c

    def y(self, n: int, i: int | NDArray[np.intp]) -> Any:
        return self.rounds * self.num_candidates + n * self.num_targets + i


def candidate_flights(candidates: CandidateSet) -> list[list[NDArray[np.intp]]]:
    """Each drone's candidate tours as target arrays, in the candidate set's order."""
    return [[c.targets(k) for k in range(len(c))] for c in candidates.per_drone]


FitRounds = Sequence[NDArray[np.bool_] | None] | None
"""fit[u][p, n]: drone u's candidate p fits its battery in round n + 1 (by-round
wind, :attr:`DroneCandidates.rounds`); None (or a None entry): every round."""


def candidate_rounds(candidates: CandidateSet | None) -> FitRounds:
    """The rounds each candidate fits in, when some do not fit in all."""
    if candidates is None or all(c.rounds is None for c in candidates.per_drone):
        return None
    return [c.rounds for c in candidates.per_drone]


def objective_scale(scenario: Scenario) -> float:
    """The model maximises W / scale (:attr:`Scenario.objective_scale`), so that
    its largest coefficient is 1 and HiGHS's absolute tolerances mean the same
    for any weights and values."""
    return scenario.objective_scale


@dataclass(frozen=True)
class ModelArrays:
    """The model as arrays: max cost.x, matrix x <= row_upper, 0 <= x <= upper."""

    layout: CoverageModel
    cost: NDArray[np.float64]
    upper: NDArray[np.float64]
    matrix: Any
    row_upper: NDArray[np.float64]


_NOT_BUILT: Any = object()
"""No model was built (the warm start was already optimal, or no time)."""


def build_model(h: Any, scenario: Scenario, flights: Flights, integral: bool,
                stop: Any = None, fit: FitRounds = None) -> CoverageModel | None:
    """Load the model above into the HiGHS instance ``h``; None when ``stop``
    (time or Ctrl-C) ended the load midway (:func:`pass_model`)."""
    model = model_arrays(scenario, flights, fit)
    n_rounds, n_cand = model.layout.rounds, model.layout.num_candidates
    integer = None
    if integral:
        integer = np.concatenate([np.ones(n_rounds * n_cand, bool),
                                  np.zeros(n_rounds * scenario.num_targets, bool)])
    if stop is not None and stop():
        return None
    loaded = pass_model(h, model.cost, np.zeros(len(model.cost)), model.upper, model.matrix,
                        np.full(len(model.row_upper), -np.inf), model.row_upper, integer,
                        stop=stop)
    return model.layout if loaded else None


def model_arrays(scenario: Scenario, flights: Flights, fit: FitRounds = None) -> ModelArrays:
    """The model of the module docstring over ``flights``, scaled by
    :func:`objective_scale`; z[u,n,p] fixed to 0 where ``fit`` says p does
    not fit in round n."""
    n_rounds = scenario.effective_rounds
    n_targets = scenario.num_targets
    sizes = [len(f) for f in flights]
    drone_of = np.repeat(np.arange(len(flights)), sizes)
    local = np.concatenate([np.arange(k) for k in sizes]) if sizes else np.zeros(0, int)
    n_cand = len(drone_of)
    layout = CoverageModel(drone_of=drone_of, local_index=local.astype(np.intp),
                           rounds=n_rounds, num_targets=n_targets)
    members = [f for per in flights for f in per]
    lengths = np.array([len(f) for f in members], dtype=np.intp)
    cols = np.repeat(np.arange(n_cand), lengths)
    rows = np.concatenate(members) if members else np.zeros(0, np.intp)
    member = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_targets, n_cand))
    drone = sp.csr_matrix((np.ones(n_cand), (drone_of, np.arange(n_cand))),
                          shape=(len(flights), n_cand))
    eye_n = sp.identity(n_rounds, format="csr")
    blocks = [
        # one flight per drone and round
        sp.hstack([sp.kron(eye_n, drone), sp.csr_matrix((n_rounds * len(flights),
                                                          n_rounds * n_targets))]),
        # y[i,n] - sum_{p ∋ i} z[u,n,p] <= 0
        sp.hstack([-sp.kron(eye_n, member), sp.identity(n_rounds * n_targets)]),
        # sum_n y[i,n] <= 1
        sp.hstack([sp.csr_matrix((n_targets, n_rounds * n_cand)),
                   sp.kron(np.ones((1, n_rounds)), sp.identity(n_targets))]),
    ]
    if n_rounds > 1 and not scenario.in_progress and fit is None:
        # (rounds in order; with a mission in progress or by-round fits a
        # drone may have to skip a round)
        step = sp.diags([-np.ones(n_rounds - 1), np.ones(n_rounds - 1)], [0, 1],
                        shape=(n_rounds - 1, n_rounds))
        blocks.append(sp.hstack([sp.kron(step, drone),
                                 sp.csr_matrix(((n_rounds - 1) * len(flights),
                                                n_rounds * n_targets))]))
    matrix = sp.vstack(blocks, format="csr")
    n_rows = matrix.shape[0]
    row_upper = np.zeros(n_rows)
    row_upper[: n_rounds * len(flights)] = 1.0
    start_c = n_rounds * len(flights) + n_rounds * n_targets
    row_upper[start_c : start_c + n_targets] = 1.0
    weights = scenario.round_weights[:n_rounds]
    cost = np.concatenate([np.zeros(n_rounds * n_cand),
                           np.outer(weights, scenario.values).ravel() / objective_scale(scenario)])
    n_cols = len(cost)
    # A target no candidate covers can never be inspected: fix its y to 0.
    covered = np.asarray(member.sum(axis=1)).ravel() > 0
    upper = np.ones(n_cols)
    upper[n_rounds * n_cand :] = np.tile(covered.astype(float), n_rounds)
    if scenario.in_progress:  # z only where the drone flies, y only once released
        upper[: n_rounds * n_cand] = scenario.available[drone_of, :n_rounds].T.ravel()
        known = np.arange(1, n_rounds + 1)[:, None] >= scenario.release[None, :]
        upper[n_rounds * n_cand :] *= known.ravel()
    if fit is not None:
        allowed = np.concatenate([np.ones((k, n_rounds), bool) if f is None else f[:, :n_rounds]
                                  for k, f in zip(sizes, fit, strict=True)])  # (n_cand, N')
        upper[: n_rounds * n_cand] *= allowed.T.ravel()
    return ModelArrays(layout=layout, cost=cost, upper=upper, matrix=matrix,
                       row_upper=row_upper)


def _start_vector(scenario: Scenario, layout: CoverageModel,
                  chosen: Sequence[Sequence[int]], flights: Flights) -> NDArray[np.float64]:
    x = np.zeros(layout.rounds * (layout.num_candidates + layout.num_targets))
    offset = np.concatenate(([0], np.cumsum([len(f) for f in flights])))
    first = np.full(scenario.num_targets, -1)
    for n in range(layout.rounds):
        for u, cs in enumerate(chosen):
            if n < len(cs) and cs[n] >= 0:  # -1: no flight (before the drone's window)
                x[layout.z(n, int(offset[u]) + cs[n])] = 1.0
                targets = np.asarray(flights[u][cs[n]], dtype=np.intp)
                targets = targets[scenario.release[targets] <= n + 1]
                new = targets[first[targets] < 0]
                first[new] = n
    for i in np.flatnonzero(first >= 0):
        x[layout.y(int(first[i]), int(i))] = 1.0
    return x


def candidate_lp_bound(scenario: Scenario, candidates: CandidateSet | None = None,
                       flights: Flights | None = None, time_limit: float | None = None) -> float:
    """The LP relaxation of the model: no plan over these candidates does better."""
    fit = None
    if flights is None:
        candidates = candidates or candidate_tours(scenario)
        flights, fit = candidate_flights(candidates), candidate_rounds(candidates)
    if scenario.effective_rounds == 0:
        return 0.0
    model = model_arrays(scenario, flights, fit)
    value = maximise(model.cost, model.matrix, model.row_upper, model.upper,
                     time_limit) * objective_scale(scenario)
    return value * (1 + 1e-7) + 1e-7  # never below the true LP value by round-off


def solve_opt(
    scenario: Scenario,
    *,
    time_limit: float | None = None,
    seed: int = 0,
    order: str = "2opt",
    gap: float = 0.0,
    candidates: CandidateSet | None = None,
    flights: Flights | None = None,
    warm_start: bool = True,
    verbose: bool = False,
) -> Result:
    """TC-OPT / AC-OPT: the best plan over the candidate tours (Problem 2).

    Exact ILP (see the module docstring) solved by HiGHS branch-and-cut,
    warm-started from Greedy-and-Prune. Status OPTIMAL when the relative gap
    between plan and bound is <= ``gap`` (0: proven optimal); TIME_LIMIT
    when ``time_limit`` seconds ran out (the plan is the best found, the bound
    and gap are reported); INTERRUPTED on Ctrl-C, likewise. NP-hard
    (Thm. IV.1); the model has N' (|X| + |Psi|) columns.

    ``flights`` replaces the candidate windows by any per-drone list of
    battery-feasible flights (for example every subset, in tests).
    """
    OptParams(order=order, gap=gap, warm_start=warm_start, verbose=verbose)
    budget = Budget(time_limit)
    t0 = budget.start
    runtime: dict[str, float] = {}
    if flights is None and candidates is None:
        refuse_huge_model(scenario)  # from the sizes, before minutes of orders and windows
    if flights is None:
        if candidates is None:
            orders = drone_orders(scenario, order, budget)
            runtime["order"] = time.perf_counter() - t0
            candidates = candidate_tours(scenario, order, orders)
        flights = candidate_flights(candidates)
    fit = candidate_rounds(candidates)
    runtime["candidates"] = time.perf_counter() - t0 - runtime.get("order", 0.0)
    algorithm = f"{scenario.weights_label}-opt"
    nonzeros = check_model_size(scenario, flights)
    extras: dict[str, Any] = {}
    build_s = nonzeros / BUILD_RATE  # the expected load time (rows in pieces, stoppable)
    left = budget.left()
    t1 = time.perf_counter()
    # Warm start: GaP when the flights are candidate windows, else nothing.
    chosen: list[list[int]] = [[] for _ in flights]
    if warm_start and candidates is not None:
        chosen = greedy_selection(scenario, candidates)
    picked: list[list[Any]] = [[flights[u][c] if c >= 0 else [] for c in cs]
                               for u, cs in enumerate(chosen)]
    start_tours = released_only(scenario, picked)
    start_plan = Plan.from_tours(scenario, prune(scenario, start_tours), algorithm)
    incumbent = start_plan.metrics.weighted_coverage
    coverable = np.zeros(scenario.num_targets, bool)
    for per in flights:
        for f in per:
            coverable[np.asarray(f, dtype=np.intp)] = True
    # Everything coverable in round 1 is an upper bound; GaP often reaches it.
    trivial = float(scenario.values[coverable].sum() * (scenario.round_weights[0]
                                                       if scenario.rounds else 0.0))
    status, bound, tours = Status.OPTIMAL, trivial, prune(scenario, start_tours)
    layout: Any = _NOT_BUILT
    if budget.exhausted():  # the candidates used the time: the warm start is the answer
        status = budget.stop_status()
    elif left is not None and build_s > left:  # the model would overrun the limit
        status = Status.TIME_LIMIT
        extras["model"] = (f"not built: loading {nonzeros:,} nonzeros would take about "
                           f"{build_s:.1f} s, {left:.1f} s were left")
    elif (trivial - incumbent > 1e-9 * objective_scale(scenario)
          and scenario.effective_rounds > 0):
        h = new_highs(budget.left(), quiet=not verbose, seed=seed)
        h.setOptionValue("mip_rel_gap", float(gap))
        h.setOptionValue("mip_abs_gap", 1e-7)
        layout = build_model(h, scenario, flights, integral=True, stop=budget.exhausted,
                             fit=fit)
        runtime["model"] = time.perf_counter() - t1
    if layout is None:  # the load was stopped (time limit or Ctrl-C): the warm start
        status = budget.stop_status()
        extras["model"] = (f"loading stopped after {runtime['model']:.1f} s of about "
                           f"{build_s:.1f} s ({nonzeros:,} nonzeros)")
    elif layout is not _NOT_BUILT:
        if any(chosen):
            highspy = import_highspy()
            solution = highspy.HighsSolution()
            solution.col_value = _start_vector(scenario, layout, chosen, flights)
            h.setSolution(solution)
        outcome = run_until(h, budget)
        if outcome.finished and _handed_back_less(h):  # highspy's warm start stuck: again
            h.clearSolver()
            outcome = run_until(h, budget)
            extras["resolved"] = ("HiGHS handed back a worse solution than the optimum it "
                                  "reported (the warm start): solved again without it")
        if outcome.finished:
            status, bound, tours = _read_solution(h, scenario, layout, flights, tours,
                                                  outcome.solution)
        else:  # HiGHS did not stop when asked: what its callbacks saw so far
            status = budget.stop_status()
            bound = outcome.dual_bound * objective_scale(scenario)
            if outcome.solution is not None:
                tours = _best_of(scenario, _decode(outcome.solution, layout, flights), tours)
        if not np.isfinite(bound):  # stopped before the root LP: keep the trivial bound
            bound = trivial
        bound = min(bound, trivial)
    t2 = time.perf_counter()
    value = compute_metrics(scenario, tours).weighted_coverage
    bound = max(bound, value)
    relative_gap = 0.0 if bound <= 0 else (bound - value) / bound
    if status is Status.OPTIMAL and relative_gap > OPTIMAL_GAP and (
            bound - value > OPTIMAL_GAP * objective_scale(scenario)):
        status = Status.FEASIBLE  # stopped at the --gap tolerance, not proven optimal
    return solver_result(scenario, tours, solver="opt", status=status, bound=bound,
                         runtime_s={**runtime, "solve": t2 - t1, "total": t2 - t0},
                         params={"order": order, "gap": gap,
                                 "candidates": sum(len(per) for per in flights),
                                 "candidate_targets": int(coverable.sum())},
                         extras=extras)


ESTIMATE_FROM_TARGETS = 20_000
"""From this many targets ``opt`` estimates its model's size before building anything."""


def refuse_huge_model(scenario: Scenario) -> None:
    """Refuse at once a scenario whose model would be far above
    :data:`MAX_NONZEROS`, from an estimate made before any order or window:
    each drone's windows start at every target and hold about as many
    targets as its battery pays for at their median cost (the all-tours
    bound's per-target costs: hover plus half the two nearest legs). Only an
    estimate four times the limit is refused here; the exact count decides
    the rest (:func:`check_model_size`)."""
    from earlybird.bounds.all_tours import target_shares
    from earlybird.model.energy import linear_form

    n = scenario.num_targets
    if n < ESTIMATE_FROM_TARGETS or scenario.effective_rounds == 0:
        return  # small: the exact count comes soon enough
    try:
        a, b = linear_form(scenario)
    except ValueError:
        return
    cost = a[:, None] * scenario.hover_s[None, :] + b[:, None] * target_shares(scenario)
    per_flight = scenario.batteries / np.maximum(np.median(cost, axis=1), 1e-300)
    members = float(np.sum(n * np.minimum(per_flight, n)))
    nonzeros = scenario.effective_rounds * (members + 2 * n)
    if nonzeros > 4 * MAX_NONZEROS:
        raise InputError(
            f"-a opt: {n:,} targets, {scenario.num_drones} drones and "
            f"{scenario.effective_rounds} rounds would make a model of about {nonzeros:,.0f} "
            f"nonzeros (windows of about {np.median(per_flight):,.0f} targets from every "
            f"target), far more than the {MAX_NONZEROS:,} that fit in memory: use -a ils "
            "(or gap)")


def check_model_size(scenario: Scenario, flights: Flights) -> int:
    """Refuse at once a model too large to build (:data:`MAX_NONZEROS`);
    returns its number of nonzeros."""
    n_rounds = scenario.effective_rounds
    members = sum(len(f) for per in flights for f in per)
    n_cand = sum(len(per) for per in flights)
    # coverage rows (one per membership), one flight per round, the round
    # order (two per candidate), the y identity and "counted once"
    nonzeros = n_rounds * (members + 3 * n_cand + 2 * scenario.num_targets)
    if nonzeros > MAX_NONZEROS:
        raise InputError(
            f"-a opt: the model would have {n_rounds * (n_cand + scenario.num_targets):,} "
            f"columns and about {nonzeros:,} nonzeros ({n_rounds} rounds x {n_cand:,} "
            f"candidates over {scenario.num_targets:,} targets), more than the "
            f"{MAX_NONZEROS:,} that fit in memory: use -a ils (or gap)")
    return nonzeros


# HiGHS model statuses, faithfully (python-mip style): a limit that stopped a
# MIP with a solution is FEASIBLE; a failure of the backend is ERROR.
_STATUS_NAMES = {
    "kOptimal": Status.OPTIMAL, "kModelEmpty": Status.OPTIMAL,
    "kTimeLimit": Status.TIME_LIMIT,
    "kInterrupt": Status.INTERRUPTED, "kHighsInterrupt": Status.INTERRUPTED,
    "kInfeasible": Status.INFEASIBLE, "kUnboundedOrInfeasible": Status.INFEASIBLE,
    "kIterationLimit": Status.FEASIBLE, "kSolutionLimit": Status.FEASIBLE,
    "kObjectiveBound": Status.FEASIBLE, "kObjectiveTarget": Status.FEASIBLE,
}


def highs_status(model_status: Any) -> Status:
    """Our status for a HiGHS model status (anything else, such as kSolveError,
    kMemoryLimit or kUnknown, is ERROR)."""
    name = getattr(model_status, "name", str(model_status)).split(".")[-1]
    return _STATUS_NAMES.get(name, Status.ERROR)


def _decode(x: NDArray[np.float64], layout: CoverageModel, flights: Flights
            ) -> list[list[list[int]]]:
    z = np.asarray(x)[: layout.rounds * layout.num_candidates].reshape(layout.rounds, -1) > 0.5
    tours: list[list[list[int]]] = [[[] for _ in range(layout.rounds)] for _ in flights]
    for n, c in zip(*np.nonzero(z), strict=True):
        u, p = int(layout.drone_of[c]), int(layout.local_index[c])
        tours[u][int(n)] = np.asarray(flights[u][p]).tolist()
    return tours  # the caller keeps the released targets only (released_only)


def _best_of(scenario: Scenario, tours: list[list[list[int]]],
             fallback: list[list[list[int]]]) -> list[list[list[int]]]:
    """The pruned ``tours``, unless the warm start is better (HiGHS may stop on
    its tolerances, or a callback may have seen an early solution)."""
    tours = prune(scenario, released_only(scenario, tours))
    if (compute_metrics(scenario, tours).weighted_coverage
            < compute_metrics(scenario, fallback).weighted_coverage):
        return fallback
    return tours


def _handed_back_less(h: Any) -> bool:
    """Whether the solution HiGHS hands back is worse than the objective it
    reports (seen with highspy 1.16 after ``setSolution``: the warm start came
    back although presolve had found better; tests/solvers/test_opt.py, seed
    1620). Solving again after ``clearSolver`` returns the optimum."""
    info = h.getInfo()
    if info.primal_solution_status == 0:
        return False
    cost = np.asarray(h.getLp().col_cost_)
    returned = float(np.dot(cost, np.asarray(h.getSolution().col_value)))
    return abs(float(info.objective_function_value) - returned) > 1e-7 * max(1.0, abs(returned))


def _read_solution(h: Any, scenario: Scenario, layout: CoverageModel, flights: Flights,
                   fallback: list[list[list[int]]], seen: NDArray[np.float64] | None = None
                   ) -> tuple[Status, float, list[list[list[int]]]]:
    """HiGHS's status, dual bound and best plan: the best of its solution, the
    last improving solution its callback ``seen``, and ``fallback``. (After a
    warm start, highspy 1.16's ``getSolution`` may hand back the warm start
    although the MIP it reports optimal found better: tests/solvers/test_opt.py,
    seed 1620.)"""
    status = highs_status(h.getModelStatus())
    info = h.getInfo()
    bound = float(info.mip_dual_bound) * objective_scale(scenario)
    if status is Status.ERROR or info.primal_solution_status == 0:
        return status, bound, fallback  # no solution to trust: keep the warm start
    tours = _best_of(scenario, _decode(h.getSolution().col_value, layout, flights), fallback)
    if seen is not None:
        tours = _best_of(scenario, _decode(seen, layout, flights), tours)
    return status, bound, tours
