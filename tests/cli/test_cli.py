"""The command line end to end: generate, plan, check, plot, and bad input."""

import json
import os
import stat
import subprocess
import sys
import threading

import pytest

from earlybird.cli import main
from earlybird.io.formats import read_scenario
from tests.conftest import REPO


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("preset", ["paper", "fig1", "fig12"])
def test_generate_plan_check_plot_on_every_preset(tmp_path, capsys, preset):
    scn, plan, png = tmp_path / "s.json", tmp_path / "p.json", tmp_path / "p.png"
    code, out, _ = run(capsys, "generate", "--preset", preset, "--targets", 60,
                       "--seed", 4, "-o", scn)
    assert code == 0 and read_scenario(scn).num_targets == 60
    code, out, _ = run(capsys, "plan", scn, "-a", "gap", "-o", plan, "--plot", png)
    assert code == 0
    assert "new per round" in out and "accumulative cov." in out and "time" in out
    assert "tightest flight" in out and "% of its battery left" in out
    code, out, _ = run(capsys, "check", scn, plan)
    assert code == 0 and ": OK;" in out
    png.unlink()
    code, _, _ = run(capsys, "plot", scn, plan, "-o", png)
    assert code == 0 and png.read_bytes()[:4] == b"\x89PNG"


def test_the_tightest_flight_keeps_the_reserve(tmp_path, capsys):
    import re

    scn = tmp_path / "s.json"
    run(capsys, "generate", "--preset", "fig1", "--targets", 40, "--seed", 3, "-o", scn)
    code, out, _ = run(capsys, "plan", scn, "-a", "gap", "--reserve", 0.2, "-o",
                       tmp_path / "p.json")
    left = float(re.search(r"tightest flight +u\d+ in round \d+: ([0-9.]+) % of its", out)[1])
    assert code == 0 and 20.0 <= left < 40.0


def test_generate_overrides_every_parameter(tmp_path, capsys):
    scn = tmp_path / "s.json"
    run(capsys, "generate", "--preset", "fig1", "--targets", 7, "--drones", 2,
        "--battery", 999, "--rounds", 4, "--speed-mps", 3, "--hover-s", 1.5,
        "--side-m", 50, "--depot-offset-m", 7, "--weights", "tc", "--recharge-s", 60,
        "-o", scn)
    s = read_scenario(scn)
    assert (s.num_targets, s.num_drones, s.rounds, s.weights, s.recharge_s) == (7, 2, 4, "tc", 60)
    assert s.drones[0].battery == 999 and s.drones[0].speed_mps == 3
    assert s.drones[0].depot == (12.5, -7.0) and s.targets[0].hover_s == 1.5
    assert s.target_xy.max() <= 50


def test_same_seed_same_scenario_and_plan(tmp_path, capsys):
    for k in (1, 2):
        run(capsys, "generate", "--targets", 80, "--seed", 9, "-o", tmp_path / f"s{k}.json")
        run(capsys, "plan", tmp_path / f"s{k}.json", "-o", tmp_path / f"p{k}.json")
    assert (tmp_path / "s1.json").read_text() == (tmp_path / "s2.json").read_text()
    tours = [json.loads((tmp_path / f"p{k}.json").read_text())["tours"] for k in (1, 2)]
    assert tours[0] == tours[1]


def test_objective_and_tsp_flags(tmp_path, capsys):
    scn = tmp_path / "s.json"
    run(capsys, "generate", "--preset", "fig1", "--seed", 1, "-o", scn)
    for objective in ("ac", "tc"):
        for tsp in ("2opt", "christofides"):
            out_path = tmp_path / f"{objective}-{tsp}.json"
            code, out, _ = run(capsys, "plan", scn, "-a", "gap", "--objective", objective,
                               "--tsp", tsp, "-o", out_path)
            assert code == 0
            assert json.loads(out_path.read_text())["algorithm"] == f"{objective}-gap"


def test_unreachable_targets_are_counted_by_plan(tmp_path, capsys, write_json):
    scn = write_json("s.json", {
        "format": "earlybird.scenario/1", "rounds": 2,
        "drones": [{"id": "u1", "depot": [0, 0], "battery": 50, "speed_mps": 5}],
        "targets": [{"id": "a", "xy": [10, 0]}, {"id": "far", "xy": [1000, 0]}]})
    code, out, _ = run(capsys, "plan", scn, "-o", tmp_path / "p.json")
    assert code == 0 and "unreachable        1 targets" in out
    assert json.loads((tmp_path / "p.json").read_text())["unreachable"] == ["far"]


def test_check_exits_1_on_a_tampered_plan(tmp_path, capsys):
    scn, plan = tmp_path / "s.json", tmp_path / "p.json"
    run(capsys, "generate", "--preset", "fig1", "-o", scn)
    run(capsys, "plan", scn, "-o", plan)
    data = json.loads(plan.read_text())
    data["metrics"]["accumulative_coverage"] += 1
    plan.write_text(json.dumps(data))
    code, out, _ = run(capsys, "check", scn, plan)
    assert code == 1 and "mismatch: metrics.accumulative_coverage" in out


def test_check_exits_2_on_unknown_ids(tmp_path, capsys, write_json):
    scn = tmp_path / "s.json"
    run(capsys, "generate", "--preset", "fig1", "-o", scn)
    plan = write_json("p.json", {"format": "earlybird.plan/1",
                                 "tours": [{"drone": "zz", "rounds": [["t1"]]}]})
    code, out, _ = run(capsys, "check", scn, plan)
    assert code == 2 and "unknown drone 'zz'" in out


def test_plot_rejects_unknown_target_in_one_line(tmp_path, capsys, write_json):
    scn = tmp_path / "s.json"
    run(capsys, "generate", "--preset", "fig1", "-o", scn)
    plan = write_json("p.json", {"format": "earlybird.plan/1",
                                 "tours": [{"drone": "u1", "rounds": [["nope"]]}]})
    code, _, err = run(capsys, "plot", scn, plan, "-o", tmp_path / "x.png")
    assert code == 2 and err.count("\n") == 1
    assert f"{plan}: tours[0].rounds[0][0]: unknown target 'nope'" in err


def test_bad_scenario_through_the_real_entry_point_has_no_traceback(tmp_path, write_json):
    scn = write_json("bad.json", {
        "format": "earlybird.scenario/1", "rounds": 3,
        "drones": [{"id": "u1", "depot": [0, 0], "battery": -5, "speed_mps": 5}],
        "targets": [{"id": "a", "xy": [10, 0]}]})
    proc = subprocess.run([sys.executable, "-m", "earlybird.cli", "plan", str(scn), "-o",
                           str(tmp_path / "p.json")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == (f"earlybird: error: {scn}: drones[0]: drone 'u1': "
                                   "battery must be > 0, got -5.0")
    assert not (tmp_path / "p.json").exists()


# The program's entry point (earlybird.cli.run) with a canary: an atexit handler, an
# object whose finaliser only runs in the interpreter's teardown, and (with "thread")
# a non-daemon thread still running when the command returns.
RUN_WITH_CANARIES = r"""
import atexit, sys, threading, time
atexit.register(print, "atexit ran", flush=True)
class Canary:
    def __del__(self):
        print("torn down", flush=True)
canary = Canary()
if sys.argv[1] == "thread":
    threading.Thread(target=lambda: (time.sleep(0.5), print("thread done", flush=True))).start()
sys.argv = ["earlybird", *sys.argv[2:]]
from earlybird.cli import run
run()
"""


@pytest.mark.parametrize("thread", [False, True])
def test_the_program_skips_the_teardown_but_not_atexit_or_threads(tmp_path, thread):
    scn = tmp_path / "s.json"
    out = tmp_path / "stdout.txt"  # a file: block-buffered, so a missing flush loses it
    with out.open("w") as stdout:
        proc = subprocess.run([sys.executable, "-c", RUN_WITH_CANARIES,
                               "thread" if thread else "-", "generate", "--preset", "fig1",
                               "--targets", "5", "-o", str(scn)],
                              stdout=stdout, stderr=subprocess.PIPE, text=True)
    text = out.read_text()
    assert proc.returncode == 0 and proc.stderr == ""
    assert f"wrote {scn}" in text and read_scenario(scn).num_targets == 5
    assert "atexit ran" in text
    if thread:  # a thread to join: the usual exit, which waits for it
        assert "thread done" in text and "torn down" in text
    else:
        assert "torn down" not in text


def test_the_program_keeps_the_exit_code_of_bad_input(tmp_path):
    proc = subprocess.run([sys.executable, "-c", RUN_WITH_CANARIES, "-", "plan",
                           str(tmp_path / "none.json"), "-o", str(tmp_path / "p.json")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.strip().endswith("none.json: no such file")
    assert "atexit ran" in proc.stdout


def test_missing_file_is_one_line(capsys, tmp_path):
    code, _, err = run(capsys, "plan", tmp_path / "none.json", "-o", tmp_path / "p.json")
    assert code == 2 and err.strip().endswith("none.json: no such file")


def test_plan_opt_with_bounds_and_the_bound_command(tmp_path, capsys):
    scn, plan = tmp_path / "s.json", tmp_path / "p.json"
    run(capsys, "generate", "--preset", "fig1", "--targets", 30, "--battery", 900,
        "--seed", 2, "-o", scn)
    code, out, _ = run(capsys, "plan", scn, "-a", "opt", "--time-limit", 30, "--bounds",
                       "-o", plan)
    assert code == 0 and "status             optimal" in out
    assert "bound over these candidates" in out and "bound over all tours" in out
    data = json.loads(plan.read_text())
    assert data["status"] == "optimal" and data["algorithm"] == "ac-opt"
    assert data["bound"] >= data["metrics"]["weighted_coverage"]
    assert data["all_tours_bound"] >= data["candidate_lp_bound"] - 1e-6
    code, out, _ = run(capsys, "check", scn, plan)
    assert code == 0
    code, out, _ = run(capsys, "bound", scn, plan, "--candidates")
    # candidates, all tours, route bound, and the best of the valid ones
    assert code == 0 and out.count("certified gap") == 4
    code, out, _ = run(capsys, "bound", scn, plan, "--candidates", "--no-routes")
    assert code == 0 and out.count("certified gap") == 3 and "LP over flights" not in out


def test_gap_flag_is_for_opt_only(tmp_path, capsys):
    scn = tmp_path / "s.json"
    run(capsys, "generate", "--preset", "fig1", "-o", scn)
    code, _, err = run(capsys, "plan", scn, "-a", "gap", "--gap", 0.1, "-o", tmp_path / "p")
    assert code == 2 and "--gap: applies to -a opt only" in err
    with pytest.raises(SystemExit) as exc:  # a usage error, as argparse says them
        run(capsys, "plan", scn, "-a", "opt", "--time-limit", -1, "-o", tmp_path / "p")
    assert exc.value.code == 2
    assert "argument --time-limit: must be a number of seconds in (0, 604800] (a week), got -1" \
        in capsys.readouterr().err


def _interrupt(argv, after_s, signals=1):
    """Run the CLI, send SIGINT ``signals`` times after ``after_s`` seconds; return
    (exit code, seconds from the first signal to the exit, stdout). A run the
    signal does not stop fails on the 120 s guard; how fast it stops is
    measured in benchmarks, not asserted here."""
    import signal
    import time

    proc = subprocess.Popen([sys.executable, "-m", "earlybird.cli", *map(str, argv)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(after_s)
    sent = time.monotonic()
    for _ in range(signals):
        proc.send_signal(signal.SIGINT)
        time.sleep(0.2)
    out, _ = proc.communicate(timeout=120)
    return proc.returncode, time.monotonic() - sent, out


def test_ctrl_c_stops_opt_with_the_best_plan_so_far(tmp_path):
    """SIGINT during the MIP: exit 0 within seconds (measured: about 1 s), a
    checked plan, status interrupted, a bound above it."""
    scn, plan = tmp_path / "s.json", tmp_path / "p.json"
    main(["generate", "--targets", "650", "--seed", "2", "-o", str(scn)])
    # this instance needs about a minute to prove optimality
    code, _, out = _interrupt(["plan", scn, "-a", "opt", "-o", plan], 4.0)
    assert code == 0, out
    data = json.loads(plan.read_text())
    assert data["status"] == "interrupted" or data["runtime_s"]["total"] < 4.0, data["status"]
    assert data["bound"] >= data["metrics"]["weighted_coverage"]
    assert main(["check", str(scn), str(plan)]) == 0


@pytest.mark.slow
def test_ctrl_c_stops_bound_at_once_with_a_valid_bound(tmp_path):
    """SIGINT while the bounds run (the tour LP beyond 400 targets polls the
    flag during each HiGHS solve): exit 0 within seconds, valid JSON."""
    scn = tmp_path / "s.json"
    main(["generate", "--targets", "1000", "--side-m", "3000", "--battery", "3600",
          "--seed", "31", "-o", str(scn)])
    code, _, out = _interrupt(["bound", scn, "--json", "--time-limit", "60"], 6.0)
    assert code == 0, out
    data = json.loads(out)
    assert data["interrupted"] is True and data["bound"] > 0


def test_ctrl_c_stops_ils_with_the_best_plan_so_far(tmp_path):
    scn, plan, gap = tmp_path / "s.json", tmp_path / "p.json", tmp_path / "g.json"
    main(["generate", "--targets", "300", "--seed", "3", "-o", str(scn)])
    main(["plan", str(scn), "-a", "gap", "-o", str(gap)])
    # past the first compilation of the kernels in a fresh checkout
    code, _, out = _interrupt(["plan", scn, "-a", "ils", "--iterations", "100000000",
                                       "-o", plan], 6.0)
    assert code == 0, out
    assert "status             interrupted" in out
    data = json.loads(plan.read_text())
    assert data["status"] == "interrupted" and data["algorithm"] == "ac-ils"
    # the search's best so far is kept, never only the start
    assert data["metrics"]["weighted_coverage"] > json.loads(gap.read_text())[
        "metrics"]["weighted_coverage"]
    assert main(["check", str(scn), str(plan)]) == 0


def test_a_second_ctrl_c_is_not_swallowed(monkeypatch):
    """After a first Ctrl-C (the flag is set), a KeyboardInterrupt inside the search
    is the second one: it propagates, so the command quits without writing. Without
    the flag (a library caller), it stops the search with status interrupted."""
    from earlybird import stopping
    from earlybird.model.plan import Status
    from earlybird.solvers import _ils_kernels
    from earlybird.solvers.ils import solve_ils
    from tests.conftest import random_scenario

    def library_interrupt(*args):
        raise KeyboardInterrupt

    def second_interrupt(*args):
        stopping._INTERRUPTED.set()  # the first Ctrl-C came during this chunk...
        raise KeyboardInterrupt  # ... and the second

    s = random_scenario(1, targets=30)
    monkeypatch.setattr(_ils_kernels, "search", library_interrupt)
    assert solve_ils(s).status is Status.INTERRUPTED
    monkeypatch.setattr(_ils_kernels, "search", second_interrupt)
    try:
        with pytest.raises(KeyboardInterrupt):
            solve_ils(s)
    finally:
        stopping._INTERRUPTED.clear()


@pytest.mark.slow
def test_far_apart_targets_still_end(tmp_path, capsys, write_json):
    """Coordinates near the planar limit: improvement loops compare gains with a
    threshold relative to the extent, so round-off never looks like a gain."""
    import numpy as np

    rng = np.random.default_rng(0)
    xy = rng.uniform(-9.9e6, 9.9e6, size=(40, 2))
    scn = write_json("s.json", {
        "format": "earlybird.scenario/1", "rounds": 2,
        "drones": [{"id": "u1", "depot": [0, 0], "battery": 1e9, "speed_mps": 1e3}],
        "targets": [{"id": f"t{i}", "xy": p.tolist()} for i, p in enumerate(xy)]})
    for method in ("gap", "ils", "opt"):  # no time limit: the loops must end by themselves
        length = ["--iterations", "20000"] if method == "ils" else []
        code, out, err = run(capsys, "plan", scn, "-a", method, *length, "-o",
                             tmp_path / f"{method}.json")
        assert code == 0, err
        assert run(capsys, "check", scn, tmp_path / f"{method}.json")[0] == 0


@pytest.mark.slow
def test_killed_experiment_leaves_no_workers(tmp_path):
    """kill -9 of the coordinator: its pool workers exit by themselves."""
    import signal
    import time

    import psutil

    proc = subprocess.Popen([sys.executable, "-m", "earlybird.cli", "experiment", "run", "fig5",
                             "--workers", "2", "--store", str(tmp_path / "s.sqlite")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    parent = psutil.Process(proc.pid)
    deadline = time.monotonic() + 60
    children: list = []
    while time.monotonic() < deadline and len(children) < 2:
        children = [c for c in parent.children(recursive=True) if c.is_running()]
        time.sleep(0.2)
    assert len(children) >= 2
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    gone, alive = psutil.wait_procs(children, timeout=15)
    assert not alive, [c.pid for c in alive]


@pytest.mark.parametrize("argv, needle", [
    (["plan", "s.json", "--recombine", "maybe", "-o", "p.json"],
     "argument --recombine: invalid choice: 'maybe'"),
    (["plan", "s.json", "--restarts", "two", "-o", "p.json"],
     "argument --restarts: invalid int value: 'two'"),
    (["plan", "s.json"], "the following arguments are required: -o/--output"),
    (["nosuchcommand"], "invalid choice: 'nosuchcommand'"),
    (["plan", "s.json", "--seed", "-1", "-o", "p.json"],
     "argument --seed: must be in 0..2**63-1, got -1"),
    (["generate", "--seed", "99999999999999999999", "-o", "s.json"],
     "argument --seed: must be in 0..2**63-1, got 99999999999999999999"),
    (["replan", "s", "p", "e", "-o", "x", "--scenario-out", "y", "--seed", "1.5"],
     "argument --seed: must be an integer, got '1.5'"),
    (["plan", "s.json", "--time-limit", "1e308", "-o", "p.json"],
     "argument --time-limit: at most 604800 s (a week), got 1e+308"),
    (["plan", "s.json", "--time-limit", "nan", "-o", "p.json"],
     "argument --time-limit: must be a number of seconds in (0, 604800] (a week), got nan"),
    (["bound", "s.json", "--time-limit", "-1"],
     "argument --time-limit: must be a number of seconds in (0, 604800]"),
    (["simulate", "s.json", "--time-limit", "x"],
     "argument --time-limit: must be a number of seconds, got 'x'"),
    (["serve", "--max-time-limit", "0"],
     "argument --max-time-limit: must be a number of seconds in (0, 604800] (a week), got 0"),
])
def test_usage_errors_are_one_line_with_exit_2(capsys, argv, needle):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and err.startswith("earlybird")


def test_the_largest_seed_plans_with_every_kernel(tmp_path, capsys):
    scn, plan = tmp_path / "s.json", tmp_path / "p.json"
    assert main(["generate", "--preset", "fig1", "--targets", "20", "--seed",
                 str(2**63 - 1), "-o", str(scn)]) == 0
    for method in ("ils", "gap", "opt", "tctpa"):
        assert main(["plan", str(scn), "-a", method, "--seed", str(2**63 - 1), "-o",
                     str(plan)]) == 0, method
        assert main(["check", str(scn), str(plan)]) == 0
    capsys.readouterr()


@pytest.mark.skipif(os.geteuid() != 0, reason="replacing /dev/null needs root")
def test_device_outputs_are_written_into_not_replaced(tmp_path, capsys):
    scn = tmp_path / "s.json"
    main(["generate", "--preset", "fig1", "--targets", "12", "-o", str(scn)])
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    assert main(["plan", str(scn), "-a", "gap", "-o", "/dev/null", "--plot", str(fifo)]) == 0
    reader.join(timeout=30)
    assert got and got[0][:4] == b"\x89PNG"  # the picture went through the FIFO
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode) and stat.S_ISFIFO(fifo.stat().st_mode)
    assert main(["plan", str(scn), "-a", "gap", "-o", "/dev/full"]) == 2
    assert "No space left" in capsys.readouterr().err
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


@pytest.mark.parametrize("argv", [
    ["plot", "{scn}", "{plan}", "-o", "{tmp}/noext"],
    ["plot", "{scn}", "{plan}", "-o", "{tmp}/x.txt"],
    ["plan", "{scn}", "-a", "gap", "-o", "{tmp}/q.json", "--plot", "{tmp}/p.json"],
    ["timeline", "{scn}", "{plan}", "--gantt", "{tmp}/g"],
    ["simulate", "{scn}", "--faults", "{tmp}/f.toml", "--plot", "{tmp}/sim.json",
     "--seeds", "1"],
])
def test_image_outputs_need_an_image_suffix_before_any_work(capsys, planned_files, argv):
    scn, plan = planned_files
    tmp = scn.parent
    (tmp / "f.toml").write_text("loss_per_flight = 0.1\n")
    argv = [a.format(scn=scn, plan=plan, tmp=tmp) for a in argv]
    before = sorted(p.name for p in tmp.iterdir())
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "the image format is named by the suffix" in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp.iterdir()) == before


def test_two_outputs_are_never_one_file(capsys, planned_files, tmp_path):
    scn, plan = planned_files
    events = tmp_path / "e.json"
    events.write_text(json.dumps({"format": "earlybird.events/1", "after_round": 1,
                                  "events": []}))
    same = tmp_path / "same.json"
    assert main(["replan", str(scn), str(plan), str(events), "-o", str(same),
                 "--scenario-out", str(same)]) == 2
    assert "is also the -o output" in capsys.readouterr().err and not same.exists()


@pytest.fixture
def planned_files(tmp_path, capsys):
    scn, plan = tmp_path / "s.json", tmp_path / "p.json"
    main(["generate", "--preset", "fig1", "--targets", "30", "--seed", "2", "-o", str(scn)])
    main(["plan", str(scn), "-a", "gap", "-o", str(plan)])
    capsys.readouterr()
    return scn, plan


def _infeasible(plan, kind):
    data = json.loads(plan.read_text())
    rounds = data["tours"][0]["rounds"]
    if kind == "battery":  # every target in one flight
        rounds[:] = [[t for f in (r for e in data["tours"] for r in e["rounds"]) for t in f]]
        for entry in data["tours"][1:]:
            entry["rounds"] = []
    elif kind == "round":
        rounds[:] = rounds + [[]] * (21 - len(rounds)) + [[rounds[0].pop()]]
    else:  # a target twice
        rounds.append([rounds[0][0]])
    plan.write_text(json.dumps(data))


@pytest.mark.parametrize("kind", ["battery", "round", "twice"])
@pytest.mark.parametrize("command", ["export", "plot", "report", "timeline", "bound"])
def test_commands_refuse_a_plan_the_checker_rejects(tmp_path, capsys, planned_files, kind,
                                                    command):
    scn, plan = planned_files
    _infeasible(plan, kind)
    out = tmp_path / "out"
    argv = {"export": ["export", scn, plan, "--format", "qgc", "--origin", "2,48", "-o", out],
            "plot": ["plot", scn, plan, "-o", tmp_path / "x.png"],
            "report": ["report", scn, plan, "-o", tmp_path / "x.html"],
            "timeline": ["timeline", scn, plan, "-o", tmp_path / "x.csv"],
            "bound": ["bound", scn, plan]}[command]
    code, stdout, err = run(capsys, *argv)
    assert code == 2 and err.count("\n") == 1
    assert "refusing a plan that fails the checker" in err
    assert not list(out.glob("*")) if out.exists() else True
    if command == "export":
        assert "--force" not in err
        with pytest.raises(SystemExit):  # export has no --force
            main([str(a) for a in argv] + ["--force"])
        capsys.readouterr()
    else:
        assert "--force" in err
        code, stdout, err = run(capsys, *argv, "--force")
        assert code == 0 and "is infeasible" in err and "shown anyway (--force)" in err


def test_forced_infeasible_plans_say_so_and_get_no_gap(tmp_path, capsys, planned_files):
    scn, plan = planned_files
    _infeasible(plan, "battery")
    code, stdout, _ = run(capsys, "bound", scn, plan, "--force", "--no-routes", "--json")
    out = json.loads(stdout)
    assert code == 0 and out["gap"] is None and out["plan_feasible"] is False
    code, stdout, _ = run(capsys, "bound", scn, plan, "--force", "--no-routes")
    assert "no gap: the plan is infeasible" in stdout and "certified" not in stdout
    html = tmp_path / "r.html"
    assert run(capsys, "report", scn, plan, "-o", html, "--force")[0] == 0
    assert "This plan is infeasible" in html.read_text()


def test_output_equal_to_an_input_is_refused(capsys, planned_files):
    scn, plan = planned_files
    before = scn.read_text(), plan.read_text()
    for argv in (["plan", scn, "-a", "gap", "-o", scn], ["timeline", scn, plan, "-o", plan],
                 ["report", scn, plan, "-o", scn], ["plan", scn, "-o", "p2.json", "--plot", scn]):
        code, _, err = run(capsys, *argv)
        assert code == 2 and "is also an input file" in err, argv
    assert (scn.read_text(), plan.read_text()) == before


def test_output_a_folder_is_one_line_and_leaves_nothing(tmp_path, capsys, planned_files):
    scn, plan = planned_files
    folder = tmp_path / "dir"
    folder.mkdir()
    code, _, err = run(capsys, "plan", scn, "-a", "gap", "-o", folder)
    assert code == 2 and "is a folder" in err and err.count("\n") == 1
    assert list(folder.iterdir()) == [] and not list(tmp_path.glob(".*tmp*"))


def test_plot_into_a_missing_folder_is_made_before_planning(tmp_path, capsys, planned_files):
    scn, _ = planned_files
    png = tmp_path / "new" / "sub" / "p.png"
    code, _, err = run(capsys, "plan", scn, "-a", "gap", "-o", tmp_path / "p3.json",
                       "--plot", png)
    assert code == 0 and png.read_bytes()[:4] == b"\x89PNG"


def test_a_scenario_that_is_not_utf8_is_one_line(tmp_path, capsys):
    bad = tmp_path / "latin1.json"
    bad.write_bytes('{"format": "earlybird.scenario/1", "name": "M\xfcnchen"}'.encode("latin-1"))
    for command in ("plan", "check"):
        argv = [command, bad, "-o", tmp_path / "p.json"] if command == "plan" else [
            command, bad, tmp_path / "p.json"]
        code, _, err = run(capsys, *argv)
        assert code == 2 and "not UTF-8" in err and err.count("\n") == 1


def test_a_huge_bad_value_is_quoted_short(tmp_path, capsys, write_json):
    scn = write_json("s.json", {"format": "earlybird.scenario/1", "rounds": 2,
                                "drones": [{"id": "u1", "depot": list(range(200_000)),
                                            "battery": 9, "speed_mps": 1}],
                                "targets": [{"id": "a", "xy": [1, 1]}]})
    code, _, err = run(capsys, "plan", scn, "-o", tmp_path / "p.json")
    assert code == 2 and err.count("\n") == 1 and len(err) < 400
    assert "drones[0].depot: expected [x, y]" in err


def test_coordinates_beyond_the_planar_range_are_refused(tmp_path, capsys, write_json):
    scn = write_json("s.json", {"format": "earlybird.scenario/1", "rounds": 2,
                                "drones": [{"id": "u1", "depot": [0, 0], "battery": 9,
                                            "speed_mps": 1}],
                                "targets": [{"id": "a", "xy": [1e18, 1e18]}]})
    code, _, err = run(capsys, "plan", scn, "-o", tmp_path / "p.json")
    assert code == 2 and "beyond the planar range" in err and err.count("\n") == 1


@pytest.mark.parametrize("workers", ["0", "-3"])
def test_bad_worker_counts_are_one_line(tmp_path, capsys, workers):
    code, _, err = run(capsys, "experiment", "run", "fig5", "--small", "--workers", workers,
                       "--store", tmp_path / "s.sqlite")
    assert code == 2 and f"--workers: must be >= 1, got {workers}" in err


def test_a_corrupt_store_is_one_line(tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    store.write_bytes(b"this is not a database, " * 100)
    code, _, err = run(capsys, "experiment", "run", "fig5", "--small", "--store", store)
    assert code == 2 and "not an earlybird results store" in err and err.count("\n") == 1


def test_an_unreachable_dask_scheduler_is_one_line(tmp_path, capsys):
    code, _, err = run(capsys, "experiment", "run", "fig5", "--small", "--store",
                       tmp_path / "s.sqlite", "--dask", "tcp://127.0.0.1:9",
                       "--connect-timeout", "1")
    assert code == 2 and "cannot reach the scheduler" in err and err.count("\n") == 1


@pytest.mark.parametrize(("address", "needle"), [
    ("foo://bar", "the scheme must be tcp:// or tls://, got 'foo://bar'"),
    ("tcp://[::1", "--dask: not an address"),
    ("tcp://host", "expected tcp://HOST:PORT"),
])
def test_a_malformed_dask_address_is_one_line(tmp_path, capsys, address, needle):
    code, _, err = run(capsys, "experiment", "run", "fig5", "--small", "--store",
                       tmp_path / "s.sqlite", "--dask", address)
    assert code == 2 and needle in err and err.count("\n") == 1


@pytest.mark.parametrize("peer", ["http", "garbage"])
def test_a_dask_peer_that_is_no_scheduler_is_one_line_within_the_timeout(tmp_path, capsys,
                                                                         peer):
    """A local web server (never answers the handshake) or a server that
    sends bytes Dask would read as a huge frame length."""
    import http.server
    import socketserver
    import time

    class Garbage(socketserver.BaseRequestHandler):
        def handle(self):
            self.request.sendall(b"\xff" * 64)
            time.sleep(5)

    class Web(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):  # quiet: the test reads only the CLI's output
            pass

    handler = Web if peer == "http" else Garbage
    server = socketserver.ThreadingTCPServer(("127.0.0.1", 0), handler)
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        code, _, err = run(capsys, "experiment", "run", "fig5", "--small", "--store",
                           tmp_path / "s.sqlite", "--dask",
                           f"tcp://127.0.0.1:{server.server_address[1]}",
                           "--connect-timeout", "1")
        assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
        assert "Dask scheduler" in err
    finally:
        server.shutdown()


def test_nothing_reachable_says_why_and_bound_prints_zero(tmp_path, capsys, write_json):
    scn = write_json("s.json", {"format": "earlybird.scenario/1", "rounds": 3,
                                "drones": [{"id": "u1", "depot": [0, 0], "battery": 89,
                                            "speed_mps": 8}],
                                "targets": [{"id": "a", "xy": [100, 0], "hover_s": 5},
                                            {"id": "b", "xy": [0, 200]}]})
    code, out, _ = run(capsys, "plan", scn, "-a", "gap", "-o", tmp_path / "p.json")
    assert code == 0 and "needs 205 in still air, its battery is 89" in out
    code, out, _ = run(capsys, "bound", scn, tmp_path / "p.json")
    assert code == 0 and "W <= 0 " in out and "no gap" in out and "%" not in out


def test_report_hint_for_a_small_run(tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    assert main(["experiment", "run", "fig5", "--small", "--seeds", "1", "--workers", "1",
                 "--store", str(store)]) == 0
    capsys.readouterr()
    code, _, err = run(capsys, "experiment", "report", "fig5", "--store", store,
                       "-o", tmp_path / "r")
    assert code == 2 and "add --small" in err


def test_a_missing_optional_dependency_is_one_line(tmp_path, capsys, monkeypatch):
    """As after a plain `pip install .` without the geo extra."""
    import builtins

    real_import = builtins.__import__

    def no_pyproj(name, *args, **kwargs):
        if name == "pyproj" or name.startswith("pyproj."):
            raise ImportError("No module named 'pyproj'")
        return real_import(name, *args, **kwargs)

    scn, plan = tmp_path / "s.json", tmp_path / "p.json"
    main(["generate", "--preset", "fig1", "--targets", "10", "-o", str(scn)])
    main(["plan", str(scn), "-a", "gap", "-o", str(plan)])
    capsys.readouterr()
    monkeypatch.setattr(builtins, "__import__", no_pyproj)
    code, _, err = run(capsys, "export", scn, plan, "--format", "kml", "--origin", "2,48",
                       "-o", tmp_path / "out")
    assert code == 2 and err.count("\n") == 1 and "pip install 'earlybird[geo]'" in err


def test_a_time_limit_below_what_a_first_plan_needs_is_refused_at_once(tmp_path, capsys,
                                                                        monkeypatch):
    from earlybird.cli import planning

    scn = tmp_path / "s.json"
    main(["generate", "--preset", "fig1", "--targets", "20", "-o", str(scn)])
    monkeypatch.setattr(planning, "FIRST_PLAN_S_PER_TARGET", {"ils": 1.0})  # 20 s for 20
    code, _, err = run(capsys, "plan", scn, "--time-limit", "2", "-o", tmp_path / "p.json")
    assert code == 2 and "20 targets need about 20 s before -a ils has a first plan" in err
    assert "give at least" in err and not (tmp_path / "p.json").exists()
    assert run(capsys, "plan", scn, "-a", "gap", "--time-limit", "2", "-o",
               tmp_path / "p.json")[0] == 0  # gap's own estimate is far below


def test_messages_name_the_right_file_and_field(tmp_path, capsys):
    """Issue 32, item 26: each case one line, exit 2, naming what is wrong."""
    paper = REPO / "examples" / "paper-650.json"
    data = json.loads(paper.read_text())
    data["wind"] = [1, 2]
    listed = tmp_path / "w_list.json"
    listed.write_text(json.dumps(data))
    geo = REPO / "examples" / "field-area.geojson"
    settings = (REPO / "examples" / "field-settings.toml").read_text()

    def settings_with(old: str, new: str) -> str:
        path = tmp_path / f"s{abs(hash(new))}.toml"
        path.write_text(settings.replace(old, new))
        return str(path)

    cases = [
        (["generate", "--wind", "-5,250", "-o", tmp_path / "x.json"],
         "--wind: speed_mps: must be a number in [0, 100] m/s, got -5.0"),
        (["plan", paper, "-o", tmp_path / "x.json", "--time-limit", "inf"],
         "--time-limit: must be a number of seconds in (0, 604800]"),
        (["check", listed, paper], "w_list.json: wind: expected an object, got [1, 2]"),
        (["convert", "--from", "geojson", geo, "--settings",
          settings_with("sensor_width_mm = 13.2", "sensor_width_mm = 1e9"), "-o",
          tmp_path / "x.json"], "sensor_width_mm: must be in [0.5, 100], got 1e+09"),
        (["convert", "--from", "geojson", geo, "--settings",
          settings_with("focal_length_mm = 8.8", "focal_length_mm = 1e-300"), "-o",
          tmp_path / "x.json"], "focal_length_mm: must be in [0.5, 2000], got 1e-300"),
        (["convert", "--from", "geojson", geo, "--settings",
          settings_with("image_width_px = 5472", "image_width_px = 5472.5"), "-o",
          tmp_path / "x.json"], "image_width_px: a number of pixels, got 5472.5"),
        (["convert", "--from", "geojson", geo, "--settings",
          settings_with("altitude_m = 60", "altitude_m = 0.001"), "-o",
          tmp_path / "x.json"], ".toml: settings: altitude_m: must be in [0.5, 10000]"),
    ]
    for argv, message in cases:
        try:
            code, _, err = run(capsys, *argv)
        except SystemExit as exc:  # argparse's own errors
            code, err = exc.code, capsys.readouterr().err
        assert code == 2 and message in err and err.count("\n") == 1, (argv, err)
    # an area's error names the map it is on
    area = {"type": "Feature", "properties": {"role": "area", "id": "vast", "footprint_m": 0.05},
            "geometry": {"type": "Polygon", "coordinates": [[[8.5, 47.3], [8.6, 47.3],
                                                             [8.6, 47.4], [8.5, 47.3]]]}}
    collection = json.loads(geo.read_text())
    collection["features"].append(area)
    big = tmp_path / "big.geojson"
    big.write_text(json.dumps(collection))
    code, _, err = run(capsys, "convert", "--from", "geojson", big, "--settings",
                       REPO / "examples" / "field-settings.toml", "-o", tmp_path / "x.json")
    assert code == 2 and "big.geojson: areas: about" in err and "footprint_m" in err


def test_a_plan_to_standard_output(tmp_path, capsys):
    scn = REPO / "examples" / "paper-650.json"
    code, out, err = run(capsys, "plan", scn, "-a", "gap", "-o", "-")
    assert code == 0 and json.loads(out)["format"] == "earlybird.plan/1"
    assert "weighted coverage" in err and not (tmp_path / "-").exists()


@pytest.mark.parametrize("origin", ["2", "2,48,3", "east,48", "nan,48", "inf,48", "200,48",
                                    "2,95"])
def test_a_bad_origin_is_refused_alike_by_the_cli_and_the_server(tmp_path, capsys, origin):
    """One parser for LON,LAT (validate.parse_lon_lat): the same words, field first."""
    from earlybird.serve.served import ApiError, _parse_origin

    scn, plan = tmp_path / "s.json", tmp_path / "p.json"
    main(["generate", "--preset", "fig1", "--targets", "5", "-o", str(scn)])
    main(["plan", str(scn), "-a", "gap", "-o", str(plan)])
    capsys.readouterr()
    code, _, err = run(capsys, "export", scn, plan, "--format", "kml", "--origin", origin,
                       "-o", tmp_path / "out")
    assert code == 2 and err.count("\n") == 1
    with pytest.raises(ApiError) as refused:
        _parse_origin(origin)
    said = refused.value.message
    assert f"--origin: {said.removeprefix('origin: ')}" in err, (err, said)
    assert "expected LON,LAT in degrees" in err
