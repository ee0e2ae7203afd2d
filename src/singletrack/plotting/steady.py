"""Steady tire curves F̂_y(α) and C̃(α) (``figure:typicalForce``)."""

from __future__ import annotations

import numpy as np

from ..steady import steady_state
from ._style import place_legends, style

__all__ = ["plot_steady"]


def plot_steady(model, alpha=None, marks=()):
    """Steady axle forces F̂_y(α) and cornering stiffnesses C̃(α) of both axles."""

    plt = style()
    alpha = np.linspace(-0.3, 0.3, 601) if alpha is None else np.asarray(alpha)
    ss = steady_state(model, alpha)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    deg = np.degrees(alpha)
    for i, (name, col) in enumerate((("front", "C0"), ("rear", "C1"))):
        a1.plot(deg, ss.Fy[:, i] / 1e3, col, label=f"{name} axle")
        a2.plot(deg, ss.C[:, i] / 1e3, col, label=f"{name} axle")
        C0 = ss.C[np.argmin(np.abs(alpha)), i]
        a1.plot(deg, C0 * alpha / 1e3, col + ":", lw=1, label=rf"{name}: $\tilde C(0)\alpha$")
    if len(marks):
        sm = steady_state(model, np.asarray(marks))
        for i, col in enumerate(("C0", "C1")):
            a1.plot(np.degrees(sm.alpha), sm.Fy[:, i] / 1e3, "o", color=col, ms=5)
    lim = 2 * max(ax.Fz * ax.mu.value(0.0, ax.vx) for ax in model.axles) / 1e3
    a1.set_ylim(-1.15 * lim, 1.15 * lim)
    a1.set_xlabel("slip angle α [deg]")
    a1.set_ylabel(r"steady axle force $\hat F_y$ [kN]")
    a1.set_title("Steady axle force")
    a1.legend()
    a2.set_xlabel("slip angle α [deg]")
    a2.set_ylabel(r"cornering stiffness $\tilde C$ [kN/rad]")
    a2.set_title("Generalized cornering stiffness")
    a2.legend()
    return place_legends(fig)
