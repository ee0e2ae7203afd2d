"""The chart driver :func:`stability_chart`: axes and settings in, a :class:`ChartResult` out.

A chart runs in four steps, each a function of its own:

1. :func:`validate_chart` — the axes and kernel settings checked, the cell function chosen:
   a :class:`~singletrack.charts.tasks.ChartSpec`;
2. :func:`plan_chart` — the chunks and their checkpoint keys, the chart's key and files:
   a :class:`ChartPlan` (finished chunks are then read back by :func:`resume_chunks`);
3. :func:`~singletrack.charts.execute.run_chunks` — the chunks left, computed serially or on
   Dask, each handed to :meth:`ChunkCollector.finish` (checkpoint, ``chart.log``, progress bar);
4. :func:`assemble_chart` — the collected cells as a :class:`ChartResult`.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import logging
import math
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..checks import check_gain, check_number
from ..config import Config, load_config, params_to_dict
from ..config.loader import toml_clean
from ..errors import ConfigError
from ..params import DEFAULT_PRESET, Params
from ..spectra.verdicts import VERDICTS
from .axes import Axis, parse_axis
from .checkpoints import _Chunk, _chunks, _read_checkpoint, _write_checkpoint
from .execute import ChartError, run_chunks
from .result import ChartResult
from .setters import _setter_kind, _validate_axis
from .tasks import _ARRAYS, CELL_RAISED, ChartSpec, _cell_name
from .understeer import index_rows

__all__ = ["stability_chart", "validate_chart", "plan_chart", "resume_chunks", "assemble_chart", "ChartPlan",
           "ChunkCollector"]

_log = logging.getLogger("singletrack.charts")


# ------------------------------------------------------------------------------------------
# 1. validate
# ------------------------------------------------------------------------------------------


def _default_cell():
    """(chart_cell, chart_cells or None) from :mod:`singletrack.spectra.roots`."""
    import importlib

    try:
        # not `from . import spectrum`: the package's lazy attribute `spectrum` is the function
        spectrum = importlib.import_module("singletrack.spectra.roots")
        cell = spectrum.chart_cell
    except (ImportError, AttributeError) as e:
        raise ChartError(
            "the spectrum kernel `singletrack.spectra.roots.chart_cell` is not available "
            f"({e}); pass `cell=` (a function cell(params, *, gain, delay, n, tol) -> dict)") from None
    return cell, getattr(spectrum, "chart_cells", None)


def _config_of(cfg_or_params):
    """The :class:`~singletrack.config.Config` of a Config, Params, TOML path or None (preset ``paper``)."""

    if cfg_or_params is None:
        return load_config(preset=DEFAULT_PRESET)
    if isinstance(cfg_or_params, Config):
        return cfg_or_params
    if isinstance(cfg_or_params, Params):
        cfg = load_config(data=params_to_dict(cfg_or_params))
        return dataclasses.replace(cfg, params=cfg_or_params)
    if isinstance(cfg_or_params, (str, Path)):
        return load_config(cfg_or_params)
    raise TypeError(f"`cfg_or_params` must be a Config, Params, a TOML path or None, got {type(cfg_or_params)!r}")


def _axes_of(chart_section: dict, x, y) -> tuple[Axis, Axis]:
    """The two axes (default: the config's ``chart.x`` / ``chart.y``), checked as a pair.

    Raises
    ------
    ConfigError
        For a bad axis text, both axes on one key, or ``understeer_index`` with an axis on
        ``tire.rear.sigma0`` (the index sets σ0_2 itself).
    """
    x = parse_axis(x if x is not None else chart_section["x"], "--x")
    y = parse_axis(y if y is not None else chart_section["y"], "--y")
    if x.key == y.key:
        raise ConfigError("--y", y.spec, "a key different from the x axis", f"Both axes set `{x.key}`.")
    keys = {x.key, y.key}
    if "understeer_index" in keys and keys & {"tire.rear.sigma0"}:
        raise ConfigError("--y" if y.key != "understeer_index" else "--x", (keys - {"understeer_index"}).pop(),
                          "an axis other than the rear micro-stiffness",
                          "The understeer_index axis sets σ0_2 itself; sweep `tire.front.sigma0` instead.")
    return x, y


def _settings_of(chart_section: dict, *, chunk, n, tol, delay, gain) -> tuple[dict, int]:
    """Kernel settings ``{"gain", "delay", "n", "tol"}`` and the chunk size, defaults from ``chart``.

    The gain becomes a nested tuple of floats (hashable, JSON-able) or None.
    """
    chunk = int(check_number(chunk if chunk is not None else chart_section["chunk"], "chunk", lo=1, integer=True))
    n = int(check_number(n if n is not None else chart_section["n"], "n", lo=4, integer=True))
    tol = float(check_number(tol if tol is not None else chart_section["tolerance"], "tol", lo=0, lo_open=True))
    delay = float(check_number(0.0 if delay is None else delay, "delay", lo=0.0, unit="s"))
    if gain is not None:
        g = check_gain(gain, "gain")
        gain = tuple(tuple(float(v) for v in row) for row in g)
    return {"gain": gain, "delay": delay, "n": n, "tol": tol}, chunk


def _cell_of(cell, batch) -> tuple[Callable, Callable | None]:
    """The cell function and its batched variant (default: the spectrum kernel's pair)."""
    if cell is None:
        cell, default_batch = _default_cell()
        batch = default_batch if batch is None else batch
    if not callable(cell) or (batch is not None and not callable(batch)):
        raise TypeError(f"`cell` and `batch` must be callable, got {cell!r}, {batch!r}")
    return cell, batch


def validate_chart(cfg_or_params=None, x=None, y=None, *, chunk=None, n=None, tol=None, delay=None, gain=None,
                   cell=None, batch=None) -> tuple[ChartSpec, int]:
    """Check a chart's arguments; return its spec and chunk size.

    Parameters
    ----------
    cfg_or_params, x, y, chunk, n, tol, delay, gain, cell, batch
        As in :func:`stability_chart`.

    Returns
    -------
    spec : ChartSpec
        Base parameters, axes, setter kinds, kernel settings and cell function
        (``index_rows`` still empty: :func:`plan_chart` computes them).
    chunk : int
        Cells per chunk.

    Raises
    ------
    ConfigError
        Bad axes (unknown key, LO ≥ HI, N < 2, values outside the key's range), bad settings,
        or a delay axis without a gain.
    ChartError
        No ``cell`` given and the spectrum kernel is missing.
    TypeError
        ``cell`` or ``batch`` is not callable.
    """
    cfg = _config_of(cfg_or_params)
    csec = cfg.sections["chart"]
    x, y = _axes_of(csec, x, y)
    settings, chunk = _settings_of(csec, chunk=chunk, n=n, tol=tol, delay=delay, gain=gain)
    if "controller.delay" in {x.key, y.key} and settings["gain"] is None:
        raise ConfigError("--x" if x.key == "controller.delay" else "--y", "controller.delay",
                          "a closed-loop chart for a delay axis",
                          "The delay acts through the feedback only: give gain= (CLI --closed-loop).")
    kinds = (_validate_axis(cfg, x, _setter_kind(x.key), "--x"), _validate_axis(cfg, y, _setter_kind(y.key), "--y"))
    cell, batch = _cell_of(cell, batch)
    spec = ChartSpec(params=cfg.params, resolved=cfg.resolved, x=x, y=y, kinds=kinds, settings=settings, cell=cell,
                     batch=batch)
    return spec, chunk


# ------------------------------------------------------------------------------------------
# 2. plan
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ChartPlan:
    """A chart cut into chunks, with its key and files.

    Attributes
    ----------
    spec : ChartSpec
        With ``index_rows`` filled in for an ``understeer_index`` axis.
    chunks : tuple
        The chunks (``index``, ``start``, ``stop``, checkpoint ``key``), in grid order.
    key : str
        The chart's key: a hash of its chunks' keys.
    resolved : dict
        The resolved config with the ``chart`` section set to the axes and settings used.
    out : Path or None
        Output folder (``chart.nc``, ``chart.log``).
    checkpoint_dir : Path or None
        Checkpoint folder; None: no checkpoints.
    log_path : Path or None
        ``out/chart.log``; None without ``out``.
    """

    spec: ChartSpec
    chunks: tuple
    key: str
    resolved: dict
    out: Path | None = None
    checkpoint_dir: Path | None = None
    log_path: Path | None = None


def _resolved_with_axes(resolved: dict, x: Axis, y: Axis, settings: dict, chunk: int) -> dict:
    """A copy of ``resolved`` whose ``chart`` section names the axes and settings used."""
    r = copy.deepcopy(resolved)
    ch = dict(r.get("chart", {}))
    ch.update({"x": x.spec, "y": y.spec, "n": int(settings["n"]), "tolerance": float(settings["tol"]),
               "chunk": int(chunk)})
    r["chart"] = ch
    return r


def plan_chart(spec: ChartSpec, chunk: int, *, out=None, checkpoint_dir=None) -> ChartPlan:
    """Cut the grid into chunks of ``chunk`` cells and name the chart's files; creates nothing.

    Parameters
    ----------
    spec : ChartSpec
        From :func:`validate_chart`.
    chunk : int
        Cells per chunk.
    out, checkpoint_dir : path, optional
        As in :func:`stability_chart` (checkpoints default to ``out/checkpoints``).

    Returns
    -------
    ChartPlan
    """
    spec = dataclasses.replace(spec, index_rows=index_rows(spec))
    chunks = tuple(_chunks(spec, chunk))
    key = hashlib.sha256("".join(c.key for c in chunks).encode()).hexdigest()[:16]
    out = Path(out) if out is not None else None
    ck_dir = Path(checkpoint_dir) if checkpoint_dir is not None else (out / "checkpoints" if out else None)
    return ChartPlan(spec=spec, chunks=chunks, key=key,
                     resolved=_resolved_with_axes(spec.resolved, spec.x, spec.y, spec.settings, chunk), out=out,
                     checkpoint_dir=ck_dir, log_path=out / "chart.log" if out is not None else None)


def _log_line(log_path: Path | None, line: str) -> None:
    """Log ``line`` (logger ``singletrack.charts``) and append it, time-stamped, to ``chart.log``."""
    _log.info(line)
    if log_path is not None:
        with open(log_path, "a") as f:
            f.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {line}\n")


def resume_chunks(plan: ChartPlan, *, stacklevel: int = 2) -> dict[int, dict]:
    """The results of the plan's chunks that have a readable checkpoint, by chunk index.

    A damaged checkpoint warns (:class:`RuntimeWarning`; ``stacklevel`` as in
    :func:`warnings.warn`, counted from this function) and is left out, so that chunk is
    recomputed. Empty without a checkpoint folder.
    """
    if plan.checkpoint_dir is None:
        return {}
    found = {}
    for ck in plan.chunks:
        res = _read_checkpoint(plan.checkpoint_dir, ck, stacklevel=stacklevel + 1)
        if res is not None:
            found[ck.index] = res
    return found


# ------------------------------------------------------------------------------------------
# 3. execute: the chunks' results, collected
# ------------------------------------------------------------------------------------------


class ChunkCollector:
    """The chart's cells, filled in chunk by chunk (read back from checkpoints, or computed).

    Parameters
    ----------
    plan : ChartPlan
    bar : tqdm progress bar, optional
        Advanced by every computed chunk.

    Attributes
    ----------
    arrays : dict of ndarray
        The per-cell arrays of :data:`~singletrack.charts.tasks._ARRAYS`, flat (grid order).
    messages : ndarray of str
        Per-cell message.
    workers : list of str
        ``"host:pid"`` that computed each chunk.
    raised : int
        Cells whose cell function raised.
    computed : list of int
        Indices of the chunks computed by this run, in the order they finished.
    omp_seen : set of str
        The ``OMP_NUM_THREADS`` reported by the processes that computed chunks.
    chunk_seconds, chunk_cpu : float
        Wall and CPU seconds of the computed chunks, summed.
    """

    def __init__(self, plan: ChartPlan, bar=None):
        size = plan.spec.size
        self.plan = plan
        self.bar = bar
        self.arrays = {k: np.empty(size, dtype=np.int8 if k.endswith("verdict") else
                                   np.int32 if k in ("status", "message") else float) for k in _ARRAYS}
        self.messages = np.empty(size, dtype=object)
        self.workers = [""] * len(plan.chunks)
        self.raised = 0
        self.computed: list[int] = []
        self.omp_seen: set = set()
        self.chunk_seconds = 0.0
        self.chunk_cpu = 0.0

    def store(self, ck: _Chunk, res: dict) -> None:
        """Copy one chunk's result (from :func:`~singletrack.charts.tasks.compute_chunk` or a checkpoint)."""
        sl = slice(ck.start, ck.stop)
        for k in _ARRAYS:
            if k != "message":
                self.arrays[k][sl] = res[k]
        table = np.asarray(res["messages"], dtype=object)
        self.messages[sl] = table[np.asarray(res["message"], dtype=int)]
        self.workers[ck.index] = f"{res['host']}:{res['pid']}"
        self.raised += int(res["raised"])

    def finish(self, ck: _Chunk, res: dict) -> None:
        """Take a computed chunk: store it, checkpoint it unless a cell raised, log it, advance the bar."""
        self.chunk_seconds += float(res["seconds"])
        self.chunk_cpu += float(res.get("cpu_seconds", math.nan))
        self.store(ck, res)
        self.computed.append(ck.index)
        self.omp_seen.add(res["omp_num_threads"])
        if self.plan.checkpoint_dir is not None and res["raised"] == 0:
            _write_checkpoint(self.plan.checkpoint_dir, ck, res)
        _log_line(self.plan.log_path,
                  f"computed chunk {ck.index} (cells {ck.start}-{ck.stop - 1}, key {ck.key}) on "
                  f"{res['host']}:{res['pid']} in {res['seconds']:.3f} s"
                  + (f"; {res['raised']} cells raised, not checkpointed" if res["raised"] else ""))
        if self.bar is not None:
            self.bar.update(ck.stop - ck.start)


def _progress_bar(size: int, todo: Sequence, progress: bool):
    """The ``tqdm`` bar on stderr, started at the cells already done."""
    from tqdm import tqdm

    return tqdm(total=size, initial=size - sum(c.stop - c.start for c in todo), unit="cell", desc="chart",
                file=sys.stderr, disable=not progress, dynamic_ncols=True, mininterval=0.25, leave=True)


def _warn_unpinned_blas(execution: Sequence[str], omp_seen: set, stacklevel: int = 2) -> None:
    """Warn when Dask workers ran with BLAS/OpenMP pools of more than one thread (``stacklevel`` as in
    :func:`warnings.warn`, counted from this function)."""
    bad_omp = sorted(s for s in omp_seen if s not in ("1",))
    if any(e.startswith("dask") for e in execution) and bad_omp:
        warnings.warn(f"Dask workers run with OMP_NUM_THREADS = {bad_omp!r}; start them with "
                      "OMP_NUM_THREADS=OPENBLAS_NUM_THREADS=MKL_NUM_THREADS=1 (or install threadpoolctl) to pin "
                      "BLAS to one thread per worker", RuntimeWarning, stacklevel=stacklevel)


# ------------------------------------------------------------------------------------------
# 4. assemble
# ------------------------------------------------------------------------------------------


def _chart_status(verdict: np.ndarray, cell_status: np.ndarray, messages: np.ndarray, raised: int) -> tuple[int, str]:
    """The chart's ``status`` and ``message`` (see :class:`ChartResult`) from its cells."""
    size = verdict.size
    n_unres = int(np.sum(verdict == "unresolved"))
    n_fail = int(np.sum(cell_status < 0))
    if raised:
        first = next(m for m, s in zip(messages.ravel(), cell_status.ravel(), strict=True) if s == CELL_RAISED)
        return -1, f"{raised} of {size} cells raised in the cell function (not checkpointed); first: {first}"
    if n_unres or n_fail:
        return 1, f"{size} cells; {n_unres} unresolved, {n_fail} with status < 0"
    return 0, f"{size} cells, all resolved"


def assemble_chart(plan: ChartPlan, cells: ChunkCollector, execution: Sequence[str], resumed: int) -> ChartResult:
    """The collected cells as a :class:`ChartResult` (``wall_time`` 0, no ``extra`` yet).

    Parameters
    ----------
    plan : ChartPlan
    cells : ChunkCollector
        Every chunk of the plan stored.
    execution : sequence of str
        Where the computed chunks ran (:attr:`~singletrack.charts.execute.Execution.labels`).
    resumed : int
        Chunks read back from checkpoints.
    """
    import tomli_w

    spec = plan.spec
    shape = spec.shape
    arrays = cells.arrays
    names = np.asarray(VERDICTS, dtype=object)
    verdict = names[arrays["verdict"].astype(int)].reshape(shape)
    rverdict = names[arrays["reduced_verdict"].astype(int)].reshape(shape)
    status_arr = arrays["status"].reshape(shape)
    status, message = _chart_status(verdict, status_arr, cells.messages, cells.raised)
    return ChartResult(
        x=spec.x, y=spec.y, max_real=arrays["max_real"].reshape(shape), max_imag=arrays["max_imag"].reshape(shape),
        verdict=verdict, reduced_verdict=rverdict, ratio_tau_z_tau_X=arrays["ratio_tau_z_tau_X"].reshape(shape),
        critical_speed=arrays["critical_speed"].reshape(shape), cell_status=status_arr,
        cell_message=cells.messages.reshape(shape), settings=spec.settings, kernel=_cell_name(spec.cell),
        config_toml=tomli_w.dumps(toml_clean(plan.resolved)), chart_key=plan.key, status=status, message=message,
        chunks_total=len(plan.chunks), chunks_computed=len(cells.computed), chunks_resumed=resumed,
        computed_chunks=tuple(sorted(cells.computed)), chunk_workers=tuple(cells.workers),
        execution=" + ".join(execution) if execution else "checkpoints", wall_time=0.0,
    )


# ------------------------------------------------------------------------------------------
# the driver
# ------------------------------------------------------------------------------------------


def stability_chart(cfg_or_params=None, x: str | Axis | None = None, y: str | Axis | None = None, *,
                    out=None, checkpoint_dir=None, scheduler=None, scheduler_file=None, workers: int | None = None,
                    chunk: int | None = None, resume: bool = True, progress: bool = True,
                    cell: Callable | None = None, batch: Callable | None = None, gain=None,
                    delay: float | None = None, n: int | None = None,
                    tol: float | None = None, retries: int = 3, connect_timeout: float = 10.0,
                    auto_parallel_s: float = 5.0) -> ChartResult:
    """Stability chart of the full model over two parameters (``figureForcePostdocrg``, docs/charts.md).

    Parameters
    ----------
    cfg_or_params : Config, Params, path or None
        Base parameters; None means preset ``paper``. Everything not on an axis comes from here.
    x, y : str or Axis, optional
        Axes ``"KEY:LO:HI:N"`` (:mod:`.axes`); default the config's ``chart.x`` / ``chart.y``
        (``vx:0.2:60:200`` and ``understeer_index:0.4:1.6:200``).
    out : path, optional
        Output folder: writes ``out/chart.nc``, checkpoints under ``out/checkpoints`` and the log
        ``out/chart.log``.
    checkpoint_dir : path, optional
        Checkpoint folder (default ``out/checkpoints``; none without ``out``).
    scheduler : None, "serial", "local", address or distributed.Client
        Where chunks run (:mod:`.execute`); None chooses serial or a local cluster by grid cost.
    scheduler_file : path, optional
        Connect to the cluster described by this ``dask scheduler --scheduler-file``.
    workers : int, optional
        Workers of a local cluster (default: the CPUs available to this process).
    chunk : int, optional
        Cells per chunk and checkpoint (default ``chart.chunk``, 400).
    resume : bool
        Read finished chunks from checkpoints (True) or recompute them all.
    progress : bool
        Progress bar on stderr.
    cell : callable, optional
        Cell function; default :func:`singletrack.spectra.roots.chart_cell`.
    batch : callable, optional
        Batched variant of ``cell`` with identical results (default
        :func:`singletrack.spectra.roots.chart_cells` with the default cell, else none).
    gain : array_like (2, 2), optional
        State-feedback gain F for closed-loop charts (rad/rad, rad·s/rad); None is open loop.
    delay : float, optional
        Input delay δ_U [s] (default 0).
    n : int, optional
        Chebyshev points per tire (default ``chart.n``).
    tol : float, optional
        Marginal band on max Re λ [1/s] (default ``chart.tolerance``).
    retries : int
        Automatic retries of a Dask task (worker death, errors).
    connect_timeout : float
        Seconds to wait for a remote scheduler.
    auto_parallel_s : float
        With ``scheduler=None``: start a local cluster when the estimated serial time of the
        chunks left after the first exceeds this [s].

    Returns
    -------
    ChartResult

    Notes
    -----
    :func:`validate_chart` → :func:`plan_chart` (and :func:`resume_chunks`) →
    :func:`~singletrack.charts.execute.run_chunks` → :func:`assemble_chart`, then ``chart.nc`` is
    saved.

    Raises
    ------
    ConfigError
        Bad axes (unknown key, LO ≥ HI, N < 2, values outside the key's range).
    ChartError
        Unreachable scheduler, missing kernel, or a chunk that failed on every retry.
    """
    t_start = time.perf_counter()
    spec, chunk = validate_chart(cfg_or_params, x, y, chunk=chunk, n=n, tol=tol, delay=delay, gain=gain,
                                 cell=cell, batch=batch)
    plan = plan_chart(spec, chunk, out=out, checkpoint_dir=checkpoint_dir)
    spec = plan.spec
    if plan.checkpoint_dir is not None:
        plan.checkpoint_dir.mkdir(parents=True, exist_ok=True)
    _log_line(plan.log_path, f"chart {plan.key}: x = {spec.x.spec}, y = {spec.y.spec}, {spec.size} cells in "
              f"{len(plan.chunks)} chunks, kernel {_cell_name(spec.cell)}, settings {json.dumps(spec.settings)}")
    found = resume_chunks(plan, stacklevel=3) if resume else {}  # warnings name the caller
    if found:
        _log_line(plan.log_path, f"resumed {len(found)} of {len(plan.chunks)} chunks from checkpoints in "
                  f"{plan.checkpoint_dir}")
    todo = [ck for ck in plan.chunks if ck.index not in found]
    bar = _progress_bar(spec.size, todo, progress)
    cells = ChunkCollector(plan, bar)
    for ck in plan.chunks:
        if ck.index in found:
            cells.store(ck, found[ck.index])
    timing = {"setup": time.perf_counter() - t_start}
    try:
        run = run_chunks(spec, todo, cells.finish, scheduler=scheduler, scheduler_file=scheduler_file,
                         workers=workers, retries=retries, connect_timeout=connect_timeout,
                         auto_parallel_s=auto_parallel_s)
    finally:
        bar.close()
    timing.update(run.timing)
    _warn_unpinned_blas(run.labels, cells.omp_seen, stacklevel=3)
    result = assemble_chart(plan, cells, run.labels, resumed=len(found))
    _log_line(plan.log_path, f"chart {plan.key}: {len(cells.computed)} chunks computed, {len(found)} resumed; "
              f"{result.message}")
    t_save = time.perf_counter()
    if plan.out is not None:
        result.save(plan.out / "chart.nc")
    timing["save"] = time.perf_counter() - t_save
    timing["chunk_seconds"] = cells.chunk_seconds
    timing["chunk_cpu_seconds"] = cells.chunk_cpu
    return dataclasses.replace(result, wall_time=time.perf_counter() - t_start, extra={"timing": timing})
