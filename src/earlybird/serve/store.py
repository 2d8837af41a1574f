"""The web planner's store: scenarios and planning jobs in one SQLite file.

Everything a restart must keep lives here (``DIR/earlybird.sqlite``): each
scenario as submitted and normalised, each job's inputs (method, time limit,
seed, the events of a replan), its status, live progress and, once done, its
plan and the checker's verdict. The web server and the planning workers are
different processes; each opens its own connection per operation (WAL mode,
a busy timeout), so none blocks the others for long.

Ids are made here (random hex), never taken from a request, and a request's
id is only ever compared with them: nothing from a request names a file.
"""

from __future__ import annotations

import enum
import json
import os
import re
import secrets
import sqlite3
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


class JobStatus(enum.StrEnum):
    """A job's life: queued -> running -> done | failed | cancelled; a job that
    was queued or running when the server stopped is ``interrupted`` (it can be
    restarted). The values are what the API and the store say."""

    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"
    CANCELLED = "cancelled"
    INTERRUPTED = "interrupted"

    @property
    def over(self) -> bool:
        """Whether the job has ended (it will not change without a restart)."""
        return self not in (JobStatus.QUEUED, JobStatus.RUNNING)


STATUSES = tuple(status.value for status in JobStatus)

ID = re.compile(r"^[0-9a-f]{16}$")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS scenarios (
    id TEXT PRIMARY KEY,
    created REAL NOT NULL,
    name TEXT NOT NULL,
    body TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    created REAL NOT NULL,
    scenario_id TEXT NOT NULL REFERENCES scenarios(id),
    kind TEXT NOT NULL,
    params TEXT NOT NULL,
    parent TEXT,
    events TEXT,
    status TEXT NOT NULL,
    cancel INTEGER NOT NULL DEFAULT 0,
    progress TEXT,
    plan TEXT,
    result_scenario_id TEXT,
    summary TEXT,
    error TEXT,
    started REAL,
    finished REAL
);
"""


SHUTDOWN = 2
"""The ``cancel`` value of a job that the server, stopping, asks to stop
(1: a user's cancel): its best plan so far is kept, status interrupted."""


def new_id() -> str:
    """A new random id: 16 hex digits (64 bits), never a path or markup."""
    return secrets.token_hex(8)


class Store:
    """The SQLite file under the data folder (created with its tables)."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True, mode=0o700)  # plans show where
        self.path = self.folder / "earlybird.sqlite"  # people wait: for this user only
        if not self.path.exists():
            os.close(os.open(self.path, os.O_WRONLY | os.O_CREAT, 0o600))
        with self._db() as db:
            db.execute("PRAGMA journal_mode=WAL")
            db.executescript(_SCHEMA)

    @contextmanager
    def _db(self) -> Iterator[sqlite3.Connection]:
        db = sqlite3.connect(self.path, timeout=30.0)
        db.row_factory = sqlite3.Row
        try:
            with db:  # one transaction
                yield db
        finally:
            db.close()

    # scenarios -----------------------------------------------------------
    def add_scenario(self, body: dict[str, Any]) -> str:
        sid = new_id()
        with self._db() as db:
            db.execute("INSERT INTO scenarios VALUES (?, ?, ?, ?)",
                       (sid, time.time(), str(body.get("name", "")), json.dumps(body)))
        return sid

    def scenario(self, sid: str) -> dict[str, Any] | None:
        if not ID.match(sid):
            return None
        with self._db() as db:
            row = db.execute("SELECT body FROM scenarios WHERE id = ?", (sid,)).fetchone()
        return None if row is None else json.loads(row["body"])

    # jobs ----------------------------------------------------------------
    def add_job(self, scenario_id: str, kind: str, params: dict[str, Any],
                parent: str | None = None, events: dict[str, Any] | None = None) -> str:
        jid = new_id()
        with self._db() as db:
            db.execute("INSERT INTO jobs (id, created, scenario_id, kind, params, parent, events, "
                       "status) VALUES (?, ?, ?, ?, ?, ?, ?, 'queued')",
                       (jid, time.time(), scenario_id, kind, json.dumps(params), parent,
                        None if events is None else json.dumps(events)))
        return jid

    def job(self, jid: str) -> dict[str, Any] | None:
        if not ID.match(jid):
            return None
        with self._db() as db:
            row = db.execute("SELECT * FROM jobs WHERE id = ?", (jid,)).fetchone()
        return None if row is None else _job(row)

    def jobs(self, limit: int = 200) -> list[dict[str, Any]]:
        with self._db() as db:
            rows = db.execute("SELECT id, created, scenario_id, kind, params, parent, status, "
                              "summary, error, started, finished, progress, "
                              "result_scenario_id FROM jobs ORDER BY created DESC LIMIT ?",
                              (limit,)).fetchall()
        return [_job(row) for row in rows]

    def update(self, jid: str, **fields: Any) -> None:
        allowed = {"status", "cancel", "progress", "plan", "summary", "error", "started",
                   "finished", "result_scenario_id"}
        if not fields or not set(fields) <= allowed:
            raise ValueError(f"cannot update {sorted(set(fields) - allowed)}")
        values = [json.dumps(v) if k in ("progress", "plan", "summary") and v is not None
                  else v for k, v in fields.items()]
        with self._db() as db:
            db.execute(f"UPDATE jobs SET {', '.join(f'{k} = ?' for k in fields)} WHERE id = ?",
                       (*values, jid))

    def start(self, jid: str) -> bool:
        """queued -> running, unless it was cancelled meanwhile (then False)."""
        with self._db() as db:
            cur = db.execute("UPDATE jobs SET status = 'running', started = ? WHERE id = ? AND "
                             "status = 'queued' AND cancel = 0", (time.time(), jid))
            if cur.rowcount == 0:
                db.execute("UPDATE jobs SET status = 'cancelled', finished = ? WHERE id = ? "
                           "AND status = 'queued'", (time.time(), jid))
            return cur.rowcount == 1

    def requeue(self, jid: str) -> bool:
        """An interrupted, failed or cancelled job back in the queue."""
        with self._db() as db:
            cur = db.execute("UPDATE jobs SET status = 'queued', cancel = 0, progress = NULL, "
                             "plan = NULL, summary = NULL, error = NULL, started = NULL, "
                             "finished = NULL, result_scenario_id = NULL WHERE id = ? AND "
                             "status IN ('interrupted', 'failed', 'cancelled')", (jid,))
            return cur.rowcount == 1

    def cancel_requested(self, jid: str) -> int:
        """0, 1 (a user's cancel) or :data:`SHUTDOWN`."""
        with self._db() as db:
            row = db.execute("SELECT cancel FROM jobs WHERE id = ?", (jid,)).fetchone()
        return int(row["cancel"]) if row else 0

    def stop_running(self) -> list[str]:
        """The server stops: its queued jobs are interrupted (none starts now),
        its running ones asked to stop and keep their best plans
        (:data:`SHUTDOWN`); returns the running ones' ids."""
        with self._db() as db:
            db.execute("UPDATE jobs SET status = 'interrupted', finished = ? WHERE status = "
                       "'queued'", (time.time(),))
            rows = db.execute("SELECT id FROM jobs WHERE status = 'running'").fetchall()
            db.execute("UPDATE jobs SET cancel = ? WHERE status = 'running'", (SHUTDOWN,))
        return [row["id"] for row in rows]

    def interrupt_unfinished(self) -> int:
        """At start: jobs left queued or running by the last server are interrupted."""
        with self._db() as db:
            cur = db.execute("UPDATE jobs SET status = 'interrupted', finished = ? WHERE status "
                             "IN ('queued', 'running')", (time.time(),))
            return cur.rowcount


def _job(row: sqlite3.Row) -> dict[str, Any]:
    out = dict(row)
    for key in ("params", "progress", "plan", "summary", "events"):
        if key in out and out[key] is not None:
            out[key] = json.loads(out[key])
    if "cancel" in out:
        out["cancel"] = bool(out["cancel"])
    return out
