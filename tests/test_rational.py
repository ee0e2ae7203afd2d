"""Certified rational models (``docs/rational.md``): the enclosures, the bound, the model, the command."""

from __future__ import annotations

import dataclasses
import functools
import json

import numpy as np
import pytest
from click.testing import CliRunner

import singletrack as st
from singletrack.cli import main
from singletrack.errors import ConfigError
from singletrack.linearization import linearize
from singletrack.rational import RationalModel, rational_model
from singletrack.rational.bound import (
    axle_enclosures,
    exact_curvature,
    interval_bound,
    rational_curvature,
    vehicle_enclosures,
)
from singletrack.rational.build import direct_terms
from singletrack.rational.pade import pade_comparison
from singletrack.response.frequency import evaluate_response
from singletrack.spectra.characteristic import axle_terms

from .cases import case_params

GAIN = [[2.038, -0.458], [0.0, 0.0]]
OUTS = ("beta", "r", "ay", "Fy1", "Fy2")


@functools.cache
def _model(vx=50.0):
    return st.SingleTrack(st.paper().with_vx(vx))


@functools.cache
def _lin(kind):
    if kind == "paper50":
        return linearize(_model(), None)
    if kind == "alpha20":
        m = _model(20.0)
        return linearize(m, st.equilibrium(m, lateral_acceleration=4.0))
    if kind == "lugre":  # parabolic pressure (quadrature), F_α ≠ 0, rigid carcass
        m = st.SingleTrack(case_params("rigid-lugre", vx=15.0))
        return linearize(m, st.equilibrium(m, lateral_acceleration=2.0))
    if kind == "delay":
        return linearize(_model(), None, gain=np.asarray(GAIN), delay=0.02)
    raise KeyError(kind)


@functools.cache
def _paper50():
    return rational_model(_model(), omega_max=300.0, tol=1e-4)


# ------------------------------------------------------------------------------------------
# the enclosures and curvature bounds hold
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["paper50", "alpha20", "lugre", "delay"])
def test_enclosures_hold_at_random_points_of_their_disks(kind):
    lin = _lin(kind)
    rng = np.random.default_rng(7)
    nc, npt = (20, 8) if kind == "lugre" else (60, 16)      # parabolic pressure: quadrature, slower
    w0 = rng.uniform(0.0, 300.0, nc)
    R = min([ax.c for ax in lin.axles] + ([1.0 / lin.delay] if lin.delayed else []))
    rho = rng.uniform(0.01, 0.05, nc) * R
    enc = vehicle_enclosures(lin, 1j * w0, rho, OUTS, (0,))
    s = 1j * w0[:, None] + rho[:, None] * rng.uniform(0.5, 1.0, (nc, npt)) * np.exp(2j * np.pi * rng.random((nc, npt)))
    y = evaluate_response(lin, s.ravel())
    for o in OUTS:
        d = enc[(o, 0)]
        fin = np.isfinite(d.r)                              # inf: a pole of the loop may lie in the disk
        assert np.mean(fin) > 0.8
        dev = np.abs(y[o][0].reshape(s.shape) - d.c[:, None])[fin]
        assert np.all(dev <= d.r[fin, None]), o
        assert np.median(dev.max(axis=1) / d.r[fin]) > 0.01  # not vacuous: within 100× of the spread
    for ax in lin.axles:
        De, He = axle_enclosures(ax, 1j * w0, rho)
        D, _, H = axle_terms(ax, s.ravel())
        assert np.all(np.abs(D.reshape(s.shape) - De.c[:, None]) <= De.r[:, None])
        assert np.all(np.abs(H.reshape(s.shape) - He.c[:, None]) <= He.r[:, None])


@pytest.mark.parametrize("kind", ["alpha20", "lugre"])
def test_curvature_bound_exceeds_the_second_derivative(kind):
    lin = _lin(kind)
    c = min(ax.c for ax in lin.axles)
    w0 = np.array([3.0, 40.0, 170.0])
    half = np.full(3, c / 64.0)
    M2 = exact_curvature(lin, w0, half, OUTS, (0,))
    for k, center in enumerate(w0):
        w = np.linspace(center - half[k], center + half[k], 41)
        h = w[1] - w[0]
        y = evaluate_response(lin, 1j * w)
        for o in OUTS:
            d2 = np.abs(np.diff(y[o][0], 2)) / h ** 2
            assert np.max(d2) <= M2[(o, 0)][k], (o, center)


def test_interval_bound_holds_between_samples_and_needs_its_curvature_term():
    w = np.linspace(0.0, 10.0, 41)
    g = np.sin(3.0 * w) * np.exp(1j * w)                   # |g''| ≤ (3 + 1)² = 16
    fine = np.linspace(0.0, 10.0, 20001)
    true = np.max(np.abs(np.sin(3.0 * fine)))
    assert interval_bound(g, w, np.full(40, 16.0)) >= true
    assert np.max(np.abs(g)) < true                           # the samples alone miss the peak
    p, r = np.array([-0.5 + 2j, -0.5 - 2j]), np.array([1.0 + 1j, 1.0 - 1j])
    ww = np.linspace(1.5, 2.5, 2001)
    h = r[0] / (1j * ww - p[0]) + r[1] / (1j * ww - p[1])
    d2 = np.max(np.abs(np.diff(h, 2))) / (ww[1] - ww[0]) ** 2
    assert d2 <= rational_curvature(p, r, [1.5], [2.5])[0]


# ------------------------------------------------------------------------------------------
# the model
# ------------------------------------------------------------------------------------------


def test_paper_car_at_50_ms_is_certified_and_the_bound_holds_on_1e4_frequencies():
    rm = _paper50()
    assert rm.success, rm.message
    assert rm.order <= 30 and rm.error_bound <= 1e-4
    w = np.linspace(0.0, 300.0, 10_000)
    y = evaluate_response(_lin("paper50"), 1j * w)
    h = rm.evaluate(w)
    for c, o in enumerate(rm.outputs):
        err = np.max(np.abs(y[o][0] - h[c, 0])) / rm.peaks[f"{o}/delta1"]
        assert err <= rm.channel_bounds[f"{o}/delta1"]
    assert rm.rhp_model == rm.rhp_exact == 0 and np.all(rm.poles.real < 0)
    assert rm.pole_distance.size >= 2 and np.max(rm.pole_distance) < 1e-4  # −0.335 and −4.43 1/s
    assert np.all(np.isreal(rm.A)) and rm.A.dtype == float


def test_the_bound_holds_densely_at_a_lightly_damped_resonance():
    m = _model(1.0)                                        # poles −1.32 ± 48.6i, −2.65 ± 54.1i
    rm = rational_model(m, omega_max=80.0, tol=1e-4)
    assert rm.success and rm.error_bound <= 1e-4
    w = np.linspace(44.0, 58.0, 40_001)
    y = evaluate_response(linearize(m, None), 1j * w)
    h = rm.evaluate(w)
    for c, o in enumerate(rm.outputs):
        assert np.max(np.abs(y[o][0] - h[c, 0])) / rm.peaks[f"{o}/delta1"] <= rm.channel_bounds[f"{o}/delta1"]
    assert np.max(rm.pole_distance[:4]) < 1e-2


def test_statespace_is_python_controls_and_matches_the_model():
    control = pytest.importorskip("control")
    rm = _paper50()
    sys = rm.statespace
    assert isinstance(sys, control.StateSpace) and sys.ninputs == 1 and sys.noutputs == 3
    w = np.array([0.5, 5.0, 50.0])
    resp = sys(1j * w)                                     # (outputs, inputs, ω)
    assert np.allclose(resp, rm.evaluate(w), rtol=1e-9, atol=0.0)


def test_direct_term_matches_the_exact_limit_and_beta_r_are_strictly_proper():
    p = st.paper().with_vx(15.0)
    tire = dict(carcass="rigid", sigma1=0.004, sigma2=0.002)   # F_α ≠ 0, uniform pressure
    p = dataclasses.replace(p, front=dataclasses.replace(p.front, **tire), rear=dataclasses.replace(p.rear, **tire))
    m = st.SingleTrack(p)
    lin = linearize(m, st.equilibrium(m, lateral_acceleration=2.0))
    D = direct_terms(lin, OUTS, (0,))
    assert D[0, 0] == 0.0 and D[1, 0] == 0.0
    assert abs(D[2, 0]) > 0 and abs(D[3, 0]) > 0              # F_α ≠ 0 feeds a_y and F_y1 through
    far = evaluate_response(lin, np.array([1e7j, 1e8j]))
    for k, o in enumerate(OUTS):
        e7, e8 = abs(far[o][0][0] - D[k, 0]), abs(far[o][0][1] - D[k, 0])
        assert e8 <= 0.2 * e7 + 1e-12 * max(1.0, abs(D[k, 0]))  # converges like 1/ω to D
    rm = rational_model(lin, outputs=("beta", "ay", "Fy1"), omega_max=50.0, tol=1e-3)
    assert rm.success, rm.message
    assert np.array_equal(rm.D[:, 0], D[[0, 2, 3], 0])


def test_alpha_nonzero_equilibrium_is_certified():
    m = _model(20.0)
    rm = rational_model(m, st.equilibrium(m, lateral_acceleration=4.0), omega_max=100.0, tol=1e-4)
    assert rm.success and rm.error_bound <= 1e-4
    assert rm.rhp_model == 0


def test_an_unstable_loop_keeps_the_exact_unstable_roots():
    rm = rational_model(_model(), gain=[[-1.0, 0.0], [0.0, 0.0]], omega_max=50.0, tol=1e-4)
    assert rm.success, rm.message
    sp = st.spectrum(_model(), gain=[[-1.0, 0.0], [0.0, 0.0]], count=2)
    assert rm.rhp_exact == 1 == rm.rhp_model
    top = rm.poles[0]
    assert top.real > 0 and abs(top - sp.eigenvalues[0]) < 1e-9 * abs(top)


def test_save_load_npz_and_mat(tmp_path):
    import scipy.io

    rm = _paper50()
    back = RationalModel.load(rm.save(tmp_path / "m"))
    assert np.array_equal(back.A, rm.A) and back.channel_bounds == rm.channel_bounds
    assert back.outputs == rm.outputs and back.order == rm.order and back.status == rm.status
    z = np.load(rm.save_npz(tmp_path / "model.npz"), allow_pickle=False)
    assert z["A"].dtype == float and list(z["outputs"]) == ["beta", "r", "ay"] and list(z["inputs"]) == ["delta1"]
    mat = scipy.io.loadmat(rm.save_mat(tmp_path / "model.mat"))
    assert np.allclose(mat["A"], rm.A) and np.allclose(mat["D"], rm.D)


@pytest.mark.parametrize("kw, path, words", [
    (dict(omega_max=0.0), "omega_max", "> 0"),
    (dict(omega_max=-3.0), "omega_max", "> 0"),
    (dict(omega_max=10.0, tol=0.0), "tol", "(0, 1)"),
    (dict(omega_max=10.0, tol=1.0), "tol", "(0, 1)"),
    (dict(omega_max=10.0, outputs=("beta", "yaw")), "outputs", "'Fy2'"),
    (dict(omega_max=10.0, inputs=("delta2",)), "inputs", "chi = 1"),
    (dict(omega_max=10.0, method="pade"), "method", "'vf'"),
])
def test_bad_arguments_name_the_argument(kw, path, words):
    with pytest.raises(ConfigError) as e:
        rational_model(_model(), **kw)
    assert e.value.path == path and words in str(e.value)


def test_max_order_too_small_names_the_order_needed():
    with pytest.raises(ConfigError) as e:
        rational_model(_model(), omega_max=60.0, tol=1e-4, max_order=2)
    assert e.value.path == "max_order" and "needs order" in str(e.value)
    needed = int(str(e.value).split("needs order ")[1].split()[0])
    assert needed > 2
    assert rational_model(_model(), omega_max=60.0, tol=1e-4, max_order=needed).order <= needed


def test_two_inputs_with_rear_steering():
    p = st.paper().with_vx(30.0)
    p = dataclasses.replace(p, vehicle=dataclasses.replace(p.vehicle, chi=1))
    rm = rational_model(p, inputs=("delta1", "delta2"), outputs=("r", "ay"), omega_max=60.0, tol=1e-4)
    assert rm.success, rm.message
    assert rm.B.shape == (rm.order, 2) and set(rm.channel_bounds) == {"r/delta1", "ay/delta1", "r/delta2",
                                                                      "ay/delta2"}
    lin = linearize(st.SingleTrack(p), None)
    y = evaluate_response(lin, 1j * np.array([7.0]))
    assert abs(rm.evaluate([7.0])[0, 1, 0] - y["r"][1][0]) <= 1e-4 * rm.peaks["r/delta2"]


@pytest.mark.parametrize("method", ["aaa", "balanced"])
def test_the_other_methods_are_certified_by_the_same_bound(method):
    rm = rational_model(_model(), omega_max=30.0, tol=1e-3, method=method)
    assert rm.success, rm.message
    assert rm.error_bound <= 1e-3 and rm.method == method


def test_pade_of_equal_order_is_worse_than_the_rational_closed_loop():
    r = pade_comparison(_model(), gain=GAIN, delay=0.02, omega_max=100.0, tol=1e-4, n_check=2000, sweep=(1,))
    assert r.success, r.message
    assert r.orders["pade"] == r.orders["rational"]
    assert max(r.errors["rational"].values()) <= 1e-4 < max(r.errors["pade"].values())


# ------------------------------------------------------------------------------------------
# the command
# ------------------------------------------------------------------------------------------


def _cli(*args):
    return CliRunner().invoke(main, ["rational", *args])


def test_cli_writes_the_model_files_and_json(tmp_path):
    out = tmp_path / "rat"
    r = _cli("--preset", "paper", "--open-loop", "--omega-max", "60", "--out", str(out), "--json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    for key in ("order", "error_bound", "omega_max", "inputs", "outputs", "files", "status", "message"):
        assert key in d
    assert d["error_bound"] <= 1e-4 and d["status"] == 0 and d["omega_max"] == 60.0
    assert set(d["files"]) == {"model.npz", "model.mat", "rational.png"}
    z = np.load(out / "model.npz", allow_pickle=False)
    assert z["A"].shape == (d["order"], d["order"]) and z["B"].shape == (d["order"], 1)
    assert (out / "rational.png").stat().st_size > 10_000


@pytest.mark.parametrize("args, option", [
    (["--omega-max", "0"], "--omega-max"),
    (["--omega-max", "-5"], "--omega-max"),
    (["--omega-max", "50", "--tol", "0"], "--tol"),
    (["--omega-max", "50", "--tol", "1.5"], "--tol"),
    (["--omega-max", "50", "--outputs", "beta,yaw"], "--outputs"),
])
def test_cli_bad_input_exits_2_naming_the_option(tmp_path, args, option):
    r = _cli("--preset", "paper", "--open-loop", *args, "--out", str(tmp_path / "x"))
    assert r.exit_code == 2, r.output
    assert option in r.output and "Traceback" not in r.output


def test_cli_max_order_too_small_says_the_order_needed(tmp_path):
    r = _cli("--preset", "paper", "--open-loop", "--omega-max", "60", "--max-order", "2",
             "--out", str(tmp_path / "x"))
    assert r.exit_code == 2
    assert "--max-order" in r.output and "needs order" in r.output
