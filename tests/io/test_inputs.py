"""Every input read the same way (earlybird.io.inputs): standard input and
pipes, size, encoding and nesting limits, and the limits on what a scenario
or a run may ask for; each refused in one line with exit 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from earlybird.cli import main
from earlybird.io import inputs
from tests.conftest import REPO


@pytest.fixture
def scn(tmp_path, capsys):
    path = tmp_path / "s.json"
    assert main(["generate", "--preset", "fig1", "--targets", "12", "-o", str(path)]) == 0
    capsys.readouterr()
    return path


def _geojson(tmp_path):
    path = tmp_path / "in.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"role": role, "battery": 9000, "speed_mps": 8},
         "geometry": {"type": "Point", "coordinates": [8.5 + k * 0.001, 47.4]}}
        for k, role in enumerate(["depot", "target", "target"])]}))
    return path


def test_settings_for_a_planar_scenario_are_refused(tmp_path, capsys, scn):
    settings = tmp_path / "s.toml"
    settings.write_text("rounds = 3\n")
    assert main(["plan", str(scn), "--settings", str(settings), "-o", str(tmp_path / "p")]) == 2
    assert "--settings: applies to GeoJSON input only" in _err(capsys)


def _err(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_standard_input_and_pipes_are_read_like_files(scn, tmp_path):
    out = tmp_path / "p.json"
    cli = [sys.executable, "-m", "earlybird.cli"]
    for argv in (["plan", "-", "-a", "gap", "-o", str(out)],
                 ["plan", "/dev/stdin", "-a", "gap", "-o", str(out)]):
        done = subprocess.run(cli + argv, input=scn.read_bytes(), capture_output=True,
                              cwd=REPO, timeout=120)
        assert done.returncode == 0, done.stderr.decode()
        assert json.loads(out.read_text())["format"] == "earlybird.plan/1"
        out.unlink()
    done = subprocess.run(["bash", "-c", f"{' '.join(cli)} plan <(cat {scn}) -a gap -o {out}"],
                          capture_output=True, cwd=REPO, timeout=120)
    assert done.returncode == 0, done.stderr.decode()


@pytest.mark.parametrize(("name", "text", "argv"), [
    ("deep.json", "[" * 200_000, ["plan", "{f}", "-o", "{o}"]),
    ("deep.geojson", '{"a":' * 200_000, ["plan", "{f}", "-o", "{o}"]),
    ("events.json", "[" * 200_000, ["replan", "{s}", "{p}", "{f}", "-o", "{o}",
                                    "--scenario-out", "{o}2"]),
    ("exp.json", "[" * 200_000, ["experiment", "run", "{f}", "--store", "{o}.sqlite"]),
    ("faults.toml", "a = " + "[" * 200_000, ["simulate", "{s}", "--faults", "{f}"]),
    ("settings.toml", "a = " + "[" * 200_000, ["plan", "{g}", "--settings", "{f}", "-o", "{o}"]),
])
def test_deep_nesting_is_one_line(tmp_path, capsys, scn, name, text, argv):
    bad = tmp_path / name
    bad.write_text(text)
    plan = tmp_path / "plan.json"
    if "{p}" in argv:
        assert main(["plan", str(scn), "-a", "gap", "-o", str(plan)]) == 0
        capsys.readouterr()
    argv = [a.format(f=bad, s=scn, p=plan, o=tmp_path / "out", g=_geojson(tmp_path))
            for a in argv]
    assert main(argv) == 2
    assert "nested deeper than 64 levels" in _err(capsys)


@pytest.mark.parametrize(("name", "argv"), [
    ("faults.toml", ["simulate", "{s}", "--faults", "{f}"]),
    ("settings.toml", ["plan", "{g}", "--settings", "{f}", "-o", "{o}"]),
    ("top.txt", ["convert", "--from", "top", "{f}", "-o", "{o}"]),
    ("exp.json", ["experiment", "run", "{f}", "--store", "{o}.sqlite"]),
])
def test_text_that_is_not_utf8_is_one_line(tmp_path, capsys, scn, name, argv):
    bad = tmp_path / name
    bad.write_bytes(b"n = 3\n\xff\xfe")
    argv = [a.format(f=bad, s=scn, o=tmp_path / "out.json", g=_geojson(tmp_path))
            for a in argv]
    assert main(argv) == 2
    assert "not UTF-8 text" in _err(capsys)


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path, capsys, scn, monkeypatch):
    monkeypatch.setattr(inputs, "MAX_INPUT_BYTES", 1000)
    assert main(["plan", str(scn), "-o", str(tmp_path / "p.json")]) == 2
    assert "over 0 MiB: too large to read" in _err(capsys)


@pytest.mark.parametrize(("edit", "message"), [
    ({"rounds": 1_000_000_000}, "rounds: at most 1,000 (every solver's time and memory"),
    ({"rounds": 1e30}, "rounds: expected an integer, got 1e+30"),
])
def test_scenario_sizes_are_bounded_where_read(tmp_path, capsys, scn, edit, message):
    data = json.loads(scn.read_text()) | edit
    scn.write_text(json.dumps(data))
    assert main(["plan", str(scn), "-a", "gap", "-o", str(tmp_path / "p.json")]) == 2
    assert message in _err(capsys)


@pytest.mark.parametrize(("argv", "message"), [
    (["generate", "--targets", "1000000000"], "targets: at most 1,000,000, got 1,000,000,000"),
    (["generate", "--no-fly", "100000"], "no_fly: at most 10,000, got 100,000"),
    (["generate", "--rounds", "5000"], "rounds: at most 1,000, got 5,000"),
    (["generate", "--rounds", "3", "--weights", "3,2"], "weights: needs one weight per round"),
    (["generate", "--weights", "a,b"], "--weights: expected ac, tc or numbers"),
])
def test_generate_limits_are_checked_before_the_work(tmp_path, capsys, argv, message):
    assert main([*argv, "-o", str(tmp_path / "x.json")]) == 2
    assert message in _err(capsys)
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize("weights", ["3,2,1", "[3, 2, 1]"])
def test_generate_takes_weights_as_a_list(tmp_path, capsys, weights):
    out = tmp_path / "w.json"
    assert main(["generate", "--preset", "fig1", "--rounds", "3", "--weights", weights,
                 "-o", str(out)]) == 0
    assert json.loads(out.read_text())["weights"] == [3.0, 2.0, 1.0]


def test_a_top_header_asking_for_millions_of_vehicles_is_refused(tmp_path, capsys):
    top = tmp_path / "t.txt"
    top.write_text("n 3\nm 100000000\ntmax 10\n0 0 0\n1 1 1\n0 0 0\n")
    assert main(["convert", "--from", "top", str(top), "-o", str(tmp_path / "s.json")]) == 2
    assert "m: the number of vehicles must be in 1..10,000" in _err(capsys)


def test_faults_asking_for_a_flood_of_targets_are_refused(tmp_path, capsys, scn):
    faults = tmp_path / "f.toml"
    faults.write_text("new_targets_per_hour = 1e12\n")
    assert main(["simulate", str(scn), "--faults", str(faults)]) == 2
    assert "new_targets_per_hour: at most 1000" in _err(capsys)


def test_a_report_never_creates_a_store(tmp_path, capsys):
    store, out = tmp_path / "empty.sqlite", tmp_path / "rep"
    assert main(["experiment", "report", "fig4", "--store", str(store), "-o", str(out)]) == 2
    assert "no such results store" in _err(capsys)
    assert not store.exists() and not out.exists()


def test_local_workers_are_capped_at_the_cores_and_the_runs(monkeypatch):
    from earlybird.experiments import runner

    seen = []

    class Pool:
        def __init__(self, max_workers, **kw):
            seen.append(max_workers)
            raise RuntimeError("stop here")

    monkeypatch.setattr(runner, "ProcessPoolExecutor", Pool)
    monkeypatch.setattr(runner.os, "cpu_count", lambda: 2)
    with pytest.raises(RuntimeError):
        list(runner._local([{}] * 5, 100_000))
    assert seen == [2]
