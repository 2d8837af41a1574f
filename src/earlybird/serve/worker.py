"""A planning job, run in a worker process of the web planner's pool.

:func:`run_job` reads the job's inputs from the store, runs the same code
as the command line (``plan_mission`` for a plan, ``replan`` for a replan),
checks the plan with the independent checker and stores it. While it runs,
a thread writes the incumbent W(N) and the elapsed time to the store four
times a second (the page's live progress) and watches for a cancel request,
which stops the solver the way Ctrl-C does: the best plan so far is kept,
checked and stored, with status ``cancelled``.
"""

from __future__ import annotations

import threading
import time
import traceback
from typing import Any

from earlybird.serve.store import SHUTDOWN, JobStatus, Store

PROGRESS_EVERY_S = 0.25
WATCH_PARENT_EVERY_S = 0.5


def init_worker(server_pid: int, threads: int = 1) -> None:
    """A worker process starts: it leaves Ctrl-C to the server (which stops
    its jobs as on SIGTERM, keeping their best plans) and ends itself as soon
    as the server is gone (killed with -9: no orphan goes on running jobs or
    writing to the store a restarted server uses). Its plans run ``ils`` in
    ``threads`` threads by default (its share of the cores)."""
    import os
    import signal

    from earlybird.solvers import params

    params.DEFAULT_WORKERS = max(1, int(threads))

    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch_parent() -> None:
        while True:
            if os.getppid() != server_pid:
                os._exit(1)
            time.sleep(WATCH_PARENT_EVERY_S)

    if os.getppid() != server_pid:
        os._exit(1)
    threading.Thread(target=watch_parent, daemon=True, name="watch-server").start()


def warm_up() -> int:
    """Load every compiled kernel variant once per worker (plans and replans,
    with and without airspace), so that no job waits for it."""
    from earlybird._warm import warm_kernels

    warm_kernels()
    return 0


def run_job(folder: str, job_id: str) -> str:
    """Run one job to its end; returns its final status."""
    from earlybird import stopping
    from earlybird.errors import one_line

    store = Store(folder)
    if not store.start(job_id):
        return JobStatus.CANCELLED
    job = store.job(job_id)
    assert job is not None
    stopping._INTERRUPTED.clear()
    best: list[float] = []
    started = time.perf_counter()
    finished = threading.Event()
    cap = job["params"].get("max_time_limit")  # the server's: for a job that set none
    why: list[str] = []  # what stopped the solver early: "cancel", "cap" or "shutdown"

    def watch() -> None:
        shown = None
        while not finished.wait(PROGRESS_EVERY_S):
            elapsed = time.perf_counter() - started
            progress = {"w": best[-1] if best else None, "elapsed_s": round(elapsed, 2)}
            if progress != shown:
                store.update(job_id, progress=progress)
                shown = progress
            if not why:
                request = store.cancel_requested(job_id)
                if request:
                    why.append("shutdown" if request == SHUTDOWN else "cancel")
                elif cap is not None and elapsed > cap:
                    why.append("cap")
                if why:
                    stopping._INTERRUPTED.set()  # the solver stops as on Ctrl-C

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        with stopping.progress_listener(best.append):
            outcome = _run(store, job)
        status = {"cancel": JobStatus.CANCELLED, "shutdown": JobStatus.INTERRUPTED}.get(
            why[0] if why else "", JobStatus.DONE)
        if why and why[0] == "cap":
            outcome["summary"]["stopped"] = f"at the server's time limit ({cap:g} s)"
            # stopped through the Ctrl-C flag, but by a time limit: the plan file says so
            for facts in (outcome.get("plan"), outcome["summary"]):
                if isinstance(facts, dict) and facts.get("status") == "interrupted":
                    facts["status"] = "time_limit"
        if status == JobStatus.INTERRUPTED:
            outcome["error"] = "the server stopped; its best plan so far is kept (restart " \
                               "the job to plan again)"
        finished.set()  # the progress thread's last write comes before the result's
        watcher.join()
        store.update(job_id, status=status, finished=time.time(),
                     progress={"w": outcome["summary"]["weighted_coverage"],
                               "elapsed_s": round(time.perf_counter() - started, 2)},
                     **outcome)
        return status
    except stopping.Stopped as stop:  # before any plan: nothing to keep
        finished.set()
        watcher.join()
        reason = {"cancel": "cancelled", "shutdown": "the server stopped",
                  "cap": f"the server's time limit ({cap:g} s) came" if cap else ""}.get(
            why[0] if why else "", "the time limit came")
        store.update(job_id, status=JobStatus.CANCELLED if why and why[0] == "cancel"
                     else JobStatus.FAILED,
                     finished=time.time(), error=one_line(
                         f"{reason} while {stop.what} ({100 * stop.done:.0f} % done), "
                         "before a first plan: give it more time"))
        return JobStatus.FAILED
    except ValueError as exc:  # bad input (InputError is one) that the API let through
        finished.set()
        watcher.join()
        store.update(job_id, status=JobStatus.FAILED, finished=time.time(),
                     error=one_line(str(exc)))
        return JobStatus.FAILED
    except Exception as exc:  # a bug: keep the trace for the operator, one line for users
        finished.set()
        watcher.join()
        store.update(job_id, status=JobStatus.FAILED, finished=time.time(),
                     error=one_line(f"internal error: {type(exc).__name__}: {exc}"))
        traceback.print_exc()
        return JobStatus.FAILED
    finally:
        finished.set()
        watcher.join()
        stopping._INTERRUPTED.clear()


def _run(store: Store, job: dict[str, Any]) -> dict[str, Any]:
    from earlybird.check import check_plan
    from earlybird.io.formats import (
        plan_from_dict,
        plan_to_dict,
        scenario_from_dict,
        scenario_to_dict,
    )
    from earlybird.operations.planning import plan_mission
    from earlybird.operations.replan import events_from_dict, replan

    body = store.scenario(job["scenario_id"])
    scenario = scenario_from_dict(body, source="scenario")
    params = job["params"]
    method = params.get("method", "ils")
    time_limit = params.get("time_limit")
    seed = int(params.get("seed", 0))
    reserve = float(params.get("reserve", 0.0))
    extra: dict[str, Any] = {}
    if job["kind"] == "replan":
        parent = store.job(job["parent"])
        assert parent is not None and parent["plan"] is not None
        old = plan_from_dict(parent["plan"], scenario, source="plan")
        events = events_from_dict(job["events"], source="events")
        done = replan(scenario, old, events, method=method, time_limit=time_limit, seed=seed,
                      reserve=reserve, stable=params.get("stable"))
        scenario, result = done.scenario, done.result
        extra["result_scenario_id"] = store.add_scenario(scenario_to_dict(scenario))
        extra_summary = {"repaired_w": float(done.repaired_objective),
                         "changes": {d: {"added": a, "removed": r}
                                     for d, (a, r) in done.changes.items()},
                         "after_round": events.after_round}
    else:
        result = plan_mission(scenario, method, time_limit=time_limit, seed=seed,
                              reserve=reserve)
        extra_summary = {}
    data = plan_to_dict(result, scenario)
    report = check_plan(scenario, data, verify_bounds=False)
    if not report.ok:  # a solver bug: never hand out a plan the checker refuses
        raise RuntimeError("; ".join([*report.violations, *report.mismatches])[:300])
    m = result.plan.metrics
    unreachable = list(result.plan.extras.get("unreachable", []))
    if len(unreachable) == scenario.num_targets and unreachable:
        from earlybird.model.scenario import reach_hint

        extra_summary["hint"] = reach_hint(scenario)
    summary = {"weighted_coverage": m.weighted_coverage, "total_coverage": m.total_coverage,
               "unreachable": len(unreachable), "unreachable_ids": unreachable[:12],
               "targets": scenario.num_targets, "completion_round": m.completion_round,
               "avg_delay_rounds": m.avg_delay_rounds, "avg_delay_s": m.avg_delay_s,
               "status": result.status.value, "algorithm": result.plan.algorithm,
               "check": "OK", **extra_summary}
    return {"plan": data, "summary": summary, **extra}
