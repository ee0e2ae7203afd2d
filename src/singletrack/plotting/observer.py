"""Figures of output-feedback runs and spectra (drawing only, no computation).

`plot_estimate` draws an observer-based run: (a) β and β̂, (b) r and r̂, (c) and (d) the
estimation errors (rad and rad/s on their own axes), (e) the steering, optionally beside a
state-feedback run.
:func:`plot_observer_spectrum` draws the full spectrum of the observer-based loop beside the
separation-principle prediction of the reduced model.
"""

from __future__ import annotations

import numpy as np

from ._style import log_ticks, place_legends, style
from .simulation import run_heading

__all__ = ["plot_estimate", "plot_observer_spectrum", "plot_observer_chart", "plot_distributed_estimate"]


def plot_estimate(result, reference=None, title: str | None = None, loop: dict | None = None):
    """Five stacked panels of an observer-based `SimulationResult`:
    (a) β and β̂ [rad], (b) r and r̂ [rad/s], (c) β̂ − β [rad], (d) r̂ − r [rad/s] (one unit per
    axis), (e) the steering [deg].

    Parameters
    ----------
    result : SimulationResult
        A run with an observer (its ``X_hat``).
    reference : SimulationResult, optional
        A state-feedback run of the same case, drawn dashed in (a), (b) and (e).
    title : str, optional
        The heading; default: the run's, with its loop and observer in words (`run_heading`).
    loop : dict, optional
        The command's loop entries (``loop_text``) for the default heading.
    """
    plt = style()
    fig, (a, b, c, c2, d) = plt.subplots(5, 1, figsize=(8.5, 12.5), sharex=True)
    t = result.t
    Xh = result.X if result.X_hat is None else result.X_hat
    a.plot(t, result.beta, color="C0", lw=1.6, label="β (true)")
    a.plot(t, Xh[:, 0], color="C1", lw=1.3, label="β̂ (estimate)")
    b.plot(t, result.r, color="C0", lw=1.6, label="r (true)")
    b.plot(t, Xh[:, 1], color="C1", lw=1.3, label="r̂ (estimate)")
    c.plot(t, Xh[:, 0] - result.beta, color="C2", lw=1.3, label="β̂ − β")
    c2.plot(t, Xh[:, 1] - result.r, color="C3", lw=1.3, label="r̂ − r")
    d.plot(t, np.degrees(result.U[:, 0]), color="C0", lw=1.6, label="front δ$_1$ (output feedback)")
    if reference is not None:
        a.plot(reference.t, reference.beta, color="k", lw=1.0, ls="--", label="β (state feedback)")
        b.plot(reference.t, reference.r, color="k", lw=1.0, ls="--", label="r (state feedback)")
        d.plot(reference.t, np.degrees(reference.U[:, 0]), color="k", lw=1.0, ls="--",
               label="front δ$_1$ (state feedback)")
    a.set_ylabel("sideslip β [rad]")
    a.set_title("(a) sideslip angle and its estimate", loc="left")
    b.set_ylabel("yaw rate r [rad/s]")
    b.set_title("(b) yaw rate and its estimate", loc="left")
    c.set_ylabel("β̂ − β [rad]")
    c.set_title("(c) estimation error of the sideslip", loc="left")
    c2.set_ylabel("r̂ − r [rad/s]")
    c2.set_title("(d) estimation error of the yaw rate", loc="left")
    d.set_ylabel("steering angle [deg]")
    d.set_xlabel("time t [s]")
    d.set_title("(e) steering", loc="left")
    for ax in (a, b, c, c2, d):
        ax.legend(loc="best")
    head = title or run_heading(result, "observer-based loop", loop)
    ok = bool(getattr(result, "success", True))   # a run's record (SimpleNamespace) may carry no status
    fig.suptitle(head, fontsize=12 if ok else 10, color="black" if ok else "C3")
    return place_legends(fig)


def plot_observer_spectrum(sp, title: str | None = None, xlim=None):
    """Rightmost eigenvalues of the full observer-based loop and the separation prediction."""
    plt = style()
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    ev = np.asarray(sp.eigenvalues)
    ax.plot(ev.real, ev.imag, "o", color="C0", ms=7, label="full ODE-PDE + observer (polished)")
    ax.plot(ev.real, -ev.imag, "o", color="C0", ms=7)
    red = np.asarray(sp.reduced_eigenvalues)
    ax.plot(red.real, red.imag, "x", color="C3", ms=10, mew=2, label="separation principle (reduced)")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("Re λ [1/s]")
    ax.set_ylabel("Im λ [rad/s]")
    # zoom on the prediction and the rightmost eigenvalues; say how many lie outside
    pts = np.concatenate([red, ev[:4]])
    if xlim is None and pts.size:
        lo, hi = float(np.min(pts.real)), float(max(np.max(pts.real), 0.0))
        pad = 0.15 * (hi - lo) + 1.0
        xlim = (lo - pad, hi + pad)
        ym = float(np.max(np.abs(pts.imag))) * 1.3 + pad
        ax.set_ylim(-ym, ym)
    if xlim is not None:
        ax.set_xlim(*xlim)
        out = int(np.sum((ev.real < xlim[0]) | (ev.real > xlim[1])))
        if out:
            ax.text(0.01, 0.01, f"{out} computed eigenvalue(s) further left not shown", transform=ax.transAxes,
                    fontsize=9, va="bottom")
    ax.legend(loc="best")
    obs = sp.extra.get("observer", {})
    ax.set_title(title or (f"v$_x$ = {sp.vx:g} m/s, δ$_U$ = {sp.delay:g} s, "
                           f"{obs.get('method', '')} on {', '.join(obs.get('outputs', []))}: {sp.verdict}"))
    return place_legends(fig)


def plot_observer_chart(ds, title: str | None = None):
    """Max Re λ of the observer-based loop over (v_x, y) (:func:`singletrack.charts.observer.observer_chart`)."""
    from matplotlib.colors import SymLogNorm

    plt = style()
    fig, ax = plt.subplots(figsize=(8.0, 5.5))
    vx, y = np.asarray(ds["vx"]), np.asarray(ds["y"])
    mr = np.asarray(ds["max_real"], dtype=float)
    lim = float(np.nanmax(np.abs(mr))) if np.any(np.isfinite(mr)) else 1.0
    pc = ax.pcolormesh(vx, y, mr, cmap="RdBu_r", shading="nearest",
                       norm=SymLogNorm(linthresh=1.0, vmin=-lim, vmax=lim))
    if np.nanmin(mr) < 0 < np.nanmax(mr):
        ax.contour(vx, y, mr, levels=[0.0], colors="k", linewidths=1.5)
    bad = np.asarray(ds["status"]) < 0
    if np.any(bad):
        yy, xx = np.nonzero(bad)
        ax.plot(vx[xx], y[yy], "kx", ms=6, label="unresolved cell")
        ax.legend(loc="best")
    fig.colorbar(pc, ax=ax, label="max Re λ of the full loop [1/s] (red: unstable)")
    ax.set_xscale("log")
    log_ticks(ax.xaxis)
    if ds.attrs.get("kind") == "poles":
        ax.set_yscale("log")
        log_ticks(ax.yaxis)
    ax.set_xlabel("longitudinal speed v$_x$ [m/s]")
    ax.set_ylabel(ds["y"].attrs.get("long_name", "y"))
    ax.set_title(title or (f"observer-based loop ({ds.attrs.get('kind')}, outputs {ds.attrs.get('outputs')}), "
                           f"controller poles {ds.attrs.get('controller_poles')}; black: max Re λ = 0"),
                 fontsize=10)
    return place_legends(fig)


def plot_distributed_estimate(ds, title: str | None = None):
    """Relative L² error of the bristle-field estimate and the force estimates over time.

    ``ds`` from :func:`singletrack.control.distributed.distributed_estimate`.
    """
    plt = style()
    fig, (a, b) = plt.subplots(2, 1, figsize=(8.5, 7.5), sharex=True)
    t = np.asarray(ds["t_z"])
    for i, (name, col) in enumerate((("front", "C0"), ("rear", "C1"))):
        a.semilogy(t, np.maximum(np.asarray(ds["error_observer"])[:, i], 1e-12), color=col, lw=1.6,
                   label=f"{name}: ẑ(ξ, α(X̂)) − z (observer)")
        a.semilogy(t, np.maximum(np.asarray(ds["error_quasi_static"])[:, i], 1e-12), color=col, lw=1.2, ls="--",
                   label=f"{name}: ẑ(ξ, α(X)) − z (true state, tire lag only)")
        b.plot(t, np.asarray(ds["Fy"])[:, i] / 1e3, color=col, lw=1.6, label=f"F$_y$ {name} (true)")
        b.plot(t, np.asarray(ds["Fy_hat"])[:, i] / 1e3, color=col, lw=1.2, ls="--",
               label=f"F̂$_y$ {name} = F̂(α(X̂))")
    a.set_ylabel("‖error‖$_{L^2(ξ)}$ / max$_t$ ‖z‖")
    a.set_title("(a) bristle field: steady profile at the estimated slip", loc="left")
    a.legend(loc="best", fontsize=8)
    b.set_ylabel("axle force [kN]")
    b.set_xlabel("time t [s]")
    b.set_title("(b) tire forces and their estimate", loc="left")
    b.legend(loc="best", fontsize=8)
    fig.suptitle(title or "distributed estimate from the observer", fontsize=12)
    return place_legends(fig)
