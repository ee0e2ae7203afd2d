r"""Numba mirror of the per-axle physics of :mod:`singletrack.model` (compiled kernels only).

The model (:class:`~singletrack.model.AxleModel`) stays the single source of the equations;
this module packs its coefficients into a flat ``float64`` array (:func:`pack_physics`, slots
named in :mod:`singletrack.layout`) and evaluates the same formulas inside compiled loops:

* friction laws (``LAW_CONSTANT``, ``LAW_STRIBECK``, ``LAW_PYTHON``: a Python callable through
  ``objmode``),
* pressure distributions (``PRESSURE_UNIFORM``, ``PRESSURE_EXPONENTIAL``, ``PRESSURE_PARABOLIC``,
  ``PRESSURE_PYTHON``),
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

from .. import jitcache  # noqa: F401 - the cache check runs before this room's kernels load
from ..callbacks import CALLABLES, register_callable, release_callables
from ..layout import (
    AX,
    AX_C,
    AX_EPS,
    AX_FLEXIBLE,
    AX_FZ,
    AX_G,
    AX_MU,
    AX_P1,
    AX_PHI,
    AX_PRESSURE,
    AX_PRESSURE_FACTOR,
    AX_PRESSURE_PARAM,
    AX_PSI,
    AX_SB0,
    AX_SB1,
    AX_SB2,
    LAW_CONSTANT,
    LAW_KIND,
    LAW_P1,
    LAW_P2,
    LAW_P3,
    LAW_P4,
    LAW_PYTHON,
    LAW_STRIBECK,
    NLAW,
    NPHYS,
    PRESSURE_EXPONENTIAL,
    PRESSURE_PARABOLIC,
    PRESSURE_PYTHON,
    PRESSURE_UNIFORM,
    TERM_A,
    TERM_FY,
    TERM_GAMMA,
    TERM_K,
    VEH,
    VEH_CHI,
    VEH_FROZEN,
    VEH_IZ,
    VEH_L1,
    VEH_L2,
    VEH_M,
    VEH_VX,
)
from ..special import phi1_scalar
from ..tire.pressure import Exponential, Parabolic, Scaled, Uniform

#: the compiled twin of :func:`singletrack.special.phi1` (same source)
nb_phi1 = njit(cache=True, error_model="numpy", inline="always")(phi1_scalar)

__all__ = ["pack_physics", "NPHYS", "VEH", "register_callable", "release_callables"]

def _call_law(idx, alpha, vx):
    return float(np.asarray(CALLABLES[idx](alpha, vx), dtype=float))


def _call_pressure(idx, x, which):
    pr = CALLABLES[idx]
    return np.asarray(pr.p(x) if which == 0 else pr.dp(x), dtype=np.float64).reshape(x.shape)


def _law_params(law, ids):
    code, p1, p2, p3, p4 = law.kernel_params()
    if code == LAW_PYTHON:
        p1 = float(register_callable(law.value))
        ids.append(int(p1))
    block = [0.0] * NLAW
    block[LAW_KIND] = float(code)
    block[LAW_P1] = p1
    block[LAW_P2] = p2
    block[LAW_P3] = p3
    block[LAW_P4] = p4
    return block


def pack_physics(model, frozen_vehicle: bool = False):
    """Flat coefficient array of a :class:`~singletrack.model.SingleTrack` for the kernels.

    Slots: ``AX_*`` per axle (offset ``AX * i``), ``VEH_*`` (:mod:`singletrack.layout`).

    Returns
    -------
    phys : ndarray (NPHYS,)
    ids : list of int
        Registered Python callables (release them with :func:`release_callables`).
    """

    ph = np.zeros(NPHYS)
    ids: list[int] = []
    for i, ax in enumerate(model.axles):
        b = AX * i
        ph[b + AX_C] = ax.c
        ph[b + AX_FZ] = ax.Fz
        ph[b + AX_SB0] = ax.sb0
        ph[b + AX_SB1] = ax.sb1
        ph[b + AX_SB2] = ax.sb2
        ph[b + AX_PSI] = ax.psi
        ph[b + AX_PHI] = ax.phi
        ph[b + AX_FLEXIBLE] = 1.0 if ax.flexible else 0.0
        ph[b + AX_EPS] = ax.eps
        ph[b + AX_P1] = ax.p1
        ph[b + AX_MU:b + AX_MU + NLAW] = _law_params(ax.mu, ids)
        ph[b + AX_G:b + AX_G + NLAW] = _law_params(ax.g, ids)
        pr, factor = ax.pressure, 1.0
        if isinstance(pr, Scaled) and isinstance(pr.base, (Uniform, Exponential, Parabolic)):
            pr, factor = pr.base, pr.factor
        if isinstance(pr, Uniform):
            code, prm = PRESSURE_UNIFORM, 0.0
        elif isinstance(pr, Exponential):
            code, prm = PRESSURE_EXPONENTIAL, pr.decay
        elif isinstance(pr, Parabolic):
            code, prm = PRESSURE_PARABOLIC, 0.0
        else:
            code, prm, factor = PRESSURE_PYTHON, float(register_callable(ax.pressure)), 1.0
            ids.append(int(prm))
        ph[b + AX_PRESSURE] = code
        ph[b + AX_PRESSURE_PARAM] = prm
        ph[b + AX_PRESSURE_FACTOR] = factor
    v = model.params.vehicle
    ph[VEH_M] = v.m
    ph[VEH_IZ] = v.Iz
    ph[VEH_L1] = v.l1
    ph[VEH_L2] = v.l2
    ph[VEH_CHI] = v.chi
    ph[VEH_VX] = v.vx
    ph[VEH_FROZEN] = 1.0 if frozen_vehicle else 0.0
    return ph, ids


def is_python_pressure(ph, i: int) -> bool:
    """Whether axle i's pressure is a Python callable (its weights cannot be cached by value)."""
    return ph[AX * i + AX_PRESSURE] == PRESSURE_PYTHON


@njit(cache=True, error_model="numpy", inline="never")
def _py_law(idx, alpha, vx):
    with objmode(r="float64"):
        r = _call_law(idx, alpha, vx)
    return r


@njit(cache=True, error_model="numpy", inline="always")
def law_value(code, p1, p2, p3, p4, alpha, vx):
    """Friction law value: LAW_CONSTANT p1; LAW_STRIBECK (mu_c, mu_s, v_S, delta); LAW_PYTHON id p1."""
    if code == LAW_CONSTANT:
        return p1
    if code == LAW_STRIBECK:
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
    code = ph[b + AX_PRESSURE]
    lam = ph[b + AX_PRESSURE_PARAM]
    fac = ph[b + AX_PRESSURE_FACTOR]
    n = x.shape[0]
    if code == PRESSURE_UNIFORM:
        for j in range(n):
            out[j] = fac if which == 0 else 0.0
    elif code == PRESSURE_EXPONENTIAL:
        cst = fac / nb_phi1(lam)
        for j in range(n):
            v = cst * math.exp(-lam * x[j])
            out[j] = v if which == 0 else -lam * v
    elif code == PRESSURE_PARABOLIC:
        for j in range(n):
            out[j] = fac * 6.0 * x[j] * (1.0 - x[j]) if which == 0 else fac * (6.0 - 12.0 * x[j])
    else:
        _py_pressure(int(lam), x, n, out, which)


@njit(cache=True, error_model="numpy", inline="always")
def slip_angles(ph, X, U, out):
    """α = A2 X + G2 U (``eq:slipAngles``)."""
    vx = ph[VEH_VX]
    out[0] = X[0] + ph[VEH_L1] * X[1] / vx - U[0]
    out[1] = X[0] - ph[VEH_L2] * X[1] / vx - ph[VEH_CHI] * U[1]


@njit(cache=True, error_model="numpy", inline="always")
def axle_terms(ph, i, alpha, Pz, z1, Pdpz, out):
    """out[i, TERM_*] = (a, γ, F_y, k) of axle i (``Eq:PDEz``, ``eq:Fi``); k = 2μα/g is the
    steady-profile amplitude."""
    b = AX * i
    vx = ph[VEH_VX]
    gb = b + AX_G
    mb = b + AX_MU
    g = law_value(ph[gb + LAW_KIND], ph[gb + LAW_P1], ph[gb + LAW_P2], ph[gb + LAW_P3], ph[gb + LAW_P4], alpha, vx)
    mu = law_value(ph[mb + LAW_KIND], ph[mb + LAW_P1], ph[mb + LAW_P2], ph[mb + LAW_P3], ph[mb + LAW_P4], alpha, vx)
    eps = ph[b + AX_EPS]
    ae = math.sqrt(alpha * alpha + eps) if eps > 0.0 else abs(alpha)
    a = ph[b + AX_SB0] * ae / g
    k = 2.0 * mu * alpha / g
    if ph[b + AX_FLEXIBLE] != 0.0:
        bb = 2.0 * ph[b + AX_PHI] * alpha
    else:
        bb = k
    gam = bb
    psi = ph[b + AX_PSI]
    if psi != 0.0:
        gam = gam + psi * (a * Pz + ph[b + AX_P1] * z1 - Pdpz)
    Fz = ph[b + AX_FZ]
    F = Fz * ph[b + AX_SB0] * Pz + 2.0 * Fz * ph[b + AX_SB2] * alpha
    if ph[b + AX_SB1] != 0.0:
        F = F + Fz * ph[b + AX_SB1] * ph[b + AX_C] * (-a * Pz + gam)
    out[i, TERM_A] = a
    out[i, TERM_GAMMA] = gam
    out[i, TERM_FY] = F
    out[i, TERM_K] = k


@njit(cache=True, error_model="numpy", inline="always")
def vehicle_rhs(ph, X, F1, F2, out):
    """Ẋ = A1 X + G1 F_y (``eq:rigid``); zero for a frozen vehicle (tire test rig)."""
    if ph[VEH_FROZEN] != 0.0:
        out[0] = 0.0
        out[1] = 0.0
        return
    m = ph[VEH_M]
    vx = ph[VEH_VX]
    out[0] = -(F1 + F2) / (m * vx) - X[1]
    out[1] = -(ph[VEH_L1] * F1 - ph[VEH_L2] * F2) / ph[VEH_IZ]


@njit(cache=True, error_model="numpy", inline="always")
def steady_z(k, a, xi):
    r"""Steady profile :math:`\hat z(\xi) = k\,\xi\,\varphi(a\xi)` (Lemma ``prop:pass``)."""
    return k * xi * nb_phi1(a * xi)
