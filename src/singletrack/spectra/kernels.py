r"""Compiled twins of route 2 for the charts: uniform pressure, no ξ-dependent forcing (α* = 0).

Axle coefficients are packed as ``co[i] = [c, a, gP, g1, galpha, FP, F1, Falpha]``; for uniform
pressure p' = 0, so g_D and F_D never act. The vehicle enters as A1, G1, Kx, Kd and δ_U. The
vehicle determinant is :func:`singletrack.spectra.characteristic.vehicle_det` compiled from the
same source; the φ-functions are :func:`singletrack.special.phi12_scalar`, compiled here. ``tests/test_spectrum.py``
compares :func:`nb_chi` with the numpy χ and the chart cell with :func:`~singletrack.spectra.spectrum`.

Newton, the argument-principle sweep and the rightmost-root search take the loop as a
*parameter block* ``P``: the tuple ``(co, A1, G1, Kx, Kd, δ_U)`` of state feedback (χ), or an
`ObservedBlock` (the observer-based loop's det 𝓜 of `singletrack.spectra.observed`);
`loop_chi`, `loop_cert` and `loop_tail` resolve the loop's functions by the
block's type when a kernel is compiled, so one search serves both loops.
``tests/test_observer_kernel.py`` compares `nb_chi_observed` with ``ObservedLoop.chi`` and
`nb_observed_core` with `spectrum` with ``observer=``.
"""

from __future__ import annotations

import cmath
from typing import NamedTuple

import numba
import numpy as np
from numba.core import types
from numba.extending import overload

from .. import jitcache  # noqa: F401 - the cache check runs before this room's kernels load
from ..special import phi12_scalar
from .characteristic import vehicle_det

__all__ = ["nb_chi", "nb_newton", "nb_count_right", "nb_find_rightmost", "nb_rightmost", "nb_chart_core",
           "ObservedBlock", "nb_chi_observed", "nb_observed_core", "loop_chi", "loop_cert", "loop_tail"]

_NB = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")

#: the compiled twin of :func:`singletrack.special.phik` for k = 1, 2 (same source)
nb_phi12 = numba.njit(**_NB)(phi12_scalar)


#: the compiled twin of :func:`vehicle_det` (same source)
_nb_vehicle_det = numba.njit(**_NB)(vehicle_det)


@numba.njit(**_NB)
def _nb_axle(s, co, i):
    q = s / co[i, 0] + co[i, 1]
    p1, p2 = nb_phi12(q)
    D = 1.0 - co[i, 2] * p2 - co[i, 3] * p1
    hG = co[i, 5] * p2 + co[i, 6] * p1
    H = co[i, 7] * D + hG * co[i, 4]
    return D, H


@numba.njit(**_NB)
def nb_chi(s, co, A1, G1, Kx, Kd, delay):
    """χ(s) of the uniform-pressure, unforced case (the formula of :func:`vehicle_det`)."""
    D1, H1 = _nb_axle(s, co, 0)
    D2, H2 = _nb_axle(s, co, 1)
    z = cmath.exp(-s * delay) if delay > 0.0 else 0j
    return _nb_vehicle_det(s, D1, H1, D2, H2, z, A1, G1, Kx, Kd)


@numba.njit(**_NB)
def _newton_p(s0, P, maxiter):
    """Newton on the loop function of ``P`` (`loop_chi`) with a 4-point derivative; real seeds stay real.

    Returns (root, converged, evaluations).
    """
    s = s0
    real = s0.imag == 0.0
    nev = 0
    for _ in range(maxiter):
        h = 1e-4 * max(1.0, abs(s))
        f = loop_chi(s, P)
        nev += 5
        if f == 0:
            return s, True, nev
        d = (loop_chi(s + h, P) - loop_chi(s - h, P)
             - 1j * (loop_chi(s + 1j * h, P)
                     - loop_chi(s - 1j * h, P))) / (4.0 * h)
        if d == 0 or not (np.isfinite(d.real) and np.isfinite(d.imag)):
            return s, False, nev
        step = f / d
        lim = 0.5 * max(1.0, abs(s))
        if abs(step) > lim:
            step = step / abs(step) * lim
        s = s - step
        if real:
            s = complex(s.real, 0.0)
        if not (np.isfinite(s.real) and np.isfinite(s.imag)):
            return s, False, nev
        if abs(step) <= 1e-14 * max(1.0, abs(s)):
            return s, True, nev
    return s, False, nev


@numba.njit(**_NB)
def nb_newton_it(s0, co, A1, G1, Kx, Kd, delay, maxiter):
    """Newton on χ with a 4-point derivative; real seeds stay real. Returns (root, converged, χ evaluations)."""
    return _newton_p(s0, (co, A1, G1, Kx, Kd, delay), maxiter)


@numba.njit(**_NB)
def nb_newton(s0, co, A1, G1, Kx, Kd, delay, maxiter):
    """Newton on χ (:func:`nb_newton_it` without the count). Returns (root, converged)."""
    s, ok, _ = nb_newton_it(s0, co, A1, G1, Kx, Kd, delay, maxiter)
    return s, ok


@numba.njit(**_NB)
def _nb_axle_bounds(sigma, w, co, i):
    """Bounds (b_D, b_H) of |D_i − 1| and |Ĥ_i| on s = σ + iω (``docs/spectrum.md``)."""
    c = co[i, 0]
    E = np.exp(-(sigma / c + co[i, 1]))
    rho = max(w / c, 1e-300)
    B1 = (1.0 + E) / rho
    B2 = (rho + 1.0 + E) / (rho * rho)
    bD = abs(co[i, 2]) * B2 + abs(co[i, 3]) * B1
    bH = abs(co[i, 7]) * (1.0 + bD) + abs(co[i, 4]) * (abs(co[i, 5]) * B2 + abs(co[i, 6]) * B1)
    return bD, bH


@numba.njit(**_NB)
def _nb_tail_bound(sigma, w, co, A1, G1, Kx, Kd, delay):
    """Upper bound of |χ/s² − 1| on s = σ + iω (``docs/spectrum.md``, chart kernel)."""
    s_abs = (sigma * sigma + w * w) ** 0.5
    bD = np.zeros(2)
    bH = np.zeros(2)
    for i in range(2):
        bD[i], bH[i] = _nb_axle_bounds(sigma, w, co, i)
    trA = abs(A1[0, 0] + A1[1, 1])
    dA = abs(A1[0, 0] * A1[1, 1] - A1[0, 1] * A1[1, 0])
    nA = np.sqrt(np.sum(A1 * A1))
    nG = np.sqrt(np.sum(G1 * G1))
    ez = np.exp(-sigma * delay) if delay > 0.0 else 0.0
    nM = np.sqrt(np.sum(Kx * Kx)) + np.sqrt(np.sum(Kd * Kd)) * ez
    dG = abs(G1[0, 0] * G1[1, 1] - G1[0, 1] * G1[1, 0])
    s2 = s_abs * s_abs
    dT = (trA * s_abs + dA) / s2
    nadj = 2.0 ** 0.5 * s_abs + nA
    R = nM * nadj * nG
    b = (bD[0] + bD[1] + bD[0] * bD[1]) * (1.0 + dT) + dT
    b += (bH[0] * (1.0 + bD[1]) + bH[1] * (1.0 + bD[0])) * R / s2
    b += bH[0] * bH[1] * dG * 0.5 * nM * nM / s2
    return b


# ------------------------------------------------------------------------------------------
# the observer-based loop: det M(s) of ``singletrack.spectra.observed`` (route 2), compiled
# ------------------------------------------------------------------------------------------


class ObservedBlock(NamedTuple):
    r"""Parameter block of the observer-based loop for the compiled kernels (``docs/observer.md``).

    The loop function is det 𝓜(s) of
    [ObservedLoop.chi][singletrack.spectra.observed.ObservedLoop.chi] for uniform pressure at
    α* = 0 (`nb_chi_observed`), balanced the same way; the certificate function is
    det 𝓜(s)/(s + ω₀)². Built by
    [ObservedLoop.block][singletrack.spectra.observed.ObservedLoop.block].

    Attributes
    ----------
    co : ndarray (2, 8)
        Axle rows ``[c, a, gP, g1, galpha, FP, F1, Falpha]`` (module docstring).
    cbal : ndarray (2,)
        Balancing factors |C̃_i| of the force unknowns [N/rad].
    A1, G1, A2 : ndarray (2, 2)
        Vehicle matrices of ``eq:originalSystems``.
    G2F : ndarray (2, 2)
        G₂F.
    LCX, LCF : ndarray (2, 2)
        LC_X, LC_F (the full model's outputs, y = C_X δX + C_F δF).
    Ao : ndarray (2, 2)
        Ã₁ − LC_y.
    BoF : ndarray (2, 2)
        (G̃₁ − LD_y)F.
    delay : float
        δ_U [s] when the delayed estimate enters, else 0 (then K = F).
    scale : float
        Frequency scale of the loop [rad/s] (ω₀ of the certificate function).
    work : ndarray (6, 6) complex
        Scratch of the determinant (one block per thread).
    """

    co: np.ndarray
    cbal: np.ndarray
    A1: np.ndarray
    G1: np.ndarray
    A2: np.ndarray
    G2F: np.ndarray
    LCX: np.ndarray
    LCF: np.ndarray
    Ao: np.ndarray
    BoF: np.ndarray
    delay: float
    scale: float
    work: np.ndarray


@numba.njit(**_NB)
def _nb_det_lu(M):
    """Determinant of a square complex matrix by LU with partial pivoting (overwrites ``M``).

    The pivot is the entry of largest |Re| + |Im| in its column (as BLAS ``izamax``).
    """
    n = M.shape[0]
    det = 1.0 + 0j
    for k in range(n):
        p = k
        best = abs(M[k, k].real) + abs(M[k, k].imag)
        for r in range(k + 1, n):
            a = abs(M[r, k].real) + abs(M[r, k].imag)
            if a > best:
                best = a
                p = r
        if best == 0.0:
            for r in range(k, n):
                if M[r, k] != M[r, k]:
                    return complex(np.nan, np.nan)
            return 0j
        if p != k:
            for j in range(k, n):
                t = M[k, j]
                M[k, j] = M[p, j]
                M[p, j] = t
            det = -det
        piv = M[k, k]
        det *= piv
        inv = 1.0 / piv
        for r in range(k + 1, n):
            f = M[r, k] * inv
            if f != 0:
                for j in range(k + 1, n):
                    M[r, j] -= f * M[k, j]
    return det


@numba.njit(**_NB)
def nb_chi_observed(s, P):
    r"""det 𝓜(s) of the observer-based loop (``P`` an `ObservedBlock`).

    The force unknowns are balanced by C̃_i (column × C̃_i, row ÷ C̃_i) as in
    [ObservedLoop.chi][singletrack.spectra.observed.ObservedLoop.chi]; the determinant is
    unchanged.
    """
    D1, H1 = _nb_axle(s, P.co, 0)
    D2, H2 = _nb_axle(s, P.co, 1)
    z = cmath.exp(-s * P.delay) if P.delay > 0.0 else 1.0 + 0j
    M = P.work
    c = P.cbal
    for r in range(2):
        for k in range(2):
            M[r, k] = -P.A1[r, k]
            M[r, 2 + k] = -P.G1[r, k] * c[k]
            M[r, 4 + k] = 0.0
            M[4 + r, k] = -P.LCX[r, k]
            M[4 + r, 2 + k] = -P.LCF[r, k] * c[k]
            M[4 + r, 4 + k] = -P.Ao[r, k] - P.BoF[r, k] * z
        M[r, r] += s
        M[4 + r, 4 + r] += s
    for i in range(2):
        hi = (H1 if i == 0 else H2) / c[i]
        for k in range(2):
            M[2 + i, k] = -hi * P.A2[i, k]
            M[2 + i, 2 + k] = 0.0
            M[2 + i, 4 + k] = -hi * P.G2F[i, k] * z
        M[2 + i, 2 + i] = D1 if i == 0 else D2
    return _nb_det_lu(M)


@numba.njit(**_NB)
def _nb_observed_w0(sigma, scale):
    """ω₀ of the certificate function: its double pole −ω₀ lies left of the line Re s = σ."""
    return max(-sigma, 0.0) + scale + 1.0


@numba.njit(**_NB)
def _nb_cert_observed(s, sigma, P):
    r"""det 𝓜(s)/(s + ω₀)² (≈ s² at ∞) on the line Re s = σ."""
    d = s + _nb_observed_w0(sigma, P.scale)
    return nb_chi_observed(s, P) / (d * d)


@numba.njit(**_NB)
def _nb_fro(A):
    return np.sqrt(np.sum(A * A))


@numba.njit(**_NB)
def _nb_det2_bound(X, Y, ez):
    """Bound of |det(X + zY)| for 2×2 X, Y and |z| ≤ ez (det is quadratic in z)."""
    d0 = X[0, 0] * X[1, 1] - X[0, 1] * X[1, 0]
    d1 = X[0, 0] * Y[1, 1] + X[1, 1] * Y[0, 0] - X[0, 1] * Y[1, 0] - X[1, 0] * Y[0, 1]
    d2 = Y[0, 0] * Y[1, 1] - Y[0, 1] * Y[1, 0]
    return abs(d0) + abs(d1) * ez + abs(d2) * ez * ez


@numba.njit(**_NB)
def _nb_tail_bound_observed(sigma, w, P):
    r"""Upper bound of |g/s² − 1|, g = det 𝓜/(s + ω₀)², on s = σ + iω.

    ``docs/observer.md`` ("The chart's compiled route") derives it: 𝓜 = 𝓜₀(I + X), with 𝓜₀
    the block diagonal (T, diag D, S), T = sI − A₁, S = sI − A_o − B_oFz, so that
    g/s² = (det T/s²) · D₁D₂ · (det S/(s + ω₀)²) · det(I + X). X has zero diagonal blocks
    (trace zero) and a zero (x̂ → δX) block; a diagonal similarity diag(1, t, u) of its three
    blocks, chosen by a few steps of coordinate descent, balances its two 2-cycles and its
    3-cycle, and |det(I + X) − 1| ≤ exp(‖X‖²_F/(2(1 − ‖X‖_F))) − 1. The bound decreases
    with ω; it is infinite where a premise fails (|s| too small).
    """
    r = (sigma * sigma + w * w) ** 0.5
    w0 = _nb_observed_w0(sigma, P.scale)
    rw = ((sigma + w0) * (sigma + w0) + w * w) ** 0.5  # |s + ω₀|
    ez = np.exp(-sigma * P.delay) if P.delay > 0.0 else 1.0
    nA = _nb_fro(P.A1)
    nN = _nb_fro(P.Ao) + _nb_fro(P.BoF) * ez  # ‖A_o + B_oFz‖_F
    Aw = P.Ao.copy()
    Aw[0, 0] += w0
    Aw[1, 1] += w0
    # det S/(s + ω₀)² = det(I − N_w/(s + ω₀)), N_w = A_o + ω₀I + B_oFz
    trNw = abs(Aw[0, 0] + Aw[1, 1]) + abs(P.BoF[0, 0] + P.BoF[1, 1]) * ez
    dS = (trNw * rw + _nb_det2_bound(Aw, P.BoF, ez)) / (rw * rw)
    A1 = P.A1
    dT = (abs(A1[0, 0] + A1[1, 1]) * r + abs(A1[0, 0] * A1[1, 1] - A1[0, 1] * A1[1, 0])) / (r * r)
    if dT >= 1.0 or dS >= 1.0:
        return np.inf
    # ‖T⁻¹‖₂ ≤ ‖adj T‖_F/|det T| (also by the Neumann series); ‖S⁻¹‖₂ likewise
    tT = (2.0 ** 0.5 * r + nA) / (r * r * (1.0 - dT))
    if r > nA:
        tT = min(tT, 1.0 / (r - nA))
    tS = (2.0 ** 0.5 * r + nN) / (rw * rw * (1.0 - dS))
    if r > nN:
        tS = min(tS, 1.0 / (r - nN))
    a1 = (tT * _nb_fro(P.G1)) ** 2  # δF → δX
    a3 = (tS * _nb_fro(P.LCF)) ** 2  # δF → x̂
    c31 = (tS * _nb_fro(P.LCX)) ** 2  # δX → x̂
    b1 = 0.0  # δX → δF
    b3 = 0.0  # x̂ → δF
    dprod = 1.0
    for i in range(2):
        bD, bH = _nb_axle_bounds(sigma, w, P.co, i)
        if bD >= 1.0:
            return np.inf
        hD = bH / (1.0 - bD)
        b1 += hD * hD * (P.A2[i, 0] ** 2 + P.A2[i, 1] ** 2)
        b3 += hD * hD * (P.G2F[i, 0] ** 2 + P.G2F[i, 1] ** 2) * ez * ez
        dprod *= 1.0 + bD
    # ‖X‖_F² = T a1 + b1/T + (U/T) b3 + (T/U) a3 + c31/U for the similarity diag(1, √T, √U)
    T = 1.0
    U = 1.0
    for _ in range(12):
        den = a1 + a3 / U
        if den > 0.0 and b1 + U * b3 > 0.0:
            T = np.sqrt((b1 + U * b3) / den)
        if b3 > 0.0 and T * a3 + c31 > 0.0:
            U = np.sqrt((T * a3 + c31) * T / b3)
        elif b3 == 0.0:
            U = 1e150
    x2 = T * a1 + b1 / T + (U / T) * b3 + (T / U) * a3 + c31 / U
    x = np.sqrt(x2)
    if not x < 1.0:
        return np.inf
    eX = np.exp(x2 / (2.0 * (1.0 - x))) - 1.0
    return (1.0 + dT) * (1.0 + dS) * (1.0 + eX) * dprod - 1.0


# ------------------------------------------------------------------------------------------
# the loop of a parameter block: state feedback (a 6-tuple) or the observer (ObservedBlock)
# ------------------------------------------------------------------------------------------


def loop_chi(s, P):
    """The loop function that Newton polishes: χ(s) for ``P = (co, A1, G1, Kx, Kd, δ_U)``,
    det 𝓜(s) for an `ObservedBlock` (resolved by type at compile time; compiled code only)."""
    raise NotImplementedError("loop_chi is resolved by numba when a kernel is compiled")


def loop_cert(s, sigma, P):
    """The function the argument principle counts on Re s = σ (≈ s² at ∞): χ, or det 𝓜/(s + ω₀)²."""
    raise NotImplementedError("loop_cert is resolved by numba when a kernel is compiled")


def loop_tail(sigma, w, P):
    """Bound of |loop_cert/s² − 1| on s = σ + iω, decreasing in ω (`_nb_tail_bound` or
    `_nb_tail_bound_observed`)."""
    raise NotImplementedError("loop_tail is resolved by numba when a kernel is compiled")


def _observed(P) -> bool:
    return isinstance(P, types.BaseNamedTuple) and P.instance_class is ObservedBlock


_OV = dict(nogil=True, fastmath=False, error_model="numpy")


@overload(loop_chi, jit_options=_OV)
def _ov_loop_chi(s, P):
    if _observed(P):
        return lambda s, P: nb_chi_observed(s, P)
    return lambda s, P: nb_chi(s, P[0], P[1], P[2], P[3], P[4], P[5])


@overload(loop_cert, jit_options=_OV)
def _ov_loop_cert(s, sigma, P):
    if _observed(P):
        return lambda s, sigma, P: _nb_cert_observed(s, sigma, P)
    return lambda s, sigma, P: nb_chi(s, P[0], P[1], P[2], P[3], P[4], P[5])


@overload(loop_tail, jit_options=_OV)
def _ov_loop_tail(sigma, w, P):
    if _observed(P):
        return lambda sigma, w, P: _nb_tail_bound_observed(sigma, w, P)
    return lambda sigma, w, P: _nb_tail_bound(sigma, w, P[0], P[1], P[2], P[3], P[4], P[5])


@numba.njit(**_NB)
def _sweep_p(sigma, P, hcap, maxeval, mins):
    """Argument-principle count of the roots of the loop in ``P`` with Re s > σ, and seeds from the sweep.

    The phase of `loop_cert` (χ for state feedback) on s = σ + iω is tracked from ω = 0
    with steps that change it by less than π/4 and its modulus by less than a factor e
    (halving otherwise; steps at most ``hcap``); the sweep stops where the bound of
    `loop_tail` is below 1/2 and reads the rest of the phase off the s² asymptote:
    N = 1 − Δarg/π.

    A simple root r = σ + d + iω_r right of the line (d > 0) turns the phase clockwise by π,
    at the rate :math:`-d/(d^2 + (\\omega - \\omega_r)^2)`; every local minimum of the phase rate
    below zero therefore marks a counted root, and :math:`\\sigma + 1/|\\text{rate}| + i\\omega` is a
    seed for it. The seeds go into ``mins`` (complex).

    Returns (count, evaluations, number of seeds); count is NaN if it cannot be established.
    """
    wend = 1.0
    for _ in range(200):
        if loop_tail(sigma, wend, P) < 0.5:
            break
        wend *= 1.5
    f0 = loop_cert(complex(sigma, 0.0), sigma, P)
    if f0 == 0 or not np.isfinite(f0.real):
        return np.nan, 1, 0
    w = 0.0
    fw = f0
    total = 0.0
    h = min(hcap, 1e-3 * max(1.0, abs(sigma)))
    nev = 1
    nmin = 0
    r_prev2 = np.inf
    r_prev = np.inf
    w_prev = 0.0
    # local rate |χ'/χ| at the current point: the next step turns log χ by at most ~π/4, so a
    # cluster of roots near the line cannot hide inside one step (endpoint checks alone could
    # alias two phase turns of π into none)
    dlt = 1e-7 * max(1.0, abs(sigma))
    fd = loop_cert(complex(sigma, dlt), sigma, P)
    nev += 1
    hloc = (np.pi / 4.0) / max(abs(fd - fw) / (dlt * abs(fw)), 1e-300)
    while w < wend:
        hh = min(h, hcap, hloc, wend - w)
        fn = loop_cert(complex(sigma, w + hh), sigma, P)
        nev += 1
        if nev > maxeval or not (np.isfinite(fn.real) and np.isfinite(fn.imag)) or fn == 0:
            return np.nan, nev, nmin
        r = fn / fw
        dph = cmath.phase(r)
        if abs(dph) > np.pi / 4 or abs(np.log(abs(r))) > 1.0:
            h = hh * 0.5
            if h < 1e-13 * max(1.0, w):
                return np.nan, nev, nmin
            continue
        total += dph
        rate = dph / hh
        if r_prev < 0.0 and r_prev < r_prev2 and r_prev <= rate and nmin < mins.size:
            mins[nmin] = complex(sigma - 1.0 / r_prev, w_prev)
            nmin += 1
        r_prev2 = r_prev
        r_prev = rate
        w_prev = w + 0.5 * hh
        w += hh
        fw = fn
        dlt = 1e-7 * max(1.0, abs(complex(sigma, w)))
        fd = loop_cert(complex(sigma, w + dlt), sigma, P)
        nev += 1
        hloc = (np.pi / 4.0) / max(abs(fd - fw) / (dlt * abs(fw)), 1e-300)
        if abs(dph) < np.pi / 16:
            h = hh * 2.0
        else:
            h = hh
    if r_prev < 0.0 and r_prev < r_prev2 and nmin < mins.size:
        mins[nmin] = complex(sigma - 1.0 / r_prev, w_prev)
        nmin += 1
    s_end = complex(sigma, w)
    rem = (np.pi - 2.0 * cmath.phase(s_end)) - cmath.phase(fw / (s_end * s_end))
    cnt = 1.0 - (total + rem) / np.pi
    k = np.floor(cnt + 0.5)
    if abs(cnt - k) > 0.1:
        return np.nan, nev, nmin
    return k, nev, nmin


@numba.njit(**_NB)
def nb_sweep(sigma, co, A1, G1, Kx, Kd, delay, hcap, maxeval, mins):
    """`_sweep_p` on χ of the state-feedback loop. Returns (count, evaluations, number of seeds)."""
    return _sweep_p(sigma, (co, A1, G1, Kx, Kd, delay), hcap, maxeval, mins)


@numba.njit(**_NB)
def nb_count_right(sigma, co, A1, G1, Kx, Kd, delay, hcap, maxeval):
    """Count of the roots of χ with Re s > σ (:func:`nb_sweep` without the seeds). Returns (count, evaluations)."""
    mins = np.empty(0, dtype=np.complex128)
    cnt, nev, _ = nb_sweep(sigma, co, A1, G1, Kx, Kd, delay, hcap, maxeval, mins)
    return cnt, nev


@numba.njit(**_NB)
def _find_rightmost_p(seeds, P, hcap, maxeval, sigma_floor):
    """Rightmost root of the loop in ``P`` without a matrix: Newton from ``seeds``, then argument-principle sweeps.

    1. Polish the seeds (the reduced eigenvalues) by Newton; the best is the candidate.
    2. Sweep the line Re s = max(candidate + η, σ_floor) (σ_floor keeps |e^{-s/c}| moderate).
       If roots lie right of it, Newton from the minima of |χ| along the line finds them; the
       rightmost becomes the candidate; repeat.
    3. Stop when the line through candidate + η holds no root to its right (certified).

    Returns (max_real, max_imag, status, evaluations): status 0 certified, 1 a sweep was
    inconclusive, 2 roots right of the line that no sweep seed reached, 3 nothing converged.
    """
    best = complex(np.nan, np.nan)
    found = False
    nev = 0
    for k in range(seeds.size):
        r, ok, k1 = _newton_p(seeds[k], P, 40)
        nev += k1
        if ok and ((not found) or r.real > best.real):
            best = r
            found = True
    mins = np.empty(128, dtype=np.complex128)
    for _it in range(12):
        target = best.real + 1e-6 * max(1.0, abs(best)) if found else sigma_floor
        line = max(target, sigma_floor)
        cnt, k, nmin = _sweep_p(line, P, hcap, maxeval, mins)
        nev += k
        if np.isnan(cnt):
            return best.real, abs(best.imag), 1, nev
        if cnt == 0:
            if found and line == target:
                return best.real, abs(best.imag), 0, nev
            if not found:
                return np.nan, np.nan, 3, nev
            # nothing right of the floor and the candidate lies left of it: certify on its own line
            cnt2, k2, nmin = _sweep_p(target, P, hcap, maxeval, mins)
            nev += k2
            if np.isnan(cnt2):
                return best.real, abs(best.imag), 1, nev
            if cnt2 == 0:
                return best.real, abs(best.imag), 0, nev
            line = target
        improved = False
        # seeds from the phase-rate minima (counted roots), nearest first (a sharp phase drop
        # means a root close to the line); near the real axis also a real seed. Stop once the
        # distinct roots found right of the line account for the whole count.
        order = np.argsort(mins[:nmin].real)
        got = np.empty(nmin * 2 + 1, dtype=np.complex128)
        ngot = 0
        counted = 0.0
        for jj in range(nmin):
            j = order[jj]
            for real in (False, True):
                s0 = mins[j]
                if real:
                    if s0.imag > s0.real - line:
                        continue
                    s0 = complex(s0.real, 0.0)
                r, ok, k1 = _newton_p(s0, P, 30)
                nev += k1
                if not (ok and r.real > line):
                    continue
                r = complex(r.real, abs(r.imag))
                new = True
                for q in range(ngot):
                    if abs(got[q] - r) <= 1e-8 * max(1.0, abs(r)):
                        new = False
                        break
                if not new:
                    continue
                got[ngot] = r
                ngot += 1
                counted += 1.0 if r.imag == 0.0 else 2.0
                if (not found) or r.real > best.real:
                    best = r
                    found = True
                    improved = True
            if counted >= cnt:
                break
        if not improved:
            return best.real, abs(best.imag), 2, nev
    return best.real, abs(best.imag), 2, nev


@numba.njit(**_NB)
def nb_find_rightmost(seeds, co, A1, G1, Kx, Kd, delay, hcap, maxeval, sigma_floor):
    """`_find_rightmost_p` on χ of the state-feedback loop (the chart kernel)."""
    return _find_rightmost_p(seeds, (co, A1, G1, Kx, Kd, delay), hcap, maxeval, sigma_floor)


@numba.njit(**_NB)
def nb_rightmost(ev, nseed, co, A1, G1, Kx, Kd, delay, hcap, maxeval):
    """Rightmost root of χ from route-1 seeds, certified by the argument principle.

    Seeds (Im ≥ 0) are polished by Newton in order of decreasing real part until one
    converges; the count of roots right of it must be zero. If not, up to ``nseed`` seeds are
    polished, the rightmost polished root is taken and certified again.

    Returns (max_real, max_imag, status, evaluations): status 0 certified, 1 certificate
    inconclusive, 2 roots missed (the argument principle counts roots right of the best one),
    3 no seed converged.
    """
    order = np.argsort(-ev.real)
    best = complex(np.nan, np.nan)
    found = False
    taken = 0
    pos = 0
    nev = 0
    status = 3
    for phase in range(2):
        limit = 1 if phase == 0 else nseed
        while pos < order.size and taken < nseed:
            e = ev[order[pos]]
            pos += 1
            if e.imag < 0:
                continue
            taken += 1
            r, ok = nb_newton(e, co, A1, G1, Kx, Kd, delay, 40)
            if ok and ((not found) or r.real > best.real):
                best = r
                found = True
            if phase == 0 and found and taken >= limit:
                break
        if not found:
            return np.nan, np.nan, 3, nev
        eta = 1e-6 * max(1.0, abs(best))
        cnt, k = nb_count_right(best.real + eta, co, A1, G1, Kx, Kd, delay, hcap, maxeval)
        nev += k
        if np.isnan(cnt):
            status = 1
        elif cnt > 0:
            status = 2
        else:
            return best.real, abs(best.imag), 0, nev
        if pos >= order.size or taken >= nseed:
            break
    return best.real, abs(best.imag), status, nev


@numba.njit(**_NB)
def nb_chart_core(co, A1, G1, A2, G2, F, closed, delay):
    """Reduced model and certified rightmost root of one chart cell (compiled part of ``chart_cell``).

    ``F`` is the gain (ignored unless ``closed``); with ``delay`` > 0 the delayed state enters
    through :math:`K_d = G_2F`. Returns (max_real, max_imag, status, C1, C2, reduced
    eigenvalue 1, reduced eigenvalue 2); status as :func:`nb_find_rightmost`.
    """
    # C̃_i(0) = H_i(0)
    D1, H1 = _nb_axle(0j, co, 0)
    D2, H2 = _nb_axle(0j, co, 1)
    C1 = (H1 / D1).real
    C2 = (H2 / D2).real
    GC = np.empty((2, 2))
    for r in range(2):
        GC[r, 0] = G1[r, 0] * C1
        GC[r, 1] = G1[r, 1] * C2
    Ared = A1 + GC @ A2
    Kx = A2.copy()
    Kd = np.zeros((2, 2))
    dd = 0.0
    if closed:
        GF = G2 @ F
        Ared = Ared + GC @ GF
        if delay > 0.0 and np.any(F != 0.0):
            Kd = GF
            dd = delay
        else:
            Kx = A2 + GF
    tr = Ared[0, 0] + Ared[1, 1]
    det = Ared[0, 0] * Ared[1, 1] - Ared[0, 1] * Ared[1, 0]
    disc = cmath.sqrt(complex(tr * tr / 4.0 - det, 0.0))
    e1 = tr / 2.0 + disc
    e2 = tr / 2.0 - disc
    seeds = np.empty(2, dtype=np.complex128)
    seeds[0] = e1
    seeds[1] = e2
    cmin = min(co[0, 0], co[1, 0])
    hcap = 2.0 * np.pi * cmin / 16.0
    if dd > 0.0:
        hcap = min(hcap, 2.0 * np.pi / dd / 16.0)
    mr, mi, st, _nev = nb_find_rightmost(seeds, co, A1, G1, Kx, Kd, dd, hcap, 200000, -2.0 * cmin)
    return mr, mi, st, C1, C2, e1, e2


@numba.njit(**_NB)
def nb_observed_core(seeds, P):
    """Certified rightmost root of the observer-based loop in ``P`` (an `ObservedBlock`).

    The same route as `nb_chart_core`: Newton from ``seeds`` (the separation prediction),
    argument-principle sweeps of det 𝓜/(s + ω₀)² with the tail bound of
    `_nb_tail_bound_observed`, steps capped at 2πc_min/16 (and
    2π/(16δ_U)), lines no further left than −2c_min.

    Returns (max_real, max_imag, status, evaluations); status as `nb_find_rightmost`.
    """
    cmin = min(P.co[0, 0], P.co[1, 0])
    hcap = 2.0 * np.pi * cmin / 16.0
    if P.delay > 0.0:
        hcap = min(hcap, 2.0 * np.pi / P.delay / 16.0)
    return _find_rightmost_p(seeds, P, hcap, 200000, -2.0 * cmin)
