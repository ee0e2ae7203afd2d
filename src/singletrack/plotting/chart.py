"""Stability chart figure (the look of the paper's ``figureForcePostdocrg``).

Plotting only draws: every number comes from the chart dataset written by
:meth:`singletrack.charts.result.ChartResult.to_xarray` (``chart.nc``).
"""

from __future__ import annotations

import json

import numpy as np

from ._style import style

__all__ = ["plot_chart"]

#: (code, colour, label) of the full-model panel. Unstable is white, as in the paper.
_FULL = (
    ("stable", "#8c8c8c", "stable"),
    ("unstable", "#ffffff", "unstable"),
    ("marginal", "#e6b422", "marginal (|max Re λ| < tol)"),
    ("unresolved", "#b2182b", "unresolved"),
)
#: categories of the reduced-vs-full panel
_AGREE = (
    ("both stable", "#d0d0d0"),
    ("both unstable", "#ffffff"),
    ("full unstable, reduced stable\n(missed by the reduced model)", "#d62728"),
    ("full stable, reduced unstable\n(false alarm of the reduced model)", "#1f77b4"),
    ("marginal or unresolved", "#e6b422"),
)


def _axis_label(coord) -> str:
    units = coord.attrs.get("units", "")
    units = "-" if units in ("", "1") else units
    name = coord.attrs.get("long_name", coord.name)
    if coord.name == "vx":
        name = "longitudinal speed $v_x$"
    return f"{name} [{units}]"


def _vx_grid(ds):
    """v_x of every cell [m/s], from a coordinate or the config."""
    xd, yd = ds["max_real"].dims[1], ds["max_real"].dims[0]
    shape = ds["max_real"].shape
    if xd == "vx":
        return np.broadcast_to(ds[xd].values[None, :], shape)
    if yd == "vx":
        return np.broadcast_to(ds[yd].values[:, None], shape)
    import tomllib

    vx = tomllib.loads(ds.attrs.get("config_toml", ""))["vehicle"]["vx"]
    return np.full(shape, float(vx))


def _critical_speed_curve(ax, ds):
    """Draw the reduced model's divergence boundary v_x = v_cr; returns the artist or None."""
    if "reduced_critical_speed" not in ds:
        return None
    vcr = ds["reduced_critical_speed"].values
    if not np.any(np.isfinite(vcr)):
        return None
    yd, xd = ds["max_real"].dims
    xs, ys = ds[xd].values, ds[yd].values
    style_kw = dict(color="k", lw=2.2, ls="--")
    label = "reduced model: critical speed $v_{cr}$\n(oversteer divergence, det $\\tilde A_1$ = 0)"
    if xd == "vx" and np.allclose(vcr, vcr[:, :1], rtol=1e-9, equal_nan=True):
        v = vcr[:, 0]
        ok = np.isfinite(v) & (v >= xs[0]) & (v <= xs[-1])
        if np.any(ok):
            return ax.plot(v[ok], ys[ok], label=label, **style_kw)[0]
        return None
    if yd == "vx" and np.allclose(vcr, vcr[:1, :], rtol=1e-9, equal_nan=True):
        v = vcr[0, :]
        ok = np.isfinite(v) & (v >= ys[0]) & (v <= ys[-1])
        if np.any(ok):
            return ax.plot(xs[ok], v[ok], label=label, **style_kw)[0]
        return None
    vx = _vx_grid(ds)
    with np.errstate(invalid="ignore"):
        field = np.where(np.isfinite(vcr), vx - vcr, -np.inf)
    field = np.where(np.isfinite(field), field, -np.nanmax(np.abs(vx)) - 1.0)
    if field.max() <= 0 or field.min() >= 0:
        return None
    cs = ax.contour(xs, ys, field, levels=[0.0], colors="k", linewidths=2.2, linestyles="--")
    return ax.plot([], [], label=label, **style_kw)[0] if cs.allsegs[0] else None


def _categorical(ax, ds, codes, colours):
    from matplotlib.colors import BoundaryNorm, ListedColormap

    yd, xd = ds["max_real"].dims
    cmap = ListedColormap(colours)
    norm = BoundaryNorm(np.arange(len(colours) + 1) - 0.5, len(colours))
    ax.pcolormesh(ds[xd].values, ds[yd].values, codes, cmap=cmap, norm=norm, shading="nearest",
                  rasterized=True)
    _categorical_axes(ax, ds)


def _categorical_axes(ax, ds):
    """Labels, log scales with plain tick labels, no grid: the axes of both chart panels."""
    yd, xd = ds["max_real"].dims
    ax.set_xlabel(_axis_label(ds[xd]))
    ax.set_ylabel(_axis_label(ds[yd]))
    from matplotlib.ticker import FuncFormatter, LogLocator

    plain = FuncFormatter(lambda v, _: f"{v:g}")
    for name, scale, axis in ((xd, ax.set_xscale, ax.xaxis), (yd, ax.set_yscale, ax.yaxis)):
        if ds[name].attrs.get("spacing") == "log":
            scale("log")
            axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(plain)
            axis.set_minor_formatter(FuncFormatter(lambda v, _: ""))
    ax.grid(False)


def _neutral_line(ax, ds):
    yd, xd = ds["max_real"].dims
    if yd == "understeer_index" and ds[yd].values[0] < 1 < ds[yd].values[-1]:
        ax.axhline(1.0, color="k", lw=0.8, ls=":")
        ax.annotate("oversteer ↑\nundersteer ↓", (0.99, 1.0), xycoords=("axes fraction", "data"),
                    ha="right", va="center", fontsize=9,
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.5", alpha=0.85))
    if xd == "understeer_index" and ds[xd].values[0] < 1 < ds[xd].values[-1]:
        ax.axvline(1.0, color="k", lw=0.8, ls=":")


def _setting_text(ds) -> str:
    gain = json.loads(ds.attrs.get("gain", "null"))
    n = ds.attrs.get("n", "?")
    axes_keys = {ds.attrs.get("x_key"), ds.attrs.get("y_key")}
    if gain is None:
        loop = "open loop"
    else:
        d = "δ_U on an axis" if "controller.delay" in axes_keys else f"δ_U = {float(ds.attrs.get('delay', 0.0)):g} s"
        loop = f"closed loop, F = {gain}, {d}"
    tol = float(ds.attrs.get("tolerance", float("nan")))
    return f"{loop}, zero equilibrium; kernel n = {n}, marginal band {tol:g} 1/s"


def _max_real_panel(fig, ax, ds, full):
    """max Re λ of the full model per cell on a symmetric-log colour scale (red unstable, blue
    stable), the line max Re λ = 0, the marginal and unresolved cells marked; the legend handles."""
    from matplotlib.colors import SymLogNorm
    from matplotlib.lines import Line2D

    yd, xd = ds["max_real"].dims
    xs, ys = ds[xd].values, ds[yd].values
    mr = np.asarray(ds["max_real"].values, dtype=float)
    fin = np.isfinite(mr)
    lim = float(np.max(np.abs(mr[fin]))) if np.any(fin) else 1.0
    lim = max(lim, 1e-9)
    tol = float(ds.attrs.get("tolerance", 0.0) or 0.0)
    thresh = max(tol, 1e-3 * lim)   # three decades of log scale each side, linear within the marginal band
    pc = ax.pcolormesh(xs, ys, np.where(fin, mr, np.nan), cmap="RdBu_r", shading="nearest", rasterized=True,
                       norm=SymLogNorm(linthresh=thresh, vmin=-lim, vmax=lim))
    fig.colorbar(pc, ax=ax, label="max Re λ of the full model [1/s] (red: unstable)", pad=0.01)
    _categorical_axes(ax, ds)
    handles = []
    if np.any(fin) and np.nanmin(mr) < 0 < np.nanmax(mr) and min(mr.shape) >= 2:
        ax.contour(xs, ys, np.where(fin, mr, 0.0), levels=[0.0], colors="k", linewidths=1.5)
        handles.append(Line2D([], [], color="k", lw=1.5, label="max Re λ = 0 (stability boundary)"))
    for name, mk, col in (("marginal", "o", "#e6b422"), ("unresolved", "x", "#b2182b")):
        sel = full == name
        if np.any(sel):
            jy, jx = np.nonzero(sel)
            (h,) = ax.plot(xs[jx], ys[jy], mk, color=col, ms=5, mfc="none" if mk == "o" else col, linestyle="none",
                           label=f"{name} ({np.sum(sel)} cells)")
            handles.append(h)
    if not handles:
        state = "stable" if np.all(full == "stable") else "unstable" if np.all(full == "unstable") else None
        if state:
            handles.append(Line2D([], [], color="none", label=f"every cell {state}"))
    return handles


def plot_chart(ds):
    """Stability chart: full-model verdicts, and where the reduced model disagrees.

    Parameters
    ----------
    ds : xarray.Dataset or ChartResult
        A chart (``chart.nc`` layout, :meth:`ChartResult.to_xarray`).

    Returns
    -------
    matplotlib.figure.Figure
        Left: the full ODE-PDE's rightmost eigenvalue max Re λ per cell on a symmetric-log
        colour scale (blue stable, red unstable) with the line max Re λ = 0, as the observer
        chart draws it (the verdict shares are in the title). Right: reduced vs full verdicts, with
        the cells the reduced
        model gets wrong in colour. Both panels carry the reduced model's critical speed
        (the oversteer divergence boundary).
    """
    if not hasattr(ds, "data_vars"):
        ds = ds.to_xarray()
    plt = style()
    from matplotlib.patches import Patch

    full = ds["verdict"].values.astype(str)
    red = ds["reduced_verdict"].values.astype(str)
    total = full.size
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(14, 7.0), sharey=True)

    handles = _max_real_panel(fig, a1, ds, full)
    line = _critical_speed_curve(a1, ds)
    _neutral_line(a1, ds)
    counts = ", ".join(f"{n} {np.sum(full == n) / total:.1%}" for n, _, _ in _FULL if np.any(full == n))
    a1.set_title(f"(a) Full ODE-PDE model: rightmost eigenvalue max Re λ\n({counts})", fontsize=11)
    a1.legend(handles=handles + ([line] if line is not None else []), loc="upper center",
              bbox_to_anchor=(0.5, -0.13), ncol=2, frameon=False, fontsize=9)

    agree = np.full(full.shape, 4, dtype=int)
    fs, fu = full == "stable", full == "unstable"
    rs, ru = red == "stable", red == "unstable"
    agree[fs & rs] = 0
    agree[fu & ru] = 1
    agree[fu & rs] = 2
    agree[fs & ru] = 3
    _categorical(a2, ds, agree, [c for _, c in _AGREE])
    handles = [Patch(facecolor=c, edgecolor="k", lw=0.6, label=f"{lab} ({np.sum(agree == i) / total:.1%})")
               for i, (lab, c) in enumerate(_AGREE) if np.any(agree == i) or i in (0, 2, 3)]
    line = _critical_speed_curve(a2, ds)
    _neutral_line(a2, ds)
    a2.set_ylabel("")
    a2.set_title("(b) Reduced model (τ_z → 0) vs full model")
    a2.legend(handles=handles + ([line] if line is not None else []), loc="upper center",
              bbox_to_anchor=(0.5, -0.13), ncol=2, frameon=False, fontsize=9)
    for a in (a1, a2):
        for s in a.spines.values():
            s.set_edgecolor("k")
    status = int(ds.attrs.get("status", 0))
    note = "" if status == 0 else f" — {ds.attrs.get('message', '')}"
    fig.suptitle(f"Local stability chart ({_setting_text(ds)}){note}", fontsize=12)
    return fig
