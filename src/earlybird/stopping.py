"""When a solver must stop: its time limit, or the user's Ctrl-C.

Every solver makes one :class:`Budget` from its ``time_limit`` when it
starts and asks it, between units of work, whether to go on: the budget
covers the whole run, building included (visiting orders, candidates,
models), not only the search.

Ctrl-C. By default Python raises ``KeyboardInterrupt`` wherever the
program is, which may be inside a compiled kernel or a C++ solver that only
notices much later. Inside :func:`graceful_interrupt` (the command line
uses it around planning) the first SIGINT only sets a flag that every
budget reads, so a solver stops at its next check, within a fraction of a
second, and returns the best plan it has with status INTERRUPTED; a second
SIGINT raises ``KeyboardInterrupt`` as usual, for a user who will not wait.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from earlybird.status import Status

_INTERRUPTED = threading.Event()
_PROGRESS: list[Callable[[float], None]] = []
_OFFSET: list[float] = []
_DEADLINES: list[tuple[float, float]] = []  # (start, deadline) of each preparing block
_SPANS: list[tuple[float, float]] = []  # the share of the preparation a part is


class Stopped(Exception):  # noqa: N818 - what happened, not an error of the input
    """A phase that cannot give a partial result (building leg lengths or leg
    energies) was stopped by Ctrl-C or by the time limit of
    :func:`deadline`: ``what`` it was doing, ``done`` the share of it done."""

    def __init__(self, what: str, done: float = 0.0) -> None:
        super().__init__(what)
        self.what, self.done = what, done
        self.by_user = interrupted()  # (the flag is cleared when its block ends)


@contextmanager
def preparing(time_limit: float | None) -> Iterator[None]:
    """Within the block, :func:`check_stop` raises :class:`Stopped` on Ctrl-C
    or once ``time_limit`` seconds from now have passed (None: Ctrl-C only).
    Outside any such block it does nothing: a solver that already has a plan
    keeps it whatever a lazy computation asks later."""
    now = time.perf_counter()
    _DEADLINES.append((now, math.inf if time_limit is None else now + time_limit))
    try:
        yield
    finally:
        _DEADLINES.pop()


@contextmanager
def part(lo: float, hi: float) -> Iterator[None]:
    """Within the block, :func:`check_stop`'s ``done`` is of a part that makes
    the share [lo, hi] of the preparation."""
    _SPANS.append((lo, hi))
    try:
        yield
    finally:
        _SPANS.pop()


def check_stop(what: str, done: float = 0.0) -> None:
    """Inside :func:`preparing`: raise :class:`Stopped` when the user pressed
    Ctrl-C or the time is up. Long phases with nothing to return midway
    (leg lengths around zones, leg energies in wind) call it between pieces
    of their work, ``done`` the share of it done. A phase past its time that
    would end within half of it again (by its pace so far) is let finish: a
    plan a little late beats none."""
    if not _DEADLINES:
        return
    for lo, hi in reversed(_SPANS):  # a part's progress as the whole preparation's
        done = lo + (hi - lo) * done
    if interrupted():
        raise Stopped(what, done)
    start, deadline = _DEADLINES[-1]
    now = time.perf_counter()
    if now < deadline:
        return
    if done > 0.05 and (now - start) * (1 - done) / done <= 0.5 * (deadline - start):
        return
    raise Stopped(what, done)


def interrupted() -> bool:
    """Whether the user asked to stop (first Ctrl-C inside :func:`graceful_interrupt`)."""
    return _INTERRUPTED.is_set()


def report_progress(objective: float) -> None:
    """A solver's incumbent objective so far, for whoever listens
    (:func:`progress_listener`); nothing happens when nobody does."""
    if _PROGRESS:
        value = float(objective) + sum(_OFFSET)
        for listener in _PROGRESS:
            listener(value)


@contextmanager
def progress_offset(value: float) -> Iterator[None]:
    """Within the block, reports count ``value`` more: a solver planning the
    rounds still to fly reports W(N) of the whole mission, the flown rounds'
    share included."""
    _OFFSET.append(float(value))
    try:
        yield
    finally:
        _OFFSET.pop()


@contextmanager
def progress_listener(callback: Callable[[float], None]) -> Iterator[None]:
    """Within the block, ``callback(objective)`` hears each incumbent that a
    solver reports (``ils`` after every 256 iterations; the web planner's
    live progress). The callback must be quick and must not raise."""
    _PROGRESS.append(callback)
    try:
        yield
    finally:
        _PROGRESS.remove(callback)


@contextmanager
def graceful_interrupt() -> Iterator[None]:
    """Within the block, the first SIGINT asks solvers to stop; the second raises.

    Only the main thread can install signal handlers; elsewhere the block
    changes nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        if _INTERRUPTED.is_set():
            raise KeyboardInterrupt
        _INTERRUPTED.set()

    previous = signal.signal(signal.SIGINT, handler)
    _INTERRUPTED.clear()
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _INTERRUPTED.clear()


class Budget:
    """A solver's time limit (from its start) and the Ctrl-C flag, in one question.

    Parameters
    ----------
    time_limit
        Seconds from now, or None for no limit.
    """

    def __init__(self, time_limit: float | None = None) -> None:
        self.start = time.perf_counter()
        self.deadline = None if time_limit is None else self.start + float(time_limit)

    def expired(self) -> bool:
        """Whether the time limit has passed."""
        return self.deadline is not None and time.perf_counter() >= self.deadline

    def exhausted(self) -> bool:
        """Whether to stop now: time is up or the user asked to stop."""
        return interrupted() or self.expired()

    def left(self) -> float | None:
        """Seconds left (>= 0), None without a limit."""
        if self.deadline is None:
            return None
        return max(0.0, self.deadline - time.perf_counter())

    def share(self, fraction: float) -> Budget:
        """A budget for one phase: ``fraction`` of the time left (Ctrl-C still counts)."""
        part = Budget()
        part.start = self.start
        left = self.left()
        part.deadline = None if left is None else time.perf_counter() + fraction * left
        return part

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def elapsed_share(self) -> float:
        """The share of the time limit gone, in [0, 1] (0 without a limit)."""
        if self.deadline is None or self.deadline <= self.start:
            return 0.0
        return min(1.0, self.elapsed() / (self.deadline - self.start))

    def stop_status(self) -> Status:
        """The status of a run this budget stopped: INTERRUPTED or TIME_LIMIT."""
        return Status.INTERRUPTED if interrupted() else Status.TIME_LIMIT


UNLIMITED = Budget()
"""A budget that never expires (Ctrl-C still counts)."""
