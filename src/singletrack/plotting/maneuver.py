"""Figures of the handling maneuvers (:class:`~singletrack.response.maneuvers.ManeuverResult`); they only draw."""

from __future__ import annotations

import math

import numpy as np

from ._style import log_ticks, loop_text, place_legends, style

__all__ = ["plot_step", "plot_frequency_check", "plot_sine_with_dwell_run", "plot_sine_with_dwell_summary",
           "plot_steady_circle", "sine_with_dwell_run_figures"]

_FULL = dict(color="C0", lw=1.8, label="full ODE-PDE")
_RED = dict(color="C1", lw=1.6, ls="--", label="reduced (τ_z → 0)")


def plot_step(result):
    """ISO 7401 step: δ, r, a_y and β against time, full and reduced, with t50 and the response times."""
    plt = style()
    run, red = result.runs[0], result.reduced_runs[0]
    m = result.metrics
    ratio = run.config.get("vehicle", {}).get("steering_ratio", 1.0) if isinstance(run.config, dict) else 1.0
    ay_f = -(run.Fy[:, 0] + run.Fy[:, 1]) / run.config["vehicle"]["m"]
    fig, ax = plt.subplots(2, 2, figsize=(11, 6.6), sharex=True)
    prof = result.data.get("profile")
    closed = m.get("loop") == "closed"
    if prof is not None:
        drv = np.array([prof.value(float(x))[0] for x in run.t])
        ax[0, 0].plot(run.t, np.degrees(drv) * ratio, color="k", lw=1.5, label="driver (the maneuver)")
    if closed or prof is None:
        ax[0, 0].plot(run.t, np.degrees(run.U[:, 0]) * ratio, color="0.5", lw=1.2, ls="--",
                      label="applied, with the feedback (full)")
    if closed:
        ax[0, 0].legend(fontsize=9, loc="center right")
    ax[0, 0].set_ylabel("handwheel angle δ_H [°]")
    ax[0, 0].set_title("(a) steering", loc="left", fontsize=10)
    lt = loop_text(m) if "loop" in m else ""
    fig.suptitle(f"ISO 7401 step, v_x = {m['vx']:g} m/s, rise time {m['rise_time']:g} s"
                 + (f", {lt}" if lt else ""), fontsize=11)
    for a, yf, yr, lab in ((ax[0, 1], np.degrees(run.r), np.degrees(red.r), "yaw rate r [°/s]"),
                           (ax[1, 0], ay_f, -(red.Fy[:, 0] + red.Fy[:, 1]) / run.config["vehicle"]["m"],
                            "lateral acceleration a_y [m/s²]"),
                           (ax[1, 1], np.degrees(run.beta), np.degrees(red.beta), "sideslip β [°]")):
        a.plot(run.t, yf, **_FULL)
        a.plot(red.t, yr, **_RED)
        a.set_ylabel(lab)
        t50 = m["full"]["t50"]
        if t50 is not None:
            a.axvline(t50, color="0.5", ls=":", lw=1, label=f"t₅₀ = {t50:.3g} s (half the steering)")
    for key, a in (("response_time_r", ax[0, 1]), ("response_time_ay", ax[1, 0])):
        rt = m["full"].get(key)
        if rt is not None:
            a.axvline(m["full"]["t50"] + rt, color="C3", ls=":", lw=1.2, label=f"90 % response: {rt:.3g} s")
    for a in ax.ravel()[1:]:
        a.legend(fontsize=9, loc="lower right")
    for a in ax[1]:
        a.set_xlabel("time t [s]")
    return place_legends(fig)


def plot_frequency_check(result, gain_tolerance: float = 0.01, phase_tolerance: float = 1.0):
    """ISO 7401 random/swept steer: H1 estimate against the exact response, errors and coherence.

    The errors are drawn as |error| on log axes with the tolerance as a dashed line
    (``gain_tolerance`` [-] on |H1|/|exact| − 1, ``phase_tolerance`` [°]).
    """
    plt = style()
    per = result.data["per_frequency"]
    f = per["f"]
    fig, ax = plt.subplots(2, 2, figsize=(11, 6.6), sharex=True)
    for name, c in (("r", "C0"), ("ay", "C2")):
        d = per[name]
        g0 = abs(d["exact_full"][0])
        ax[0, 0].semilogx(f, 20 * np.log10(np.abs(d["exact_full"]) / g0), "-", color=c, lw=1.8,
                          label=f"{name}: exact (full)")
        ax[0, 0].semilogx(f, 20 * np.log10(np.abs(d["exact_reduced"]) / g0), "--", color=c, lw=1.2,
                          label=f"{name}: exact (reduced)")
        ax[0, 0].semilogx(f, 20 * np.log10(np.abs(d["H1"]) / g0), "o", color=c, ms=4, mfc="none",
                          label=f"{name}: H1 of the simulation")
        for a, err in ((ax[0, 1], 100 * np.abs(np.asarray(d["gain_error"], dtype=float))),
                       (ax[1, 0], np.abs(np.asarray(d["phase_error_deg"], dtype=float)))):
            pos = err > 0   # an exact zero has no place on a log axis
            a.loglog(np.asarray(f)[pos], err[pos], "o-", color=c, ms=3, label=f"{name}/δ₁")
        ax[1, 1].semilogx(f, d["coherence"], "o-", color=c, ms=3, label=f"{name}/δ₁")
    for a, lim, unit in ((ax[0, 1], 100 * gain_tolerance, " %"), (ax[1, 0], phase_tolerance, "°")):
        a.axhline(lim, color="C3", ls="--", lw=1.2, label=f"tolerance {lim:g}{unit}")
        lo = min([lim] + [float(np.min(ln.get_ydata())) for ln in a.get_lines() if len(ln.get_ydata())])
        a.set_ylim(lo / 3.0, lim * 3.0)
        log_ticks(a.yaxis)
    ax[0, 0].set_ylabel("gain re lowest line [dB]")
    ax[0, 1].set_ylabel("|gain error| |H1/exact| − 1 [%]")
    ax[1, 0].set_ylabel("|phase error| of H1 [°]")
    ax[1, 1].set_ylabel("coherence γ² [-]")
    coh = np.asarray(per["r"]["coherence"], dtype=float)
    if np.any(np.isfinite(coh)):
        ax[1, 1].set_ylim(min(0.9, float(np.nanmin(coh)) - 0.01), 1.005)
    else:  # a swept sine: one transient record, no coherence
        ax[1, 1].text(0.5, 0.5, "one transient record (swept sine):\nno coherence", ha="center", va="center",
                      transform=ax[1, 1].transAxes)
        ax[1, 1].set_yticks([])
    for a in ax[1]:
        a.set_xlabel("frequency f [Hz]")
    for a in ax.ravel():
        a.legend(fontsize=8)
        log_ticks(a.xaxis)
    m = result.metrics
    lt = loop_text(m) if "loop" in m else ""
    fig.suptitle(f"ISO 7401 {m['kind']} steer at v_x = {m['vx']:g} m/s, amplitude {m['amplitude']:.3g} rad: "
                 "estimated vs exact response" + (f"\n{lt}" if lt else ""), fontsize=11)
    return place_legends(fig)


def _pct(v) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{round(100 * v, 1) + 0.0:.1f} %"   # no "−0.0"


def _verdict_words(row, limits) -> str:
    """"pass", or "FAIL" with the criteria that failed and their values against the limits."""
    if row.get("error"):
        return f"FAIL ({row['error']})"
    bad = []
    if row.get("pass_ratio_1_00") is False:
        bad.append(f"r(COS+1.00 s)/ψ̇_peak = {_pct(row['ratio_1_00'])} > {_pct(limits['ratio_1_00'])}")
    if row.get("pass_ratio_1_75") is False:
        bad.append(f"r(COS+1.75 s)/ψ̇_peak = {_pct(row['ratio_1_75'])} > {_pct(limits['ratio_1_75'])}")
    if row.get("pass_responsiveness") is False:
        bad.append(f"Y(BOS+1.07 s) = {row['lateral_displacement']:.3g} m < {limits['lateral_displacement']:g} m")
    if row.get("run_status", 0) < 0:
        bad.append(f"the run stopped: {row.get('run_message', '')}")
    if row.get("pass") and not bad:
        return "pass"
    return "FAIL (" + "; ".join(bad or ["see the metrics"]) + ")"


def _draw_sine_with_dwell_run(fig, run, red, row_full, row_red, *, steering_ratio, t_bos, t_cos, limits,
                              driver=None, loop=None):
    """Draw one FMVSS 126 run into ``fig`` (cleared first); the layout of `plot_sine_with_dwell_run`."""
    fig.clear()
    a0, a1, a2 = fig.subplots(3, 1, sharex=True)
    out = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    closed = bool(loop) and loop.get("loop") == "closed"
    # (a) steering: the driver's sine with dwell, and in closed loop the applied steering beside it
    if driver is not None:
        a0.plot(run.t, np.degrees(driver) * steering_ratio, color="k", lw=1.6,
                label="driver's sine with dwell δ_H")
    if closed or driver is None:
        a0.plot(run.t, np.degrees(run.U[:, 0]) * steering_ratio, color="0.5", lw=1.2, ls="--",
                label="applied steering δ₁·i_s (driver + feedback)" if closed else "handwheel δ_H = δ₁·i_s")
    a0.set_ylabel("handwheel angle [°]")
    a0.set_title("(a) steering", loc="left", fontsize=10)
    # (b) yaw rate: BOS, COS, ψ̇_peak and the two ratios
    a1.plot(run.t, np.degrees(run.r), **_FULL)
    a1.plot(red.t, np.degrees(red.r), **_RED)
    lim = limits
    for a in (a0, a1, a2):
        a.axvline(t_bos, color="0.4", ls="-.", lw=1)
        a.axvline(t_cos, color="0.4", ls=(0, (1, 1)), lw=1.2)
    a1.plot([], [], color="0.4", ls="-.", lw=1, label=f"BOS (beginning of steer), t = {t_bos:.3g} s")
    a1.plot([], [], color="0.4", ls=(0, (1, 1)), lw=1.2, label=f"COS (completion of steer), t = {t_cos:.3g} s")
    if row_full.get("peak_yaw_rate") is not None:
        a1.plot([row_full["t_peak"]], [math.degrees(row_full["peak_yaw_rate"])], "v", color="C3", ms=8, mec="k",
                linestyle="none", label=f"ψ̇_peak = {math.degrees(row_full['peak_yaw_rate']):.3g} °/s (full)")
    for dt_, key, col in ((1.0, "ratio_1_00", "C3"), (1.75, "ratio_1_75", "C4")):
        a1.axvline(t_cos + dt_, color=col, ls=":", lw=1.4,
                   label=f"COS + {dt_:.2f} s: r/ψ̇_peak = {_pct(row_full.get(key))} full, "
                         f"{_pct(row_red.get(key))} reduced (limit {_pct(lim[key])})")
    a1.set_ylabel("yaw rate r [°/s]")
    a1.set_title("(b) yaw rate: lateral stability", loc="left", fontsize=10)
    # (c) lateral displacement at BOS + 1.07 s, the 1.83 m responsiveness limit
    a2.plot(run.t, run.path[:, 2], **_FULL)
    a2.plot(red.t, red.path[:, 2], **_RED)
    t107 = t_bos + 1.07
    yf, yr = row_full.get("lateral_displacement"), row_red.get("lateral_displacement")
    applies = row_full.get("pass_responsiveness") is not None
    a2.axvline(t107, color="C3", ls=":", lw=1.4,
               label=f"BOS + 1.07 s: |Y| = {yf:.3g} m full, {yr:.3g} m reduced" if yf is not None and yr is not None
               else "BOS + 1.07 s")
    if yf is not None and math.isfinite(yf):
        a2.plot([t107], [np.interp(t107, run.t, run.path[:, 2])], "o", color="C3", mec="k", ms=6, linestyle="none",
                label="Y(BOS + 1.07 s), full")
    sgn = 1.0 if np.interp(t107, run.t, run.path[:, 2]) >= 0 else -1.0
    a2.axhline(sgn * lim["lateral_displacement"], color="C2", ls="--", lw=1.2,
               label=f"responsiveness: |Y| ≥ {lim['lateral_displacement']:g} m "
                     + ("(applies: ≥ 5A)" if applies else "(applies from 5A only)"))
    a2.set_ylabel("lateral displacement Y [m]")
    a2.set_xlabel("time t [s]")
    a2.set_title("(c) lateral displacement: responsiveness", loc="left", fontsize=10)
    for a in (a0, a1, a2):
        a.legend(**out)
    lt = loop_text(loop)
    fig.suptitle(f"Sine with dwell {row_full['amplitude_deg']:.1f}° ({row_full['amplitude_over_A']:.2f} A)"
                 + (f", {lt}" if lt else "") + f"\nfull {_verdict_words(row_full, lim)}; "
                 f"reduced {_verdict_words(row_red, lim)}", fontsize=10)
    return fig


def plot_sine_with_dwell_run(run, red, row_full, row_red, *, steering_ratio: float, t_bos: float, t_cos: float,
                             limits: dict | None = None, driver=None, loop: dict | None = None):
    """One FMVSS 126 run: (a) the steering, (b) the yaw rate, (c) the lateral displacement.

    Marked: BOS and COS, ψ̇_peak, the lines COS + 1.00 s and COS + 1.75 s with the ratios
    r/ψ̇_peak of both models and their limits, BOS + 1.07 s with Y and the 1.83 m limit. The title
    says which criterion failed. In closed loop (a) shows the driver's sine with dwell ``driver``
    [rad, road wheel] beside the applied steering.

    Parameters
    ----------
    run, red : SimulationResult
        The full and the reduced model's run.
    row_full, row_red : dict
        Their metrics (`sine_with_dwell_metrics` of `singletrack.response.metrics`, and the amplitude).
    limits : dict
        FMVSS 126 limits (``ratio_1_00``, ``ratio_1_75``, ``lateral_displacement``); the result's ``metrics["limits"]``.
    driver : array, optional
        The driver's road-wheel steering at ``run.t`` [rad].
    loop : dict, optional
        The loop ([Loop.describe][singletrack.control.resolve.Loop.describe]).
    """
    plt = style()
    lim = {"ratio_1_00": 0.35, "ratio_1_75": 0.20, "lateral_displacement": 1.83} if limits is None else limits
    fig = plt.figure(figsize=(11, 8.0))
    return _draw_sine_with_dwell_run(fig, run, red, row_full, row_red, steering_ratio=steering_ratio, t_bos=t_bos,
                                     t_cos=t_cos, limits=lim, driver=driver, loop=loop)


def sine_with_dwell_run_figures(result):
    """Yield ``(k, figure)`` for every run of a sine-with-dwell series, one figure redrawn in place.

    The first run makes the figure (`plot_sine_with_dwell_run`); each later run clears it and
    draws into it again (saving is the caller's). The legends sit outside the axes, right of them.
    """
    m = result.metrics
    drivers = result.data.get("driver_steering")
    kw = dict(steering_ratio=m["steering_ratio"], t_bos=m["t_bos"], t_cos=m["t_cos"], limits=m["limits"],
              loop=m if "loop" in m else None)
    fig = None
    for k, (run, red, rf, rr) in enumerate(zip(result.runs, result.reduced_runs, m["full"]["runs"],
                                               m["reduced"]["runs"], strict=True)):
        drv = None if drivers is None else np.asarray(drivers[k])
        if fig is None:
            fig = plot_sine_with_dwell_run(run, red, rf, rr, driver=drv, **kw)
        else:
            _draw_sine_with_dwell_run(fig, run, red, rf, rr, driver=drv, **kw)
        yield k, fig


def plot_sine_with_dwell_summary(result):
    """FMVSS 126 series: yaw-rate ratios and lateral displacement against the amplitude, with the limits."""
    plt = style()
    m = result.metrics
    FMVSS126_LIMITS = m["limits"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.8))
    for key, rows in (("full", m["full"]["runs"]), ("reduced", m["reduced"]["runs"])):
        st = _FULL if key == "full" else _RED
        a = np.array([r["amplitude_deg"] for r in rows])
        for k, mk in (("ratio_1_00", "o"), ("ratio_1_75", "s")):
            v = np.array([r.get(k, math.nan) for r in rows], dtype=float)
            ax[0].plot(a, 100 * v, marker=mk, ms=4, color=st["color"], ls=st.get("ls", "-"), lw=1.2,
                       label=f"{key}: {'1.00' if k == 'ratio_1_00' else '1.75'} s after COS")
        y = np.array([r.get("lateral_displacement", math.nan) for r in rows], dtype=float)
        ax[1].plot(a, y, marker="o", ms=4, color=st["color"], ls=st.get("ls", "-"), lw=1.2, label=key)
    ax[0].axhline(100 * FMVSS126_LIMITS["ratio_1_00"], color="C3", ls=":", lw=1, label="limit 35 % (1.00 s)")
    ax[0].axhline(100 * FMVSS126_LIMITS["ratio_1_75"], color="C4", ls=":", lw=1, label="limit 20 % (1.75 s)")
    ax[1].axhline(FMVSS126_LIMITS["lateral_displacement"], color="C3", ls=":", lw=1, label="limit 1.83 m")
    a5 = FMVSS126_LIMITS["responsiveness_from"] * m["A_deg"]
    beyond = bool(m.get("amplitudes_deg")) and a5 > max(m["amplitudes_deg"])
    ax[1].axvline(a5, color="0.6", ls="--", lw=1,
                  label=f"5A = {a5:.4g}°" + (": beyond every run, responsiveness not tested" if beyond else ""))
    ax[0].set_ylabel("yaw rate / peak yaw rate [%]")
    ax[0].set_title("(a) lateral stability", loc="left", fontsize=11)
    ax[1].set_ylabel("Y(BOS + 1.07 s) [m]")
    ax[1].set_title("(b) responsiveness: lateral displacement", loc="left", fontsize=11)
    for a in ax:
        a.set_xlabel("handwheel amplitude [°]")
        a.legend(fontsize=8)
    lt = loop_text(m) if "loop" in m else ""
    sis = m.get("A_slowly_increasing_deg")
    if m.get("complete", True):
        verdict = ", ".join(f"{k}: {'PASS' if m[k]['pass'] else 'FAIL'}" for k in ("full", "reduced"))
    else:
        verdict = (f"series incomplete ({len(m['full']['runs'])} of {m.get('runs_planned')} amplitudes): "
                   "no FMVSS 126 verdict")
    fig.suptitle(f"FMVSS 126 sine with dwell at v_x = {m['vx']:.3g} m/s, A = {m['A_deg']:.2f}°"
                 + ("" if sis is None else f" (slowly increasing steer: {sis:.2f}°)")
                 + (f"\n{lt}" if lt else "") + f"\n{verdict}", fontsize=11,
                 color="black" if m.get("complete", True) else "C3")
    return place_legends(fig)


#: |β| beyond which the model's small-angle kinematics (tan β ≈ β, off by 1 % at 10°) are no longer accurate [°]
SMALL_ANGLE_DEG = 10.0


def plot_steady_circle(result):
    """ISO 4138: handwheel angle and sideslip against a_y, stability of each equilibrium, folds.

    Drawn: the equilibria (full model stable or not, where the reduced verdict differs), each
    fold as a labelled line, the fitted steering gradient over the fit range, and the a_y where
    |β| exceeds `SMALL_ANGLE_DEG` shaded (the small-angle model is outside its range there).
    """
    plt = style()
    m = result.metrics
    pts = m["points"]
    ratio = m.get("steering_ratio", 1.0)
    ay = np.array([p["ay"] for p in pts])
    dh = np.degrees([p["delta"] for p in pts]) * ratio
    be = np.degrees([p["beta"] for p in pts])
    lab0 = "handwheel angle δ_H [°]"
    constant_steer = m.get("method") == "constant steer angle"
    if constant_steer:
        # δ is fixed: the curve is the Ackermann angle l/R = l r/v_x, whose slope is −K (handwheel degrees)
        l = m["wheelbase"]
        dh = np.degrees([l * p["r"] / p["vx"] for p in pts]) * ratio
        lab0 = "Ackermann angle i_s·l/R [°]"
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.6))
    wide = np.abs(be) > SMALL_ANGLE_DEG
    folds = m["full"].get("fold_ay") or [float(ay[k]) for k in m["full"]["folds"]]   # refined where they are
    for a, y, lab in ((ax[0], dh, lab0), (ax[1], be, "sideslip β [°]")):
        a.plot(ay, y, "-", color="0.3", lw=1.2)
        fs = np.array([p.get("full_stable", True) for p in pts])
        rs = np.array([p["reduced_stable"] for p in pts])
        a.plot(ay[fs], y[fs], "o", color="C0", ms=5, label="full: stable")
        a.plot(ay[~fs], y[~fs], "o", color="C3", ms=5, label="full: unstable")
        if np.any(rs != fs):
            a.plot(ay[rs != fs], y[rs != fs], "x", color="k", ms=8, label="reduced verdict differs")
        for j, f in enumerate(folds):
            a.axvline(f, color="C4", ls="--", lw=1.2,
                      label=f"fold of the equilibrium branch (a_y = {f:.4g} m/s²)" if j == 0 else None)
        if np.any(wide):
            x0 = float(ay[np.argmax(wide)])
            a.axvspan(x0, float(ay.max()), color="C1", alpha=0.12, lw=0,
                      label=f"|β| > {SMALL_ANGLE_DEG:g}°: beyond the small-angle model "
                            f"(max |β| {np.max(np.abs(be)):.3g}°)")
        a.set_xlabel("lateral acceleration a_y [m/s²]")
        a.set_ylabel(lab)
    slope = m["full"].get("steering_gradient_handwheel_deg_per_g")
    rng = m["full"].get("fit_range") or ([0.0, m["full"]["linear_max"]] if m["full"].get("linear_max") else None)
    if not constant_steer and slope is not None and rng is not None and ay.size:
        # the fit's slope through the drawn equilibrium nearest the start of its range
        j0 = int(np.argmin(np.abs(ay - rng[0])))

        def line(x):
            return dh[j0] + slope / 9.80665 * (x - ay[j0])

        xs = np.array([min(0.0, rng[0]), float(rng[1])])
        ax[0].plot(xs, line(xs), "-", color="C2", lw=2.4, alpha=0.9,
                   label=f"fitted steering gradient {slope:.3g} °/g (fit over a_y = {rng[0]:.3g} … {rng[1]:.3g} m/s²)")
        top = float(m["full"].get("linear_max") or 0.0)
        if top > xs[1]:   # the same line on to the end of the linear range (0.4 g), dashed: not fitted there
            xe = np.array([xs[1], top])
            ax[0].plot(xe, line(xe), "--", color="C2", lw=1.4, alpha=0.9,
                       label=f"the fitted line continued to a_y = {top:.3g} m/s² (not fitted there)")
    handles = {}
    for a in ax:   # one legend for both panels, below them
        for h in a.get_lines() + a.patches:
            lab = str(h.get_label())
            if not lab.startswith("_"):
                handles.setdefault(lab, h)
    fig.legend(handles=list(handles.values()), loc="outside lower center", ncols=2, fontsize=8)
    K = m["full"]["understeer_gradient_deg_per_g"]
    held = f", δ_H = {m['steer_handwheel_deg']:.3g}° held" if m.get("steer_handwheel_deg") is not None else ""
    note = (f"\n|β| reaches {np.max(np.abs(be)):.3g}°: beyond the small-angle range of the model where shaded"
            if np.any(wide) else "")
    fig.suptitle(f"ISO 4138 steady-state circular driving ({m['method']}{held}): understeer gradient {K:.3g} °/g, "
                 f"max a_y {m['full']['max_lateral_acceleration']:.3g} m/s²{note}", fontsize=10)
    return place_legends(fig)
