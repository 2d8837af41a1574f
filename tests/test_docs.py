"""The public API is documented: every public function and class of a public
module has a docstring, and the entry points a user calls first have numpydoc
``Parameters`` sections naming each of their parameters (STYLE.md)."""

from __future__ import annotations

import ast
import importlib
import inspect
import re

import pytest

from tests.conftest import REPO

SRC = REPO / "src" / "earlybird"

ENTRY_POINTS = [
    "earlybird.solvers:solve",
    "earlybird.check:check_plan",
    "earlybird.model.metrics:compute_metrics",
    "earlybird.bounds:best_bound",
    "earlybird.operations.planning:plan_mission",
    "earlybird.operations.replan:replan",
    "earlybird.io.export:export_plan",
    "earlybird.io.formats:read_scenario",
    "earlybird.io.flightlogs:read_log",
    "earlybird.io.geo:scenario_from_geojson",
    "earlybird.model.generate:generate_scenario",
    "earlybird.tours.candidates:candidate_tours",
    "earlybird.experiments.runner:pending_tasks",
]


def _public_modules():
    for path in sorted(SRC.rglob("*.py")):
        parts = path.relative_to(SRC).parts
        if any(p.startswith("_") and p != "__init__.py" for p in parts):
            continue
        yield path


def test_every_public_function_and_class_has_a_docstring():
    missing = []
    for path in _public_modules():
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if (isinstance(node, ast.FunctionDef | ast.ClassDef) and not node.name.startswith("_")
                    and ast.get_docstring(node) is None):
                missing.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name}")
    assert missing == [], missing


@pytest.mark.parametrize("name", ENTRY_POINTS)
def test_entry_points_document_every_parameter(name):
    module, attr = name.split(":")
    func = getattr(importlib.import_module(module), attr)
    doc = inspect.getdoc(func) or ""
    match = re.search(r"^Parameters\n-{10,}\n(.*?)(?:\n\n[A-Z][a-z]+\n-{3,}\n|\Z)", doc,
                      re.S | re.M)
    assert match, f"{name}: no numpydoc Parameters section"
    documented = set()
    for line in match.group(1).splitlines():
        if line and not line.startswith(" "):  # "name", "a, b" or "**params"
            documented |= {n.strip().lstrip("*") for n in line.split(":")[0].split(",")}
    wanted = set(inspect.signature(func).parameters)
    assert wanted <= documented, (name, sorted(wanted - documented))


def test_every_benchmark_script_is_listed_with_its_results():
    """benchmarks/README.md has a row for each ``bench_*.py``, and every
    results file a row names exists (a script added without its row, or a
    row naming a file never recorded, fails here)."""
    readme = (REPO / "benchmarks" / "README.md").read_text()
    scripts = sorted(p.name for p in (REPO / "benchmarks").glob("bench_*.py"))
    assert scripts
    unlisted = [name for name in scripts if f"`{name}" not in readme]
    assert not unlisted, f"not in benchmarks/README.md: {unlisted}"
    named = set(re.findall(r"`results/([\w.-]+)`", readme))
    missing = sorted(n for n in named if not (REPO / "benchmarks" / "results" / n).exists())
    assert not missing, f"named in benchmarks/README.md, not recorded: {missing}"
