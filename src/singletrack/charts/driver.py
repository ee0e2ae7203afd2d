"""The chart driver :func:`stability_chart`: axes and settings in, a :class:`ChartResult` out."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Callable

import numpy as np

from ..checks import check_gain, check_number
from ..errors import ConfigError
from ..spectra.verdicts import VERDICTS
from .axes import Axis, parse_axis
from .checkpoints import _chunks, _read_checkpoint, _write_checkpoint
from .execute import ChartError, _close_quietly, _connect, _cpu_count, _dask, _local_cluster, _serial
from .result import ChartResult
from .setters import _setter_kind, _validate_axis
from .tasks import _ARRAYS, CELL_RAISED, ChartSpec, _cell_name, compute_chunk
from .understeer import index_rows

__all__ = ["stability_chart"]

_log = logging.getLogger("singletrack.charts")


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
    from ..config import Config, load_config, params_to_dict
    from ..params import Params

    if cfg_or_params is None:
        return load_config(preset="paper")
    if isinstance(cfg_or_params, Config):
        return cfg_or_params
    if isinstance(cfg_or_params, Params):
        cfg = load_config(data=params_to_dict(cfg_or_params))
        return dataclasses.replace(cfg, params=cfg_or_params)
    if isinstance(cfg_or_params, (str, Path)):
        return load_config(cfg_or_params)
    raise TypeError(f"`cfg_or_params` must be a Config, Params, a TOML path or None, got {type(cfg_or_params)!r}")


def _resolved_with_axes(cfg, x: Axis, y: Axis, settings: dict, chunk: int) -> dict:
    import copy

    r = copy.deepcopy(cfg.resolved)
    ch = dict(r.get("chart", {}))
    ch.update({"x": x.spec, "y": y.spec, "n": int(settings["n"]), "tolerance": float(settings["tol"]),
               "chunk": int(chunk)})
    r["chart"] = ch
    return r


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

    Raises
    ------
    ConfigError
        Bad axes (unknown key, LO ≥ HI, N < 2, values outside the key's range).
    ChartError
        Unreachable scheduler, missing kernel, or a chunk that failed on every retry.
    """
    t_start = time.perf_counter()

    cfg = _config_of(cfg_or_params)
    csec = cfg.sections["chart"]
    x = parse_axis(x if x is not None else csec["x"], "--x")
    y = parse_axis(y if y is not None else csec["y"], "--y")
    if x.key == y.key:
        raise ConfigError("--y", y.spec, "a key different from the x axis", f"Both axes set `{x.key}`.")
    keys = {x.key, y.key}
    if "understeer_index" in keys and keys & {"tire.rear.sigma0"}:
        raise ConfigError("--y" if y.key != "understeer_index" else "--x", (keys - {"understeer_index"}).pop(),
                          "an axis other than the rear micro-stiffness",
                          "The understeer_index axis sets σ0_2 itself; sweep `tire.front.sigma0` instead.")
    chunk = int(check_number(chunk if chunk is not None else csec["chunk"], "chunk", lo=1, integer=True))
    n = int(check_number(n if n is not None else csec["n"], "n", lo=4, integer=True))
    tol = float(check_number(tol if tol is not None else csec["tolerance"], "tol", lo=0, lo_open=True))
    delay = float(check_number(0.0 if delay is None else delay, "delay", lo=0.0, unit="s"))
    if gain is not None:
        g = check_gain(gain, "gain")
        gain = tuple(tuple(float(v) for v in row) for row in g)
    if "controller.delay" in keys and gain is None:
        raise ConfigError("--x" if x.key == "controller.delay" else "--y", "controller.delay",
                          "a closed-loop chart for a delay axis",
                          "The delay acts through the feedback only: give gain= (CLI --closed-loop).")
    kinds = (_validate_axis(cfg, x, _setter_kind(x.key), "--x"), _validate_axis(cfg, y, _setter_kind(y.key), "--y"))
    if cell is None:
        cell, default_batch = _default_cell()
        batch = default_batch if batch is None else batch
    if not callable(cell) or (batch is not None and not callable(batch)):
        raise TypeError(f"`cell` and `batch` must be callable, got {cell!r}, {batch!r}")
    settings = {"gain": gain, "delay": delay, "n": n, "tol": tol}
    resolved = _resolved_with_axes(cfg, x, y, settings, chunk)
    spec = ChartSpec(params=cfg.params, resolved=cfg.resolved, x=x, y=y, kinds=kinds, settings=settings, cell=cell,
                     batch=batch)
    spec = dataclasses.replace(spec, index_rows=index_rows(spec))

    chunks = _chunks(spec, chunk)
    chart_key = hashlib.sha256("".join(c.key for c in chunks).encode()).hexdigest()[:16]
    out = Path(out) if out is not None else None
    ck_dir = Path(checkpoint_dir) if checkpoint_dir is not None else (out / "checkpoints" if out else None)
    if ck_dir is not None:
        ck_dir.mkdir(parents=True, exist_ok=True)
    log_path = out / "chart.log" if out is not None else None

    def log(line):
        _log.info(line)
        if log_path is not None:
            with open(log_path, "a") as f:
                f.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {line}\n")

    shape = spec.shape
    size = spec.size
    arrays = {k: np.empty(size, dtype=np.int8 if k.endswith("verdict") else np.int32 if k in ("status", "message")
                          else float) for k in _ARRAYS}
    messages = np.empty(size, dtype=object)
    workers_of = [""] * len(chunks)
    raised_total = 0

    def store(ck, res):
        nonlocal raised_total
        sl = slice(ck.start, ck.stop)
        for k in _ARRAYS:
            if k != "message":
                arrays[k][sl] = res[k]
        table = np.asarray(res["messages"], dtype=object)
        messages[sl] = table[np.asarray(res["message"], dtype=int)]
        workers_of[ck.index] = f"{res['host']}:{res['pid']}"
        raised_total += int(res["raised"])

    log(f"chart {chart_key}: x = {x.spec}, y = {y.spec}, {size} cells in {len(chunks)} chunks, "
        f"kernel {_cell_name(cell)}, settings {json.dumps(settings)}")
    todo = []
    resumed = 0
    for ck in chunks:
        res = _read_checkpoint(ck_dir, ck) if (ck_dir is not None and resume) else None
        if res is None:
            todo.append(ck)
        else:
            store(ck, res)
            resumed += 1
    if resumed:
        log(f"resumed {resumed} of {len(chunks)} chunks from checkpoints in {ck_dir}")

    from tqdm import tqdm

    bar = tqdm(total=size, initial=size - sum(c.stop - c.start for c in todo), unit="cell", desc="chart",
               file=sys.stderr, disable=not progress, dynamic_ncols=True, mininterval=0.25, leave=True)
    computed: list[int] = []
    execution: list[str] = []
    omp_seen: set = set()

    chunk_seconds = chunk_cpu = 0.0

    def finish(ck, res):
        nonlocal chunk_seconds, chunk_cpu
        chunk_seconds += float(res["seconds"])
        chunk_cpu += float(res.get("cpu_seconds", math.nan))
        store(ck, res)
        computed.append(ck.index)
        omp_seen.add(res["omp_num_threads"])
        if ck_dir is not None and res["raised"] == 0:
            _write_checkpoint(ck_dir, ck, res)
        log(f"computed chunk {ck.index} (cells {ck.start}-{ck.stop - 1}, key {ck.key}) on "
            f"{res['host']}:{res['pid']} in {res['seconds']:.3f} s"
            + (f"; {res['raised']} cells raised, not checkpointed" if res["raised"] else ""))
        bar.update(ck.stop - ck.start)

    client = cluster = None
    own_client = False
    timing = {"setup": time.perf_counter() - t_start}
    t_run = time.perf_counter()
    try:
        mode = scheduler
        if mode is None and scheduler_file is None and todo:
            # auto: time the first chunk here; a big grid goes on to a local cluster. (Computing
            # here while the cluster boots was tried: the boot runs on this process's event-loop
            # thread and starves for the GIL, so it gained nothing.)
            ck = todo.pop(0)
            t0 = time.perf_counter()
            finish(ck, compute_chunk(spec, ck.start, ck.stop))
            execution.append("serial")
            per_cell = (time.perf_counter() - t0) / max(ck.stop - ck.start, 1)
            k = workers or _cpu_count()
            left = sum(c.stop - c.start for c in todo)
            mode = "local" if (k >= 2 and len(todo) >= 2 and per_cell * left > auto_parallel_s) else "serial"
        if not todo:
            pass
        elif mode == "serial":
            for ck, res in _serial(spec, todo):
                finish(ck, res)
            if "serial" not in execution:
                execution.append("serial")
        else:
            if mode == "local":
                k = workers or _cpu_count()
                t_boot = time.perf_counter()
                cluster, client = _local_cluster(k)
                timing["cluster_start"] = time.perf_counter() - t_boot
                own_client = True
                execution.append(f"local dask ({k} workers)")
            elif scheduler_file is not None or isinstance(mode, str):
                client = _connect(mode, scheduler_file, connect_timeout)
                own_client = True
                execution.append(f"dask {client.scheduler.address}")
            else:  # a distributed.Client
                client = mode
                execution.append(f"dask {client.scheduler.address}")
            for ck, res in _dask(client, spec, todo, retries):
                finish(ck, res)
    finally:
        bar.close()
        t_close = time.perf_counter()
        timing["run"] = t_close - t_run
        if own_client and client is not None:
            client.close()
        if cluster is not None:
            # a local cluster takes seconds to shut down: do it while the result is assembled and
            # saved (a non-daemon thread, so the interpreter still waits for it at exit)
            import threading

            threading.Thread(target=_close_quietly, args=(cluster,), name="singletrack-cluster-close",
                             daemon=False).start()

    bad_omp = sorted(s for s in omp_seen if s not in ("1",))
    if any(e.startswith("dask") for e in execution) and bad_omp:
        warnings.warn(f"Dask workers run with OMP_NUM_THREADS = {bad_omp!r}; start them with "
                      "OMP_NUM_THREADS=OPENBLAS_NUM_THREADS=MKL_NUM_THREADS=1 (or install threadpoolctl) to pin "
                      "BLAS to one thread per worker", RuntimeWarning, stacklevel=2)
    verdict = np.asarray(VERDICTS, dtype=object)[arrays["verdict"].astype(int)].reshape(shape)
    rverdict = np.asarray(VERDICTS, dtype=object)[arrays["reduced_verdict"].astype(int)].reshape(shape)
    status_arr = arrays["status"].reshape(shape)
    n_unres = int(np.sum(verdict == "unresolved"))
    n_fail = int(np.sum(status_arr < 0))
    if raised_total:
        first = next(m for m, s in zip(messages, arrays["status"], strict=True) if s == CELL_RAISED)
        status, message = -1, (f"{raised_total} of {size} cells raised in the cell function (not checkpointed); "
                               f"first: {first}")
    elif n_unres or n_fail:
        status, message = 1, f"{size} cells; {n_unres} unresolved, {n_fail} with status < 0"
    else:
        status, message = 0, f"{size} cells, all resolved"
    import tomli_w

    result = ChartResult(
        x=x, y=y, max_real=arrays["max_real"].reshape(shape), max_imag=arrays["max_imag"].reshape(shape),
        verdict=verdict, reduced_verdict=rverdict, ratio_tau_z_tau_X=arrays["ratio_tau_z_tau_X"].reshape(shape),
        critical_speed=arrays["critical_speed"].reshape(shape), cell_status=status_arr,
        cell_message=messages.reshape(shape), settings=settings, kernel=_cell_name(cell),
        config_toml=tomli_w.dumps(_tomlable(resolved)), chart_key=chart_key, status=status, message=message,
        chunks_total=len(chunks), chunks_computed=len(computed), chunks_resumed=resumed,
        computed_chunks=tuple(sorted(computed)), chunk_workers=tuple(workers_of),
        execution=" + ".join(execution) if execution else "checkpoints", wall_time=0.0,
    )
    log(f"chart {chart_key}: {len(computed)} chunks computed, {resumed} resumed; {message}")
    t_save = time.perf_counter()
    if out is not None:
        result.save(out / "chart.nc")
    timing["save"] = time.perf_counter() - t_save
    timing["chunk_seconds"] = chunk_seconds
    timing["chunk_cpu_seconds"] = chunk_cpu
    return dataclasses.replace(result, wall_time=time.perf_counter() - t_start, extra={"timing": timing})


def _tomlable(obj):
    if isinstance(obj, dict):
        return {str(k): _tomlable(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [_tomlable(v) for v in obj]
    return obj
