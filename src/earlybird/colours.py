"""One colour per drone, the same in every picture and export.

Matplotlib's ``tab10`` cycle as ``#rrggbb``, then the light half of
``tab20`` and the dark shades of ``tab20b``/``tab20c``: 30 distinct colours.
The PNG plots, the Gantt chart, the HTML report, the web planner and the KML
export all give drone u the colour ``DRONE_COLOURS[u % 30]`` (a squad of
more than 30 drones repeats them, with the drone ids in every legend).
"""

from __future__ import annotations

DRONE_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
                 "#7f7f7f", "#bcbd22", "#17becf",
                 "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94", "#f7b6d2",
                 "#dbdb8d", "#9edae5", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173",
                 "#3182bd", "#e6550d", "#31a354", "#756bb1", "#636363", "#bd9e39")
UNINSPECTED = "#999999"


def kml_colour(rgb: str, alpha: int = 255) -> str:
    """``#rrggbb`` as KML writes colours: ``aabbggrr`` (hex, alpha first)."""
    red, green, blue = rgb[1:3], rgb[3:5], rgb[5:7]
    return f"{alpha:02x}{blue}{green}{red}"
