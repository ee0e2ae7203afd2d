r"""The tire dynamics as model variants: the exact distributed tire and two lumped ones (``docs/tire_models.md``).

Each variant is one per-axle tire transfer function \(H(s) = \delta\hat F/\delta\hat\alpha\)
[N/rad] built from the same parameters and the same linearization
(`singletrack.linearization.AxleLinearization`); the vehicle and the loop around it are the
same for all of them (``eq:originalSystems`` linearized):

* ``exact`` — the distributed FrBD tire, \(H(s) = \hat H(s)/D(s)\) of
  `singletrack.spectra.characteristic.transfer_function` (the PDE solved in the Laplace domain);
* ``relaxation`` — the first-order relaxation-length tire (below);
* ``steady`` — the quasi-static tire \(H = \tilde C(\alpha^*)\), the reduced model of
  ``eq:X_deltaRed0`` (τ_z → 0).

The relaxation tire is

$$ \tau\,\dot F + F = \tilde C(\alpha^*)\,\alpha, \qquad
   H_\sigma(s) = \frac{\tilde C(\alpha^*)}{1 + s\tau}, \qquad
   \tau = -\frac{H'(0)}{H(0)}, \quad \sigma = v_x\tau, $$

the one first-order lag with the exact steady gain \(H(0) = \tilde C(\alpha^*)\)
(``eq:matrixCorn``) *and* the exact first moment: \(H_\sigma(s) = H(0)(1 - s\tau) + O(s^2)\)
matches the Taylor series of the exact H to first order. σ [m] is the relaxation length.

**The derivative H′(0).** H is analytic in a disc about s = 0 (its only singularities are the
zeros of the entire D, the tire's own poles, which lie at \(|q - a^*| \gtrsim 3.9\) for the
paper's tires, \(q = s/c + a^*\)). The Cauchy integral on the circle \(|s| = \rho\),
\(\rho = c/5\) (\(|q - a^*| = 0.2\)), sampled at N = 32 equispaced points, gives

$$ H'(0) = \frac{1}{N}\sum_{k} \frac{H(\rho e^{2\pi ik/N})}{\rho e^{2\pi ik/N}} + O\bigl((\rho/R)^{N}\bigr), $$

R the distance to the nearest tire pole: an aliasing error of \((0.2/3.9)^{32} \approx 10^{-41}\),
so only rounding, about \(10^{-15}\) relative, remains. The tests compare it with a central
finite difference of the exact H.

**The linear loop of a lumped variant is finite-dimensional.** With the relaxation tire the
forces are states: \(\dot F = T^{-1}(\tilde C\,\delta\alpha - F)\),
\(T = \operatorname{diag}(\tau_1, \tau_2)\), and
\(\delta\alpha = K_x\delta X(t) + K_d\delta X(t - \delta_U)\): a 4-state ODE (with the delay, a
retarded delay equation). Its characteristic function is the one formula
`singletrack.spectra.characteristic.vehicle_det` with \(D_i = 1 + s\tau_i\),
\(\hat H_i = \tilde C_i\) (an exponential polynomial; `variant_terms`). The steady
tire gives the 2-state reduced model, \(D_i = 1\), \(\hat H_i = \tilde C_i\).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import ConfigError
from ..linearization import AxleLinearization, LinearizedSystem
from ..schemes.relaxation import use_relaxation_time
from .characteristic import polish_roots, transfer_function, vehicle_det
from .chebyshev import cheb_grid

__all__ = ["TireVariant", "TIRE_VARIANTS", "tire_variant", "variant_transfer_function", "variant_terms",
           "relaxation_time", "relaxation_length", "variant_matrix", "variant_characteristic",
           "variant_eigenvalues", "LumpedLoop", "lumped_loop", "DERIVATIVE_POINTS", "DERIVATIVE_RADIUS"]

#: points N and radius ρ/c of the Cauchy integral of H′(0) (module docstring)
DERIVATIVE_POINTS = 32
DERIVATIVE_RADIUS = 0.2

#: id(axle linearization) → (that object, τ): the frequency response calls the variant at every ω batch
_TAU_CACHE: dict[int, tuple] = {}


def _stiffness(ax: AxleLinearization) -> float:
    """C̃(α*), or H(0) where the linearization skipped it (C is NaN)."""
    return float(ax.C) if math.isfinite(ax.C) else float(transfer_function(ax, 0.0).real)


def relaxation_time(ax: AxleLinearization) -> float:
    r"""The relaxation time \(\tau = -H'(0)/H(0)\) [s] of one axle (module docstring).

    H′(0) is the Cauchy integral of the exact transfer function on \(|s| = 0.2c\)
    (`DERIVATIVE_POINTS` points), H(0) the exact value.
    """
    hit = _TAU_CACHE.get(id(ax))
    if hit is not None and hit[0] is ax:
        return hit[1]
    rho = DERIVATIVE_RADIUS * ax.c
    e = np.exp(2j * math.pi * np.arange(DERIVATIVE_POINTS) / DERIVATIVE_POINTS)
    h = transfer_function(ax, rho * e)
    dH = float(np.mean(h / (rho * e)).real)
    H0 = float(transfer_function(ax, 0.0).real)
    tau = -dH / H0
    if len(_TAU_CACHE) >= 256:
        _TAU_CACHE.pop(next(iter(_TAU_CACHE)))
    _TAU_CACHE[id(ax)] = (ax, tau)  # the entry holds ax, so its id is not reused while cached
    return tau


# the relaxation scheme (schemes room, below this one) simulates with this τ at the zero equilibrium
use_relaxation_time(relaxation_time)


def relaxation_length(ax: AxleLinearization) -> float:
    r"""The relaxation length \(\sigma = v_x\tau = -v_xH'(0)/H(0)\) [m] of one axle."""
    return float(ax.axle.vx) * relaxation_time(ax)


def _exact(ax, s):
    return transfer_function(ax, s)


def _relaxation(ax, s):
    s = np.asarray(s, dtype=complex)
    return _stiffness(ax) / (1.0 + s * relaxation_time(ax))


def _steady(ax, s):
    return np.full(np.shape(s), complex(_stiffness(ax)))


@dataclass(frozen=True)
class TireVariant:
    """One tire dynamics: a name, one line, and its per-axle transfer function.

    Attributes
    ----------
    name : str
    description : str
    transfer : callable
        ``transfer(ax, s)`` → H(s) [N/rad] of one `AxleLinearization` at the Laplace variables s.
    lumped : bool
        True for a finite-dimensional tire (its loop is an ODE, a delay equation with δ_U > 0).
    scheme : str or None
        The time scheme that simulates this tire (`singletrack.schemes.SCHEMES`); None: any
        scheme of the PDE (the exact tire).
    """

    name: str
    description: str
    transfer: Callable
    lumped: bool
    scheme: str | None = None


#: the registry: name → variant (the CLI, the frequency response and the atlas read it)
TIRE_VARIANTS: dict[str, TireVariant] = {
    "exact": TireVariant("exact", "distributed FrBD tire (the PDE, exact transfer function)", _exact, False),
    "relaxation": TireVariant("relaxation", "first-order relaxation-length tire, σ = −v_x H′(0)/H(0)",
                              _relaxation, True, "relaxation"),
    "steady": TireVariant("steady", "steady tire H = C̃(α*): the reduced model (τ_z → 0)", _steady, True,
                          "quasi-static"),
}


def tire_variant(variant) -> TireVariant:
    """The `TireVariant` of a name in `TIRE_VARIANTS` (a `TireVariant` is returned as is).

    Raises
    ------
    ConfigError
        An unknown name (the message lists the registered ones).
    """
    if isinstance(variant, TireVariant):
        return variant
    v = TIRE_VARIANTS.get(variant) if isinstance(variant, str) else None
    if v is None:
        raise ConfigError("tire", variant, "one of " + ", ".join(repr(k) for k in TIRE_VARIANTS))
    return v


def variant_transfer_function(ax: AxleLinearization, s, variant="exact") -> np.ndarray:
    """The tire transfer function H(s) [N/rad] of one axle under a variant (module docstring)."""
    return tire_variant(variant).transfer(ax, s)


def variant_terms(ax: AxleLinearization, s, variant) -> tuple:
    r"""(D, Ĥ) of a lumped variant with \(H = \hat H/D\) entire: (1 + sτ, C̃) or (1, C̃)."""
    v = tire_variant(variant)
    s = np.asarray(s, dtype=complex)
    C = _stiffness(ax)
    if v.name == "relaxation":
        return 1.0 + s * relaxation_time(ax), np.full(s.shape, complex(C))
    if v.name == "steady":
        return np.ones(s.shape, dtype=complex), np.full(s.shape, complex(C))
    raise ConfigError("tire", v.name, "a lumped variant: " + ", ".join(repr(k) for k, x in TIRE_VARIANTS.items()
                                                                           if x.lumped))


def variant_characteristic(lin: LinearizedSystem, s, variant, *, z=None) -> np.ndarray:
    r"""The entire characteristic function \(D_1D_2\det(sI - A_1 - G_1HM(s))\) of a lumped variant's loop.

    ``z`` replaces the delay factor \(e^{-s\delta_U}\) where given.
    """
    s = np.asarray(s, dtype=complex)
    (D1, H1), (D2, H2) = (variant_terms(ax, s, variant) for ax in lin.axles)
    if z is None:
        z = np.exp(-s * lin.delay) if lin.delayed else np.zeros_like(s)
    return vehicle_det(s, D1, H1, D2, H2, z, lin.A1, lin.G1, lin.Kx, lin.Kd)


def variant_matrix(lin: LinearizedSystem, variant) -> tuple[np.ndarray, np.ndarray]:
    r"""(A₀, A_d) of a lumped variant's linear loop \(\dot x = A_0x(t) + A_dx(t - \delta_U)\).

    ``relaxation``: \(x = (\delta X, \delta F)\), 4 states; ``steady``: \(x = \delta X\),
    2 states (the reduced model, \(A_0 + A_d = \tilde A_1 + \tilde G_1F\)). Without delay
    \(A_d = 0\) and A₀ holds the whole loop.
    """
    v = tire_variant(variant)
    C = np.diag([_stiffness(ax) for ax in lin.axles])
    A1, G1, Kx, Kd = lin.A1, lin.G1, lin.Kx, lin.Kd
    if v.name == "steady":
        return A1 + G1 @ C @ Kx, G1 @ C @ Kd
    if v.name == "relaxation":
        Ti = np.diag([1.0 / relaxation_time(ax) for ax in lin.axles])
        A0 = np.block([[A1, G1], [Ti @ C @ Kx, -Ti]])
        Ad = np.block([[np.zeros((2, 2)), np.zeros((2, 2))], [Ti @ C @ Kd, np.zeros((2, 2))]])
        return A0, Ad
    variant_terms(lin.axles[0], 0.0, v)  # raises: the exact tire has no finite matrix
    raise AssertionError("unreachable")


@dataclass(frozen=True)
class LumpedLoop:
    r"""The linear loop of a lumped tire variant, in the interface `singletrack.spectra.spectrum` runs.

    `spectrum(..., tire="relaxation")` hands it the loop as it hands the observer-based loop
    (`singletrack.spectra.observed.ObservedLoop`): route 1 is `discrete_eigenvalues` (the
    eigenvalues of `variant_matrix` without delay, exact; with a delay the Chebyshev collocation
    of the delay equation's generator on \([-\delta_U, 0]\), ``m`` intervals, the state at each
    node, the row at θ = 0 the equation and the others \(\partial_tx = \partial_\theta x\)),
    route 2 is Newton on `chi` and the certificate counts the zeros of `certificate_function`.
    """

    lin: LinearizedSystem
    variant: TireVariant

    @property
    def delayed(self) -> bool:
        """Whether the delayed state enters (the linearization's)."""
        return self.lin.delayed

    @property
    def delay(self) -> float:
        """δ_U [s]."""
        return self.lin.delay

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A₀, A_d) of `variant_matrix`."""
        return variant_matrix(self.lin, self.variant)

    def discrete_eigenvalues(self, n: int, m: int | None = None) -> np.ndarray:
        """The eigenvalues of the loop (``n`` is unused: the tire is lumped; ``m`` intervals of the delay line)."""
        A0, Ad = self.matrices()
        if not self.lin.delayed:
            return np.linalg.eigvals(A0)
        grid = cheb_grid(int(m) if m else 24)       # θ = δ_U(ξ − 1) ∈ [−δ_U, 0]
        k, size = grid.nodes.size, A0.shape[0]
        G = np.kron(grid.D / self.lin.delay, np.eye(size))
        last = slice((k - 1) * size, k * size)        # the node θ = 0 holds the equation
        G[last, :] = 0.0
        G[last, last] = A0
        G[last, 0:size] += Ad                          # the node θ = −δ_U
        return np.linalg.eigvals(G)

    def chi(self, s, z=None):
        """`variant_characteristic` at s (``z`` replaces the delay factor e^{−sδ_U} where given)."""
        return variant_characteristic(self.lin, s, self.variant, z=z)

    def degree(self) -> int:
        """The degree of χ in s: 2 plus one per relaxation tire."""
        return 2 + (2 if self.variant.name == "relaxation" else 0)

    def certificate_function(self, sigma: float, scale: float):
        """χ / (lead·(s + ω₀)^{degree − 2}), ω₀ = |σ| + scale + 1: ≈ s² at ∞ as the certificate needs."""
        w0 = abs(sigma) + scale + 1.0
        extra = self.degree() - 2
        lead = float(np.prod([relaxation_time(ax) for ax in self.lin.axles])) if extra else 1.0
        return lambda s: self.chi(s) / (lead * (np.asarray(s, dtype=complex) + w0) ** extra)

    def reduced_eigenvalues(self) -> np.ndarray:
        """The reduced model's eigenvalues (delay ignored), as for the exact tire."""
        return np.linalg.eigvals(self.lin.reduced_matrix())

    def scale(self, ev) -> float:
        """Frequency scale [rad/s]: the largest of 1, the reduced poles, 1/τ and |λ| of ``ev[:4]``."""
        inv = [1.0 / relaxation_time(ax) for ax in self.lin.axles] if self.variant.name == "relaxation" else []
        return float(max([1.0, *np.abs(self.reduced_eigenvalues()), *inv] + [abs(e) for e in np.asarray(ev)[:4]]))

    def describe(self) -> dict:
        """The ``extra`` entries of the spectrum: the tire and its relaxation lengths [m]."""
        return {"tire": self.variant.name,
                "relaxation_length": [relaxation_length(ax) for ax in self.lin.axles]}


def lumped_loop(lin: LinearizedSystem, variant) -> LumpedLoop:
    """The `LumpedLoop` of a lumped variant (ConfigError for ``exact`` or an unknown name)."""
    v = tire_variant(variant)
    if not v.lumped:
        raise ConfigError("tire", v.name, "a lumped variant: " + ", ".join(
            repr(k) for k, x in TIRE_VARIANTS.items() if x.lumped))
    return LumpedLoop(lin, v)


def variant_eigenvalues(lin: LinearizedSystem, variant, *, n: int = 24) -> np.ndarray:
    r"""The eigenvalues of a lumped variant's loop, rightmost first.

    Without delay: the eigenvalues of `variant_matrix`'s A₀ (all of them). With a delay: the
    `LumpedLoop` collocation with ``n`` intervals of the delay line, the right half of them
    polished by Newton on `variant_characteristic`
    (`singletrack.spectra.characteristic.polish_roots`). `singletrack.spectra.spectrum` with
    ``tire=`` adds the convergence check between two resolutions and the certificate.
    """
    loop = lumped_loop(lin, variant)
    ev = loop.discrete_eigenvalues(0, n)
    if lin.delayed:
        ev = ev[np.argsort(-ev.real)][: max(8, ev.size // 2)]
        ev, _ = polish_roots(lin, ev, scale=loop.scale(ev), f=loop.chi)
    return ev[np.argsort(-ev.real, kind="stable")]
