r"""Every equilibrium at a constant steering (``eq:equilibrium``), classified, with its spectra.

At an equilibrium the bristle state is the steady profile, so the equilibria of the ODE-PDE are
those of the reduced model :math:`0 = A_1X + G_1\hat F_y(A_2X + G_2U)`. Moment and force balance
give :math:`l_1F_1 = l_2F_2` and :math:`F_1 + F_2 = -mv_xr`, hence

.. math::

    r = -\hat F_2(\alpha_2)/w_2,\quad w_2 = \frac{mv_xl_1}{l_1+l_2},\qquad
    \alpha_1 = \alpha_2 + \frac{(l_1+l_2)r}{v_x} + \chi\delta_2 - \delta_1,

and one scalar equation in the rear slip angle remains,

.. math::

    h(\alpha_2) = \hat F_1(\alpha_1(\alpha_2)) + w_1 r(\alpha_2) = 0,\qquad w_1 = \frac{mv_xl_2}{l_1+l_2}.

h is single-valued even where F̂ is not monotone (Stribeck), so every equilibrium is a root of
h and nothing is lost on folds of the (β, r) curves. **Search domain**: :math:`|\alpha_2| \le`
``alpha_max`` (default π/2), optionally intersected with a box on β and r. h is sampled on a
grid graded towards α₂ = 0 (the tabulated steady force of
:mod:`singletrack.schemes.quasi_static`, ``grid`` points), every sign change is refined by
Brent's method on the *exact* steady force, and every local minimum of |h| without a sign change
whose value is below ``fold_tol`` × the force scale is refined by bounded minimization: a
double root (a fold, where two equilibria merge) is kept and typed ``non-hyperbolic``. Two
simple roots closer than the grid spacing are not resolved.

Each equilibrium carries its reduced Jacobian :math:`\tilde A_1(\alpha^*)` (``eq:A1tilde``) and
eigenvalues, the planar type (stable node/focus, saddle, unstable node/focus, non-hyperbolic),
and, with ``spectra=True``, the full model's rightmost eigenvalues and verdict from
:func:`singletrack.spectra.spectrum`, with the scope of its argument-principle certificate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from ..checks import check_key
from ..errors import ConfigError
from ..model import SingleTrack
from ..protocol import to_jsonable
from ..reduced import reduced_jacobian, reduced_rhs
from ..spectra import spectrum
from ..steady import Equilibrium, steady_force, steady_state
from ..tabulated import force_many
from ._outcome import Outcome

__all__ = ["equilibria", "EquilibriumPoint", "EquilibriumSet", "TYPES", "planar_type", "reduced_jacobian"]

#: planar types, from the eigenvalues of the reduced Jacobian Ã1(α*)
TYPES = ("stable node", "stable focus", "saddle", "unstable node", "unstable focus", "non-hyperbolic")


def planar_type(eigs, tol: float = 1e-9) -> str:
    """Type of a planar equilibrium from its two eigenvalues (|Re λ| ≤ tol·max(1, |λ|) is zero)."""
    eigs = np.asarray(eigs, dtype=complex)
    scale = max(1.0, float(np.max(np.abs(eigs))))
    re = eigs.real
    if np.any(np.abs(re) <= tol * scale):
        return "non-hyperbolic"
    if np.all(re < 0):
        return "stable focus" if np.any(np.abs(eigs.imag) > tol * scale) else "stable node"
    if np.all(re > 0):
        return "unstable focus" if np.any(np.abs(eigs.imag) > tol * scale) else "unstable node"
    return "saddle"


@dataclass(frozen=True)
class EquilibriumPoint:
    """One equilibrium with its classification.

    Attributes
    ----------
    equilibrium : Equilibrium
        X* = (β*, r*) [rad, rad/s], U*, α*, F*, C̃(α*) (:class:`singletrack.steady.Equilibrium`).
    jacobian : ndarray (2, 2)
        Ã1(α*) [1/s].
    reduced_eigenvalues : ndarray (2,) complex
        Eigenvalues of Ã1(α*) [1/s].
    type : str
        One of :data:`TYPES` (planar, from the reduced eigenvalues).
    fold : bool
        A double root of h (two equilibria merge): non-hyperbolic.
    full : dict or None
        The full model's spectrum: ``eigenvalues`` (rightmost first), ``max_real``, ``verdict``,
        ``certified``, ``certificate`` (its scope, in words), ``status``, ``message``.
    note : str
        Where the full and the reduced verdicts differ, or the certificate's scope is limited.
    """

    equilibrium: Equilibrium
    jacobian: np.ndarray
    reduced_eigenvalues: np.ndarray
    type: str
    fold: bool = False
    full: dict | None = None
    note: str = ""

    @property
    def X(self) -> np.ndarray:
        return self.equilibrium.X

    @property
    def stable(self) -> bool:
        """Stable for the reduced model (and for the full one, where its spectrum was computed)."""
        red = self.type.startswith("stable")
        return red and (self.full is None or self.full["verdict"] == "stable")

    def to_dict(self) -> dict:
        """The equilibrium's :meth:`~singletrack.steady.Equilibrium.to_dict` with the type, the
        reduced eigenvalues ([re, im], rightmost first) and the full spectrum, JSON-safe but for
        non-finite floats (kept: the caller's encoder decides)."""
        d = self.equilibrium.to_dict("keep")
        red = np.asarray(sorted(self.reduced_eigenvalues, key=lambda e: -e.real), dtype=complex)
        d.update({"type": self.type, "fold": self.fold, "stable": self.stable, "reduced_eigenvalues": red,
                  "note": self.note})
        if self.full is not None:
            d["full"] = {**self.full, "eigenvalues": np.asarray(self.full["eigenvalues"], dtype=complex)}
        return to_jsonable(d, nonfinite="keep")


@dataclass(frozen=True)
class EquilibriumSet(Outcome):
    """All equilibria found at one steering, sorted by r*, with the search domain.

    Attributes
    ----------
    points : tuple of EquilibriumPoint
    delta : ndarray (2,)
        Steering (δ1, δ2) [rad].
    domain : dict
        ``alpha_max`` [rad], ``beta`` and ``r`` box ([lo, hi] or None), ``grid`` points.
    status : int
        0 ok; 1 found, with a note (a fold, a certificate limit); < 0 none found (message says why).
    message : str
    """

    points: tuple
    delta: np.ndarray
    domain: dict

    def __len__(self) -> int:
        return len(self.points)

    def __iter__(self):
        return iter(self.points)

    def __getitem__(self, i):
        return self.points[i]

    def of_type(self, kind: str) -> list:
        """The points whose type starts with ``kind`` ("stable", "saddle", "unstable", ...)."""
        return [p for p in self.points if p.type.startswith(kind)]

    def _payload(self) -> dict:
        return {"status": self.status, "success": self.success, "message": self.message,
                "delta": self.delta, "domain": self.domain,
                "equilibria": [p.to_dict() for p in self.points]}


def _box(v, path):
    if v is None:
        return None
    try:
        lo, hi = (float(x) for x in v)
    except (TypeError, ValueError):
        raise ConfigError(path, v, "a pair [lo, hi] of finite numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ConfigError(path, list(v), "a pair [lo, hi] of finite numbers with lo < hi")
    return (lo, hi)


class _H:
    """h(α₂) and the kinematics of the 1-D reduction (module docstring)."""

    def __init__(self, model: SingleTrack, delta):
        v = model.params.vehicle
        self.model, self.v = model, v
        self.l = v.l1 + v.l2
        self.d1, self.d2 = float(delta[0]), float(delta[1])
        self.w1 = v.m * v.vx * v.l2 / self.l
        self.w2 = v.m * v.vx * v.l1 / self.l
        self._table = None

    def exact(self, a2: float):
        ax1, ax2 = self.model.axles
        F2 = steady_force(ax2, a2)
        r = -F2 / self.w2
        a1 = a2 + self.l * r / self.v.vx + self.v.chi * self.d2 - self.d1
        return steady_force(ax1, a1) + self.w1 * r

    def fast(self, a2: np.ndarray) -> np.ndarray:
        """h on an array, with the tabulated force (exact beyond the table)."""

        F2 = force_many(self.model, 1, a2)
        r = -F2 / self.w2
        a1 = a2 + self.l * r / self.v.vx + self.v.chi * self.d2 - self.d1
        return force_many(self.model, 0, a1) + self.w1 * r

    def state(self, a2: float) -> np.ndarray:
        F2 = steady_force(self.model.axles[1], a2)
        r = -F2 / self.w2
        return np.array([a2 + self.v.l2 * r / self.v.vx + self.v.chi * self.d2, r])


def _roots(H: _H, alpha_max: float, npts: int, fold_tol: float):
    s_ = np.linspace(-1.0, 1.0, npts)
    grid = alpha_max * np.sinh(9.0 * s_) / math.sinh(9.0)
    grid[npts // 2] = 0.0 if npts % 2 else grid[npts // 2]
    hs = H.fast(grid)
    scale = max(ax.Fz for ax in H.model.axles)
    roots: list[tuple[float, bool]] = []
    for j in range(npts - 1):
        a, b = grid[j], grid[j + 1]
        if hs[j] == 0.0:
            roots.append((float(a), False))
        elif hs[j] * hs[j + 1] < 0:
            ha, hb = H.exact(a), H.exact(b)
            if ha == 0.0:
                roots.append((float(a), False))
            elif ha * hb < 0:
                roots.append((optimize.brentq(H.exact, a, b, xtol=1e-16, rtol=1e-15), False))
    if hs[-1] == 0.0:
        roots.append((float(grid[-1]), False))
    # folds: local minima of |h| without a sign change, near zero
    ah = np.abs(hs)
    for j in range(1, npts - 1):
        if ah[j] <= ah[j - 1] and ah[j] <= ah[j + 1] and hs[j - 1] * hs[j + 1] > 0 and hs[j] * hs[j - 1] > 0 \
                and ah[j] < 1e-3 * scale:
            sgn = 1.0 if hs[j] > 0 else -1.0
            r = optimize.minimize_scalar(lambda a, sgn=sgn: sgn * H.exact(a), bounds=(grid[j - 1], grid[j + 1]),
                                         method="bounded", options={"xatol": 1e-14})
            if abs(H.exact(r.x)) <= fold_tol * scale:
                roots.append((float(r.x), True))
    roots.sort()
    out: list[tuple[float, bool]] = []
    for a, f in roots:  # a fold found twice, or a root on a grid node
        if out and abs(a - out[-1][0]) <= 1e-12 * max(1.0, abs(a)):
            out[-1] = (out[-1][0], out[-1][1] or f)
            continue
        out.append((a, f))
    return out


def _full_spectrum(model, eq, n, tol) -> tuple[dict, str]:

    s = spectrum(model, eq, n=n, throw=False, tol=tol)
    uniform = all(type(ax.pressure).__name__ == "Uniform" for ax in model.axles)
    at_zero = bool(np.all(np.asarray(eq.alpha) == 0.0))
    scope = "argument principle on the exact χ(s)"
    if not at_zero:
        scope += " with the ξ-dependent forcing of α* ≠ 0"
    if not uniform:
        scope += ", pressure integrals by Gauss-Legendre quadrature (not closed form)"
    if not s.certified:
        scope = "not certified: " + (s.message if s.message != "converged" else "the certificate did not run")
    full = {"eigenvalues": np.asarray(s.eigenvalues), "max_real": s.max_real, "verdict": s.verdict,
            "certified": bool(s.certified), "certificate": scope, "status": int(s.status), "message": s.message}
    return full, scope


def equilibria(model: SingleTrack, delta=(0.0, 0.0), *, alpha_max: float = math.pi / 2, beta=None, r=None,
               grid: int = 2401, spectra: bool = True, n: int | None = None, tol: float = 1e-6,
               fold_tol: float = 1e-9) -> EquilibriumSet:
    """Every equilibrium (β*, r*) at the constant steering ``delta`` (module docstring).

    Parameters
    ----------
    model : SingleTrack
    delta : (δ1, δ2)
        Steering [rad].
    alpha_max : float
        Search domain |α₂| ≤ alpha_max [rad], in (0, π/2].
    beta, r : (lo, hi), optional
        A box on β* [rad] and r* [rad/s] that the equilibria must lie in.
    grid : int
        Sample points of h on the graded grid (≥ 101).
    spectra : bool
        Also the full model's spectrum at each equilibrium (about a second each).
    n : int, optional
        Chebyshev intervals of the spectrum (default: automatic).
    tol : float
        Marginal band of the full verdict [1/s].
    fold_tol : float
        A local minimum of |h| below fold_tol × max F_z is a fold (double root).

    Returns
    -------
    EquilibriumSet

    Raises
    ------
    ConfigError
        Bad steering, domain or box, or a box that excludes every equilibrium (the message lists
        those found in the whole domain).
    """
    d = np.asarray(delta, dtype=float).ravel() if np.ndim(delta) else np.array([float(delta), 0.0])
    if d.shape != (2,) or not np.all(np.isfinite(d)):
        raise ConfigError("delta", delta, "two finite steering angles (δ1, δ2) [rad]")
    alpha_max = check_key(alpha_max, "equilibria.alpha_max", "alpha_max")
    grid = int(check_key(grid, "equilibria.grid", "grid"))
    bb, rb = _box(beta, "beta"), _box(r, "r")
    H = _H(model, d)
    found = _roots(H, alpha_max, grid, fold_tol)
    pts = []
    for a2, fold in found:
        X = H.state(a2)
        al = model.alpha(X, d)
        ss = steady_state(model, al[None, :])
        res = float(np.linalg.norm(reduced_rhs(model, X, d)))
        eq = Equilibrium(X, d.copy(), al, ss.Fy[0], ss.C[0], res, status=0, message="converged")
        J = reduced_jacobian(model, ss.C[0])
        ev = np.linalg.eigvals(J)
        kind = "non-hyperbolic" if fold else planar_type(ev)
        pts.append((eq, J, ev, kind, fold))
    inside = [p for p in pts if (bb is None or bb[0] <= p[0].X[0] <= bb[1])
              and (rb is None or rb[0] <= p[0].X[1] <= rb[1])]
    domain = {"alpha_max": alpha_max, "beta": list(bb) if bb else None, "r": list(rb) if rb else None, "grid": grid}
    if pts and not inside:
        listed = ", ".join(f"(β, r) = ({p[0].X[0]:.4g}, {p[0].X[1]:.4g})" for p in pts)
        path, val = ("beta", list(bb)) if bb is not None else ("r", list(rb))
        raise ConfigError(path, val, "a search box that contains at least one equilibrium",
                          f"In |α₂| ≤ {alpha_max:.4g} rad the equilibria at δ = {d.tolist()} rad are {listed}.")
    if not pts:
        return EquilibriumSet((), d, domain, status=-2, message=(
            f"no equilibrium for steering δ = {d.tolist()} rad with |α₂| ≤ {alpha_max:.4g} rad: the axle forces "
            "needed exceed the friction limit; reduce the steering"))
    out = []
    notes = []
    for eq, J, ev, kind, fold in inside:
        full, note = None, ""
        if spectra:
            full, scope = _full_spectrum(model, eq, n, tol)
            red_stable = kind.startswith("stable")
            if full["verdict"] in ("stable", "unstable") and (full["verdict"] == "stable") != red_stable:
                note = (f"the full model is {full['verdict']} (max Re λ = {full['max_real']:.6g} 1/s) where the "
                        f"reduced model says {kind}")
            if not full["certified"]:
                note = "; ".join(x for x in (note, scope) if x)
        if fold:
            note = "; ".join(x for x in (note, "fold: a double root of h, two equilibria merge here") if x)
        if note:
            notes.append(f"r* = {eq.X[1]:.6g}: {note}")
        out.append(EquilibriumPoint(eq, J, ev, kind, fold, full, note))
    out.sort(key=lambda p: p.X[1])
    status = 1 if notes else 0
    msg = (f"{len(out)} {'equilibrium' if len(out) == 1 else 'equilibria'}: " + ", ".join(p.type for p in out)
           + ("; " + "; ".join(notes) if notes else ""))
    return EquilibriumSet(tuple(out), d, domain, status=status, message=msg)
