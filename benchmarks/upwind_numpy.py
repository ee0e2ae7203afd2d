"""The paper's scheme in plain numpy: the benchmark baseline of ``python -m benchmarks simulation``.

A direct port of the paper's numerics (section ``sect:numerical``): first-order upwind finite
differences on ξ_j = j/N, trapezoid quadrature of ∫p̄ z and ∫p̄' z, the vehicle ODE ``eq:rigid``
and the bristle PDEs ``Eq:PDEz``/``Eq:PDEzFlex`` advanced together by the classical RK4 (MATLAB
``ode4``) with a fixed Δt, a Python loop over the steps and numpy for each stage. It uses the
Python physics of :mod:`singletrack.model`, not the compiled mirror, so it is also an
independent check of the compiled ``upwind`` scheme (:mod:`singletrack.schemes.upwind`;
``tests/test_simulate.py::test_numpy_port_of_upwind_matches_compiled``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["upwind_numpy"]


def upwind_numpy(model, *, x0, z0, gain, delay, t_end, dt=1e-6, nxi=50, output_dt=1e-3):
    """Plain-numpy port of the paper's scheme (benchmark baseline; Python loop, numpy stages).

    Constant zero input plus delayed state feedback with zero initial output, uniform z0 per
    axle, X* = 0; returns (t, X) at multiples of ``output_dt``. Uses the Python physics of
    :mod:`singletrack.model`.
    """
    F = np.asarray(gain, dtype=float)
    N = nxi
    dxi = 1.0 / N
    xg = np.linspace(0.0, 1.0, N + 1)
    tw = np.full(N + 1, dxi)
    tw[0] = tw[-1] = 0.5 * dxi
    axes = model.axles
    wps = [tw * ax.pressure.p(xg) for ax in axes]
    wds = [tw * ax.pressure.dp(xg) for ax in axes]
    Z = np.zeros((2, N + 1))
    Z[0, 1:] = z0[0]
    Z[1, 1:] = z0[1]
    X = np.asarray(x0, dtype=float).copy()
    nsteps = int(round(t_end / dt))
    every = int(round(output_dt / dt))
    hist_t, hist_X, hist_d = [], [], []

    def delayed(t):
        td = t - delay
        if td < -1e-12:
            return None
        k = min(int(td / dt), len(hist_t) - 2)
        if k < 0:
            return hist_X[0]
        s = (td - hist_t[k]) / dt
        h00 = (1 + 2 * s) * (1 - s) ** 2
        h10 = s * (1 - s) ** 2
        h01 = s * s * (3 - 2 * s)
        h11 = s * s * (s - 1)
        return h00 * hist_X[k] + h10 * dt * hist_d[k] + h01 * hist_X[k + 1] + h11 * dt * hist_d[k + 1]

    def rhs(t, X, Z):
        Xd = delayed(t)
        U = np.zeros(2) if Xd is None else F @ Xd
        al = model.alpha(X, U)
        Fy = np.empty(2)
        K = np.empty_like(Z)
        for i, ax in enumerate(axes):
            Pz = float(wps[i] @ Z[i])
            Pd = float(wds[i] @ Z[i])
            z1 = Z[i, -1]
            gam = ax.source(al[i], Pz, z1, Pd)
            a = ax.a(al[i])
            Fy[i] = ax.force(al[i], Pz, z1, Pd)
            K[i, 0] = 0.0
            K[i, 1:] = -ax.c * np.diff(Z[i]) / dxi + ax.c * (gam - a * Z[i, 1:])
        return model.vehicle_rhs(X, Fy), K

    ts, Xs = [0.0], [X.copy()]
    for n in range(nsteps):
        t = n * dt
        k1, K1 = rhs(t, X, Z)
        hist_t.append(t)
        hist_X.append(X.copy())
        hist_d.append(k1)
        k2, K2 = rhs(t + dt / 2, X + dt / 2 * k1, Z + dt / 2 * K1)
        k3, K3 = rhs(t + dt / 2, X + dt / 2 * k2, Z + dt / 2 * K2)
        k4, K4 = rhs(t + dt, X + dt * k3, Z + dt * K3)
        X = X + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        Z = Z + dt / 6 * (K1 + 2 * K2 + 2 * K3 + K4)
        if (n + 1) % every == 0:
            ts.append((n + 1) * dt)
            Xs.append(X.copy())
    return np.array(ts), np.array(Xs)
