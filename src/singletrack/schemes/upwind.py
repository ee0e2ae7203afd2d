r"""The paper's scheme: first-order upwind finite differences, trapezoid quadrature, RK4.

Method of lines on the uniform grid :math:`\xi_j = j\Delta\xi`, :math:`j = 0..N`
(:math:`\Delta\xi = 1/N`, paper: 0.02), with :math:`z_0 = 0` (``eq:BCz``):

.. math::

    \dot z_j = -c\,\frac{z_j - z_{j-1}}{\Delta\xi} + c\,(-a(\alpha)z_j + \gamma),\quad j = 1..N,

:math:`\int\bar p z`, :math:`\int\bar p' z` by the trapezoid rule on the nodes and
:math:`z(1) = z_N`; the vehicle ODE ``eq:rigid`` and the grid values are advanced together
by the classical RK4 (MATLAB ``ode4``) with a fixed Δt (paper: 1e-6 s). First order in Δξ
(numerical diffusion of the transported profile); with Δt ∝ Δξ the error is O(Δt).

Stability: the upwind symbol :math:`\nu(e^{i\theta}-1)`, :math:`\nu = c\Delta t/\Delta\xi`, must
lie in the RK4 region, i.e. :math:`\nu \le \nu_{max} \approx 1.3925` (:data:`CFL_MAX`); a larger
Δt is refused before the first step.

Reference: the paper, section ``sect:numerical``; R. J. LeVeque, *Finite Volume Methods for
Hyperbolic Problems* (2002), ch. 4 and 8.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..control.laws import control_input, hist_push
from ..errors import SchemeError
from ._jit import run_kernel
from ._physics import AX, axle_terms, pressure_eval, slip_angles, steady_z, vehicle_rhs
from .base import EV_JUMP, EV_OUTPUT, EV_ZOUT, Grid, Scheme, Stepper

__all__ = ["Upwind", "CFL_MAX"]

NREC = 11


def _rk4_cfl() -> float:
    """Largest ν with |R(ν(e^{iθ} − 1))| ≤ 1 for all θ (classical RK4 stability polynomial)."""
    th = np.linspace(0.0, 2 * np.pi, 4001)

    def ok(nu):
        z = nu * (np.exp(1j * th) - 1.0)
        R = 1 + z + z * z / 2 + z ** 3 / 6 + z ** 4 / 24
        return np.max(np.abs(R)) <= 1.0 + 1e-12

    lo, hi = 0.5, 3.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


#: CFL limit of upwind + classical RK4
CFL_MAX = _rk4_cfl()


@njit(cache=True, error_model="numpy")
def _interp_uniform(x, N, Z, i):
    """Linear interpolation of the node values Z[i, 0..N] (uniform grid on [0, 1]) at x."""
    s = x * N
    j = int(s)
    if j >= N:
        return Z[i, N]
    if j < 0:
        return Z[i, 0]
    w = s - j
    return (1.0 - w) * Z[i, j] + w * Z[i, j + 1]


@njit(cache=True, error_model="numpy")
def _functionals(Zi, wp, wd, N, fun, i):
    s0 = 0.0
    s1 = 0.0
    for j in range(N + 1):
        s0 += wp[j] * Zi[j]
        s1 += wd[j] * Zi[j]
    fun[i, 0] = s0
    fun[i, 1] = s1
    fun[i, 2] = Zi[N]


@njit(cache=True, error_model="numpy")
def _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, t, side, X, Zs, wp, wd, N, fun, U, al, terms, Xd, K, dxi):
    for i in range(2):
        _functionals(Zs[i], wp[i], wd[i], N, fun, i)
    control_input(inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, t, side, X, U)
    slip_angles(ph, X, U, al)
    for i in range(2):
        axle_terms(ph, i, al[i], fun[i, 0], fun[i, 2], fun[i, 1], terms)
    vehicle_rhs(ph, X, terms[0, 2], terms[1, 2], Xd)
    for i in range(2):
        c = ph[AX * i]
        a = terms[i, 0]
        g = terms[i, 1]
        K[i, 0] = 0.0
        inv = c / dxi
        for j in range(1, N + 1):
            K[i, j] = -inv * (Zs[i, j] - Zs[i, j - 1]) + c * (g - a * Zs[i, j])


@run_kernel
def upwind_run(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, X, Z, wp, wd, wg, xg, N, dxi,
               h, n0, n1, nfinal, t_end, ev_t, ev_f, work, bounds, out_t, out_v, oinfo, xi_out, zt, zz, zd, zinfo,
               status, fstat):
    """Advance lattice steps [n0, n1) (and the final point when n1 == nfinal)."""
    (fun, U, Ul, al, terms, termsl, K1, K2, K3, K4, Kl, Zs, Zn, k1, k2, k3, k4, kl, Xs, Xn, rec) = work
    tol = 1e-9 * h
    nev = ev_t.shape[0]
    ie = 0
    n = n0
    last_rec = -1e300
    while True:
        if n > nfinal or (n >= n1 and n != nfinal) or (n == nfinal and n1 != nfinal):
            break
        t_a = t_end if n == nfinal else n * h
        t_b = t_end if n + 1 >= nfinal else (n + 1) * h
        cur = t_a
        while True:
            fl = 0
            while ie < nev and ev_t[ie] <= cur + tol:
                fl |= ev_f[ie]
                ie += 1
            nxt = t_b
            if ie < nev and ev_t[ie] < t_b - tol:
                nxt = ev_t[ie]
            final = n == nfinal
            hp = nxt - cur
            _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, cur, 0, X, Z, wp, wd, N, fun, U, al, terms, k1,
                   K1, dxi)
            if not (math.isfinite(k1[0]) and math.isfinite(k1[1]) and math.isfinite(terms[0, 2])
                    and math.isfinite(terms[1, 2])):
                status[0] = -1
                status[1] = 5
                fstat[0] = cur
                return
            rec[0] = X[0]
            rec[1] = X[1]
            rec[2] = U[0]
            rec[3] = U[1]
            rec[4] = terms[0, 2]
            rec[5] = terms[1, 2]
            rec[6] = al[0]
            rec[7] = al[1]
            rec[9] = fun[0, 2]
            rec[10] = fun[1, 2]
            if fl & EV_JUMP:
                _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, cur, 1, X, Z, wp, wd, N, fun, Ul, al, termsl,
                       kl, Kl, dxi)
                hist_push(ht, hX, hdl, hdr, hinfo, cur, X, kl, k1)
            else:
                hist_push(ht, hX, hdl, hdr, hinfo, cur, X, k1, k1)
            if fl & (EV_OUTPUT | EV_ZOUT) or final or False:
                nrm = (X[0] - ctrl[5]) ** 2 + (X[1] - ctrl[6]) ** 2
                for i in range(2):
                    for j in range(N + 1):
                        dd = Z[i, j] - steady_z(terms[i, 3], terms[i, 0], xg[j])
                        nrm += wg[i, j] * dd * dd
                rec[8] = math.sqrt(nrm)
                if (fl & EV_OUTPUT or final) and oinfo[0] < out_t.shape[0] and cur > last_rec:
                    r = oinfo[0]
                    out_t[r] = cur
                    for j in range(NREC):
                        out_v[r, j] = rec[j]
                    oinfo[0] = r + 1
                    last_rec = cur
                if fl & EV_ZOUT and zinfo[0] < zt.shape[0]:
                    r = zinfo[0]
                    zt[r] = cur
                    for i in range(2):
                        for m in range(xi_out.shape[0]):
                            v = _interp_uniform(xi_out[m], N, Z, i)
                            zz[r, i, m] = v
                            zd[r, i, m] = v - steady_z(terms[i, 3], terms[i, 0], xi_out[m])
                    zinfo[0] = r + 1
            if final:
                return
            # classical RK4 (ode4)
            for j in range(2):
                Xs[j] = X[j] + 0.5 * hp * k1[j]
            for i in range(2):
                for j in range(N + 1):
                    Zs[i, j] = Z[i, j] + 0.5 * hp * K1[i, j]
            _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, cur + 0.5 * hp, 0, Xs, Zs, wp, wd, N, fun, U, al,
                   terms, k2, K2, dxi)
            for j in range(2):
                Xs[j] = X[j] + 0.5 * hp * k2[j]
            for i in range(2):
                for j in range(N + 1):
                    Zs[i, j] = Z[i, j] + 0.5 * hp * K2[i, j]
            _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, cur + 0.5 * hp, 0, Xs, Zs, wp, wd, N, fun, U, al,
                   terms, k3, K3, dxi)
            for j in range(2):
                Xs[j] = X[j] + hp * k3[j]
            for i in range(2):
                for j in range(N + 1):
                    Zs[i, j] = Z[i, j] + hp * K3[i, j]
            _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, nxt, 1, Xs, Zs, wp, wd, N, fun, U, al, terms, k4,
                   K4, dxi)
            for j in range(2):
                Xn[j] = X[j] + hp / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            bad = 0
            zmax = 0.0
            zq = 0
            for i in range(2):
                for j in range(N + 1):
                    v = Z[i, j] + hp / 6.0 * (K1[i, j] + 2.0 * K2[i, j] + 2.0 * K3[i, j] + K4[i, j])
                    Zn[i, j] = v
                    if not (abs(v) <= zmax):
                        if not math.isfinite(v):
                            zmax = math.inf
                            zq = i
                        else:
                            zmax = abs(v)
                            zq = i
            if not (math.isfinite(Xn[0]) and math.isfinite(Xn[1])):
                bad = -1
                status[1] = 1 if not math.isfinite(Xn[0]) else 2
            elif abs(Xn[0]) > bounds[0]:
                bad = -2
                status[1] = 1
                fstat[1] = Xn[0]
            elif abs(Xn[1]) > bounds[1]:
                bad = -2
                status[1] = 2
                fstat[1] = Xn[1]
            elif not math.isfinite(zmax):
                bad = -1
                status[1] = 3 + zq
            elif zmax > bounds[2]:
                bad = -2
                status[1] = 3 + zq
                fstat[1] = zmax
            if bad != 0:
                status[0] = bad
                fstat[0] = nxt
                if oinfo[0] < out_t.shape[0] and cur > last_rec:
                    nrm = (X[0] - ctrl[5]) ** 2 + (X[1] - ctrl[6]) ** 2
                    _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, cur, 0, X, Z, wp, wd, N, fun, U, al,
                           terms, k1, K1, dxi)
                    for i in range(2):
                        for j in range(N + 1):
                            dd = Z[i, j] - steady_z(terms[i, 3], terms[i, 0], xg[j])
                            nrm += wg[i, j] * dd * dd
                    rec[8] = math.sqrt(nrm)
                    r = oinfo[0]
                    out_t[r] = cur
                    for j in range(NREC):
                        out_v[r, j] = rec[j]
                    oinfo[0] = r + 1
                    oinfo[1] = 1
                return
            for j in range(2):
                X[j] = Xn[j]
            for i in range(2):
                for j in range(N + 1):
                    Z[i, j] = Zn[i, j]
            status[2] += 1
            cur = nxt
            if abs(cur - t_b) <= tol:
                break
        n += 1


class _UpwindStepper(Stepper):
    def __init__(self, problem, grid, buf):
        self.p, self.b = problem, buf
        N = grid.cells[0]
        self.N = N
        self.dxi = 1.0 / N
        self.xg = np.linspace(0.0, 1.0, N + 1)
        tw = np.full(N + 1, self.dxi)
        tw[0] = tw[-1] = 0.5 * self.dxi
        self.wg = np.stack([tw, tw])
        self.wp = np.zeros((2, N + 1))
        self.wd = np.zeros((2, N + 1))
        for i in range(2):
            pv = np.zeros(N + 1)
            pressure_eval(problem.phys, i, self.xg, pv, 0)
            self.wp[i] = tw * pv
            pressure_eval(problem.phys, i, self.xg, pv, 1)
            self.wd[i] = tw * pv
        self.Z = np.zeros((2, N + 1))
        for i in range(2):
            self.Z[i, 1:] = problem.z0_values(i, self.xg[1:])
        self.X = np.asarray(problem.x0, dtype=float).copy()
        self.h = grid.dt
        z = np.zeros
        M = (2, N + 1)
        # scratch of upwind_run (allocated here: the kernel runs without NRT refcounting)
        self.work = (z((2, 3)), z(2), z(2), z(2), z((2, 4)), z((2, 4)), z(M), z(M), z(M), z(M), z(M), z(M), z(M),
                     z(2), z(2), z(2), z(2), z(2), z(2), z(2), z(NREC))

    def advance(self, n0, n1, ev_t, ev_f):
        p, b = self.p, self.b
        upwind_run(p.phys, p.inp, p.tt, p.tu, p.ctrl, b.ht, b.hX, b.hdl, b.hdr, b.hinfo, self.X, self.Z, self.wp,
                   self.wd, self.wg, self.xg, self.N, self.dxi, self.h, n0, n1, p.nsteps, p.t_end, ev_t, ev_f, self.work,
                   p.bounds, b.out_t, b.out_v, b.oinfo, b.xi_out, b.zt, b.zz, b.zd, b.zinfo, b.status, b.fstat)


class Upwind(Scheme):
    """The paper's scheme: 1st-order upwind, trapezoid quadrature, classical RK4, fixed Δt."""

    name = "upwind"
    order = 1
    reference = "paper, section sect:numerical (finite differences Δξ = 0.02, ode4, Δt = 1e-6 s); LeVeque (2002)"
    supports_rtol = False
    default_nxi = 50
    default_dt = 1e-6

    def cfl_dt(self, problem, nxi: int) -> float:
        """Largest stable Δt: ν = c Δt/Δξ ≤ CFL_MAX on both axles."""
        cmax = max(ax.c for ax in problem.model.axles)
        return CFL_MAX / (nxi * cmax)

    def grid(self, problem, dt, nxi, rtol):
        N = int(nxi) if nxi else self.default_nxi
        if N < 2:
            raise SchemeError(f"`simulation.nxi` = {nxi} is not allowed for scheme 'upwind': expected ≥ 2 cells")
        h = float(dt) if dt is not None else self.default_dt
        lim = self.cfl_dt(problem, N)
        if h > lim:
            ax = max(problem.model.axles, key=lambda a: a.c)
            raise SchemeError(
                f"`simulation.dt` = {h:g} s is above the CFL limit of scheme 'upwind': c Δt/Δξ ≤ {CFL_MAX:.4f} "
                f"(upwind + RK4) gives Δt ≤ {lim:.4g} s here (c = v_x/L = {ax.c:.6g} 1/s on the "
                f"{'front' if ax is problem.model.axles[0] else 'rear'} axle, Δξ = 1/{N} = {1.0 / N:g}); "
                f"use dt ≤ {lim:.4g} or fewer cells (simulation.nxi)")
        h = problem.align(h, exact=dt is not None)
        return Grid(dt=h, cells=(N, N), dxi=(1.0 / N, 1.0 / N),
                    info={"scheme": self.name, "set_by": "dt" if dt is not None else "default", "cfl_dt": lim,
                          "cfl": [ax.c * h * N for ax in problem.model.axles]})

    def stepper(self, problem, grid, buffers):
        return _UpwindStepper(problem, grid, buffers)
