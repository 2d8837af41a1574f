"""The fault simulator: seeded, paired across policies, and replanning pays."""

from __future__ import annotations

import json

import pytest

from earlybird.cli import main
from earlybird.errors import InputError
from earlybird.model.generate import generate_scenario
from earlybird.operations.simulate import Faults, read_faults, simulate_mission, summarise


@pytest.fixture(scope="module")
def scenario():
    return generate_scenario("fig1", seed=2, targets=40, rounds=5)


def test_no_faults_flies_the_plan_and_both_policies_agree(scenario):
    from earlybird.solvers import solve

    planned = solve(scenario, "ils", seed=1, time_limit=None).objective
    static = simulate_mission(scenario, Faults(), "static", seed=1, time_limit=None)
    again = simulate_mission(scenario, Faults(), "replan", seed=1, time_limit=None)
    assert static.weighted_coverage == again.weighted_coverage
    assert static.replans == 0 and again.replans == 0  # nothing happened: nothing to replan
    assert static.crashes == static.aborted == static.lost == 0
    assert static.weighted_coverage <= planned + 1e-9


def test_same_seed_same_mission(scenario):
    faults = Faults(loss_per_flight=0.2, energy_sigma=0.1, inspection_failure=0.2,
                    new_targets_per_hour=20)
    a = simulate_mission(scenario, faults, "replan", seed=3, time_limit=None)
    b = simulate_mission(scenario, faults, "replan", seed=3, time_limit=None)
    assert a.to_dict() == b.to_dict()


def test_replanning_recovers_what_faults_take(scenario):
    faults = Faults(loss_per_flight=0.1, inspection_failure=0.2, new_targets_per_hour=30,
                    new_target_value=2)
    rows = [simulate_mission(scenario, faults, policy, seed=s, time_limit=None)
            for s in (1, 2, 3) for policy in ("static", "replan")]
    stats = summarise(rows)
    assert stats["replan"]["weighted_coverage"]["mean"] > stats["static"]["weighted_coverage"][
        "mean"]
    # both policies met the same reports of new targets (paired draws)
    for s in (1, 2, 3):
        st, rp = [r for r in rows if r.seed == s]
        assert st.targets == rp.targets and st.failed_inspections <= rp.failed_inspections + 40


def test_energy_noise_without_reserve_crashes_and_a_reserve_helps(scenario):
    noisy = [simulate_mission(scenario, Faults(energy_sigma=0.3, reserve=r), "static",
                              seed=s, time_limit=None)
             for s in range(1, 6) for r in (0.0, 0.3)]
    crashes = {r: sum(o.crashes for o in noisy[i::2]) for i, r in enumerate((0.0, 0.3))}
    assert crashes[0.0] > 0
    assert crashes[0.3] < crashes[0.0]


@pytest.mark.parametrize(("text", "message"), [
    ("loss_per_flight = 1.5", r"loss_per_flight: a probability must be in \[0, 1\], got 1.5"),
    ("energy_sigma = -0.1", r"energy_sigma: must be >= 0, got -0.1"),
    ("new_targets_per_hour = -2", r"new_targets_per_hour: must be >= 0, got -2"),
    ("inspection_failure = -0.5", r"inspection_failure: a probability must be in"),
    ("reserve = 1.0", r"reserve: must be in \[0, 1\), got 1.0"),
    ("typo = 1", r"unknown key 'typo'"),
    ("loss_per_flight = [", r"not valid TOML"),
])
def test_bad_faults_files_are_one_line(tmp_path, text, message):
    path = tmp_path / "faults.toml"
    path.write_text(text + "\n")
    with pytest.raises(InputError, match=message) as info:
        read_faults(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_simulate_command_reports_and_draws(tmp_path, capsys):
    from earlybird.io.formats import write_scenario

    s = generate_scenario("fig1", seed=4, targets=25, rounds=4)
    scn, faults = tmp_path / "s.json", tmp_path / "f.toml"
    write_scenario(s, scn)
    faults.write_text("loss_per_flight = 0.1\ninspection_failure = 0.1\n")
    assert main(["simulate", str(scn), "--faults", str(faults), "--seeds", "2",
                 "--time-limit", "0.3", "--plot", str(tmp_path / "sim.png"),
                 "--json", str(tmp_path / "sim.json")]) == 0
    out = capsys.readouterr().out
    assert "static  2 runs" in out and "replan  2 runs" in out
    data = json.loads((tmp_path / "sim.json").read_text())
    assert len(data["runs"]) == 4 and set(data["summary"]) == {"static", "replan"}
    assert (tmp_path / "sim.png").stat().st_size > 10_000
    assert main(["simulate", str(scn), "--faults", str(faults), "--policy", "chaos"]) == 2


@pytest.mark.slow
def test_the_simulation_is_an_experiment(tmp_path):
    from earlybird.experiments import ResultStore, load_experiment
    from earlybird.experiments.report import report_experiment
    from earlybird.experiments.runner import run_experiment

    exp = load_experiment("faults-650").small()
    store = ResultStore(tmp_path / "store.sqlite")
    run_experiment(exp, store, workers=1)
    rows = store.rows(exp.name)
    assert len(rows) == 4 and all(r["ok"] for r in rows)
    files = report_experiment(exp, store, tmp_path / "out")
    summary = json.loads(files[1].read_text())
    assert set(summary) == {"static", "replan"}
    run_experiment(exp, store, workers=1)  # resumed: nothing left to run
    assert len(store.rows(exp.name)) == 4


def test_ctrl_c_summarises_the_seeds_done(tmp_path):
    """SIGINT stops after the current seed: the seeds done are summarised (both
    policies each), none cut short, and the command exits 0."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from earlybird.io.formats import write_scenario

    scn, faults = tmp_path / "s.json", tmp_path / "f.toml"
    write_scenario(generate_scenario("fig1", seed=4, targets=25, rounds=4), scn)
    faults.write_text("loss_per_flight = 0.1\n")
    proc = subprocess.Popen([sys.executable, "-m", "earlybird.cli", "simulate", str(scn),
                             "--faults", str(faults), "--seeds", "500", "--time-limit", "0.2",
                             "--json", str(tmp_path / "sim.json")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    line = ""
    while "seed 1/500 done" not in line and time.monotonic() < deadline:
        line = proc.stderr.readline()
    os.kill(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert "interrupted: the" in err
    runs = json.loads((tmp_path / "sim.json").read_text())["runs"]
    assert 2 <= len(runs) < 1000 and len(runs) % 2 == 0


def test_wind_plans_that_ignore_it_crash_and_an_ensemble_holds():
    from earlybird.operations.simulate import Faults, simulate_mission

    s = generate_scenario("fig1", seed=1, targets=60, drones=3, rounds=4, wind=(5.0, 250.0))
    faults = Faults(wind_error_mps=2.0, gust_mps=2.0)
    runs = {pw: simulate_mission(s, faults, "static", seed=1, plan_wind=pw)
            for pw in ("ignore", "forecast", "ensemble")}
    assert runs["ignore"].crashes > 0  # still-air flights do not come back
    assert runs["ensemble"].crashes == 0 and runs["ensemble"].aborted == 0
    assert runs["ensemble"].weighted_coverage > runs["ignore"].weighted_coverage
    # same seed, same faults: the same mission
    again = simulate_mission(s, faults, "static", seed=1, plan_wind="ensemble")
    assert again.to_dict() == runs["ensemble"].to_dict()
    with pytest.raises(ValueError, match="wind_error_mps: must be >= 0"):
        Faults(wind_error_mps=-1.0)
    with pytest.raises(ValueError, match="plan_wind: must be one of"):
        simulate_mission(s, faults, "static", plan_wind="guess")
