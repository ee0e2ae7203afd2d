"""Spectrum figure: full-model eigenvalues against the reduced model's (plotting only draws)."""

from __future__ import annotations

import numpy as np

from ._style import loop_text, place_legends, style

__all__ = ["plot_spectrum"]


def plot_spectrum(result, highlight: int = 6, loop: dict | None = None):
    """Eigenvalues of a :class:`~singletrack.spectra.SpectrumResult` in the complex plane.

    ``loop``: the command's loop entries (``loop_text``, as ``singletrack.cli.app.loop_report``
    gives them) for the title; default: the result's gain and delay (or its dynamic controller).

    Left: every reported eigenvalue of the full ODE-PDE (polished ones filled) and the reduced
    model's eigenvalues (τ_z → 0, ``eq:A1tilde``). Right: a zoom on the slow part of the
    spectrum, the eigenvalues within 3× the modulus of the reduced and the rightmost ones
    (at least the ``highlight`` rightmost when they are close).
    """
    plt = style()
    ev = np.asarray(result.eigenvalues)
    red = np.asarray(result.reduced_eigenvalues)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
    for k, ax in enumerate(axes):
        polished = np.asarray(result.polished, dtype=bool)
        if k == 0:
            keep = np.ones(ev.size, dtype=bool)
        else:
            r = 3.0 * max(float(np.max(np.abs(red))) if red.size else 0.0, float(np.abs(ev[0])) if ev.size else 0.0)
            keep = np.abs(ev) <= max(r, 1e-9)
            keep[:min(2, ev.size)] = True
        sel, pol = ev[keep], polished[keep]
        ax.axvline(0.0, color="0.3", lw=1)
        ax.axhline(0.0, color="0.8", lw=0.8)
        if sel.size:
            ax.plot(sel.real[pol], sel.imag[pol], "o", color="C0", ms=6, label="full ODE-PDE (polished on χ)")
            if np.any(~pol):
                ax.plot(sel.real[~pol], sel.imag[~pol], "o", mfc="none", color="C0", ms=6,
                        label="full ODE-PDE (route 1 only)")
            # conjugates of the reported upper-half eigenvalues
            up = sel.imag > 0
            ax.plot(sel.real[up], -sel.imag[up], "o", color="C0", ms=6, alpha=0.35)
        ax.plot(red.real, red.imag, "x", color="C3", ms=9, mew=2, label="reduced model (τ_z → 0)")
        ax.set_xlabel("Re λ [1/s]")
        ax.set_ylabel("Im λ [1/s]")
        if k == 1 and sel.size:
            pts = np.concatenate([sel, red])
            re_lo, re_hi = float(np.min(pts.real)), float(max(np.max(pts.real), 0.0))
            im = float(np.max(np.abs(pts.imag))) or 1.0
            pad = 0.1 * max(re_hi - re_lo, 1e-3)
            ax.set_xlim(re_lo - pad, re_hi + pad)
            ax.set_ylim(-1.15 * im, 1.15 * im)
    if loop is None:
        ctrl = (result.extra or {}).get("controller")
        loop = ({"loop": "closed", "controller": ctrl, "delay": result.delay} if ctrl else {"loop": "open"}
                if result.gain is None else {"loop": "closed", "gain": result.gain, "delay": result.delay})
    fig.suptitle(f"Spectrum at v_x = {result.vx:g} m/s ({loop_text(loop)})", fontsize=11)
    axes[0].set_title("every reported eigenvalue")
    axes[1].set_title(f"slow part: verdict {result.verdict}, max Re λ = {result.max_real:.4g} 1/s")
    axes[0].legend(fontsize=9)
    return place_legends(fig)
