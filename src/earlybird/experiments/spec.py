"""Experiment definitions: JSON files shipped in ``definitions/``.

An experiment names a scenario preset and its parameters, optionally one
parameter varied over values (``vary``), a number of seeds, the algorithms
(solver method, weights, options) and how its figure is drawn (``plot``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from earlybird.errors import InputError

BASELINE = "pyvrp-rounds"
"""Pseudo-algorithm: ``shared/peers/pyvrp_rounds.py`` when asked for."""


@dataclass(frozen=True)
class Task:
    """One run: a scenario (preset, params, seed) and one algorithm."""

    experiment: str
    preset: str
    params: dict[str, Any]
    seed: int
    algorithm: dict[str, Any]

    @property
    def key(self) -> str:
        """Stable identity for resuming: same task, same key."""
        text = json.dumps([self.experiment, self.preset, self.params, self.seed,
                           self.algorithm], sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:24]


@dataclass(frozen=True)
class Experiment:
    """One of the paper's experiments (Sec. V-D, Figs. 1-12): a preset, the
    parameter swept and its values, the algorithms and the seeds.
    """

    name: str
    title: str
    preset: str
    params: dict[str, Any]
    seeds: int
    algorithms: list[dict[str, Any]]
    plot: dict[str, Any]
    vary: dict[str, list[Any]] = field(default_factory=dict)

    def points(self) -> list[dict[str, Any]]:
        """Scenario parameters of every point of the figure."""
        if not self.vary:
            return [dict(self.params)]
        (key, values), = self.vary.items()
        return [{**self.params, key: value} for value in values]

    def small(self) -> Experiment:
        """A quick version for tests and smoke runs: two points of at most 30
        targets, 2 seeds, time limits of 5 s."""
        from dataclasses import replace

        params = dict(self.params)
        params["targets"] = min(int(params.get("targets", 30)), 30)
        vary = {k: [15, 30] if k == "targets" else list(v)[:2] for k, v in self.vary.items()}
        algorithms = [dict(a, time_limit=min(float(a["time_limit"]), 5.0))
                      if "time_limit" in a else dict(a) for a in self.algorithms]
        return replace(self, name=f"{self.name}-small", params=params, vary=vary,
                       seeds=min(self.seeds, 2), algorithms=algorithms)

    def tasks(self, seeds: int | None = None, with_baseline: bool = False) -> list[Task]:
        algorithms = list(self.algorithms)
        if with_baseline:
            algorithms.append({"name": BASELINE, "method": BASELINE, "time_per_round": 1.0})
        return [Task(self.name, self.preset, point, seed, algorithm)
                for point in self.points()
                for seed in range(1, (seeds or self.seeds) + 1)
                for algorithm in algorithms]


def _definitions() -> dict[str, Any]:
    folder = resources.files("earlybird.experiments") / "definitions"
    out = {}
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".json"):
            out[entry.name.removesuffix(".json")] = entry
    return out


def list_experiments() -> list[Experiment]:
    """Shipped experiments in figure order."""
    def figure_order(name: str) -> tuple[int, str]:
        digits = "".join(c if c.isdigit() else " " for c in name).split()
        return (int(digits[0]) if digits else 0, name)

    return [load_experiment(name) for name in sorted(_definitions(), key=figure_order)]


def load_experiment(name: str) -> Experiment:
    """A shipped experiment by name, or a definition file by path."""
    definitions = _definitions()
    from earlybird.io.inputs import load_json

    if name in definitions:
        data = json.loads(definitions[name].read_text())
        source = f"definitions/{name}.json"
    elif Path(name).is_file():
        data = load_json(name)
        source = name
    else:
        raise InputError(f"experiment: unknown experiment {name!r} "
                         f"(known: {', '.join(definitions)})")
    try:
        exp = Experiment(name=data["name"], title=data["title"], preset=data["preset"],
                         params=data.get("params", {}), seeds=int(data["seeds"]),
                         algorithms=data["algorithms"], plot=data["plot"],
                         vary=data.get("vary", {}))
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{source}: bad experiment definition ({exc})") from None
    if len(exp.vary) > 1:
        raise InputError(f"{source}: vary: one parameter at most, got {list(exp.vary)}")
    return exp
