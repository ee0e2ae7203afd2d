r"""The tire dynamics as model variants: the exact distributed tire and two lumped ones (``docs/tire_models.md``).

Each variant is one per-axle tire transfer function :math:`H(s) = \delta\hat F/\delta\hat\alpha`
[N/rad] built from the same parameters and the same linearization
(`singletrack.linearization.AxleLinearization`); the vehicle and the loop around it are the
same for all of them (``eq:originalSystems`` linearized):

* ``exact`` — the distributed FrBD tire, :math:`H(s) = \hat H(s)/D(s)` of
  `singletrack.spectra.characteristic.transfer_function` (the PDE solved in the Laplace domain);
* ``relaxation`` — the first-order relaxation-length tire

  $$ \tau\,\dot F + F = \tilde C(\alpha^*)\,\alpha, \qquad
     H_\sigma(s) = \frac{\tilde C(\alpha^*)}{1 + s\tau}, \qquad
     \tau = -\frac{H'(0)}{H(0)}, \quad \sigma = v_x\tau, $$

  the one first-order lag with the exact steady gain :math:`H(0) = \tilde C(\alpha^*)`
  (``eq:matrixCorn``) *and* the exact first moment: :math:`H_\sigma(s) = H(0)(1 - s\tau) + O(s^2)`
  matches the Taylor series of the exact H to first order. σ [m] is the relaxation length;
* ``steady`` — the quasi-static tire :math:`H = \tilde C(\alpha^*)`, the reduced model of
  ``eq:X_deltaRed0`` (τ_z → 0).

**The derivative H′(0).** H is analytic in a disc about s = 0 (its only singularities are the
zeros of the entire D, the tire's own poles, which lie at :math:`|q - a^*| \gtrsim 3.9` for the
paper's tires, :math:`q = s/c + a^*`). The Cauchy integral on the circle :math:`|s| = \rho`,
:math:`\rho = c/5` (:math:`|q - a^*| = 0.2`), sampled at N = 32 equispaced points, gives

$$ H'(0) = \frac{1}{N}\sum_{k} \frac{H(\rho e^{2\pi ik/N})}{\rho e^{2\pi ik/N}} + O\bigl((\rho/R)^{N}\bigr), $$

R the distance to the nearest tire pole: an aliasing error of :math:`(0.2/3.9)^{32} \approx 10^{-41}`,
so only rounding, about :math:`10^{-15}` relative, remains. The tests compare it with a central
finite difference of the exact H.

**The linear loop of a lumped variant is finite-dimensional.** With the relaxation tire the
forces are states: :math:`\dot F = T^{-1}(\tilde C\,\delta\alpha - F)`,
:math:`T = \operatorname{diag}(\tau_1, \tau_2)`, and
:math:`\delta\alpha = K_x\delta X(t) + K_d\delta X(t - \delta_U)`: a 4-state ODE (with the delay, a
retarded delay equation). Its characteristic function is the one formula
`singletrack.spectra.characteristic.vehicle_det` with :math:`D_i = 1 + s\tau_i`,
:math:`\hat H_i = \tilde C_i` (an exponential polynomial; :func:`variant_terms`). The steady
tire gives the 2-state reduced model, :math:`D_i = 1`, :math:`\hat H_i = \tilde C_i`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import ConfigError
from ..linearization import AxleLinearization, LinearizedSystem
from .characteristic import polish_roots, transfer_function, vehicle_det
from .chebyshev import cheb_grid

__all__ = ["TireVariant", "TIRE_VARIANTS", "tire_variant", "variant_transfer_function", "variant_terms",
           "relaxation_time", "relaxation_length", "variant_matrix", "variant_characteristic",
           "variant_eigenvalues", "DERIVATIVE_POINTS", "DERIVATIVE_RADIUS"]

#: points N and radius ρ/c of the Cauchy integral of H′(0) (module docstring)
DERIVATIVE_POINTS = 32
DERIVATIVE_RADIUS = 0.2

#: id(axle linearization) → (that object, τ): the frequency response calls the variant at every ω batch
_TAU_CACHE: dict[int, tuple] = {}


def _stiffness(ax: AxleLinearization) -> float:
    """:math:`\\tilde C(\\alpha^*)`, or H(0) where the linearization skipped it (C is NaN)."""
    return float(ax.C) if math.isfinite(ax.C) else float(transfer_function(ax, 0.0).real)


def relaxation_time(ax: AxleLinearization) -> float:
    r"""The relaxation time :math:`\tau = -H'(0)/H(0)` [s] of one axle (module docstring).

    H′(0) is the Cauchy integral of the exact transfer function on :math:`|s| = 0.2c`
    (:data:`DERIVATIVE_POINTS` points), H(0) the exact value.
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


def relaxation_length(ax: AxleLinearization) -> float:
    r"""The relaxation length :math:`\sigma = v_x\tau = -v_xH'(0)/H(0)` [m] of one axle."""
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
    """

    name: str
    description: str
    transfer: Callable
    lumped: bool


#: the registry: name → variant (the CLI, the frequency response and the atlas read it)
TIRE_VARIANTS: dict[str, TireVariant] = {
    "exact": TireVariant("exact", "distributed FrBD tire (the PDE, exact transfer function)", _exact, False),
    "relaxation": TireVariant("relaxation", "first-order relaxation-length tire, σ = −v_x H′(0)/H(0)",
                              _relaxation, True),
    "steady": TireVariant("steady", "steady tire H = C̃(α*): the reduced model (τ_z → 0)", _steady, True),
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
    r"""(D, Ĥ) of a lumped variant with :math:`H = \hat H/D` entire: (1 + sτ, C̃) or (1, C̃)."""
    v = tire_variant(variant)
    s = np.asarray(s, dtype=complex)
    C = _stiffness(ax)
    if v.name == "relaxation":
        return 1.0 + s * relaxation_time(ax), np.full(s.shape, complex(C))
    if v.name == "steady":
        return np.ones(s.shape, dtype=complex), np.full(s.shape, complex(C))
    raise ConfigError("tire", v.name, "a lumped variant: " + ", ".join(repr(k) for k, x in TIRE_VARIANTS.items()
                                                                           if x.lumped))


def variant_characteristic(lin: LinearizedSystem, s, variant) -> np.ndarray:
    r"""The entire characteristic function :math:`D_1D_2\det(sI - A_1 - G_1HM(s))` of a lumped variant's loop."""
    s = np.asarray(s, dtype=complex)
    (D1, H1), (D2, H2) = (variant_terms(ax, s, variant) for ax in lin.axles)
    z = np.exp(-s * lin.delay) if lin.delayed else np.zeros_like(s)
    return vehicle_det(s, D1, H1, D2, H2, z, lin.A1, lin.G1, lin.Kx, lin.Kd)


def variant_matrix(lin: LinearizedSystem, variant) -> tuple[np.ndarray, np.ndarray]:
    r"""(A₀, A_d) of a lumped variant's linear loop :math:`\dot x = A_0x(t) + A_dx(t - \delta_U)`.

    ``relaxation``: :math:`x = (\delta X, \delta F)`, 4 states; ``steady``: :math:`x = \delta X`,
    2 states (the reduced model, :math:`A_0 + A_d = \tilde A_1 + \tilde G_1F`). Without delay
    :math:`A_d = 0` and A₀ holds the whole loop.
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


def variant_eigenvalues(lin: LinearizedSystem, variant, *, n: int = 24) -> np.ndarray:
    r"""The rightmost eigenvalues of a lumped variant's loop, sorted by real part (descending).

    Without delay: the eigenvalues of :func:`variant_matrix`'s A₀. With a delay: the
    Chebyshev collocation of the delay equation's generator on :math:`[-\delta_U, 0]`
    (``n`` intervals, the state at each node; the row at θ = 0 is the equation, the others
    :math:`\partial_t x = \partial_\theta x`), then each eigenvalue polished by Newton on
    :func:`variant_characteristic` (`singletrack.spectra.characteristic.polish_roots`).
    """
    A0, Ad = variant_matrix(lin, variant)
    if not lin.delayed:
        ev = np.linalg.eigvals(A0)
    else:
        d = lin.delay
        grid = cheb_grid(n)                  # θ = δ_U(ξ − 1) ∈ [−δ_U, 0]
        Dm = grid.D / d
        m = A0.shape[0]
        k = grid.nodes.size
        i0, im = k - 1, 0                    # θ = 0, θ = −δ_U
        G = np.kron(Dm, np.eye(m))
        G[i0 * m:(i0 + 1) * m, :] = 0.0
        G[i0 * m:(i0 + 1) * m, i0 * m:(i0 + 1) * m] = A0
        G[i0 * m:(i0 + 1) * m, im * m:(im + 1) * m] += Ad
        ev = np.linalg.eigvals(G)
        ev = ev[np.argsort(-ev.real)][: max(2 * m, k // 2)]
        scale = max(1.0, float(np.max(np.abs(np.linalg.eigvals(A0)))))
        ev, _ = polish_roots(lin, ev, scale=scale, f=lambda s: variant_characteristic(lin, s, variant))
    return ev[np.argsort(-ev.real, kind="stable")]
