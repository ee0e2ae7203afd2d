r"""The relaxation-length tire as a simulation scheme: the reduced model with a first-order force lag.

The nonlinear twin of the lumped ``relaxation`` tire variant of the linear analysis
(:mod:`singletrack.spectra.variants`, ``docs/tire_models.md``). The state is
:math:`(\beta, r, F_{y1}, F_{y2})`: the vehicle (``eq:rigid``) driven by the axle forces, each
force lagging the steady force of the current slip angle,

.. math::

    \dot X = A_1X + G_1F_y, \qquad
    \tau_i\dot F_{yi} + F_{yi} = \hat F_{yi}(\alpha_i(t)), \qquad
    \alpha(t) = A_2X(t) + G_2U(t),

with :math:`\hat F_y` the exact steady force of Lemma ``prop:pass`` (``eq:functionPhi``), read
from the same cubic-Hermite table as the quasi-static scheme (:mod:`singletrack.tabulated`), and
:math:`U(t)` the same steering: open-loop profile, delayed state feedback, saturation
(``eq:controlLwX``), evaluated by the compiled :func:`~singletrack.control.laws.control_input`
at every stage, with :func:`~singletrack.control.laws.hist_push` of (X, Ẋ) at every step start
(the delay history holds the vehicle state; the forces are not fed back).

The relaxation times
--------------------
:math:`\tau_i = -H_i'(0)/H_i(0)` of the exact tire transfer function linearized at the zero
equilibrium (:math:`\alpha^* = 0`), the relaxation length :math:`\sigma_i = v_x\tau_i`: the
one first-order lag with the exact steady gain and the exact first moment at small slip
(:func:`singletrack.spectra.variants.relaxation_time`, which owns the formula). τ is held
constant over the run, as the lumped tires of commercial vehicle-dynamics codes do (one
relaxation length per tire, from the small-slip linearization). Consequences:

* at every slip the steady state is exact: :math:`F = \hat F(\alpha)`, so the equilibria, the
  steady gains and the cornering stiffness :math:`\tilde C(\alpha^*) = d\hat F/d\alpha` are the
  exact model's at any :math:`\alpha^*`;
* linearized at the zero equilibrium the scheme *is* the linear ``relaxation`` variant
  (:func:`~singletrack.spectra.variants.variant_matrix`);
* linearized at :math:`\alpha^* \ne 0` it is the lag :math:`\tilde C(\alpha^*)/(1 + s\tau(0))`,
  while the exact tire's first moment gives :math:`\tau(\alpha^*)`, which is shorter: the
  relaxation coefficient :math:`a(\alpha) = \bar\sigma_0|\alpha|_\varepsilon/\bar g` grows with
  the slip (for the paper's tires τ(α*)/τ(0) ≈ 0.94 at α* = 0.02 rad and 0.72–0.75 at 0.1 rad,
  ``docs/schemes.md``). The scheme's transients away from small slip are therefore slower than
  the linear variant's at that operating point; their steady states are the same.

Because :mod:`singletrack.spectra` sits above this room, the scheme does not import the
formula: :mod:`singletrack.spectra.variants` hands its :func:`relaxation_time` to
:func:`use_relaxation_time` when it loads (the driver's imports load it before any run), and
:func:`relaxation_times` evaluates it on :func:`~singletrack.linearization.linearize_axle` at
α = 0. ``Relaxation(tau=(τ1, τ2))`` sets the times explicitly instead (the limit τ → 0 is the
quasi-static scheme).

Initial forces
--------------
:math:`F_{yi}(0) = \hat F_{yi}(\alpha_i(0^+))`, the steady force at the initial slip (the
steering :math:`U(0^+)` from the same ``control_input``), the lumped counterpart of the default
``initial.z = "steady"``; a given ``initial.z`` is ignored (the result's message says so).

Time integration
----------------
Classical RK4 on the four states with a fixed step (order 4). The step follows ``rtol`` by
:meth:`~singletrack.schemes.base.Problem.h_physics` with the vehicle time scale replaced by
:math:`\min(1/|\lambda|_{\max}, \tau_{\min})` (the force lag is the fastest mode), or is given as
``dt`` and then refused above the RK4 stability limit of the lag,
:math:`\Delta t \le 2.785\,\tau_{\min}` (:data:`RK4_REAL_STABILITY`), and above the input delay.

Records
-------
``Fy`` holds the lagged forces :math:`F_{yi}(t)`, ``alpha`` the slip angles. The lumped tire has no
bristle profile: as in the quasi-static scheme, ``z1`` and the profiles are the steady profile
:math:`\hat z(\xi, \alpha(t))` of the current slip, :math:`z_\delta = 0`, and the norm is
:math:`|X - X^*|`.

Reference: H. B. Pacejka, *Tire and Vehicle Dynamics*, 3rd ed. (2012), §7.2 (the first-order
relaxation-length model); the paper, reduced model ``eq:X_deltaRed0`` (τ → 0); classical RK4
(Kutta 1901).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import njit

from .. import layout
from ..callbacks import release_callables
from ..control import laws as _laws
from ..errors import ConfigError, SchemeError
from ..linearization import linearize_axle
from ..tabulated import force_table, table_force, table_with_fallback
from . import _lattice
from ._jit import run_kernel
from ._physics import axle_terms, slip_angles, steady_z, vehicle_rhs
from .base import Grid, Scheme, Stepper

__all__ = ["Relaxation", "relaxation_times", "use_relaxation_time", "RK4_REAL_STABILITY", "rx_rhs", "rx_run",
           "rx_work"]

#: the real stability interval of classical RK4: |hλ| ≤ 2.785… for real λ < 0 (root of 1 + z + z²/2 + z³/6 + z⁴/24 = 1)
RK4_REAL_STABILITY = 2.785293563405282

#: the function (axle linearization → τ [s]) that :func:`relaxation_times` evaluates; set by
#: :func:`use_relaxation_time` (:mod:`singletrack.spectra.variants` hands its ``relaxation_time``)
_TIME_SOURCE: list = []
#: params → (τ1, τ2) [s], the zero-equilibrium relaxation times per parameter set
_TIMES: dict = {}


def use_relaxation_time(fn) -> None:
    """Set the function ``fn(axle_linearization) -> τ [s]`` that :func:`relaxation_times` evaluates.

    Called by :mod:`singletrack.spectra.variants` with its
    :func:`~singletrack.spectra.variants.relaxation_time` when it loads (the room above owns the
    formula τ = −H′(0)/H(0)); clears the cache of :func:`relaxation_times`.
    """
    if not callable(fn):
        raise TypeError(f"use_relaxation_time: expected a callable, got {type(fn).__name__}")
    _TIME_SOURCE[:] = [fn]
    _TIMES.clear()


def relaxation_times(model) -> np.ndarray:
    r"""The relaxation times :math:`\tau_i = -H_i'(0)/H_i(0)` [s] of both axles at the zero equilibrium.

    Parameters
    ----------
    model : SingleTrack

    Returns
    -------
    ndarray (2,)
        τ1, τ2 [s] (cached per parameter set).

    Raises
    ------
    SchemeError
        When no formula was handed in (:func:`use_relaxation_time`), or a τ is not finite and > 0.
    """
    if not _TIME_SOURCE:
        raise SchemeError("scheme 'relaxation' needs the relaxation times τ_i = −H′_i(0)/H_i(0) of "
                          "singletrack.spectra.variants (import singletrack.spectra), or Relaxation(tau=(τ1, τ2))")
    try:
        key = model.params
        hit = _TIMES.get(key)
    except TypeError:  # unhashable user callables
        key, hit = None, None
    if hit is not None:
        return hit.copy()
    tau = np.array([float(_TIME_SOURCE[0](linearize_axle(ax, 0.0, stiffness=False))) for ax in model.axles])
    for i, t in enumerate(tau):
        if not (math.isfinite(t) and t > 0.0):
            raise SchemeError(f"scheme 'relaxation': the {('front', 'rear')[i]} tire's relaxation time "
                              f"τ = −H′(0)/H(0) = {t!r} s at the zero equilibrium is not a finite number > 0, "
                              "so it has no first-order lag; use scheme 'quasi-static' (τ → 0)")
    if key is not None:
        if len(_TIMES) > 32:
            _TIMES.clear()
        _TIMES[key] = tau
    return tau.copy()


def _check_tau(tau):
    """The option ``tau``: None, or a pair of finite numbers > 0 [s] (ConfigError otherwise)."""
    if tau is None:
        return None
    allowed = ("a pair (τ1, τ2) of relaxation times [s], finite and > 0, or None for τ_i = −H′_i(0)/H_i(0) "
               "at the zero equilibrium")
    try:
        t = np.asarray(tau, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError("tau", tau, allowed) from None
    if t.shape != (2,) or not np.all(np.isfinite(t)) or np.any(t <= 0.0):
        raise ConfigError("tau", tau, allowed)
    return (float(t[0]), float(t[1]))


# ------------------------------------------------------------------------------------------
# compiled parts
# ------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def rx_rhs(ph, F, dF, meta, itau, Y, U, al, fss, Yd):
    """Ẏ of the relaxation model for steering U, Y = (β, r, F_y1, F_y2): fills α, F̂_y(α) and Ẏ."""
    slip_angles(ph, Y, U, al)
    fss[0] = table_force(F, dF, meta, 0, al[0])
    fss[1] = table_force(F, dF, meta, 1, al[1])
    vehicle_rhs(ph, Y, Y[2], Y[3], Yd)
    Yd[2] = (fss[0] - Y[2]) * itau[0]
    Yd[3] = (fss[1] - Y[3]) * itau[1]


@njit(cache=True, error_model="numpy")
def _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, itau, t, side, tol, Y, U, al, fss, Yd):
    """U(t) by the shared control machinery (the vehicle part of Y), then Ẏ."""
    _laws.control_input(inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, t, side, tol, Y, U)
    rx_rhs(ph, F, dF, meta, itau, Y, U, al, fss, Yd)


@njit(cache=True, error_model="numpy")
def _axpy4(out, Y, f, k):
    """out = Y + f k on the four states."""
    for j in range(4):
        out[j] = Y[j] + f * k[j]


@njit(cache=True, error_model="numpy")
def _rk4_update4(out, Y, h, k1, k2, k3, k4):
    """out = Y + h/6 (k₁ + 2k₂ + 2k₃ + k₄) on the four states."""
    for j in range(4):
        out[j] = Y[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@njit(cache=True, error_model="numpy")
def _z1(ph, i, alpha, terms):
    """ẑ(1, α) of axle i (the steady profile's amplitude k and relaxation a from ``axle_terms``)."""
    axle_terms(ph, i, alpha, 0.0, 0.0, 0.0, terms)
    return steady_z(terms[i, layout.TERM_K], terms[i, layout.TERM_A], 1.0)


@run_kernel
def rx_run(kin, hist, out, clock, Y, itau, table, work, n0, n1, ev_t, ev_f):
    """Advance lattice steps [n0, n1) of the relaxation model by classical RK4 (and record).

    Parameters
    ----------
    kin, hist, out, clock : KernelInputs, History, Records, Clock
        The run-kernel arguments (:mod:`singletrack.schemes._lattice`); ``out`` gets the steady
        profiles of the current slip.
    Y : ndarray (4,)
        β, r, F_y1, F_y2 (advanced in place); the forces are set to F̂(α(0⁺)) at the first call.
    itau : ndarray (2,)
        1/τ_i [1/s].
    table : ForceTable
        The steady-force table.
    work : tuple
        Scratch arrays (:func:`rx_work`); ``work[-1][0]`` flags the initialized forces.
    n0, n1, ev_t, ev_f : int, int, ndarray, ndarray
        Lattice steps [n0, n1) and their events (:mod:`singletrack.schemes._lattice`).
    """
    (ph, inp, tt, tu, ctrl, bounds, ht, hX, hdl, hdr, hinfo, out_t, out_v, oinfo, xi_out, zt, zz, zd, zinfo, status,
     fstat, h, nfinal, t_end) = _lattice.kernel_arrays(kin, hist, out, clock)
    F, dF, meta = table.F, table.dF, table.meta
    (U, Ul, al, fss, al2, f2, k1, k2, k3, k4, kl, Ys, Yn, rec, terms, init) = work
    tol = 1e-9 * h
    if init[0] == 0.0:  # F(0) = F̂(α(0+)): the steady force at the initial slip
        _laws.control_input(inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, 0.0, 0, tol, Y, U)
        slip_angles(ph, Y, U, al)
        Y[2] = table_force(F, dF, meta, 0, al[0])
        Y[3] = table_force(F, dF, meta, 1, al[1])
        init[0] = 1.0
    ie = 0
    n = n0
    last_rec = -1e300
    while not _lattice.lattice_done(n, n1, nfinal):
        t_a, t_b = _lattice.step_window(n, h, nfinal, t_end)
        cur = t_a
        while True:
            fl, ie, nxt = _lattice.take_events(ev_t, ev_f, ie, cur, t_b, tol)
            final = n == nfinal
            hp = nxt - cur
            _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, itau, cur, 0, tol, Y, U, al, fss, k1)
            if _lattice.forces_nonfinite(k1, Y[2], Y[3], status, fstat, cur):
                return
            if not (math.isfinite(k1[2]) and math.isfinite(k1[3])):  # F̂(α) not finite
                _lattice.fault(status, fstat, layout.STATUS_NONFINITE, layout.QTY_FORCE, cur)
                return
            _lattice.fill_record(rec, Y, U, Y[2], Y[3], al, _z1(ph, 0, al[0], terms), _z1(ph, 1, al[1], terms))
            if fl & layout.EV_JUMP:
                _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, itau, cur, 1, tol, Y, Ul, al2, f2,
                       kl)
                _laws.hist_push(ht, hX, hdl, hdr, hinfo, cur, Y, kl, k1)
            else:
                _laws.hist_push(ht, hX, hdl, hdr, hinfo, cur, Y, k1, k1)
            if fl & (layout.EV_OUTPUT | layout.EV_ZOUT) or final:
                rec[layout.REC_NORM] = math.sqrt(_lattice.vehicle_norm2(Y, ctrl))
                last_rec = _lattice.output_row(out_t, out_v, oinfo, cur, rec, fl, final, last_rec)
                r = _lattice.zout_row(zt, zinfo, cur) if fl & layout.EV_ZOUT else -1
                if r >= 0:
                    for i in range(2):
                        axle_terms(ph, i, al[i], 0.0, 0.0, 0.0, terms)
                        for m in range(xi_out.shape[0]):
                            zz[r, i, m] = steady_z(terms[i, layout.TERM_K], terms[i, layout.TERM_A], xi_out[m])
                            zd[r, i, m] = 0.0
            if final:
                return
            # classical RK4 on (β, r, F_y1, F_y2)
            _axpy4(Ys, Y, 0.5 * hp, k1)
            _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, itau, cur + 0.5 * hp, 0, tol, Ys, U,
                   al2, f2, k2)
            _axpy4(Ys, Y, 0.5 * hp, k2)
            _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, itau, cur + 0.5 * hp, 0, tol, Ys, U,
                   al2, f2, k3)
            _axpy4(Ys, Y, hp, k3)
            _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, itau, nxt, 1, tol, Ys, U, al2, f2, k4)
            _rk4_update4(Yn, Y, hp, k1, k2, k3, k4)
            bad = _lattice.vehicle_fault(Yn, bounds, status, fstat)
            if bad == layout.STATUS_COMPLETED and not (math.isfinite(Yn[2]) and math.isfinite(Yn[3])):
                status[layout.ST_WHAT] = layout.QTY_FORCE
                bad = layout.STATUS_NONFINITE
            if bad != layout.STATUS_COMPLETED:
                _lattice.stop(status, fstat, bad, nxt)
                if _lattice.row_free(out_t, oinfo, cur, last_rec):
                    rec[layout.REC_NORM] = math.sqrt(_lattice.vehicle_norm2(Y, ctrl))
                    _lattice.write_row(out_t, out_v, oinfo, cur, rec, True)
                return
            for j in range(4):
                Y[j] = Yn[j]
            status[layout.ST_STEPS] += 1
            cur = nxt
            if abs(cur - t_b) <= tol:
                break
        n += 1


def rx_work():
    """Scratch arrays of :func:`rx_run` (the kernel does not allocate); the last one is the init flag."""
    z = np.zeros
    return (z(2), z(2), z(2), z(2), z(2), z(2), z(4), z(4), z(4), z(4), z(4), z(4), z(4), z(layout.NREC),
            z((2, layout.NTERM)), z(1))


class _RelaxationStepper(Stepper):
    def __init__(self, problem, grid, buf):
        self.p, self.b = problem, buf
        self.table, self.fid, _ = table_with_fallback(problem.model)
        self.Y = np.zeros(4)
        self.Y[:2] = np.asarray(problem.x0, dtype=float)
        self.itau = 1.0 / np.asarray(grid.info["tau"], dtype=float)
        self.work = rx_work()
        self.clock = grid.clock(problem.t_end)

    def advance(self, n0, n1, ev_t, ev_f):
        rx_run(self.p.kernel, self.b.history, self.b.records, self.clock, self.Y, self.itau, self.table, self.work,
               n0, n1, ev_t, ev_f)

    def close(self):
        release_callables([self.fid])


class Relaxation(Scheme):
    """The relaxation-length tire: τ_i Ḟ_i + F_i = F̂_i(α_i(t)) with the reduced vehicle, classical RK4.

    Parameters
    ----------
    tau : pair of float, optional
        Relaxation times τ1, τ2 [s]; default: τ_i = −H′_i(0)/H_i(0) of the exact tire at the zero
        equilibrium (:func:`relaxation_times`).
    """

    name = "relaxation"
    order = 4
    reference = ("first-order relaxation-length tire (Pacejka, Tire and Vehicle Dynamics, 2012, §7.2) with the "
                 "exact steady force and τ = −H′(0)/H(0) at α* = 0; classical RK4")
    supports_rtol = True
    #: simulates a lumped model, not the ODE-PDE (the full model's exact solutions do not apply)
    reduced = True

    def __init__(self, tau=None):
        self.tau = _check_tau(tau)

    def __repr__(self) -> str:
        return "Relaxation()" if self.tau is None else f"Relaxation(tau={self.tau!r})"

    def times(self, model) -> np.ndarray:
        """τ1, τ2 [s] of a run: the option ``tau``, else :func:`relaxation_times`."""
        return np.array(self.tau) if self.tau is not None else relaxation_times(model)

    def stability_dt(self, model) -> float:
        """The largest stable step [s]: :data:`RK4_REAL_STABILITY` × min τ_i (the force lag's RK4 limit)."""
        return RK4_REAL_STABILITY * float(np.min(self.times(model)))

    def grid(self, problem, dt, nxi, rtol):
        tau = self.times(problem.model)
        tmin = float(np.min(tau))
        if dt is not None:
            h = float(dt)
            problem.check_step_delay(h, self.name)
            limit = RK4_REAL_STABILITY * tmin
            if h > limit:
                raise SchemeError(
                    f"`simulation.dt` = {h:g} s is above the stability limit of scheme 'relaxation': classical RK4 "
                    f"on the force lag τ dF/dt + F = F̂(α) needs dt ≤ {RK4_REAL_STABILITY:.4g} τ_min = {limit:.4g} s "
                    f"(τ = {tau[0]:.4g} s, {tau[1]:.4g} s); give a smaller simulation.dt, or dt = 'auto' with "
                    "simulation.rtol, or scheme 'quasi-static' (the limit τ → 0)")
            how = "dt"
        else:
            scale = min(problem.vehicle_time_scale, tmin)
            h = dataclasses.replace(problem, vehicle_time_scale=scale).h_physics(rtol)
            if problem.feedback is not None and problem.delay > 0:
                h = min(h, problem.delay)
            h = problem.align(h)
            how = "rtol"
        built = force_table(problem.model)
        desc = problem.initial.desc
        z_txt = desc if isinstance(desc, str) else "given"
        note = (f"scheme 'relaxation' has no bristle state: initial.z ({z_txt}) is ignored, the forces start at "
                f"F̂(α(0)) and lag F̂(α(t)) with τ = {tau[0] * 1e3:.4g} ms, {tau[1] * 1e3:.4g} ms")
        vx = float(problem.model.params.vehicle.vx)
        return Grid(dt=h, cells=(0, 0), dxi=(0.0, 0.0),
                    info={"scheme": self.name, "set_by": how, "rtol": rtol, "tau": [float(t) for t in tau],
                          "relaxation_length": [float(vx * t) for t in tau],
                          "tau_from": "given" if self.tau is not None else "-H'(0)/H(0) at alpha* = 0",
                          "table_nodes": built.nodes, "table_error": built.error, "note": note})

    def stepper(self, problem, grid, buffers):
        return _RelaxationStepper(problem, grid, buffers)
