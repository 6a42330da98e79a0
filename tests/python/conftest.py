import sys
from pathlib import Path

import pytest

import gearcore

# tests/support (drawing hidden cases and judging them) is test code, not part of the wheel
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from support.summary import SECTIONS  # noqa: E402


def pytest_terminal_summary(terminalreporter):
    for title, lines in SECTIONS.items():
        if lines:
            terminalreporter.section(title)
            for line in lines:
                terminalreporter.write_line(line)


@pytest.fixture(scope="session")
def preset():
    return gearcore.load_model("chen2014")
