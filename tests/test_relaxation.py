"""The relaxation scheme: the reduced vehicle with first-order lagged axle forces τ Ḟ + F = F̂(α).

Oracles: an independent DOP853 integration of the four-state ODE on the exact steady force (no
table, no shared kernel); the scheme's own finer runs (measured order); the linear relaxation
variant of :mod:`singletrack.spectra.variants` (matrix exponential of its A₀, and the rightmost
eigenvalue of ``spectrum(..., tire="relaxation")``); and the quasi-static scheme as τ → 0.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import singletrack as st
from singletrack.control.laws import Step
from singletrack.errors import ConfigError, SchemeError
from singletrack.linearization import linearize
from singletrack.schemes import SCHEMES, get_scheme
from singletrack.schemes import relaxation as rx
from singletrack.schemes.relaxation import RK4_REAL_STABILITY, Relaxation, relaxation_times
from singletrack.simulation import simulate
from singletrack.spectra.variants import relaxation_time, variant_matrix
from singletrack.steady import steady_force, steady_profile

X_IN = (0.006, -0.02)   # inside the open-loop basin at 50 m/s
BASE = np.array([0.03, -0.25])  # the paper's initial state
GAIN = np.array([[2.038, -0.458], [0.0, 0.0]])


def _steady(model, X, U=(0.0, 0.0)):
    al = model.alpha(np.asarray(X, float), np.asarray(U, float))
    return np.array([float(steady_force(ax, a)) for ax, a in zip(model.axles, al, strict=True)])


def test_registered_declares_order_4_and_uses_the_variants_tau(paper_model):
    assert SCHEMES["relaxation"] is Relaxation and Relaxation.order == 4
    lin = linearize(paper_model)
    np.testing.assert_array_equal(relaxation_times(paper_model), [relaxation_time(ax) for ax in lin.axles])
    res = simulate(paper_model, t_end=0.01, scheme="relaxation", x0=X_IN)
    assert res.success and res.scheme == "relaxation"
    np.testing.assert_array_equal(res.grid["tau"], relaxation_times(paper_model))
    assert res.grid["relaxation_length"] == pytest.approx(50.0 * relaxation_times(paper_model), rel=1e-14)


def test_agrees_with_independent_integration(paper_model):
    tau = relaxation_times(paper_model)
    res = simulate(paper_model, t_end=0.1, scheme="relaxation", x0=X_IN, output_dt=0.005, rtol=1e-7)
    assert res.success, res.message

    def rhs(t, Y):
        return np.concatenate([paper_model.vehicle_rhs(Y[:2], Y[2:]), (_steady(paper_model, Y[:2]) - Y[2:]) / tau])

    Y0 = np.concatenate([X_IN, _steady(paper_model, X_IN)])
    ref = solve_ivp(rhs, (0.0, 0.1), Y0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=res.t).y.T
    assert np.max(np.abs(res.X - ref[:, :2])) / np.max(np.abs(ref[:, :2])) < 1e-8
    assert np.max(np.abs(res.Fy - ref[:, 2:])) / np.max(np.abs(ref[:, 2:])) < 1e-8
    # the slip angles are the model's, the norm is |X − X*|
    np.testing.assert_allclose(res.alpha, paper_model.alpha(res.X, np.zeros(2)), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(res.norm, np.hypot(res.X[:, 0], res.X[:, 1]), rtol=1e-12)
    # z1 and the profiles: the steady profile of the current slip (the lumped tire has none)
    for i, ax in enumerate(paper_model.axles):
        z1 = [float(steady_profile(ax, a, 1.0)) for a in res.alpha[:, i]]
        np.testing.assert_allclose(res.z1[:, i], z1, rtol=1e-10)
        j = np.searchsorted(res.t, res.t_z[-1])
        np.testing.assert_allclose(res.z[-1, i], steady_profile(ax, res.alpha[j, i], res.xi), rtol=1e-10, atol=1e-16)
    assert np.all(res.z_delta == 0.0)


def test_tire_rig_step_relaxes_exponentially_with_tau(paper_model):
    """Frozen vehicle, steering step at t0: F_i(t) = F̂_i(α⁺) + (F̂_i(α⁻) − F̂_i(α⁺)) e^{−(t − t0)/τ_i} exactly.

    Also the order against this exact solution (steps well above the table's ~1e-11 floor).
    """
    tau = relaxation_times(paper_model)
    t0, d = 0.002, 0.01
    F_before, F_after = _steady(paper_model, X_IN), _steady(paper_model, X_IN, (d, 0.0))
    errs = []
    for h in (8e-5, 4e-5):
        res = simulate(paper_model, t_end=0.008, scheme="relaxation", x0=X_IN, frozen_vehicle=True,
                       inputs=Step(delta1=d, t0=t0), output_dt=4e-4, dt=h)
        assert res.success, res.message
        lag = np.exp(-np.clip(res.t - t0, 0.0, None)[:, None] / tau)
        exact = F_after + (F_before - F_after) * lag
        exact[res.t < t0] = F_before
        errs.append(np.max(np.abs(res.Fy - exact)) / np.max(np.abs(exact)))
        assert np.all(res.X == np.array(X_IN))
    assert abs(res.Fy[-1, 0] - F_before[0]) > 0.9 * abs(F_after[0] - F_before[0])  # the step is seen
    assert errs[1] < 1e-7 and 3.6 <= np.log2(errs[0] / errs[1]) <= 4.6, errs


def test_measured_order_is_4():
    """Self-convergence on the paper's delayed closed loop (the input jumps at δ_U = 0.02 s)."""
    kw = dict(t_end=0.3, scheme="relaxation", output_dt=0.01)
    ref = simulate(None, dt=1e-3 / 256, **kw)
    hs = (2.5e-4, 1.25e-4, 6.25e-5)
    errs = []
    for h in hs:
        r = simulate(None, dt=h, **kw)
        errs.append(max(np.max(np.abs(r.X - ref.X)) / np.max(np.abs(ref.X)),
                        np.max(np.abs(r.Fy - ref.Fy)) / np.max(np.abs(ref.Fy))))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 3.6 <= slope <= 4.6, (errs, slope)


def test_initial_forces_are_steady_and_initial_z_is_ignored(paper_model):
    a = simulate(paper_model, t_end=0.05, scheme="relaxation", x0=X_IN, z0=[0.027, 0.033])
    b = simulate(paper_model, t_end=0.05, scheme="relaxation", x0=X_IN, z0="steady")
    assert a.success and np.array_equal(a.X, b.X) and np.array_equal(a.Fy, b.Fy)
    assert "initial.z" in a.message and "ignored" in a.message
    np.testing.assert_allclose(a.Fy[0], _steady(paper_model, X_IN), rtol=1e-9)
    # with the delayed feedback off at t = 0 the initial slip is the open-loop one; with delay 0 it is F X0
    c = simulate(paper_model, t_end=0.01, scheme="relaxation", x0=X_IN, gain=GAIN, delay=0.0)
    np.testing.assert_allclose(c.Fy[0], _steady(paper_model, X_IN, GAIN @ np.array(X_IN)), rtol=1e-9)


def _linear_misfit(model, s, A0, C, lin):
    x0 = s * BASE
    r = simulate(model, t_end=1.0, scheme="relaxation", x0=x0, output_dt=0.02, dt=2e-5)
    y0 = np.concatenate([x0, C @ lin.Kx @ x0])
    Y = np.array([expm(A0 * t) @ y0 for t in r.t])
    return np.max(np.abs(r.X - Y[:, :2]), axis=0), np.max(np.abs(Y[:, :2]), axis=0)


def test_small_perturbation_follows_the_linear_relaxation_variant(paper_model):
    """Open loop at the zero equilibrium: x' = A₀x of variant_matrix to O(amplitude²).

    The paper's tires have ε = 0, so F̂ = C̃α(1 − κ|α|) + …: the misfit is quadratic in the
    amplitude (relative misfit linear), halving the amplitude quarters it.
    """
    lin = linearize(paper_model)
    A0, _ = variant_matrix(lin, "relaxation")
    C = np.diag([ax.C for ax in lin.axles])
    e1, n1 = _linear_misfit(paper_model, 0.1, A0, C, lin)
    e2, n2 = _linear_misfit(paper_model, 0.05, A0, C, lin)
    assert np.all(e1 / n1 < 0.1) and np.all(e2 / n2 < 0.05), (e1 / n1, e2 / n2)
    assert np.all((3.6 < e1 / e2) & (e1 / e2 < 4.4)), e1 / e2
    # the lag is seen: at a 1000 times smaller amplitude the steady variant's linear model (τ = 0)
    # misses by more than the relaxation variant's
    As, _ = variant_matrix(lin, "steady")
    x0 = 5e-5 * BASE
    r = simulate(paper_model, t_end=1.0, scheme="relaxation", x0=x0, output_dt=0.02, dt=2e-5)
    Xr = np.array([expm(A0 * t) @ np.concatenate([x0, C @ lin.Kx @ x0]) for t in r.t])[:, :2]
    Xs = np.array([expm(As * t) @ x0 for t in r.t])
    assert np.all(np.max(np.abs(r.X - Xs), axis=0) > 10 * np.max(np.abs(r.X - Xr), axis=0))


def test_closed_loop_decay_is_the_rightmost_eigenvalue_of_the_relaxation_spectrum(paper_model):
    """The paper's gain with δ_U = 0.02 s: log|X| decays at Re λ₁ of spectrum(tire="relaxation")."""
    sp = st.spectrum(paper_model, gain=GAIN, delay=0.02, tire="relaxation")
    lam = sp.eigenvalues[0]
    assert lam.imag == 0.0 and lam.real > sp.eigenvalues[1].real + 20.0  # one dominant real mode
    devs = []
    for s in (0.1, 0.05):
        r = simulate(paper_model, t_end=1.5, scheme="relaxation", x0=s * BASE, gain=GAIN, delay=0.02,
                     output_dt=0.01, dt=5e-5)
        k = r.t >= 0.5
        slope = np.polyfit(r.t[k], np.log(np.linalg.norm(r.X[k], axis=1)), 1)[0]
        devs.append(abs(slope - lam.real) / abs(lam.real))
    assert devs[0] < 1e-3 and devs[1] < 0.6 * devs[0], devs


def test_tends_to_quasi_static_linearly_in_tau(paper_model):
    """τ → τ/k: the difference to the quasi-static scheme (τ = 0) shrinks like τ."""
    tau = relaxation_times(paper_model)
    kw = dict(t_end=0.2, x0=X_IN, gain=GAIN, delay=0.02, output_dt=0.005)
    qs = simulate(paper_model, scheme="quasi-static", rtol=1e-8, **kw)
    ds = []
    for k in (1.0, 2.0, 4.0):
        r = simulate(paper_model, scheme=Relaxation(tau=tau / k), **kw)
        assert r.success, r.message
        ds.append(np.max(np.abs(r.X - qs.X)) / np.max(np.abs(qs.X)))
    slope = np.polyfit(np.log([1.0, 0.5, 0.25]), np.log(ds), 1)[0]
    assert ds[0] > ds[1] > ds[2] and 0.9 <= slope <= 1.1, (ds, slope)


def test_dt_above_the_rk4_limit_of_the_lag_is_refused_before_stepping(paper_model):
    lim = Relaxation().stability_dt(paper_model)
    assert lim == pytest.approx(RK4_REAL_STABILITY * relaxation_times(paper_model).min(), rel=1e-14)
    with pytest.raises(SchemeError) as e:
        simulate(paper_model, t_end=0.1, scheme="relaxation", dt=1.01 * lim)
    msg = str(e.value)
    assert "simulation.dt" in msg and f"{lim:.4g}" in msg and "stability limit" in msg
    assert simulate(paper_model, t_end=0.01, scheme="relaxation", dt=0.99 * lim).success


@pytest.mark.parametrize("bad", [(1e-3,), (1e-3, 0.0), (1e-3, -1e-3), (np.nan, 1e-3), "fast", (1e-3, np.inf)])
def test_bad_tau_is_a_config_error(bad):
    with pytest.raises(ConfigError) as e:
        Relaxation(tau=bad)
    assert "`tau`" in str(e.value) and "> 0" in str(e.value)


def test_unknown_scheme_lists_relaxation_and_the_config_key_works(tmp_path):
    with pytest.raises(SchemeError) as e:
        get_scheme("relaxed")
    assert "'relaxation'" in str(e.value)
    cfg = tmp_path / "rx.toml"
    cfg.write_text('preset = "paper"\n[simulation]\nscheme = "relaxation"\nt_end = 0.05\n', encoding="utf-8")
    res = st.simulate(cfg)
    ref = st.simulate(None, t_end=0.05, scheme="relaxation")
    assert res.success and res.scheme == "relaxation" and np.array_equal(res.Fy, ref.Fy)


def test_without_the_tau_formula_the_error_says_how_to_get_it(paper_model, monkeypatch):
    monkeypatch.setattr(rx, "_TIME_SOURCE", [])
    with pytest.raises(SchemeError, match=r"Relaxation\(tau="):
        simulate(paper_model, t_end=0.01, scheme="relaxation")
    # an explicit τ needs no formula
    assert simulate(paper_model, t_end=0.01, scheme=Relaxation(tau=(1e-3, 1e-3))).success


def test_closer_to_the_full_model_than_quasi_static():
    """The paper's closed loop: the lag brings the forces near the distributed tire's (docs/schemes.md)."""
    kw = dict(t_end=0.5, output_dt=0.005, rtol=1e-7)
    full = simulate(None, **kw)
    err = {}
    for name in ("relaxation", "quasi-static"):
        r = simulate(None, scheme=name, **kw)
        err[name] = (np.max(np.abs(r.X - full.X)) / np.max(np.abs(full.X)),
                     np.max(np.abs(r.Fy - full.Fy)) / np.max(np.abs(full.Fy)))
    assert err["relaxation"][0] < err["quasi-static"][0], err
    assert err["relaxation"][1] < err["quasi-static"][1] / 5, err
