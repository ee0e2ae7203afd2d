r"""Reduced model (τ_z → 0, ``eq:X_deltaRed0``), its linearization (``eq:A1tilde``) and time scales.

The reduced nonlinear ODE is :math:`\dot{\bar X} = A_1\bar X + G_1\hat F_y(A_2\bar X + G_2\bar U)`;
its Jacobian at an equilibrium is :math:`\tilde A_1 = A_1 + G_1\tilde C A_2`, with input matrix
:math:`\tilde G_1 = G_1\tilde C G_2`. ``tau_X`` is ``eq:tau_xOpen``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .model import SingleTrack
from .steady import Equilibrium, equilibrium, steady_state
from .tabulated import force_many

__all__ = ["ReducedModel", "reduce", "reduced_rhs", "reduced_jacobian", "FORCES", "tau_X", "critical_speed",
           "critical_speed_of", "steering_tendency", "NEUTRAL_RTOL"]

#: an understeer index within this relative distance of 1 is neutral steer (round-off of C̃1 l1/(C̃2 l2))
NEUTRAL_RTOL = 1e-9


def steering_tendency(understeer_index: float) -> str:
    """``"understeer"`` (index < 1), ``"oversteer"`` (> 1) or ``"neutral steer"`` (1 within :data:`NEUTRAL_RTOL`).

    The index is C̃₁l₁/(C̃₂l₂) (:attr:`ReducedModel.understeer_index`); a neutral-steer vehicle
    computes it as 1 up to round-off, which is neither under- nor oversteer.
    """
    x = float(understeer_index)
    if abs(x - 1.0) <= NEUTRAL_RTOL:
        return "neutral steer"
    return "oversteer" if x > 1.0 else "understeer"


def tau_X(eigs) -> float:
    r"""Time scale :math:`1/|\max\operatorname{Re}\lambda|` [s] (``eq:tau_xOpen``); inf if 0."""
    m = float(np.max(np.real(eigs)))
    return math.inf if m == 0.0 else 1.0 / abs(m)


def critical_speed(C1: float, C2: float, m: float, l1: float, l2: float) -> float:
    r"""Critical speed [m/s] where :math:`\det\tilde A_1 = 0`: :math:`v^2 = C_1C_2(l_1+l_2)^2/(m(C_1l_1-C_2l_2))`.

    Infinite for an understeer or neutral vehicle (:math:`C_1l_1 \le C_2l_2`); NaN when a
    stiffness is not positive (the formula does not apply). The stiffnesses are taken as fixed:
    see :func:`critical_speed_of` for stiffnesses that depend on v_x (LuGre σ1, σ2).
    """
    if not (C1 > 0 and C2 > 0):
        return math.nan
    d = C1 * l1 - C2 * l2
    if d <= 0:
        return math.inf
    return math.sqrt(C1 * C2 * (l1 + l2) ** 2 / (m * d))


def critical_speed_of(params) -> float:
    r"""Critical speed of the zero equilibrium, with C̃(0) recomputed at each speed.

    :math:`\tilde C(0)` contains :math:`2F_z(\sigma_1+\sigma_2)v_x` for LuGre tires, so the closed
    form of :func:`critical_speed` is only a first guess; :math:`\det\tilde A_1(v) = 0` is solved
    by Brent's method on a bracket found by scanning.
    """
    from scipy.optimize import brentq


    v = params.vehicle

    def C_at(vx):
        return steady_state(SingleTrack(params.with_vx(vx)), np.zeros((1, 2))).C[0]

    C = C_at(v.vx)
    guess = critical_speed(C[0], C[1], v.m, v.l1, v.l2)
    if not math.isfinite(guess):
        return guess
    depends = any(t.sigma1 != 0 or t.sigma2 != 0 for t in params.tires)
    if not depends:
        return guess

    def det(vx):
        m = SingleTrack(params.with_vx(vx))
        Cv = C_at(vx)
        return float(np.linalg.det(reduced_jacobian(m, Cv)))

    grid = np.geomspace(max(1e-3, guess / 50), guess * 50, 120)
    vals = [det(x) for x in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:], strict=True):
        if fa > 0 >= fb:
            return float(brentq(det, a, b, xtol=1e-12, rtol=1e-13))
    return math.inf


#: the steady forces :func:`reduced_rhs` evaluates: ``"exact"`` (:func:`singletrack.steady.steady_state`,
#: by quadrature) or ``"table"`` (:func:`singletrack.tabulated.force_many`, the compiled kernels' table)
FORCES = ("exact", "table")


def reduced_rhs(model: SingleTrack, X, U, *, force: str = "exact") -> np.ndarray:
    r"""Right-hand side of the reduced nonlinear ODE ``eq:X_deltaRed0``, :math:`A_1X + G_1\hat F_y(A_2X + G_2U)`.

    The one Python form of the reduced vector field. A loop's field is this field under its law:
    ``reduced_rhs(model, X, feedback_law(U*, F, X, X*, saturation))``
    (:func:`singletrack.control.laws.feedback_law`, or :meth:`singletrack.control.resolve.Loop.reduced_field`).

    Parameters
    ----------
    model : SingleTrack
    X : array (..., 2)
        States (β [rad], r [rad/s]), one or a batch over any leading dimensions.
    U : array (..., 2)
        Applied steering (δ1, δ2) [rad], broadcast against ``X``.
    force : {"exact", "table"}
        The steady force: exact (by quadrature), or the cubic-Hermite table of the compiled
        kernels (:mod:`singletrack.tabulated`, interpolation error ≤ 1e-10 × max|F̂|; exact beyond it).

    Returns
    -------
    ndarray (..., 2)
        Ẋ. With ``force="table"`` a batch gives exactly the values of single calls; with
        ``"exact"`` the quadrature of a batch is one matrix product, equal to single calls to rounding.

    Raises
    ------
    ValueError
        Naming ``force``, or the argument whose last dimension is not 2.
    """
    al = model.alpha(X, U)
    if force == "exact":
        Fy = steady_state(model, al.reshape(-1, 2)).Fy.reshape(al.shape)
    elif force == "table":
        Fy = np.stack([force_many(model, 0, al[..., 0]), force_many(model, 1, al[..., 1])], axis=-1)
    else:
        raise ValueError(f"force: {force!r} given; allowed: " + " or ".join(repr(f) for f in FORCES))
    return model.vehicle_rhs(X, Fy)


def reduced_jacobian(model: SingleTrack, C, gain=None) -> np.ndarray:
    r"""Jacobian of the reduced field at an equilibrium: :math:`\tilde A_1 = A_1 + G_1\,\mathrm{diag}(\tilde C)A_2`
    (``eq:A1tilde``), or with the delay-free feedback U = U* + F(X − X*),
    :math:`A_1 + G_1\,\mathrm{diag}(\tilde C)(A_2 + G_2F)`.

    Parameters
    ----------
    model : SingleTrack
    C : array (2,)
        :math:`\tilde C(\alpha^*)` [N/rad].
    gain : array (2, 2), optional
        F (None: open loop).
    """
    Cd = np.diag(np.asarray(C, dtype=float))
    if gain is None:
        return model.A1 + model.G1 @ Cd @ model.A2
    return model.A1 + model.G1 @ Cd @ (model.A2 + model.G2 @ np.asarray(gain, dtype=float))


@dataclass(frozen=True)
class ReducedModel:
    """Linearized reduced model at an equilibrium.

    Attributes
    ----------
    A, G : ndarray (2, 2)
        :math:`\\tilde A_1(\\alpha^*)`, :math:`\\tilde G_1(\\alpha^*)`.
    C : ndarray (2,)
        :math:`\\tilde C(\\alpha^*)` [N/rad].
    eigenvalues : ndarray (2,) complex
    hurwitz : bool
    tau_X, tau_z, ratio : float
        [s], [s], [-].
    understeer_index : float
        :math:`\\tilde C_1 l_1/(\\tilde C_2 l_2)`; > 1 oversteer.
    critical_speed : float
        [m/s]; inf for understeer.
    equilibrium : Equilibrium
    """

    A: np.ndarray
    G: np.ndarray
    C: np.ndarray
    eigenvalues: np.ndarray
    hurwitz: bool
    tau_X: float
    tau_z: float
    ratio: float
    understeer_index: float
    critical_speed: float
    equilibrium: Equilibrium
    vx: float
    chi: int

    @property
    def status(self) -> int:
        return self.equilibrium.status

    @property
    def message(self) -> str:
        return self.equilibrium.message

    def to_statespace(self):
        """The reduced linear model as a :class:`control.StateSpace` (states β, r; inputs δ1, δ2)."""
        import control

        return control.ss(self.A, self.G, np.eye(2), np.zeros((2, 2)),
                          states=["beta", "r"], inputs=["delta1", "delta2"], outputs=["beta", "r"],
                          name="singletrack_reduced")

    def to_xarray(self):
        """Ã1, G̃1, C̃ and the eigenvalues as an :class:`xarray.Dataset`."""
        import xarray as xr

        ev = np.asarray(sorted(self.eigenvalues, key=lambda e: -e.real))
        return xr.Dataset(
            {"A": (("state", "state_in"), self.A), "G": (("state", "input"), self.G),
             "C": ("axle", self.C, {"units": "N/rad"}),
             "eigenvalue_real": ("mode", ev.real, {"units": "1/s"}),
             "eigenvalue_imag": ("mode", ev.imag, {"units": "1/s"})},
            coords={"state": ["beta", "r"], "state_in": ["beta", "r"], "input": ["delta1", "delta2"],
                    "axle": ["front", "rear"], "mode": [0, 1]},
            attrs={"vx": self.vx, "tau_X": self.tau_X, "tau_z": self.tau_z, "ratio_tau_z_tau_X": self.ratio,
                   "understeer_index": self.understeer_index, "critical_speed": self.critical_speed,
                   "hurwitz": int(self.hurwitz), "status": self.status, "message": self.message},
        )

    def to_dict(self) -> dict:
        return {
            "A": self.A.tolist(),
            "G": self.G.tolist(),
            "eigenvalues": [[float(e.real), float(e.imag)] for e in sorted(self.eigenvalues, key=lambda e: -e.real)],
            "tau_X": _finite(self.tau_X),
            "hurwitz": bool(self.hurwitz),
        }


def _finite(x: float):
    return None if not math.isfinite(x) else float(x)


def reduce(model: SingleTrack, eq: Equilibrium | None = None) -> ReducedModel:
    """Linearize the reduced model at ``eq`` (default: the zero-steering equilibrium)."""
    if eq is None:
        eq = equilibrium(model)
    v = model.params.vehicle
    C = np.asarray(eq.C, dtype=float)
    A = reduced_jacobian(model, C)
    G = model.G1 @ np.diag(C) @ model.G2
    eigs = np.linalg.eigvals(A)
    tX = tau_X(eigs)
    ui = (C[0] * v.l1) / (C[1] * v.l2) if C[1] != 0 else math.inf
    at_zero = bool(np.all(np.asarray(eq.U) == 0) and np.all(np.abs(eq.alpha) == 0))
    vcr = critical_speed_of(model.params) if at_zero else critical_speed(C[0], C[1], v.m, v.l1, v.l2)
    return ReducedModel(
        A=A, G=G, C=C, eigenvalues=eigs, hurwitz=bool(np.all(eigs.real < 0)), tau_X=tX,
        tau_z=model.tau_z, ratio=model.tau_z / tX if math.isfinite(tX) else 0.0,
        understeer_index=ui, critical_speed=vcr,
        equilibrium=eq, vx=v.vx, chi=v.chi,
    )
