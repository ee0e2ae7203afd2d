r"""Route 1: Chebyshev collocation of the linearized ODE-PDE (``docs/spectrum.md``).

Each tire PDE (``Eq:PDEz``/``Eq:PDEzFlex`` linearized by :mod:`singletrack.linearization`) is
collocated on the Gauss–Lobatto nodes without ξ = 0 (boundary condition :math:`z(0) = 0`),
with Clenshaw–Curtis weights for :math:`\int\bar p z` and :math:`\int\bar p'z` and
:math:`z(1)` from the last node. The input delay of ``eq:controlLwX`` is a Chebyshev *delay
line* :math:`w_t + w_\theta/\delta_U = 0`, :math:`w(0, t) = X(t)`, delayed state
:math:`w(1, t)`.

The matrix is assembled by one compiled builder, :func:`collocation_matrix`, from per-axle
rows. :func:`chebyshev_matrix` computes the rows of any linearization (every pressure, any
equilibrium); the chart kernel computes those of its uniform-pressure, unforced case with
:func:`uniform_rows`, and both call the same builder.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .. import jitcache  # noqa: F401 - the cache check runs before this room's kernels load
from ..linearization import LinearizedSystem
from .chebyshev import cheb_grid

__all__ = ["chebyshev_matrix", "discrete_eigenvalues", "collocation_matrix", "axle_rows", "uniform_rows", "plant_io",
           "delay_intervals"]

#: rad/s: frequency scale of the micro-shimmy modes used to pick a resolution
_OMEGA_EST = 60.0


def axle_rows(ax, xi, w):
    r"""Collocation rows of one linearized axle on the interior nodes ``xi`` (weights ``w``).

    Returns ``(c, a, ell, row_f, col, f_alpha)``: transport rate c [1/s], decay a, the row
    ``ell`` with :math:`\delta\gamma = \ell\cdot z + g_\alpha\delta\alpha`, the row ``row_f``
    with :math:`\delta F = \mathrm{row}_F\cdot z + F_\alpha\delta\alpha`, the column
    ``col`` = c (forcing(ξ) + g_α) that multiplies δα, and :math:`F_\alpha`.
    """
    pr = ax.axle.pressure
    return _rows(ax.c, ax.a, ax.gP, ax.g1, ax.gD, ax.FP, ax.F1, ax.FD, ax.Falpha, w * pr.p(xi), w * pr.dp(xi),
                 ax.c * (ax.forcing(xi) + ax.galpha))


def uniform_rows(co_i, w):
    """:func:`axle_rows` for uniform pressure at α* = 0 from packed chart coefficients.

    ``co_i = [c, a, gP, g1, g_α, F_P, F_1, F_α]`` (``p = 1``, ``p' = 0``, no forcing).
    """
    c, a, gP, g1, galpha, FP, F1, Falpha = (float(v) for v in co_i)
    n = w.size
    return _rows(c, a, gP, g1, 0.0, FP, F1, 0.0, Falpha, w, np.zeros(n), np.full(n, c * galpha))


def _rows(c, a, gP, g1, gD, FP, F1, FD, Falpha, rP, rD, col):
    e1 = np.zeros(rP.size)
    e1[-1] = 1.0  # z(1) is the last node
    return c, a, gP * rP + g1 * e1 + gD * rD, FP * rP + F1 * e1 + FD * rD, col, Falpha


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _assemble(n, m, c, a, ell, rowf, col, falpha, A1, G1, Kx, Kd, delay, Dn, Dm):
    size = 2 + 2 * n + 2 * m
    A = np.zeros((size, size))
    for r in range(2):
        for k in range(2):
            A[r, k] += A1[r, k]
    for i in range(2):
        off = 2 + i * n
        for r in range(n):
            for k in range(n):
                A[off + r, off + k] += -c[i] * Dn[r + 1, k + 1] + c[i] * ell[i, k]
            A[off + r, off + r] += -c[i] * a[i]
            for j in range(2):
                A[off + r, j] += col[i, r] * Kx[i, j]
                if m > 0:
                    A[off + r, 2 + 2 * n + j * m + m - 1] += col[i, r] * Kd[i, j]
        for k in range(n):
            for r in range(2):
                A[r, off + k] += G1[r, i] * rowf[i, k]
        for r in range(2):
            for j in range(2):
                A[r, j] += falpha[i] * G1[r, i] * Kx[i, j]
                if m > 0:
                    A[r, 2 + 2 * n + j * m + m - 1] += falpha[i] * G1[r, i] * Kd[i, j]
    if m > 0:
        for j in range(2):
            off = 2 + 2 * n + j * m
            for r in range(m):
                for k in range(m):
                    A[off + r, off + k] += -Dm[r + 1, k + 1] / delay
                A[off + r, j] += -Dm[r + 1, 0] / delay
    return A


def collocation_matrix(rows, A1, G1, Kx, Kd, delay: float, n: int, m: int) -> np.ndarray:
    r"""The route-1 matrix from the two axles' rows (:func:`axle_rows` / :func:`uniform_rows`).

    State ordering: :math:`[\delta X (2),\ z_1(\xi_1..\xi_n),\ z_2(\xi_1..\xi_n),\
    w_\beta(\theta_1..\theta_m),\ w_r(\theta_1..\theta_m)]`; ``m = 0``: no delay line.
    """
    c, a, ell, rowf, col, falpha = (np.asarray(v, dtype=float) for v in zip(*rows, strict=True))
    Dn = cheb_grid(n).D
    Dm = cheb_grid(m).D if m else np.zeros((1, 1))
    return _assemble(int(n), int(m), c, a, ell, rowf, col, falpha, np.asarray(A1, dtype=float),
                     np.asarray(G1, dtype=float), np.asarray(Kx, dtype=float), np.asarray(Kd, dtype=float),
                     float(delay), Dn, Dm)


def plant_io(lin: LinearizedSystem, CX, CF, n: int):
    r"""The open-loop plant's collocation with its steering input and measured outputs.

    :math:`\dot p = A p + B\,\delta U`, :math:`y = C_p p + D_p\,\delta U` for the state
    :math:`p = (\delta X, z_1, z_2)` on ``n`` Chebyshev intervals per tire, with the outputs
    :math:`y = C_X\delta X + C_F\delta F` (:func:`singletrack.control.observer.output_split`) read
    off the per-axle force rows, :math:`\delta F_i = \mathrm{row}_F\cdot z_i + F_\alpha\delta\alpha_i`,
    :math:`\delta\alpha = A_2\delta X + G_2\delta U`: :math:`D_p` is the direct term of a_y.

    Returns
    -------
    A : ndarray (2 + 2n, 2 + 2n)
    B : ndarray (2 + 2n, 2)
    Cp : ndarray (ny, 2 + 2n)
    Dp : ndarray (ny, 2)
    """
    g = cheb_grid(int(n))
    xi, w = g.nodes[1:], g.weights[1:]
    rows = [axle_rows(ax, xi, w) for ax in lin.axles]
    z2 = np.zeros((2, 2))
    A = collocation_matrix(rows, lin.A1, lin.G1, lin.A2, z2, 0.0, n, 0)
    B = collocation_matrix(rows, z2, lin.G1, lin.G2, z2, 0.0, n, 0)[:, :2]
    ny = CX.shape[0]
    Cp = np.zeros((ny, A.shape[0]))
    Cp[:, :2] = CX
    Dp = np.zeros((ny, 2))
    for i, (_c, _a, _ell, rowf, _col, falpha) in enumerate(rows):
        Cp[:, 2 + i * n:2 + (i + 1) * n] += np.outer(CF[:, i], rowf)
        Cp[:, :2] += np.outer(CF[:, i], falpha * lin.A2[i])
        Dp += np.outer(CF[:, i], falpha * lin.G2[i])
    return A, B, Cp, Dp


def chebyshev_matrix(lin: LinearizedSystem, n: int, m: int | None = None) -> np.ndarray:
    r"""Matrix of the Chebyshev semi-discretization of the linearized system.

    State ordering: :math:`[\delta X (2),\ z_1(\xi_1..\xi_n),\ z_2(\xi_1..\xi_n),\ w_\beta(\theta_1..\theta_m),
    w_r(\theta_1..\theta_m)]` (the delay line only when the delayed state enters).

    Parameters
    ----------
    lin : LinearizedSystem
    n : int
        Chebyshev intervals per tire (n unknowns per tire: ξ = 0 carries the boundary condition).
    m : int, optional
        Chebyshev intervals of the delay line (default n).
    """
    delayed = lin.delayed
    m = (int(m) if m is not None else int(n)) if delayed else 0
    n = int(n)
    g = cheb_grid(n)
    xi, w = g.nodes[1:], g.weights[1:]
    rows = [axle_rows(ax, xi, w) for ax in lin.axles]
    return collocation_matrix(rows, lin.A1, lin.G1, lin.Kx, lin.Kd, lin.delay if delayed else 0.0, n, m)


def discrete_eigenvalues(lin: LinearizedSystem, n: int, m: int | None = None) -> np.ndarray:
    """Eigenvalues of :func:`chebyshev_matrix`, rightmost first."""
    ev = np.linalg.eigvals(chebyshev_matrix(lin, n, m))
    return ev[np.lexsort((-ev.imag, -ev.real))]


def _auto_n(lin: LinearizedSystem) -> int:
    """Resolution per tire: enough nodes for |s|/c up to the micro-shimmy frequency scale."""
    cmin = min(ax.c for ax in lin.axles)
    return int(np.clip(math.ceil(16 + 1.5 * _OMEGA_EST / cmin), 16, 96))


def _auto_m(lin: LinearizedSystem) -> int:
    return delay_intervals(lin.delay) if lin.delayed else 0


def delay_intervals(delay: float) -> int:
    """The default Chebyshev intervals of a delay line of δ_U [s] (12 to 64, more for longer delays)."""
    return int(np.clip(math.ceil(12 + 1.5 * _OMEGA_EST * delay), 12, 64))
