"""Where chunks run: in this process, on a local Dask cluster, or on an existing one.

Chunks run

* serially in this process (``scheduler="serial"``),
* on a local Dask cluster, ``LocalCluster(n_workers=workers, threads_per_worker=1)``
  (``scheduler="local"``),
* on an existing Dask cluster (``scheduler="tcp://HOST:PORT"``, ``scheduler_file=...`` or a
  :class:`distributed.Client`),
* or, by default (``scheduler=None``), serially for the first chunk, which times the cell,
  and on a local cluster for the rest if the estimated serial time of what is left exceeds
  ``auto_parallel_s`` (big grids).

When a worker dies the scheduler hands its tasks to the remaining workers; tasks are also
submitted with ``retries`` for errors raised inside a task. Workers of a local cluster start
with one BLAS/OpenMP thread (``OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = MKL_NUM_THREADS = 1``,
:data:`~singletrack.charts.tasks.BLAS_ENV`).
"""

from __future__ import annotations

import logging
import os
import socket
from pathlib import Path

from ..errors import SingletrackError
from .tasks import BLAS_ENV, compute_chunk

__all__ = ["ChartError"]


class ChartError(SingletrackError, RuntimeError):
    """A chart cannot run: unreachable scheduler, missing kernel, broken checkpoints."""



def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _serial(spec, todo):
    for ck in todo:
        yield ck, compute_chunk(spec, ck.start, ck.stop)


def _probe(address: str, timeout: float) -> None:
    """Fail fast when nothing listens at a ``tcp://HOST:PORT`` address (connection refused)."""
    from urllib.parse import urlsplit

    if "://" not in address:
        address = "tcp://" + address
    u = urlsplit(address)
    if u.scheme != "tcp" or u.hostname is None or u.port is None:
        return  # other protocols: let distributed try
    with socket.create_connection((u.hostname, u.port), timeout=timeout):
        pass


def _connect(scheduler, scheduler_file, connect_timeout):
    from distributed import Client

    where = scheduler if scheduler is not None else f"scheduler file {scheduler_file}"
    try:
        if scheduler_file is None:
            _probe(str(scheduler), connect_timeout)
        if scheduler_file is not None:
            if not Path(scheduler_file).is_file():
                raise OSError(f"no such file {scheduler_file}")
            return Client(scheduler_file=str(scheduler_file), timeout=connect_timeout)
        return Client(scheduler, timeout=connect_timeout)
    except (OSError, TimeoutError, ValueError) as e:
        raise ChartError(
            f"cannot connect to the Dask scheduler at {where} within {connect_timeout:g} s ({type(e).__name__}: "
            f"{e}). Check that `dask scheduler` runs there and the address is right, or drop --scheduler to "
            "use a local cluster (--serial for none).") from None


def _local_cluster(workers: int):
    """``LocalCluster(n_workers=workers, threads_per_worker=1)`` on 127.0.0.1, BLAS pinned."""
    from distributed import Client, LocalCluster

    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL, env=dict(BLAS_ENV))
    except Exception as e:  # noqa: BLE001 - said in one paragraph
        raise ChartError(f"cannot start a local Dask cluster with {workers} workers ({type(e).__name__}: {e}); "
                         "use --serial, or start one with `dask scheduler` / `dask worker` and pass "
                         "--scheduler ADDRESS") from None
    return cluster, Client(cluster)


def _close_quietly(cluster) -> None:
    """Close a local cluster, ignoring errors of the teardown."""
    try:
        cluster.close()
    except Exception:  # noqa: BLE001 - nothing useful to report after the chart is done
        pass


def _dask(client, spec, todo, retries):
    from distributed import as_completed

    futs = {}
    for ck in todo:
        f = client.submit(compute_chunk, spec, ck.start, ck.stop, retries=retries, pure=False,
                          key=f"singletrack-chart-{ck.index}-{ck.key[:16]}")
        futs[f] = ck
    try:
        for f in as_completed(list(futs)):
            ck = futs[f]
            try:
                res = f.result()
            except Exception as e:
                raise ChartError(f"chunk {ck.index} (cells {ck.start}-{ck.stop - 1}) failed on the Dask cluster "
                                 f"after {retries} retries: {type(e).__name__}: {e}") from None
            yield ck, res
    finally:
        client.cancel([f for f in futs if not f.done()])
