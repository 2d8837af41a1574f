"""How large a scenario may be: checked where it is read, before any work.

Every solver's time and memory grow with these; beyond them a scenario is
refused in one line (README, "Limits").
"""

MAX_ROUNDS = 1000
"""The most rounds a scenario may have (solvers keep per-round arrays)."""
MAX_DRONES = 10_000
"""The most drones a scenario may have (also a TOP header's ``m``)."""
MAX_TARGETS = 1_000_000
"""The most targets a scenario may have."""
MAX_ZONES = 10_000
"""The most no-fly zones an airspace may have (its leg matrix grows with them)."""
