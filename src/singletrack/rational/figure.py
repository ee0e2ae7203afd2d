"""The figure of a `singletrack.rational.build.RationalModel`: exact against rational, and the error.

It only draws what the result holds (the exact response on its plot grid, the relative error on the
certification grid, the certified bounds) and the model's own response from its A, B, C, D.
"""

from __future__ import annotations

import numpy as np

from ..response.frequency import OUTPUTS

__all__ = ["plot_rational"]

_LABELS = {"beta": "β", "r": "r", "ay": "a_y", "Fy1": "F_y1", "Fy2": "F_y2"}
_INPUT_LABELS = {"delta1": "δ1", "delta2": "δ2"}


def _envelope(omega, err, bins: int = 1500):
    """The maximum of ``err`` over log-spaced bins of ω > 0 (what the eye reads off a dense curve)."""
    keep = omega > 0
    w, e = omega[keep], err[keep]
    if w.size <= 2 * bins:
        return w, e
    edges = np.geomspace(w[0], w[-1] * (1 + 1e-12), bins + 1)
    idx = np.clip(np.searchsorted(edges, w, side="right") - 1, 0, bins - 1)
    top = np.full(bins, -np.inf)
    np.maximum.at(top, idx, e)
    mid = np.sqrt(edges[:-1] * edges[1:])
    ok = np.isfinite(top)
    return mid[ok], top[ok]


def plot_rational(model, *, figsize=None):
    """Bode magnitude and phase (exact solid, rational dashed) per output, and the relative error on a log axis.

    The error row shows |H − Ĥ|/sup|H| on the certification grid (0 < ω ≤ ω_max, solid), the
    sampled error above ω_max (dotted, not certified), the certified bound per channel (dashed
    horizontal) and the tolerance (grey).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullLocator

    outs, ins = list(model.outputs), list(model.inputs)
    ncol = len(outs)
    fig, axes = plt.subplots(3, ncol, figsize=figsize or (4.2 * ncol, 9.0), sharex=True, squeeze=False)
    w = model.plot_omega
    h = model.evaluate(w)
    colors = ["C0", "C3"]
    wmax = model.omega_max
    for c, o in enumerate(outs):
        a_mag, a_ph, a_err = axes[0, c], axes[1, c], axes[2, c]
        for j, i in enumerate(ins):
            k = j * len(outs) + c
            ex, ra = model.plot_exact[k], h[c, j]
            tag = f"{_LABELS[o]}/{_INPUT_LABELS[i]}"
            a_mag.loglog(w, np.abs(ex), color=colors[j], lw=2.0, label=f"exact {tag}")
            a_mag.loglog(w, np.abs(ra), color="k", lw=1.0, ls="--", label=f"rational {tag}" if j == 0 else None)
            a_ph.semilogx(w, np.degrees(np.unwrap(np.angle(ex))), color=colors[j], lw=2.0)
            a_ph.semilogx(w, np.degrees(np.unwrap(np.angle(ra))), color="k", lw=1.0, ls="--")
            ge_w, ge = _envelope(model.grid_omega, model.grid_error[k])
            a_err.loglog(ge_w, np.maximum(ge, 1e-17), color=colors[j], lw=0.8,
                         label=f"error {tag} (certification grid)")
            above = w >= wmax
            peak = model.peaks[f"{o}/{i}"]
            a_err.loglog(w[above], np.maximum(np.abs(ex - ra)[above] / peak, 1e-17), color=colors[j], lw=0.8,
                         ls=":", label="error above ω_max (not certified)" if j == 0 else None)
            a_err.axhline(model.channel_bounds[f"{o}/{i}"], color=colors[j], ls="--", lw=1.2,
                          label=f"certified bound {model.channel_bounds[f'{o}/{i}']:.2g}")
        a_err.axhline(model.tol, color="0.5", lw=1.0, label=f"tol {model.tol:g}")
        for ax in (a_mag, a_ph, a_err):
            ax.axvline(wmax, color="0.7", lw=0.8)
            ax.xaxis.set_minor_locator(NullLocator())
            ax.yaxis.set_minor_locator(NullLocator())
            ax.grid(True, which="major", alpha=0.3)
        a_mag.set_title(f"{_LABELS[o]}: order {model.order}")
        a_mag.set_ylabel(f"|H| [{OUTPUTS[o][0]}]")
        a_ph.set_ylabel("phase [deg]")
        a_err.set_ylabel("|H − Ĥ| / sup|H| [-]")
        a_err.set_xlabel("ω [rad/s]")
        a_mag.legend(loc="lower left", fontsize=8)
        a_err.legend(loc="upper left", fontsize=7)
        lo = min(float(np.min(model.grid_error[:, model.grid_omega > 0])) if model.grid_error.size else 1e-12, 1e-12)
        a_err.set_ylim(max(lo, 1e-14), 1e3)
    loop = "open loop" if model.gain is None else f"closed loop, δ_U = {model.delay:g} s"
    fig.suptitle(f"Certified rational model ({model.method}), v_x = {model.vx:g} m/s, {loop}: "
                 f"certified error ≤ {model.error_bound:.2g} (dashed) for ω ≤ {wmax:g} rad/s (vertical line)", fontsize=11)
    fig.tight_layout()
    return fig
