r"""Chebyshev–Gauss–Lobatto grids on [0, 1]: nodes, differentiation matrix, Clenshaw–Curtis weights.

The grid with ``n`` intervals has the ``n + 1`` nodes

.. math::

    \xi_j = \tfrac12\bigl(1 - \cos(j\pi/n)\bigr), \qquad j = 0, \dots, n,

ascending from :math:`\xi_0 = 0` (the leading edge, where the tire PDE has its boundary
condition :math:`z(0, t) = 0`, ``eq:BCz``) to :math:`\xi_n = 1` (the trailing edge, where
:math:`z(1)` is read). The differentiation matrix is Trefethen's ``cheb`` (*Spectral Methods
in MATLAB*, ch. 6) mapped from [-1, 1] to [0, 1]; the weights are Clenshaw–Curtis
(Trefethen, ``clencurt``), halved for the unit interval. Both are checked when built, like all
scheme data: the rows of ``D`` sum to 0, ``D`` is exact on polynomials of
degree ≤ n, and the weights integrate 1 and ξ exactly.

The same grid, read as :math:`\theta \in [0, 1]`, discretizes the delay line of the input
delay (``docs/spectrum.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["ChebyshevGrid", "cheb_grid"]


def _cheb(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Trefethen's cheb: nodes x_j = cos(jπ/n) on [-1, 1] and the differentiation matrix."""
    if n == 0:
        return np.array([1.0]), np.zeros((1, 1))
    j = np.arange(n + 1)
    x = np.cos(np.pi * j / n)
    c = np.ones(n + 1)
    c[0] = c[-1] = 2.0
    c = c * (-1.0) ** j
    X = np.tile(x, (n + 1, 1)).T
    dX = X - X.T
    D = np.outer(c, 1.0 / c) / (dX + np.eye(n + 1))
    D = D - np.diag(D.sum(axis=1))  # negative-sum trick: rows sum to 0 exactly
    return x, D


def _clencurt(n: int) -> np.ndarray:
    """Clenshaw–Curtis weights for the nodes cos(jπ/n), j = 0..n, on [-1, 1] (Trefethen)."""
    theta = np.pi * np.arange(n + 1) / n
    w = np.zeros(n + 1)
    ii = np.arange(1, n)
    v = np.ones(n - 1)
    if n % 2 == 0:
        w[0] = w[n] = 1.0 / (n * n - 1)
        for k in range(1, n // 2):
            v = v - 2.0 * np.cos(2 * k * theta[ii]) / (4 * k * k - 1)
        v = v - np.cos(n * theta[ii]) / (n * n - 1)
    else:
        w[0] = w[n] = 1.0 / (n * n)
        for k in range(1, (n - 1) // 2 + 1):
            v = v - 2.0 * np.cos(2 * k * theta[ii]) / (4 * k * k - 1)
    w[ii] = 2.0 * v / n
    return w


@dataclass(frozen=True)
class ChebyshevGrid:
    """Chebyshev–Gauss–Lobatto grid on [0, 1] with ``n`` intervals (``n + 1`` nodes).

    Attributes
    ----------
    n : int
        Number of intervals (polynomial degree).
    nodes : ndarray, shape (n + 1,)
        :math:`\\xi_j`, ascending, ``nodes[0] = 0``, ``nodes[-1] = 1``.
    D : ndarray, shape (n + 1, n + 1)
        Differentiation matrix, :math:`(Df)_j \\approx f'(\\xi_j)`.
    weights : ndarray, shape (n + 1,)
        Clenshaw–Curtis weights, :math:`\\sum_j w_j f(\\xi_j) \\approx \\int_0^1 f`.
    """

    n: int
    nodes: np.ndarray
    D: np.ndarray
    weights: np.ndarray

    def __post_init__(self) -> None:
        n = self.n
        if self.nodes.shape != (n + 1,) or self.D.shape != (n + 1, n + 1) or self.weights.shape != (n + 1,):
            raise ValueError("ChebyshevGrid: inconsistent shapes")
        scale = max(1.0, float(np.max(np.abs(self.D))))
        if not np.allclose(self.D.sum(axis=1), 0.0, atol=1e-12 * scale):
            raise ValueError("ChebyshevGrid: rows of D do not sum to 0")
        x = self.nodes
        for deg in range(1, min(n, 6) + 1):
            err = np.max(np.abs(self.D @ x**deg - deg * x ** (deg - 1)))
            if err > 1e-9 * scale * deg:
                raise ValueError(f"ChebyshevGrid: D is not exact on ξ^{deg} (error {err:.2e})")
        if abs(self.weights.sum() - 1.0) > 1e-13 or (n >= 1 and abs(self.weights @ x - 0.5) > 1e-13):
            raise ValueError("ChebyshevGrid: Clenshaw–Curtis weights do not integrate 1 and ξ exactly")


@lru_cache(maxsize=64)
def cheb_grid(n: int) -> ChebyshevGrid:
    """The (cached) Chebyshev grid on [0, 1] with ``n`` ≥ 2 intervals."""
    n = int(n)
    if n < 2:
        raise ValueError(f"`n` = {n} is not allowed: expected at least 2 Chebyshev intervals")
    x, Dx = _cheb(n)
    xi = 0.5 * (1.0 - x)  # ascending from 0 to 1
    xi[0], xi[-1] = 0.0, 1.0
    D = -2.0 * Dx  # dξ = -dx/2
    w = 0.5 * _clencurt(n)
    for arr in (xi, D, w):
        arr.setflags(write=False)
    return ChebyshevGrid(n=n, nodes=xi, D=D, weights=w)
