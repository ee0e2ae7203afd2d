"""β–r phase portrait figure: trajectories of both models, equilibria by type, separatrices.

Plotting only draws: every number comes from a
:class:`~singletrack.regional.portrait.PhasePortrait` (or its ``to_dict``).
"""

from __future__ import annotations

import numpy as np

from ._style import loop_text, place_legends, style

__all__ = ["plot_phase", "EQ_MARKERS"]

#: marker, face colour and label per equilibrium type
EQ_MARKERS = {
    "stable node": ("o", "#2ca02c", "stable node"),
    "stable focus": ("o", "#2ca02c", "stable focus"),
    "saddle": ("X", "#d62728", "saddle"),
    "unstable node": ("o", "white", "unstable node"),
    "unstable focus": ("o", "white", "unstable focus"),
    "non-hyperbolic": ("D", "#e6b422", "non-hyperbolic (fold)"),
}


def _deg(v):
    return np.degrees(np.asarray(v, dtype=float))


def draw_equilibria(ax, equilibria, degrees=True):
    """Mark equilibria by type; returns the legend handles."""
    f = _deg if degrees else np.asarray
    seen = {}
    for e in equilibria:
        m, c, lab = EQ_MARKERS.get(e["type"], ("s", "grey", e["type"]))
        h = ax.plot(f(e["beta"]), f(e["r"]), m, ms=9, mfc=c, mec="black", mew=1.2, zorder=6,
                    label=lab if lab not in seen else None, linestyle="none")[0]
        seen.setdefault(lab, h)
    return list(seen.values())


def _arrow(ax, b, r, color, at: float = 0.3):
    """An arrow head along the polyline (b, r) at the fraction ``at`` of its drawn length."""
    if b.size < 3:
        return
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    u, v = (b - x0) / (x1 - x0), (r - y0) / (y1 - y0)   # axes fractions: length as seen
    seg = np.hypot(np.diff(u), np.diff(v))
    if not np.any(seg > 0):
        return
    s = np.concatenate([[0.0], np.cumsum(seg)])
    j = int(np.searchsorted(s, at * s[-1]))
    j = min(max(j, 1), b.size - 1)
    ax.annotate("", xy=(b[j], r[j]), xytext=(b[j - 1], r[j - 1]),
                arrowprops=dict(arrowstyle="-|>", color=color, lw=1.1, mutation_scale=11))


def _undecided(tr, equilibria, box) -> bool:
    """A trajectory that ran to its horizon (status 0) and ended away from every equilibrium
    (beyond 2 % of the box's size): it stopped undecided."""
    if tr.get("status", 0) != 0:
        return False
    b, r = float(np.asarray(tr["beta"])[-1]), float(np.asarray(tr["r"])[-1])
    wb, wr = np.ptp(box["beta"]), np.ptp(box["r"])
    return all(np.hypot((b - e["beta"]) / wb, (r - e["r"]) / wr) > 0.02 for e in equilibria)


def plot_phase(portrait, title: str | None = None, loop: dict | None = None):
    """The phase portrait; β and r in degrees and deg/s.

    Drawn: the reduced and full trajectories (arrows along the reduced ones), a hollow square
    where a trajectory ended undecided at its horizon and a cross where one stopped early (it left
    the bounds or failed), the saddles' stable manifolds (separatrices) and unstable manifolds,
    the equilibria by type, and the trajectories from the paper's X₀, thick. ``loop``: the
    command's loop entries (``loop_text``, ``singletrack.cli.app.loop_report``) for the title;
    default: the portrait's gain and delay.
    """
    plt = style()
    d = portrait.to_dict() if hasattr(portrait, "to_dict") else portrait
    fig, ax = plt.subplots(figsize=(9.0, 6.2))
    box = d["box"]
    ax.set_xlim(*_deg(box["beta"]))
    ax.set_ylim(*_deg(box["r"]))
    x0 = d.get("extra", {}).get("paper_x0")

    def from_x0(tr):
        return x0 is not None and np.allclose(tr.get("x0", [np.nan, np.nan]), x0, rtol=0, atol=1e-12)

    ends = {"undecided": [], "stopped": []}
    for k, tr in enumerate(d["reduced"]):
        b, r = _deg(tr["beta"]), _deg(tr["r"])
        ax.plot(b, r, "-", color="#1f77b4", lw=1.1, alpha=0.9, label="reduced model (quasi-static)" if k == 0 else None)
        _arrow(ax, b, r, "#1f77b4")
        ax.plot(b[0], r[0], ".", color="#1f77b4", ms=4)
    for k, tr in enumerate(d["full"]):
        b, r = _deg(tr["beta"]), _deg(tr["r"])
        ax.plot(b, r, "--", color="#ff7f0e", lw=1.1, label="full ODE-PDE" if k == 0 else None)
    for tr in [*d["reduced"], *d["full"]]:
        end = (float(_deg(tr["beta"])[-1]), float(_deg(tr["r"])[-1]))
        if tr.get("status", 0) < 0:
            ends["stopped"].append(end)
        elif _undecided(tr, d["equilibria"], box):
            ends["undecided"].append(end)
    for key, (mk, lab) in (("undecided", ("s", "end of a trajectory undecided at its horizon")),
                           ("stopped", ("X", "trajectory stopped early (left the bounds or failed)"))):
        if ends[key]:
            e = np.array(ends[key])
            ax.plot(e[:, 0], e[:, 1], mk, ms=7, mfc="none", mec="#444444", mew=1.4, linestyle="none", zorder=6,
                    label=lab)
    for k, tr in enumerate(t for t in [*d["reduced"], *d["full"]] if from_x0(t)):
        ax.plot(_deg(tr["beta"]), _deg(tr["r"]), "-", color="#9467bd", lw=2.6, zorder=5,
                label="trajectories from X₀" if k == 0 else None)
    for k, sep in enumerate(d["separatrices"]):
        ax.plot(_deg(sep["beta"]), _deg(sep["r"]), "-", color="black", lw=2.2,
                label="separatrix (stable manifold of a saddle)" if k == 0 else None, zorder=5)
    for k, um in enumerate(d.get("unstable_manifolds", [])):
        b, r = _deg(um["beta"]), _deg(um["r"])
        ax.plot(b, r, "-.", color="#8c564b", lw=1.8, label="unstable manifold of a saddle" if k == 0 else None,
                zorder=5)
        _arrow(ax, b, r, "#8c564b", at=0.5)
    draw_equilibria(ax, d["equilibria"])
    if x0 is not None:
        ax.plot(*_deg(x0), "*", ms=14, mfc="#9467bd", mec="black", zorder=7, linestyle="none",
                label=f"paper's X₀ = ({x0[0]:g}, {x0[1]:g})")
    ax.set_xlim(*_deg(box["beta"]))
    ax.set_ylim(*_deg(box["r"]))
    ax.set_xlabel("sideslip angle β [deg]")
    ax.set_ylabel("yaw rate r [deg/s]")
    given_loop = loop
    loop = d["loop"]
    if title is None:
        if given_loop is not None:
            what = loop_text(given_loop)
        elif loop["gain"] is None:
            what = "open loop"
        else:
            what = loop_text({"loop": "closed", "gain": loop["gain"], "delay": loop["delay"],
                              "saturation": loop["saturation"], "gain_source": loop.get("gain_source")})
        title = f"Phase portrait at v_x = {loop['vx']:g} m/s, {what}"
    ax.set_title(title, fontsize=10)
    if "delay-free" in d.get("message", ""):
        ax.text(0.01, 0.01, "separatrices and types: delay-free reduced loop", transform=ax.transAxes,
                fontsize=9, va="bottom")
    ax.legend(fontsize=8, framealpha=0.9)
    return place_legends(fig)
