r"""A Magic Formula tire as a model tire: the import of a ``.tir`` file and the friction-law fit.

:func:`import_tir` reads the file (:mod:`singletrack.tire.tir`), evaluates at the given load the
per-tire cornering stiffness :math:`K = -K_{y\alpha}`, the peak friction :math:`\mu_y`, the
relaxation length :math:`\sigma_\alpha` and the contact length 2a, and maps them exactly to
σ0, L, φ (:func:`singletrack.calibration.physical.from_physical`). Then :func:`fit_friction` fits the
model's friction law to the Magic Formula curve: the per-tire steady force
:math:`\hat F_y(\alpha)/2` (:func:`singletrack.steady.steady_force`; the axle force is twice the
tire's) against the odd part of :math:`-F_{y0}(\alpha)` on :math:`0 < \alpha \le \alpha_{peak}`
(the curve is odd, so this is :math:`|\alpha| \le \alpha_{peak}`), by nonlinear least squares
(:func:`scipy.optimize.least_squares`):

* ``law="constant"``: μ alone. With g = μ the cornering stiffness does not depend on μ, so the
  fit keeps K exactly;
* ``law="stribeck"``: μ_c, μ_s, v_S and δ of the Stribeck law in the sliding speed
  :math:`v_x|\alpha|` (at the vehicle's v_x), from the constant fit.

The errors are reported in percent of the Magic Formula peak force :math:`F_{peak} = F(\alpha_{peak})`:
the RMS of :math:`\hat F/2 - F` over the window, and the peak-force error
:math:`(\hat F(\alpha_{peak})/2 - F_{peak})/F_{peak}`. The brush model's force rises to its
limit :math:`F_z\mu` only as α → ∞, while the Magic Formula peaks at :math:`\alpha_{peak}`:
how far one curve is from the other is a property of the data, stated, not tuned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..checks import RANGES, check_key
from ..errors import ConfigError
from ..model import AxleModel
from ..params import TireParams
from ..protocol import Result
from ..steady import steady_force
from ..tire.friction import Constant, Stribeck
from ..tire.tir import read_tir
from .physical import from_physical, model_relaxation_length

__all__ = ["FrictionFit", "TirImport", "fit_friction", "import_tir", "FIT_LAWS"]

#: The friction laws :func:`fit_friction` fits (config ``tire.tir_friction``, CLI ``--friction``).
FIT_LAWS = ("constant", "stribeck")
_N_FIT = 80


@dataclass(frozen=True)
class FrictionFit(Result):
    """The fitted friction law and how well the model's steady force matches the Magic Formula.

    Attributes
    ----------
    law : FrictionLaw
        The fitted law.
    alpha : ndarray
        The fit window's slip angles, :math:`0 < \\alpha \\le \\alpha_{peak}` [rad].
    F_mf, F_model : ndarray
        Per-tire forces [N] of the Magic Formula (odd part, model signs) and of the model.
    alpha_peak : float
        Slip angle of the Magic Formula peak [rad].
    rms_percent, peak_error_percent : float
        RMS of the force error and the error at α_peak, in percent of the peak force.
    status : int
        0 converged, < 0 the optimizer failed (the arrays hold its last iterate).
    message : str
    """

    law: object
    alpha: np.ndarray
    F_mf: np.ndarray
    F_model: np.ndarray
    alpha_peak: float
    rms_percent: float
    peak_error_percent: float
    message: str = field(default="converged", kw_only=True)

    def _payload(self) -> dict:
        return {"law": self.law.to_config(), "alpha_peak": self.alpha_peak,
                "alpha_peak_deg": math.degrees(self.alpha_peak),
                "rms_percent": self.rms_percent, "peak_error_percent": self.peak_error_percent,
                "status": self.status, "message": self.message}


@dataclass(frozen=True)
class TirImport(Result):
    """What a ``.tir`` file gives at one load, and the model tire made from it.

    Attributes
    ----------
    format : str
        The file's format (:data:`singletrack.tire.tir.TIR_FORMATS`).
    load : float
        Per-tire vertical load F_z [N].
    cornering_stiffness : float
        Per-tire :math:`-K_{y\\alpha}(F_z)` [N/rad] (model signs).
    peak_mu : float
        :math:`\\mu_y(F_z)`.
    relaxation_length : float
        :math:`\\sigma_\\alpha(F_z)` [m].
    contact_length : float
        2a [m].
    tire : TireParams
        The model tire (σ0, L, φ from the exact map, μ from the fit).
    fit : FrictionFit
    model_relaxation_length : float
        The model tire's own σ [m] (equal to the file's for a flexible carcass).
    mf : MagicFormulaTire
    vx : float
        Speed of the Stribeck fit's sliding speed [m/s].
    status, message
        Those of the fit unless given.
    """

    format: str
    load: float
    cornering_stiffness: float
    peak_mu: float
    relaxation_length: float
    contact_length: float
    tire: object
    fit: FrictionFit
    model_relaxation_length: float
    mf: object = field(repr=False)
    vx: float = 20.0
    status: int | None = field(default=None, kw_only=True)
    message: str | None = field(default=None, kw_only=True)

    def __post_init__(self):
        if self.status is None:
            object.__setattr__(self, "status", self.fit.status)
        if self.message is None:
            object.__setattr__(self, "message", self.fit.message)

    def _payload(self) -> dict:
        t = self.tire
        return {
            "file": self.mf.path, "format": self.format, "load": self.load,
            "from_file": {"cornering_stiffness_per_tire": self.cornering_stiffness, "peak_mu": self.peak_mu,
                          "relaxation_length": self.relaxation_length, "contact_length": self.contact_length,
                          "alpha_peak": self.fit.alpha_peak},
            "model": {"sigma0": t.sigma0, "L": t.L, "phi": t.phi, "mu": t.mu.to_config(), "carcass": t.carcass,
                      "pressure": t.pressure.to_config()["pressure"], "Fz": t.Fz,
                      "axle_cornering_stiffness": 2.0 * self.cornering_stiffness,
                      "relaxation_length": self.model_relaxation_length},
            "fit": self.fit.to_dict(), "vx": self.vx, "status": self.status, "message": self.message,
        }


def per_tire_force(tire, vx, alpha):

    return 0.5 * np.asarray(steady_force(AxleModel(tire, vx), alpha))


def fit_friction(mf, tire, Fz: float, *, law: str = "constant", vx: float = 20.0) -> FrictionFit:
    """Fit the friction law of ``tire`` to the Magic Formula curve of ``mf`` at load ``Fz`` (module docstring).

    Parameters
    ----------
    mf : MagicFormulaTire
    tire : TireParams
        The model tire with its σ0, L, φ (its μ is the starting guess, replaced by the fit).
    Fz : float
        Per-tire load [N].
    law : {"constant", "stribeck"}
    vx : float
        Longitudinal speed [m/s] (the Stribeck law's sliding speed is v_x|α|).
    """
    from scipy import optimize


    if law not in FIT_LAWS:
        raise ConfigError("friction", law, "one of " + ", ".join(map(repr, FIT_LAWS)))
    if tire.g is not None and tire.g != tire.mu:
        raise ConfigError("g", tire.g.to_config(), '"mu" (g = μ) when the friction law is fitted',
                          "With g ≠ μ the fitted μ would change the cornering stiffness.")
    a_pk = mf.peak_slip(Fz)
    alpha = np.linspace(0.0, a_pk, _N_FIT + 1)[1:]
    F_mf = np.asarray(mf.force(alpha, Fz))
    F_pk = float(mf.force(a_pk, Fz))
    mu_rng = RANGES["tire.mu"]

    def model_of(x):
        if law == "constant":
            return replace(tire, mu=Constant(float(np.clip(x[0], mu_rng.lo, mu_rng.hi))), g=None)
        return replace(tire, mu=Stribeck(*(float(v) for v in x)), g=None)

    def resid(x):
        return (per_tire_force(model_of(x), vx, alpha) - F_mf) / F_pk

    mu0 = mf.peak_mu(Fz)
    status, message = 0, "converged"
    at_bound: list = []
    sol = optimize.least_squares(resid, [mu0], bounds=([mu_rng.lo], [mu_rng.hi]), x_scale=[mu0], xtol=1e-12,
                                 ftol=1e-12)
    x = sol.x
    if not sol.success:
        status, message = -1, f"the fit of μ did not converge: {sol.message}"
    if law == "stribeck" and status == 0:
        keys = ("mu_c", "mu_s", "v_s", "delta")
        lo = [RANGES[f"tire.mu.{k}"].lo for k in keys]
        hi = [RANGES[f"tire.mu.{k}"].hi for k in keys]
        # μ_c, μ_s within [1/4, 5/2]·μ_y: without a bound μ_s runs to the range's end (10), since
        # with g = μ the stiffness at α = 0 does not see it
        lo[0] = lo[1] = max(lo[0], 0.25 * mu0)
        hi[0] = hi[1] = min(hi[0], 2.5 * mu0)
        start = np.clip([0.9 * x[0], 1.1 * x[0], max(vx * a_pk, 1e-2), 2.0], lo, hi)
        s2 = optimize.least_squares(resid, start, bounds=(lo, hi), x_scale=np.abs(start), xtol=1e-10, ftol=1e-10)
        x = s2.x
        if not s2.success:
            status, message = -1, f"the Stribeck fit did not converge: {s2.message}"
        at_bound = [k for k, v, a, b in zip(keys, x, lo, hi, strict=True)
                    if np.isclose(v, a, rtol=1e-6) or np.isclose(v, b, rtol=1e-6)]
    fitted = model_of(x)
    F_model = per_tire_force(fitted, vx, alpha)
    err = (F_model - F_mf) / F_pk
    rms = 100.0 * float(np.sqrt(np.mean(err ** 2)))
    peak = 100.0 * float((F_model[-1] - F_pk) / F_pk)
    if status == 0:
        message = (f"fitted {law} friction over 0 < |α| ≤ {math.degrees(a_pk):.3g}°: RMS error {rms:.3g} %, "
                   f"peak-force error {peak:+.3g} % of the Magic Formula peak {F_pk:.6g} N")
        if law == "stribeck" and at_bound:
            message += "; at a bound of the fit: " + ", ".join(at_bound)
    return FrictionFit(fitted.mu, alpha, F_mf, F_model, a_pk, rms, peak, status=status, message=message)


def import_tir(path, load: float, *, tire=None, carcass: str = "flexible", law: str = "constant",
               vx: float = 20.0, key: str = "tir", load_key: str = "load") -> TirImport:
    """Read a ``.tir`` file and build the model tire that reproduces it at one load.

    Parameters
    ----------
    path : str or Path
        The property file.
    load : float
        Per-tire vertical load F_z [N].
    tire : TireParams, optional
        The rest of the tire (pressure, ...); default: uniform pressure.
    carcass : {"flexible", "rigid"}
        Flexible (default): σ0, L, φ reproduce K, σ_α and 2a. Rigid: L = 2a and σ0 reproduce K;
        the model's relaxation length is then ρL (reported, not the file's).
    law : {"constant", "stribeck"}
        The friction law fitted (:func:`fit_friction`).
    vx : float
        Speed [m/s] for the Stribeck law.
    key, load_key : str
        Names used in error messages (config key paths or CLI arguments).

    Raises
    ------
    ConfigError
        For the file (:func:`singletrack.tire.tir.read_tir`), a load that is not > 0, or a map
        that cannot be made (:func:`singletrack.calibration.physical.from_physical`).
    """

    Fz = check_key(load, "tire.Fz", load_key)
    mf = read_tir(path, key)
    # the Magic Formula is fitted around FNOMIN: a load far from it (kN typed as N) breaks the fit
    # itself, which would otherwise be blamed on a coefficient
    f0 = mf.nominal_load
    if not (0.1 <= Fz / f0 <= 10.0):
        kn = f" This looks like kN: {Fz:g} kN = {1000.0 * Fz:g} N." if 0.1 <= 1000.0 * Fz / f0 <= 10.0 else ""
        raise ConfigError(load_key, Fz, f"a per-tire load in N within 0.1–10 × the file's FNOMIN = {f0:g} N",
                          f"{Fz:g} N is {Fz / f0:.3g} × FNOMIN of {path}; the file's fit holds near it.{kn}")
    try:
        K, mu_y = mf.stiffness(Fz), mf.peak_mu(Fz)
        sigma, L = mf.relaxation_length(Fz), mf.contact_length(Fz)
    except (ZeroDivisionError, ValueError, OverflowError) as e:
        if isinstance(e, ConfigError):
            raise
        raise ConfigError(key, str(path), f"a file whose coefficients give finite values at F_z = {Fz:g} N",
                          f"Evaluating them failed ({e}): check PKY2, PTY2, UNLOADED_RADIUS, "
                          "VERTICAL_STIFFNESS and LATERAL_STIFFNESS.") from None
    if not mf._c("PCY1") * mf._c("LCY", 1.0) > 0:
        raise ConfigError(f"{key} PCY1", mf._c("PCY1"), "a shape factor C_y = PCY1·LCY > 0", f"In {path}.")
    for name, v, rng in (("cornering stiffness -K_ya", K, "tire.cornering_stiffness"),
                         ("peak friction mu_y", mu_y, "tire.mu"),
                         ("relaxation length sigma_a", sigma, "tire.relaxation_length"),
                         ("contact length 2a", L, "tire.L")):
        if not (math.isfinite(v) and v in RANGES[rng]):
            raise ConfigError(key, str(path), f"a file whose {name} at F_z = {Fz:g} N is {RANGES[rng].text()}",
                              f"It gives {v:.6g}.")
    base = TireParams() if tire is None else tire
    base = replace(base, Fz=Fz, carcass=carcass, g=None, mu=base.mu if tire is not None else base.mu)
    mapped = from_physical(base, cornering_stiffness=K, relaxation_length=sigma if carcass == "flexible" else None,
                           contact_length=L, peak_mu=mu_y, per="tire",
                           path=key.rsplit(".", 1)[0] if "." in key else "tire",
                           contact_key="the contact length 2a")
    fit = fit_friction(mf, mapped, Fz, law=law, vx=vx)
    final = replace(mapped, mu=fit.law, g=None)
    return TirImport(mf.format, Fz, K, mu_y, sigma, L, final, fit, model_relaxation_length(final), mf, vx)
