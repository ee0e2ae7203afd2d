"""Simulation benchmark: wall time per simulated second, error vs a converged reference, speed-up vs upwind.

The case is the paper's closed loop (preset ``paper``: X0 = (0.03, −0.25), z0 = (0.027, 0.033),
F = [[2.038, −0.458], [0, 0]], δ_U = 0.02 s) on [0, 1] s. The converged reference is the
independent ``dde`` scheme (exact delay reduction, DOP853, rtol 1e-10); its difference to the
finest characteristics run is reported too. Timings are medians after a JIT warm-up, on one
core; the ratio is against the numba ``upwind`` paper scheme run in the same process. The
plain-numpy port of upwind (:mod:`benchmarks.upwind_numpy`) is timed on a short horizon and
scaled. Memory: tracemalloc peak of the default scheme for t_end = 1 s and 4 s (z decimated) —
flat in t_end means the per-step state does not grow; only the saved samples do.

Run: ``python -m benchmarks simulation [--quick]``.
"""

from __future__ import annotations

import os
import time
import tracemalloc

import numpy as np

from .harness import median_time

os.environ.setdefault("OMP_NUM_THREADS", "1")


def _err(res, ref):
    s = np.max(np.abs(ref.X), axis=0)
    return np.max(np.abs(res.X - ref.X), axis=0) / s


def run(quick: bool = False) -> list[dict]:
    from singletrack.model import SingleTrack
    from singletrack.params import paper
    from singletrack.simulation import simulate

    from .upwind_numpy import upwind_numpy

    T = 1.0
    reps = 3 if quick else 7
    rows = []
    # converged references
    fine = simulate(None, t_end=T, dt=1e-3 / 80)
    if quick:
        ref, ref_name = fine, "characteristics dt=1.25e-5"
    else:
        t0 = time.perf_counter()
        ref = simulate(None, t_end=T, scheme="dde", rtol=1e-10)
        t_dde = time.perf_counter() - t0
        ref_name = "dde rtol=1e-10"
        e = _err(fine, ref)
        rows.append({"scheme": "dde (reference)", "settings": "rtol=1e-10", "dt": "adaptive", "cells": "-",
                     "s_per_sim_s": t_dde / T, "err_beta": 0.0, "err_r": 0.0, "speedup_vs_upwind": None,
                     "note": f"fine characteristics vs dde: {e[0]:.2e}, {e[1]:.2e}"})

    # the paper's scheme, compiled
    simulate(None, t_end=0.01, scheme="upwind")
    t_up, _ = median_time(lambda: simulate(None, t_end=T, scheme="upwind"), repeats=1 if quick else 5, warmup=0)
    up = simulate(None, t_end=T, scheme="upwind")
    eu = _err(up, ref)
    cases = [("characteristics", "default (rtol=1e-5)", {}),
             ("characteristics", "rtol=1e-4", {"rtol": 1e-4}),
             ("characteristics", "dt=1/3 ms", {"dt": 1e-3 / 3}),
             ("characteristics", "dt=5e-4", {"dt": 5e-4})]
    for name, label, kw in cases:
        simulate(None, t_end=T, scheme=name, **kw)  # warm-up (JIT cache)
        tm, _ = median_time(lambda kw=kw, name=name: simulate(None, t_end=T, scheme=name, **kw), repeats=reps)
        res = simulate(None, t_end=T, scheme=name, **kw)
        e = _err(res, ref)
        rows.append({"scheme": name, "settings": label, "dt": res.grid["dt"], "cells": str(res.grid["cells"]),
                     "s_per_sim_s": tm / T, "err_beta": e[0], "err_r": e[1], "speedup_vs_upwind": t_up / tm,
                     "note": f"{res.stats['steps']} steps"})
    rows.append({"scheme": "upwind (numba)", "settings": "paper: Δξ=0.02, Δt=1e-6", "dt": 1e-6, "cells": "(50, 50)",
                 "s_per_sim_s": t_up / T, "err_beta": eu[0], "err_r": eu[1], "speedup_vs_upwind": 1.0,
                 "note": "1e6 RK4 steps"})
    # plain numpy port, short horizon, scaled
    Tn = 0.002 if quick else 0.01
    model = SingleTrack(paper())
    t0 = time.perf_counter()
    upwind_numpy(model, x0=(0.03, -0.25), z0=(0.027, 0.033), gain=[[2.038, -0.458], [0.0, 0.0]], delay=0.02,
                 t_end=Tn)
    t_np = (time.perf_counter() - t0) / Tn
    t_def = next(r["s_per_sim_s"] for r in rows if r["settings"] == "rtol=1e-4")
    rows.append({"scheme": "upwind (plain numpy)", "settings": f"timed on {Tn:g} s, scaled", "dt": 1e-6,
                 "cells": "(50, 50)", "s_per_sim_s": t_np, "err_beta": eu[0], "err_r": eu[1],
                 "speedup_vs_upwind": t_up / T / t_np,
                 "note": f"characteristics at rtol=1e-4 is {t_np / t_def:,.0f}x faster"})
    # memory flat in t_end (z decimated)
    for te, odt in ((1.0, 1e-3), (4.0, 1e-3), (4.0, 4e-3)):
        simulate(None, t_end=te, output_dt=odt)
        tracemalloc.start()
        r = simulate(None, t_end=te, output_dt=odt)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        outb = sum(a.nbytes for a in (r.t, r.X, r.U, r.Fy, r.alpha, r.norm, r.z1, r.t_z, r.z, r.z_delta))
        rows.append({"scheme": "memory (default)", "settings": f"t_end={te:g} s, output_dt={odt:g}", "dt": r.grid["dt"],
                     "cells": str(r.grid["cells"]), "s_per_sim_s": None, "err_beta": None, "err_r": None,
                     "speedup_vs_upwind": None,
                     "note": f"tracemalloc peak {peak / 2**20:.2f} MiB, of which results {outb / 2**20:.2f} MiB "
                             f"({r.t.size} samples, {r.t_z.size} profiles); working {(peak - outb) / 2**20:.2f} MiB"})
    for r in rows:
        r["reference"] = ref_name
    return rows
