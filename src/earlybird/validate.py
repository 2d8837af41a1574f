"""The one check for numbers read from input: finite, not a bool."""

from __future__ import annotations

import math

MAX_COORDINATE_M = 1e7
"""Largest planar coordinate accepted, in metres (10,000 km, a quarter of the
Earth's circumference). Beyond it a local plane means nothing, and leg
lengths lose the precision that improvement loops compare."""


def is_finite_number(value: object) -> bool:
    """An int or float (not a bool), finite."""
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


def is_number(value: object) -> bool:
    """An int or float, not a bool (possibly infinite or NaN)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)
