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
    assert np.isfinite(log.xy).any() and 0 < np.nanmean(log.power_w) < 50  # 23 V, < 1 A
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
                 f"u3={tmp_path / 'u3.tlog'}", "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    flown = {e["drone"]: e for e in doc["events"] if e["type"] == "flown"}
    ids = lambda f: [s.targets[i].id for i in f]  # noqa: E731
    assert flown["u1"]["inspected"] == ids(flights[0])  # in the order flown
    assert flown["u2"]["inspected"] == ids(flights[1][:2])
    assert flown["u3"]["inspected"] == ids(flights[2][:3])
    assert [e["drone"] for e in doc["events"] if e["type"] == "drone_lost"] == ["u3"]
    assert flown["u1"]["energy_used"] > 0 and len(flown["u1"]["track"]) > 5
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
    assert err.count("\n") == 1 and "no log estimates the wind in the air" in err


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


def _write_dataflash(path, t, xy, v, power, armed, wind=(0.0, 0.0), sysid=1, volts=22.2):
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
        amps = power[k] / volts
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
