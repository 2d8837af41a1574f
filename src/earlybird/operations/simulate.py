"""A seeded simulation of a whole mission under faults, flown round by round.

``earlybird simulate SCENARIO --faults FAULTS.toml --policy static,replan``.
The faults (all optional, default 0; :class:`Faults`):

``loss_per_flight``
    Probability that a drone is lost during a flight: it inspects a
    uniformly random prefix of its flight (possibly empty) and flies no more.
``energy_sigma``
    Each flight really consumes its planned energy times a lognormal factor
    exp(sigma Z), Z standard normal, drawn once per flight. The drone does
    not know the factor: before each target it checks, with the energy
    really used so far plus the *planned* energy of the next leg, its hover
    and the way home, that it keeps ``reserve`` of its battery; otherwise
    it turns back (the rest of the flight is missed: an aborted flight). If
    the energy really used ever exceeds the battery, the flight is a crash:
    the drone is lost (the inspections made before count).
``inspection_failure``
    Probability that an inspection fails: the target stays to inspect.
``new_targets_per_hour`` (with ``new_target_value``, default 1)
    New targets reported as a Poisson process in mission time, uniform over
    the targets' bounding box, each with the mean hover time; one reported
    during round n can be inspected from round n+1. Mission time runs by
    nominal rounds (the longest flight of the first plan, plus the
    recharge), the same for both policies, so that both meet the same
    reports.
``reserve``
    The share of every battery kept in reserve: flights are planned to use
    at most (1 - reserve) of it (``--reserve`` of ``earlybird replan``), and
    the turn-back rule above keeps it.
``wind_error_mps``
    The true wind of each round is the forecast's nominal wind (the
    scenario's ``wind``; still air without one) plus a vector of this size
    in a uniformly random direction, drawn per round; every flight's
    energy comes from the true wind (formats.md, "Optional keys: wind").
``gust_mps``
    On each leg, a further vector of uniformly random size up to this and
    random direction.

What the plans know of the wind (``plan_wind`` of :func:`simulate_mission`,
``--plan-wind``): ``ignore`` plans in still air, ``forecast`` (the default)
for the scenario's forecast as it is, ``ensemble`` for its nominal wind plus
an ensemble of eight members around it, every 45 degrees, covering every
wind within ``wind_error_mps`` of it, and ``ensemble+gusts`` for one that
covers ``wind_error_mps + gust_mps``
(:meth:`~earlybird.model.wind.RoundWind.spread`): every flight is then
guaranteed its battery, at the price of shorter flights (docs/wind.md).
The drone's turn-back check uses its plan's energies (the forecast's
nominal wind, or still air when the plan ignores it).

Policies: ``static`` flies the first plan as it is (missed targets are
lost, new ones never flown); ``replan`` calls :func:`earlybird.operations.replan.replan`
(the code of ``earlybird replan``) after every round in which something
happened. Both policies meet the same faults: every random draw is keyed by
(seed, round, drone) or (seed, target), and the arrivals are drawn once per
seed. The energy model must be linear in hover time and metres (every leg's
energy is then known), or have a form in wind.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from earlybird.errors import InputError, short
from earlybird.model.energy import linear_form
from earlybird.model.metrics import compute_metrics
from earlybird.model.scenario import Scenario, Target
from earlybird.model.wind import airspeeds_and_lengths
from earlybird.validate import is_finite_number

POLICIES = ("static", "replan")
PLAN_WIND = ("ignore", "forecast", "ensemble", "ensemble+gusts")
"""What plans know of the wind (module docstring)."""


MAX_NEW_TARGETS_PER_HOUR = 1000.0
"""The most targets a simulation reports per hour (each is planned for)."""

@dataclass(frozen=True)
class Faults:
    """What goes wrong, and how often (module docstring)."""

    loss_per_flight: float = 0.0
    energy_sigma: float = 0.0
    inspection_failure: float = 0.0
    new_targets_per_hour: float = 0.0
    new_target_value: float = 1.0
    reserve: float = 0.0
    wind_error_mps: float = 0.0
    gust_mps: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not is_finite_number(value):
                raise ValueError(f"{f.name}: expected a finite number, got {short(value)}")
        for name in ("loss_per_flight", "inspection_failure"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name}: a probability must be in [0, 1], got "
                                 f"{short(getattr(self, name))}")
        for name in ("energy_sigma", "new_targets_per_hour", "new_target_value",
                     "wind_error_mps", "gust_mps"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: must be >= 0, got {short(getattr(self, name))}")
        if self.new_targets_per_hour > MAX_NEW_TARGETS_PER_HOUR:
            raise ValueError(f"new_targets_per_hour: at most {MAX_NEW_TARGETS_PER_HOUR:g}, got "
                             f"{short(self.new_targets_per_hour)}")
        if not 0.0 <= self.reserve < 1.0:
            raise ValueError(f"reserve: must be in [0, 1), got {short(self.reserve)}")

    @classmethod
    def from_dict(cls, data: Any, source: str = "<faults>") -> Faults:
        if not isinstance(data, dict):
            raise InputError(f"{source}: expected a table of faults, got {short(data)}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InputError(f"{source}: unknown key {unknown[0]!r} (known: "
                             f"{', '.join(sorted(known))})")
        try:
            return cls(**data)
        except (ValueError, TypeError) as exc:
            raise InputError(f"{source}: {exc}") from None


def read_faults(path: str | os.PathLike[str]) -> Faults:
    """A faults file (TOML, :class:`Faults`) at ``path``, checked."""
    from earlybird.io.inputs import load_toml

    return Faults.from_dict(load_toml(path), str(path))


@dataclass
class Outcome:
    """One simulated mission."""

    policy: str
    seed: int
    weighted_coverage: float
    new_per_round: list[int]
    avg_delay_rounds: float
    inspected: int
    targets: int
    """Targets known by the end (the scenario's and the reported ones)."""
    crashes: int = 0
    aborted: int = 0
    lost: int = 0
    failed_inspections: int = 0
    replans: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "extra"}


def _key(text: str) -> int:
    return int.from_bytes(text.encode()[:16].ljust(16, b"\0"), "little") % (2**63)


def simulate_mission(scenario: Scenario, faults: Faults, policy: str, seed: int = 0, *,
                     method: str = "ils", time_limit: float | None = None,
                     plan_wind: str = "forecast") -> Outcome:
    """Fly ``scenario`` round by round under ``faults`` with ``policy``, plans
    knowing ``plan_wind`` of the wind (module docstring)."""
    from earlybird.operations.planning import with_reserve
    from earlybird.operations.replan import Events, replan
    from earlybird.solvers import solve

    if policy not in POLICIES:
        raise ValueError(f"policy: must be one of {', '.join(POLICIES)}, got {short(policy)}")
    if plan_wind not in PLAN_WIND:
        raise ValueError(f"plan_wind: must be one of {', '.join(PLAN_WIND)}, got "
                         f"{short(plan_wind)}")
    world = scenario.wind  # the forecast the true wind departs from
    scenario = _planning_view(scenario, faults, plan_wind)
    a, b = linear_form(scenario)
    n_rounds = scenario.rounds
    first = solve(with_reserve(scenario, faults.reserve), method, seed=seed,
                  time_limit=time_limit)
    current, plan = scenario, first.plan
    flown: dict[str, list[list[str]]] = {d.id: [] for d in scenario.drones}
    arrivals = _arrivals(scenario, faults, seed)
    from earlybird.model.timeline import flight_times

    nominal = max((f.landing_s - f.takeoff_s for f in flight_times(scenario, first.plan)),
                  default=0.0) + scenario.recharge_s
    reported: list[Target] = []
    lost: set[str] = set()
    outcome = Outcome(policy=policy, seed=seed, weighted_coverage=0.0, new_per_round=[],
                      avg_delay_rounds=0.0, inspected=0, targets=scenario.num_targets)
    clock = 0.0
    for n in range(1, n_rounds + 1):
        events: list[dict[str, Any]] = []
        round_end = clock
        legs = current.legs
        true_wind = _true_wind(world, n - 1, faults, seed)
        for u, drone in enumerate(current.drones):
            planned = list(plan.tours[u][n - 1]) if n - 1 < len(plan.tours[u]) else []
            if drone.id in lost or not planned:
                flown.setdefault(drone.id, []).append([])
                continue
            rng = np.random.default_rng([seed, 1, n, _key(drone.id)])
            lose = rng.random() < faults.loss_per_flight
            prefix = int(rng.integers(0, len(planned))) if lose else len(planned)
            factor = math.exp(faults.energy_sigma * rng.standard_normal())
            depot = current.depot_node(u)
            end = current.end_node(u)  # (the landing point, or the depot)
            budget = drone.battery * (1.0 - faults.reserve)
            used, position, seconds, done = 0.0, depot, 0.0, []
            turned_back = crashed = False
            fly = _Flight(current, u, n - 1, a[u], b[u], true_wind,
                          np.random.default_rng([seed, 5, n, _key(drone.id)]), faults.gust_mps)
            used = factor * fly.lift[0]  # the take-off's climb (over terrain)
            for j, t in enumerate(planned):
                if j >= prefix:
                    break  # lost on the way
                out = float(legs.between(position, t))
                hover = float(current.hover_s[t])
                planned_need = (fly.planned(position, t, hover) + fly.planned(t, end, 0.0)
                                + fly.lift[1])
                if used + planned_need > budget + 1e-9:
                    turned_back = True
                    break
                used += factor * fly.true(position, t, hover)
                seconds += out / drone.speed_mps + hover
                if used > drone.battery:
                    crashed = True
                    break
                target_id = current.targets[t].id
                fail = np.random.default_rng([seed, 3, n, _key(target_id)]).random()
                if fail < faults.inspection_failure:
                    outcome.failed_inspections += 1
                else:
                    done.append(t)
                position = t
            if not crashed and not (lose and prefix < len(planned)):
                back = float(legs.between(position, end))
                used += factor * (fly.true(position, end, 0.0) + fly.lift[1])
                seconds += back / drone.speed_mps
                crashed = bool(used > drone.battery)
            lost_now = crashed or (lose and prefix < len(planned))
            outcome.crashes += int(crashed)
            outcome.aborted += int(turned_back)
            round_end = max(round_end, clock + seconds)
            flown.setdefault(drone.id, []).append([current.targets[t].id for t in done])
            if done != planned:
                events.append({"type": "flown", "drone": drone.id, "round": n,
                               "inspected": [current.targets[t].id for t in done]})
            if lost_now:
                lost.add(drone.id)
                events.append({"type": "drone_lost", "drone": drone.id})
        new = [t for t in arrivals if (n - 1) * nominal < t[0] <= n * nominal]
        if new and n < n_rounds:
            added = [Target(id=f"new{k}", xy=xy, hover_s=hover, value=faults.new_target_value,
                            release_round=n + 1) for _, k, xy, hover in new]
            events.append({"type": "targets_added", "targets": [
                {"id": t.id, "xy": list(t.xy), "hover_s": t.hover_s, "value": t.value}
                for t in added]})
            reported += added
        clock = round_end + current.recharge_s
        if policy == "replan" and events and n < n_rounds:
            done_plan = replan(current, plan, Events(after_round=n, events=tuple(events),
                                                     source="<simulation>"),
                               method=method, time_limit=time_limit, seed=seed,
                               reserve=faults.reserve)
            current, plan = done_plan.scenario, done_plan.result.plan
            outcome.replans += 1
    outcome.lost = len(lost)
    # the mission as flown: every target known by the end, each flight as it went
    final = replace(scenario, targets=scenario.targets + tuple(reported))
    index = {t.id: i for i, t in enumerate(final.targets)}
    tours = [[[index[t] for t in flight] for flight in flown.get(d.id, [])]
             for d in scenario.drones]
    # drones added by events would go here; the simulator adds none
    metrics = compute_metrics(final, tours)
    outcome.weighted_coverage = metrics.weighted_coverage
    outcome.new_per_round = list(metrics.new_per_round)
    outcome.avg_delay_rounds = metrics.avg_delay_rounds
    outcome.inspected = metrics.total_coverage
    outcome.targets = final.num_targets
    return outcome


def _planning_view(scenario: Scenario, faults: Faults, plan_wind: str) -> Scenario:
    """The scenario the plans are made for (module docstring: ``plan_wind``)."""
    from earlybird.model.wind import Wind

    if plan_wind == "forecast" or (plan_wind == "ignore" and scenario.wind is None):
        return scenario
    if plan_wind == "ignore":
        return replace(scenario, wind=None)
    gust = faults.gust_mps if plan_wind == "ensemble+gusts" else 0.0
    return replace(scenario, wind=(scenario.wind or Wind()).spread(faults.wind_error_mps,
                                                                   gust_mps=gust))


def _true_wind(world: Any, round_index: int, faults: Faults, seed: int) -> np.ndarray:
    """The air's true velocity in a round: the forecast's nominal wind plus
    ``wind_error_mps`` in a random direction (module docstring)."""
    nominal = np.zeros(2) if world is None else np.array(world.at(round_index).nominal.velocity)
    if faults.wind_error_mps <= 0:
        return nominal
    angle = np.random.default_rng([seed, 4, round_index]).uniform(0, 2 * math.pi)
    return nominal + faults.wind_error_mps * np.array([math.sin(angle), math.cos(angle)])


class _Flight:
    """Energies of one simulated flight: what its plan expects (the planning
    scenario: its forecast's nominal wind, or still air) and what it really
    uses (the true wind, gusts per leg)."""

    def __init__(self, scenario: Scenario, u: int, round_index: int, a: float, b: float,
                 wind: np.ndarray, rng: np.random.Generator, gust: float) -> None:
        self.scenario, self.u, self.a, self.b = scenario, u, a, b
        self.wind, self.rng, self.gust = wind, rng, gust
        self.key = None
        if scenario.windy:
            costs = scenario.wind_costs
            self.key = int(costs.keys[u, min(round_index, scenario.rounds - 1)])
            self.costs = costs
            self.nominal_hover = float(costs.hover_rates(self.key)[0])
        self.calm = not np.any(wind) and gust <= 0
        self.lift = (0.0, 0.0)
        """Over terrain: the take-off's and the landing's climb energy."""
        self.rates = (0.0, 0.0)
        if scenario.terrain is not None:
            from earlybird.model.terrain import climb_costs

            self.rates = climb_costs(scenario.energy, scenario.drones[u])
            agl = scenario.terrain.agl_m
            self.lift = (self.rates[0] * agl, self.rates[1] * agl)

    def _climb(self, p: int, q: int) -> float:
        """Over terrain, the climb energy of the leg p -> q as flown."""
        terrain = self.scenario.terrain
        if terrain is None:
            return 0.0
        up, down = terrain.climb(self.scenario.legs.path(p, q))
        return self.rates[0] * up + self.rates[1] * down

    def planned(self, p: int, q: int, hover: float) -> float:
        if self.key is None:
            return (self.a * hover + self.b * float(self.scenario.legs.between(p, q))
                    + self._climb(p, q))
        return (self.nominal_hover * hover + float(self.costs.member_energy(self.key, p, q, 0))
                + self._climb(p, q))

    def true(self, p: int, q: int, hover: float) -> float:
        """The energy really used flying p -> q and then hovering ``hover`` s."""
        return self._true(p, q, hover) + self._climb(p, q)

    def _true(self, p: int, q: int, hover: float) -> float:
        if self.calm:
            return self.a * hover + self.b * float(self.scenario.legs.between(p, q))
        w = self.wind
        if self.gust > 0:
            size, angle = self.rng.uniform(0, self.gust), self.rng.uniform(0, 2 * math.pi)
            w = w + size * np.array([math.sin(angle), math.cos(angle)])
        energy, drone = self.scenario.energy, self.scenario.drones[self.u]
        pieces = np.diff(self.scenario.legs.path(p, q), axis=0)
        airspeed, length = airspeeds_and_lengths(pieces, drone.speed_mps, w[None, :])
        metre = getattr(energy, "ground_metre_rate", None)
        hover_rate = getattr(energy, "hover_rate", None)
        if metre is None or hover_rate is None:
            raise ValueError(f"energy.model: {energy.name!r} has no form in wind")
        legs = float((np.asarray(metre(airspeed[0], drone)) * length).sum())
        return float(hover_rate(float(np.hypot(*w)), drone)) * hover + legs


def _arrivals(scenario: Scenario, faults: Faults, seed: int
              ) -> list[tuple[float, int, tuple[float, float], float]]:
    """(time s, number, xy, hover) of the reported targets, over a long horizon."""
    if faults.new_targets_per_hour <= 0:
        return []
    rng = np.random.default_rng([seed, 2])
    lo, hi = scenario.target_xy.min(axis=0), scenario.target_xy.max(axis=0)
    hover = float(scenario.hover_s.mean())
    horizon = 24 * 3600.0 * 7  # a week of mission time: more than any plan
    out: list[tuple[float, int, tuple[float, float], float]] = []
    t = 0.0
    while True:
        t += rng.exponential(3600.0 / faults.new_targets_per_hour)
        if t > horizon:
            return out
        x, y = (float(v) for v in rng.uniform(lo, hi).round(1))
        while (scenario.airspace is not None
               and scenario.airspace.blocking_zone(np.array([[x, y]]))[0] is not None):
            x, y = (float(v) for v in rng.uniform(lo, hi).round(1))  # never inside a zone
        out.append((t, len(out), (x, y), hover))


def summarise(outcomes: list[Outcome]) -> dict[str, dict[str, Any]]:
    """Mean and spread (standard deviation, min, max) of each measure, per policy
    (or per label: an experiment names its runs)."""
    out: dict[str, dict[str, Any]] = {}
    width = max((len(o.new_per_round) for o in outcomes), default=0)  # same rounds for all
    for policy in dict.fromkeys(o.policy for o in outcomes):  # in order of appearance
        rows = [o for o in outcomes if o.policy == policy]
        stats: dict[str, Any] = {"runs": len(rows)}
        for name in ("weighted_coverage", "avg_delay_rounds", "inspected", "crashes",
                     "aborted", "lost", "failed_inspections", "replans"):
            values = np.array([getattr(o, name) for o in rows], dtype=float)
            stats[name] = {"mean": float(values.mean()), "std": float(values.std()),
                           "min": float(values.min()), "max": float(values.max())}
        cumulative = np.zeros((len(rows), width))
        for r, o in enumerate(rows):
            cumulative[r, : len(o.new_per_round)] = o.new_per_round
        cumulative = np.cumsum(cumulative, axis=1) / np.array(
            [o.targets for o in rows], dtype=float)[:, None]
        stats["coverage_per_round"] = cumulative.mean(axis=0).round(4).tolist()
        out[policy] = stats
    return out


def summary_text(summary: dict[str, dict[str, Any]]) -> str:
    """The summary of :func:`summarise` as lines, one per policy: W, delay,
    crashes, lost drones.
    """
    lines = []
    for policy, stats in summary.items():
        w, d = stats["weighted_coverage"], stats["avg_delay_rounds"]
        lines.append(
            f"{policy:<7} {stats['runs']} runs: W(N) {w['mean']:.1f} +- {w['std']:.1f} "
            f"[{w['min']:.0f}, {w['max']:.0f}], delay {d['mean']:.2f} rounds, inspected "
            f"{stats['inspected']['mean']:.1f}, crashes {stats['crashes']['mean']:.2f}, "
            f"aborted {stats['aborted']['mean']:.2f}, lost {stats['lost']['mean']:.2f}, "
            f"replans {stats['replans']['mean']:.1f}")
    return "\n".join(lines)


def save_simulation_figure(summary: dict[str, dict[str, Any]], path: str | os.PathLike[str],
                           title: str = "") -> None:
    """Coverage per round (mean) and W(N) (mean and spread) per policy, as a PNG."""
    from earlybird.plotting._figure import new_figure, save_figure

    fig = new_figure(figsize=(11, 4.5))
    left, right = fig.subplots(1, 2)
    for policy, stats in summary.items():
        curve = 100 * np.asarray(stats["coverage_per_round"])
        left.plot(np.arange(1, len(curve) + 1), curve, marker="o", ms=3, label=policy)
    from matplotlib.ticker import MaxNLocator

    left.xaxis.set_major_locator(MaxNLocator(integer=True))
    left.set_xlabel("round")
    left.set_ylabel("targets inspected (% of known)")
    left.set_ylim(0, 102)
    left.grid(alpha=0.3)
    left.legend(loc="lower right")
    names = list(summary)
    means = [summary[p]["weighted_coverage"]["mean"] for p in names]
    spread = [summary[p]["weighted_coverage"]["std"] for p in names]
    colours = ["0.6" if "static" in name else "#1f77b4" for name in names]
    right.bar(names, means, yerr=spread, capsize=6, color=colours)
    right.set_ylabel("W(N): mean and standard deviation")
    if len(names) > 3:  # long run names side by side: slanted, not overlapping
        right.tick_params(axis="x", labelrotation=25)
        for tick in right.get_xticklabels():
            tick.set_horizontalalignment("right")
    for x, m in enumerate(means):
        right.annotate(f"{m:.0f}", (x, m), ha="center", va="bottom", fontsize=9,
                       xytext=(0, 4), textcoords="offset points")
    import textwrap

    fig.suptitle("\n".join(textwrap.wrap(title or "simulated missions under faults", 110)),
                 fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
