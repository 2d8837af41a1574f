"""``ils``: ruin-and-recreate local search over the whole multi-round plan.

Why: GaP (and the exact ILP) only fly contiguous pieces of one visiting
order per drone. This solver drops that restriction and searches over
flights directly, as vehicle-routing heuristics do.

Method. Start from the Greedy-and-Prune plan (so the result is never worse
than AC-GaP on the same weights), shorten every flight with 2-opt and
Or-opt, insert every target not yet inspected where it earns the most
(earliest round with battery left, then least added energy). Then iterate
SISR-style ruin and recreate (Christiaens and Vanden Berghe, "Slack
induction by string removals for vehicle routing problems", Transportation
Science 54(2), 2020, DOI 10.1287/trsc.2019.0914): remove short strings of
consecutive targets from the flights near a random target, reinsert them
and that target's uninspected neighbours greedily (random, most-valuable,
nearest-first or most-value-per-detour order, with blinks), 2-opt the
flights touched, and accept
by simulated annealing on W(N) - price * energy; the best plan by W(N),
then by least energy, is kept. Targets move between drones and rounds
freely, so late targets migrate into earlier flights that have battery
left. Hot loops are compiled with numba.

Recombination (on by default when one round counts, as in the team
orienteering problem): every flight the search holds is pooled, and at the
end an integer programme picks the best compatible set of pooled flights
(``earlybird.solvers._pool``; the set-partitioning step of Subramanian,
Uchoa and Ochi, Computers & Operations Research 40(10), 2013). Restarts end
in plans that share most flights and differ in one; this joins the best of
each. There, restarts also alternate (by pairs) a hotter annealing
schedule (start 2, end 0.05 times the value scale) with the usual one (0.5
and 0.005): on TOP set 7 each schedule alone misses instances the other
reaches.

Guarantees: no approximation ratio; W(N) never below GaP's; the result is
a function of (scenario, seed, iterations) alone, so the same seed gives
the same plan; the annealing schedule depends on the iteration number only
(geometric cooling over a period fixed by the instance, then reheating), so
a longer run extends a shorter one and more iterations, or more time, never
give a worse plan.
``time_limit`` caps the wall time as a safety net (status TIME_LIMIT when it
cuts the search; the plan is then the best so far, and it depends on
the machine's speed); Ctrl-C stops likewise (status INTERRUPTED).
Complexity per iteration: O(|X| (|Psi| + N |U|) + L^2) for the reinsertion of
|X| targets and the 2-opt of flights of length L.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from earlybird.engines.numba_cache import compiled
from earlybird.model.distances import CornerLegs
from earlybird.model.energy import LinearEnergy, linear_form
from earlybird.model.plan import Result, Status
from earlybird.model.scenario import Scenario
from earlybird.solvers._pool import FlightPool
from earlybird.solvers._result import solver_result
from earlybird.solvers.gap import solve_gap
from earlybird.solvers.params import IlsParams, resolve_workers, restart_seed
from earlybird.stopping import Budget, interrupted, report_progress
from earlybird.tours.neighbours import nearest_neighbours
from earlybird.tours.sweep import sweep_tours
from earlybird.tours.tsp import improvement_threshold


def compile_misses(package: Any) -> int:
    """How many kernel variants of ``package`` (its :data:`MODULES`, or one
    module) this process compiled (numba's cache misses): a plan that
    compiled spent part of its time limit on it."""
    import numba

    modules = getattr(package, "MODULES", (package,))
    return sum(sum(f.stats.cache_misses.values()) for module in modules
               for f in vars(module).values()
               if isinstance(f, numba.core.registry.CPUDispatcher))


def _say_compiled(before: int, time_limit: float | None, seconds: float) -> None:
    """On stderr, when kernels compiled during a plan with a time limit."""
    from earlybird.solvers import _ils_kernels

    grown = compile_misses(_ils_kernels) - before
    if grown and time_limit is not None:
        import sys

        print(f"earlybird: note: {grown} kernel variant{'s' if grown != 1 else ''} of this kind "
              f"of plan compiled during its {time_limit:g} s (once: the next plan loads "
              f"them); this plan had less time to search ({seconds:.1f} s in all; "
              "python -m earlybird._warm compiles every variant ahead)", file=sys.stderr,
              flush=True)


def _kernels() -> Any:
    try:
        from earlybird.solvers import _ils_kernels
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("the ils solver needs numba: pip install numba") from exc
    if not compiled(_ils_kernels.search) or not compiled(_ils_kernels.build_start):
        import sys

        where = getattr(getattr(_ils_kernels.search, "_cache", None), "cache_path", "numba's cache")
        print("earlybird: compiling the ils kernels (once after installation or an upgrade, "
              f"about a minute on 2 cores; cached in {where})", file=sys.stderr, flush=True)
    return _ils_kernels


LARGE_MAP = 2000
"""Targets beyond which the default start is the better of GaP's and the
lanes' (:func:`earlybird.tours.sweep.sweep_tours`), and insertion positions
in wind are granular."""

PORTFOLIO_RESTART = 50_000
"""Iterations of each restart of a one-round portfolio (at least; the period
if longer): the length of the tuned TOP runs, 12 x 50,000."""


POLISH_SCHEDULE = (0.05, 0.005)
"""Annealing (times the value scale) of the search from the best plan that
follows the final recombination: cold, as it has well under a cooling
cycle (the time the recombination leaves, about 0.6 s of 10)."""

FINAL_BUILDS = 4.0
"""The final recombination of a one-round portfolio keeps at least this many
times what a start took to build (and at least a tenth of the time): its
programme is made in Python and its plan built as a start is, both growing
with the map (2,500 targets, 5 s: 0.17 s each, and 10 % was 0.28 s)."""

DENSE_STRAIGHT_STOPS = 500
"""Up to this many stops the kernels read straight legs from a matrix rather
than compute them: on Team Orienteering instances (102-104 stops) 20-25 %
more iterations a second on this machine (p7.3.m: 403,584 against 323,296
in 4.5 s); none measured at 655 stops (paper-650)."""


CONSTRUCT_S_PER_TARGET = 5e-5
"""Seconds a start (a kernel call that cannot stop midway: 2-opt, Or-opt and
insertion of every flight) takes per target, measured on this 2-core
machine (200,000 targets: 9.9-10.4 s). With less time left than that, the
search is not started and GaP's plan is returned (status time_limit)."""


CONSTRUCT_WIND_S_PER_TARGET = 3e-4
"""The same in wind on a large map (legs computed in the kernels): 97,844
targets, 30 drones, 12 rounds, 9 members: 26 s a start on this machine."""


CONSTRUCT_ZONES_S_PER_TARGET = 6e-4
"""The same around no-fly zones on a large map (legs tested and bent in the
kernels): 96,976 targets, 10 zones, the same drones and wind: 52 s a start.
A second start is built only when the time left holds twice what the
first one took (it, and as much search)."""


def default_iterations(num_targets: int, string_len: int) -> int:
    """Iterations when none are given: 600 |Psi| / L, within [2,000, 100,000].

    An iteration's cost grows with the string length L (targets removed and
    reinserted), so this keeps the work roughly proportional to |Psi|.
    """
    return int(np.clip(600 * num_targets / max(string_len, 1), 2000, 100_000))


def solve_ils(
    scenario: Scenario,
    *,
    time_limit: float | None = None,
    seed: int = 0,
    iterations: int | None = None,
    order: str = "2opt",
    energy_price: float | None = None,
    polish: bool = False,
    max_strings: int = 3,
    max_string_len: int | None = None,
    restarts: int | None = None,
    start: str = "auto",
    granular: int | None = None,
    recombine: bool | None = None,
    temperature: tuple[float, float] | None = None,
    wind_fill: bool = True,
    intensify: bool = True,
    workers: int | None = None,
    warm: Any = None,
) -> Result:
    """Ruin-and-recreate search for weighted coverage (module docstring).

    ``warm``: tours to start from (``warm[u][k]``: drone u's flight in round
    k+1), for example what is left of a plan being replanned; they are
    repaired (targets not yet released and flights where the drone may not
    fly dropped, then targets from the end of any flight over its battery),
    and the search starts there, so its plan is never worse than them. On
    a large map (more than :data:`LARGE_MAP` targets) they also stand in
    for GaP's plan, which is then not computed.

    ``restarts`` and ``iterations`` None (the defaults): one search of the
    default length without a time limit; with a time limit, a portfolio that
    uses the time: restarts (alternating starts, string lengths and
    schedules) until the deadline when one round counts, one search extended
    by cooling cycles otherwise (status FEASIBLE: nothing was cut short). Given
    ``iterations`` or ``restarts``, the time limit is a safety net only.

    ``workers``: threads running a one-round portfolio's restarts at once
    (None: the processor cores this process may use, at most
    :data:`~earlybird.solvers.params.MAX_DEFAULT_WORKERS`); other searches
    run in one thread. A portfolio's plan depends on the machine's speed
    already; with more than one worker also on how the threads were
    scheduled.
    """
    IlsParams(iterations=iterations, restarts=restarts, energy_price=energy_price,
              recombine=recombine, order=order, polish=polish, max_strings=max_strings,
              max_string_len=max_string_len, start=start, granular=granular,
              temperature=temperature, wind_fill=wind_fill,
              intensify=intensify, workers=workers)  # raises ValueError naming a bad value
    budget = Budget(time_limit)  # (importing numba and loading its kernels count: 0.4 s)
    kernels = _kernels()
    misses = compile_misses(kernels)
    t0 = budget.start
    hover_cost, distance_cost = linear_form(scenario)
    if warm is not None and scenario.num_targets > LARGE_MAP:
        # A large map's replan: the plan being replanned, repaired, is the plan to beat
        # (GaP's orders and windows would take a minute of the time at 97,000 targets).
        gap = solver_result(scenario, repair(scenario, warm), solver="ils",
                            status=Status.FEASIBLE, runtime_s={})
    elif scenario.has_landing and not _landing_view_fits(scenario):
        # GaP's open orders need the landing view's matrix: too large here; the
        # lanes' start (and insertion from scratch) stand in for GaP's plan
        gap = solver_result(scenario, [[[] for _ in range(scenario.rounds)]
                                       for _ in range(scenario.num_drones)],
                            solver="ils", status=Status.FEASIBLE, runtime_s={})
    elif scenario.has_landing:  # GaP's open orders are planned on the landing view
        from earlybird.solvers._view import planning_view

        found = solve_gap(planning_view(scenario), order=order, budget=budget)
        gap = solver_result(scenario, found.plan.tours, solver="gap", status=found.status,
                            runtime_s=found.runtime_s)
    else:
        gap = solve_gap(scenario, order=order, budget=budget)
    n_rounds = int(np.flatnonzero(scenario.round_weights > 0)[-1]) + 1 if (
        scenario.round_weights > 0).any() else 0
    runtime: dict[str, float] = {"start": time.perf_counter() - t0}
    if n_rounds == 0:
        return _result(scenario, gap.plan.tours, gap, runtime, t0, Status.FEASIBLE, 0, seed)
    if budget.exhausted():  # GaP used the time (or Ctrl-C came): its plan is the answer
        return _result(scenario, gap.plan.tours, gap, runtime, t0, budget.stop_status(), 0, seed)
    n, n_drones = scenario.num_targets, scenario.num_drones
    one_round = int((scenario.round_weights > 0).sum()) == 1
    # A time limit and no search length: use the time (see the docstring).
    portfolio = restarts is None and iterations is None and time_limit is not None
    if restarts is None:
        restarts = 1_000_000 if portfolio and one_round else 1
    values = np.ascontiguousarray(scenario.values, dtype=float)
    weights = np.ascontiguousarray(scenario.round_weights[:n_rounds], dtype=float)
    if start not in ("auto", "gap", "empty", "sweep"):
        raise ValueError(f"unknown start {start!r} (known: auto, gap, empty, sweep)")
    pick = False  # build two starts and keep the better (large maps)
    if start == "auto":  # insertion from scratch builds better flights, until flights
        # get long; then GaP's. In wind GaP's (each order flown in its cheaper direction):
        # paper-650, 6 m/s and an ensemble, W 12614-12669 against 12594-12656 from empty.
        # Beyond 2,000 targets the better of GaP's and the lanes' (tours.sweep): on a
        # 3 km area in wind the lanes' start ends 2.7 % higher after 60 s (docs/ils.md)
        pick = n > LARGE_MAP
        start = "empty" if n <= LARGE_MAP and not scenario.windy else "gap"
    legs = scenario.legs  # straight lines, or a matrix of obstacle-aware lengths
    nn_dist, neighbours = nearest_neighbours(  # (a large map: nearest in straight lines)
        scenario.target_xy, min(40, n),
        scenario.distance_m if legs.restricted and not legs.large else None)
    matrix, route_key, hover_cost, distance_cost = _kernel_legs(
        scenario, n_rounds, hover_cost, distance_cost)
    problem = kernels.Problem(
        x=np.ascontiguousarray(legs.points[:, 0]), y=np.ascontiguousarray(legs.points[:, 1]),
        matrix=matrix, route_key=route_key, depot0=n,
        end0=n + n_drones if scenario.has_landing else n,  # (legs.points: landing points last)
        hover_s=np.ascontiguousarray(scenario.hover_s, dtype=float), values=values,
        hover_cost=hover_cost, distance_cost=distance_cost,
        route_cap=np.ascontiguousarray(np.where(
            scenario.available[:, :n_rounds], scenario.batteries[:, None], -1.0).ravel()),
        release=np.ascontiguousarray(scenario.release - 1, dtype=np.int64), n_rounds=n_rounds,
        weights=weights, neighbours=np.ascontiguousarray(neighbours, np.int64),
        eps=improvement_threshold(np.vstack([scenario.target_xy, scenario.depot_xy])))
    names = [start, "gap" if start == "empty" else "empty"][: max(1, min(restarts, 2))]
    if pick:
        names = ["gap", "sweep"]
    if scenario.has_landing and not _landing_view_fits(scenario):  # (no GaP plan)
        pick = n > LARGE_MAP
        names = ["sweep", "empty"] if pick else ["empty", "sweep"][: max(1, min(restarts, 2))]
        start = names[0]
    if warm is not None:  # the plan being replanned comes first (and alone
        start, names = "warm", ["warm", *names[:1]][: max(1, min(restarts, 2))]  # if 1 run)
        warm = repair(scenario, warm)
        pick = False
    starts: dict[str, Any] = {}
    per_target = (CONSTRUCT_ZONES_S_PER_TARGET if isinstance(problem.matrix, tuple) else
                  CONSTRUCT_WIND_S_PER_TARGET if _legs_computed(problem) else
                  CONSTRUCT_S_PER_TARGET)
    build_s = per_target * n  # what one start took (the last built: the first loads kernels)
    for name in names:
        left = budget.left()
        need = 2.0 * build_s if starts else build_s  # (after one: the next, and as much search)
        if left is not None and left < need:
            break  # a start is one kernel call that cannot stop: it would overrun the limit
        tours = (gap.plan.tours if name == "gap" else warm if name == "warm" else
                 sweep_tours(scenario) if name == "sweep" else [])
        started = time.perf_counter()
        starts[name] = _construct(kernels, scenario, problem, tours)
        build_s = time.perf_counter() - started
        if budget.exhausted():
            break
    if pick and len(starts) == 2:  # the better start first; restarts alternate both
        score = {name: _objective(state, values, weights, n_rounds, hover_cost, distance_cost)
                 for name, state in starts.items()}
        names = sorted(starts, key=lambda name: (-score[name][0], score[name][1]))
        start = names[0]
    elif pick:
        names = list(starts)
        start = names[0] if names else start
    if not starts:  # no time for even one start: GaP's plan is the answer
        runtime["construct"] = 0.0
        return _result(scenario, gap.plan.tours, gap, runtime, t0, budget.stop_status(), 0,
                       seed)
    names = [name for name in names if name in starts]
    length = starts[start].length
    H = problem.hover_s
    scale = float(weights.max() * values.mean()) or 1.0
    insertion = float(np.mean(hover_cost) * H.mean()
                      + np.mean(distance_cost) * 2.0 * _finite_mean(nn_dist[:, min(1, n - 1)]))
    prices = None
    if energy_price is None:  # one-round plans (TOP) want shorter flights: more slack
        energy_price = (0.35 if one_round else 0.1) * scale / max(insertion, 1e-9)
        if portfolio and one_round:  # restarts 4-7, 12-15, ... try a higher price
            prices = (energy_price, energy_price * 0.5 / 0.35)
    if recombine is None:  # (in wind a pooled flight may not fit another round's forecast)
        recombine = one_round and not scenario.windy
    # Annealing from t_start to t_end (times the value scale). One-round plans
    # alternate a hotter schedule with the usual one across restarts (see docs).
    schedules = ([temperature] if temperature is not None
                 else [(2.0, 0.05), (0.5, 0.005)] if one_round else [(0.5, 0.005)])
    if max_string_len is None:  # SISR's 10, longer when flights are long
        flying = length[length > 0]
        string_len = int(np.clip(flying.mean() / 2 if len(flying) else 10, 10, 60))
    else:
        string_len = max_string_len
    period = default_iterations(n, string_len)  # one cooling cycle
    total = period if iterations is None else int(iterations)
    if portfolio and not one_round:
        total = 2**62  # cooling cycles until the deadline
    elif portfolio:  # restarts as long as those that reach TOP set 7 (docs/ils.md)
        total = max(period, PORTFOLIO_RESTART)
    if granular is None:  # every flight up to 2,000 targets, then the 20 nearest
        granular = 0 if n <= LARGE_MAP else 20
    best_state = _copy(starts[start])
    best_w, best_e = _objective(starts[start], values, weights, n_rounds, hover_cost,
                                distance_cost)
    runtime["construct"] = time.perf_counter() - t0 - runtime["start"]
    status, done = Status.FEASIBLE, 0
    pool = FlightPool(scenario, n_rounds) if recombine else None
    # Recombination needs a little time of its own at the end of a portfolio.
    # So does the exact fill in wind (_wind_fill: about 0.1-0.3 ms a target).
    filling = wind_fill and scenario.windy
    left = budget.left() or 0.0
    search_budget = budget if not portfolio or (pool is None and not filling) else Budget(
        left - max(0.1 * left, FINAL_BUILDS * build_s) if pool is not None else 0.95 * left)
    # Restarts: independent searches (seeds from seed: params.restart_seed),
    # alternating the two starts, string lengths cycling auto, 10, 2 * auto (and
    # the schedules) by pairs of restarts; the best kept. A one-round portfolio
    # runs them in ``workers`` threads (the kernels release the GIL).
    lengths = [string_len, 10, 2 * string_len]
    n_workers = resolve_workers(workers) if portfolio and one_round else 1
    lock, stop = threading.Lock(), threading.Event()
    next_restart = 0
    elite_from = None  # the restart from which the restarts start from the elite plan

    def origin_of(restart: int, until: Budget) -> Any:
        """The start of ``restart``: after half the time the best recombination
        of the pool so far (or the best plan), built once (by the first restart
        to ask; the others go on meanwhile, from the usual starts)."""
        nonlocal elite_from, best_w, best_e, best_state
        with lock:
            if (not intensify or elite_from is not None or pool is None or restart == 0
                    or n > LARGE_MAP or search_budget.elapsed_share() < 0.5):
                return starts["elite" if "elite" in starts else names[restart % len(names)]]
            elite_from = restart
            pool.add(*best_state[:4])
            frozen, incumbent = pool.copy(), _tours(best_state, n_rounds, n_drones)
        # (a restart that begins late, beside the final recombination, has
        # only its own budget's time: ``search_budget.left() or 1.0`` once gave
        # it 1 s there, past the deadline)
        left = until.left()
        tours = frozen.recombine(scenario, values, weights, hover_cost, distance_cost,
                                 time_limit=1.0 if left is None else min(1.0, left),
                                 start=incumbent, seed=seed)
        state = None if tours is None else _construct(kernels, scenario, problem, tours)
        with lock:
            if state is not None:
                w, e = _objective(state, values, weights, n_rounds, hover_cost,
                                  distance_cost)
                if _better(w, e, best_w, best_e):
                    best_w, best_e, best_state = w, e, state
            # (made again from its tours: a search's best keeps no legs, ``edge``)
            starts["elite"] = _construct(kernels, scenario, problem,
                                         _tours(best_state, n_rounds, n_drones))
            return starts["elite"]

    def run(restart: int, until: Budget, origin: Any = None,
            schedule: tuple[float, float] | None = None) -> bool:
        """One restart to its end (or ``until``'s); False when the search must stop.
        From ``origin`` with ``schedule`` when given (else by the restart's number)."""
        nonlocal best_w, best_e, best_state, status, done
        if origin is None:
            origin = origin_of(restart, until)
        with lock:
            state, run_best = _copy(origin), _copy(origin)
        t_start, t_end = schedule or schedules[(restart // 2) % len(schedules)]
        run_w, run_e = _objective(origin, values, weights, n_rounds, hover_cost,
                                  distance_cost)
        it = 0
        try:
            while it < total:
                if until.exhausted() or stop.is_set():
                    with lock:
                        status = (Status.INTERRUPTED if stop.is_set() and
                                  not until.exhausted() else until.stop_status())
                    return False
                end = min(total, it + 256)
                params = kernels.SearchParams(
                    it_from=it, it_to=end, period=period, seed=restart_seed(seed, restart),
                    energy_price=float(energy_price if prices is None
                                       else prices[(restart // 4) % 2]),
                    t_start=t_start * scale,
                    t_end=t_end * scale, max_strings=int(max_strings),
                    max_string_len=int(lengths[(restart // 2) % 3]), polish=bool(polish),
                    granular=int(granular))
                run_w, run_e = kernels.search(state, run_best, problem, params, run_w, run_e)
                with lock:
                    done += end - it
                    if pool is not None and (it // 256) % n_workers == 0:
                        # (as many samples a second as one worker takes: the
                        # recombination's programme grows with the pool)
                        pool.add(*state[:4])
                    report_progress(max(best_w, run_w))
                it = end
        finally:  # whatever stopped the run, its best counts (and its flights)
            run_w, run_e = _objective(run_best, values, weights, n_rounds, hover_cost,
                                      distance_cost)
            with lock:
                if pool is not None:
                    pool.add(*run_best[:4])
                if _better(run_w, run_e, best_w, best_e):
                    best_w, best_e, best_state = run_w, run_e, run_best
        return True

    def worker(until: Budget) -> None:
        nonlocal next_restart
        while not stop.is_set():
            with lock:
                restart, next_restart = next_restart, next_restart + 1
            if restart >= max(1, restarts) or not run(restart, until):
                return

    failures: list[BaseException] = []

    # While this thread recombines the pool at the end, the other workers search
    # on until the recombination's own time is up (they would idle otherwise).
    left = budget.left()
    tail = (Budget(max(0.0, left - 0.05))
            if pool is not None and search_budget is not budget and left is not None else None)

    def thread_worker() -> None:
        try:
            worker(tail or search_budget)
        except BaseException as exc:  # (re-raised by the caller's thread)
            failures.append(exc)
            stop.set()

    threads = [threading.Thread(target=thread_worker, name=f"earlybird-ils-{k}", daemon=True)
               for k in range(1, n_workers)]
    try:
        for thread in threads:
            thread.start()
        worker(search_budget)  # this thread is the first worker
        runtime["search"] = time.perf_counter() - t0 - runtime["start"] - runtime["construct"]
        if (pool is not None and not failures and status is not Status.INTERRUPTED
                and not budget.expired()):
            with lock:
                pool.add(*best_state[:4])
                frozen, incumbent = pool.copy(), _tours(best_state, n_rounds, n_drones)
            # (Ctrl-C there, in a library caller: the except below, as in the search)
            # Its plan is then built as a start is (one kernel call that cannot stop):
            # on 2,500 targets that took 0.25 s past a deadline the programme had kept.
            left, building = budget.left(), 1.5 * build_s
            tours = None if left is not None and left <= building else frozen.recombine(
                scenario, values, weights, hover_cost, distance_cost,
                time_limit=None if left is None else left - building, start=incumbent,
                seed=seed)
            if tours is not None:
                state = _construct(kernels, scenario, problem, tours)
                w, e = _objective(state, values, weights, n_rounds, hover_cost, distance_cost)
                with lock:
                    if _better(w, e, best_w, best_e):
                        best_w, best_e, best_state = w, e, state
            runtime["recombine"] = (time.perf_counter() - t0 - runtime["start"]
                                    - runtime["construct"] - runtime["search"])
            if (tail is not None and not failures  # done early: search on beside the others
                    and (tail.left() or 0.0) > 2.0 * build_s):  # (a start, and as much search)
                # first from the best plan (the recombination's, its flights
                # trimmed where they overlap), cold (POLISH_SCHEDULE)
                with lock:
                    restart, next_restart = next_restart, next_restart + 1
                    polish_tours = _tours(best_state, n_rounds, n_drones)
                polish_from = _construct(kernels, scenario, problem, polish_tours)
                if run(restart, tail, polish_from, POLISH_SCHEDULE):
                    worker(tail)
        for thread in threads:
            thread.join()
    except KeyboardInterrupt:  # a library caller without graceful_interrupt()
        stop.set()
        for thread in threads:
            thread.join()
        if interrupted():
            raise  # the second Ctrl-C: the user will not wait
        status = Status.INTERRUPTED
    finally:
        stop.set()
    if failures:
        raise failures[0]
    if portfolio and status is Status.TIME_LIMIT and not interrupted():
        status = Status.FEASIBLE  # the portfolio used its time as asked: nothing was cut
    tours = _tours(best_state, n_rounds, n_drones)
    _say_compiled(misses, time_limit, time.perf_counter() - t0)
    return _result(scenario, tours, gap, runtime, t0, status, done, seed,
                   budget if wind_fill else None)


def _landing_view_fits(scenario: Scenario) -> bool:
    """Whether the landing view (GaP's open orders) can be made for ``scenario``."""
    from earlybird.solvers._view import MAX_VIEW_STOPS

    return (not scenario.legs.large
            and scenario.num_targets + scenario.num_drones <= MAX_VIEW_STOPS)


def _tours(state: Any, n_rounds: int, n_drones: int) -> list[list[list[int]]]:
    """A search state's flights as tours (``tours[u][k]``: drone u, round k + 1)."""
    nodes, length = state[0], state[1]
    return [[nodes[u * n_rounds + k, : length[u * n_rounds + k]].tolist()
             for k in range(n_rounds)] for u in range(n_drones)]


def _better(w: float, e: float, best_w: float, best_e: float) -> bool:
    """Better by W(N), then by less energy (up to round-off)."""
    return w > best_w + 1e-9 or (w > best_w - 1e-9 and e < best_e - 1e-9)


def _copy(state: Any) -> Any:
    """A copy of a search state (``_ils_kernels.Routes``)."""
    return type(state)(*(a.copy() for a in state))


def _construct(kernels: Any, scenario: Scenario, problem: Any, tours: Any) -> Any:
    """A start: GaP's flights (or none), polished by 2-opt and Or-opt, then every
    target not yet flown inserted where it earns most (valuable and near first)."""
    n, n_rounds = scenario.num_targets, problem.n_rounds
    n_routes = scenario.num_drones * n_rounds
    longest = max((len(f) for rounds in tours for f in rounds[:n_rounds]), default=0)
    most = max(route_capacity(scenario), longest)
    state = kernels.Routes(nodes=np.zeros((n_routes, most + 1), dtype=np.int64),
                           length=np.zeros(n_routes, dtype=np.int64),
                           rdist=np.zeros(n_routes), rhover=np.zeros(n_routes),
                           where=np.full(n, -1, dtype=np.int64),
                           edge=np.zeros((n_routes, most + 2)))
    for u, rounds in enumerate(tours):
        for k, flight in enumerate(rounds[:n_rounds]):
            r = u * n_rounds + k
            state.length[r] = len(flight)
            state.nodes[r, : len(flight)] = flight
            state.where[list(flight)] = r
    near = np.ascontiguousarray(scenario.depot_distance_m.min(axis=0))
    # in wind on a large map (legs computed in the kernels) insertions are granular
    granular = 20 if _legs_computed(problem) else 0
    kernels.build_start(state, problem, near, granular)
    return state


def _legs_computed(problem: Any) -> bool:
    """Whether the kernels compute legs from class parameters (wind on a large
    map: :func:`_kernel_legs`' (classes, P) matrix; zones on a large map: a
    tuple) rather than reading them."""
    m = problem.matrix
    return isinstance(m, tuple) or (m is not None and m.ndim == 2)


def route_capacity(scenario: Scenario) -> int:
    """The most targets one flight can hold: |Psi| in general, less when a
    proof caps it, so that the search's route arrays (drones x rounds x
    this) stay linear in the targets on a large map.

    With an energy linear in metres and hover seconds (in wind: the linear
    model), a flight through k targets at least d apart flies at least
    (k - 1) d ground metres, and in any uniform wind at least that many
    metres through the air (docs/wind.md, "Bounds stay valid"), so
    k <= battery / (b d) + 1, b the energy per metre. The kernels also
    refuse an insertion into a full route (never needed under the proof)."""
    n = scenario.num_targets
    if n < 2 or (scenario.windy and not isinstance(scenario.energy, LinearEnergy)):
        return n
    try:
        _, b = linear_form(scenario)
    except ValueError:
        return n
    if np.any(b <= 0):
        return n
    from earlybird.tours.neighbours import nearest_neighbours

    dist, _ = nearest_neighbours(scenario.target_xy, 2)
    closest = float(dist[:, 1].min())
    if not closest > 0:
        return n
    most = float(np.max(scenario.batteries / b)) / closest + 2
    return n if not np.isfinite(most) or most >= n else int(most)


def _finite_mean(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(finite.mean()) if len(finite) else 0.0


def _objective(state: tuple[np.ndarray, ...], values: np.ndarray, weights: np.ndarray,
               n_rounds: int, hover_cost: np.ndarray, distance_cost: np.ndarray
               ) -> tuple[float, float]:
    """(W(N), energy) of a state, in numpy (no extra compiled function to load)."""
    nodes, length, rdist, rhover = state[:4]
    mask = np.arange(nodes.shape[1])[None, :] < length[:, None]
    per_route = np.where(mask, values[nodes], 0.0).sum(axis=1)
    w = weights[np.arange(len(length)) % n_rounds]
    u = np.arange(len(length)) // n_rounds
    energy = np.where(length > 0, hover_cost[u] * rhover + distance_cost[u] * rdist, 0.0)
    return float((per_route * w).sum()), float(energy.sum())


def _result(scenario: Scenario, tours: Any, gap: Result, runtime: dict[str, float], t0: float,
            status: Status, iterations: int, seed: int, budget: Budget | None = None) -> Result:
    """The search's tours repaired, in wind filled with the exact test (given the
    ``budget`` of a finished search), or GaP's if they are better."""
    from earlybird.model.metrics import compute_metrics, flight_stats

    tours = [[_repair(scenario, u, f, flight_stats, k) for k, f in enumerate(rounds)]
             for u, rounds in enumerate(tours)]
    if scenario.windy and budget is not None and not budget.exhausted():
        from earlybird.solvers._wind_fill import fill

        started = time.perf_counter()
        tours = fill(scenario, tours, scenario.rounds, budget)
        runtime["fill"] = time.perf_counter() - started
    if compute_metrics(scenario, tours).weighted_coverage < gap.objective:
        tours = [list(r) for r in gap.plan.tours]  # never worse than GaP
    runtime["total"] = time.perf_counter() - t0
    return solver_result(scenario, tours, solver="ils", status=status, runtime_s=runtime,
                         params={"seed": seed, "iterations": iterations})


def _kernel_legs(scenario: Scenario, n_rounds: int, hover_cost: np.ndarray,
                 distance_cost: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray]:
    """What the kernels price legs with: (matrix (classes, S, S) or None for
    straight lines on more than :data:`DENSE_STRAIGHT_STOPS` stops, each
    route's class, hover and distance coefficients).
    On a large windy map (:attr:`WindCosts.dense` false) the matrix is
    (classes, P): each class's :meth:`WindCosts.kernel_params`, from which
    the kernels compute each leg when they need it.

    In wind the leg matrix of each drone class and forecast holds the leg
    energies at their worst member (:meth:`WindCosts.matrix`) divided by the
    drone's calm energy per metre, so ``distance_cost * metres`` is that
    energy and the kernels' battery test is the conservative one; hovers
    are priced at the worst member over the drone's rounds.
    """
    routes = scenario.num_drones * n_rounds
    if scenario.legs.large:
        return _zone_kernel_legs(scenario, n_rounds, hover_cost, distance_cost)
    if not scenario.windy:
        if not scenario.legs.restricted:  # straight legs: computed, or read (few stops)
            if scenario.legs.num_nodes > DENSE_STRAIGHT_STOPS:
                return None, np.zeros(routes, dtype=np.int64), hover_cost, distance_cost
            every = np.arange(scenario.legs.num_nodes)
            matrix = np.ascontiguousarray(scenario.legs.rows(every, every), dtype=float)[None]
            return matrix, np.zeros(routes, dtype=np.int64), hover_cost, distance_cost
        matrix = np.ascontiguousarray(scenario.legs.kernel_matrix(), dtype=float)[None]
        return matrix, np.zeros(routes, dtype=np.int64), hover_cost, distance_cost
    costs = scenario.wind_costs
    keys = costs.keys[:, :n_rounds]
    used = np.unique(keys)
    per_metre = np.where(distance_cost > 0, distance_cost, 1.0)
    if costs.dense:
        stops = scenario.legs.num_nodes
        matrix = np.empty((len(used), stops, stops))
        for j, key in enumerate(used):
            u = costs.drone_of_key[int(key)]
            matrix[j] = costs.matrix(int(key)) / per_metre[u]
    else:  # a large map: each class's parameters, legs computed in the kernels
        members = max(len(costs.forecast(int(key)).members) for key in used)
        matrix = np.vstack([costs.kernel_params(int(key), float(per_metre[costs.drone_of_key[
            int(key)]]), members) for key in used])
    route_key = np.searchsorted(used, keys).astype(np.int64).ravel()
    hover = np.array([costs.drone_hover_rate(u) for u in range(scenario.num_drones)])
    return matrix, np.ascontiguousarray(route_key), hover, per_metre


def _zone_kernel_legs(scenario: Scenario, n_rounds: int, hover_cost: np.ndarray,
                      distance_cost: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_kernel_legs` around no-fly zones on a large map
    (:class:`~earlybird.model.distances.CornerLegs`): the tuple (geometry,
    each class's parameters P, each class's corner chains (classes, J, k, k)),
    from which the kernels compute each leg (``routes.zone_leg``). In still
    air one class of one calm member, whose rate is exactly 1 per metre."""
    legs = scenario.legs
    assert isinstance(legs, CornerLegs)
    geometry = legs.kernel_geometry()
    routes = scenario.num_drones * n_rounds
    if not scenario.windy:
        dist = np.ascontiguousarray(legs.corner_graph[0])
        return ((geometry, calm_params()[None], dist[None, None]),
                np.zeros(routes, dtype=np.int64), hover_cost, distance_cost)
    costs = scenario.wind_costs
    keys = costs.keys[:, :n_rounds]
    used = np.unique(keys)
    per_metre = np.where(distance_cost > 0, distance_cost, 1.0)
    members = max(len(costs.forecast(int(key)).members) for key in used)
    params, chains = [], []
    for key in used:
        metre = float(per_metre[costs.drone_of_key[int(key)]])
        params.append(costs.kernel_params(int(key), metre, members))
        chain = costs.corner_chains(int(key)) / metre
        chains.append(np.concatenate([chain, np.repeat(chain[:1], members - len(chain), 0)]))
    route_key = np.searchsorted(used, keys).astype(np.int64).ravel()
    hover = np.array([costs.drone_hover_rate(u) for u in range(scenario.num_drones)])
    return ((geometry, np.vstack(params), np.ascontiguousarray(np.stack(chains))),
            np.ascontiguousarray(route_key), hover, per_metre)


def calm_params() -> np.ndarray:
    """The kernels' class parameters (:meth:`WindCosts.kernel_params`' layout)
    of still air: one member, no wind, a rate of 1 at every airspeed, so a
    leg's metres are its length (a ground speed of 2 and a table step of 1
    put every leg's airspeed on a table entry or between two equal ones)."""
    return np.array([2.0, np.inf, 1.0, 1.0, 4.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0])


def repair(scenario: Scenario, tours: Any) -> list[list[list[int]]]:
    """Tours made feasible by removal only: targets not yet released and flights
    where the drone may not fly dropped, repeated targets kept in their first
    flight, then targets from the end of each flight over its battery."""
    from earlybird.model.metrics import flight_stats
    from earlybird.model.mission import released_only

    tours = released_only(scenario, [list(r)[: scenario.rounds] for r in
                                     list(tours)[: scenario.num_drones]])
    tours += [[] for _ in range(scenario.num_drones - len(tours))]
    seen: set[int] = set()
    out = []
    for u, rounds in enumerate(tours):
        kept = []
        for k, flight in enumerate(rounds):
            fresh = [i for i in flight if i not in seen]
            fresh = _repair(scenario, u, fresh, flight_stats, k)
            seen.update(fresh)
            kept.append(fresh)
        out.append(kept)
    return out


def _repair(scenario: Scenario, drone: int, flight: list[int], flight_stats: Any,
            round_index: int = 0) -> list[int]:
    # Incremental sums can drift by round-off: drop targets from the end of a
    # flight that the exact recomputation finds over the battery (never seen;
    # in wind, under any member of the round's forecast). A flight whose
    # legs are not all flyable is emptied.
    flight = list(flight)
    battery = scenario.drones[drone].battery
    while flight:
        stats = flight_stats(scenario, drone, flight, round_index=round_index)
        if np.isfinite(stats.distance_m) and stats.worst_energy <= battery:
            break
        flight.pop()
    return flight
