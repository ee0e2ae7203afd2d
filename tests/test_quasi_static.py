"""The quasi-static scheme (reduced nonlinear model as a simulation scheme).

Oracles: an independent integration of the reduced ODE ``eq:X_deltaRed0`` by scipy's DOP853 on
the exact steady force (:func:`singletrack.reduced.reduced_rhs`, no table, no shared kernel),
with the delayed feedback by the method of steps; the measured order of the scheme; and the
full ODE-PDE approaching it as τ_z → 0.
"""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.reduced import reduced_rhs
from singletrack.schemes import SCHEMES
from singletrack.schemes.quasi_static import QuasiStatic
from singletrack.simulation import simulate
from singletrack.steady import steady_force
from singletrack.tabulated import TABLE_RTOL, force_many, force_table

X_IN = (0.006, -0.02)   # inside the open-loop basin at 50 m/s (the saddles are at |β| ≈ 0.039 rad)
GAIN = np.array([[2.038, -0.458], [0.0, 0.0]])


def _ref(model, x0, t, law=lambda t, X: np.zeros(2)):
    sol = solve_ivp(lambda t, X: reduced_rhs(model, X, law(t, X)), (0, t[-1]), x0, method="DOP853",
                    rtol=1e-12, atol=1e-14, t_eval=t)
    return sol.y.T


def test_registered_and_declares_order_4():
    assert SCHEMES["quasi-static"] is QuasiStatic and QuasiStatic.order == 4


def test_force_table_error_is_measured_and_small(paper_model):
    built = force_table(paper_model)
    assert built.error <= TABLE_RTOL
    al = np.linspace(-1.5, 1.5, 97) + 1e-3 * np.pi   # off the nodes
    for i, ax in enumerate(paper_model.axles):
        exact = steady_force(ax, al)
        assert np.max(np.abs(force_many(paper_model, i, al) - exact)) <= 1e-9 * np.max(np.abs(exact))
    # beyond the table: the exact force
    assert force_many(paper_model, 0, np.array([5.0]))[0] == pytest.approx(steady_force(paper_model.axles[0], 5.0),
                                                                          rel=1e-14)


def test_open_loop_agrees_with_independent_integration(paper_model):
    res = simulate(paper_model, t_end=1.0, scheme="quasi-static", x0=X_IN, output_dt=0.01, rtol=1e-7)
    assert res.success, res.message
    ref = _ref(paper_model, X_IN, res.t)
    assert np.max(np.abs(res.X - ref)) / np.max(np.abs(ref)) < 1e-6
    # forces are F̂(α(t)) and the norm is |X - X*| (no bristle deviation)
    F1 = steady_force(paper_model.axles[0], res.alpha[:, 0])
    assert np.max(np.abs(res.Fy[:, 0] - F1)) <= 1e-8 * np.max(np.abs(F1))
    assert np.allclose(res.norm, np.hypot(res.X[:, 0], res.X[:, 1]), rtol=1e-12)


def test_measured_order_is_4(paper_model):
    """Steps well above the floor of ~3e-12 that the force table's 1e-11 error sets."""
    errs, hs = [], (0.04, 0.02, 0.01)
    for h in hs:
        res = simulate(paper_model, t_end=1.0, scheme="quasi-static", x0=X_IN, output_dt=0.1, dt=h)
        ref = _ref(paper_model, X_IN, res.t)
        errs.append(np.max(np.abs(res.X - ref)))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 3.6 <= slope <= 4.6, (errs, slope)


def test_closed_loop_with_saturation_agrees(paper_model):
    sat = 0.01
    x0 = (0.03, -0.25)
    res = simulate(paper_model, t_end=1.0, scheme="quasi-static", x0=x0, gain=GAIN, delay=0.0, saturation=sat,
                   output_dt=0.01, rtol=1e-8)
    ref = _ref(paper_model, x0, res.t, lambda t, X: np.clip(GAIN @ X, -sat, sat))
    assert np.max(np.abs(res.X - ref)) / np.max(np.abs(ref)) < 1e-5
    assert np.max(np.abs(res.U)) == pytest.approx(sat)


def test_delayed_feedback_agrees_with_method_of_steps(paper_model):
    """U = F X(t − δ_U), zero before δ_U (the shared delay machinery), against DOP853 segment by segment."""
    d, x0, T = 0.02, (0.03, -0.25), 0.4
    res = simulate(paper_model, t_end=T, scheme="quasi-static", x0=x0, gain=GAIN, delay=d, output_dt=0.01,
                   rtol=1e-8)
    assert res.success, res.message
    segs = []
    X = np.array(x0, float)
    for k in range(int(round(T / d))):
        prev = segs[-1] if segs else None

        def law(t, X_, prev=prev):
            return np.zeros(2) if prev is None else GAIN @ prev.sol(t - d)

        sol = solve_ivp(lambda t, X_: reduced_rhs(paper_model, X_, law(t, X_)), (k * d, (k + 1) * d), X,
                        method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True)
        segs.append(sol)
        X = sol.y[:, -1]
    ref = np.array([segs[min(int(t / d + 1e-9), len(segs) - 1)].sol(t) for t in res.t])
    assert np.max(np.abs(res.X - ref)) / np.max(np.abs(ref)) < 1e-5


def test_initial_z_is_ignored_and_said(paper_model):
    a = simulate(paper_model, t_end=0.2, scheme="quasi-static", x0=X_IN, z0=[0.027, 0.033])
    b = simulate(paper_model, t_end=0.2, scheme="quasi-static", x0=X_IN, z0="steady")
    assert a.success and np.array_equal(a.X, b.X)
    assert "initial.z" in a.message and "ignored" in a.message


def _scaled_L(p, k):
    """Contact patches k times shorter at equal σ̄0 = σ0 L: the same reduced model, τ_z / k."""
    f = lambda t: dataclasses.replace(t, L=t.L / k, sigma0=t.sigma0 * k)  # noqa: E731
    return dataclasses.replace(p, front=f(p.front), rear=f(p.rear))


def test_full_model_approaches_quasi_static_as_tau_z_shrinks():
    """Error of the quasi-static trajectory against the ODE-PDE is O(τ_z) (steady initial profile)."""
    errs, taus = [], []
    for k in (1.0, 2.0, 4.0):
        m = SingleTrack(_scaled_L(paper(), k))
        full = simulate(m, t_end=1.0, x0=X_IN, z0="steady", output_dt=0.01, rtol=1e-8)
        qs = simulate(m, t_end=1.0, scheme="quasi-static", x0=X_IN, output_dt=0.01, rtol=1e-8)
        errs.append(np.max(np.abs(full.X - qs.X)) / np.max(np.abs(full.X)))
        taus.append(m.tau_z)
    slope = np.polyfit(np.log(taus), np.log(errs), 1)[0]
    assert errs[0] > errs[1] > errs[2]
    assert 0.8 <= slope <= 1.3, (taus, errs, slope)
