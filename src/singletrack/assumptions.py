r"""Numerical checks of the paper's assumptions ``ass:ODEf``, ``ass:ODEf2``, ``ass:differ`` and
``ass:stabilizability``, each with a verdict and its witnesses.

Strict dissipativity (``ass:ODEf``) is searched in the family
:math:`\mathscr Q(\xi) = \operatorname{diag}(e^{-\nu_i\xi})`, normalized to sup q = 1 (ω scales
with 𝒬). The paper suggests multiples of :math:`K_1`; for uniform pressure those are constant and
give ω = 0 only, hence the exponential weight. For one axle, with
:math:`(\mathscr A\zeta) = \bar L_i^{-1}[-\zeta' + \psi(\bar p(1)\zeta(1) - \int\bar p'\zeta)]` and
:math:`q = e^{-\nu\xi}`, integration by parts and maximization over the free trace
:math:`b = \zeta(1)` give

.. math::

    \langle\mathscr A\zeta, q\zeta\rangle \le \bar L_i^{-1}\Bigl[\tfrac12\int q'\zeta^2
    + \frac{(\psi\bar p(1))^2}{2q(1)}\Bigl(\int q\zeta\Bigr)^2 - \psi\int\bar p'\zeta\int q\zeta\Bigr],

a multiplication operator plus a rank-two term. Its largest eigenvalue (Gauss-Legendre
Nyström discretization, checked at two resolutions) gives :math:`-\omega_i\bar L_i`. For ψ = 0
the optimum is ν = 1, :math:`\omega = 1/(2e\bar L_i)`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from .control.synthesis import controllability_rank
from .model import SingleTrack
from .reduced import ReducedModel, reduce
from .special import dphi1, phi1

__all__ = ["AssumptionCheck", "check_assumptions"]


@dataclass(frozen=True)
class AssumptionCheck:
    """Verdict of one assumption: ``holds``, the witnesses and a reason in words."""

    name: str
    holds: bool
    witness: dict = field(default_factory=dict)
    reason: str = ""

    def to_dict(self) -> dict:
        return {"holds": bool(self.holds), **self.witness, "reason": self.reason}


@functools.lru_cache(maxsize=8)
def _nodes(n):
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def _dissipation_matrix(ax, nu, n):
    """Symmetric Nyström matrix of the bound above (times L̄_i), on n GL nodes."""
    xi, w = _nodes(n)
    sw = np.sqrt(w)
    q = np.exp(-nu * xi)
    dq = -nu * q
    psi = ax.psi
    M = np.diag(0.5 * dq)
    if psi > 0:
        q1 = math.exp(-nu)
        c = (psi * ax.p1) ** 2 / (2.0 * q1)
        u = sw * q
        M = M + c * np.outer(u, u)
        dp = sw * ax.pressure.dp(xi)
        M = M - 0.5 * psi * (np.outer(dp, u) + np.outer(u, dp))
    return M


def _omega_axle(ax, nu, Lbi, n=160):
    # spectrum = essential part (range of ½q', sup = -½ν e^{-ν}) ∪ isolated eigenvalues of the
    # finite-rank perturbation, which the Nyström matrix resolves geometrically fast
    lam = np.linalg.eigvalsh(_dissipation_matrix(ax, nu, n))[-1]
    ess = -0.5 * nu * math.exp(-nu)
    return -max(lam, ess) / Lbi


def _sigma_form_min(ax, nu, n=160):
    """min eig of ∫qζ² − ψ(∫qζ)(∫pζ) (must be ≥ 0 for ass:ODEf2)."""
    xi, w = _nodes(n)
    sw = np.sqrt(w)
    q = np.exp(-nu * xi)
    N = np.diag(q)
    if ax.psi > 0:
        u, v = sw * q, sw * ax.pressure.p(xi)
        N = N - 0.5 * ax.psi * (np.outer(u, v) + np.outer(v, u))
    return float(np.linalg.eigvalsh(N)[0])


def _check_dissipativity(model: SingleTrack):
    p = model.params
    Lb = p.Lbar_value
    nus, omegas, forms = [], [], []
    for ax in model.axles:
        Lbi = ax.L / Lb

        def neg(nu, ax=ax, Lbi=Lbi):
            return -_omega_axle(ax, nu, Lbi, n=64)

        grid = np.array([1.0]) if ax.psi == 0.0 else np.geomspace(0.05, 64.0, 48)
        vals = [-neg(g) for g in grid]
        j = int(np.argmax(vals))
        if ax.psi == 0.0:
            nu = 1.0  # ω(ν) = ν e^{-ν}/(2 L̄_i) is maximal at ν = 1 (module docstring)
        else:
            lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, len(grid) - 1)]
            res = optimize.minimize_scalar(neg, bounds=(lo, hi), method="bounded", options={"xatol": 1e-8})
            nu = float(res.x)
        om = _omega_axle(ax, nu, Lbi, n=160)
        om2 = _omega_axle(ax, nu, Lbi, n=320)
        nus.append(nu)
        omegas.append((om, om2))
        forms.append(_sigma_form_min(ax, nu))
    omega = min(min(o) for o in omegas)
    converged = all(abs(a - b) <= 1e-6 * max(1.0, abs(a)) for a, b in omegas)
    witness = {"omega": float(omega), "Q": {"form": "diag(exp(-nu_i*xi))", "nu": nus},
               "omega_per_axle": [float(min(o)) for o in omegas], "resolution_checked": bool(converged)}
    if omega > 0 and converged:
        ok = AssumptionCheck("ODEf", True, witness,
                             f"Re⟨Aζ, Qζ⟩ ≤ −ω‖ζ‖² with ω = {omega:.4g} for Q = diag(e^(−ν_i ξ)).")
    else:
        psis = [ax.psi for ax in model.axles]
        uniform = all(ax.pressure.name == "uniform" for ax in model.axles)
        ok = AssumptionCheck(
            "ODEf", False, witness,
            f"no Q = diag(e^(−ν_i ξ)) gives ω > 0 (best ω = {omega:.4g}); the carcass coupling ψ = "
            f"{[round(s, 4) for s in psis]} is too strong for this family"
            + (" (for uniform pressure it needs ψ < 0.8048)" if uniform else "")
            + ". The semigroup may still be stable, but the paper's Lyapunov argument does not apply.")
    return ok, nus, forms


def _lipschitz_sigma(model: SingleTrack) -> float:
    Lb = model.params.Lbar_value
    best = 0.0
    al = np.linspace(-math.pi / 2, math.pi / 2, 4001)
    for ax in model.axles:
        g = ax.g.value(al, ax.vx)
        dg = ax.g.deriv(al, ax.vx)
        ae = ax.abs_eps(al)
        with np.errstate(divide="ignore", invalid="ignore"):
            dae = np.where(ae > 0, al / np.where(ae > 0, ae, 1.0), 0.0)
        d = ax.sb0 / (ax.L / Lb) * np.abs(dae / g - ae * dg / g**2)
        best = max(best, float(np.max(d)))
    return best


def _check_differ(model: SingleTrack):
    al = np.linspace(-math.pi / 2, math.pi / 2, 721)
    xi = np.linspace(0.0, 1.0, 201)
    Mz = 0.0
    for ax in model.axles:
        vx = ax.vx
        mu, dmu = ax.mu.value(al, vx), ax.mu.deriv(al, vx)
        g, dg = ax.g.value(al, vx), ax.g.deriv(al, vx)
        ae = ax.abs_eps(al)
        a = ax.sb0 * ae / g
        k = 2 * mu * al / g
        dk = 2 * (mu / g + al * (dmu * g - mu * dg) / g**2)
        with np.errstate(divide="ignore", invalid="ignore"):
            dae = np.where(ae > 0, al / np.where(ae > 0, ae, 1.0), 0.0)
        da = ax.sb0 * (dae / g - ae * dg / g**2)
        X = a[:, None] * xi[None, :]
        dz = dk[:, None] * xi * phi1(X.ravel()).reshape(X.shape) + \
            (k * da)[:, None] * xi**2 * dphi1(X.ravel()).reshape(X.shape)
        Mz = max(Mz, float(np.max(np.abs(dz))))
    finite = math.isfinite(Mz)
    return AssumptionCheck("differ", finite, {"M_z": Mz, "alpha_range": [-math.pi / 2, math.pi / 2]},
                           f"ẑ and F̂ are C¹ with sup ‖∂ẑ/∂α‖∞ = M_z = {Mz:.4g} (sampled on |α| ≤ π/2)."
                           if finite
                           else "∂ẑ/∂α is unbounded: the friction law is not C¹ at α = 0 (Stribeck δ < 1?).")


def _check_stabilizability(red: ReducedModel):
    A, G = red.A, red.G
    B = G[:, :1] if red.chi == 0 else G
    rank, smin = controllability_rank(A, B)
    stab = True
    for lam in np.linalg.eigvals(A):
        if lam.real >= 0:
            Mx = np.hstack([lam * np.eye(2) - A, B.astype(complex)])
            s = np.linalg.svd(Mx, compute_uv=False)
            if s[-1] / s[0] < 1e-9:
                stab = False
    w = {"controllability_rank": rank, "controllable": rank == 2, "relative_singular_value": smin,
         "inputs": "front steering" if red.chi == 0 else "all-wheel steering"}
    if stab:
        why = ("(Ã1, G̃1) is controllable (rank 2)." if rank == 2 else
               "(Ã1, G̃1) is not controllable, but every uncontrollable mode is stable.")
    else:
        why = "an unstable mode of Ã1 is uncontrollable from the steering inputs."
    return AssumptionCheck("stabilizability", stab, w, why)


def check_assumptions(model: SingleTrack, reduced: ReducedModel | None = None) -> dict[str, AssumptionCheck]:
    """Check ``ass:ODEf``–``ass:stabilizability``; returns name → :class:`AssumptionCheck`."""
    red = reduced if reduced is not None else reduce(model)
    diss, nus, forms = _check_dissipativity(model)
    LS = _lipschitz_sigma(model)
    ok2 = all(f >= -1e-12 for f in forms)
    f2 = AssumptionCheck(
        "ODEf2", ok2 and math.isfinite(LS),
        {"L_Sigma": LS, "Q": diss.witness["Q"], "min_form": [float(f) for f in forms]},
        ("Σ(y) ≤ 0 and ∫ζᵀQ(ζ + K3ζ) ≥ 0 for the same Q; Σ is Lipschitz with L_Σ = "
         f"{LS:.4g} (sampled on |α| ≤ π/2; exact for a constant g)") if ok2 else
        "∫ζᵀQ(ζ + K3ζ) takes negative values for this Q: inequality ineqP fails.",
    )
    return {"ODEf": diss, "ODEf2": f2, "differ": _check_differ(model), "stabilizability": _check_stabilizability(red)}
