"""Test infrastructure: strict floating point, Agg backend, seeded rng, --runslow."""

import os

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
os.environ.setdefault("OMP_NUM_THREADS", "1")
np.seterr(all="raise", under="ignore")


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False, help="run tests marked slow")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


@pytest.fixture
def paper_model():
    from singletrack.model import SingleTrack
    from singletrack.params import paper

    return SingleTrack(paper())
