r"""Delay margin: the smallest input delay δ_U at which the closed loop loses stability.

The crossing frequencies of :math:`\chi(i\omega; e^{-i\omega\delta})` come from the quadratic
in the delay factor (:func:`singletrack.spectra.characteristic.delay_polynomial`); the margin
is verified by route 1 just below and just above it (``docs/spectrum.md``, "Delay margin").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import check_gain
from ..errors import ConfigError
from ..linearization import LinearizedSystem
from ..protocol import Result
from ..steady import Equilibrium
from .characteristic import characteristic_entire, delay_polynomial, newton_root
from .dynamic import dynamic_loop
from .observed import observed_loop
from .roots import _as_linearized, _omega_scale, spectrum

__all__ = ["DelayMargin", "delay_margin"]


@dataclass(frozen=True)
class DelayMargin(Result):
    """Smallest input delay at which the closed loop loses stability.

    Attributes
    ----------
    delay_margin : float
        δ* [s]; 0 if the loop is not stable without delay; inf if no delay destabilizes it.
    reduced_delay_margin : float
        The same for the reduced loop :math:`\\det(sI - \\tilde A_1 - \\tilde G_1Fe^{-s\\delta})`
        (for comparison; the paper designs F on it).
    crossing_frequency : float
        ω* [rad/s] of the root on the imaginary axis at δ*, s = iω*.
    crossings : list of (float, float)
        Every crossing (ω, smallest δ) found, sorted by δ.
    verified : bool
        Route 1 (Chebyshev with delay line) finds the loop stable at δ*(1 − ε) and unstable at
        δ*(1 + ε) (ε = ``verify_eps``).
    max_real_below, max_real_above : float
        Rightmost real parts at δ*(1 ∓ ε).
    crossing_speed : float
        :math:`d\\,\\mathrm{Re}\\,s/d\\delta` at δ* (> 0: the root enters the right half-plane).
    status : int
        0 found and verified; 1 found with a remark (not polished, not confirmed, or 0 because the
        loop is not stable without delay); < 0 the spectrum without delay failed.
    message : str
    """

    delay_margin: float
    crossing_frequency: float
    crossings: list
    verified: bool
    max_real_below: float
    max_real_above: float
    crossing_speed: float
    reduced_delay_margin: float = math.nan
    method: str = "crossing frequencies: |z(ω)| = 1 for χ(iω; z) = 0, z = e^{-iωδ}"

    def _payload(self) -> dict:
        return {
            "delay_margin": self.delay_margin if math.isfinite(self.delay_margin) else None,
            "delay_margin_infinite": not math.isfinite(self.delay_margin),
            "crossing_frequency": self.crossing_frequency,
            "crossings": self.crossings,
            "verified": self.verified,
            "max_real_below": self.max_real_below,
            "max_real_above": self.max_real_above,
            "crossing_speed": self.crossing_speed,
            "reduced_delay_margin": (self.reduced_delay_margin if math.isfinite(self.reduced_delay_margin)
                                     else None),
            "status": self.status,
            "message": self.message,
            "method": self.method,
        }


def _z_roots(c0, c1, c2):
    """Roots z of c0 + c1 z + c2 z² per ω, sorted by modulus (shape (nω, 2); NaN when absent)."""
    scale = np.abs(c0) + np.abs(c1)
    out = np.full(c0.shape + (2,), np.nan + 0j)
    lin_ = np.abs(c2) <= 1e-12 * scale
    with np.errstate(all="ignore"):
        out[lin_, 0] = -c0[lin_] / c1[lin_]
        q = ~lin_
        disc = np.sqrt(c1[q] ** 2 - 4 * c2[q] * c0[q])
        # stable quadratic formula
        sgn = np.where((np.conj(c1[q]) * disc).real >= 0, 1.0, -1.0)
        qq = -0.5 * (c1[q] + sgn * disc)
        r1 = qq / c2[q]
        r2 = c0[q] / qq
        out[q, 0] = r1
        out[q, 1] = r2
    mod = np.abs(out)
    swap = np.nan_to_num(mod[:, 0], nan=np.inf) > np.nan_to_num(mod[:, 1], nan=np.inf)
    out[swap] = out[swap][:, ::-1]
    return out


def _crossings(zfun, grid, Z) -> list:
    """(ω, smallest δ) where a root z(ω) of the delay polynomial has |z| = 1, sorted by δ."""
    from scipy.optimize import brentq

    out = []
    for b in range(2):
        with np.errstate(all="ignore"):
            g = np.log(np.abs(Z[:, b]))
        ok = np.isfinite(g)
        idx = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(g[:-1]) != np.sign(g[1:])))
        for j in idx:
            def gb(w, b=b):
                return float(np.log(np.abs(zfun(np.array([w]))[0, b])))
            try:
                wc = brentq(gb, grid[j], grid[j + 1], xtol=1e-15 * grid[j + 1], rtol=4 * np.finfo(float).eps)
            except ValueError:
                continue
            zc = zfun(np.array([wc]))[0, b]
            out.append((float(wc), float(np.mod(-np.angle(zc), 2 * np.pi) / wc)))
    out.sort(key=lambda t: t[1])
    return out


def _first_delay(poly, grid) -> float:
    """The smallest delay of a crossing |z(ω)| = 1 of the quadratic ``poly(s) -> (c0, c1, c2)`` on ``grid``."""

    def zfun(w):
        c0, c1, c2 = poly(1j * np.asarray(w, dtype=float))
        return _z_roots(np.atleast_1d(c0), np.atleast_1d(c1), np.atleast_1d(c2))

    cr = _crossings(zfun, grid, zfun(grid))
    return cr[0][1] if cr else math.inf


def _reduced_delay_margin(lin: LinearizedSystem, grid) -> float:
    r"""Delay margin of the reduced loop :math:`\det(sI - \tilde A_1 - \tilde G_1Fe^{-s\delta})` (for comparison)."""
    C = np.diag([ax.C for ax in lin.axles])
    At = lin.A1 + lin.G1 @ C @ lin.A2
    B = lin.G1 @ C @ lin.G2 @ lin.gain
    if np.any(np.linalg.eigvals(At + B).real >= 0):
        return 0.0

    def poly(s):
        t00, t01, t10, t11 = s - At[0, 0], -At[0, 1] + 0 * s, -At[1, 0] + 0 * s, s - At[1, 1]
        c0 = t00 * t11 - t01 * t10
        c1 = -(t11 * B[0, 0] - t01 * B[1, 0] - t10 * B[0, 1] + t00 * B[1, 1])
        c2 = (B[0, 0] * B[1, 1] - B[0, 1] * B[1, 0]) + 0 * s
        return c0, c1, c2

    return _first_delay(poly, grid)


def _reduced_dynamic_margin(loop, grid) -> float:
    """Delay margin of a dynamic controller's reduced loop (`DynamicLoop.reduced_delay_polynomial`)."""
    if np.any(loop.reduced_eigenvalues().real >= 0):
        return 0.0
    return _first_delay(loop.reduced_delay_polynomial, grid)


def delay_margin(model, equilibrium: Equilibrium | None = None, *, gain=None, omega_max: float | None = None,
                 tol: float = 1e-6, verify: bool = True, verify_eps: float = 1e-3, observer=None,
                 controller=None) -> DelayMargin:
    r"""Smallest input delay δ* that destabilizes the closed loop ``eq:controlLwX`` (root crossing).

    χ is quadratic in :math:`z = e^{-s\delta}`: :math:`\chi(s; z) = c_0(s) + c_1(s)z + c_2(s)z^2`
    (:func:`singletrack.spectra.characteristic.delay_polynomial`). A root crosses the imaginary axis at
    :math:`s = i\omega` for some delay exactly when a root :math:`z(\omega)` has :math:`|z| = 1`;
    the delays are then :math:`\delta = (-\arg z \bmod 2\pi + 2\pi k)/\omega`. The crossing
    frequencies are found as sign changes of :math:`\log|z(\omega)|` on a frequency grid (fine
    on the scale of the tire transport rates), refined by Brent's method; δ* is the smallest
    delay over all crossings. For a loop that is stable at δ = 0, no root can reach the
    right half-plane before δ* (retarded type: roots move continuously with δ and do not come
    from infinity), so δ* is the margin. It is verified with route 1 just below and above.

    Parameters
    ----------
    gain : array_like (2, 2)
        Feedback gain F (required unless ``controller``).
    omega_max : float, optional
        Upper end of the frequency sweep [rad/s]; default: where :math:`|c_0| > 4(|c_1| + |c_2|)`
        holds on a geometric grid to 64× that frequency (``H(iω) → 0``, so no crossing beyond).
    observer : ObserverDesign, optional
        The observer-based loop :math:`U = U^* + F\\hat x(t - \\delta_U)`
        (:mod:`singletrack.spectra.observed`; its χ is quadratic in z too). The reduced margin is
        then that of the state feedback: on the reduced model the estimation error does not see
        the delay (separation principle).
    controller : control.StateSpace or LTIController, optional
        Any LTI output-feedback controller instead of the gain (`singletrack.spectra.dynamic`;
        its χ is quadratic in z). The reduced margin is then that of the same controller on the
        reduced model.
    """


    F = check_gain(gain)
    if F is None and controller is None:
        raise ConfigError("gain", None, "a 2×2 gain (or a controller): the delay margin is a closed-loop property")
    if controller is not None and (F is not None or observer is not None):
        raise ConfigError("controller", "a dynamic controller with a gain or an observer",
                          "a dynamic controller alone (it replaces the gain and the observer)")
    lin0 = _as_linearized(model, equilibrium, F, 0.0)
    sp0 = spectrum(lin0, count=2, tol=tol, throw=False, observer=observer, controller=controller)
    poly, chi = delay_polynomial, characteristic_entire  # the state-feedback loop's
    dl0 = None
    if controller is not None:
        dl0 = dynamic_loop(lin0, controller)

        def poly(lin_, s):  # the dynamic controller's loop
            return dl0.delay_polynomial(s)

        def chi(lin_, s):
            return dl0.with_delay(lin_.delay).chi(s)
    if observer is not None:
        ol0 = observed_loop(lin0, observer)

        def poly(lin_, s):  # the observer-based loop's
            return ol0.delay_polynomial(s)

        def chi(lin_, s):
            return observed_loop(lin_, observer).chi(s)
    nan = math.nan
    if sp0.verdict != "stable":
        return DelayMargin(0.0, nan, [], False, sp0.max_real, sp0.max_real, nan, status=1 if sp0.success else -1,
                           message=f"the closed loop is {sp0.verdict} without delay (max Re λ = {sp0.max_real:.6g}); "
                           "the delay margin is 0")
    lin1 = lin0.with_delay(1.0)  # any δ > 0: the coefficients c_k do not depend on it

    def zfun(w):
        c0, c1, c2 = poly(lin1, 1j * np.asarray(w, dtype=float))
        return _z_roots(np.atleast_1d(c0), np.atleast_1d(c1), np.atleast_1d(c2))

    scale = _omega_scale(lin0, sp0.eigenvalues) if dl0 is None else dl0.scale(sp0.eigenvalues)
    cmin = min(ax.c for ax in lin0.axles)
    if omega_max is None:
        wmax = 4.0 * scale
        for _ in range(60):
            ws = wmax * np.geomspace(1.0, 64.0, 33)
            c0, c1, c2 = poly(lin1, 1j * ws)
            if np.all(np.abs(c0) > 4.0 * (np.abs(c1) + np.abs(c2))):
                break
            wmax *= 2.0
    else:
        wmax = float(omega_max)
    # grid step: fine on the slow scale of the loop (reduced and rightmost modes) and on the
    # tire period 2πc, so that no pair of crossings falls between two grid points
    red = (dl0.reduced_eigenvalues() if dl0 is not None else np.linalg.eigvals(lin0.reduced_matrix())
           if observer is None else ol0.reduced_eigenvalues())
    slow = max(1e-3, min(float(np.min(np.abs(red))), float(abs(sp0.eigenvalues[0]))))
    step = min(slow / 20.0, 2.0 * np.pi * cmin / 64.0)
    nlin = int(min(400000, math.ceil(wmax / step)))
    grid = np.unique(np.concatenate([np.geomspace(1e-6 * scale, wmax, 2000), np.linspace(0.0, wmax, nlin + 1)[1:]]))
    Z = zfun(grid)
    crossings = _crossings(zfun, grid, Z)
    reduced_margin = _reduced_delay_margin(lin0, grid) if dl0 is None else _reduced_dynamic_margin(dl0, grid)
    if not crossings:
        return DelayMargin(math.inf, nan, [], True, sp0.max_real, sp0.max_real, nan, reduced_margin, status=0,
                           message=f"no crossing frequency up to ω = {wmax:.4g} rad/s: stable for every delay")
    wc, dstar = crossings[0]
    # polish the imaginary-axis root at δ* and measure the crossing speed dRe s/dδ
    ld = lin0.with_delay(dstar)
    root, conv, _ = newton_root(lambda s: chi(ld, s), np.array([1j * wc]), scale=1.0)
    h = 1e-6 * dstar
    speeds = []
    for sgn in (1, -1):
        lh = lin0.with_delay(dstar + sgn * h)
        r, c, _ = newton_root(lambda s, lh=lh: chi(lh, s), root, scale=1.0)
        speeds.append(r[0])
    speed = float(((speeds[0] - speeds[1]) / (2 * h)).real)
    status, notes = 0, []
    if not (conv[0] and abs(root[0].real) < 1e-8 * max(1.0, wc)):
        status = 1
        notes.append(f"the crossing root did not polish onto the imaginary axis (s = {root[0]:.6g})")
    below = above = nan
    verified = False
    if verify:
        sb = spectrum(lin0.with_delay(dstar * (1 - verify_eps)), count=2, tol=tol * 1e-3, throw=False,
                      observer=observer, controller=controller)
        sa = spectrum(lin0.with_delay(dstar * (1 + verify_eps)), count=2, tol=tol * 1e-3, throw=False,
                      observer=observer, controller=controller)
        below, above = sb.max_real, sa.max_real
        verified = bool(sb.verdict == "stable" and sa.verdict == "unstable")
        if not verified:
            status = 1
            notes.append(f"route 1 does not confirm the crossing (max Re λ = {below:.3g} below, {above:.3g} above)")
    msg = "; ".join(notes) if notes else (f"root crosses at s = ±{wc:.10g}i rad/s with dRe s/dδ = {speed:.4g} 1/s²")
    return DelayMargin(dstar, wc, crossings, verified, below, above, speed, reduced_margin, status=status, message=msg)
