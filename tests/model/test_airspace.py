"""Restricted airspace: shortest paths against hand-computed values, the
visibility test against shapely alone, and bad input (formats.md,
"Optional keys: restricted airspace")."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

shapely = pytest.importorskip("shapely")

from earlybird.errors import InputError  # noqa: E402
from earlybird.io.formats import read_scenario, scenario_from_dict, scenario_to_dict  # noqa: E402
from earlybird.model.airspace import Airspace, Zone  # noqa: E402
from earlybird.model.scenario import Drone, Scenario, Target  # noqa: E402
from tests.conftest import zoned_scenario  # noqa: E402


def _scenario(depot, targets, no_fly=(), boundary=None):
    return Scenario(drones=(Drone("d", depot, 1e9, 10.0),),
                    targets=tuple(Target(f"t{k}", xy) for k, xy in enumerate(targets)),
                    rounds=1, airspace=Airspace(no_fly=tuple(no_fly), boundary=boundary))


def test_square_between_two_points_goes_round_a_corner():
    s = _scenario((0.0, 0.0), [(4.0, 0.0)],
                  [Zone("sq", ((1, -1), (3, -1), (3, 1), (1, 1)))])
    assert s.depot_distance_m[0, 0] == pytest.approx(2 + 2 * math.sqrt(2))
    path = s.legs.path(s.depot_node(0), 0)
    assert len(path) == 4 and {tuple(p) for p in path[1:3]} in (
        {(1.0, -1.0), (3.0, -1.0)}, {(1.0, 1.0), (3.0, 1.0)})


def test_u_shaped_zone_leaves_by_its_opening():
    u = Zone("u", ((0, 0), (10, 0), (10, 10), (8, 10), (8, 2), (2, 2), (2, 10), (0, 10)))
    s = _scenario((5.0, 5.0), [(5.0, -2.0), (1.0, 5.0), (0.0, 5.0)], [u])
    up = math.hypot(3, 5)  # (5, 5) to the arm's top corner (2, 10)
    assert s.depot_distance_m[0, 0] == pytest.approx(up + 2 + 10 + math.hypot(5, 2))
    assert s.blocked_targets == {1: "u"}  # inside the arm
    assert s.depot_distance_m[0, 2] == pytest.approx(up + 2 + 5)  # on the outer edge
    assert s.reachable.tolist() == [[True, False, True]]


def test_a_hole_is_free_but_closed_off():
    zone = Zone("ring", ((0, 0), (10, 0), (10, 10), (0, 10)),
                holes=(((3, 3), (7, 3), (7, 7), (3, 7)),))
    s = _scenario((-5.0, 5.0), [(4.0, 4.0), (6.0, 6.0), (12.0, 5.0)], [zone])
    assert s.blocked_targets == {}  # the hole is free airspace
    assert np.isinf(s.depot_distance_m[0, :2]).all()  # but nothing leads into it
    assert s.distance_m[0, 1] == pytest.approx(math.hypot(2, 2))  # inside: straight
    assert s.depot_distance_m[0, 2] == pytest.approx(math.hypot(5, 5) + 10 + math.hypot(2, 5))
    assert not s.reachable[0, 0] and s.reachable[0, 2]


def test_boundary_corner_bends_the_path():
    ring = ((0, 0), (10, 0), (10, 4), (4, 4), (4, 10), (0, 10))  # an L, reflex at (4, 4)
    s = _scenario((8.0, 2.0), [(2.0, 8.0), (20.0, 2.0)], boundary=ring)
    assert s.depot_distance_m[0, 0] == pytest.approx(math.hypot(4, 2) * 2)
    assert s.blocked_targets == {1: "boundary"}
    assert s.legs.path(s.depot_node(0), 0)[1].tolist() == [4.0, 4.0]


def test_overlapping_zones_count_as_their_union():
    a = Zone("a", ((1, -1), (3, -1), (3, 1), (1, 1)))
    b = Zone("b", ((2, -2), (4, -2), (4, 0.5), (2, 0.5)))
    s = _scenario((0.0, 0.0), [(5.0, 0.0)], [a, b])
    # round the union's top: (1, 1), (3, 1), (4, 0.5), then down to (5, 0)
    expected = math.hypot(1, 1) + 2 + math.hypot(1, 0.5) + math.hypot(1, 0.5)
    assert s.depot_distance_m[0, 0] == pytest.approx(expected)


def test_without_airspace_nothing_changes():
    s = zoned_scenario(1)
    plain = Scenario(drones=s.drones, targets=s.targets, rounds=s.rounds)
    assert not plain.legs.restricted
    assert np.allclose(plain.distance_m, np.hypot(*(s.target_xy[:, None] - s.target_xy).T).T)
    assert scenario_to_dict(plain).keys().isdisjoint({"no_fly", "boundary"})


def test_lengths_never_below_straight_and_symmetric():
    s = zoned_scenario(3, targets=30, boundary=True)
    straight = np.hypot(*(s.target_xy[:, None] - s.target_xy).T).T
    m = s.distance_m
    finite = np.isfinite(m)
    assert (m[finite] >= straight[finite] - 1e-9).all()
    assert np.array_equal(m, m.T, equal_nan=True)
    # the triangle inequality holds over the reachable stops
    k = np.flatnonzero(np.isfinite(m[1]))
    sub = m[np.ix_(k, k)]
    assert (sub[:, None, :] <= sub[:, :, None] + sub[None, :, :] + 1e-9).all()


def test_visibility_agrees_with_shapely_everywhere():
    """The numpy pre-test only decides what it is sure of: on random segments,
    segments between corners and segments along edges the result is shapely's."""
    s = zoned_scenario(2, targets=40, boundary=True)
    legs = s.legs
    rng = np.random.default_rng(0)
    free = legs.points[legs.free_stops]
    corners = legs.corners
    pool = np.vstack([free, corners])
    p = pool[rng.integers(0, len(pool), 3000)]
    q = pool[rng.integers(0, len(pool), 3000)]
    ring = np.asarray(s.airspace.no_fly[1].polygon)  # along the U's own edges
    p = np.vstack([p, ring, ring[:4]])
    q = np.vstack([q, np.roll(ring, -1, axis=0), ring[2:6]])
    lines = shapely.linestrings(np.stack([p, q], axis=1))
    reference = shapely.covers(legs._free, lines)
    same = (p == q).all(axis=1)
    reference[same] = True
    assert np.array_equal(legs.visible(p, q), reference)


def _write(tmp_path, data):
    path = tmp_path / "zoned.json"
    path.write_text(json.dumps(data))
    return path


@pytest.fixture
def zoned_doc():
    return scenario_to_dict(zoned_scenario(1))


def test_scenario_file_round_trips(tmp_path, zoned_doc):
    back = read_scenario(_write(tmp_path, zoned_doc))
    assert scenario_to_dict(back) == zoned_doc
    assert zoned_doc["no_fly"][1]["id"] == "u"


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d["no_fly"][0].update(polygon=[[0, 0], [10, 10], [10, 0], [0, 10]]),
     r"zoned.json: no_fly\[square\].polygon: the ring is not simple \(self-intersection at "
     r"\(5 5\)|zoned.json: no_fly\[square\].polygon: the ring is not simple"),
    (lambda d: d["no_fly"][0].update(polygon=[[0, 0], [1, 1], [0, 0]]),
     r"no_fly\[square\].polygon: a ring needs at least 3 distinct vertices, got 2"),
    (lambda d: d["no_fly"][0].update(polygon=[[0, 0], [1, float("nan")], [2, 0]]),
     r"no_fly\[square\].polygon\[1\]: must be two finite numbers"),
    (lambda d: d["no_fly"][0].update(holes=[[[100, 100], [101, 100], [101, 101]]]),
     r"no_fly\[square\].holes\[0\]: the hole is not inside the zone's polygon"),
    (lambda d: d["drones"][0].update(depot=[30.0, 30.0]),
     r"drone 'u1': depot \[30.0, 30.0\] is inside no-fly zone 'square'"),
    (lambda d: d.update(boundary=[[0, 0], [10, 0], [10, 10]]),
     r"depot \[25.0, -10.0\] is outside the boundary"),
    (lambda d: d.update(boundary="everywhere"),
     r"boundary: must be a list of \[x, y\] vertices, got 'everywhere'"),
    (lambda d: d.update(no_fly={"id": "z"}),
     r"no_fly: must be a list of zones"),
    (lambda d: d["no_fly"][1].update(id="square"),
     r"no_fly: duplicate zone id 'square'"),
])
def test_bad_airspace_is_one_line_naming_file_and_zone(tmp_path, zoned_doc, edit, message):
    edit(zoned_doc)
    path = _write(tmp_path, zoned_doc)
    with pytest.raises(InputError, match=message) as info:
        read_scenario(path)
    assert "\n" not in str(info.value) and str(path.name) in str(info.value)


def test_targets_inside_zones_are_unreachable_not_errors(zoned_doc):
    s = scenario_from_dict(zoned_doc)
    assert s.blocked_targets == {0: "square"}
    assert 0 in s.unreachable_targets


def test_zones_that_cut_a_depot_off_make_its_targets_unreachable(tmp_path, capsys):
    """Not an error: a depot walled in by a ring-shaped zone reaches nothing;
    the other drone still plans, and the summary says so."""
    from earlybird.cli import main
    from earlybird.io.formats import write_scenario

    wall = Zone("wall", ((-5, -5), (5, -5), (5, 5), (-5, 5)),
                holes=(((-3, -3), (3, -3), (3, 3), (-3, 3)),))
    s = Scenario(drones=(Drone("walled", (0.0, 0.0), 1e4, 10.0),
                         Drone("free", (20.0, 0.0), 1e4, 10.0)),
                 targets=tuple(Target(f"t{k}", (10.0 + k, 10.0)) for k in range(4)),
                 rounds=2, airspace=Airspace(no_fly=(wall,)))
    assert not s.reachable[0].any() and s.reachable[1].all()
    path = tmp_path / "walled.json"
    write_scenario(s, path)
    assert main(["plan", str(path), "-o", str(tmp_path / "p.json")]) == 0
    assert "covered            4/4" in capsys.readouterr().out


def test_more_stops_than_the_matrix_holds_take_the_corner_legs():
    from earlybird.model import distances

    zone = Zone("z", ((1, 1), (2, 1), (2, 2)))
    targets = tuple(Target(f"t{k}", (float(k), 10.0)) for k in range(distances.MAX_AIRSPACE_STOPS))
    s = Scenario(drones=(Drone("d", (0.0, 0.0), 1e4, 10.0),), targets=targets, rounds=1,
                 airspace=Airspace(no_fly=(zone,)))
    assert isinstance(s.legs, distances.CornerLegs)
