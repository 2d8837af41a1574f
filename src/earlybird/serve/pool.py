"""The web planner's planning processes: one single-process pool per worker
slot (a plan that kills its process fails only its own job), a queue of the
jobs waiting for a free slot, and the parser process heavy scenario requests
are read in. :class:`Workers` owns their lifecycle: started and warmed with
the server, replaced when one dies, and at shutdown given
:data:`SHUTDOWN_GRACE_S` to store their best plans before they are ended.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from earlybird.serve.store import JobStatus, Store

SHUTDOWN_GRACE_S = 10.0
"""A stopping server gives its running jobs this long to store their best
plans (status interrupted) before it ends the workers."""


def _spawned_pool(warm: bool, slots: int = 1) -> tuple[ProcessPoolExecutor, Future[Any] | None]:
    """A pool of one spawned process (and the future of its warm-up), one of
    ``slots``: its plans take that share of the cores (``ils``'s workers)."""
    import multiprocessing
    import os

    from earlybird.serve.worker import init_worker, warm_up
    from earlybird.solvers.params import resolve_workers

    threads = max(1, resolve_workers(None) // max(1, slots))
    pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                               initializer=init_worker, initargs=(os.getpid(), threads))
    return pool, pool.submit(warm_up) if warm else None


class Workers:
    """The planning slots of a server storing in ``store``.

    With ``executor`` (tests, embedding) every job runs there, one at a
    time, and the executor is the caller's to stop; otherwise ``slots``
    spawned processes are made when the server starts (:meth:`open`).
    """

    def __init__(self, store: Store, slots: int, executor: Executor | None = None) -> None:
        self.store = store
        self.own = executor is None
        self.slots = 1 if executor is not None else max(1, slots)
        self.pools: list[Executor] = [executor] * self.slots if executor is not None else []
        self.busy: list[str | None] = [None] * self.slots
        self.closing = False
        self.warm: list[Future[Any]] = []
        self._parser: Executor | None = None
        self._lock = threading.Lock()  # the slots and the queue change under it
        self._queue: deque[str] = deque()  # jobs waiting for a free slot

    def _new_pool(self) -> Executor:
        pool, warm = _spawned_pool(warm=True, slots=self.slots)
        if warm is not None:
            self.warm.append(warm)
        return pool

    def open(self) -> None:
        """Start (and warm, in the background) the server's own processes."""
        self.closing = False
        if self.own:
            self.pools = [self._new_pool() for _ in range(self.slots)]

    def wait_warm(self) -> None:
        """Until every worker has loaded the kernels (a worker that failed to is
        replaced when the first job finds the pool broken)."""
        for future in self.warm:
            try:
                future.result()
            except Exception:  # noqa: BLE001 - a broken pool: the next submit makes a new one
                pass

    def parser(self) -> Executor:
        """The process heavy scenario requests are parsed in (made when first needed)."""
        with self._lock:
            if self._parser is None:
                self._parser, _ = _spawned_pool(warm=False)
            return self._parser

    def forget_parser(self) -> None:
        """The parser process died: the next heavy request gets a new one."""
        with self._lock:
            broken, self._parser = self._parser, None
        if broken is not None:
            broken.shutdown(wait=False, cancel_futures=True)

    def submit(self, jid: str) -> None:
        """Run job ``jid`` on a free slot, or queue it until one is."""
        with self._lock:
            free = [k for k, busy in enumerate(self.busy) if busy is None]
            if not free:
                self._queue.append(jid)
                return
            self._start(free[0], jid)

    def _start(self, slot: int, jid: str) -> None:  # (under the lock)
        from earlybird.serve.worker import run_job

        try:
            future = self.pools[slot].submit(run_job, str(self.store.folder), jid)
        except BrokenProcessPool:  # the worker died idle: a fresh one
            if not self.own:
                raise
            self.pools[slot] = self._new_pool()
            future = self.pools[slot].submit(run_job, str(self.store.folder), jid)
        self.busy[slot] = jid
        future.add_done_callback(lambda f: self._finished(slot, jid, f))

    def _finished(self, slot: int, jid: str, f: Future[Any]) -> None:
        if self.closing:
            return  # the server stops (it marks its jobs interrupted)
        died = f.cancelled() or f.exception() is not None
        if died:
            job = self.store.job(jid)
            if job is not None and job["status"] == JobStatus.QUEUED:  # never started: again
                with self._lock:
                    self._queue.appendleft(jid)
            elif job is not None and not JobStatus(job["status"]).over:
                self.store.update(jid, status=JobStatus.FAILED, error="internal error: the "
                                  "planning worker stopped (out of memory?); restart the job")
        with self._lock:
            self.busy[slot] = None
            if died and self.own:  # that process is gone: only it is replaced
                self.pools[slot] = self._new_pool()
            if self._queue:
                self._start(slot, self._queue.popleft())

    def close(self, grace_s: float = SHUTDOWN_GRACE_S) -> None:
        """Stop: running jobs keep their best plans (``grace_s`` to store
        them), then the server's own processes end."""
        self.closing = True
        if self.own:
            stop_jobs(self.store, grace_s)
            for pool in self.pools:
                stop_pool(pool)
        if self._parser is not None:
            stop_pool(self._parser)
            self._parser = None


def stop_jobs(store: Store, grace_s: float) -> None:
    """Ask the running jobs to stop and wait (at most ``grace_s``) until
    they have stored their best plans."""
    running = store.stop_running()
    ends = time.monotonic() + grace_s
    while running and time.monotonic() < ends:
        running = [j for j in running
                   if (job := store.job(j)) is not None and job["status"] == JobStatus.RUNNING]
        time.sleep(0.1)


def stop_pool(pool: Executor) -> None:
    """Shut the pool and end its processes now (a running plan would hold a
    plain shutdown). Their list is taken first: shutdown forgets it, and idle
    workers of a forgotten pool would outlive the server."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)
