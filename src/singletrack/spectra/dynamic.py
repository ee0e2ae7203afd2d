r"""Spectrum and responses of the full ODE-PDE under any LTI output-feedback controller.

The plant is the linearized ODE-PDE in open loop (:mod:`singletrack.linearization`), the
controller an :class:`~singletrack.control.lti.LTIController` :math:`K = (A_K, B_K, C_K, D_K)`
reading the exact outputs :math:`y = C_X\delta X + C_F\delta F` (β, r, a_y;
:func:`~singletrack.control.observer.output_split`) and commanding the steering through the input
delay δ_U:

.. math::

    \dot x_K = A_Kx_K + B_K y, \qquad \delta U(t) = E\,v(t - \delta_U), \qquad v = C_Kx_K + D_Ky,

E placing the driven channels (δ1, δ2) in U.

**Route 1** (:meth:`DynamicLoop.matrix`): the plant's Chebyshev collocation with its input
columns and output rows (:func:`~singletrack.spectra.collocation.plant_io`:
:math:`\dot p = Ap + B\delta U`, :math:`y = C_pp + D_p\delta U`), the controller states, and one
Chebyshev delay line per driven channel that carries the command v; the line's inflow
:math:`v = C_Kx_K + D_K(C_pp + D_p\delta U)` is an algebraic row of the state. Without delay
:math:`\delta U = Ev` closes an algebraic loop through the direct terms,
:math:`(I - D_KD_pE)\,v = C_Kx_K + D_KC_pp`, which must be solvable (a well-posed loop).

**Route 2** (:meth:`DynamicLoop.chi`): the Laplace transform eliminates the tire PDEs
(:math:`D_i\delta\hat F_i = \hat H_i\delta\hat\alpha_i`, ``eq:operatorK``) and leaves
:math:`4 + n_K` linear equations in :math:`(\delta X, \delta F, x_K)` with
:math:`z = e^{-s\delta_U}`,

.. math::

    \mathcal M(s) = \begin{pmatrix}
        sI - A_1 & -G_1 & 0 \\
        -\operatorname{diag}(\hat H)(A_2 + zG_2ED_KC_X)
            & \operatorname{diag}(D) - z\operatorname{diag}(\hat H)G_2ED_KC_F
            & -z\operatorname{diag}(\hat H)G_2EC_K \\
        -B_KC_X & -B_KC_F & sI - A_K
    \end{pmatrix}.

Its determinant is entire; its zeros are the eigenvalues. z enters the two force rows only, so
:math:`\det\mathcal M` is quadratic in z (the delay margin's polynomial). It grows as
:math:`s^{2 + n_K}`; the certificate counts the zeros of :math:`\det\mathcal M/(s + \omega_0)^{n_K}`.
The observer-based compensator (:func:`~singletrack.control.lti.observer_compensator`) gives the
observer route's :math:`\mathcal M` (:mod:`singletrack.spectra.observed`) without delay.

The **frequency response** from the open-loop steering :math:`U_{ol}` (added to the controller's
command at the plant input) solves :math:`\mathcal M(s)\,(\hat X, \hat F, \hat x_K) =
(0, \operatorname{diag}(\hat H)G_2\hat U_{ol}, 0)` with the tire's transfer function
(:math:`D_i = 1`).

The **reduced prediction** closes the same controller around the reduced model (τ_z → 0,
``eq:X_deltaRed0``) with its outputs :math:`y = C_yX + D_yU`
(:func:`~singletrack.control.observer.output_matrices`), the delay ignored.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..control.lti import LTIController, lti_controller
from ..control.observer import output_matrices, output_split
from ..errors import ConfigError
from ..linearization import LinearizedSystem
from ..reduced import reduce
from .chebyshev import cheb_grid
from .collocation import plant_io
from .observed import LoopMatrices, balance_forces

__all__ = ["DynamicLoop", "dynamic_loop"]


def _solve_loop(W, path="controller.statespace"):
    """(I − W)⁻¹, or ConfigError when the loop through the direct terms is not well posed."""
    M = np.eye(W.shape[0]) - W
    if W.size and np.linalg.cond(M) > 1e12:
        raise ConfigError(path, "I − D_K·D_y is singular", "a well-posed loop: the direct terms D_K (controller) "
                          "and D_y (a_y's steering term) must not cancel the identity",
                          "Give the controller a strictly proper output (D = 0), or a delay.")
    return np.linalg.inv(M)


@dataclass(frozen=True, eq=False)
class DynamicLoop(LoopMatrices):
    """The full linearized ODE-PDE under an LTI controller with input delay (module docstring).

    It offers what `singletrack.spectra.spectrum` runs on a loop (as the observer-based and
    the lumped-tire loops do): `discrete_eigenvalues`, `chi`, `certificate_function`,
    `reduced_eigenvalues`, `scale`, `describe`, and `delay_polynomial` / `with_delay` for the
    delay margin.

    Attributes
    ----------
    lin : LinearizedSystem
        The open-loop linearization at the operating point (its gain is not used).
    controller : LTIController
    delay : float
        δ_U [s].
    """

    lin: LinearizedSystem
    controller: LTIController
    delay: float = 0.0
    _cache: dict = field(default_factory=dict, repr=False)

    def _reduced(self):
        """(ReducedModel, C_y, D_y) at the operating point, computed once per loop."""
        if "reduced" not in self._cache:
            lin = self.lin
            red = reduce(lin.model, lin.equilibrium)
            self._cache["reduced"] = (red, *output_matrices(lin.model, red, self.controller.inputs))
        return self._cache["reduced"]

    @property
    def delayed(self) -> bool:
        """Whether the command is delayed (δ_U > 0 and a controller that commands anything)."""
        K = self.controller
        return self.delay > 0 and bool(np.any(K.C != 0) or np.any(K.D != 0))

    def _split(self):
        return output_split(self.controller.inputs, self.lin.model.params.vehicle.m)

    def _E(self) -> np.ndarray:
        ch = self.controller.channels
        E = np.zeros((2, len(ch)))
        for j, c in enumerate(ch):
            E[c, j] = 1.0
        return E

    # --- route 1 --------------------------------------------------------------------------

    def matrix(self, n: int, m: int | None = None) -> np.ndarray:
        r"""Route-1 matrix. State: :math:`[\delta X, z_1, z_2, x_K, w_1(\theta), \ldots]`, one line per channel."""
        K, lin = self.controller, self.lin
        delayed = self.delayed
        n = int(n)
        m = (int(m) if m is not None else n) if delayed else 0
        CX, CF = self._split()
        Apl, Bpl, Cp, Dp = plant_io(lin, CX, CF, n)
        npl, nk = Apl.shape[0], K.order
        E = self._E()
        ch = list(K.channels)
        nch = len(ch)
        Ck, Dk = K.C[ch], K.D[ch]
        size = npl + nk + nch * m
        ip, ik = slice(0, npl), slice(npl, npl + nk)
        V = np.zeros((nch, size))          # the command v without its direct term through δU
        V[:, ip] = Dk @ Cp
        V[:, ik] = Ck
        if delayed:
            S = np.zeros((nch, size))      # δU = E w(θ = −δ_U), the lines' outflow
            for j in range(nch):
                S[j, npl + nk + j * m + m - 1] = 1.0
            Urow = S
            V = V + Dk @ Dp @ E @ S
        else:
            Urow = _solve_loop(Dk @ Dp @ E) @ V
        A = np.zeros((size, size))
        A[ip, ip] = Apl
        A[ip] += Bpl @ E @ Urow
        A[ik, ik] += K.A
        A[ik] += K.B @ (Dp @ E @ Urow)
        A[ik, ip] += K.B @ Cp
        if delayed:
            Dm = cheb_grid(m).D
            d = self.delay
            for j in range(nch):
                off = npl + nk + j * m
                A[off:off + m, off:off + m] += -Dm[1:, 1:] / d
                A[off:off + m, :] += np.outer(-Dm[1:, 0] / d, V[j])
        return A

    # --- route 2 --------------------------------------------------------------------------

    def system_matrix(self, s, D, H, z=None):
        r"""The matrix :math:`\mathcal M(s)` (module docstring) at the points ``s``, forces balanced by C̃.

        ``D, H``: per axle the force's diagonal coefficient and the slip's gain (``D_i`` and
        :math:`\hat H_i` for the entire function, 1 and the transfer function for a response);
        ``z`` replaces :math:`e^{-s\delta_U}`. Returns ``(M (n, 4 + n_K, 4 + n_K), c (2,))``.
        """
        K, lin = self.controller, self.lin
        s = np.asarray(s, dtype=complex)
        if z is None:
            z = np.exp(-s * self.delay) if self.delayed else np.ones_like(s)
        z = np.broadcast_to(np.asarray(z, dtype=complex), s.shape)
        CX, CF = self._split()
        nk = K.order
        size = 4 + nk
        M, Hd = self.plant_rows(s, D, H, size)
        # δU = z (C_K x_K + D_K (C_X δX + C_F δF)), the full rows of K (zero where not driven)
        Urow = np.hstack([K.D @ CX, K.D @ CF, K.C])                     # (2, 4 + n_K)
        M[:, 2:4, :] -= z[:, None, None] * (Hd @ (lin.G2 @ Urow))
        M[:, 4:, 0:2] = -K.B @ CX
        M[:, 4:, 2:4] = -K.B @ CF
        M[:, 4:, 4:] = s[:, None, None] * np.eye(nk) - K.A
        return M, balance_forces(M, lin.axles)

    def certificate_function(self, sigma: float, scale: float):
        r""":math:`\det\mathcal M(s)/(s + \omega_0)^{n_K}`, :math:`\omega_0 = |\sigma| + \text{scale} + 1`
        (≈ s² at ∞)."""
        w0 = abs(sigma) + scale + 1.0
        nk = self.controller.order
        return lambda s: self.chi(s) / (np.asarray(s, dtype=complex) + w0) ** nk

    def with_delay(self, delay: float) -> "DynamicLoop":
        """The same loop with another input delay δ_U [s]."""
        return DynamicLoop(self.lin, self.controller, float(delay), self._cache)

    def response(self, s, H) -> tuple[np.ndarray, np.ndarray]:
        r"""(δX̂, δF̂), each (n, 2, 2 inputs), per unit open-loop steering at ``s``; H the tire transfer functions."""
        s = np.asarray(s, dtype=complex)
        one = np.ones_like(s)
        M, c = self.system_matrix(s, (one, one), H)
        Hd = np.zeros((s.size, 2, 2), dtype=complex)
        Hd[:, 0, 0], Hd[:, 1, 1] = H
        rhs = np.zeros((s.size, M.shape[-1], 2), dtype=complex)
        rhs[:, 2:4, :] = (Hd @ self.lin.G2) / c[None, :, None]
        with np.errstate(all="ignore"):
            sol = np.linalg.solve(M, rhs)
        return sol[:, 0:2, :], sol[:, 2:4, :] * c[None, :, None]

    # --- the reduced prediction -------------------------------------------------------------

    def reduced_matrix(self) -> np.ndarray:
        """The reduced closed loop's matrix on (δX, x_K), delay ignored (module docstring)."""
        K = self.controller
        red, Cy, Dy = self._reduced()
        E = self._E()
        ch = list(K.channels)
        Ck, Dk = K.C[ch], K.D[ch]
        Wi = _solve_loop(Dk @ Dy @ E)
        Gx = E @ Wi @ (Dk @ Cy)            # δU = Gx δX + Gk x_K
        Gk = E @ Wi @ Ck
        return np.block([[red.A + red.G @ Gx, red.G @ Gk],
                         [K.B @ (Cy + Dy @ Gx), K.A + K.B @ Dy @ Gk]])

    def reduced_delay_polynomial(self, s):
        r""":math:`(c_0, c_1, c_2)` of the reduced loop's :math:`\det` in :math:`z = e^{-s\delta_U}` (its delay margin).

        Unknowns :math:`(X, x_K, U)`: :math:`(sI - \tilde A_1)X = \tilde G_1U`,
        :math:`(sI - A_K)x_K = B_K(C_yX + D_yU)`, :math:`U = zE(C_Kx_K + D_K(C_yX + D_yU))`; z enters
        the two U rows only.
        """
        K = self.controller
        red, Cy, Dy = self._reduced()
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        nk = K.order
        size = 4 + nk

        def det(z):
            M = np.zeros(s.shape + (size, size), dtype=complex)
            M[:, 0:2, 0:2] = s[:, None, None] * np.eye(2) - red.A
            M[:, 0:2, -2:] = -red.G
            M[:, 2:2 + nk, 0:2] = -K.B @ Cy
            M[:, 2:2 + nk, 2:2 + nk] = s[:, None, None] * np.eye(nk) - K.A
            M[:, 2:2 + nk, -2:] = -K.B @ Dy
            M[:, -2:, -2:] = np.eye(2)
            M[:, -2:, :] -= z * np.hstack([K.D @ Cy, K.C, K.D @ Dy])[None]
            return np.linalg.det(M)

        p0, p1, pm = det(0.0), det(1.0), det(-1.0)
        return p0, 0.5 * (p1 - pm), 0.5 * (p1 + pm) - p0

    def reduced_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of :meth:`reduced_matrix`, rightmost first."""
        ev = np.linalg.eigvals(self.reduced_matrix())
        return ev[np.lexsort((-ev.imag, -ev.real))]

    def scale(self, ev) -> float:
        """Frequency scale [rad/s]: the largest of 1, the reduced poles, the controller's and |λ| of ``ev[:4]``."""
        return float(max([1.0, *np.abs(self.reduced_eigenvalues()), *np.abs(self.controller.poles)]
                         + [abs(e) for e in np.asarray(ev)[:4]]))

    def describe(self) -> dict:
        """The ``extra`` entries of a spectrum: the controller and the reduced prediction."""
        return {"controller": self.controller.describe(),
                "reduced_prediction": [[float(e.real), float(e.imag)] for e in self.reduced_eigenvalues()]}


def dynamic_loop(lin: LinearizedSystem, controller, delay: float = 0.0) -> DynamicLoop:
    """The :class:`DynamicLoop` of an open-loop linearization and a controller (StateSpace or LTIController).

    Raises
    ------
    ConfigError
        ``controller``: not a controller; a δ2 command on a car without rear steering; a gain in
        ``lin`` as well (a state feedback and a dynamic controller at once).
    """
    if lin.gain is not None and np.any(lin.gain != 0):
        raise ConfigError("controller.statespace", "a dynamic controller and a gain",
                          "either a state-feedback gain / poles or a dynamic controller, not both")
    K = lti_controller(controller, path="controller.statespace")
    K.check_for(lin.model.params.vehicle.chi)
    return DynamicLoop(lin, K, float(delay))
