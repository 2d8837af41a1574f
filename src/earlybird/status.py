"""How a solver ended: a leaf every layer may name (the stopping rules
report it, plans carry it)."""

from __future__ import annotations

import enum


class Status(enum.Enum):
    """How a solver ended (python-mip style)."""

    OPTIMAL = "optimal"
    """Proven best over the solver's search space."""
    FEASIBLE = "feasible"
    """A valid plan without an optimality proof (every heuristic)."""
    TIME_LIMIT = "time_limit"
    """Stopped by the time limit; the plan is the best found."""
    INTERRUPTED = "interrupted"
    """Stopped by the user; the plan is the best found."""
    INFEASIBLE = "infeasible"
    """No plan exists."""
    ERROR = "error"
    """The solver's backend failed (memory, numerics); the plan is the best held
    before, never an unchecked one."""
