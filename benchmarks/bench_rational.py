"""Certified rational models: ``python -m benchmarks rational [--quick]`` (``docs/rational.md``).

Rows (the paper's car, ω_max = 300 rad/s, tol = 1e-4, outputs β, r, a_y from δ1):

* ``open 50 m/s``, ``open 20 m/s a_y=4`` (α* ≠ 0), ``open 1 m/s``, and ``closed 50 m/s δ_U=0.02`` (the paper's
  gain): :func:`singletrack.rational_model` by vector fitting: the order, the certified bound, the
  largest relative error sampled independently on 10⁴ uniform frequencies of [0, ω_max], the wall time
  (median of 3 runs after one warm-up; quick: 1), and the distance of the model's poles to the exact
  roots with |λ| ≤ ω_max (largest, and for the rightmost root). Targets: order ≤ 30, bound ≤ 1e-4,
  sampled < bound, ≤ 5 s.
* ``Padé q=…``: the closed loop at δ_U = 0.02 s built from the certified open-loop plant and a Padé
  approximant of the delay (:func:`singletrack.rational.pade.pade_comparison`): the equal-order row
  and a sweep over q, with the sampled error against the exact closed loop.
* (not quick) the same four cases by ``aaa`` and ``balanced``: the method comparison of the docs.
"""

from __future__ import annotations

import time

import numpy as np

from .harness import median_time

GAIN = [[2.038, -0.458], [0.0, 0.0]]


def _cases():
    import singletrack as st

    m50, m20, m1 = (st.SingleTrack(st.paper().with_vx(v)) for v in (50.0, 20.0, 1.0))
    return [("open 50 m/s", m50, None, {}),
            ("open 20 m/s a_y=4", m20, st.equilibrium(m20, lateral_acceleration=4.0), {}),
            ("open 1 m/s", m1, None, {}),
            ("closed 50 m/s δ_U=0.02", m50, None, {"gain": GAIN, "delay": 0.02})]


def _sampled(model, eq, kw, rm):
    from singletrack.linearization import linearize
    from singletrack.response.frequency import evaluate_response

    lin = linearize(model, eq, gain=None if "gain" not in kw else np.asarray(kw["gain"]), delay=kw.get("delay", 0.0))
    w = np.linspace(0.0, rm.omega_max, 10_000)
    y = evaluate_response(lin, 1j * w)
    h = rm.evaluate(w)
    return max(float(np.max(np.abs(y[o][0] - h[c, 0]))) / rm.peaks[f"{o}/delta1"] for c, o in enumerate(rm.outputs))


def _row(label, method, model, eq, kw, repeats):
    from singletrack.rational import rational_model

    def build():
        return rational_model(model, eq, omega_max=300.0, tol=1e-4, method=method, **kw)

    if repeats > 1:
        t, _ = median_time(build, repeats=repeats, warmup=1)
        rm = build()
    else:
        t0 = time.perf_counter()
        rm = build()
        t = time.perf_counter() - t0
    roots = rm.exact_roots[np.abs(rm.exact_roots) <= rm.omega_max]
    top = float(rm.pole_distance[0]) if rm.pole_distance.size else float("nan")
    return {"case": label, "method": method, "order": rm.order, "bound": rm.error_bound,
            "sampled_1e4": _sampled(model, eq, kw, rm), "wall_s": t,
            "pole_dist_max": float(np.max(rm.pole_distance)) if rm.pole_distance.size else float("nan"),
            "rightmost_dist": top, "in_band_roots": int(roots.size),
            "rhp": f"{rm.rhp_model}/{rm.rhp_exact}", "status": rm.status}


def run(quick: bool = False) -> list[dict]:
    from singletrack.rational.pade import pade_comparison

    cases = _cases()
    rows = [_row(label, "vf", m, eq, kw, 1 if quick else 3) for label, m, eq, kw in cases]
    t0 = time.perf_counter()
    pc = pade_comparison(cases[0][1], gain=GAIN, delay=0.02, omega_max=300.0, tol=1e-4)
    wall = time.perf_counter() - t0
    blank = {"bound": float("nan"), "wall_s": float("nan"), "pole_dist_max": float("nan"),
             "rightmost_dist": float("nan"), "in_band_roots": "", "rhp": "", "status": pc.status}
    rows.append({"case": "closed 50 m/s δ_U=0.02", "method": "rational (vf)", "order": pc.orders["rational"],
                 **blank, "sampled_1e4": max(pc.errors["rational"].values()), "wall_s": wall})
    for r in pc.sweep:
        tag = " (equal order)" if r["q"] == pc.pade_order else ""
        rows.append({"case": "closed 50 m/s δ_U=0.02", "method": f"Padé q={r['q']}{tag}", "order": r["order"],
                     **blank, "sampled_1e4": r["error"]})
    if not quick:
        for method in ("aaa", "balanced"):
            rows += [_row(label, method, m, eq, kw, 1) for label, m, eq, kw in cases]
    return rows
