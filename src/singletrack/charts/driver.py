"""The chart driver :func:`stability_chart`: axes and settings in, a :class:`ChartResult` out.

A chart runs in four steps, each a function of its own:

1. :func:`validate_chart` — the axes and kernel settings checked, the cell function chosen:
   a :class:`~singletrack.charts.tasks.ChartSpec`;
2. :func:`plan_chart` — the chunks and their checkpoint keys, the chart's key and files:
   a :class:`ChartPlan` (finished chunks are then read back by :func:`resume_chunks`);
3. the batch engine (:class:`singletrack.batch.Engine`) — the chunks left, computed serially or
   on Dask where the :class:`~singletrack.batch.ExecutionOptions` say, each handed to
   :meth:`ChunkCollector.finish` (checkpoint, ``chart.log``, progress bar);
4. :func:`assemble_chart` — the collected cells as a :class:`ChartResult`.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..batch import (
    BatchError,
    BatchLog,
    Collector,
    Engine,
    ExecutionOptions,
    execution_options,
    job_key,
    plan_chunks,
    progress_bar,
    read_checkpoints,
    task_name,
)
from ..checks import check_gain, check_number
from ..config import Config, load_config, params_to_dict
from ..config.loader import toml_clean
from ..errors import ConfigError
from ..params import DEFAULT_PRESET, Params
from ..spectra.verdicts import VERDICTS
from .axes import Axis, parse_axis
from .result import ChartResult
from .setters import _setter_kind, _validate_axis
from .tasks import CELL_RAISED, CHUNK_FIELDS, ChartSpec, compute_chunk
from .understeer import index_rows

__all__ = ["stability_chart", "validate_chart", "plan_chart", "resume_chunks", "assemble_chart", "ChartPlan",
           "ChunkCollector", "ChartError", "config_of"]

#: A chart cannot run: the batch engine's error (``except ChartError`` catches every batch failure).
ChartError = BatchError

#: the logger of charts' lines (``chart.log``)
LOGGER = "singletrack.charts"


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


def config_of(cfg_or_params):
    """The :class:`~singletrack.config.Config` of a Config, Params, TOML path or None (preset ``paper``).

    Raises
    ------
    TypeError
        Anything else.
    """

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
    cfg = config_of(cfg_or_params)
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
    chunks = plan_chunks(spec, chunk)
    key = job_key([c.key for c in chunks])
    out = Path(out) if out is not None else None
    ck_dir = Path(checkpoint_dir) if checkpoint_dir is not None else (out / "checkpoints" if out else None)
    return ChartPlan(spec=spec, chunks=chunks, key=key,
                     resolved=_resolved_with_axes(spec.resolved, spec.x, spec.y, spec.settings, chunk), out=out,
                     checkpoint_dir=ck_dir, log_path=out / "chart.log" if out is not None else None)


def resume_chunks(plan: ChartPlan, *, stacklevel: int | None = None) -> dict[int, dict]:
    """The results of the plan's chunks that have a readable checkpoint, by chunk index.

    A damaged checkpoint warns (:class:`RuntimeWarning`, naming the caller's line outside the
    package) and is left out, so that chunk is recomputed. Empty without a checkpoint folder.
    ``stacklevel`` is deprecated and ignored.
    """
    if stacklevel is not None:
        warnings.warn("resume_chunks(stacklevel=...) is deprecated and ignored: the warning names the caller's "
                      "line outside the package", DeprecationWarning, stacklevel=2)
    return read_checkpoints(plan.checkpoint_dir, plan.chunks, (*CHUNK_FIELDS, "message"))


# ------------------------------------------------------------------------------------------
# 3. execute: the chunks' results, collected
# ------------------------------------------------------------------------------------------


class ChunkCollector(Collector):
    """The chart's cells: the batch engine's :class:`~singletrack.batch.Collector` with the
    chart's arrays (:data:`~singletrack.charts.tasks.CHUNK_FIELDS`), checkpoint folder and log.

    Parameters
    ----------
    plan : ChartPlan
    bar : tqdm progress bar, optional
        Advanced by every computed chunk.
    """

    def __init__(self, plan: ChartPlan, bar=None):
        super().__init__(plan.spec.size, CHUNK_FIELDS, checkpoint_dir=plan.checkpoint_dir,
                         log=BatchLog(plan.log_path, LOGGER), bar=bar)
        self.plan = plan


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
        Where the computed chunks ran (:attr:`~singletrack.batch.Execution.labels`).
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
        cell_message=cells.messages.reshape(shape), settings=spec.settings, kernel=task_name(spec.cell),
        config_toml=tomli_w.dumps(toml_clean(plan.resolved)), chart_key=plan.key, status=status, message=message,
        chunks_total=len(plan.chunks), chunks_computed=len(cells.computed), chunks_resumed=resumed,
        computed_chunks=tuple(sorted(cells.computed)),
        chunk_workers=tuple(cells.workers.get(i, "") for i in range(len(plan.chunks))),
        execution=" + ".join(execution) if execution else "checkpoints", wall_time=0.0,
    )


# ------------------------------------------------------------------------------------------
# the driver
# ------------------------------------------------------------------------------------------


def stability_chart(cfg_or_params=None, x: str | Axis | None = None, y: str | Axis | None = None, *,
                    execution: ExecutionOptions | None = None, cell: Callable | None = None,
                    batch: Callable | None = None, gain=None, delay: float | None = None, n: int | None = None,
                    tol: float | None = None, **deprecated) -> ChartResult:
    """Stability chart of the full model over two parameters (``figureForcePostdocrg``, docs/charts.md).

    Parameters
    ----------
    cfg_or_params : Config, Params, path or None
        Base parameters; None means preset ``paper``. Everything not on an axis comes from here.
    x, y : str or Axis, optional
        Axes ``"KEY:LO:HI:N"`` (:mod:`.axes`); default the config's ``chart.x`` / ``chart.y``
        (``vx:0.2:60:200`` and ``understeer_index:0.4:1.6:200``).
    execution : ExecutionOptions, optional
        Where and how the chunks run (:class:`singletrack.batch.ExecutionOptions`). With ``out``
        the chart writes ``out/chart.nc``, checkpoints under ``out/checkpoints`` and the log
        ``out/chart.log``; ``chunk`` defaults to ``chart.chunk`` (400), ``progress`` to True;
        ``scheduler=None`` runs the first chunk here, which times the cell, and the rest on a
        local cluster when they would take longer than ``auto_parallel_s`` serially.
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
    **deprecated
        ``out``, ``checkpoint_dir``, ``scheduler``, ``scheduler_file``, ``workers``, ``chunk``,
        ``resume``, ``progress``, ``retries``, ``connect_timeout``, ``auto_parallel_s``: the
        fields of ``execution``, deprecated (a :class:`DeprecationWarning`; they go away in the
        next release).

    Returns
    -------
    ChartResult

    Notes
    -----
    :func:`validate_chart` → :func:`plan_chart` (and the checkpoints read back) → the batch
    engine → :func:`assemble_chart`, then ``chart.nc`` is saved.

    Raises
    ------
    ConfigError
        Bad axes (unknown key, LO ≥ HI, N < 2, values outside the key's range) or execution options.
    ChartError
        (:class:`singletrack.batch.BatchError`) Unreachable scheduler, missing kernel, or a chunk
        that failed on every retry.
    """
    t_start = time.perf_counter()
    opts = execution_options(execution, deprecated, "stability_chart").with_defaults(progress=True)
    spec, chunk = validate_chart(cfg_or_params, x, y, chunk=opts.chunk, n=n, tol=tol, delay=delay, gain=gain,
                                 cell=cell, batch=batch)
    plan = plan_chart(spec, chunk, out=opts.out, checkpoint_dir=opts.checkpoint_dir)
    spec = plan.spec
    for folder in (plan.out, plan.checkpoint_dir):
        if folder is not None:
            folder.mkdir(parents=True, exist_ok=True)
    cells = ChunkCollector(plan)
    cells.log(f"chart {plan.key}: x = {spec.x.spec}, y = {spec.y.spec}, {spec.size} cells in "
              f"{len(plan.chunks)} chunks, kernel {task_name(spec.cell)}, settings {json.dumps(spec.settings)}")
    todo = cells.read_back(plan.chunks, opts.resume)
    cells.bar = bar = progress_bar("chart", opts.progress, spec.size, spec.size - sum(c.size for c in todo))
    timing = {"setup": time.perf_counter() - t_start}
    try:
        with Engine(opts) as engine:
            cells.compute(engine, spec, todo, compute_chunk)
    finally:
        bar.close()
    timing.update(cells.timing)
    result = assemble_chart(plan, cells, cells.labels, resumed=cells.resumed)
    cells.log(f"chart {plan.key}: {len(cells.computed)} chunks computed, {cells.resumed} resumed; {result.message}")
    t_save = time.perf_counter()
    if plan.out is not None:
        result.save(plan.out / "chart.nc")
    timing["save"] = time.perf_counter() - t_save
    timing["chunk_seconds"] = cells.chunk_seconds
    timing["chunk_cpu_seconds"] = cells.chunk_cpu
    return dataclasses.replace(result, wall_time=time.perf_counter() - t_start, extra={"timing": timing})
