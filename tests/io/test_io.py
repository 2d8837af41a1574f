"""File formats: round trips, and one-line errors naming file, field and value."""

import json
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from earlybird.errors import InputError
from earlybird.io.formats import (
    plan_from_dict,
    plan_to_dict,
    read_plan_dict,
    read_scenario,
    scenario_from_dict,
    scenario_to_dict,
    write_plan,
    write_scenario,
)
from earlybird.solvers import solve
from tests.conftest import random_scenario


def _scenario_dict():
    return scenario_to_dict(random_scenario(0, targets=4, drones=2))


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from(["ac", "tc", (3.0, 2.0, 2.0)]),
       st.booleans())
def test_scenario_write_then_read_gives_the_same_object(tmp_path_factory, seed, weights, values):
    s = random_scenario(seed, targets=5, drones=2, weights=weights, values=values)
    path = tmp_path_factory.mktemp("s") / "s.json"
    write_scenario(s, path)
    assert read_scenario(path) == s


def test_plan_write_then_read_gives_the_same_plan(tmp_path):
    s = random_scenario(3, targets=15, drones=3)
    plan = solve(s).plan
    write_plan(plan, s, tmp_path / "p.json")
    again = plan_from_dict(read_plan_dict(tmp_path / "p.json"), s)
    assert again.tours == plan.tours and again.metrics == plan.metrics
    assert plan_to_dict(again, s) == json.loads((tmp_path / "p.json").read_text())


def _mutate(path_in_doc, value):
    data = _scenario_dict()
    *parents, last = path_in_doc
    node = data
    for key in parents:
        node = node[key]
    if value is KeyError:
        del node[last]
    else:
        node[last] = value
    return data


BAD = [
    (("drones", 0, "battery"), KeyError, "drones[0]: missing key 'battery'"),
    (("targets", 1, "xy"), "north", "targets[1].xy: expected [x, y], got 'north'"),
    (("targets", 1, "xy"), [1.0, float("nan")],
     "targets[1].xy[1]: expected a finite number, got nan"),
    (("drones", 1, "depot"), [float("inf"), 0],
     "drones[1].depot[0]: expected a finite number, got inf"),
    (("targets", 2, "id"), "t1", "duplicate id 't1'"),
    (("drones", 0, "battery"), -5, "drones[0]: drone 'u1': battery must be > 0, got -5.0"),
    (("drones", 0, "speed_mps"), 0, "speed_mps must be > 0, got 0.0"),
    (("drones", 0, "battery"), "7200", "drones[0].battery: expected a number, got '7200'"),
    (("rounds",), 0, "rounds: must be an integer >= 1, got 0"),
    (("rounds",), 2.5, "rounds: expected an integer, got 2.5"),
    (("targets", 0, "hover_s"), -1, "targets[0]: target 't1': hover_s must be >= 0, got -1.0"),
    (("targets", 0, "value"), -2, "value must be >= 0, got -2.0"),
    (("weights",), [1, 2, 3], "weights[1]: weights must be non-increasing"),
    (("weights",), [3, -1, -2], "weights[1]: must be a number >= 0, got -1.0"),
    (("weights",), [3, 2], "weights: needs one weight per round (3), got 2"),
    (("energy",), {"model": "cubic"},
     "energy.model: unknown model 'cubic' (known: linear, rotary-wing)"),
    (("energy",), {"model": "linear", "hover_cost": -1},
     "energy.hover_cost: must be a number >= 0"),
    (("targets",), [], "targets: a scenario needs at least one target"),
    (("drones",), [], "drones: a scenario needs at least one drone"),
    (("format",), "earlybird.scenario/2", "format: expected 'earlybird.scenario/1'"),
]


@pytest.mark.parametrize(("where", "value", "message"), BAD)
def test_bad_scenario_gives_one_line_naming_file_field_value(where, value, message):
    with pytest.raises(InputError) as info:
        scenario_from_dict(_mutate(where, value), source="scn.json")
    text = str(info.value)
    assert text.startswith("scn.json: ") and message in text and "\n" not in text


def test_invalid_json_names_the_line(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"format": "earlybird.scenario/1",\n "rounds": }')
    with pytest.raises(InputError, match=r"broken.json: not valid JSON \(line 2"):
        read_scenario(path)


def test_plan_with_unknown_ids_is_rejected_when_loaded():
    s = random_scenario(0, targets=4, drones=2)
    data = {"format": "earlybird.plan/1", "tours": [{"drone": "u1", "rounds": [["t99"]]}]}
    message = r"p.json: tours\[0\].rounds\[0\]\[0\]: unknown target 't99'"
    with pytest.raises(InputError, match=message):
        plan_from_dict(data, s, source="p.json")
    data["tours"][0]["drone"] = "u7"
    with pytest.raises(InputError, match=r"tours\[0\].drone: unknown drone 'u7'"):
        plan_from_dict(data, s, source="p.json")


def test_scenario_keys_this_version_cannot_honour_or_misspelt_are_refused(tmp_path):
    import warnings

    from earlybird.errors import InputError
    from earlybird.io.formats import scenario_from_dict, scenario_to_dict
    from earlybird.model.generate import generate_scenario
    from earlybird.validate import InputWarning

    base = scenario_to_dict(generate_scenario("fig1", targets=5, drones=2))
    cases = [
        (lambda d: d.update(terrain={"origin": [0, 0]}), "s.json: terrain.cell_m: required"),
        (lambda d: d["drones"][0].update(landing="dock"),
         "s.json: drones[0].landing: expected [x, y], got 'dock'"),
        (lambda d: d["drones"][1].update(max_airpseed_mps=12.0),
         "drones[1].max_airpseed_mps: unknown key (did you mean 'max_airspeed_mps'?)"),
        (lambda d: d["targets"][3].update(hoverr_s=2.0),
         "targets[3].hoverr_s: unknown key (did you mean 'hover_s'?)"),
        (lambda d: d["energy"].update(climb_cost=-4.0),
         "energy.climb_cost: must be a number >= 0, got -4.0"),
        (lambda d: d["energy"].update(climb_csot=4.0),
         "energy.climb_csot: unknown key (did you mean 'climb_cost'?)"),
        (lambda d: d.update(reharge_s=3.0), "reharge_s: unknown key (did you mean 'recharge_s'?)"),
    ]
    for change, message in cases:
        data = json.loads(json.dumps(base))
        change(data)
        with pytest.raises(InputError, match=re.escape(message)):
            scenario_from_dict(data, "s.json")
    # another tool's key: read, and said once
    data = json.loads(json.dumps(base))
    for t in data["targets"]:
        t["colour"] = "red"
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        scenario_from_dict(data, "s.json")
    said = [str(w.message) for w in seen if issubclass(w.category, InputWarning)]
    assert said == ["s.json: targets[0].colour: unknown key, ignored"]
