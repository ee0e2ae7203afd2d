r"""The simulation driver: :func:`simulate` → :class:`~singletrack.results.SimulationResult`.

Integrates the ODE-PDE interconnection ``eq:originalSystems`` (vehicle ``eq:rigid`` with slip
angles ``eq:slipAngles``, one bristle PDE per axle ``Eq:PDEz``/``Eq:PDEzFlex``, forces
``eq:Fi``). Responsibilities are split as in STYLE.md:

* the **model** (:class:`~singletrack.model.SingleTrack`) holds the physics;
* the **scheme** (:mod:`singletrack.schemes`) turns each tire PDE into a semi-discrete
  system, validates its step (CFL) and advances the state in compiled code;
* this **driver** owns the time lattice (step chosen from ``dt``/``nxi``/``rtol`` and aligned
  with the input delay and the sampling), the inputs (:mod:`singletrack.control.laws`), the
  delay history, the events (samples, input discontinuities), progress, the failure status
  and the result.

The norm reported is the paper's :math:`\|(X-X^*, z_\delta)\|_{\mathcal X}` with
:math:`z_\delta = z - \hat z(\xi, \alpha(X(t), U(t)))` (``eq:ODeredudec2``):

.. math::

    \sqrt{|X(t)-X^*|_2^2 + \sum_{i=1,2}\int_0^1 \bigl(z_i(\xi,t) - \hat z_i(\xi, \alpha_i(t))\bigr)^2 d\xi},

with the exact steady profile :math:`\hat z_i` of :func:`singletrack.steady.steady_profile`
and :math:`\alpha(t)` built from the applied (delayed, saturated) steering.
"""

from __future__ import annotations

import copy
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .control.laws import Constant, StateFeedback, SteeringProfile, as_profile, control_spec, profile_from_config
from .errors import ConfigError, SingletrackError
from .model import SingleTrack
from .results import SimulationResult
from .schemes import get_scheme
from .schemes._physics import pack_physics, release_callables
from .schemes.base import EV_BREAK, EV_JUMP, EV_OUTPUT, EV_SPLIT, EV_ZOUT

__all__ = ["simulate", "SimulationError", "Problem"]

#: the config sections the driver reads; their defaults are the config schema's
#: (:func:`singletrack.config.default_sections`), the one home of every default
_RUN_SECTIONS = ("initial", "controller", "input", "simulation")

_QTY = {1: ("beta", "the sideslip angle β [rad]", "simulation.bound_beta"),
        2: ("r", "the yaw rate r [rad/s]", "simulation.bound_r"),
        3: ("z1", "the front bristle deflection z1", "simulation.bound_z"),
        4: ("z2", "the rear bristle deflection z2", "simulation.bound_z"),
        5: ("force", "the axle forces / state derivative", None)}

#: lattice steps per compiled call (progress-bar granularity)
CHUNK_STEPS = 50_000


class SimulationError(SingletrackError, RuntimeError):
    """Raised by ``simulate(..., throw=True)`` when a run stops early; ``.result`` holds it."""

    def __init__(self, result: SimulationResult):
        self.result = result
        super().__init__(result.message)


class _Initial:
    """Initial bristle profiles z0_i(ξ): uniform values, the steady profile, samples or callables."""

    def __init__(self, spec, model: SingleTrack, alpha0):
        self.desc = spec
        self.funcs = []
        if isinstance(spec, str):
            if spec != "steady":
                raise ConfigError("initial.z", spec, '"steady" or [z1, z2] (a number or samples per axle)')
            from .steady import steady_profile

            for i, ax in enumerate(model.axles):
                self.funcs.append(lambda x, ax=ax, a=float(alpha0[i]): steady_profile(ax, a, x))
            return
        if callable(spec):
            spec = [spec, spec]
        if not isinstance(spec, (list, tuple, np.ndarray)) or len(spec) != 2:
            raise ConfigError("initial.z", _short(spec), '"steady" or [z1, z2] (a number, samples or a callable per axle)')
        for i, s in enumerate(spec):
            path = f"initial.z[{i}]"
            if callable(s):
                self.funcs.append(lambda x, f=s: np.asarray(f(np.asarray(x)), dtype=float) * np.ones_like(x))
                continue
            a = np.asarray(s, dtype=float)
            if not np.all(np.isfinite(a)):
                raise ConfigError(path, _short(s), "finite numbers (no NaN/inf)")
            if a.ndim == 0:
                self.funcs.append(lambda x, v=float(a): np.full(np.shape(x), v))
            elif a.ndim == 1 and a.size >= 2:
                grid = np.linspace(0.0, 1.0, a.size)
                if a.size >= 4:
                    from scipy.interpolate import CubicSpline

                    spl = CubicSpline(grid, a)
                    self.funcs.append(lambda x, spl=spl: spl(np.clip(x, 0.0, 1.0)))
                else:
                    self.funcs.append(lambda x, g=grid, v=a: np.interp(x, g, v))
            else:
                raise ConfigError(path, _short(s), "a number or ≥ 2 samples on a uniform ξ grid over [0, 1]")

    def values(self, i, xi):
        return np.asarray(self.funcs[i](np.asarray(xi, dtype=float)), dtype=float)


def _short(v):
    try:
        a = np.asarray(v)
        if a.size > 6:
            return f"<array of shape {a.shape}>"
    except Exception:  # noqa: BLE001 - just for the message
        pass
    return v


@dataclass
class Problem:
    """What the driver hands to a scheme: model, packed inputs, initial state, events."""

    model: SingleTrack
    phys: np.ndarray
    inp: np.ndarray
    tt: np.ndarray
    tu: np.ndarray
    ctrl: np.ndarray
    x0: np.ndarray
    initial: _Initial
    t_end: float
    delay: float
    output_dt: float
    z_output_dt: float
    breaks: list
    bounds: np.ndarray
    profile: SteeringProfile
    feedback: StateFeedback | None
    nsteps: int = 0
    time_scales: dict = field(default_factory=dict)

    def z0_values(self, i, xi):
        return self.initial.values(i, xi)

    def h_physics(self, rtol) -> float:
        """Step bound from the vehicle and input time scales at the requested accuracy."""
        rt = 1e-5 if rtol is None else rtol
        fac = 0.02 * (rt / 1e-5) ** 0.25
        tau = self.time_scales.get("vehicle", math.inf)
        f = self.time_scales.get("input_frequency", 0.0)
        h = fac * tau
        if f > 0:
            h = min(h, fac / f)
        return h

    def a_estimate(self) -> float:
        """A priori largest relaxation coefficient a = σ̄0|α|_ε/μ_min: slips at t = 0, when the
        delayed feedback switches on (with X0), and with the input amplitude added."""
        x0 = np.asarray(self.x0, dtype=float)
        U0 = self.profile.value(0.0)
        cands = [U0]
        amp = np.abs(U0)
        if not isinstance(self.profile, Constant):
            for t in np.linspace(0.0, self.t_end, 101):
                amp = np.maximum(amp, np.abs(self.profile.value(float(t))))
        if self.feedback is not None:
            cands.append(U0 + self.feedback.gain @ (x0 - self.feedback.x_star))
        sat = self.ctrl[11] if self.ctrl is not None and self.ctrl.size > 11 else 0.0
        best = 0.0
        for U in cands:
            if sat > 0:
                U = np.clip(U, -sat, sat)
            al = np.abs(self.model.alpha(x0, U))
            al = np.maximum(al, np.abs(self.model.alpha(x0, np.zeros(2))) + amp * np.array([1.0, self.model.params.vehicle.chi]))
            for i, ax in enumerate(self.model.axles):
                mu_min = min(float(ax.g.lower_bound), float(ax.mu.lower_bound))
                best = max(best, ax.sb0 * math.sqrt(al[i] ** 2 + ax.eps) / mu_min)
        return best

    def align(self, h_target: float, exact: bool = False) -> float:
        """Lattice step ≤ h_target that divides the delay and, when possible, the sampling interval."""
        if exact:
            return float(h_target)
        quanta = []
        if self.feedback is not None and self.delay > 0:
            quanta.append(self.delay)
        quanta.append(self.output_dt)
        g = _float_gcd(quanta)
        if g is None or g < h_target / 8:
            g = quanta[0] if quanta[0] >= h_target / 8 else None
        if g is None:
            return float(h_target)
        return g / math.ceil(g / h_target * (1 - 1e-12))


def _float_gcd(vals):
    ints = []
    for v in vals:
        k = v * 1e9
        if abs(k - round(k)) > 1e-6 * max(1.0, k) or round(k) <= 0:
            return None
        ints.append(int(round(k)))
    g = ints[0]
    for k in ints[1:]:
        g = math.gcd(g, k)
    return g * 1e-9


@dataclass
class _Buffers:
    ht: np.ndarray
    hX: np.ndarray
    hdl: np.ndarray
    hdr: np.ndarray
    hinfo: np.ndarray
    out_t: np.ndarray
    out_v: np.ndarray
    oinfo: np.ndarray
    xi_out: np.ndarray
    zt: np.ndarray
    zz: np.ndarray
    zd: np.ndarray
    zinfo: np.ndarray
    status: np.ndarray
    fstat: np.ndarray


def _num(v, path, lo=None, lo_open=False, unit=""):
    from .checks import check_number

    return check_number(v, path, lo=lo, lo_open=lo_open, unit=unit)


def _sections(model_or_config):
    """(model, sections, resolved base, base dir) from a model, Params, Config, path or None."""
    from .config import Config, default_sections, load_config, params_to_dict
    from .params import Params

    obj = model_or_config
    if obj is None:
        obj = load_config(preset="paper")
    if isinstance(obj, (str, Path)):
        obj = load_config(obj)
    defaults = default_sections(_RUN_SECTIONS)  # fresh copies: the caller may change them
    if isinstance(obj, Config):
        secs = {k: {**defaults[k], **obj.sections.get(k, {})} for k in _RUN_SECTIONS}
        base = Path(obj.source).parent if obj.source else None
        return SingleTrack(obj.params), secs, dict(obj.resolved), base
    if isinstance(obj, Params):
        obj = SingleTrack(obj)
    if not isinstance(obj, SingleTrack):
        raise ConfigError("model_or_config", type(obj).__name__,
                          "a SingleTrack model, Params, a Config, a TOML path, or None (paper preset)")
    return obj, defaults, params_to_dict(obj.params), None


_C0_CACHE: dict = {}


def _vehicle_time_scale(model, F) -> float:
    """1/|λ|max of the reduced (closed-loop) linearization at α = 0."""
    from .steady import cornering_stiffness

    try:
        C = _C0_CACHE.get(model.params)
    except TypeError:  # unhashable user callables
        C = None
    if C is None:
        C = np.array([cornering_stiffness(ax, 0.0) for ax in model.axles])
        try:
            if len(_C0_CACHE) > 64:
                _C0_CACHE.clear()
            _C0_CACHE[model.params] = C
        except TypeError:
            pass
    A = model.A1 + model.G1 @ np.diag(C) @ model.A2
    G = model.G1 @ np.diag(C) @ model.G2
    lam = np.abs(np.linalg.eigvals(A))
    if F is not None:
        lam = np.concatenate([lam, np.abs(np.linalg.eigvals(A + G @ F))])
    m = float(np.max(lam)) if lam.size else 0.0
    return math.inf if m == 0 else 1.0 / m


def simulate(model_or_config=None, *, t_end=None, scheme=None, x0=None, z0=None, inputs=None, controller=None,
             gain=None, poles=None, delay=None, delay_initial=None, saturation=None, x_star=None, dt=None, nxi=None,
             rtol=None, output_dt=None, z_output_dt=None, nxi_out: int = 51, bounds=None,
             frozen_vehicle: bool = False, progress=None, throw: bool = False) -> SimulationResult:
    """Simulate the ODE-PDE single-track model (``eq:originalSystems``).

    Parameters
    ----------
    model_or_config : SingleTrack, Params, Config, path or None
        The model, or a config whose ``[initial]``, ``[controller]``, ``[input]`` and
        ``[simulation]`` tables give the defaults of the arguments below. None: preset
        ``paper`` with the paper's closed-loop case.
    t_end : float
        Final time [s].
    scheme : str, Scheme class or instance
        ``"characteristics"`` (default), ``"upwind"`` (the paper's), see ``singletrack schemes``.
    x0 : (beta0, r0)
        Initial state [rad, rad/s].
    z0 : [z1, z2] | "steady" | samples | callables
        Initial bristle profiles: uniform per axle, the steady profile ẑ(ξ, α(X0, U(0))),
        samples on a uniform ξ grid (cubic spline), or callables z(ξ).
    inputs : SteeringProfile, callable f(t) -> (δ1, δ2), pair of numbers or [input]-like dict
        Open-loop steering U_ol(t) [rad]; with a constant profile it is U*.
    controller : StateFeedback, optional
        Or give ``gain`` (2×2) or ``poles`` (two reduced closed-loop poles [1/s], designed
        with :func:`singletrack.control.synthesis.design`) with ``delay`` [s] and ``delay_initial``.
    saturation : float, optional
        Steering limit |δ_i| ≤ saturation [rad].
    x_star : (beta*, r*), optional
        Target of the feedback and of the norm; default: the equilibrium for U*.
    dt, nxi, rtol : optional
        Lattice step [s], cells per patch, or requested relative accuracy of β, r (the scheme
        maps it to a grid; ``docs/schemes.md``).
    output_dt, z_output_dt : float, optional
        Sampling of the time series and of the profiles [s] (default: output_dt, and at most
        ~400 profiles per run).
    bounds : (beta_max, r_max, z_max), optional
        Divergence bounds; crossing one stops the run with a status naming time and quantity.
    frozen_vehicle : bool
        Hold X fixed (tire test rig: prescribed slip through the steering input).
    progress : bool, optional
        Progress bar on stderr (default: on for long runs when stderr is a terminal).
    throw : bool
        Raise :class:`SimulationError` instead of returning a failed result.

    Returns
    -------
    SimulationResult
        Never None; ``status < 0`` (and ``success`` False) if the run stopped early, with
        everything up to the last good step.
    """
    wall0 = time.perf_counter()
    model, secs, resolved, base_dir = _sections(model_or_config)
    si, sc, sp, ss = secs["initial"], secs["controller"], secs["input"], secs["simulation"]

    # --- time settings
    t_end = _num(ss["t_end"] if t_end is None else t_end, "simulation.t_end", 0.0, True, "s")
    output_dt = _num(ss["output_dt"] if output_dt is None else output_dt, "simulation.output_dt", 0.0, True, "s")
    if output_dt > t_end:
        output_dt = t_end
    if z_output_dt is None:
        k = max(1, math.ceil(t_end / output_dt / 400 - 1e-9))
        z_output_dt = k * output_dt
    z_output_dt = _num(z_output_dt, "z_output_dt", 0.0, True, "s")
    dt_v = ss.get("dt", "auto") if dt is None else dt
    dt_v = None if dt_v in ("auto", None) else _num(dt_v, "simulation.dt", 0.0, True, "s")
    nxi_v = int(ss.get("nxi", 0) if nxi is None else nxi)
    if nxi_v < 0:
        raise ConfigError("simulation.nxi", nxi_v, "an integer ≥ 0 (0 = scheme default)")
    rtol_v = ss.get("rtol", 1e-5) if rtol is None else rtol
    rtol_v = _num(rtol_v, "simulation.rtol", 0.0, True)
    if not rtol_v < 1:
        raise ConfigError("simulation.rtol", rtol_v, "a number in (0, 1)")
    if bounds is None:
        bounds = (ss.get("bound_beta", 1.5), ss.get("bound_r", 20.0), ss.get("bound_z", 50.0))
    bounds = np.array([_num(b, f"simulation.bound_{n}", 0.0, True) for b, n in zip(bounds, ("beta", "r", "z"))])
    sch = get_scheme(ss.get("scheme", "default") if scheme is None else scheme)

    # --- initial state
    if x0 is None:
        x0 = (si.get("beta", 0.03), si.get("r", -0.25))
    x0 = np.asarray(x0, dtype=float).ravel()
    if x0.shape != (2,) or not np.all(np.isfinite(x0)):
        raise ConfigError("initial.beta", _short(x0), "an initial state (beta0 [rad], r0 [rad/s]) of two finite numbers")

    # --- inputs
    profile = as_profile(inputs) if inputs is not None else profile_from_config(sp, base_dir=base_dir)
    u_star = profile.value(0.0) if isinstance(profile, Constant) else np.zeros(2)
    delay_v = float(sc.get("delay", 0.0) if delay is None else delay)
    if not (math.isfinite(delay_v) and delay_v >= 0):
        raise ConfigError("controller.delay", delay_v, "a finite number ≥ 0 [s]")
    dinit = sc.get("delay_initial", "zero") if delay_initial is None else delay_initial
    sat = sc.get("saturation") if saturation is None else saturation
    if sat in ("none", False):
        sat = None
    if sat is not None:
        sat = _num(sat, "controller.saturation", 0.0, True, "rad")
    if controller is None:
        if gain is None and poles is None and model_or_config is not None and not isinstance(
                model_or_config, (SingleTrack,)) and _is_config_like(model_or_config):
            gain, poles = sc.get("gain"), sc.get("poles")
        elif gain is None and poles is None and model_or_config is None:
            gain, poles = sc.get("gain"), sc.get("poles")
        if gain is not None and poles is not None:
            raise ConfigError("controller.poles", poles, "either `gain` or `poles`, not both")
    xs = None
    if x_star is not None:
        xs = np.asarray(x_star, dtype=float)
    elif np.any(u_star != 0):
        from .steady import equilibrium

        eq = equilibrium(model, U=u_star)
        if not eq.success:
            raise ConfigError("input.delta1", u_star.tolist(), "a steering with an equilibrium X*",
                              f"The equilibrium solver says: {eq.message}. Give x_star explicitly.")
        xs = np.asarray(eq.X, dtype=float)
    else:
        xs = np.zeros(2)  # F̂ is odd: X* = 0 is the equilibrium of U* = 0
    if controller is None and (gain is not None or poles is not None):
        if poles is not None:
            from .control.synthesis import design
            from .reduced import reduce
            from .steady import equilibrium

            eq = equilibrium(model, U=u_star)
            gain = design(reduce(model, eq), poles).F
        controller = StateFeedback(gain=np.asarray(gain, dtype=float), delay=delay_v, x_star=xs, delay_initial=dinit)
    elif controller is not None and not isinstance(controller, StateFeedback):
        raise ConfigError("controller", controller, "a singletrack.control.laws.StateFeedback")
    if controller is not None:
        delay_v = controller.delay
        xs = controller.x_star

    # --- events: input discontinuities
    breaks = list(profile.breakpoints(t_end))
    if controller is not None and controller.delay > 0 and controller.delay < t_end:
        breaks.append((controller.delay, "jump" if controller.delay_initial == "zero" else "kink"))
    breaks.sort()

    phys, ids = pack_physics(model, frozen_vehicle)
    inp, tt, tu = profile.kernel_spec()
    try:
        F = controller.gain if controller is not None else None
        prob = Problem(model=model, phys=phys, inp=inp, tt=tt, tu=tu, ctrl=np.zeros(16), x0=x0, initial=None,
                       t_end=t_end, delay=delay_v, output_dt=output_dt, z_output_dt=z_output_dt, breaks=breaks,
                       bounds=bounds, profile=profile, feedback=controller)
        prob.time_scales = {"vehicle": _vehicle_time_scale(model, F),
                            "input_frequency": getattr(profile, "frequency", 0.0) if profile.kind == "sine" else 0.0}
        prob.ctrl = control_spec(controller, sat, x0, 0.0)
        prob.ctrl[5:7] = xs
        grid = sch.grid(prob, dt_v, nxi_v, rtol_v)
        h = grid.dt
        prob.ctrl[14] = 1e-9 * h
        # U(0+) for the steady initial profile
        U0 = profile.value(0.0).copy()
        if controller is not None and (controller.delay == 0 or controller.delay_initial == "hold"):
            U0 = U0 + controller.gain @ (x0 - xs)
        if sat is not None:
            U0 = np.clip(U0, -sat, sat)
        z0_spec = (si.get("z", [0.027, 0.033]) if z0 is None else z0)
        prob.initial = _Initial(z0_spec, model, model.alpha(x0, U0))
        nsteps = max(1, int(math.ceil(t_end / h - 1e-9)))
        prob.nsteps = nsteps
        ev_t, ev_f = _events(prob, sch, grid, h)
        buf = _buffers(prob, h, ev_t, nxi_out)
        stepper = sch.stepper(prob, grid, buf)
        status = _run(stepper, buf, ev_t, ev_f, nsteps, h, t_end, progress)
    finally:
        release_callables(ids)
        profile.release()
    wall = time.perf_counter() - wall0
    res = _result(model, prob, sch, grid, buf, status, resolved, secs, wall, x0, z0, sat, controller, profile,
                  dt_v, nxi_v, rtol_v, output_dt, z_output_dt, bounds)
    if throw and not res.success:
        raise SimulationError(res)
    return res


def _is_config_like(obj):
    from .config import Config

    return isinstance(obj, (Config, str, Path))


def _events(prob: Problem, sch, grid, h):
    tol = 1e-9 * h
    t_end = prob.t_end
    n_out = int(math.floor(t_end / prob.output_dt + 1e-9))
    ts = [np.arange(n_out + 1) * prob.output_dt]
    fs = [np.full(n_out + 1, EV_OUTPUT, dtype=np.int64)]
    n_z = int(math.floor(t_end / prob.z_output_dt + 1e-9))
    zt = np.arange(n_z + 1) * prob.z_output_dt
    ts.append(zt)
    fs.append(np.full(zt.size, EV_ZOUT, dtype=np.int64))
    if abs(zt[-1] - t_end) > tol:
        ts.append(np.array([t_end]))
        fs.append(np.array([EV_ZOUT], dtype=np.int64))
    for tb, kind in prob.breaks:
        ts.append(np.array([tb]))
        fs.append(np.array([EV_BREAK | (EV_JUMP if kind == "jump" else 0)], dtype=np.int64))
    if prob.feedback is not None and prob.delay > 0:
        for k in (2, 3):
            if k * prob.delay < t_end:
                ts.append(np.array([k * prob.delay]))
                fs.append(np.array([EV_SPLIT], dtype=np.int64))
    for te, f in sch.extra_events(prob, grid):
        ts.append(np.array([te]))
        fs.append(np.array([f], dtype=np.int64))
    t = np.concatenate(ts)
    f = np.concatenate(fs)
    keep = (t >= -tol) & (t <= t_end + tol)
    t, f = t[keep], f[keep]
    # snap to the lattice
    k = np.round(t / h)
    on = np.abs(t - k * h) <= tol
    t = np.where(on, k * h, t)
    t = np.minimum(t, t_end)
    order = np.argsort(t, kind="stable")
    return np.ascontiguousarray(t[order]), np.ascontiguousarray(f[order])


def _buffers(prob: Problem, h, ev_t, nxi_out):
    n_ev = ev_t.size
    if prob.feedback is not None and prob.delay > 0:
        per = prob.delay / min(prob.output_dt, prob.z_output_dt)
        cap = int(math.ceil(prob.delay / h)) + int(math.ceil(per)) + 4 * len(prob.breaks) + 256
    else:
        cap = 8
    n_out = int(np.count_nonzero(ev_t >= 0)) + 4
    xi_out = np.linspace(0.0, 1.0, int(nxi_out))
    n_z = int(math.floor(prob.t_end / prob.z_output_dt + 1e-9)) + 3
    del n_ev
    return _Buffers(
        ht=np.zeros(cap), hX=np.zeros((cap, 2)), hdl=np.zeros((cap, 2)), hdr=np.zeros((cap, 2)),
        hinfo=np.array([0, 0, cap, 0], dtype=np.int64),
        out_t=np.zeros(n_out), out_v=np.zeros((n_out, 11)), oinfo=np.zeros(2, dtype=np.int64),
        xi_out=xi_out, zt=np.zeros(n_z), zz=np.zeros((n_z, 2, xi_out.size)), zd=np.zeros((n_z, 2, xi_out.size)),
        zinfo=np.zeros(1, dtype=np.int64), status=np.zeros(4, dtype=np.int64), fstat=np.zeros(4))


def _run(stepper, buf, ev_t, ev_f, nsteps, h, t_end, progress):
    tol = 1e-9 * h
    show = progress
    if show is None:
        show = nsteps > 4 * CHUNK_STEPS and sys.stderr.isatty()
    bar = None
    if show:
        from tqdm import tqdm

        bar = tqdm(total=round(t_end, 9), unit="s", unit_scale=False, file=sys.stderr, desc="simulate",
                   bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s [{elapsed}<{remaining}]")
    interrupted = False
    try:
        n0 = 0
        while True:
            n1 = min(nsteps, n0 + CHUNK_STEPS)
            ta = n0 * h
            tb = t_end if n1 >= nsteps else n1 * h
            lo = np.searchsorted(ev_t, ta - tol, side="left")
            hi = ev_t.size if n1 >= nsteps else np.searchsorted(ev_t, tb - tol, side="left")
            stepper.advance(n0, n1, ev_t[lo:hi], ev_f[lo:hi])
            if bar is not None:
                bar.update(round(tb - ta, 9))
            if buf.status[0] != 0 or n1 >= nsteps:
                break
            n0 = n1
    except KeyboardInterrupt:
        interrupted = True
        buf.status[0] = -4
        buf.fstat[0] = buf.out_t[max(0, buf.oinfo[0] - 1)]
    finally:
        if bar is not None:
            bar.close()
        stepper.close()
    return "interrupted" if interrupted else "done"


def _message(buf, t_end, n_rec_t):
    code = int(buf.status[0])
    if code == 0:
        return 0, f"completed: t_end = {t_end:g} s reached"
    t = float(buf.fstat[0])
    last = float(n_rec_t) if n_rec_t is not None else 0.0
    q = _QTY.get(int(buf.status[1]), ("state", "the state", None))
    if code == -1:
        msg = (f"stopped at t = {t:.6g} s: {q[1]} became non-finite (NaN or inf); results are kept up to the "
               f"last good step, t = {last:.6g} s. Try a smaller dt or check the parameters")
    elif code == -2:
        msg = (f"stopped at t = {t:.6g} s: |{q[0]}| = {abs(float(buf.fstat[1])):.4g} exceeds the bound "
               f"{q[2]}; {q[1]} diverged. Results are kept up to the last good step, t = {last:.6g} s. "
               f"Raise {q[2]} to follow the divergence further")
    elif code == -3:
        msg = f"stopped at t = {t:.6g} s: internal error of the scheme's bristle window ({q[1]}); please report it"
    else:
        msg = f"interrupted by the user at t ≈ {last:.6g} s; results are kept up to that time"
    return code, msg


def _result(model, prob, sch, grid, buf, status, resolved, secs, wall, x0, z0, sat, controller, profile,
            dt_v, nxi_v, rtol_v, output_dt, z_output_dt, bounds):
    n = int(buf.oinfo[0])
    t = buf.out_t[:n]
    v = buf.out_v[:n]
    code, msg = _message(buf, prob.t_end, t[-1] if n else None)
    # never report success with non-finite output
    if code >= 0 and not np.all(np.isfinite(v)):
        bad = np.argwhere(~np.isfinite(v))[0]
        code = -1
        msg = f"stopped: a non-finite value in the output at t = {t[bad[0]]:.6g} s (column {bad[1]})"
    m = int(buf.zinfo[0])
    sim = dict(resolved.get("simulation", secs["simulation"]))
    sim.update({"t_end": prob.t_end, "scheme": sch.name, "dt": "auto" if dt_v is None else dt_v, "nxi": nxi_v,
                "rtol": rtol_v, "output_dt": output_dt, "bound_beta": float(bounds[0]), "bound_r": float(bounds[1]),
                "bound_z": float(bounds[2])})
    resolved = dict(resolved)
    resolved["simulation"] = sim
    if controller is not None:
        resolved["controller"] = {"gain": controller.gain.tolist(), "delay": controller.delay,
                                  "delay_initial": controller.delay_initial,
                                  "saturation": "none" if sat is None else sat}
    else:
        resolved["controller"] = {"delay": 0.0, "saturation": "none" if sat is None else sat}
    resolved["input"] = {k: (v_ if not isinstance(v_, np.ndarray) else v_.tolist())
                         for k, v_ in profile.describe().items()}
    resolved["initial"] = {"beta": float(x0[0]), "r": float(x0[1]),
                           "z": prob.initial.desc if isinstance(prob.initial.desc, str) else _jsonable_z(prob.initial.desc)}
    gridd = grid.to_dict()
    gridd["nsteps"] = prob.nsteps
    stats = {"steps": int(buf.status[2]), "irregular_steps": int(buf.status[3]), "wall_time_s": wall}
    return SimulationResult(
        t=t, X=v[:, 0:2], U=v[:, 2:4], Fy=v[:, 4:6], alpha=v[:, 6:8], norm=v[:, 8], z1=v[:, 9:11],
        t_z=buf.zt[:m], xi=buf.xi_out, z=buf.zz[:m], z_delta=buf.zd[:m],
        status=code, message=msg, t_end=prob.t_end, scheme=sch.name, grid=gridd, x_star=np.asarray(prob.ctrl[5:7]).copy(),
        version=__version__, config=resolved, stats=stats)


def _jsonable_z(desc):
    out = []
    for s in desc:
        if callable(s):
            out.append("callable")
        else:
            a = np.asarray(s, dtype=float)
            out.append(float(a) if a.ndim == 0 else a.tolist())
    return out
