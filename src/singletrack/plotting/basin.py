"""Basin-of-attraction figure: full model, reduced model and where they disagree.

Plotting only draws: every number comes from the ``basin.nc`` dataset
(:meth:`singletrack.regional.attraction.BasinResult.to_xarray`).
"""

from __future__ import annotations

import json

import numpy as np

from ._style import loop_text, place_legends, style
from .phase import draw_equilibria

__all__ = ["plot_basin"]

_COLORS = {"converged": "#4daf4a", "diverged": "#ffffff", "undecided": "#e6b422", "failed": "#b2182b",
           "not run": "#dddddd"}
_ATTR = ["#4daf4a", "#377eb8", "#984ea3", "#a65628"]


def _rgb(codes, n_attr):
    from matplotlib.colors import to_rgb

    out = np.empty(codes.shape + (3,))
    table = {-1: _COLORS["diverged"], -2: _COLORS["undecided"], -3: _COLORS["failed"], -4: _COLORS["not run"]}
    for c in np.unique(codes):
        col = _ATTR[int(c) % len(_ATTR)] if c >= 0 else table.get(int(c), _COLORS["failed"])
        out[codes == c] = to_rgb(col)
    return out


def _hatch_inferred(ax, ds, xs, ys, dx, dy, transposed: bool):
    """Hatch the full-model cells inferred from a refinement block's corners (not simulated).

    The cells are drawn as one compound path, a rectangle per run of neighbouring inferred cells
    along the x axis: Agg fills one hatched path once, where a patch per cell (2234 of a 50 × 50
    basin) was filled cell by cell (seconds of the command's figure)."""
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    if "full_inferred" not in ds:
        return 0
    inf = np.asarray(ds["full_inferred"].values, dtype=bool)
    if not inf.any():
        return 0
    rects = []
    for jy in range(inf.shape[0]):
        row = np.concatenate(([False], inf[jy], [False]))
        edges = np.flatnonzero(row[1:] != row[:-1])
        for a, b in zip(edges[0::2], edges[1::2], strict=True):   # cells a … b−1 of this row
            x0, x1, y0, y1 = xs[a] - dx, xs[b - 1] + dx, ys[jy] - dy, ys[jy] + dy
            rects.append([(y0, x0), (y1, x0), (y1, x1), (y0, x1)] if transposed
                         else [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
    verts = np.array([p for r in rects for p in (*r, r[0])], dtype=float)
    codes = np.tile([Path.MOVETO, Path.LINETO, Path.LINETO, Path.LINETO, Path.CLOSEPOLY], len(rects))
    ax.add_patch(PathPatch(Path(verts, codes), facecolor="none", edgecolor="0.35", hatch="////", lw=0.0, zorder=2))
    return int(inf.sum())


def plot_basin(ds, title: str | None = None, ray=(0.03, -0.25)):
    """Panels: full model, reduced model (those that ran) and the disagreement map; β, r in degrees.

    Each panel's colour key sits right of it; below the panels one legend names the equilibria
    by type, the paper's X₀ and its ray k·X₀, the separatrices (the saddles' stable manifolds of
    the delay-free reduced loop, ``separatrices`` of the dataset) and the hatching of the
    full-model cells inferred from the reduced map (``full_inferred``), not simulated.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    plt = style()
    yd, xd = ds["full_verdict"].dims
    xs, ys = np.degrees(ds[xd].values), np.degrees(ds[yd].values)
    attractors = json.loads(ds.attrs.get("attractors", "[]"))
    equilibria = json.loads(ds.attrs.get("equilibria", "[]"))
    settings = json.loads(ds.attrs.get("settings", "{}"))
    panels = []
    for name, lab in (("full_verdict", "full ODE-PDE"), ("reduced_verdict", "reduced model (quasi-static)")):
        v = ds[name].values
        if np.any(v != -4):
            panels.append((v, lab))
    both = len(panels) == 2
    if both:
        panels.append((None, "disagreement"))
    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 5.4), squeeze=False)
    seps = json.loads(ds.attrs.get("separatrices", "[]"))
    common = {}
    dx = (xs[1] - xs[0]) / 2 if xs.size > 1 else 0.5
    dy = (ys[1] - ys[0]) / 2 if ys.size > 1 else 0.5
    ext = [xs[0] - dx, xs[-1] + dx, ys[0] - dy, ys[-1] + dy]
    if xd == "r":  # draw β horizontally
        ext = [ys[0] - dy, ys[-1] + dy, xs[0] - dx, xs[-1] + dx]
    for ax, (v, lab) in zip(axes[0], panels, strict=True):
        if v is None:
            dis = ds["disagreement"].values.astype(bool)
            fv, rv = ds["full_verdict"].values, ds["reduced_verdict"].values
            img = np.ones(dis.shape + (3,))
            img[dis & (fv >= 0)] = (0.12, 0.47, 0.71)     # only the full model converges
            img[dis & (rv >= 0)] = (0.84, 0.15, 0.16)     # only the reduced model converges
            img[dis & (fv < 0) & (rv < 0)] = (0.9, 0.7, 0.13)
            img[~dis & (fv >= 0)] = (0.85, 0.85, 0.85)
            handles = [Patch(fc="#d9d9d9", ec="k", label="both converge"),
                       Patch(fc="white", ec="k", label="both do not converge"),
                       Patch(fc=(0.84, 0.15, 0.16), ec="k", label="only reduced converges"),
                       Patch(fc=(0.12, 0.47, 0.71), ec="k", label="only full converges"),
                       Patch(fc=(0.9, 0.7, 0.13), ec="k", label="other difference")]
            n_dis = int(dis.sum())
            lab = f"disagreement ({n_dis} of {dis.size} cells)"
        else:
            img = _rgb(v, len(attractors))
            handles = [Patch(fc=_ATTR[j % len(_ATTR)], ec="k",
                             label=f"converged to ({np.degrees(a['x_star'][0]) + 0.0:.2g}°, "
                                   f"{np.degrees(a['x_star'][1]) + 0.0:.2g}°/s)") for j, a in enumerate(attractors)]
            handles += [Patch(fc=_COLORS[k], ec="k", label=k) for k in ("diverged", "undecided", "failed")
                        if np.any(v == {"diverged": -1, "undecided": -2, "failed": -3}[k])]
        if xd == "r":
            img = np.transpose(img, (1, 0, 2))
        ax.imshow(img, origin="lower", extent=ext, aspect="auto", interpolation="nearest")
        if v is None or lab.startswith("full"):
            n_inf = _hatch_inferred(ax, ds, xs, ys, dx, dy, xd == "r")
            if n_inf:
                common["inferred"] = Patch(fc="white", ec="0.35", hatch="////",
                                           label=f"full-model cell inferred from the reduced map, not simulated "
                                                 f"({n_inf} of {ds['full_inferred'].size})")
        for sp in seps:
            ax.plot(np.degrees(sp["beta"]), np.degrees(sp["r"]), "-", color="k", lw=1.8, zorder=4)
            common.setdefault("sep", Line2D([], [], color="k", lw=1.8,
                                            label="separatrix (stable manifold of a saddle, reduced loop)"))
        if settings.get("gain") is None:   # open loop: every equilibrium at the steering
            shown = equilibria
        else:                              # closed loop: its target (the open-loop saddles are no equilibria)
            shown = [{"beta": a["x_star"][0], "r": a["x_star"][1], "type": "stable node"} for a in attractors]
        for h in draw_equilibria(ax, [e for e in shown if ext[0] <= np.degrees(e["beta"]) <= ext[1]
                                      and ext[2] <= np.degrees(e["r"]) <= ext[3]]):
            common.setdefault("eq:" + h.get_label(), h)
        if ray is not None:
            k = np.linspace(0, 3, 200)
            rb, rr = np.degrees(k * ray[0]), np.degrees(k * ray[1])
            keep = (rb >= ext[0]) & (rb <= ext[1]) & (rr >= ext[2]) & (rr <= ext[3])
            if keep.any():
                (h,) = ax.plot(rb[keep], rr[keep], ":", color="#9467bd", lw=1.5,
                               label="ray k·X₀, 0 ≤ k ≤ 3")
                common.setdefault("ray", h)
            if ext[0] <= np.degrees(ray[0]) <= ext[1] and ext[2] <= np.degrees(ray[1]) <= ext[3]:
                (h,) = ax.plot(*np.degrees(ray), "*", ms=13, mfc="#9467bd", mec="k", linestyle="none",
                               label=f"paper's X₀ = ({ray[0]:g}, {ray[1]:g})")
                common.setdefault("x0", h)
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        ax.set_xlabel("initial sideslip β₀ [deg]")
        ax.set_ylabel("initial yaw rate r₀ [deg/s]")
        ax.set_title(lab)
        ax.grid(False)
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    if title is None:
        g = settings.get("gain")
        loop = loop_text({"loop": "open" if g is None else "closed", "gain": g, "delay": settings.get("delay", 0.0),
                          "saturation": settings.get("saturation")})
        title = (f"Basin of attraction, {loop}, z₀ {settings.get('z0', 'steady')}, "
                 f"horizon {settings.get('t_end', 0):g} s")
    fig.suptitle(title)
    if common:
        fig.legend(handles=list(common.values()), loc="outside lower center", ncols=min(3, len(common)), fontsize=8)
    return place_legends(fig)
