"""The experiment harness: definitions, small runs of every figure, store, resume, Dask."""

import json
import sqlite3
import subprocess
import sys
import time

import pytest

from earlybird.cli import main
from earlybird.experiments import ResultStore, list_experiments, load_experiment
from earlybird.experiments.report import report_experiment
from earlybird.experiments.runner import pending_tasks, run_experiment

NAMES = [e.name for e in list_experiments() if not e.name.startswith("faults")]


def test_definitions_carry_the_papers_settings():
    by = {e.name: e for e in list_experiments()}
    assert NAMES[0] == "fig1-3" and NAMES[-1] == "fig12" and len(NAMES) == 10
    assert by["fig1-3"].preset == "fig1"
    assert by["fig4"].params["targets"] == 225 and by["fig4"].seeds == 30
    assert {a["name"] for a in by["fig4"].algorithms} == {"ac-opt", "tc-opt", "ac-gap",
                                                           "tc-gap", "tctpa"}
    assert by["fig5"].vary["targets"][0] == 100 and by["fig5"].vary["targets"][-1] == 650
    assert by["fig12"].preset == "fig12" and by["fig12"].vary["targets"] == [50, 100, 200, 300]
    assert all("time_limit" in a for e in by.values() for a in e.algorithms
               if a["method"] == "opt")
    # the fault studies (tests/operations/test_simulate.py runs one end to end)
    assert by["faults-650"].seeds == 30 and {a["policy"] for a in by["faults-650"].algorithms
                                             } == {"static", "replan"}


@pytest.mark.parametrize("name", NAMES)
def test_small_version_runs_end_to_end_and_reports(tmp_path, name):
    exp = load_experiment(name).small()
    store = ResultStore(tmp_path / "r.sqlite")
    done, failed = run_experiment(exp, store, workers=1)
    assert failed == 0 and done == len(exp.tasks())
    png, csv_path = report_experiment(exp, store, tmp_path / "out")
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert len(csv_path.read_text().splitlines()) == done + 1
    assert pending_tasks(exp, store) == []  # a second run has nothing to do


def test_store_round_trips_plans_exactly(tmp_path):
    exp = load_experiment("fig7").small()
    store = ResultStore(tmp_path / "r.sqlite")
    run_experiment(exp, store, workers=1)
    rows = store.rows(exp.name)
    from earlybird.check import check_plan
    from earlybird.model.generate import generate_scenario

    for row in rows:
        s = generate_scenario(row["preset"], seed=row["seed"], **row["params"])
        report = check_plan(s, row["plan"])
        assert not report.violations and report.metrics.to_dict() == row["metrics"]
        assert row["plan"]["metrics"] == row["metrics"]
    store.close()
    again = ResultStore(tmp_path / "r.sqlite").rows(exp.name)
    assert json.dumps(again, sort_keys=True) == json.dumps(rows, sort_keys=True)


def test_a_killed_run_resumes_without_losing_or_repeating_work(tmp_path):
    db = tmp_path / "r.sqlite"
    definition = tmp_path / "long.json"
    definition.write_text(json.dumps({
        "name": "long", "title": "enough runs to kill midway", "preset": "paper",
        "params": {"targets": 150}, "seeds": 25, "plot": {"kind": "metric",
                                                           "metric": "completion_round"},
        "algorithms": [{"name": "tctpa", "method": "tctpa", "weights": "ac"},
                       {"name": "ac-gap", "method": "gap", "weights": "ac"}]}))
    cmd = [sys.executable, "-m", "earlybird.cli", "experiment", "run", str(definition),
           "--workers", "1", "--store", str(db)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    count = 0
    while time.time() < deadline and count < 3:
        time.sleep(0.05)
        if db.exists():
            try:
                count = sqlite3.connect(db).execute("SELECT COUNT(*) FROM runs").fetchone()[0]
            except sqlite3.OperationalError:
                count = 0
    proc.kill()  # a crash: no clean-up at all
    proc.wait()
    total = len(load_experiment(str(definition)).tasks())
    assert 3 <= count < total
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    stored_before = int(out.split(" already in")[0].split(", ")[-1])
    assert stored_before >= count  # nothing finished was lost
    assert f"{total - stored_before} runs done now, 0 failed" in out  # nor run twice
    rows = sqlite3.connect(db).execute("SELECT COUNT(*), COUNT(DISTINCT key) FROM runs").fetchone()
    assert rows == (total, total)


def test_failed_runs_are_recorded_and_retried_on_request(tmp_path, capsys):
    definition = tmp_path / "broken.json"
    definition.write_text(json.dumps({
        "name": "broken", "title": "a run that fails", "preset": "fig1",
        "params": {"targets": 10}, "seeds": 1, "plot": {"kind": "metric",
                                                          "metric": "avg_delay_rounds"},
        "algorithms": [{"name": "gap", "method": "gap", "weights": "ac"},
                       {"name": "bad", "method": "gap", "weights": "ac", "no_such": 1}]}))
    store = tmp_path / "r.sqlite"
    args = ["experiment", "run", str(definition), "--store", str(store), "--workers", "1"]
    assert main(args) == 1
    rows = ResultStore(store).rows("broken")
    bad = [r for r in rows if not r["ok"]]
    assert len(bad) == 1 and "no_such" in bad[0]["error"]
    assert main(args) == 0  # failures are kept, not rerun by default
    assert "0 to run" in capsys.readouterr().out
    assert main([*args, "--retry-failed"]) == 1
    assert "1 to run" in capsys.readouterr().out


def test_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    exp = load_experiment("fig10").small()
    store = ResultStore(tmp_path / "r.sqlite")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        done, failed = run_experiment(exp, store, dask=cluster.scheduler_address)
    assert (done, failed) == (len(exp.tasks()), 0)
    assert pending_tasks(exp, store) == []


def test_unknown_experiment_is_one_line(capsys):
    assert main(["experiment", "run", "fig99", "--store", "/tmp/none.sqlite"]) == 2
    assert "unknown experiment 'fig99'" in capsys.readouterr().err
