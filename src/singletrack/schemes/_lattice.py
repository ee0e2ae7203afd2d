r"""The lattice-step and event-window bookkeeping shared by the compiled run kernels.

Every compiled run kernel (:func:`~singletrack.schemes.characteristics.moc_run`,
:func:`~singletrack.schemes.upwind.upwind_run`, :func:`~singletrack.schemes.quasi_static.qs_run`)
walks the same loop: lattice steps ``[n0, n1)`` of length Δt (the last one ends at ``t_end``),
each cut into windows at the event times the driver passes in (``ev_t``, flags ``ev_f``: the
``EV_*`` bits of :mod:`singletrack.layout`). In each window the kernel evaluates its
right-hand side at the window start, checks the forces, fills the record row, pushes the delay
history, writes the outputs that fall there, takes one RK4 step (classical or Lawson) and checks
the new state against the divergence bounds before committing it. The scheme-specific parts
(right-hand side, quadrature, norm, profiles) stay in the kernels; the shared parts are here,
once:

* :func:`lattice_done`, :func:`step_window`, :func:`take_events`: which step, its ends, the
  event flags at the window start and the window end;
* :func:`forces_nonfinite`, :func:`vehicle_fault`, :func:`z_fault`, :func:`fault`,
  :func:`stop`: the run-status checks (``ST_*``, ``STATUS_*``, ``QTY_*``, ``FAULT_*``);
* :func:`fill_record`, :func:`vehicle_norm2`, :func:`output_row`, :func:`write_row`,
  :func:`row_free`, :func:`zout_row`: the record row (``REC_*``) and the output buffers
  (``OUT_*``, ``ZOUT_*``);
* :func:`rk4_stage`, :func:`rk4_update`: the vehicle part of a classical RK4 step
  (stage values X + c h k and X + h/6 (k₁ + 2k₂ + 2k₃ + k₄)).

Run-kernel arguments
--------------------
Every run kernel is called as ``run(kin, hist, out, clock, <state>, <grid>, work, n0, n1, ev_t, ev_f)``:

* ``kin`` (:class:`~singletrack.schemes.base.KernelInputs`): physics, inputs, control vector
  and bounds (read only);
* ``hist`` (:class:`~singletrack.schemes.base.History`): the delay history, appended at every
  window start by ``hist_push``;
* ``out`` (:class:`~singletrack.schemes.base.Records`): time series, profiles and status
  (written);
* ``clock`` (:class:`~singletrack.schemes.base.Clock`): lattice step, number of steps, t_end;
* the scheme's state (advanced in place) and grid or weights, and ``work``, its scratch
  arrays (allocated by the stepper: the kernel does not allocate);
* ``n0, n1``: the lattice steps ``[n0, n1)`` to take (and the final point when
  ``n1 == clock.nsteps``); ``ev_t, ev_f``: the event times and flags (``EV_*``) within them,
  sorted.

:func:`kernel_arrays` unpacks the first four once. The helpers take flat arrays and scalars, as
the kernels' other helpers do: passing the named
tuples down costs speed (``docs/schemes.md``, "Speed and memory"). They do not allocate, so the
kernels stay free of NRT reference counting (:mod:`singletrack.schemes._jit`). The dde scheme
(:mod:`singletrack.schemes.delay`, Python) fills its record rows with :func:`fill_record` too.
"""

from __future__ import annotations

import math

from numba import njit

from ..layout import (
    BOUND_BETA,
    BOUND_R,
    BOUND_Z,
    CT_BETA_STAR,
    CT_R_STAR,
    EV_OUTPUT,
    FAULT_TIME,
    FAULT_VALUE,
    NREC,
    OUT_COUNT,
    OUT_STOPPED,
    QTY_BETA,
    QTY_FORCE,
    QTY_R,
    QTY_Z1,
    REC_ALPHA1,
    REC_ALPHA2,
    REC_BETA,
    REC_DELTA1,
    REC_DELTA2,
    REC_FY1,
    REC_FY2,
    REC_R,
    REC_Z1_FRONT,
    REC_Z1_REAR,
    ST_CODE,
    ST_WHAT,
    STATUS_BOUND,
    STATUS_COMPLETED,
    STATUS_NONFINITE,
    ZOUT_COUNT,
)
from ._jit import JIT_OPTIONS

__all__ = ["kernel_arrays", "lattice_done", "step_window", "take_events", "forces_nonfinite", "vehicle_fault",
           "z_fault", "fault", "stop", "fill_record", "vehicle_norm2", "output_row", "write_row", "row_free",
           "zout_row", "rk4_stage", "rk4_update"]


# ------------------------------------------------------------------------------------------
# the lattice and its event windows
# ------------------------------------------------------------------------------------------


@njit(**JIT_OPTIONS, inline="always")
def kernel_arrays(kin, hist, out, clock):
    """The flat arrays and scalars of ``kin, hist, out, clock``, in this order.

    ``phys, inp, table_t, table_u, ctrl, bounds`` (``kin``), ``t, X, dleft, dright, info``
    (``hist``), ``t, rows, info, xi, z_t, z, z_delta, z_info, status, fault`` (``out``),
    ``dt, nsteps, t_end`` (``clock``). Inlined into the kernel (numba IR), so that the tuple
    costs nothing and takes no references.
    """
    return (kin.phys, kin.inp, kin.table_t, kin.table_u, kin.ctrl, kin.bounds,
            hist.t, hist.X, hist.dleft, hist.dright, hist.info,
            out.t, out.rows, out.info, out.xi, out.z_t, out.z, out.z_delta, out.z_info, out.status, out.fault,
            clock.dt, clock.nsteps, clock.t_end)


@njit(**JIT_OPTIONS)
def lattice_done(n, n1, nfinal):
    """True when lattice step ``n`` is not taken by a call for the steps ``[n0, n1)``.

    Step ``nfinal`` (= ``clock.nsteps``) is the final point t_end: it is taken only by the call
    that ends the run (``n1 == nfinal``).
    """
    return n > nfinal or (n >= n1 and n != nfinal) or (n == nfinal and n1 != nfinal)


@njit(**JIT_OPTIONS)
def step_window(n, h, nfinal, t_end):
    """(t_a, t_b): the ends of lattice step ``n`` of length ``h`` (the last one ends at t_end)."""
    t_a = t_end if n == nfinal else n * h
    t_b = t_end if n + 1 >= nfinal else (n + 1) * h
    return t_a, t_b


@njit(**JIT_OPTIONS)
def take_events(ev_t, ev_f, ie, cur, t_b, tol):
    """The event flags at ``cur`` and the end of the window that starts there.

    Parameters
    ----------
    ev_t, ev_f : ndarray
        Sorted event times [s] and their flags (``EV_*`` bits).
    ie : int
        First event not taken yet.
    cur, t_b : float
        Window start and end of the lattice step [s].
    tol : float
        Time tolerance [s] (``1e-9 Δt``).

    Returns
    -------
    fl : int
        The OR of the flags of every event at ``cur`` (within ``tol``).
    ie : int
        First event after ``cur``.
    nxt : float
        End of the window: the next event strictly inside the step, else ``t_b``.
    """
    nev = ev_t.shape[0]
    fl = 0
    while ie < nev and ev_t[ie] <= cur + tol:
        fl |= ev_f[ie]
        ie += 1
    nxt = t_b
    if ie < nev and ev_t[ie] < t_b - tol:
        nxt = ev_t[ie]
    return fl, ie, nxt


# ------------------------------------------------------------------------------------------
# run status
# ------------------------------------------------------------------------------------------


@njit(**JIT_OPTIONS)
def stop(status, fstat, code, t):
    """Stop the run: status code ``code`` (``STATUS_*``) at time ``t`` [s]."""
    status[ST_CODE] = code
    fstat[FAULT_TIME] = t


@njit(**JIT_OPTIONS)
def fault(status, fstat, code, what, t):
    """Stop the run with ``code`` (``STATUS_*``) on the quantity ``what`` (``QTY_*``) at time ``t``."""
    status[ST_WHAT] = what
    stop(status, fstat, code, t)


@njit(**JIT_OPTIONS)
def forces_nonfinite(Xd, fy1, fy2, status, fstat, t):
    """True (and the run stopped: non-finite force at ``t``) unless Ẋ and both axle forces are finite."""
    if math.isfinite(Xd[0]) and math.isfinite(Xd[1]) and math.isfinite(fy1) and math.isfinite(fy2):
        return False
    fault(status, fstat, STATUS_NONFINITE, QTY_FORCE, t)
    return True


@njit(**JIT_OPTIONS)
def vehicle_fault(Xn, bounds, status, fstat):
    """The status of a new vehicle state: ``STATUS_COMPLETED``, or the failure (``ST_WHAT``, ``FAULT_VALUE`` set).

    Non-finite β or r first, then |β| > ``bounds[BOUND_BETA]``, then |r| > ``bounds[BOUND_R]``.
    """
    if not (math.isfinite(Xn[0]) and math.isfinite(Xn[1])):
        status[ST_WHAT] = QTY_BETA if not math.isfinite(Xn[0]) else QTY_R
        return STATUS_NONFINITE
    if abs(Xn[0]) > bounds[BOUND_BETA]:
        status[ST_WHAT] = QTY_BETA
        fstat[FAULT_VALUE] = Xn[0]
        return STATUS_BOUND
    if abs(Xn[1]) > bounds[BOUND_R]:
        status[ST_WHAT] = QTY_R
        fstat[FAULT_VALUE] = Xn[1]
        return STATUS_BOUND
    return STATUS_COMPLETED


@njit(**JIT_OPTIONS)
def z_fault(zmax, i, bounds, status, fstat):
    """The status of axle ``i``'s new bristle deflections, max |z| = ``zmax`` (non-finite: not finite)."""
    if not math.isfinite(zmax):
        status[ST_WHAT] = QTY_Z1 + i
        return STATUS_NONFINITE
    if zmax > bounds[BOUND_Z]:
        status[ST_WHAT] = QTY_Z1 + i
        fstat[FAULT_VALUE] = zmax
        return STATUS_BOUND
    return STATUS_COMPLETED


# ------------------------------------------------------------------------------------------
# records
# ------------------------------------------------------------------------------------------


@njit(**JIT_OPTIONS)
def fill_record(rec, X, U, fy1, fy2, al, z1_front, z1_rear):
    """The record row ``rec[REC_*]`` from X, U, the axle forces, α and z(1) (all but ``REC_NORM``)."""
    rec[REC_BETA] = X[0]
    rec[REC_R] = X[1]
    rec[REC_DELTA1] = U[0]
    rec[REC_DELTA2] = U[1]
    rec[REC_FY1] = fy1
    rec[REC_FY2] = fy2
    rec[REC_ALPHA1] = al[0]
    rec[REC_ALPHA2] = al[1]
    rec[REC_Z1_FRONT] = z1_front
    rec[REC_Z1_REAR] = z1_rear


@njit(**JIT_OPTIONS)
def vehicle_norm2(X, ctrl):
    """|X − X*|², the vehicle part of the squared norm (X* = ``ctrl[CT_BETA_STAR]``, ``ctrl[CT_R_STAR]``)."""
    return (X[0] - ctrl[CT_BETA_STAR]) ** 2 + (X[1] - ctrl[CT_R_STAR]) ** 2


@njit(**JIT_OPTIONS)
def row_free(out_t, oinfo, t, last_rec):
    """True when the time series has room and ``t`` is after the last saved sample ``last_rec``."""
    return oinfo[OUT_COUNT] < out_t.shape[0] and t > last_rec


@njit(**JIT_OPTIONS)
def write_row(out_t, out_v, oinfo, t, rec, stopped):
    """Append the sample (t, rec) to the time series; ``stopped``: it is the last good point of a failed run."""
    r = oinfo[OUT_COUNT]
    out_t[r] = t
    for j in range(NREC):
        out_v[r, j] = rec[j]
    oinfo[OUT_COUNT] = r + 1
    if stopped:
        oinfo[OUT_STOPPED] = 1


@njit(**JIT_OPTIONS, inline="always")
def output_row(out_t, out_v, oinfo, t, rec, fl, final, last_rec):
    """Save the sample at ``t`` if an output event (or the final point) falls there; the new ``last_rec``."""
    if (fl & EV_OUTPUT or final) and row_free(out_t, oinfo, t, last_rec):
        write_row(out_t, out_v, oinfo, t, rec, False)
        return t
    return last_rec


@njit(**JIT_OPTIONS)
def zout_row(zt, zinfo, t):
    """The index of a new profile row at ``t`` (its time written, counted), or −1 when the buffer is full."""
    r = zinfo[ZOUT_COUNT]
    if r >= zt.shape[0]:
        return -1
    zt[r] = t
    zinfo[ZOUT_COUNT] = r + 1
    return r


# ------------------------------------------------------------------------------------------
# the vehicle part of classical RK4
# ------------------------------------------------------------------------------------------


@njit(**JIT_OPTIONS)
def rk4_stage(Xs, X, f, k):
    """Stage value Xs = X + f k (f = h/2 or h)."""
    for j in range(2):
        Xs[j] = X[j] + f * k[j]


@njit(**JIT_OPTIONS)
def rk4_update(Xn, X, h, k1, k2, k3, k4):
    """Xn = X + h/6 (k₁ + 2k₂ + 2k₃ + k₄) (``Xn`` may be ``X``)."""
    for j in range(2):
        Xn[j] = X[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
