r"""Physical tire data → model parameters: static loads, cornering stiffness, relaxation length.

**Static loads.** With the centre of gravity at l₁ behind the front axle and l₂ ahead of the
rear one, the axle loads are :math:`mgl_2/(l_1+l_2)` and :math:`mgl_1/(l_1+l_2)`. The model's
:math:`F_{zi}` is the load of *one* tire of axle i (the axle force ``eq:Fi`` is twice the tire's,
:math:`\hat F \to 2F_z\mu`), so

.. math::

    F_{z1} = \frac{mg\,l_2}{2(l_1+l_2)}, \qquad F_{z2} = \frac{mg\,l_1}{2(l_1+l_2)} .

**Cornering stiffness and relaxation length.** Linearized at α* = 0 with ε = 0 and
σ1 = σ2 = 0, the tire PDE (``Eq:PDEz``, ``Eq:PDEzFlex``) has the exact transfer function
:math:`H(s) = \delta\hat F/\delta\hat\alpha` of :func:`singletrack.spectra.characteristic.transfer_function`,
and it has the form

.. math::

    H(s) = F_z\sigma_0L\,\frac{\bar\mu(0)}{\bar g(0)}\,h\!\left(\frac{sL}{v_x};\ \bar p, \phi\right)

(the PDE in ξ depends on s only through s/c = sL/v_x, and σ̄0 multiplies the force). Hence

* the axle's cornering stiffness :math:`\tilde C(0) = H(0)` (``eq:matrixCorn``, computed by
  :func:`singletrack.steady.cornering_stiffness`) is *linear in σ0*, and does not depend on φ
  (the steady profile is the same for both carcasses, Lemma ``prop:pass``);
* the low-frequency relaxation length, :math:`\sigma = v_x(-H'(0)/H(0))` (the lag of the
  first-order fit :math:`H(0)/(1 + s\sigma/v_x)`), is :math:`\sigma = L\rho(\bar p, \phi)` with
  :math:`\rho = -h'(0)/h(0)` independent of σ0, μ, F_z and v_x.

For uniform pressure :math:`h \propto \varphi_2(x)/(1 - \psi\varphi_1(x))` with
:math:`\varphi_1 = (1-e^{-x})/x`, :math:`\varphi_2 = (x - 1 + e^{-x})/x^2`, and the series
:math:`\varphi_1 = 1 - x/2 + \dots`, :math:`\varphi_2 = 1/2 - x/6 + \dots` give

.. math::

    \rho = \frac13 + \frac{\psi}{2\phi}, \qquad \sigma = L\Bigl(\frac13 + \frac{1-\phi}{2\phi}\Bigr):

the rigid carcass (ψ = 0) has σ = L/3, the shortest; σ grows without bound as φ → 0. For
every pressure ρ is computed from the transfer function itself: :math:`H(0)` and
:math:`H'(0)` are the first two Taylor coefficients of the entire function H, taken by the
trapezoidal rule on a circle :math:`|s| = r` inside the nearest tire pole (geometric
convergence: 64 nodes give round-off; the radius is halved until two radii agree).

**The map.** Given the per-tire (or per-axle) cornering stiffness K, the relaxation length σ,
the contact length L and the peak friction μ:

* μ = peak_mu (a constant law);
* flexible carcass: φ solves :math:`L\rho(\phi) = \sigma` (Brent's method; ρ is decreasing in φ),
  which has a root in (0, 1] iff :math:`\sigma \ge L\rho(1)`; a shorter σ is refused;
* rigid carcass: σ fixes :math:`L = \sigma/\rho_{rigid}`; a contact length given as well must
  agree, else the pair is refused (a rigid carcass has one length, not two);
* :math:`\sigma_0 = \tilde C/\tilde C|_{\sigma_0=1}`, with :math:`\tilde C = 2K` per tire or
  K per axle.

The map is exact (round-off only); σ1, σ2 and ε must be 0, where the model's relaxation is
speed-independent.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..checks import check_key
from ..errors import ConfigError
from ..linearization import linearize_axle
from ..model import AxleModel
from ..spectra.characteristic import transfer_function
from ..steady import cornering_stiffness
from ..tire.friction import Constant
from ..tire.loads import (  # re-exported: the static loads live in the tire room (numbers only)
    STANDARD_GRAVITY,
    static_loads,
)

__all__ = ["STANDARD_GRAVITY", "static_loads", "model_stiffness", "model_relaxation_length",
           "relaxation_ratio", "from_physical"]

#: the reference speed [m/s] of the map (σ = Lρ does not depend on it; C̃ only through μ(0), g(0))
_VX_REF = 10.0
_NODES = 64


def model_stiffness(tire, vx: float = _VX_REF) -> float:
    """The model's axle cornering stiffness :math:`\\tilde C(0)` [N/rad].

    Computed by :func:`singletrack.steady.cornering_stiffness` at α = 0.
    """

    return float(cornering_stiffness(AxleModel(tire, vx), 0.0))


def _taylor01(tire, vx: float) -> tuple[float, float]:
    """H(0) [N/rad] and H'(0) [N s/rad] of the exact tire transfer function at α* = 0."""

    ax = AxleModel(tire, vx)
    lin = linearize_axle(ax, 0.0, stiffness=False)
    theta = 2.0 * math.pi * np.arange(_NODES) / _NODES
    unit = np.exp(1j * theta)

    def coeffs(r):
        H = transfer_function(lin, r * unit)
        return float(np.mean(H).real), float((np.mean(H * np.conj(unit)) / r).real)

    phi = tire.phi if tire.carcass == "flexible" else 1.0
    r = 0.25 * min(1.0, phi) * ax.c  # the nearest tire pole is at |s| ≈ 2φc (uniform pressure)
    h0, h1 = coeffs(r)
    for _ in range(12):
        g0, g1 = coeffs(0.5 * r)
        if abs(g0 - h0) <= 1e-12 * abs(g0) and abs(g1 - h1) <= 1e-10 * abs(g1):
            return g0, g1
        r, h0, h1 = 0.5 * r, g0, g1
    return h0, h1  # pragma: no cover - agreement is reached long before


def model_relaxation_length(tire, vx: float = _VX_REF) -> float:
    """The model's low-frequency relaxation length :math:`\\sigma = v_x(-H'(0)/H(0))` [m] at α* = 0."""
    h0, h1 = _taylor01(tire, vx)
    return vx * (-h1 / h0)


def relaxation_ratio(tire) -> float:
    """ρ = σ/L of a tire (depends on its pressure and carcass only; module docstring)."""
    return model_relaxation_length(tire) / tire.L


def _unit_flexible(tire, L, phi):
    return replace(tire, L=L, sigma0=1.0, phi=phi)


def from_physical(tire, *, cornering_stiffness: float, relaxation_length: float | None = None,
                  contact_length: float | None = None, peak_mu: float | None = None, per: str = "tire",
                  path: str = "tire", contact_key: str = "contact_length"):
    """Model tire parameters that reproduce the given cornering stiffness and relaxation length.

    Parameters
    ----------
    tire : TireParams
        The rest of the tire (load ``Fz``, pressure, carcass, μ, g); its σ0, L, φ, μ are replaced.
    cornering_stiffness : float
        K [N/rad], per tire (``per="tire"``: :math:`\\tilde C = 2K`) or per axle.
    relaxation_length : float, optional
        σ [m]; without it φ (flexible) and L are kept.
    contact_length : float, optional
        L [m]; without it the tire's L is kept (flexible) or L = σ/ρ (rigid).
    peak_mu : float, optional
        μ (a constant law); without it the tire's friction law is kept.
    per : {"tire", "axle"}
    path : str
        Config section named in errors (``tire.front``).
    contact_key : str
        The key that gave the contact length (``L`` or ``contact_length``), named in errors.

    Returns
    -------
    TireParams

    Raises
    ------
    ConfigError
        For σ1, σ2 or ε ≠ 0, a relaxation length no φ ∈ (0, 1] reaches, a rigid carcass given two
        lengths that disagree, or a σ0 outside its range.
    """

    for name in ("sigma1", "sigma2", "eps"):
        if getattr(tire, name) != 0.0:
            raise ConfigError(f"{path}.{name}", getattr(tire, name), "0 with `cornering_stiffness`",
                              "The map from cornering stiffness and relaxation length is exact for "
                              "σ1 = σ2 = ε = 0 (a speed-independent relaxation); give sigma0 instead.")
    if per not in ("tire", "axle"):
        raise ConfigError(f"{path}.cornering_stiffness_per", per, "'tire' or 'axle'")
    if peak_mu is not None:
        tire = replace(tire, mu=Constant(peak_mu))
    flexible = tire.carcass == "flexible"
    L = tire.L if contact_length is None else contact_length
    phi = tire.phi if flexible else 1.0
    if relaxation_length is not None:
        sigma = relaxation_length
        if flexible:
            rho1 = relaxation_ratio(_unit_flexible(tire, L, 1.0))
            phi = _solve_phi(tire, L, sigma, rho1, path, contact_key)
        else:
            rho = relaxation_ratio(_unit_flexible(tire, L, 1.0))
            if contact_length is None:
                L = sigma / rho
                check_key(L, "tire.L", f"{path}.relaxation_length")
            elif abs(L * rho - sigma) > 1e-9 * sigma:
                raise ConfigError(f"{path}.relaxation_length", sigma,
                                  f"σ = ρL = {L * rho:.6g} m for a rigid carcass with {contact_key} = {L:g} m "
                                  f"(ρ = {rho:.6g} for this pressure)",
                                  "A rigid carcass has one length: give either the relaxation length or the "
                                  'contact length, or use carcass = "flexible", whose φ makes both free.')
    unit = replace(tire, L=L, sigma0=1.0, phi=phi)
    C_target = (2.0 if per == "tire" else 1.0) * cornering_stiffness
    sigma0 = C_target / model_stiffness(unit)
    try:
        check_key(sigma0, "tire.sigma0", f"{path}.sigma0")
    except ConfigError:
        raise ConfigError(f"{path}.cornering_stiffness", cornering_stiffness,
                          "a stiffness whose σ0 = C̃/(F_z L ∫2pξ) is in the range of tire.sigma0",
                          f"It gives σ0 = {sigma0:.6g} 1/m with F_z = {tire.Fz:g} N and L = {L:g} m.") from None
    return replace(tire, L=L, sigma0=sigma0, phi=phi)


def _solve_phi(tire, L, sigma, rho1, path, contact_key):
    from scipy import optimize

    target = sigma / L
    shortest = rho1 * L
    if target < rho1 * (1.0 - 1e-13):
        raise ConfigError(f"{path}.relaxation_length", sigma,
                          f"a relaxation length ≥ {shortest:.6g} m, the rigid-carcass value ρL for "
                          f"{contact_key} = {L:g} m (ρ = {rho1:.6g})",
                          "No φ ∈ (0, 1] reaches a shorter one: a flexible carcass only lengthens the "
                          f"relaxation. Lengthen it, or shorten the contact length to ≤ {sigma / rho1:.6g} m.")
    if target <= rho1:
        return 1.0
    lo = 1e-6
    f = lambda ph: relaxation_ratio(_unit_flexible(tire, L, ph)) - target  # noqa: E731
    if f(lo) < 0:
        raise ConfigError(f"{path}.relaxation_length", sigma,
                          f"a relaxation length below {(f(lo) + target) * L:.6g} m (φ = {lo:g})",
                          "So long a relaxation needs a carcass softer than the model admits.")
    return float(optimize.brentq(f, lo, 1.0, xtol=1e-15, rtol=1e-15, maxiter=200))
