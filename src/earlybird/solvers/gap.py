"""Greedy-and-Prune (GaP), Algorithm 1 of the paper."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from earlybird.model.plan import Result, Status
from earlybird.model.scenario import Scenario
from earlybird.solvers._result import solver_result
from earlybird.solvers.params import GapParams
from earlybird.stopping import Budget
from earlybird.tours.candidates import CandidateSet, candidate_tours, drone_orders


def greedy_selection(scenario: Scenario, candidates: CandidateSet,
                     budget: Budget | None = None) -> list[list[int]]:
    """Lines 1-8 of Algorithm 1: the greedy assignment of candidates to rounds.

    At each step, among the drones u with rounds left (r_u <= N) and their
    candidates p, pick the argmax of w(r_u) * (value of the targets of p not
    yet visited by any selected flight) and give p to u as its round r_u.
    Stop when no drone has rounds left or the best score is zero.

    Ties are broken by the lowest drone index, then by the candidate that
    starts earliest on that drone's order (``numpy.argmax`` over the
    candidates laid out drone by drone, sorted by start).

    Returns, for each drone, the indices of its selected candidates (into
    ``candidates.per_drone[u]``) in round order; -1 for the rounds before a
    drone's first available round (a mission in progress).

    With ``budget``, the greedy stops early when it is exhausted, once every
    drone has its first flight: its steps so far are a valid (shorter) plan.

    Complexity: at most N |U| steps; with prefix sums of the unvisited value
    along each drone's order, a step scores all candidates at once in
    O(|U| |Psi| + |X|), instead of the O(|X| |Psi|) of Thm. IV.4.
    """
    weights = scenario.round_weights
    n_rounds, n_drones = scenario.rounds, scenario.num_drones
    per_drone = candidates.per_drone
    # (|U|, |Psi| or 2 |Psi|); orders may be shorter than |Psi| (targets a drone
    # cannot reach in restricted airspace): padded with |Psi|, a slot worth 0
    n_targets = scenario.num_targets
    width = max(len(c.positions) for c in per_drone)
    orders = np.full((n_drones, width), n_targets, dtype=np.intp)
    for u, c in enumerate(per_drone):
        orders[u, : len(c.positions)] = c.positions
    drone_of = np.concatenate(
        [np.full(len(c), u, dtype=np.intp) for u, c in enumerate(per_drone)]
    )
    start = np.concatenate([c.start for c in per_drone])
    end = np.concatenate([c.end for c in per_drone])
    # by-round wind: a window only in the rounds it fits (DroneCandidates.rounds)
    fit_rounds = None
    if any(c.rounds is not None for c in per_drone):
        fit_rounds = np.concatenate([c.rounds if c.rounds is not None
                                     else np.ones((len(c), n_rounds), dtype=bool)
                                     for c in per_drone])
        # fit_later[c, n]: the window fits in round n + 1 or a later one
        fit_later = np.logical_or.accumulate(fit_rounds[:, ::-1], axis=1)[:, ::-1]
    value_left = np.append(scenario.values, 0.0)  # 0 once visited (the set V)
    # A mission in progress: drone u flies rounds first_u..last_u only (the
    # greedy starts it at first_u), and a flight in round n inspects only the
    # targets released by n (the others are shortcut: never a longer flight).
    progress = scenario.in_progress
    window = scenario.available
    first = np.where(window.any(axis=1), window.argmax(axis=1), n_rounds)
    last = np.where(window.any(axis=1), n_rounds - window[:, ::-1].argmax(axis=1), 0)
    release = np.append(scenario.release, 1)
    rounds_used = first.astype(np.intp).copy()  # the next round (0-based) of each drone
    offset = np.cumsum([0] + [len(c) for c in per_drone])
    selected: list[list[int]] = [[] for _ in range(n_drones)]
    # A gain below this is float noise from prefix differences, not a target.
    tiny = 1e-9 * max(float(scenario.values.max()), 1e-300)
    if len(start) == 0:
        return selected
    along = np.zeros((n_drones, orders.shape[1] + 1))
    while (rounds_used < last).any():
        if budget is not None and (rounds_used > first).all() and budget.exhausted():
            break
        worth = value_left[orders]
        if progress:
            worth = worth * (release[orders] <= rounds_used[:, None] + 1)
        np.cumsum(worth, axis=1, out=along[:, 1:])
        gain = along[drone_of, end + 1] - along[drone_of, start]
        round_weight = np.where(rounds_used < last,
                                weights[np.minimum(rounds_used, n_rounds - 1)], 0.0)
        score = np.where(gain > tiny, round_weight[drone_of] * gain, 0.0)
        if fit_rounds is not None:
            now = np.minimum(rounds_used, n_rounds - 1)[drone_of]
            score = np.where(fit_rounds[np.arange(len(score)), now], score, 0.0)
        best = int(np.argmax(score))
        if not score[best] > 0:
            if fit_rounds is None:
                break
            # A round no window with value fits (a storm): the drones that have
            # such a window in a later round skip it.
            later = np.minimum(rounds_used + 1, n_rounds - 1)[drone_of]
            useful = (gain > tiny) & fit_later[np.arange(len(gain)), later] & (
                rounds_used[drone_of] + 1 < last[drone_of])
            skip = np.unique(drone_of[useful])
            if not len(skip):
                break
            rounds_used[skip] += 1
            continue
        u = int(drone_of[best])
        flight = orders[u, start[best] : end[best] + 1]
        if progress:
            flight = flight[release[flight] <= rounds_used[u] + 1]
        while len(selected[u]) < rounds_used[u]:
            selected[u].append(-1)  # no flight before the drone's first round
        selected[u].append(best - int(offset[u]))
        rounds_used[u] += 1
        value_left[flight] = 0.0
    return selected


def prune(
    scenario: Scenario,
    selected: Sequence[Sequence[Sequence[int] | NDArray[np.intp]]],
) -> list[list[list[int]]]:
    """Line 9 of Algorithm 1: keep each target only in its first flight.

    Flights are scanned round by round and, within a round, by drone index:
    of several flights that visit a target in the same round, the drone
    with the lowest index keeps it. A target already kept in an earlier round, or
    earlier in the same round, is removed and the flight shortcuts it, flying
    the rest in the same order: the flight's energy never grows (triangle
    inequality, monotone energy model) and no target's first round changes,
    so weighted coverage is unchanged.
    """
    n_drones = len(selected)
    seen = np.zeros(scenario.num_targets, dtype=bool)
    out: list[list[list[int]]] = [[[] for _ in rounds] for rounds in selected]
    depth = max((len(r) for r in selected), default=0)
    for k in range(depth):
        for u in range(n_drones):
            if k >= len(selected[u]):
                continue
            flight = np.asarray(selected[u][k], dtype=np.intp)
            keep = flight[~seen[flight]]
            # A target listed twice in one flight keeps its first visit.
            _, first = np.unique(keep, return_index=True)
            keep = keep[np.sort(first)]
            seen[keep] = True
            out[u][k] = keep.tolist()
    return out


def solve_gap(
    scenario: Scenario,
    *,
    time_limit: float | None = None,
    seed: int = 0,
    order: str = "2opt",
    candidates: CandidateSet | None = None,
    budget: Budget | None = None,
) -> Result:
    """Greedy-and-Prune for any non-increasing weights (AC-GaP, TC-GaP, ...).

    Source: Algorithm 1 of "On task assignment for early target inspection in
    squads of aerial drones" (Sec. IV-D). Guarantee: a 1/2-approximation of
    Problem 2 over the candidate tours (Corollary IV.1: a monotone
    submodular objective on a partition matroid, Thm. IV.2). Complexity: the
    candidates in O(|U| |Psi| log |Psi|) after the order, the greedy in
    O(N |U| (|U| |Psi| + |X|)).

    ``order`` names how each drone's visiting order is computed (see
    :func:`earlybird.tours.candidates.drone_orders`). GaP is deterministic; a
    ``time_limit`` (or ``budget``, a caller's) only cuts the 2-opt of the
    visiting order short, after which the greedy runs to completion (status
    TIME_LIMIT then). ``seed`` is accepted for the common solver signature.
    """
    GapParams(order=order)  # raises ValueError naming a bad value
    budget = budget or Budget(time_limit)
    t0 = time.perf_counter()
    runtime: dict[str, float] = {}
    if candidates is None:
        # The order's 2-opt may use part of the time; the rest is for GaP itself.
        orders = drone_orders(scenario, order, budget.share(0.4))
        runtime["order"] = time.perf_counter() - t0
        candidates = candidate_tours(scenario, order, orders)
    t1 = time.perf_counter()
    runtime["candidates"] = t1 - t0 - runtime.get("order", 0.0)
    chosen = greedy_selection(scenario, candidates, budget)
    release = scenario.release
    selected = []
    for u, cs in enumerate(chosen):
        flights = []
        for k, c in enumerate(cs):
            flight = candidates.per_drone[u].targets(c) if c >= 0 else np.zeros(0, np.intp)
            flights.append(flight[release[flight] <= k + 1])  # released targets only
        selected.append(flights)
    tours = prune(scenario, selected)
    t2 = time.perf_counter()
    return solver_result(
        scenario, tours, solver="gap",
        status=budget.stop_status() if budget.exhausted() else Status.FEASIBLE,
        runtime_s={**runtime, "solve": t2 - t1, "total": t2 - t0},
        params={"order": order, "candidates": candidates.size,
                "candidate_targets": int(candidates.covered(scenario.num_targets).sum())})
