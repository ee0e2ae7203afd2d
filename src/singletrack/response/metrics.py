r"""Handling metrics as the standards name them (``docs/handling.md`` defines each with its clause).

* ISO 7401 (lateral transient response), frequency domain: steady-state yaw-rate and
  lateral-acceleration gains, resonance frequency and peak-to-steady ratio of r/δ, phase lags
  of r and a_y at 1 Hz, −3 dB bandwidths (:func:`frequency_metrics`, from the exact response);
* ISO 7401 step steer, time domain: response times (50 % of the steering input to 90 % of the
  steady response), peak response time, overshoot, TB factor (:func:`step_metrics`);
* FMVSS 126 / UN R140 sine-with-dwell: yaw-rate ratios 1.00 s and 1.75 s after completion of
  steer, lateral displacement 1.07 s after beginning of steer, pass/fail (:func:`sine_with_dwell_metrics`);
* ISO 4138 steady-state circular driving: steering angle and sideslip against a_y, understeer
  gradient, yaw-rate gain, limit lateral acceleration, folds (:func:`steady_circle_metrics`).

Every function here is a pure function of arrays or of a linearized system; the maneuver
drivers (:mod:`singletrack.response.maneuvers`) produce the inputs.
"""

from __future__ import annotations

import math

import numpy as np

from .frequency import evaluate_response

__all__ = ["frequency_metrics", "step_metrics", "sine_with_dwell_metrics", "steady_circle_metrics",
           "G", "FMVSS126_LIMITS", "crossing_time", "linear_range", "LINEAR_TOLERANCE"]

#: standard gravity [m/s²] (FMVSS 126 states 0.3 g; ISO 4138 plots a_y in m/s²)
G = 9.80665

#: FMVSS 126 S5.2 limits: yaw-rate ratios at 1.00 s and 1.75 s after completion of steer (S5.2.1,
#: S5.2.2), lateral displacement at 1.07 s after beginning of steer for GVWR ≤ 3 500 kg (S5.2.3) [m],
#: and the amplitude from which the responsiveness criterion applies (S5.2.3: 5A) [-]
FMVSS126_LIMITS = {"ratio_1_00": 0.35, "ratio_1_75": 0.20, "lateral_displacement": 1.83,
                   "responsiveness_from": 5.0}


# ------------------------------------------------------------------------------------------
# ISO 7401, frequency domain
# ------------------------------------------------------------------------------------------


def _first_crossing(f, a, level):
    """First f where a(f) falls to ``level`` (linear interpolation in log f), or None."""
    below = np.flatnonzero(a <= level)
    if below.size == 0 or below[0] == 0:
        return None
    j = int(below[0])
    x0, x1 = math.log(f[j - 1]), math.log(f[j])
    y0, y1 = a[j - 1] - level, a[j] - level
    return float(math.exp(x0 + (x1 - x0) * y0 / (y0 - y1))) if y0 != y1 else float(f[j])


def _refine(fun, f_lo, f_hi, target=None):
    """Brent refinement of a crossing (target given) or of a maximum of ``fun`` on [f_lo, f_hi]."""
    from scipy import optimize

    if target is not None:
        return float(optimize.brentq(lambda x: fun(x) - target, f_lo, f_hi, xtol=1e-10, rtol=1e-12))
    res = optimize.minimize_scalar(lambda x: -fun(x), bounds=(f_lo, f_hi), method="bounded",
                                   options={"xatol": 1e-9 * f_hi})
    return float(res.x)


def frequency_metrics(lin, *, reduced: bool = False, steering_ratio: float | None = None, f_max: float = 10.0,
                      n: int = 4000, observer=None, tire="exact", controller=None) -> dict:
    r"""ISO 7401 frequency-response characteristics from the exact transfer functions.

    Parameters
    ----------
    lin : LinearizedSystem
        The linearized loop (:func:`singletrack.linearization.linearize`).
    reduced : bool
        The reduced model (τ_z → 0) instead of the full one.
    tire : str
        The tire dynamics of the full model (`singletrack.spectra.variants.TIRE_VARIANTS`:
        ``exact``, ``relaxation``, ``steady``), as in `evaluate_response`.
    steering_ratio : float, optional
        Handwheel to road-wheel ratio i_s [-] (default: the model's ``vehicle.steering_ratio``):
        the handwheel gains are the road-wheel ones / i_s.
    f_max : float
        Highest frequency searched for the resonance and the bandwidths [Hz].
    n : int
        Points of the logarithmic search grid from 1e-3 Hz to ``f_max`` (crossings and the peak
        are then refined by Brent's method on the exact response).
    observer : ObserverDesign, optional
        The loop feeds back this observer's estimate
        (:func:`~singletrack.response.frequency.evaluate_response`).
    controller : LTIController, optional
        A dynamic output-feedback controller with the delay ``lin.delay`` (``lin`` the open loop).

    Returns
    -------
    dict
        ``yaw_rate_gain`` [1/s] and ``lateral_acceleration_gain`` [m/s²/rad] at ω = 0 (per road-wheel
        rad), their handwheel forms ``yaw_rate_gain_handwheel`` [(°/s)/°] and
        ``lateral_acceleration_gain_handwheel`` [(m/s²)/(100°)], ``sideslip_gain`` [rad/rad],
        ``resonance_frequency`` [Hz] of |r/δ| (None when |r/δ| has no interior maximum below f_max),
        ``peak_ratio`` = max|r/δ| / |r/δ(0)| [-], ``phase_lag_r_1hz`` and ``phase_lag_ay_1hz`` [°]
        (positive = lag), ``bandwidth_r`` and ``bandwidth_ay`` [Hz] (first frequency where the gain
        falls 3 dB below the steady one; None if not below f_max).
    """

    if steering_ratio is None:
        steering_ratio = lin.model.params.vehicle.steering_ratio

    def resp(f):
        return evaluate_response(lin, 2j * math.pi * np.atleast_1d(np.asarray(f, dtype=float)), reduced=reduced,
                                 observer=observer, tire=tire, controller=controller)

    st = evaluate_response(lin, np.zeros(1), reduced=reduced, observer=observer, tire=tire, controller=controller)
    r0, ay0, b0 = st["r"][0, 0].real, st["ay"][0, 0].real, st["beta"][0, 0].real
    f = np.geomspace(1e-3, f_max, int(n))
    R = resp(f)
    r = R["r"][0]
    out = {"yaw_rate_gain": r0, "lateral_acceleration_gain": ay0, "sideslip_gain": b0,
           "yaw_rate_gain_handwheel": r0 / steering_ratio,
           "lateral_acceleration_gain_handwheel": ay0 / steering_ratio * math.radians(100.0),
           "steering_ratio": steering_ratio}
    # resonance of |r/δ|
    a = np.abs(r)
    j = int(np.argmax(a))
    if 0 < j < a.size - 1 and a[j] > abs(r0) * (1 + 1e-9):
        fpk = _refine(lambda x: float(np.abs(resp(x)["r"][0, 0])), f[j - 1], f[j + 1])
        out["resonance_frequency"] = fpk
        out["peak_ratio"] = float(np.abs(resp(fpk)["r"][0, 0])) / abs(r0)
    else:
        out["resonance_frequency"] = None
        out["peak_ratio"] = float(max(a.max(), abs(r0)) / abs(r0))
    # phase lags at 1 Hz: unwrap from ω = 0 (phase of the steady gain) up to 1 Hz
    f1 = np.concatenate([np.geomspace(1e-4, 1.0, 2000)])
    R1 = resp(f1)
    for name, g0 in (("r", r0), ("ay", ay0)):
        ph = np.unwrap(np.concatenate([[np.angle(g0)], np.angle(R1[name][0])]))
        out[f"phase_lag_{name}_1hz"] = float(-math.degrees(ph[-1] - ph[0]))
    # -3 dB bandwidths
    for name, g0 in (("r", r0), ("ay", ay0)):
        level = abs(g0) / math.sqrt(2.0)
        fc = _first_crossing(f, np.abs(R[name][0]), level)
        if fc is not None:
            k = int(np.searchsorted(f, fc))
            lo, hi = f[max(k - 1, 0)], f[min(k, f.size - 1)]
            try:
                fc = _refine(lambda x, nm=name: float(np.abs(resp(x)[nm][0, 0])), lo, hi, target=level)
            except ValueError:
                pass
        out[f"bandwidth_{name}"] = fc
    return out


# ------------------------------------------------------------------------------------------
# ISO 7401 step steer
# ------------------------------------------------------------------------------------------


def crossing_time(t, y, level, start: float = 0.0):
    """First time ≥ ``start`` at which ``y`` reaches ``level`` (linear interpolation), or None."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    s = np.sign(level) if level != 0 else 1.0
    k = np.flatnonzero((t >= start) & (s * y >= s * level))
    if k.size == 0:
        return None
    j = int(k[0])
    if j == 0 or t[j - 1] < start:
        return float(t[j])
    y0, y1 = y[j - 1], y[j]
    return float(t[j - 1] + (t[j] - t[j - 1]) * (level - y0) / (y1 - y0)) if y1 != y0 else float(t[j])


def step_metrics(t, delta, r, ay, beta) -> dict:
    """ISO 7401 step-steer characteristics of one simulated run.

    Parameters
    ----------
    t : array (n,)
        Time [s]; the run must have settled at its end (the step driver runs 14 slowest time
        constants past the ramp).
    delta : array (n,)
        Road-wheel steering δ1 [rad] (the ramp-step input).
    r, ay, beta : array (n,)
        Yaw rate [rad/s], lateral acceleration [m/s²], sideslip [rad].

    Returns
    -------
    dict
        ``t50`` (50 % of the steering input) [s]; the steady values at the end of the run
        ``r_ss``, ``ay_ss``, ``beta_ss``, ``delta_ss``; gains ``yaw_rate_gain`` = r_ss/δ_ss [1/s],
        ``lateral_acceleration_gain`` [m/s²/rad]; ``response_time_r``, ``response_time_ay`` (t50 to
        90 % of the steady value) [s]; ``peak_response_time_r``, ``peak_response_time_ay`` (t50 to the
        first maximum; None for a response without overshoot) [s]; ``overshoot_r``, ``overshoot_ay``
        ((peak − steady)/steady, 0 without a peak) [-]; ``tb_factor`` = peak response time of r × β_ss
        [s·°] (ISO 7401's TB value, β in degrees; None without a peak).
    """
    t = np.asarray(t, dtype=float)
    d_ss = float(np.asarray(delta)[-1])
    t50 = crossing_time(t, delta, 0.5 * d_ss)
    out = {"t50": t50, "delta_ss": d_ss}
    for name, y in (("r", r), ("ay", ay), ("beta", beta)):
        out[f"{name}_ss"] = float(np.asarray(y)[-1])
    out["yaw_rate_gain"] = out["r_ss"] / d_ss
    out["lateral_acceleration_gain"] = out["ay_ss"] / d_ss
    for name, y in (("r", np.asarray(r)), ("ay", np.asarray(ay))):
        yss = out[f"{name}_ss"]
        t90 = crossing_time(t, y, 0.9 * yss, start=t50)
        out[f"response_time_{name}"] = None if t90 is None else t90 - t50
        after = t >= t50
        ya = np.sign(yss) * y[after]
        k = int(np.argmax(ya))
        # a peak is a maximum above the steady value, before the end of the run
        if ya[k] > abs(yss) * (1 + 1e-6) and t[after][k] < t[-1] - 0.05 * (t[-1] - t50):
            out[f"peak_response_time_{name}"] = float(t[after][k] - t50)
            out[f"peak_{name}"] = float(y[after][k])
            out[f"overshoot_{name}"] = (float(y[after][k]) - yss) / yss
        else:
            out[f"peak_response_time_{name}"] = None
            out[f"peak_{name}"] = None
            out[f"overshoot_{name}"] = 0.0
    pk = out["peak_response_time_r"]
    out["tb_factor"] = None if pk is None else pk * math.degrees(out["beta_ss"])
    return out


# ------------------------------------------------------------------------------------------
# FMVSS 126 sine with dwell
# ------------------------------------------------------------------------------------------


def sine_with_dwell_metrics(t, r, y, *, t_bos: float, t_cos: float, t_reversal: float, amplitude_ratio: float,
                            limits: dict | None = None) -> dict:
    """FMVSS 126 S5.2 metrics of one sine-with-dwell run.

    Parameters
    ----------
    t, r, y : array (n,)
        Time [s], yaw rate [rad/s], lateral displacement of the CG from the initial path [m].
    t_bos, t_cos : float
        Beginning and completion of steer [s].
    t_reversal : float
        The steering reversal (first zero crossing after the first peak) [s]: the peak yaw rate
        ψ̇_peak is the first local peak of r after it (S5.2.1: "produced by a reversal of the
        steering wheel angle").
    amplitude_ratio : float
        Handwheel amplitude over A (the 0.3 g amplitude): responsiveness applies from 5A.
    limits : dict, optional
        :data:`FMVSS126_LIMITS` by default.

    Returns
    -------
    dict
        ``peak_yaw_rate`` [rad/s] and its time, ``ratio_1_00`` = r(COS + 1.00 s)/ψ̇_peak,
        ``ratio_1_75`` = r(COS + 1.75 s)/ψ̇_peak [-], ``lateral_displacement`` = |Y(BOS + 1.07 s)| [m],
        the verdict of each criterion (``pass_*``; responsiveness None below 5A) and ``pass``.
    """
    lim = dict(FMVSS126_LIMITS if limits is None else limits)
    t = np.asarray(t, dtype=float)
    r = np.asarray(r, dtype=float)
    after = t >= t_reversal
    if not np.any(after):
        raise ValueError("the run ends before the steering reversal")
    ra = r[after]
    # first local extremum of r after the reversal, in the direction it moves
    sgn = np.sign(ra[min(len(ra) - 1, 5)] - ra[0]) or -1.0
    k = 0
    while k + 1 < ra.size and sgn * (ra[k + 1] - ra[k]) >= 0:
        k += 1
    peak = float(ra[k])
    t_peak = float(t[after][k])

    def at(tq):
        return float(np.interp(tq, t, r)) if tq <= t[-1] else math.nan

    r100, r175 = at(t_cos + 1.0), at(t_cos + 1.75)
    ratio100 = r100 / peak if peak != 0 else math.nan
    ratio175 = r175 / peak if peak != 0 else math.nan
    t107 = t_bos + 1.07
    lat = abs(float(np.interp(t107, t, y))) if t107 <= t[-1] else math.nan
    out = {"peak_yaw_rate": peak, "t_peak": t_peak, "r_at_cos_1_00": r100, "r_at_cos_1_75": r175,
           "ratio_1_00": ratio100, "ratio_1_75": ratio175, "lateral_displacement": lat,
           "pass_ratio_1_00": bool(ratio100 <= lim["ratio_1_00"]),
           "pass_ratio_1_75": bool(ratio175 <= lim["ratio_1_75"]),
           "pass_responsiveness": (bool(lat >= lim["lateral_displacement"])
                                   if amplitude_ratio >= lim["responsiveness_from"] - 1e-9 else None)}
    out["pass"] = bool(out["pass_ratio_1_00"] and out["pass_ratio_1_75"] and out["pass_responsiveness"] is not False)
    return out


# ------------------------------------------------------------------------------------------
# ISO 4138 steady-state circular driving
# ------------------------------------------------------------------------------------------


#: the linear range of ISO 4138's gradients: the local slope of δ − l/R against a_y stays within
#: this fraction of its value at the smallest a_y; and the largest gap allowed between the fitted
#: understeer gradient and the linear value l·K before a warning [-]
LINEAR_TOLERANCE = 0.05


def linear_range(ay, y, tolerance: float = LINEAR_TOLERANCE):
    """The indices of the linear range of a curve y(a_y), a_y increasing: the first points up to the
    last one where the local slope Δy/Δa_y is within ``tolerance`` of the first slope (at least
    the first two points)."""
    ay = np.asarray(ay, dtype=float)
    y = np.asarray(y, dtype=float)
    if ay.size < 3:
        return np.arange(ay.size)
    slope = np.diff(y) / np.diff(ay)
    ok = np.abs(slope / slope[0] - 1.0) <= tolerance if slope[0] != 0 else np.abs(slope) <= 0
    bad = np.flatnonzero(~ok)
    end = ay.size if bad.size == 0 else int(bad[0]) + 1  # slope k joins points k and k + 1
    return np.arange(max(end, 2))


def steady_circle_metrics(ay, delta, beta, r, *, vx, steering_ratio: float, l: float,
                          linear_max: float = 0.4 * G, stable=None, fit=None, linear_gradient=None,
                          tolerance: float = LINEAR_TOLERANCE) -> dict:
    r"""ISO 4138 characteristics of a steady-state sweep (ay increasing, from the equilibrium solver).

    Parameters
    ----------
    ay, delta, beta, r : array (n,)
        Lateral acceleration [m/s²], road-wheel steering [rad], sideslip [rad], yaw rate [rad/s] of
        the converged equilibria, in increasing a_y.
    steering_ratio : float
        Handwheel to road-wheel ratio [-].
    vx : float or array (n,)
        Speed [m/s] (the Ackermann angle is l/R = l r/v_x).
    l : float
        Wheelbase l₁ + l₂ [m].
    linear_max : float
        The gradients are fitted at most up to this a_y [m/s²] (0.4 g).
    stable : array of bool (n,), optional
        Stability of each point: the gradients are fitted on the stable branch only (the points
        before the first unstable one), never across a fold.
    fit : dict, optional
        Denser equilibria for the gradients (keys ``ay``, ``delta``, ``beta``, ``r``, ``vx``; on the
        stable branch, a_y increasing): fitted instead of the sweep's points.
    linear_gradient : float, optional
        The linear understeer gradient l·K from the cornering stiffnesses C̃ at straight running
        [rad/(m/s²)] (K = m(l₂C̃₂ − l₁C̃₁)/(l²C̃₁C̃₂)), reported beside the fit.
    tolerance : float
        The linear range (:func:`linear_range`) and the largest relative gap between the fit and
        ``linear_gradient`` before ``understeer_gradient_warning`` is set.

    Returns
    -------
    dict
        ``understeer_gradient`` = dδ/da_y − d(l/R)/da_y [rad/(m/s²)] and in °/g, fitted over the
        linear range of the stable branch (``fit_range`` [m/s²], ``fit_points``); beside it
        ``understeer_gradient_linear`` (l·K) in both units, ``understeer_gradient_difference``
        (fit / l·K − 1) and ``understeer_gradient_warning``; the ``steering_gradient_handwheel``
        [°/g of handwheel], ``sideslip_gradient`` [°/g], ``yaw_rate_gain`` r/δ at the lowest a_y
        [1/s], ``max_lateral_acceleration`` [m/s²] of the converged points, and ``folds``: indices
        where dδ/da_y changes sign (a fold of the equilibrium branch: beyond it the steady state
        needs less steering, or none exists).
    """
    ay = np.asarray(ay, dtype=float)
    delta = np.asarray(delta, dtype=float)
    beta = np.asarray(beta, dtype=float)
    r = np.asarray(r, dtype=float)
    vxs = np.broadcast_to(np.asarray(vx, dtype=float), ay.shape)
    if fit is not None:
        fa, fd, fb, fr = (np.asarray(fit[k], dtype=float) for k in ("ay", "delta", "beta", "r"))
        fv = np.broadcast_to(np.asarray(fit["vx"], dtype=float), fa.shape)
        keep = (fa > 0) & (fa <= linear_max)
    else:
        fa, fd, fb, fr, fv = ay, delta, beta, r, vxs
        keep = (ay > 0) & (ay <= linear_max)
        if stable is not None:
            st = np.asarray(stable, dtype=bool)
            first_bad = np.flatnonzero(~st)
            if first_bad.size:
                keep &= np.arange(ay.size) < first_bad[0]
    idx = np.flatnonzero(keep)
    if idx.size < 2:
        idx = np.argsort(np.abs(fa))[:3]
    kin_f = l * fr / fv  # Ackermann steer angle l/R with R = v_x/r
    lin = idx[linear_range(fa[idx], (fd - kin_f)[idx], tolerance)]
    p = np.polyfit(fa[lin], fd[lin], 1)
    pk = np.polyfit(fa[lin], kin_f[lin], 1)
    pb = np.polyfit(fa[lin], fb[lin], 1)
    K = float(p[0] - pk[0])
    d = np.diff(delta)
    folds = [int(i + 1) for i in np.flatnonzero(np.sign(d[1:]) != np.sign(d[:-1]))]
    j0 = int(np.argmin(np.where(ay > 0, ay, np.inf)))
    out = {
        "understeer_gradient": K,
        "understeer_gradient_deg_per_g": math.degrees(K) * G,
        "steering_gradient_handwheel_deg_per_g": math.degrees(p[0]) * G * steering_ratio,
        "sideslip_gradient_deg_per_g": math.degrees(pb[0]) * G,
        "yaw_rate_gain": float(r[j0] / delta[j0]) if delta[j0] != 0 else None,
        "max_lateral_acceleration": float(np.max(ay)),
        "folds": folds,
        "linear_max": linear_max,
        "fit_range": [float(fa[lin].min()), float(fa[lin].max())],
        "fit_points": int(lin.size),
    }
    if linear_gradient is not None:
        lk = float(linear_gradient)
        gap = K / lk - 1.0 if lk != 0 else math.inf
        out.update({"understeer_gradient_linear": lk, "understeer_gradient_linear_deg_per_g": math.degrees(lk) * G,
                    "understeer_gradient_difference": gap,
                    "understeer_gradient_warning": bool(abs(gap) > tolerance)})
    return out
