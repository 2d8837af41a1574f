#!/usr/bin/env python3
"""Planning in wind (issue 23): what it costs, and what ignoring it costs.

For ``generate --preset paper --targets 650`` (seeds 1-3) in a 6 m/s wind
from 250 deg with a two-member ensemble (9 m/s from 230, 4 m/s from 280):

1. the default ``plan`` as a whole process beside the same scenario in still
   air (alternating, median of the runs; target: <= 2x), every windy plan
   checked by ``earlybird check`` (which prices every flight under every
   member);
2. the still-air plan checked in the wind: how many flights would not come
   back (over the battery under some member);
3. the price of safety: W(N) of the windy plan against the still-air plan's
   in still air;
4. beside the peer: ``shared/peers/pyvrp_rounds.py --matrix`` given the
   directed metres through the air (each leg at its worst member, what our
   planner also plans with), 1 s per round; its plan checked in the wind.

Results go to ``benchmarks/results/wind.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PEER = REPO.parent / "shared" / "peers" / "pyvrp_rounds.py"
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]
WIND = {"speed_mps": 6.0, "from_deg": 250.0,
        "ensemble": [{"speed_mps": 9.0, "from_deg": 230.0}, {"speed_mps": 4.0, "from_deg": 280.0}]}


def _scenarios(tmp: Path, seed: int) -> tuple[Path, Path]:
    calm = tmp / f"calm-{seed}.json"
    subprocess.run([*EARLYBIRD, "generate", "--targets", "650", "--seed", str(seed), "-o",
                    str(calm)], check=True, capture_output=True)
    data = json.loads(calm.read_text())
    data["wind"] = WIND
    data["name"] += "-wind"
    windy = tmp / f"wind-{seed}.json"
    windy.write_text(json.dumps(data))
    return calm, windy


def _plan(scenario: Path, out: Path, args: list[str] = ()) -> tuple[float, dict]:
    wall, _, _ = run_child([*EARLYBIRD, "plan", str(scenario), "-o", str(out), *args])
    return wall, json.loads(out.read_text())


NO_FILL = r"""
import sys
from earlybird.io.formats import read_scenario
from earlybird.solvers import solve
result = solve(read_scenario(sys.argv[1]), "ils", seed=0, wind_fill=False)
print(result.objective)
"""


def _without_fill(scenario: Path) -> float:
    """W(N) of the default plan with the exact fill switched off (the same seed)."""
    return float(run_child([sys.executable, "-c", NO_FILL, str(scenario)])[2].split()[-1])


def _strongest_alone(tmp: Path, scenario: Path, seed: int) -> float:
    """W(N) of the default plan when the forecast is only its strongest member: a
    plan for the whole ensemble must hold in it, so this is about the most the
    ensemble's plan could reach (what the search's conservatism may cost)."""
    data = json.loads(scenario.read_text())
    members = [data["wind"], *data["wind"].get("ensemble", [])]
    strongest = max(members, key=lambda m: m["speed_mps"])
    data["wind"] = {"speed_mps": strongest["speed_mps"], "from_deg": strongest["from_deg"]}
    alone = tmp / f"strongest-{seed}.json"
    alone.write_text(json.dumps(data))
    return _plan(alone, tmp / f"strongest-{seed}.plan.json")[1]["metrics"]["weighted_coverage"]


def _check(scenario: Path, plan: Path) -> tuple[bool, int, int, int]:
    """(passes, flights over the battery or airspeed in the wind, flights,
    violations other than metric mismatches)."""
    from earlybird.check import Kind, check_plan
    from earlybird.io.formats import read_plan_dict, read_scenario

    s = read_scenario(scenario)
    report = check_plan(s, read_plan_dict(plan))
    failed = {v.message.split(":")[0] for v in report.problems
              if v.kind in (Kind.BATTERY, Kind.WIND)}
    flights = sum(1 for t in read_plan_dict(plan)["tours"] for f in t["rounds"] if f)
    violations = sum(1 for v in report.problems if v.kind not in (Kind.METRIC,))
    return report.ok, len(failed), flights, violations


def _peer_matrix(scenario: Path, out: Path) -> None:
    """Metres through the air, each leg at its worst member, depots first."""
    from earlybird.io.formats import read_scenario

    s = read_scenario(scenario)
    costs = s.wind_costs
    metres = costs.matrix(0) / s.energy.distance_cost
    order = np.concatenate([s.num_targets + np.arange(s.num_drones), np.arange(s.num_targets)])
    np.save(out, metres[np.ix_(order, order)])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1,2,3")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--out", default=str(REPO / "benchmarks/results/wind.md"))
    args = parser.parse_args()
    rows, peers = [], []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for seed in (int(s) for s in args.seeds.split(",")):
            calm, windy = _scenarios(tmp, seed)
            _plan(calm, tmp / "warm.json")  # kernels loaded once before timing
            walls: dict[str, list[float]] = {"calm": [], "wind": []}
            plans: dict[str, dict] = {}
            for _ in range(args.repeats):
                for key, path in (("calm", calm), ("wind", windy)):
                    wall, plans[key] = _plan(path, tmp / f"{key}-{seed}.plan.json")
                    walls[key].append(wall)
            calm_plan, wind_plan = plans["calm"], plans["wind"]
            ok, _, flights, _ = _check(windy, tmp / f"wind-{seed}.plan.json")
            calm_ok, calm_failed, calm_flights, _ = _check(windy, tmp / f"calm-{seed}.plan.json")
            calm_s, wind_s = statistics.median(walls["calm"]), statistics.median(walls["wind"])
            w_calm = calm_plan["metrics"]["weighted_coverage"]
            w_wind = wind_plan["metrics"]["weighted_coverage"]
            w_no_fill = _without_fill(windy)
            w_alone = _strongest_alone(tmp, windy, seed)
            rows.append((seed, calm_s, wind_s, wind_s / calm_s, ok, flights, w_calm, w_wind,
                         calm_failed, calm_flights, w_no_fill, w_alone))
            print(f"seed {seed}: plan {calm_s:.2f} s calm, {wind_s:.2f} s wind "
                  f"({wind_s / calm_s:.2f}x), wind plan check {'OK' if ok else 'FAILED'}; "
                  f"the calm plan fails {calm_failed}/{calm_flights} flights in the wind; "
                  f"W {w_calm:.0f} calm, {w_wind:.0f} wind ({w_no_fill:.0f} without the "
                  "exact fill)", flush=True)
            matrix = tmp / f"air-{seed}.npy"
            _peer_matrix(windy, matrix)
            out = tmp / f"peer-{seed}.json"
            wall, _, _ = run_child([sys.executable, str(PEER), str(windy), "--time-per-round",
                                    "1", "--seed", str(seed), "--matrix", str(matrix),
                                    "-o", str(out)])
            _, peer_failed, _, violations = _check(windy, out)
            peer_ok = violations == 0
            from earlybird.io.formats import plan_from_dict, read_plan_dict, read_scenario
            from earlybird.model.metrics import compute_metrics

            s = read_scenario(windy)
            peer_metrics = compute_metrics(s, plan_from_dict(read_plan_dict(out), s).tours)
            peers.append((seed, wind_plan["metrics"]["accumulative_coverage"], wind_s,
                          peer_metrics.accumulative_coverage, wall, peer_ok, peer_failed))
            print(f"  peer: AC {peer_metrics.accumulative_coverage} in {wall:.1f} s "
                  f"(ours {wind_plan['metrics']['accumulative_coverage']}), flights "
                  f"{'feasible' if peer_ok else f'{violations} violations'}", flush=True)
    _write(rows, peers, args.out)


def _write(rows: list[tuple], peers: list[tuple], out: str) -> None:
    wind = (f"{WIND['speed_mps']:g} m/s from {WIND['from_deg']:g} deg, ensemble "
            + ", ".join(f"{m['speed_mps']:g} m/s from {m['from_deg']:g}" for m in WIND["ensemble"]))
    lines = [
        "# Planning in wind", "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
        f"`benchmarks/bench_wind.py` on {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}. `generate --preset paper --targets 650 --seed S`, "
        f"wind {wind}; default `plan` as whole processes (median of the runs, alternating).",
        "", "## Time, safety and its price", "",
        "| seed | plan calm (s) | plan wind (s) | ratio (target <= 2) | wind plan check | "
        "calm plan in the wind: flights that fail | W(N) calm plan, still air | "
        "W(N) wind plan | W lost to the wind | W(N) without the exact fill | lost without it | "
        "W(N), the strongest member alone |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        *(f"| {seed} | {c:.2f} | {w:.2f} | {r:.2f} | {'OK' if ok else 'FAILED'} "
          f"({flights} flights) | {cf} of {cn} | {wc:.0f} | {ww:.0f} | "
          f"{100 * (wc - ww) / wc:.1f} % | {nf:.0f} | {100 * (wc - nf) / wc:.1f} % | {wa:.0f} |"
          for seed, c, w, r, ok, flights, wc, ww, cf, cn, nf, wa in rows),
        "", "A flight fails when its energy under some member of the forecast exceeds the "
        "battery (`earlybird check`). The column W lost to the wind is the weighted coverage "
        "the wind costs: the windy plan against the still-air plan in still air (what the squad "
        "would have had without wind, not a plan it could fly in this one). The exact fill "
        "(`solvers/_wind_fill.py`) runs after the search: the search prices each leg at its "
        "worst member, the fill moves targets into earlier flights while every member's "
        "whole-flight sum fits the battery; the next two columns are the same plan "
        "without it. The last column plans for the strongest member alone (9 m/s): a plan "
        "for the whole ensemble must hold in it, so it is about the most the ensemble's plan "
        "could reach; the gap to it is what pricing each leg at its worst member still "
        "costs.",
        "", "## Beside the peer", "",
        "`shared/peers/pyvrp_rounds.py --matrix`: the directed metres through the air, each "
        "leg at its worst member (what earlybird's search plans with; one matrix is all the "
        "peer takes, so it has no exact fill), 1 s per round. Its flights are "
        "checked in the wind by `earlybird check` (feasible: no violation); the metrics it "
        "reports take the matrix for ground metres (durations, the worst member's energy), "
        "so they are recomputed here.", "",
        "| seed | AC earlybird | wall (s) | AC PyVRP rounds | wall (s) | PyVRP flights |",
        "| --- | --- | --- | --- | --- | --- |",
        *(f"| {seed} | {ours} | {ow:.1f} | {theirs} | {tw:.1f} | "
          f"{'feasible' if ok else f'{failed} over the battery'} |"
          for seed, ours, ow, theirs, tw, ok, failed in peers), ""]
    Path(out).write_text("\n".join(lines))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
