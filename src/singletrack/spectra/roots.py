r"""Spectrum of the full linearized ODE-PDE, verdicts, delay margin and the chart kernel.

Two independent routes (``docs/spectrum.md``):

1. **Discretized** (:func:`chebyshev_matrix`): Chebyshev collocation of each tire PDE
   (``Eq:PDEz``/``Eq:PDEzFlex`` linearized by :mod:`singletrack.linearization`) on the
   Gauss–Lobatto nodes without ξ = 0 (boundary condition :math:`z(0) = 0`), Clenshaw–Curtis
   weights for :math:`\int\bar p z` and :math:`\int\bar p'z`, :math:`z(1)` from the last node;
   the input delay of ``eq:controlLwX`` is a Chebyshev *delay line*
   :math:`w_t + w_\theta/\delta_U = 0`, :math:`w(0, t) = X(t)`, delayed state :math:`w(1, t)`.
   The eigenvalues of the matrix are computed at two resolutions and only those that agree
   are kept; the result says how many were dropped.
2. **Exact** (:mod:`singletrack.spectra.characteristic`): the entire characteristic function
   :math:`\chi(s) = D_1D_2\Delta(s)`; the kept eigenvalues are polished by Newton on χ, and the
   rightmost one is certified by the argument principle (no root of χ to its right).

:func:`spectrum` returns a :class:`SpectrumResult` with a verdict ``stable`` / ``unstable`` /
``marginal`` / ``unresolved``; :func:`delay_margin` finds the smallest destabilizing input
delay from the crossing frequencies of :math:`\chi(i\omega; e^{-i\omega\delta})`;
:func:`chart_cell` / :func:`chart_cells` are the fast sweep kernels of the stability chart
(``figureForcePostdocrg``).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_delay, check_gain
from ..errors import ConfigError, SingletrackError
from ..linearization import LinearizedSystem, linearize, linearize_axle
from ..model import AxleModel, SingleTrack
from ..params import Params, paper
from ..params import Params as _P
from ..protocol import ATTR_VERSION, GriddedResult, json_attr, read_json_attr
from ..steady import Equilibrium
from ..tire.friction import Constant, Stribeck
from ..tire.pressure import Uniform
from ..version import __version__
from .argument import count_roots_right
from .characteristic import characteristic_entire, polish_roots
from .chebyshev import cheb_grid
from .collocation import (
    _OMEGA_EST,
    _auto_n,
    collocation_matrix,
    delay_intervals,
    discrete_eigenvalues,
    uniform_rows,
)
from .dynamic import dynamic_loop
from .kernels import nb_chart_core, nb_count_right, nb_rightmost
from .observed import observed_loop
from .variants import lumped_loop, tire_variant
from .verdicts import verdict_of

__all__ = ["SpectrumResult", "spectrum", "chart_cell", "chart_cells"]

_N_MIN, _N_MAX = 8, 128
_M_MIN, _M_MAX = 8, 96


def _match(ev1, ev2, rtol):
    """For each ev1, the distance to the nearest ev2 (relative to max(1, |λ|))."""
    if ev2.size == 0:
        return np.full(ev1.shape, np.inf)
    d = np.abs(ev1[:, None] - ev2[None, :]).min(axis=1)
    return d / np.maximum(1.0, np.abs(ev1))


# ------------------------------------------------------------------------------------------
# results
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SpectrumResult(GriddedResult):
    """Rightmost eigenvalues of the full linearized ODE-PDE and the stability verdict.

    Attributes
    ----------
    eigenvalues : ndarray complex
        Converged eigenvalues [1/s], rightmost first (conjugate pairs: Im ≥ 0 first).
        Polished by Newton on χ where ``polished`` is True.
    discrete : ndarray complex
        The same eigenvalues as route 1 gave them (resolution ``resolution["n"]``).
    polished : ndarray bool
    verdict : str
        ``stable``, ``unstable``, ``marginal`` (:math:`|\\max\\operatorname{Re}\\lambda| \\le` ``tolerance``)
        or ``unresolved``.
    method : str
        ``chebyshev`` or ``chebyshev+newton`` (route 1 polished by route 2).
    status : int
        0 ok, 1 resolved with a note, < 0 unresolved.
    dropped : int
        Route-1 eigenvalues that did not converge between the two resolutions and lay in the
        reported range (right of the last reported eigenvalue).
    max_real, max_imag : float
        The rightmost eigenvalue (NaN when unresolved).
    certified : bool
        The argument principle confirmed that χ has no root right of the rightmost eigenvalue.
    reduced_eigenvalues : ndarray complex
        Eigenvalues of the reduced (τ_z → 0) closed or open loop, ``eq:A1tilde``/``eq:A1TildeStar``.
    """

    eigenvalues: np.ndarray
    discrete: np.ndarray
    polished: np.ndarray
    verdict: str
    method: str
    dropped: int
    max_real: float
    max_imag: float
    tolerance: float
    certified: bool
    resolution: dict
    reduced_eigenvalues: np.ndarray
    gain: np.ndarray | None
    delay: float
    vx: float
    elapsed: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def stable(self) -> bool:
        """True only for the verdict ``stable``."""
        return self.verdict == "stable"

    def _payload(self) -> dict:
        # eigenvalues as [re, im] pairs, also where numpy returned a real array
        red = np.asarray(sorted(self.reduced_eigenvalues, key=lambda e: (-e.real, -e.imag)), dtype=complex)
        return {
            "eigenvalues": np.asarray(self.eigenvalues, dtype=complex),
            "eigenvalues_discrete": np.asarray(self.discrete, dtype=complex),
            "polished": self.polished,
            "stable": self.stable,
            "verdict": self.verdict,
            "method": self.method,
            "status": self.status,
            "message": self.message,
            "dropped": self.dropped,
            "max_real": self.max_real,
            "max_imag": self.max_imag,
            "tolerance": self.tolerance,
            "certified": self.certified,
            "resolution": dict(self.resolution),
            "reduced_eigenvalues": red,
            "reduced_stable": bool(np.all(red.real < 0)),
            "gain": self.gain,
            "delay": self.delay,
            "vx": self.vx,
            "elapsed_s": self.elapsed,
            "version": __version__,
            **{k: v for k, v in self.extra.items()},
        }

    def to_xarray(self):
        """Eigenvalues over ``mode`` (real and imaginary parts), the reduced ones over ``reduced_mode``.

        Attributes: the verdict and its numbers, the resolution (``n``, ``n_check``, ``m``, and
        all of it as JSON in ``resolution``), ``gain`` (JSON, "null": open loop), ``delay``, ``vx``,
        ``elapsed``, ``extra`` (JSON) and ``singletrack_version``.
        """
        import xarray as xr

        k = np.arange(self.eigenvalues.size)
        return xr.Dataset(
            {
                "eigenvalue_real": ("mode", self.eigenvalues.real, {"units": "1/s"}),
                "eigenvalue_imag": ("mode", self.eigenvalues.imag, {"units": "1/s"}),
                "discrete_real": ("mode", self.discrete.real, {"units": "1/s"}),
                "discrete_imag": ("mode", self.discrete.imag, {"units": "1/s"}),
                "polished": ("mode", self.polished.astype(np.int8)),
                "reduced_real": ("reduced_mode", self.reduced_eigenvalues.real, {"units": "1/s"}),
                "reduced_imag": ("reduced_mode", self.reduced_eigenvalues.imag, {"units": "1/s"}),
            },
            coords={"mode": k, "reduced_mode": np.arange(self.reduced_eigenvalues.size)},
            attrs={"verdict": self.verdict, "method": self.method, "status": self.status,
                   "message": self.message, "dropped": self.dropped, "max_real": self.max_real,
                   "max_imag": self.max_imag, "tolerance": self.tolerance, "certified": int(self.certified),
                   "n": self.resolution.get("n", 0), "n_check": self.resolution.get("n_check", 0),
                   "m": self.resolution.get("m", 0), "resolution": json_attr(self.resolution),
                   "delay": self.delay, "vx": self.vx, "gain": json_attr(self.gain), "elapsed": self.elapsed,
                   "extra": json_attr(self.extra), ATTR_VERSION: __version__},
        )

    @classmethod
    def from_xarray(cls, ds) -> "SpectrumResult":
        """The inverse of :meth:`to_xarray`."""
        a = ds.attrs

        def cx(name):
            return np.asarray(ds[f"{name}_real"].values) + 1j * np.asarray(ds[f"{name}_imag"].values)

        gain = read_json_attr(a["gain"])
        return cls(eigenvalues=cx("eigenvalue"), discrete=cx("discrete"),
                   polished=np.asarray(ds["polished"].values).astype(bool), verdict=str(a["verdict"]),
                   method=str(a["method"]), dropped=int(a["dropped"]), max_real=float(a["max_real"]),
                   max_imag=float(a["max_imag"]), tolerance=float(a["tolerance"]), certified=bool(a["certified"]),
                   resolution=read_json_attr(a["resolution"]), reduced_eigenvalues=cx("reduced"),
                   gain=None if gain is None else np.asarray(gain, dtype=float), delay=float(a["delay"]),
                   vx=float(a["vx"]), elapsed=float(a["elapsed"]), extra=read_json_attr(a["extra"]),
                   status=int(a["status"]), message=str(a["message"]))


def _as_linearized(model, equilibrium, gain, delay) -> LinearizedSystem:
    if isinstance(model, LinearizedSystem):
        if gain is not None or delay:
            return model.with_gain(gain if gain is not None else model.gain,
                                   delay if delay else model.delay)
        return model
    if isinstance(model, Params):
        model = SingleTrack(model)
    if not isinstance(model, SingleTrack):
        raise ConfigError("model", type(model).__name__, "a SingleTrack, Params or LinearizedSystem")
    return linearize(model, equilibrium, gain=gain, delay=delay)


def _omega_scale(lin: LinearizedSystem, ev) -> float:
    red = np.linalg.eigvals(lin.reduced_matrix())
    sc = max([1.0, *np.abs(red)] + [abs(e) for e in ev[:4]])
    return float(sc)


def spectrum(model, equilibrium: Equilibrium | None = None, *, gain=None, delay: float = 0.0, count: int = 6,
             n: int | None = None, m: int | None = None, tol: float = 1e-6, rtol: float = 1e-7,
             polish: bool = True, certify: bool = True, throw: bool = True, observer=None,
             tire="exact", controller=None) -> SpectrumResult:
    """Rightmost eigenvalues of the full linearized ODE-PDE (routes 1 and 2, module docstring).

    Parameters
    ----------
    model : SingleTrack, Params or LinearizedSystem
    equilibrium : Equilibrium, optional
        Default: the zero equilibrium (U* = 0).
    gain : array_like (2, 2), optional
        Feedback gain F of ``eq:controlLwX`` (row-major). None: open loop.
    delay : float
        Input delay δ_U ≥ 0 [s].
    count : int
        How many eigenvalues to report (≥ 1).
    n, m : int, optional
        Chebyshev intervals per tire and of the delay line (default: from v_x/L and δ_U). The
        check resolution is n + max(8, n/2) (m likewise).
    tol : float
        Marginal band: ``marginal`` when |max Re λ| ≤ tol [1/s].
    rtol : float
        Two resolutions agree when |λ_n − λ_check| ≤ rtol·max(1, |λ|).
    polish, certify : bool
        Newton-polish on χ (route 2) and argument-principle certificate.
    throw : bool
        Raise :class:`SingletrackError` for bad input (always) and, if True, also when the
        spectrum stays unresolved; if False, return ``verdict="unresolved"`` instead.
    observer : ObserverDesign, optional
        Feed back the observer's estimate instead of X, :math:`U = U^* + F\\hat x(t-\\delta_U)`
        (:mod:`singletrack.spectra.observed`): both routes then include the observer states, and
        ``reduced_eigenvalues`` is the separation-principle prediction. Needs a gain.
    tire : str
        The tire dynamics (`singletrack.spectra.variants.TIRE_VARIANTS`): ``exact`` (default, the
        distributed tire), or a lumped one, ``relaxation`` or ``steady``, whose loop is a delay
        equation of finite order (`singletrack.spectra.variants.LumpedLoop`; ``extra`` names it).
    controller : control.StateSpace or LTIController, optional
        Any LTI output-feedback controller :math:`\\delta U = K(s)\\,\\delta y` with the input delay
        ``delay`` (`singletrack.spectra.dynamic`): both routes then include its states, and
        ``reduced_eigenvalues`` is its loop on the reduced model. Not with ``gain`` or ``observer``.
    """
    t0 = time.perf_counter()
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise ConfigError("count", count, "an integer ≥ 1 (how many eigenvalues to report)")
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise ConfigError("tol", tol, "a finite number > 0 [1/s]")
    for name, v in (("n", n), ("m", m)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 4 <= v <= _N_MAX):
            raise ConfigError(name, v, f"an integer in [4, {_N_MAX}] (Chebyshev intervals)")
    lin = _as_linearized(model, equilibrium, check_gain(gain), check_delay(delay))
    ol = None
    if controller is not None:
        if gain is not None or observer is not None or tire_variant(tire).lumped:
            raise ConfigError("controller", "a dynamic controller with " + ("a gain" if gain is not None else
                              "an observer" if observer is not None else f"tire = {tire!r}"),
                              "a dynamic controller alone: it replaces the gain and the observer, on the exact tire")
        ol = dynamic_loop(lin, controller, lin.delay)
    if observer is not None:

        ol = observed_loop(lin, observer)
    if tire_variant(tire).lumped:
        if observer is not None:
            raise ConfigError("tire", tire, "'exact' with an observer (the observer-based loop has the exact tire)")
        ol = lumped_loop(lin, tire)
    delayed, dly = (lin.delayed, lin.delay) if ol is None else (ol.delayed, ol.delay)
    disc = (lambda n_, m_: discrete_eigenvalues(lin, n_, m_)) if ol is None else ol.discrete_eigenvalues
    red_eigs = np.linalg.eigvals(lin.reduced_matrix()) if ol is None else ol.reduced_eigenvalues()
    extra = {} if ol is None else ol.describe()
    n1 = int(n) if n is not None else _auto_n(lin)
    m1 = (int(m) if m is not None else delay_intervals(dly)) if delayed else 0
    notes = []
    status = 0
    for _attempt in range(4):
        n2 = n1 + max(8, n1 // 2)
        m2 = m1 + max(8, m1 // 2) if delayed else 0
        with np.errstate(all="ignore"):
            ev1 = disc(n1, m1 or None)
            ev2 = disc(n2, m2 or None)
        rel = _match(ev1, ev2, rtol)
        conv = rel <= rtol
        if not np.any(conv):
            right_unconv = True
        else:
            right_unconv = bool(np.any(~conv & (ev1.real > ev1[conv][0].real)))
        if not right_unconv or n is not None or n1 >= _N_MAX:
            break
        n1 = min(_N_MAX, int(1.5 * n2))
        m1 = min(_M_MAX, int(1.5 * m2)) if delayed else 0
    if not np.any(conv):
        res = dict(n=n1, n_check=n2, m=m1, m_check=m2)
        msg = (f"no eigenvalue converged between n = {n1} and n = {n2} Chebyshev intervals; "
               "try a larger `n`")
        if throw:
            raise SingletrackError(msg)
        return SpectrumResult(np.array([], complex), np.array([], complex), np.array([], bool), "unresolved",
                              "chebyshev", int(ev1.size), math.nan, math.nan, tol, False, res,
                              red_eigs, lin.gain, dly, lin.model.vx,
                              time.perf_counter() - t0, extra, status=-1, message=msg)
    kept = ev1[conv]
    # one representative per conjugate pair (Im ≥ 0 first), rightmost first
    kept = kept[np.lexsort((-kept.imag, -kept.real))]
    report = kept[:count]
    last_re = report[-1].real
    dropped = int(np.sum(~conv & (ev1.real >= last_re)))
    if right_unconv:
        status = 1
        notes.append(f"{int(np.sum(~conv & (ev1.real > kept[0].real)))} unconverged route-1 eigenvalue(s) lie "
                     f"right of the rightmost converged one at n = {n1}")
    discrete = report.copy()
    polished = np.zeros(report.shape, dtype=bool)
    method = "chebyshev"
    scale = _omega_scale(lin, report) if ol is None else ol.scale(report)
    if polish:

        with np.errstate(all="ignore"):
            roots, ok = polish_roots(lin, report, scale=1.0, max_move=max(1e3 * rtol, 1e-4),
                                     f=None if ol is None else ol.chi)
        combined = np.where(ok, roots, report)
        method = "chebyshev+newton"
        if not np.all(ok):
            notes.append(f"{int(np.sum(~ok))} eigenvalue(s) could not be polished on χ (kept as route 1 gave them)")
        order = np.lexsort((-combined.imag, -combined.real))
        report, discrete, polished = combined[order], discrete[order], ok[order]
    certified = False
    if certify and polish:

        top = report[0]
        eta = max(tol, 1e-6 * max(1.0, abs(top)))
        f = (lambda s: characteristic_entire(lin, s)) if ol is None else ol.certificate_function(  # noqa: E731
            top.real + eta, scale)
        cap = 2.0 * math.pi * min(ax.c for ax in lin.axles) / 16.0
        if delayed:
            cap = min(cap, 2.0 * math.pi / dly / 16.0)
        cnt, note = count_roots_right(f, top.real + eta, omega_scale=scale, step_cap=cap)
        if math.isnan(cnt):
            notes.append(f"argument-principle certificate failed: {note}")
            status = max(status, 1)
        elif cnt > 0:
            status = -2
            notes.append(f"the argument principle finds {int(cnt)} root(s) of χ right of Re s = {top.real + eta:.6g} "
                         "that route 1 missed; increase `n`")
        else:
            certified = True
    max_real = float(report[0].real)
    max_imag = float(abs(report[0].imag))
    verdict = verdict_of(max_real, tol) if status >= 0 else "unresolved"
    if status < 0 and throw:
        raise SingletrackError("spectrum unresolved: " + "; ".join(notes))
    res = dict(n=n1, n_check=n2, m=m1, m_check=m2)
    msg = "; ".join(notes) if notes else "converged"
    return SpectrumResult(
        eigenvalues=report, discrete=discrete, polished=polished, verdict=verdict, method=method, status=status,
        message=msg, dropped=dropped, max_real=max_real, max_imag=max_imag, tolerance=tol, certified=certified,
        resolution=res, reduced_eigenvalues=red_eigs, gain=lin.gain,
        delay=dly, vx=lin.model.vx, elapsed=time.perf_counter() - t0, extra=extra)


# ------------------------------------------------------------------------------------------
# delay margin
# ------------------------------------------------------------------------------------------


# ------------------------------------------------------------------------------------------
# chart kernel
# ------------------------------------------------------------------------------------------

_CHART_NSEED = 8
_CHART_MAXEVAL = 200000


def _chart_n(cmin: float) -> int:
    return int(np.clip(math.ceil(8 + 0.5 * _OMEGA_EST / cmin), 8, 96))


def _chart_m(delay: float) -> int:
    return int(np.clip(math.ceil(8 + _OMEGA_EST * delay), 8, 64)) if delay > 0 else 0


def _cell_result(tol, max_real, max_imag, verdict, red_eigs, tau_z, status, message, extra=None):
    red_max = float(max(e.real for e in red_eigs))
    tX = math.inf if red_max == 0 or not math.isfinite(red_max) else 1.0 / abs(red_max)
    out = {
        "max_real": float(max_real),
        "max_imag": float(max_imag),
        "verdict": verdict,
        "reduced_verdict": verdict_of(red_max, tol),
        "reduced_max_real": red_max,
        "ratio_tau_z_tau_X": float(tau_z / tX) if math.isfinite(tX) else 0.0,
        "status": int(status),
        "message": message,
    }
    if extra:
        out.update(extra)
    return out


def chart_cell(params: Params, *, gain=None, delay: float = 0.0, n: int | None = None, tol: float = 1e-6) -> dict:
    r"""One stability-chart cell: the rightmost eigenvalue of the full model at U* = 0.

    A pure function of ``params`` and the controller arguments. The equilibrium is the exact
    zero equilibrium (α* = 0, z* = 0). For uniform pressure on both axles a compiled path runs
    (``docs/spectrum.md``, "Chart kernel"):

    1. Newton on the exact χ from the reduced eigenvalues;
    2. argument-principle sweeps along vertical lines (with a rigorous tail bound): while roots
       lie right of the line through the best root, Newton from the sweep's phase-rate minima
       finds them;
    3. the answer is *certified*: χ has no root right of Re λ + η, η = 10⁻⁶ max(1, |λ|).

    If that fails, route-1 seeds from a Chebyshev matrix (at least ``n`` intervals per tire,
    more at low speed, ×1.6 on failure up to 96) are polished and certified instead. Other
    pressures go through :func:`spectrum` (slower).

    Parameters
    ----------
    params : Params
    gain : array_like (2, 2), optional
        Feedback gain (row-major); None: open loop.
    delay : float
        Input delay [s].
    n : int, optional
        Minimum Chebyshev intervals per tire of the fallback seeds (the result is certified,
        so ``n`` changes the cost, not the answer).
    tol : float
        Marginal band [1/s].

    Returns
    -------
    dict
        ``max_real``, ``max_imag`` [1/s] (rightmost eigenvalue, Im ≥ 0), ``verdict`` (str),
        ``reduced_verdict`` (str, the reduced model ``eq:A1tilde`` with the gain, delay
        ignored), ``reduced_max_real``, ``ratio_tau_z_tau_X``, ``status`` (0 certified,
        1 resolved but the certificate was inconclusive, < 0 unresolved), ``message`` and ``n``
        (0: no matrix was needed). Never raises for numerical trouble; bad arguments raise
        :class:`ConfigError`.
    """
    if not isinstance(params, Params):
        raise ConfigError("params", type(params).__name__, "a singletrack.Params")
    F = check_gain(gain, chi=params.vehicle.chi)
    d = check_delay(delay)
    if not (_is_uniform(params.front) and _is_uniform(params.rear)):
        return _chart_cell_general(SingleTrack(params), F, d, n, tol)
    try:
        return _chart_cell_fast(params, F, d, n, tol)
    except (FloatingPointError, np.linalg.LinAlgError, ValueError, ZeroDivisionError, OverflowError) as e:
        return _cell_result(tol, math.nan, math.nan, "unresolved", np.array([math.nan]), params.tau_z, -3,
                            f"numerical failure: {type(e).__name__}: {e}")


def _is_uniform(tire) -> bool:

    return isinstance(tire.pressure, Uniform)


def _cacheable(tire) -> bool:
    """Tires whose equality is their physics (no user callables compared by label only)."""

    return all(law is None or type(law) in (Constant, Stribeck) for law in (tire.mu, tire.g))


def _axle_row_uncached(tire, vx: float) -> tuple:

    a = linearize_axle(AxleModel(tire, vx), 0.0, stiffness=False)
    return (a.c, a.a, a.gP, a.g1, a.galpha, a.FP, a.F1, a.Falpha)


_axle_row_cached = functools.lru_cache(maxsize=8192)(_axle_row_uncached)


def _axle_row(tire, vx: float) -> tuple:
    """Chart coefficients [c, a, gP, g1, g_α, F_P, F_1, F_α] of one axle at α* = 0 (memoized)."""
    if _cacheable(tire):
        return _axle_row_cached(tire, float(vx))
    return _axle_row_uncached(tire, vx)


@functools.lru_cache(maxsize=4096)
def _vehicle_matrices(vehicle) -> tuple:

    m = SingleTrack(_P(vehicle=vehicle))
    return m.A1, m.G1, m.A2, m.G2


def _chart_cell_general(model, F, d, n, tol):
    try:
        sp = spectrum(model, gain=F, delay=d, count=2, n=n, tol=tol, throw=False)
    except SingletrackError as e:
        return _cell_result(tol, math.nan, math.nan, "unresolved", np.array([math.nan]), model.tau_z, -3, str(e))
    except (FloatingPointError, np.linalg.LinAlgError, ValueError, ZeroDivisionError, OverflowError) as e:
        return _cell_result(tol, math.nan, math.nan, "unresolved", np.array([math.nan]), model.tau_z, -3,
                            f"numerical failure: {type(e).__name__}: {e}")
    status = 0 if (sp.status == 0 and sp.certified) else (sp.status if sp.status < 0 else 1)
    return _cell_result(tol, sp.max_real, sp.max_imag, sp.verdict, sp.reduced_eigenvalues, model.tau_z, status,
                        sp.message, {"n": sp.resolution["n"]})


_ZERO2 = np.zeros((2, 2))


def _chart_cell_fast(params, F, d, n, tol):

    vx = params.vehicle.vx
    co = np.array([_axle_row(params.front, vx), _axle_row(params.rear, vx)])
    A1, G1, A2, G2 = _vehicle_matrices(params.vehicle)
    tau_z = params.tau_z
    closed = F is not None
    mr, mi, status, _C1, _C2, e1, e2 = nb_chart_core(co, A1, G1, A2, G2, F if closed else _ZERO2, closed, d)
    red = np.array([e1, e2])
    if status == 0:
        return _cell_result(tol, mr, mi, verdict_of(mr, tol), red, tau_z, 0, "certified", {"n": 0})
    # fallback: route-1 seeds from a Chebyshev matrix
    delayed = closed and d > 0 and bool(np.any(F != 0))
    if not closed:
        Kx, Kd = A2, _ZERO2
    elif delayed:
        Kx, Kd = A2, G2 @ F
    else:
        Kx, Kd = A2 + G2 @ F, _ZERO2
    dd = d if delayed else 0.0
    cmin = float(min(co[:, 0]))
    nn = max(int(n) if n is not None else 0, _chart_n(cmin))
    mm = _chart_m(dd)
    hcap = 2.0 * math.pi * cmin / 16.0
    if dd > 0:
        hcap = min(hcap, 2.0 * math.pi / dd / 16.0)
    tries = 0
    for _attempt in range(4):
        w = cheb_grid(nn).weights[1:]
        M = collocation_matrix([uniform_rows(co[0], w), uniform_rows(co[1], w)], A1, G1, Kx, Kd, dd, nn, mm)
        ev = np.linalg.eigvals(M)
        mr, mi, status, _nev = nb_rightmost(ev.astype(complex), _CHART_NSEED, co, A1, G1, Kx, Kd, dd, hcap,
                                            _CHART_MAXEVAL)
        tries += 1
        if status == 0 or nn >= 96:
            break
        nn = min(96, int(1.6 * nn))
        mm = min(64, int(1.6 * mm)) if mm else 0
    if status == 0:
        return _cell_result(tol, mr, mi, verdict_of(mr, tol), red, tau_z, 0, "certified (Chebyshev seeds)",
                            {"n": nn})
    if status == 1:
        return _cell_result(tol, mr, mi, verdict_of(mr, tol), red, tau_z, 1,
                            "rightmost root polished on χ; argument-principle certificate inconclusive", {"n": nn})
    why = ("the argument principle finds roots right of the best polished one" if status == 2
           else "no Chebyshev seed converged under Newton on χ")
    return _cell_result(tol, mr if math.isfinite(mr) else math.nan, mi if math.isfinite(mi) else math.nan,
                        "unresolved", red, tau_z, -status, f"unresolved at n = {nn}: {why}", {"n": nn})


def chart_cells(params_list, *, gain=None, delay: float = 0.0, n: int | None = None, tol: float = 1e-6) -> list:
    """:func:`chart_cell` over a sequence of Params (one dict per cell, same order)."""
    return [chart_cell(p, gain=gain, delay=delay, n=n, tol=tol) for p in params_list]


def warmup() -> float:
    """Compile (or load from numba's on-disk cache) every chart-kernel function; returns seconds.

    Call it once per process before timing or mapping :func:`chart_cell` (a fresh checkout
    compiles for ≈ 15 s; later processes load the cache in well under a second).
    """

    t0 = time.perf_counter()
    p = paper()
    chart_cell(p)
    chart_cell(p, gain=[[2.038, -0.458], [0.0, 0.0]], delay=0.02)
    co = np.array([_axle_row(p.front, p.vehicle.vx), _axle_row(p.rear, p.vehicle.vx)])
    A1, G1, A2, _ = _vehicle_matrices(p.vehicle)
    w = cheb_grid(8).weights[1:]
    M = collocation_matrix([uniform_rows(co[0], w), uniform_rows(co[1], w)], A1, G1, A2, _ZERO2, 0.0, 8, 0)
    ev = np.linalg.eigvals(M).astype(complex)
    nb_rightmost(ev, 2, co, A1, G1, A2, _ZERO2, 0.0, 10.0, 1000)
    nb_count_right(0.0, co, A1, G1, A2, _ZERO2, 0.0, 10.0, 1000)
    return time.perf_counter() - t0
