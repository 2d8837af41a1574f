"""Planning jobs: create, list, follow, cancel, restart, replan, events from a round's logs."""

from __future__ import annotations

import asyncio
import json
import tempfile
from typing import Any

from fastapi import APIRouter
from starlette.responses import StreamingResponse

from earlybird.errors import InputError, one_line
from earlybird.serve.schemas import (
    JobIn,
    LogsIn,
    ReplanIn,
)
from earlybird.serve.served import (
    TERMINAL,
    ApiError,
    ServedDep,
    _job_or_404,
    _job_params,
    _public,
    _shown,
    _written_logs,
)
from earlybird.serve.store import JobStatus

router = APIRouter()


@router.post("/api/jobs", status_code=202, tags=["jobs"])
def create_job(s: ServedDep, body: JobIn) -> dict[str, Any]:
    """Queue a planning job for a stored scenario; follow it with
    ``GET /api/jobs/{id}`` or ``/api/jobs/{id}/events``."""
    s.scenario_obj(body.scenario_id)
    params = _job_params(body.method, body.time_limit, body.seed, body.reserve,
                         s.max_time_limit)
    jid = s.store.add_job(body.scenario_id, "plan", params)
    s.planners.submit(jid)
    return {"id": jid, "status": JobStatus.QUEUED}

@router.get("/api/jobs", tags=["jobs"])
def list_jobs(s: ServedDep) -> list[dict[str, Any]]:
    """Every job, newest first (without plans)."""
    return [_public(job, with_plan=False) for job in s.store.jobs()]

@router.get("/api/jobs/{job_id}", tags=["jobs"])
def get_job(s: ServedDep, job_id: str) -> dict[str, Any]:
    """A job: status, live progress (incumbent W(N), elapsed seconds), and
    once done its plan (earlybird.plan/1) and summary."""
    return _public(_job_or_404(s.store, job_id), with_plan=True)

@router.get("/api/jobs/{job_id}/events", tags=["jobs"])
async def job_events(s: ServedDep, job_id: str) -> StreamingResponse:
    """Server-sent events: the job's status and progress as they change,
    until it ends."""
    _job_or_404(s.store, job_id)

    async def stream() -> Any:
        last = None
        while True:
            job = await asyncio.to_thread(s.store.job, job_id)
            if job is None:
                return
            now = {"status": job["status"], "progress": job["progress"],
                   "error": job["error"]}
            if now != last:
                yield f"data: {json.dumps(now)}\n\n"
                last = now
            if job["status"] in TERMINAL:
                return
            await asyncio.sleep(0.25)

    return StreamingResponse(stream(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-store"})

@router.post("/api/jobs/{job_id}/cancel", status_code=202, tags=["jobs"])
def cancel_job(s: ServedDep, job_id: str) -> dict[str, Any]:
    """Ask a queued or running job to stop; a running one keeps its best
    plan so far (status cancelled)."""
    job = _job_or_404(s.store, job_id)
    if job["status"] in TERMINAL:
        raise ApiError(409, f"job {job_id} is {job['status']} already")
    s.store.update(job_id, cancel=1)
    return {"id": job_id, "status": "cancelling"}

@router.post("/api/jobs/{job_id}/restart", status_code=202, tags=["jobs"])
def restart_job(s: ServedDep, job_id: str) -> dict[str, Any]:
    """Queue an interrupted, failed or cancelled job again, with its inputs."""
    job = _job_or_404(s.store, job_id)
    if not s.store.requeue(job_id):
        raise ApiError(409, f"job {job_id} is {job['status']}: only interrupted, failed "
                            "or cancelled jobs restart")
    s.planners.submit(job_id)
    return {"id": job_id, "status": JobStatus.QUEUED}

@router.post("/api/jobs/{job_id}/replan", status_code=202, tags=["jobs"])
def replan_job(s: ServedDep, job_id: str, body: ReplanIn) -> dict[str, Any]:
    """Apply an earlybird.events/1 document after a round of this job's
    plan and plan the rounds left (as ``earlybird replan``): a new job,
    whose result has its own scenario (``result_scenario_id``)."""
    from earlybird.io.formats import plan_from_dict
    from earlybird.operations.replan import apply_events, events_from_dict

    job = _job_or_404(s.store, job_id)
    if job["status"] not in (JobStatus.DONE, JobStatus.CANCELLED) or job["plan"] is None:
        raise ApiError(409, f"job {job_id} has no plan to replan ({job['status']})")
    sid = job["result_scenario_id"] or job["scenario_id"]
    scenario = s.scenario_obj(sid)
    if body.scenario is not None:  # edited: same targets, new airspace or drones
        from earlybird.io.formats import scenario_from_dict, scenario_to_dict

        edited = scenario_from_dict(body.scenario, source="scenario")
        if [t.id for t in edited.targets] != [t.id for t in scenario.targets]:
            raise ApiError(400, "scenario: the edited scenario must keep the plan's targets "
                                "(add or cancel targets with events)")
        sid = s.store.add_scenario(scenario_to_dict(edited))
        scenario = s.scenario_obj(sid)
    plan = plan_from_dict(job["plan"], scenario, source="plan")
    events = events_from_dict(body.events, source="events")
    try:  # the events checked now: a bad one is this request's 400
        apply_events(scenario, plan, events)
    except ValueError as exc:
        raise ApiError(400, one_line(f"replan: {exc}")) from None
    params = _job_params(body.method, body.time_limit, body.seed, body.reserve,
                         s.max_time_limit)
    if body.stable:
        from earlybird.operations.replan import default_stability_penalty

        params["stable"] = default_stability_penalty(scenario, events.after_round)
    jid = s.store.add_job(sid, "replan", params, parent=job_id, events=body.events)
    s.planners.submit(jid)
    return {"id": jid, "status": JobStatus.QUEUED}

@router.post("/api/jobs/{job_id}/events-from-logs", tags=["jobs"])
def events_from_job_logs(s: ServedDep, job_id: str, body: LogsIn) -> dict[str, Any]:
    """A round's flight logs (one per drone, base64) to the
    earlybird.events/1 document of that round, as ``earlybird events
    --from-log``: what was really inspected, lost drones, energy used.
    Give it to ``/replan``. ``measured_wind`` (not part of the events
    document; null when no log estimates the wind): what the logs measured
    in the air, for a ``wind`` event of the rounds left. Needs earlybird[logs]."""

    from earlybird.io.formats import plan_from_dict
    from earlybird.operations.from_logs import round_events

    job = _job_or_404(s.store, job_id)
    if job["plan"] is None:
        raise ApiError(409, f"job {job_id} has no plan ({job['status']})")
    scenario = s.scenario_obj(job["result_scenario_id"] or job["scenario_id"])
    plan = plan_from_dict(job["plan"], scenario, source="plan")
    with tempfile.TemporaryDirectory(prefix="earlybird-logs-") as tmp:
        paths, shown = _written_logs(body.logs, tmp)
        named = {path: item.drone for path, item in zip(paths, body.logs, strict=True)
                 if item.drone is not None}
        try:
            found = round_events(scenario, plan, paths, body.round, named=named,
                                 inspect_radius=body.inspect_radius,
                                 home_radius=body.home_radius, wind=body.wind,
                                 wind_error_mps=body.wind_error_mps,
                                 energy_units=body.energy_units)
        except (InputError, ValueError) as exc:
            raise ApiError(400, _shown(exc, shown)) from None
    doc, measured = found.events, found.measured
    doc["notes"] = [_shown(InputError(note), shown) for note in found.notes]
    doc["measured_wind"] = None if measured is None else {
        "speed_mps": measured.wind.speed_mps, "from_deg": measured.wind.from_deg,
        "p90_mps": measured.p90_mps, "seconds": measured.seconds, "text": measured.text()}
    return doc
