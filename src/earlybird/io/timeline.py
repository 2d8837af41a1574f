"""The timeline as CSV: one row per take-off, inspection and landing."""

from __future__ import annotations

import csv
import os

from earlybird.io.files import atomic_path
from earlybird.model.plan import Plan
from earlybird.model.scenario import Scenario
from earlybird.model.timeline import flight_times


def csv_cell(text: str) -> str:
    """An id as a CSV cell that a spreadsheet shows as text: a leading ``=``,
    ``+``, ``-``, ``@``, tab or carriage return would make it a formula
    (CSV injection), so such a cell gets a leading ``'``."""
    return f"'{text}" if text[:1] in ("=", "+", "-", "@", "\t", "\r") else text


def write_timeline_csv(scenario: Scenario, plan: Plan, path: str | os.PathLike[str]) -> None:
    """One row per event: take-off, each inspection, landing (written atomically)."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["drone", "round", "event", "target", "time_s"])
        for f in flight_times(scenario, plan):
            drone = csv_cell(scenario.drones[f.drone].id)
            writer.writerow([drone, f.round, "takeoff", "", f"{f.takeoff_s:.1f}"])
            for t, when in zip(f.targets, f.arrival_s, strict=True):
                writer.writerow([drone, f.round, "inspect", csv_cell(scenario.targets[t].id),
                                 f"{when:.1f}"])
            writer.writerow([drone, f.round, "landing", "", f"{f.landing_s:.1f}"])
