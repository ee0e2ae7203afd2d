"""Observers on the reduced model, checked on the full ODE-PDE (docs/observer.md).

Layers: analytic oracles (a_y by two formulas, the Riccati equation, pole placement), an
independent evaluation of the extended characteristic function (Schur form with the exact
plant transfer P(s)), cross-route agreement (collocation vs Newton on det M(s)), the limit
τ_z → 0 (separation principle), the delay margin checked by spectra below and above it, and
the bad-input errors.
"""

import json
import types
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

import singletrack as st
from singletrack.cli import main
from singletrack.config import load_config
from singletrack.control.observer import (
    check_detectability,
    design_observer,
    output_matrices,
)
from singletrack.control.resolve import resolve_observer
from singletrack.errors import ConfigError, DesignError
from singletrack.spectra.characteristic import axle_terms, characteristic_function, transfer_function
from singletrack.spectra.observed import observed_loop

KALMAN = dict(process_noise=[1e-4, 1e-2], measurement_noise=[1e-6, 1e-3])


def _scaled(p, k):
    """Patch lengths × k and micro-stiffness ÷ k: the same C̃ (reduced model), τ_z × k."""
    return replace(p, front=replace(p.front, L=p.front.L * k, sigma0=p.front.sigma0 / k),
                   rear=replace(p.rear, L=p.rear.L * k, sigma0=p.rear.sigma0 / k))


# ------------------------------------------------------------------------------------------
# outputs and designs
# ------------------------------------------------------------------------------------------


def test_lateral_acceleration_from_forces_equals_vx_beta_dot_plus_r(case50):
    m, red, _ = case50
    C, D = output_matrices(m, red, ["r", "ay"])
    vx = m.params.vehicle.vx
    # a_y = v_x (β' + r) on the reduced linear model: an independent formula for the same row
    np.testing.assert_allclose(C[1], vx * (red.A[0] + np.array([0.0, 1.0])), rtol=1e-12)
    np.testing.assert_allclose(D[1], vx * red.G[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(C[0], [0.0, 1.0])
    np.testing.assert_array_equal(D[0], [0.0, 0.0])
    assert D[1, 0] != 0.0  # a_y has a direct feedthrough from the front steering


def test_pole_placement_one_and_two_outputs(case50):
    m, red, _ = case50
    o1 = design_observer(m, red, ["r"], poles=[-20, -25])
    assert o1.method == "ackermann" and o1.L.shape == (2, 1)
    np.testing.assert_allclose(np.sort(o1.eigenvalues.real), [-25, -20], rtol=1e-10)
    # one output: the gain is unique; the characteristic polynomial fixes both entries
    a = red.A
    c = np.array([0.0, 1.0])
    l1, l2 = o1.L[:, 0]
    Ao = a - np.outer([l1, l2], c)
    assert np.trace(Ao) == pytest.approx(-45.0, rel=1e-12)
    assert np.linalg.det(Ao) == pytest.approx(500.0, rel=1e-10)
    o2 = design_observer(m, red, ["r", "ay"], poles=[-20, -25])
    assert o2.method == "place" and o2.L.shape == (2, 2)
    np.testing.assert_allclose(np.sort(o2.eigenvalues.real), [-25, -20], rtol=1e-9)


def test_kalman_gain_solves_the_filter_riccati_equation(case50):
    from scipy.linalg import solve_continuous_are

    m, red, _ = case50
    o = design_observer(m, red, ["r", "ay"], **KALMAN)
    Q, R = np.diag(KALMAN["process_noise"]), np.diag(KALMAN["measurement_noise"])
    P = solve_continuous_are(red.A.T, o.C.T, Q, R)  # the dual (filter) Riccati equation
    np.testing.assert_allclose(o.covariance, P, rtol=1e-8, atol=1e-14)
    np.testing.assert_allclose(o.L, P @ o.C.T @ np.linalg.inv(R), rtol=1e-8)
    assert o.method == "kalman" and np.all(o.eigenvalues.real < 0)


def test_pbh_witness_neutral_steer_yaw_rate_only():
    # make the vehicle neutral (C1 l1 = C2 l2): then Ã21 = 0 and the yaw rate does not see β
    p = st.paper()
    red0 = st.reduce(st.SingleTrack(p))
    p = replace(p, rear=replace(p.rear, sigma0=p.rear.sigma0 * red0.understeer_index))
    m = st.SingleTrack(p)
    red = st.reduce(m)
    assert abs(red.A[1, 0]) < 1e-9 * np.abs(red.A).max()
    det = check_detectability(red.A, output_matrices(m, red, ["r"])[0])
    assert not det.observable and det.detectable
    bad = [mo for mo in det.modes if not mo["observable"]]
    assert len(bad) == 1 and bad[0]["eigenvalue"][0] == pytest.approx(red.A[0, 0], rel=1e-9)
    np.testing.assert_allclose(np.abs(bad[0]["eigenvector_real"]), [1.0, 0.0], atol=1e-9)
    with pytest.raises(DesignError, match="not observable.*mode λ"):
        design_observer(m, red, ["r"], poles=[-20, -25])
    # Kalman needs detectability only: the unseen sideslip mode is stable
    assert design_observer(m, red, ["r"], process_noise=[1e-4, 1e-2], measurement_noise=[1e-6]).success
    # the lateral acceleration (and β) see both modes
    for outs in (["ay"], ["beta"], ["r", "ay"]):
        assert check_detectability(red.A, output_matrices(m, red, outs)[0]).observable


def test_undetectable_output_set_is_refused(case50):
    m, _, _ = case50
    fake = types.SimpleNamespace(A=np.array([[-1.0, 0.0], [0.5, 2.0]]), G=np.eye(2), C=np.array([7e4, 9e4]))
    det = check_detectability(fake.A, [[1.0, 0.0]])
    assert not det.detectable and "λ = 2" in det.witness()
    with pytest.raises(DesignError, match="not detectable"):
        design_observer(m, fake, ["beta"], process_noise=[1.0, 1.0], measurement_noise=[1.0])


@pytest.mark.parametrize("sets, path", [
    (['observer.outputs=["yaw"]', "observer.poles=[-20, -25]"], "observer.outputs[0]"),
    (['observer.outputs=["r"]', "observer.poles=[20, -25]"], "observer.poles[0]"),
    (['observer.outputs=["r"]', "observer.poles=[-25]"], "observer.poles"),
    (['observer.outputs=["r", "ay"]', "observer.process_noise=[-1, 1]", "observer.measurement_noise=[1, 1]"],
     "observer.process_noise[0]"),
    (['observer.outputs=["r", "ay"]', "observer.process_noise=[1, 1]", "observer.measurement_noise=[1, -1]"],
     "observer.measurement_noise[1]"),
])
def test_bad_observer_config_names_the_key(sets, path):
    with pytest.raises(ConfigError) as e:
        cfg = load_config(preset="paper", overrides=sets)
        m = st.SingleTrack(cfg.params)
        resolve_observer(cfg["observer"], m, np.array([[2.0, -0.5], [0.0, 0.0]]))
    assert e.value.path == path
    r = CliRunner().invoke(main, ["spectrum", "--preset", "paper", *sum((["--set", s] for s in sets), [])])
    assert r.exit_code == 2 and path in r.output and "Traceback" not in r.output


def test_observer_without_controller_is_refused(case50):
    m, red, _ = case50
    cfg = load_config(preset="paper", overrides=['observer.outputs=["r"]', "observer.poles=[-20, -25]"])
    with pytest.raises(ConfigError, match="together with a controller"):
        resolve_observer(cfg["observer"], m, None)
    ob = design_observer(m, red, ["r"], poles=[-20, -25])
    with pytest.raises(ConfigError, match="controller gain"):
        st.spectrum(m, observer=ob)
    # --open-loop ignores the observer like the gain
    assert resolve_observer(cfg["observer"], m, None, open_loop=True) is None


# ------------------------------------------------------------------------------------------
# the extended characteristic function and the two routes
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("outs, kw", [(["r"], dict(poles=[-20, -25])), (["r", "ay"], KALMAN)])
def test_extended_characteristic_function_equals_schur_form(case50, outs, kw):
    """det M(s) = D1 D2 Δ_ol(s) det(sI − A_o − B_o K − L P(s) K), P the exact plant u → y."""
    m, red, F = case50
    ob = design_observer(m, red, outs, **kw)
    lin = st.linearize(m, gain=F, delay=0.02)
    ol = observed_loop(lin, ob)
    s = np.array([3.0 + 20j, -5.0 + 300j, 40.0 - 7j])
    lin_ol = st.linearize(m)  # open loop
    Dol = characteristic_function(lin_ol, s)
    vm = m.params.vehicle
    want = []
    for k, sk in enumerate(s):
        H = np.diag([transfer_function(ax, sk) for ax in lin.axles])
        T = sk * np.eye(2) - lin.A1 - lin.G1 @ H @ lin.A2
        Px = np.linalg.solve(T, lin.G1 @ H @ lin.G2)  # δX = Px δU
        rows = []
        for o in outs:
            if o == "r":
                rows.append(Px[1])
            else:
                rows.append(-(np.ones(2) @ H @ (lin.A2 @ Px + lin.G2)) / vm.m)
        P = np.array(rows)
        K = F * np.exp(-sk * 0.02)
        Ao, Bo = ob.A - ob.L @ ob.C, ob.B - ob.L @ ob.D
        dets = np.linalg.det(sk * np.eye(2) - Ao - Bo @ K - ob.L @ P @ K)
        D1, D2 = (axle_terms(ax, np.array([sk]))[0][0] for ax in lin.axles)
        want.append(D1 * D2 * Dol[k] * dets)
    np.testing.assert_allclose(ol.chi(s), np.array(want), rtol=1e-9)


@pytest.mark.parametrize("delay", [0.0, 0.02])
@pytest.mark.parametrize("outs, kw", [(["r"], dict(poles=[-20, -25])), (["r", "ay"], KALMAN)])
def test_two_routes_agree_to_nine_digits(case50, outs, kw, delay):
    m, red, F = case50
    ob = design_observer(m, red, outs, **kw)
    sp = st.spectrum(m, gain=F, delay=delay, observer=ob, count=5)
    assert sp.stable and sp.certified and sp.method == "chebyshev+newton"
    assert np.all(sp.polished[:4])
    # route 1 at an independent, finer resolution against the Newton roots of det M(s)
    ol = observed_loop(st.linearize(m, gain=F, delay=delay), ob)
    fine = ol.discrete_eigenvalues(40, 30)
    for lam in sp.eigenvalues[:4]:
        rel = np.min(np.abs(fine - lam)) / abs(lam)
        assert rel < 1e-9, (lam, rel)
    assert "separation_prediction" in sp.to_dict() and sp.to_dict()["observer"]["method"] == ob.method


def test_full_spectrum_approaches_separation_prediction_as_tau_z_to_zero():
    errs = []
    for k in (1.0, 0.1, 0.01):
        m = st.SingleTrack(_scaled(st.paper(), k))
        red = st.reduce(m)
        F = st.design(red, (-10, -15)).F
        ob = design_observer(m, red, ["r", "ay"], **KALMAN)
        sp = st.spectrum(m, gain=F, observer=ob, count=6)
        pred = sp.reduced_eigenvalues
        assert pred.size == 4
        errs.append(max(np.min(np.abs(sp.eigenvalues - p)) / abs(p) for p in pred))
    assert errs[0] > 5 * errs[1] > 25 * errs[2]  # first order in τ_z
    assert errs[2] < 1e-3


def test_separation_prediction_fails_at_1_m_s():
    m = st.SingleTrack(st.paper().with_vx(1.0))
    red = st.reduce(m)
    F = st.design(red, (-5, -7.5)).F
    ob = design_observer(m, red, ["r"], poles=[-20, -25])
    sp = st.spectrum(m, gain=F, observer=ob, count=4, throw=False)
    assert np.all(sp.reduced_eigenvalues.real < 0)  # the reduced model predicts a stable loop
    assert sp.verdict == "unstable" and sp.certified
    # the state feedback itself is stable on the full model at 1 m/s: the observer breaks it
    assert st.spectrum(m, gain=F, count=2).stable


def test_delay_margin_of_observer_loop_verified_by_spectra(case50):
    m, red, _ = case50
    F = np.array([[2.038, -0.458], [0.0, 0.0]])
    ob = design_observer(m, red, ["r"], poles=[-20, -25])
    dm = st.delay_margin(m, gain=F, observer=ob)
    assert dm.verified and dm.status == 0
    assert dm.max_real_below < 0 < dm.max_real_above
    sf = st.delay_margin(m, gain=F, verify=False)
    assert dm.delay_margin < sf.delay_margin  # the observer costs delay margin on the full model
    # on the reduced model the estimation error does not see the delay: same reduced margin
    assert dm.reduced_delay_margin == pytest.approx(sf.reduced_delay_margin, rel=1e-12)


def test_cli_spectrum_with_observer_json():
    r = CliRunner().invoke(main, ["spectrum", "--preset", "paper", "--json", "--count", "4",
                                  "--set", 'observer.outputs=["r"]', "--set", "observer.poles=[-20, -25]"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["observer"]["method"] == "ackermann" and len(d["separation_prediction"]) == 4
    assert d["stable"] and len(d["reduced_eigenvalues"]) == 4
    r2 = CliRunner().invoke(main, ["spectrum", "--preset", "paper", "--json", "--count", "4", "--no-observer",
                                   "--set", 'observer.outputs=["r"]', "--set", "observer.poles=[-20, -25]"])
    assert "observer" not in json.loads(r2.output)


def test_observer_chart_cells_have_status_and_match_spectrum():
    from singletrack.charts.observer import observer_chart

    ds = observer_chart(st.paper(), [3.0, 50.0], [20.0]).to_xarray()
    assert ds["max_real"].shape == (1, 2) and np.all(ds["status"].values >= 0)
    mr = ds["max_real"].values[0]
    assert mr[0] > 0 > mr[1]  # a yaw-rate observer destabilizes the loop at 3 m/s, not at 50 m/s
    assert np.all(ds["separation_max_real"].values < 0)
    # the cell is the spectrum of the same loop
    m = st.SingleTrack(st.paper())
    red = st.reduce(m)
    ob = design_observer(m, red, ["r"], poles=[-20.0, -25.0])
    sp = st.spectrum(m, gain=st.design(red, (-10, -15)).F, observer=ob, count=2)
    assert mr[1] == pytest.approx(sp.max_real, rel=1e-12)
    with pytest.raises(ConfigError):
        observer_chart(st.paper(), [50.0], [-1.0])


def test_cli_observer_command():
    r = CliRunner().invoke(main, ["observer", "--json", "--set", 'observer.outputs=["r", "ay"]',
                                  "--set", "observer.process_noise=[1e-4, 1e-2]",
                                  "--set", "observer.measurement_noise=[1e-6, 1e-3]"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["method"] == "kalman" and np.array(d["L"]).shape == (2, 2) and d["detectability"]["detectable"]
    r = CliRunner().invoke(main, ["observer"])
    assert r.exit_code == 2 and "observer.outputs" in r.output
