"""A mission in progress: rounds_available, release_round, fixed_rounds, events
and replanning (formats.md, "Optional keys: a mission in progress")."""

from __future__ import annotations

import copy
import json
from dataclasses import replace

import pytest

from earlybird.check import Kind, check_plan
from earlybird.cli import main
from earlybird.errors import InputError
from earlybird.io.formats import (
    plan_to_dict,
    read_plan_dict,
    read_scenario,
    scenario_from_dict,
    scenario_to_dict,
    write_plan,
    write_scenario,
)
from earlybird.model.generate import generate_scenario
from earlybird.model.metrics import compute_metrics
from earlybird.model.scenario import Target
from earlybird.operations.replan import apply_events, events_from_dict, replan
from earlybird.solvers import SOLVERS, solve


def _mission(seed=3, targets=60):
    """fig1-like: several rounds matter; one drone joins late, one leaves
    early, a few targets are known only from round 2."""
    s = generate_scenario("fig1", seed=seed, targets=targets, rounds=5)
    drones = list(s.drones)
    drones[0] = replace(drones[0], rounds_available=(2, 5))
    drones[2] = replace(drones[2], rounds_available=(1, 2))
    late = tuple(replace(t, release_round=2 + k % 3) for k, t in enumerate(s.targets[:8]))
    return replace(s, drones=tuple(drones), targets=late + s.targets[8:])


@pytest.mark.parametrize("method", sorted(SOLVERS))
def test_every_solver_keeps_windows_and_releases(method):
    s = _mission()
    result = solve(s, method, seed=2)
    report = check_plan(s, plan_to_dict(result, s))
    assert report.ok, report.violations
    for u, rounds in enumerate(result.plan.tours):
        for k, flight in enumerate(rounds):
            if flight:
                assert s.available[u, k]
                assert all(s.release[i] <= k + 1 for i in flight)
    assert result.objective > 0


def test_checker_flags_windows_and_releases_but_not_facts():
    s = _mission()
    early = s.targets[0]  # released in round 2
    data = plan_to_dict(solve(s, "gap"), s)
    data["tours"][0]["rounds"] = [[early.id]]  # drone 0 flies round 1: outside [2, 5]
    data.pop("metrics")
    kinds = {v.kind for v in check_plan(s, data).problems}
    assert Kind.MISSION in kinds
    # the same as a recorded fact (fixed_rounds 1) is accepted: facts are not re-checked
    data["fixed_rounds"] = 1
    data["metrics"] = compute_metrics(
        s, [[[0]], [], []]).to_dict()
    data["tours"] = [{"drone": s.drones[0].id, "rounds": [[early.id]]}]
    assert check_plan(s, data).ok, check_plan(s, data).violations


def test_mission_keys_round_trip(tmp_path):
    s = _mission()
    path = tmp_path / "m.json"
    write_scenario(s, path)
    data = json.loads(path.read_text())
    assert data["drones"][0]["rounds_available"] == [2, 5]
    assert data["targets"][0]["release_round"] == 2 and "release_round" not in data["targets"][9]
    assert scenario_to_dict(read_scenario(path)) == data


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d["drones"][0].update(rounds_available=[0, 3]), r"rounds_available must be"),
    (lambda d: d["drones"][0].update(rounds_available=[2, 9]), r"ends after round 5"),
    (lambda d: d["drones"][0].update(rounds_available="all"), r"expected \[first, last\]"),
    (lambda d: d["targets"][0].update(release_round=6), r"release_round 6 is after the last"),
    (lambda d: d["targets"][0].update(release_round=0), r"release_round must be an integer"),
])
def test_bad_mission_keys_are_one_line(edit, message):
    data = scenario_to_dict(_mission())
    edit(data)
    with pytest.raises(InputError, match=message):
        scenario_from_dict(data, "m.json")


def _events(after, *events):
    return events_from_dict({"format": "earlybird.events/1", "after_round": after,
                             "events": list(events)}, "ev.json")


@pytest.fixture(scope="module")
def planned():
    s = generate_scenario("fig1", seed=4, targets=40, rounds=5)
    return s, solve(s, "ils", seed=1).plan


def test_replan_is_never_worse_than_the_old_plan_repaired(planned):
    s, plan = planned
    lost = s.drones[1].id
    first = plan.tours[0][0]
    for seed in range(3):
        events = _events(1, {"type": "drone_lost", "drone": lost},
                         {"type": "flown", "drone": s.drones[0].id, "round": 1,
                          "inspected": [s.targets[i].id for i in first[: len(first) // 2]]},
                         {"type": "targets_added", "targets": [
                             {"id": f"n{j}", "xy": [100.0 + 40 * j, 300.0], "value": 2.0}
                             for j in range(5)]})
        done = replan(s, plan, events, seed=seed)
        assert done.result.objective >= done.repaired_objective - 1e-9
        report = check_plan(done.scenario, plan_to_dict(done.result, done.scenario))
        assert report.ok, report.violations
        assert done.result.plan.fixed_rounds == 1
        # the flown round is the fact as reported: half of drone 0's first flight
        tours = done.result.plan.tours
        assert [done.scenario.targets[i].id for i in tours[0][0]] == [
            s.targets[i].id for i in first[: len(first) // 2]]
        assert all(len(r) <= 1 for r in [tours[1]])  # the lost drone flies no more
        # the aborted flight's missed targets are free again, and planned later
        missed = {s.targets[i].id for i in first[len(first) // 2:]}
        later = {done.scenario.targets[i].id for r in tours for f in r[1:] for i in f}
        assert missed <= later


def test_replan_leaves_its_inputs_alone(planned):
    s, plan = planned
    before_s, before_p = copy.deepcopy(scenario_to_dict(s)), copy.deepcopy(plan_to_dict(plan, s))
    replan(s, plan, _events(2, {"type": "targets_cancelled", "ids": [s.targets[5].id]}))
    assert scenario_to_dict(s) == before_s and plan_to_dict(plan, s) == before_p


def test_stable_keeps_next_flights_unless_a_change_pays(planned):
    s, plan = planned
    events = _events(1, {"type": "targets_added", "targets": [
        {"id": "n1", "xy": [300.0, 300.0], "value": 1.0}]})
    huge = replan(s, plan, events, stable=1e9)
    assert huge.kept_next
    assert all(not a and not b for a, b in huge.changes.values())
    free = replan(s, plan, events, stable=0.0)
    assert free.result.objective >= huge.result.objective - 1e-9


def test_reserve_leaves_that_share_of_every_battery(planned):
    s, plan = planned
    done = replan(s, plan, _events(1), reserve=0.25)
    from earlybird.model.metrics import flight_stats

    for u, k, flight in done.result.plan.flights():
        if k >= 1:
            energy = flight_stats(done.scenario, u, flight).energy
            assert energy <= 0.75 * s.drones[u].battery + 1e-6


@pytest.mark.parametrize(("events", "message"), [
    (lambda s, p: _events(1, {"type": "drone_lost", "drone": "ghost"}),
     r"ev.json: events\[0\] \(drone_lost\): unknown drone 'ghost'"),
    (lambda s, p: _events(1, {"type": "flown", "drone": s.drones[0].id, "round": 1,
                              "inspected": ["nope"]}),
     r"events\[0\] \(flown\): unknown target 'nope'"),
    (lambda s, p: _events(0), r"after_round: must be in \[1, 5\], got 0"),
    (lambda s, p: _events(6), r"after_round: must be in \[1, 5\], got 6"),
    (lambda s, p: _events(1, {"type": "flown", "drone": s.drones[0].id, "round": 1,
                              "inspected": [s.targets[p.tours[2][0][0]].id]}),
     r"was not planned in drone 'u1''s round 1 flight \(--allow-unplanned accepts it\)"),
    (lambda s, p: _events(1, {"type": "targets_added", "targets": [{"id": s.targets[0].id,
                                                                    "xy": [0, 0]}]}),
     r"events\[0\] \(targets_added\): target id 't1' exists already"),
    (lambda s, p: _events(1, {"type": "drone_added", "drone": {
        "id": s.drones[0].id, "depot": [0, 0], "battery": 10, "speed_mps": 5}}),
     r"drone id 'u1' exists already"),
    (lambda s, p: _events(1, {"type": "battery", "drone": s.drones[0].id, "battery": -5}),
     r"events\[0\] \(battery\): battery: must be a finite number > 0, got -5"),
    (lambda s, p: _events(1, {"type": "battery", "drone": s.drones[0].id,
                              "battery": float("nan")}), r"battery: must be a finite number"),
    (lambda s, p: _events(1, {"type": "targets_cancelled", "ids": ["ghost"]}),
     r"events\[0\] \(targets_cancelled\): unknown target 'ghost'"),
    (lambda s, p: _events(5), r"after_round: 5 is the mission's last round: nothing is left"),
    (lambda s, p: _events(1, {"type": "drone_lost", "drone": "u2"},
                          {"type": "drone_lost", "drone": "u2"}),
     r"events\[1\] \(drone_lost\): drone 'u2' is reported lost twice"),
    (lambda s, p: _events(1, {"type": "drone_lost", "drone": "u2"},
                          {"type": "battery", "drone": "u2", "battery": 100.0}),
     r"events\[1\] \(battery\): drone 'u2' is lost \(an earlier event\)"),
    (lambda s, p: _events(1, {"type": "targets_cancelled", "ids": ["t3", "t4", "t3"]}),
     r"events\[0\] \(targets_cancelled\): target 't3' is cancelled twice"),
])
def test_bad_events_are_one_line(planned, events, message):
    s, plan = planned
    with pytest.raises(InputError, match=message) as info:
        apply_events(s, plan, events(s, plan))
    assert "\n" not in str(info.value)


def test_a_drone_lost_at_an_earlier_replan_cannot_be_lost_again(planned):
    s, plan = planned
    done = replan(s, plan, _events(1, {"type": "drone_lost", "drone": "u2"}))
    again = _events(2, {"type": "drone_lost", "drone": "u2"})
    with pytest.raises(InputError, match=r"drone 'u2' flies no more after round 1"):
        apply_events(done.scenario, done.result.plan, again)
    battery = _events(2, {"type": "battery", "drone": "u2", "battery": 50.0})
    with pytest.raises(InputError, match=r"drone 'u2' flies no more after round 1"):
        apply_events(done.scenario, done.result.plan, battery)


def test_a_target_inspected_twice_is_refused(planned):
    s, plan = planned
    tid = s.targets[plan.tours[0][0][0]].id
    events = _events(1, {"type": "flown", "drone": s.drones[2].id, "round": 1,
                         "inspected": [tid]})  # drone 0's flight stays as planned
    with pytest.raises(InputError, match=rf"target '{tid}' inspected twice: drone 'u1' "
                                         r"round 1 and drone 'u3' round 1"):
        apply_events(s, plan, events, allow_unplanned=True)


def test_unplanned_targets_are_accepted_when_asked(planned):
    s, plan = planned
    other = s.targets[plan.tours[2][0][0]].id
    rest = [s.targets[i].id for i in plan.tours[2][0][1:]]
    applied = apply_events(s, plan, _events(1, {"type": "flown", "drone": s.drones[0].id,
                                                "round": 1, "inspected": [other]},
                                            {"type": "flown", "drone": s.drones[2].id,
                                             "round": 1, "inspected": rest}),
                           allow_unplanned=True)
    assert [applied.scenario.targets[i].id for i in applied.history[0][0]] == [other]


def test_events_after_the_plans_fixed_rounds_only(planned):
    s, plan = planned
    done = replan(s, plan, _events(2))
    with pytest.raises(InputError, match=r"the plan has 2 rounds flown already"):
        apply_events(done.scenario, done.result.plan, _events(1))


def test_a_mission_round_by_round_from_the_command_line(tmp_path, capsys):
    s = generate_scenario("fig1", seed=5, targets=40, rounds=4)
    scn, plan = tmp_path / "s0.json", tmp_path / "p0.json"
    write_scenario(s, scn)
    assert main(["plan", str(scn), "-o", str(plan)]) == 0
    for k in (1, 2):
        data = read_plan_dict(plan)
        current = read_scenario(scn)
        lost = current.drones[k].id
        events = {"format": "earlybird.events/1", "after_round": k, "events": [
            {"type": "drone_lost", "drone": lost},
            {"type": "targets_added", "targets": [{"id": f"r{k}", "xy": [300.0, 200.0]}]}]}
        ev = tmp_path / f"ev{k}.json"
        ev.write_text(json.dumps(events))
        new_scn, new_plan = tmp_path / f"s{k}.json", tmp_path / f"p{k}.json"
        assert main(["replan", str(scn), str(plan), str(ev), "-o", str(new_plan),
                     "--scenario-out", str(new_scn)]) == 0
        out = capsys.readouterr().out
        assert f"next flights (round {k + 1}):" in out and "the old plan repaired" in out
        assert main(["check", str(new_scn), str(new_plan)]) == 0
        after = read_plan_dict(new_plan)
        assert after["fixed_rounds"] == k
        # the rounds already flown are kept as they were
        for old, new in zip(data["tours"], after["tours"], strict=False):
            assert new["rounds"][: k - 1] == old["rounds"][: k - 1]
        scn, plan = new_scn, new_plan
        capsys.readouterr()
    assert main(["export", str(scn), str(plan), "--format", "wpl", "--origin", "2.35,48.85",
                 "-o", str(tmp_path / "missions")]) == 0
    written = sorted(p.name for p in (tmp_path / "missions").iterdir())
    assert written and all("round01" not in n and "round02" not in n for n in written)
    final = read_scenario(scn)
    assert final.drones[1].rounds_available == (1, 1)
    assert [t.id for t in final.targets][-2:] == ["r1", "r2"]
    assert final.targets[-1].release_round == 3


def test_replan_refuses_an_output_that_is_an_input(tmp_path, planned, capsys):
    s, plan = planned
    scn, p = tmp_path / "s.json", tmp_path / "p.json"
    write_scenario(s, scn)
    write_plan(plan, s, p)
    ev = tmp_path / "ev.json"
    ev.write_text(json.dumps({"format": "earlybird.events/1", "after_round": 1, "events": []}))
    assert main(["replan", str(scn), str(p), str(ev), "-o", str(p),
                 "--scenario-out", str(tmp_path / "s2.json")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_added_target_ids_must_be_new_across_events(planned):
    s, plan = planned
    with pytest.raises(InputError, match="exists already"):
        apply_events(s, plan, _events(1, {"type": "targets_added", "targets": [
            {"id": "x", "xy": [1, 1]}, {"id": "x", "xy": [2, 2]}]}))


def test_history_targets_are_never_planned_again(planned):
    s, plan = planned
    done = replan(s, plan, _events(2))
    flown = {i for r in done.result.plan.tours for f in r[:2] for i in f}
    later = [i for r in done.result.plan.tours for f in r[2:] for i in f]
    assert flown.isdisjoint(later)
    target = Target("late", (10.0, 10.0))
    assert target.release_round == 1


def test_plan_reserve_keeps_that_share_of_every_battery(tmp_path, capsys):
    from earlybird.io.formats import plan_from_dict
    from earlybird.model.metrics import flight_stats

    s = generate_scenario("fig1", seed=6, targets=30, rounds=3)
    scn, p = tmp_path / "s.json", tmp_path / "p.json"
    write_scenario(s, scn)
    assert main(["plan", str(scn), "--reserve", "0.3", "-o", str(p)]) == 0
    data = read_plan_dict(p)
    assert data["reserve"] == 0.3
    plan = plan_from_dict(data, s)
    assert plan.flights()
    for u, _, flight in plan.flights():
        assert flight_stats(s, u, flight).energy <= 0.7 * s.drones[u].battery + 1e-6
    assert main(["check", str(scn), str(p)]) == 0
    assert main(["plan", str(scn), "--reserve", "1.5", "-o", str(p)]) == 2
    assert "--reserve: must be in [0, 1)" in capsys.readouterr().err


def test_a_zone_drawn_over_a_flown_flight_keeps_history_finite(planned):
    """A no-fly zone drawn after round 1 over targets round 1 inspected:
    those flights were flown before it existed, so their blocked legs count
    at their straight length (finite metrics, the checker accepts the
    replan), while planned flights must go around it."""
    from earlybird.model.airspace import Airspace, Zone

    s, plan = planned
    first = [i for r in plan.tours for i in (r[0] if r else ())]
    x, y = s.target_xy[first[0]]  # a zone around a target inspected in round 1
    zone = Zone(id="fire", polygon=((x - 30, y - 30), (x + 30, y - 30), (x + 30, y + 30),
                                    (x - 30, y + 30)))
    zoned = replace(s, airspace=Airspace(no_fly=(zone,)))
    assert first[0] in zoned.blocked_targets
    history = [list(r[:1]) for r in plan.tours]
    straight = compute_metrics(s, history)
    flown = compute_metrics(zoned, history, fixed_rounds=1)
    assert flown.energy_total == pytest.approx(straight.energy_total, rel=0.2)
    assert compute_metrics(zoned, history).energy_total == float("inf")  # as if planned
    done = replan(zoned, replace(plan, fixed_rounds=0), _events(1), seed=1)
    data = plan_to_dict(done.result, done.scenario)
    assert all(v == v and v != float("inf") for k, v in data["metrics"].items()
               if isinstance(v, float))
    report = check_plan(done.scenario, data)
    assert report.ok, report.violations
    later = {i for r in done.result.plan.tours for f in r[1:] for i in f}
    assert not later & set(zoned.blocked_targets)  # nothing planned inside the zone
    # a planned flight (not a fact) through the zone is still refused
    bad = plan_to_dict(plan, s)
    assert any(v.kind is Kind.AIRSPACE for v in check_plan(zoned, bad).problems)
