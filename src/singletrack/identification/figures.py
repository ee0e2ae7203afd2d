"""Figures of an `IdentificationResult` (drawn from the result only).

* `plot_fit`: measured against fitted channels with the residuals, one column per
  experiment (held-out logs marked as such; a long log is drawn every k-th sample, at most
  `MAX_DRAWN` a line);
* `plot_correlation`: the correlation matrix of the estimates;
* `plot_parameters`: each parameter's value and 95 % interval against its first guess,
  relative to the fitted value.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plotting import style
from .data import CHANNEL_UNITS
from .result import IdentificationResult

__all__ = ["plot_fit", "plot_correlation", "plot_parameters", "save_figures"]

_LABEL = {"r": "yaw rate r", "ay": "lateral acc. a_y", "beta": "sideslip β"}
#: most samples drawn per line of a log (every k-th sample beyond: a panel is ~500 pixels wide)
MAX_DRAWN = 2500


def _short(key: str) -> str:
    return key.replace("tire.", "").replace("vehicle.", "")


def plot_fit(res: IdentificationResult):
    """Measured and fitted channels with residuals, a column per experiment (held-out ones included)."""
    plt = style()
    cols = [(s, q, False) for s, q in zip(res.series, res.quality)]
    cols += [(s, q, True) for s, q in zip(res.validation_series, res.validation) if s]
    chans = []
    for s, _, _ in cols:
        for k in s:
            if k.endswith("_measured") and k[:-9] not in chans:
                chans.append(k[:-9])
    nrow = 2 * len(chans)
    fig, axes = plt.subplots(nrow, len(cols), figsize=(4.6 * len(cols), 2.3 * nrow + 0.5), squeeze=False,
                             sharex="col", gridspec_kw={"height_ratios": [2.2, 1] * len(chans)}, layout="constrained")
    legend: dict = {}
    for j, (s, q, held) in enumerate(cols):
        freq = "f" in s
        x = np.asarray(s["f"] if freq else s["t"])
        name = Path(str(q.get("source", f"experiment {j + 1}"))).name
        for i, c in enumerate(chans):
            ax, axr = axes[2 * i, j], axes[2 * i + 1, j]
            if f"{c}_measured" not in s:
                ax.set_visible(False)
                axr.set_visible(False)
                continue
            y, yh = np.asarray(s[f"{c}_measured"]), np.asarray(s[f"{c}_model"])
            unit = CHANNEL_UNITS[c]
            if freq:
                ax.loglog(x, np.abs(y), "o", ms=3, color="0.35", label="measured |H|")
                ax.loglog(x, np.abs(yh), "-", color="C0", label="fitted model |H|")
                axr.semilogx(x, 100 * (np.abs(yh) / np.abs(y) - 1), "-", color="C3", lw=1,
                             label="|H| error [%]")
                axr.semilogx(x, np.degrees(np.angle(yh / y)), "--", color="C2", lw=1, label="phase error [deg]")
                ax.set_ylabel(f"|{c}/δ1| [{unit}/rad]")
                axr.set_ylabel("error [%], [deg]")
            else:
                k = max(1, -(-x.size // MAX_DRAWN))
                xd, yd, yhd = x[::k], y[::k], yh[::k]
                ax.plot(xd, yd, "-", color="0.6", lw=0.8, label="measured")
                ax.plot(xd, yhd, "-", color="C0" if not held else "C1", lw=1.3,
                        label="fitted model" if not held else "fitted model (held out)")
                axr.plot(xd, yd - yhd, "-", color="C3", lw=0.7, label="measured − model")
                ax.set_ylabel(f"{_LABEL.get(c, c)} [{unit}]")
                axr.set_ylabel(f"residual [{unit}]")
            fit = q.get(c, {}).get("fit_percent") if isinstance(q.get(c), dict) else None
            title = f"{name}{' (held out)' if held else ''}"
            if fit is not None:
                title += f"\n{c}: fit {fit:.1f} %"
            ax.set_title(title, fontsize=10)
            for a in (ax, axr):
                for h, lab in zip(*a.get_legend_handles_labels()):
                    legend.setdefault(lab, h)
        axes[-1, j].set_xlabel("frequency f [Hz]" if freq else "time t [s]")
    fig.legend(list(legend.values()), list(legend.keys()), loc="outside lower center", ncol=len(legend), fontsize=9,
               frameon=False)
    return fig


def plot_correlation(res: IdentificationResult):
    """The correlation matrix of the estimates (grey: a parameter of a degenerate set)."""
    plt = style()
    keys = list(res.identifiability.get("keys", list(res.parameters)))
    C = np.array(res.identifiability["correlation"], dtype=float)
    n = len(keys)
    fig, ax = plt.subplots(figsize=(1.0 * n + 3.0, 0.9 * n + 2.0))
    masked = np.ma.masked_invalid(C)
    cmap = plt.get_cmap("RdBu_r").copy()
    cmap.set_bad("0.8")
    im = ax.imshow(masked, cmap=cmap, vmin=-1, vmax=1)
    for i in range(n):
        for j in range(n):
            if np.isfinite(C[i, j]):
                ax.text(j, i, f"{C[i, j]:.2f}", ha="center", va="center", fontsize=9,
                        color="white" if abs(C[i, j]) > 0.6 else "black")
    ax.set_xticks(range(n), [_short(k) for k in keys], rotation=40, ha="right")
    ax.set_yticks(range(n), [_short(k) for k in keys])
    ax.grid(False)
    fig.colorbar(im, ax=ax, label="correlation [-]", shrink=0.8)
    ax.set_title("correlation of the estimates")
    return fig


def plot_parameters(res: IdentificationResult, truth: dict | None = None):
    """Each parameter relative to its fitted value: the 95 % interval, the first guess (and a truth)."""
    plt = style()
    keys = list(res.parameters)
    n = len(keys)
    fig, ax = plt.subplots(figsize=(7.5, 0.55 * n + 2.0), layout="constrained")
    for i, k in enumerate(keys):
        p = res.parameters[k]
        v = p["value"]
        rel = (lambda x: 100 * (x / v - 1)) if v != 0 and not k.startswith("bias.") else (lambda x: x)
        if p["ci95"]:
            lo, hi = p["ci95"]
            ax.plot([rel(lo), rel(hi)], [i, i], "-", color="C0", lw=3, label="95 % interval" if i == 0 else None)
        else:
            ax.text(0, i + 0.25, "not determined", ha="center", fontsize=8, color="C3")
        ax.plot(rel(v), i, "o", color="C0", label="fitted" if i == 0 else None)
        ax.plot(rel(p["initial"]), i, "s", mfc="none", color="0.3", label="first guess" if i == 0 else None)
        if truth and k in truth:
            ax.plot(rel(truth[k]), i, "x", color="C3", ms=8, label="truth" if i == 0 else None)
    ax.set_yticks(range(n), [f"{_short(k)} = {res.parameters[k]['value']:.4g}" for k in keys])
    ax.invert_yaxis()
    ax.axvline(0, color="0.5", lw=0.8)
    ax.set_xscale("symlog", linthresh=1.0, linscale=0.6)
    span = max([1.0] + [abs(x) for line in ax.get_lines() for x in line.get_xdata()])
    ticks = [t for t in (1, 3, 10, 30, 100, 300, 1000) if t <= 1.5 * span]
    ax.set_xticks([-t for t in reversed(ticks)] + [0] + ticks,
                  [f"{-t:g}" for t in reversed(ticks)] + ["0"] + [f"+{t:g}" for t in ticks])
    ax.set_xlim(-1.3 * span, 1.3 * span)
    ax.set_xlabel("relative to the fitted value [%] (symmetric log scale)"
                  + ("\nbiases: absolute, in channel units" if any(k.startswith("bias.") for k in keys) else ""))
    ax.set_title("parameters: 95 % intervals and first guesses")
    fig.legend(loc="outside lower center", ncol=4, fontsize=9, frameon=False)
    return fig


def save_figures(res: IdentificationResult, folder) -> list[Path]:
    """``fit.png``, ``correlation.png``, ``parameters.png`` in ``folder``; returns their paths."""
    plt = style()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, fn in (("fit.png", plot_fit), ("correlation.png", plot_correlation),
                     ("parameters.png", plot_parameters)):
        fig = fn(res)
        fig.savefig(folder / name, dpi=110)
        plt.close(fig)
        out.append(folder / name)
    return out
