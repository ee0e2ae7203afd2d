"""The job's side of a batch run: one collector of chunk results, the log and the progress bar.

A :class:`Collector` holds a job's per-cell arrays and fills them chunk by chunk, from
checkpoints (:meth:`Collector.read_back`) or from computed results
(:meth:`Collector.finish`, the ``finish`` callback of :meth:`~singletrack.batch.Engine.run`):
it checkpoints every computed chunk in which no cell raised (so a chunk with a bug is retried
next time), writes a line per chunk to the job's log (:class:`BatchLog`), advances the
progress bar and keeps the provenance (which chunks were computed or read back, on which
host and process, in how long).

Every task returns the same frame: its per-cell arrays, ``message`` (an index per cell into
``messages``, the list of distinct messages), ``raised`` (cells whose function raised), and
the stamp of :class:`~singletrack.batch.ChunkRun` (``pid``, ``host``, ``omp_num_threads``,
``seconds``, ``cpu_seconds``).
"""

from __future__ import annotations

import logging
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .chunks import Chunk, outside_stacklevel, read_checkpoints, write_checkpoint
from .engine import Engine, Execution

__all__ = ["BatchLog", "Collector", "progress_bar", "warn_unpinned_blas"]


class BatchLog:
    """A job's log: each line goes to a :mod:`logging` logger and, time-stamped, to a file.

    Parameters
    ----------
    path : path, optional
        The log file (appended to); None: the logger only.
    logger : str
        The logger's name.
    """

    def __init__(self, path: Path | None = None, logger: str = "singletrack.batch"):
        self.path = Path(path) if path is not None else None
        self._log = logging.getLogger(logger)

    def __call__(self, line: str) -> None:
        """Log ``line`` (level INFO) and append it to the file."""
        self._log.info(line)
        if self.path is not None:
            with open(self.path, "a") as f:
                f.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {line}\n")


def progress_bar(desc: str, enabled: bool, total: int | None = None, initial: int = 0):
    """The ``tqdm`` bar of a job on stderr, counting cells from ``initial`` (disabled unless ``enabled``)."""
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="cell", desc=desc, file=sys.stderr, disable=not enabled,
                dynamic_ncols=True, mininterval=0.25, leave=True)


def warn_unpinned_blas(labels: Sequence[str], omp_seen: set) -> None:
    """Warn (:class:`RuntimeWarning`) when Dask workers ran with BLAS/OpenMP pools of more than one thread."""
    bad_omp = sorted(s for s in omp_seen if s not in ("1",))
    if any(e.startswith("dask") for e in labels) and bad_omp:
        warnings.warn(f"Dask workers run with OMP_NUM_THREADS = {bad_omp!r}; start them with "
                      "OMP_NUM_THREADS=OPENBLAS_NUM_THREADS=MKL_NUM_THREADS=1 (or install threadpoolctl) to pin "
                      "BLAS to one thread per worker", RuntimeWarning, stacklevel=outside_stacklevel())


class Collector:
    """A job's cells, filled chunk by chunk (read back from checkpoints, or computed).

    Parameters
    ----------
    size : int
        Cells of the job's grid.
    fields : dict
        ``name -> (dtype, fill)`` of every per-cell array a task returns besides ``message``;
        checkpoints keep these and ``message``.
    checkpoint_dir : path, optional
        Where computed chunks are checkpointed (None: nowhere).
    log : BatchLog, optional
    bar : tqdm progress bar, optional
        Advanced by the cells of every computed chunk (may be set later).

    Attributes
    ----------
    arrays : dict of ndarray
        The per-cell arrays of ``fields``, flat (grid order), initialised to their fill.
    messages : ndarray of str
        Per-cell message ("" where none).
    workers : dict
        Chunk index → ``"host:pid"`` that computed it (or that computed its checkpoint).
    raised : int
        Cells whose cell function raised.
    computed : list of int
        Indices of the chunks computed by this run, in the order they finished.
    total, resumed : int
        Chunks planned and chunks read back from checkpoints (over every stage).
    labels : list of str
        Where the computed chunks ran (:attr:`~singletrack.batch.Execution.labels`, every stage).
    timing : dict
        Seconds of ``run`` and ``cluster_start``, summed over the stages.
    omp_seen : set of str
        The ``OMP_NUM_THREADS`` reported by the processes that computed chunks.
    chunk_seconds, chunk_cpu : float
        Wall and CPU seconds of the computed chunks, summed.
    """

    def __init__(self, size: int, fields: dict, *, checkpoint_dir: Path | None = None, log: BatchLog | None = None,
                 bar=None):
        self.fields = dict(fields)
        self.names = (*self.fields, "message")
        self.checkpoint_dir = Path(checkpoint_dir) if checkpoint_dir is not None else None
        self.log = log if log is not None else BatchLog()
        self.bar = bar
        self.arrays = {k: np.full(size, fill, dtype=dtype) for k, (dtype, fill) in self.fields.items()}
        self.messages = np.full(size, "", dtype=object)
        self.workers: dict[int, str] = {}
        self.raised = 0
        self.computed: list[int] = []
        self.total = 0
        self.resumed = 0
        self.labels: list[str] = []
        self.timing: dict = {}
        self.omp_seen: set = set()
        self.chunk_seconds = 0.0
        self.chunk_cpu = 0.0
        self.stage()

    def stage(self, name: str = "", *, positions: Callable | None = None, names: Sequence[str] | None = None,
              messages: bool = True) -> None:
        """Say where the chunks that follow land (a job of several stages calls it per stage).

        Parameters
        ----------
        name : str
            The stage's name in the log ("" for a job of one stage).
        positions : callable, optional
            ``positions(start, stop)``: the flat grid indices of a chunk's cells (default
            ``start … stop-1``: the stage covers the grid in order).
        names : sequence of str, optional
            The arrays of ``fields`` the stage fills (default all).
        messages : bool
            Whether the stage's messages are kept.
        """
        self._stage, self._positions = name, positions
        self._fill = tuple(self.fields if names is None else names)
        self._keep_messages = messages

    def store(self, ck: Chunk, res: dict) -> None:
        """Copy one chunk's result (computed, or from a checkpoint) into the arrays."""
        where = slice(ck.start, ck.stop) if self._positions is None else self._positions(ck.start, ck.stop)
        for k in self._fill:
            self.arrays[k][where] = res[k]
        if self._keep_messages:
            table = np.asarray(res["messages"], dtype=object)
            self.messages[where] = table[np.asarray(res["message"], dtype=int)]
        self.workers[ck.index] = f"{res['host']}:{res['pid']}"
        self.raised += int(res["raised"])

    def finish(self, ck: Chunk, res: dict) -> None:
        """Take a computed chunk: store it, checkpoint it unless a cell raised, log it, advance the bar."""
        self.chunk_seconds += float(res["seconds"])
        self.chunk_cpu += float(res.get("cpu_seconds", math.nan))
        self.store(ck, res)
        self.computed.append(ck.index)
        self.omp_seen.add(res["omp_num_threads"])
        if self.checkpoint_dir is not None and res["raised"] == 0:
            write_checkpoint(self.checkpoint_dir, ck, res, self.names)
        of = f" of stage {self._stage}" if self._stage else ""
        self.log(f"computed chunk {ck.index}{of} (cells {ck.start}-{ck.stop - 1}, key {ck.key}) on "
                 f"{res['host']}:{res['pid']} in {res['seconds']:.3f} s"
                 + (f"; {res['raised']} cells raised, not checkpointed" if res["raised"] else ""))
        if self.bar is not None:
            self.bar.update(ck.stop - ck.start)

    def read_back(self, chunks: Sequence[Chunk], resume: bool = True) -> list[Chunk]:
        """Store the chunks that have a readable checkpoint (unless ``resume`` is False); return the others.

        A damaged checkpoint warns (:class:`RuntimeWarning`) and its chunk is left to compute.
        """
        self.total += len(chunks)
        found = read_checkpoints(self.checkpoint_dir, chunks, self.names) if resume else {}
        if found:
            pre = f"stage {self._stage}: " if self._stage else ""
            self.log(f"{pre}resumed {len(found)} of {len(chunks)} chunks from checkpoints in {self.checkpoint_dir}")
        for ck in chunks:
            if ck.index in found:
                self.store(ck, found[ck.index])
        self.resumed += len(found)
        return [ck for ck in chunks if ck.index not in found]

    def compute(self, engine: Engine, spec, todo: Sequence[Chunk], task: Callable, *, auto: str = "time") -> Execution:
        """Run ``todo`` on ``engine`` into this collector (:meth:`finish`); keep where and how long.

        Warns when Dask workers ran with BLAS pools of more than one thread (:func:`warn_unpinned_blas`).
        """
        ex = engine.run(spec, todo, self.finish, task, auto=auto)
        self.labels.extend(ex.labels)
        for k, v in ex.timing.items():
            self.timing[k] = self.timing.get(k, 0.0) + v
        warn_unpinned_blas(ex.labels, self.omp_seen)
        return ex

    def run_stage(self, engine: Engine, spec, chunks: Sequence[Chunk], task: Callable, *, resume: bool = True,
                  auto: str = "time") -> Execution:
        """:meth:`read_back`, then :meth:`compute` of the chunks left."""
        return self.compute(engine, spec, self.read_back(chunks, resume), task, auto=auto)

    @property
    def execution(self) -> str:
        """Where the computed chunks ran, ``" + "``-joined without repeats (``"checkpoints"`` when none ran)."""
        labels = list(dict.fromkeys(self.labels))
        return " + ".join(labels) if labels else "checkpoints"
