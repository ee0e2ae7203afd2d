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
from typing import NamedTuple

import numpy as np
from numba import njit

from .. import layout

# the module, not its functions: the compiled code looks the loop's functions up when it is compiled
from ..control import laws as _laws
from ..errors import SchemeError
from . import _lattice
from ._jit import run_kernel
from ._physics import axle_terms, pressure_eval, slip_angles, steady_z, vehicle_rhs
from .base import Grid, Scheme, Stepper

__all__ = ["Upwind", "CFL_MAX", "UpwindState", "UpwindGrid"]


class UpwindState(NamedTuple):
    """The semi-discrete state: vehicle X and the node values of both axles."""

    X: np.ndarray   #: (2,) β, r
    Z: np.ndarray   #: (2, N + 1) z_i(ξ_j), z_i(ξ_0) = 0


class UpwindGrid(NamedTuple):
    """The uniform ξ grid and its trapezoid weights."""

    wp: np.ndarray  #: (2, N + 1) p̄-weighted trapezoid weights
    wd: np.ndarray  #: (2, N + 1) p̄'-weighted trapezoid weights
    wg: np.ndarray  #: (2, N + 1) plain trapezoid weights (the norm)
    xg: np.ndarray  #: (N + 1,) nodes ξ_j = j Δξ
    N: int          #: cells
    dxi: float      #: Δξ = 1/N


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
    fun[i, layout.FUN_PZ] = s0
    fun[i, layout.FUN_PDPZ] = s1
    fun[i, layout.FUN_Z1] = Zi[N]


@njit(cache=True, error_model="numpy")
def _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, t, side, tol, X, Zs, wp, wd, N, fun, U, al, terms, Xd,
           K, dxi):
    """U, α, terms[i, TERM_*], Ẋ (``eq:rigid``) and the semi-discrete PDE right-hand side K at time t."""
    for i in range(2):
        _functionals(Zs[i], wp[i], wd[i], N, fun, i)
    # with an observer, control_input feeds back the estimate the driver sets in ctrl (CT_OBS, CT_XHAT_*)
    _laws.control_input(inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, t, side, tol, X, U)
    slip_angles(ph, X, U, al)
    for i in range(2):
        axle_terms(ph, i, al[i], fun[i, layout.FUN_PZ], fun[i, layout.FUN_Z1], fun[i, layout.FUN_PDPZ], terms)
    vehicle_rhs(ph, X, terms[0, layout.TERM_FY], terms[1, layout.TERM_FY], Xd)
    for i in range(2):
        c = ph[layout.AX * i + layout.AX_C]
        a = terms[i, layout.TERM_A]
        g = terms[i, layout.TERM_GAMMA]
        K[i, 0] = 0.0
        inv = c / dxi
        for j in range(1, N + 1):
            K[i, j] = -inv * (Zs[i, j] - Zs[i, j - 1]) + c * (g - a * Zs[i, j])


@njit(cache=True, error_model="numpy")
def _norm2(X, Z, ctrl, terms, xg, wg, N):
    """Squared ‖(X − X*, z − ẑ(·, α))‖_𝒳 by the trapezoid rule on the nodes (ẑ from ``terms[i, TERM_K/A]``)."""
    nrm = _lattice.vehicle_norm2(X, ctrl)
    for i in range(2):
        for j in range(N + 1):
            dd = Z[i, j] - steady_z(terms[i, layout.TERM_K], terms[i, layout.TERM_A], xg[j])
            nrm += wg[i, j] * dd * dd
    return nrm


@njit(cache=True, error_model="numpy", inline="always")
def _stage(Xs, Zs, X, Z, f, k, K, N):
    """RK4 stage values Xs = X + f k, Zs = Z + f K (f = h/2 or h; inlined: the node loop is the hot loop)."""
    _lattice.rk4_stage(Xs, X, f, k)
    for i in range(2):
        for j in range(N + 1):
            Zs[i, j] = Z[i, j] + f * K[i, j]


@run_kernel
def upwind_run(kin, hist, out, clock, state, grid, work, n0, n1, ev_t, ev_f):
    """Advance lattice steps [n0, n1) (and the final point when n1 == clock.nsteps).

    Parameters
    ----------
    kin, hist, out, clock : KernelInputs, History, Records, Clock
        The run-kernel arguments (:mod:`singletrack.schemes._lattice`).
    state : UpwindState
        X and the node values (advanced in place).
    grid : UpwindGrid
        Nodes and quadrature weights.
    work : tuple
        Scratch arrays (allocated by the stepper; the kernel does not allocate).
    n0, n1, ev_t, ev_f : int, int, ndarray, ndarray
        Lattice steps [n0, n1) and their events (:mod:`singletrack.schemes._lattice`).
    """
    # flat arrays for the helpers: passing the named tuples down costs ~10 % (docs/schemes.md)
    (ph, inp, tt, tu, ctrl, bounds, ht, hX, hdl, hdr, hinfo, out_t, out_v, oinfo, xi_out, zt, zz, zd, zinfo, status,
     fstat, h, nfinal, t_end) = _lattice.kernel_arrays(kin, hist, out, clock)
    X, Z = state.X, state.Z
    wp, wd, wg, xg, N, dxi = grid.wp, grid.wd, grid.wg, grid.xg, grid.N, grid.dxi
    (fun, U, Ul, al, terms, termsl, K1, K2, K3, K4, Kl, Zs, Zn, k1, k2, k3, k4, kl, Xs, Xn, rec) = work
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
            _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, cur, 0, tol, X, Z, wp, wd, N, fun, U, al, terms, k1,
                   K1, dxi)
            if _lattice.forces_nonfinite(k1, terms[0, layout.TERM_FY], terms[1, layout.TERM_FY], status, fstat, cur):
                return
            _lattice.fill_record(rec, X, U, terms[0, layout.TERM_FY], terms[1, layout.TERM_FY], al,
                                 fun[0, layout.FUN_Z1], fun[1, layout.FUN_Z1])
            if fl & layout.EV_JUMP:
                _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo,
                       cur, 1, tol, X, Z, wp, wd, N, fun, Ul, al, termsl, kl, Kl, dxi)
                _laws.hist_push(ht, hX, hdl, hdr, hinfo, cur, X, kl, k1)
            else:
                _laws.hist_push(ht, hX, hdl, hdr, hinfo, cur, X, k1, k1)
            if fl & (layout.EV_OUTPUT | layout.EV_ZOUT) or final:
                rec[layout.REC_NORM] = math.sqrt(_norm2(X, Z, ctrl, terms, xg, wg, N))
                last_rec = _lattice.output_row(out_t, out_v, oinfo, cur, rec, fl, final, last_rec)
                r = _lattice.zout_row(zt, zinfo, cur) if fl & layout.EV_ZOUT else -1
                if r >= 0:
                    for i in range(2):
                        for m in range(xi_out.shape[0]):
                            v = _interp_uniform(xi_out[m], N, Z, i)
                            zz[r, i, m] = v
                            zd[r, i, m] = v - steady_z(terms[i, layout.TERM_K], terms[i, layout.TERM_A], xi_out[m])
            if final:
                return
            # classical RK4 (ode4)
            _stage(Xs, Zs, X, Z, 0.5 * hp, k1, K1, N)
            _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo,
                   cur + 0.5 * hp, 0, tol, Xs, Zs, wp, wd, N, fun, U, al, terms, k2, K2, dxi)
            _stage(Xs, Zs, X, Z, 0.5 * hp, k2, K2, N)
            _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo,
                   cur + 0.5 * hp, 0, tol, Xs, Zs, wp, wd, N, fun, U, al, terms, k3, K3, dxi)
            _stage(Xs, Zs, X, Z, hp, k3, K3, N)
            _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo,
                   nxt, 1, tol, Xs, Zs, wp, wd, N, fun, U, al, terms, k4, K4, dxi)
            _lattice.rk4_update(Xn, X, hp, k1, k2, k3, k4)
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
            bad = _lattice.vehicle_fault(Xn, bounds, status, fstat)
            if bad == layout.STATUS_COMPLETED:
                bad = _lattice.z_fault(zmax, zq, bounds, status, fstat)
            if bad != layout.STATUS_COMPLETED:
                _lattice.stop(status, fstat, bad, nxt)
                if _lattice.row_free(out_t, oinfo, cur, last_rec):
                    _ueval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, cur, 0, tol, X, Z, wp, wd, N, fun, U, al,
                           terms, k1, K1, dxi)
                    rec[layout.REC_NORM] = math.sqrt(_norm2(X, Z, ctrl, terms, xg, wg, N))
                    _lattice.write_row(out_t, out_v, oinfo, cur, rec, True)
                return
            for j in range(2):
                X[j] = Xn[j]
            for i in range(2):
                for j in range(N + 1):
                    Z[i, j] = Zn[i, j]
            status[layout.ST_STEPS] += 1
            cur = nxt
            if abs(cur - t_b) <= tol:
                break
        n += 1


class _UpwindStepper(Stepper):
    def __init__(self, problem, grid, buf):
        phys = problem.kernel.phys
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
            pressure_eval(phys, i, self.xg, pv, 0)
            self.wp[i] = tw * pv
            pressure_eval(phys, i, self.xg, pv, 1)
            self.wd[i] = tw * pv
        self.Z = np.zeros((2, N + 1))
        for i in range(2):
            self.Z[i, 1:] = problem.z0_values(i, self.xg[1:])
        self.X = np.asarray(problem.x0, dtype=float).copy()
        self.h = grid.dt
        z = np.zeros
        M = (2, N + 1)
        # scratch of upwind_run (allocated here: the kernel runs without NRT refcounting)
        self.work = (z((2, layout.NFUN)), z(2), z(2), z(2), z((2, layout.NTERM)), z((2, layout.NTERM)),
                     z(M), z(M), z(M), z(M), z(M),
                     z(M), z(M), z(2), z(2), z(2), z(2), z(2), z(2), z(2), z(layout.NREC))
        self.clock = grid.clock(problem.t_end)
        self.state = UpwindState(self.X, self.Z)
        self.arrays = UpwindGrid(self.wp, self.wd, self.wg, self.xg, self.N, self.dxi)

    def advance(self, n0, n1, ev_t, ev_f):
        upwind_run(self.p.kernel, self.b.history, self.b.records, self.clock, self.state, self.arrays, self.work,
                   n0, n1, ev_t, ev_f)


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
