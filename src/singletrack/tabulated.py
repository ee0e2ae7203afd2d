r"""The tabulated steady force: F̂_y(α) of both axles as a cubic-Hermite table, for compiled kernels.

:math:`\hat F_y(\alpha)` (Lemma ``prop:pass``, ``eq:functionPhi``, :func:`singletrack.steady.steady_force`)
needs two pressure integrals per evaluation. Evaluating them by quadrature at every RK stage would
cost ~100 exponentials; instead each axle's force is tabulated once per parameter set
(:class:`ForceTable`) with the exact Python functions, values *and* exact derivatives
:math:`\tilde C = d\hat F/d\alpha`, on the graded grid :math:`\alpha = \alpha_s\sinh u` (u uniform,
a node at α = 0 where :math:`\hat F''` jumps when ε = 0), and interpolated by cubic Hermite
polynomials (four multiply-adds, inside the compiled kernel: :func:`table_force`). The
interpolation error is measured at build time against the exact force at interval midpoints,
and the table is refined until it is below :data:`TABLE_RTOL` × max|F̂|. Beyond the table
(:math:`|\alpha| >` :data:`ALPHA_TABLE`) the exact Python force is called from the kernel
(:mod:`singletrack.callbacks`).

The reduced model's scheme (:mod:`singletrack.schemes.quasi_static`) and the regional analyses
(equilibria, branches, certificates, phase portraits, basins) read it from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit, objmode

from . import jitcache  # noqa: F401 - the cache check runs before this room's kernels load
from .callbacks import CALLABLES, register_callable
from .steady import steady_force, steady_state

__all__ = ["ForceTable", "TableBuild", "force_table", "table_with_fallback", "table_force", "force_many",
           "TABLE_RTOL", "ALPHA_TABLE", "ALPHA_SCALE"]

#: requested interpolation error of the force table, relative to max |F̂| on the table
TABLE_RTOL = 1e-10
#: the table covers |α| ≤ ALPHA_TABLE [rad]; beyond, the exact force is called from the kernel
ALPHA_TABLE = 4.0
#: grading scale α_s of α = α_s sinh(u) [rad]
ALPHA_SCALE = 0.05


class ForceTable(NamedTuple):
    """Cubic-Hermite table of both axles' steady forces on α = α_s sinh(u), u ∈ [−U, U].

    Attributes
    ----------
    F : ndarray (2, n + 1)
        F̂_i(α_j) [N].
    dF : ndarray (2, n + 1)
        dF̂_i/du at the nodes (C̃_i α_s cosh u_j) [N].
    meta : ndarray (5,)
        α_s, U, Δu, n, the registered id of the exact fallback.
    """

    F: np.ndarray
    dF: np.ndarray
    meta: np.ndarray


@dataclass(frozen=True, eq=False)
class TableBuild:
    table: ForceTable
    error: float          #: measured max interpolation error / max |F̂|
    nodes: int


_TABLES: dict = {}


def _exact_force(model, i, alpha):
    return float(steady_force(model.axles[i], float(alpha)))


def _nodes(n):
    U = math.asinh(ALPHA_TABLE / ALPHA_SCALE)
    u = np.linspace(-U, U, n + 1)
    return u, U, 2 * U / n


def _build(model, n) -> tuple[np.ndarray, np.ndarray, float]:
    u, U, du = _nodes(n)
    al = ALPHA_SCALE * np.sinh(u)
    al[n // 2] = 0.0
    ss = steady_state(model, al)
    F = np.ascontiguousarray(ss.Fy.T)
    dF = np.ascontiguousarray(ss.C.T * (ALPHA_SCALE * np.cosh(u))[None, :])
    return F, dF, du


def force_table(model) -> TableBuild:
    """The (cached) force table of a model, refined until its measured error is ≤ :data:`TABLE_RTOL`.

    The error is measured at the midpoints of every 4th interval against
    :func:`singletrack.steady.steady_force`; the fallback id (``meta[4]``) is registered per
    stepper, not here.
    """
    try:
        key = model.params
        hit = _TABLES.get(key)
    except TypeError:  # unhashable user callables
        key, hit = None, None
    if hit is not None:
        return hit
    n = 1600  # smallest table that meets TABLE_RTOL for the paper's tires (800 does not); it doubles until it does
    while True:
        F, dF, du = _build(model, n)
        u, U, _ = _nodes(n)
        js = np.arange(0, n, 4)
        um = u[js] + 0.5 * du
        exact = steady_state(model, ALPHA_SCALE * np.sinh(um)).Fy.T
        interp = 0.5 * (F[:, js] + F[:, js + 1]) + du / 8.0 * (dF[:, js] - dF[:, js + 1])
        scale = max(float(np.max(np.abs(F))), 1e-300)
        err = float(np.max(np.abs(interp - exact))) / scale
        if err <= TABLE_RTOL or n >= 12800:
            break
        n *= 2
    meta = np.array([ALPHA_SCALE, U, du, float(n), 0.0])
    out = TableBuild(ForceTable(F, dF, meta), err, n + 1)
    if key is not None:
        if len(_TABLES) > 32:
            _TABLES.clear()
        _TABLES[key] = out
    return out


def _call_exact(idx, i, alpha):
    return float(CALLABLES[idx](i, alpha))


@njit(cache=True, error_model="numpy", inline="never")
def _py_force(idx, i, alpha):
    with objmode(r="float64"):
        r = _call_exact(idx, i, alpha)
    return r


@njit(cache=True, error_model="numpy")
def table_force(F, dF, meta, i, alpha):
    """F̂_i(α) by cubic Hermite interpolation of the table (the exact force beyond it)."""
    a_s = meta[0]
    U = meta[1]
    du = meta[2]
    n = int(meta[3])
    u = math.asinh(alpha / a_s)
    if not (abs(u) <= U):
        if not math.isfinite(alpha):
            return alpha
        return _py_force(int(meta[4]), i, alpha)
    s = (u + U) / du
    j = int(s)
    if j >= n:
        j = n - 1
    w = s - j
    h00 = (1.0 + 2.0 * w) * (1.0 - w) * (1.0 - w)
    h10 = w * (1.0 - w) * (1.0 - w)
    h01 = w * w * (3.0 - 2.0 * w)
    h11 = w * w * (w - 1.0)
    return h00 * F[i, j] + h10 * du * dF[i, j] + h01 * F[i, j + 1] + h11 * du * dF[i, j + 1]


def table_with_fallback(model) -> tuple[ForceTable, int, TableBuild]:
    """The model's force table with a freshly registered exact fallback (release the id after use)."""
    built = force_table(model)
    fid = register_callable(lambda i, a, m=model: _exact_force(m, i, a))
    meta = built.table.meta.copy()
    meta[4] = float(fid)
    return ForceTable(built.table.F, built.table.dF, meta), fid, built


@njit(cache=True, error_model="numpy")
def _table_many(F, dF, meta, i, alpha, out):
    """The table at many α; NaN beyond it (the caller fills those with the exact force)."""
    U = meta[1]
    for j in range(alpha.shape[0]):
        if abs(math.asinh(alpha[j] / meta[0])) <= U:
            out[j] = table_force(F, dF, meta, i, alpha[j])
        else:
            out[j] = math.nan


def force_many(model, i: int, alpha) -> np.ndarray:
    """F̂_i(α) [N] on an array: the model's force table, the exact force beyond it."""
    al = np.ascontiguousarray(np.asarray(alpha, dtype=float).ravel())
    tab = force_table(model).table
    out = np.empty_like(al)
    _table_many(tab.F, tab.dF, tab.meta, int(i), al, out)
    bad = ~np.isfinite(out) & np.isfinite(al)
    if np.any(bad):
        out[bad] = steady_force(model.axles[i], al[bad])
    return out.reshape(np.shape(alpha))


