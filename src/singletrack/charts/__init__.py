r"""Stability charts over any two parameters: a cell function mapped over a grid, serially or on Dask.

A chart maps a *cell function* over a grid of two named parameters (docs/charts.md, "Stability
charts"; the paper's ``figureForcePostdocrg``). The cell function is a pure function of the
parameter object and the kernel settings,

.. code-block:: python

    cell(params, *, gain=None, delay=0.0, n=24, tol=1e-6) -> dict

returning at least ``max_real``, ``max_imag``, ``verdict``, ``reduced_verdict``,
``ratio_tau_z_tau_X``, ``status`` and ``message``. The default cell is
:func:`singletrack.spectra.roots.chart_cell` (the rightmost eigenvalue of the full linearized
ODE-PDE at the zero equilibrium); any function with that signature can be given instead.
Verdicts and their integer codes come from :mod:`singletrack.spectra.verdicts`.

The modules:

* :mod:`.axes` — :class:`Axis`, :func:`parse_axis`, :func:`chart_keys`, dimension names;
* :mod:`.setters` — how one axis value is set on the parameters, axis validation;
* :mod:`.understeer` — the rear micro-stiffness that gives an understeer index;
* :mod:`.tasks` — :class:`ChartSpec`, :func:`cell_params`, :func:`compute_chunk` (the Dask task);
* :mod:`.result` — :class:`ChartResult`, :func:`load_chart` (``chart.nc``);
* :mod:`.driver` — :func:`stability_chart`;
* :mod:`.observer` — :func:`~singletrack.charts.observer.observer_chart`, the observer-based loop's chart.

Chunks, checkpoints, resume, serial or Dask execution and the collection of the results are the
batch engine's (:mod:`singletrack.batch`); a chart takes its
:class:`~singletrack.batch.ExecutionOptions` as ``execution=``. :class:`ChartError` is
:class:`singletrack.batch.BatchError`.
"""

from __future__ import annotations

from ..spectra.verdicts import VERDICTS
from .axes import Axis, chart_keys, parse_axis
from .driver import ChartError, stability_chart
from .result import ChartResult, load_chart
from .tasks import CELL_RAISED, CELL_UNREACHABLE, ChartSpec, cell_params, compute_chunk

__all__ = ["Axis", "ChartError", "ChartResult", "ChartSpec", "VERDICTS", "CELL_RAISED", "CELL_UNREACHABLE",
           "parse_axis", "chart_keys", "stability_chart", "compute_chunk", "cell_params", "load_chart"]
