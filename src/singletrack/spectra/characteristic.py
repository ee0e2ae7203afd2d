r"""Route 2: the exact characteristic function of the linearized ODE-PDE (``docs/spectrum.md``).

Laplace-transforming the linearized tire PDE (:mod:`singletrack.linearization`) with zero
initial data gives, per axle, the nonlocal ODE in ξ

.. math::

    Z' = -qZ + \Gamma + f(\xi)A, \qquad Z(0) = 0, \qquad q = s/c + a^*,

where :math:`A = \delta\hat\alpha(s)` and :math:`\Gamma = \delta\hat\gamma(s)` does not depend on
ξ. Its solution is :math:`Z = \Gamma\,\Phi_q + A\,Y` with

.. math::

    \Phi_q(\xi) = \xi\,\varphi_1(q\xi), \qquad
    Y(\xi) = a'k\,\xi^2\,\varphi_1[a^*\xi,\ q\xi],

:math:`\varphi_1(x) = (1 - e^{-x})/x` and :math:`\varphi_1[x_0, x_1]` its divided difference
(``Y`` answers the forcing :math:`f = -a'z^*`, :math:`z^* = k\xi\varphi_1(a^*\xi)`). The
source equation :math:`\Gamma = g_P P + g_1 Z(1) + g_D P' + g_\alpha A` closes to
:math:`\Gamma = A\,N/D` and the force to :math:`\delta F = H(s)A`, :math:`H = \hat H/D` with

.. math::

    D &= 1 - g_PJ_0 - g_1\varphi_1(q) - g_DJ_0', &
    N &= g_\alpha + g_PJ_Y + g_1Y(1) + g_DJ_Y', \\
    \hat H &= (F_PJ_Y + F_1Y(1) + F_DJ_Y' + F_\alpha)D + (F_PJ_0 + F_1\varphi_1(q) + F_DJ_0')N,

:math:`J_0 = \int\bar p\,\Phi_q`, :math:`J_0' = \int\bar p'\Phi_q`, :math:`J_Y = \int\bar pY`,
:math:`J_Y' = \int\bar p'Y`. For uniform pressure :math:`J_0 = \varphi_2(q)`,
:math:`J_Y = a'k\,\varphi_2[a^*, q]`, :math:`J_0' = J_Y' = 0`, with
:math:`\varphi_2(x) = (x - 1 + e^{-x})/x^2`; for other pressures the integrals are Gauss–Legendre
quadratures to round-off. All of :math:`D, N, \hat H` are entire in s (the :math:`1/s`
singularities of the closed forms are removable and are removed by the series of
:math:`\varphi_k`), and so is

.. math::

    \chi(s) = D_1D_2\det T - \hat H_1D_2R_{00} - \hat H_2D_1R_{11} + \hat H_1\hat H_2\det G_1\det M,

with :math:`T = sI - A_1`, :math:`M = K_x + K_de^{-s\delta_U}`, :math:`R = M\operatorname{adj}(T)G_1`.
:math:`\chi = D_1D_2\,\Delta` where
:math:`\Delta(s) = \det(sI - A_1 - G_1H(s)(A_2 + G_2Fe^{-s\delta_U}))` is the characteristic function
of the issue; χ has no poles, so its zeros are exactly the eigenvalues (also where a tire pole
:math:`D_i = 0` would cancel in Δ).
"""

from __future__ import annotations

import cmath
import math

import numba
import numpy as np

from ..linearization import AxleLinearization, LinearizedSystem
from ..special import nb_phi12, phik, phik_divdiff
from ..tire.pressure import gauss_legendre_panels

_NB = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")

__all__ = ["axle_terms", "transfer_function", "characteristic_entire",
           "characteristic_function", "newton_root", "polish_roots", "delay_polynomial"]

# ------------------------------------------------------------------------------------------
# per-axle transfer function
# ------------------------------------------------------------------------------------------


def _quadrature_rule(ax: AxleLinearization, qmax: float):
    """Composite Gauss–Legendre on [0, 1], panels fine enough for e^{-qξ} with |q| ≤ qmax."""
    pr = ax.axle.pressure
    npan = int(min(200, max(1, math.ceil((qmax + ax.a) / 6.0))))
    breaks = np.linspace(0.0, 1.0, npan + 1)
    extra = pr.breakpoints()
    if extra is not None:
        breaks = np.unique(np.concatenate([breaks, np.asarray(extra, dtype=float)]))
    nodes, w = gauss_legendre_panels(breaks, 24)
    return nodes, w


def axle_terms(ax: AxleLinearization, s, *, quadrature: bool | None = None):
    r"""(D, N, Ĥ) of one axle at the Laplace variables ``s`` (module docstring).

    Parameters
    ----------
    ax : AxleLinearization
    s : array_like complex
    quadrature : bool, optional
        Force (True) or forbid (False) the quadrature path; default: closed form for uniform
        pressure, quadrature otherwise.
    """
    s = np.asarray(s, dtype=complex)
    q = s / ax.c + ax.a
    use_quad = (not ax.uniform) if quadrature is None else quadrature
    forced = ax.forced
    ak = ax.da * ax.k
    if not use_quad:
        J0 = phik(q, 2)
        J0d = np.zeros_like(q)
        E1 = phik(q, 1)
        if forced:
            JY = ak * phik_divdiff(ax.a, q, 2)
            Y1 = ak * phik_divdiff(ax.a, q, 1)
        else:
            JY = np.zeros_like(q)
            Y1 = np.zeros_like(q)
        JYd = np.zeros_like(q)
    else:
        qmax = float(np.max(np.abs(q))) if q.size else 0.0
        nodes, w = _quadrature_rule(ax, qmax)
        pr = ax.axle.pressure
        wp = w * pr.p(nodes)
        wd = w * pr.dp(nodes)
        qx = q[..., None] * nodes
        Phi = nodes * phik(qx, 1)
        J0 = Phi @ wp
        J0d = Phi @ wd
        E1 = phik(q, 1)
        if forced:
            Y = ak * nodes**2 * phik_divdiff(ax.a * nodes, qx, 1)
            JY = Y @ wp
            JYd = Y @ wd
            Y1 = ak * phik_divdiff(ax.a, q, 1)
        else:
            JY = JYd = Y1 = np.zeros_like(q)
    D = 1.0 - ax.gP * J0 - ax.g1 * E1 - ax.gD * J0d
    N = ax.galpha + ax.gP * JY + ax.g1 * Y1 + ax.gD * JYd
    hG = ax.FP * J0 + ax.F1 * E1 + ax.FD * J0d
    hA = ax.FP * JY + ax.F1 * Y1 + ax.FD * JYd + ax.Falpha
    return D, N, hA * D + hG * N


def transfer_function(ax: AxleLinearization, s, **kw):
    r"""Tire transfer function :math:`H(s) = \delta\hat F/\delta\hat\alpha` [N/rad].

    :math:`H(0) = \tilde C(\alpha^*)`, the cornering stiffness of ``eq:matrixCorn``.
    """
    D, _, Hh = axle_terms(ax, s, **kw)
    return Hh / D


def vehicle_det(s, D1, H1, D2, H2, z, A1, G1, Kx, Kd):
    r"""The one formula of :math:`\chi = D_1D_2\det(sI - A_1 - G_1\,\mathrm{diag}(H_i/D_i)\,M)`.

    :math:`M = K_x + K_d z` with the delay factor :math:`z = e^{-s\delta_U}`; ``D_i``, ``H_i``
    are the per-axle terms (``H_i/D_i`` is the tire transfer function). Written with scalar
    arithmetic only, so numpy runs it on arrays of ``s`` (:func:`characteristic_entire`) and numba
    compiles the same source for the kernels (``_nb_vehicle_det``, used by :func:`nb_chi`).
    """
    m00 = Kx[0, 0] + Kd[0, 0] * z
    m01 = Kx[0, 1] + Kd[0, 1] * z
    m10 = Kx[1, 0] + Kd[1, 0] * z
    m11 = Kx[1, 1] + Kd[1, 1] * z
    t00 = s - A1[0, 0]
    t01 = -A1[0, 1]
    t10 = -A1[1, 0]
    t11 = s - A1[1, 1]
    det_t = t00 * t11 - t01 * t10
    # adj(T) G1
    a00 = t11 * G1[0, 0] - t01 * G1[1, 0]
    a01 = t11 * G1[0, 1] - t01 * G1[1, 1]
    a10 = -t10 * G1[0, 0] + t00 * G1[1, 0]
    a11 = -t10 * G1[0, 1] + t00 * G1[1, 1]
    r00 = m00 * a00 + m01 * a10
    r11 = m10 * a01 + m11 * a11
    det_m = m00 * m11 - m01 * m10
    det_g = G1[0, 0] * G1[1, 1] - G1[0, 1] * G1[1, 0]
    return D1 * D2 * det_t - H1 * D2 * r00 - H2 * D1 * r11 + H1 * H2 * det_g * det_m


def _vehicle_det(lin: LinearizedSystem, s, terms, z=None):
    s = np.asarray(s, dtype=complex)
    (D1, _, H1), (D2, _, H2) = terms
    if z is None:
        z = np.exp(-s * lin.delay) if lin.delayed else np.zeros_like(s)
    return vehicle_det(s, D1, H1, D2, H2, z, lin.A1, lin.G1, lin.Kx, lin.Kd)


def characteristic_entire(lin: LinearizedSystem, s, **kw):
    r"""The entire characteristic function :math:`\chi(s) = D_1D_2\Delta(s)` (module docstring)."""
    s = np.asarray(s, dtype=complex)
    terms = [axle_terms(ax, s, **kw) for ax in lin.axles]
    return _vehicle_det(lin, s, terms)


def characteristic_function(lin: LinearizedSystem, s, **kw):
    r""":math:`\Delta(s) = \det(sI - A_1 - G_1H(s)(A_2 + G_2Fe^{-s\delta_U}))`."""
    s = np.asarray(s, dtype=complex)
    terms = [axle_terms(ax, s, **kw) for ax in lin.axles]
    return _vehicle_det(lin, s, terms) / (terms[0][0] * terms[1][0])


def delay_polynomial(lin: LinearizedSystem, s):
    r"""Coefficients :math:`(c_0, c_1, c_2)` with :math:`\chi(s; z) = c_0 + c_1z + c_2z^2`, :math:`z = e^{-s\delta_U}`.

    χ is quadratic in the delay factor z (2×2 determinant, z in one factor of each entry);
    it is evaluated at z = 0, 1, −1 and the quadratic read off. Needs a gain.
    """
    from dataclasses import replace

    s = np.asarray(s, dtype=complex)
    lin_d = replace(lin, delay=max(lin.delay, 1.0))  # Kd = G2 F (the delay value itself is unused here)
    terms = [axle_terms(ax, s) for ax in lin_d.axles]
    p0 = _vehicle_det(lin_d, s, terms, z=np.zeros_like(s))
    p1 = _vehicle_det(lin_d, s, terms, z=np.ones_like(s))
    pm = _vehicle_det(lin_d, s, terms, z=-np.ones_like(s))
    c1 = 0.5 * (p1 - pm)
    c2 = 0.5 * (p1 + pm) - p0
    return p0, c1, c2


# ------------------------------------------------------------------------------------------
# Newton polishing
# ------------------------------------------------------------------------------------------


def _deriv4(f, s, h):
    """f'(s) from four points on a circle of radius h (error O(h^4) for analytic f)."""
    hs = np.asarray(h)[..., None] * np.array([1.0, 1j, -1.0, -1j])
    vals = f(s[..., None] + hs)
    return np.sum(vals / hs, axis=-1) / 4.0


def newton_root(f, s0, *, tol: float = 1e-14, maxiter: int = 60, scale: float = 1.0):
    """Newton's method for an analytic ``f`` (vectorized) from seeds ``s0``.

    Real seeds stay real (f is real on the real axis). Returns (roots, converged, iterations).
    """
    s = np.atleast_1d(np.asarray(s0, dtype=complex)).copy()
    real = s.imag == 0
    conv = np.zeros(s.shape, dtype=bool)
    its = np.zeros(s.shape, dtype=int)
    active = np.ones(s.shape, dtype=bool)
    for it in range(maxiter):
        if not np.any(active):
            break
        sa = s[active]
        h = 1e-4 * np.maximum(scale, np.abs(sa))
        with np.errstate(all="ignore"):
            fa = f(sa)
            da = _deriv4(f, sa, h)
            step = fa / da
        bad = ~np.isfinite(step)
        step[bad] = 0.0
        # limit the step to keep Newton in the basin it started in
        lim = 0.5 * np.maximum(scale, np.abs(sa))
        big = np.abs(step) > lim
        step[big] = step[big] / np.abs(step[big]) * lim[big]
        snew = sa - step
        snew[real[active]] = snew[real[active]].real
        done = (np.abs(step) <= tol * np.maximum(scale, np.abs(snew))) | (fa == 0)
        idx = np.flatnonzero(active)
        s[idx] = snew
        its[idx] = it + 1
        conv[idx[done & ~bad]] = True
        active[idx[done | bad]] = False
    return s, conv, its


def polish_roots(lin: LinearizedSystem, seeds, *, scale: float | None = None, max_move: float = 0.05,
                 **kw):
    """Polish eigenvalue seeds by Newton on χ(s). Returns (roots, ok) with ok per seed.

    A seed is polished only if Newton converges and moves it by at most
    ``max_move``·max(scale, |seed|) (a jump means it fell into another root's basin, or the
    seed was spurious); otherwise ``ok`` is False and the seed is returned unchanged.
    Conjugate pairs are polished once.
    """
    seeds = np.asarray(seeds, dtype=complex)
    if scale is None:
        scale = 1.0
    f = lambda s: characteristic_entire(lin, s, **kw)  # noqa: E731
    up = seeds.imag >= 0
    roots = seeds.copy()
    ok = np.zeros(seeds.shape, dtype=bool)
    if np.any(up):
        r, conv, _ = newton_root(f, seeds[up], scale=scale)
        moved = np.abs(r - seeds[up]) <= max_move * np.maximum(scale, np.abs(seeds[up]))
        good = conv & moved
        rr = np.where(good, r, seeds[up])
        roots[up] = rr
        ok[up] = good
    lo = np.flatnonzero(~up)
    if lo.size:
        # match each lower seed with the polished conjugate of its partner
        for j in lo:
            cand = np.flatnonzero(up)
            if cand.size:
                m = cand[np.argmin(np.abs(seeds[cand] - np.conj(seeds[j])))]
                if abs(seeds[m] - np.conj(seeds[j])) <= 1e-6 * max(scale, abs(seeds[j])):
                    roots[j] = np.conj(roots[m])
                    ok[j] = ok[m]
                    continue
            r, conv, _ = newton_root(f, np.conj(seeds[j:j + 1]), scale=scale)
            good = bool(conv[0]) and abs(r[0] - np.conj(seeds[j])) <= max_move * max(scale, abs(seeds[j]))
            roots[j] = np.conj(r[0]) if good else seeds[j]
            ok[j] = good
    return roots, ok


# ------------------------------------------------------------------------------------------
# compiled kernel for the stability chart: uniform pressure, no ξ-dependent forcing (α* = 0)
# ------------------------------------------------------------------------------------------
#
# Axle coefficients are packed as co[i] = [c, a, gP, g1, galpha, FP, F1, Falpha]; for uniform
# pressure p' = 0, so g_D and F_D never act. The vehicle enters as A1, G1, Kx, Kd and δ_U.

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
def nb_newton_it(s0, co, A1, G1, Kx, Kd, delay, maxiter):
    """Newton on χ with a 4-point derivative; real seeds stay real. Returns (root, converged, χ evaluations)."""
    s = s0
    real = s0.imag == 0.0
    nev = 0
    for _ in range(maxiter):
        h = 1e-4 * max(1.0, abs(s))
        f = nb_chi(s, co, A1, G1, Kx, Kd, delay)
        nev += 5
        if f == 0:
            return s, True, nev
        d = (nb_chi(s + h, co, A1, G1, Kx, Kd, delay) - nb_chi(s - h, co, A1, G1, Kx, Kd, delay)
             - 1j * (nb_chi(s + 1j * h, co, A1, G1, Kx, Kd, delay)
                     - nb_chi(s - 1j * h, co, A1, G1, Kx, Kd, delay))) / (4.0 * h)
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
def nb_newton(s0, co, A1, G1, Kx, Kd, delay, maxiter):
    """Newton on χ (:func:`nb_newton_it` without the count). Returns (root, converged)."""
    s, ok, _ = nb_newton_it(s0, co, A1, G1, Kx, Kd, delay, maxiter)
    return s, ok


@numba.njit(**_NB)
def _nb_tail_bound(sigma, w, co, A1, G1, Kx, Kd, delay):
    """Upper bound of |χ/s² − 1| on s = σ + iω (``docs/spectrum.md``, chart kernel)."""
    s_abs = (sigma * sigma + w * w) ** 0.5
    bD = np.zeros(2)
    bH = np.zeros(2)
    for i in range(2):
        c = co[i, 0]
        E = np.exp(-(sigma / c + co[i, 1]))
        rho = max(w / c, 1e-300)
        B1 = (1.0 + E) / rho
        B2 = (rho + 1.0 + E) / (rho * rho)
        bD[i] = abs(co[i, 2]) * B2 + abs(co[i, 3]) * B1
        bH[i] = abs(co[i, 7]) * (1.0 + bD[i]) + abs(co[i, 4]) * (abs(co[i, 5]) * B2 + abs(co[i, 6]) * B1)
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


@numba.njit(**_NB)
def nb_sweep(sigma, co, A1, G1, Kx, Kd, delay, hcap, maxeval, mins):
    """Argument-principle count of the roots of χ with Re s > σ, and seeds from the sweep.

    The phase of χ(σ + iω) is tracked from ω = 0 with steps that change it by less than π/4
    and its modulus by less than a factor e (halving otherwise; steps at most ``hcap``); the
    sweep stops where the bound of :func:`_nb_tail_bound` is below 1/2 and reads the rest of
    the phase off the s² asymptote: :math:`N = 1 - \\Delta\\arg\\chi/\\pi`.

    A simple root r = σ + d + iω_r right of the line (d > 0) turns the phase clockwise by π,
    at the rate :math:`-d/(d^2 + (\\omega - \\omega_r)^2)`; every local minimum of the phase rate
    below zero therefore marks a counted root, and :math:`\\sigma + 1/|\\text{rate}| + i\\omega` is a
    seed for it. The seeds go into ``mins`` (complex).

    Returns (count, evaluations, number of seeds); count is NaN if it cannot be established.
    """
    wend = 1.0
    for _ in range(200):
        if _nb_tail_bound(sigma, wend, co, A1, G1, Kx, Kd, delay) < 0.5:
            break
        wend *= 1.5
    f0 = nb_chi(complex(sigma, 0.0), co, A1, G1, Kx, Kd, delay)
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
    fd = nb_chi(complex(sigma, dlt), co, A1, G1, Kx, Kd, delay)
    nev += 1
    hloc = (np.pi / 4.0) / max(abs(fd - fw) / (dlt * abs(fw)), 1e-300)
    while w < wend:
        hh = min(h, hcap, hloc, wend - w)
        fn = nb_chi(complex(sigma, w + hh), co, A1, G1, Kx, Kd, delay)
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
        fd = nb_chi(complex(sigma, w + dlt), co, A1, G1, Kx, Kd, delay)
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
def nb_count_right(sigma, co, A1, G1, Kx, Kd, delay, hcap, maxeval):
    """Count of the roots of χ with Re s > σ (:func:`nb_sweep` without the seeds). Returns (count, evaluations)."""
    mins = np.empty(0, dtype=np.complex128)
    cnt, nev, _ = nb_sweep(sigma, co, A1, G1, Kx, Kd, delay, hcap, maxeval, mins)
    return cnt, nev


@numba.njit(**_NB)
def nb_find_rightmost(seeds, co, A1, G1, Kx, Kd, delay, hcap, maxeval, sigma_floor):
    """Rightmost root of χ without a matrix: Newton from ``seeds``, then argument-principle sweeps.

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
        r, ok, k1 = nb_newton_it(seeds[k], co, A1, G1, Kx, Kd, delay, 40)
        nev += k1
        if ok and ((not found) or r.real > best.real):
            best = r
            found = True
    mins = np.empty(128, dtype=np.complex128)
    for _it in range(12):
        target = best.real + 1e-6 * max(1.0, abs(best)) if found else sigma_floor
        line = max(target, sigma_floor)
        cnt, k, nmin = nb_sweep(line, co, A1, G1, Kx, Kd, delay, hcap, maxeval, mins)
        nev += k
        if np.isnan(cnt):
            return best.real, abs(best.imag), 1, nev
        if cnt == 0:
            if found and line == target:
                return best.real, abs(best.imag), 0, nev
            if not found:
                return np.nan, np.nan, 3, nev
            # nothing right of the floor and the candidate lies left of it: certify on its own line
            cnt2, k2, nmin = nb_sweep(target, co, A1, G1, Kx, Kd, delay, hcap, maxeval, mins)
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
                r, ok, k1 = nb_newton_it(s0, co, A1, G1, Kx, Kd, delay, 30)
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
