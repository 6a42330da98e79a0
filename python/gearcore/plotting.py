"""Figures without pyplot: ``matplotlib.figure.Figure`` needs no backend and no global state, so
figures can be drawn from worker threads and importing gearcore never selects a backend."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from .io_atomic import atomic_path


def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float] = (6.4, 4.8),
             **kwargs: Any) -> tuple[Figure, Any]:
    """Like ``pyplot.subplots``: a new figure and its axes (an array unless ``squeeze`` leaves one).

    ``nrows``, ``ncols``: the number of rows and columns of axes; ``figsize``: (width, height) in
    inches."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def save_png(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` as PNG at ``path``, whole or not at all, at ``dpi`` (dots per inch)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format="png")
    return path
