"""The search state, the fixed data and the parameters of a search call: named
tuples, which numba compiles field by field (the package docstring)."""

from __future__ import annotations

from collections import namedtuple

OR_OPT_MAX = 200
"""Or-opt polishes a start's flights up to this many targets (2-opt all of them)."""

Routes = namedtuple("Routes", ["nodes", "length", "rdist", "rhover", "where", "edge"])
Problem = namedtuple(
    "Problem",
    [
        "x",
        "y",
        "matrix",
        "route_key",
        "depot0",
        "end0",
        "hover_s",
        "values",
        "hover_cost",
        "distance_cost",
        "route_cap",
        "release",
        "n_rounds",
        "weights",
        "neighbours",
        "eps",
    ],
)
SearchParams = namedtuple(
    "SearchParams",
    [
        "it_from",
        "it_to",
        "period",
        "seed",
        "energy_price",
        "t_start",
        "t_end",
        "max_strings",
        "max_string_len",
        "polish",
        "granular",
    ],
)
