"""Figures of the paper's reproduction that no other plotting module draws."""

from __future__ import annotations

import numpy as np

from ._style import style

__all__ = ["plot_typical_force"]


def plot_typical_force(d: dict, decay: float):
    """F̂_y(α) for uniform and exponential pressure, both axles (``figure:typicalForce``)."""
    plt = style()
    al = np.asarray(d["alpha"])
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    styles = {"uniform": "-", "exponential": "--"}
    for name in ("uniform", "exponential"):
        Fy = np.asarray(d[name]["Fy"])
        C0 = np.asarray(d[name]["C0"])
        for i, (axle, col) in enumerate((("front", "C0"), ("rear", "C1"))):
            lab = f"{axle}, {name}" + (f" (λ = {decay:g})" if name == "exponential" else "")
            ax.plot(np.degrees(al), Fy[:, i] / 1e3, styles[name], color=col, label=lab)
            if name == "uniform":
                ax.plot(np.degrees(al), C0[i] * al / 1e3, ":", color=col, lw=1)
    ax.set_xlabel("slip angle α [deg]")
    ax.set_ylabel(r"steady axle force $\hat F_y$ [kN]")
    ax.set_title(r"Steady axle force; dotted: $\tilde C(0)\,\alpha$ (uniform)")
    lim = 1.15 * np.max(np.abs(np.asarray(d["uniform"]["Fy"]))) / 1e3
    ax.set_ylim(-lim, lim)
    ax.legend(ncol=2, loc="lower right")
    return fig


def plot_spectra(d: dict):
    """Full (dots) versus reduced (crosses) spectra, 50 and 1 m/s, open and closed loop."""
    plt = style()
    c = d["cases"]
    panels = [("50_open", "50 m/s, open loop"), ("50_closed_delay", "50 m/s, paper gain, 0.02 s delay"),
              ("1_open", "1 m/s, open loop"), ("1_closed", "1 m/s, poles −5, −7.5, no delay")]
    fig, axs = plt.subplots(2, 2, figsize=(11, 8))
    for ax, (key, title) in zip(axs.ravel(), panels):
        ev = np.array([complex(*e) for e in c[key]["eigenvalues"]])
        red = np.array([complex(*e) for e in c[key]["reduced_eigenvalues"]])
        if key == "50_closed_delay":
            ev0 = np.array([complex(*e) for e in c["50_closed"]["eigenvalues"]])
            ax.plot(ev0.real, ev0.imag, "s", mfc="none", color="0.5", ms=6, label="full, no delay")
        ax.plot(ev.real, ev.imag, "o", color="C0", ms=5, label="full ODE-PDE")
        ax.plot(red.real, red.imag, "x", color="C3", ms=10, mew=2, label="reduced (τ_z → 0)")
        lo = min(np.min(red.real), np.min(ev.real[:4])) * 1.3
        hi = max(0.0, np.max(ev.real)) + 0.08 * abs(lo)
        ax.set_xlim(lo, hi)
        vis = ev[(ev.real >= lo) & (ev.real <= hi)]
        top = max(1.0, np.max(np.abs(vis.imag)) if vis.size else 1.0, np.max(np.abs(red.imag)))
        ax.set_ylim(-1.15 * top, 1.15 * top)
        ax.axvline(0, color="k", lw=0.8)
        ax.set_title(title)
        ax.set_xlabel("Re λ [1/s]")
        ax.set_ylabel("Im λ [rad/s]")
        ax.legend(loc="upper left", fontsize=9)
    return fig
