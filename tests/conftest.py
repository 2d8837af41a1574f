"""Shared scenario builders for the tests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from earlybird.energy import LinearEnergy
from earlybird.generate import generate_scenario
from earlybird.scenario import Drone, Scenario, Target

REPO = Path(__file__).resolve().parents[1]


def make_scenario(
    targets: list[tuple[float, float]],
    depots: list[tuple[float, float]],
    battery: float | list[float] = 100.0,
    rounds: int = 2,
    weights: str | tuple[float, ...] = "ac",
    hover_s: float = 0.0,
    values: list[float] | None = None,
    speed_mps: float = 1.0,
    recharge_s: float = 0.0,
    energy: LinearEnergy | None = None,
) -> Scenario:
    batteries = battery if isinstance(battery, list) else [battery] * len(depots)
    return Scenario(
        drones=tuple(
            Drone(f"u{k + 1}", (float(x), float(y)), float(b), speed_mps)
            for k, ((x, y), b) in enumerate(zip(depots, batteries, strict=True))
        ),
        targets=tuple(
            Target(f"t{i + 1}", (float(x), float(y)), hover_s,
                   1.0 if values is None else values[i])
            for i, (x, y) in enumerate(targets)
        ),
        rounds=rounds,
        weights=weights,
        energy=energy or LinearEnergy(),
        recharge_s=recharge_s,
        name="test",
    )


def random_scenario(seed: int, targets: int = 12, drones: int = 2, rounds: int = 3,
                    weights: str | tuple[float, ...] = "ac", values: bool = False,
                    heterogeneous: bool = False) -> Scenario:
    """A small random scenario; batteries chosen so that several rounds matter."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 100, size=(targets, 2))
    depots = [(100.0 * (k + 0.5) / drones, -10.0) for k in range(drones)]
    battery = [float(rng.uniform(150, 300)) if heterogeneous else 220.0
               for _ in range(drones)]
    vals = rng.integers(1, 4, size=targets).astype(float).tolist() if values else None
    return make_scenario(
        [tuple(p) for p in xy], depots, battery=battery, rounds=rounds,
        weights=weights, hover_s=2.0, values=vals,
        speed_mps=[2.0, 3.0][0],
    )


@pytest.fixture
def paper_small() -> Scenario:
    return generate_scenario("paper", seed=3, targets=120)


@pytest.fixture
def write_json(tmp_path: Path):
    def write(name: str, data: object) -> Path:
        path = tmp_path / name
        path.write_text(json.dumps(data))
        return path
    return write
