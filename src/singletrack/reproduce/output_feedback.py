r"""Reproduction stage "output feedback": the paper's gain fed by observers instead of (β, r).

Two observers designed on the reduced model (:mod:`singletrack.control.observer`):

* ``r`` only, poles (−20, −25) 1/s (Ackermann, a unique gain);
* (r, a_y) Kalman with process noise (10⁻⁴ rad²/s, 10⁻² rad²/s³) and measurement noise
  (10⁻⁶ (rad/s)² s, 10⁻³ (m/s²)² s): a gyro of 1 mrad/s/√Hz and an accelerometer of
  0.03 m/s²/√Hz.

At 50 m/s with the paper's gain and 0.02 s delay, and at 1 m/s with the reduced poles −5, −7.5
and no delay (the paper's two cases): the full spectrum of the observer-based loop (both
routes) beside the separation-principle prediction, the delay margin, and a closed-loop
simulation from the paper's initial condition with the observer started at X* (it does not
know X₀) and sensor noise at 1 kHz. A coarse chart over the observer pole scale and v_x
shows where a yaw-rate observer destabilizes the full loop.
"""

from __future__ import annotations

import math

import numpy as np

from ..charts.observer import observer_chart
from ..control.distributed import distributed_estimate
from ..control.observer import design_observer
from ..control.synthesis import design
from ..model import SingleTrack
from ..plotting.observer import plot_distributed_estimate, plot_estimate, plot_observer_chart, plot_observer_spectrum
from ..reduced import reduce
from ..simulation import simulate
from ..spectra import delay_margin, spectrum

KALMAN = {"process_noise": [1e-4, 1e-2], "measurement_noise": [1e-6, 1e-3]}
R_POLES = [-20.0, -25.0]
NOISE = {"r": 1e-3 * math.sqrt(1e3), "ay": 0.03 * math.sqrt(1e3)}  # std at 1 kHz of the densities above


def _observers(m, red):

    sim = lambda outs: {"initial": "equilibrium", "noise": [NOISE[o] for o in outs], "seed": 1}  # noqa: E731
    return {"yaw-rate observer": design_observer(m, red, ["r"], poles=R_POLES, sim=sim(["r"])),
            "(r, a_y) Kalman": design_observer(m, red, ["r", "ay"], sim=sim(["r", "ay"]), **KALMAN)}


def compute(params, gain50, delay50, X0, z0, quick: bool) -> dict:
    """Spectra, margins, simulations and the chart (JSON-ready)."""

    out = {"cases": {}}
    m1 = SingleTrack(params.with_vx(1.0))
    plan = [("50", 50.0, np.asarray(gain50, dtype=float), float(delay50), 1.5),
            ("1", 1.0, design(reduce(m1), (-5.0, -7.5)).F, 0.0, 3.0)]
    for tag, vx, F, dl, t_end in plan:
        m = SingleTrack(params.with_vx(vx))
        red = reduce(m)
        sf_sp = spectrum(m, gain=F, delay=dl, count=4, throw=False)
        sf = simulate(m, t_end=t_end, gain=F, delay=dl, x0=X0, z0=z0)
        for name, ob in _observers(m, red).items():
            sp = spectrum(m, gain=F, delay=dl, observer=ob, count=8, throw=False)
            dm = delay_margin(m, gain=F, observer=ob) if sp.stable else None
            res = simulate(m, t_end=t_end, gain=F, delay=dl, x0=X0, z0=z0, observer=ob)
            e = res.X_hat - res.X
            late = res.t >= 0.5 * res.t[-1]
            if tag == "50" and name.startswith("(r"):

                dz = distributed_estimate(res, m)
                out["distributed"] = {k: dz[k].values for k in ("t_z", "error_observer", "error_quasi_static",
                                                                  "Fy", "Fy_hat")}
            out["cases"][f"{tag}|{name}"] = {
                "vx": vx, "delay": dl, "gain": F, "observer": ob.to_dict("keep"), "spectrum": sp.to_dict("keep"),
                "compensator_eigenvalues": np.linalg.eigvals(ob.A + ob.B @ F - ob.L @ ob.C),
                "sf_spectrum_max_real": sf_sp.max_real,
                "delay_margin": None if dm is None else dm.to_dict("keep"),
                "sim": {"t": res.t[::10], "beta": res.beta[::10], "r": res.r[::10],
                        "beta_hat": res.X_hat[::10, 0], "r_hat": res.X_hat[::10, 1],
                        "delta1": res.U[::10, 0], "status": res.status, "message": res.message,
                        "max_abs_error": np.abs(e).max(axis=0), "rms_error_late": np.sqrt(np.mean(e[late] ** 2, axis=0))
                        if np.any(late) else [math.nan, math.nan]},
                "sf_sim": {"t": sf.t[::10], "beta": sf.beta[::10], "r": sf.r[::10], "delta1": sf.U[::10, 0],
                           "status": sf.status},
            }
    nv, ny = (6, 4) if quick else (8, 5)
    ch = observer_chart(params, np.geomspace(1.0, 60.0, nv), np.geomspace(5.0, 200.0, ny))
    out["chart"] = {"vx": ch.vx, "y": ch.y, "max_real": ch.max_real, "status": ch.cell_status,
                    "separation_max_real": ch.separation_max_real}
    return out


def figures(d: dict, out, save) -> list:
    """Draw the stage's figures from its data; returns (stem, caption) pairs."""
    import types

    import xarray as xr


    figs = []
    for key, c in d["cases"].items():
        tag, name = key.split("|")
        if tag != "50":
            continue
        s = c["sim"]
        res = types.SimpleNamespace(t=np.asarray(s["t"]), beta=np.asarray(s["beta"]), r=np.asarray(s["r"]),
                                    X=np.column_stack([s["beta"], s["r"]]),
                                    X_hat=np.column_stack([s["beta_hat"], s["r_hat"]]),
                                    U=np.column_stack([s["delta1"], np.zeros(len(s["t"]))]),
                                    config={"observer": c["observer"], "vehicle": {"vx": c["vx"]}})
        ref = types.SimpleNamespace(t=np.asarray(c["sf_sim"]["t"]), beta=np.asarray(c["sf_sim"]["beta"]),
                                    r=np.asarray(c["sf_sim"]["r"]),
                                    U=np.column_stack([c["sf_sim"]["delta1"], np.zeros(len(c["sf_sim"]["t"]))]))
        stem = "observer_" + ("yaw_rate" if name.startswith("yaw") else "kalman")
        save(plot_estimate(res, ref, title=f"{name} at 50 m/s, paper gain, δ$_U$ = 0.02 s; observer started at X* = 0, "
                                           "sensor noise at 1 kHz"), out, stem)
        figs.append((stem, f"{name} at 50 m/s: estimate against truth, estimation error and steering, with the "
                           "state-feedback run dashed."))
    for tag in ("50", "1"):
        for key, c in d["cases"].items():
            if not key.startswith(tag + "|"):
                continue
            sp = types.SimpleNamespace(eigenvalues=np.array([complex(a, b) for a, b in c["spectrum"]["eigenvalues"]]),
                                       reduced_eigenvalues=np.array([complex(a, b) for a, b in
                                                                     c["spectrum"]["separation_prediction"]]),
                                       vx=c["vx"], delay=c["delay"], verdict=c["spectrum"]["verdict"],
                                       extra={"observer": c["observer"]})
            stem = f"observer_spectrum_{tag}_" + ("yaw_rate" if "yaw" in key else "kalman")
            save(plot_observer_spectrum(sp), out, stem)
            figs.append((stem, f"Full spectrum of the observer-based loop (dots) against the separation "
                               f"prediction (crosses), {key.split('|')[1]} at {tag} m/s."))
    if "distributed" in d:

        dd = d["distributed"]
        dz = xr.Dataset({k: (("t_z", "axle"), np.asarray(dd[k], dtype=float)) for k in dd if k != "t_z"},
                        coords={"t_z": np.asarray(dd["t_z"], dtype=float)})
        save(plot_distributed_estimate(dz, "(r, a_y) Kalman at 50 m/s: ẑ(ξ, α(X̂)) against the true bristle field"),
             out, "observer_distributed")
        figs.append(("observer_distributed", "The bristle field and the forces rebuilt from the estimate as the steady "
                                             "profile at α(X̂, U), against the true ones (dashed in (a): the steady "
                                             "profile at the true α, i.e. the tire lag alone)."))
    ch = d["chart"]
    ds = xr.Dataset({"max_real": (("y", "vx"), np.asarray(ch["max_real"], dtype=float)),
                     "status": (("y", "vx"), np.asarray(ch["status"]))},
                    coords={"vx": np.asarray(ch["vx"], dtype=float),
                            "y": ("y", np.asarray(ch["y"], dtype=float),
                                  {"long_name": "observer pole scale ρ [1/s] (poles −ρ, −1.25ρ)"})},
                    attrs={"kind": "poles", "outputs": "r", "controller_poles": [-10.0, -15.0]})
    save(plot_observer_chart(ds), out, "observer_chart")
    figs.append(("observer_chart", "Max Re λ of the full loop with a yaw-rate observer (poles −ρ, −1.25ρ) and a "
                                   "gain placing the reduced poles at −10, −15 at each speed, no delay; the "
                                   "separation prediction is stable in every cell."))
    return figs
