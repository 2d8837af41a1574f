"""The sentences a report and the command line say about a plan: its wind,
the drones it grounds, its tightest flight."""

from __future__ import annotations

import numpy as np

from earlybird.model.metrics import tightest_flight
from earlybird.model.plan import Plan
from earlybird.model.scenario import Scenario


def tightest_flight_line(scenario: Scenario, plan: Plan) -> str | None:
    """:func:`~earlybird.model.metrics.tightest_flight` as one line; None when
    no flight is left to fly."""
    tight = tightest_flight(scenario, plan)
    if tight is None:
        return None
    return (f"{scenario.drones[tight.drone].id} in round {tight.round}: "
            f"{100 * tight.battery_left:.1f} % of its battery left"
            + (" under its round's worst wind" if scenario.windy else ""))


def wind_summary(scenario: Scenario) -> str:
    """One line about the forecast a plan holds in."""
    wind = scenario.wind
    if wind is None:
        return "still air (airspeed limits only)"
    first = wind.at(0)
    members = len(first.ensemble)
    text = (f"{first.nominal.speed_mps:g} m/s from {first.nominal.from_deg:g} deg"
            + (f" and {members} ensemble member{'s' if members != 1 else ''}" if members else "")
            + (", by round" if wind.by_round is not None else "")
            + "; every flight fits its battery under each member")
    return text + "".join(f"; {g}" for g in grounded_by_wind(scenario))


def terrain_summary(scenario: Scenario, plan: Plan | None = None) -> str:
    """One line about the ground the flights follow, and with ``plan`` the
    share of its energy spent climbing (take-offs and landings included)."""
    terrain = scenario.terrain
    if terrain is None:
        return "flat ground"
    rows, cols = terrain.shape
    text = (f"{terrain.relief_m:.0f} m of relief ({rows} x {cols} samples every "
            f"{terrain.cell_m:.3g} m), flown {terrain.agl_m:g} m above the ground")
    if plan is not None:
        from earlybird.model.metrics import flight_stats, terrain_energy

        climbs = total = 0.0
        for u, rounds in enumerate(plan.tours):
            for k, flight in enumerate(rounds):
                if not len(flight):
                    continue
                depot = scenario.depot_node(u)
                nodes = np.concatenate(([depot], np.asarray(flight, dtype=np.intp), [depot]))
                legs = scenario.legs.along(nodes)
                climbs += terrain_energy(scenario, u, nodes, legs)
                total += flight_stats(scenario, u, flight, round_index=k).energy
        if total > 0:
            text += f"; climbing is {100 * climbs / total:.1f} % of the energy"
    return text


def grounded_by_wind(scenario: Scenario) -> list[str]:
    """Each drone kept on the ground by a wind above its max airspeed (no closed
    flight can avoid a leg that needs more than the wind's speed), with the
    rounds: what the plan's empty flights are owed to."""
    wind = scenario.wind
    out = []
    for drone in scenario.drones:
        limit = drone.max_airspeed_mps
        if wind is None or limit is None:
            continue
        rounds = [n + 1 for n in range(scenario.rounds)
                  if max(m.speed_mps for m in wind.at(n).members) > limit]
        if rounds:
            span = (f"round {rounds[0]}" if len(rounds) == 1 else
                    f"rounds {rounds[0]}-{rounds[-1]}" if rounds[-1] - rounds[0] + 1 == len(rounds)
                    else f"{len(rounds)} rounds")
            out.append(f"{drone.id} cannot fly in {span} (a wind above its max airspeed "
                       f"{limit:g} m/s)")
    return out
