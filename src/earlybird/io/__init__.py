"""File formats."""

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

__all__ = [
    "plan_from_dict",
    "plan_to_dict",
    "read_plan_dict",
    "read_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
    "write_plan",
    "write_scenario",
]
