r"""The handling maneuvers: a whole test per call, full ODE-PDE beside the reduced model.

* :func:`step_maneuver`: ISO 7401 ramp-step (:func:`~singletrack.response.metrics.step_metrics`);
* :func:`frequency_maneuver`: ISO 7401 random (or swept) steer; the H1 estimate of the simulated
  signals (:func:`scipy.signal.csd`, :func:`scipy.signal.welch`, :func:`scipy.signal.coherence`)
  against the exact response of :func:`~singletrack.response.frequency.frequency_response`;
* :func:`sine_with_dwell_maneuver`: FMVSS 126: A from the equilibrium solver and from a slowly
  increasing steer, then the amplitude series 1.5A, 2A, … with the S5.2 metrics;
* :func:`steady_circle_maneuver`: ISO 4138 constant-speed or constant-radius steady cornering from
  the equilibrium solver, with the stability of each equilibrium (full spectrum and reduced).

Both models are runs of the run API (:func:`singletrack.simulation.prepare_run`) with the same
steering and loop: the full ODE-PDE by the default scheme, the reduced model (τ_z → 0,
``eq:X_deltaRed0``) by the registered ``quasi-static`` scheme. A run that only has to reach a
level (the slowly increasing steer of FMVSS 126, read where a_y first reaches 0.3 g) stops there
by a stop rule (:meth:`~singletrack.simulation.Run.until`). The loop (:func:`maneuver_loop`) is the config's
``[controller]`` unless the caller asks for the open loop: the maneuver is the driver's steering
U_ol(t) and the controller adds its feedback, U = U_ol + F X(t − δ_U) (``eq:controlLwX``), as in
``simulate``, ``spectrum`` and ``frequency``. Each driver returns a :class:`ManeuverResult`.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from ..config import Config, load_config
from ..control.laws import (
    RampStep,
    RandomSteer,
    SineWithDwell,
    SlowlyIncreasing,
    SweptSine,
    feedback_law,
    profile_from_config,
)
from ..control.resolve import Loop, resolve_loop
from ..errors import ConfigError
from ..linearization import linearize, zero_equilibrium
from ..model import SingleTrack
from ..params import DEFAULT_PRESET
from ..protocol import GriddedResult, json_attr, read_json_attr, tree_from_dataset, tree_to_dataset
from ..reduced import reduce, reduced_rhs
from ..simulation import StopRule, prepare_run
from ..spectra import spectrum
from ..steady import equilibrium
from .frequency import evaluate_response, frequency_response
from .metrics import (
    FMVSS126_LIMITS,
    LINEAR_TOLERANCE,
    G,
    crossing_time,
    sine_with_dwell_metrics,
    steady_circle_metrics,
    step_metrics,
)

__all__ = ["ManeuverResult", "MANEUVERS", "step_maneuver", "frequency_maneuver", "sine_with_dwell_maneuver",
           "steady_circle_maneuver", "h1_estimate", "fmvss126_amplitudes", "FMVSS126", "ManeuverLoop",
           "maneuver_loop"]

#: FMVSS 126 S7: test speed 80 km/h [m/s], SIS handwheel rate 13.5 °/s, sine frequency 0.7 Hz, dwell
#: 0.5 s, the series' last amplitude: max(6.5A, 270°) unless 6.5A > 300° (then 300°), the time the
#: yaw rate is followed after completion of steer [s]
FMVSS126 = {"speed": 80.0 / 3.6, "sis_rate_deg": 13.5, "frequency": 0.7, "dwell": 0.5, "final_factor": 6.5,
            "final_min_deg": 270.0, "cap_deg": 300.0, "step": 0.5, "first": 1.5, "after_cos": 1.75}


#: rest before a swept sine starts [s] (the run starts at rest, X = 0, z = 0)
SWEPT_REST = 0.5


@dataclass(frozen=True, init=False)
class ManeuverResult(GriddedResult):
    """Outcome of one maneuver: metrics of the full and the reduced model, and the runs.

    Attributes
    ----------
    name : str
        ``step``, ``frequency``, ``sine-with-dwell`` or ``steady-circle``.
    metrics : dict
        ``{"full": {...}, "reduced": {...}}`` plus maneuver-specific entries (units in ``units``).
    verdict_differs : list of str
        The metrics or verdicts on which the distributed tire (full model) and the reduced model
        disagree (pass/fail, stability), empty when they agree.
    runs : list
        The full model's :class:`~singletrack.results.SimulationResult` (empty for steady-circle).
    reduced_runs : list
        The reduced model's :class:`~singletrack.results.SimulationResult` (scheme ``quasi-static``).
    data : dict
        Arrays of the maneuver (e.g. the H1 estimate, the steady-circle sweep), the exact
        response, the SIS runs and the steering ``profile``; for the sine with dwell,
        ``driver_steering``: the driver's road-wheel steering [rad] at each run's samples (in
        closed loop the applied steering adds the feedback).
    status : int
        0 success; < 0 a run failed (``message`` says which; the metrics computed are kept).
    message : str
    wall_time : float
        [s].

    Notes
    -----
    Unlike the other results, ``status``, ``message`` and ``wall_time`` may also be given by
    position (after ``units``), as the maneuver drivers do. :meth:`save` writes everything in
    one netCDF file (:func:`~singletrack.protocol.tree_to_dataset`: the runs and the exact
    response as their own variables) and :meth:`load` rebuilds it, the runs, the exact response
    and the profile included (a loaded exact response has no ``linearization``).
    """

    name: str
    metrics: dict
    verdict_differs: list
    runs: list = field(default_factory=list, repr=False)
    reduced_runs: list = field(default_factory=list, repr=False)
    data: dict = field(default_factory=dict, repr=False)
    units: dict = field(default_factory=dict)
    wall_time: float = 0.0

    def __init__(self, name, metrics, verdict_differs, runs=None, reduced_runs=None, data=None, units=None,
                 status: int = 0, message: str = "ok", wall_time: float = 0.0):
        given = {"name": name, "metrics": metrics, "verdict_differs": verdict_differs,
                 "runs": [] if runs is None else runs, "reduced_runs": [] if reduced_runs is None else reduced_runs,
                 "data": {} if data is None else data, "units": {} if units is None else units,
                 "status": status, "message": message, "wall_time": wall_time}
        for k, v in given.items():
            object.__setattr__(self, k, v)

    def _payload(self) -> dict:
        return {"maneuver": self.name, "status": self.status, "success": self.success,
                "message": self.message, "metrics": self.metrics, "units": self.units,
                "verdict_differs": self.verdict_differs, "wall_time": self.wall_time}

    def to_xarray(self):
        """One dataset: the metrics, runs and data as a tree (:func:`~singletrack.protocol.tree_to_dataset`).

        Attributes: ``maneuver``, ``status``, ``message``, ``wall_time`` and ``profile`` (the
        steering profile's description, JSON; absent without one).
        """
        data = {k: v for k, v in self.data.items() if k != "profile"}
        attrs = {"title": "singletrack handling maneuver", "maneuver": self.name, "status": int(self.status),
                 "message": self.message, "wall_time": float(self.wall_time)}
        if self.data.get("profile") is not None:
            attrs["profile"] = json_attr(self.data["profile"].describe())
        return tree_to_dataset({"metrics": self.metrics, "verdict_differs": self.verdict_differs, "runs": self.runs,
                                "reduced_runs": self.reduced_runs, "data": data, "units": self.units}, attrs)

    @classmethod
    def from_xarray(cls, ds) -> "ManeuverResult":
        """The inverse of :meth:`to_xarray` (arrays as numpy arrays, the profile rebuilt from its description)."""
        a = ds.attrs
        t = tree_from_dataset(ds)
        data = dict(t["data"])
        if "profile" in a:
            data["profile"] = profile_from_config(read_json_attr(a["profile"]), "profile")
        return cls(str(a["maneuver"]), t["metrics"], t["verdict_differs"], t["runs"], t["reduced_runs"], data,
                   t["units"], int(a["status"]), str(a["message"]), float(a["wall_time"]))


# ------------------------------------------------------------------------------------------
# shared pieces
# ------------------------------------------------------------------------------------------


def _ay(model, Fy):
    """a_y = v_x(β' + r) = −(F_y1 + F_y2)/m (``eq:rigid``) [m/s²], of axle forces (..., 2)."""
    Fy = np.asarray(Fy)
    return -(Fy[..., 0] + Fy[..., 1]) / model.params.vehicle.m


class _LateralAccelerationReaches(StopRule):
    """Stop rule: a_y (:func:`_ay`) has reached ``level`` [m/s²] (from below for a level > 0), the
    test of :func:`~singletrack.response.metrics.crossing_time`."""

    name = "lateral acceleration reached"

    def __init__(self, model, level: float):
        self.model, self.level = model, float(level)
        self.sign = np.sign(self.level) if self.level != 0 else 1.0

    def __call__(self, record) -> bool:
        return bool(self.sign * _ay(self.model, record.Fy) >= self.sign * self.level)


class ManeuverLoop(Loop):
    r"""Deprecated: the loop of a maneuver is a :class:`singletrack.control.resolve.Loop`.

    ``ManeuverLoop(gain, delay, saturation, source)`` is ``Loop.of(gain, delay, saturation, source)``
    (with a :class:`DeprecationWarning`); :func:`maneuver_loop` returns a ``Loop``.
    :func:`singletrack.simulation.simulate` applies
    :math:`U(t) = U_{ol}(t) + F\,(X(t - \delta_U) - X^*)` (``eq:controlLwX``) with X* = 0 (a
    maneuver profile is not a constant U*), so the driver's steering U_ol is the maneuver and the
    controller adds its feedback.
    """

    def __init__(self, gain=None, delay: float = 0.0, saturation=None, source: str = "open loop"):
        warnings.warn("ManeuverLoop is deprecated; use singletrack.control.resolve.Loop.of(gain, delay, saturation, "
                      "source)", DeprecationWarning, stacklevel=2)
        base = Loop.of(None if gain is None else np.asarray(gain, dtype=float), delay, saturation, source)
        for f in fields(Loop):
            object.__setattr__(self, f.name, getattr(base, f.name))


def maneuver_loop(cfg, model, *, open_loop: bool = False, gain=None, poles=None, delay=None) -> Loop:
    """The loop of a maneuver: the config's ``[controller]`` (as ``simulate``, ``spectrum`` and
    ``frequency`` read it) unless ``open_loop``; ``gain``/``poles``/``delay`` override it
    (:func:`singletrack.control.resolve.resolve_loop`, poles placed at straight running of ``model``).
    """

    loop = resolve_loop(cfg["controller"], model, open_loop=open_loop, gain=gain, poles=poles, delay=delay,
                        equilibrium=zero_equilibrium(model))
    return Loop.of(loop.gain, loop.delay, loop.saturation, loop.source)


def _loop_of(cfg, model, loop):
    """A :class:`~singletrack.control.resolve.Loop` from ``loop``: None → :func:`maneuver_loop` of the
    config, a dict → its keywords."""
    if isinstance(loop, Loop):
        return loop
    return maneuver_loop(cfg, model, **(loop or {}))


def _run_pair(model, profile, t_end, loop: Loop, output_dt=1e-3, stop=None):
    """The full ODE-PDE and the reduced model (scheme ``quasi-static``) under the same steering and loop.

    Both are runs from rest (X = 0, z = 0) of :func:`singletrack.simulation.prepare_run`: the
    default scheme for the full model, the registered ``quasi-static`` scheme (``eq:X_deltaRed0``,
    τ_z → 0, the steady force F̂(α(t))) for the reduced one, with the same input, feedback, delay
    and saturation. A run whose |β| passes ``simulation.bound_beta`` (the vehicle spins) stops
    there with a status and keeps what it computed. ``stop``: a function of the model giving a
    stop rule (:class:`~singletrack.simulation.StopRule`), a new one per run, tested on every sample.
    """
    full = _sim(model, profile, t_end, loop, output_dt, stop=stop)
    red = _sim(model, profile, t_end, loop, output_dt, scheme="quasi-static", stop=stop)
    return full, red


def _sim(model, profile, t_end, loop: Loop, output_dt=1e-3, scheme=None, stop=None):
    """One run of the maneuver (:func:`_run_pair`): to ``t_end``, or until the rule ``stop(model)`` holds."""
    with prepare_run(model, t_end=t_end, scheme=scheme, x0=(0.0, 0.0), z0=[0.0, 0.0], inputs=profile,
                     controller=None, gain=loop.gain, poles=None, delay=loop.delay,
                     saturation="none" if loop.saturation is None else loop.saturation, output_dt=output_dt) as run:
        if stop is None:
            run.advance()
        else:
            run.until(stop(model))
    return run.result()


def _driver_steering(profile, t):
    """The maneuver's open-loop steering δ1(t) [rad] at the samples ``t`` (the applied steering
    of a closed-loop run adds the feedback)."""
    return np.array([profile.value(float(x))[0] for x in t])


def _status(*runs):
    """(worst status, message) of some runs; ``"ok"`` when every run completed."""
    status = min(r.status for r in runs)
    msg = "; ".join(f"{'reduced' if r.scheme == 'quasi-static' else 'full'} model: {r.message}"
                    for r in runs if r.status < 0)
    return status, msg or "ok"


def _slowest_time(model, eq=None, key: str = "--lateral-acceleration", value=None,
                  loop: Loop | None = None) -> float:
    """1/|Re λ| of the slowest eigenvalue at α = 0 (and at ``eq``) [s]: the settling time scale.

    Open loop: the reduced eigenvalues (:func:`singletrack.reduced.reduce`). Closed loop: the
    rightmost eigenvalue of the full spectrum with the gain and the delay
    (:func:`singletrack.spectra.spectrum`; the reduced model with a delay is itself a delay equation).
    Raises ConfigError when either point is unstable (the test has no steady state):
    naming ``vehicle.vx`` for straight running, ``key`` (given ``value``) for the operating point ``eq``.
    """

    closed = loop is not None and loop.closed
    points = [("vehicle.vx", model.params.vehicle.vx, zero_equilibrium(model), "straight running")]
    if eq is not None:
        ay = float(eq.X[1]) * model.params.vehicle.vx
        points.append((key, ay if value is None else value, eq, f"the steady turn at a_y = {ay:.4g} m/s²"))
    slowest = 0.0
    for path, value, e, where in points:
        if closed:
            sp = spectrum(model, e, gain=loop.gain, delay=loop.delay, count=2, throw=False)
            re, which = float(sp.max_real), f"the closed loop (F from {loop.source}, δ_U = {loop.delay:g} s)"
        else:
            re, which = float(np.max(reduce(model, e).eigenvalues.real)), "the reduced model in open loop"
        if not (re < 0):
            raise ConfigError(path, value, "an operating point that is stable" + (" in closed loop" if closed
                                                                                  else " in open loop"),
                              f"At v_x = {model.params.vehicle.vx:g} m/s {which} of {where} has an "
                              f"eigenvalue with Re λ = {re:.4g} ≥ 0 1/s: a handling test of an unstable vehicle "
                              "has no steady state. Lower the speed or the lateral acceleration"
                              + ("." if closed else ", or run it with a controller (--gain/--poles)."))
        slowest = max(slowest, 1.0 / abs(re))
    return slowest


def _config(cfg) -> Config:
    """The maneuver's config: a :class:`~singletrack.config.Config`, a TOML path, or None (the default preset)."""
    if cfg is None:
        return load_config(preset=DEFAULT_PRESET)
    if isinstance(cfg, (str, Path)):
        return load_config(cfg)
    if not isinstance(cfg, Config):
        raise ConfigError("cfg", type(cfg).__name__, "a Config (singletrack.load_config), a TOML path, or None "
                          "(the paper preset)", "A maneuver reads the vehicle and its [controller] from a config.")
    return cfg


def _model(cfg, speed):

    p = cfg.params if speed is None else cfg.params.with_vx(float(speed))
    return SingleTrack(p)


def _check_amplitude(delta, saturation, what="the steering amplitude"):
    lim = math.pi / 2 if saturation is None else float(saturation)
    if not (math.isfinite(delta) and abs(delta) <= lim):
        raise ConfigError("--amplitude", delta, f"{what} within ±{lim:.6g} rad of road-wheel steering"
                          + (" (controller.saturation)" if saturation is not None else ""),
                          "Lower the amplitude (handwheel degrees / vehicle.steering_ratio) or raise the limit.")


# ------------------------------------------------------------------------------------------
# ISO 7401 step
# ------------------------------------------------------------------------------------------


def _closed_loop_equilibrium(model, U_ol, loop: Loop):
    """The steady state of the loop under a constant driver steering U_ol, X* = 0 feedback target:
    the equilibrium (:func:`singletrack.steady.equilibrium`) of the applied steering U_ol + F X, with X
    the root (:func:`scipy.optimize.root`) of the reduced right-hand side ``eq:X_deltaRed0``
    (equilibria of the full and of the reduced model coincide)."""
    from scipy.optimize import root


    U_ol = np.asarray(U_ol, dtype=float)
    if not loop.closed:
        return equilibrium(model, U=U_ol)
    sol = root(lambda X: reduced_rhs(model, X, feedback_law(U_ol, loop.gain, X)), np.zeros(2), method="hybr",
               tol=1e-14)
    return equilibrium(model, U=feedback_law(U_ol, loop.gain, sol.x))


def step_maneuver(cfg, *, delta=None, lateral_acceleration: float = 4.0, rise_time: float = 0.1, t0: float = 0.2,
                  t_end=None, speed=None, loop=None) -> ManeuverResult:
    """ISO 7401 ramp-step of the full and the reduced model, in open or closed loop.

    Parameters
    ----------
    cfg : Config
    delta : float, optional
        The driver's road-wheel steering of the step [rad]; default: the steering that holds the
        steady ``lateral_acceleration`` (ISO 7401 asks for a steady a_y of 4 m/s²); in closed
        loop that is the equilibrium's steering minus the feedback's share, δ* − (F X*)₁.
    rise_time : float
        Ramp time of the step [s] (ISO 7401: 0.08 to 0.2 s).
    t0 : float
        Start of the ramp [s].
    t_end : float, optional
        Run length [s]; default t0 + rise_time + 14 × the slowest time constant (settled
        to e⁻¹⁴ ≈ 1e-6).
    speed : float, optional
        v_x [m/s] (default the config's).
    loop : Loop or dict, optional
        The steering loop (:func:`maneuver_loop`); default: the config's ``[controller]``; a dict
        holds :func:`maneuver_loop`'s keywords (``{"open_loop": True}``).
    """
    cfg = _config(cfg)

    wall = time.perf_counter()
    model = _model(cfg, speed)
    lp = _loop_of(cfg, model, loop)
    F = np.zeros((2, 2)) if lp.gain is None else lp.gain
    if delta is None:
        eq = equilibrium(model, lateral_acceleration=float(lateral_acceleration))
        if not eq.success:
            raise ConfigError("--lateral-acceleration", lateral_acceleration, "a steady lateral acceleration the "
                              "tires can deliver", eq.message)
        U_ol = np.asarray(eq.U, dtype=float) - F @ np.asarray(eq.X, dtype=float)
        key, value = "--lateral-acceleration", lateral_acceleration
    else:
        U_ol = np.array([float(delta), 0.0])
        eq = _closed_loop_equilibrium(model, U_ol, lp)
        key, value = "--amplitude", math.degrees(delta) * model.params.vehicle.steering_ratio
    tau = _slowest_time(model, eq if eq.success else None, key, value, lp)
    delta = float(U_ol[0])
    _check_amplitude(max(abs(delta), float(np.max(np.abs(eq.U)))) if eq.success else delta, lp.saturation)
    prof = RampStep(delta, float(U_ol[1]), rise_time, t0)
    t_end = t0 + rise_time + 14.0 * tau if t_end is None else float(t_end)
    run, red = _run_pair(model, prof, t_end, lp)
    full_m = step_metrics(run.t, _driver_steering(prof, run.t), run.r, _ay(model, run.Fy), run.beta)
    red_m = step_metrics(red.t, _driver_steering(prof, red.t), red.r, _ay(model, red.Fy), red.beta)
    st = evaluate_response(linearize(model, gain=lp.gain, delay=lp.delay), np.zeros(1))
    lin_gain = float(st["r"][0, 0].real)
    status, msg = _status(run, red)
    metrics = {"full": full_m, "reduced": red_m, "exact_zero_frequency_yaw_rate_gain": lin_gain,
               "delta": float(delta), "delta_handwheel_deg": math.degrees(delta) * model.params.vehicle.steering_ratio,
               "vx": model.params.vehicle.vx, "rise_time": rise_time, "t_end": t_end, **lp.describe()}
    units = {"t50": "s", "response_time_*": "s", "peak_response_time_*": "s", "overshoot_*": "-", "r_ss": "rad/s",
             "ay_ss": "m/s^2", "beta_ss": "rad", "yaw_rate_gain": "1/s", "lateral_acceleration_gain": "m/s^2/rad",
             "tb_factor": "s deg", "delta": "rad", "delta_ss": "rad", "peak_r": "rad/s", "peak_ay": "m/s^2",
             "delta_handwheel_deg": "deg", "vx": "m/s", "rise_time": "s", "t_end": "s",
             "exact_zero_frequency_yaw_rate_gain": "1/s"}
    return ManeuverResult("step", metrics, [], [run], [red], {"profile": prof}, units, status, msg,
                          time.perf_counter() - wall)


# ------------------------------------------------------------------------------------------
# ISO 7401 random / swept steer: H1 estimate against the exact response
# ------------------------------------------------------------------------------------------


def h1_estimate(x, y, fs: float, nperseg: int, window="boxcar"):
    """H1 = P_xy / P_xx and the coherence: :func:`scipy.signal.csd`, :func:`~scipy.signal.welch`,
    :func:`~scipy.signal.coherence`.

    Returns (f [Hz], H1, coherence).
    """
    from scipy import signal

    kw = dict(fs=fs, window=window, nperseg=nperseg, noverlap=0, detrend=False)
    f, pxy = signal.csd(x, y, **kw)
    _, pxx = signal.welch(x, **kw)
    _, coh = signal.coherence(x, y, **kw)
    with np.errstate(divide="ignore", invalid="ignore"):
        H = np.where(pxx > 0, pxy / np.where(pxx > 0, pxx, 1.0), np.nan)
    return f, H, coh


def frequency_maneuver(cfg, *, amplitude: float = 1e-5, kind: str = "random", band=(0.05, 2.5), period: float = 20.0,
                       periods: int | None = None, f_max: float = 2.0, seed: int = 0, speed=None,
                       loop=None) -> ManeuverResult:
    r"""ISO 7401 random (or swept) steer: the response estimated from the simulated signals against the exact one.

    Parameters
    ----------
    amplitude : float
        Peak road-wheel steering [rad]; small (default 1e-5 rad) for the linear regime: with
        ε = 0 the steady force F̂(α) ≈ C̃α(1 − σ̄0|α|/(3μ)) has a kink in its slope at α = 0, so its
        nonlinearity is first order in the amplitude (about 0.2 % at 1e-5 rad and 50 m/s for the
        paper's car, whose gains near the critical speed amplify it).
    kind : {"random", "swept"}
        Periodic random-phase multisine (:class:`~singletrack.control.laws.RandomSteer`, no leakage
        over whole periods; H1 averaged over ``periods`` periods, with the coherence), or a linear
        swept sine (:class:`~singletrack.control.laws.SweptSine`, max(60 s, 20/f_low) long, from
        rest after :data:`SWEPT_REST` s and followed by 12 τ_slowest of decay): one transient record
        whose discrete Fourier transforms give H = Y/X on every line 1/T of the band (the record is
        zero at both ends, so neither a window nor averaging is needed; ``min_coherence`` is None).
    band : (f_low, f_high)
        Excited band [Hz].
    period : float
        Multisine period [s]: the estimate's frequency resolution is 1/period.
    periods : int, optional
        Periods averaged (default 3); before them the run settles for
        ⌈12 τ_slowest / period⌉ + 1 periods (fade-in included), and one period fades out.
    f_max : float
        Highest frequency compared [Hz] (ISO 7401 asks for at least 2 Hz).
    loop : Loop or dict, optional
        The steering loop (:func:`maneuver_loop`; default the config's ``[controller]``). In
        closed loop the estimate is taken from the driver's steering U_ol(t) (the maneuver, not
        the applied steering, which adds the feedback) to the outputs, and compared with the
        closed-loop exact response (``frequency_response(..., gain=F, delay=δ_U)``).
    """
    cfg = _config(cfg)

    wall = time.perf_counter()
    model = _model(cfg, speed)
    lp = _loop_of(cfg, model, loop)
    _check_amplitude(amplitude, lp.saturation)
    if not (isinstance(band, (tuple, list)) and len(band) == 2):
        raise ConfigError("--band", band, "two frequencies F_LOW F_HIGH [Hz]")
    tau = _slowest_time(model, loop=lp)
    n_settle = int(math.ceil(12.0 * tau / period)) + 1
    n_avg = 3 if periods is None else int(periods)
    if n_avg < 1:
        raise ConfigError("--periods", periods, "an integer ≥ 1")
    dt_out = 1e-3
    fs = 1.0 / dt_out
    if kind == "random":
        duration = (n_settle + n_avg + 1) * period
        prof = RandomSteer(float(amplitude), 0.0, band[0], band[1], duration, period, seed, 0.0)
        t_end = duration
        a, b = n_settle * period, (n_settle + n_avg) * period
        nper, window = int(round(period * fs)), "boxcar"
    elif kind == "swept":
        # one transient record from rest to rest: the sweep, then 12 τ for the response to decay,
        # so that the record's Fourier transforms give H = Y/X with neither window nor leakage
        duration = max(60.0, 20.0 / band[0])
        prof = SweptSine(float(amplitude), 0.0, band[0], band[1], duration, SWEPT_REST)
        t_end = prof.t0 + duration + 12.0 * tau
        a, b = 0.0, t_end
        nper, window = int(round(t_end * fs)), "boxcar"
    else:
        raise ConfigError("--kind", kind, "'random' or 'swept'")
    run = _sim(model, prof, t_end, lp, dt_out)
    status, msg = _status(run)
    sel = (run.t >= a - 1e-9) & (run.t < b - 1e-9)
    x = run.U[sel, 0] if not lp.closed else _driver_steering(prof, run.t[sel])
    outs = {"r": run.r[sel], "ay": _ay(model, run.Fy)[sel], "beta": run.beta[sel]}
    f, H_r, coh_r = h1_estimate(x, outs["r"], fs, min(nper, x.size), window)
    lines = (f >= band[0] - 1e-9) & (f <= min(f_max, band[1]) + 1e-9) & (f > 0)
    if kind == "random":
        exc = np.zeros(f.size, dtype=bool)
        for fk in prof.frequencies:
            exc |= np.abs(f - fk) < 1e-6
        lines &= exc
    fl = f[lines]
    exact = frequency_response(model, omega=2 * math.pi * fl, gain=lp.gain, delay=lp.delay, outputs=("beta", "r", "ay"))
    per = {"f": fl}
    worst = {}
    for name, y in outs.items():
        _, H, coh = h1_estimate(x, y, fs, min(nper, x.size), window)
        if kind == "swept":
            coh = np.full(f.shape, np.nan)  # one record: the coherence is 1 by construction, not a check
        Hf, Hr = exact.full[name][0], exact.reduced[name][0]
        gain_err = np.abs(H[lines]) / np.abs(Hf) - 1.0
        ph_err = np.degrees(np.angle(H[lines] / Hf))
        per[name] = {"H1": H[lines], "exact_full": Hf, "exact_reduced": Hr, "coherence": coh[lines],
                     "gain_error": gain_err, "phase_error_deg": ph_err,
                     "reduced_gain_difference": np.abs(Hr) / np.abs(Hf) - 1.0,
                     "reduced_phase_difference_deg": np.degrees(np.angle(Hr / Hf))}
        worst[name] = {"max_abs_gain_error": float(np.max(np.abs(gain_err))) if fl.size else None,
                       "max_abs_phase_error_deg": float(np.max(np.abs(ph_err))) if fl.size else None,
                       "min_coherence": float(np.min(coh[lines])) if fl.size and kind == "random" else None,
                       "reduced_max_abs_gain_difference": float(np.max(np.abs(per[name]["reduced_gain_difference"]))),
                       "reduced_max_abs_phase_difference_deg":
                           float(np.max(np.abs(per[name]["reduced_phase_difference_deg"])))}
    metrics = {"full": worst, "reduced": {k: {"max_abs_gain_difference_to_full": v["reduced_max_abs_gain_difference"],
                                              "max_abs_phase_difference_to_full_deg":
                                                  v["reduced_max_abs_phase_difference_deg"]}
                                          for k, v in worst.items()},
               "per_frequency": {k: (v if k == "f" else {kk: vv for kk, vv in v.items()
                                                         if kk in ("gain_error", "phase_error_deg", "coherence")})
                                 for k, v in per.items()},
               "f_max": f_max, "band": list(band), "amplitude": amplitude, "kind": kind, "vx": model.params.vehicle.vx,
               "lines": int(fl.size), "averaged_periods": n_avg if kind == "random" else None,
               "analysis_window": [a, b], **lp.describe()}
    units = {"f": "Hz", "gain_error": "-", "phase_error_deg": "deg", "coherence": "-", "amplitude": "rad"}
    return ManeuverResult("frequency", metrics, [], [run], [], {"per_frequency": per, "exact": exact, "profile": prof},
                          units, status, msg, time.perf_counter() - wall)


# ------------------------------------------------------------------------------------------
# FMVSS 126 sine with dwell
# ------------------------------------------------------------------------------------------


def fmvss126_amplitudes(A_deg: float) -> list[float]:
    """The series' handwheel amplitudes [°]: 1.5A, 2A, … in steps of 0.5A up to the final run.

    FMVSS 126 S7.9.4: the final run is the greater of 6.5A and 270°, unless 6.5A > 300°, when
    it is 300° (no run beyond it).
    """
    c = FMVSS126
    final = max(c["final_factor"] * A_deg, c["final_min_deg"])
    if c["final_factor"] * A_deg > c["cap_deg"]:
        final = c["cap_deg"]
    amps, k = [], c["first"]
    while k * A_deg < final - 1e-9:
        amps.append(k * A_deg)
        k += c["step"]
    amps.append(final)
    return amps


#: the relative gap between the two A's of FMVSS 126 above which the series is flagged
A_GAP_FLAG = 0.10

#: where the sine-with-dwell series takes A from: the regulation's slowly increasing steer, or the
#: equilibrium solver's steady 0.3 g turn
A_SOURCES = ("slowly-increasing", "equilibrium")


def sine_with_dwell_maneuver(cfg, *, speed=None, amplitudes=None, t0: float = 0.2,
                             max_runs: int | None = None, loop=None,
                             a_source: str = "slowly-increasing") -> ManeuverResult:
    """FMVSS 126 sine with dwell, the whole amplitude series, full and reduced model.

    1. A (S7.6): the handwheel angle at which a slowly increasing steer (13.5 °/s at the
       handwheel) first reaches a_y = 0.3 g, on the full model: the regulation's A, used for the
       series by default. Beside it the angle of a steady 0.3 g turn from the equilibrium solver
       (:func:`singletrack.steady.equilibrium`; in closed loop the driver's share δ* − (F X*)₁).
       A gap above :data:`A_GAP_FLAG` between them is flagged (``A_gap_flagged``, status 1 and a
       warning): the ramp is not slow enough for the vehicle to follow it quasi-statically.
    2. The runs 1.5A, 2A, … (:func:`fmvss126_amplitudes`) of the sine with dwell (0.7 Hz, 0.5 s),
       each followed 1.75 s past the completion of steer, with the S5.2 metrics
       (:func:`~singletrack.response.metrics.sine_with_dwell_metrics`).

    Parameters
    ----------
    speed : float, optional
        v_x [m/s]; default the standard's 80 km/h.
    amplitudes : sequence of float, optional
        Handwheel amplitudes [°] instead of the standard's series.
    max_runs : int, optional
        Stop the series after this many runs.
    loop : Loop or dict, optional
        The steering loop (:func:`maneuver_loop`; default the config's ``[controller]``): FMVSS 126
        certifies the vehicle with its stability control active.
    a_source : {"slowly-increasing", "equilibrium"}
        The A of the series: the slowly increasing steer's (the regulation's; the equilibrium's
        when the ramp never reaches 0.3 g, with a note) or the equilibrium solver's.
    """
    cfg = _config(cfg)
    if a_source not in A_SOURCES:
        raise ConfigError("a_source", a_source, " or ".join(repr(a) for a in A_SOURCES))

    wall = time.perf_counter()
    c = FMVSS126
    model = _model(cfg, c["speed"] if speed is None else speed)
    lp = _loop_of(cfg, model, loop)
    _slowest_time(model, loop=lp)
    ratio = model.params.vehicle.steering_ratio
    eq = equilibrium(model, lateral_acceleration=0.3 * G)
    if not eq.success:
        raise ConfigError("vehicle", "0.3 g", "a vehicle that can hold a steady 0.3 g turn", eq.message)
    F = np.zeros((2, 2)) if lp.gain is None else lp.gain
    d_A = float(eq.U[0] - (F @ np.asarray(eq.X, dtype=float))[0])
    A_eq = math.degrees(d_A) * ratio
    # slowly increasing steer up to twice the equilibrium's angle
    rate = math.radians(c["sis_rate_deg"]) / ratio
    d_max = 2.0 * abs(d_A)
    sis = SlowlyIncreasing(d_max, 0.0, rate, t0)
    # each run ends at the first sample with a_y ≥ 0.3 g: the crossing A is read at lies before it
    sis_run, sis_red = _run_pair(model, sis, t0 + d_max / rate, lp, 1e-2,
                                 stop=lambda m: _LateralAccelerationReaches(m, 0.3 * G))

    def a_sis(run):
        t03 = crossing_time(run.t, _ay(model, run.Fy), 0.3 * G)
        return None if t03 is None else math.degrees(float(sis.value(t03)[0])) * ratio

    A_sis, A_sis_red = a_sis(sis_run), a_sis(sis_red)
    notes = []
    gap = None if A_sis is None else A_sis / A_eq - 1.0
    if a_source == "slowly-increasing" and A_sis is not None:
        A, a_from = A_sis, "slowly increasing steer (full model)"
    else:
        A, a_from = A_eq, "equilibrium solver (steady 0.3 g turn)"
        if a_source == "slowly-increasing":
            notes.append("the slowly increasing steer never reached 0.3 g: A from the equilibrium solver")
    flagged = gap is not None and abs(gap) > A_GAP_FLAG
    if flagged:
        notes.append(f"A of the slowly increasing steer {A_sis:.4g}° and of the steady 0.3 g turn {A_eq:.4g}° "
                     f"differ by {100 * gap:+.1f} % (more than {100 * A_GAP_FLAG:.0f} %): the series uses "
                     f"A = {A:.4g}° ({a_from})")
    amps = fmvss126_amplitudes(A) if amplitudes is None else [float(a) for a in amplitudes]
    planned = len(amps)
    if max_runs is not None:
        amps = amps[: int(max_runs)]
    complete = len(amps) == planned
    for a in amps:
        _check_amplitude(math.radians(a) / ratio, lp.saturation, f"the sine-with-dwell amplitude {a:.4g}° (handwheel)")
    rows_full, rows_red, runs, reds, drivers = [], [], [], [], []
    status, msgs = 0, []
    unit = SineWithDwell(1.0, 0.0, c["frequency"], c["dwell"], t0)
    t_end = unit.t_cos + c["after_cos"] + 0.05
    for a in amps:
        d = math.radians(a) / ratio
        prof = SineWithDwell(d, 0.0, c["frequency"], c["dwell"], t0)
        run, red = _run_pair(model, prof, t_end, lp, 1e-3)
        kw = dict(t_bos=t0, t_cos=prof.t_cos, t_reversal=prof.t_reversal, amplitude_ratio=a / A)
        for res, rows in ((run, rows_full), (red, rows_red)):
            try:
                row = sine_with_dwell_metrics(res.t, res.r, res.path[:, 2], **kw)
            except ValueError as e:
                row = {"pass": False, "error": str(e)}
            if res.status < 0:
                row.update({"pass": False, "run_status": res.status, "run_message": res.message})
            row.update({"amplitude_deg": a, "amplitude_over_A": a / A, "delta_rad": d})
            rows.append(row)
        for res, which in ((run, "full"), (red, "reduced")):
            if res.status < 0:  # each run's own message is in its row (run_message)
                msgs.append(f"{a:.4g}° {which} at t = {res.t[-1]:.4g} s" if res.t.size else f"{a:.4g}° {which}")
        runs.append(run)
        reds.append(red)
        drivers.append(_driver_steering(prof, run.t))
    differs = [f"{a:.4g}° ({'pass' if f['pass'] else 'fail'} full, {'pass' if r['pass'] else 'fail'} reduced)"
               for a, f, r in zip(amps, rows_full, rows_red, strict=True) if f["pass"] != r["pass"]]
    metrics = {
        "A_deg": A, "A_source": a_from, "A_equilibrium_deg": A_eq, "A_slowly_increasing_deg": A_sis,
        "A_slowly_increasing_reduced_deg": A_sis_red, "A_relative_difference": gap,
        "A_gap_flag_level": A_GAP_FLAG, "A_gap_flagged": flagged,
        "vx": model.params.vehicle.vx, "steering_ratio": ratio, "amplitudes_deg": amps,
        "limits": dict(FMVSS126_LIMITS), "t_bos": t0, "t_cos": unit.t_cos, **lp.describe(),
        # a series cut short (max_runs) has no verdict: None, said "incomplete"
        "full": {"runs": rows_full, "pass": all(r["pass"] for r in rows_full) if complete else None},
        "reduced": {"runs": rows_red, "pass": all(r["pass"] for r in rows_red) if complete else None},
        "complete": complete, "runs_planned": planned,
    }
    units = {"A_deg": "deg (handwheel)", "amplitude_deg": "deg (handwheel)", "peak_yaw_rate": "rad/s",
             "ratio_1_00": "-", "ratio_1_75": "-", "lateral_displacement": "m", "vx": "m/s"}
    msg = "ok" if not msgs else ("some runs stopped early (a spin or a divergence; each run's message in its row): "
                                 + ", ".join(msgs))
    if not complete:
        status = max(status, 1)  # a success with a remark: every run is right, the series is not whole
        msg = (f"incomplete: {len(amps)} of the series' {planned} amplitudes (max_runs = {max_runs}); FMVSS 126 "
               f"passes or fails only on the whole series" + ("" if msg == "ok" else f"; {msg}"))
    if notes:
        status = max(status, 1) if status >= 0 else status
        for n_ in notes:
            warnings.warn(n_, stacklevel=2)
        msg = "; ".join(notes) if msg == "ok" else f"{msg}; " + "; ".join(notes)
    return ManeuverResult("sine-with-dwell", metrics, differs, runs, reds,
                          {"sis": sis_run, "sis_reduced": sis_red, "amplitudes": amps,
                           "driver_steering": drivers}, units, status, msg,
                          time.perf_counter() - wall)


# ------------------------------------------------------------------------------------------
# ISO 4138 steady-state circular driving
# ------------------------------------------------------------------------------------------


def steady_circle_maneuver(cfg, *, radius=None, speed=None, n: int = 40, stability: bool = True,
                           steer=None) -> ManeuverResult:
    r"""ISO 4138 steady-state circular driving from the equilibrium solver, up to the friction limit.

    Three methods: constant speed (default: the config's v_x, a_y swept), constant radius
    ``radius`` [m] (v_x swept, a_y = v_x²/R), or constant steer angle ``steer`` [rad of road-wheel
    steering] (v_x swept in ``n`` equal steps up to ``speed``, default the config's v_x; the
    equilibrium of the fixed steering at each speed, a_y = v_x r, until the solver finds none or
    a_y stops growing). At each point the equilibrium (steering, sideslip, slip angles) is solved
    exactly; equilibria are the same for the full and the reduced model (the steady tire is the
    quasi-static one), their **stability** is not: each point carries the verdict of the full
    spectrum (:func:`singletrack.spectra.spectrum`) and of the reduced eigenvalues. With a
    constant steer angle dδ/da_y = 0, so the understeer gradient is −d(l/R)/da_y (the same
    definition, :func:`~singletrack.response.metrics.steady_circle_metrics`).
    """
    cfg = _config(cfg)

    wall = time.perf_counter()
    base = _model(cfg, speed)
    v0 = base.params.vehicle
    l = v0.l1 + v0.l2
    # the axle forces are bounded by 2μF_z (eq:functionPhi), so a_y ≤ 2 max μ (F_z1 + F_z2)/m
    mu_max = max(float(np.max(ax.mu.value(np.linspace(0.0, math.pi / 2, 64), v0.vx))) for ax in base.axles)
    ay_cap = 2.0 * mu_max * sum(ax.Fz for ax in base.axles) / v0.m
    if isinstance(n, bool) or not isinstance(n, int) or n < 3:
        raise ConfigError("--points", n, "an integer ≥ 3")
    if radius is not None and steer is not None:
        raise ConfigError("--radius/--steer", {"radius": radius, "steer": steer},
                          "one method: constant radius (--radius) or constant steer angle (--steer)")
    if radius is not None and not (isinstance(radius, (int, float)) and math.isfinite(radius) and radius > 0):
        raise ConfigError("--radius", radius, "a radius > 0 [m]")
    if steer is not None:
        steer = float(steer)
        if not (math.isfinite(steer) and steer != 0.0):
            raise ConfigError("--steer", steer, "a nonzero steering angle (handwheel degrees / vehicle.steering_ratio)")
        _check_amplitude(steer, _loop_of(cfg, base, {"open_loop": True}).saturation, "the constant steer angle")
    ays = np.linspace(0.0, ay_cap, int(n) + 1)[1:]
    speeds = np.linspace(0.0, v0.vx, int(n) + 1)[1:]
    def solve(p):
        """(model, equilibrium, a_y) at the sweep's parameter ``p``: the speed with a constant steer
        angle, else a_y."""
        if steer is not None:
            model = _model(cfg, float(p))
            eq = equilibrium(model, U=[steer, 0.0])
            return model, eq, float(eq.X[1]) * model.params.vehicle.vx
        model = base if radius is None else _model(cfg, math.sqrt(p * radius))
        return model, equilibrium(model, lateral_acceleration=float(p)), float(p)

    def max_real(p, full_model: bool) -> float:
        """max Re λ of the full (spectrum) or the reduced model at the steady turn of ``p``."""
        model, eq, _ = solve(p)
        if not eq.success:
            return math.nan
        if full_model:
            return float(spectrum(model, eq, count=2, throw=False).max_real)
        return float(np.max(reduce(model, eq).eigenvalues.real))

    rows = []
    for k in range(int(n)):
        model, eq, ay = solve(speeds[k] if steer is not None else ays[k])
        if steer is not None and eq.success:
            # the branch of the steering's sign, a_y growing with the speed; the solver may land on
            # another branch (a spin, a_y of the other sign) past the limit
            if math.copysign(1.0, steer) * ay <= (math.copysign(1.0, steer) * rows[-1]["ay"] if rows else 0.0):
                break
        if not eq.success:
            break
        red = reduce(model, eq)
        row = {"ay": float(ay), "vx": model.params.vehicle.vx, "delta": float(eq.U[0]), "beta": float(eq.X[0]),
               "r": float(eq.X[1]), "alpha1": float(eq.alpha[0]), "alpha2": float(eq.alpha[1]),
               "reduced_stable": bool(red.hurwitz), "reduced_max_real": float(np.max(red.eigenvalues.real))}
        if stability:
            sp = spectrum(model, eq, count=2, throw=False)
            row["full_verdict"] = sp.verdict
            row["full_stable"] = sp.verdict == "stable"
            row["full_max_real"] = float(sp.max_real)
        rows.append(row)
    if len(rows) < 3:
        raise ConfigError("steady-circle", len(rows), "at least three converged steady turns",
                          "Lower the speed or check the friction coefficients.")
    A = {k: np.array([r_[k] for r_ in rows]) for k in ("ay", "vx", "delta", "beta", "r")}
    # the gradients: on the stable branch (never across a fold), in its linear range, beside l·K
    stable_key = "full_stable" if stability else "reduced_stable"
    stable = np.array([r_[stable_key] for r_ in rows])
    fit = None if steer is not None else _gradient_points(cfg, base, rows, stable, radius)
    C0 = zero_equilibrium(base).C
    lK = v0.m * (v0.l2 * C0[1] - v0.l1 * C0[0]) / (l * C0[0] * C0[1])
    full = steady_circle_metrics(A["ay"], A["delta"], A["beta"], A["r"], vx=A["vx"],
                                 steering_ratio=v0.steering_ratio, l=l, stable=stable, fit=fit, linear_gradient=lK)
    param = "vx" if steer is not None else "ay"
    if steer is None:   # each fold refined between its grid neighbours: a root of dδ/da_y
        full["fold_ay"] = [_fold(lambda a: solve(a)[1], rows[k - 1]["ay"], rows[k + 1]["ay"], ays[-1])
                           for k in full["folds"]]
    red_m = dict(full)
    if stability:
        full["stable_up_to"] = _stable_up_to(rows, "full_stable", param, lambda p: max_real(p, True), solve)
    red_m["stable_up_to"] = _stable_up_to(rows, "reduced_stable", param, lambda p: max_real(p, False), solve)
    status, msg = 0, "ok"
    if full["understeer_gradient_warning"]:
        status = 1
        msg = (f"the fitted understeer gradient {full['understeer_gradient_deg_per_g']:.4g} °/g differs from the "
               f"linear value l·K = {full['understeer_gradient_linear_deg_per_g']:.4g} °/g by "
               f"{100 * full['understeer_gradient_difference']:+.1f} % (more than "
               f"{100 * LINEAR_TOLERANCE:.0f} %): the fit range {full['fit_range'][0]:.3g} to "
               f"{full['fit_range'][1]:.3g} m/s² is not linear")
        warnings.warn(msg, stacklevel=2)
    differs = [f"a_y = {r_['ay']:.4g} m/s²: full {r_.get('full_verdict')}, reduced "
               f"{'stable' if r_['reduced_stable'] else 'unstable'}" for r_ in rows
               if stability and r_["full_stable"] != r_["reduced_stable"]]
    method = ("constant radius" if radius is not None else "constant steer angle" if steer is not None
              else "constant speed")
    metrics = {"full": full, "reduced": red_m, "method": method, "steer": steer,
               "steer_handwheel_deg": None if steer is None else math.degrees(steer) * v0.steering_ratio,
               "radius": radius, "vx": None if (radius is not None or steer is not None) else v0.vx, "points": rows,
               "steering_ratio": v0.steering_ratio, "wheelbase": l,
               "limit_reached": len(rows) < len(ays)}
    units = {"ay": "m/s^2", "delta": "rad", "beta": "rad", "understeer_gradient": "rad/(m/s^2)",
             "understeer_gradient_deg_per_g": "deg/g", "understeer_gradient_linear": "rad/(m/s^2)",
             "understeer_gradient_linear_deg_per_g": "deg/g", "understeer_gradient_difference": "-",
             "steering_gradient_handwheel_deg_per_g": "deg/g", "sideslip_gradient_deg_per_g": "deg/g",
             "yaw_rate_gain": "1/s", "max_lateral_acceleration": "m/s^2", "linear_max": "m/s^2",
             "fit_range": "m/s^2", "stable_up_to": "m/s^2", "fold_ay": "m/s^2", "vx": "m/s", "radius": "m",
             "wheelbase": "m"}
    return ManeuverResult("steady-circle", metrics, differs, [], [], {"points": rows}, units, status, msg,
                          time.perf_counter() - wall)


#: equilibria solved for ISO 4138's gradients: a_y halving from the end of the stable branch (or 0.4 g)
GRADIENT_POINTS = 12


def _gradient_points(cfg, base, rows, stable, radius) -> dict:
    """Equilibria for the gradients of a constant-speed or constant-radius sweep: :data:`GRADIENT_POINTS`
    values of a_y, each half the next, up to min(0.4 g, the last stable point before the first
    unstable one) (the first point when none is stable). The tire's nonlinearity is of first order
    in the slip (the kink of F̂ at α = 0), so the linear range lies at small a_y: the points resolve
    it finer than the sweep."""
    bad = np.flatnonzero(~stable)
    last = (int(bad[0]) - 1) if bad.size else len(rows) - 1
    top = min(0.4 * G, rows[max(last, 0)]["ay"])
    out = {k: [] for k in ("ay", "delta", "beta", "r", "vx")}
    for ay in top * 2.0 ** -np.arange(GRADIENT_POINTS - 1, -1, -1.0):
        model = base if radius is None else _model(cfg, math.sqrt(ay * radius))
        eq = equilibrium(model, lateral_acceleration=float(ay))
        if not eq.success:
            break
        for k, v in (("ay", ay), ("delta", eq.U[0]), ("beta", eq.X[0]), ("r", eq.X[1]),
                     ("vx", model.params.vehicle.vx)):
            out[k].append(float(v))
    return {k: np.array(v) for k, v in out.items()}


#: the a_y [m/s²] to which the folds and the end of the stable branch are refined
REFINE_XTOL = 1e-9


def _fold(equilibrium_at, lo: float, hi: float, scale: float) -> float:
    """The a_y in [lo, hi] where dδ/da_y = 0 (a fold of the steering curve), by Brent's method on
    the central difference of δ over ±1e-6 of the sweep's a_y range (``scale``); the midpoint
    where the slope does not change sign there."""
    from scipy.optimize import brentq

    h = 1e-6 * scale

    def slope(a):
        return (float(equilibrium_at(a + h).U[0]) - float(equilibrium_at(a - h).U[0])) / (2.0 * h)

    s_lo, s_hi = slope(lo), slope(hi)
    if not (math.isfinite(s_lo) and math.isfinite(s_hi)) or s_lo * s_hi > 0:
        return 0.5 * (lo + hi)
    return float(brentq(slope, lo, hi, xtol=REFINE_XTOL))


def _stable_up_to(rows, key, param: str, max_real, solve):
    """The a_y [m/s²] where the stable branch ends: the last stable point of the sweep, refined to
    the root of max Re λ between it and the first unstable point (Brent's method on the sweep's
    parameter ``param``, a_y or the speed); the last stable point where there is no sign change;
    None when the first point is unstable, the last one when every point is stable."""
    from scipy.optimize import brentq

    first_bad = next((i for i, r_ in enumerate(rows) if not r_[key]), None)
    if first_bad == 0:
        return None
    if first_bad is None:
        return rows[-1]["ay"]
    a, b = rows[first_bad - 1], rows[first_bad]
    fa, fb = max_real(a[param]), max_real(b[param])
    if not (math.isfinite(fa) and math.isfinite(fb)) or fa * fb > 0:
        return a["ay"]
    p = float(brentq(max_real, a[param], b[param], xtol=REFINE_XTOL))
    return solve(p)[2]


#: maneuver name -> driver
MANEUVERS = {"step": step_maneuver, "frequency": frequency_maneuver, "sine-with-dwell": sine_with_dwell_maneuver,
             "steady-circle": steady_circle_maneuver}
