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
