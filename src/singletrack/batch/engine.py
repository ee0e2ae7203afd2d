"""Where chunks run: in this process, on a local Dask cluster, or on an existing one.

An :class:`Engine` runs the chunks of one job as its :class:`~singletrack.batch.ExecutionOptions`
say:

* serially in this process (``scheduler="serial"``),
* on a local Dask cluster, ``LocalCluster(n_workers=workers, threads_per_worker=1)`` on
  127.0.0.1, its workers started with one BLAS/OpenMP thread (:data:`~singletrack.batch.BLAS_ENV`)
  (``scheduler="local"``),
* on an existing Dask cluster (``scheduler="tcp://HOST:PORT"``, ``scheduler_file=...`` or a
  :class:`distributed.Client`),
* or, with ``scheduler=None``, as the call's ``auto`` says: ``"time"`` runs the first chunk
  here, which times the cell, and the rest on a local cluster if their estimated serial time
  exceeds ``auto_parallel_s``; ``"local"`` uses a local cluster when two chunks or more are
  left; ``"serial"`` stays here.

One client is opened on first need and serves every call of the engine (the stages of a
basin); :meth:`Engine.prestart` boots a local cluster on a background thread while this
process computes something else. When a worker dies the scheduler hands its tasks to the
remaining workers; tasks are also submitted with ``retries`` for errors raised inside a task.
Every failure is a :class:`BatchError`.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from ..errors import SingletrackError
from .chunks import BLAS_ENV, Chunk
from .options import ExecutionOptions

__all__ = ["BatchError", "Execution", "Engine", "run_chunks", "auto_mode", "cpu_count"]

#: what ``auto`` may say a call does with ``scheduler=None``
AUTO = ("time", "local", "serial")


class BatchError(SingletrackError, RuntimeError):
    """A batch job cannot run: unreachable scheduler, a cluster that does not start, a chunk that
    failed on every retry, a missing kernel. (``singletrack.charts.ChartError`` is this class.)"""


@dataclass(frozen=True)
class Execution:
    """What :meth:`Engine.run` did.

    Attributes
    ----------
    labels : tuple of str
        Where chunks ran, in order: ``"serial"``, ``"local dask (K workers)"``,
        ``"dask ADDRESS"`` (empty when nothing was left to compute).
    timing : dict
        Seconds of ``cluster_start`` (a local cluster's boot waited for in this call) and
        ``run`` (computing, cluster start included).
    """

    labels: tuple = ()
    timing: dict = field(default_factory=dict)


def cpu_count() -> int:
    """CPUs available to this process."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def auto_mode(per_cell: float, todo: Sequence[Chunk], workers: int | None, auto_parallel_s: float) -> str:
    """``"local"`` or ``"serial"`` for the chunks left after the timed first one (``auto="time"``).

    A local cluster is started when it has at least two workers, at least two chunks are left
    and their estimated serial time, ``per_cell`` [s] times the cells left, exceeds
    ``auto_parallel_s`` [s].
    """
    k = workers or cpu_count()
    left = sum(c.stop - c.start for c in todo)
    return "local" if (k >= 2 and len(todo) >= 2 and per_cell * left > auto_parallel_s) else "serial"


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


def _connect(scheduler, scheduler_file, connect_timeout: float):
    from distributed import Client

    where = scheduler if scheduler is not None else f"scheduler file {scheduler_file}"
    try:
        if scheduler_file is not None:
            if not Path(scheduler_file).is_file():
                raise OSError(f"no such file {scheduler_file}")
            return Client(scheduler_file=str(scheduler_file), timeout=connect_timeout)
        _probe(str(scheduler), connect_timeout)
        return Client(scheduler, timeout=connect_timeout)
    except (OSError, TimeoutError, ValueError) as e:
        raise BatchError(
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
        raise BatchError(f"cannot start a local Dask cluster with {workers} workers ({type(e).__name__}: {e}); "
                         "use --serial, or start one with `dask scheduler` / `dask worker` and pass "
                         "--scheduler ADDRESS") from None
    return cluster, Client(cluster)


def _close_quietly(cluster) -> None:
    """Close a local cluster, ignoring errors of the teardown."""
    try:
        cluster.close()
    except Exception:  # noqa: BLE001 - nothing useful to report after the job is done
        pass


def _dask(client, spec, todo, retries: int, task: Callable):
    """Submit the chunks ``todo`` to ``client``; yield ``(chunk, result)`` as they finish.

    Raises
    ------
    BatchError
        For a chunk that failed on every one of its ``retries``; the others are cancelled.
    """
    from distributed import as_completed

    futs = {}
    for ck in todo:
        f = client.submit(task, spec, ck.start, ck.stop, retries=retries, pure=False,
                          key=f"singletrack-{getattr(task, '__name__', 'task')}-{ck.index}-{ck.key[:16]}")
        futs[f] = ck
    try:
        for f in as_completed(list(futs)):
            ck = futs[f]
            try:
                res = f.result()
            except Exception as e:
                raise BatchError(f"chunk {ck.index} (cells {ck.start}-{ck.stop - 1}) failed on the Dask cluster "
                                 f"after {retries} retries: {type(e).__name__}: {e}") from None
            yield ck, res
    finally:
        client.cancel([f for f in futs if not f.done()])


class Engine:
    """Runs the chunks of one job where its options say (module docstring); a context manager.

    Parameters
    ----------
    options : ExecutionOptions, optional
        Default: ``ExecutionOptions()``.

    Notes
    -----
    The client (and a local cluster) is opened on the first call that needs it and serves
    every later call; :meth:`close` (or leaving the ``with`` block) closes a client opened here
    and shuts a local cluster down on a background thread, so the job's result is assembled and
    saved meanwhile (a non-daemon thread: the interpreter still waits for it at exit).
    """

    def __init__(self, options: ExecutionOptions | None = None):
        self.options = options if options is not None else ExecutionOptions()
        self._client = self._cluster = None
        self._own = False
        self._label: str | None = None
        self._boot: threading.Thread | None = None
        self._error: BaseException | None = None
        self._boot_seconds: float | None = None

    # -- the client -----------------------------------------------------------------------

    def _open(self, mode) -> None:
        o = self.options
        t0 = time.perf_counter()
        try:
            if mode == "local":
                k = o.workers or cpu_count()
                self._cluster, self._client = _local_cluster(k)
                self._own, self._label = True, f"local dask ({k} workers)"
                self._boot_seconds = time.perf_counter() - t0
            elif o.scheduler_file is not None or isinstance(mode, str):
                self._client = _connect(None if o.scheduler_file is not None else mode, o.scheduler_file,
                                        o.connect_timeout)
                self._own, self._label = True, f"dask {self._client.scheduler.address}"
            else:  # a distributed.Client
                self._client, self._own, self._label = mode, False, f"dask {mode.scheduler.address}"
        except BaseException as e:  # noqa: BLE001 - raised again in the caller's thread (_join)
            self._error = e

    def _join(self) -> None:
        if self._boot is not None:
            self._boot.join()
            self._boot = None
        if self._error is not None:
            e, self._error = self._error, None
            raise e

    def prestart(self) -> bool:
        """Boot a local cluster on a background thread, if the options may use one and none is open.

        The boot overlaps whatever this process computes next (a basin's reduced pass); the
        first call that needs the cluster waits for it. Returns whether a boot is under way.
        """
        o = self.options
        if o.scheduler in (None, "local") and o.scheduler_file is None and self._client is None \
                and self._boot is None:
            self._boot = threading.Thread(target=self._open, args=("local",), name="singletrack-cluster-boot",
                                          daemon=True)
            self._boot.start()
        return self._boot is not None

    @property
    def booting(self) -> bool:
        """True while a local cluster started by :meth:`prestart` is still booting: the time
        until the first call that needs it is free for this process's own work."""
        return self._boot is not None and self._boot.is_alive()

    def client(self, mode):
        """The engine's client, opened for ``mode`` (``"local"``, an address, a Client) on first need.

        Returns
        -------
        client : distributed.Client
        label : str
            ``"local dask (K workers)"`` or ``"dask ADDRESS"``.
        boot : float or None
            Seconds this call waited for a local cluster to start (None when it did not).
        """
        t0 = time.perf_counter()
        booting = self._boot is not None
        self._join()
        if self._client is None:
            self._open(mode)
            self._join()
            booting = self._cluster is not None
        return self._client, self._label, (time.perf_counter() - t0) if booting else None

    def close(self) -> None:
        """Close a client opened here; shut a local cluster down in the background (class notes)."""
        try:
            self._join()
        except Exception:  # noqa: BLE001 - a cluster that failed to start has nothing to close
            pass
        client, cluster, own = self._client, self._cluster, self._own
        self._client = self._cluster = None
        if own and client is not None:
            client.close()
        if cluster is not None:
            threading.Thread(target=_close_quietly, args=(cluster,), name="singletrack-cluster-close",
                             daemon=False).start()

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- running --------------------------------------------------------------------------

    def run(self, spec, todo: Sequence[Chunk], finish: Callable, task: Callable, *, auto: str = "time") -> Execution:
        """Compute the chunks ``todo`` of ``spec`` and hand each result to ``finish``.

        Parameters
        ----------
        spec : GridSpec
            The job's pure description, sent to the workers by value.
        todo : sequence of Chunk
        finish : callable
            ``finish(chunk, result)``, called in this process for every computed chunk, in the
            order they finish (e.g. :meth:`singletrack.batch.Collector.finish`).
        task : callable
            ``task(spec, start, stop) -> dict``, a pure function run here or on the workers.
        auto : {"time", "local", "serial"}
            What ``scheduler=None`` means for this call (module docstring).

        Returns
        -------
        Execution

        Raises
        ------
        BatchError
            Unreachable scheduler, a local cluster that does not start, or a chunk that failed on
            every retry.
        """
        if auto not in AUTO:
            raise ValueError(f"auto = {auto!r} is not allowed: expected one of {AUTO}")
        o = self.options
        todo = list(todo)
        labels: list[str] = []
        timing: dict = {}
        t_run = time.perf_counter()
        try:
            mode = o.scheduler
            if mode is None and o.scheduler_file is None and todo:
                if auto == "time":
                    # time the first chunk here; a big grid goes on to a local cluster. (Computing
                    # here while the cluster boots was tried for charts: the boot runs on this
                    # process's event-loop thread and starves for the GIL, so it gained nothing.)
                    ck = todo.pop(0)
                    t0 = time.perf_counter()
                    finish(ck, task(spec, ck.start, ck.stop))
                    labels.append("serial")
                    per_cell = (time.perf_counter() - t0) / max(ck.stop - ck.start, 1)
                    mode = auto_mode(per_cell, todo, o.workers, o.auto_parallel_s)
                else:
                    mode = "local" if (auto == "local" and len(todo) >= 2) else "serial"
            if not todo:
                pass
            elif mode == "serial":
                for ck in todo:
                    finish(ck, task(spec, ck.start, ck.stop))
                if "serial" not in labels:
                    labels.append("serial")
            else:
                client, label, boot = self.client(mode)
                if boot is not None:
                    timing["cluster_start"] = boot
                labels.append(label)
                for ck, res in _dask(client, spec, todo, o.retries, task):
                    finish(ck, res)
        finally:
            timing["run"] = time.perf_counter() - t_run
        return Execution(tuple(labels), timing)


def run_chunks(spec, todo: Sequence[Chunk], finish: Callable, task: Callable,
               options: ExecutionOptions | None = None, *, auto: str = "time") -> Execution:
    """:meth:`Engine.run` on an engine of its own, closed on return (one-stage jobs)."""
    with Engine(options) as engine:
        return engine.run(spec, todo, finish, task, auto=auto)
