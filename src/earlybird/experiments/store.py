"""SQLite results store: every finished run is written at once.

A crash, a killed worker or Ctrl-C loses nothing already written; running
the same experiment again skips what is done. Failed runs are kept with
their error and are retried on request.
"""

from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path
from typing import Any

from earlybird.errors import InputError

SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    key TEXT PRIMARY KEY,
    experiment TEXT NOT NULL,
    algorithm TEXT NOT NULL,
    algorithm_params TEXT NOT NULL,
    preset TEXT NOT NULL,
    scenario_params TEXT NOT NULL,
    seed INTEGER NOT NULL,
    ok INTEGER NOT NULL,
    status TEXT,
    metrics TEXT,
    runtime_s REAL,
    plan TEXT,
    error TEXT,
    version TEXT NOT NULL,
    finished_at REAL NOT NULL
);
CREATE INDEX IF NOT EXISTS runs_experiment ON runs (experiment);
"""


class ResultStore:
    """Runs of experiments, one row each, in an SQLite file."""

    def __init__(self, path: str | Path, create: bool = True):
        self.path = Path(path)
        if self.path.is_dir():
            raise InputError(f"--store: {path} is a folder; give an SQLite file")
        if not create and not self.path.is_file():
            raise InputError(f"--store: {path}: no such results store (experiment run "
                             "makes it)")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(self.path, timeout=30)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.executescript(SCHEMA)
        except sqlite3.OperationalError as exc:
            raise InputError(f"{path}: cannot open the results store ({exc})") from None
        except sqlite3.DatabaseError as exc:
            raise InputError(f"{path}: not an earlybird results store ({exc})") from None
        except OSError as exc:
            raise InputError(f"{path}: cannot open ({exc.strerror or exc})") from None

    def close(self) -> None:
        self._db.close()

    def done_keys(self, experiment: str, include_failed: bool = True) -> set[str]:
        """Keys already stored (failed ones too unless ``include_failed`` is False)."""
        sql = "SELECT key FROM runs WHERE experiment = ?" + ("" if include_failed else
                                                               " AND ok = 1")
        return {row[0] for row in self._db.execute(sql, (experiment,))}

    def put(self, record: dict[str, Any]) -> None:
        """Store one finished run (committed before returning)."""
        from earlybird import __version__

        self._db.execute(
            "INSERT OR REPLACE INTO runs VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
            (record["key"], record["experiment"], record["algorithm"]["name"],
             json.dumps(record["algorithm"], sort_keys=True), record["preset"],
             json.dumps(record["params"], sort_keys=True), record["seed"],
             int(record["error"] is None), record.get("status"),
             json.dumps(record.get("metrics")), record.get("runtime_s"),
             json.dumps(record["plan"]) if record.get("plan") is not None else None,
             record["error"], __version__, time.time()))
        self._db.commit()

    def rows(self, experiment: str) -> list[dict[str, Any]]:
        cursor = self._db.execute(
            "SELECT key, algorithm, algorithm_params, preset, scenario_params, seed, ok, status,"
            " metrics, runtime_s, plan, error, version FROM runs WHERE experiment = ?"
            " ORDER BY scenario_params, algorithm, seed", (experiment,))
        out = []
        for (key, algorithm, algorithm_params, preset, scenario_params, seed, ok, status,
             metrics, runtime, plan, error, version) in cursor:
            out.append({"key": key, "algorithm": algorithm,
                        "algorithm_params": json.loads(algorithm_params), "preset": preset,
                        "params": json.loads(scenario_params), "seed": seed, "ok": bool(ok),
                        "status": status, "metrics": json.loads(metrics) if metrics else None,
                        "runtime_s": runtime, "plan": json.loads(plan) if plan else None,
                        "error": error, "version": version})
        return out
