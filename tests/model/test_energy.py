"""Energy models: the linear one, the rotary-wing physics model, and their use."""

import math

import numpy as np
import pytest

from earlybird.bounds.all_tours import all_tours_bound
from earlybird.check import check_plan
from earlybird.errors import InputError
from earlybird.io.formats import scenario_from_dict, scenario_to_dict
from earlybird.model.energy import RotaryWingEnergy, energy_model_from_dict
from earlybird.model.scenario import Drone
from earlybird.solvers import SOLVERS, solve
from tests.conftest import make_scenario


def test_phantom_preset_hovers_about_30_minutes_on_89_wh():
    model = energy_model_from_dict({"model": "rotary-wing", "preset": "phantom4pro",
                                    "reserve": 0.0})
    drone = Drone("p4", (0.0, 0.0), 89.0, 8.0)
    hover_limit_s = 89.0 / float(model.tour_energy(0.0, 1.0, drone))
    assert 27 * 60 < hover_limit_s < 33 * 60


def test_power_curve_has_the_rotary_wing_shape():
    # Zeng et al. Fig. 2: power falls from hover to a minimum, then rises (drag).
    model = RotaryWingEnergy()
    speeds = np.linspace(0, 30, 61)
    power = np.array([model.power_w(v) for v in speeds])
    low = int(np.argmin(power))
    assert 0 < low < len(speeds) - 1 and power[-1] > power[0]


def test_reserve_keeps_a_fraction_of_the_battery():
    drone = Drone("p4", (0.0, 0.0), 89.0, 8.0)
    full = RotaryWingEnergy(reserve=0.0).tour_energy(5000.0, 60.0, drone)
    kept = RotaryWingEnergy(reserve=0.25).tour_energy(5000.0, 60.0, drone)
    assert math.isclose(kept, full / 0.75)


@pytest.mark.parametrize(("spec", "message"), [
    ({"model": "rotary-wing", "mass_kg": -1.0}, "energy.mass_kg: must be > 0, got -1.0"),
    ({"model": "rotary-wing", "reserve": 1.5}, "energy.reserve: must be in [0, 1)"),
    ({"model": "rotary-wing", "efficiency": "high"}, "energy.efficiency: must be a number"),
    ({"model": "rotary-wing", "wingspan": 2}, "unknown parameter(s) wingspan"),
    ({"model": "rotary-wing", "preset": "mavic9"}, "unknown preset 'mavic9'"),
])
def test_bad_energy_parameters_name_the_field(spec, message):
    with pytest.raises(ValueError) as info:
        energy_model_from_dict(spec)
    assert message in str(info.value)


def _wh_scenario():
    # Depots 2 km apart, targets within 3 km: Wh batteries of 89 (Phantom 4 Pro).
    rng = np.random.default_rng(4)
    xy = [tuple(p) for p in rng.uniform(0, 3000, size=(40, 2))]
    s = make_scenario(xy, [(500, -100), (2500, -100)], battery=89.0, rounds=3, hover_s=20.0,
                      speed_mps=8.0)
    data = scenario_to_dict(s)
    data["energy"] = {"model": "rotary-wing", "preset": "phantom4pro", "reserve": 0.2}
    data["drones"][1]["battery"] = 60.0  # heterogeneous
    return scenario_from_dict(data)


def test_every_solver_plans_with_the_physics_model_and_wh_batteries():
    s = _wh_scenario()
    assert scenario_from_dict(scenario_to_dict(s)) == s
    bound = all_tours_bound(s).value
    for method in sorted(SOLVERS):
        kwargs = {"time_limit": 20} if method == "opt" else {}
        result = solve(s, method, **kwargs)
        assert check_plan(s, result.plan).ok, method
        assert result.objective <= bound + 1e-6


def test_bad_energy_in_a_scenario_file_is_one_line():
    data = scenario_to_dict(_wh_scenario())
    data["energy"]["air_density"] = -1
    with pytest.raises(InputError, match=r"scn.json: energy.air_density: must be > 0"):
        scenario_from_dict(data, source="scn.json")
