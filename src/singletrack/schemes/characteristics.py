r"""Method of characteristics on a moving bristle lattice with Lawson-RK4 (the default scheme).

Physics used (``Eq:PDEz``, ``Eq:PDEzFlex`` in transport form, see :mod:`singletrack.model`):
per axle :math:`z_t + c z_\xi = c(-a(\alpha)z + \gamma)` with a ξ-independent source γ. Along
a characteristic :math:`\xi = c(t-\tau)` (a *bristle* that entered the patch at time τ) every
bristle obeys the **same** scalar linear ODE

.. math:: \dot Z = c\,(-a(t) Z + \gamma(t)), \qquad Z(\tau) = 0 .

Discretization:

* **Transport is exact.** A bristle enters at every lattice time :math:`t_n = n\Delta t` and
  moves one cell :math:`\Delta\xi_i = c_i\Delta t` per step (per axle, since :math:`c_1 \ne c_2`).
  The initial profile is carried by bristles that entered at negative times. Bristles are
  kept slightly beyond ξ = 1 so that every stencil is centred.
* **Breaks are tracked.** The jump of an incompatible initial profile at ξ = ct (z₀(0) ≠ 0 vs
  z(0,t) = 0) and the kinks created by input discontinuities (the delayed feedback switching
  on at :math:`t = \delta_U`, steps, ramps) travel on marked bristles; quadrature and
  interpolation never cross them, and the driver puts step boundaries where they enter and
  where a jump leaves at ξ = 1 (``z(1,t)`` jumps there).
* **Nonlocal terms** :math:`\int\bar p z`, :math:`\int\bar p' z`, :math:`z(1)` by local Lagrange
  interpolation of degree ``stencil - 1`` (6 points: error :math:`O(\Delta\xi^6)`) integrated
  exactly by Gauss-Legendre per cell, piecewise between breaks; the bristle entering at ξ = 0
  during a step is the node z = 0 at ξ = 0.
* **Time: Lawson (integrating-factor) RK4.** The relaxation :math:`-c\,a(t_n)Z` is integrated
  exactly, the rest (the change of a within the step, γ, the vehicle ODE ``eq:rigid``) by
  classical RK4. Because all bristles share the ODE, every stage value is
  :math:`\rho_s Z + \sigma_s` with scalars :math:`\rho_s, \sigma_s`: a step costs a few dot
  products per axle plus one affine update :math:`Z \leftarrow RZ + S`.

Order 4 in Δt (Δξ = cΔt shrinks with Δt; the spatial error :math:`O(\Delta t^6)` is
dominated). Reference: R. Courant, K. O. Friedrichs, H. Lewy (1928) for characteristics;
J. D. Lawson, *Generalized Runge-Kutta processes for stable systems with large Lipschitz
constants*, SIAM J. Numer. Anal. 4 (1967) 372-380. Derivation and measured orders:
``docs/schemes.md``.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
from numba import njit

# the module, not its functions: the compiled code looks the loop's functions up when it is compiled
from ..control import laws as _laws
from ..errors import SchemeError
from ..layout import (
    AX,
    AX_C,
    BRK_JUMP,
    BRK_KINK,
    BRK_NONE,
    CT_DELAY,
    CT_ON,
    DOT_DP,
    DOT_DPZ,
    DOT_P,
    DOT_PZ,
    DOT_Z1,
    DOT_Z1Z,
    EV_BREAK,
    EV_JUMP,
    EV_OUTPUT,
    EV_SPLIT,
    EV_ZOUT,
    FUN_PDPZ,
    FUN_PZ,
    FUN_Z1,
    NDOT,
    NFUN,
    NREC,
    NRING,
    NTERM,
    NW,
    QTY_Z1,
    REC_NORM,
    RING_BREAK,
    RING_HEAD,
    RING_TAIL,
    ST_IRREGULAR,
    ST_STEPS,
    STATUS_COMPLETED,
    STATUS_WINDOW,
    TERM_A,
    TERM_FY,
    TERM_GAMMA,
    TERM_K,
    W_DP,
    W_GEOM,
    W_P,
    W_Z1,
)
from . import _lattice
from ._jit import run_kernel
from ._physics import axle_terms, is_python_pressure, pressure_eval, slip_angles, steady_z, vehicle_rhs
from .base import Grid, Scheme, Stepper

__all__ = ["Characteristics", "cells_for_rtol", "MOCState", "MOCLattice"]


class MOCState(NamedTuple):
    """The semi-discrete state: vehicle X and one bristle ring per axle (slots RING_*, marks BRK_*)."""

    X: np.ndarray     #: (2,) β, r
    tau: np.ndarray   #: (2, cap) entry times of the bristles [s]
    Z: np.ndarray     #: (2, cap) bristle deflections
    brk: np.ndarray   #: (2, cap) int8 break marks (BRK_*)
    ring: np.ndarray  #: (2, NRING) int64 ring pointers (RING_*)


class MOCLattice(NamedTuple):
    """Precomputed regular-lattice weights and the quadrature rule."""

    W: np.ndarray     #: (2, 3, NW, Nw) weights W[i, θ, W_*, m] at the stage positions θ = 0, ½, 1
    S: np.ndarray     #: (2, 3, 3) their sums S[i, θ, W_P | W_DP | W_Z1]
    P: np.ndarray     #: (2, k, Nw) interpolation onto the output grid ξ_out
    Nw: np.ndarray    #: (2,) int64 window length (bristles) per axle
    q: int            #: interpolation stencil (points)
    glx: np.ndarray   #: Gauss-Legendre nodes on [-1, 1]
    glw: np.ndarray   #: Gauss-Legendre weights

@functools.lru_cache(maxsize=8)
def _gauss(q):
    """Gauss-Legendre rule exact for the degree q-1 interpolants."""
    x, w = np.polynomial.legendre.leggauss(max(1, (q + 1) // 2))
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


# ------------------------------------------------------------------------------------------
# local Lagrange quadrature / interpolation on sorted nodes
# ------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def _lagrange_quad(x, j0, n, a, b, q, glx, glw, w, scr):
    """Accumulate into w[j0:j0+n] the weights of ∫_a^b of the piecewise local interpolant.

    Cell [x_j, x_{j+1}] uses the q-point stencil centred on it (clipped to the segment); the
    interpolant of degree q-1 is integrated exactly by the Gauss-Legendre rule (glx, glw).
    """
    qq = q if q < n else n
    inv = scr[0]
    dif = scr[1]
    pre = scr[2]
    suf = scr[3]
    last_s = -1
    for j in range(j0, j0 + n - 1):
        lo = x[j] if x[j] > a else a
        hi = x[j + 1] if x[j + 1] < b else b
        if hi <= lo:
            continue
        s = j - qq // 2 + 1
        if s < j0:
            s = j0
        if s > j0 + n - qq:
            s = j0 + n - qq
        if s != last_s:
            for m in range(qq):
                den = 1.0
                xm = x[s + m]
                for l in range(qq):
                    if l != m:
                        den *= xm - x[s + l]
                inv[m] = 1.0 / den
            last_s = s
        half = 0.5 * (hi - lo)
        mid = 0.5 * (hi + lo)
        for g in range(glx.shape[0]):
            xg = mid + half * glx[g]
            wg = half * glw[g]
            for l in range(qq):
                dif[l] = xg - x[s + l]
            pre[0] = 1.0
            for l in range(qq):
                pre[l + 1] = pre[l] * dif[l]
            suf[qq] = 1.0
            for l in range(qq - 1, -1, -1):
                suf[l] = suf[l + 1] * dif[l]
            for m in range(qq):
                w[s + m] += wg * pre[m] * suf[m + 1] * inv[m]


@njit(cache=True, error_model="numpy")
def _lagrange_point(x, j0, n, xe, q, w):
    """Accumulate into w the interpolation weights at xe (stencil centred on xe, in the segment)."""
    qq = q if q < n else n
    # cell containing xe
    j = j0
    while j < j0 + n - 2 and x[j + 1] < xe:
        j += 1
    s = j - qq // 2 + 1
    if s < j0:
        s = j0
    if s > j0 + n - qq:
        s = j0 + n - qq
    for m in range(qq):
        L = 1.0
        xm = x[s + m]
        for l in range(qq):
            if l != m:
                L *= (xe - x[s + l]) / (xm - x[s + l])
        w[s + m] += L


@njit(cache=True, error_model="numpy")
def _interp_matrix(xs, nn, off, Nw, xo, q, P):
    """P[m_out, m] interpolation weights of a lattice window (storage order) at the points xo."""
    wtmp = np.zeros(nn)
    for mo in range(xo.shape[0]):
        for j in range(nn):
            wtmp[j] = 0.0
        _lagrange_point(xs, 0, nn, xo[mo], q, wtmp)
        for m in range(Nw):
            P[mo, m] = wtmp[off + (Nw - 1 - m)]


@njit(cache=True, error_model="numpy")
def _segments(brk, tail, head, off, nn, segs):
    """Split the ascending node list (j = off + head - s) at marked bristles; return count.

    BRK_KINK: node shared by both sides; BRK_JUMP: this newer bristle ends its segment, the next
    older one starts the next segment.
    """
    ns = 0
    j0 = 0
    while j0 < nn:
        j1 = nn - 1
        for j in range(j0, nn):
            if j < off:
                continue
            f = brk[head - (j - off)]
            if f == BRK_JUMP or (f == BRK_KINK and j > j0):
                j1 = j
                break
        segs[ns, 0] = j0
        segs[ns, 1] = j1
        ns += 1
        if j1 == nn - 1:
            break
        f = brk[head - (j1 - off)]
        j0 = j1 + 1 if f == BRK_JUMP else j1
    return ns


@njit(cache=True, error_model="numpy")
def _nodes(tau, tail, head, c, t, xs):
    """Ascending node positions at time t (phantom z = 0 node at ξ = 0 first if needed)."""
    nb = head - tail + 1
    off = 1 if c * (t - tau[head]) > 1e-13 else 0
    if off == 1:
        xs[0] = 0.0
    for j in range(nb):
        xs[off + j] = c * (t - tau[head - j])
    return off, nb + off


@njit(cache=True, error_model="numpy")
def _weights(ph, i, tau, brk, tail, head, t, q, glx, glw, xs, segs, wg, wz, wp, wd, pb, side, scr):
    """Irregular weights at time t, ascending order: geometric wg, z(1) wz, p-weighted wp, p'-weighted wd.

    z(1, t) is the trace from inside the patch. When a tracked jump sits exactly at ξ = 1, the
    left limit in time (side = 1, the last stage of a step ending there) takes the older
    bristles, which are still inside; the right limit (side = 0) takes the newer ones.
    """
    c = ph[AX * i + AX_C]
    off, nn = _nodes(tau, tail, head, c, t, xs)
    for j in range(nn):
        wg[j] = 0.0
        wz[j] = 0.0
    ns = _segments(brk, tail, head, off, nn, segs)
    found = False
    for k in range(ns):
        j0 = segs[k, 0]
        j1 = segs[k, 1]
        a = xs[j0] if xs[j0] > 0.0 else 0.0
        if a > 1.0 + 1e-12 or (a >= 1.0 and found):
            break
        b = xs[j1] if xs[j1] < 1.0 else 1.0
        if j1 > j0 and b > a:
            _lagrange_quad(xs, j0, j1 - j0 + 1, a, b, q, glx, glw, wg, scr)
        if side == 1:
            take = xs[j0] <= 1.0 + 1e-12 and xs[j1] > 1.0 + 1e-12
        else:
            take = xs[j0] < 1.0 and xs[j1] >= 1.0 - 1e-12
        if not found and j1 > j0 and take:
            _lagrange_point(xs, j0, j1 - j0 + 1, 1.0, q, wz)
            found = True
    pressure_eval(ph, i, xs[:nn], pb, 0)
    for j in range(nn):
        wp[j] = wg[j] * pb[j]
    pressure_eval(ph, i, xs[:nn], pb, 1)
    for j in range(nn):
        wd[j] = wg[j] * pb[j]
    return off, nn, found


@njit(cache=True, error_model="numpy")
def _dots_irr(Z, head, off, nn, wp, wd, wz, out):
    """out[DOT_*] = (Σwp Z, Σwp, Σwd Z, Σwd, Σwz Z, Σwz) over the real bristles."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    s4 = 0.0
    s5 = 0.0
    for j in range(off, nn):
        z = Z[head - (j - off)]
        s0 += wp[j] * z
        s1 += wp[j]
        s2 += wd[j] * z
        s3 += wd[j]
        s4 += wz[j] * z
        s5 += wz[j]
    out[DOT_PZ] = s0
    out[DOT_P] = s1
    out[DOT_DPZ] = s2
    out[DOT_DP] = s3
    out[DOT_Z1Z] = s4
    out[DOT_Z1] = s5


@njit(cache=True, error_model="numpy", inline="always")
def _dots_reg(Z, i, head, Nw, W, S, th, out):
    """Regular-lattice dot products with precomputed weights W[i, th, W_*, m] (storage order)."""
    s0 = 0.0
    s2 = 0.0
    s4 = 0.0
    base = head - Nw + 1
    for m in range(Nw):
        z = Z[i, base + m]
        s0 += W[i, th, W_P, m] * z
        s2 += W[i, th, W_DP, m] * z
        s4 += W[i, th, W_Z1, m] * z
    out[DOT_PZ] = s0
    out[DOT_P] = S[i, th, W_P]
    out[DOT_DPZ] = s2
    out[DOT_DP] = S[i, th, W_DP]
    out[DOT_Z1Z] = s4
    out[DOT_Z1] = S[i, th, W_Z1]


@njit(cache=True, error_model="numpy")
def _zhat_uniform(k, a, dx, n, out):
    """ẑ(j dx) for j = 0..n-1 (exp by recurrence; series for small a dx)."""
    if a * dx < 1e-3 or a * dx * n > 600.0:
        for j in range(n):
            out[j] = steady_z(k, a, j * dx)
        return
    r = math.exp(-a * dx)
    e = 1.0
    ka = k / a
    for j in range(n):
        out[j] = ka * (1.0 - e)
        e *= r


@njit(cache=True, error_model="numpy")
def _norm_part(ph, i, Z, head, off, nn, xs, wg, k, a):
    """∫ (z − ẑ(ξ, α))² dξ with geometric weights at the current time."""
    acc = 0.0
    for j in range(off, nn):
        d = Z[head - (j - off)] - steady_z(k, a, xs[j])
        acc += wg[j] * d * d
    return acc


@njit(cache=True, error_model="numpy")
def _profile(ph, i, tau, Z, brk, tail, head, t, q, xs, segs, vals, xo, zo, zdo, k, a, tmp):
    """z and z − ẑ at the output points xo (ascending), segment-aware interpolation."""
    c = ph[AX * i + AX_C]
    off, nn = _nodes(tau, tail, head, c, t, xs)
    if off == 1:
        vals[0] = 0.0
    for j in range(off, nn):
        vals[j] = Z[head - (j - off)]
    ns = _segments(brk, tail, head, off, nn, segs)
    ks = 0
    for m in range(xo.shape[0]):
        x = xo[m]
        while ks < ns - 1 and xs[segs[ks, 1]] < x:
            ks += 1
        j0 = segs[ks, 0]
        j1 = segs[ks, 1]
        n = j1 - j0 + 1
        if n == 1:
            zo[m] = vals[j0]
        else:
            for j in range(j0, j1 + 1):
                tmp[j] = 0.0
            _lagrange_point(xs, j0, n, x, q, tmp)
            acc = 0.0
            for j in range(j0, j1 + 1):
                acc += tmp[j] * vals[j]
            zo[m] = acc
        zdo[m] = zo[m] - steady_z(k, a, x)


@njit(cache=True, error_model="numpy")
def _compact(tau, Z, brk, ring, i):
    tail = ring[i, RING_TAIL]
    head = ring[i, RING_HEAD]
    n = head - tail + 1
    for m in range(n):
        tau[i, m] = tau[i, tail + m]
        Z[i, m] = Z[i, tail + m]
        brk[i, m] = brk[i, tail + m]
    ring[i, RING_TAIL] = 0
    ring[i, RING_HEAD] = n - 1
    ring[i, RING_BREAK] = ring[i, RING_BREAK] - tail


@njit(cache=True, error_model="numpy")
def _eval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, t, side, tol, X, fun, U, al, terms, Xd):
    """U, α, (a, γ, F, k) per axle and Ẋ at time t from the functionals fun[i, FUN_*]."""
    # with an observer, control_input feeds back the estimate the driver sets in ctrl (CT_OBS, CT_XHAT_*)
    _laws.control_input(inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, t, side, tol, X, U)
    _phys(ph, X, fun, U, al, terms, Xd)


@njit(cache=True, error_model="numpy")
def _phys(ph, X, fun, U, al, terms, Xd):
    """α, terms[i, TERM_*] per axle and Ẋ for a given steering U (``eq:slipAngles``, ``eq:rigid``)."""
    slip_angles(ph, X, U, al)
    for i in range(2):
        axle_terms(ph, i, al[i], fun[i, FUN_PZ], fun[i, FUN_Z1], fun[i, FUN_PDPZ], terms)
    vehicle_rhs(ph, X, terms[0, TERM_FY], terms[1, TERM_FY], Xd)


@njit(cache=True, error_model="numpy", inline="always")
def _fun_from(d, rho, sig, fun, i):
    fun[i, FUN_PZ] = rho * d[DOT_PZ] + sig * d[DOT_P]
    fun[i, FUN_PDPZ] = rho * d[DOT_DPZ] + sig * d[DOT_DP]
    fun[i, FUN_Z1] = rho * d[DOT_Z1Z] + sig * d[DOT_Z1]


@njit(cache=True, error_model="numpy")
def _norm_all(ph, ctrl, X, tau, Z, ring, regular, Nw, Wreg, offs, nns, xs, wg, kamp, a1, cur, zh):
    """Squared ‖(X − X*, z − ẑ(·, α(t)))‖_𝒳 at the stage-1 point (weights of slot 0)."""
    nrm = _lattice.vehicle_norm2(X, ctrl)
    for i in range(2):
        c = ph[AX * i + AX_C]
        if regular[i]:
            nw = Nw[i]
            base = ring[i, RING_HEAD] - nw + 1
            _zhat_uniform(kamp[i], a1[i], c * (tau[i, ring[i, RING_HEAD]] - tau[i, ring[i, RING_HEAD] - 1]), nw, zh)
            acc = 0.0
            for m in range(nw):
                dd = Z[i, base + m] - zh[nw - 1 - m]
                acc += Wreg[i, 0, W_GEOM, m] * dd * dd
            nrm += acc
        else:
            nrm += _norm_part(ph, i, Z[i], ring[i, RING_HEAD], offs[0, i], nns[0, i], xs[0, i], wg[0, i], kamp[i],
                              a1[i])
    return nrm


@run_kernel
def moc_run(kin, hist, out, clock, state, lattice, work, n0, n1, ev_t, ev_f):
    """Advance lattice steps [n0, n1) (and the final point when n1 == clock.nsteps).

    Parameters
    ----------
    kin, hist, out, clock : KernelInputs, History, Records, Clock
        The run-kernel arguments (:mod:`singletrack.schemes._lattice`).
    state : MOCState
        X and the bristle rings (advanced in place).
    lattice : MOCLattice
        Regular-lattice weights and the quadrature rule.
    work : tuple
        Scratch arrays (:func:`_work_arrays`; the kernel does not allocate).
    n0, n1, ev_t, ev_f : int, int, ndarray, ndarray
        Lattice steps [n0, n1) and their events (:mod:`singletrack.schemes._lattice`).
    """
    # flat arrays for the helpers: passing the named tuples down costs ~10 % (docs/schemes.md)
    (ph, inp, tt, tu, ctrl, bounds, ht, hX, hdl, hdr, hinfo, out_t, out_v, oinfo, xi_out, zt, zz, zd, zinfo, status,
     fstat, h, nfinal, t_end) = _lattice.kernel_arrays(kin, hist, out, clock)
    X, tau, Z, brk, ring = state.X, state.tau, state.Z, state.brk, state.ring
    Wreg, Sreg, Preg, Nw, q, glx, glw = lattice.W, lattice.S, lattice.P, lattice.Nw, lattice.q, lattice.glx, lattice.glw
    cap = tau.shape[1]
    (xs, wg, wz, wp, wd, pb, segs, vals, offs, nns, regular, d, fun, U, Ul, al, terms, termsl, k1, k2, k3, k4, kl,
     Xs, a1, Eh, Ef, rho, sig, nu, mu, R, S, Xn, rec, kamp, zh, lqs) = work
    tol = 1e-9 * h
    nev = ev_t.shape[0]
    ie = 0
    n = n0
    last_rec = -1e300
    # The step window and the event flags are written out here, not taken from _lattice
    # (lattice_done, step_window, take_events, which upwind_run and qs_run call): in this large
    # kernel, calling them changed LLVM's inlining of hist_push and _eval and made the default
    # scheme 3-5 % slower (docs/schemes.md, "Speed and memory"). Keep these lines identical to them.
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
            # --- a break entering at cur: mark (lattice) or insert (off-lattice) a bristle
            if fl & EV_BREAK:
                for i in range(2):
                    hd = ring[i, RING_HEAD]
                    if abs(tau[i, hd] - cur) <= tol:
                        if brk[i, hd] == BRK_NONE:
                            brk[i, hd] = BRK_KINK
                        ring[i, RING_BREAK] = hd
                    else:
                        if ring[i, RING_HEAD] + 2 >= cap:
                            _compact(tau, Z, brk, ring, i)
                        hh = ring[i, RING_HEAD] + 1
                        ring[i, RING_HEAD] = hh
                        tau[i, hh] = cur
                        Z[i, hh] = 0.0
                        brk[i, hh] = BRK_KINK
                        ring[i, RING_BREAK] = hh
            nxt = t_b
            if ie < nev and ev_t[ie] < t_b - tol:
                nxt = ev_t[ie]
            final = n == nfinal
            full = (not final) and abs(cur - t_a) <= tol and abs(nxt - t_b) <= tol and abs((t_b - t_a) - h) <= tol
            for i in range(2):
                head = ring[i, RING_HEAD]
                regular[i] = full and (head - ring[i, RING_BREAK] >= Nw[i]) and (head - ring[i, RING_TAIL] + 1 >= Nw[i])
            hp = nxt - cur
            times = (cur, cur + 0.5 * hp, nxt)
            # --- weights at the stage times (irregular axles only)
            for i in range(2):
                if not regular[i]:
                    nst = 1 if final else 3
                    for s in range(nst):
                        o, nn_, okz = _weights(ph, i, tau[i], brk[i], ring[i, RING_TAIL], ring[i, RING_HEAD],
                                               times[s], q, glx, glw, xs[s, i], segs, wg[s, i], wz[s, i], wp[s, i],
                                               wd[s, i], pb, 1 if s == 2 else 0, lqs)
                        offs[s, i] = o
                        nns[s, i] = nn_
                        if not okz:
                            _lattice.fault(status, fstat, STATUS_WINDOW, QTY_Z1 + i, times[s])
                            return
            # --- stage 1 at cur (right limit)
            for i in range(2):
                if regular[i]:
                    _dots_reg(Z, i, ring[i, RING_HEAD], Nw[i], Wreg, Sreg, 0, d)
                else:
                    _dots_irr(Z[i], ring[i, RING_HEAD], offs[0, i], nns[0, i], wp[0, i], wd[0, i], wz[0, i], d)
                _fun_from(d, 1.0, 0.0, fun, i)
            _eval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, cur, 0, tol, X, fun, U, al, terms, k1)
            if _lattice.forces_nonfinite(k1, terms[0, TERM_FY], terms[1, TERM_FY], status, fstat, cur):
                return
            _lattice.fill_record(rec, X, U, terms[0, TERM_FY], terms[1, TERM_FY], al, fun[0, FUN_Z1], fun[1, FUN_Z1])
            for i in range(2):
                kamp[i] = terms[i, TERM_K]
                a1[i] = terms[i, TERM_A]
            if fl & EV_JUMP:
                _eval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, cur, 1, tol, X, fun, Ul, al, termsl, kl)
                _laws.hist_push(ht, hX, hdl, hdr, hinfo, cur, X, kl, k1)
            else:
                _laws.hist_push(ht, hX, hdl, hdr, hinfo, cur, X, k1, k1)
            # --- outputs at cur
            if fl & (EV_OUTPUT | EV_ZOUT) or final:
                rec[REC_NORM] = math.sqrt(_norm_all(ph, ctrl, X, tau, Z, ring, regular, Nw, Wreg, offs, nns, xs, wg,
                                             kamp, a1, cur, zh))
                last_rec = _lattice.output_row(out_t, out_v, oinfo, cur, rec, fl, final, last_rec)
                r = _lattice.zout_row(zt, zinfo, cur) if fl & EV_ZOUT else -1
                if r >= 0:
                    nxo = xi_out.shape[0]
                    for i in range(2):
                        if regular[i]:
                            base = ring[i, RING_HEAD] - Nw[i] + 1
                            _zhat_uniform(kamp[i], a1[i], xi_out[1] - xi_out[0], nxo, zh)
                            for mo in range(nxo):
                                acc = 0.0
                                for m in range(Nw[i]):
                                    acc += Preg[i, mo, m] * Z[i, base + m]
                                zz[r, i, mo] = acc
                                zd[r, i, mo] = acc - zh[mo]
                        else:
                            _profile(ph, i, tau[i], Z[i], brk[i], ring[i, RING_TAIL], ring[i, RING_HEAD], cur, q,
                                     xs[2, i], segs, vals, xi_out, zz[r, i], zd[r, i], kamp[i], a1[i], pb)
            if final:
                return
            # --- Lawson-RK4 step cur -> nxt
            for i in range(2):
                c = ph[AX * i + AX_C]
                Eh[i] = math.exp(-c * a1[i] * 0.5 * hp)
                Ef[i] = Eh[i] * Eh[i]
                rho[1, i] = 1.0
                sig[1, i] = 0.0
                nu[1, i] = 0.0
                mu[1, i] = c * terms[i, TERM_GAMMA]
                rho[2, i] = Eh[i]
                sig[2, i] = Eh[i] * 0.5 * hp * mu[1, i]
            # stage 2
            _lattice.rk4_stage(Xs, X, 0.5 * hp, k1)
            for i in range(2):
                if regular[i]:
                    _dots_reg(Z, i, ring[i, RING_HEAD], Nw[i], Wreg, Sreg, 1, d)
                else:
                    _dots_irr(Z[i], ring[i, RING_HEAD], offs[1, i], nns[1, i], wp[1, i], wd[1, i], wz[1, i], d)
                _fun_from(d, rho[2, i], sig[2, i], fun, i)
            _eval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, times[1], 0, tol, Xs, fun, U, al, terms, k2)
            for i in range(2):
                c = ph[AX * i + AX_C]
                da = terms[i, TERM_A] - a1[i]
                nu[2, i] = -c * da * rho[2, i]
                mu[2, i] = -c * da * sig[2, i] + c * terms[i, TERM_GAMMA]
                rho[3, i] = Eh[i] + 0.5 * hp * nu[2, i]
                sig[3, i] = 0.5 * hp * mu[2, i]
            # stage 3
            _lattice.rk4_stage(Xs, X, 0.5 * hp, k2)
            for i in range(2):
                if regular[i]:
                    _dots_reg(Z, i, ring[i, RING_HEAD], Nw[i], Wreg, Sreg, 1, d)
                else:
                    _dots_irr(Z[i], ring[i, RING_HEAD], offs[1, i], nns[1, i], wp[1, i], wd[1, i], wz[1, i], d)
                _fun_from(d, rho[3, i], sig[3, i], fun, i)
            if ctrl[CT_ON] == 0.0 or ctrl[CT_DELAY] > 0.0:
                _phys(ph, Xs, fun, U, al, terms, k3)  # U(t_mid) is independent of the stage state
            else:
                _eval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, times[1], 0, tol, Xs, fun, U, al, terms, k3)
            for i in range(2):
                c = ph[AX * i + AX_C]
                da = terms[i, TERM_A] - a1[i]
                nu[3, i] = -c * da * rho[3, i]
                mu[3, i] = -c * da * sig[3, i] + c * terms[i, TERM_GAMMA]
                rho[4, i] = Ef[i] + hp * Eh[i] * nu[3, i]
                sig[4, i] = hp * Eh[i] * mu[3, i]
            # stage 4 at nxt (left limit)
            _lattice.rk4_stage(Xs, X, hp, k3)
            for i in range(2):
                if regular[i]:
                    _dots_reg(Z, i, ring[i, RING_HEAD], Nw[i], Wreg, Sreg, 2, d)
                else:
                    _dots_irr(Z[i], ring[i, RING_HEAD], offs[2, i], nns[2, i], wp[2, i], wd[2, i], wz[2, i], d)
                _fun_from(d, rho[4, i], sig[4, i], fun, i)
            _eval(ph, inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, nxt, 1, tol, Xs, fun, U, al, terms, k4)
            for i in range(2):
                c = ph[AX * i + AX_C]
                da = terms[i, TERM_A] - a1[i]
                nu[4, i] = -c * da * rho[4, i]
                mu[4, i] = -c * da * sig[4, i] + c * terms[i, TERM_GAMMA]
                R[i] = Ef[i] + hp / 6.0 * (Ef[i] * nu[1, i] + 2.0 * Eh[i] * (nu[2, i] + nu[3, i]) + nu[4, i])
                S[i] = hp / 6.0 * (Ef[i] * mu[1, i] + 2.0 * Eh[i] * (mu[2, i] + mu[3, i]) + mu[4, i])
            _lattice.rk4_update(Xn, X, hp, k1, k2, k3, k4)
            # --- checks before committing
            bad = _lattice.vehicle_fault(Xn, bounds, status, fstat)
            if bad == STATUS_COMPLETED:
                for i in range(2):
                    zmax = 0.0
                    fin = math.isfinite(R[i]) and math.isfinite(S[i])
                    for sidx in range(ring[i, RING_TAIL], ring[i, RING_HEAD] + 1):
                        v = abs(R[i] * Z[i, sidx] + S[i])
                        if v > zmax:
                            zmax = v
                    bad = _lattice.z_fault(zmax if fin else math.inf, i, bounds, status, fstat)
                    if bad != STATUS_COMPLETED:
                        break
            if bad != STATUS_COMPLETED:
                _lattice.stop(status, fstat, bad, nxt)
                # keep the last good point in the time series
                if _lattice.row_free(out_t, oinfo, cur, last_rec):
                    rec[REC_NORM] = math.sqrt(_norm_all(ph, ctrl, X, tau, Z, ring, regular, Nw, Wreg, offs, nns, xs, wg,
                                                 kamp, a1, cur, zh))
                    _lattice.write_row(out_t, out_v, oinfo, cur, rec, True)
                return
            for j in range(2):
                X[j] = Xn[j]
            for i in range(2):
                for sidx in range(ring[i, RING_TAIL], ring[i, RING_HEAD] + 1):
                    Z[i, sidx] = R[i] * Z[i, sidx] + S[i]
            status[ST_STEPS] += 1
            if not (regular[0] and regular[1]):
                status[ST_IRREGULAR] += 1
            cur = nxt
            if abs(cur - t_b) <= tol:
                break
        # --- end of the lattice step: a bristle enters at t_b; old ones leave beyond ξ = 1
        for i in range(2):
            if ring[i, RING_HEAD] + 2 >= cap:
                _compact(tau, Z, brk, ring, i)
            hh = ring[i, RING_HEAD] + 1
            ring[i, RING_HEAD] = hh
            tau[i, hh] = t_b
            Z[i, hh] = 0.0
            brk[i, hh] = BRK_NONE
            c = ph[AX * i + AX_C]
            keep = q // 2 + 2
            while (ring[i, RING_HEAD] - ring[i, RING_TAIL] + 1 > keep
                   and c * (t_b - tau[i, ring[i, RING_TAIL] + keep]) > 1.0):
                ring[i, RING_TAIL] += 1
        n += 1


# ------------------------------------------------------------------------------------------
# Python side: grid choice, lattice weights, stepper
# ------------------------------------------------------------------------------------------

#: rtol -> cells per patch on the faster axle: N = ceil(_K_RTOL * rtol**(-1/4)) (docs/schemes.md)
_K_RTOL = 0.65
_N_MIN = 6


#: relaxation coefficient a = σ̄0|α|/μ of the calibration case (paper, front axle at t = δ_U)
_A_REF = 4.0


def cells_for_rtol(rtol: float, a_est: float = _A_REF) -> int:
    """Cells per contact patch (on the axle with the largest c = v_x/L) for a relative accuracy.

    The scheme is 4th order in Δt with Δξ = cΔt; the error of β, r scales as (a Δξ)⁴, where
    a = σ̄0|α|/μ sets the boundary layer e^{-aξ} of the bristle profile. The constant was
    calibrated on the paper's closed-loop case (a ≈ 4) and validated on other speeds,
    pressures, friction laws and inputs (``docs/schemes.md``, "rtol").
    """
    return max(_N_MIN, int(math.ceil(_K_RTOL * max(1.0, a_est / _A_REF) * rtol ** (-0.25))))


def stability_step(problem) -> float:
    """Heuristic explicit-stability bound of the non-relaxation terms (RK4 real-axis limit 2.78).

    The relaxation -c a z is integrated exactly (Lawson); what stays explicit is the carcass
    feedback ψ c (p(1) z(1) − ∫p'z + a∫pz) and the tire-vehicle loop, whose frequency is
    :math:`\\omega^2 = \\sum_i 2 c_i F_{zi}\\bar\\sigma_{0,i}(1/(m v_x) + l_i^2/(I_z v_x))`.
    """
    model = problem.model
    v = model.params.vehicle
    lam = 0.0
    w2 = 0.0
    for i, ax in enumerate(model.axles):
        xs = np.linspace(0.0, 1.0, 201)
        dp1 = float(np.trapezoid(np.abs(ax.pressure.dp(xs)), xs))
        lam = max(lam, ax.c * ax.psi * (abs(ax.p1) + dp1))
        li = v.l1 if i == 0 else v.l2
        w2 += 2.0 * ax.c * ax.Fz * max(ax.sb0, 1e-12) * (1.0 / (v.m * v.vx) + li * li / (v.Iz * v.vx))
    return 2.78 / (lam + math.sqrt(w2))


def _work_arrays(cap, nz):
    """Scratch arrays of :func:`moc_run` (allocated here: the kernel runs without NRT refcounting)."""
    z = np.zeros
    return (z((3, 2, cap + 2)), z((3, 2, cap + 2)), z((3, 2, cap + 2)), z((3, 2, cap + 2)), z((3, 2, cap + 2)),
            z(cap + 2), z((cap + 2, 2), dtype=np.int64), z(cap + 2), z((3, 2), dtype=np.int64),
            z((3, 2), dtype=np.int64), z(2, dtype=np.bool_), z(NDOT), z((2, NFUN)), z(2), z(2), z(2),
            z((2, NTERM)), z((2, NTERM)), z(2), z(2), z(2), z(2), z(2), z(2), z(2), z(2), z(2), z((5, 2)),
            z((5, 2)), z((5, 2)), z((5, 2)), z(2), z(2), z(2), z(NREC), z(2), z(nz), z((4, 9)))


#: lattice weights by (physics, Δt, stencil, output grid): repeated runs skip their setup
_LATTICE_CACHE: dict = {}


class _MOCStepper(Stepper):
    def __init__(self, scheme, problem, grid, buf):
        self.p = problem
        self.b = buf
        xi_out = buf.records.xi
        self.q = scheme.stencil
        self.glx, self.glw = _gauss(self.q)
        h = grid.dt
        cs = [ax.c for ax in problem.model.axles]
        self.Nw = np.array([int(math.floor(1.0 / (c * h) + 1e-9)) + 1 + self.q // 2 + 1 for c in cs], dtype=np.int64)
        M0 = [max(self.q, int(math.ceil(1.0 / (c * h) - 1e-9))) for c in cs]
        cap = 4 * (max(M0) + int(self.Nw.max())) + 64
        self.tau = np.zeros((2, cap))
        self.Z = np.zeros((2, cap))
        self.brk = np.zeros((2, cap), dtype=np.int8)
        self.ring = np.zeros((2, NRING), dtype=np.int64)
        for i in range(2):
            xi0 = np.linspace(0.0, 1.0, M0[i] + 1)[::-1]  # oldest (ξ0 = 1) first
            m = xi0.size
            self.tau[i, :m] = -xi0 / cs[i]
            self.Z[i, :m] = problem.z0_values(i, xi0)
            self.tau[i, m] = 0.0  # first boundary bristle: z(0, t) = 0, jump marker
            self.Z[i, m] = 0.0
            self.brk[i, m] = BRK_JUMP
            self.ring[i, RING_TAIL] = 0
            self.ring[i, RING_HEAD] = m
            self.ring[i, RING_BREAK] = m
        nwm = int(self.Nw.max())
        phys = problem.kernel.phys
        key = (phys.tobytes(), h, self.q, xi_out.tobytes())
        python_pressure = is_python_pressure(phys, 0) or is_python_pressure(phys, 1)
        hit = None if python_pressure else _LATTICE_CACHE.get(key)
        if hit is not None:
            self.Wreg, self.Sreg, self.Preg = (a.copy() for a in hit)
        else:
            self.Wreg = np.zeros((2, 3, NW, nwm))
            self.Sreg = np.zeros((2, 3, 3))
            self.Preg = np.zeros((2, xi_out.size, nwm))
            for i in range(2):
                self._lattice_weights(i, h)
            if len(_LATTICE_CACHE) > 32:
                _LATTICE_CACHE.clear()
            _LATTICE_CACHE[key] = (self.Wreg.copy(), self.Sreg.copy(), self.Preg.copy())
        self.X = np.asarray(problem.x0, dtype=float).copy()
        self.h = h
        self.grid = grid
        self.clock = grid.clock(problem.t_end)
        self.state = MOCState(self.X, self.tau, self.Z, self.brk, self.ring)
        self.lattice = MOCLattice(self.Wreg, self.Sreg, self.Preg, self.Nw, self.q, self.glx, self.glw)
        self.work = _work_arrays(cap, max(int(self.Nw.max()), xi_out.size) + cap)

    def _lattice_weights(self, i, h):
        Nw = int(self.Nw[i])
        cap = Nw + 4
        tau = np.zeros(cap)
        tau[:Nw] = (np.arange(Nw) - (Nw - 1)) * h
        brk = np.zeros(cap, dtype=np.int8)
        glx, glw = self.glx, self.glw
        for th, t in enumerate((0.0, 0.5 * h, h)):
            xs = np.zeros(cap + 2)
            segs = np.zeros((cap + 2, 2), dtype=np.int64)
            wg, wz, wp, wd, pb = (np.zeros(cap + 2) for _ in range(5))
            off, nn, ok = _weights(self.p.kernel.phys, i, tau, brk, 0, Nw - 1, t, self.q, glx, glw, xs, segs, wg, wz,
                                   wp, wd, pb, 0, np.zeros((4, 9)))
            if not ok:  # pragma: no cover - the lattice window always covers ξ = 1
                raise SchemeError("internal: lattice window does not reach ξ = 1")
            for m in range(Nw):
                j = off + (Nw - 1 - m)
                self.Wreg[i, th, W_P, m] = wp[j]
                self.Wreg[i, th, W_DP, m] = wd[j]
                self.Wreg[i, th, W_Z1, m] = wz[j]
                self.Wreg[i, th, W_GEOM, m] = wg[j]
            self.Sreg[i, th, W_P] = wp[off:nn].sum()
            self.Sreg[i, th, W_DP] = wd[off:nn].sum()
            self.Sreg[i, th, W_Z1] = wz[off:nn].sum()
            if th == 0:
                _interp_matrix(xs, nn, off, Nw, self.b.records.xi, self.q, self.Preg[i])

    def advance(self, n0, n1, ev_t, ev_f):
        moc_run(self.p.kernel, self.b.history, self.b.records, self.clock, self.state, self.lattice, self.work,
                n0, n1, ev_t, ev_f)


class Characteristics(Scheme):
    """Method of characteristics: exact transport, tracked breaks, Lawson-RK4 (default)."""

    name = "characteristics"
    order = 4
    reference = ("Courant, Friedrichs & Lewy (1928); Lawson, SIAM J. Numer. Anal. 4 (1967) 372-380; "
                 "docs/schemes.md")
    supports_rtol = True

    def __init__(self, stencil: int = 6):
        if stencil not in (2, 4, 6, 8):
            raise SchemeError(f"`stencil` = {stencil!r} is not allowed: expected 2, 4, 6 or 8 interpolation points")
        self.stencil = stencil

    def grid(self, problem, dt, nxi, rtol):
        cs = [ax.c for ax in problem.model.axles]
        cmax = max(cs)
        hstab = stability_step(problem)
        if dt is not None and nxi:
            raise SchemeError(
                f"`simulation.nxi` = {nxi} and `simulation.dt` = {dt!r} both set the step of scheme "
                f"'{self.name}' (Δξ = c Δt); give only one of them")
        if dt is not None:
            h = float(dt)
            if h > hstab:
                raise SchemeError(
                    f"`simulation.dt` = {h:g} s is above the stability limit of scheme '{self.name}': "
                    f"Δt ≤ {hstab:.3g} s (explicit carcass and tire-vehicle coupling, RK4 bound 2.78/λ); "
                    "use a smaller dt or dt = \"auto\"")
            problem.check_step_delay(h, self.name)
            how = "dt"
        else:
            if nxi:
                N = int(nxi)
                how = "nxi"
            else:
                N = cells_for_rtol(rtol if rtol is not None else 1e-5, problem.a_estimate())
                how = "rtol"
            h_target = min(1.0 / (cmax * N), 0.5 * hstab, problem.h_physics(rtol))
            h = problem.align(h_target)
        cells = tuple(int(round(1.0 / (c * h))) for c in cs)
        return Grid(dt=h, cells=cells, dxi=tuple(c * h for c in cs),
                    info={"scheme": self.name, "set_by": how, "stencil": self.stencil,
                          "rtol": rtol if how == "rtol" else None, "stability_dt": hstab})

    def extra_events(self, problem, grid):
        """Step boundaries where a tracked jump or kink leaves the patch (z(1, t) is nonsmooth)."""
        out = []
        entries = [(0.0, "jump")] + [(tb, kind) for tb, kind in problem.breaks]
        for tb, _ in entries:
            for ax in problem.model.axles:
                te = tb + 1.0 / ax.c
                if 0.0 < te < problem.t_end:
                    out.append((te, EV_SPLIT))
        return out

    def stepper(self, problem, grid, buffers):
        return _MOCStepper(self, problem, grid, buffers)
