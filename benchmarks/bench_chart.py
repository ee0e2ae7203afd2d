"""Stability-chart benchmarks: driver overhead per cell, and the whole ``singletrack chart`` command.

``python -m benchmarks chart [--quick]``. Rows:

* ``driver/serial``: :func:`stability_chart` with a trivial cell (a constant dict), serial.
  Everything but the kernel: axis values, per-cell parameters (understeer-index scaling),
  chunking, result assembly. Per-cell overhead = wall / cells.
* ``driver/local-dask``: the same on a local cluster (2 workers), cluster start included.
* ``kernel/serial``: the real :func:`singletrack.spectra.roots.chart_cell` on the chart's v_x grid
  (every v_x, 10 or 50 understeer indices), CPU time per cell (skipped while the kernel does not exist).
* ``command``: wall time of the whole ``singletrack chart --x vx:0.2:60:N --y
  understeer_index:0.4:1.6:N --out DIR`` in a fresh process (N = 200: the 40,000-cell target
  of ≤ 15 s), default execution (auto: serial first chunk, then a local cluster).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .harness import median_time


def trivial_cell(params, *, gain=None, delay=0.0, n=24, tol=1e-6):
    """A cell that costs nothing: measures the driver alone."""
    return {"max_real": -1.0, "max_imag": 0.0, "verdict": "stable", "reduced_verdict": "stable",
            "ratio_tau_z_tau_X": 0.0, "status": 0, "message": ""}


def _kernel():
    try:
        from singletrack.spectra.roots import chart_cell
    except ImportError:
        return None
    return chart_cell


def run(quick: bool = False) -> list[dict]:
    from singletrack.batch import ExecutionOptions
    from singletrack.charts import stability_chart
    from singletrack.params import paper

    SERIAL = ExecutionOptions(scheduler="serial", progress=False)

    rows = []
    n = 100 if quick else 200
    x, y = f"vx:0.2:60:{n}", f"understeer_index:0.4:1.6:{n}"
    cells = n * n

    t, _ = median_time(lambda: stability_chart(paper(), x, y, cell=trivial_cell, execution=SERIAL),
                       repeats=1 if quick else 3)
    rows.append({"case": "driver/serial", "cells": cells, "wall_s": t, "us_per_cell": 1e6 * t / cells,
                 "note": "trivial cell"})

    t0 = time.perf_counter()
    r = stability_chart(paper(), x, y, cell=trivial_cell,
                        execution=ExecutionOptions(scheduler="local", workers=2, progress=False))
    t = time.perf_counter() - t0
    rows.append({"case": "driver/local-dask(2)", "cells": cells, "wall_s": t, "us_per_cell": 1e6 * t / cells,
                 "note": r.execution})

    kernel = _kernel()
    if kernel is None:
        rows.append({"case": "kernel/serial", "cells": 0, "wall_s": float("nan"), "us_per_cell": float("nan"),
                     "note": "singletrack.spectra.roots.chart_cell missing"})
    else:
        kernel(paper())  # load the compiled kernel (numba cache) before timing
        m = 10 if quick else 50
        r = stability_chart(paper(), x, f"understeer_index:0.4:1.6:{m}", execution=SERIAL)
        t = r.extra["timing"]
        cells_k = r.max_real.size
        rows.append({"case": "kernel/serial", "cells": cells_k, "wall_s": t["run"],
                     "us_per_cell": 1e6 * t["chunk_cpu_seconds"] / cells_k,
                     "note": f"CPU per cell, v_x grid of the chart; {r.message}"})
        exe = Path(sys.executable).parent / "singletrack"
        out = Path(tempfile.mkdtemp(prefix="bench_chart_"))
        try:
            t0 = time.perf_counter()
            p = subprocess.run([str(exe), "chart", "--preset", "paper", "--x", x, "--y", y, "--out", str(out),
                                "--no-progress", "--no-resume", "--json"], capture_output=True, text=True)
            t = time.perf_counter() - t0
            if p.returncode == 0:
                d = json.loads(p.stdout)
                tm = d["timing"]
                note = (f"{d['execution']}; in stability_chart {d['wall_time']:.3g} s (cluster start "
                        f"{tm.get('cluster_start', 0):.2g} s, chunk CPU {tm['chunk_cpu_seconds']:.3g} s, "
                        f"save {tm['save']:.2g} s); load avg {os.getloadavg()[0]:.2g}")
            else:
                note = f"rc {p.returncode}: " + p.stderr.strip()[-200:]
            rows.append({"case": "command", "cells": cells, "wall_s": t, "us_per_cell": 1e6 * t / cells,
                         "note": note})
        finally:
            shutil.rmtree(out, ignore_errors=True)
    return rows
