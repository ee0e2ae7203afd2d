r"""Linearization of the full ODE-PDE model about an equilibrium (``eq:originalSystems``).

Per axle (index dropped) the model object (:class:`~singletrack.model.AxleModel`) gives the PDE
:math:`z_t + c z_\xi = c(-a(\alpha)z + \gamma)`, :math:`z(0, t) = 0`, whose ξ-independent source
:math:`\gamma(\alpha, P_z, z_1, P_{p'z})` and axle force :math:`F(\alpha, P_z, z_1, P_{p'z})`
(``eq:Fi``, total-derivative damping) are *affine* in the three functionals
:math:`P_z = \int\bar p z`, :math:`z_1 = z(1)`, :math:`P_{p'z} = \int\bar p' z`. About an
equilibrium :math:`(X^*, U^*, \alpha^*, z^*)` with the steady profile
:math:`z^*(\xi) = k\,\xi\varphi(a^*\xi)` (Lemma ``prop:pass``), write
:math:`z = z^* + \hat z`, :math:`\alpha = \alpha^* + \delta\alpha`:

.. math::

    \hat z_t + c\hat z_\xi &= c\bigl[-a^*\hat z + f(\xi)\,\delta\alpha + \delta\gamma\bigr],
    \qquad f(\xi) = -a'(\alpha^*)\,z^*(\xi), \\
    \delta\gamma &= g_P\,\delta P_z + g_1\,\delta z_1 + g_D\,\delta P_{p'z} + g_\alpha\,\delta\alpha, \\
    \delta F &= F_P\,\delta P_z + F_1\,\delta z_1 + F_D\,\delta P_{p'z} + F_\alpha\,\delta\alpha .

The coefficients of the functionals are read off the model's own ``source`` and ``force``
(they are affine, so one unit evaluation minus the zero evaluation is exact up to rounding).
The α-coefficients need :math:`a'(\alpha)` and :math:`b'(\alpha)`, which come analytically
from the friction laws' ``deriv``:

.. math::

    a' = \bar\sigma_0\Bigl(\frac{\partial_\alpha|\alpha|_\varepsilon}{\bar g}
          - \frac{|\alpha|_\varepsilon\bar g'}{\bar g^2}\Bigr), \qquad
    b' = \begin{cases} 2\phi & \text{flexible}\\
          2\bar\mu/\bar g + 2\alpha(\bar\mu'\bar g - \bar\mu\bar g')/\bar g^2 & \text{rigid,}\end{cases}

with :math:`\partial_\alpha|\alpha|_\varepsilon = \alpha/|\alpha|_\varepsilon` (ε > 0) or
:math:`\operatorname{sign}\alpha` (ε = 0). At :math:`\alpha^* = 0` with ε = 0, :math:`|\alpha|`
is not differentiable, but it multiplies :math:`z^* = 0` and :math:`P_z^* = 0`, so the product
:math:`a(\alpha)z` is differentiable with derivative :math:`a^*\hat z = 0`: the value used for
:math:`a'(0)` is irrelevant (we use 0). Then
:math:`g_\alpha = b' + a'\psi P_z^*` and
:math:`F_\alpha = F_z\bar\sigma_1 c(-a'P_z^* + g_\alpha) + 2F_z\bar\sigma_2`. The tests check all
coefficients against finite differences of the model's own functions.

The vehicle part is :math:`\delta\dot X = A_1\delta X + G_1\delta F` with
:math:`\delta\alpha = A_2\delta X + G_2\delta U` and the state feedback of ``eq:controlLwX``,
:math:`U = U^* + F_g(X(t-\delta_U) - X^*)`, so that
:math:`\delta\alpha = K_x\delta X(t) + K_d\delta X(t - \delta_U)` with :math:`K_x = A_2`,
:math:`K_d = G_2F_g` (for :math:`\delta_U = 0`, :math:`K_x = A_2 + G_2F_g`, :math:`K_d = 0`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .checks import check_delay, check_gain
from .errors import ConfigError
from .model import AxleModel, SingleTrack
from .params import Params
from .steady import Equilibrium, cornering_stiffness, steady_profile
from .tire.pressure import Uniform

__all__ = ["AxleLinearization", "LinearizedSystem", "linearize", "zero_equilibrium"]


@dataclass(frozen=True)
class AxleLinearization:
    """Coefficients of one axle's linearized PDE and force (module docstring).

    Attributes
    ----------
    alpha : float
        Slip angle :math:`\\alpha^*` of the equilibrium [rad].
    c : float
        Transport rate :math:`c = v_x/L` [1/s].
    a : float
        :math:`a(\\alpha^*)` [-].
    da, db : float
        :math:`a'(\\alpha^*)`, :math:`b'(\\alpha^*)` [1/rad].
    k : float
        Steady-profile amplitude, :math:`z^* = k\\xi\\varphi(a\\xi)`.
    Pz : float
        :math:`\\int\\bar p z^*`.
    gP, g1, gD, galpha : float
        Coefficients of :math:`\\delta\\gamma`.
    FP, F1, FD, Falpha : float
        Coefficients of :math:`\\delta F` [N, N, N, N/rad].
    C : float
        Steady cornering stiffness :math:`\\tilde C(\\alpha^*)` (``eq:matrixCorn``) [N/rad],
        from :mod:`singletrack.steady`; the transfer function satisfies :math:`H(0) = \\tilde C`.
    axle : AxleModel
        The model object the coefficients were read from (pressure, p(1), ψ).
    """

    alpha: float
    c: float
    a: float
    da: float
    db: float
    k: float
    Pz: float
    gP: float
    g1: float
    gD: float
    galpha: float
    FP: float
    F1: float
    FD: float
    Falpha: float
    C: float
    axle: AxleModel = field(repr=False, compare=False)

    @property
    def uniform(self) -> bool:
        """True for uniform pressure (closed-form transfer function)."""

        return isinstance(self.axle.pressure, Uniform)

    @property
    def forced(self) -> bool:
        """True when the ξ-dependent forcing :math:`f = -a'z^*` is present (α* ≠ 0)."""
        return self.da * self.k != 0.0

    def zstar(self, xi) -> np.ndarray:
        """Steady profile :math:`z^*(\\xi)`."""
        return steady_profile(self.axle, self.alpha, xi)

    def forcing(self, xi) -> np.ndarray:
        """:math:`f(\\xi) = -a'(\\alpha^*) z^*(\\xi)`."""
        if not self.forced:
            return np.zeros_like(np.asarray(xi, dtype=float))
        return -self.da * self.zstar(xi)


def _dabs(ax: AxleModel, alpha: float) -> float:
    r""":math:`\partial_\alpha|\alpha|_\varepsilon`; 0 at α = 0, ε = 0 (see module docstring)."""
    if ax.eps > 0:
        return alpha / math.sqrt(alpha * alpha + ax.eps)
    return math.copysign(1.0, alpha) if alpha != 0.0 else 0.0


def da_dalpha(ax: AxleModel, alpha: float) -> float:
    r""":math:`a'(\alpha)` from the friction function's analytic ``deriv``."""
    g = float(ax.g.value(alpha, ax.vx))
    dg = float(ax.g.deriv(alpha, ax.vx))
    ae = float(ax.abs_eps(alpha))
    return ax.sb0 * (_dabs(ax, alpha) / g - ae * dg / (g * g))


def db_dalpha(ax: AxleModel, alpha: float) -> float:
    r""":math:`b'(\alpha)`: :math:`2\phi` (flexible) or the derivative of :math:`2\bar\mu\alpha/\bar g` (rigid)."""
    if ax.flexible:
        return 2.0 * ax.phi
    mu, dmu = float(ax.mu.value(alpha, ax.vx)), float(ax.mu.deriv(alpha, ax.vx))
    g, dg = float(ax.g.value(alpha, ax.vx)), float(ax.g.deriv(alpha, ax.vx))
    return 2.0 * (mu / g + alpha * (dmu * g - mu * dg) / (g * g))


_UNIT = (np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]))


def _affine_coefficients(fun, alpha: float) -> tuple[float, float, float]:
    """Coefficients of (P_z, z_1, P_{p'z}) in an affine model function at fixed α.

    One vectorized call at (0, e_1, e_2, e_3); each coefficient is the unit value minus the
    zero value (exact up to rounding, since the function is affine in the functionals).
    """
    v = np.asarray(fun(alpha, *_UNIT), dtype=float)
    if v.ndim == 0:  # the function does not depend on the functionals
        return 0.0, 0.0, 0.0
    return float(v[1] - v[0]), float(v[2] - v[0]), float(v[3] - v[0])


def linearize_axle(ax: AxleModel, alpha: float, stiffness: bool = True) -> AxleLinearization:
    """Coefficients of one axle's linearization at the slip angle ``alpha`` [rad] (module docstring).

    ``stiffness=False`` skips :func:`~singletrack.steady.cornering_stiffness` (the chart kernel
    takes :math:`\\tilde C = H(0)` from the transfer function instead; ``C`` is then NaN).
    """
    alpha = float(alpha)
    a = float(ax.a(alpha))
    k = float(ax.k(alpha))
    da = da_dalpha(ax, alpha)
    db = db_dalpha(ax, alpha)
    if k != 0.0:
        nodes, w = ax.pressure.quadrature(scale=a)
        Pz = float(np.dot(w, steady_profile(ax, alpha, nodes)))
    else:
        Pz = 0.0
    gP, g1, gD = _affine_coefficients(ax.source, alpha)
    FP, F1, FD = _affine_coefficients(ax.force, alpha)
    galpha = db + da * ax.psi * Pz
    Falpha = ax.Fz * ax.sb1 * ax.c * (-da * Pz + galpha) + 2.0 * ax.Fz * ax.sb2
    C = float(cornering_stiffness(ax, alpha)) if stiffness else math.nan
    return AxleLinearization(alpha=alpha, c=ax.c, a=a, da=da, db=db, k=k, Pz=Pz, gP=gP, g1=g1, gD=gD, galpha=galpha,
                             FP=FP, F1=F1, FD=FD, Falpha=Falpha, C=C, axle=ax)


def zero_equilibrium(model: SingleTrack) -> Equilibrium:
    r"""The equilibrium at :math:`U^* = 0`: :math:`X^* = 0`, :math:`\alpha^* = 0`, :math:`z^* = 0`.

    :math:`\hat F(0) = 0` for every friction law and pressure, so X = 0 solves ``eq:equilibrium``
    exactly; no solver is needed (the chart kernel relies on this).
    """
    C = np.array([float(cornering_stiffness(ax, 0.0)) for ax in model.axles])
    z = np.zeros(2)
    return Equilibrium(X=z.copy(), U=z.copy(), alpha=z.copy(), Fy=z.copy(), C=C, status=0,
                       message="zero equilibrium (exact)")


# ------------------------------------------------------------------------------------------
# the linearized system
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LinearizedSystem:
    """The full ODE-PDE linearized about an equilibrium, with optional delayed state feedback.

    Attributes
    ----------
    A1, G1, A2, G2 : ndarray (2, 2)
        Vehicle matrices of ``eq:originalSystems`` (from the model).
    axles : tuple of AxleLinearization
    gain : ndarray (2, 2) or None
        State-feedback gain :math:`F` of ``eq:controlLwX`` (None: open loop).
    delay : float
        Input delay :math:`\\delta_U` [s].
    equilibrium : Equilibrium
    model : SingleTrack
    """

    A1: np.ndarray
    G1: np.ndarray
    A2: np.ndarray
    G2: np.ndarray
    axles: tuple
    gain: np.ndarray | None
    delay: float
    equilibrium: Equilibrium
    model: SingleTrack = field(repr=False, compare=False)

    @property
    def closed_loop(self) -> bool:
        return self.gain is not None

    @property
    def delayed(self) -> bool:
        """True when the delayed state enters (closed loop with δ_U > 0 and F ≠ 0)."""
        return self.closed_loop and self.delay > 0 and bool(np.any(self.gain != 0))

    @property
    def Kx(self) -> np.ndarray:
        """:math:`\\partial\\delta\\alpha/\\partial\\delta X(t)`."""
        if self.closed_loop and not self.delayed:
            return self.A2 + self.G2 @ self.gain
        return self.A2

    @property
    def Kd(self) -> np.ndarray:
        """:math:`\\partial\\delta\\alpha/\\partial\\delta X(t-\\delta_U)` (zero without delay)."""
        if self.delayed:
            return self.G2 @ self.gain
        return np.zeros((2, 2))

    def reduced_matrix(self) -> np.ndarray:
        r"""Reduced closed-loop matrix :math:`\tilde A_1 + \tilde G_1F` (delay ignored), ``eq:A1TildeStar``."""
        C = np.diag([ax.C for ax in self.axles])
        A = self.A1 + self.G1 @ C @ self.A2
        if self.closed_loop:
            A = A + self.G1 @ C @ self.G2 @ self.gain
        return A

    def with_delay(self, delay: float) -> "LinearizedSystem":
        """The same system with another input delay."""
        from dataclasses import replace

        return replace(self, delay=check_delay(delay))

    def with_gain(self, gain, delay: float | None = None) -> "LinearizedSystem":
        from dataclasses import replace

        return replace(self, gain=check_gain(gain), delay=self.delay if delay is None else check_delay(delay))


def linearize(model: SingleTrack | Params, equilibrium: Equilibrium | None = None, *, gain=None,
              delay: float = 0.0) -> LinearizedSystem:
    """Linearize the full ODE-PDE (``eq:originalSystems``) about an equilibrium.

    Parameters
    ----------
    model : SingleTrack or Params
    equilibrium : Equilibrium, optional
        Default: the zero equilibrium (U* = 0, exact, :func:`zero_equilibrium`). Any
        equilibrium from :func:`singletrack.steady.equilibrium` works, α* ≠ 0 included.
    gain : array_like (2, 2), optional
        State-feedback gain F of ``eq:controlLwX``, :math:`U = U^* + F(X(t-\\delta_U) - X^*)`
        (row-major, rows δ1, δ2). None: open loop.
    delay : float
        Input delay :math:`\\delta_U \\ge 0` [s] (needs a gain to matter).

    Raises
    ------
    ConfigError
        Gain of the wrong shape or not finite, negative delay, failed equilibrium.
    """
    if isinstance(model, Params):
        model = SingleTrack(model)
    F = check_gain(gain, chi=model.params.vehicle.chi)
    d = check_delay(delay)
    eq = zero_equilibrium(model) if equilibrium is None else equilibrium
    if not eq.success:
        raise ConfigError("equilibrium", eq.message, "a converged equilibrium")
    axles = tuple(linearize_axle(ax, float(al)) for ax, al in zip(model.axles, eq.alpha, strict=True))
    return LinearizedSystem(A1=model.A1, G1=model.G1, A2=model.A2, G2=model.G2, axles=axles, gain=F,
                            delay=d, equilibrium=eq, model=model)
