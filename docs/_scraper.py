"""sphinx-gallery scraper for gearcore's own figures: the package draws on pyplot-free
``matplotlib.figure.Figure`` objects (``Diagnosis.plot_residuals()`` and the like return one), which
the matplotlib scraper, reading pyplot's figure list, does not see. Each such figure bound to a
name in the example, not yet embedded, is saved and embedded after the block that made it."""
from __future__ import annotations

from typing import Any


def figures(block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any]) -> str:
    from matplotlib.figure import Figure
    from sphinx_gallery.scrapers import figure_rst

    paths = []
    for value in list(block_vars["example_globals"].values()):
        if isinstance(value, Figure) and value.canvas.manager is None and not getattr(value, "_embedded", False):
            value._embedded = True
            path = next(block_vars["image_path_iterator"])
            value.savefig(path, dpi=110, bbox_inches="tight")
            paths.append(path)
    return figure_rst(paths, gallery_conf["src_dir"])
