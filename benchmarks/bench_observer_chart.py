"""Observer-chart benchmark: the compiled cell against the spectrum route, in one process.

``python -m benchmarks observer_chart [--quick]``. Rows per controller and kind. The
controllers: the gain placing poles −10, −15 at each speed, without delay; the paper preset's
``[controller]`` gain and delay (the command's default). The kinds: ``poles`` and ``kalman``.

* ``<kind>, <controller>/spectrum route``: `observer_chart` with the cell as it was before the
  compiled route (`spectrum_route_cell`: the reduced model at the equilibrium found by
  `singletrack.steady.equilibrium`, then `singletrack.spectra.spectrum` with ``observer=``, both
  routes, per cell);
* ``<kind>, <controller>/compiled route``: the default cell,
  `singletrack.charts.observer.observer_cell` (the reduced model at the exact zero equilibrium,
  det 𝓜 in numba, ``docs/observer.md``).

Grid: the command's default v_x axis (1:60:12:log) and y axis (poles: 5:200:6:log, kalman:
-2:4:7); ``--quick`` takes every third v_x and three y values. Serial, in this process, after one
warm-up cell (python-control imported, numba cache loaded). ``ms_per_cell`` is the process CPU
time per cell (serial: the chart runs in this process; the stable measure on a shared machine),
``wall_s`` the median wall time over the repeats (1 for the spectrum route, 3 for the compiled
one, 1 each with ``--quick``). The note of the compiled row says how many cells fell back to
`spectrum()`, the largest relative difference of max Re λ between the two routes on the cells
both certify, and how many verdicts differ.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from .harness import median_time

#: the command's default axes (singletrack observer-chart --vx 1:60:12:log, --y ...)
VX = np.geomspace(1.0, 60.0, 12)
Y = {"poles": np.geomspace(5.0, 200.0, 6), "kalman": np.linspace(-2.0, 4.0, 7)}


def spectrum_route_cell(params, y_value, *, kind="poles", outputs=None, controller_poles=(-10.0, -15.0),
                        delay=0.0, tol=1e-6, controller_gain=None):
    """The observer chart's cell before the compiled route: both routes of `spectrum` per cell."""
    import math

    from singletrack import SingleTrack, reduce, spectrum
    from singletrack.control.observer import design_observer
    from singletrack.control.synthesis import design

    m = SingleTrack(params)
    red = reduce(m)
    F = design(red, controller_poles).F if controller_gain is None else np.asarray(controller_gain, float)
    if kind == "poles":
        ob = design_observer(m, red, outputs or ["r"], poles=[-y_value, -1.25 * y_value])
    else:
        q = 1e-4 * 10.0 ** y_value
        outs = outputs or ["r", "ay"]
        ob = design_observer(m, red, outs, process_noise=[q, q], measurement_noise=[1e-4] * len(outs))
    sp = spectrum(m, gain=F, delay=delay, observer=ob, count=2, tol=tol, throw=False)
    return {"max_real": sp.max_real if math.isfinite(sp.max_real) else math.nan, "max_imag": sp.max_imag,
            "verdict": sp.verdict, "separation_max_real": float(np.max(sp.reduced_eigenvalues.real)),
            "status": 0 if (sp.status == 0 and sp.certified) else (sp.status if sp.status < 0 else 1),
            "message": sp.message}


def run(quick: bool = False) -> list[dict]:
    from singletrack.batch import ExecutionOptions
    from singletrack.charts.observer import observer_cell, observer_chart
    from singletrack.config import load_config
    from singletrack.params import paper

    serial = ExecutionOptions(scheduler="serial", progress=False)
    p = paper()
    sec = load_config(None, preset="paper")["controller"]
    controllers = {"poles -10,-15": {},  # the gain placed per speed, no delay
                   "preset gain, delay": {"controller_gain": sec["gain"], "delay": float(sec["delay"])}}
    vx = VX[::3] if quick else VX
    rows = []
    for label, ctl in controllers.items():
        for kind, ys in Y.items():
            y = ys[[0, len(ys) // 2, -1]] if quick else ys
            observer_cell(p.with_vx(20.0), float(y[0]), kind=kind, **ctl)  # python-control, numba cache
            spectrum_route_cell(p.with_vx(20.0), float(y[0]), kind=kind, **ctl)
            rows += _compare(p, vx, y, kind, ctl, label, serial, quick, observer_chart, observer_cell)
    return rows


def _compare(p, vx, y, kind, ctl, label, serial, quick, observer_chart, observer_cell) -> list[dict]:
    """The two rows of one grid: the spectrum route, then the compiled route with the agreement."""
    rows, results = [], {}
    for case, cell, repeats in (("spectrum route", spectrum_route_cell, 1),
                                ("compiled route", observer_cell, 1 if quick else 3)):
        runs, cpus = [], []

        def once(cell=cell, runs=runs, cpus=cpus):
            c0 = time.process_time()
            runs.append(observer_chart(p, vx, y, kind=kind, cell=cell, execution=serial, **ctl))
            cpus.append(time.process_time() - c0)

        t, _ = median_time(once, repeats=repeats, warmup=0)
        r = runs[-1]
        results[case] = r
        cells = r.max_real.size
        fallback = int(sum(str(mm).startswith("compiled route:") for mm in r.cell_message.ravel()))
        note = r.message + (f"; {fallback} fell back to spectrum()" if cell is observer_cell else "")
        rows.append({"case": f"{kind}, {label}/{case}", "cells": cells, "wall_s": t,
                     "ms_per_cell": 1e3 * statistics.median(cpus) / cells, "note": note})
    a, b = results["spectrum route"], results["compiled route"]
    ok = (a.cell_status == 0) & (b.cell_status == 0)
    rel = np.abs(a.max_real - b.max_real) / np.maximum(1.0, np.abs(a.max_real))
    rows[-1]["note"] += (f"; agree: max rel Δ max Re λ {np.max(rel[ok]):.1e} on {int(ok.sum())} cells "
                         f"certified by both, verdicts differ in {int(np.sum(a.verdict != b.verdict))}")
    return rows
