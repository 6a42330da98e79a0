import sys
from pathlib import Path

import pytest

import gearcore

# tests/support (drawing hidden cases and judging them) is test code, not part of the wheel
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


@pytest.fixture(scope="session")
def preset():
    return gearcore.load_model("chen2014")
