"""The model: what a mission is, independent of how it is planned.

- :mod:`~earlybird.model.scenario`: drones, depots, batteries, targets,
  rounds and weights, a frozen, validated :class:`Scenario`;
- :mod:`~earlybird.model.energy`: the pluggable energy models;
- :mod:`~earlybird.model.airspace` and :mod:`~earlybird.model.distances`:
  no-fly zones, the boundary and the leg lengths (``Legs``) every solver reads;
- :mod:`~earlybird.model.plan` and :mod:`~earlybird.model.metrics`: a plan
  and what it achieves (weighted coverage, delays, energy);
- :mod:`~earlybird.model.mission`: a mission in progress (flown rounds,
  windows, releases);
- :mod:`~earlybird.model.generate`: the paper's random scenarios;
- :mod:`~earlybird.model.limits`: how large a scenario may be.

Nothing here imports a solver, a bound, an operation or an I/O format.
"""

from earlybird.model.energy import EnergyModel, LinearEnergy
from earlybird.model.metrics import Metrics, compute_metrics
from earlybird.model.plan import Plan, Result, Status
from earlybird.model.scenario import Drone, Scenario, Target

__all__ = ["Drone", "EnergyModel", "LinearEnergy", "Metrics", "Plan", "Result", "Scenario",
           "Status", "Target", "compute_metrics"]
