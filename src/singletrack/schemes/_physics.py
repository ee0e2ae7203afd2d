r"""Numba mirror of the per-axle physics of :mod:`singletrack.model` (compiled kernels only).

The model (:class:`~singletrack.model.AxleModel`) stays the single source of the equations;
this module packs its coefficients into a flat ``float64`` array (:func:`pack_physics`) and
evaluates the same formulas inside compiled loops:

* friction laws (code 0 constant, 1 Stribeck, -1 Python callable through ``objmode``),
* pressure distributions (code 0 uniform, 1 exponential, 2 parabolic, -1 Python),
* :func:`axle_terms`: relaxation :math:`a(\alpha)`, source :math:`\gamma` and force :math:`F_y`
  (``Eq:PDEz``/``Eq:PDEzFlex``, ``eq:Fi`` with the total-derivative damping),
* :func:`vehicle_rhs` (``eq:rigid``) and the slip angles (``eq:slipAngles``),
* :func:`steady_z`: the exact steady profile :math:`\hat z = k\,\xi\,\varphi(a\xi)` (Lemma ``prop:pass``).

``tests/test_sim_physics.py`` checks every formula against :mod:`singletrack.model`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, objmode

from ..special import nb_phi1

__all__ = ["pack_physics", "NPHYS", "VEH", "register_callable", "release_callables"]

#: slots per axle, vehicle block offset, total length
AX = 24
VEH = 48
NPHYS = 64

# Python callables reachable from compiled code (objmode); id -> callable
_PY: dict[int, object] = {}
_NEXT = [1]


def register_callable(fn) -> int:
    """Register a Python callable for use in compiled kernels; returns its integer id."""
    i = _NEXT[0]
    _NEXT[0] += 1
    _PY[i] = fn
    return i


def release_callables(ids) -> None:
    for i in ids:
        _PY.pop(int(i), None)


def _call_law(idx, alpha, vx):
    return float(np.asarray(_PY[idx](alpha, vx), dtype=float))


def _call_pressure(idx, x, which):
    pr = _PY[idx]
    return np.asarray(pr.p(x) if which == 0 else pr.dp(x), dtype=np.float64).reshape(x.shape)


def _law_params(law, ids):
    code, p1, p2, p3, p4 = law.kernel_params()
    if code == -1:
        p1 = float(register_callable(law.value))
        ids.append(int(p1))
    return [float(code), p1, p2, p3, p4]


def pack_physics(model, frozen_vehicle: bool = False):
    """Flat coefficient array of a :class:`~singletrack.model.SingleTrack` for the kernels.

    Returns
    -------
    phys : ndarray (NPHYS,)
    ids : list of int
        Registered Python callables (release them with :func:`release_callables`).
    """
    from ..tire.pressure import Exponential, Parabolic, Scaled, Uniform

    ph = np.zeros(NPHYS)
    ids: list[int] = []
    for i, ax in enumerate(model.axles):
        b = AX * i
        ph[b + 0] = ax.c
        ph[b + 1] = ax.Fz
        ph[b + 2] = ax.sb0
        ph[b + 3] = ax.sb1
        ph[b + 4] = ax.sb2
        ph[b + 5] = ax.psi
        ph[b + 6] = ax.phi
        ph[b + 7] = 1.0 if ax.flexible else 0.0
        ph[b + 8] = ax.eps
        ph[b + 9] = ax.p1
        ph[b + 10:b + 15] = _law_params(ax.mu, ids)
        ph[b + 15:b + 20] = _law_params(ax.g, ids)
        pr, factor = ax.pressure, 1.0
        if isinstance(pr, Scaled) and isinstance(pr.base, (Uniform, Exponential, Parabolic)):
            pr, factor = pr.base, pr.factor
        if isinstance(pr, Uniform):
            code, prm = 0, 0.0
        elif isinstance(pr, Exponential):
            code, prm = 1, pr.decay
        elif isinstance(pr, Parabolic):
            code, prm = 2, 0.0
        else:
            code, prm, factor = -1, float(register_callable(ax.pressure)), 1.0
            ids.append(int(prm))
        ph[b + 20] = code
        ph[b + 21] = prm
        ph[b + 22] = factor
    v = model.params.vehicle
    ph[VEH + 0] = v.m
    ph[VEH + 1] = v.Iz
    ph[VEH + 2] = v.l1
    ph[VEH + 3] = v.l2
    ph[VEH + 4] = v.chi
    ph[VEH + 5] = v.vx
    ph[VEH + 6] = 1.0 if frozen_vehicle else 0.0
    return ph, ids


@njit(cache=True, error_model="numpy", inline="never")
def _py_law(idx, alpha, vx):
    with objmode(r="float64"):
        r = _call_law(idx, alpha, vx)
    return r


@njit(cache=True, error_model="numpy", inline="always")
def law_value(code, p1, p2, p3, p4, alpha, vx):
    """Friction law value: 0 constant p1; 1 Stribeck (mu_c, mu_s, v_S, delta); -1 Python id p1."""
    if code == 0.0:
        return p1
    if code == 1.0:
        x = vx * abs(alpha) / p3
        if p4 == 2.0:
            return p1 + (p2 - p1) * math.exp(-x * x)
        return p1 + (p2 - p1) * math.exp(-(x ** p4))
    return _py_law(int(p1), alpha, vx)


@njit(cache=True, error_model="numpy", inline="never")
def _py_pressure(idx, x, n, out, which):
    xx = x[:n].copy()
    with objmode(r="float64[:]"):
        r = _call_pressure(idx, xx, which)
    for j in range(n):
        out[j] = r[j]


@njit(cache=True, error_model="numpy")
def pressure_eval(ph, i, x, out, which):
    """p (which=0) or p' (which=1) of axle i at the points x (vectorized)."""
    b = AX * i
    code = ph[b + 20]
    lam = ph[b + 21]
    fac = ph[b + 22]
    n = x.shape[0]
    if code == 0.0:
        for j in range(n):
            out[j] = fac if which == 0 else 0.0
    elif code == 1.0:
        cst = fac / nb_phi1(lam)
        for j in range(n):
            v = cst * math.exp(-lam * x[j])
            out[j] = v if which == 0 else -lam * v
    elif code == 2.0:
        for j in range(n):
            out[j] = fac * 6.0 * x[j] * (1.0 - x[j]) if which == 0 else fac * (6.0 - 12.0 * x[j])
    else:
        _py_pressure(int(lam), x, n, out, which)


@njit(cache=True, error_model="numpy", inline="always")
def slip_angles(ph, X, U, out):
    """α = A2 X + G2 U (``eq:slipAngles``)."""
    vx = ph[VEH + 5]
    out[0] = X[0] + ph[VEH + 2] * X[1] / vx - U[0]
    out[1] = X[0] - ph[VEH + 3] * X[1] / vx - ph[VEH + 4] * U[1]


@njit(cache=True, error_model="numpy", inline="always")
def axle_terms(ph, i, alpha, Pz, z1, Pdpz, out):
    """out[i] = (a, gamma, Fy, k) of axle i; k = 2μα/g is the steady-profile amplitude."""
    b = AX * i
    vx = ph[VEH + 5]
    g = law_value(ph[b + 15], ph[b + 16], ph[b + 17], ph[b + 18], ph[b + 19], alpha, vx)
    mu = law_value(ph[b + 10], ph[b + 11], ph[b + 12], ph[b + 13], ph[b + 14], alpha, vx)
    eps = ph[b + 8]
    ae = math.sqrt(alpha * alpha + eps) if eps > 0.0 else abs(alpha)
    a = ph[b + 2] * ae / g
    k = 2.0 * mu * alpha / g
    if ph[b + 7] != 0.0:
        bb = 2.0 * ph[b + 6] * alpha
    else:
        bb = k
    gam = bb
    psi = ph[b + 5]
    if psi != 0.0:
        gam = gam + psi * (a * Pz + ph[b + 9] * z1 - Pdpz)
    Fz = ph[b + 1]
    F = Fz * ph[b + 2] * Pz + 2.0 * Fz * ph[b + 4] * alpha
    if ph[b + 3] != 0.0:
        F = F + Fz * ph[b + 3] * ph[b + 0] * (-a * Pz + gam)
    out[i, 0] = a
    out[i, 1] = gam
    out[i, 2] = F
    out[i, 3] = k


@njit(cache=True, error_model="numpy", inline="always")
def vehicle_rhs(ph, X, F1, F2, out):
    """Ẋ = A1 X + G1 F_y (``eq:rigid``); zero for a frozen vehicle (tire test rig)."""
    if ph[VEH + 6] != 0.0:
        out[0] = 0.0
        out[1] = 0.0
        return
    m = ph[VEH + 0]
    vx = ph[VEH + 5]
    out[0] = -(F1 + F2) / (m * vx) - X[1]
    out[1] = -(ph[VEH + 2] * F1 - ph[VEH + 3] * F2) / ph[VEH + 1]


@njit(cache=True, error_model="numpy", inline="always")
def steady_z(k, a, xi):
    r"""Steady profile :math:`\hat z(\xi) = k\,\xi\,\varphi(a\xi)` (Lemma ``prop:pass``)."""
    return k * xi * nb_phi1(a * xi)
