"""What every picture shares: safe labels, drone colours, atomic PNG files.

Figures are ``matplotlib.figure.Figure`` objects drawn without pyplot, so
saving one never changes matplotlib's global backend or state.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from earlybird.colours import DRONE_COLOURS
from earlybird.io.files import IMAGE_SUFFIXES, atomic_path


def label(text: str) -> str:
    """Input text (an id, a name) as a literal matplotlib label: ``$`` would
    start mathtext, which may fail to parse; escaped, it is a dollar sign."""
    return text.replace("$", r"\$")


def drone_colour(u: int) -> str:
    return DRONE_COLOURS[u % len(DRONE_COLOURS)]


def new_figure(**kwargs: Any) -> Any:
    from matplotlib.figure import Figure

    return Figure(**kwargs)


def save_figure(fig: Any, path: str | os.PathLike[str], dpi: int = 110) -> None:
    """Write ``fig`` to ``path`` (format from its extension, PNG for a device
    such as ``/dev/null``) atomically."""
    suffix = Path(path).suffix.lower().lstrip(".")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=suffix if f".{suffix}" in IMAGE_SUFFIXES else "png")
