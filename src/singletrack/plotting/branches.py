"""Handling diagram and bifurcation diagrams of equilibrium branches (stable solid, unstable dashed).

Plotting only draws: the numbers come from an
:class:`~singletrack.regional.continuation.EquilibriumBranches`.
"""

from __future__ import annotations

import numpy as np

from ._style import style

__all__ = ["plot_handling", "plot_bifurcation"]


def _segments(x, y, stable):
    """Runs of equal stability, each extended by one point so that the line is unbroken."""
    cuts = np.nonzero(stable[1:] != stable[:-1])[0] + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [len(x)]])
    for a, b in zip(starts, ends, strict=True):
        yield x[a:min(b + 1, len(x))], y[a:min(b + 1, len(x))], bool(stable[a])


_STABLE = {True: ("-", "#1f77b4", "stable (reduced model)"), False: ("--", "#d62728", "unstable")}


def _draw(ax, branches, fx, fy):
    """Every branch, stable solid and unstable dashed; one legend entry per kind (stable first)."""
    handles = {}
    for b in branches:
        for xs, ys, st in _segments(fx(b), fy(b), b.stable):
            ls, color, label = _STABLE[st]
            (handles[st],) = ax.plot(xs, ys, ls, color=color, lw=1.8, label=label)
    return [handles[k] for k in (True, False) if k in handles]


def _mark_folds(ax, folds, fx, fy, handles):
    """The changes of type (folds among them) as diamonds, with a legend entry."""
    if folds:
        (h,) = ax.plot([fx(f) for f in folds], [fy(f) for f in folds], "D", color="#e6b422", mec="k", ms=6,
                       linestyle="none", label="change of type")
        handles.append(h)
    if handles:
        ax.legend(handles=handles)


def _speed(branches) -> str:
    return f"$v_x$ = {branches.branches[0].vx[0]:g} m/s" if branches.branches else ""


def plot_handling(branches, title: str | None = None):
    """The handling diagram: front steering δ₁ [deg] against lateral acceleration a_y [m/s²].

    For ``delta1`` or ``lateral_acceleration`` branches (one speed); the changes of type are marked.
    """
    plt = style()
    fig, ax = plt.subplots(figsize=(7.0, 5.0))
    handles = _draw(ax, branches.branches, lambda b: b.ay, lambda b: np.degrees(b.delta1))
    ax.set_xlabel("lateral acceleration $a_y = v_x r^*$ [m/s²]")
    ax.set_ylabel("front steering angle δ₁ [deg]")
    ax.set_title(title or f"Handling diagram (understeer characteristic), {_speed(branches)}")
    ax.axhline(0, color="k", lw=0.6)
    _mark_folds(ax, branches.folds, lambda f: f["ay"], lambda f: np.degrees(f["delta1"]), handles)
    return fig


def plot_bifurcation(branches, title: str | None = None):
    """β* [deg] against δ₁ [deg] (``delta1`` branches) or v_x [m/s] (``vx`` branches)."""
    plt = style()
    fig, ax = plt.subplots(figsize=(7.0, 5.0))
    if branches.parameter == "vx":
        handles = _draw(ax, branches.branches, lambda b: b.vx, lambda b: np.degrees(b.beta))
        ax.set_xlabel("longitudinal speed $v_x$ [m/s]")
        t = f"Bifurcation diagram in the speed, δ₁ = {np.degrees(branches.branches[0].delta1[0]):.3g}°" \
            if branches.branches else "Bifurcation diagram in the speed"
    else:
        handles = _draw(ax, branches.branches, lambda b: np.degrees(b.delta1), lambda b: np.degrees(b.beta))
        ax.set_xlabel("front steering angle δ₁ [deg]")
        t = f"Bifurcation diagram in the steering, {_speed(branches)}"
    ax.set_ylabel("equilibrium sideslip β* [deg]")
    ax.set_title(title or t)
    _mark_folds(ax, branches.folds, (lambda f: f["vx"]) if branches.parameter == "vx" else
                (lambda f: np.degrees(f["delta1"])), lambda f: np.degrees(f["beta"]), handles)
    return fig
