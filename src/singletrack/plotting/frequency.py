"""Bode figure of a :class:`~singletrack.response.frequency.FrequencyResponse` (plotting only draws)."""

from __future__ import annotations

import math

import numpy as np

from ._style import log_ticks, loop_text, place_legends, style

__all__ = ["plot_bode"]

_LABEL = {"r": ("r/δ₁", "1/s"), "ay": ("a_y/δ₁", "(m/s²)/rad"), "beta": ("β/δ₁", "rad/rad"),
          "Fy1": ("F_y1/δ₁", "N/rad"), "Fy2": ("F_y2/δ₁", "N/rad")}


def plot_bode(result, outputs=("r", "ay", "beta"), input: str = "delta1", metrics: dict | None = None,
              reduced_metrics: dict | None = None, loop: dict | None = None):
    """Gain and phase of each output, full and reduced model, one column per output.

    Parameters
    ----------
    result : FrequencyResponse
    outputs : sequence of str
        Outputs to draw, one column each (default r, a_y and β).
    input : str
        Input channel ("delta1", or "delta2" where χ = 1).
    metrics, reduced_metrics : dict, optional
        ISO 7401 metrics of the full and of the reduced model (``frequency_metrics``): each
        model's resonance of r/δ₁ and the full model's −3 dB bandwidths are marked, and the 1 Hz
        line carries the ISO 7401 phase lags at 1 Hz.
    loop : dict, optional
        The loop ([Loop.describe][singletrack.control.resolve.Loop.describe]) for the title
        (default: from the result's gain and delay).
    """
    plt = style()
    outs = [o for o in outputs if o in result.outputs]
    f = result.frequency
    # at the files' resolution: the layout place_legends measures is the one saved (save_figure)
    dpi = plt.rcParams["savefig.dpi"]
    fig, axes = plt.subplots(2, len(outs), figsize=(5.4 * len(outs), 7.0), sharex=True, squeeze=False,
                             dpi=None if dpi == "figure" else dpi)
    models = []
    for k, name in enumerate(outs):
        lab, unit = _LABEL[name]
        g_full = result.response(name, "full", input)
        g_red = result.response(name, "reduced", input)
        axg, axp = axes[0, k], axes[1, k]
        for g, style_, txt in ((g_full, "-", "full ODE-PDE (exact)"), (g_red, "--", "reduced (τ_z → 0)")):
            with np.errstate(divide="ignore"):
                (h,) = axg.loglog(f, np.abs(g), style_, lw=1.8, label=txt)
            if k == 0:
                models.append(h)
            ph = np.degrees(np.unwrap(np.angle(g)))
            # start the phase near the steady gain's (0° or 180°) branch
            ph0 = math.degrees(np.angle(result.steady_full[name][result.inputs.index(input)]))
            ph -= 360.0 * round((ph[0] - ph0) / 360.0)
            axp.semilogx(f, ph, style_, lw=1.8, color=h.get_color())
        if metrics is not None:
            bw = metrics.get(f"bandwidth_{name}")
            if bw is not None:
                axg.axvline(bw, color="0.5", ls=":", lw=1.2, label=f"−3 dB (full): {bw:.3g} Hz")
        if name == "r":
            for met, col, ls, who in ((metrics, "C3", ":", "full"), (reduced_metrics, "C1", "-.", "reduced")):
                fr = None if met is None else met.get("resonance_frequency")
                if fr is not None:
                    axg.axvline(fr, color=col, ls=ls, lw=1.3, label=f"resonance ({who}): {fr:.3g} Hz")
                elif met is not None:
                    axg.plot([], [], " ", label=f"{who}: no resonance (|r/δ₁| has no interior maximum)")
        lag = None if metrics is None else metrics.get(f"phase_lag_{name}_1hz")
        one = "1 Hz" + ("" if lag is None else f": ISO 7401 phase lag {lag:.3g}°")
        if reduced_metrics is not None and reduced_metrics.get(f"phase_lag_{name}_1hz") is not None:
            one += f"\n(reduced {reduced_metrics[f'phase_lag_{name}_1hz']:.3g}°)"
        axg.axvline(1.0, color="0.55", lw=1.0, ls="-")
        axp.axvline(1.0, color="0.55", lw=1.0, ls="-", label=one)
        axg.set_ylabel(f"|{lab}| [{unit}]")
        axp.set_ylabel(f"phase of {lab} [°]")
        axp.set_xlabel("frequency f [Hz]")
        axg.set_title(f"{lab} at v_x = {result.vx:g} m/s")
        log_ticks(axg.yaxis)
        log_ticks(axp.xaxis)
        for a in (axg, axp):
            marks = [ln for ln in a.get_lines()[2:] if not str(ln.get_label()).startswith("_")]
            if marks:
                a.legend(handles=marks, fontsize=8)
    if loop is None:
        ctrl = getattr(result, "controller", None)
        loop = ({"loop": "closed", "controller": ctrl.describe(), "delay": result.delay} if ctrl is not None
                else {"loop": "open"} if result.gain is None
                else {"loop": "closed", "gain": result.gain, "delay": result.delay})
    fig.suptitle(f"Steering frequency response ({loop_text(loop)}), {f[0]:.3g} to {f[-1]:.3g} Hz")
    fig.legend(handles=models, loc="outside lower center", ncols=2, fontsize=9)
    return place_legends(fig)
