import sys
from pathlib import Path

import pytest

import gearcore

# tests/support (drawing hidden cases and judging them) is test code, not part of the wheel
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from support.summary import SECTIONS  # noqa: E402

_WORKER_SECTIONS = "gearcore_summary_sections"


def pytest_sessionfinish(session):
    # an xdist worker hands its summary lines to the controller, which prints them
    workeroutput = getattr(session.config, "workeroutput", None)
    if workeroutput is not None:
        workeroutput[_WORKER_SECTIONS] = {title: list(lines) for title, lines in SECTIONS.items()}


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    for title, lines in getattr(node, "workeroutput", {}).get(_WORKER_SECTIONS, {}).items():
        SECTIONS.setdefault(title, []).extend(lines)


def pytest_terminal_summary(terminalreporter):
    for title, lines in SECTIONS.items():
        if lines:
            terminalreporter.section(title)
            for line in lines:
                terminalreporter.write_line(line)


@pytest.fixture(scope="session")
def preset():
    return gearcore.load_model("chen2014")
