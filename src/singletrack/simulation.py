r"""The simulation driver and its run API: :func:`prepare_run` → :class:`Run` → ``SimulationResult``.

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

The run API
-----------
One loop serves every run, as scipy's ``OdeSolver.step()`` with ``solve_ivp(events=...)`` and
diffrax's single loop with an ``Event`` do:

* :func:`prepare_run` takes the arguments of :func:`simulate`, resolves them, builds the
  frozen :class:`~singletrack.schemes.base.Problem`, lets the scheme choose the grid and
  allocates the buffers: a :class:`Run` (a context manager that releases the registered
  callables);
* :meth:`Run.advance` takes lattice steps (by a count, or up to a time on the lattice);
  :attr:`Run.last` is the newest recorded sample (:class:`RunRecord`: t, X, U, Fy, α, norm, z(1));
* :meth:`Run.until` advances with stop rules (:class:`StopRule`: :class:`Converged`,
  :class:`Diverged`, :class:`NonFinite`, or any callable of a record) tested every check
  interval; the first that holds ends the run (terminal), and the run records which rule
  fired and when (:class:`StopEvent`, status :data:`~singletrack.layout.STATUS_STOPPED`);
  :meth:`Run.outcome` turns the end of a run into a verdict of
  :data:`~singletrack.schemes.base.TRAJECTORY_VERDICTS`;
* :meth:`Run.result` builds the :class:`~singletrack.results.SimulationResult`.

:func:`simulate` is the plain user of it: prepare, advance to ``t_end``, result. Many
trajectories of the reduced model with the same stop rules run in one compiled call:
:func:`reduced_batch` (its verdicts are those of :meth:`Run.outcome` for runs of the
``quasi-static`` scheme with :class:`Converged` and the bounds).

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
import numbers
import sys
import time
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import layout
from .callbacks import release_callables
from .checks import check_key, check_number, check_samples
from .config import Config, default_sections, load_config, params_to_dict
from .control.laws import Constant, StateFeedback, SteeringProfile, as_profile, control_spec, profile_from_config
from .control.observer import ObserverDesign
from .control.resolve import Loop, resolve_loop, resolve_observer
from .control.sampled import (
    ControllerLoop,
    ObserverLoop,
    fill_columns,
    sampled_controller,
    sampled_observer,
)
from .errors import ConfigError, SchemeError, SingletrackError
from .model import SingleTrack
from .params import DEFAULT_PRESET, Params
from .protocol import Result, to_jsonable
from .results import SimulationResult
from .schemes import get_scheme, pack_physics
from .schemes.base import (
    TRAJECTORY_VERDICTS,
    VERDICT_DIVERGED,
    VERDICT_FAILED,
    VERDICT_UNDECIDED,
    Buffers,
    Grid,
    History,
    KernelInputs,
    Problem,
    Records,
    Scheme,
    lattice_steps,
    verdict_name,
)
from .schemes.quasi_static import qs_batch
from .spectra.variants import TIRE_VARIANTS, tire_variant
from .steady import cornering_stiffness, equilibrium, steady_profile
from .tabulated import table_with_fallback
from .version import __version__

__all__ = ["simulate", "SimulationError", "Problem", "prepare_run", "Run", "RunError", "RunRecord", "StopEvent",
           "StopRule", "Converged", "Diverged", "NonFinite", "Attractors", "Outcome", "reduced_batch",
           "TrajectoryBatch", "vehicle_time_scale", "TRAJECTORY_VERDICTS", "VERDICT_DIVERGED", "VERDICT_UNDECIDED",
           "VERDICT_FAILED", "verdict_name"]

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


class RunError(SingletrackError, RuntimeError):
    """A :class:`Run` was asked for something its state does not allow (advance a finished or
    closed run, the result of a run that is neither finished nor stopped)."""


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


def vehicle_time_scale(model: SingleTrack, gain=None) -> float:
    """1/|λ|max of the reduced linearization at α = 0 [s], open loop and with the gain, if any.

    The fastest vehicle time scale: the driver's step bound
    (:meth:`~singletrack.schemes.base.Problem.h_physics`) and the step of batch engines are
    fractions of it.

    Parameters
    ----------
    model : SingleTrack
    gain : ndarray (2, 2), optional
        State feedback F: the closed loop's eigenvalues count too.

    Returns
    -------
    float
        The time scale [s]; inf when every eigenvalue is 0.
    """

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
    if gain is not None:
        lam = np.concatenate([lam, np.abs(np.linalg.eigvals(A + G @ gain))])
    m = float(np.max(lam)) if lam.size else 0.0
    return math.inf if m == 0 else 1.0 / m


def simulate(model_or_config=None, *, t_end=None, scheme=None, x0=None, z0=None, inputs=None, controller=None,
             gain=None, poles=None, delay=None, delay_initial=None, saturation=None, x_star=None, dt=None, nxi=None,
             rtol=None, output_dt=None, z_output_dt=None, nxi_out: int = 51, bounds=None,
             frozen_vehicle: bool = False, progress=None, throw: bool = False, observer=None,
             tire=None) -> SimulationResult:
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
    controller : StateFeedback, LTIController or control.StateSpace, optional
        Or give ``gain`` (2×2) or ``poles`` (two reduced closed-loop poles [1/s], designed
        with :func:`singletrack.control.synthesis.design`) with ``delay`` [s] and ``delay_initial``
        (``eq:controlLwX``; resolved by :func:`singletrack.control.resolve.resolve_loop`). A dynamic
        output-feedback controller δU = K(s) δy (`singletrack.control.lti`; the config's
        ``[controller] statespace``) runs as a digital controller at the output interval
        (`singletrack.control.sampled.SampledController`), delayed by ``delay``.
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
        An entry None takes the config's bound (``simulation.bound_beta``, ``bound_r``, ``bound_z``).
    frozen_vehicle : bool
        Hold X fixed (tire test rig: prescribed slip through the steering input).
    progress : bool, optional
        Progress bar on stderr (default: on for long runs when stderr is a terminal).
    throw : bool
        Raise :class:`SimulationError` instead of returning a failed result.
    tire : str, optional
        A tire variant (`singletrack.spectra.variants.TIRE_VARIANTS`): ``relaxation`` runs the
        first-order relaxation-length tire (scheme ``relaxation``), ``steady`` the reduced model
        (scheme ``quasi-static``); ``exact`` (or None) the ODE-PDE on ``scheme``.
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
    The plain user of the run API: :func:`prepare_run` with these arguments, :meth:`Run.advance`
    to ``t_end``, :meth:`Run.result`. To step a run, read its state on the way or stop it on a
    condition, use that API directly.
    """
    with prepare_run(model_or_config, t_end=t_end, scheme=scheme, x0=x0, z0=z0, inputs=inputs, controller=controller,
                     gain=gain, poles=poles, delay=delay, delay_initial=delay_initial, saturation=saturation,
                     x_star=x_star, dt=dt, nxi=nxi, rtol=rtol, output_dt=output_dt, z_output_dt=z_output_dt,
                     nxi_out=nxi_out, bounds=bounds, frozen_vehicle=frozen_vehicle, observer=observer,
                     tire=tire) as run:
        run.advance(progress=progress)
    return run.result(throw=throw)


# ------------------------------------------------------------------------------------------
# the run API: records, stop rules, events
# ------------------------------------------------------------------------------------------


class RunRecord(NamedTuple):
    """One recorded sample of a run: a row of the time series (:attr:`Run.last`).

    Attributes
    ----------
    t : float
        Sample time [s].
    X : ndarray (2,)
        β [rad], r [rad/s].
    U : ndarray (2,)
        δ1, δ2 [rad] (right limits).
    Fy : ndarray (2,)
        Axle forces [N] (``eq:Fi``).
    alpha : ndarray (2,)
        Slip angles [rad] (``eq:slipAngles``).
    norm : float
        ‖(X − X*, z_δ)‖ (``eq:ODeredudec2``).
    z1 : ndarray (2,)
        Trailing-edge deflections z_i(1, t).
    x_star : ndarray (2,)
        The run's X* (of the norm and the feedback).
    """

    t: float
    X: np.ndarray
    U: np.ndarray
    Fy: np.ndarray
    alpha: np.ndarray
    norm: float
    z1: np.ndarray
    x_star: np.ndarray

    @property
    def z_delta2(self) -> float:
        """‖z_δ‖² = norm² − |X − X*|²: the bristle part of the squared norm (≈ 0 for the reduced model)."""
        d0, d1 = float(self.X[0] - self.x_star[0]), float(self.X[1] - self.x_star[1])
        return self.norm ** 2 - (d0 * d0 + d1 * d1)   # = np.sum((X − X*)²) for two entries, in Python floats


class StopEvent(NamedTuple):
    """Which stop rule ended a run, and when.

    Attributes
    ----------
    rule : object
        The rule (None for :meth:`Run.stop`).
    name : str
        Its name.
    index : int
        Its position in the rules given to :meth:`Run.until` (−1 for :meth:`Run.stop`).
    t : float
        The time of the sample on which it held [s].
    """

    rule: object
    name: str
    index: int
    t: float


class Outcome(NamedTuple):
    """The verdict of a finished run (:meth:`Run.outcome`).

    Attributes
    ----------
    verdict : int
        j ≥ 0 converged to attractor j, or a code of
        :data:`~singletrack.schemes.base.TRAJECTORY_VERDICTS`.
    t : float
        Decision time [s]: the sample time at which a stop rule held; for a run that failed, the end
        of the check interval (or :meth:`Run.advance` call) it failed in; t_end when undecided.
    message : str
        Why, where the verdict needs words (a failed run's message; ``""`` otherwise).
    """

    verdict: int
    t: float
    message: str


class StopRule:
    """Base of the stop rules of :meth:`Run.until`: a callable of a :class:`RunRecord` → bool.

    Any callable ``rule(record) -> bool`` is a stop rule; this base adds what
    :meth:`Run.outcome` reads: :attr:`name`, :attr:`verdict` (the verdict code when the rule
    fires; None: the run stays undecided) and :attr:`message`. A rule may keep state from one
    check to the next (:class:`Converged` does): make a new one for every run.
    """

    #: the name recorded when the rule fires
    name: str = "rule"
    #: the verdict code of a run this rule ended (None: no verdict)
    verdict: int | None = None
    #: words for the verdict ("" when the code says it all)
    message: str = ""

    def __call__(self, record: RunRecord) -> bool:  # pragma: no cover - abstract
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class Diverged(StopRule):
    """Fires when |β| > beta_max or |r| > r_max (verdict ``VERDICT_DIVERGED``).

    Parameters
    ----------
    bounds : (beta_max [rad], r_max [rad/s])
    """

    name = "diverged"
    verdict = VERDICT_DIVERGED

    def __init__(self, bounds):
        beta_max, r_max = _two_bounds(bounds)
        self.bounds = [check_number(beta_max, "bounds.beta_max", lo=0.0, lo_open=True, unit="rad"),
                       check_number(r_max, "bounds.r_max", lo=0.0, lo_open=True, unit="rad/s")]

    def __call__(self, record: RunRecord) -> bool:
        X, b = record.X, self.bounds
        return bool(abs(X[0]) > b[0] or abs(X[1]) > b[1])

    def __repr__(self) -> str:
        return f"Diverged({self.bounds})"


def _two_bounds(bounds):
    """(beta_max, r_max) of ``bounds``; ConfigError naming ``bounds`` unless it holds two values."""
    if not isinstance(bounds, (list, tuple, np.ndarray)) or len(bounds) != 2:
        raise ConfigError("bounds", _short(bounds), "two divergence bounds (beta_max [rad], r_max [rad/s])")
    beta_max, r_max = bounds
    return beta_max, r_max


class NonFinite(StopRule):
    """Fires when β or r is not finite (verdict ``VERDICT_FAILED``, message "non-finite state")."""

    name = "non-finite"
    verdict = VERDICT_FAILED
    message = "non-finite state"

    def __call__(self, record: RunRecord) -> bool:
        X = record.X
        return not (math.isfinite(X[0]) and math.isfinite(X[1]))


class Attractors(NamedTuple):
    r"""Target sets :math:`\{X : (X - x_j)^T P_j (X - x_j) \le c_j\}`, j = 0 … k−1 (ellipsoids).

    Build with :meth:`of` (checked); the certified sub-level sets of
    :func:`singletrack.regional.certificate.certify` are such sets.

    Attributes
    ----------
    x_star : ndarray (k, 2)
        Centres [rad, rad/s].
    P : ndarray (k, 2, 2)
        Symmetric positive semi-definite shape matrices.
    c : ndarray (k,)
        Levels (≥ 0).
    """

    x_star: np.ndarray
    P: np.ndarray
    c: np.ndarray

    @classmethod
    def of(cls, sets, path: str = "attractors") -> Attractors:
        """The sets from an :class:`Attractors`, a triple ``(x_star, P, c)`` or a sequence of
        mappings with keys ``x_star``, ``P``, ``c`` (one per set).

        Raises
        ------
        ConfigError
            Naming ``path``: wrong shapes, non-finite entries, a level below 0.
        """
        if isinstance(sets, Attractors):
            return sets
        try:
            if isinstance(sets, tuple) and len(sets) == 3 and not isinstance(sets[0], dict):
                xs, P, c = (np.asarray(a, dtype=float) for a in sets)
                xs, P, c = xs.reshape(-1, 2), P.reshape(-1, 2, 2), c.reshape(-1)
            else:
                xs = np.array([a["x_star"] for a in sets], dtype=float).reshape(-1, 2)
                P = np.array([a["P"] for a in sets], dtype=float).reshape(-1, 2, 2)
                c = np.array([a["c"] for a in sets], dtype=float)
        except (TypeError, KeyError, ValueError, IndexError):
            raise ConfigError(path, _short(sets), "sets {x_star: (2,), P: (2, 2), c: number}, one per attractor, "
                              "or a triple (x_star (k, 2), P (k, 2, 2), c (k,))") from None
        if not (xs.shape[0] == P.shape[0] == c.shape[0] and c.ndim == 1):
            raise ConfigError(path, f"{xs.shape[0]} centres, {P.shape[0]} matrices, {c.size} levels",
                              "as many centres (k, 2) and matrices (k, 2, 2) as levels (k,)")
        if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(P)) and np.all(np.isfinite(c))):
            raise ConfigError(path, _short(sets), "finite centres, matrices and levels (no NaN/inf)")
        if np.any(c < 0):
            raise ConfigError(path, c.tolist(), "levels c ≥ 0")
        for a in (xs, P, c):
            a.setflags(write=False)
        return cls(xs, P, c)

    def index(self, X, scale: float = 1.0) -> int:
        """The first j with (X − x_j)ᵀP_j(X − x_j) ≤ scale·c_j, or −1."""
        xs, P, c = self.x_star, self.P, self.c
        for j in range(c.shape[0]):
            e = X - xs[j]
            if e @ P[j] @ e <= scale * c[j]:
                return j
        return -1


class Converged(StopRule):
    """Fires when the state has stayed in one attractor's set long enough (verdict j: that attractor).

    At every check the state is in set j when (X − x_j)ᵀP_j(X − x_j) ≤ ``scale``·c_j (the first
    such j) and, with ``zeta``, the bristle deviation ‖z_δ‖ ≤ ``zeta``
    (:attr:`RunRecord.z_delta2`). The rule fires at a check where the state is in the same set j
    as at the ``min_checks − 1`` checks before it, and has been in it since a check at least
    ``dwell`` seconds earlier.

    Parameters
    ----------
    attractors : Attractors or what :meth:`Attractors.of` takes
    dwell : float
        Time in the set [s] (≥ 0).
    scale : float
        Shrinks the sets (> 0; 1: the sets themselves).
    zeta : float, optional
        Bound of the bristle deviation ‖z_δ‖ (full model).
    min_checks : int
        Consecutive checks in the set (≥ 1). The compiled reduced batch
        (:func:`reduced_batch`) is this rule with ``min_checks=1``.

    Attributes
    ----------
    attractor : int
        The set it fired on (−1 before).
    """

    name = "converged"

    def __init__(self, attractors, dwell: float = 0.0, *, scale: float = 1.0, zeta: float | None = None,
                 min_checks: int = 1):
        self.attractors = Attractors.of(attractors)
        self.dwell = check_number(dwell, "dwell", lo=0.0, unit="s")
        self.scale = check_number(scale, "scale", lo=0.0, lo_open=True)
        self.zeta = None if zeta is None else check_number(zeta, "zeta", lo=0.0)
        self.min_checks = check_number(min_checks, "min_checks", lo=1, integer=True)
        self.attractor = -1
        self._inside, self._count, self._since, self._prev = -1, 0, 0.0, 0.0

    @property
    def verdict(self) -> int:
        """The attractor the rule fired on (−1 before it fired)."""
        return self.attractor

    def __call__(self, record: RunRecord) -> bool:
        now = self.attractors.index(record.X, self.scale)   # the bristle test only inside a set (it costs more)
        if now >= 0 and self.zeta is not None and record.z_delta2 > self.zeta * self.zeta:
            now = -1
        if now >= 0 and now == self._inside:
            self._since += record.t - self._prev
            self._count += 1
        else:
            self._since = 0.0
            self._count = 1 if now >= 0 else 0
        self._inside, self._prev = now, record.t
        if now >= 0 and self._count >= self.min_checks and self._since >= self.dwell - 1e-12:
            self.attractor = now
            return True
        return False

    def __repr__(self) -> str:
        return (f"Converged({self.attractors.c.size} sets, dwell={self.dwell:g}, scale={self.scale:g}, "
                f"zeta={self.zeta}, min_checks={self.min_checks})")


def _rule_name(rule) -> str:
    name = getattr(rule, "name", None)
    if isinstance(name, str) and name:
        return name
    return getattr(rule, "__name__", None) or type(rule).__name__


def _as_rules(rules) -> list:
    """``rules`` as a list of (rule, name); ConfigError naming ``rules`` otherwise."""
    seq = [rules] if callable(rules) else rules
    allowed = "a stop rule (a callable record -> bool, e.g. Converged, Diverged, NonFinite) or a sequence of them"
    if not isinstance(seq, (list, tuple)) or not seq:
        raise ConfigError("rules", _short(rules), allowed)
    for r in seq:
        if not callable(r):
            raise ConfigError("rules", _short(r), allowed, f"{type(r).__name__} is not callable.")
    return [(r, _rule_name(r)) for r in seq]


# ------------------------------------------------------------------------------------------
# the run API: prepare, advance, stop, result
# ------------------------------------------------------------------------------------------


def prepare_run(model_or_config=None, *, t_end=None, scheme=None, x0=None, z0=None, inputs=None, controller=None,
                gain=None, poles=None, delay=None, delay_initial=None, saturation=None, x_star=None, dt=None,
                nxi=None, rtol=None, output_dt=None, z_output_dt=None, nxi_out: int = 51, bounds=None,
                frozen_vehicle: bool = False, observer=None, tire=None) -> Run:
    """Prepare a run: resolve the arguments, build the problem, choose the grid, allocate the buffers.

    Nothing is integrated yet; :meth:`Run.advance` and :meth:`Run.until` take the steps.

    Parameters
    ----------
    model_or_config, t_end, scheme, x0, z0, inputs, controller, gain, poles, delay, delay_initial, saturation,
    x_star, dt, nxi, rtol, output_dt, z_output_dt, nxi_out, bounds, frozen_vehicle, observer
        As in :func:`simulate` (the same arguments, checked the same way).

    Returns
    -------
    Run
        Use it as a context manager (``with prepare_run(...) as run:``), or call
        :meth:`Run.close`: that releases the Python callables registered for the kernels.

    Raises
    ------
    ConfigError, SchemeError
        As :func:`simulate`, before any step.
    """
    wall0 = time.perf_counter()
    model, secs, resolved, base_dir = _sections(model_or_config)
    req = _resolve(model, secs, base_dir, t_end=t_end, scheme=scheme, x0=x0, z0=z0, inputs=inputs,
                   controller=controller, gain=gain, poles=poles, delay=delay, delay_initial=delay_initial,
                   saturation=saturation, x_star=x_star, dt=dt, nxi=nxi, rtol=rtol, output_dt=output_dt,
                   z_output_dt=z_output_dt, nxi_out=nxi_out, bounds=bounds, frozen_vehicle=frozen_vehicle,
                   tire=tire)
    ids: list[int] = []
    try:
        obs = _observer_of(model, req, secs, observer)
        prob = _build_problem(model, req, ids)
        grid = _choose_grid(req, prob, None if obs is None else obs["sampled"].period)
        ev_t, ev_f = _events(prob, req.scheme, grid)
        buf = _buffers(prob, grid.dt, ev_t, req.nxi_out)
        stepper = req.scheme.stepper(prob, grid, buf)
        loop = None
        if obs is not None:  # output feedback: one sensor period at a time (control.sampled)
            try:
                if obs.get("kind") == "controller":
                    loop = ControllerLoop(obs["sampled"], buf.records, prob.kernel.ctrl, grid.dt, prob.delay)
                else:
                    loop = ObserverLoop(obs["sampled"], buf.records, prob.kernel.ctrl, grid.dt, prob.delay,
                                        prob.feedback.delay_initial == "hold", prob.kernel.bounds)
            except BaseException:
                stepper.close()
                raise
    except BaseException:
        release_callables(ids)
        req.profile.release()
        raise
    return Run(_Prepared(req=req, problem=prob, grid=grid, buffers=buf, stepper=stepper, ev_t=ev_t, ev_f=ev_f,
                         observer=obs, sampler=loop, resolved=resolved, secs=secs, ids=ids, wall0=wall0))


@dataclass(eq=False)
class _Prepared:
    """What :func:`prepare_run` built for a :class:`Run`."""

    req: _Request
    problem: Problem
    grid: Grid
    buffers: Buffers
    stepper: object
    ev_t: np.ndarray
    ev_f: np.ndarray
    observer: dict | None
    sampler: ObserverLoop | ControllerLoop | None
    resolved: dict
    secs: dict
    ids: list = field(default_factory=list)
    wall0: float = 0.0


def _release(stepper, ids, profile) -> None:
    """Close the stepper and release the run's registered callables (once, by the run's finalizer)."""
    try:
        stepper.close()
    finally:
        release_callables(ids)
        profile.release()


class Run:
    """One prepared simulation, advanced step by step (:func:`prepare_run` builds it).

    The lattice is t_n = n·Δt, n = 0 … :attr:`nsteps` (the last step ends at t_end). Samples
    (:attr:`last`) are recorded every ``output_dt`` (and at t_end): a sample is written when the
    step that starts at its time is taken, so after advancing to t_n the newest sample is the
    last output time before t_n (t_end itself once the run is finished).

    Advancing in pieces gives the bits of one call (:func:`simulate`) for the compiled lattice
    schemes (``characteristics``, ``upwind``, ``quasi-static``); the Python reference ``dde``
    restarts its DOP853 integrator at the end of every call (as at the driver's own chunk ends,
    :data:`CHUNK_STEPS`), so its pieces agree to its tolerance.

    Examples
    --------
    >>> with prepare_run(model, t_end=5.0, x0=(0.02, 0.1)) as run:    # doctest: +SKIP
    ...     run.advance(to=1.0)
    ...     print(run.last.X)
    ...     event = run.until([Diverged((0.3, 1.0)), lambda rec: abs(rec.X[1]) < 1e-3], every=0.05)
    ...     result = run.result()
    """

    def __init__(self, prepared: _Prepared):
        self._p = prepared
        self._n = 0
        self._event: StopEvent | None = None
        self._result: SimulationResult | None = None
        self._closed = False
        self._finalizer = weakref.finalize(self, _release, prepared.stepper, prepared.ids, prepared.req.profile)

    # --- what the run is -------------------------------------------------------------------
    @property
    def problem(self) -> Problem:
        """The frozen problem (model, packed arrays, x0, X*, t_end, delay, …)."""
        return self._p.problem

    @property
    def grid(self) -> Grid:
        """The scheme's grid (Δt, cells, nsteps)."""
        return self._p.grid

    @property
    def scheme(self) -> str:
        return self._p.req.scheme.name

    @property
    def dt(self) -> float:
        """The lattice step Δt [s]."""
        return self._p.grid.dt

    @property
    def nsteps(self) -> int:
        """Lattice steps up to t_end."""
        return self._p.grid.nsteps

    @property
    def t_end(self) -> float:
        return self._p.problem.t_end

    @property
    def x_star(self) -> np.ndarray:
        """X* of the feedback and of the norm."""
        return self._p.problem.x_star

    # --- where the run is ------------------------------------------------------------------
    @property
    def step(self) -> int:
        """The lattice step n the run has been advanced to."""
        return self._n

    @property
    def t(self) -> float:
        """t_n of :attr:`step` [s] (t_end at the end)."""
        return self.t_end if self._n >= self.nsteps else self._n * self.dt

    @property
    def status(self) -> int:
        """The run status (:data:`~singletrack.layout.STATUS`): 0 while running or completed, 1 stopped by a
        rule, < 0 failed."""
        return int(self._p.buffers.records.status[layout.ST_CODE])

    @property
    def done(self) -> bool:
        """True when the run reached t_end, failed, or was stopped."""
        return self.status != layout.STATUS_COMPLETED or self._n >= self.nsteps

    @property
    def success(self) -> bool:
        return self.status >= 0

    @property
    def event(self) -> StopEvent | None:
        """The stop rule that ended the run (None: none did)."""
        return self._event

    @property
    def message(self) -> str:
        """What the run did: the status message (the start of the result's message)."""
        if not self.done:
            return f"advanced to t = {self.t:.6g} s of t_end = {self.t_end:g} s"
        rec = self._p.buffers.records
        n = int(rec.info[layout.OUT_COUNT])
        return _message(rec, self.t_end, rec.t[n - 1] if n else None, self._event)[1]

    @property
    def last(self) -> RunRecord | None:
        """The newest recorded sample (None before the first step)."""
        rec = self._p.buffers.records
        k = int(rec.info[layout.OUT_COUNT])
        if k == 0:
            return None
        row = rec.rows[k - 1].copy()
        return RunRecord(float(rec.t[k - 1]), row[layout.REC_X], row[layout.REC_U], row[layout.REC_FY],
                         row[layout.REC_ALPHA], row[layout.REC_NORM], row[layout.REC_Z1], self.x_star)

    # --- stepping --------------------------------------------------------------------------
    def advance(self, steps: int | None = None, *, to: float | None = None, progress=None) -> RunRecord | None:
        """Take lattice steps: ``steps`` of them (at most up to t_end), up to the lattice time ``to``, or
        (neither given) up to t_end.

        Parameters
        ----------
        steps : int, optional
            Number of lattice steps (≥ 1).
        to : float, optional
            A time on the lattice, t_n = n·Δt, or t_end [s]; not before :attr:`t`.
        progress : bool, optional
            Progress bar on stderr (default: on for long advances when stderr is a terminal).

        Returns
        -------
        RunRecord or None
            :attr:`last`.

        Raises
        ------
        ConfigError
            Naming ``steps`` or ``to``: both given, not a whole number ≥ 1, off the lattice, beyond t_end or
            before the current time.
        RunError
            When the run is done or closed.
        """
        self._check_open("advance")
        n = self._target(steps, to)
        if n > self._n:
            bar = self._bar(progress, n)
            try:
                self._advance_to(n, bar)
            finally:
                if bar is not None:
                    bar.close()
        return self.last

    def until(self, rules, *, every: float | None = None, progress=None) -> StopEvent | None:
        """Advance, testing stop rules on :attr:`last` every ``every`` seconds, until one holds (terminal).

        The rules are tested in order after each interval of ⌈every/Δt⌋ lattice steps; the first that
        holds ends the run (status :data:`~singletrack.layout.STATUS_STOPPED`) and is returned. A run that
        fails first (its own bounds, a non-finite state) ends with its failure status; one that reaches
        t_end with no rule holding, completed.

        Parameters
        ----------
        rules : StopRule, callable, or a sequence of them
            Callables ``rule(record: RunRecord) -> bool`` (:class:`StopRule` for the ones with a verdict).
        every : float, optional
            Check interval [s] (> 0; default ``output_dt``, so every sample is tested).
        progress : bool, optional
            Progress bar on stderr.

        Returns
        -------
        StopEvent or None
            The rule that fired and when; None when none did.

        Raises
        ------
        ConfigError
            Naming ``rules`` or ``every``.
        RunError
            When the run is done or closed.
        """
        self._check_open("until")
        checks = _as_rules(rules)
        per = self._every_steps(every)
        bar = self._bar(progress, self.nsteps)
        try:
            while True:
                self._advance_to(min(self.nsteps, self._n + per), bar)
                if self.status != layout.STATUS_COMPLETED:
                    return None
                rec = self.last
                if rec is not None:
                    for i, (rule, name) in enumerate(checks):
                        if rule(rec):
                            return self._stop(rule, name, i, rec.t)
                if self._n >= self.nsteps:
                    return None
        finally:
            if bar is not None:
                bar.close()

    def stop(self, name: str = "stop") -> StopEvent:
        """End the run here, as a stop rule named ``name`` would (at the time of :attr:`last`).

        Raises
        ------
        RunError
            When the run is done or closed.
        """
        self._check_open("stop")
        last = self.last
        return self._stop(None, str(name), -1, last.t if last is not None else self.t)

    def _stop(self, rule, name, index, t) -> StopEvent:
        rec = self._p.buffers.records
        rec.status[layout.ST_CODE] = layout.STATUS_STOPPED
        rec.fault[layout.FAULT_TIME] = t
        self._event = StopEvent(rule, name, index, float(t))
        return self._event

    # --- the outcome -----------------------------------------------------------------------
    def outcome(self) -> Outcome:
        """The verdict of a finished run (:data:`~singletrack.schemes.base.TRAJECTORY_VERDICTS`).

        A stop rule that fired gives its :attr:`StopRule.verdict` (a plain callable: undecided) at
        its time; a run that failed on its bounds is diverged, one that failed otherwise is failed
        (with its message), both at :attr:`t`; a completed run is undecided at t_end.

        Raises
        ------
        RunError
            When the run is not done.
        """
        self._check_done("outcome")
        ev = self._event
        if ev is not None:
            v = getattr(ev.rule, "verdict", None)
            return Outcome(VERDICT_UNDECIDED if v is None else int(v), ev.t, getattr(ev.rule, "message", "") or "")
        code = self.status
        if code == layout.STATUS_BOUND:
            return Outcome(VERDICT_DIVERGED, self.t, "")
        if code < 0:
            return Outcome(VERDICT_FAILED, self.t, self.message)
        return Outcome(VERDICT_UNDECIDED, self.t_end, "")

    def result(self, throw: bool = False) -> SimulationResult:
        """The :class:`~singletrack.results.SimulationResult` of the finished run (built once).

        Parameters
        ----------
        throw : bool
            Raise :class:`SimulationError` instead of returning a failed result.

        Raises
        ------
        RunError
            When the run is neither finished nor stopped: advance it to t_end, let :meth:`until`
            stop it, or call :meth:`stop`.
        """
        self._check_done("result")
        if self._result is None:
            p = self._p
            obs = p.observer
            if obs is not None and p.sampler is not None and "run" not in obs:
                obs["run"] = p.sampler.result()
            self._result = _result(p.req, p.problem, p.grid, p.buffers, p.resolved, p.secs,
                                   time.perf_counter() - p.wall0, obs, self._event)
        if throw and not self._result.success:
            raise SimulationError(self._result)
        return self._result

    # --- resources -------------------------------------------------------------------------
    def close(self) -> None:
        """Release the stepper and the registered callables (the run can no longer advance)."""
        self._closed = True
        self._finalizer()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> Run:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"Run(scheme={self.scheme!r}, t={self.t:.6g} of {self.t_end:g} s, step {self._n}/{self.nsteps}, "
                f"status={self.status})")

    # --- internals -------------------------------------------------------------------------
    def _check_open(self, what: str) -> None:
        if self._closed:
            raise RunError(f"Run.{what}(): the run is closed (its callables are released); prepare a new one")
        if self.done:
            raise RunError(f"Run.{what}(): the run is done at t = {self.t:.6g} s ({self.message}); "
                           "result() gives its result")

    def _check_done(self, what: str) -> None:
        if not self.done:
            raise RunError(f"Run.{what}(): the run is at t = {self.t:.6g} s of t_end = {self.t_end:g} s and not "
                           "finished; advance() it to t_end, let until() stop it, or stop() it first")

    def _target(self, steps, to) -> int:
        """The lattice step an :meth:`advance` goes to."""
        nsteps, h = self.nsteps, self.dt
        if steps is not None and to is not None:
            raise ConfigError("steps", steps, "either steps or to, not both", f"to = {to!r} was given too.")
        if steps is not None:
            if isinstance(steps, bool) or not isinstance(steps, numbers.Integral) or steps < 1:
                raise ConfigError("steps", steps, "a whole number of lattice steps ≥ 1")
            return min(nsteps, self._n + int(steps))
        if to is None:
            return nsteps
        to = check_number(to, "to", unit="s")
        tol = 1e-9 * h
        if to > self.t_end + tol:
            raise ConfigError("to", to, f"a time ≤ t_end = {self.t_end:g} s")
        if to < self.t - tol:
            raise ConfigError("to", to, f"a time ≥ the time the run has reached, t = {self.t:.6g} s")
        if to >= self.t_end - tol:
            return nsteps
        k = int(round(to / h))
        if abs(to - k * h) > 1e-6 * h:
            lo = math.floor(to / h)
            raise ConfigError("to", to, f"a time on the lattice t_n = n·Δt (Δt = {h:.6g} s) or t_end",
                              f"The nearest lattice times are {lo * h:.9g} s and {(lo + 1) * h:.9g} s.")
        return k

    def _every_steps(self, every) -> int:
        every = self.problem.output_dt if every is None else check_number(every, "every", lo=0.0, lo_open=True,
                                                                          unit="s")
        return max(1, int(round(every / self.dt)))

    def _bar(self, progress, n_target):
        show = progress
        if show is None:
            show = n_target - self._n > 4 * CHUNK_STEPS and sys.stderr.isatty()
        if not show:
            return None
        from tqdm import tqdm

        t1 = self.t_end if n_target >= self.nsteps else n_target * self.dt
        bar = tqdm(total=round(t1 - self.t, 9), unit="s", unit_scale=False, file=sys.stderr, desc="simulate",
                   bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s [{elapsed}<{remaining}]")
        bar.t_start = self.t
        return bar

    def _advance_to(self, n_target: int, bar=None) -> None:
        """Advance the stepper to lattice step ``n_target`` in compiled calls of at most
        :data:`CHUNK_STEPS` steps (with output feedback: one sensor period each, the observer
        sampling between them), with the status and Ctrl-C handling."""
        p = self._p
        rec = p.buffers.records
        h, nsteps, t_end = p.grid.dt, p.grid.nsteps, p.problem.t_end
        tol = 1e-9 * h
        sampler = p.sampler
        span = CHUNK_STEPS if sampler is None else sampler.span
        try:
            n0 = self._n
            while n0 < n_target:
                n1 = min(n_target, (n0 // span + 1) * span)
                tb = _advance_window(p.stepper, p.ev_t, p.ev_f, n0, n1, nsteps, h, t_end, tol)
                self._n = n1
                if bar is not None:   # the bar shows the time reached since it opened (no rounding drift)
                    bar.update(min(bar.total, round(tb - bar.t_start, 9)) - bar.n)
                if rec.status[layout.ST_CODE] != layout.STATUS_COMPLETED or n1 >= nsteps:
                    break
                if sampler is not None and n1 % span == 0:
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


# ------------------------------------------------------------------------------------------
# many reduced-model trajectories with stop rules: one compiled call
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrajectoryBatch(Result):
    """Verdicts of a batch of trajectories (:func:`reduced_batch`).

    Attributes
    ----------
    verdict : ndarray (n,) int64
        j ≥ 0 converged to attractor j, or a code of
        :data:`~singletrack.schemes.base.TRAJECTORY_VERDICTS`.
    t : ndarray (n,)
        Decision times [s] (the horizon ⌈t_end/Δt⌉·Δt when undecided).
    X : ndarray (n, 2)
        Final states [rad, rad/s].
    dt : float
        RK4 step [s].
    nsteps, check, dwell : int
        Horizon, check interval and dwell, in steps.
    """

    verdict: np.ndarray
    t: np.ndarray
    X: np.ndarray
    dt: float
    nsteps: int
    check: int
    dwell: int

    def names(self) -> np.ndarray:
        """The verdict names (:func:`~singletrack.schemes.base.verdict_name`), one per trajectory."""
        return np.array([verdict_name(v) for v in self.verdict], dtype=object)

    def counts(self) -> dict:
        """Trajectories per verdict name."""
        names, k = np.unique(self.names().astype(str), return_counts=True)
        return {str(a): int(b) for a, b in zip(names, k, strict=True)}


def reduced_batch(model_or_config=None, X0=None, *, attractors, t_end=None, check_dt=None, dwell: float = 0.0,
                  bounds=None, inputs=None, controller=None, gain=None, poles=None, delay=None, delay_initial=None,
                  saturation=None, x_star=None, dt=None, rtol=None) -> TrajectoryBatch:
    """Reduced-model trajectories from many initial states, each stopped by its verdict, in one compiled call.

    The trajectories of the ``quasi-static`` scheme (``eq:X_deltaRed0``, classical RK4 with the
    same control machinery) from every row of ``X0``, with the stop rules of a run
    (:meth:`Run.until`) compiled in (:func:`~singletrack.schemes.quasi_static.qs_batch`, no
    Python in the loop, the GIL released):

    * every step: |β| > beta_max or |r| > r_max (``bounds``) → ``VERDICT_DIVERGED``, a non-finite
      state → ``VERDICT_FAILED`` (a run's own bounds and its non-finite status);
    * every ``check_dt``: :class:`Converged` (``attractors``, ``dwell``, ``min_checks=1``) → j;
    * otherwise ``VERDICT_UNDECIDED`` at the horizon.

    Parameters
    ----------
    model_or_config : SingleTrack, Params, Config, path or None
        As in :func:`simulate`.
    X0 : array (n, 2)
        Initial states (β0 [rad], r0 [rad/s]).
    attractors : Attractors or what :meth:`Attractors.of` takes
        The target sets.
    t_end : float, optional
        Horizon [s]: ⌈t_end/Δt⌉ full steps (default ``simulation.t_end``).
    check_dt : float, optional
        Interval of the convergence test [s] (default ``simulation.output_dt``), ≤ t_end.
    dwell : float
        Time in a set before it counts as converged [s] (≥ 0).
    bounds : (beta_max, r_max), optional
        Divergence bounds (default ``simulation.bound_beta``, ``bound_r``).
    inputs, controller, gain, poles, delay, delay_initial, saturation, x_star, rtol
        As in :func:`simulate`; the steering must be constant (U*).
    dt : float, optional
        RK4 step [s], dividing the delay δ_U; default: the ``quasi-static`` scheme's step for ``rtol``.

    Returns
    -------
    TrajectoryBatch

    Raises
    ------
    ConfigError
        Naming the argument: ``X0`` not (n, 2) finite, ``attractors``, ``check_dt``, ``dwell``,
        ``bounds``, a non-constant ``inputs``, a ``dt`` that does not divide the delay, and
        every check of :func:`simulate`.
    """
    X0s = np.asarray(X0 if X0 is not None else np.zeros((0, 2)), dtype=float)
    if X0s.ndim == 1 and X0s.size == 2:
        X0s = X0s[None, :]
    if X0 is None or X0s.ndim != 2 or X0s.shape[1] != 2 or not np.all(np.isfinite(X0s)):
        raise ConfigError("X0", _short(X0), "initial states: an array (n, 2) of finite (β0 [rad], r0 [rad/s])")
    att = Attractors.of(attractors)
    dwell = check_number(dwell, "dwell", lo=0.0, unit="s")
    if bounds is not None:
        beta_max, r_max = _two_bounds(bounds)
        bounds = (check_key(beta_max, "simulation.bound_beta", "bounds.beta_max"),
                  check_key(r_max, "simulation.bound_r", "bounds.r_max"), None)
    if check_dt is not None:
        check_dt = check_key(check_dt, "simulation.output_dt", "check_dt")
    model, secs, _, base_dir = _sections(model_or_config)
    t_end_v = check_key(secs["simulation"]["t_end"] if t_end is None else t_end, "simulation.t_end")
    if check_dt is not None and check_dt > t_end_v:
        raise ConfigError("check_dt", check_dt, f"an interval ≤ the horizon t_end = {t_end_v:g} s")
    x0_first = X0s[0] if X0s.shape[0] else np.zeros(2)
    req = _resolve(model, secs, base_dir, t_end=t_end_v, scheme="quasi-static", x0=x0_first, z0=None, inputs=inputs,
                   controller=controller, gain=gain, poles=poles, delay=delay, delay_initial=delay_initial,
                   saturation=saturation, x_star=x_star, dt=dt, nxi=None, rtol=rtol, output_dt=check_dt,
                   z_output_dt=None, nxi_out=2, bounds=bounds, frozen_vehicle=False)
    ids: list[int] = []
    fid = None
    try:
        if not isinstance(req.profile, Constant):
            raise ConfigError("inputs", req.profile.describe().get("kind", type(req.profile).__name__),
                              "a constant steering (δ1, δ2) [rad]: the batch has no input events",
                              "Run a time-varying steering with prepare_run(...).until(...), one state at a time.")
        prob = _build_problem(model, req, ids)
        h = req.scheme.grid(prob, req.dt, req.nxi, req.rtol).dt
        delay = prob.feedback.delay if prob.feedback is not None else 0.0
        if delay > 0:
            q = delay / h
            if abs(q - round(q)) > 1e-9 * max(1.0, q) or round(q) < 1:
                raise ConfigError("dt", h, f"a step that divides the input delay δ_U = {delay:g} s",
                                  f"e.g. dt = δ_U / {max(1, math.ceil(q)):d} = {delay / max(1, math.ceil(q)):.6g} s.")
        check = max(1, int(round(req.output_dt / h)))
        nsteps = int(math.ceil(req.t_end / h))
        dwell_steps = int(math.ceil(dwell / h))
        cap = int(math.ceil(delay / h)) + 16 if delay > 0 else 8
        n = X0s.shape[0]
        verdict = np.zeros(n, dtype=np.int64)
        t_dec = np.zeros(n)
        X_end = np.zeros((n, 2))
        table, fid, _ = table_with_fallback(model)
        k = prob.kernel
        qs_batch(k.phys, k.inp, k.table_t, k.table_u, k.ctrl, table.F, table.dF, table.meta,
                 np.ascontiguousarray(X0s), h, nsteps, check, dwell_steps, att.x_star, att.P, att.c, k.bounds, cap,
                 verdict, t_dec, X_end)
    finally:
        release_callables([*ids, *([] if fid is None else [fid])])
        req.profile.release()
    counts = {}
    for v in verdict:
        counts[verdict_name(v)] = counts.get(verdict_name(v), 0) + 1
    msg = f"{n} trajectories: " + (", ".join(f"{c} {name}" for name, c in sorted(counts.items())) or "none")
    return TrajectoryBatch(verdict=verdict, t=t_dec, X=X_end, dt=float(h), nsteps=nsteps, check=check,
                           dwell=dwell_steps, message=msg)


# ------------------------------------------------------------------------------------------
# step 1: resolve the arguments against the config tables
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Request:
    """The validated arguments of one run (:func:`prepare_run`, :func:`simulate`)."""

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
             saturation, x_star, dt, nxi, rtol, output_dt, z_output_dt, nxi_out, bounds, frozen_vehicle,
             tire=None) -> _Request:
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
    names = ("beta", "r", "z")
    if bounds is None:
        bounds = (None, None, None)
    if not isinstance(bounds, (list, tuple, np.ndarray)) or len(bounds) != 3:
        raise ConfigError("bounds", _short(bounds), "three divergence bounds (beta_max [rad], r_max [rad/s], "
                          "z_max), an entry None for the config's simulation.bound_*")
    bounds = np.array([check_key(ss[f"bound_{n}"] if b is None else b, f"simulation.bound_{n}")
                       for b, n in zip(bounds, names, strict=True)])
    sch = get_scheme(ss["scheme"] if scheme is None else scheme)
    if tire is not None:  # a tire variant is simulated by its scheme (spectra.variants.TIRE_VARIANTS)
        v = tire_variant(tire)
        if v.scheme is not None:
            if scheme is not None and get_scheme(scheme).name != v.scheme:
                raise ConfigError("tire", v.name, f"the scheme {v.scheme!r} that simulates it (or no scheme)",
                                  f"scheme = {get_scheme(scheme).name!r} simulates the exact tire.")
            sch = get_scheme(v.scheme)
        elif sch.name in {x.scheme for x in TIRE_VARIANTS.values() if x.scheme}:
            raise ConfigError("tire", v.name, f"a scheme of the PDE, not {sch.name!r} (a lumped tire's)")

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
    dyn = None if controller is None or isinstance(controller, StateFeedback) else controller
    loop = resolve_loop(sc, model, feedback=None if dyn is not None else controller, gain=gain, poles=poles,
                        delay=delay, delay_initial=delay_initial, saturation=saturation, x_star=xs, u_star=u_star,
                        controller=dyn, dynamic=True)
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
    # U(0+) for the steady initial profile: the loop's law at X0, as the compiled driver applies it
    U0 = req.loop.initial_input(profile.value(0.0), x0)
    initial = _Initial(req.z0, model, model.alpha(x0, U0))
    phys, pids = pack_physics(model, req.frozen_vehicle)
    ids.extend(pids)
    inp, tt, tu = profile.kernel_spec()
    kernel = KernelInputs(phys=phys, inp=inp, table_t=tt, table_u=tu, ctrl=control_spec(fb, sat, x0, xs),
                          bounds=req.bounds)
    return Problem(model=model, kernel=kernel, x0=x0, x_star=xs, initial=initial, t_end=req.t_end,
                   delay=req.loop.delay, output_dt=req.output_dt, z_output_dt=req.z_output_dt, breaks=tuple(breaks),
                   profile=profile, feedback=fb, saturation=sat, frozen_vehicle=req.frozen_vehicle,
                   vehicle_time_scale=vehicle_time_scale(model, req.loop.gain),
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

    ``period``: the sensor period T [s] of a sampled loop (an observer, a dynamic controller).
    The sensors are read on the lattice, so when the scheme's automatic step h does not divide
    T, the step is chosen again as ``dt = T / ceil(T / h)`` (≤ h: never coarser than the scheme
    asked for); a given ``simulation.dt`` is kept (the observer then says which steps fit). The
    grid's ``info["sample_period"]`` tells the scheme that its input jumps at every t_k.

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
    if period is not None:  # the fed-back value jumps at every sample (a scheme may track the jumps)
        grid = replace(grid, info={**grid.info, "sample_period": float(period)})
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
# step 4: the observer, the events and the buffers of a run; one window of steps
# ------------------------------------------------------------------------------------------


def _observer_of(model, req: _Request, secs, observer):
    """The observer of a run (``simulate(observer=...)`` or the ``[observer]`` table), or None."""

    if req.loop.dynamic is not None:
        if isinstance(observer, ObserverDesign):
            raise ConfigError("observer", list(observer.outputs), "no observer with a dynamic controller",
                              "A dynamic controller reads the outputs itself: give one or the other.")
        return {"sampled": sampled_controller(req.loop.dynamic, model=model, output_dt=req.output_dt,
                                              x_star=req.x_star), "kind": "controller"}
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
    """The sorted event times and flags (``EV_*``) of a run, snapped to the lattice."""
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
    """The delay history and the record buffers of a run (sized from its events)."""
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



# ------------------------------------------------------------------------------------------
# step 5: the result
# ------------------------------------------------------------------------------------------


def _message(rec: Records, t_end, n_rec_t, event: StopEvent | None = None):
    """(status code, message) from the run status and the table of :data:`~singletrack.layout.STATUS`."""
    code = int(rec.status[layout.ST_CODE])
    q = layout.QUANTITIES.get(int(rec.status[layout.ST_WHAT]), layout.QTY_UNKNOWN)
    template = layout.STATUS.get(code, layout.STATUS[layout.STATUS_INTERRUPTED]).template
    msg = template.format(t_end=t_end, t=float(rec.fault[layout.FAULT_TIME]),
                          last=float(n_rec_t) if n_rec_t is not None else 0.0,
                          value=abs(float(rec.fault[layout.FAULT_VALUE])), name=q.name, what=q.what, key=q.key,
                          rule=event.name if event is not None else "")
    return code, msg


def _result(req: _Request, prob: Problem, grid: Grid, buf: Buffers, resolved, secs, wall, obs=None, event=None):
    rec = buf.records
    n = int(rec.info[layout.OUT_COUNT])
    t = rec.t[:n]
    v = rec.rows[:n]

    dyn = obs is not None and obs.get("kind") == "controller"
    so = None if obs is None or dyn else obs["sampled"]
    fill_columns(v, t, so, *(obs["run"][:2] if so is not None and "run" in obs else (None, None)))
    code, msg = _message(rec, prob.t_end, t[-1] if n else None, event)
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
    if dyn:
        resolved["controller"] = {"statespace": obs["sampled"].describe(), "delay": controller.delay,
                                  "delay_initial": controller.delay_initial,
                                  "saturation": "none" if sat is None else sat}
    elif controller is not None:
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
    if event is not None:
        stats["stop"] = {"rule": event.name, "index": event.index, "t": event.t}
    if obs is not None and not dyn:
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
    """The initial profiles of a run as JSON-safe values ("callable" for a function of ξ)."""
    return ["callable" if callable(s) else to_jsonable(np.asarray(s, dtype=float)) for s in desc]
