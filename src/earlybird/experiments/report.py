"""Figures (PNG, error bars of one standard deviation) and CSV from the store."""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from earlybird.experiments.spec import Experiment
from earlybird.experiments.store import ResultStore
from earlybird.io.files import atomic_path, safe_names

METRICS = ["weighted_coverage", "total_coverage", "accumulative_coverage", "avg_delay_rounds",
           "avg_delay_s", "completion_round", "energy_total", "flight_time_s"]


def _value(row: dict[str, Any], metric: str) -> float:
    if metric == "runtime_total":
        return float(row["runtime_s"])
    return float(row["metrics"][metric])


def write_csv(experiment: Experiment, rows: list[dict[str, Any]], path: Path) -> None:
    """Write ``rows`` of ``experiment`` (the store's) to ``path`` as CSV, one row per
    run: its parameters, seed, status, runtime and metrics (atomic: a reader
    never sees half a file).
    """
    keys = sorted({k for r in rows for k in r["params"]})
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["experiment", "algorithm", *keys, "seed", "status", "runtime_s",
                         *METRICS, "new_per_round"])
        for r in rows:
            m = r["metrics"]
            writer.writerow([experiment.name, r["algorithm"], *[r["params"].get(k) for k in keys],
                             r["seed"], r["status"], f"{r['runtime_s']:.4f}",
                             *[m[k] for k in METRICS], " ".join(map(str, m["new_per_round"]))])


def report_experiment(experiment: Experiment, store: ResultStore, out_dir: str | Path
                      ) -> list[Path]:
    """Draw the experiment's figure and write its CSV; returns the files written."""
    from earlybird.plotting._figure import new_figure, save_figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = [r for r in store.rows(experiment.name) if r["ok"]]
    if not rows:
        raise ValueError(f"experiment {experiment.name!r}: no finished runs in {store.path}")
    stem = safe_names([experiment.name])[experiment.name]  # a definition file names it
    if experiment.plot["kind"] == "simulation":
        return _simulation(experiment, rows, out / f"{stem}.png", out / f"{stem}.json")
    csv_path = out / f"{stem}.csv"
    write_csv(experiment, rows, csv_path)
    png = out / f"{stem}.png"
    kind = experiment.plot["kind"]
    vary_key = next(iter(experiment.vary), None)
    algorithms = [a["name"] for a in experiment.algorithms if any(
        r["algorithm"] == a["name"] for r in rows)] + sorted(
        {r["algorithm"] for r in rows} - {a["name"] for a in experiment.algorithms})
    if kind == "flights":
        fig = _flights(experiment, rows, algorithms)
    elif kind == "coverage_per_round":
        fig = _coverage(experiment, rows, algorithms, vary_key)
    elif kind == "quartile_rounds":
        fig = _quartiles(rows, algorithms, vary_key)
    else:
        fig = new_figure(figsize=(7, 4.5))
        ax = fig.subplots()
        by = defaultdict(list)
        for r in rows:
            by[(r["algorithm"], r["params"].get(vary_key))].append(_value(r, experiment.plot[
                "metric"]))
        xs = sorted({k[1] for k in by})
        for name in algorithms:
            mean = [np.mean(by[(name, x)]) for x in xs if by[(name, x)]]
            std = [np.std(by[(name, x)]) for x in xs if by[(name, x)]]
            ax.errorbar([x for x in xs if by[(name, x)]], mean, yerr=std, marker="o",
                        capsize=3, label=name)
        ax.set_xlabel(vary_key or "")
        ax.set_ylabel(experiment.plot.get("label", experiment.plot["metric"]))
        if experiment.plot.get("log"):
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(experiment.title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, png)
    return [png, csv_path]


def _simulation(experiment: Experiment, rows: list[dict[str, Any]], png: Path, summary: Path
                ) -> list[Path]:
    """Simulated missions: the summary per policy (JSON) and the comparison figure."""
    import json

    from earlybird.io.files import atomic_write
    from earlybird.operations.simulate import Outcome, save_simulation_figure, summarise

    outcomes = [Outcome(**{**r["metrics"], "policy": r["algorithm"]}) for r in rows]
    stats = summarise(outcomes)
    atomic_write(summary, json.dumps(stats, indent=1) + "\n")
    save_simulation_figure(stats, png, experiment.title)
    return [png, summary]


def _coverage(experiment: Experiment, rows: list[dict[str, Any]], algorithms: list[str],
              vary_key: str | None) -> Any:
    from earlybird.plotting._figure import new_figure

    points = sorted({r["params"].get(vary_key) for r in rows}, key=lambda v: (v is None, v))
    fig = new_figure(figsize=(4.2 * len(points), 3.8))
    axes = fig.subplots(1, len(points), squeeze=False)
    for ax, point in zip(axes[0], points, strict=True):
        for name in algorithms:
            curves = []
            for r in rows:
                if r["algorithm"] != name or r["params"].get(vary_key) != point:
                    continue
                n_targets = r["params"].get("targets") or sum(r["metrics"]["new_per_round"])
                new = np.zeros(20)
                per_round = r["metrics"]["new_per_round"][:20]
                new[: len(per_round)] = per_round
                curves.append(100 * np.cumsum(new) / n_targets)
            if curves:
                c = np.array(curves)
                ax.errorbar(np.arange(1, 21), c.mean(axis=0), yerr=c.std(axis=0), marker=".",
                            capsize=2, label=name)
        ax.set_title(f"{vary_key} = {point}" if vary_key else experiment.preset, fontsize=9)
        ax.set_xlabel("round")
        ax.set_ylabel("targets inspected (%)")
        ax.set_ylim(0, 102)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    return fig


def _quartiles(rows: list[dict[str, Any]], algorithms: list[str], vary_key: str | None) -> Any:
    from earlybird.plotting._figure import new_figure

    fig = new_figure(figsize=(15, 3.8))
    axes = fig.subplots(1, 4)
    for q, ax in zip((0.25, 0.5, 0.75, 1.0), axes, strict=True):
        for name in algorithms:
            by = defaultdict(list)
            for r in rows:
                if r["algorithm"] != name:
                    continue
                n_targets = r["params"]["targets"]
                cum = np.cumsum(r["metrics"]["new_per_round"])
                reached = np.flatnonzero(cum >= q * n_targets - 1e-9)
                by[r["params"].get(vary_key)].append(reached[0] + 1 if len(reached) else np.nan)
            xs = sorted(by)
            ax.errorbar(xs, [np.nanmean(by[x]) for x in xs], yerr=[np.nanstd(by[x]) for x in xs],
                        marker="o", capsize=3, label=name)
        ax.set_title(f"{int(q * 100)} % of the targets", fontsize=9)
        ax.set_xlabel(vary_key or "")
        ax.set_ylabel("round reached")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    return fig


def _flights(experiment: Experiment, rows: list[dict[str, Any]], algorithms: list[str]) -> Any:
    from earlybird.io.formats import plan_from_dict
    from earlybird.model.generate import generate_scenario
    from earlybird.plotting._figure import new_figure

    fig = new_figure(figsize=(6 * len(algorithms), 6))
    axes = fig.subplots(1, len(algorithms), squeeze=False)
    from earlybird.plotting import plot_flights

    for ax, name in zip(axes[0], algorithms, strict=True):
        row = min((r for r in rows if r["algorithm"] == name), key=lambda r: r["seed"])
        scenario = generate_scenario(row["preset"], seed=row["seed"], **row["params"])
        plot_flights(scenario, plan_from_dict(row["plan"], scenario), ax=ax)
        ax.set_title(f"{name}: {row['metrics']['new_per_round']}", fontsize=9)
    return fig
