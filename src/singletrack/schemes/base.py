"""The driver-scheme contract: the problem, the buffers, the grid and the scheme interface.

The driver (:func:`singletrack.simulation.simulate`) owns the time lattice, the inputs, the
delay history, the events (outputs, input discontinuities) and the saved results. It builds a
complete, frozen :class:`Problem` once, before any scheme sees it, then asks the scheme for a
:class:`Grid`, allocates the :class:`Buffers` and runs the scheme's :class:`Stepper`. A scheme

* declares what it is: ``name``, ``order`` (None for spectral), ``reference``;
* checks that it can run a problem and that the step is stable (:meth:`Scheme.grid`),
  *before* the first step, raising :class:`~singletrack.errors.SchemeError` with the limit;
* proposes a lattice step for a requested accuracy (:meth:`Scheme.grid`);
* builds a :class:`Stepper` that advances the state over lattice steps with compiled code.

Compiled kernels receive the packed arrays as named tuples (:class:`KernelInputs`,
:class:`History`, :class:`Records`, :class:`Clock`); the slots inside each array are named in
:mod:`singletrack.layout`.

Register a new scheme with :func:`singletrack.schemes.register`; the convergence tests are
parametrized over the registry, so a new scheme is tested the day it is registered.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

import numpy as np

from ..control.laws import Constant, feedback_law
from ..errors import SchemeError
from ..layout import EV_BREAK, EV_JUMP, EV_OUTPUT, EV_SPLIT, EV_ZOUT

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from ..control.laws import StateFeedback, SteeringProfile
    from ..model import SingleTrack

__all__ = ["Scheme", "Stepper", "Grid", "Problem", "Buffers", "KernelInputs", "History", "Records", "Clock",
           "lattice_steps", "EV_OUTPUT", "EV_ZOUT", "EV_BREAK", "EV_SPLIT", "EV_JUMP"]


# ------------------------------------------------------------------------------------------
# what compiled kernels receive
# ------------------------------------------------------------------------------------------


class KernelInputs(NamedTuple):
    """The problem's packed, read-only arrays (slots: :mod:`singletrack.layout`)."""

    phys: np.ndarray     #: physics vector (AX_*, VEH_*), :func:`~singletrack.schemes._physics.pack_physics`
    inp: np.ndarray      #: open-loop input vector (INP_*)
    table_t: np.ndarray  #: times of a tabulated profile [s]
    table_u: np.ndarray  #: (n, 2) steering of a tabulated profile [rad]
    ctrl: np.ndarray     #: control vector (CT_*)
    bounds: np.ndarray   #: divergence bounds (BOUND_*)


class History(NamedTuple):
    """Ring buffer of the delayed state: (t_k, X_k, Ẋ(t_k−), Ẋ(t_k+)), written by ``hist_push``."""

    t: np.ndarray        #: (cap,) times [s]
    X: np.ndarray        #: (cap, 2) states
    dleft: np.ndarray    #: (cap, 2) left derivatives
    dright: np.ndarray   #: (cap, 2) right derivatives
    info: np.ndarray     #: int64 (HIST_*)


class Records(NamedTuple):
    """What the kernels write back: time series, profiles, status."""

    t: np.ndarray        #: (n,) sample times [s]
    rows: np.ndarray     #: (n, NREC) record columns (REC_*)
    info: np.ndarray     #: int64 (OUT_*)
    xi: np.ndarray       #: (k,) output grid of the profiles
    z_t: np.ndarray      #: (m,) profile times [s]
    z: np.ndarray        #: (m, 2, k) z_i(ξ, t)
    z_delta: np.ndarray  #: (m, 2, k) z_i − ẑ_i(ξ, α_i(t))
    z_info: np.ndarray   #: int64 (ZOUT_*)
    status: np.ndarray   #: int64 (ST_*)
    fault: np.ndarray    #: float64 (FAULT_*)


class Clock(NamedTuple):
    """The time lattice t_n = n dt, n = 0..nsteps (the last point is t_end)."""

    dt: float
    nsteps: int
    t_end: float


def lattice_steps(t_end: float, dt: float) -> int:
    """Number of lattice steps of [0, t_end] with step dt (the last one may be shorter)."""
    return max(1, int(math.ceil(t_end / dt - 1e-9)))


# ------------------------------------------------------------------------------------------
# the problem
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Problem:
    """Everything a scheme needs, resolved and validated by the driver before the scheme sees it.

    The arrays are read-only. Built once by :func:`singletrack.simulation.simulate`.

    Attributes
    ----------
    model : SingleTrack
        The physics (``eq:rigid``, ``Eq:PDEz``/``Eq:PDEzFlex``, ``eq:Fi``).
    kernel : KernelInputs
        The packed arrays of the compiled kernels.
    x0, x_star : ndarray (2,)
        Initial state and target (of the feedback and of the norm) [rad, rad/s].
    initial : object
        Initial bristle profiles: ``initial.values(i, xi)`` and ``initial.desc``.
    t_end : float
        Final time [s].
    delay : float
        Input delay δ_U [s] (0 in open loop).
    output_dt, z_output_dt : float
        Sampling of the time series and of the profiles [s].
    breaks : tuple of (float, str)
        Input discontinuities in (0, t_end): ("jump" | "kink"), sorted.
    profile : SteeringProfile
        Open-loop steering U_ol(t).
    feedback : StateFeedback or None
        Delayed state feedback (``eq:controlLwX``).
    saturation : float or None
        Steering limit [rad].
    frozen_vehicle : bool
        X held fixed (tire test rig).
    vehicle_time_scale : float
        1/|λ|max of the reduced (closed-loop) linearization [s] (step bound).
    input_frequency : float
        Frequency of a sine input [Hz] (0 otherwise).
    """

    model: SingleTrack
    kernel: KernelInputs
    x0: np.ndarray
    x_star: np.ndarray
    initial: Any
    t_end: float
    delay: float
    output_dt: float
    z_output_dt: float
    breaks: tuple
    profile: SteeringProfile
    feedback: StateFeedback | None
    saturation: float | None
    frozen_vehicle: bool
    vehicle_time_scale: float = math.inf
    input_frequency: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "kernel", KernelInputs(*(_readonly(a) for a in self.kernel)))
        object.__setattr__(self, "x0", _readonly(self.x0))
        object.__setattr__(self, "x_star", _readonly(self.x_star))
        object.__setattr__(self, "breaks", tuple(self.breaks))

    def z0_values(self, i, xi):
        """Initial profile z0_i at the points xi."""
        return self.initial.values(i, xi)

    def h_physics(self, rtol) -> float:
        """Step bound from the vehicle and input time scales at the requested accuracy."""
        rt = 1e-5 if rtol is None else rtol
        fac = 0.02 * (rt / 1e-5) ** 0.25
        h = fac * self.vehicle_time_scale
        if self.input_frequency > 0:
            h = min(h, fac / self.input_frequency)
        return h

    def a_estimate(self) -> float:
        """A priori largest relaxation coefficient a = σ̄0|α|_ε/μ_min: slips at t = 0, when the
        delayed feedback switches on (with X0), and with the input amplitude added."""

        x0 = np.asarray(self.x0, dtype=float)
        U0 = self.profile.value(0.0)
        amp = np.abs(U0)
        if not isinstance(self.profile, Constant):
            for t in np.linspace(0.0, self.t_end, 101):
                amp = np.maximum(amp, np.abs(self.profile.value(float(t))))
        cands = [feedback_law(U0, None, x0, saturation=self.saturation)]
        if self.feedback is not None:
            cands.append(feedback_law(U0, self.feedback.gain, x0, self.feedback.x_star, self.saturation))
        best = 0.0
        for U in cands:
            al = np.abs(self.model.alpha(x0, U))
            chi = self.model.params.vehicle.chi
            al = np.maximum(al, np.abs(self.model.alpha(x0, np.zeros(2))) + amp * np.array([1.0, chi]))
            for i, ax in enumerate(self.model.axles):
                mu_min = min(float(ax.g.lower_bound), float(ax.mu.lower_bound))
                best = max(best, ax.sb0 * math.sqrt(al[i] ** 2 + ax.eps) / mu_min)
        return best

    def check_step_delay(self, h: float, scheme: str) -> None:
        """Refuse a fixed step ``h`` [s] above the input delay (a scheme that interpolates the
        delayed state from completed steps needs Δt ≤ δ_U)."""
        if self.feedback is not None and self.delay > 0 and h > self.delay * (1 + 1e-12):
            raise SchemeError(
                f"`simulation.dt` = {h:g} s is larger than the input delay controller.delay = {self.delay:g} s; "
                f"scheme '{scheme}' interpolates the delayed state from completed steps, so it needs "
                f"dt ≤ {self.delay:g} s")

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


def _readonly(a) -> np.ndarray:
    """A read-only array with the values of ``a`` (a copy unless ``a`` is read-only already)."""
    a = np.asarray(a)
    if a.flags.writeable:
        a = a.copy()
        a.setflags(write=False)
    return a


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


@dataclass(frozen=True, eq=False)
class Buffers:
    """The arrays a run writes: the delay history and the records (allocated by the driver)."""

    history: History
    records: Records


# ------------------------------------------------------------------------------------------
# grid, stepper, scheme
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Grid:
    """The discretization a scheme chose: lattice step and per-axle spatial resolution.

    ``nsteps`` (lattice steps up to t_end, :func:`lattice_steps`) is filled in by the driver.
    """

    dt: float
    cells: tuple[int, int]
    dxi: tuple[float, float]
    info: dict = field(default_factory=dict)
    nsteps: int = 0

    def clock(self, t_end: float) -> Clock:
        """The time lattice of a run to ``t_end`` for the compiled kernels."""
        return Clock(float(self.dt), int(self.nsteps), float(t_end))

    def to_dict(self) -> dict:
        return {"dt": self.dt, "cells": list(self.cells), "dxi": list(self.dxi), **self.info, "nsteps": self.nsteps}


class Stepper(ABC):
    """Advance the coupled state over lattice steps ``[n0, n1)`` (compiled inner loop)."""

    @abstractmethod
    def advance(self, n0: int, n1: int, ev_t: np.ndarray, ev_f: np.ndarray) -> None: ...

    def close(self) -> None:  # noqa: B027 - optional hook, a no-op by default
        """Release resources (registered callables)."""


class Scheme(ABC):
    """Base class of the PDE schemes. Subclasses are small final classes that declare their name and order."""

    #: registry name
    name: ClassVar[str] = "abstract"
    #: convergence order in Δt at fixed ratios (None for spectral schemes)
    order: ClassVar[int | None] = None
    #: literature reference
    reference: ClassVar[str] = ""
    #: whether ``rtol`` sets the grid
    supports_rtol: ClassVar[bool] = False

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"

    @abstractmethod
    def grid(self, problem: Problem, dt: float | None, nxi: int, rtol: float | None) -> Grid:
        """Choose (or validate) the discretization; raise SchemeError before any step."""

    def extra_events(self, problem: Problem, grid: Grid) -> list[tuple[float, int]]:
        """Scheme-internal step boundaries (time, flag) the driver should add."""
        return []

    @abstractmethod
    def stepper(self, problem: Problem, grid: Grid, buffers: Buffers) -> Stepper:
        """A stepper holding the semi-discrete state, initialized from ``problem``."""
