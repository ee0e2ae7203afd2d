"""Test infrastructure: strict floating point, Agg backend, seeded rng, --runslow, the xdist order.

``make test`` runs the suite on two pytest-xdist workers (``pytest -n 2``; ``--dist loadgroup
--no-loadscope-reorder`` are in pyproject.toml's addopts: without the second, xdist would hand
out the biggest groups first). Each test is then a unit of work that the next free worker
takes in collection order, except that the tests of one ``xdist_group`` are one unit, run one
after another on one worker: ``"dask"``, the tests that start Dask clusters (a scheduler and
workers, each a process) or rely on a freed port staying free, so that they never start
clusters at the same time (and the charts' module fixture with a local cluster is built once),
and ``"config_fuzz"``, whose module caches skip repeated commands. On a worker the collection
starts with the longest work (:data:`FIRST`), so that it does not start last and keep one
worker busy after the other has finished; the rest keeps the file order.

The workers share numba's on-disk cache of the package kernels. numba writes each cache file
to a temporary name and renames it into place, and recompiles when an entry or a file is
missing, so two workers saving the same kernel with the same signature are harmless. Saving two
*signatures* of one kernel at the same moment is not: each process reads the index, takes the
first free data-file number and writes the index, then the data, so one entry can be lost (seen
with six processes) or, interleaved the other way (not seen; the order allows it), the index
can name the other signature's code. :func:`_serialize_numba_cache_saves` makes that save one
step across the processes that run this conftest (a fresh clone compiles every kernel during
its first run).
"""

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


def _serialize_numba_cache_saves() -> None:
    """Hold an exclusive ``flock`` on ``numba-save.lock`` in the cache folder while numba saves an
    entry there (module docstring). numba has no option for it, so its ``save`` is wrapped; a numba
    without that method is left alone."""
    import fcntl

    from numba.core import caching

    save = getattr(caching.IndexDataCacheFile, "save", None)
    if save is None or getattr(save, "serialized", False):
        return

    def serialized_save(self, *args, **kwargs):
        folder = getattr(self, "_cache_path", None)
        if folder is None:
            return save(self, *args, **kwargs)
        with open(os.path.join(folder, "numba-save.lock"), "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
            return save(self, *args, **kwargs)

    serialized_save.serialized = True
    caching.IndexDataCacheFile.save = serialized_save


_serialize_numba_cache_saves()


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False, help="run tests marked slow")


#: under xdist, what a worker's collection starts with, longest first: ``singletrack reproduce
#: --quick`` (about 80 s alone), then the Dask group (one unit of about 30 s)
FIRST = ("test_reproduce.py", "xdist_group:dask")


def _start_rank(item) -> int:
    """Position of ``item``'s work in :data:`FIRST` (``len(FIRST)`` for the rest)."""
    mark = item.get_closest_marker("xdist_group")
    group = None if mark is None else f"xdist_group:{mark.args[0] if mark.args else mark.kwargs.get('name')}"
    for i, what in enumerate(FIRST):
        if what in (item.path.name, group):
            return i
    return len(FIRST)


def pytest_collection_modifyitems(config, items):
    if hasattr(config, "workerinput"):  # an xdist worker: every worker sorts alike (a stable sort)
        items.sort(key=_start_rank)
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


@pytest.fixture(scope="module")
def case50():
    """The paper's car at 50 m/s: (model, reduced model, the gain placing the reduced poles −10, −15)."""
    import singletrack as st

    m = st.SingleTrack(st.paper())
    red = st.reduce(m)
    return m, red, st.design(red, (-10, -15)).F
