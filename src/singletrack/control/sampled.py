r"""The observer in simulation: sensors and the exact zero-order-hold discretization.

The sensors sample the outputs of the *full* model at the sensor times :math:`t_k = kT`
(``observer.sample_rate``; 0 samples at every output time ``simulation.output_dt``):
:math:`r`, :math:`a_y = -(F_{y1} + F_{y2})/m` from the tire forces of the PDE state, or β, each with
a constant ``bias`` and additive Gaussian noise of standard deviation ``noise`` (a
:func:`numpy.random.default_rng` stream seeded by ``seed``), held until the next sample.

With the measurement :math:`y_k` and the applied steering :math:`u_k` held over
:math:`[t_k, t_{k+1})`, the observer ODE of :mod:`singletrack.control.observer` is integrated
exactly (zero-order hold):

.. math::

    \hat x_{k+1} = \Phi\hat x_k + \Gamma\begin{pmatrix} u_k - U^* \\ y_k - y^*\end{pmatrix}, \qquad
    \Phi = e^{A_oT}, \quad \Gamma = \int_0^T e^{A_o\tau}d\tau\,(B_o\ \ L),

:math:`A_o = \tilde A_1 - LC_y`, :math:`B_o = \tilde G_1 - LD_y`, both read off one matrix
exponential of the augmented matrix (:func:`scipy.linalg.expm`). :math:`y^*` is the output at
the equilibrium: :math:`(\beta^*, r^*, a_y^* = v_xr^*)`. The feedback over
:math:`[t_k, t_{k+1})` is :math:`F\hat x(t_k - \delta_U)`, the estimate of the last sample at or
before :math:`t_k - \delta_U` (a digital controller at the sensor rate); before
:math:`\delta_U` it is zero (``delay_initial = "zero"``) or uses :math:`\hat x_0` (``"hold"``).

The driver loop (:class:`singletrack.simulation.Run` with an :class:`ObserverLoop`) advances
the scheme's stepper one sensor period at a time and sets the estimate in the control vector
(``CT_OBS``, ``CT_XHAT_*`` of :mod:`singletrack.layout`), which
:func:`singletrack.control.laws.control_input` reads instead of the delayed state. The schemes
need no change beyond evaluating their feedback with ``control_input`` (compiled schemes) or
reading the same slots (Python schemes), and recording the rows of the output times.

The estimate is bounded like the state: :math:`|\hat\beta|` beyond ``simulation.bound_beta``
or :math:`|\hat r|` beyond ``simulation.bound_r`` stops the run with the bound status
(quantities ``beta_hat``, ``r_hat``), never a completed run with an absurd estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import layout
from ..errors import ConfigError, SchemeError

__all__ = ["SampledObserver", "sampled_observer", "ObserverLoop", "SampledController", "sampled_controller",
           "ControllerLoop", "measure"]


@dataclass(frozen=True, eq=False)
class SampledObserver:
    """The observer, its sensors and its ZOH discretization for one run (module docstring).

    Attributes
    ----------
    design : ObserverDesign
    period : float
        Sensor period T [s] (a multiple of the output interval).
    every : int
        Output rows per sensor period.
    Phi, Gamma : ndarray
        :math:`e^{A_oT}` (2×2) and :math:`\\int_0^Te^{A_o\\tau}d\\tau\\,(B_o\\ L)` (2×(2+ny)).
    noise, bias : ndarray (ny,)
        Sensor noise standard deviation and bias per output [output unit].
    seed : int
    xhat0 : ndarray (2,)
        Initial estimate (absolute) [rad, rad/s].
    x_star, u_star, y_star : ndarray
        The equilibrium the deviations refer to.
    """

    design: object
    period: float
    every: int
    Phi: np.ndarray
    Gamma: np.ndarray
    noise: np.ndarray
    bias: np.ndarray
    seed: int
    xhat0: np.ndarray
    x_star: np.ndarray
    u_star: np.ndarray
    y_star: np.ndarray
    mass: float

    def describe(self) -> dict:
        d = self.design.to_dict()
        d.update({"period": self.period, "noise": self.noise.tolist(), "bias": self.bias.tolist(),
                  "seed": self.seed, "initial": self.xhat0.tolist()})
        return d

    def measure(self, row, rng) -> np.ndarray:
        """Sensor readings of one record row (absolute outputs with bias and noise)."""
        y = measure(row, self.design.outputs, self.mass) + self.bias
        if np.any(self.noise > 0):
            y += self.noise * rng.standard_normal(y.size)
        return y


def measure(row, outputs, mass: float) -> np.ndarray:
    """The outputs (β, r, a_y = −(F_y1 + F_y2)/m) of one record row, absolute, without sensor errors."""
    y = np.empty(len(outputs))
    for j, o in enumerate(outputs):
        if o == "r":
            y[j] = row[layout.REC_R]
        elif o == "beta":
            y[j] = row[layout.REC_BETA]
        else:
            y[j] = -(row[layout.REC_FY1] + row[layout.REC_FY2]) / mass
    return y


def sampled_observer(design, *, model, output_dt: float, x0, x_star, u_star) -> SampledObserver:
    """The :class:`SampledObserver` of a design for one run (options in ``design.sim``)."""
    from scipy.linalg import expm

    sim = design.sim
    ny = len(design.outputs)
    rate = float(sim.get("sample_rate", 0.0) or 0.0)
    if rate > 0:
        ratio = 1.0 / (rate * output_dt)
        every = int(round(ratio)) if np.isfinite(ratio) else 0  # a tiny rate overflows: refused below
        if every < 1 or abs(every * output_dt * rate - 1.0) > 1e-6:
            raise ConfigError("observer.sample_rate", rate,
                              f"a rate whose period is a multiple of simulation.output_dt = {output_dt:g} s "
                              f"(at most {1.0 / output_dt:g} Hz)",
                              "The sensors are read at the output times; set simulation.output_dt to the sensor "
                              "period or a divisor of it.")
    else:
        every = 1
    T = every * output_dt
    noise = np.asarray(sim.get("noise", [0.0] * ny), dtype=float)
    bias = np.asarray(sim.get("bias", [0.0] * ny), dtype=float)
    init = sim.get("initial", "equilibrium")
    xs = np.asarray(x_star, dtype=float)
    if isinstance(init, str):
        xhat0 = np.asarray(x0, dtype=float).copy() if init == "truth" else xs.copy()
    else:
        xhat0 = np.asarray(init, dtype=float)
    Ao = design.error_matrix
    Bo = design.B - design.L @ design.D
    nin = 2 + ny
    M = np.zeros((2 + nin, 2 + nin))
    M[:2, :2] = Ao
    M[:2, 2:] = np.hstack([Bo, design.L])
    E = expm(M * T)
    vx = model.params.vehicle.vx
    ystar = np.array([{"r": xs[1], "beta": xs[0], "ay": vx * xs[1]}[o] for o in design.outputs])
    return SampledObserver(design=design, period=T, every=every, Phi=E[:2, :2], Gamma=E[:2, 2:], noise=noise,
                           bias=bias, seed=int(sim.get("seed", 0)), xhat0=xhat0, x_star=xs,
                           u_star=np.asarray(u_star, dtype=float), y_star=ystar, mass=model.params.vehicle.m)


class _SampledLoop:
    """What the observer's and the controller's loops share: one sensor period per chunk of lattice
    steps (:attr:`span`), and the record row of a sensor time (:meth:`_row`)."""

    def __init__(self, period: float, h: float, rec, ctrl, what: str, hint: str):
        T = period
        if abs(T / h - round(T / h)) > 1e-6 or round(T / h) < 1:
            raise SchemeError(f"the {what} {T:g} s is not a multiple of the scheme's lattice step {h:g} s: the "
                              f"sensors are read between lattice steps. {hint}")
        self.rec, self.ctrl = rec, ctrl
        self.span = int(round(T / h))
        self.tol = 1e-9 * h
        self.ptr = 0

    def _row(self, tk: float):
        """The record row at the sensor time ``tk`` (the output events hold every sensor time)."""
        rec, tol = self.rec, self.tol
        rows = int(rec.info[layout.OUT_COUNT])
        while self.ptr < rows and rec.t[self.ptr] < tk - tol - 1e-12:
            self.ptr += 1
        # (pragma: the output events hold every t_k)
        if self.ptr >= rows or abs(rec.t[self.ptr] - tk) > tol + 1e-12:  # pragma: no cover
            raise RuntimeError(f"no record row at the sensor time {tk:g} s")
        return rec.rows[self.ptr]


class ObserverLoop(_SampledLoop):
    r"""The observer's part of the driver loop: one sensor period per chunk of lattice steps.

    The driver (:class:`singletrack.simulation.Run`, the one loop of every run) advances the
    stepper :attr:`span` lattice steps (one sensor period T) at a time and calls
    :meth:`sample` between chunks; this reads the sensors at :math:`t_k`, updates the estimate
    to :math:`\hat x_{k+1}` and sets the (delayed) estimate the next chunk feeds back.

    A diverging estimate stops the run like a diverging state: when :math:`|\hat\beta|` or
    :math:`|\hat r|` exceeds ``simulation.bound_beta`` / ``simulation.bound_r`` (or is not
    finite), the run status is :data:`~singletrack.layout.STATUS_BOUND` with the
    quantity ``beta_hat`` / ``r_hat`` and the sensor time of that estimate; the record keeps the
    rows up to then, fed back with estimates within the bounds.
    """

    def __init__(self, obs: SampledObserver, rec, ctrl, h: float, delay: float, hold: bool, bounds):

        T = obs.period
        super().__init__(T, h, rec, ctrl, "observer's sensor period",
                         "Set simulation.dt to the sensor period or a divisor of it (or change observer.sample_rate "
                         "/ simulation.output_dt).")
        self.obs, self.hold = obs, bool(hold)
        self.bounds = np.asarray(bounds, dtype=float)[[layout.BOUND_BETA, layout.BOUND_R]]
        if not np.all(np.abs(obs.xhat0) <= self.bounds):
            raise ConfigError("observer.initial", obs.xhat0.tolist(),
                              f"an initial estimate within |β̂| ≤ simulation.bound_beta = {self.bounds[0]:g} rad and "
                              f"|r̂| ≤ simulation.bound_r = {self.bounds[1]:g} rad/s")
        self.rng = np.random.default_rng(obs.seed)
        self.dlag = int(math.ceil(delay / T - 1e-9)) if delay > 0 else 0
        self.dev = [obs.xhat0 - obs.x_star]
        self.ts, self.ys = [], []
        _write(ctrl, layout.CT_OBS, layout.OBS_ESTIMATE)
        self._feed()

    def _feed(self):
        """Set the estimate fed back over the next period: x̂(t_k − δ_U), the last sample at or before."""
        k = len(self.dev) - 1
        j = k - self.dlag
        xh = self.obs.x_star + self.dev[max(j, 0)]
        _write(self.ctrl, layout.CT_XHAT_BETA, xh[0], layout.CT_XHAT_R, xh[1],
               layout.CT_XHAT_USE, 1.0 if (j >= 0 or self.hold) else 0.0)

    def sample(self, n1: int) -> None:
        """Between chunks (the stepper is at t_{k+1}): read the row at t_k, update, check, feed back."""
        obs, rec = self.obs, self.rec
        k = len(self.dev) - 1
        tk = k * obs.period
        row = self._row(tk)
        y = obs.measure(row, self.rng)
        u = row[layout.REC_U] - obs.u_star
        d = obs.Phi @ self.dev[k] + obs.Gamma @ np.concatenate([u, y - obs.y_star])
        self.dev.append(d)
        self.ts.append(tk)
        self.ys.append(y)
        xh = np.abs(obs.x_star + d)
        bad = ~(xh <= self.bounds)  # also NaN
        if np.any(bad):
            i = int(np.argmax(bad))
            rec.status[layout.ST_CODE] = layout.STATUS_BOUND
            rec.status[layout.ST_WHAT] = (layout.QTY_BETA_HAT, layout.QTY_R_HAT)[i]
            rec.fault[layout.FAULT_TIME] = (k + 1) * obs.period
            rec.fault[layout.FAULT_VALUE] = xh[i]
            return
        self._feed()

    def result(self):
        """``(t_k, xhat_k, y_k)``: the sensor times [s], the estimates (absolute), the readings."""
        ny = len(self.obs.design.outputs)
        return (np.asarray(self.ts), self.obs.x_star + np.asarray(self.dev),
                np.asarray(self.ys).reshape(-1, ny))


def _write(ctrl, *slots_values):
    """Set slots of the control vector, which the compiled kernels take read-only (so it stays so)."""
    ctrl.flags.writeable = True
    try:
        for i in range(0, len(slots_values), 2):
            ctrl[slots_values[i]] = slots_values[i + 1]
    finally:
        ctrl.flags.writeable = False


def fill_columns(rows, t, obs: SampledObserver | None, t_k, xhat):
    """Write β̂, r̂ and the estimation error into the record rows (in place).

    Without an observer the feedback uses X itself: the estimate columns are the state and the
    error is zero. With one, a row at time t holds the estimate of the last sensor time ≤ t
    (the held estimate), the initial estimate before the first update.
    """
    if obs is None:
        rows[:, layout.REC_X_HAT] = rows[:, layout.REC_X]
        rows[:, layout.REC_ERR] = 0.0
        return
    T = obs.period
    j = np.floor(t / T + 1e-9).astype(int)
    j = np.clip(j, 0, xhat.shape[0] - 1)
    rows[:, layout.REC_X_HAT] = xhat[j]
    rows[:, layout.REC_ERR] = xhat[j] - rows[:, layout.REC_X]


# ------------------------------------------------------------------------------------------
# a dynamic controller in simulation: the same sampled loop, its ZOH discretization
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SampledController:
    r"""A dynamic controller (:class:`~singletrack.control.lti.LTIController`) run as a digital one.

    At the sensor times :math:`t_k = kT` the outputs :math:`y_k` are read (no noise), the state
    advances by the exact zero-order hold of :math:`\dot x_K = A_Kx_K + B_K(y - y^*)`,

    .. math::

        x_{k+1} = \Phi x_k + \Gamma(y_k - y^*), \qquad \Phi = e^{A_KT}, \quad
        \Gamma = \int_0^T e^{A_K\tau}d\tau\,B_K,

    and the command :math:`v_k = C_Kx_k + D_K(y_k - y^*)` is held from :math:`t_k + \delta_U` for
    one period (δ_U rounded up to whole periods). The sample at :math:`t_k` is read when the
    run reaches :math:`t_{k+1}`, so with δ_U < T the command acts from :math:`t_{k+1}` (one
    period of computation, as an ECU's). As T → 0 the run tends to the continuous controller
    at first order in T (``docs/controllers.md``).

    Attributes
    ----------
    controller : LTIController
    period : float
        T [s] (the output interval ``simulation.output_dt``).
    Phi, Gamma : ndarray
    y_star : ndarray (n_y,)
        The outputs at the equilibrium: β*, r*, a_y* = v_x r*.
    mass : float
    """

    controller: object
    period: float
    Phi: np.ndarray
    Gamma: np.ndarray
    y_star: np.ndarray
    mass: float

    def describe(self) -> dict:
        d = self.controller.describe()
        d["period"] = self.period
        return d


def sampled_controller(controller, *, model, output_dt: float, x_star) -> SampledController:
    """The :class:`SampledController` of a controller for one run (period: the output interval)."""
    from scipy.linalg import expm

    K = controller
    nk, ny = K.order, len(K.inputs)
    T = float(output_dt)
    M = np.zeros((nk + ny, nk + ny))
    M[:nk, :nk] = K.A
    M[:nk, nk:] = K.B
    E = expm(M * T)
    xs = np.asarray(x_star, dtype=float)
    vx = model.params.vehicle.vx
    ystar = np.array([{"r": xs[1], "beta": xs[0], "ay": vx * xs[1]}[o] for o in K.inputs])
    return SampledController(controller=K, period=T, Phi=E[:nk, :nk], Gamma=E[:nk, nk:], y_star=ystar,
                             mass=model.params.vehicle.m)


class ControllerLoop(_SampledLoop):
    r"""The dynamic controller's part of the driver loop: one sensor period per chunk (as :class:`ObserverLoop`).

    A controller state that is not finite stops the run with the non-finite status (quantity
    ``force``: the command it would apply); the record keeps the rows up to then.
    """

    def __init__(self, sc: SampledController, rec, ctrl, h: float, delay: float):
        T = sc.period
        super().__init__(T, h, rec, ctrl, "controller's sample period (simulation.output_dt)",
                         "Set simulation.dt to a divisor of it.")
        self.sc = sc
        self.dlag = int(math.ceil(delay / T - 1e-9)) if delay > 0 else 0
        self.x = [np.zeros(sc.controller.order)]
        self.cmd = []
        self.ts, self.ys = [], []
        _write(ctrl, layout.CT_OBS, layout.OBS_COMMAND, layout.CT_XHAT_USE, 0.0)

    def sample(self, n1: int) -> None:
        """Between chunks (the stepper is at t_{k+1}): read the row at t_k, update, feed the delayed command."""
        sc, rec = self.sc, self.rec
        K = sc.controller
        k = len(self.x) - 1
        tk = k * sc.period
        y = measure(self._row(tk), K.inputs, sc.mass)
        dy = y - sc.y_star
        v = K.C @ self.x[k] + K.D @ dy
        x = sc.Phi @ self.x[k] + sc.Gamma @ dy
        self.x.append(x)
        self.cmd.append(v)
        self.ts.append(tk)
        self.ys.append(y)
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
            rec.status[layout.ST_CODE] = layout.STATUS_NONFINITE
            rec.status[layout.ST_WHAT] = layout.QTY_FORCE
            rec.fault[layout.FAULT_TIME] = (k + 1) * sc.period
            rec.fault[layout.FAULT_VALUE] = math.nan
            return
        # v_k acts from t_k + δ_U: over [t_{k+1}, t_{k+2}) the last command with t_j + δ_U ≤ t_{k+1}
        # (v_k itself when δ_U < T: it is known at t_{k+1} only)
        j = min(k, k + 1 - self.dlag)
        if j >= 0:
            c = self.cmd[j]
            _write(self.ctrl, layout.CT_CMD_DELTA1, c[0], layout.CT_CMD_DELTA2, c[1], layout.CT_XHAT_USE, 1.0)

    def result(self):
        """``(t_k, x_K, y_k)``: the sample times [s], the controller states after each, the readings."""
        ny = len(self.sc.controller.inputs)
        return (np.asarray(self.ts), np.asarray(self.x[1:]).reshape(len(self.ts), -1),
                np.asarray(self.ys).reshape(-1, ny))
