r"""The reduced nonlinear model as a simulation scheme: the quasi-static limit τ_z → 0 (``eq:X_deltaRed0``).

With no bristle state, each axle force is the steady force of the current slip angle,

.. math::

    \dot X = A_1 X + G_1\,\hat F_y(\alpha(t)),\qquad \alpha(t) = A_2X(t) + G_2U(t),

where :math:`\hat F_y` is the exact steady force of Lemma ``prop:pass`` (``eq:functionPhi``,
:func:`singletrack.steady.steady_force`) and :math:`U(t)` the same steering as for the full
model: open-loop profile, delayed state feedback, saturation (``eq:controlLwX``), evaluated by
the same compiled functions of :mod:`singletrack.control.laws` (:func:`~singletrack.control.laws.control_input`
at every stage, :func:`~singletrack.control.laws.hist_push` at every step start; the delayed
state comes from :func:`~singletrack.control.laws.delayed_state` inside ``control_input``).

Time integration: classical RK4 with a fixed step (order 4), the step chosen from ``rtol`` by
the driver's vehicle time scale (:meth:`~singletrack.schemes.base.Problem.h_physics`) or given
as ``dt``; with a delay the step divides δ_U (the delayed state is interpolated from completed
steps, as in the characteristics scheme).

The steady force in compiled code
---------------------------------
:math:`\hat F_y(\alpha)` is read from the steady-state room's cubic-Hermite table
(:mod:`singletrack.tabulated`), built once per parameter set to :data:`~singletrack.tabulated.TABLE_RTOL`
× max|F̂| with the exact force beyond it; the measured error is in ``grid.info["table_error"]``.

The scheme has no bristle state, so ``initial.z`` is ignored, and the result's message says
so. Its records hold the steady profile: ``z1`` is :math:`\hat z(1, \alpha)`, the profiles are
:math:`\hat z(\xi, \alpha(t))`, :math:`z_\delta = 0` and the norm is :math:`|X - X^*|`.

Reference: the paper, Theorem on the reduced model (``eq:X_deltaRed0``); P. Kokotović,
H. K. Khalil, J. O'Reilly, *Singular Perturbation Methods in Control* (1986), ch. 1;
classical RK4 (Kutta 1901).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import layout
from ..callbacks import release_callables
from ..control import laws as _laws
from ..tabulated import (  # noqa: F401 - re-exported: the scheme's table lives in the steady-state room
    ALPHA_SCALE,
    ALPHA_TABLE,
    TABLE_RTOL,
    ForceTable,
    force_many,
    force_table,
    table_force,
    table_with_fallback,
)
from . import _lattice
from ._jit import run_kernel
from ._physics import law_value, slip_angles, steady_z, vehicle_rhs
from .base import VERDICT_DIVERGED, VERDICT_FAILED, VERDICT_UNDECIDED, Grid, Scheme, Stepper

__all__ = ["QuasiStatic", "ForceTable", "force_table", "TABLE_RTOL", "ALPHA_TABLE", "qs_rhs", "qs_run", "qs_batch"]

@njit(cache=True, error_model="numpy")
def qs_rhs(ph, F, dF, meta, X, U, al, fy, Xd):
    """Ẋ of the reduced model (``eq:X_deltaRed0``) for steering U: fills α, F̂_y and Ẋ."""
    slip_angles(ph, X, U, al)
    fy[0] = table_force(F, dF, meta, 0, al[0])
    fy[1] = table_force(F, dF, meta, 1, al[1])
    vehicle_rhs(ph, X, fy[0], fy[1], Xd)


@njit(cache=True, error_model="numpy")
def _ka(ph, i, alpha):
    """(k, a) of the steady profile ẑ = k ξ φ(aξ) of axle i (Lemma ``prop:pass``)."""
    b = layout.AX * i
    vx = ph[layout.VEH_VX]
    gb = b + layout.AX_G
    mb = b + layout.AX_MU
    g = law_value(ph[gb + layout.LAW_KIND], ph[gb + layout.LAW_P1], ph[gb + layout.LAW_P2], ph[gb + layout.LAW_P3],
                  ph[gb + layout.LAW_P4], alpha, vx)
    mu = law_value(ph[mb + layout.LAW_KIND], ph[mb + layout.LAW_P1], ph[mb + layout.LAW_P2], ph[mb + layout.LAW_P3],
                   ph[mb + layout.LAW_P4], alpha, vx)
    eps = ph[b + layout.AX_EPS]
    ae = math.sqrt(alpha * alpha + eps) if eps > 0.0 else abs(alpha)
    return 2.0 * mu * alpha / g, ph[b + layout.AX_SB0] * ae / g


@njit(cache=True, error_model="numpy")
def _z1(ph, i, alpha):
    """ẑ(1, α) of axle i: the trailing-edge deflection of the steady profile."""
    kk, aa = _ka(ph, i, alpha)
    return steady_z(kk, aa, 1.0)


@njit(cache=True, error_model="numpy")
def _stage(kin_ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, t, side, tol, X, U, al, fy, Xd):
    """U(t) by the shared control machinery, then Ẋ of the reduced model."""
    _laws.control_input(inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, t, side, tol, X, U)
    qs_rhs(kin_ph, F, dF, meta, X, U, al, fy, Xd)


@run_kernel
def qs_run(kin, hist, out, clock, X, table, work, n0, n1, ev_t, ev_f):
    """Advance lattice steps [n0, n1) of the reduced model by classical RK4 (and record).

    Parameters
    ----------
    kin, hist, out, clock : KernelInputs, History, Records, Clock
        The run-kernel arguments (:mod:`singletrack.schemes._lattice`); ``out`` gets the steady
        profiles.
    X : ndarray (2,)
        β, r (advanced in place).
    table : ForceTable
        The steady-force table.
    work : tuple
        Scratch arrays (allocated by the stepper).
    n0, n1, ev_t, ev_f : int, int, ndarray, ndarray
        Lattice steps [n0, n1) and their events (:mod:`singletrack.schemes._lattice`).
    """
    (ph, inp, tt, tu, ctrl, bounds, ht, hX, hdl, hdr, hinfo, out_t, out_v, oinfo, xi_out, zt, zz, zd, zinfo, status,
     fstat, h, nfinal, t_end) = _lattice.kernel_arrays(kin, hist, out, clock)
    F, dF, meta = table.F, table.dF, table.meta
    (U, Ul, al, fy, k1, k2, k3, k4, kl, Xs, Xn, rec) = work
    tol = 1e-9 * h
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
            _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, cur, 0, tol, X, U, al, fy, k1)
            if _lattice.forces_nonfinite(k1, fy[0], fy[1], status, fstat, cur):
                return
            _lattice.fill_record(rec, X, U, fy[0], fy[1], al, _z1(ph, 0, al[0]), _z1(ph, 1, al[1]))
            if fl & layout.EV_JUMP:
                _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, cur, 1, tol, X, Ul, Xs, Xn, kl)
                _laws.hist_push(ht, hX, hdl, hdr, hinfo, cur, X, kl, k1)
            else:
                _laws.hist_push(ht, hX, hdl, hdr, hinfo, cur, X, k1, k1)
            if fl & (layout.EV_OUTPUT | layout.EV_ZOUT) or final:
                rec[layout.REC_NORM] = math.sqrt(_lattice.vehicle_norm2(X, ctrl))
                last_rec = _lattice.output_row(out_t, out_v, oinfo, cur, rec, fl, final, last_rec)
                r = _lattice.zout_row(zt, zinfo, cur) if fl & layout.EV_ZOUT else -1
                if r >= 0:
                    for i in range(2):
                        kk, aa = _ka(ph, i, al[i])
                        for m in range(xi_out.shape[0]):
                            zz[r, i, m] = steady_z(kk, aa, xi_out[m])
                            zd[r, i, m] = 0.0
            if final:
                return
            # classical RK4
            _lattice.rk4_stage(Xs, X, 0.5 * hp, k1)
            _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, cur + 0.5 * hp, 0, tol, Xs, U, al,
                   fy, k2)
            _lattice.rk4_stage(Xs, X, 0.5 * hp, k2)
            _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, cur + 0.5 * hp, 0, tol, Xs, U, al,
                   fy, k3)
            _lattice.rk4_stage(Xs, X, hp, k3)
            _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, nxt, 1, tol, Xs, U, al, fy, k4)
            _lattice.rk4_update(Xn, X, hp, k1, k2, k3, k4)
            bad = _lattice.vehicle_fault(Xn, bounds, status, fstat)
            if bad != layout.STATUS_COMPLETED:
                _lattice.stop(status, fstat, bad, nxt)
                if _lattice.row_free(out_t, oinfo, cur, last_rec):
                    _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, cur, 0, tol, X, U, al, fy,
                           k1)
                    rec[layout.REC_NORM] = math.sqrt(_lattice.vehicle_norm2(X, ctrl))
                    _lattice.write_row(out_t, out_v, oinfo, cur, rec, True)
                return
            for j in range(2):
                X[j] = Xn[j]
            status[layout.ST_STEPS] += 1
            cur = nxt
            if abs(cur - t_b) <= tol:
                break
        n += 1


def qs_work():
    """Scratch arrays of :func:`qs_run` (the kernel does not allocate)."""
    z = np.zeros
    return (z(2), z(2), z(2), z(2), z(2), z(2), z(2), z(2), z(2), z(2), z(2), z(layout.NREC))


class _QuasiStaticStepper(Stepper):
    def __init__(self, problem, grid, buf):
        self.p, self.b = problem, buf
        self.table, self.fid, _ = table_with_fallback(problem.model)
        self.X = np.asarray(problem.x0, dtype=float).copy()
        self.work = qs_work()
        self.clock = grid.clock(problem.t_end)

    def advance(self, n0, n1, ev_t, ev_f):
        qs_run(self.p.kernel, self.b.history, self.b.records, self.clock, self.X, self.table, self.work,
               n0, n1, ev_t, ev_f)

    def close(self):
        release_callables([self.fid])


class QuasiStatic(Scheme):
    """The reduced nonlinear model (τ_z → 0): F̂_y(α(t)) with no bristle PDE, classical RK4."""

    name = "quasi-static"
    order = 4
    reference = ("paper, reduced model eq:X_deltaRed0 (singular perturbation, τ_z → 0); Kokotović, Khalil, "
                 "O'Reilly (1986); classical RK4")
    supports_rtol = True
    #: simulates the reduced model, not the ODE-PDE (the full model's exact solutions do not apply)
    reduced = True

    def grid(self, problem, dt, nxi, rtol):
        if dt is not None:
            h = float(dt)
            problem.check_step_delay(h, self.name)
            how = "dt"
        else:
            h = problem.h_physics(rtol)
            if problem.feedback is not None and problem.delay > 0:
                h = min(h, problem.delay)
            h = problem.align(h)
            how = "rtol"
        built = force_table(problem.model)
        desc = problem.initial.desc
        z_txt = desc if isinstance(desc, str) else "given"
        note = (f"scheme 'quasi-static' has no bristle state: initial.z ({z_txt}) is ignored, the forces are "
                "F̂(α(t))")
        return Grid(dt=h, cells=(0, 0), dxi=(0.0, 0.0),
                    info={"scheme": self.name, "set_by": how, "rtol": rtol, "table_nodes": built.nodes,
                          "table_error": built.error, "note": note})

    def stepper(self, problem, grid, buffers):
        return _QuasiStaticStepper(problem, grid, buffers)


@njit(cache=True, error_model="numpy", nogil=True)
def qs_batch(ph, inp, tt, tu, ctrl0, F, dF, meta, X0s, h, nsteps, check, dwell, xs, P, c, bounds, cap,
             verdict, t_dec, X_end):
    """Reduced-model trajectories from many initial states, each stopped by its verdict: the compiled batch.

    The engine of :func:`singletrack.simulation.reduced_batch` (which packs its arguments; call
    that). Releases the GIL (``nogil``): other threads run while it integrates.

    The same steps as :func:`qs_run` (classical RK4; ``control_input`` at every stage,
    ``hist_push`` at every step start, the left derivative at t = δ_U where the delayed feedback
    switches on) for an input without breakpoints, without records, over ``nsteps`` full steps
    of ``h``. The stop rules, with the codes of
    :data:`~singletrack.schemes.base.TRAJECTORY_VERDICTS`:

    * after every step, a non-finite β or r → ``VERDICT_FAILED``; |β| > ``bounds[BOUND_BETA]``
      or |r| > ``bounds[BOUND_R]`` → ``VERDICT_DIVERGED``;
    * every ``check`` steps, inside the first set j with
      (X − xs_j)ᵀP_j(X − xs_j) ≤ c_j, and in that same set at every test for at least ``dwell``
      steps → converged, code j (the stop rule
      :class:`singletrack.simulation.Converged` with ``min_checks=1``);
    * otherwise ``VERDICT_UNDECIDED`` after ``nsteps`` steps.

    Parameters
    ----------
    ph, inp, tt, tu, ctrl0 : ndarray
        Physics, open-loop input, table and control vector (CT_BETA0/CT_R0 are set per state).
    F, dF, meta : ndarray
        The force table (:class:`ForceTable`).
    X0s : ndarray (n, 2)
        Initial states.
    h : float
        Step [s]; divides δ_U.
    nsteps, check, dwell : int
        Horizon, test interval and dwell, in steps.
    xs, P, c : ndarray (k, 2), (k, 2, 2), (k,)
        The attractors' sets.
    bounds : ndarray
        Divergence bounds (slots BOUND_BETA, BOUND_R).
    cap : int
        Delay-history capacity.
    verdict, t_dec, X_end : ndarray (n,), (n,), (n, 2)
        Output: verdict code, decision time n·h [s], final state.
    """
    ctrl = ctrl0.copy()
    ht = np.zeros(cap)
    hX = np.zeros((cap, 2))
    hdl = np.zeros((cap, 2))
    hdr = np.zeros((cap, 2))
    hinfo = np.zeros(layout.NHIST, dtype=np.int64)
    X = np.zeros(2)
    Xs = np.zeros(2)
    U = np.zeros(2)
    al = np.zeros(2)
    fy = np.zeros(2)
    k1 = np.zeros(2)
    k2 = np.zeros(2)
    k3 = np.zeros(2)
    k4 = np.zeros(2)
    kl = np.zeros(2)
    tol = 1e-9 * h
    delay = ctrl0[layout.CT_DELAY]
    jump = ctrl0[layout.CT_ON] != 0.0 and delay > 0.0 and ctrl0[layout.CT_HOLD] == 0.0
    nat = xs.shape[0]
    for q in range(X0s.shape[0]):
        X[0] = X0s[q, 0]
        X[1] = X0s[q, 1]
        ctrl[layout.CT_BETA0] = X[0]
        ctrl[layout.CT_R0] = X[1]
        hinfo[layout.HIST_START] = 0
        hinfo[layout.HIST_COUNT] = 0
        hinfo[layout.HIST_CAP] = cap
        hinfo[layout.HIST_LAST] = 0
        code = VERDICT_UNDECIDED
        inside = -1
        since = 0
        n = 0
        while n < nsteps:
            cur = n * h
            _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, cur, 0, tol, X, U, al, fy, k1)
            if jump and abs(cur - delay) <= tol:
                _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, cur, 1, tol, X, U, al, fy, kl)
                _laws.hist_push(ht, hX, hdl, hdr, hinfo, cur, X, kl, k1)
            else:
                _laws.hist_push(ht, hX, hdl, hdr, hinfo, cur, X, k1, k1)
            _lattice.rk4_stage(Xs, X, 0.5 * h, k1)
            _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, cur + 0.5 * h, 0, tol, Xs, U, al, fy,
                   k2)
            _lattice.rk4_stage(Xs, X, 0.5 * h, k2)
            _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, cur + 0.5 * h, 0, tol, Xs, U, al, fy,
                   k3)
            _lattice.rk4_stage(Xs, X, h, k3)
            _stage(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, F, dF, meta, cur + h, 1, tol, Xs, U, al, fy, k4)
            _lattice.rk4_update(X, X, h, k1, k2, k3, k4)
            n += 1
            if not (math.isfinite(X[0]) and math.isfinite(X[1])):
                code = VERDICT_FAILED
                break
            if abs(X[0]) > bounds[layout.BOUND_BETA] or abs(X[1]) > bounds[layout.BOUND_R]:
                code = VERDICT_DIVERGED
                break
            if n % check == 0:
                now = -1
                for j in range(nat):
                    e0 = X[0] - xs[j, 0]
                    e1 = X[1] - xs[j, 1]
                    V = P[j, 0, 0] * e0 * e0 + 2.0 * P[j, 0, 1] * e0 * e1 + P[j, 1, 1] * e1 * e1
                    if V <= c[j]:
                        now = j
                        break
                if now >= 0 and now == inside:
                    since += check
                else:
                    since = 0
                inside = now
                if now >= 0 and since >= dwell:
                    code = now
                    break
        verdict[q] = code
        t_dec[q] = n * h
        X_end[q, 0] = X[0]
        X_end[q, 1] = X[1]
