"""Each solver's parameters: a frozen, validated, documented dataclass.

As PyVRP's ``SolveParams``: a solver reads its keyword arguments into its
class (:func:`solver_params`), so a bad value fails the same way from the
API and the command line ("iterations: must be >= 0, got -1"), and the
command line builds ``earlybird plan``'s options from the fields: a field
whose metadata has ``flag`` is an option, with its ``help`` (one place to
touch for a new parameter or a new solver). This module imports nothing
heavy, so building the parser costs nothing.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field, fields
from typing import Any

from earlybird.tours.candidates import ORDER_METHODS
from earlybird.validate import is_finite_number


def _order_field() -> Any:
    return field(default="2opt", metadata={
        "flag": "--tsp", "choices": ORDER_METHODS,
        "help": "visiting order of the candidate tours (default 2opt)"})


def _check(condition: bool, name: str, rule: str, value: Any) -> None:
    if not condition:
        raise ValueError(f"{name}: must be {rule}, got {value!r}")


@dataclass(frozen=True)
class GapParams:
    """Greedy-and-Prune (:func:`earlybird.solvers.gap.solve_gap`)."""

    order: str = _order_field()

    def __post_init__(self) -> None:
        _check(self.order in ORDER_METHODS, "order", f"one of {', '.join(ORDER_METHODS)}",
               self.order)


@dataclass(frozen=True)
class IlsParams:
    """Ruin and recreate (:func:`earlybird.solvers.ils.solve_ils`)."""

    iterations: int | None = field(default=None, metadata={
        "flag": "--iterations", "metavar": "K", "type": int,
        "help": "search iterations (default: by instance size)"})
    restarts: int | None = field(default=None, metadata={
        "flag": "--restarts", "metavar": "R", "type": int,
        "help": "independent searches, the best kept (default: 1, or as many as "
                "--time-limit allows)"})
    energy_price: float | None = field(default=None, metadata={
        "flag": "--energy-price", "metavar": "P", "type": float,
        "help": "weight of energy against coverage in the annealing (default: by instance)"})
    recombine: bool | None = field(default=None, metadata={
        "flag": "--recombine", "choices": ("auto", "on", "off"),
        "values": {"auto": None, "on": True, "off": False},
        "help": "join the best flights of all restarts by integer programming "
                "(default auto: on for one-round plans)"})
    order: str = _order_field()
    polish: bool = False
    """Or-opt on every flight a move touches, not only on new bests."""
    max_strings: int = 3
    """At most this many strings are removed per iteration (SISR)."""
    max_string_len: int | None = None
    """Longest string removed (default: by flight length, 10 to 60)."""
    start: str = "auto"
    """``gap``, ``empty`` (insertion from scratch) or ``auto`` (by size)."""
    granular: int | None = None
    """Reinsertion tries the flights of this many nearest neighbours (0: all)."""
    temperature: tuple[float, float] | None = None
    """(start, end) of the annealing, times the value scale (default: by instance)."""
    intensify: bool = True
    """A portfolio with recombination (one round, a time limit): at half the
    search time, the best recombination of the flights so far starts every
    later restart (docs/ils.md: with the most-value-per-detour order, it
    lifted generated open TOP maps). Up to ``LARGE_MAP`` targets: beyond, a
    recombination in mid-search (HiGHS on thousands of targets) can outlast
    the time it is given."""
    wind_fill: bool = True
    """In wind, after the search, fill flights with the exact battery test (every
    member's sum, not each leg at its worst member): :mod:`earlybird.solvers._wind_fill`."""
    workers: int | None = field(default=None, metadata={
        "flag": "--workers", "metavar": "W", "type": int,
        "help": "threads for the restarts of a one-round plan with --time-limit "
                "(default: the cores this process may use, at most 4)"})

    def __post_init__(self) -> None:
        GapParams(order=self.order)
        for name in ("iterations", "max_string_len", "granular"):
            value = getattr(self, name)
            _check(value is None or (isinstance(value, int) and value >= 0), name,
                   "an integer >= 0", value)
        for name in ("restarts", "max_strings", "workers"):
            value = getattr(self, name)
            _check(value is None or (isinstance(value, int) and value >= 1), name,
                   "an integer >= 1", value)
        _check(self.energy_price is None or (is_finite_number(self.energy_price)
                                             and self.energy_price >= 0),
               "energy_price", "a number >= 0", self.energy_price)
        _check(self.start in ("auto", "gap", "empty", "sweep"), "start",
               "auto, gap, empty or sweep",
               self.start)
        if self.temperature is not None:
            _check(len(self.temperature) == 2 and all(
                is_finite_number(t) and t > 0 for t in self.temperature),
                "temperature", "two numbers > 0", self.temperature)


@dataclass(frozen=True)
class OptParams:
    """The exact ILP over candidate tours (:func:`earlybird.solvers.opt.solve_opt`)."""

    order: str = _order_field()
    gap: float = field(default=0.0, metadata={
        "flag": "--gap", "metavar": "G", "type": float,
        "help": "stop at a relative gap G (default 0: proven optimal)"})
    warm_start: bool = True
    """Start HiGHS from the GaP plan."""
    verbose: bool = False
    """HiGHS's log on stdout."""

    def __post_init__(self) -> None:
        GapParams(order=self.order)
        _check(is_finite_number(self.gap) and 0 <= self.gap < 1, "gap", "in [0, 1)", self.gap)


@dataclass(frozen=True)
class TctpaParams:
    """The TCTPA baseline (:func:`earlybird.solvers.tctpa.solve_tctpa`)."""

    round_order: str = field(default="most-targets", metadata={
        "flag": "--round-order", "choices": ("most-targets", "built"),
        "help": "order of a drone's clone flights (default most-targets)"})
    split: bool = field(default=False, metadata={
        "flag": "--split", "help": "fly what exceeds the battery in later rounds"})
    tour: str = "christofides"
    """How each tree becomes a closed flight: ``christofides`` or ``double`` (the
    doubled tree, shortcut)."""

    def __post_init__(self) -> None:
        _check(self.round_order in ("most-targets", "built"), "round_order",
               "most-targets or built", self.round_order)
        _check(self.tour in ("christofides", "double"), "tour", "christofides or double",
               self.tour)


PARAMS: dict[str, type] = {"gap": GapParams, "ils": IlsParams, "opt": OptParams,
                           "tctpa": TctpaParams}
"""Each registered solver's parameter class."""


def solver_params(method: str, **params: Any) -> Any:
    """``params`` read into ``method``'s class; an unknown name raises ValueError
    listing the known ones."""
    cls = PARAMS[method]
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(params) - known)
    if unknown:
        raise ValueError(f"{method}: unknown parameter(s) {', '.join(unknown)} "
                         f"(known: {', '.join(sorted(known))})")
    return cls(**params)


MAX_TIME_LIMIT_S = 7 * 86400.0
"""The longest ``time_limit`` a solver takes (a week): a larger one is a
typo, and ``ils`` would spend all of it (it restarts while time is left)."""

MAX_SEED = 2**63 - 1
"""Seeds are integers in 0..2**63-1 (what numpy and the command line hold);
the search kernels use ``seed mod 2**32`` (:func:`kernel_seed`), so seeds
below 2**32 each give their own plan."""


def time_limit_ok(time_limit: float | None, name: str = "time_limit") -> None:
    """The common ``time_limit`` argument: None or a number in (0, a week]."""
    if time_limit is None:
        return
    if not (is_finite_number(time_limit) and time_limit > 0):
        raise ValueError(f"{name}: must be a number of seconds in (0, "
                         f"{MAX_TIME_LIMIT_S:.0f}] (a week), got {time_limit!r}")
    if time_limit > MAX_TIME_LIMIT_S:
        raise ValueError(f"{name}: at most {MAX_TIME_LIMIT_S:.0f} s (a week), got "
                         f"{time_limit:g}")


def seed_ok(seed: Any, name: str = "seed") -> int:
    """The common ``seed`` argument: an integer in 0..2**63-1."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ValueError(f"{name}: must be an integer, got {seed!r}")
    value = int(seed)
    if not 0 <= value <= MAX_SEED:
        raise ValueError(f"{name}: must be in 0..2**63-1, got {seed}")
    return value


def kernel_seed(seed: int) -> int:
    """The seed as the compiled kernels take it: ``seed mod 2**32``."""
    return int(seed) % 2**32


def restart_seed(seed: int, restart: int) -> int:
    """The kernels' seed for restart ``restart`` of a search with ``seed``.

    Restart 0 (the only one of a search without a time limit, as every
    multi-round plan's) takes ``kernel_seed(seed) * 1,000,003``. Later
    restarts take a splitmix64 hash of (seed, restart), below 2**32: were
    they ``seed + restart`` too, restart r + 1 of one seed would replay
    restart r of the next, and runs over seeds 0, 1, 2, ... would share
    most of their searches (not the independent samples a user takes them
    for)."""
    base = kernel_seed(seed)
    if restart == 0:
        return base * 1_000_003
    mask = 2**64 - 1
    z = (base * 0x9E3779B97F4A7C15 + restart * 0xD1B54A32D192ED03) & mask
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
    return (z ^ (z >> 31)) % 2**32


MAX_DEFAULT_WORKERS = 4
"""The most threads ``ils`` takes by default (``workers`` None)."""


DEFAULT_WORKERS: int | None = None
"""Set, the default ``workers`` of this process (a web planner's worker: its
share of the cores); None, by the cores (:func:`resolve_workers`)."""


def resolve_workers(workers: int | None) -> int:
    """``workers``, or by default :data:`DEFAULT_WORKERS` or the processor
    cores this process may use (its affinity: a container's or a
    ``taskset``'s share), at most :data:`MAX_DEFAULT_WORKERS`."""
    if workers is not None:
        return int(workers)
    if DEFAULT_WORKERS is not None:
        return DEFAULT_WORKERS
    import os

    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # (not on every platform)
        cores = os.cpu_count() or 1
    return max(1, min(MAX_DEFAULT_WORKERS, cores))
