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

from earlybird.serve.store import Store

PROGRESS_EVERY_S = 0.25


def warm_up() -> int:
    """Load the compiled kernels once per worker (the first plan is then fast)."""
    from earlybird.generate import generate_scenario
    from earlybird.solvers import solve

    solve(generate_scenario("paper", seed=1, targets=12), "ils")
    return 0


def run_job(folder: str, job_id: str) -> str:
    """Run one job to its end; returns its final status."""
    from earlybird import stopping
    from earlybird.errors import one_line

    store = Store(folder)
    if not store.start(job_id):
        return "cancelled"
    job = store.job(job_id)
    assert job is not None
    stopping._INTERRUPTED.clear()
    best: list[float] = []
    started = time.perf_counter()
    finished = threading.Event()

    def watch() -> None:
        shown = None
        while not finished.wait(PROGRESS_EVERY_S):
            progress = {"w": best[-1] if best else None,
                        "elapsed_s": round(time.perf_counter() - started, 2)}
            if progress != shown:
                store.update(job_id, progress=progress)
                shown = progress
            if store.cancel_requested(job_id):
                stopping._INTERRUPTED.set()  # the solver stops as on Ctrl-C

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        with stopping.progress_listener(best.append):
            outcome = _run(store, job)
        status = "cancelled" if stopping.interrupted() else "done"
        store.update(job_id, status=status, finished=time.time(),
                     progress={"w": outcome["summary"]["weighted_coverage"],
                               "elapsed_s": round(time.perf_counter() - started, 2)},
                     **outcome)
        return status
    except ValueError as exc:  # bad input (InputError is one) that the API let through
        store.update(job_id, status="failed", finished=time.time(), error=one_line(str(exc)))
        return "failed"
    except Exception as exc:  # a bug: keep the trace for the operator, one line for users
        store.update(job_id, status="failed", finished=time.time(),
                     error=one_line(f"internal error: {type(exc).__name__}: {exc}"))
        traceback.print_exc()
        return "failed"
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
    from earlybird.replan import events_from_dict, plan_mission, replan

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
    summary = {"weighted_coverage": m.weighted_coverage, "total_coverage": m.total_coverage,
               "targets": scenario.num_targets, "completion_round": m.completion_round,
               "avg_delay_rounds": m.avg_delay_rounds, "avg_delay_s": m.avg_delay_s,
               "status": result.status.value, "algorithm": result.plan.algorithm,
               "check": "OK", **extra_summary}
    return {"plan": data, "summary": summary, **extra}
