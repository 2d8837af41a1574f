"""Scenario validation: every bad field raises ValueError naming it and its value."""

import math

import numpy as np
import pytest

from earlybird.model.energy import LinearEnergy, energy_model_from_dict
from earlybird.model.scenario import Drone, Scenario, Target, round_weights


def _scenario(**changes):
    base = dict(
        drones=(Drone("u1", (0.0, 0.0), 100.0, 5.0),),
        targets=(Target("t1", (10.0, 0.0), 1.0, 1.0), Target("t2", (0.0, 10.0))),
        rounds=3,
    )
    base.update(changes)
    return Scenario(**base)


def test_ac_and_tc_weights_follow_eq_2_and_3():
    assert round_weights("ac", 4).tolist() == [4, 3, 2, 1]
    assert round_weights("tc", 3).tolist() == [1, 1, 1]
    assert _scenario(weights=(3, 3, 1)).round_weights.tolist() == [3, 3, 1]


@pytest.mark.parametrize(
    ("make", "fragment"),
    [
        (lambda: Drone("u1", (0.0, 0.0), 0.0, 5.0), "battery must be > 0, got 0.0"),
        (lambda: Drone("u1", (0.0, 0.0), -5.0, 5.0), "battery must be > 0, got -5.0"),
        (lambda: Drone("u1", (0.0, 0.0), 10.0, 0.0), "speed_mps must be > 0, got 0.0"),
        (lambda: Drone("u1", (math.nan, 0.0), 10.0, 1.0), "depot must be two finite"),
        (lambda: Drone("", (0.0, 0.0), 10.0, 1.0), "non-empty string"),
        (lambda: Target("t1", (0.0, math.inf)), "xy must be two finite"),
        (lambda: Target("t1", (0.0, 0.0), hover_s=-1.0), "hover_s must be >= 0, got -1.0"),
        (lambda: Target("t1", (0.0, 0.0), value=-2.0), "value must be >= 0, got -2.0"),
        (lambda: _scenario(rounds=0), "rounds: must be an integer >= 1, got 0"),
        (lambda: _scenario(rounds=2.5), "rounds: must be an integer >= 1, got 2.5"),
        (lambda: _scenario(drones=()), "drones: a scenario needs at least one drone"),
        (lambda: _scenario(targets=()), "targets: a scenario needs at least one target"),
        (lambda: _scenario(targets=(Target("t1", (0.0, 1.0)), Target("t1", (1.0, 1.0)))),
         "duplicate id 't1'"),
        (lambda: _scenario(weights=(1, 2, 0)), "weights[1]: weights must be non-increasing"),
        (lambda: _scenario(weights=(2, -1, -1)), "weights[1]: must be a number >= 0, got -1"),
        (lambda: _scenario(weights=(2, 1)), "needs one weight per round (3), got 2"),
        (lambda: _scenario(weights="avg"), "weights: must be 'ac', 'tc'"),
        (lambda: _scenario(recharge_s=-1.0), "recharge_s: must be >= 0, got -1.0"),
        (lambda: LinearEnergy(hover_cost=-1.0), "energy.hover_cost: must be a number >= 0"),
        (lambda: energy_model_from_dict({"model": "quadratic"}), "unknown model 'quadratic'"),
    ],
)
def test_bad_values_raise_naming_field_and_value(make, fragment):
    with pytest.raises(ValueError) as info:
        make()
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_hot_arrays_are_read_only_and_match_the_objects():
    s = _scenario()
    assert s.target_xy.shape == (2, 2) and not s.target_xy.flags.writeable
    np.testing.assert_allclose(s.depot_distance_m, [[10.0, 10.0]])
    np.testing.assert_allclose(s.distance_m, [[0.0, math.sqrt(200)], [math.sqrt(200), 0.0]])


def test_reachable_means_an_out_and_back_flight_fits_the_battery():
    # Depot at the origin, battery 100 (linear, 1 per m and per s): a target
    # at distance d with hover h is reachable iff 2 d + h <= 100.
    s = _scenario(targets=(Target("near", (49.0, 0.0), 2.0), Target("edge", (0.0, 49.5), 1.0),
                           Target("far", (0.0, 49.6), 1.0)))
    assert s.reachable.tolist() == [[True, True, False]]
    assert s.unreachable_targets.tolist() == [2]
