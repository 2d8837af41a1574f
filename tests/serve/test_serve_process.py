"""``earlybird serve`` as a process, stopped the hard ways: Ctrl-C to its
terminal's process group and ``kill -9``. No planning worker outlives the
server, and a running job keeps its best plan."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

pytest.importorskip("fastapi", reason="the serve extra (fastapi) is not installed")
psutil = pytest.importorskip("psutil")

from earlybird.check import check_plan  # noqa: E402
from earlybird.io.formats import scenario_from_dict, scenario_to_dict  # noqa: E402
from earlybird.model.generate import generate_scenario  # noqa: E402
from earlybird.serve.store import Store  # noqa: E402

pytestmark = pytest.mark.slow


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _call(url: str, path: str, body: dict | None = None) -> dict:
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(f"{url}{path}", data=data,
                                     headers={"content-type": "application/json"})
    with urllib.request.urlopen(request, timeout=30) as r:
        return json.load(r)


def _start(data: Path) -> tuple[subprocess.Popen, str]:
    """The server in a session of its own (its process group: a terminal)."""
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "earlybird.cli", "serve", "--port", str(port),
                             "--data", str(data)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    assert proc.stdout is not None
    lines = []
    for line in proc.stdout:  # "planner at" comes once the workers are warm
        lines.append(line)
        if "planner at" in line:
            return proc, f"http://127.0.0.1:{port}"
    raise AssertionError(f"earlybird serve did not start: {''.join(lines)}")


def _running_job(url: str) -> tuple[dict, str, str]:
    """A long plan running and a small one queued behind it."""
    big = scenario_to_dict(generate_scenario("paper", seed=6, targets=300))
    sid = _call(url, "/api/scenarios", {"scenario": big})["id"]
    jid = _call(url, "/api/jobs", {"scenario_id": sid, "time_limit": 60})["id"]
    queued = _call(url, "/api/jobs", {"scenario_id": sid, "method": "gap"})["id"]
    ends = time.monotonic() + 60
    while _call(url, f"/api/jobs/{jid}")["status"] != "running":
        assert time.monotonic() < ends
        time.sleep(0.1)
    time.sleep(1.0)
    return big, jid, queued


def _workers(proc: subprocess.Popen) -> list:
    return [p for p in psutil.Process(proc.pid).children(recursive=True)]


def test_ctrl_c_keeps_the_running_jobs_best_plan_and_ends_the_workers(tmp_path):
    proc, url = _start(tmp_path)
    try:
        big, jid, queued = _running_job(url)
        workers = _workers(proc)
        assert workers
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in its terminal does
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    gone, alive = psutil.wait_procs(workers, timeout=10)
    assert alive == []
    store = Store(tmp_path)
    job = store.job(jid)
    assert job["status"] == "interrupted", job["error"]
    assert check_plan(scenario_from_dict(big), job["plan"]).ok
    assert store.job(queued)["status"] == "interrupted"


def test_kill_9_of_the_server_leaves_no_worker_behind(tmp_path):
    proc, url = _start(tmp_path)
    try:
        _, jid, queued = _running_job(url)
        workers = _workers(proc)
        assert workers
        proc.kill()  # SIGKILL: no shutdown code runs in the server
        proc.wait(timeout=10)
        gone, alive = psutil.wait_procs(workers, timeout=10)
        assert alive == [], [p.cmdline() for p in alive]
    finally:
        for p in psutil.Process().children(recursive=True):
            p.kill()
    store = Store(tmp_path)  # nothing was written after the server died
    assert store.job(jid)["status"] == "running" and store.job(queued)["status"] == "queued"
    proc, url = _start(tmp_path)  # a restart marks them interrupted
    try:
        assert _call(url, f"/api/jobs/{jid}")["status"] == "interrupted"
        assert _call(url, f"/api/jobs/{queued}")["status"] == "interrupted"
    finally:
        proc.terminate()
        proc.wait(timeout=30)
