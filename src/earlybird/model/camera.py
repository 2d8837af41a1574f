"""A nadir pinhole camera over flat ground: what it sees across at a height,
the height at which it sees a width, and the ground sampling distance.

The scenario's search areas give a sensor footprint (the image's ground
width, ``footprint_m``); a settings file may give the camera instead
(``sensor_width_mm``, ``focal_length_mm``, ``image_width_px``) with the
flying height or a resolution to keep (``max_gsd_cm``). Results are rounded
to the micrometre so that 60 m x 13.2 / 8.8 is 90, not 89.99999999999999.
"""

from __future__ import annotations

import math


def footprint_at(altitude_m: float, sensor_width_mm: float, focal_length_mm: float) -> float:
    """The ground width (m) the image covers from ``altitude_m``: h w / f."""
    return round(altitude_m * sensor_width_mm / focal_length_mm, 6)


def altitude_for(footprint_m: float, sensor_width_mm: float, focal_length_mm: float) -> float:
    """The height (m) from which the image covers ``footprint_m``: F f / w."""
    return round(footprint_m * focal_length_mm / sensor_width_mm, 6)


def ground_sampling_cm(footprint_m: float, image_width_px: float) -> float:
    """Centimetres of ground a pixel spans (the ground sampling distance)."""
    return 100.0 * footprint_m / image_width_px


def highest_altitude(altitude_m: float, gsd_cm: float, max_gsd_cm: float) -> float:
    """The highest height (m, rounded down to the decimetre) at which the
    ground sampling distance, ``gsd_cm`` at ``altitude_m``, is at most
    ``max_gsd_cm`` (it grows linearly with the height)."""
    return math.floor(altitude_m * max_gsd_cm / gsd_cm * 10) / 10
