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

The chart runs on the batch engine (:mod:`singletrack.batch`), as
:func:`singletrack.charts.stability_chart` does: the grid (y slow, v_x fast) is cut into chunks
of ``chunk`` cells, each a pure task (:func:`compute_observer_chunk`) run serially, on a local
Dask cluster, or on an existing one as the :class:`~singletrack.batch.ExecutionOptions` say
(with ``scheduler=None`` the first chunk times a cell and a grid that would take longer than
``auto_parallel_s`` goes on to a local cluster; a task lost with a dead worker is rerun by the
scheduler, ``retries`` more for errors). With ``out`` every finished chunk is checkpointed
(``out/checkpoints/chunk-<key>.npz``, keyed by the config, the settings and the chunk's axis
values), an interrupted chart resumes from them, ``out/chart.log`` says which chunks were
computed and which were read back, and the result is written to ``out/chart.nc``
(:meth:`ObserverChartResult.save`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..batch import (
    BatchLog,
    BatchResult,
    ChunkRun,
    Collector,
    Engine,
    ExecutionOptions,
    execution_options,
    job_key,
    plan_chunks,
    progress_bar,
)
from ..checks import check_delay, check_gain, check_key, check_poles
from ..config import Config, params_to_dict
from ..control.observer import design_observer
from ..control.synthesis import design
from ..errors import ConfigError, SingletrackError
from ..model import SingleTrack
from ..protocol import ATTR_MESSAGE, ATTR_STATUS, to_jsonable
from ..reduced import reduce
from ..spectra import spectrum
from ..spectra.verdicts import VERDICTS
from .driver import LOGGER
from .tasks import CELL_RAISED

__all__ = ["observer_chart", "observer_cell", "compute_observer_chunk", "ObserverChartSpec", "ObserverChartResult",
           "CHUNK_FIELDS"]

_KINDS = ("poles", "kalman")
#: the per-cell arrays of a chunk besides ``message`` (and of its checkpoint): name -> (dtype, fill)
CHUNK_FIELDS = {"max_real": (float, math.nan), "max_imag": (float, math.nan),
                "separation_max_real": (float, math.nan), "verdict": (np.int8, 0), "status": (np.int32, 0)}
#: the y axis of each kind: dimension key (in the chunk keys) and long name
_Y_AXES = {"poles": ("observer_pole_scale", "observer pole scale ρ [1/s]"),
           "kalman": ("log10_noise_ratio", "log10 noise ratio q/n")}


def observer_cell(params, y_value: float, *, kind: str = "poles", outputs=None, controller_poles=(-10.0, -15.0),
                  delay: float = 0.0, tol: float = 1e-6, controller_gain=None) -> dict:
    """One cell: ``max_real``, ``max_imag``, ``verdict``, ``separation_max_real``, ``status``, ``message``.

    The state-feedback gain is ``controller_gain`` (2×2, the same at every speed) when given, else
    the gain placing ``controller_poles`` on the reduced model at the cell's speed.
    """

    out = {"max_real": math.nan, "max_imag": math.nan, "verdict": "unresolved", "separation_max_real": math.nan,
           "status": -1, "message": ""}
    try:
        m = SingleTrack(params)
        red = reduce(m)
        F = design(red, controller_poles).F if controller_gain is None else np.asarray(controller_gain, float)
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

    with ChunkRun() as run:
        idx = np.arange(start, stop)
        m = stop - start
        res = {k: np.full(m, fill, dtype=dtype) for k, (dtype, fill) in CHUNK_FIELDS.items()}
        res["message"] = np.zeros(m, dtype=np.int32)
        codes = {v: i for i, v in enumerate(VERDICTS)}
        messages = {"": 0}
        raised = 0
        st = spec.settings
        for j, (iy, ix) in enumerate(zip(idx // spec.x.n, idx % spec.x.n, strict=True)):
            try:
                c = spec.cell(spec.params.with_vx(float(spec.x.values[ix])), float(spec.y.values[iy]),
                              kind=st["kind"], outputs=st["outputs"], controller_poles=tuple(st["controller_poles"]),
                              delay=st["delay"], tol=st["tol"],
                              **({"controller_gain": st["controller_gain"]} if "controller_gain" in st else {}))
            except Exception as e:  # noqa: BLE001 - recorded per cell, see docstring
                raised += 1
                c = {"verdict": "unresolved", "status": CELL_RAISED,
                     "message": f"cell function raised {type(e).__name__}: {e}"}
            for k in ("max_real", "max_imag", "separation_max_real"):
                res[k][j] = c.get(k, math.nan)
            res["verdict"][j] = codes[c["verdict"]]
            res["status"][j] = c["status"]
            res["message"][j] = messages.setdefault(str(c["message"]), len(messages))
        res.update(messages=list(messages), raised=raised)
        return run.stamp(res)


def _status_of(cell_status: np.ndarray, raised: int) -> tuple[int, str]:
    """The chart's ``status`` and ``message`` from its cells (see :class:`ObserverChartResult`)."""
    size = cell_status.size
    failed, uncertified = int(np.sum(cell_status < 0)), int(np.sum(cell_status > 0))
    if raised:
        return -1, f"{raised} of {size} cells raised in the cell function (not checkpointed)"
    if failed or uncertified:
        return 1, f"{size} cells; {failed} failed, {uncertified} uncertified"
    return 0, f"{size} cells, all certified"


@dataclass(frozen=True)
class ObserverChartResult(BatchResult):
    """The observer-based loop's chart: per-cell rightmost eigenvalue over (y, v_x).

    Arrays have shape ``(y.size, vx.size)``.

    Attributes
    ----------
    vx : ndarray
        Speeds [m/s].
    y : ndarray
        Observer pole scale ρ [1/s] (``kind="poles"``) or log10 of the noise ratio q/n (``"kalman"``).
    kind : {"poles", "kalman"}
    outputs : tuple of str
        The measured outputs (the kind's default filled in).
    controller_poles : tuple of float
        Reduced closed-loop poles of the gain designed at each speed [1/s].
    delay : float
        Input delay δ_U [s].
    tol : float
        Marginal band on max Re λ [1/s].
    max_real, max_imag, separation_max_real : ndarray
        Rightmost eigenvalue of the full loop and the separation prediction's max Re λ [1/s].
    verdict : ndarray of int8
        Codes of :data:`~singletrack.spectra.verdicts.VERDICTS`.
    cell_status : ndarray of int
        0 certified, > 0 uncertified, < 0 failed (:data:`~singletrack.charts.tasks.CELL_RAISED`: raised).
    cell_message : ndarray of str
    chart_key : str
        Hash of the chunks' keys.
    cells_raised : int
        Cells whose function raised.
    status : int
        0 every cell certified; 1 some failed or uncertified; −1 some cell function raised.
    message : str
    chunks_total, chunks_computed, chunks_resumed, computed_chunks, execution, wall_time, extra
        How the chart ran (:class:`~singletrack.batch.BatchResult`).
    """

    vx: np.ndarray
    y: np.ndarray
    kind: str
    outputs: tuple
    controller_poles: tuple
    delay: float
    tol: float
    max_real: np.ndarray
    max_imag: np.ndarray
    separation_max_real: np.ndarray
    verdict: np.ndarray
    cell_status: np.ndarray
    cell_message: np.ndarray
    chart_key: str
    cells_raised: int = 0

    def to_dict(self, nonfinite: str = "null") -> dict:
        """JSON summary: settings, provenance, cell counts and the arrays as nested lists."""
        st = self.cell_status
        return to_jsonable({
            "status": self.status, "success": self.success, "message": self.message, "kind": self.kind,
            "outputs": list(self.outputs), "controller_poles": list(self.controller_poles), "delay": self.delay,
            "tol": self.tol, "chart_key": self.chart_key, "execution": self.execution,
            "chunks_total": self.chunks_total, "chunks_computed": self.chunks_computed,
            "chunks_resumed": self.chunks_resumed, "cells": int(st.size), "cells_failed": int((st < 0).sum()),
            "cells_uncertified": int((st > 0).sum()), "cells_raised": self.cells_raised,
            "unstable": int((self.max_real > 0).sum()), "wall_time": self.wall_time, "vx": self.vx, "y": self.y,
            "max_real": self.max_real, "separation_max_real": self.separation_max_real}, nonfinite)

    def to_xarray(self):
        """The dataset (``chart.nc``): ``max_real``, ``max_imag``, ``separation_max_real`` [1/s],
        ``verdict`` (int8 codes), ``status`` and ``message`` on (y, vx); the settings and the
        provenance as attributes."""
        import xarray as xr

        dims = ("y", "vx")
        ds = xr.Dataset(
            {"max_real": (dims, self.max_real, {"units": "1/s"}),
             "max_imag": (dims, self.max_imag, {"units": "1/s"}),
             "separation_max_real": (dims, self.separation_max_real, {"units": "1/s"}),
             "verdict": (dims, self.verdict, {"codes": ", ".join(f"{k}={v}" for v, k in enumerate(VERDICTS))}),
             "status": (dims, self.cell_status), "message": (dims, self.cell_message.astype(str))},
            coords={"vx": ("vx", self.vx, {"units": "m/s"}), "y": ("y", self.y, {"long_name": _Y_AXES[self.kind][1]})},
            attrs={"kind": self.kind, "controller_poles": list(self.controller_poles), "delay": self.delay,
                   "tol": self.tol, "outputs": ", ".join(self.outputs),
                   "reduced_verdict_note": "the separation prediction is stable for every cell (both designs are)",
                   "chart_key": self.chart_key, **self.provenance_attrs(), "cells_raised": self.cells_raised,
                   "wall_time_s": self.wall_time},
        )
        return ds

    @classmethod
    def from_xarray(cls, ds) -> ObserverChartResult:
        """The chart of a dataset written by :meth:`save`."""
        a = ds.attrs
        dims = ("y", "vx")

        def arr(name):
            return np.asarray(ds[name].transpose(*dims).values)

        st = arr("status")
        raised = int(a.get("cells_raised", 0))
        status, message = _status_of(st, raised)
        return cls(vx=np.asarray(ds["vx"].values), y=np.asarray(ds["y"].values), kind=str(a["kind"]),
                   outputs=tuple(o.strip() for o in str(a["outputs"]).split(",") if o.strip()),
                   controller_poles=tuple(float(p) for p in np.atleast_1d(a["controller_poles"])),
                   delay=float(a["delay"]), tol=float(a.get("tol", 1e-6)), max_real=arr("max_real"),
                   max_imag=arr("max_imag"), separation_max_real=arr("separation_max_real"), verdict=arr("verdict"),
                   cell_status=st, cell_message=arr("message").astype(object), chart_key=str(a["chart_key"]),
                   cells_raised=raised, status=int(a.get(ATTR_STATUS, status)),
                   message=str(a.get(ATTR_MESSAGE, message)),
                   **{"wall_time": float(a.get("wall_time_s", 0.0)), **cls.provenance_from(a)})


def observer_chart(params, vx, y, *, kind: str = "poles", outputs=None, controller_poles=(-10.0, -15.0),
                   delay: float = 0.0, tol: float = 1e-6, execution: ExecutionOptions | None = None,
                   cell: Callable = observer_cell, controller_gain=None, **deprecated) -> ObserverChartResult:
    """Max Re λ of the full observer-based loop over (v_x, y) (module docstring).

    Parameters
    ----------
    params : Params or Config
        Base parameters (v_x is replaced per column).
    vx : sequence of float
        Speeds [m/s].
    y : sequence of float
        Observer pole scale ρ [1/s] (``kind="poles"``) or log10 of the noise ratio q/n (``"kalman"``).
    kind, outputs, controller_poles, delay, tol, controller_gain
        The cell's design (:func:`observer_cell`): a ``controller_gain`` F (2×2) is used at every
        speed instead of the gain placing ``controller_poles``.
    execution : ExecutionOptions, optional
        Where and how the chunks run (:class:`singletrack.batch.ExecutionOptions`; ``out/chart.nc``,
        ``out/chart.log``, ``out/checkpoints``). ``chunk`` defaults to 8 cells (one spectrum each:
        ~0.05 s at highway speed, ~1 s at 1 m/s), ``progress`` to False.
    cell : callable
        ``cell(params, y_value, *, kind, outputs, controller_poles, delay, tol) -> dict`` with
        the keys of :func:`observer_cell` (default that function; importable by the workers).
    **deprecated
        ``out``, ``checkpoint_dir``, ``scheduler``, ``scheduler_file``, ``workers``, ``chunk``,
        ``resume``, ``progress``, ``retries``, ``connect_timeout``, ``auto_parallel_s``: the fields
        of ``execution``, deprecated (a :class:`DeprecationWarning`; they go away in the next release).

    Returns
    -------
    ObserverChartResult
        Its :meth:`~ObserverChartResult.to_xarray` is the dataset this function returned before.

    Raises
    ------
    ConfigError
        Bad axes, designs or execution options. :class:`~singletrack.batch.BatchError`: an
        unreachable scheduler, or a chunk that failed on every retry.
    """
    opts = execution_options(execution, deprecated, "observer_chart").with_defaults(chunk=8, progress=False)
    if kind not in _KINDS:
        raise ConfigError("kind", kind, "one of " + ", ".join(repr(k) for k in _KINDS))
    vx = np.asarray([check_key(v, "vehicle.vx", f"vx[{i}]") for i, v in enumerate(vx)], dtype=float)
    y = np.asarray(y, dtype=float)
    if y.ndim != 1 or y.size == 0 or not np.all(np.isfinite(y)) or (kind == "poles" and np.any(y <= 0)):
        raise ConfigError("y", y.tolist(), "finite values (pole scales ρ > 0 [1/s] for kind 'poles')")
    check_poles(list(controller_poles), "controller_poles")
    delay = check_delay(delay)
    if isinstance(params, Config):
        resolved = {k: v for k, v in params.resolved.items() if k != "chart"}
        params = params.params
    else:
        resolved = params_to_dict(params)
    settings = {"kind": kind, "outputs": None if outputs is None else [str(o) for o in outputs],
                "controller_poles": [float(p) for p in controller_poles], "delay": float(delay), "tol": float(tol)}
    if controller_gain is not None:  # only then: the checkpoint keys of the pole-placed charts stay as they were
        settings["controller_gain"] = check_gain(controller_gain, "controller_gain", chi=params.vehicle.chi).tolist()
    spec = ObserverChartSpec(params=params, resolved=resolved, x=_Values("vx", vx), y=_Values(_Y_AXES[kind][0], y),
                             settings=settings, cell=cell)
    t_start = time.perf_counter()
    chunks = plan_chunks(spec, opts.chunk)
    key = job_key([c.key for c in chunks])
    ckdir = opts.checkpoint_folder
    for folder in (opts.out, ckdir):
        if folder is not None:
            folder.mkdir(parents=True, exist_ok=True)
    cells = Collector(spec.size, CHUNK_FIELDS, checkpoint_dir=ckdir, log=BatchLog(opts.file("chart.log"), LOGGER))
    cells.log(f"observer chart {key}: {y.size} × {vx.size} cells in {len(chunks)} chunks, "
              f"settings {json.dumps(settings)}")
    todo = cells.read_back(chunks, opts.resume)
    cells.bar = bar = progress_bar("observer chart", opts.progress, spec.size,
                                   spec.size - sum(c.size for c in todo))
    try:
        with Engine(opts) as engine:
            cells.compute(engine, spec, todo, compute_observer_chunk)
    finally:
        bar.close()
    cells.log(f"observer chart {key}: {len(cells.computed)} chunks computed, {cells.resumed} resumed")
    shape = spec.shape
    st = cells.arrays["status"].reshape(shape)
    status, message = _status_of(st, cells.raised)
    res = ObserverChartResult(
        vx=vx, y=y, kind=kind, outputs=tuple(outputs or (["r"] if kind == "poles" else ["r", "ay"])),
        controller_poles=tuple(float(p) for p in controller_poles), delay=float(delay), tol=float(tol),
        max_real=cells.arrays["max_real"].reshape(shape), max_imag=cells.arrays["max_imag"].reshape(shape),
        separation_max_real=cells.arrays["separation_max_real"].reshape(shape),
        verdict=cells.arrays["verdict"].reshape(shape), cell_status=st,
        cell_message=cells.messages.reshape(shape), chart_key=key, cells_raised=cells.raised, status=status,
        message=message, chunks_total=cells.total, chunks_computed=len(cells.computed),
        chunks_resumed=cells.resumed, computed_chunks=tuple(sorted(cells.computed)), execution=cells.execution,
        wall_time=time.perf_counter() - t_start)
    if opts.out is not None:
        res.save(opts.out / "chart.nc")
    return dataclasses.replace(res, extra={"timing": dict(cells.timing)})
