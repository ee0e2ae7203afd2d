r"""Steady state (Lemma ``prop:pass``), cornering stiffness (``eq:matrixCorn``) and equilibria
(``eq:equilibrium``).

For fixed α the nonlocal ODE ``eq:PDEphi`` per axle is
:math:`\hat z' = -a\hat z + \gamma` with a ξ-independent γ. Hence
:math:`\hat z = \gamma\,\xi\varphi(a\xi)` with :math:`\varphi(x) = (1-e^{-x})/x`. Substituting back,
:math:`\gamma = \psi\int\bar p(a\hat z + \hat z') + b = \psi\gamma + b` (integration by parts with
:math:`\hat z(0) = 0` and :math:`\int\bar p = 1`), so :math:`\gamma = b/(1-\psi) = 2\bar\mu\alpha/\bar g`
for *both* carcasses and every pressure:

.. math::

    \hat z(\xi, \alpha) = k(\alpha)\,\xi\,\varphi(a\xi), \quad k = 2\bar\mu\alpha/\bar g,\quad
    \hat F = F_z k\,[\bar\sigma_0 I_0(a) + \sigma_1 v_x I_1(a)] + 2F_z\bar\sigma_2\alpha,

with :math:`I_0(a) = \int\bar p\,\xi\varphi(a\xi)`, :math:`I_1(a) = \int\bar p e^{-a\xi}`. Both are
integrated to round-off by graded Gauss-Legendre quadrature, and :math:`\tilde C = d\hat F/d\alpha`
is differentiated analytically (no finite differences).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from .errors import ParameterError
from .model import AxleModel, SingleTrack
from .special import dphi1, phi1
from .tire.pressure import grading_level

__all__ = [
    "steady_profile",
    "steady_force",
    "cornering_stiffness",
    "steady_state",
    "SteadyState",
    "equilibrium",
    "Equilibrium",
]



def _integrals(ax: AxleModel, a: np.ndarray):
    """I0, I0', I1, I1' at the relaxation coefficients ``a`` (1-D), to round-off.

    The quadrature rule depends on ``a`` only through its grading level, so the values of one
    level are integrated together.
    """
    out = np.empty((4, a.size))
    levels = [grading_level(float(v)) for v in a]
    if all(lev == levels[0] for lev in levels):   # one rule (a scalar call: no grouping)
        groups = [np.arange(a.size)]
    else:
        lv = np.array(levels, dtype=np.int64)
        groups = [np.flatnonzero(lv == lev) for lev in np.unique(lv)]
    for sel in groups:
        nodes, w = ax.pressure.quadrature(scale=float(a[sel[0]]))
        x = a[sel, None] * nodes[None, :]
        e = np.exp(-x)
        out[0, sel] = (nodes * phi1(x)) @ w
        out[1, sel] = (nodes * nodes * dphi1(x)) @ w
        out[2, sel] = e @ w
        out[3, sel] = -(nodes * e) @ w
    return out


def steady_profile(ax: AxleModel, alpha: float, xi) -> np.ndarray:
    r"""Steady bristle profile :math:`\hat z(\xi, \alpha)` of one axle (Lemma ``prop:pass``)."""
    a = float(ax.a(alpha))
    xi = np.asarray(xi, dtype=float)
    return float(ax.k(alpha)) * xi * phi1(a * xi)


def _full(v, shape) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v if v.shape == shape else np.broadcast_to(v, shape)


def _forces(ax: AxleModel, alpha) -> tuple[np.ndarray, np.ndarray]:
    """(F̂, C̃) of one axle on a 1-D array of α (module docstring; C̃ analytic)."""
    alpha = np.ascontiguousarray(np.asarray(alpha, dtype=float).ravel())
    vx = ax.vx
    mu, dmu, g, dg = (_full(v, alpha.shape) for v in (ax.mu.value(alpha, vx), ax.mu.deriv(alpha, vx),
                                                       ax.g.value(alpha, vx), ax.g.deriv(alpha, vx)))
    ae = np.asarray(ax.abs_eps(alpha), dtype=float)
    a = ax.sb0 * ae / g
    k = 2.0 * mu * alpha / g
    dk = 2.0 * (mu / g + alpha * (dmu * g - mu * dg) / (g * g))
    dae = np.divide(alpha, ae, out=np.zeros_like(alpha), where=ae > 0)
    da = ax.sb0 * (dae / g - ae * dg / (g * g))
    I0, dI0, I1, dI1 = _integrals(ax, a)
    s1vx = ax.tire.sigma1 * vx
    inner = ax.sb0 * I0 + s1vx * I1
    dinner = (ax.sb0 * dI0 + s1vx * dI1) * da
    F = ax.Fz * k * inner + 2.0 * ax.Fz * ax.sb2 * alpha
    C = ax.Fz * (dk * inner + k * dinner) + 2.0 * ax.Fz * ax.sb2
    return F, C


def _force_and_stiffness(ax: AxleModel, alpha: float) -> tuple[float, float]:
    """(F̂, C̃) of one axle at one slip angle."""
    F, C = _forces(ax, (float(alpha),))
    return float(F[0]), float(C[0])


def steady_force(ax: AxleModel, alpha):
    r"""Steady axle force :math:`\hat F_{yi}(\alpha)` [N] (``eq:functionPhi``); vectorized in α."""
    al = np.atleast_1d(np.asarray(alpha, dtype=float))
    out = _forces(ax, al)[0].reshape(al.shape)
    return out if np.ndim(alpha) else float(out[0])


def cornering_stiffness(ax: AxleModel, alpha):
    r"""Generalized cornering stiffness :math:`\tilde C_i = d\hat F_{yi}/d\alpha_i` [N/rad], exact."""
    al = np.atleast_1d(np.asarray(alpha, dtype=float))
    out = _forces(ax, al)[1].reshape(al.shape)
    return out if np.ndim(alpha) else float(out[0])


@dataclass(frozen=True)
class SteadyState:
    """Steady tire forces and stiffnesses at given slip angles.

    Attributes
    ----------
    alpha : ndarray, shape (n,)
        Slip angles [rad].
    Fy : ndarray, shape (n, 2)
        :math:`\\hat F_{y1}, \\hat F_{y2}` [N].
    C : ndarray, shape (n, 2)
        :math:`\\tilde C_1, \\tilde C_2` [N/rad].
    """

    alpha: np.ndarray
    Fy: np.ndarray
    C: np.ndarray
    status: int = 0
    message: str = "ok"

    @property
    def success(self) -> bool:
        return self.status >= 0

    def to_dict(self) -> dict:
        return {
            "alpha": self.alpha.tolist(),
            "Fy_front": self.Fy[:, 0].tolist(),
            "Fy_rear": self.Fy[:, 1].tolist(),
            "C_front": self.C[:, 0].tolist(),
            "C_rear": self.C[:, 1].tolist(),
        }

    def to_xarray(self):
        import xarray as xr

        return xr.Dataset(
            {
                "Fy": (("alpha", "axle"), self.Fy, {"units": "N", "long_name": "steady axle force"}),
                "C": (("alpha", "axle"), self.C, {"units": "N/rad", "long_name": "cornering stiffness"}),
            },
            coords={"alpha": ("alpha", self.alpha, {"units": "rad"}), "axle": ["front", "rear"]},
        )


def steady_state(model: SingleTrack, alpha) -> SteadyState:
    """:math:`\\hat F_y` and :math:`\\tilde C` of both axles at the slip angles ``alpha`` [rad].

    ``alpha`` is a scalar or 1-D array applied to both axles, or an array of shape (n, 2).
    """
    al = np.asarray(alpha, dtype=float)
    if al.ndim == 0:
        al = al[None]
    pairs = al if al.ndim == 2 else np.stack([al, al], axis=1)
    Fy = np.empty_like(pairs)
    C = np.empty_like(pairs)
    for i in range(2):
        Fy[:, i], C[:, i] = _forces(model.axles[i], pairs[:, i])
    return SteadyState(alpha=al if al.ndim == 1 else pairs, Fy=Fy, C=C)


# ------------------------------------------------------------------------------------------
# Equilibria
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium ``eq:equilibrium`` with its status.

    Attributes
    ----------
    X : ndarray (2,)
        :math:`(\\beta^*, r^*)` [rad, rad/s].
    U : ndarray (2,)
        :math:`(\\delta_1^*, \\delta_2^*)` [rad].
    alpha : ndarray (2,)
        :math:`\\alpha^*` [rad].
    Fy : ndarray (2,)
        :math:`F_y^*` [N].
    C : ndarray (2,)
        :math:`\\tilde C(\\alpha^*)` [N/rad].
    status : int
        0 converged, < 0 failure (then the arrays hold the last iterate).
    """

    X: np.ndarray
    U: np.ndarray
    alpha: np.ndarray
    Fy: np.ndarray
    C: np.ndarray
    status: int = 0
    message: str = "converged"
    residual: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status >= 0

    def to_xarray(self):
        """The equilibrium as an :class:`xarray.Dataset` (variables over ``axle``)."""
        import xarray as xr

        return xr.Dataset(
            {"U": ("axle", self.U, {"units": "rad"}), "alpha": ("axle", self.alpha, {"units": "rad"}),
             "Fy": ("axle", self.Fy, {"units": "N"}), "C": ("axle", self.C, {"units": "N/rad"})},
            coords={"axle": ["front", "rear"]},
            attrs={"beta": float(self.X[0]), "r": float(self.X[1]), "status": self.status,
                   "message": self.message, "residual": self.residual},
        )

    def to_dict(self) -> dict:
        return {
            "status": self.status,
            "success": self.success,
            "message": self.message,
            "beta": float(self.X[0]),
            "r": float(self.X[1]),
            "delta1": float(self.U[0]),
            "delta2": float(self.U[1]),
            "alpha": self.alpha.tolist(),
            "Fy": self.Fy.tolist(),
            "C": self.C.tolist(),
            "residual": self.residual,
        }


def _pack(model, X, U, status, message, **extra):
    al = model.alpha(X, U)
    ss = steady_state(model, al[None, :])
    Fy, C = ss.Fy[0], ss.C[0]
    res = float(np.linalg.norm(model.vehicle_rhs(X, Fy)))
    return Equilibrium(np.asarray(X, float), np.asarray(U, float), al, Fy, C, status, message, res, extra)


class _Inverse:
    """Inverse of F̂ on its rising branch: a table for the bracket, Newton with exact C̃ to finish."""

    def __init__(self, ax: AxleModel):
        self.ax = ax
        g = np.concatenate([[0.0], np.geomspace(1e-7, math.pi / 2, 300)])
        self.grid = g
        self.Fp = steady_force(ax, g)
        self.Fm = -steady_force(ax, -g)

    def __call__(self, target: float, axle_name: str):
        if target == 0.0:
            return 0.0, 0, "ok"
        s = 1.0 if target > 0 else -1.0
        F = self.Fp if s > 0 else self.Fm
        t = abs(target)
        peak = int(np.argmax(F))
        if t > F[peak]:
            return float(s * self.grid[peak]), -2, (
                f"the {axle_name} axle cannot deliver {target:.6g} N: its steady force saturates at "
                f"{F[peak]:.6g} N (2μF_z bound); the target is beyond the limit of handling")
        j = int(np.searchsorted(F[: peak + 1], t))
        j = min(max(j, 1), peak)
        lo, hi = self.grid[j - 1], self.grid[j]
        x = lo + (hi - lo) * (t - F[j - 1]) / max(F[j] - F[j - 1], 1e-300)
        for _ in range(30):
            Fx, Cx = _force_and_stiffness(self.ax, s * x)
            step = (s * Fx - t) / Cx if Cx > 0 else 0.0
            xn = min(max(x - step, lo), hi)
            if abs(xn - x) <= 1e-15 * max(1.0, abs(x)):
                x = xn
                break
            x = xn
        if abs(s * _force_and_stiffness(self.ax, s * x)[0] - t) > 1e-9 * t:
            x = optimize.brentq(lambda y: s * steady_force(self.ax, s * y) - t, lo, hi, xtol=1e-16, rtol=1e-15)
        return float(s * x), 0, "ok"


def equilibrium(model: SingleTrack, U=None, *, yaw_rate=None, lateral_acceleration=None,
                steer: str = "front", X0=None, tol: float = 1e-12) -> Equilibrium:
    """Equilibrium of ``eq:equilibrium`` for a constant steering, or the steering for a target.

    Exactly one of ``U``, ``yaw_rate`` [rad/s] or ``lateral_acceleration`` [m/s²] is given
    (none means U = 0). For a target, the steering angle of ``steer`` ("front" or, with
    χ = 1, "rear") is solved for; in steady cornering a_y = v_x r.

    Returns
    -------
    Equilibrium
        Never None: on failure ``status < 0`` and ``message`` says why, with the last iterate.
    """
    given = [v is not None for v in (U, yaw_rate, lateral_acceleration)]
    if sum(given) > 1:
        raise ParameterError("equilibrium", "several targets", "only one of `U`, `yaw_rate`, `lateral_acceleration`")
    for name, val in (("yaw_rate", yaw_rate), ("lateral_acceleration", lateral_acceleration)):
        if val is not None and not (isinstance(val, (int, float)) and math.isfinite(val)):
            raise ParameterError(name, val, "a finite number")
    v = model.params.vehicle
    if lateral_acceleration is not None:
        yaw_rate = float(lateral_acceleration) / v.vx
    if yaw_rate is not None:
        return _equilibrium_for_yaw(model, float(yaw_rate), steer)
    U = np.zeros(2) if U is None else np.asarray(U, dtype=float)
    if U.shape != (2,) or not np.all(np.isfinite(U)):
        raise ParameterError("U", U.tolist(), "two finite steering angles [δ1, δ2] in rad")

    if X0 is not None:
        sol = _newton(model, U, np.asarray(X0, dtype=float), tol)
        if sol is not None:
            return _pack(model, sol, U, 0, "converged")
    return _equilibrium_by_yaw_scan(model, U)


def _newton(model, U, X0, tol):
    def fun(X):
        al = model.alpha(X, U)
        ss = steady_state(model, al[None, :])
        return model.vehicle_rhs(X, ss.Fy[0]), ss.C[0]

    sol = optimize.root(lambda X: fun(X)[0], X0,
                        jac=lambda X: model.A1 + model.G1 @ np.diag(fun(X)[1]) @ model.A2,
                        method="hybr", tol=tol)
    if sol.success and float(np.linalg.norm(fun(sol.x)[0])) < 1e-10 * (1 + abs(sol.x[1])):
        return sol.x
    return None


def _equilibrium_by_yaw_scan(model, U):
    r"""All equilibria for steering U, by a 1-D root search in the rear slip angle α₂.

    At equilibrium :math:`l_1F_1 = l_2F_2` and :math:`F_1+F_2 = -mv_xr`, so
    :math:`r = -\hat F_2(\alpha_2)/w_2` with :math:`w_2 = mv_xl_1/(l_1+l_2)`, and the slip kinematics
    ``eq:slipAngles`` give :math:`\alpha_1 = \alpha_2 + (l_1+l_2)r/v_x + \chi\delta_2 - \delta_1`. One
    scalar equation remains, :math:`h(\alpha_2) = \hat F_1(\alpha_1) + w_1 r = 0`, single-valued on
    :math:`|\alpha_2| \le \pi/2` even when F̂ is not monotone (Stribeck). It is scanned on a grid
    graded towards 0 and every sign change is refined by Brent's method; the root closest to the
    linear prediction is returned and the others are listed in ``extra``. Two roots closer than
    the grid spacing (a near-tangent fold) can still be missed.
    """
    v = model.params.vehicle
    l = v.l1 + v.l2
    d1, d2 = float(U[0]), float(U[1])
    w1, w2 = v.m * v.vx * v.l2 / l, v.m * v.vx * v.l1 / l
    ax1, ax2 = model.axles

    def parts(a2):
        F2 = steady_force(ax2, a2)
        r = -F2 / w2
        a1 = a2 + l * r / v.vx + v.chi * d2 - d1
        return r, a1, steady_force(ax1, a1) + w1 * r

    C0 = steady_state(model, np.zeros((1, 2))).C[0]
    At = model.A1 + model.G1 @ np.diag(C0) @ model.A2
    Gt = model.G1 @ np.diag(C0) @ model.G2
    try:
        r_lin = float(np.linalg.solve(At, -Gt @ U)[1])
    except np.linalg.LinAlgError:
        r_lin = 0.0
    s_ = np.linspace(-1.0, 1.0, 1201)
    grid = (math.pi / 2) * np.sinh(9.0 * s_) / math.sinh(9.0)  # spacing ~2e-4 rad near 0
    hs = np.array([parts(a)[2] for a in grid])
    scale = max(ax1.Fz, ax2.Fz)
    roots = [float(a) for a, h in zip(grid, hs, strict=True) if abs(h) <= 1e-12 * scale]
    for j in range(len(grid) - 1):
        if hs[j] * hs[j + 1] < 0:
            roots.append(optimize.brentq(lambda a: parts(a)[2], grid[j], grid[j + 1], xtol=1e-16, rtol=1e-15))
    if not roots:
        return _pack(model, np.zeros(2), U, -2, (
            f"no equilibrium for steering δ = [{d1:.6g}, {d2:.6g}] rad with |α₂| ≤ π/2: the axle forces "
            "needed exceed the friction limit; reduce the steering"))
    states = []
    for a2 in roots:
        r, a1, _ = parts(a2)
        states.append((float(r), float(a2 + v.l2 * r / v.vx + v.chi * d2)))
    states = sorted(set(states), key=lambda rb: abs(rb[0] - r_lin))
    r, beta = states[0]
    X = np.array([beta, r])
    others = [x[0] for x in states[1:]]
    msg = "converged" if not others else (
        f"converged; {len(others)} other equilibria at r = {[round(x, 6) for x in others]} rad/s")
    return _pack(model, X, U, 0, msg, other_yaw_rates=others)


def _equilibrium_for_yaw(model: SingleTrack, r: float, steer: str) -> Equilibrium:
    v = model.params.vehicle
    if steer not in ("front", "rear"):
        raise ParameterError("steer", steer, "'front' or 'rear'")
    if steer == "rear" and v.chi != 1:
        raise ParameterError("steer", steer, "'front' unless vehicle.chi = 1 (all-wheel steering)")
    l = v.l1 + v.l2
    F1 = -v.m * v.vx * r * v.l2 / l
    F2 = -v.m * v.vx * r * v.l1 / l
    a1, s1, m1 = _Inverse(model.axles[0])(F1, "front")
    a2, s2, m2 = _Inverse(model.axles[1])(F2, "rear")
    if steer == "front":
        beta = a2 + v.l2 * r / v.vx
        U = np.array([beta + v.l1 * r / v.vx - a1, 0.0])
    else:
        beta = a1 - v.l1 * r / v.vx
        U = np.array([0.0, (beta - v.l2 * r / v.vx - a2)])
    X = np.array([beta, r])
    status = min(s1, s2)
    msg = "converged" if status == 0 else "; ".join(m for m in (m1, m2) if m != "ok")
    return _pack(model, X, U, status, msg, target_yaw_rate=r, target_lateral_acceleration=v.vx * r)
