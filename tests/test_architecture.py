"""The layout as docs/architecture.md draws it: the public names, and no
import cycle between the subpackages (module-level imports; a lazy import
inside a function may reach up, to keep start-up cheap)."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import earlybird

SRC = Path(earlybird.__file__).parent

LAYERS = {  # each unit may import the units of lower layers only (at module level)
    "errors": 0, "validate": 0, "colours": 0, "stopping": 0,
    "model": 1, "engines": 1,
    "tours": 2, "io": 2,
    "bounds": 3, "report": 3, "plotting": 3,
    "solvers": 4, "check": 4,
    "operations": 5, "experiments": 5,
    "serve": 6, "cli": 6, "_warm": 6, "__init__": 7,
}


def _unit(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "earlybird" and len(parts) > 1 else None


def _module_level_imports() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = defaultdict(set)
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC.parent).with_suffix("")
        me = _unit(".".join(rel.parts).removesuffix(".__init__")) or "__init__"
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
                if node.module == "earlybird":
                    names += [f"earlybird.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                unit = _unit(name)
                if unit and unit != me and unit in LAYERS:
                    edges[me].add(unit)
    return edges


def test_every_unit_has_a_layer():
    units = {p.stem if p.is_file() else p.name for p in SRC.iterdir()
             if (p.suffix == ".py" or (p / "__init__.py").exists())}
    assert units <= set(LAYERS), sorted(units - set(LAYERS))


def test_module_level_imports_only_go_down_the_layers():
    wrong = [(a, b) for a, targets in _module_level_imports().items() for b in targets
             if LAYERS[b] >= LAYERS[a]]
    assert wrong == [], wrong


def test_the_public_names_are_where_they_were():
    from earlybird import (  # noqa: F401 - importable from the top, as documented
        SOLVERS,
        CheckReport,
        Drone,
        EnergyModel,
        InputError,
        LinearEnergy,
        Metrics,
        Plan,
        Result,
        Scenario,
        Status,
        Target,
        check_plan,
        compute_metrics,
        solve,
    )
    from earlybird.bounds import all_tours_bound, best_bound, route_bound, tour_lp_bound
    from earlybird.bounds.all_tours import all_tours_bound as direct
    from earlybird.model import Scenario as ModelScenario

    assert all_tours_bound is direct and ModelScenario is Scenario
    assert callable(best_bound) and callable(route_bound) and callable(tour_lp_bound)
    assert set(earlybird.__all__) >= {"solve", "Scenario", "check_plan", "SOLVERS"}


def test_best_bound_is_valid_and_the_lowest_of_its_runs():
    from earlybird.bounds import best_bound
    from earlybird.model.generate import generate_scenario
    from earlybird.solvers import solve

    s = generate_scenario("fig1", seed=2, targets=20, rounds=3)
    plan = solve(s, "ils", seed=1).plan
    found = best_bound(s, plan, time_limit=20.0)
    assert {"all_tours_bound", "route_bound"} <= set(found.bounds)
    assert found.value == min(found.bounds.values())
    assert found.value >= plan.metrics.weighted_coverage - 1e-6
    assert found.runs["route_bound"]["iterations"] >= 1 and found.lines
