"""Sphinx configuration of gearcore's documentation site (``make docs``).

Sphinx with MyST-Parser: the pages stay Markdown (they read on GitHub as they are), the API
reference is generated from the docstrings (autodoc/autosummary) and the example gallery is
executed at build time (sphinx-gallery), as in matplotlib, scikit-learn and MNE.
"""
from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import gearcore

DOCS = Path(__file__).resolve().parent
REPO = DOCS.parent
sys.path.insert(0, str(DOCS))  # _scraper: the gallery's scraper of gearcore's own figures

project = "gearcore"
author = "the gearcore authors"
copyright = "the gearcore authors, BSD-3-Clause"
release = version = gearcore.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
# docs/README.md is the folder's index on GitHub; the site's index is index.md
exclude_patterns = ["README.md", "_build", "**/.ipynb_checkpoints", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.zip", "auto_examples/*.json",
                    "auto_examples/*.md5", "auto_examples/*.codeobj.json"]
templates_path = ["_templates"]

# MyST: GitHub-style anchors for "page.md#a-heading" links; $…$ maths; tables and fences as GitHub
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
# the index's toctree is completed at read time (_complete_toctree): an entry whose page is not
# in docs/ is left out, and every top-level page not listed is added at the end
suppress_warnings: list[str] = []

# API reference
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_format = "short"
autodoc_preserve_defaults = True
add_module_names = False

# the gallery: every examples/*.py is run at build time and its figures embedded
sphinx_gallery_conf = {
    "examples_dirs": str(REPO / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"/_",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "show_memory": False,
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib", "_scraper.figures"),
    "default_thumb_file": None,
    "reset_modules": ("matplotlib",),
    "min_reported_time": 1,
}
os.environ.setdefault("MPLBACKEND", "agg")

html_theme = "alabaster"
html_title = f"gearcore {release}"
html_static_path: list[str] = []
html_theme_options = {"description": "Nonlinear torsional dynamics of a gear pair, and diagnosis of rig data",
                      "fixed_sidebar": True, "page_width": "1100px", "sidebar_width": "240px"}
html_show_sourcelink = False


_LITERAL = re.compile(r"(``.*?``|`[^`]*`)")


def _bars_as_text(app, what, name, obj, options, lines):
    """Docstrings are prose: a ``|x|`` is an absolute value, not a reST substitution."""
    for i, line in enumerate(lines):
        if "|" in line:
            parts = _LITERAL.split(line)
            lines[i] = "".join(p if j % 2 else p.replace("|", r"\|") for j, p in enumerate(parts))


def _complete_toctree(app, docname, source):
    """The index's toctree names pages that other parts of the project write (decision-rule,
    validation-sets, folds, runup): a named page that does not exist yet is left out, and a
    top-level page that the list does not name is appended, so neither warns."""
    if docname != root_doc:
        return
    text = source[0]
    start = text.index("```{toctree}")
    end = text.index("```", start + 3)
    lines = text[start:end].splitlines()
    head = [line for line in lines if line.startswith(("```", ":")) or not line.strip()]
    entries = [line.strip() for line in lines if line.strip() and line not in head]
    kept = [e for e in entries if (DOCS / f"{e}.md").is_file() or (DOCS / f"{e}.rst").is_file()
            or e.startswith("auto_examples/")]
    pages = sorted(p.stem for p in DOCS.glob("*.md")
                   if p.stem not in ("index", "README") and not p.stem.startswith("api-module-"))
    kept += [p for p in pages if p not in kept]
    source[0] = text[:start] + "\n".join([*head, *kept, ""]) + text[end:]


def setup(app):
    app.connect("autodoc-process-docstring", _bars_as_text)
    app.connect("source-read", _complete_toctree)
