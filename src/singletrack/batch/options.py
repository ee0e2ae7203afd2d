"""How a batch job runs: :class:`ExecutionOptions`, and the deprecated keywords that built it.

One frozen object says where the chunks of a job run, where its files go and how it reports,
the way scipy's ``MapWrapper`` stands behind one ``workers=`` argument. Every batch job of the
package (:func:`singletrack.charts.stability_chart`, :func:`singletrack.charts.observer.observer_chart`,
:func:`singletrack.regional.basin`) takes it as ``execution=``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..checks import check_number, is_number
from ..errors import ConfigError

__all__ = ["ExecutionOptions", "LEGACY_KEYWORDS", "execution_options"]

#: the ``scheduler`` values that are not an address
_NAMED = ("serial", "local")


def _is_client(obj) -> bool:
    """A :class:`distributed.Client` (or a stand-in with ``submit`` and ``scheduler``); distributed not imported."""
    return callable(getattr(obj, "submit", None)) and hasattr(obj, "scheduler")


def _path_or_none(v, name: str) -> Path | None:
    if v is None:
        return None
    if isinstance(v, (str, os.PathLike)) and str(v):
        return Path(v)
    raise ConfigError(name, v, "a folder or file path (str or os.PathLike), or None")


@dataclass(frozen=True)
class ExecutionOptions:
    """Where the chunks of a batch job run, where its files go and how it reports progress.

    Every field is checked when the object is made; a bad value raises
    :class:`~singletrack.errors.ConfigError` naming the option, the value and what is allowed.

    Attributes
    ----------
    out : path, optional
        Output folder: the job's result file (``chart.nc``, ``basin.nc``), its log
        (``chart.log``, ``basin.log``) and, by default, its checkpoints. None: nothing is written.
    checkpoint_dir : path, optional
        Checkpoint folder (default ``out/checkpoints``; none without ``out``).
    scheduler : None, "serial", "local", str or distributed.Client
        Where chunks run: ``"serial"`` in this process; ``"local"`` on a local Dask cluster
        (``LocalCluster(n_workers=workers, threads_per_worker=1)``); an address
        (``"tcp://HOST:PORT"``) or a :class:`distributed.Client` for an existing cluster; None
        lets the job choose (:meth:`singletrack.batch.Engine.run`).
    scheduler_file : path, optional
        Connect to the cluster described by ``dask scheduler --scheduler-file`` (not together
        with ``scheduler``).
    workers : int, optional
        Workers of a local cluster (default: the CPUs available to this process).
    chunk : int, optional
        Cells per chunk and checkpoint; None: the job's default (a chart's ``chart.chunk``, 400;
        an observer chart 8; a basin 1000).
    resume : bool
        Read finished chunks back from their checkpoints (True) or recompute them all.
    progress : bool, optional
        Progress bar on stderr; None: the job's default (on for ``stability_chart``, off for the others).
    retries : int
        Automatic retries of a Dask task (errors raised inside it; a task lost with a dead worker
        is rerun by the scheduler anyway).
    connect_timeout : float
        Seconds to wait for a remote scheduler.
    auto_parallel_s : float
        With ``scheduler=None`` in a job that times its first chunk: go on to a local cluster
        when the estimated serial time of the chunks left exceeds this [s] (``math.inf``: never).
    """

    out: Path | None = None
    checkpoint_dir: Path | None = None
    scheduler: object = None
    scheduler_file: Path | None = None
    workers: int | None = None
    chunk: int | None = None
    resume: bool = True
    progress: bool | None = None
    retries: int = 3
    connect_timeout: float = 10.0
    auto_parallel_s: float = 5.0

    def __post_init__(self):
        put = object.__setattr__
        put(self, "out", _path_or_none(self.out, "out"))
        put(self, "checkpoint_dir", _path_or_none(self.checkpoint_dir, "checkpoint_dir"))
        put(self, "scheduler_file", _path_or_none(self.scheduler_file, "scheduler_file"))
        s = self.scheduler
        if not (s is None or (isinstance(s, str) and s.strip()) or _is_client(s)):
            raise ConfigError("scheduler", s, 'None, "serial", "local", a scheduler address such as '
                              '"tcp://127.0.0.1:8786", or a distributed.Client')
        if isinstance(s, str):
            put(self, "scheduler", s.strip())
        if self.scheduler_file is not None and self.scheduler is not None:
            raise ConfigError("scheduler_file", str(self.scheduler_file), f"no scheduler file together with "
                              f"scheduler = {self.scheduler!r}", "Give one of them: the file names the cluster.")
        if self.workers is not None:
            put(self, "workers", int(check_number(self.workers, "workers", lo=1, integer=True)))
        if self.chunk is not None:
            put(self, "chunk", int(check_number(self.chunk, "chunk", lo=1, integer=True, hint="Cells per chunk.")))
        for name in ("resume",) + (("progress",) if self.progress is not None else ()):
            v = getattr(self, name)
            if not isinstance(v, (bool, np.bool_)):
                raise ConfigError(name, v, "True or False" + (" (or None: the job's default)" if name == "progress"
                                                                 else ""))
            put(self, name, bool(v))
        put(self, "retries", int(check_number(self.retries, "retries", lo=0, integer=True)))
        put(self, "connect_timeout", float(check_number(self.connect_timeout, "connect_timeout", lo=0.0,
                                                        lo_open=True, unit="s")))
        a = self.auto_parallel_s
        if not (is_number(a) and a == math.inf):
            a = check_number(a, "auto_parallel_s", lo=0.0, unit="s", hint="math.inf: never start a cluster.")
        put(self, "auto_parallel_s", float(a))

    @property
    def checkpoint_folder(self) -> Path | None:
        """``checkpoint_dir``, else ``out/checkpoints``, else None (no checkpoints)."""
        if self.checkpoint_dir is not None:
            return self.checkpoint_dir
        return self.out / "checkpoints" if self.out is not None else None

    def file(self, name: str) -> Path | None:
        """``out/name``, or None without ``out``."""
        return self.out / name if self.out is not None else None

    def with_defaults(self, *, chunk: int | None = None, progress: bool | None = None) -> ExecutionOptions:
        """A copy with the job's defaults for the fields left None (``chunk``, ``progress``)."""
        return dataclasses.replace(self, chunk=self.chunk if self.chunk is not None else chunk,
                                   progress=self.progress if self.progress is not None else progress)

    def replace(self, **changes) -> ExecutionOptions:
        """A copy with ``changes`` (checked again)."""
        return dataclasses.replace(self, **changes)


#: the keywords that ``stability_chart``, ``observer_chart`` and ``basin`` took before ``execution=``
LEGACY_KEYWORDS = tuple(f.name for f in dataclasses.fields(ExecutionOptions))


def execution_options(execution: ExecutionOptions | None, legacy: dict, where: str,
                      stacklevel: int = 3) -> ExecutionOptions:
    """The options of a job from ``execution=`` or from its deprecated keywords.

    Parameters
    ----------
    execution : ExecutionOptions or None
        The ``execution=`` argument (None: the defaults).
    legacy : dict
        The other keywords the job was called with: the deprecated spellings of the fields of
        :class:`ExecutionOptions` (:data:`LEGACY_KEYWORDS`). They build the options, with a
        :class:`DeprecationWarning` (they go away in the next release).
    where : str
        The job's name for messages (``"stability_chart"``).
    stacklevel : int
        As in :func:`warnings.warn`, counted from this function (3: the job's caller).

    Raises
    ------
    TypeError
        A keyword that is not one of :data:`LEGACY_KEYWORDS`, ``execution`` of another type, or
        ``execution`` given together with deprecated keywords.
    """
    unknown = sorted(set(legacy) - set(LEGACY_KEYWORDS))
    if unknown:
        raise TypeError(f"{where}() got an unexpected keyword argument {unknown[0]!r}")
    if execution is not None and not isinstance(execution, ExecutionOptions):
        raise TypeError(f"{where}(): `execution` must be a singletrack.batch.ExecutionOptions, got "
                        f"{type(execution).__name__}")
    if not legacy:
        return execution if execution is not None else ExecutionOptions()
    if execution is not None:
        raise TypeError(f"{where}(): give execution=ExecutionOptions(...) or the deprecated keywords "
                        f"{', '.join(sorted(legacy))}, not both")
    names = ", ".join(f"{k}=" for k in legacy)
    what = f"the keywords {names} are" if len(legacy) > 1 else f"the keyword {names} is"
    warnings.warn(f"{where}(): {what} deprecated (removed in the next release); pass "
                  f"execution=singletrack.batch.ExecutionOptions({', '.join(f'{k}=...' for k in legacy)}) "
                  "instead", DeprecationWarning, stacklevel=stacklevel)
    return ExecutionOptions(**legacy)
