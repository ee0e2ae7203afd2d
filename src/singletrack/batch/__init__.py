"""The batch engine: a grid of cells cut into chunks, run serially or on Dask, checkpointed, collected.

Every batch job of the package (stability charts, observer charts, basins of attraction) runs
on this engine, in five pieces:

* :class:`ExecutionOptions` — where the chunks run (serial, a local Dask cluster, an existing
  one), the output and checkpoint folders, resume, progress, retries: one frozen object, given
  to a job as ``execution=`` (:mod:`.options`);
* :class:`Chunk`, :func:`plan_chunks` — the grid cut into chunks with checkpoint keys;
  :func:`write_checkpoint`, :func:`read_checkpoint`; :class:`ChunkRun`, the frame of a task
  (BLAS pinned to one thread, where and how long it ran) (:mod:`.chunks`);
* :class:`Engine` — runs chunks where the options say, one client for every stage of a job,
  retries, a local cluster booted in the background if asked; failures are :class:`BatchError`
  (:mod:`.engine`);
* :class:`Collector` — the one collector of chunk results: per-cell arrays filled from
  checkpoints or computed chunks, checkpoints written, the job's log (:class:`BatchLog`) and
  progress bar (:mod:`.collect`);
* :class:`BatchResult` — the gridded-result protocol with the job's provenance (:mod:`.result`).

A job is a *spec* (a pure description with ``resolved``, ``cell``, ``settings``, ``x``, ``y``,
``size``: :class:`GridSpec`) and a *task* ``task(spec, start, stop) -> dict``, a pure function
of its arguments that runs in this process or on a worker:

.. code-block:: python

    from singletrack.batch import Collector, Engine, ExecutionOptions, plan_chunks

    opts = ExecutionOptions(scheduler="serial", out="run")
    cells = Collector(spec.size, {"value": (float, float("nan"))}, checkpoint_dir=opts.checkpoint_folder)
    with Engine(opts) as engine:
        cells.run_stage(engine, spec, plan_chunks(spec, 100), task, resume=opts.resume)
"""

from __future__ import annotations

from .chunks import (
    BLAS_ENV,
    UNKEYED_SECTIONS,
    Chunk,
    ChunkRun,
    GridSpec,
    checkpoint_path,
    grid_identity,
    job_key,
    plan_chunks,
    read_checkpoint,
    read_checkpoints,
    stamp_chunk,
    task_name,
    write_checkpoint,
)
from .collect import BatchLog, Collector, progress_bar, warn_unpinned_blas
from .engine import BatchError, Engine, Execution, auto_mode, cpu_count, run_chunks
from .options import LEGACY_KEYWORDS, ExecutionOptions, execution_options
from .result import PROVENANCE, BatchResult

__all__ = ["ExecutionOptions", "BatchError", "LEGACY_KEYWORDS", "execution_options", "Chunk", "GridSpec",
           "ChunkRun", "BLAS_ENV", "UNKEYED_SECTIONS", "task_name", "grid_identity", "plan_chunks", "job_key",
           "checkpoint_path", "write_checkpoint", "read_checkpoint", "read_checkpoints", "stamp_chunk", "Engine",
           "Execution", "run_chunks", "auto_mode", "cpu_count", "Collector", "BatchLog", "progress_bar",
           "warn_unpinned_blas", "BatchResult", "PROVENANCE"]
