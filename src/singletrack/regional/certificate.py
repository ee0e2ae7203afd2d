r"""Certified sub-level sets of the linearization's Lyapunov function (early termination of basins).

Around a stable equilibrium X* of the reduced loop (open loop, or :math:`U = U^* + F(X - X^*)`
without delay), write :math:`e = X - X^*` and :math:`\delta\alpha = A_\alpha e` with
:math:`A_\alpha = A_2 + G_2F`. The reduced dynamics ``eq:X_deltaRed0`` are

.. math::

    \dot e = A_{cl}e + G_1\rho(e),\qquad
    \rho_i = \hat F_i(\alpha_i^* + \delta\alpha_i) - \hat F_i(\alpha_i^*) - \tilde C_i\,\delta\alpha_i,

with :math:`A_{cl} = \tilde A_1 + \tilde G_1F` Hurwitz. Let :math:`A_{cl}^TP + PA_{cl} = -I` and
:math:`V = e^TPe`. Taylor's theorem bounds :math:`|\rho_i| \le \tfrac12M_i\,\delta\alpha_i^2` with
:math:`M_i = \sup|\hat F_i''|` over the slip range of the set (F̂ is C¹ with a bounded, piecewise
continuous F̂'', also at α = 0 when ε = 0). On :math:`e = \sqrt c\,u`, :math:`u^TPu = 1`,

.. math::

    \dot V \le -c|u|^2 + c^{3/2}\sum_i |(u^TPG_1)_i|\,M_i\,(a_i^Tu)^2 ,

so :math:`\dot V \le -\tfrac12 c|u|^2 < 0` on the whole level set when
:math:`\sqrt c \le \tfrac12\min_u |u|^2/\sum_i |(u^TPG_1)_i|M_i(a_i^Tu)^2`. :math:`M_i` depends
on c through the slip range :math:`|\delta\alpha_i| \le \sqrt{c\,a_i^TP^{-1}a_i}`; the largest c
is found by bisection (feasibility is monotone in c). With a saturation
:math:`|\delta_j| \le s`, the set is also kept inside the unsaturated region,
:math:`c \le (s - |U^*_j|)^2 / (f_j^TP^{-1}f_j)`.

Numerics: the minimum over u is taken on 4096 directions and :math:`M_i` is the maximum of the
difference quotients of the exact C̃ (:func:`singletrack.steady.cornering_stiffness`) on a grid of
spacing 1e-4 rad, each enlarged by 25 %; the result is then shrunk by :data:`SAFETY`. This
*Taylor level* :math:`c_T` is small (the bound takes the worst sign of every remainder).

**Sampled level.** The level used for early termination, :math:`c_S \ge c_T`, is the largest c
for which the nonlinear reduced vector field, less its value at X* (:func:`singletrack.reduced.reduced_rhs`
with the tabulated F̂, under the law :func:`singletrack.control.laws.feedback_law`, saturation
included), satisfies :math:`\dot V(e) \le -\tfrac12|e|^2` at every point of a polar grid of the set (720 angles ×
48 radii), found by bisection and shrunk by :data:`SAFETY`. The margin :math:`\tfrac12|e|^2`
(half of what the linearization gives) guards between the samples; the set stays away from the
saddles, where V̇ = 0. Inside it, V decreases for the reduced model: a trajectory that enters it
converges to X*. For the full ODE-PDE, and with an input delay, the set is used with the extra
conditions stated in :mod:`singletrack.regional.attraction` (small bristle deviation, dwell
time): there it is a conservative test checked against brute-force runs, not a proof.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from ..control.laws import feedback_law
from ..reduced import reduced_jacobian, reduced_rhs
from ..steady import cornering_stiffness

__all__ = ["Certificate", "certify"]

#: the certified level is multiplied by this factor (margin for the sampled minimum and sup)
SAFETY = 0.8


@dataclass(frozen=True)
class Certificate:
    """A certified sub-level set {V(X − X*) ≤ c} of V(e) = eᵀPe.

    Attributes
    ----------
    x_star : ndarray (2,)
    P : ndarray (2, 2)
    c : float
        Level used for early termination, the sampled level c_S (0 when the loop is not Hurwitz).
    c_taylor : float
        The Taylor level c_T ≤ c (module docstring).
    M : ndarray (2,)
        Bounds of |F̂_i''| used [N/rad²].
    radius : ndarray (2,)
        Half-widths of the set in β [rad] and r [rad/s].
    message : str
    """

    x_star: np.ndarray
    P: np.ndarray
    c: float
    M: np.ndarray
    radius: np.ndarray
    message: str = ""
    c_taylor: float = 0.0

    def value(self, X) -> np.ndarray:
        """V(X − X*) for X of shape (..., 2)."""
        e = np.asarray(X, dtype=float) - self.x_star
        return np.einsum("...i,ij,...j->...", e, self.P, e)

    def inside(self, X, level: float = 1.0) -> np.ndarray:
        return self.value(X) <= level * self.c

    def to_dict(self) -> dict:
        return {"x_star": self.x_star.tolist(), "P": self.P.tolist(), "c": self.c, "c_taylor": self.c_taylor,
                "M": self.M.tolist(),
                "radius": self.radius.tolist(), "message": self.message}


def _second_derivative_bound(model, i: int, lo: float, hi: float) -> float:

    n = int(min(20001, max(41, math.ceil((hi - lo) / 1e-4) + 1)))
    a = np.linspace(lo, hi, n)
    C = cornering_stiffness(model.axles[i], a)
    d = np.abs(np.diff(C)) / np.diff(a)
    return 1.25 * float(np.max(d)) if d.size else 0.0


def certify(model, eq, gain=None, saturation=None) -> Certificate:
    """The certified sub-level set of the reduced loop at equilibrium ``eq`` (module docstring).

    Parameters
    ----------
    model : SingleTrack
    eq : Equilibrium
        X*, U*, α*, C̃(α*).
    gain : (2, 2), optional
        Feedback F (None: open loop).
    saturation : float, optional
        Steering limit [rad].
    """
    xs = np.asarray(eq.X, dtype=float)
    C = np.asarray(eq.C, dtype=float)
    F = np.zeros((2, 2)) if gain is None else np.asarray(gain, dtype=float)
    A = reduced_jacobian(model, C, F)
    ev = np.linalg.eigvals(A)
    if not np.all(ev.real < 0):
        return Certificate(xs, np.eye(2), 0.0, np.zeros(2), np.zeros(2), "the reduced loop is not Hurwitz here")
    P = solve_continuous_lyapunov(A.T, -np.eye(2))
    P = 0.5 * (P + P.T)
    Pinv = np.linalg.inv(P)
    Aa = model.A2 + model.G2 @ F
    th = np.linspace(0.0, 2 * np.pi, 4096, endpoint=False)
    L = np.linalg.cholesky(Pinv)            # u = L w, |w| = 1  =>  uᵀPu = 1
    U = (L @ np.stack([np.cos(th), np.sin(th)])).T
    uu = np.sum(U * U, axis=1)
    PG = np.abs(U @ P @ model.G1)            # |(uᵀPG1)_i|
    q = (U @ Aa.T) ** 2                     # (a_iᵀu)²
    slip = np.sqrt(np.einsum("ij,jk,ik->i", Aa, Pinv, Aa))   # |δα_i| ≤ slip_i √c
    al = np.asarray(eq.alpha, dtype=float)
    c_sat = math.inf
    if saturation is not None and gain is not None:
        U0 = np.asarray(eq.U, dtype=float)
        for j in range(2):
            f = F[j]
            if np.any(f != 0):
                room = float(saturation) - abs(U0[j])
                if room <= 0:
                    return Certificate(xs, P, 0.0, np.zeros(2), np.zeros(2), "the steering is saturated at X*")
                c_sat = min(c_sat, room * room / float(f @ Pinv @ f))

    def bound(c):
        rho = slip * math.sqrt(c)
        M = np.array([_second_derivative_bound(model, i, al[i] - rho[i], al[i] + rho[i]) for i in range(2)])
        den = np.sum(PG * M[None, :] * q, axis=1)
        with np.errstate(divide="ignore"):
            s = 0.5 * np.min(np.where(den > 0, uu / den, np.inf))
        return s * s, M

    lo, hi = 1e-16, 1e4
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        if mid <= min(bound(mid)[0], c_sat):
            lo = mid
        else:
            hi = mid
        if hi / lo < 1.0 + 1e-3:
            break
    c_t = SAFETY * lo
    M = bound(lo)[1]
    c_s = _sampled_level(model, eq, F, saturation, P, L, max(lo, 1e-16))
    c = max(c_t, c_s)
    radius = np.sqrt(c * np.diag(Pinv))
    return Certificate(xs, P, float(c), M, radius,
                       f"V̇ ≤ −|e|²/2 on V ≤ {c:.4g} (sampled; Taylor-certified V ≤ {c_t:.4g}), reduced loop",
                       float(c_t))


def _sampled_level(model, eq, F, saturation, P, L, c0) -> float:
    """The largest c with V̇ ≤ −|e|²/2 on a polar grid of {V ≤ c} (module docstring), × SAFETY."""

    xs = np.asarray(eq.X, dtype=float)
    U0 = np.asarray(eq.U, dtype=float)
    th = np.linspace(0.0, 2 * np.pi, 720, endpoint=False)
    s = np.linspace(1.0 / 48, 1.0, 48)
    W = (L @ np.stack([np.cos(th), np.sin(th)])).T            # V(w) = 1
    E1 = (s[:, None, None] * W[None, :, :]).reshape(-1, 2)   # V = s²

    f0 = reduced_rhs(model, xs, feedback_law(U0, F, xs, xs, saturation), force="table")  # ≈ 0 at X*

    def ok(c):
        e = math.sqrt(c) * E1
        X = xs + e
        f = reduced_rhs(model, X, feedback_law(U0, F, X, xs, saturation), force="table") - f0
        vd = 2.0 * np.sum((e @ P) * f, axis=1)
        return bool(np.all(vd <= -0.5 * np.sum(e * e, axis=1)))

    lo, hi = c0, 1e4
    if not ok(lo):
        return 0.0
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
        if hi / lo < 1.0 + 1e-3:
            break
    return SAFETY * lo
