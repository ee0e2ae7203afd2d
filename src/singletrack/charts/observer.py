r"""Chart of the observer-based loop: observer speed (pole scale) or Kalman noise ratio against v_x.

Per cell the controller is designed on the reduced model at that speed (poles
``controller_poles``), the observer too:

* ``kind = "poles"``: outputs ``["r"]`` (or given), observer poles :math:`(-\rho, -1.25\rho)`
  with ρ on the y axis [1/s];
* ``kind = "kalman"``: outputs ``["r", "ay"]``, process noise :math:`(q, q)` with
  :math:`\log_{10}(q/n)` on the y axis and measurement noise :math:`(n, n)`, n = 10⁻⁴.

The cell value is the rightmost eigenvalue of the full observer-based loop
(:func:`singletrack.spectra.spectrum` with ``observer=``), with the separation-principle
prediction and a status per cell (never a silent NaN: a failed cell says why).

The chart runs on the chart machinery of :func:`singletrack.charts.stability_chart`: the grid
(y slow, v_x fast) is cut into chunks of ``chunk`` cells, each a pure task
(:func:`compute_observer_chunk`) run by :func:`singletrack.charts.execute.run_chunks` (serially,
on a local Dask cluster, or on an existing one; with ``scheduler=None`` the first chunk times a
cell and a grid that would take longer than ``auto_parallel_s`` goes on to a local cluster; a
task lost with a dead worker is rerun by the scheduler, ``retries`` more for errors). With
``out`` every finished chunk is checkpointed (``out/checkpoints/chunk-<key>.npz``, keyed by
the config, the settings and the chunk's axis values; :mod:`singletrack.charts.checkpoints`),
an interrupted chart resumes from them, ``out/chart.log`` says which chunks were computed and
which were read back, and the dataset is written to ``out/chart.nc``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..checks import check_delay, check_key, check_poles
from ..config import Config, params_to_dict
from ..control.observer import design_observer
from ..control.synthesis import design
from ..errors import ConfigError, SingletrackError
from ..model import SingleTrack
from ..reduced import reduce
from ..spectra import spectrum
from ..spectra.verdicts import VERDICTS
from .checkpoints import _chunks, _read_checkpoint, _write_checkpoint
from .driver import _log_line
from .execute import run_chunks
from .tasks import CELL_RAISED, _pin_blas

__all__ = ["observer_chart", "observer_cell", "compute_observer_chunk", "ObserverChartSpec"]

_KINDS = ("poles", "kalman")
#: the per-cell arrays of a chunk (and of its checkpoint)
_ARRAYS = ("max_real", "max_imag", "separation_max_real", "verdict", "status", "message")


def observer_cell(params, y_value: float, *, kind: str = "poles", outputs=None, controller_poles=(-10.0, -15.0),
                  delay: float = 0.0, tol: float = 1e-6) -> dict:
    """One cell: ``max_real``, ``max_imag``, ``verdict``, ``separation_max_real``, ``status``, ``message``."""

    out = {"max_real": math.nan, "max_imag": math.nan, "verdict": "unresolved", "separation_max_real": math.nan,
           "status": -1, "message": ""}
    try:
        m = SingleTrack(params)
        red = reduce(m)
        F = design(red, controller_poles).F
        if kind == "poles":
            ob = design_observer(m, red, outputs or ["r"], poles=[-y_value, -1.25 * y_value])
        else:
            n0 = 1e-4
            q = n0 * 10.0 ** y_value
            outs = outputs or ["r", "ay"]
            ob = design_observer(m, red, outs, process_noise=[q, q], measurement_noise=[n0] * len(outs))
        sp = spectrum(m, gain=F, delay=delay, observer=ob, count=2, tol=tol, throw=False)
    except (SingletrackError, np.linalg.LinAlgError, ValueError, FloatingPointError) as e:
        out["message"] = f"{type(e).__name__}: {e}"
        return out
    out.update(max_real=sp.max_real, max_imag=sp.max_imag, verdict=sp.verdict,
               separation_max_real=float(np.max(sp.reduced_eigenvalues.real)),
               status=0 if (sp.status == 0 and sp.certified) else (sp.status if sp.status < 0 else 1),
               message=sp.message)
    return out


@dataclass(frozen=True)
class _Values:
    """An axis of given values (the checkpoint keys hash ``key`` and the values of each chunk)."""

    key: str
    values: np.ndarray

    @property
    def n(self) -> int:
        return int(self.values.size)


@dataclass(frozen=True)
class ObserverChartSpec:
    """Everything a chunk of the observer chart needs, sent to the workers by value.

    Attributes
    ----------
    params : Params
        Base parameters (v_x replaced per column).
    resolved : dict
        The parameters as config tables (part of the checkpoint key).
    x, y : axis
        ``x.values``: v_x [m/s]; ``y.values``: ρ [1/s] or log10(q/n).
    settings : dict
        ``kind``, ``outputs``, ``controller_poles``, ``delay`` [s], ``tol`` [1/s].
    cell : callable
        :func:`observer_cell`.
    """

    params: Any
    resolved: dict
    x: _Values
    y: _Values
    settings: dict
    cell: Callable = observer_cell

    @property
    def shape(self) -> tuple[int, int]:
        return (self.y.n, self.x.n)

    @property
    def size(self) -> int:
        return self.y.n * self.x.n


def compute_observer_chunk(spec: ObserverChartSpec, start: int, stop: int) -> dict:
    """Cells ``start … stop-1`` of the row-major grid (y slow, v_x fast): the Dask task.

    A pure function of its arguments. A cell whose function raises gets
    ``status = CELL_RAISED`` and its exception as message (and the chunk is not checkpointed).

    Returns
    -------
    dict
        The arrays of :data:`_ARRAYS` (``verdict`` int8 codes of
        :data:`~singletrack.spectra.verdicts.VERDICTS`, ``message`` an index into
        ``messages``), and ``messages``, ``raised``, ``pid``, ``host``, ``seconds``,
        ``cpu_seconds``, ``omp_num_threads`` as :func:`singletrack.charts.tasks.compute_chunk`.
    """

    t0, c0 = time.perf_counter(), time.process_time()
    limiter = _pin_blas()
    try:
        idx = np.arange(start, stop)
        m = stop - start
        res = {k: np.full(m, np.nan) for k in ("max_real", "max_imag", "separation_max_real")}
        res.update(verdict=np.zeros(m, dtype=np.int8), status=np.zeros(m, dtype=np.int32),
                   message=np.zeros(m, dtype=np.int32))
        codes = {v: i for i, v in enumerate(VERDICTS)}
        messages = {"": 0}
        raised = 0
        st = spec.settings
        for j, (iy, ix) in enumerate(zip(idx // spec.x.n, idx % spec.x.n, strict=True)):
            try:
                c = spec.cell(spec.params.with_vx(float(spec.x.values[ix])), float(spec.y.values[iy]),
                              kind=st["kind"], outputs=st["outputs"], controller_poles=tuple(st["controller_poles"]),
                              delay=st["delay"], tol=st["tol"])
            except Exception as e:  # noqa: BLE001 - recorded per cell, see docstring
                raised += 1
                c = {"verdict": "unresolved", "status": CELL_RAISED,
                     "message": f"cell function raised {type(e).__name__}: {e}"}
            for k in ("max_real", "max_imag", "separation_max_real"):
                res[k][j] = c.get(k, math.nan)
            res["verdict"][j] = codes[c["verdict"]]
            res["status"][j] = c["status"]
            res["message"][j] = messages.setdefault(str(c["message"]), len(messages))
        res.update(messages=list(messages), raised=raised, pid=os.getpid(), host=socket.gethostname(),
                   omp_num_threads=os.environ.get("OMP_NUM_THREADS", ""), seconds=time.perf_counter() - t0,
                   cpu_seconds=time.process_time() - c0)
        return res
    finally:
        if limiter is not None:
            limiter.restore_original_limits()


class _Cells:
    """The chart's cells, filled chunk by chunk (read back from checkpoints, or computed)."""

    def __init__(self, spec, ckdir, log_path, bar):
        self.spec, self.ckdir, self.log_path, self.bar = spec, ckdir, log_path, bar
        self.arrays = {k: np.full(spec.size, np.nan) for k in ("max_real", "max_imag", "separation_max_real")}
        self.arrays.update(verdict=np.zeros(spec.size, np.int8), status=np.zeros(spec.size, np.int32))
        self.messages = np.full(spec.size, "", dtype=object)
        self.computed: list[int] = []
        self.raised = 0

    def store(self, ck, res):
        sl = slice(ck.start, ck.stop)
        for k in self.arrays:
            self.arrays[k][sl] = res[k]
        self.messages[sl] = np.asarray(res["messages"], dtype=object)[np.asarray(res["message"], dtype=int)]
        self.raised += int(res["raised"])

    def finish(self, ck, res):

        self.store(ck, res)
        self.computed.append(ck.index)
        if self.ckdir is not None and res["raised"] == 0:
            _write_checkpoint(self.ckdir, ck, res, _ARRAYS)
        _log_line(self.log_path, f"computed chunk {ck.index} (cells {ck.start}-{ck.stop - 1}, key {ck.key}) on "
                  f"{res['host']}:{res['pid']} in {res['seconds']:.3f} s"
                  + (f"; {res['raised']} cells raised, not checkpointed" if res["raised"] else ""))
        if self.bar is not None:
            self.bar.update(ck.stop - ck.start)


def observer_chart(params, vx, y, *, kind: str = "poles", outputs=None, controller_poles=(-10.0, -15.0),
                   delay: float = 0.0, tol: float = 1e-6, progress: bool = False, out=None, checkpoint_dir=None,
                   scheduler=None, scheduler_file=None, workers: int | None = None, chunk: int = 8,
                   resume: bool = True, retries: int = 3, connect_timeout: float = 10.0,
                   auto_parallel_s: float = 5.0, cell: Callable = observer_cell):
    """Max Re λ of the full observer-based loop over (v_x, y) (module docstring).

    Parameters
    ----------
    params : Params or Config
        Base parameters (v_x is replaced per column).
    vx : sequence of float
        Speeds [m/s].
    y : sequence of float
        Observer pole scale ρ [1/s] (``kind="poles"``) or log10 of the noise ratio q/n (``"kalman"``).
    kind, outputs, controller_poles, delay, tol
        The cell's design (:func:`observer_cell`).
    progress : bool
        Progress bar on stderr.
    out, checkpoint_dir, scheduler, scheduler_file, workers, resume, retries, connect_timeout, auto_parallel_s
        As in :func:`singletrack.charts.stability_chart` (``out/chart.nc``, ``out/chart.log``,
        ``out/checkpoints``).
    chunk : int
        Cells per chunk and checkpoint (one spectrum each: ~0.05 s at highway speed, ~1 s at 1 m/s).
    cell : callable
        ``cell(params, y_value, *, kind, outputs, controller_poles, delay, tol) -> dict`` with
        the keys of :func:`observer_cell` (default that function; importable by the workers).

    Returns
    -------
    xarray.Dataset
        ``max_real``, ``max_imag``, ``separation_max_real`` [1/s], ``verdict`` (int8 codes of
        :data:`~singletrack.spectra.verdicts.VERDICTS`), ``status`` and ``message`` on (y, vx);
        attributes ``chart_key``, ``execution``, ``chunks_total``, ``chunks_computed``, ``chunks_resumed``.

    Raises
    ------
    ConfigError
        Bad axes or designs. :class:`~singletrack.charts.execute.ChartError`: an unreachable
        scheduler, or a chunk that failed on every retry.
    """
    import sys

    import xarray as xr
    from tqdm import tqdm


    if kind not in _KINDS:
        raise ConfigError("kind", kind, "one of " + ", ".join(repr(k) for k in _KINDS))
    vx = np.asarray([check_key(v, "vehicle.vx", f"vx[{i}]") for i, v in enumerate(vx)], dtype=float)
    y = np.asarray(y, dtype=float)
    if y.ndim != 1 or y.size == 0 or not np.all(np.isfinite(y)) or (kind == "poles" and np.any(y <= 0)):
        raise ConfigError("y", y.tolist(), "finite values (pole scales ρ > 0 [1/s] for kind 'poles')")
    check_poles(list(controller_poles), "controller_poles")
    delay = check_delay(delay)
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ConfigError("chunk", chunk, "a whole number of cells ≥ 1")
    if isinstance(params, Config):
        resolved = {k: v for k, v in params.resolved.items() if k != "chart"}
        params = params.params
    else:
        resolved = params_to_dict(params)
    settings = {"kind": kind, "outputs": None if outputs is None else [str(o) for o in outputs],
                "controller_poles": [float(p) for p in controller_poles], "delay": float(delay), "tol": float(tol)}
    spec = ObserverChartSpec(params=params, resolved=resolved, x=_Values("vx", vx),
                             y=_Values("observer_pole_scale" if kind == "poles" else "log10_noise_ratio", y),
                             settings=settings, cell=cell)
    t_start = time.perf_counter()
    chunks = _chunks(spec, int(chunk))
    key = hashlib.sha256("".join(c.key for c in chunks).encode()).hexdigest()[:16]
    out = Path(out) if out is not None else None
    ckdir = Path(checkpoint_dir) if checkpoint_dir is not None else (out / "checkpoints" if out else None)
    if ckdir is not None:
        ckdir.mkdir(parents=True, exist_ok=True)
    log_path = out / "chart.log" if out is not None else None
    _log_line(log_path, f"observer chart {key}: {y.size} × {vx.size} cells in {len(chunks)} chunks, "
              f"settings {json.dumps(settings)}")
    found = {}
    if resume and ckdir is not None:
        for ck in chunks:
            r = _read_checkpoint(ckdir, ck, 3, _ARRAYS)
            if r is not None:
                found[ck.index] = r
    if found:
        _log_line(log_path, f"resumed {len(found)} of {len(chunks)} chunks from checkpoints in {ckdir}")
    todo = [ck for ck in chunks if ck.index not in found]
    bar = tqdm(total=spec.size, initial=spec.size - sum(c.stop - c.start for c in todo), unit="cell",
               desc="observer chart", file=sys.stderr, disable=not progress, dynamic_ncols=True, mininterval=0.25)
    cells = _Cells(spec, ckdir, log_path, bar)
    for ck in chunks:
        if ck.index in found:
            cells.store(ck, found[ck.index])
    try:
        run = run_chunks(spec, todo, cells.finish, scheduler=scheduler, scheduler_file=scheduler_file,
                         workers=workers, retries=retries, connect_timeout=connect_timeout,
                         auto_parallel_s=auto_parallel_s, task=compute_observer_chunk)
    finally:
        bar.close()
    _log_line(log_path, f"observer chart {key}: {len(cells.computed)} chunks computed, {len(found)} resumed")
    shape = spec.shape
    a = {k: v.reshape(shape) for k, v in cells.arrays.items()}
    ylab = "observer pole scale ρ [1/s]" if kind == "poles" else "log10 noise ratio q/n"
    ds = xr.Dataset(
        {"max_real": (("y", "vx"), a["max_real"], {"units": "1/s"}),
         "max_imag": (("y", "vx"), a["max_imag"], {"units": "1/s"}),
         "separation_max_real": (("y", "vx"), a["separation_max_real"], {"units": "1/s"}),
         "verdict": (("y", "vx"), a["verdict"], {"codes": ", ".join(f"{k}={v}" for v, k in enumerate(VERDICTS))}),
         "status": (("y", "vx"), a["status"]), "message": (("y", "vx"), cells.messages.reshape(shape).astype(str))},
        coords={"vx": ("vx", vx, {"units": "m/s"}), "y": ("y", y, {"long_name": ylab})},
        attrs={"kind": kind, "controller_poles": list(controller_poles), "delay": delay,
               "outputs": ", ".join(outputs or (["r"] if kind == "poles" else ["r", "ay"])),
               "reduced_verdict_note": "the separation prediction is stable for every cell (both designs are)",
               "chart_key": key, "execution": " + ".join(run.labels) if run.labels else "checkpoints",
               "chunks_total": len(chunks), "chunks_computed": len(cells.computed), "chunks_resumed": len(found),
               "cells_raised": cells.raised, "wall_time_s": time.perf_counter() - t_start},
    )
    if out is not None:
        ds.to_netcdf(out / "chart.nc")
    return ds
