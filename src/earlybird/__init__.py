"""earlybird: multi-round drone inspection planning for early target coverage."""

__version__ = "0.1.0"

from earlybird.check import CheckReport, check_plan  # noqa: E402
from earlybird.errors import InputError  # noqa: E402
from earlybird.model.energy import EnergyModel, LinearEnergy  # noqa: E402
from earlybird.model.metrics import Metrics, compute_metrics  # noqa: E402
from earlybird.model.plan import Plan, Result, Status  # noqa: E402
from earlybird.model.scenario import Drone, Scenario, Target  # noqa: E402
from earlybird.solvers import SOLVERS, solve  # noqa: E402

__all__ = [
    "SOLVERS",
    "CheckReport",
    "Drone",
    "EnergyModel",
    "InputError",
    "LinearEnergy",
    "Metrics",
    "Plan",
    "Result",
    "Scenario",
    "Status",
    "Target",
    "check_plan",
    "compute_metrics",
    "solve",
]
