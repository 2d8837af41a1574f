"""The objective of a search state: W(N) and the total energy."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def objective(length, rdist, rhover, nodes, values, weights, n_rounds, hover_cost, distance_cost):
    """(W(N), total energy) of the state."""
    covered, energy = 0.0, 0.0
    for r in range(length.shape[0]):
        u = r // n_rounds
        w = weights[r % n_rounds]
        for k in range(length[r]):
            covered += values[nodes[r, k]] * w
        if length[r] > 0:
            energy += hover_cost[u] * rhover[r] + distance_cost[u] * rdist[r]
    return covered, energy
