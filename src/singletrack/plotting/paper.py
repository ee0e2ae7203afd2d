"""Figures of the paper's reproduction that no other plotting module draws."""

from __future__ import annotations

import numpy as np

from ._style import place_legends, style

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
    ax.legend(ncol=2)
    return place_legends(fig)


def plot_spectra(d: dict):
    """Full (dots) versus reduced (crosses) spectra, 50 and 1 m/s, open and closed loop."""
    plt = style()
    c = d["cases"]
    panels = [("50_open", "50 m/s, open loop"), ("50_closed_delay", "50 m/s, paper gain, 0.02 s delay"),
              ("1_open", "1 m/s, open loop"), ("1_closed", "1 m/s, poles −5, −7.5, no delay")]
    fig, axs = plt.subplots(2, 2, figsize=(11, 8))
    for ax, (key, title) in zip(axs.ravel(), panels, strict=True):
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
        ax.legend(fontsize=9)
    return place_legends(fig)


def plot_states(d: dict, title: str):
    """Three panels like the paper: (a) β, r; (b) F_y1, F_y2; (c) δ₁, δ₂."""
    plt = style()
    t = np.asarray(d["t"])
    X, Fy, U = np.asarray(d["X"]), np.asarray(d["Fy"]), np.asarray(d["U"])
    fig, axs = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    a = axs[0]
    a.plot(t, X[:, 0], label="β [rad]")
    a.plot(t, X[:, 1], label="r [rad/s]")
    a.set_ylabel("β [rad], r [rad/s]")
    a.set_title("(a) kinematic variables")
    a.legend()
    b = axs[1]
    b.plot(t, Fy[:, 0] / 1e3, label="$F_{y1}$ (front)")
    b.plot(t, Fy[:, 1] / 1e3, label="$F_{y2}$ (rear)")
    b.set_ylabel("axle force [kN]")
    b.set_title("(b) axle forces")
    b.legend()
    c = axs[2]
    c.plot(t, np.degrees(U[:, 0]), label="δ₁ (front)")
    c.plot(t, np.degrees(U[:, 1]), "--", label="δ₂ (rear)")
    c.set_ylabel("steering [deg]")
    c.set_xlabel("time t [s]")
    c.set_title("(c) steering inputs")
    c.legend()
    fig.suptitle(title)
    return place_legends(fig)


def plot_pde(d: dict):
    """z_δ(ξ, t) of both axles: surfaces with the IC (blue) and the BC at ξ = 0 (orange), and profiles."""
    plt = style()
    import matplotlib as mpl

    tz, xi = np.asarray(d["t_z"]), np.asarray(d["xi"])
    zd = np.asarray(d["z_delta"])
    fig = plt.figure(figsize=(12, 9))
    picks = [0.0, 0.5e-3, 1e-3, 2e-3, 5e-3, 0.0199, 0.0205, 0.021, 0.022, 0.03, tz[-1]]
    idx = sorted({int(np.argmin(np.abs(tz - p))) for p in picks})
    cmap = mpl.colormaps["viridis"]
    for i, name in enumerate(("front", "rear")):
        ax = fig.add_subplot(2, 2, i + 1)
        lim = float(np.max(np.abs(zd[:, i, :]))) or 1.0
        pc = ax.pcolormesh(tz * 1e3, xi, zd[:, i, :].T, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="nearest")
        fig.colorbar(pc, ax=ax, label=r"$z_{\delta}$ [-]")
        ax.axvline(0.0, color="C0", lw=4, label="initial condition (t = 0)")
        ax.axhline(0.0, color="C1", lw=4, label="boundary ξ = 0 (z = 0)")
        ax.set_xlabel("t [ms]")
        ax.set_ylabel("ξ [-]")
        ax.set_title(f"{name} axle: $z_{{\\delta{i + 1}}}(\\xi, t)$")
        ax.legend(loc="upper right", fontsize=8)
        b = fig.add_subplot(2, 2, i + 3)
        for j in idx:
            b.plot(xi, zd[j, i, :], color=cmap(j / max(1, len(tz) - 1)), label=f"t = {tz[j] * 1e3:.1f} ms")
        b.plot(xi, zd[0, i, :], color="C0", lw=2.5)
        b.plot([0], [zd[0, i, 0]], "o", color="C1")
        b.set_xlabel("ξ [-]")
        b.set_ylabel(r"$z_{\delta}$ [-]")
        b.set_title(f"{name} axle: profiles (initial condition thick blue)")
        b.legend(fontsize=7, ncol=2)
    place_legends(fig)
    fig.suptitle("Closed loop at 50 m/s: $z_\\delta = z - \\hat z(\\xi, \\alpha(t))$; the delayed feedback "
                 "switches on at t = 20 ms; transit time L/v_x ≈ 2 ms")
    return fig


def _norm_plot(ax, runs, labels):
    for (_key, run), lab in zip(runs.items(), labels, strict=True):
        n = np.asarray(run["norm"])
        ax.semilogy(np.asarray(run["t"]), np.maximum(n, 1e-16), label=lab)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(r"$\|(X - X^*, z_\delta)\|_{\mathcal{X}}$")
    ax.legend()


def plot_ics(runs: dict):
    plt = style()
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    _norm_plot(ax, runs, [f"k = {k}" for k in runs])
    ax.set_title(r"Closed loop at 50 m/s, $X_0 = -k\,(0.03, -0.25)$")
    return place_legends(fig)


def plot_speeds(runs: dict):
    plt = style()
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    _norm_plot(ax, runs, [f"v_x = {k} m/s" for k in runs])
    ax.set_title("Closed loop, reduced poles −10, −15 at each speed")
    return place_legends(fig)


def plot_vx1(op: dict, cl: dict):
    plt = style()
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.5))
    _norm_plot(axs[0], {"open": op, "closed": cl}, ["open loop", "closed loop (poles −5, −7.5)"])
    axs[0].set_title("v_x = 1 m/s: norm")
    for run, lab, ls in ((op, "open", "-"), (cl, "closed", "--")):
        t, X = np.asarray(run["t"]), np.asarray(run["X"])
        axs[1].plot(t, X[:, 0], ls, color="C0", label=f"β, {lab} [rad]")
        axs[1].plot(t, X[:, 1], ls, color="C1", label=f"r, {lab} [rad/s]")
    axs[1].set_xlabel("time t [s]")
    axs[1].set_ylabel("β [rad], r [rad/s]")
    axs[1].set_title("v_x = 1 m/s: states")
    axs[1].legend(ncol=2, fontsize=9)
    return place_legends(fig)
