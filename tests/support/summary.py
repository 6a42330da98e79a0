"""Lines that tests want shown at the end of the pytest run, by section (printed by conftest)."""
from __future__ import annotations

SECTIONS: dict[str, list[str]] = {}


def section(title: str) -> list[str]:
    """The list of lines of section ``title``; append to it."""
    return SECTIONS.setdefault(title, [])
