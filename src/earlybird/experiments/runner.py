"""Run an experiment's tasks locally (process pool) or on a Dask cluster.

Every finished run goes to the :class:`ResultStore` at once, from the
coordinating process; a rerun skips stored runs (and, with
``retry_failed``, reruns the failed ones).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict
from pathlib import Path
from typing import Any, TextIO

from earlybird.errors import InputError, short
from earlybird.experiments.spec import BASELINE, Experiment, Task
from earlybird.experiments.store import ResultStore

PEER_ENV = "EARLYBIRD_PEER"
"""Environment variable naming the VRP baseline script (``pyvrp_rounds.py``)."""


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """One run, in a worker: generate, solve, check; never raises."""
    from dataclasses import replace

    from earlybird.check import check_plan
    from earlybird.io.formats import plan_to_dict, read_plan_dict, write_scenario
    from earlybird.model.generate import generate_scenario
    from earlybird.solvers import solve

    record = dict(task, error=None, status=None, metrics=None, plan=None, runtime_s=None)
    algorithm = task["algorithm"]
    if algorithm["method"] == SIMULATE:
        return _simulate_task(task, record)
    try:
        scenario = generate_scenario(task["preset"], seed=task["seed"], **task["params"])
        scenario = replace(scenario, weights=algorithm.get("weights", scenario.weights))
        start = time.perf_counter()
        if algorithm["method"] == BASELINE:
            with tempfile.TemporaryDirectory() as tmp:
                scn, out = Path(tmp) / "s.json", Path(tmp) / "p.json"
                write_scenario(scenario, scn)
                subprocess.run([sys.executable, str(_peer()), str(scn), "--time-per-round",
                                str(algorithm.get("time_per_round", 1.0)), "--seed",
                                str(task["seed"]), "-o", str(out)], check=True,
                               capture_output=True)
                plan_data = read_plan_dict(out)
            status = "feasible"
        else:
            options = {k: v for k, v in algorithm.items()
                       if k not in ("name", "method", "weights")}
            result = solve(scenario, algorithm["method"], seed=task["seed"], **options)
            plan_data = plan_to_dict(result.plan, scenario)
            status = result.status.value
        record["runtime_s"] = time.perf_counter() - start
        report = check_plan(scenario, plan_data)
        if not report.ok:
            raise RuntimeError("plan fails the checker: "
                               + "; ".join(report.violations + report.mismatches)[:500])
        assert report.metrics is not None
        record.update(status=status, metrics=report.metrics.to_dict(), plan=plan_data)
    except Exception as exc:  # noqa: BLE001 - recorded, retried on request
        record["error"] = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"
    return record


SIMULATE = "simulate"
"""Pseudo-method: a simulated mission under faults (:mod:`earlybird.operations.simulate`)."""


def _simulate_task(task: dict[str, Any], record: dict[str, Any]) -> dict[str, Any]:
    """One simulated mission: the algorithm names the policy, the faults and the
    planner; the record's metrics are the mission's outcome."""
    from earlybird.model.generate import generate_scenario
    from earlybird.operations.simulate import Faults, simulate_mission

    algorithm = task["algorithm"]
    try:
        scenario = generate_scenario(task["preset"], seed=task["seed"], **task["params"])
        start = time.perf_counter()
        outcome = simulate_mission(
            scenario, Faults(**algorithm.get("faults", {})), algorithm["policy"],
            seed=task["seed"], method=algorithm.get("solver", "ils"),
            time_limit=algorithm.get("time_limit"),
            plan_wind=algorithm.get("plan_wind", "forecast"))
        record["runtime_s"] = time.perf_counter() - start
        record.update(status="simulated", metrics=outcome.to_dict())
    except Exception as exc:  # noqa: BLE001 - recorded, retried on request
        record["error"] = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"
    return record


def _peer() -> Path:
    env = os.environ.get(PEER_ENV)
    if not env or not Path(env).is_file():
        raise FileNotFoundError(f"baseline script not found ({PEER_ENV}={env!r}): give "
                                "--peer PATH/pyvrp_rounds.py")
    return Path(env)


def _watch_parent() -> None:
    """Worker initialiser: exit when the coordinating process dies.

    A pool worker blocks on its task queue; if the parent is killed (SIGKILL
    gives it no chance to clean up) the worker would wait forever. On Linux
    the kernel sends the worker SIGTERM when its parent dies
    (``PR_SET_PDEATHSIG``); elsewhere a thread polls the parent's pid.
    """
    import threading

    parent = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - exotic libc
            pass
    if os.getppid() != parent:  # died before the call took effect
        os._exit(1)

    def poll() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=poll, name="earlybird-parent-watch", daemon=True).start()


class Progress:
    """done / total, ETA and failures on one line (a line every 10 s when not a TTY)."""

    def __init__(self, total: int, stream: TextIO | None = None):
        self.total, self.done, self.failed = total, 0, 0
        self.stream = stream or sys.stderr
        self.start = self.last = time.monotonic()
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += not ok
        now = time.monotonic()
        if self.tty or now - self.last >= 10 or self.done == self.total:
            self.last = now
            rate = self.done / max(now - self.start, 1e-9)
            eta = (self.total - self.done) / rate if rate > 0 else 0.0
            line = (f"[{self.done}/{self.total}] {100 * self.done / max(self.total, 1):5.1f} % "
                    f"ETA {eta:6.0f} s, failures {self.failed}")
            print(("\r" + line) if self.tty else line, end="" if self.tty else "\n",
                  file=self.stream, flush=True)
            if self.tty and self.done == self.total:
                print(file=self.stream)


def pending_tasks(experiment: Experiment, store: ResultStore, seeds: int | None = None,
                  retry_failed: bool = False, with_baseline: bool = False) -> list[Task]:
    """The tasks of ``experiment`` not yet in ``store`` (so that an interrupted run
    resumes where it stopped).

    Parameters
    ----------
    experiment
        The experiment whose tasks are listed.
    store
        Where finished runs are kept.
    seeds
        Seeds per point (the experiment's own when None).
    retry_failed
        List the runs that failed again, instead of counting them as done.
    with_baseline
        Also list the PyVRP baseline's runs.
    """
    done = store.done_keys(experiment.name, include_failed=not retry_failed)
    return [t for t in experiment.tasks(seeds, with_baseline) if t.key not in done]


def run_experiment(experiment: Experiment, store: ResultStore, *, seeds: int | None = None,
                   workers: int | None = None, dask: str | None = None,
                   retry_failed: bool = False, with_baseline: bool = False,
                   progress: TextIO | None = None, connect_timeout: float = 10.0
                   ) -> tuple[int, int]:
    """Run what is not stored yet; returns (runs done now, failures among them)."""
    if workers is not None and workers < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    todo = pending_tasks(experiment, store, seeds, retry_failed, with_baseline)
    payloads = [dict(asdict(t), key=t.key) for t in todo]
    bar = Progress(len(payloads), progress)
    results = (_dask(payloads, dask, connect_timeout) if dask
               else _local(payloads, workers))
    done = failed = 0
    for record in results:
        store.put(record)
        done += 1
        failed += record["error"] is not None
        bar.update(record["error"] is None)
    return done, failed


def _local(payloads: list[dict[str, Any]], workers: int | None) -> Iterable[dict[str, Any]]:
    if not payloads:
        return
    # no more processes than the machine has cores and the run has tasks
    workers = max(1, min(workers or os.cpu_count() or 1, os.cpu_count() or 1, len(payloads)))
    if workers == 1:
        for payload in payloads:
            yield run_task(payload)
        return
    with ProcessPoolExecutor(max_workers=workers, initializer=_watch_parent) as pool:
        pending = {pool.submit(run_task, p) for p in payloads[: 2 * workers]}
        queue = iter(payloads[2 * workers:])
        try:
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    yield future.result()
                    nxt = next(queue, None)
                    if nxt is not None:
                        pending.add(pool.submit(run_task, nxt))
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def dask_address(text: str) -> str:
    """``--dask``: ``tcp://HOST:PORT``, ``tls://HOST:PORT`` or ``HOST:PORT``
    (an IPv6 host in brackets), checked for its form before connecting."""
    from urllib.parse import urlsplit

    shown = short(text)
    full = text if "://" in text else f"tcp://{text}"
    try:
        parts = urlsplit(full)
        port = parts.port
    except ValueError as exc:
        raise InputError(f"--dask: not an address ({exc}), got {shown}") from None
    if parts.scheme not in ("tcp", "tls"):
        raise InputError(f"--dask: the scheme must be tcp:// or tls://, got {shown}")
    if not parts.hostname or port is None or parts.path not in ("", "/") or parts.query:
        raise InputError(f"--dask: expected tcp://HOST:PORT, got {shown}")
    return full


def _connect(client_class: Any, address: str, timeout: float) -> Any:
    """A Dask client for ``address``, or one line saying why not, within
    ``timeout`` (plus 2 s) whatever answers there: a server that is no
    scheduler may never complete the handshake, or send what Dask would
    read as a gigantic message."""
    import threading

    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = client_class(address, timeout=timeout)
        except BaseException as exc:  # noqa: BLE001 - reported below, in one line
            box["error"] = exc

    thread = threading.Thread(target=connect, daemon=True, name="dask-connect")
    thread.start()
    thread.join(timeout + 2.0)
    if thread.is_alive():
        raise InputError(f"--dask: no Dask scheduler answered at {address!r} within "
                         f"{timeout:g} s (is it a scheduler's port? --connect-timeout S)")
    error = box.get("error")
    if isinstance(error, OSError | TimeoutError):
        raise InputError(f"--dask: cannot reach the scheduler at {address!r} within "
                         f"{timeout:g} s ({type(error).__name__}); is it running? "
                         "(--connect-timeout S)")
    if error is not None:
        raise InputError(f"--dask: {address!r} does not answer as a Dask scheduler "
                         f"({type(error).__name__})")
    return box["client"]


def _dask(payloads: list[dict[str, Any]], address: Any, connect_timeout: float = 10.0
          ) -> Iterable[dict[str, Any]]:
    try:
        from distributed import Client, as_completed
    except ImportError:  # pragma: no cover
        raise InputError("--dask needs dask.distributed: pip install 'earlybird[dask]'"
                         ) from None
    if not payloads:
        return
    if isinstance(address, str):
        client = _connect(Client, address, connect_timeout)
    else:
        client = address
    try:
        futures = client.map(run_task, payloads, pure=False)
        for future in as_completed(futures):
            yield future.result()
    finally:
        if isinstance(address, str):
            client.close()

