"""Pictures: drawn on the ax given, saved without touching matplotlib's global state."""

import matplotlib

from earlybird.plotting import plot_flights, plot_gantt, save_gantt, save_plan_figure
from earlybird.plotting._figure import label, new_figure
from earlybird.solvers import solve
from tests.conftest import random_scenario


def test_saving_changes_no_global_state(tmp_path):
    import matplotlib.pyplot as plt

    backend = matplotlib.get_backend()
    s = random_scenario(3, targets=10)
    plan = solve(s, "gap").plan
    save_plan_figure(s, plan, tmp_path / "p.png")
    save_gantt(s, plan, tmp_path / "g.png")
    assert matplotlib.get_backend() == backend and plt.get_fignums() == []
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_flights_are_drawn_on_the_given_ax():
    s = random_scenario(3, targets=10)
    plan = solve(s, "gap").plan
    fig = new_figure()
    ax = fig.subplots()
    assert plot_flights(s, plan, ax=ax) is ax
    assert len(ax.lines) == len(plan.flights())
    ax2 = new_figure().subplots()
    plot_gantt(s, plan, ax2)
    assert len(ax2.patches) == len(plan.flights())


def test_labels_keep_dollar_signs_literal():
    assert label("$x$") == r"\$x\$"


def test_over_terrain_the_flights_are_drawn_on_the_shaded_relief():
    from dataclasses import replace

    from earlybird.model.generate import generate_scenario
    from earlybird.plotting.flights import plot_flights
    from earlybird.solvers import solve
    from tests.model.test_terrain import hills

    s = replace(generate_scenario("fig1", seed=2, targets=20), terrain=hills())
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    plot_flights(s, solve(s, "gap").plan, ax=ax)
    (image,) = ax.get_images()
    shade = image.get_array()
    assert shade.shape == s.terrain.heights.shape and 0 <= shade.min() < shade.max() <= 1
    # the axes show the plan, not the terrain's wider grid
    assert ax.get_xlim()[0] > s.terrain.extent[0]
    plt.close(fig)
