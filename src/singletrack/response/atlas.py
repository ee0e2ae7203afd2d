r"""The atlas of the lumped tire models: where each one leaves the exact frequency response (``docs/tire_models.md``).

For every speed \(v_x\) of a grid, every lumped tire variant of
`singletrack.spectra.variants.TIRE_VARIANTS` (``relaxation``, ``steady``) and every output
(β, r, a_y, F_y1, F_y2 per front steering δ1), the **frequency of failure** is the lowest
ω > 0 at which the variant's response \(H_v(i\omega)\) leaves the exact one
\(H(i\omega)\) (the distributed tire, same loop, same equilibrium) by more than the
tolerances:

$$ e(\omega) = \max\Bigl(\frac{\bigl||H_v|/|H| - 1\bigr|}{\varepsilon_g},\
   \frac{|\arg(H_v/H)|}{\varepsilon_\varphi}\Bigr) \ge 1, \qquad
   \varepsilon_g = 5\,\%, \quad \varepsilon_\varphi = 5°. $$

Every variant has the exact steady gain (\(H_v(0) = H(0) = \tilde C(\alpha^*)\)), so
e(ω) → 0 as ω → 0 and the frequency is well defined. It is found on a logarithmic grid of
``n_omega`` frequencies in [ω_min, ω_max] (the first grid point with e ≥ 1) and refined by
bisection on the exact functions (in log ω, to a relative width of 10⁻⁹), so it is where e
crosses 1 to that precision; ``inf`` where the variant stays within the tolerances up to ω_max.
A crossing and return between two grid points is not seen (the grid's spacing is the
resolution of that statement).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_number
from ..errors import ConfigError
from ..linearization import linearize, zero_equilibrium
from ..model import SingleTrack
from ..params import Params
from ..protocol import ATTR_VERSION, GriddedResult, json_attr, read_json_attr
from ..spectra.variants import TIRE_VARIANTS, relaxation_length, tire_variant
from ..version import __version__
from .frequency import OUTPUTS, evaluate_response

__all__ = ["TireAtlas", "tire_atlas", "atlas_error", "plot_atlas", "GAIN_TOL", "PHASE_TOL_DEG"]

#: the tolerances of the atlas: 5 % in gain, 5° in phase
GAIN_TOL = 0.05
PHASE_TOL_DEG = 5.0

#: failure kinds of the atlas (``kind`` variable)
KINDS = {0: "gain", 1: "phase", -1: "none (within the tolerances up to ω_max)"}


def atlas_error(exact, variant, gain_tol: float = GAIN_TOL, phase_tol_deg: float = PHASE_TOL_DEG):
    r"""(e, kind) of the module docstring: e ≥ 1 where the variant fails; kind 0 gain, 1 phase.

    Non-finite values (a pole of a loop on the imaginary axis) count as failures (e = inf).
    """
    with np.errstate(all="ignore"):
        ratio = np.asarray(variant) / np.asarray(exact)
        eg = np.abs(np.abs(ratio) - 1.0) / gain_tol
        ep = np.abs(np.degrees(np.angle(ratio))) / phase_tol_deg
    e = np.maximum(eg, ep)
    e = np.where(np.isfinite(e), e, np.inf)
    return e, np.where(ep > eg, 1, 0)


@dataclass(frozen=True)
class TireAtlas(GriddedResult):
    """The frequency of failure of each lumped tire model over the speed (module docstring).

    Attributes
    ----------
    vx : ndarray (n,)
        Speeds [m/s].
    variants : tuple of str
        The lumped variants compared with the exact tire.
    outputs : tuple of str
        Outputs (`singletrack.response.frequency.OUTPUTS`), per front steering δ1.
    omega_fail : ndarray (variants, outputs, n)
        The frequency of failure ω [rad/s]; inf where none up to ``omega_max``, NaN where the
        operating point failed at that speed.
    kind : ndarray (variants, outputs, n) of int
        What fails first: 0 gain, 1 phase, -1 nothing (`KINDS`).
    relaxation_length : ndarray (2, n)
        σ = −v_x H′(0)/H(0) of the front and rear axle [m].
    omega_min, omega_max : float
        The band searched [rad/s].
    gain_tol, phase_tol_deg : float
        The tolerances (fraction, degrees).
    loop : str
        What the loop is at every speed ("open loop", or the gain's source and delay).
    """

    vx: np.ndarray
    variants: tuple
    outputs: tuple
    omega_fail: np.ndarray
    kind: np.ndarray
    relaxation_length: np.ndarray
    omega_min: float
    omega_max: float
    gain_tol: float = GAIN_TOL
    phase_tol_deg: float = PHASE_TOL_DEG
    loop: str = "open loop"
    notes: tuple = field(default=(), repr=False)

    @property
    def f_fail(self) -> np.ndarray:
        """The frequency of failure f = ω/2π [Hz]."""
        return self.omega_fail / (2.0 * math.pi)

    def fail(self, variant: str, output: str) -> np.ndarray:
        """ω of failure [rad/s] over ``vx`` of one variant and output."""
        if variant not in self.variants:
            raise ConfigError("variant", variant, "one of " + ", ".join(repr(v) for v in self.variants))
        if output not in self.outputs:
            raise ConfigError("output", output, "one of " + ", ".join(repr(o) for o in self.outputs))
        return self.omega_fail[self.variants.index(variant), self.outputs.index(output)]

    def to_xarray(self):
        """An `xarray.Dataset`: ``omega_fail``, ``f_fail``, ``kind`` over (``variant``, ``output``, ``vx``),
        ``relaxation_length`` over (``axle``, ``vx``)."""
        import xarray as xr

        dims = ("variant", "output", "vx")
        return xr.Dataset(
            {"omega_fail": (dims, self.omega_fail, {"units": "rad/s", "long_name": "frequency of failure ω"}),
             "f_fail": (dims, self.f_fail, {"units": "Hz", "long_name": "frequency of failure f = ω/2π"}),
             "kind": (dims, self.kind, {"long_name": "what fails first: 0 gain, 1 phase, -1 nothing"}),
             "relaxation_length": (("axle", "vx"), self.relaxation_length,
                                   {"units": "m", "long_name": "relaxation length σ = −v_x H′(0)/H(0)"})},
            coords={"vx": ("vx", self.vx, {"units": "m/s", "long_name": "longitudinal speed v_x"}),
                    "variant": list(self.variants), "output": list(self.outputs), "axle": ["front", "rear"]},
            attrs={"title": "singletrack tire-model atlas", ATTR_VERSION: __version__, "status": int(self.status),
                   "message": self.message, "omega_min": self.omega_min, "omega_max": self.omega_max,
                   "gain_tol": self.gain_tol, "phase_tol_deg": self.phase_tol_deg, "loop": self.loop,
                   "notes": json_attr(list(self.notes))},
        )

    @classmethod
    def from_xarray(cls, ds) -> "TireAtlas":
        """The inverse of `to_xarray`."""
        a = ds.attrs
        return cls(vx=np.asarray(ds["vx"].values, dtype=float), variants=tuple(str(v) for v in ds["variant"].values),
                   outputs=tuple(str(o) for o in ds["output"].values),
                   omega_fail=np.asarray(ds["omega_fail"].values, dtype=float),
                   kind=np.asarray(ds["kind"].values, dtype=int),
                   relaxation_length=np.asarray(ds["relaxation_length"].values, dtype=float),
                   omega_min=float(a["omega_min"]), omega_max=float(a["omega_max"]), gain_tol=float(a["gain_tol"]),
                   phase_tol_deg=float(a["phase_tol_deg"]), loop=str(a["loop"]),
                   notes=tuple(read_json_attr(a["notes"])), status=int(a["status"]), message=str(a["message"]))

    def _payload(self) -> dict:
        """The CLI's JSON: ``vx``, and ``omega_fail`` / ``f_fail`` as ``{variant: {output: list}}`` (inf → null)."""
        def nest(arr):
            return {v: {o: arr[i, j] for j, o in enumerate(self.outputs)} for i, v in enumerate(self.variants)}

        return {"status": self.status, "success": self.success, "message": self.message, "vx": self.vx,
                "variants": list(self.variants), "outputs": list(self.outputs), "omega_fail": nest(self.omega_fail),
                "f_fail": nest(self.f_fail), "kind": nest(self.kind),
                "relaxation_length": {"front": self.relaxation_length[0], "rear": self.relaxation_length[1]},
                "omega_min": self.omega_min, "omega_max": self.omega_max, "gain_tol": self.gain_tol,
                "phase_tol_deg": self.phase_tol_deg, "loop": self.loop, "notes": list(self.notes),
                "units": {"vx": "m/s", "omega_fail": "rad/s", "f_fail": "Hz", "relaxation_length": "m"}}


def _bisect(lin, pending, lo, hi, gain_tol, phase_tol_deg, iterations):
    """Refine the crossings e = 1 in [lo, hi] by bisection in log ω, all at once.

    ``pending`` lists (variant, output) per entry of the arrays ``lo``, ``hi``; one exact and
    one evaluation per variant per step, at every midpoint.
    """
    names = sorted({v for v, _ in pending})
    for _ in range(iterations):
        mid = np.sqrt(lo * hi)
        e = _errors_at(lin, pending, names, mid, gain_tol, phase_tol_deg)[0]
        over = e >= 1.0
        hi = np.where(over, mid, hi)
        lo = np.where(over, lo, mid)
    return hi


def _errors_at(lin, pending, names, omega, gain_tol, phase_tol_deg):
    """(e, kind) of each (variant, output) of ``pending`` at its own frequency ``omega[m]``."""
    s = 1j * omega
    ex = evaluate_response(lin, s)
    va = {v: evaluate_response(lin, s, tire=v) for v in names}
    H = np.array([ex[o][0, i] for i, (_, o) in enumerate(pending)])
    Hv = np.array([va[v][o][0, i] for i, (v, o) in enumerate(pending)])
    return atlas_error(H, Hv, gain_tol, phase_tol_deg)


def tire_atlas(params: Params, vx, *, variants=("relaxation", "steady"), outputs=("beta", "r", "ay", "Fy1", "Fy2"),
               equilibrium=None, loop=None, omega_min: float = 2 * math.pi * 0.01,
               omega_max: float = 2 * math.pi * 100.0, n_omega: int = 400, gain_tol: float = GAIN_TOL,
               phase_tol_deg: float = PHASE_TOL_DEG, loop_text: str = "open loop") -> TireAtlas:
    """The frequency of failure of each lumped tire model over the speeds ``vx`` (module docstring).

    Parameters
    ----------
    params : Params
        The vehicle and tires; each speed is `Params.with_vx`.
    vx : array_like
        Speeds > 0 [m/s].
    variants : sequence of str
        Lumped variants of `singletrack.spectra.variants.TIRE_VARIANTS` (not ``exact``).
    outputs : sequence of str
        Outputs of `singletrack.response.frequency.OUTPUTS`.
    equilibrium : callable, optional
        ``equilibrium(model)`` → the operating point at that speed (default: straight running).
    loop : callable, optional
        ``loop(model, equilibrium)`` → (gain or None, delay δ_U [s]) at that speed (default: open loop).
    omega_min, omega_max : float
        The band searched [rad/s], 0 < ω_min < ω_max.
    n_omega : int
        Logarithmic grid points of the search (≥ 10) before the bisection.
    gain_tol, phase_tol_deg : float
        The tolerances: a fraction in (0, 1) and degrees in (0, 180).
    loop_text : str
        What ``loop`` is, for the result.

    Raises
    ------
    ConfigError
        A bad speed, band, grid, tolerance, variant or output (the message names it).
    """
    v = np.atleast_1d(np.asarray(vx, dtype=float))
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ConfigError("vx", np.asarray(vx).tolist(), "a non-empty list of finite speeds > 0 [m/s]")
    lo = check_number(omega_min, "omega_min", lo=0.0, lo_open=True, unit="rad/s")
    hi = check_number(omega_max, "omega_max", lo=lo, lo_open=True, unit="rad/s")
    if isinstance(n_omega, bool) or not isinstance(n_omega, (int, np.integer)) or n_omega < 10:
        raise ConfigError("n_omega", n_omega, "an integer ≥ 10 (search frequencies per speed)")
    check_number(gain_tol, "gain_tol", lo=0.0, hi=1.0, lo_open=True, hi_open=True)
    check_number(phase_tol_deg, "phase_tol_deg", lo=0.0, hi=180.0, lo_open=True, hi_open=True, unit="deg")
    names = []
    for name in (variants,) if isinstance(variants, str) else variants:
        tv = tire_variant(name) if name in TIRE_VARIANTS else None
        if tv is None or not tv.lumped:
            raise ConfigError("variants", name, "lumped tire variants among " + ", ".join(
                repr(k) for k, x in TIRE_VARIANTS.items() if x.lumped))
        names.append(tv.name)
    if not names:
        raise ConfigError("variants", [], "at least one lumped tire variant")
    outs = (outputs,) if isinstance(outputs, str) else tuple(outputs)
    for o in outs:
        if o not in OUTPUTS:
            raise ConfigError("outputs", o, "any of " + ", ".join(repr(k) for k in OUTPUTS))
    if not outs:
        raise ConfigError("outputs", [], "at least one of " + ", ".join(repr(k) for k in OUTPUTS))

    w = np.geomspace(lo, hi, int(n_omega))
    s = 1j * w
    fail = np.full((len(names), len(outs), v.size), np.nan)
    kind = np.full(fail.shape, -1, dtype=int)
    sigma = np.full((2, v.size), np.nan)
    notes = []
    iters = int(math.ceil(math.log2(math.log(w[1] / w[0]) / 1e-9)))   # bracket → relative width 1e-9
    for j, speed in enumerate(v):
        model = SingleTrack(params.with_vx(float(speed)))
        eq = zero_equilibrium(model) if equilibrium is None else equilibrium(model)
        if not eq.success:
            notes.append(f"v_x = {speed:g} m/s: no operating point ({eq.message})")
            continue
        F, d = (None, 0.0) if loop is None else loop(model, eq)
        lin = linearize(model, eq, gain=F, delay=d)
        sigma[:, j] = [relaxation_length(ax) for ax in lin.axles]
        ex = evaluate_response(lin, s)
        pending, where, a, b = [], [], [], []
        for i, name in enumerate(names):
            va = evaluate_response(lin, s, tire=name)
            for k, o in enumerate(outs):
                e, kd = atlas_error(ex[o][0], va[o][0], gain_tol, phase_tol_deg)
                over = np.flatnonzero(e >= 1.0)
                if over.size == 0:
                    fail[i, k, j] = math.inf
                elif over[0] == 0:
                    fail[i, k, j] = w[0]
                    kind[i, k, j] = kd[0]
                    notes.append(f"v_x = {speed:g} m/s, {name}, {o}: fails already at ω_min = {w[0]:.4g} rad/s")
                else:
                    pending.append((name, o))
                    where.append((i, k))
                    a.append(w[over[0] - 1])
                    b.append(w[over[0]])
        if pending:
            root = _bisect(lin, pending, np.array(a), np.array(b), gain_tol, phase_tol_deg, iters)
            kd = _errors_at(lin, pending, sorted({x for x, _ in pending}), root, gain_tol, phase_tol_deg)[1]
            for m, (i, k) in enumerate(where):
                fail[i, k, j] = root[m]
                kind[i, k, j] = int(kd[m])
    bad = int(np.sum(np.isnan(fail[0, 0])))
    status, msg = (0, "ok") if not bad else (-1, f"no operating point at {bad} of {v.size} speeds (see notes)")
    return TireAtlas(vx=v, variants=tuple(names), outputs=outs, omega_fail=fail, kind=kind, relaxation_length=sigma,
                     omega_min=lo, omega_max=hi, gain_tol=float(gain_tol), phase_tol_deg=float(phase_tol_deg),
                     loop=loop_text, notes=tuple(notes), status=status, message=msg)


#: panel titles of the outputs in the figure
_TITLE = {"beta": "sideslip β", "r": "yaw rate r", "ay": "lateral acceleration a_y",
          "Fy1": "front axle force F_y1", "Fy2": "rear axle force F_y2"}


def _wrap(text: str, width: int = 42) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width))


#: line styles of the variants in the figure
_STYLE = {"relaxation": dict(color="tab:blue", ls="-", marker="o"),
          "steady": dict(color="tab:red", ls="--", marker="s")}


def plot_atlas(atlas: TireAtlas):
    """The atlas figure: the frequency of failure [Hz] against v_x [m/s], one panel per output, one line per variant.

    Speeds where a variant stays within the tolerances up to ω_max are drawn as open markers on
    the upper edge of the band ("no failure below f_max"). Returns the matplotlib figure.
    """
    import matplotlib.pyplot as plt

    n = len(atlas.outputs)
    ncol = min(3, n)
    nrow = int(math.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.4 * ncol, 3.4 * nrow), squeeze=False, sharex=True)
    fmax, fmin = atlas.omega_max / (2 * math.pi), atlas.omega_min / (2 * math.pi)
    handles = {}
    f_all = atlas.f_fail[np.isfinite(atlas.f_fail)]
    low = float(f_all.min()) if f_all.size else fmin
    for k, o in enumerate(atlas.outputs):
        ax = axes[k // ncol][k % ncol]
        for i, name in enumerate(atlas.variants):
            st = dict(_STYLE.get(name, {}))
            f = atlas.f_fail[i, k]
            finite = np.where(np.isfinite(f), f, np.nan)
            (h,) = ax.plot(atlas.vx, finite, ms=3, lw=1.4, **st)
            handles[name] = h
            top = np.isinf(f)
            if np.any(top):
                h2 = ax.plot(atlas.vx[top], np.full(int(top.sum()), fmax), ls="none", marker=st.get("marker", "o"),
                             mfc="none", mec=st.get("color"), ms=4)[0]
                handles[f"{name}: within tolerance up to {fmax:g} Hz"] = h2
        ax.set_yscale("log")
        ax.set_ylim(max(fmin, 0.5 * low), fmax * 1.6)
        ax.set_title(_TITLE.get(o, o), fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        if k % ncol == 0:
            ax.set_ylabel("frequency of failure f [Hz]")
        if k // ncol == nrow - 1 or k + ncol >= n:
            ax.set_xlabel("v_x [m/s]")
            ax.tick_params(labelbottom=True)
    for k in range(n, nrow * ncol):
        axes[k // ncol][k % ncol].set_visible(False)
    labels = [_wrap(f"{name}: {TIRE_VARIANTS[name].description}" if name in TIRE_VARIANTS else name)
              for name in handles]
    if n < nrow * ncol:   # the empty panel holds the legend, away from the data
        spare = axes[-1][-1]
        spare.set_visible(True)
        spare.axis("off")
        spare.legend(list(handles.values()), labels, loc="center", fontsize=9, frameon=False)
    else:
        fig.legend(list(handles.values()), labels, loc="upper center", bbox_to_anchor=(0.5, 0.0), fontsize=9,
                   frameon=False)
    fig.suptitle(f"Where the lumped tires leave the exact response to δ1 (error > {100 * atlas.gain_tol:g} % in gain "
                 f"or > {atlas.phase_tol_deg:g}° in phase)\n{atlas.loop}", fontsize=11)
    fig.tight_layout()
    return fig
