"""The ils solver: never worse than GaP, reproducible, anytime, and the TOP reader."""

import json
from pathlib import Path

import pytest

from earlybird.check import check_plan
from earlybird.cli import main
from earlybird.errors import InputError
from earlybird.io.top import read_top
from earlybird.model.generate import generate_scenario
from earlybird.model.plan import Status
from earlybird.solvers.gap import solve_gap
from earlybird.solvers.ils import solve_ils
from tests.conftest import REPO, make_scenario, random_scenario

TOP = REPO / "tests" / "data" / "top"  # a few instances of shared/benchmarks/top-set7


@pytest.mark.parametrize("weights", ["ac", "tc", (5.0, 3.0, 3.0, 1.0)])
@pytest.mark.parametrize("seed", range(3))
def test_never_worse_than_gap_on_any_objective(seed, weights):
    s = random_scenario(seed, targets=40, drones=3, rounds=4, weights=weights, values=True,
                        heterogeneous=True)
    result = solve_ils(s, seed=seed, iterations=300)
    assert check_plan(s, result.plan).ok
    assert result.objective >= solve_gap(s).objective - 1e-9


def test_beats_gap_where_contiguous_pieces_are_a_poor_fit():
    # The paper setting with 300 targets: GaP leaves targets to round 2 that
    # free-form flights take in round 1.
    s = generate_scenario("paper", seed=1, targets=300)
    gap, ils = solve_gap(s), solve_ils(s, iterations=1500)
    assert ils.plan.metrics.new_per_round[0] > gap.plan.metrics.new_per_round[0]
    assert ils.objective > gap.objective


def test_same_seed_same_plan_and_more_iterations_never_worse():
    s = random_scenario(7, targets=60, drones=3, rounds=3)
    a, b = solve_ils(s, seed=3, iterations=400), solve_ils(s, seed=3, iterations=400)
    assert a.plan.tours == b.plan.tours
    longer = solve_ils(s, seed=3, iterations=1200)
    assert longer.objective >= a.objective


def test_time_limit_stops_with_the_best_plan():
    s = generate_scenario("paper", seed=2, targets=400)
    result = solve_ils(s, iterations=10**7, time_limit=1.0)
    assert result.status is Status.TIME_LIMIT
    assert 0 < result.params["iterations"] < 10**7  # the clock stopped it, not the count
    assert check_plan(s, result.plan).ok


def test_heterogeneous_drones_and_values():
    s = make_scenario([(10.0 * i, 5.0 * (i % 3)) for i in range(12)], [(0, 0), (120, 0)],
                      battery=[90.0, 200.0], rounds=2, hover_s=1.0,
                      values=[float(1 + i % 4) for i in range(12)], speed_mps=2.0)
    result = solve_ils(s, iterations=500)
    assert check_plan(s, result.plan).ok
    assert result.objective >= solve_gap(s).objective


def test_top_reader_maps_an_instance_to_a_one_round_scenario():
    s = read_top(TOP / "p7.2.a.txt")
    assert (s.rounds, s.weights, s.num_drones, s.num_targets) == (1, "tc", 2, 100)
    assert s.drones[0].battery == 10.0 and s.energy.hover_cost == 0.0
    assert s.targets[0].value == 26.0 and s.targets[0].xy == (15.0, 30.0)


@pytest.mark.parametrize("name", ["p7.2.e", "p7.3.h", "p7.4.j"])
def test_reaches_chao_1996_on_small_top_instances(name):
    import csv

    reference = {r["instance"]: int(r["chao1996_score"])
                 for r in csv.DictReader((TOP / "chao1996.csv").open())}
    s = read_top(TOP / f"{name}.txt")
    result = solve_ils(s, iterations=20000, restarts=2)
    assert check_plan(s, result.plan).ok
    assert result.objective >= reference[name]


def test_convert_from_top_and_bad_top_files(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert main(["convert", "--from", "top", str(TOP / "p7.3.b.txt"), "-o", str(out)]) == 0
    assert json.loads(out.read_text())["rounds"] == 1
    bad = tmp_path / "bad.txt"
    bad.write_text("n 3\nm 1\ntmax abc\n0 0 0\n1 1 5\n0 0 0\n")
    with pytest.raises(InputError, match=r"bad.txt: line 3: tmax: expected a number, got 'abc'"):
        read_top(bad)
    assert main(["convert", "--from", "top", str(bad), "-o", str(out)]) == 2
    assert "line 3: tmax" in capsys.readouterr().err
    Path(bad).write_text("n 4\nm 1\ntmax 5\n0 0 0\n1 1 5\n0 0 0\n")
    with pytest.raises(InputError, match="the header says 4 points, the file has 3"):
        read_top(bad)


def test_recombine_option_on_the_command_line(tmp_path):
    scn, out = tmp_path / "s.json", tmp_path / "p.json"
    assert main(["convert", "--from", "top", str(TOP / "p7.3.h.txt"), "-o", str(scn)]) == 0
    scores = {}
    for flag in ("off", "on"):
        assert main(["plan", str(scn), "--restarts", "2", "--iterations", "2000",
                     "--recombine", flag, "-o", str(out)]) == 0
        assert main(["check", str(scn), str(out)]) == 0
        plan = json.loads(out.read_text())
        assert ("recombine" in plan["runtime_s"]) == (flag == "on")
        scores[flag] = plan["metrics"]["weighted_coverage"]
    assert scores["on"] >= scores["off"]


class SpeedDependentEnergy:
    """A pluggable model: hover power and cruise energy per metre depend on the drone."""

    name = "speed-dependent"

    def tour_energy(self, distance_m, hover_s, drone):
        import numpy as np

        a, b = self.linear_coefficients(drone)
        return a * np.asarray(hover_s, dtype=float) + b * np.asarray(distance_m, dtype=float)

    def linear_coefficients(self, drone):
        return 2.0, 0.5 + 0.1 * drone.speed_mps

    def to_dict(self):
        return {"model": self.name}


def test_any_energy_model_with_a_linear_form():
    from dataclasses import replace

    base = random_scenario(5, targets=30, drones=2, rounds=3, heterogeneous=True)
    drones = (replace(base.drones[0], speed_mps=2.0), replace(base.drones[1], speed_mps=6.0))
    s = replace(base, drones=drones, energy=SpeedDependentEnergy())
    result = solve_ils(s, iterations=500)
    assert check_plan(s, result.plan).ok  # the checker applies the same model
    assert result.objective >= solve_gap(s).objective


def test_energy_model_without_a_linear_form_is_refused_clearly():
    from dataclasses import replace

    class Opaque(SpeedDependentEnergy):
        linear_coefficients = None

    s = replace(random_scenario(1, targets=8), energy=Opaque())
    with pytest.raises(ValueError, match="needs an energy model linear in hover seconds"):
        solve_ils(s, iterations=10)


def test_no_time_for_a_start_returns_gaps_plan_within_the_limit(monkeypatch):
    """A start is one kernel call that cannot stop (issue 24, item 21): with
    less time left than it needs, ils returns GaP's plan at once, status
    time_limit, instead of overrunning."""
    from earlybird.model.generate import generate_scenario
    from earlybird.solvers import ils, solve

    s = generate_scenario("fig1", seed=4, targets=60)
    monkeypatch.setattr(ils, "CONSTRUCT_S_PER_TARGET", 1.0)  # 60 s for 60 targets

    def overrun(*args, **kwargs):
        raise AssertionError("a start that cannot finish in time was begun")

    monkeypatch.setattr(ils, "_construct", overrun)
    result = solve(s, "ils", time_limit=5.0)
    assert result.status.value == "time_limit"
    assert result.plan.tours == solve(s, "gap").plan.tours


def test_route_capacity_holds_every_flight_and_a_full_route_takes_no_more(monkeypatch):
    # a flight through k targets at least d apart flies (k - 1) d metres at least
    # (in any uniform wind too, through the air): battery / (b d) + 1 targets at most
    from dataclasses import replace

    from earlybird.model.scenario import Drone, Scenario, Target
    from earlybird.model.wind import RoundWind, Wind, WindVector
    from earlybird.solvers import ils, solve

    targets = tuple(Target(f"t{k}", (50.0 * (k % 10), 40.0 * (k // 10))) for k in range(100))
    s = Scenario(drones=(Drone("u", (0.0, -40.0), 2000.0, 8.0),), targets=targets, rounds=3)
    capacity = ils.route_capacity(s)
    assert capacity == int(2000.0 / 40.0 + 2)
    windy = replace(s, wind=Wind(RoundWind(WindVector(5.0, 200.0))).spread(1.0))
    for scenario in (s, windy):
        plan = solve(scenario, "ils", seed=0, iterations=500).plan
        assert max(len(f) for f in plan.tours[0]) <= ils.route_capacity(scenario)
    monkeypatch.setattr(ils, "route_capacity", lambda scenario: 3)  # routes full at 3
    monkeypatch.setattr(ils, "_result", lambda scenario, tours, *a, **k: tours)  # the search's
    tours = ils.solve_ils(s, seed=0, iterations=500)
    assert 0 < max(len(f) for f in tours[0]) <= 3 < capacity


def test_a_one_round_portfolio_runs_its_restarts_in_every_worker(monkeypatch):
    # The kernels release the GIL: both threads search (each calls the kernel),
    # and the plan, made of what both found, passes the checker.
    import threading

    from earlybird.solvers import _ils_kernels

    kernel, names = _ils_kernels.search, set()

    def spy(*args):
        names.add(threading.current_thread().name)
        return kernel(*args)

    monkeypatch.setattr(_ils_kernels, "search", spy)
    s = read_top(TOP / "p7.3.h.txt")
    result = solve_ils(s, time_limit=2.0, workers=2)
    assert len(names) == 2
    assert result.status is Status.FEASIBLE and check_plan(s, result.plan).ok
    names.clear()
    solve_ils(s, time_limit=1.0, workers=1)
    assert names == {threading.main_thread().name}


def test_the_other_workers_search_on_while_the_pool_is_recombined(monkeypatch):
    # The last recombination runs in the caller's thread; the other workers
    # search until its time is up instead of idling, and what they find counts.
    import threading
    import time

    from earlybird.solvers import _ils_kernels
    from earlybird.solvers._pool import FlightPool

    kernel, recombine = _ils_kernels.search, FlightPool.recombine
    calls: list[tuple[str, float]] = []
    spans: list[tuple[float, float]] = []

    def spy(*args):
        calls.append((threading.current_thread().name, time.perf_counter()))
        return kernel(*args)

    def slow(self, *args, **kwargs):  # a programme that takes HiGHS a while
        start = time.perf_counter()
        time.sleep(0.3)
        tours = recombine(self, *args, **kwargs)
        spans.append((start, time.perf_counter()))
        return tours

    monkeypatch.setattr(_ils_kernels, "search", spy)
    monkeypatch.setattr(FlightPool, "recombine", slow)
    s = read_top(TOP / "p7.3.h.txt")
    result = solve_ils(s, time_limit=3.0, workers=2)
    start, end = spans[-1]  # the last: the plan's
    main = threading.main_thread().name
    assert any(name != main and start < t < end for name, t in calls)
    assert not any(name == main and start < t < end for name, t in calls)
    assert result.status is Status.FEASIBLE and check_plan(s, result.plan).ok


def test_the_callers_thread_searches_on_when_the_recombination_ends_early(monkeypatch):
    # A recombination done before the deadline (here: at once) leaves its
    # time to the search: the caller's thread joins the other workers.
    import threading
    import time

    from earlybird.solvers import _ils_kernels
    from earlybird.solvers._pool import FlightPool

    kernel = _ils_kernels.search
    calls: list[tuple[str, float]] = []
    ends: list[float] = []

    def spy(*args):
        calls.append((threading.current_thread().name, time.perf_counter()))
        return kernel(*args)

    def instant(self, *args, **kwargs):
        ends.append(time.perf_counter())
        return None

    monkeypatch.setattr(_ils_kernels, "search", spy)
    monkeypatch.setattr(FlightPool, "recombine", instant)
    s = read_top(TOP / "p7.3.h.txt")
    result = solve_ils(s, time_limit=3.0, workers=2)
    main = threading.main_thread().name
    assert any(name == main and t > ends[-1] for name, t in calls)
    assert result.status is Status.FEASIBLE and check_plan(s, result.plan).ok


def test_after_the_recombination_the_callers_thread_polishes_the_best_plan(monkeypatch):
    # The recombined plan (here: the best plan handed back as it is) is the
    # start of the caller's next search, at the cold POLISH_SCHEDULE.
    import threading
    import time

    from earlybird.solvers import _ils_kernels
    from earlybird.solvers._pool import FlightPool
    from earlybird.solvers.ils import POLISH_SCHEDULE

    kernel = _ils_kernels.search
    calls: list[tuple[str, float, float, list]] = []
    ends: list[tuple[float, list]] = []

    def spy(state, run_best, problem, params, *rest):
        tours = [list(state[0][u, : state[1][u]]) for u in range(state[1].shape[0])]
        calls.append((threading.current_thread().name, time.perf_counter(),
                      params.t_start / params.t_end, tours))
        return kernel(state, run_best, problem, params, *rest)

    def as_started(self, *args, start=None, **kwargs):
        ends.append((time.perf_counter(), start))
        return start

    monkeypatch.setattr(_ils_kernels, "search", spy)
    monkeypatch.setattr(FlightPool, "recombine", as_started)
    s = read_top(TOP / "p7.3.h.txt")
    result = solve_ils(s, time_limit=3.0, workers=2)
    main = threading.main_thread().name
    end, best = ends[-1]
    after = [(ratio, tours) for name, t, ratio, tours in calls if name == main and t > end]
    assert after and after[0][0] == pytest.approx(POLISH_SCHEDULE[0] / POLISH_SCHEDULE[1])
    assert after[0][1] == [[int(t) for t in drone[0]] for drone in best]
    assert result.status is Status.FEASIBLE and check_plan(s, result.plan).ok


def test_the_time_limit_counts_from_before_the_kernels_load(monkeypatch):
    # importing numba and loading its kernels took 0.4 s outside the clock: a
    # 5 s plan of 2,500 targets took 5.2 s (results/one-round-limit.md)
    from earlybird.solvers import ils

    order: list[str] = []

    class Clock(ils.Budget):
        def __init__(self, *args, **kwargs):
            order.append("clock")
            super().__init__(*args, **kwargs)

    kernels = ils._kernels
    monkeypatch.setattr(ils, "Budget", Clock)
    monkeypatch.setattr(ils, "_kernels", lambda: order.append("kernels") or kernels())
    s = read_top(TOP / "p7.2.e.txt")
    assert solve_ils(s, time_limit=1.0, workers=1).status is Status.FEASIBLE
    assert order[:2] == ["clock", "kernels"]


def test_the_final_recombination_keeps_time_to_build_its_plan(monkeypatch):
    # On a large map a start takes a while to build (here 0.2 s, made so), and
    # so does the recombined plan after the programme: the search leaves
    # FINAL_BUILDS times that, not a tenth of the time (0.2 s here), and the
    # programme is told to stop 1.5 times that before the deadline.
    import time

    from earlybird.solvers import ils
    from earlybird.solvers._pool import FlightPool

    construct = ils._construct
    limits: list[float | None] = []

    def slow(*args, **kwargs):
        time.sleep(0.2)
        return construct(*args, **kwargs)

    def as_started(self, *args, start=None, time_limit=None, **kwargs):
        limits.append(time_limit)
        return start

    monkeypatch.setattr(ils, "_construct", slow)
    monkeypatch.setattr(FlightPool, "recombine", as_started)
    s = read_top(TOP / "p7.2.e.txt")
    result = solve_ils(s, time_limit=3.0, workers=1, intensify=False)
    assert len(limits) == 1 and limits[0] is not None
    # left: at least FINAL_BUILDS * 0.2 = 0.8 s; given: that less 1.5 * 0.2
    assert limits[0] > 0.3
    assert result.status is Status.FEASIBLE and check_plan(s, result.plan).ok


def test_workers_leave_a_search_of_given_length_as_it_is():
    # without a time limit (or with restarts or iterations given) restarts run
    # one after the other: the same plan with any number of workers
    s = read_top(TOP / "p7.2.e.txt")
    one = solve_ils(s, iterations=3000, restarts=3, workers=1)
    four = solve_ils(s, iterations=3000, restarts=3, workers=4)
    assert one.plan.tours == four.plan.tours
    with pytest.raises(ValueError, match="workers"):
        solve_ils(s, iterations=10, workers=0)
