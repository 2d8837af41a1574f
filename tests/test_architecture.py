"""The layout as docs/architecture.md draws it, held by import-linter's
contracts in pyproject.toml: every import counts (a lazy one inside a
function, one under ``try:`` or ``if``), the checker imports nothing of the
solvers', the library nothing of the command line's or the server's."""

from __future__ import annotations

import shutil
import subprocess
import tomllib

import pytest

import earlybird
from tests.conftest import REPO

SRC = REPO / "src" / "earlybird"
CONFIG = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["importlinter"]


def _lint(package_parent, config=REPO / "pyproject.toml") -> subprocess.CompletedProcess:
    """lint-imports on the ``earlybird`` package under ``package_parent``."""
    lint = shutil.which("lint-imports", path=str(REPO / ".venv" / "bin")) or \
        shutil.which("lint-imports")
    if lint is None:
        pytest.fail("lint-imports is missing: it is in requirements-dev.lock (make test)")
    env = {"PYTHONPATH": str(package_parent), "PATH": "/usr/bin:/bin", "NO_COLOR": "1"}
    return subprocess.run([lint, "--no-cache", str(config)], cwd=package_parent, env=env,
                          capture_output=True, text=True, timeout=120)


def test_every_unit_has_a_layer():
    units = {p.stem if p.is_file() else p.name for p in SRC.iterdir()
             if p.suffix == ".py" and p.stem != "__init__" or (p / "__init__.py").exists()}
    (layers,) = [c["layers"] for c in CONFIG["contracts"] if c["id"] == "layers"]
    placed = {u.strip() for layer in layers for u in layer.replace("|", ":").split(":")}
    assert units == placed, (sorted(units - placed), sorted(placed - units))


def test_the_import_contracts_hold():
    result = _lint(REPO / "src")
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"Contracts: {len(CONFIG['contracts'])} kept, 0 broken" in result.stdout


@pytest.mark.parametrize(("module", "line", "contract"), [
    ("model/energy.py", "    from earlybird.solvers import solve", "Each layer"),
    ("check.py", "if True:\n    from earlybird.tours import candidates", "The checker shares"),
    ("io/formats.py", "try:\n    import argparse\nexcept ImportError:\n    pass",
     "The library never"),
])
def test_the_contracts_catch_an_import_the_old_scan_missed(tmp_path, module, line, contract):
    """On a copy of the sources, an import hidden in a function, an ``if`` or a
    ``try:`` breaks its contract."""
    shutil.copytree(SRC, tmp_path / "earlybird", ignore=shutil.ignore_patterns("__pycache__"))
    path = tmp_path / "earlybird" / module
    text = path.read_text()
    if line.startswith("    "):  # inside a function
        line = f"def _sneaky():\n{line}\n"
    path.write_text(text + "\n\n" + line + "\n")
    result = _lint(tmp_path)
    assert result.returncode != 0
    broken = result.stdout.split("Broken contracts")[-1]
    assert contract in broken, result.stdout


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
    from earlybird.bounds.all_tours import all_tours_bound as direct
    from earlybird.model import Scenario as ModelScenario
    from earlybird.model.plan import Status as PlanStatus
    from earlybird.status import Status as LeafStatus

    assert earlybird.bounds.all_tours_bound is direct and ModelScenario is Scenario
    assert Status is PlanStatus is LeafStatus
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
