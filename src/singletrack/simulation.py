r"""The simulation driver: :func:`simulate` → :class:`~singletrack.results.SimulationResult`.

Integrates the ODE-PDE interconnection ``eq:originalSystems`` (vehicle ``eq:rigid`` with slip
angles ``eq:slipAngles``, one bristle PDE per axle ``Eq:PDEz``/``Eq:PDEzFlex``, forces
``eq:Fi``). Responsibilities are split (docs/architecture.md):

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

import functools
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import layout
from .checks import check_key, check_samples
from .config import Config, default_sections, load_config, params_to_dict
from .control.laws import Constant, SteeringProfile, as_profile, control_spec, profile_from_config
from .control.observer import ObserverDesign
from .control.resolve import Loop, resolve_loop, resolve_observer
from .control.sampled import ObserverLoop, fill_columns, sampled_observer
from .errors import ConfigError, SchemeError, SingletrackError
from .model import SingleTrack
from .params import DEFAULT_PRESET, Params
from .results import SimulationResult
from .schemes import get_scheme
from .schemes._physics import pack_physics, release_callables
from .schemes.base import Buffers, Grid, History, KernelInputs, Problem, Records, Scheme, lattice_steps
from .steady import cornering_stiffness, equilibrium, steady_profile
from .version import __version__

__all__ = ["simulate", "SimulationError", "Problem"]

#: the config sections the driver reads; their defaults are the config schema's
#: (:func:`singletrack.config.default_sections`), the one home of every default
_RUN_SECTIONS = ("initial", "controller", "input", "simulation", "observer")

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

            for i, ax in enumerate(model.axles):
                self.funcs.append(lambda x, ax=ax, a=float(alpha0[i]): steady_profile(ax, a, x))
            return
        if callable(spec):
            spec = [spec, spec]
        if not isinstance(spec, (list, tuple, np.ndarray)) or len(spec) != 2:
            raise ConfigError("initial.z", _short(spec),
                              '"steady" or [z1, z2] (a number, samples or a callable per axle)')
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


@functools.lru_cache(maxsize=1)
def _default_config():
    """The default preset's config, loaded once (a Config is read, never changed, by the driver)."""

    return load_config(preset=DEFAULT_PRESET)


def _sections(model_or_config):
    """(model, sections, resolved base, base dir) from a model, Params, Config, path or None."""

    obj = model_or_config
    if obj is None:
        obj = _default_config()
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
             frozen_vehicle: bool = False, progress=None, throw: bool = False, observer=None) -> SimulationResult:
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
        with :func:`singletrack.control.synthesis.design`) with ``delay`` [s] and ``delay_initial``
        (``eq:controlLwX``; resolved by :func:`singletrack.control.resolve.resolve_loop`).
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
    observer : ObserverDesign or False, optional
        Output feedback :math:`U = U^* + F\\hat x(t - \\delta_U)` with this observer, its sensors
        sampled from the full model (:mod:`singletrack.control.sampled`); default: the config's
        ``[observer]`` table if it names ``outputs``; False ignores that table.

    Returns
    -------
    SimulationResult
        Never None; ``status < 0`` (and ``success`` False) if the run stopped early, with
        everything up to the last good step.

    Notes
    -----
    The steps: resolve the arguments against the config tables (:func:`_resolve`), build the
    complete, frozen :class:`~singletrack.schemes.base.Problem` (:func:`_build_problem`), let
    the scheme choose the grid (:func:`_choose_grid`), run the stepper over the lattice
    (:func:`_execute`), and assemble the result (:func:`_result`).
    """
    wall0 = time.perf_counter()
    model, secs, resolved, base_dir = _sections(model_or_config)
    req = _resolve(model, secs, base_dir, t_end=t_end, scheme=scheme, x0=x0, z0=z0, inputs=inputs,
                   controller=controller, gain=gain, poles=poles, delay=delay, delay_initial=delay_initial,
                   saturation=saturation, x_star=x_star, dt=dt, nxi=nxi, rtol=rtol, output_dt=output_dt,
                   z_output_dt=z_output_dt, nxi_out=nxi_out, bounds=bounds, frozen_vehicle=frozen_vehicle)
    ids: list[int] = []
    obs = _observer_of(model, req, secs, observer)
    try:
        prob = _build_problem(model, req, ids)
        grid = _choose_grid(req, prob, None if obs is None else obs["sampled"].period)
        buf = _execute(req, prob, grid, progress, obs)
    finally:
        release_callables(ids)
        req.profile.release()
    res = _result(req, prob, grid, buf, resolved, secs, time.perf_counter() - wall0, obs)
    if throw and not res.success:
        raise SimulationError(res)
    return res


# ------------------------------------------------------------------------------------------
# step 1: resolve the arguments against the config tables
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Request:
    """The validated arguments of one :func:`simulate` call."""

    t_end: float
    output_dt: float
    z_output_dt: float
    dt: float | None
    nxi: int
    rtol: float
    bounds: np.ndarray
    scheme: Scheme
    x0: np.ndarray
    z0: object
    profile: SteeringProfile
    loop: Loop
    x_star: np.ndarray
    frozen_vehicle: bool
    nxi_out: int


def _resolve(model, secs, base_dir, *, t_end, scheme, x0, z0, inputs, controller, gain, poles, delay, delay_initial,
             saturation, x_star, dt, nxi, rtol, output_dt, z_output_dt, nxi_out, bounds, frozen_vehicle) -> _Request:
    """Explicit arguments over the ``[initial]``, ``[controller]``, ``[input]``, ``[simulation]`` tables.

    The tables come from :func:`_sections` with every default filled in; nothing is defaulted here.
    """
    si, sc, sp, ss = secs["initial"], secs["controller"], secs["input"], secs["simulation"]

    # --- time settings
    t_end = check_key(ss["t_end"] if t_end is None else t_end, "simulation.t_end")
    output_dt = check_key(ss["output_dt"] if output_dt is None else output_dt, "simulation.output_dt")
    if output_dt > t_end:
        output_dt = t_end
    check_samples(t_end, output_dt)
    if z_output_dt is None:
        k = max(1, math.ceil(t_end / output_dt / 400 - 1e-9))
        z_output_dt = k * output_dt
    z_output_dt = check_key(z_output_dt, "simulation.output_dt", "z_output_dt")
    dt_v = ss["dt"] if dt is None else dt
    dt_v = None if dt_v in ("auto", None) else check_key(dt_v, "simulation.dt")
    nxi_v = check_key(ss["nxi"] if nxi is None else nxi, "simulation.nxi")
    rtol_v = check_key(ss["rtol"] if rtol is None else rtol, "simulation.rtol")
    if bounds is None:
        bounds = (ss["bound_beta"], ss["bound_r"], ss["bound_z"])
    bounds = np.array([check_key(b, f"simulation.bound_{n}")
                       for b, n in zip(bounds, ("beta", "r", "z"), strict=False)])
    sch = get_scheme(ss["scheme"] if scheme is None else scheme)

    # --- initial state
    if x0 is None:
        x0 = (si["beta"], si["r"])
    x0 = np.asarray(x0, dtype=float).ravel()
    if x0.shape != (2,) or not np.all(np.isfinite(x0)):
        raise ConfigError("initial.beta", _short(x0),
                          "an initial state (beta0 [rad], r0 [rad/s]) of two finite numbers")
    z0_spec = si["z"] if z0 is None else z0

    # --- inputs and the loop
    if isinstance(inputs, dict):
        inputs = {**sp, **inputs}  # the config's defaults for the keys not given
    profile = as_profile(inputs) if inputs is not None else profile_from_config(sp, base_dir=base_dir)
    u_star = profile.value(0.0) if isinstance(profile, Constant) else np.zeros(2)
    if x_star is not None:
        xs = np.asarray(x_star, dtype=float)
    elif np.any(u_star != 0):

        eq = equilibrium(model, U=u_star)
        if not eq.success:
            raise ConfigError("input.delta1", u_star.tolist(), "a steering with an equilibrium X*",
                              f"The equilibrium solver says: {eq.message}. Give x_star explicitly.")
        xs = np.asarray(eq.X, dtype=float)
    else:
        xs = np.zeros(2)  # F̂ is odd: X* = 0 is the equilibrium of U* = 0
    loop = resolve_loop(sc, model, feedback=controller, gain=gain, poles=poles, delay=delay,
                        delay_initial=delay_initial, saturation=saturation, x_star=xs, u_star=u_star)
    profile.check_run(t_end, loop.saturation)  # maneuver profiles: horizon and saturation
    if loop.feedback is not None:
        xs = loop.feedback.x_star
        # a simulation stores the delay history and steps through the gain: both within their ranges
        check_key(loop.feedback.delay, "controller.delay")
        for (i, j), f in np.ndenumerate(loop.feedback.gain):
            check_key(float(f), "controller.gain", f"controller.gain[{i}][{j}]")
    return _Request(t_end=t_end, output_dt=output_dt, z_output_dt=z_output_dt, dt=dt_v, nxi=nxi_v, rtol=rtol_v,
                    bounds=bounds, scheme=sch, x0=x0, z0=z0_spec, profile=profile, loop=loop,
                    x_star=np.asarray(xs, dtype=float), frozen_vehicle=bool(frozen_vehicle), nxi_out=int(nxi_out))


# ------------------------------------------------------------------------------------------
# step 2: the problem
# ------------------------------------------------------------------------------------------


def _build_problem(model, req: _Request, ids: list) -> Problem:
    """The complete, frozen problem; registered callables are appended to ``ids`` (release them)."""
    fb, sat, profile, x0, xs = req.loop.feedback, req.loop.saturation, req.profile, req.x0, req.x_star
    # events: input discontinuities
    breaks = list(profile.breakpoints(req.t_end))
    if fb is not None and 0 < fb.delay < req.t_end:
        breaks.append((fb.delay, "jump" if fb.delay_initial == "zero" else "kink"))
    breaks.sort()
    # U(0+) for the steady initial profile
    U0 = profile.value(0.0).copy()
    if fb is not None and (fb.delay == 0 or fb.delay_initial == "hold"):
        U0 = U0 + fb.gain @ (x0 - xs)
    if sat is not None:
        U0 = np.clip(U0, -sat, sat)
    initial = _Initial(req.z0, model, model.alpha(x0, U0))
    phys, pids = pack_physics(model, req.frozen_vehicle)
    ids.extend(pids)
    inp, tt, tu = profile.kernel_spec()
    kernel = KernelInputs(phys=phys, inp=inp, table_t=tt, table_u=tu, ctrl=control_spec(fb, sat, x0, xs),
                          bounds=req.bounds)
    return Problem(model=model, kernel=kernel, x0=x0, x_star=xs, initial=initial, t_end=req.t_end,
                   delay=req.loop.delay, output_dt=req.output_dt, z_output_dt=req.z_output_dt, breaks=tuple(breaks),
                   profile=profile, feedback=fb, saturation=sat, frozen_vehicle=req.frozen_vehicle,
                   vehicle_time_scale=_vehicle_time_scale(model, req.loop.gain),
                   input_frequency=getattr(profile, "frequency", 0.0) if profile.kind == "sine" else 0.0)


# ------------------------------------------------------------------------------------------
# step 3: the grid
# ------------------------------------------------------------------------------------------


#: refuse runs beyond this many (cell × lattice step) updates: ~10⁴ s of compiled work
MAX_CELL_STEPS = 1e11
#: refuse a delay history longer than this many steps (~1 GiB of history arrays)
MAX_HISTORY = 2e7


def _choose_grid(req: _Request, prob: Problem, period: float | None = None) -> Grid:
    """The scheme's grid (validated before any step), with the driver's lattice step count.

    ``period``: the observer's sensor period T [s] (output feedback). The sensors are read on
    the lattice, so when the scheme's automatic step h does not divide T, the step is chosen
    again as ``dt = T / ceil(T / h)`` (≤ h: never coarser than the scheme asked for); a given
    ``simulation.dt`` is kept (the observer then says which steps fit).

    Raises
    ------
    SchemeError
        When the run would take more than :data:`MAX_CELL_STEPS` cell updates or a delay history
        longer than :data:`MAX_HISTORY` steps: the parameters make the model too stiff for the
        horizon (a tiny mass or yaw inertia, a very stiff or very slow tire), said with the step
        the scheme needs.
    """
    from dataclasses import replace

    grid = req.scheme.grid(prob, req.dt, req.nxi, req.rtol)
    if period is not None and req.dt is None:
        q = period / grid.dt
        if abs(q - round(q)) > 1e-6 or round(q) < 1:
            grid = req.scheme.grid(prob, period / math.ceil(q * (1 - 1e-12)), req.nxi, req.rtol)
    grid = replace(grid, nsteps=lattice_steps(prob.t_end, grid.dt))
    work = float(grid.nsteps) * (2.0 + sum(grid.cells))
    history = prob.delay / grid.dt if prob.feedback is not None else 0.0
    if work > MAX_CELL_STEPS or history > MAX_HISTORY:
        what = (f"{work:.3g} cell updates (at most {MAX_CELL_STEPS:g})" if work > MAX_CELL_STEPS
                else f"a delay history of {history:.3g} steps (at most {MAX_HISTORY:g})")
        raise SchemeError(f"`simulation.t_end` = {prob.t_end:g} s with the step Δt = {grid.dt:.3g} s and "
                          f"{grid.cells} cells that scheme {req.scheme.name!r} needs for these parameters "
                          f"means {what}. The parameters make the model very stiff (the step follows the "
                          "fastest vehicle or tire time scale: check vehicle.m, vehicle.Iz, tire.*.Fz, "
                          "tire.*.sigma0 and vehicle.vx); shorten simulation.t_end, or give a coarser "
                          "simulation.dt or simulation.rtol if the scheme allows it.")
    return grid


# ------------------------------------------------------------------------------------------
# step 4: run
# ------------------------------------------------------------------------------------------


def _execute(req: _Request, prob: Problem, grid: Grid, progress, obs=None) -> Buffers:
    """Events, buffers, the stepper, and the run over the lattice (the status is in the buffers)."""
    ev_t, ev_f = _events(prob, req.scheme, grid)
    buf = _buffers(prob, grid.dt, ev_t, req.nxi_out)
    stepper = req.scheme.stepper(prob, grid, buf)
    loop = None
    if obs is not None:  # output feedback: one sensor period at a time (control.sampled)

        try:
            loop = ObserverLoop(obs["sampled"], buf.records, prob.kernel.ctrl, grid.dt, prob.delay,
                                prob.feedback.delay_initial == "hold", prob.kernel.bounds)
        except BaseException:
            stepper.close()
            raise
    _run(stepper, buf.records, ev_t, ev_f, grid.nsteps, grid.dt, prob.t_end, progress, loop)
    if loop is not None:
        obs["run"] = loop.result()
    return buf


def _observer_of(model, req: _Request, secs, observer):
    """The observer of a run (``simulate(observer=...)`` or the ``[observer]`` table), or None."""

    if observer is False:
        return None
    u_star = req.profile.value(0.0) if isinstance(req.profile, Constant) else np.zeros(2)
    if observer is None:
        design = resolve_observer(secs["observer"], model, req.loop.gain, u_star=u_star)
    elif isinstance(observer, ObserverDesign):
        if req.loop.gain is None:
            raise ConfigError("observer", list(observer.outputs), "an observer together with a controller",
                              "Give gain, poles or controller (or a [controller] gain in the config).")
        design = observer
    else:
        raise ConfigError("observer", type(observer).__name__, "an ObserverDesign, None or False")
    if design is None:
        return None
    return {"sampled": sampled_observer(design, model=model, output_dt=req.output_dt, x0=req.x0,
                                        x_star=req.x_star, u_star=u_star)}


def _events(prob: Problem, sch, grid):
    h = grid.dt
    tol = 1e-9 * h
    t_end = prob.t_end
    n_out = int(math.floor(t_end / prob.output_dt + 1e-9))
    ts = [np.arange(n_out + 1) * prob.output_dt]
    fs = [np.full(n_out + 1, layout.EV_OUTPUT, dtype=np.int64)]
    n_z = int(math.floor(t_end / prob.z_output_dt + 1e-9))
    zt = np.arange(n_z + 1) * prob.z_output_dt
    ts.append(zt)
    fs.append(np.full(zt.size, layout.EV_ZOUT, dtype=np.int64))
    if abs(zt[-1] - t_end) > tol:
        ts.append(np.array([t_end]))
        fs.append(np.array([layout.EV_ZOUT], dtype=np.int64))
    for tb, kind in prob.breaks:
        ts.append(np.array([tb]))
        fs.append(np.array([layout.EV_BREAK | (layout.EV_JUMP if kind == "jump" else 0)], dtype=np.int64))
    if prob.feedback is not None and prob.delay > 0:
        for k in (2, 3):
            if k * prob.delay < t_end:
                ts.append(np.array([k * prob.delay]))
                fs.append(np.array([layout.EV_SPLIT], dtype=np.int64))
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


def _buffers(prob: Problem, h, ev_t, nxi_out) -> Buffers:
    if prob.feedback is not None and prob.delay > 0:
        per = prob.delay / min(prob.output_dt, prob.z_output_dt)
        cap = int(math.ceil(prob.delay / h)) + int(math.ceil(per)) + 4 * len(prob.breaks) + 256
    else:
        cap = 8
    n_out = int(np.count_nonzero(ev_t >= 0)) + 4
    xi_out = np.linspace(0.0, 1.0, int(nxi_out))
    n_z = int(math.floor(prob.t_end / prob.z_output_dt + 1e-9)) + 3
    hinfo = np.zeros(layout.NHIST, dtype=np.int64)
    hinfo[layout.HIST_CAP] = cap
    history = History(t=np.zeros(cap), X=np.zeros((cap, 2)), dleft=np.zeros((cap, 2)), dright=np.zeros((cap, 2)),
                      info=hinfo)
    records = Records(t=np.zeros(n_out), rows=np.zeros((n_out, layout.NREC)),
                      info=np.zeros(layout.NOUT, dtype=np.int64),
                      xi=xi_out, z_t=np.zeros(n_z), z=np.zeros((n_z, 2, xi_out.size)),
                      z_delta=np.zeros((n_z, 2, xi_out.size)), z_info=np.zeros(layout.NZOUT, dtype=np.int64),
                      status=np.zeros(layout.NSTATUS, dtype=np.int64), fault=np.zeros(layout.NFAULT))
    return Buffers(history=history, records=records)


def _advance_window(stepper, ev_t, ev_f, n0: int, n1: int, nsteps: int, h: float, t_end: float, tol: float) -> float:
    """Advance ``stepper`` over steps n0 … n1 with the events of that window; return its end time."""
    tb = t_end if n1 >= nsteps else n1 * h
    lo = np.searchsorted(ev_t, n0 * h - tol, side="left")
    hi = ev_t.size if n1 >= nsteps else np.searchsorted(ev_t, tb - tol, side="left")
    stepper.advance(n0, n1, ev_t[lo:hi], ev_f[lo:hi])
    return tb


def _run(stepper, rec: Records, ev_t, ev_f, nsteps, h, t_end, progress, sampler=None):
    """Advance ``stepper`` over the lattice in chunks, with progress, status and Ctrl-C handling.

    ``sampler`` (output feedback, :class:`~singletrack.control.sampled.ObserverLoop`) sets the
    chunk length (``sampler.span`` steps, one sensor period) and runs ``sampler.sample(n1)``
    between chunks; it may stop the run by setting the status.
    """
    tol = 1e-9 * h
    span = CHUNK_STEPS if sampler is None else sampler.span
    show = progress
    if show is None:
        show = nsteps > 4 * CHUNK_STEPS and sys.stderr.isatty()
    bar = None
    if show:
        from tqdm import tqdm

        bar = tqdm(total=round(t_end, 9), unit="s", unit_scale=False, file=sys.stderr, desc="simulate",
                   bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s [{elapsed}<{remaining}]")
    try:
        n0 = 0
        while True:
            n1 = min(nsteps, n0 + span)
            tb = _advance_window(stepper, ev_t, ev_f, n0, n1, nsteps, h, t_end, tol)
            if bar is not None:
                bar.update(round(tb - n0 * h, 9))
            if rec.status[layout.ST_CODE] != layout.STATUS_COMPLETED or n1 >= nsteps:
                break
            if sampler is not None:
                sampler.sample(n1)
                if rec.status[layout.ST_CODE] != layout.STATUS_COMPLETED:
                    break
            n0 = n1
    except KeyboardInterrupt:
        rec.status[layout.ST_CODE] = layout.STATUS_INTERRUPTED
        rec.fault[layout.FAULT_TIME] = rec.t[max(0, rec.info[layout.OUT_COUNT] - 1)]
    except (OverflowError, FloatingPointError, ZeroDivisionError):
        # a Python scheme's arithmetic overflowed (e.g. exp of a huge slip): a non-finite state,
        # said as a status with everything recorded so far, never a traceback
        rec.status[layout.ST_CODE] = layout.STATUS_NONFINITE
        rec.status[layout.ST_WHAT] = layout.QTY_FORCE
        rec.fault[layout.FAULT_TIME] = rec.t[max(0, rec.info[layout.OUT_COUNT] - 1)]
    finally:
        if bar is not None:
            bar.close()
        stepper.close()


# ------------------------------------------------------------------------------------------
# step 5: the result
# ------------------------------------------------------------------------------------------


def _message(rec: Records, t_end, n_rec_t):
    """(status code, message) from the run status and the table of :data:`~singletrack.layout.STATUS`."""
    code = int(rec.status[layout.ST_CODE])
    q = layout.QUANTITIES.get(int(rec.status[layout.ST_WHAT]), layout.QTY_UNKNOWN)
    template = layout.STATUS.get(code, layout.STATUS[layout.STATUS_INTERRUPTED]).template
    msg = template.format(t_end=t_end, t=float(rec.fault[layout.FAULT_TIME]),
                          last=float(n_rec_t) if n_rec_t is not None else 0.0,
                          value=abs(float(rec.fault[layout.FAULT_VALUE])), name=q.name, what=q.what, key=q.key)
    return code, msg


def _result(req: _Request, prob: Problem, grid: Grid, buf: Buffers, resolved, secs, wall, obs=None):
    rec = buf.records
    n = int(rec.info[layout.OUT_COUNT])
    t = rec.t[:n]
    v = rec.rows[:n]

    so = None if obs is None else obs["sampled"]
    fill_columns(v, t, so, *(obs["run"][:2] if obs is not None and "run" in obs else (None, None)))
    code, msg = _message(rec, prob.t_end, t[-1] if n else None)
    # never report success with non-finite output
    if code >= 0 and not np.all(np.isfinite(v)):
        bad = np.argwhere(~np.isfinite(v))[0]
        code = layout.STATUS_NONFINITE
        msg = f"stopped: a non-finite value in the output at t = {t[bad[0]]:.6g} s (column {bad[1]})"
    if grid.info.get("note"):  # a scheme's remark on the run (e.g. quasi-static: initial.z ignored)
        msg = f"{msg}; {grid.info['note']}"
    m = int(rec.z_info[layout.ZOUT_COUNT])
    sat, controller, bounds = req.loop.saturation, req.loop.feedback, req.bounds
    sim = dict(resolved.get("simulation", secs["simulation"]))
    sim.update({"t_end": prob.t_end, "scheme": req.scheme.name, "dt": "auto" if req.dt is None else req.dt,
                "nxi": req.nxi, "rtol": req.rtol, "output_dt": req.output_dt,
                "bound_beta": float(bounds[layout.BOUND_BETA]),
                "bound_r": float(bounds[layout.BOUND_R]), "bound_z": float(bounds[layout.BOUND_Z])})
    resolved = dict(resolved)
    resolved["simulation"] = sim
    if controller is not None:
        resolved["controller"] = {"gain": controller.gain.tolist(), "delay": controller.delay,
                                  "delay_initial": controller.delay_initial,
                                  "saturation": "none" if sat is None else sat}
    else:
        resolved["controller"] = {"delay": 0.0, "saturation": "none" if sat is None else sat}
    resolved["input"] = {k: (v_ if not isinstance(v_, np.ndarray) else v_.tolist())
                         for k, v_ in req.profile.describe().items()}
    desc = prob.initial.desc
    resolved["initial"] = {"beta": float(req.x0[0]), "r": float(req.x0[1]),
                           "z": desc if isinstance(desc, str) else _jsonable_z(desc)}
    stats = {"steps": int(rec.status[layout.ST_STEPS]), "irregular_steps": int(rec.status[layout.ST_IRREGULAR]),
             "wall_time_s": wall}
    if obs is not None:
        resolved["observer"] = obs["sampled"].describe()
    return SimulationResult(
        t=t, X=v[:, layout.REC_X], U=v[:, layout.REC_U], Fy=v[:, layout.REC_FY], alpha=v[:, layout.REC_ALPHA],
        norm=v[:, layout.REC_NORM],
        z1=v[:, layout.REC_Z1], t_z=rec.z_t[:m], xi=rec.xi, z=rec.z[:m], z_delta=rec.z_delta[:m],
        status=code, message=msg, t_end=prob.t_end, scheme=req.scheme.name, grid=grid.to_dict(),
        x_star=prob.x_star.copy(), version=__version__, config=resolved, stats=stats,
        vx=float(prob.model.params.vehicle.vx),
        X_hat=v[:, layout.REC_X_HAT])


def _jsonable_z(desc):
    out = []
    for s in desc:
        if callable(s):
            out.append("callable")
        else:
            a = np.asarray(s, dtype=float)
            out.append(float(a) if a.ndim == 0 else a.tolist())
    return out
