r"""Exact reduction to a delay system, integrated by DOP853 (an independent high-accuracy reference).

For pressures whose moments close (uniform, parabolic: the moments :math:`M_k = \int\xi^k z`;
exponential: :math:`\int\bar p' z = -\lambda\int\bar p z`) the bristle PDE needs no spatial
grid. With :math:`\Phi(t) = \int_0^t c\,a` and :math:`K' = -c\,a\,K + c\,\gamma`, :math:`K(0) = 0`,
a bristle that entered at τ ≥ 0 has :math:`z = K(t) - e^{-(\Phi(t)-\Phi(\tau))}K(\tau)` and an
initial one :math:`z = e^{-\Phi(t)}z_0(\xi - ct) + K(t)`. Hence

.. math::

    z(1, t) = \begin{cases} e^{-\Phi(t)} z_0(1 - ct) + K(t), & t < 1/c,\\
              K(t) - e^{-(\Phi(t) - \Phi(t - 1/c))}K(t - 1/c), & t \ge 1/c,\end{cases}

and, integrating the PDE against :math:`\xi^k` (or :math:`\bar p`),
:math:`\dot M_k = -c\,z(1) + c\,k M_{k-1} - c\,a M_k + c\gamma/(k+1)` — an ODE with the discrete
delays :math:`1/c_1, 1/c_2` (and the input delay). The scheme integrates it with scipy's DOP853
and its dense output as the history (method of steps: ``max_step`` ≤ the smallest delay),
restarting at every break. The profiles z(ξ, t) for the norm and the saved z are rebuilt
exactly from the history of (Φ, K).

Independent of the characteristics scheme (no ξ grid, no quadrature of z, another time
integrator), it is the converged reference of the refinement study in ``docs/schemes.md``.
It runs in Python: slow, and limited to uniform, parabolic and exponential pressure.
Reference: Hairer, Nørsett & Wanner, *Solving ODEs I* (DOP853, dense output), and Bellen &
Zennaro, *Numerical Methods for Delay Differential Equations* (2003), method of steps.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from .. import layout
from ..control.laws import StateFeedback  # noqa: F401 - documents the type used
from ..errors import SchemeError
from ..steady import steady_profile
from ..tire.pressure import Exponential, Parabolic, Scaled, Uniform
from ._lattice import fill_record
from .base import Grid, Scheme, Stepper

__all__ = ["DelayReduction"]


def _pressure_kind(pr):

    fac = 1.0
    if isinstance(pr, Scaled):
        pr, fac = pr.base, pr.factor
    if isinstance(pr, Uniform):
        return "uniform", fac, 0.0
    if isinstance(pr, Parabolic):
        return "parabolic", fac, 0.0
    if isinstance(pr, Exponential):
        return "exponential", fac, pr.decay
    return None, fac, 0.0


class _DDEStepper(Stepper):
    def __init__(self, scheme, problem, grid, buf):

        self.p, self.b, self.s = problem, buf, scheme
        m = problem.model
        self.ax = m.axles
        self.kinds = [_pressure_kind(ax.pressure) for ax in self.ax]
        self.nm = [3 if k[0] == "parabolic" else 1 for k in self.kinds]
        # y = [beta, r, (Phi, K, M...) per axle]
        self.off = [2, 2 + 2 + self.nm[0]]
        n = self.off[1] + 2 + self.nm[1]
        y = np.zeros(n)
        y[:2] = problem.x0
        xg, wg = np.polynomial.legendre.leggauss(64)
        xg = 0.5 * (xg + 1)
        wg = 0.5 * wg
        for i in range(2):
            z0 = problem.z0_values(i, xg)
            o = self.off[i]
            if self.kinds[i][0] == "parabolic":
                for k in range(3):
                    y[o + 2 + k] = float(np.sum(wg * xg ** k * z0))
            else:
                y[o + 2] = float(np.sum(wg * self.ax[i].pressure.p(xg) * z0))
        self.y = y
        self.t = 0.0
        self.hist_t: list[float] = []
        self.hist_d: list = []
        self.fixed = grid.info.get("fixed_dt")
        self.rtol = grid.info["dde_rtol"]
        self.max_step = grid.info["max_step"]
        fb = problem.feedback
        self.F = None if fb is None else fb.gain
        self.delay = 0.0 if fb is None else fb.delay
        self.hold = fb is not None and fb.delay_initial == "hold"
        self.xs = np.asarray(problem.x_star, dtype=float)
        self.sat = problem.saturation or 0.0
        self.x0 = np.asarray(problem.x0, dtype=float)
        self.frozen = problem.frozen_vehicle
        self.nsteps_total = grid.nsteps
        self.nsteps = 0
        self.tol_t = 1e-12

    # --- history -------------------------------------------------------------------------
    def _past(self, t):
        if t >= self.t_seg_start - 1e-15 and self._cur_dense is not None and t <= self._cur_t1 + 1e-15:
            return self._cur_dense(t)
        k = bisect.bisect_right(self.hist_t, t) - 1
        k = min(max(k, 0), len(self.hist_t) - 1)
        return self.hist_d[k](t)

    def _state_at(self, t, y_now, t_now):
        if abs(t - t_now) <= 1e-15:
            return y_now
        return self._past(t)

    # --- physics -------------------------------------------------------------------------
    def _U(self, t, X, side):
        u = self.p.profile.value(t).astype(float).copy()
        if self.p.profile.kind == "step" and side == 1 and abs(t - self.p.profile.t0) <= 1e-12:
            u[:] = 0.0
        ctrl = self.p.kernel.ctrl
        if self.F is not None and ctrl[layout.CT_OBS] == layout.OBS_COMMAND:  # a dynamic controller's command
            if ctrl[layout.CT_XHAT_USE] != 0.0:
                u = u + ctrl[[layout.CT_CMD_DELTA1, layout.CT_CMD_DELTA2]]
        elif self.F is not None:
            if ctrl[layout.CT_OBS] != 0.0:  # output feedback: x̂(t − δ_U), set by the driver per sensor sample
                Xd = ctrl[[layout.CT_XHAT_BETA, layout.CT_XHAT_R]] if ctrl[layout.CT_XHAT_USE] != 0.0 else None
            elif self.delay == 0.0:
                Xd = X
            else:
                td = t - self.delay
                on = td > 1e-12 if side == 1 else td > -1e-12
                if on:
                    Xd = self._past(max(td, 0.0))[:2]
                elif self.hold:
                    Xd = self.x0
                else:
                    Xd = None
            if Xd is not None:
                u = u + self.F @ (np.asarray(Xd) - self.xs)
        if self.sat > 0:
            u = np.clip(u, -self.sat, self.sat)
        return u

    def _z1(self, i, t, y, t_now):
        ax = self.ax[i]
        o = self.off[i]
        Phi, K = y[o], y[o + 1]
        if t < 1.0 / ax.c - 1e-15:
            return math.exp(-Phi) * float(self.p.z0_values(i, np.array([1.0 - ax.c * t]))[0]) + K
        yp = self._past(t - 1.0 / ax.c)
        return K - math.exp(-(Phi - yp[o])) * yp[o + 1]

    def _functionals(self, i, y, z1):
        kind, fac, lam = self.kinds[i]
        o = self.off[i]
        if kind == "parabolic":
            M0, M1, M2 = y[o + 2], y[o + 3], y[o + 4]
            return fac * 6.0 * (M1 - M2), fac * (6.0 * M0 - 12.0 * M1)
        Pz = y[o + 2]
        return Pz, (-lam * Pz if kind == "exponential" else 0.0)

    def _rhs_full(self, t, y, side):
        X = y[:2]
        U = self._U(t, X, side)
        al = self.p.model.alpha(X, U)
        dy = np.zeros_like(y)
        Fy = np.zeros(2)
        for i, ax in enumerate(self.ax):
            o = self.off[i]
            z1 = self._z1(i, t, y, t)
            Pz, Pd = self._functionals(i, y, z1)
            a = float(ax.a(al[i]))
            gam = float(ax.source(al[i], Pz, z1, Pd))
            Fy[i] = float(ax.force(al[i], Pz, z1, Pd))
            c = ax.c
            dy[o] = c * a
            dy[o + 1] = -c * a * y[o + 1] + c * gam
            kind = self.kinds[i][0]
            if kind == "parabolic":
                for k in range(3):
                    prev = y[o + 2 + k - 1] if k > 0 else 0.0
                    dy[o + 2 + k] = -c * z1 + c * k * prev - c * a * y[o + 2 + k] + c * gam / (k + 1)
            else:
                p1 = ax.p1
                dy[o + 2] = -c * p1 * z1 + c * Pd + c * (-a * Pz + gam)
        if not self.frozen:
            dy[:2] = self.p.model.vehicle_rhs(X, Fy)
        return dy, U, al, Fy

    # --- records -------------------------------------------------------------------------
    def _profile(self, i, t, y, xi):
        ax = self.ax[i]
        o = self.off[i]
        c = ax.c
        out = np.empty(xi.size)
        for k, x in enumerate(xi):
            if x <= c * t + 1e-15:
                tau = t - x / c
                yp = self._state_at(tau, y, t) if tau > 0 else None
                if yp is None:
                    out[k] = y[o + 1] - math.exp(-y[o]) * 0.0
                    if tau > -1e-15:  # entered at t = 0 with z = 0
                        out[k] = y[o + 1] - math.exp(-(y[o] - 0.0)) * 0.0
                else:
                    out[k] = y[o + 1] - math.exp(-(y[o] - yp[o])) * yp[o + 1]
            else:
                out[k] = math.exp(-y[o]) * float(self.p.z0_values(i, np.array([x - c * t]))[0]) + y[o + 1]
        return out

    def _record(self, t, y, flags):

        b = self.b.records
        dy, U, al, Fy = self._rhs_full(t, y, 0)
        z1 = [self._z1(i, t, y, t) for i in range(2)]
        xg, wg = np.polynomial.legendre.leggauss(24)
        nrm = float(np.sum((y[:2] - self.xs) ** 2))
        for i, ax in enumerate(self.ax):
            edges = sorted({0.0, min(1.0, ax.c * t), 1.0})
            for lo, hi in zip(edges[:-1], edges[1:], strict=True):
                if hi <= lo:
                    continue
                xx = lo + (hi - lo) * 0.5 * (xg + 1)
                d = self._profile(i, t, y, xx) - steady_profile(ax, al[i], xx)
                nrm += float(np.sum((hi - lo) * 0.5 * wg * d * d))
        if flags & layout.EV_OUTPUT and b.info[layout.OUT_COUNT] < b.t.size:
            r = b.info[layout.OUT_COUNT]
            b.t[r] = t
            row = np.zeros(layout.NREC)
            fill_record(row, y, U, Fy[0], Fy[1], al, z1[0], z1[1])
            row[layout.REC_NORM] = math.sqrt(nrm)
            b.rows[r, :] = row
            b.info[layout.OUT_COUNT] = r + 1
        if flags & layout.EV_ZOUT and b.z_info[layout.ZOUT_COUNT] < b.z_t.size:
            r = b.z_info[layout.ZOUT_COUNT]
            b.z_t[r] = t
            for i, ax in enumerate(self.ax):
                zz = self._profile(i, t, y, b.xi)
                b.z[r, i] = zz
                b.z_delta[r, i] = zz - steady_profile(ax, al[i], b.xi)
            b.z_info[layout.ZOUT_COUNT] = r + 1

    # --- integration ---------------------------------------------------------------------
    def advance(self, n0, n1, ev_t, ev_f):
        from scipy.integrate import DOP853

        p = self.p
        nsteps = self.nsteps_total
        rec = self.b.records
        t_stop = p.t_end if n1 >= nsteps else n1 * self.s_h
        i = 0
        self._cur_dense = None
        self.t_seg_start = self.t
        self._cur_t1 = self.t
        while True:
            fl = 0
            while i < ev_t.size and ev_t[i] <= self.t + 1e-12:
                fl |= int(ev_f[i])
                i += 1
            if fl & (layout.EV_OUTPUT | layout.EV_ZOUT) or (self.t >= p.t_end - 1e-12 and fl == 0 and n1 >= nsteps):
                self._record(self.t, self.y, fl if fl else layout.EV_OUTPUT)
            if self.t >= t_stop - 1e-12:
                return
            # next segment end: next break/split event, else the next output (dense), else t_stop
            seg_end = t_stop
            for k in range(i, ev_t.size):
                if ev_f[k] & (layout.EV_BREAK | layout.EV_SPLIT):
                    seg_end = min(seg_end, float(ev_t[k]))
                    break
            nxt_rec = float(ev_t[i]) if i < ev_t.size else t_stop
            seg_b = seg_end

            def fun(t, y, seg_b=seg_b):
                side = 1 if t >= seg_b - 1e-13 else 0
                return self._rhs_full(t, y, side)[0]

            if self.fixed:
                solver = DOP853(fun, self.t, self.y, seg_b, first_step=min(self.fixed, seg_b - self.t),
                                max_step=self.fixed, rtol=1e3, atol=1e3)
            else:
                solver = DOP853(fun, self.t, self.y, seg_b, max_step=self.max_step, rtol=self.rtol,
                                atol=self.rtol * 1e-3)
            self.t_seg_start = self.t
            while solver.status == "running":
                t_old = solver.t
                self._cur_dense = None
                msg = solver.step()
                if solver.status == "failed":
                    rec.status[layout.ST_CODE] = layout.STATUS_NONFINITE
                    rec.status[layout.ST_WHAT] = layout.QTY_FORCE
                    rec.fault[layout.FAULT_TIME] = t_old
                    return
                dense = solver.dense_output()
                self.hist_t.append(t_old)
                self.hist_d.append(dense)
                self.nsteps += 1
                rec.status[layout.ST_STEPS] += 1
                # outputs inside this step
                while i < ev_t.size and ev_t[i] <= solver.t + 1e-12 and ev_t[i] < seg_b - 1e-12:
                    fl = 0
                    te = float(ev_t[i])
                    while i < ev_t.size and abs(ev_t[i] - te) <= 1e-12:
                        fl |= int(ev_f[i])
                        i += 1
                    self._record(te, dense(te), fl)
                yv = solver.y
                bad = self._check(yv)
                if bad:
                    rec.status[layout.ST_CODE] = bad[0]
                    rec.status[layout.ST_WHAT] = bad[1]
                    rec.fault[layout.FAULT_TIME] = solver.t
                    rec.fault[layout.FAULT_VALUE] = bad[2]
                    return
                del msg, nxt_rec
                nxt_rec = 0.0
            self.t = seg_b
            self.y = solver.y.copy()

    def _check(self, y):
        bnd = self.p.kernel.bounds
        if not np.all(np.isfinite(y)):
            return (layout.STATUS_NONFINITE, layout.QTY_BETA if not math.isfinite(y[0]) else layout.QTY_R, math.nan)
        if abs(y[0]) > bnd[layout.BOUND_BETA]:
            return (layout.STATUS_BOUND, layout.QTY_BETA, y[0])
        if abs(y[1]) > bnd[layout.BOUND_R]:
            return (layout.STATUS_BOUND, layout.QTY_R, y[1])
        return None


class DelayReduction(Scheme):
    """Exact delay-system reduction (uniform/parabolic/exponential pressure), DOP853 (reference)."""

    name = "dde"
    order = 7  # DOP853 is 8th order; the delayed values come from its 7th-order dense output
    reference = ("Hairer, Nørsett & Wanner, Solving ODEs I (DOP853); Bellen & Zennaro, Numerical Methods "
                 "for Delay Differential Equations (2003); docs/schemes.md")
    supports_rtol = True

    def grid(self, problem, dt, nxi, rtol):
        for i, ax in enumerate(problem.model.axles):
            if _pressure_kind(ax.pressure)[0] is None:
                raise SchemeError(
                    f"`tire.{'front' if i == 0 else 'rear'}.pressure` = {ax.pressure.describe()!r} is not allowed "
                    "with scheme 'dde': expected 'uniform', 'parabolic' or 'exponential' (closed moment "
                    "equations); use scheme 'characteristics' for any pressure")
        if nxi:
            raise SchemeError(f"`simulation.nxi` = {nxi} is not allowed with scheme 'dde': it has no ξ grid")
        delays = [1.0 / ax.c for ax in problem.model.axles]
        if problem.feedback is not None and problem.delay > 0:
            delays.append(problem.delay)
        hmax = min(delays)
        if dt is not None and dt > hmax * (1 + 1e-12):
            raise SchemeError(
                f"`simulation.dt` = {dt:g} s is not allowed with scheme 'dde': the method of steps needs "
                f"dt ≤ the smallest delay, {hmax:.4g} s (patch transit L/v_x or controller.delay)")
        r = 1e-9 if rtol is None else max(rtol * 1e-2, 1e-13)
        self.s_h = hmax if dt is None else dt
        return Grid(dt=self.s_h, cells=(0, 0), dxi=(0.0, 0.0),
                    info={"scheme": self.name, "set_by": "dt" if dt is not None else "rtol",
                          "fixed_dt": dt, "dde_rtol": r, "max_step": hmax})

    def extra_events(self, problem, grid):
        out = []
        starts = [0.0] + [tb for tb, _ in problem.breaks]
        for tb in starts:
            for ax in problem.model.axles:
                for k in (1, 2, 3):
                    te = tb + k / ax.c
                    if 0.0 < te < problem.t_end:
                        out.append((te, layout.EV_SPLIT))
        T = grid.info.get("sample_period")
        if T:
            # a sampled loop (observer, dynamic controller): the command jumps at every t_k, so z(1, t)
            # has a kink one transit later; the solver restarts there instead of stepping over it
            tk = np.arange(0.0, problem.t_end, T)
            for ax in problem.model.axles:
                te = tk + 1.0 / ax.c
                out.extend((float(t), layout.EV_SPLIT) for t in te[te < problem.t_end])
        return out

    def stepper(self, problem, grid, buffers):
        st = _DDEStepper(self, problem, grid, buffers)
        st.s_h = grid.dt
        return st
