"""The Magic Formula curve of a ``.tir`` file beside the model's fitted steady force."""

from __future__ import annotations

import math

import numpy as np

from ..calibration.fitting import per_tire_force
from ._style import place_legends, style

__all__ = ["plot_tire_fit"]


def plot_tire_fit(imp, span: float = 2.0):
    """Per-tire lateral force of the Magic Formula and of the model, with the fit window shaded.

    Parameters
    ----------
    imp : TirImport
        The result of :func:`singletrack.calibration.fitting.import_tir`.
    span : float
        The slip angles drawn, ``|α| ≤ span·α_peak``.
    """

    plt = style()
    fit = imp.fit
    a_pk = fit.alpha_peak
    alpha = np.linspace(-span * a_pk, span * a_pk, 401)
    F_mf = imp.mf.force(alpha, imp.load)
    F_model = per_tire_force(imp.tire, imp.vx, alpha)
    deg = np.degrees(alpha)
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    ax.axvspan(-math.degrees(a_pk), math.degrees(a_pk), color="0.9", label=r"fit window $|\alpha| \leq \alpha_{peak}$")
    ax.plot(deg, F_mf / 1e3, "k-", lw=2, label=f"Magic Formula ({imp.format}), odd part")
    ax.plot(deg, F_model / 1e3, "C0--", lw=2, label=rf"model $\hat F_y/2$, {_law_words(fit.law)}")
    ax.plot(deg, imp.cornering_stiffness * alpha / 1e3, "C3:", lw=1, label=r"$K\alpha$ (cornering stiffness)")
    lim = 1.25 * max(float(np.max(np.abs(F_mf))), float(np.max(np.abs(F_model))))
    ax.set_ylim(-lim / 1e3, lim / 1e3)
    ax.set_xlabel("slip angle α [deg]")
    ax.set_ylabel("lateral force per tire [kN]")
    ax.set_title(f"F_z = {imp.load:.0f} N: RMS error {fit.rms_percent:.2g} %, "
                 f"peak-force error {fit.peak_error_percent:+.2g} %")
    ax.legend(fontsize=9)
    return place_legends(fig)


def _law_words(law) -> str:
    c = law.to_config()
    if isinstance(c, dict):
        return (f"Stribeck μ_c = {c['mu_c']:.3g}, μ_s = {c['mu_s']:.3g}, "
                f"v_S = {c['v_s']:.3g} m/s, δ = {c['delta']:.3g}")
    return f"μ = {c:.3g}"
