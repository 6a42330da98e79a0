"""The project's own docs cover what the code defines: every model-file key and every solver option
in docs/model.md (§13, §14), every catalogue effect in docs/data-format.md (§7), and the section
numbers that the code cites exist."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from gearcore import _core
from gearcore.diagnosis.effects import CATALOGUE
from gearcore.simulate import SOLVER_OPTIONS

DOCS = Path(__file__).resolve().parents[2] / "docs"
REPO = DOCS.parent


def _text(name: str) -> str:
    path = DOCS / name
    if not path.is_file():
        pytest.skip(f"{path} is not in this checkout (an installed-package test run)")
    return path.read_text(encoding="utf-8")


def _sections(text: str) -> set[str]:
    """Numbers of the '## N.' and '### N.M' headings."""
    return set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)\.? ", text, flags=re.M))


def test_every_model_key_is_documented():
    text = _text("model.md")
    missing = [k["key"] for k in _core.config_keys() if f"`{k['key']}`" not in text]
    assert not missing, f"docs/model.md §13 lacks these model-file keys: {missing}"


def test_every_solver_option_is_documented():
    text = _text("model.md")
    names = ("revolutions", "samples_per_mesh", "rtol", "atol", *SOLVER_OPTIONS)
    missing = [n for n in names if f"`{n}`" not in text]
    assert not missing, f"docs/model.md §14 lacks these solver options: {missing}"


def test_every_catalogue_effect_is_documented():
    text = _text("data-format.md")
    missing = [e for e in CATALOGUE if f"`{e}`" not in text]
    assert not missing, f"docs/data-format.md §7 lacks these effects: {missing}"


def test_cited_sections_exist():
    """Every 'docs/model.md §N' or 'docs/data-format.md §N' in the repository names a real section."""
    pages = {name: _sections(_text(name)) for name in ("model.md", "data-format.md")}
    bad = []
    for path in [*REPO.glob("README.md"), *(REPO / "docs").glob("*.md"), *(REPO / "cpp").rglob("*.[ch]pp"),
                 *(REPO / "python").rglob("*.py"), *(REPO / "tests").rglob("*.py"), *(REPO / "tests").rglob("*.cpp")]:
        for page, number in re.findall(r"(model\.md|data-format\.md) §(\d+(?:\.\d+)?)", path.read_text(encoding="utf-8")):
            if number not in pages[page]:
                bad.append(f"{path.relative_to(REPO)}: {page} §{number}")
    assert not bad, f"citations of sections that do not exist: {bad}"
