"""Flight logs: reading real PX4 and ArduPilot logs, fitting energy models
(calibrate) and turning a round's logs into replan's events."""

from __future__ import annotations

import json

import numpy as np
import pytest

from earlybird.cli import main
from earlybird.errors import InputError
from earlybird.io.flightlogs import read_log, write_tlog
from earlybird.model.energy import RotaryWingEnergy
from tests.conftest import REPO

pytest.importorskip("pyulog")
pytest.importorskip("pymavlink")
LOGS = REPO / "tests" / "data" / "logs"


def _survey(seed: int, minutes: float, power, hz: int = 5, wind=(0.0, 0.0)):
    """A flight of random legs (4-14 m/s) and hovers, 10 s on the ground at
    each end; power from ``power(velocity)``, 2 % noise."""
    rng = np.random.default_rng(seed)
    t, xy, v, air = [0.0], [np.zeros(2)], [np.zeros(2)], [False]

    def add(seconds, vel, armed=True):
        for _ in range(int(seconds * hz)):
            t.append(t[-1] + 1 / hz)
            xy.append(xy[-1] + np.asarray(vel) / hz)
            v.append(np.asarray(vel, float))
            air.append(armed)

    add(10, (0, 0), False)
    while t[-1] < minutes * 60 - 20:
        heading, speed = rng.uniform(0, 2 * np.pi), rng.uniform(4, 14)
        add(rng.uniform(15, 40), (speed * np.cos(heading), speed * np.sin(heading)))
        add(rng.uniform(5, 20), (0, 0))
    add(10, (0, 0), False)
    t, xy, v, air = (np.array(x) for x in (t, xy, v, air))
    p = np.where(air, power(v) * (1 + 0.02 * rng.standard_normal(len(t))), 0.0)
    return t, xy, v, p, air


def _linear_power(a_w, b_j_per_m):
    return lambda v: np.where(np.hypot(*v.T) < 1, a_w, b_j_per_m * np.hypot(*v.T))


def test_the_real_px4_sample_parses_and_holds_no_flight():
    log = read_log(LOGS / "sample_log_small.ulg")
    assert log.kind == "ulog" and log.power_w is not None and log.wind is not None
    assert np.isfinite(log.xy).any()
    # two packs, 30000 mAh at 23.4 V and 6000 mAh at 49.7 V: both count, and it says so
    from pyulog import ULog

    packs = [d.data for d in ULog(str(LOGS / "sample_log_small.ulg"), ["battery_status"]).data_list]
    assert len(packs) == 2
    mean_w = sum(float(np.mean(d["voltage_v"] * d["current_a"])) for d in packs)
    assert np.nanmean(log.power_w) == pytest.approx(mean_w, rel=0.25)
    assert log.battery_wh == pytest.approx(30 * 23.4 + 6 * 49.7, rel=0.01)
    assert any("2 batteries" in n for n in log.notes)
    from earlybird.operations.calibrate import calibrate

    with pytest.raises(InputError, match="sample_log_small.ulg: no flight in this log"):
        calibrate([log])


def test_the_real_ardupilot_telemetry_log_parses():
    log = read_log(LOGS / "arduplane_sitl_ground.tlog")
    assert log.kind == "tlog" and log.system_id == 1
    assert log.power_w is not None and log.wind is not None and log.lonlat is not None
    assert not log.in_air.any()  # never armed on the ground


def test_calibrate_recovers_the_linear_model_within_5_percent(tmp_path):
    a_w, b = 180.0, 25.0  # W hovering, J per metre
    for k, minutes in enumerate((20, 8)):
        t, xy, v, p, air = _survey(k, minutes, _linear_power(a_w, b))
        write_tlog(tmp_path / f"f{k}.tlog", t, xy, v, power_w=p, armed=air)
    out = tmp_path / "profile.json"
    assert main(["calibrate", str(tmp_path / "f0.tlog"), str(tmp_path / "f1.tlog"), "-o",
                 str(out), "--plot", str(tmp_path / "fit.png")]) == 0
    profile = json.loads(out.read_text())
    assert profile["linear"]["hover_cost"] == pytest.approx(a_w / 3600, rel=0.05)
    assert profile["linear"]["distance_cost"] == pytest.approx(b / 3600, rel=0.05)
    assert profile["fit"]["linear"]["r2"] > 0.95
    assert all(abs(row["linear_error_pct"]) < 5 for row in profile["validation"])
    assert (tmp_path / "fit.png").stat().st_size > 10_000
    # the profile's linear object is a scenario energy model, in the units asked for
    assert main(["calibrate", str(tmp_path / "f0.tlog"), "--units", "J", "-o",
                 str(tmp_path / "j.json")]) == 0
    in_j = json.loads((tmp_path / "j.json").read_text())["linear"]
    assert in_j["hover_cost"] == pytest.approx(a_w, rel=0.05)
    from earlybird.model.energy import energy_model_from_dict

    assert energy_model_from_dict(in_j).distance_cost == pytest.approx(b, rel=0.05)


def test_calibrate_recovers_the_rotary_wing_power_in_wind(tmp_path):
    truth = RotaryWingEnergy()
    wind = np.array([3.0, -2.0])
    t, xy, v, p, air = _survey(5, 20, lambda v: truth.power_w(np.hypot(*(v - wind).T))
                               / truth.efficiency)
    write_tlog(tmp_path / "r.tlog", t, xy, v, power_w=p, armed=air, wind=wind)
    from earlybird.operations.calibrate import calibrate

    cal = calibrate([read_log(tmp_path / "r.tlog")])
    assert cal.rotary_wing is not None
    for name in ("profile_drag", "induced_correction", "fuselage_drag_ratio"):
        assert cal.rotary_wing[name] == pytest.approx(getattr(truth, name), rel=0.05), name
    assert cal.fit["rotary_wing"]["r2"] > 0.99 > cal.fit["linear"]["r2"]
    # without the logged wind the fit is worse: the airspeed is what counts
    write_tlog(tmp_path / "calm.tlog", t, xy, v, power_w=p, armed=air)
    blind = calibrate([read_log(tmp_path / "calm.tlog")])
    assert blind.fit["rotary_wing"]["rms_wh"] > 2 * cal.fit["rotary_wing"]["rms_wh"]


@pytest.mark.parametrize("drop, message", [
    ({"battery": False}, "the log has no battery (voltage and current, or the energy "
                         "consumed)"),
    ({"position": False}, "the log has no position (local or global)"),
])
def test_a_log_without_battery_or_position_says_what_is_missing(tmp_path, capsys, drop,
                                                                   message):
    t, xy, v, p, air = _survey(1, 3, _linear_power(150.0, 20.0))
    write_tlog(tmp_path / "x.tlog", t, xy, v, power_w=p, armed=air, **drop)
    assert main(["calibrate", str(tmp_path / "x.tlog")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_unknown_and_corrupt_logs_are_one_line(tmp_path, capsys):
    (tmp_path / "a.log").write_bytes(b"\x00" * 100)
    assert main(["calibrate", str(tmp_path / "a.log")]) == 2
    assert "not a known flight log" in capsys.readouterr().err
    (tmp_path / "b.ulg").write_bytes(b"not a ulog at all" * 10)
    assert main(["calibrate", str(tmp_path / "b.ulg")]) == 2
    err = capsys.readouterr().err
    assert "b.ulg: cannot read this ulog log" in err and err.count("\n") == 1


def test_a_bug_in_a_reader_is_not_called_a_corrupt_log(tmp_path, monkeypatch):
    """Only what a log's bytes can cause (short reads, bad headers, the
    libraries' own errors) becomes "cannot read this log"; a reader's bug
    stays a bug."""
    from earlybird.io import flightlogs

    log = tmp_path / "a.ulg"
    log.write_bytes(b"whatever")

    def buggy(path, source):
        raise AttributeError("'NoneType' object has no attribute 'data'")

    monkeypatch.setattr(flightlogs, "_read_ulog", buggy)
    with pytest.raises(AttributeError):
        read_log(log)

    def truncated(path, source):
        import struct

        raise struct.error("unpack requires a buffer of 8 bytes")

    monkeypatch.setattr(flightlogs, "_read_ulog", truncated)
    with pytest.raises(InputError, match="a.ulg: cannot read this ulog log"):
        read_log(log)


# -- events --from-log --------------------------------------------------------


def _fly(scenario, u, flight, hz=5, stop_after=None, end_away=False):
    """Positions of drone u flying ``flight`` (target indices) at its speed,
    hovering each target's hover_s + 1 s; ``stop_after`` targets then home
    (an aborted flight); ``end_away``: the log ends at the last target."""
    drone = scenario.drones[u]
    depot = np.asarray(drone.depot, float)
    stops = [scenario.target_xy[i] for i in flight[:stop_after]]
    points, holds = [depot, *stops], [0.0] + [scenario.hover_s[i] + 1.0
                                              for i in flight[:stop_after]]
    if not end_away:
        points, holds = points + [depot], holds + [0.0]
    t, xy, v = [0.0], [depot], [np.zeros(2)]
    for (a, b), hold in zip(zip(points[:-1], points[1:], strict=True), holds[1:], strict=True):
        leg = b - a
        steps = max(1, int(np.hypot(*leg) / drone.speed_mps * hz))
        for k in range(1, steps + 1):
            t.append(t[-1] + 1 / hz)
            xy.append(a + leg * k / steps)
            v.append(leg / (steps / hz))
        for _ in range(int(hold * hz)):
            t.append(t[-1] + 1 / hz)
            xy.append(b)
            v.append(np.zeros(2))
    t, xy, v = np.array(t), np.array(xy), np.array(v)
    air = np.ones(len(t), dtype=bool)
    air[0] = air[-1] = end_away
    power = np.where(np.hypot(*v.T) < 1, 150.0, 20.0 * np.hypot(*v.T))
    return t, xy - depot, v, power, air


def test_events_from_logs_of_a_round_replan_from_them(tmp_path, capsys):
    from earlybird.check import check_plan
    from earlybird.io.formats import read_scenario, write_plan, write_scenario
    from earlybird.model.generate import generate_scenario
    from earlybird.operations.replan import events_from_dict, replan
    from earlybird.solvers import solve

    s = generate_scenario("fig1", seed=3, targets=80, drones=3, rounds=3)
    plan = solve(s, "ils", seed=0).plan
    flights = [list(plan.tours[u][0]) for u in range(3)]
    assert all(len(f) >= 3 for f in flights)
    scn, pln = tmp_path / "s.json", tmp_path / "p.json"
    write_scenario(s, scn)
    write_plan(solve(s, "ils", seed=0), s, pln)
    # u1 flies its flight (matched by system id 1); u2 aborts after 2 targets; u3's log
    # ends at its third target: lost
    for u, kw, sysid in ((0, {}, 1), (1, {"stop_after": 2}, 7), (2, {"stop_after": 3,
                                                                      "end_away": True}, 9)):
        t, xy, v, p, air = _fly(s, u, flights[u], **kw)
        write_tlog(tmp_path / f"u{u + 1}.tlog", t, xy, v, power_w=p, armed=air,
                   system_id=sysid)
    out = tmp_path / "events.json"
    assert main(["events", str(scn), str(pln), "--round", "1", "--from-log",
                 *(str(tmp_path / f"u{u}.tlog") for u in (1, 2, 3)),
                 "--drone", f"u2={tmp_path / 'u2.tlog'}", "--drone",
                 f"u3={tmp_path / 'u3.tlog'}", "--energy-units", "Wh", "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    flown = {e["drone"]: e for e in doc["events"] if e["type"] == "flown"}
    ids = lambda f: [s.targets[i].id for i in f]  # noqa: E731
    assert flown["u1"]["inspected"] == ids(flights[0])  # in the order flown
    assert flown["u2"]["inspected"] == ids(flights[1][:2])
    assert flown["u3"]["inspected"] == ids(flights[2][:3])
    assert [e["drone"] for e in doc["events"] if e["type"] == "drone_lost"] == ["u3"]
    assert flown["u1"]["energy_used"] > 0 and len(flown["u1"]["track"]) > 5
    # a linear model's units are the user's: without --energy-units no energy, and a note
    assert main(["events", str(scn), str(pln), "--round", "1", "--from-log",
                 str(tmp_path / "u1.tlog"), "-o", str(tmp_path / "bare.json")]) == 0
    assert "energy_used and battery left out" in capsys.readouterr().err
    bare = json.loads((tmp_path / "bare.json").read_text())["events"]
    assert all("energy_used" not in e and e["type"] != "battery" for e in bare)
    track = np.array(flown["u1"]["track"])
    assert np.hypot(*(track[0] - s.depot_xy[0])) < 1.0  # placed at the depot
    done = replan(read_scenario(scn), plan, events_from_dict(doc), seed=0)
    assert check_plan(done.scenario, done.result.plan).ok
    assert done.scenario.available[2, 1:].sum() == 0  # u3 flies no more


def test_the_wind_the_logs_measured_becomes_the_forecast_of_the_rounds_left(tmp_path, capsys):
    """--wind-from-logs: the logs' wind estimates in the air (time-weighted over
    both logs, gusts around 3 m/s east and 2 m/s south) become a wind event for
    rounds 2-3, with --wind-error-mps members around it; replan plans in it."""
    from earlybird.check import check_plan
    from earlybird.io.formats import read_scenario, write_plan, write_scenario
    from earlybird.model.generate import generate_scenario
    from earlybird.model.wind import RoundWind, WindVector
    from earlybird.operations.replan import events_from_dict, replan
    from earlybird.solvers import solve

    s = generate_scenario("fig1", seed=3, targets=40, drones=2, rounds=3)
    result = solve(s, "gap")
    scn, pln = tmp_path / "s.json", tmp_path / "p.json"
    write_scenario(s, scn)
    write_plan(result, s, pln)
    rng = np.random.default_rng(1)
    logs = []
    for u in range(2):
        t, xy, v, p, air = _fly(s, u, list(result.plan.tours[u][0]))
        gusts = np.array([3.0, -2.0]) + 0.5 * rng.standard_normal((len(t), 2))
        logs.append(tmp_path / f"u{u + 1}.tlog")
        write_tlog(logs[-1], t, xy, v, power_w=p, armed=air, wind=gusts, system_id=u + 1)
    out = tmp_path / "events.json"
    assert main(["events", str(scn), str(pln), "--round", "1", "--from-log",
                 *map(str, logs), "--wind-from-logs", "--wind-error-mps", "1",
                 "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "1 wind" in printed and "wind: the logs measured 3.6 m/s from" in printed
    assert "the rounds left are planned in it" in printed
    (event,) = [e for e in json.loads(out.read_text())["events"] if e["type"] == "wind"]
    measured = WindVector(event["wind"]["speed_mps"], event["wind"]["from_deg"])
    assert measured.velocity == pytest.approx((3.0, -2.0), abs=0.15)
    members = [WindVector(m["speed_mps"], m["from_deg"]) for m in event["wind"]["ensemble"]]
    assert members == pytest.approx(list(RoundWind(measured).spread(1.0).ensemble))
    done = replan(read_scenario(scn), result.plan,
                  events_from_dict(json.loads(out.read_text())), seed=0)
    assert done.scenario.wind.at(1).nominal == measured
    assert len(done.scenario.wind.at(2).ensemble) == 8
    assert done.scenario.wind.at(0).nominal.speed_mps == 0  # round 1 keeps what it had
    assert check_plan(done.scenario, done.result.plan).ok
    # an error with nothing to spread, and logs that estimate no wind: one line each
    assert main(["events", str(scn), str(pln), "--round", "1", "--from-log", str(logs[0]),
                 "--wind-error-mps", "1", "-o", str(out)]) == 2
    assert "needs --wind-from-logs" in capsys.readouterr().err
    t, xy, v, p, air = _fly(s, 0, list(result.plan.tours[0][0]))
    write_tlog(tmp_path / "calm.tlog", t, xy, v, power_w=p, armed=air, system_id=1)
    assert main(["events", str(scn), str(pln), "--round", "1", "--from-log",
                 str(tmp_path / "calm.tlog"), "--wind-from-logs", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "less than 10 s of wind estimates in the air" in err


def test_events_from_logs_refuse_what_they_cannot_place(tmp_path, capsys):
    from earlybird.io.formats import write_plan, write_scenario
    from earlybird.model.generate import generate_scenario
    from earlybird.solvers import solve

    s = generate_scenario("fig1", seed=3, targets=10, drones=2, rounds=2)
    result = solve(s, "gap")
    write_scenario(s, tmp_path / "s.json")
    write_plan(result, s, tmp_path / "p.json")
    t, xy, v, p, air = _fly(s, 0, list(result.plan.tours[0][0]))
    write_tlog(tmp_path / "x.tlog", t, xy, v, power_w=p, armed=air, system_id=42)
    base = ["events", str(tmp_path / "s.json"), str(tmp_path / "p.json"), "--round", "1",
            "--from-log", str(tmp_path / "x.tlog"), "-o", str(tmp_path / "e.json")]
    assert main(base) == 2
    assert "which drone flew it?" in capsys.readouterr().err
    assert main([*base, "--drone", "nobody=" + str(tmp_path / "x.tlog")]) == 2
    assert "unknown drone 'nobody'" in capsys.readouterr().err
    assert main([*base, "--drone", "u1"]) == 2
    assert "--drone: expected ID=LOG" in capsys.readouterr().err
    assert main([*base[:4], "9", *base[5:], "--drone", "u1=" + str(tmp_path / "x.tlog")]) == 2
    assert "--round: must be in [1, 2], got 9" in capsys.readouterr().err


def _write_dataflash(path, t, xy, v, power, armed, wind=(0.0, 0.0), sysid=1, volts=22.2,
                     no_current=()):
    """An ArduPilot DataFlash log as the autopilot writes one: FMT messages
    describing BAT, XKF1, XKF2, ARM and PARM, then the samples (0xA3 0x95
    and the type before each message)."""
    import struct

    def fmt(type_id, name, form, columns):
        size = 3 + struct.calcsize("<" + form.replace("n", "4s").replace("N", "16s")
                                   .replace("Z", "64s"))
        return (bytes([0xA3, 0x95, 0x80]) + struct.pack("<BB4s16s64s", type_id, size,
                name.encode(), form.encode(), columns.encode()))

    out = bytearray()
    out += fmt(0x80, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")
    out += fmt(130, "BAT", "QBffffff", "TimeUS,Inst,Volt,VoltR,Curr,CurrTot,EnrgTot,Temp")
    out += fmt(131, "XKF1", "QBffffffff", "TimeUS,C,Roll,Pitch,Yaw,VN,VE,PN,PE,PD")
    out += fmt(132, "XKF2", "QBff", "TimeUS,C,VWN,VWE")
    out += fmt(133, "ARM", "QB", "TimeUS,ArmState")
    out += fmt(134, "PARM", "QNf", "TimeUS,Name,Value")
    out += bytes([0xA3, 0x95, 134]) + struct.pack("<Q16sf", 1, b"SYSID_THISMAV", sysid)
    used = np.concatenate(([0.0], np.cumsum(np.diff(t) * 0.5 * (power[1:] + power[:-1]))))
    state = None
    for k in range(len(t)):
        us = 1_000_000 + int(round(t[k] * 1e6))
        if armed[k] != state:
            state = armed[k]
            out += bytes([0xA3, 0x95, 133]) + struct.pack("<QB", us, int(state))
        amps = power[k] / volts if k not in no_current else float("nan")
        out += bytes([0xA3, 0x95, 130]) + struct.pack(
            "<QBffffff", us, 0, volts, volts, amps, used[k] / 3.6 / volts, used[k] / 3600, 25)
        out += bytes([0xA3, 0x95, 131]) + struct.pack(
            "<QBffffffff", us, 0, 0, 0, 0, v[k, 1], v[k, 0], xy[k, 1], xy[k, 0],
            -10.0 if armed[k] else 0.0)
        out += bytes([0xA3, 0x95, 132]) + struct.pack("<QBff", us, 0, wind[1], wind[0])
    path.write_bytes(bytes(out))


def test_calibrate_reads_ardupilot_dataflash_logs(tmp_path):
    a_w, b = 200.0, 30.0
    t, xy, v, p, air = _survey(8, 12, _linear_power(a_w, b))
    _write_dataflash(tmp_path / "f.bin", t, xy, v, p, air, wind=(1.5, -0.5), sysid=3)
    log = read_log(tmp_path / "f.bin")
    assert log.kind == "dataflash" and log.system_id == 3
    assert np.allclose(np.nanmedian(log.wind, axis=0), (1.5, -0.5), atol=1e-4)
    from earlybird.operations.calibrate import calibrate

    cal = calibrate([log])
    assert cal.linear["hover_cost"] == pytest.approx(a_w / 3600, rel=0.05)
    assert cal.linear["distance_cost"] == pytest.approx(b / 3600, rel=0.05)
    (tmp_path / "bad.bin").write_bytes(b"\x00\x01" * 50)
    with pytest.raises(InputError, match="bad.bin: not an ArduPilot DataFlash log"):
        read_log(tmp_path / "bad.bin")


def _air_linear_power(a_w, b_j_per_m, wind):
    """Hover at a_w; moving, b joules per metre through the air (formats.md's
    linear model in wind)."""
    wind = np.asarray(wind, dtype=float)
    return lambda v: np.where(np.hypot(*v.T) < 1, a_w, b_j_per_m * np.hypot(*(v - wind).T))


def test_in_wind_calibrate_fits_per_metre_through_the_air(tmp_path):
    # a 5 m/s wind logged (WIND messages): the spec's linear model in wind charges
    # distance_cost per air metre, so that is what the fit must return
    wind = (3.0, 4.0)
    t, xy, v, p, air = _survey(7, 20, _air_linear_power(200.0, 20.0, wind))
    write_tlog(tmp_path / "w.tlog", t, xy, v, power_w=p, armed=air, wind=np.array(wind))
    from earlybird.operations.calibrate import calibrate, report

    cal = calibrate([read_log(tmp_path / "w.tlog")])
    assert cal.distance_basis == "air"
    assert cal.linear["distance_cost"] == pytest.approx(20.0 / 3600, rel=0.01)
    assert cal.fit["linear"]["r2"] > 0.99
    assert all(abs(row["linear_error_pct"]) < 2 for row in cal.validation)
    # hover and forward flight are there: a rotary-wing profile, not "no hover"
    assert cal.rotary_wing is not None
    assert "through the air" in report(cal)
    # the same flight with no wind in the log: per ground metre, and said so
    write_tlog(tmp_path / "g.tlog", t, xy, v, power_w=p, armed=air)
    blind = calibrate([read_log(tmp_path / "g.tlog")])
    assert blind.distance_basis == "ground"
    assert any("no wind estimate" in n for n in blind.notes)


def test_missing_current_samples_are_skipped_not_counted_as_zero(tmp_path):
    # BAT.Curr NaN in every third sample: the energy is read between the others
    a_w, b = 200.0, 30.0
    t, xy, v, p, air = _survey(8, 12, _linear_power(a_w, b))
    _write_dataflash(tmp_path / "f.bin", t, xy, v, p, air, no_current=set(range(0, len(t), 3)))
    log = read_log(tmp_path / "f.bin")
    true_wh = float(np.sum(np.diff(t) * 0.5 * (p[1:] + p[:-1]))) / 3600
    assert log.used_wh[-1] == pytest.approx(true_wh, rel=0.01)
    assert any("BAT.Curr" in n and "33 %" in n for n in log.notes)
    from earlybird.operations.calibrate import calibrate

    cal = calibrate([log])
    assert cal.linear["hover_cost"] == pytest.approx(a_w / 3600, rel=0.05)
    assert any("BAT.Curr" in n for n in cal.notes)


def _round_setup(tmp_path):
    from earlybird.io.formats import write_plan, write_scenario
    from earlybird.model.generate import generate_scenario
    from earlybird.solvers import solve

    s = generate_scenario("fig1", seed=3, targets=30, drones=2, rounds=3)
    result = solve(s, "gap")
    write_scenario(s, tmp_path / "s.json")
    write_plan(result, s, tmp_path / "p.json")
    base = ["events", str(tmp_path / "s.json"), str(tmp_path / "p.json"), "--round", "1",
            "-o", str(tmp_path / "e.json")]
    return s, result.plan, base


def test_a_wind_from_logs_needs_airborne_estimates(tmp_path, capsys):
    # a ground test: armed, carried about for 40 s, the estimator's wind all zeros
    s, plan, base = _round_setup(tmp_path)
    t = np.arange(0, 40, 0.2)
    v = np.tile([0.6, 0.0], (len(t), 1))
    xy = np.cumsum(v * 0.2, axis=0)
    write_tlog(tmp_path / "g.tlog", t, xy, v, power_w=np.full(len(t), 5.0), wind=(0.0, 0.0))
    assert main([*base, "--from-log", str(tmp_path / "g.tlog"), "--wind-from-logs"]) == 2
    assert "less than 10 s of wind estimates" in capsys.readouterr().err


def test_a_log_is_anchored_at_its_home_not_its_first_sample(tmp_path, capsys):
    # the log starts 40 m east of home (the estimator's origin is not home) and
    # ends at home: not lost
    s, plan, base = _round_setup(tmp_path)
    flight = list(plan.tours[0][0])
    t, xy, v, p, air = _fly(s, 0, flight)
    shift = np.array([40.0, 0.0])
    write_tlog(tmp_path / "h.tlog", t[20:], xy[20:] + shift, v[20:], power_w=p[20:],
               armed=air[20:], home=shift)
    assert main([*base, "--from-log", str(tmp_path / "h.tlog")]) == 0
    events = json.loads((tmp_path / "e.json").read_text())["events"]
    assert not any(e["type"] == "drone_lost" for e in events)
    # placed by its first sample instead, it would end 40 m and more from the depot
    from earlybird.io.flightlogs import read_log

    assert read_log(tmp_path / "h.tlog").home_xy == pytest.approx(shift)


def test_a_log_far_outside_the_scenario_is_refused(tmp_path, capsys):
    s, plan, base = _round_setup(tmp_path)
    t, xy, v, p, air = _fly(s, 0, list(plan.tours[0][0]))
    write_tlog(tmp_path / "far.tlog", t, xy + np.array([3e6, 0.0]), v, power_w=p, armed=air,
               home=(0.0, 0.0))
    assert main([*base, "--from-log", str(tmp_path / "far.tlog")]) == 2
    assert "km outside the scenario's targets and depots" in capsys.readouterr().err


def test_log_cases_that_were_silent(tmp_path, capsys):
    s, plan, base = _round_setup(tmp_path)
    t, xy, v, p, air = _fly(s, 0, list(plan.tours[0][0]))
    write_tlog(tmp_path / "a.tlog", t, xy, v, power_w=p, armed=air, system_id=1)
    # the same log twice
    assert main([*base, "--from-log", str(tmp_path / "a.tlog"), str(tmp_path / "a.tlog"),
                 "--drone", f"u2={tmp_path / 'a.tlog'}"]) == 2
    err = capsys.readouterr().err
    assert "has two logs" in err or "the same flight as" in err
    import shutil

    shutil.copy(tmp_path / "a.tlog", tmp_path / "copy.tlog")
    from earlybird.io.flightlogs import read_log
    from earlybird.operations.calibrate import calibrate

    with pytest.raises(InputError, match="the same flight as"):
        calibrate([read_log(tmp_path / "a.tlog"), read_log(tmp_path / "copy.tlog")])
    # two vehicles' telemetry in one file
    write_tlog(tmp_path / "b.tlog", t, xy, v, power_w=p, armed=air, system_id=2)
    (tmp_path / "ab.tlog").write_bytes((tmp_path / "a.tlog").read_bytes()
                                       + (tmp_path / "b.tlog").read_bytes())
    with pytest.raises(InputError, match="holds 2 vehicles"):
        read_log(tmp_path / "ab.tlog")
    # a clock that runs backwards (a log spliced after itself)
    write_tlog(tmp_path / "later.tlog", t, xy, v, power_w=p, armed=air,
               start_us=1_700_000_000_000_000 + int(5e8))
    (tmp_path / "spliced.tlog").write_bytes((tmp_path / "later.tlog").read_bytes()
                                            + (tmp_path / "a.tlog").read_bytes())
    with pytest.raises(InputError, match="clock runs backwards"):
        read_log(tmp_path / "spliced.tlog")
    # a log that never left the ground: nothing inspected, not lost, and said so
    still = np.zeros_like(xy)
    write_tlog(tmp_path / "ground.tlog", t, still, still, power_w=p,
               armed=np.zeros(len(t), dtype=bool))
    assert main([*base, "--from-log", str(tmp_path / "ground.tlog")]) == 0
    assert "never left the ground" in capsys.readouterr().err
    events = json.loads((tmp_path / "e.json").read_text())["events"]
    assert [e["type"] for e in events] == ["flown"] and events[0]["inspected"] == []
    # u2's flight given as u1's: it inspected none of u1's targets, and that is said
    t2, xy2, v2, p2, air2 = _fly(s, 1, list(plan.tours[1][0]))
    write_tlog(tmp_path / "u2.tlog", t2, xy2 + (np.asarray(s.drones[1].depot)
                                               - np.asarray(s.drones[0].depot)), v2,
               power_w=p2, armed=air2)
    assert main([*base, "--from-log", str(tmp_path / "u2.tlog"), "--drone",
                 f"u1={tmp_path / 'u2.tlog'}"]) == 0
    assert "came within 10 m of none of its" in capsys.readouterr().err
    # logs of two vehicles in one calibration: said
    a_w, b = 200.0, 30.0
    for k, sysid in ((0, 1), (1, 3)):
        tt, xx, vv, pp, aa = _survey(k, 6, _linear_power(a_w, b))
        write_tlog(tmp_path / f"c{k}.tlog", tt, xx, vv, power_w=pp, armed=aa, system_id=sysid)
    cal = calibrate([read_log(tmp_path / "c0.tlog"), read_log(tmp_path / "c1.tlog")])
    assert any("come from 2 vehicles" in n for n in cal.notes)


def test_calibrate_bounds_its_window_before_any_work(tmp_path, capsys):
    t, xy, v, p, air = _survey(2, 4, _linear_power(150.0, 20.0))
    write_tlog(tmp_path / "w.tlog", t, xy, v, power_w=p, armed=air)
    for window in ("1e-4", "1e-6"):
        assert main(["calibrate", str(tmp_path / "w.tlog"), "--window", window]) == 2
        err = capsys.readouterr().err
        assert "--window: " in err and "shorter than two of the logs' samples" in err
    assert main(["calibrate", str(tmp_path / "w.tlog"), "--window", "600"]) == 2
    assert "fewer than 3 windows" in capsys.readouterr().err
    from earlybird.io.flightlogs import read_log
    from earlybird.operations.calibrate import calibrate

    with pytest.raises(InputError, match="window_s: "):
        calibrate([read_log(tmp_path / "w.tlog")], window_s=float("nan"))


def test_a_folder_or_a_file_of_zeros_is_one_line(tmp_path, capsys):
    (tmp_path / "adir.tlog").mkdir()
    assert main(["calibrate", str(tmp_path / "adir.tlog")]) == 2
    assert "adir.tlog: a folder, not a flight log" in capsys.readouterr().err
    (tmp_path / "zeros.tlog").write_bytes(bytes(2_000_000))
    assert main(["calibrate", str(tmp_path / "zeros.tlog")]) == 2
    assert "zeros.tlog: no MAVLink frame" in capsys.readouterr().err


def test_calibrate_fits_climb_and_descent_costs_from_logs_that_climb(tmp_path, capsys):
    """Legs that climb and descend (terrain), power linear in hover seconds,
    metres, metres climbed and metres descended: each cost comes back."""
    a_w, b, c, d = 180.0, 25.0, 60.0, 8.0  # W hovering; J per metre, climbed, descended
    rng = np.random.default_rng(7)
    hz = 5
    t, xy, v, z, air = [0.0], [np.zeros(2)], [np.zeros(2)], [0.0], [False]

    def add(seconds, vel, climb=0.0, armed=True):
        for _ in range(int(seconds * hz)):
            t.append(t[-1] + 1 / hz)
            xy.append(xy[-1] + np.asarray(vel) / hz)
            v.append(np.asarray(vel, float))
            z.append(z[-1] + climb / hz)
            air.append(armed)

    add(10, (0, 0), armed=False)
    add(20, (0, 0), climb=3.0)  # the take-off: 60 m up
    while t[-1] < 20 * 60:
        heading, speed = rng.uniform(0, 2 * np.pi), rng.uniform(4, 14)
        climb = float(np.clip(rng.normal(0, 1.5), -2.5, 2.5)) if z[-1] > 20 else 1.5
        add(rng.uniform(15, 40), (speed * np.cos(heading), speed * np.sin(heading)), climb)
        add(rng.uniform(5, 20), (0, 0))
    add(z[-1] / 3.0, (0, 0), climb=-3.0)  # landing
    add(10, (0, 0), armed=False)
    t, xy, v, z, air = (np.array(x) for x in (t, xy, v, z, air))
    rate = np.gradient(z, t)
    speed = np.hypot(*v.T)
    power = np.where(air, np.where(speed < 1, a_w, b * speed) + c * np.maximum(rate, 0)
                     + d * np.maximum(-rate, 0), 0.0)
    write_tlog(tmp_path / "hills.tlog", t, xy, v, power_w=power, armed=air, altitude=z)
    out = tmp_path / "profile.json"
    assert main(["calibrate", str(tmp_path / "hills.tlog"), "--units", "J", "-o",
                 str(out)]) == 0
    linear = json.loads(out.read_text())["linear"]
    assert linear["climb_cost"] == pytest.approx(c, rel=0.1)
    assert linear["descent_cost"] == pytest.approx(d, rel=0.25)
    assert linear["distance_cost"] == pytest.approx(b, rel=0.05)
    assert "climb_cost" in capsys.readouterr().out
    from earlybird.model.energy import energy_model_from_dict

    assert energy_model_from_dict(linear).climb_cost == pytest.approx(c, rel=0.1)
    # the same flight at one height: too little climbing, said, no climb terms
    write_tlog(tmp_path / "flat.tlog", t, xy, v, power_w=np.where(
        air, np.where(speed < 1, a_w, b * speed), 0.0), armed=air)
    from earlybird.operations.calibrate import calibrate

    flat = calibrate([read_log(tmp_path / "flat.tlog")])
    assert "climb_cost" not in flat.linear
    assert any("too little to fit climb_cost" in n for n in flat.notes)


def test_calibrate_fits_the_rotary_wing_climb_term_from_flights_over_terrain(tmp_path):

    from earlybird.io.flightlogs import simulate_flight
    from earlybird.operations.calibrate import calibrate
    from earlybird.solvers import solve
    from tests.model.test_terrain import _hilly

    truth = RotaryWingEnergy(efficiency=0.6)
    s = _hilly(6, targets=40, battery=2500.0)
    plan = solve(s, "gap").plan
    logs = []
    for k, (u, _, flight) in enumerate(plan.flights()[:3]):
        flown = simulate_flight(s, u, flight, hz=2.0, airframe=truth)
        write_tlog(tmp_path / f"f{k}.tlog", flown["t"], flown["xy"], flown["velocity"],
                   power_w=flown["power_w"], armed=flown["armed"], wind=flown["wind"],
                   altitude=flown["altitude"])
        logs.append(read_log(tmp_path / f"f{k}.tlog"))
    cal = calibrate(logs)
    assert cal.rotary_wing is not None
    assert cal.rotary_wing["climb_efficiency"] == pytest.approx(0.6, rel=0.1)
    fitted = RotaryWingEnergy(**{k: v for k, v in cal.rotary_wing.items()
                                 if k not in ("model", "fitted_power_w")})
    assert fitted.climb_costs(s.drones[0])[0] == pytest.approx(
        truth.climb_costs(s.drones[0])[0], rel=0.1)
