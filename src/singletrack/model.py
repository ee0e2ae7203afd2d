r"""The ODE-PDE single-track model: physical per-axle form and the general state-space form.

Per axle i (docs/model.md), with the transport rate :math:`c_i = v_x/L_i`, the bristle PDE of
both carcasses reads

.. math::

    \partial_t z_i + c_i \partial_\xi z_i = c_i\,[-a_i(\alpha_i)\, z_i + \gamma_i(t)],
    \qquad z_i(0, t) = 0,

where the *source* :math:`\gamma_i` does not depend on ξ:

.. math::

    \gamma_i = a_i\psi_i \int_0^1 \bar p_i z_i + \psi_i\Bigl(\bar p_i(1) z_i(1)
               - \int_0^1 \bar p_i' z_i\Bigr) + b_i(\alpha_i),

with :math:`a_i = \bar\sigma_{0,i}|\alpha_i|_\varepsilon/\bar g_i`, :math:`b_i = 2\bar\mu_i\alpha_i/\bar g_i`
and :math:`\psi_i = 0` for the rigid carcass (``Eq:PDEz``), and :math:`b_i = 2\phi_i\alpha_i`,
:math:`\bar g_i = \bar\mu_i` for the flexible one (``Eq:PDEzFlex``). The state z enters the
vehicle only through three functionals, :math:`P_z = \int \bar p z`, :math:`z(1)` and
:math:`P_{p'z} = \int \bar p' z`; the axle force (``eq:Fi``) with the *total* derivative
:math:`dz/dt = c(-a z + \gamma)` is

.. math::

    F_{yi} = F_{zi}\bigl[\bar\sigma_{0,i} P_z + \bar\sigma_{1,i} c_i(-a_i P_z + \gamma_i)\bigr]
             + 2F_{zi}\bar\sigma_{2,i}\alpha_i .

This is the form every scheme discretizes. :meth:`SingleTrack.general_form` builds the
paper's abstract interconnection ``eq:originalSystems`` from the same parameters, with the
1/τ_z factor on the σ̄1 terms restored (docs/discrepancies.md, "The σ̄1 factor").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .params import Params, TireParams, paper

__all__ = ["AxleModel", "SingleTrack", "GeneralForm", "build_model", "matvec"]


def matvec(M: np.ndarray, v, name: str = "v") -> np.ndarray:
    """M v for a 2 × 2 matrix and vectors v of shape (..., 2), over any leading dimensions.

    One state is ``M @ v``; a batch is the same matrix-vector product per state (a stacked
    ``matmul``), so a batch gives exactly the values of single calls. (``v @ M.T`` on a stack is a
    matrix-matrix product whose rounding differs from ``M @ v`` in the last bit.)

    Parameters
    ----------
    M : ndarray (2, 2)
    v : array (..., 2)
    name : str
        The argument's name in the error message.

    Raises
    ------
    ValueError
        Naming ``name``, when the last dimension of ``v`` is not 2.
    """
    v = np.asarray(v, dtype=float)
    if v.ndim == 0 or v.shape[-1] != 2:
        raise ValueError(f"{name}: shape {v.shape} given; allowed: (2,) or (..., 2)")
    if v.ndim == 1:
        return M @ v
    return (M @ np.ascontiguousarray(v)[..., None])[..., 0]


class AxleModel:
    """Physical coefficients of one axle's tire PDE and force law (see module docstring).

    Parameters
    ----------
    tire : TireParams
    vx : float
        Longitudinal speed [m/s].
    """

    def __init__(self, tire: TireParams, vx: float) -> None:
        self.tire = tire
        self.vx = float(vx)
        self.Fz = tire.Fz
        self.L = tire.L
        #: transport rate c_i = v_x / L_i [1/s]
        self.c = self.vx / tire.L
        #: dimensionless groups σ̄0 = σ0 L, σ̄1 = σ1 L [s], σ̄2 = σ2 v_x
        self.sb0 = tire.sigma0 * tire.L
        self.sb1 = tire.sigma1 * tire.L
        self.sb2 = tire.sigma2 * self.vx
        self.psi = tire.psi
        self.phi = tire.phi
        self.flexible = tire.carcass == "flexible"
        self.eps = tire.eps
        self.mu = tire.mu
        self.g = tire.gfun
        self.pressure = tire.pressure
        self.p1 = tire.pressure.p1

    # --- friction-dependent coefficients -------------------------------------------------
    def abs_eps(self, alpha):
        r""":math:`|\alpha|_\varepsilon = \sqrt{\alpha^2 + \varepsilon}`."""
        alpha = np.asarray(alpha, dtype=float)
        return np.sqrt(alpha * alpha + self.eps) if self.eps > 0 else np.abs(alpha)

    def a(self, alpha):
        r"""Relaxation coefficient :math:`a = \bar\sigma_0|\alpha|_\varepsilon/\bar g(\alpha)` [-]."""
        return self.sb0 * self.abs_eps(alpha) / self.g.value(alpha, self.vx)

    def b(self, alpha):
        r"""Slip source :math:`b = 2\bar\mu\alpha/\bar g` (rigid) or :math:`2\phi\alpha` (flexible)."""
        alpha = np.asarray(alpha, dtype=float)
        if self.flexible:
            return 2.0 * self.phi * alpha
        return 2.0 * self.mu.value(alpha, self.vx) * alpha / self.g.value(alpha, self.vx)

    def k(self, alpha):
        r"""Steady-profile amplitude :math:`2\bar\mu\alpha/\bar g` (= :math:`b/(1-\psi)`) [-]."""
        alpha = np.asarray(alpha, dtype=float)
        return 2.0 * self.mu.value(alpha, self.vx) * alpha / self.g.value(alpha, self.vx)

    # --- functionals of z ------------------------------------------------------------------
    def source(self, alpha, Pz, z1, Pdpz):
        r"""ξ-independent source :math:`\gamma` of the PDE (module docstring)."""
        g = self.b(alpha)
        if self.psi != 0.0:
            g = g + self.a(alpha) * self.psi * Pz + self.psi * (self.p1 * z1 - Pdpz)
        return g

    def force(self, alpha, Pz, z1, Pdpz):
        """Axle force F_y [N] (``eq:Fi``, total-derivative damping)."""
        F = self.Fz * self.sb0 * Pz + 2.0 * self.Fz * self.sb2 * np.asarray(alpha, dtype=float)
        if self.sb1 != 0.0:
            gam = self.source(alpha, Pz, z1, Pdpz)
            F = F + self.Fz * self.sb1 * self.c * (-self.a(alpha) * Pz + gam)
        return F

    def functionals(self, z: Callable[[np.ndarray], np.ndarray]):
        """(∫p z, z(1), ∫p' z) of a callable profile, by the pressure's quadrature."""
        nodes, w = self.pressure.rule(0.0)
        zn = z(nodes)
        Pz = float(np.dot(w * self.pressure.p(nodes), zn))
        Pdpz = float(np.dot(w * self.pressure.dp(nodes), zn))
        return Pz, float(z(np.array([1.0]))[0]), Pdpz

    def pde_rhs(self, alpha, z, dz_dxi, Pz, z1, Pdpz):
        r""":math:`\partial_t z = -c\,\partial_\xi z + c(-a z + \gamma)` at sampled points."""
        gam = self.source(alpha, Pz, z1, Pdpz)
        return -self.c * dz_dxi + self.c * (-self.a(alpha) * z + gam)


class SingleTrack:
    """The single-track ODE-PDE model (``eq:rigid``, ``eq:slipAngles``, ``eq:Fi``, ``Eq:PDEz``).

    Parameters
    ----------
    params : Params
    """

    def __init__(self, params: Params) -> None:
        self.params = params
        v = params.vehicle
        self.vx = v.vx
        self.axles = (AxleModel(params.front, v.vx), AxleModel(params.rear, v.vx))
        #: vehicle matrices of ``eq:MatricesOOO`` and ``eq:A2G2``
        self.A1 = np.array([[0.0, -1.0], [0.0, 0.0]])
        self.G1 = -np.array([[1.0 / (v.m * v.vx), 1.0 / (v.m * v.vx)], [v.l1 / v.Iz, -v.l2 / v.Iz]])
        self.A2 = np.array([[1.0, v.l1 / v.vx], [1.0, -v.l2 / v.vx]])
        self.G2 = -np.array([[1.0, 0.0], [0.0, float(v.chi)]])
        self.tau_z = params.tau_z

    def alpha(self, X, U):
        """Apparent slip angles α = A2 X + G2 U [rad] (``eq:relVel``).

        Parameters
        ----------
        X : array (..., 2)
            States (β [rad], r [rad/s]), one or a batch over any leading dimensions.
        U : array (..., 2)
            Steering (δ1, δ2) [rad], broadcast against ``X``.

        Returns
        -------
        ndarray (..., 2)
            α per state; a batch gives, state by state, exactly the values of single calls.
        """
        return matvec(self.A2, X, "X") + matvec(self.G2, U, "U")

    def vehicle_rhs(self, X, Fy):
        """Ẋ = A1 X + G1 F_y (``eq:rigid``).

        Parameters
        ----------
        X : array (..., 2)
            States (β [rad], r [rad/s]), one or a batch over any leading dimensions.
        Fy : array (..., 2)
            Axle forces [N], broadcast against ``X``.

        Returns
        -------
        ndarray (..., 2)
            Ẋ per state; a batch gives, state by state, exactly the values of single calls.
        """
        return matvec(self.A1, X, "X") + matvec(self.G1, Fy, "Fy")

    def rhs_from_functionals(self, X, U, Pz, z1, Pdpz):
        """Vehicle derivative, per-axle sources γ_i and forces F_yi from the z-functionals.

        Returns
        -------
        Xdot : ndarray, shape (2,)
        gamma : ndarray, shape (2,)
        a : ndarray, shape (2,)
        Fy : ndarray, shape (2,)
        """
        al = self.alpha(X, U)
        gam = np.empty(2)
        a = np.empty(2)
        Fy = np.empty(2)
        for i, ax in enumerate(self.axles):
            gam[i] = ax.source(al[i], Pz[i], z1[i], Pdpz[i])
            a[i] = ax.a(al[i])
            Fy[i] = ax.force(al[i], Pz[i], z1[i], Pdpz[i])
        return self.vehicle_rhs(X, Fy), gam, a, Fy

    def general_form(self, paper_literal: bool = False) -> "GeneralForm":
        """The abstract interconnection ``eq:originalSystems`` built from the parameters.

        Parameters
        ----------
        paper_literal : bool
            If True, build K_2 and h_1 exactly as printed in ``eq:MatricesOOO`` (without the
            1/τ_z factor on the σ̄1 terms). The default restores the factor, which is what
            the physical force ``eq:Fi`` gives (docs/model.md).
        """
        return GeneralForm.from_model(self, paper_literal=paper_literal)


@dataclass(frozen=True)
class GeneralForm:
    r"""Matrices, kernels and functions of ``eq:originalSystems``/``eq:operatorK``.

    ODE: :math:`\dot X = A_1X + G_1[\mathscr K_1 z + \Sigma(\alpha)\mathscr K_2 z] + G_1h_1(\alpha)`;
    PDE: :math:`\tau_z z_t + \Lambda z_\xi = \Sigma(\alpha)[z + \mathscr K_3 z] + \mathscr K_4 z + h_2(\alpha)`,
    with :math:`\mathscr K_i\zeta = \int K_i\zeta` and :math:`\mathscr K_4\zeta = \int K_4\zeta + K_5\zeta(1)`.
    Kernels are callables returning arrays of shape ``(len(xi), 2, 2)``.
    """

    A1: np.ndarray
    G1: np.ndarray
    A2: np.ndarray
    G2: np.ndarray
    Lam: np.ndarray
    tau_z: float
    K1: Callable
    K2: Callable
    K3: Callable
    K4: Callable
    K5: np.ndarray
    Sigma: Callable
    h1: Callable
    h2: Callable

    @classmethod
    def from_model(cls, model: SingleTrack, paper_literal: bool = False) -> "GeneralForm":
        p = model.params
        Lb = p.Lbar_value
        tz = model.tau_z
        ax = model.axles
        Lbi = np.array([a.L / Lb for a in ax])  # L̄_i = L_i / L̄
        s1 = 1.0 if paper_literal else 1.0 / tz

        def diag_kernel(f):
            def K(xi):
                xi = np.atleast_1d(np.asarray(xi, dtype=float))
                out = np.zeros((xi.size, 2, 2))
                for i in range(2):
                    out[:, i, i] = f(i, xi)
                return out
            return K

        K1 = diag_kernel(lambda i, xi: ax[i].Fz * ax[i].sb0 * ax[i].pressure.p(xi))
        K2 = diag_kernel(lambda i, xi: ax[i].Fz * ax[i].sb1 * s1 * ax[i].pressure.p(xi))
        K3 = diag_kernel(lambda i, xi: -ax[i].psi * ax[i].pressure.p(xi))
        K4 = diag_kernel(lambda i, xi: -ax[i].psi / Lbi[i] * ax[i].pressure.dp(xi))
        K5 = np.diag([ax[i].psi / Lbi[i] * ax[i].p1 for i in range(2)])
        Lam = np.diag(1.0 / Lbi)

        def Sigma(alpha):
            return np.diag([-ax[i].a(alpha[i]) / Lbi[i] for i in range(2)])

        def h1(alpha):
            out = np.zeros(2)
            for i in range(2):
                a_ = ax[i]
                mu_g = a_.mu.value(alpha[i], a_.vx) / a_.g.value(alpha[i], a_.vx)
                out[i] = 2 * a_.Fz * (a_.sb1 * s1 * mu_g / Lbi[i] + a_.sb2) * alpha[i]
            return out

        def h2(alpha):
            return np.array([ax[i].b(alpha[i]) / Lbi[i] for i in range(2)])

        return cls(model.A1, model.G1, model.A2, model.G2, Lam, tz, K1, K2, K3, K4, K5, Sigma, h1, h2)

    def rhs(self, X, U, xi, w, z, dz, z1):
        r"""Right-hand sides (Ẋ, ∂z/∂t) of ``eq:originalSystems`` on quadrature nodes.

        Parameters
        ----------
        xi, w : ndarray, shape (n,)
            Quadrature nodes and weights on [0, 1] (integrals are Σ w f(ξ)).
        z, dz : ndarray, shape (n, 2)
            z and ∂z/∂ξ at the nodes.
        z1 : ndarray, shape (2,)
            z(1), the trace used by K_5.
        """
        alpha = matvec(self.A2, X, "X") + matvec(self.G2, U, "U")  # eq:relVel, as SingleTrack.alpha
        S = self.Sigma(alpha)

        def op(K):
            return np.einsum("n,nij,nj->i", w, K(xi), z)

        K3z = op(self.K3)
        K4z = op(self.K4) + self.K5 @ np.asarray(z1, dtype=float)
        Xdot = self.A1 @ X + self.G1 @ (op(self.K1) + S @ op(self.K2)) + self.G1 @ self.h1(alpha)
        zt = ((z + K3z[None, :]) @ S.T + K4z[None, :] + self.h2(alpha)[None, :] - dz @ self.Lam.T) / self.tau_z
        return Xdot, zt


def build_model(params: Params | None = None) -> SingleTrack:
    """The model for ``params`` (the ``paper`` preset when None)."""

    return SingleTrack(params if params is not None else paper())
