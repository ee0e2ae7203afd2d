r"""The φ-functions of the steady bristle profile and the exact transfer functions: one home.

.. math::

    \varphi_0(x) = e^{-x}, \qquad
    \varphi_k(x) = \sum_{j \ge 0} \frac{(-x)^j}{(j+k)!}, \qquad
    \varphi_{k+1}(x) = \frac{1/k! - \varphi_k(x)}{x},

so :math:`\varphi_1(x) = (1 - e^{-x})/x` (the steady profile
:math:`\hat z(\xi) = k\,\xi\,\varphi_1(a\xi)` of Lemma ``prop:pass``) and
:math:`\varphi_2(x) = (x - 1 + e^{-x})/x^2`; :math:`\varphi_k' = k\varphi_{k+1} - \varphi_k`.

The numpy functions (real or complex arrays, dtype kept) and their scalar twins for the
compiled kernels (:func:`phi1_scalar`, :func:`phi12_scalar`) live side by side here and are
tested against each other (``tests/test_special.py``). The scalar twins are plain Python with
scalar arithmetic only: the kernels compile them with numba where they are used
(``schemes/_physics.py``, ``spectra/kernels.py``), so importing this module does not load
numba. Every other module reads them from here.
"""

from __future__ import annotations

import cmath
import math

import numpy as np

__all__ = ["phik", "phi1", "dphi1", "phik_divdiff", "phi1_scalar", "phi12_scalar"]

#: |x| below which the series is summed (the recurrence cancels there)
_SERIES_R = 2.0
#: series terms: 2^34/35! < 1e-29, far below round-off for k ≥ 1
_SERIES_TERMS = 34
_GL24 = np.polynomial.legendre.leggauss(24)
_INV_FACT = np.array([1.0 / math.factorial(j) for j in range(40)])


def _terms(r: float, k: int) -> int:
    """Series terms for |x| ≤ r: until r^j k!/(j+k)! < 1e-17 (at most :data:`_SERIES_TERMS`)."""
    j, t = 0, 1.0
    while t > 1e-17 and j < _SERIES_TERMS:
        j += 1
        t *= r / (j + k)
    return j + 1


def _series(x, k):
    """Σ_j (-x)^j/(j+k)! (converges fast for |x| < 2), with as many terms as round-off needs."""
    acc = np.zeros_like(x)
    term = np.full_like(x, 1.0 / math.factorial(k))
    for j in range(_terms(float(np.max(np.abs(x))), k)):
        acc = acc + term
        term = term * (-x) / (j + k + 1)
    return acc


def phik(x, k: int):
    r""":math:`\varphi_k(x)` for real or complex x (dtype kept), k ≥ 0, stable everywhere.

    The series is used for |x| < 2, the recurrence from ``expm1`` beyond.

    Parameters
    ----------
    x : array_like
        Real or complex argument.
    k : int
        Order, ≥ 0.
    """
    x = np.asarray(x)
    x = x.astype(complex if np.iscomplexobj(x) else float)
    if k == 0:
        return np.exp(-x)
    out = np.empty_like(x)
    small = np.abs(x) < _SERIES_R
    if np.any(small):
        out[small] = _series(x[small], k)
    big = ~small
    if np.any(big):
        xb = x[big]
        v = -np.expm1(-xb) / xb
        for j in range(1, k):
            v = (1.0 / math.factorial(j) - v) / xb
        out[big] = v
    return out


def phi1(x):
    r""":math:`\varphi_1(x) = (1 - e^{-x})/x`, stable at x → 0 (numpy).

    For real x the closed form with ``expm1`` is exact to round-off for every x ≠ 0 (and 1 at
    x = 0), so no series is needed; complex x goes through :func:`phik`.
    """
    x = np.asarray(x)
    if np.iscomplexobj(x):
        return phik(x, 1)
    x = x.astype(float)
    out = np.ones_like(x)
    nz = x != 0
    out[nz] = -np.expm1(-x[nz]) / x[nz]
    return out


def dphi1(x):
    r""":math:`\varphi_1'(x) = \varphi_2(x) - \varphi_1(x) = (e^{-x}(1+x) - 1)/x^2`, stable at x → 0.

    Real x: the series below |x| = 1/2 (where the closed form cancels), the closed form beyond.
    """
    x = np.asarray(x)
    if np.iscomplexobj(x):
        return phik(x, 2) - phik(x, 1)
    x = x.astype(float)
    out = np.empty_like(x)
    small = np.abs(x) < 0.5
    if np.any(small):
        # φ1' = Σ_j (-x)^j [1/(j+2)! − 1/(j+1)!] = −Σ_j (j+1)(-x)^j/(j+2)!, one series
        xs = x[small]
        acc = np.zeros_like(xs)
        power = np.ones_like(xs)
        for j in range(_terms(0.5, 2)):
            acc -= (j + 1) / math.factorial(j + 2) * power
            power = power * (-xs)
        out[small] = acc
    xl = x[~small]
    out[~small] = (np.exp(-xl) * (1.0 + xl) - 1.0) / (xl * xl)
    return out


def _dphik(x, k):
    return k * phik(x, k + 1) - phik(x, k)


def phik_divdiff(x0, x1, k: int):
    r"""Divided difference :math:`\varphi_k[x_0, x_1] = (\varphi_k(x_1) - \varphi_k(x_0))/(x_1 - x_0)`.

    Evaluated without cancellation: when :math:`|x_1 - x_0| \le \max(1, |x_0|/2)` by the
    mean-value integral :math:`\int_0^1\varphi_k'(x_0 + t(x_1 - x_0))\,dt` (24-point
    Gauss–Legendre, exact to round-off on that range), otherwise directly; the limit
    :math:`x_1 = x_0` gives :math:`\varphi_k'(x_0)`.
    """
    x0, x1 = np.broadcast_arrays(np.asarray(x0, dtype=complex), np.asarray(x1, dtype=complex))
    x0 = x0.copy()
    x1 = x1.copy()
    h = x1 - x0
    out = np.empty(x0.shape, dtype=complex)
    near = np.abs(h) <= np.maximum(1.0, 0.5 * np.abs(x0))
    if np.any(near):
        t, w = _GL24
        t = 0.5 * (t + 1.0)
        w = 0.5 * w
        pts = x0[near][..., None] + t * h[near][..., None]
        out[near] = np.sum(w * _dphik(pts, k), axis=-1)
    far = ~near
    if np.any(far):
        out[far] = (phik(x1[far], k) - phik(x0[far], k)) / h[far]
    return out


# ------------------------------------------------------------------------------------------
# scalar twins (compiled by the kernels that use them)
# ------------------------------------------------------------------------------------------


def phi1_scalar(x):
    r""":math:`\varphi_1(x)` for a real scalar (twin of :func:`phi1`, compiled in the kernels).

    Three series terms below |x| = 1e-5 (truncation < 5e-17), ``expm1`` beyond.
    """
    if abs(x) < 1e-5:
        return 1.0 - 0.5 * x + x * x / 6.0
    return -math.expm1(-x) / x


def phi12_scalar(x):
    r"""(:math:`\varphi_1(x)`, :math:`\varphi_2(x)`) for a complex scalar (twin of :func:`phik`, compiled by kernels).

    Horner on the series for |x| < 1 (as many terms as round-off needs), closed form beyond.
    """
    ax = abs(x)
    if ax < 1.0:
        # terms needed: |x|^K/(K+1)! < 1e-17
        K = 2
        t = ax * ax / 6.0
        while t > 1e-17 * 0.5 and K < 30:
            K += 1
            t = t * ax / (K + 1)
        mx = -x
        a1 = _INV_FACT[K + 1] + 0j
        a2 = _INV_FACT[K + 2] + 0j
        for j in range(K - 1, -1, -1):
            a1 = a1 * mx + _INV_FACT[j + 1]
            a2 = a2 * mx + _INV_FACT[j + 2]
        return a1, a2
    e = cmath.exp(-x)
    p1 = (1.0 - e) / x
    p2 = (1.0 - p1) / x
    return p1, p2
