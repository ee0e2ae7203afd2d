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


def _mark_folds(ax, folds, fx, fy) -> list:
    """The changes of type as diamonds: filled where stability changes (a fold in δ₁ among them),
    hollow where only the type does (node ↔ focus); their legend handles."""
    out = []
    for changes, face, label in ((False, "white", "change of type, same stability"),
                                 (True, "#e6b422", "change of stability")):  # the stability changes on top
        fs = [f for f in folds if f["stability_changes"] == changes]
        if fs:
            (h,) = ax.plot([fx(f) for f in fs], [fy(f) for f in fs], "D", mfc=face, mec="k", ms=6,
                           linestyle="none", label=label, zorder=3 + changes)
            out.insert(0, h)
    return out


#: a stable part narrower than this fraction of the axes, in x or in y, gets a zoomed inset
_ZOOM_BELOW = 0.05

#: corners of the axes (fractions) where the inset can go
#: (clear of the main tick labels on the left and of the inset's title at the top)
_CORNERS = {"lower right": (0.6, 0.14), "upper left": (0.16, 0.52), "lower left": (0.16, 0.14),
            "upper right": (0.6, 0.52)}
_BOX = (0.36, 0.36)


def _diagram(ax, branches, fx, fy, gx, gy):
    """Branches and changes of type on ``ax``; a zoomed inset where the stable part is tiny; the legend
    below the axes.

    ``fx``, ``fy`` map a branch to its x and y arrays, ``gx``, ``gy`` a change of type to its point.
    """
    bs = branches.branches
    handles = _draw(ax, bs, fx, fy)
    handles += _mark_folds(ax, branches.folds, gx, gy)
    if bs:
        x = np.concatenate([fx(b) for b in bs])
        y = np.concatenate([fy(b) for b in bs])
        st = np.concatenate([b.stable for b in bs])
        if st.any() and not st.all():
            xs, ys = x[st], y[st]
            if np.ptp(xs) < _ZOOM_BELOW * np.ptp(x) or np.ptp(ys) < _ZOOM_BELOW * np.ptp(y):
                box = _window(x, y, xs)
                if box[1] - box[0] < 0.5 * np.ptp(x) or box[3] - box[2] < 0.5 * np.ptp(y):  # it enlarges
                    _inset(ax, branches, fx, fy, gx, gy, box, _emptiest(ax, x, y))
    if handles:  # below the axes: it never hides a branch or the inset
        ax.figure.legend(handles=handles, loc="outside lower center", ncols=2)


def _emptiest(ax, x, y) -> str:
    """The corner of :data:`_CORNERS` with the fewest data points."""
    ax.autoscale_view()
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    u, v = (x - x0) / (x1 - x0), (y - y0) / (y1 - y0)
    count = {k: int(np.sum((u >= a) & (u <= a + _BOX[0]) & (v >= b) & (v <= b + _BOX[1])))
             for k, (a, b) in _CORNERS.items()}
    return min(_CORNERS, key=lambda k: count[k])


def _window(x, y, xs):
    """(x0, x1, y0, y1): twice the x-range of the stable points ``xs``, and the y-range of the
    branch points inside it, padded by a tenth."""
    w = max(np.ptp(xs), 1e-12 * max(1.0, float(np.max(np.abs(x)))))
    lo, hi = xs.min() - 0.5 * w, xs.max() + 0.5 * w
    inside = (x >= lo) & (x <= hi)
    ylo, yhi = float(y[inside].min()), float(y[inside].max())
    pad = 0.1 * max(yhi - ylo, 1e-12 * max(1.0, abs(yhi)))
    return lo, hi, ylo - pad, yhi + pad


def _inset(ax, branches, fx, fy, gx, gy, box, corner):
    """An inset showing ``box`` (x0, x1, y0, y1), the lines and marks redrawn."""
    axi = ax.inset_axes([*_CORNERS[corner], *_BOX])
    _draw(axi, branches.branches, fx, fy)
    _mark_folds(axi, branches.folds, gx, gy)
    axi.set_xlim(box[0], box[1])
    axi.set_ylim(box[2], box[3])
    axi.tick_params(labelsize=8)
    axi.set_title("stable part, enlarged", fontsize=9)
    ax.indicate_inset_zoom(axi, edgecolor="0.4")


def _labels(ax, xlabel: str, ylabel: str, short: tuple[str, str]):
    """Axis labels on ``ax``, and their ``short`` forms (symbol and unit) on its enlarged inset."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    for axi in ax.child_axes:
        axi.set_xlabel(short[0], fontsize=8, labelpad=1)
        axi.set_ylabel(short[1], fontsize=8, labelpad=1)


def _speed(branches) -> str:
    return f", $v_x$ = {branches.branches[0].vx[0]:g} m/s" if branches.branches else ""


def plot_handling(branches, title: str | None = None):
    """The handling diagram: front steering δ₁ [deg] against lateral acceleration a_y [m/s²].

    For ``delta1`` or ``lateral_acceleration`` branches (one speed); the changes of type are marked,
    and a stable part too small to see gets an enlarged inset.
    """
    plt = style()
    fig, ax = plt.subplots(figsize=(7.0, 5.6))
    ax.axhline(0, color="k", lw=0.6)
    _diagram(ax, branches, lambda b: b.ay, lambda b: np.degrees(b.delta1),
             lambda f: f["ay"], lambda f: np.degrees(f["delta1"]))
    _labels(ax, "lateral acceleration $a_y = v_x r^*$ [m/s²]", "front steering angle δ₁ [deg]",
            ("$a_y$ [m/s²]", "δ₁ [deg]"))
    ax.set_title(title or f"Handling diagram (understeer characteristic){_speed(branches)}")
    return fig


def plot_bifurcation(branches, title: str | None = None):
    """β* [deg] against δ₁ [deg] (``delta1`` branches) or v_x [m/s] (``vx`` branches).

    The changes of type are marked; a stable part too small to see gets an enlarged inset.
    """
    plt = style()
    fig, ax = plt.subplots(figsize=(7.0, 5.6))
    if branches.parameter == "vx":
        _diagram(ax, branches, lambda b: b.vx, lambda b: np.degrees(b.beta),
                 lambda f: f["vx"], lambda f: np.degrees(f["beta"]))
        xl, xs = "longitudinal speed $v_x$ [m/s]", "$v_x$ [m/s]"
        t = f"Bifurcation diagram in the speed, δ₁ = {np.degrees(branches.branches[0].delta1[0]):.3g}°" \
            if branches.branches else "Bifurcation diagram in the speed"
    else:
        _diagram(ax, branches, lambda b: np.degrees(b.delta1), lambda b: np.degrees(b.beta),
                 lambda f: np.degrees(f["delta1"]), lambda f: np.degrees(f["beta"]))
        xl, xs = "front steering angle δ₁ [deg]", "δ₁ [deg]"
        t = f"Bifurcation diagram in the steering{_speed(branches)}"
    _labels(ax, xl, "equilibrium sideslip β* [deg]", (xs, "β* [deg]"))
    ax.set_title(title or t)
    return fig
