r"""The understeer-index axis: the rear micro-stiffness σ0_2 that gives a requested index.

The index is :math:`\tilde C_1(0) l_1/(\tilde C_2(0) l_2)`, with :math:`\tilde C_i(0)` the
cornering stiffness at α = 0 of the steady force ``eq:functionPhi`` (``steady.py``). An
``understeer_index`` axis scales σ0_2 so that the index equals the axis value; everything else
comes from the config. :math:`\tilde C_2(0)` is affine in σ0_2 when ε = 0, so the scaling is
solved exactly from two evaluations (checked at a third); with ε > 0 it is a root solve to
round-off. An index that needs σ0_2 ≤ 0 is a cell status
(:data:`~singletrack.charts.tasks.CELL_UNREACHABLE`), not an error.

The functions taking ``spec`` read a :class:`~singletrack.charts.tasks.ChartSpec` (its axes,
setter kinds, base parameters and resolved config).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..model import AxleModel
from ..steady import cornering_stiffness
from .setters import _apply, _replace

_C0_CACHE: dict = {}
_C0_CACHE_MAX = 200_000


def _stiffness_exact(tire, vx: float) -> float:

    return float(cornering_stiffness(AxleModel(tire, vx), 0.0))


def _stiffness0(tire, vx: float) -> float:
    """:math:`\tilde C(0)` of one tire at speed ``vx`` [N/rad], exact (``steady.py``).

    Two structural facts of the steady force ``eq:functionPhi`` make this cheap on a grid:
    :math:`\tilde C` is proportional to :math:`F_z`, and at α = 0 with ε = 0 the relaxation
    coefficient a vanishes, so :math:`\tilde C(0)` is affine in σ0. Per tire with
    ``Fz = 1`` (and, when ε = 0, ``sigma0`` factored out) and speed, the law is evaluated by
    :func:`steady.cornering_stiffness` at σ0 = 1, 2 and checked at σ0 = 1/2; the result is
    memoized per process (a cache of a pure function, so chunks stay pure).
    """
    fz, s0 = float(tire.Fz), float(tire.sigma0)
    affine = tire.eps == 0.0
    unit = _replace(tire, Fz=1.0, sigma0=1.0) if affine else _replace(tire, Fz=1.0)
    try:
        key = (unit, float(vx))
        law = _C0_CACHE.get(key)
    except TypeError:  # unhashable user law or pressure
        return _stiffness_exact(tire, vx)
    if law is None:
        if affine:
            c1 = _stiffness_exact(unit, vx)
            c2 = _stiffness_exact(_replace(unit, sigma0=2.0), vx)
            ch = _stiffness_exact(_replace(unit, sigma0=0.5), vx)
            slope, icpt = c2 - c1, 2.0 * c1 - c2
            if abs(ch - (icpt + 0.5 * slope)) > 1e-12 * max(abs(c1), abs(c2)):  # pragma: no cover
                raise AssertionError("C̃(0) is not affine in σ0 at ε = 0; steady.py changed?")
            law = (icpt, slope)
        else:
            law = {}
        if len(_C0_CACHE) >= _C0_CACHE_MAX:
            _C0_CACHE.clear()
        _C0_CACHE[key] = law
    if affine:
        return fz * (law[0] + law[1] * s0)
    c = law.get(s0)
    if c is None:
        c = law[s0] = _stiffness_exact(_replace(unit, sigma0=s0), vx)
    return fz * c


@dataclass(frozen=True)
class _IndexRow:
    """How σ0_2 sets the understeer index for one value of the other axis."""

    C1: float  # C̃1(0) [N/rad]
    s_a: float  # reference σ0_2 [1/m]
    c_a: float  # C̃2(0) at s_a [N/rad]
    slope: float  # dC̃2(0)/dσ0_2 [N/rad m]
    affine: bool  # C̃2(0) affine in σ0_2 (ε = 0), checked at a third point


def _index_row(params) -> _IndexRow:
    v = params.vehicle
    rear = params.rear
    C1 = _stiffness0(params.front, v.vx)
    s_a = rear.sigma0

    def C2(s):
        return _stiffness0(dataclasses.replace(rear, sigma0=float(s)), v.vx)

    c_a, c_b = C2(s_a), C2(2.0 * s_a)
    slope = (c_b - c_a) / s_a
    affine = rear.eps == 0.0 and slope > 0
    if affine:
        c_c = C2(0.5 * s_a)
        affine = abs(c_c - (c_a - 0.5 * s_a * slope)) <= 1e-11 * max(abs(c_a), abs(c_b))
    return _IndexRow(C1, s_a, c_a, slope, bool(affine))


def _rear_for_index(params, row: _IndexRow, index: np.ndarray):
    """σ0_2 values giving understeer indices ``index``, everything else from ``params``.

    Returns
    -------
    sigma0 : ndarray
        Rear micro-stiffness [1/m]; NaN where unreachable.
    C2 : ndarray
        The target :math:`\\tilde C_2(0) = \\tilde C_1(0) l_1/(\\mathrm{index}\\, l_2)` [N/rad].
    message : str
        Empty, or why some indices are unreachable.
    """
    v = params.vehicle
    C2t = row.C1 * v.l1 / (np.asarray(index, dtype=float) * v.l2)
    if row.affine:
        sig = row.s_a + (C2t - row.c_a) / row.slope
    else:
        from scipy.optimize import brentq

        rear = params.rear

        def f(s, t):
            return _stiffness0(dataclasses.replace(rear, sigma0=float(s)), v.vx) - t

        sig = np.full(C2t.shape, np.nan)
        for j, t in enumerate(C2t.ravel()):
            lo = hi = row.s_a
            k = 0
            while f(lo, t) > 0 and k < 200:
                lo *= 0.5
                k += 1
            k = 0
            while f(hi, t) < 0 and k < 200:
                hi *= 2.0
                k += 1
            if f(lo, t) <= 0 <= f(hi, t):
                sig.flat[j] = brentq(f, lo, hi, args=(t,), xtol=1e-15 * hi, rtol=4 * np.finfo(float).eps)
    msg = ""
    bad = ~(np.isfinite(sig) & (sig > 0))
    if np.any(bad):
        sig = np.where(bad, np.nan, sig)
        msg = ("understeer index not reachable by scaling the rear micro-stiffness σ0_2 > 0 "
               f"(C̃₁(0) = {row.C1:.6g} N/rad, C̃₂(0) = {row.c_a:.6g} N/rad at σ0_2 = {row.s_a:g} 1/m)")
    return sig, C2t, msg


def _other_params(spec, i_other: int):
    """Base parameters with the non-index axis set to its ``i_other``-th value."""
    if spec.kinds[1] == "understeer_index":
        axis, kind = spec.x, spec.kinds[0]
    else:
        axis, kind = spec.y, spec.kinds[1]
    if kind == "kernel":
        return spec.params
    return _apply(spec.params, axis.key, kind, axis.values[i_other], spec.resolved)


def index_rows(spec) -> tuple:
    """The :class:`_IndexRow` of every value of the non-index axis (empty without one)."""
    if "understeer_index" not in spec.kinds:
        return ()
    other = spec.x if spec.kinds[1] == "understeer_index" else spec.y
    return tuple(_index_row(_other_params(spec, i)) for i in range(other.n))
