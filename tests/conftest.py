"""Test infrastructure: strict floating point, Agg backend, seeded rng, --runslow."""

import os

# one BLAS thread, set before numpy loads its BLAS (later has no effect): the suite's matrices are
# small, and a second thread only fights the other test work for the two cores of a CI machine
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import matplotlib  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

matplotlib.use("Agg")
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
