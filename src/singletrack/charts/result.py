"""The chart's result: per-cell arrays, provenance, and the ``chart.nc`` dataset.

The dataset's layout (dims named after the parameters) is described in
:mod:`singletrack.charts.axes`. :class:`ChartResult` is a
:class:`~singletrack.batch.BatchResult` (the protocol's :class:`~singletrack.protocol.GriddedResult`):
``save(path)`` writes one netCDF file and ``ChartResult.load(path)`` reads it back.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from ..batch import BatchResult
from ..protocol import (
    ATTR_CONFIG,
    ATTR_MESSAGE,
    ATTR_STATUS,
    ATTR_VERSION,
    open_dataset,
    to_jsonable,
)
from ..spectra.verdicts import VERDICTS
from ..version import __version__
from .axes import Axis, parse_axis
from .tasks import CELL_RAISED, CELL_UNREACHABLE

__all__ = ["ChartResult", "load_chart"]


@dataclass(frozen=True)
class ChartResult(BatchResult):
    """A stability chart: per-cell rightmost eigenvalue, verdicts and time-scale ratio.

    Arrays have shape ``(y.n, x.n)``.

    Attributes
    ----------
    x, y : Axis
    max_real, max_imag : ndarray
        Rightmost eigenvalue of the full model [1/s].
    verdict, reduced_verdict : ndarray of str
        Full-model and reduced-model verdicts, from :data:`VERDICTS`.
    ratio_tau_z_tau_X : ndarray
        :math:`\\tau_z/\\tau_X` [-].
    critical_speed : ndarray
        Reduced model's open-loop critical speed :math:`v_{cr}` from :math:`\\tilde C(0)` [m/s]
        (inf for understeer, NaN in a closed-loop chart); the oversteer divergence boundary is
        where v_x = v_cr.
    cell_status : ndarray of int
        The cell function's status, :data:`CELL_RAISED` or :data:`CELL_UNREACHABLE`.
    cell_message : ndarray of str
    settings : dict
        Kernel settings (gain, delay, n, tol).
    kernel : str
        Dotted name of the cell function.
    config_toml : str
        The resolved config, with the chart section set to the axes used.
    chart_key : str
        Hash of the chart's identity (config, kernel, settings, axes).
    status : int
        0 every cell resolved; 1 some cells unresolved or with a kernel status < 0;
        -1 some cell function raised (see ``message``).
    message : str
    chunks_total, chunks_computed, chunks_resumed, computed_chunks, execution, wall_time
        How the chart ran (:class:`~singletrack.batch.BatchResult`); ``wall_time``: seconds
        spent in :func:`stability_chart`.
    chunk_workers : tuple of str
        ``"host:pid"`` that computed each chunk (checkpointed ones included; not in the file).
    version : str
    extra : dict
        ``timing``: seconds of ``setup``, ``cluster_start``, ``run`` (computing, cluster start
        included), ``save``, ``chunk_seconds`` and ``chunk_cpu_seconds`` (the computed chunks'
        wall and CPU times summed over workers; on a busy machine the two differ).
        A local cluster is shut down in the background after ``run``.
    """

    x: Axis
    y: Axis
    max_real: np.ndarray
    max_imag: np.ndarray
    verdict: np.ndarray
    reduced_verdict: np.ndarray
    ratio_tau_z_tau_X: np.ndarray
    critical_speed: np.ndarray
    cell_status: np.ndarray
    cell_message: np.ndarray
    settings: dict
    kernel: str
    config_toml: str
    chart_key: str
    chunk_workers: tuple = ()
    version: str = __version__

    def counts(self) -> dict:
        """Number of cells per full-model verdict, and of reduced/full disagreements."""
        c = {v: int(np.sum(self.verdict == v)) for v in VERDICTS}
        full_u = self.verdict == "unstable"
        full_s = self.verdict == "stable"
        red_u = self.reduced_verdict == "unstable"
        red_s = self.reduced_verdict == "stable"
        c["full_unstable_reduced_stable"] = int(np.sum(full_u & red_s))
        c["full_stable_reduced_unstable"] = int(np.sum(full_s & red_u))
        return c

    def to_dict(self, nonfinite: str = "null") -> dict:
        """JSON summary (no arrays), through :func:`~singletrack.protocol.to_jsonable`."""
        return to_jsonable({"status": self.status, "success": self.success, "message": self.message,
                "x": self.x.spec, "y": self.y.spec, "dims": [self.y.name, self.x.name],
                "cells": int(self.max_real.size), "counts": self.counts(), "kernel": self.kernel,
                "settings": self.settings, "chart_key": self.chart_key, "chunks_total": self.chunks_total,
                "chunks_computed": self.chunks_computed, "chunks_resumed": self.chunks_resumed,
                "execution": self.execution, "wall_time": self.wall_time, "version": self.version,
                "timing": self.extra.get("timing", {})}, nonfinite)

    def to_xarray(self):
        """Labelled dataset: dims/coords named after the parameters (``chart.nc`` layout)."""
        import xarray as xr

        dims = (self.y.name, self.x.name)

        def coord(a: Axis):
            return (a.name, a.values, {"units": a.units, "long_name": a.label, "config_key": a.key,
                                       "axis_spec": a.spec, "spacing": a.spacing})

        verdict_doc = "one of " + ", ".join(VERDICTS)
        ds = xr.Dataset(
            {
                "max_real": (dims, self.max_real, {"units": "1/s", "long_name":
                                                   "spectral abscissa max Re λ of the full linearized ODE-PDE"}),
                "max_imag": (dims, self.max_imag, {"units": "rad/s", "long_name":
                                                   "imaginary part of the rightmost eigenvalue"}),
                "verdict": (dims, self.verdict.astype(str), {"long_name": "full-model verdict",
                                                                "flag_meanings": verdict_doc}),
                "reduced_verdict": (dims, self.reduced_verdict.astype(str),
                                    {"long_name": "reduced-model verdict (eq:X_deltaRed0)",
                                     "flag_meanings": verdict_doc}),
                "ratio_tau_z_tau_X": (dims, self.ratio_tau_z_tau_X, {"units": "1", "long_name": "τ_z/τ_X"}),
                "reduced_critical_speed": (dims, self.critical_speed, {
                    "units": "m/s", "long_name": "open-loop critical speed of the reduced model from C̃(0) "
                    "(inf: understeer, no divergence; NaN: closed-loop chart, not applicable)"}),
                "status": (dims, self.cell_status, {"long_name": "cell status (< 0: failed; "
                                                    f"{CELL_RAISED}: cell raised; {CELL_UNREACHABLE}: "
                                                    "understeer index unreachable)"}),
                "message": (dims, self.cell_message.astype(str), {"long_name": "cell message"}),
            },
            coords={self.x.name: coord(self.x), self.y.name: coord(self.y)},
            attrs={
                "title": "singletrack stability chart",
                ATTR_VERSION: self.version,
                "kernel": self.kernel,
                "kernel_settings": json.dumps(to_jsonable(self.settings)),
                "n": int(self.settings["n"]),
                "tolerance": float(self.settings["tol"]),
                "delay": float(self.settings["delay"]),
                "gain": json.dumps(self.settings["gain"]),
                "x_key": self.x.key,
                "y_key": self.y.key,
                "x_axis": self.x.spec,
                "y_axis": self.y.spec,
                ATTR_CONFIG: self.config_toml,
                "chart_key": self.chart_key,
                ATTR_STATUS: int(self.status),
                ATTR_MESSAGE: self.message,
                "dim_naming": "dims are the config keys with the 'vehicle.' prefix dropped and dots replaced "
                              "by underscores; the original key is the coordinate attribute config_key",
                **self.provenance_attrs(),
            },
        )
        return ds

    @classmethod
    def from_xarray(cls, ds) -> ChartResult:
        """The chart of a dataset written by :meth:`save` (``chart_workers``, ``computed_chunks``
        and ``extra`` are not in the file)."""
        a = ds.attrs
        x, y = parse_axis(a["x_axis"], "x_axis"), parse_axis(a["y_axis"], "y_axis")
        dims = (y.name, x.name)

        def arr(name):
            return np.asarray(ds[name].transpose(*dims).values)

        settings = json.loads(a["kernel_settings"])
        if settings.get("gain") is not None:
            settings["gain"] = tuple(tuple(float(v) for v in row) for row in settings["gain"])
        return cls(x=x, y=y, max_real=arr("max_real"), max_imag=arr("max_imag"),
                   verdict=arr("verdict").astype(object), reduced_verdict=arr("reduced_verdict").astype(object),
                   ratio_tau_z_tau_X=arr("ratio_tau_z_tau_X"), critical_speed=arr("reduced_critical_speed"),
                   cell_status=arr("status"), cell_message=arr("message").astype(object), settings=settings,
                   kernel=str(a["kernel"]), config_toml=str(a[ATTR_CONFIG]), chart_key=str(a["chart_key"]),
                   status=int(a[ATTR_STATUS]), message=str(a[ATTR_MESSAGE]), version=str(a[ATTR_VERSION]),
                   **cls.provenance_from(a))


def load_chart(path):
    """Open a ``chart.nc`` written by :meth:`ChartResult.save` (an :class:`xarray.Dataset`;
    :meth:`ChartResult.load` gives the result object)."""
    return open_dataset(path)
