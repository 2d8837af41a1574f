"""Pictures of a plan: flights round by round (paper Figs. 1-3) and coverage (Fig. 4)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from earlybird.model.plan import Plan
from earlybird.model.scenario import Scenario
from earlybird.plotting._figure import drone_colour, label, new_figure, save_figure

_ROUND_STYLES = ["-", "--", ":", "-."]


def plot_flights(scenario: Scenario, plan: Plan, ax: Any = None,
                 rounds: list[int] | None = None) -> Any:
    """Draw the flights on ``ax``: one colour per drone, one line style per round.

    Depots are squares, inspected targets dots in their drone's colour,
    uncovered targets grey crosses. ``rounds`` (1-based) limits the rounds
    drawn. Over terrain the relief is shaded underneath.
    """
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(7, 7))
    if scenario.terrain is not None:
        from earlybird.report.relief import hillshade

        x0, y0, x1, y1 = scenario.terrain.extent
        ax.imshow(hillshade(scenario), cmap="gray", vmin=0.0, vmax=1.0, alpha=0.45,
                  extent=(x0, x1, y0, y1), origin="upper", zorder=0, interpolation="bilinear")
    _draw_airspace(scenario, ax)
    covered = np.zeros(scenario.num_targets, dtype=bool)
    for u, k, flight in plan.flights():
        if rounds is not None and k + 1 not in rounds:
            covered[list(flight)] = True
            continue
        colour = drone_colour(u)
        pts = np.vstack([scenario.depot_xy[u], scenario.target_xy[list(flight)],
                         scenario.depot_xy[u]])
        line = scenario.legs.polyline(scenario.flight_nodes(u, flight))  # corners included
        ax.plot(line[:, 0], line[:, 1], _ROUND_STYLES[k % 4], color=colour,
                lw=1.4 if k == 0 else 1.0, alpha=max(0.35, 1.0 - 0.12 * k))
        ax.scatter(*scenario.target_xy[list(flight)].T, s=10, color=colour, zorder=3)
        far = pts[1 + int(np.argmax(np.hypot(*(pts[1:-1] - pts[0]).T)))]
        ax.annotate(f"r{k + 1}", far, fontsize=7, color=colour,
                    xytext=(3, 3), textcoords="offset points")
        covered[list(flight)] = True
    if (~covered).any():
        ax.scatter(*scenario.target_xy[~covered].T, marker="x", s=18, color="0.45",
                   label=f"not inspected ({int((~covered).sum())})", zorder=3)
    for u, drone in enumerate(scenario.drones):
        ax.scatter(*drone.depot, marker="s", s=60, color=drone_colour(u),
                   edgecolor="black", zorder=4, label=label(f"{drone.id} depot"))
    if scenario.terrain is not None:  # the plan's extent, not the terrain's
        pts = np.vstack([scenario.target_xy, scenario.depot_xy])
        pad = 0.04 * float(np.ptp(pts, axis=0).max() or 1.0)
        ax.set_xlim(pts[:, 0].min() - pad, pts[:, 0].max() + pad)
        ax.set_ylim(pts[:, 1].min() - pad, pts[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(label(f"{plan.algorithm}: flights by drone (colour) and round (r1, r2, ...)"))
    ax.legend(fontsize=7, loc="upper right", framealpha=0.8)
    return ax


def _draw_airspace(scenario: Scenario, ax: Any) -> None:
    """No-fly zones as red patches (holes left open), the boundary dashed,
    search areas in orange, darker where they hold more value per square metre."""
    from earlybird.model.areas import shading

    for n, (area, opacity) in enumerate(zip(scenario.areas, shading(scenario.areas),
                                            strict=True)):
        _patch(ax, (area.polygon, *area.holes), "#e07b00", opacity, 1.0,
               "search area" if n == 0 else None, edge_alpha=1.0)
    airspace = scenario.airspace
    if airspace is None:
        return
    for n, zone in enumerate(airspace.no_fly):
        _patch(ax, (zone.polygon, *zone.holes), "#d62728", 0.2, 0.8,
               "no-fly zone" if n == 0 else None)
    if airspace.boundary is not None:
        ring = np.asarray(airspace.boundary, dtype=float)
        ring = np.vstack([ring, ring[:1]])
        ax.plot(ring[:, 0], ring[:, 1], "--", color="0.2", lw=1.0, label="boundary")


def _patch(ax: Any, rings: Any, colour: str, alpha: float, width: float,
           name: str | None, edge_alpha: float | None = None) -> None:
    """A polygon (exterior ring, then holes left open) as a filled patch, its
    face at ``alpha`` and its edge at ``edge_alpha`` (default: the same)."""
    from matplotlib.colors import to_rgba
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    arrays = [np.asarray(r, dtype=float) for r in rings]
    vertices = np.vstack([np.vstack([r, r[:1]]) for r in arrays])
    codes = np.concatenate([[Path.MOVETO, *[Path.LINETO] * (len(r) - 1), Path.CLOSEPOLY]
                            for r in arrays])
    edge = to_rgba(colour, alpha if edge_alpha is None else edge_alpha)
    ax.add_patch(PathPatch(Path(vertices, codes), facecolor=to_rgba(colour, alpha),
                           edgecolor=edge, lw=width, label=name))


def plot_coverage(scenario: Scenario, plans: list[Plan], ax: Any = None) -> Any:
    """Progressive total coverage (%) per round for one or more plans (Fig. 4)."""
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(6, 4))
    rounds = np.arange(1, scenario.rounds + 1)
    for plan in plans:
        new = np.zeros(scenario.rounds)
        per_round = plan.metrics.new_per_round
        new[: len(per_round)] = per_round
        ax.plot(rounds, 100.0 * np.cumsum(new) / scenario.num_targets, marker="o",
                ms=3, label=label(f"{plan.algorithm} (AC {plan.metrics.accumulative_coverage})"))
    ax.set_xlabel("round")
    ax.set_ylabel("targets inspected (%)")
    ax.set_ylim(0, 102)
    ax.set_xticks(rounds[:: max(1, scenario.rounds // 10)])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("progressive coverage")
    return ax


def save_plan_figure(scenario: Scenario, plan: Plan, path: str | os.PathLike[str]) -> None:
    """Flights and coverage curve side by side, written to ``path`` (PNG)."""
    fig = new_figure(figsize=(14, 6.5))
    left, right = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.25, 1]})
    plot_flights(scenario, plan, ax=left)
    plot_coverage(scenario, [plan], ax=right)
    fig.suptitle(label(scenario.name or "earlybird plan"))
    fig.tight_layout()
    save_figure(fig, path)
