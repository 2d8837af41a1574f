"""Visiting orders: valid permutations, and short."""

import itertools

import numpy as np
import pytest

from earlybird.tours.tsp import TSP_METHODS, cyclic_tour, tour_length


def _optimal_length(xy):
    n = len(xy)
    best = np.inf
    for perm in itertools.permutations(range(1, n)):
        best = min(best, tour_length(xy, np.array((0, *perm))))
    return best


@pytest.mark.parametrize("method", TSP_METHODS)
@pytest.mark.parametrize("n", [1, 2, 3, 4, 17, 120])
def test_tour_is_a_permutation(method, n):
    xy = np.random.default_rng(n).uniform(0, 100, size=(n, 2))
    assert sorted(cyclic_tour(xy, method).tolist()) == list(range(n))


def test_coincident_points_are_all_visited():
    xy = np.array([[0, 0], [0, 0], [1, 1], [1, 1], [5, 0], [5, 0]], dtype=float)
    for method in TSP_METHODS:
        assert sorted(cyclic_tour(xy, method).tolist()) == list(range(6))


@pytest.mark.parametrize("seed", range(5))
def test_2opt_is_near_optimal_on_tiny_instances(seed):
    xy = np.random.default_rng(seed).uniform(0, 100, size=(8, 2))
    assert tour_length(xy, cyclic_tour(xy, "2opt")) <= 1.05 * _optimal_length(xy)


def test_christofides_is_within_its_guarantee_on_tiny_instances():
    for seed in range(3):
        xy = np.random.default_rng(seed).uniform(0, 100, size=(8, 2))
        assert tour_length(xy, cyclic_tour(xy, "christofides")) <= 1.5 * _optimal_length(xy)


def test_2opt_beats_christofides_on_uniform_points():
    # The reason it is the default: on 300 uniform points 2-opt + Or-opt is
    # a few % above optimal, Christofides (networkx) around 10-15 %.
    xy = np.random.default_rng(7).uniform(0, 2000, size=(300, 2))
    assert tour_length(xy, cyclic_tour(xy, "2opt")) < tour_length(
        xy, cyclic_tour(xy, "christofides"))


def test_unknown_method_lists_the_known_ones():
    with pytest.raises(ValueError, match="known: 2opt, christofides"):
        cyclic_tour(np.zeros((5, 2)), "lkh")
