"""The unit of work of a batch job: chunks and their keys, checkpoints, and the task's frame.

A job's grid (flattened row-major, y slow, x fast) is cut into :class:`Chunk` s by
:func:`plan_chunks`. A chunk's key is the SHA-256 of the job's identity (:func:`grid_identity`:
the resolved config without its run-description sections :data:`UNKEYED_SECTIONS`, the cell
function's dotted name, the settings, the package version, the axis keys) and of the axis
values of the chunk's cells, so a job with other inputs never reuses a chunk and the same
cells in the same layout always do.

A finished chunk is written atomically (a temporary file in the same folder, then
:func:`os.replace`) to ``chunk-<key>.npz`` by :func:`write_checkpoint` and read back by
:func:`read_checkpoint`; a damaged file is recomputed with a :class:`RuntimeWarning`.

A task (``task(spec, start, stop) -> dict``, a pure function: the Dask task) runs inside
:class:`ChunkRun`, which limits the BLAS pools of its process to one thread with
:mod:`threadpoolctl` when that package is installed (:data:`BLAS_ENV` is the environment a
local cluster's workers start with) and stamps the result with where and how long it ran.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, Sequence

import numpy as np

from ..version import __version__

__all__ = ["Chunk", "GridSpec", "UNKEYED_SECTIONS", "BLAS_ENV", "ChunkRun", "task_name", "grid_identity",
           "plan_chunks", "job_key", "checkpoint_path", "write_checkpoint", "read_checkpoint", "read_checkpoints",
           "stamp_chunk"]

#: Environment that pins BLAS/OpenMP pools to one thread in worker processes.
BLAS_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

#: sections of the resolved config left out of the chunk keys: they describe the run (axes,
#: chunk size), which the keys hash by value
UNKEYED_SECTIONS = ("chart",)

#: what a chunk's result holds besides its per-cell arrays (and a checkpoint's metadata)
_META = ("messages", "pid", "host", "seconds", "omp_num_threads")

_PACKAGE = str(Path(__file__).resolve().parents[1]) + os.sep


def outside_stacklevel() -> int:
    """The ``stacklevel`` that makes :func:`warnings.warn`, called by this function's caller,
    name the first frame outside the package (the user's line, however deep the call)."""
    f, level = sys._getframe(1), 1
    while f is not None and str(Path(f.f_code.co_filename).resolve()).startswith(_PACKAGE):
        f, level = f.f_back, level + 1
    return level


class GridSpec(Protocol):
    """What a job's spec offers the engine: a pure description sent to the workers by value.

    ``resolved`` (the resolved config), ``cell`` (the cell function or task, named in the keys),
    ``settings`` (JSON-able), ``x`` and ``y`` (axes with ``key``, ``values`` and ``n``) and
    ``size`` (the cells it computes).
    """

    resolved: dict
    cell: Any
    settings: dict
    x: Any
    y: Any

    @property
    def size(self) -> int: ...


@dataclass(frozen=True)
class Chunk:
    """Cells ``start … stop-1`` of a job's grid, the ``index``-th chunk, with its checkpoint ``key``."""

    index: int
    start: int
    stop: int
    key: str

    @property
    def size(self) -> int:
        """Cells in the chunk."""
        return self.stop - self.start


def _json_default(o):
    """The keys' canonical JSON for numpy values (and ``repr`` for anything else)."""
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return repr(o)


def task_name(fn) -> str:
    """Dotted name ``module.qualname`` of a function (its ``repr`` when it has none)."""
    mod = getattr(fn, "__module__", None)
    qn = getattr(fn, "__qualname__", None)
    return f"{mod}.{qn}" if mod and qn else repr(fn)


def grid_identity(spec: GridSpec) -> dict:
    """What the chunk keys of ``spec`` hash besides the axis values (module docstring)."""
    resolved = {k: v for k, v in spec.resolved.items() if k not in UNKEYED_SECTIONS}
    return {"config": resolved, "cell": task_name(spec.cell), "settings": spec.settings,
            "version": __version__, "x": spec.x.key, "y": spec.y.key}


def plan_chunks(spec: GridSpec, chunk: int) -> tuple[Chunk, ...]:
    """Cut positions ``0 … spec.size-1`` into chunks of ``chunk`` cells, each with its key.

    The key hashes :func:`grid_identity` and the x and y values at the chunk's positions
    (position p is the cell ``(p // x.n, p % x.n)``).
    """
    ident = json.dumps(grid_identity(spec), sort_keys=True, default=_json_default).encode()
    base = hashlib.sha256(ident)
    xs, ys = spec.x.values, spec.y.values
    nx = spec.x.n
    out = []
    for i, start in enumerate(range(0, spec.size, chunk)):
        stop = min(start + chunk, spec.size)
        idx = np.arange(start, stop)
        h = base.copy()
        h.update(np.ascontiguousarray(xs[idx % nx]).tobytes())
        h.update(np.ascontiguousarray(ys[idx // nx]).tobytes())
        out.append(Chunk(i, start, stop, h.hexdigest()[:32]))
    return tuple(out)


def job_key(keys: Sequence[str]) -> str:
    """A job's key: the hash of its chunks' keys, in order (16 hex digits)."""
    return hashlib.sha256("".join(keys).encode()).hexdigest()[:16]


def checkpoint_path(folder: Path, ck: Chunk) -> Path:
    """``folder/chunk-<key>.npz``."""
    return Path(folder) / f"chunk-{ck.key}.npz"


def write_checkpoint(folder: Path, ck: Chunk, res: dict, names: Sequence[str]) -> Path:
    """Write a chunk atomically: a temporary file in the same folder, then :func:`os.replace`.

    ``names`` are the per-cell arrays of ``res`` to keep; the metadata (``messages``, ``pid``,
    ``host``, ``seconds``, ``omp_num_threads``, key, start, stop, version) goes along.
    """
    final = checkpoint_path(folder, ck)
    tmp = final.with_name(f".{final.name}.{os.getpid()}.tmp")
    arrays = {k: res[k] for k in names}
    meta = {"key": ck.key, "start": ck.start, "stop": ck.stop, "messages": res["messages"],
            "pid": res["pid"], "host": res["host"], "seconds": res["seconds"],
            "omp_num_threads": res["omp_num_threads"], "version": __version__}
    with open(tmp, "wb") as f:
        np.savez(f, meta=np.array(json.dumps(meta)), **arrays)
    # atomic against a killed process (the case resume handles); no fsync: after an OS crash a
    # damaged file fails the read-back checks and is recomputed
    os.replace(tmp, final)
    return final


def read_checkpoint(folder: Path, ck: Chunk, names: Sequence[str]) -> dict | None:
    """A chunk's result read back from its checkpoint; None if there is none or it is damaged.

    A damaged file (wrong key or size, truncated, unreadable) warns with a
    :class:`RuntimeWarning` that names the caller's line outside the package, and gives None.
    """
    path = checkpoint_path(folder, ck)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            res = {k: np.array(z[k]) for k in names}
        if meta["key"] != ck.key or meta["start"] != ck.start or any(len(res[k]) != ck.size for k in names):
            raise ValueError("its key or size does not match")
    except Exception as e:  # noqa: BLE001 - a damaged checkpoint is recomputed, said as such
        warnings.warn(f"checkpoint {path} is unreadable ({e}); recomputing that chunk", RuntimeWarning,
                      stacklevel=outside_stacklevel())
        return None
    res.update({k: meta[k] for k in _META})
    res["raised"] = 0
    return res


def read_checkpoints(folder: Path | None, chunks: Sequence[Chunk], names: Sequence[str]) -> dict[int, dict]:
    """The results of ``chunks`` that have a readable checkpoint in ``folder``, by chunk index (empty without one)."""
    if folder is None:
        return {}
    found = {}
    for ck in chunks:
        res = read_checkpoint(folder, ck, names)
        if res is not None:
            found[ck.index] = res
    return found


def stamp_chunk(res: dict, t0: float, c0: float) -> dict:
    """Add where and how long a chunk ran (``pid``, ``host``, ``omp_num_threads``, ``seconds``,
    ``cpu_seconds`` since ``t0 = perf_counter()``, ``c0 = process_time()``) to its result."""
    res["pid"] = os.getpid()
    res["host"] = socket.gethostname()
    res["omp_num_threads"] = os.environ.get("OMP_NUM_THREADS", "")
    res["seconds"] = time.perf_counter() - t0
    res["cpu_seconds"] = time.process_time() - c0
    return res


class ChunkRun:
    """The frame of a task: BLAS pinned to one thread inside, the clock started on entry.

    .. code-block:: python

        def my_task(spec, start, stop):
            with ChunkRun() as run:
                res = {...}                      # per-cell arrays, "message", "messages", "raised"
                return run.stamp(res)            # pid, host, omp_num_threads, seconds, cpu_seconds
    """

    def __enter__(self) -> ChunkRun:
        self.t0, self.c0 = time.perf_counter(), time.process_time()
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:
            self._limiter = None
        else:
            self._limiter = threadpool_limits(1)
        return self

    def __exit__(self, *exc) -> None:
        if self._limiter is not None:
            self._limiter.restore_original_limits()

    def stamp(self, res: dict) -> dict:
        """:func:`stamp_chunk` with this run's clock."""
        return stamp_chunk(res, self.t0, self.c0)
