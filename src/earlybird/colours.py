"""One colour per drone, the same in every picture and export.

Matplotlib's ``tab10`` cycle as ``#rrggbb``: the PNG plots, the Gantt
chart, the HTML report and the KML export all give drone u the colour
``DRONE_COLOURS[u % 10]``.
"""

from __future__ import annotations

DRONE_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
                 "#7f7f7f", "#bcbd22", "#17becf")
UNINSPECTED = "#999999"


def kml_colour(rgb: str, alpha: int = 255) -> str:
    """``#rrggbb`` as KML writes colours: ``aabbggrr`` (hex, alpha first)."""
    red, green, blue = rgb[1:3], rgb[3:5], rgb[5:7]
    return f"{alpha:02x}{blue}{green}{red}"
