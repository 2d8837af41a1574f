"""The timeline: CSV cells safe for spreadsheets, terminal text safe for terminals."""

from dataclasses import replace

from earlybird.io.timeline import csv_cell
from earlybird.model.timeline import timeline_text
from earlybird.solvers import solve
from tests.conftest import random_scenario


def test_formula_like_cells_are_quoted():
    for text in ("=1+1", "+1", "-1", "@SUM(A1)", "\tx"):
        assert csv_cell(text) == "'" + text
    assert csv_cell("t1") == "t1"


def test_timeline_text_escapes_control_characters():
    s = random_scenario(3, targets=6)
    s = replace(s, drones=(replace(s.drones[0], id="u\x1b[31mred"), *s.drones[1:]))
    text = timeline_text(s, solve(s, "gap").plan)
    assert "\x1b" not in text and "u\\x1b[31mred" in text
