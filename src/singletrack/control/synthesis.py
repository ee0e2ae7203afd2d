r"""Gain design on the reduced pair :math:`(\tilde A_1, \tilde G_1)` (section ``sect:Controllllll``).

The control law is :math:`U = U^* + F(X - X^*)` (``eq:controlLwX``), so the reduced closed loop
is :math:`\tilde A_1^* = \tilde A_1 + \tilde G_1F` (``eq:A1TildeStar``). Front-only steering
(χ = 0) places the poles with the first column of :math:`\tilde G_1` and returns a zero second
row. With χ = 1 all wheels steer: pole placement on both inputs, the closed form
:math:`F = -\tilde G_1^{-1}(\rho I + \tilde A_1)`, or LQR.

Time-domain control laws (profiles, delayed feedback) for simulation belong here too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from ..reduced import ReducedModel, tau_X

__all__ = ["Design", "design", "controllability_rank", "place_single"]


def controllability_rank(A, B, tol: float | None = None) -> tuple[int, float]:
    """Rank of [B, AB] and its smallest singular value relative to the largest."""
    Cm = np.hstack([B, A @ B])
    s = np.linalg.svd(Cm, compute_uv=False)
    rel = s / s[0] if s[0] > 0 else np.zeros_like(s)
    tol = 1e-9 if tol is None else tol
    return int(np.sum(rel > tol)), float(rel[-1] if rel.size >= 2 else 0.0)


@dataclass(frozen=True)
class Design:
    """A designed gain and the reduced closed loop it gives.

    Attributes
    ----------
    F : ndarray (2, 2)
        Gain [rad per (rad, rad/s)], rows δ1, δ2; the second column has unit s.
    closed_loop_eigenvalues : ndarray (2,) complex
    tau_X_closed : float
        :math:`\\tau_X^*` (``eq:tau_xClosed``) [s].
    ratio_closed : float
        :math:`\\tau_z/\\tau_X^*`.
    method : str
    """

    F: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    tau_X_closed: float
    ratio_closed: float
    method: str
    status: int = 0
    message: str = "ok"

    @property
    def success(self) -> bool:
        return self.status >= 0

    def to_xarray(self):
        """The gain and the reduced closed-loop eigenvalues as an :class:`xarray.Dataset`."""
        import xarray as xr

        ev = np.asarray(sorted(self.closed_loop_eigenvalues, key=lambda e: -e.real))
        return xr.Dataset(
            {"F": (("input", "state"), self.F), "eigenvalue_real": ("mode", ev.real, {"units": "1/s"}),
             "eigenvalue_imag": ("mode", ev.imag, {"units": "1/s"})},
            coords={"input": ["delta1", "delta2"], "state": ["beta", "r"], "mode": [0, 1]},
            attrs={"method": self.method, "tau_X_closed": self.tau_X_closed, "ratio_tau_z_tau_X_closed":
                   self.ratio_closed, "status": self.status, "message": self.message},
        )

    def to_dict(self) -> dict:
        return {
            "F": self.F.tolist(),
            "closed_loop_eigenvalues": [[float(e.real), float(e.imag)]
                                        for e in sorted(self.closed_loop_eigenvalues, key=lambda e: -e.real)],
            "tau_X_closed": self.tau_X_closed if math.isfinite(self.tau_X_closed) else None,
            "ratio_tau_z_tau_X_closed": self.ratio_closed,
            "method": self.method,
            "status": self.status,
            "message": self.message,
        }


def place_single(A, b, poles):
    """Ackermann's formula for one input: the row k with eig(A + b k) = poles.

    Parameters
    ----------
    A : (2, 2) array
    b : (2,) array
        The input column (controllable with A).
    poles : pair of complex
        The closed-loop poles [1/s] (a conjugate pair or two reals).

    Returns
    -------
    ndarray (2,)
    """
    Cm = np.column_stack([b, A @ b])
    c = np.real(np.poly(poles))  # s^2 + c1 s + c0
    phiA = A @ A + c[1] * A + c[2] * np.eye(2)
    e = np.array([0.0, 1.0]) @ np.linalg.inv(Cm)
    return -(e @ phiA)


def design(reduced: ReducedModel, poles=None, *, method: str | None = None, rho: float | None = None,
           Q=None, R=None) -> Design:
    """Design a state-feedback gain F on the reduced model.

    Parameters
    ----------
    reduced : ReducedModel
    poles : sequence of 2 numbers (complex allowed as conjugate pairs)
        Desired closed-loop poles of :math:`\\tilde A_1^*` [1/s] (``method="place"``).
    method : {"place", "closed_form", "lqr"}
        Default: "place" if poles are given, "closed_form" if ``rho`` is, else "lqr".
    rho : float
        Decay rate of the all-wheel closed form (χ = 1 only).
    Q, R : array_like
        LQR weights (default identity).

    Raises
    ------
    DesignError
        Uncontrollable pair, closed form without rear steering, bad poles.
    """
    A, G, chi = reduced.A, reduced.G, reduced.chi
    if reduced.status < 0:
        raise DesignError(f"no gain designed: the operating point is not an equilibrium ({reduced.message})")
    if method is None:
        method = "place" if poles is not None else ("closed_form" if rho is not None else "lqr")
    B = G[:, :1] if chi == 0 else G
    rank, smin = controllability_rank(A, B)
    if method == "place":
        if poles is None:
            raise DesignError("method 'place' needs `poles`: two closed-loop poles [1/s], e.g. poles=(-10, -15)")
        poles = np.asarray(poles, dtype=complex)
        if poles.shape != (2,) or not np.all(np.isfinite(poles)):
            raise DesignError(f"`poles` = {poles.tolist()} is not allowed: expected two finite numbers")
        if abs(poles[0].imag) > 0 and not np.isclose(poles[0], np.conj(poles[1])):
            raise DesignError(f"`poles` = {poles.tolist()}: complex poles must come as a conjugate pair")
        if np.any(poles.real >= 0):
            raise DesignError(f"`poles` = {[complex(p) if p.imag else p.real for p in poles]} is not allowed: "
                              "expected poles with negative real part [1/s] (a stabilizing design)")
        if rank < 2:
            raise DesignError(
                f"poles {[(p.real if p.imag == 0 else p) for p in poles]} cannot be placed: the pair "
                f"(Ã1, G̃1) is not controllable ({'front steering' if chi == 0 else 'all-wheel steering'}), "
                f"rank [G̃1, Ã1 G̃1] = {rank} < 2 (relative singular value {smin:.2e}). "
                "Assumption ass:stabilizability needs C̃1 > 0 and a vehicle away from this parameter "
                "combination; change vehicle.vx, vehicle.Iz or the operating point.")
        if chi == 0:
            k = place_single(A, B[:, 0], poles)
            F = np.vstack([k, np.zeros(2)])
        else:
            from scipy.signal import place_poles

            if np.isclose(poles[0], poles[1]):
                # repeated pole with two inputs: F = G^{-1}(p I - A) is the exact answer
                F = np.linalg.solve(G, poles[0].real * np.eye(2) - A)
            else:
                res = place_poles(A, -G, poles)
                F = res.gain_matrix
    elif method == "closed_form":
        if chi != 1:
            raise DesignError("the closed form F = −G̃1⁻¹(ρI + Ã1) needs all-wheel steering (vehicle.chi = 1); "
                              "with front steering use poles=...")
        if rho is None or not (rho > 0):
            raise DesignError(f"`rho` = {rho!r} is not allowed: expected a decay rate > 0 [1/s]")
        if abs(np.linalg.det(G)) < 1e-12 * max(1.0, np.linalg.norm(G) ** 2):
            raise DesignError("G̃1 is singular: the closed form needs an invertible input matrix")
        F = -np.linalg.solve(G, rho * np.eye(2) + A)
    elif method == "lqr":
        import control

        if rank < 2:
            raise DesignError(f"LQR needs a controllable pair; rank [G̃1, Ã1 G̃1] = {rank} < 2")
        m = B.shape[1]
        Qm = np.eye(2) if Q is None else np.asarray(Q, float)
        Rm = np.eye(m) if R is None else np.asarray(R, float)
        K, _, _ = control.lqr(A, B, Qm, Rm)
        k = -np.asarray(K)
        F = np.vstack([k, np.zeros(2)]) if chi == 0 else k
    else:
        raise DesignError(f"`method` = {method!r} is not allowed: expected 'place', 'closed_form' or 'lqr'")
    F = np.real_if_close(np.asarray(F)).astype(float)
    eig = np.linalg.eigvals(A + G @ F)
    tX = tau_X(eig)
    return Design(F=F, closed_loop_eigenvalues=eig, tau_X_closed=tX,
                  ratio_closed=reduced.tau_z / tX if math.isfinite(tX) else 0.0, method=method)
