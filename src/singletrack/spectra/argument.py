r"""The argument-principle certificate: no root of an entire function right of a line.

Used to certify the rightmost eigenvalue found by Newton on the exact characteristic function
χ(s) (``docs/spectrum.md``, "Certificate").
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["count_roots_right"]

def count_roots_right(f, sigma: float, *, omega_scale: float, step_cap: float | None = None,
                      omega_end: float | None = None, max_levels: int = 40) -> tuple[float, str]:
    r"""Number of zeros of an entire, conjugate-symmetric f with Re s > σ, by the argument principle.

    For :math:`f(s) \sim s^2` as :math:`|s| \to \infty` in Re s ≥ σ (χ is; ``docs/spectrum.md``),
    :math:`N(\sigma) = 1 - \Delta_{\omega\in[0,\infty)}\arg f(\sigma + i\omega)/\pi`. The phase is
    tracked on an adaptively refined grid (no interval with a phase change above π/4, a modulus
    change above e, or a local log-derivative |f'/f| times its length above π/4); beyond
    ``omega_end``, where :math:`|f/s^2 - 1| < 1/2` is checked on a geometric grid to 64×
    ``omega_end``, the remaining change is read off the asymptote.

    Returns
    -------
    (count, note) : (float, str)
        ``count`` is NaN when the count could not be established (then ``note`` says why); an
        integral value otherwise.
    """
    sc = max(float(omega_scale), 1e-6)
    # find omega_end where f/s^2 is within 1/2 of 1, and stays so
    if omega_end is None:
        omega_end = 4.0 * sc
    for _ in range(60):
        ws = omega_end * np.geomspace(1.0, 64.0, 25)
        ss = sigma + 1j * ws
        with np.errstate(all="ignore"):
            r = f(ss) / ss**2 - 1.0
        if np.all(np.isfinite(r)) and np.all(np.abs(r) < 0.5):
            break
        omega_end *= 2.0
    else:
        return math.nan, "the characteristic function does not approach its s² asymptote"
    # initial grid: fine near 0 and uniform with a step of a fraction of the scale; ``step_cap``
    # (a fraction of the tire period 2πc) keeps the oscillation of e^{-s/c} resolved
    step = sc / 8.0 if step_cap is None else min(sc / 8.0, float(step_cap))
    nuni = int(min(20000, math.ceil(omega_end / step))) + 1
    w = np.unique(np.concatenate([np.linspace(0.0, omega_end, nuni), np.geomspace(1e-9 * sc, omega_end, 40)]))
    def rate(ww, vv):
        # local |f'/f| by a forward difference: refines where a cluster of roots near the line
        # could otherwise hide two phase turns of π inside one interval
        d = 1e-7 * np.maximum(1.0, np.abs(sigma + 1j * ww))
        with np.errstate(all="ignore"):
            fd = f(sigma + 1j * (ww + d))
        return np.abs(fd - vv) / (d * np.abs(vv))

    with np.errstate(all="ignore"):
        vals = f(sigma + 1j * w)
    rates = rate(w, vals)
    for _ in range(max_levels):
        if not np.all(np.isfinite(vals)) or np.any(vals == 0):
            return math.nan, "the characteristic function is zero or not finite on the counting line"
        dph = np.angle(vals[1:] / vals[:-1])
        with np.errstate(all="ignore"):
            dmod = np.abs(np.log(np.abs(vals[1:] / vals[:-1])))
        hloc = np.diff(w) * np.maximum(rates[1:], rates[:-1])
        bad = np.flatnonzero((np.abs(dph) > np.pi / 4) | (dmod > 1.0) | (hloc > np.pi / 4))
        if bad.size == 0:
            break
        mid = 0.5 * (w[bad] + w[bad + 1])
        if np.any(mid <= w[bad]) or np.any(mid >= w[bad + 1]):
            return math.nan, "a root lies on the counting line (phase cannot be resolved)"
        with np.errstate(all="ignore"):
            vm = f(sigma + 1j * mid)
        w = np.insert(w, bad + 1, mid)
        vals = np.insert(vals, bad + 1, vm)
        rates = np.insert(rates, bad + 1, rate(mid, vm))
    else:
        return math.nan, "phase refinement did not converge (a root very close to the counting line)"
    total = float(np.sum(np.angle(vals[1:] / vals[:-1])))
    # from omega_end to infinity: arg f = arg s^2 + arg(f/s^2), with |f/s^2 - 1| < 1/2
    s_end = sigma + 1j * w[-1]
    rem = (np.pi - 2.0 * np.angle(s_end)) - float(np.angle(vals[-1] / s_end**2))
    # at omega = 0, f is real; start from its principal phase (0 or π)
    count = 1.0 - (total + rem) / np.pi
    k = round(count)
    if abs(count - k) > 0.1:
        return math.nan, f"argument-principle count {count:.3f} is not an integer"
    return float(k), "ok"
