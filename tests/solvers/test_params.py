"""Solver parameters are validated in one place, for the API and the CLI alike."""

import dataclasses

import pytest

from earlybird.cli import main
from earlybird.solvers import SOLVERS, solve
from earlybird.solvers.params import PARAMS, IlsParams, kernel_seed, restart_seed, solver_params
from tests.conftest import random_scenario


def test_every_registered_solver_has_a_parameter_class():
    assert set(PARAMS) == set(SOLVERS)
    for cls in PARAMS.values():
        assert dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen
        cls()  # the defaults are valid


@pytest.mark.parametrize("method, params, needle", [
    ("ils", {"iterations": -1}, "iterations: must be an integer >= 0, got -1"),
    ("ils", {"restarts": 0}, "restarts: must be an integer >= 1, got 0"),
    ("ils", {"energy_price": float("nan")}, "energy_price: must be a number >= 0"),
    ("gap", {"order": "bogus"}, "order: must be one of 2opt"),
    ("opt", {"gap": 1.5}, "gap: must be in [0, 1), got 1.5"),
    ("tctpa", {"tour": "spiral"}, "tour: must be christofides or double"),
    ("gap", {"iterations": 5}, "gap: unknown parameter(s) iterations"),
])
def test_the_api_refuses_bad_parameters(method, params, needle):
    s = random_scenario(0, targets=6)
    with pytest.raises(ValueError) as info:
        solve(s, method, **params)
    assert needle in str(info.value)


def test_a_bad_time_limit_is_refused_by_the_api():
    with pytest.raises(ValueError, match=r"time_limit: must be a number of seconds in \(0, "):
        solve(random_scenario(0, targets=6), "gap", time_limit=-1)


def test_cli_flags_are_the_parameter_fields(tmp_path, capsys):
    scn = tmp_path / "s.json"
    main(["generate", "--preset", "fig1", "--targets", "10", "-o", str(scn)])
    assert main(["plan", str(scn), "--iterations", "-1", "-o", str(tmp_path / "p")]) == 2
    assert "--iterations: must be an integer >= 0, got -1" in capsys.readouterr().err
    assert main(["plan", str(scn), "-a", "gap", "--restarts", "2", "-o",
                 str(tmp_path / "p")]) == 2
    assert "--restarts: applies to -a ils only, got -a gap" in capsys.readouterr().err
    flagged = {f.metadata["flag"] for cls in PARAMS.values() for f in dataclasses.fields(cls)
               if "flag" in f.metadata}
    from earlybird.cli import _parser

    plan = next(a for a in _parser()._subparsers._group_actions[0].choices["plan"]._actions
                if "--tsp" in a.option_strings).container
    assert flagged <= {o for a in plan._actions for o in a.option_strings}


def test_solver_params_reads_keywords_into_the_class():
    p = solver_params("ils", iterations=10, restarts=2)
    assert isinstance(p, IlsParams) and (p.iterations, p.restarts) == (10, 2)


def test_restarts_of_different_seeds_draw_different_streams():
    # each kernel call of a restart reseeds with the restart's seed plus the
    # iteration it starts at (a multiple of 256, below 100,000 in a
    # portfolio's restart): two restarts replay each other's draws when their
    # seeds differ by such a number. Were a restart's seed (seed + restart) * c,
    # restart 1 of seed 0 would be restart 0 of seed 1.
    seeds = [restart_seed(seed, r) % 2**32 for seed in range(20) for r in range(40)]
    assert len(set(seeds)) == len(seeds)
    for i, a in enumerate(seeds):
        for b in seeds[i + 1:]:
            d = abs(a - b)
            assert d % 256 or d >= 100_000, (a, b)
    big = 2**63 - 1
    assert restart_seed(big, 0) == kernel_seed(big) * 1_000_003  # (a search without restarts)
    assert all(0 <= restart_seed(big, r) < 2**32 for r in range(1, 40))


def test_default_workers_are_the_cores_or_a_servers_share(monkeypatch):
    import os

    from earlybird.solvers import params

    cores = len(os.sched_getaffinity(0))
    assert params.resolve_workers(None) == max(1, min(params.MAX_DEFAULT_WORKERS, cores))
    assert params.resolve_workers(3) == 3
    monkeypatch.setattr(params, "DEFAULT_WORKERS", 1)  # (a web planner's process)
    assert params.resolve_workers(None) == 1
