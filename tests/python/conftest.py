import pytest

import gearcore


@pytest.fixture(scope="session")
def preset():
    return gearcore.load_model("chen2014")
