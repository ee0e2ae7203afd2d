"""Exact frequency response: analytic limits, Chebyshev oracle, closed loop with delay, metrics, CLI."""

import dataclasses
import gc
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from singletrack.cli import main
from singletrack.errors import ConfigError
from singletrack.linearization import LinearizedSystem
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.response.frequency import frequency_response, read_netcdf
from singletrack.response.metrics import frequency_metrics
from singletrack.spectra import delay_margin, spectrum
from singletrack.spectra.chebyshev import cheb_grid
from singletrack.spectra.collocation import axle_rows, chebyshev_matrix, collocation_matrix
from singletrack.steady import equilibrium

from .cases import CASES, case_params

PAPER_GAIN = [[2.038, -0.458], [0.0, 0.0]]
ALL = ("beta", "r", "ay", "Fy1", "Fy2")


def chebyshev_response(lin: LinearizedSystem, omega, n: int, m: int | None = None, channel: int = 0):
    """Route 1: C (iωI − A)⁻¹ B of the Chebyshev collocation (``spectra.collocation``).

    The input column B is read off the builder itself: δ1 enters the slip angles as G2[:, 0]·δ1,
    exactly as a state whose column of K_x is G2[:, 0] would, so B is the change of the first
    column when G2[:, channel] is added to the first column of K_x (the builder is linear in K_x).
    """
    delayed = lin.delayed
    mm = ((m or n) if delayed else 0)
    A = chebyshev_matrix(lin, n, mm if delayed else None)
    g = cheb_grid(n)
    rows = [axle_rows(ax, g.nodes[1:], g.weights[1:]) for ax in lin.axles]
    Kx = lin.Kx.copy()
    Kx[:, 0] += lin.G2[:, channel]
    A_u = collocation_matrix(rows, lin.A1, lin.G1, Kx, lin.Kd, lin.delay if delayed else 0.0, n, mm)
    B = (A_u - A)[:, 0]
    eye = np.eye(A.shape[0])
    return np.array([np.linalg.solve(1j * w * eye - A, B)[:2] for w in omega]).T  # rows β, r


@pytest.fixture(scope="module")
def model():
    return SingleTrack(paper())


def _textbook_yaw_gain(model, C):
    v = model.params.vehicle
    l = v.l1 + v.l2
    K = v.m * (v.l2 * C[1] - v.l1 * C[0]) / (l * l * C[0] * C[1])
    return v.vx / (l * (1.0 + K * v.vx**2))


# ------------------------------------------------------------------------------------------
# analytic limits
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("vx", [20.0, 50.0])
@pytest.mark.parametrize("ay", [0.0, 4.0])
def test_zero_frequency_gain_is_the_textbook_yaw_gain(vx, ay):
    m = SingleTrack(paper().with_vx(vx))
    eq = equilibrium(m, lateral_acceleration=ay) if ay else None
    fr = frequency_response(m, eq, omega=[1e-7], outputs=ALL)
    C = fr.equilibrium.C
    want = _textbook_yaw_gain(m, C)
    assert fr.steady_reduced["r"][0].real == pytest.approx(want, rel=1e-12)
    assert fr.steady_full["r"][0].real == pytest.approx(want, rel=1e-9)     # H(0) = C̃(α*)
    assert abs(fr.reduced["r"][0, 0] - want) <= 1e-5 * abs(want)                # ω → 0 of the reduced
    assert abs(fr.full["r"][0, 0] - want) <= 1e-5 * abs(want)
    if ay:
        assert abs(fr.equilibrium.alpha[0]) > 1e-3                          # a real α* ≠ 0 case
        assert C[0] < m.axles[0].Fz * m.axles[0].sb0 * 0.999                # C̃ dropped below C̃(0)


def test_lateral_acceleration_equals_force_sum(model):
    fr = frequency_response(model, omega=np.geomspace(0.05, 300, 50), outputs=ALL)
    v = model.params.vehicle
    ay_f = -(fr.full["Fy1"] + fr.full["Fy2"]) / v.m
    assert np.allclose(fr.full["ay"], ay_f, rtol=1e-11, atol=0)


def test_full_tends_to_reduced_as_tau_z_vanishes():
    """L → εL with σ0 → σ0/ε keeps C̃ (and the reduced model) fixed while τ_z → 0: error O(τ_z)."""
    base = paper()
    w = np.geomspace(0.1, 200.0, 40)
    errs, taus = [], []
    for eps in (1.0, 0.1, 0.01):
        tires = [dataclasses.replace(t, L=t.L * eps, sigma0=t.sigma0 / eps) for t in (base.front, base.rear)]
        m = SingleTrack(dataclasses.replace(base, front=tires[0], rear=tires[1]))
        fr = frequency_response(m, omega=w, outputs=("r", "ay"))
        errs.append(max(float(np.max(np.abs(fr.full[o] - fr.reduced[o]) / np.abs(fr.reduced[o]))) for o in ("r", "ay")))
        taus.append(m.tau_z)
    assert errs[0] > 1e-3                          # the distributed tire matters at the paper's τ_z
    rates = np.diff(np.log(errs)) / np.diff(np.log(taus))
    assert np.all(rates > 0.9), (errs, rates)      # first order in τ_z
    assert errs[-1] < 0.02 * errs[0]


# ------------------------------------------------------------------------------------------
# Chebyshev oracle (route 1)
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", list(CASES))
def test_matches_chebyshev_transfer_function(case):
    m = SingleTrack(case_params(case))
    w = np.geomspace(0.05, 400.0, 25)
    fr = frequency_response(m, omega=w, outputs=("beta", "r"))
    c = chebyshev_response(fr.linearization, w, n=40)
    for k, o in enumerate(("beta", "r")):
        err = np.max(np.abs(c[k] - fr.full[o][0]) / np.abs(fr.full[o][0]))
        assert err < 1e-8, (case, o, err)


def test_matches_chebyshev_at_nonzero_slip_and_closed_loop_with_delay(model):
    w = np.geomspace(0.05, 300.0, 25)
    eq = equilibrium(model, lateral_acceleration=3.0)
    for kw in ({}, {"gain": PAPER_GAIN, "delay": 0.02}):
        fr = frequency_response(model, eq, omega=w, outputs=("beta", "r"), **kw)
        c = chebyshev_response(fr.linearization, w, n=40, m=32)
        err = np.max(np.abs(c[1] - fr.full["r"][0]) / np.abs(fr.full["r"][0]))
        assert err < 1e-8, (kw, err)


def test_all_wheel_steering_gives_the_rear_channel():
    p = paper()
    m = SingleTrack(dataclasses.replace(p, vehicle=dataclasses.replace(p.vehicle, chi=1)))
    w = np.geomspace(0.1, 100.0, 12)
    fr = frequency_response(m, omega=w, outputs=("beta", "r"))
    assert fr.inputs == ("delta1", "delta2")
    c = chebyshev_response(fr.linearization, w, n=32, channel=1)
    assert np.allclose(c[1], fr.response("r", "full", "delta2"), rtol=1e-8, atol=0)
    # the rear steering turns the car the other way at low frequency
    assert fr.steady_full["r"][1].real * fr.steady_full["r"][0].real < 0


# ------------------------------------------------------------------------------------------
# closed loop with the delay
# ------------------------------------------------------------------------------------------


def test_closed_loop_peak_sits_at_the_rightmost_pair(model):
    dm = delay_margin(model, gain=PAPER_GAIN).delay_margin
    w = np.linspace(0.5, 150.0, 60001)
    for d, tol in ((0.02, 0.10), (0.95 * dm, 2e-3)):
        fr = frequency_response(model, omega=w, gain=PAPER_GAIN, delay=d, outputs=("r",))
        assert fr.success and np.all(np.isfinite(fr.full["r"]))
        ev = spectrum(model, gain=PAPER_GAIN, delay=d, count=4).eigenvalues
        pair = next(e for e in ev if e.imag > 0)
        a = np.abs(fr.full["r"][0])
        w_peak = w[int(np.argmax(a))]
        assert 0 < np.argmax(a) < a.size - 1
        assert abs(w_peak / pair.imag - 1) < tol, (d, w_peak, pair)
    # near the margin the pair is lightly damped and the peak is high
    assert a.max() > 10 * abs(fr.steady_full["r"][0])


# ------------------------------------------------------------------------------------------
# metrics
# ------------------------------------------------------------------------------------------


def test_iso7401_metrics_are_consistent_with_the_response(model):
    fr = frequency_response(model, omega=[2 * math.pi], outputs=("r", "ay"))
    met = frequency_metrics(fr.linearization)
    r0 = met["yaw_rate_gain"]
    assert r0 == pytest.approx(_textbook_yaw_gain(model, fr.equilibrium.C), rel=1e-9)
    bw = met["bandwidth_r"]
    g_bw = abs(fr.evaluate([2 * math.pi * bw])["r"][0, 0])
    assert g_bw == pytest.approx(r0 / math.sqrt(2), rel=1e-8)
    lag = met["phase_lag_r_1hz"]
    ph = -math.degrees(np.angle(fr.full["r"][0, 0]))
    assert (lag - ph) % 360 == pytest.approx(0, abs=1e-8) or (lag - ph) % 360 == pytest.approx(360, abs=1e-8)
    assert met["yaw_rate_gain_handwheel"] == pytest.approx(r0 / model.params.vehicle.steering_ratio)


def test_resonance_of_an_understeer_car():
    """A stiffer rear axle (understeer) at speed has a yaw resonance: peak ratio > 1 at the maximum."""
    p = paper().with_vx(30.0)
    p = dataclasses.replace(p, rear=dataclasses.replace(p.rear, sigma0=2.5 * p.rear.sigma0))
    m = SingleTrack(p)
    fr = frequency_response(m, omega=[1.0], outputs=("r",))
    met = frequency_metrics(fr.linearization)
    fpk = met["resonance_frequency"]
    assert fpk is not None and met["peak_ratio"] > 1.0
    f = fpk * np.array([0.98, 1.0, 1.02])
    g = np.abs(fr.evaluate(2 * math.pi * f)["r"][0])
    assert g[1] >= g[0] and g[1] >= g[2]
    assert g[1] / met["yaw_rate_gain"] == pytest.approx(met["peak_ratio"], rel=1e-9)


# ------------------------------------------------------------------------------------------
# results, bad input, CLI
# ------------------------------------------------------------------------------------------


def test_xarray_and_netcdf_round_trip(model, tmp_path):
    w = np.geomspace(0.1, 10, 7)
    fr = frequency_response(model, omega=w)
    ds = fr.to_xarray()
    assert ds["r_full"].dtype.kind == "c" and ds["omega"].attrs["units"] == "rad/s"
    assert np.allclose(ds["f"].values, w / (2 * math.pi))
    back = read_netcdf(fr.to_netcdf(tmp_path / "frequency.nc"))
    assert np.array_equal(back["r_full"].values, ds["r_full"].values)


@pytest.mark.parametrize("omega", [[0.0], [-1.0, 2.0], [float("nan")], [], "fast"])
def test_bad_omega_is_a_config_error(model, omega):
    with pytest.raises(ConfigError, match="omega"):
        frequency_response(model, omega=omega)


def test_bad_output_and_gain(model):
    with pytest.raises(ConfigError, match="outputs"):
        frequency_response(model, omega=[1.0], outputs=("yaw",))
    with pytest.raises(ConfigError, match="gain"):
        frequency_response(model, omega=[1.0], gain=[[1.0, 2.0]])


def test_cli_frequency_json_and_files(tmp_path):
    r = CliRunner().invoke(main, ["frequency", "--preset", "paper", "--omega", "1", "6.283", "20", "--json",
                                  "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["omega"] == [1.0, 6.283, 20.0] and d["loop"] == "closed" and d["delay"] == 0.02
    assert len(d["outputs"]["r"]["full"]) == 3 and len(d["outputs"]["ay"]["reduced"][0]) == 2
    assert (tmp_path / "bode.png").is_file() and (tmp_path / "frequency.nc").is_file()
    assert set(d["metrics"]) == {"full", "reduced"}
    r2 = CliRunner().invoke(main, ["frequency", "--open-loop", "--json"])
    assert r2.exit_code == 0 and len(json.loads(r2.stdout)["omega"]) == 400
    assert gc.isenabled()   # the command paused the collector (cmd_frequency.collector_paused), not for good


@pytest.mark.parametrize("args", [["--omega", "0"], ["--omega", "1", "-2"], ["--gain", "1", "2", "3", "x"],
                                  ["--open-loop", "--delay", "0.1"]])
def test_cli_frequency_bad_input_exits_2(args):
    r = CliRunner().invoke(main, ["frequency", *args])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    assert gc.isenabled()


def test_collector_paused_gives_the_collector_back_as_it_was():
    from singletrack.cli.cmd_frequency import collector_paused

    assert gc.isenabled()
    with collector_paused():
        assert not gc.isenabled()
    assert gc.isenabled()
    gc.disable()
    try:
        with collector_paused():
            pass
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_observer_based_response_separation_steady_gain_and_poles():
    """With an observer of r the reduced response is the state feedback's (the error is not excited
    by the steering) and so is the steady gain of the full one (H(0) = C̃); the full response has its
    poles at the observer-based loop's eigenvalues (spectrum(..., observer=))."""
    from singletrack.control.observer import design_observer
    from singletrack.reduced import reduce
    from singletrack.response.frequency import evaluate_response

    model = SingleTrack(paper())
    ob = design_observer(model, reduce(model), ["r"], poles=[-20.0, -25.0])
    w = 2 * math.pi * np.geomspace(0.05, 20.0, 60)
    a = frequency_response(model, omega=w, gain=PAPER_GAIN, delay=0.02, observer=ob, outputs=ALL)
    b = frequency_response(model, omega=w, gain=PAPER_GAIN, delay=0.02, outputs=ALL)
    assert a.observer_outputs == ["r"] and a.to_dict()["observer_outputs"] == ["r"]
    for o in ALL:
        np.testing.assert_allclose(a.reduced[o], b.reduced[o], rtol=1e-9, atol=1e-12 * np.abs(b.reduced[o]).max())
        np.testing.assert_allclose(a.steady_full[o], b.steady_full[o], rtol=1e-9)
    assert np.max(np.abs(a.full["r"] / b.full["r"] - 1)) > 0.05
    sp = spectrum(model, gain=PAPER_GAIN, delay=0.02, observer=ob, count=4)
    for lam in sp.eigenvalues[:4]:
        near = evaluate_response(a.linearization, np.array([lam + 1e-7j]), observer=ob)["r"][0, 0]
        away = evaluate_response(a.linearization, np.array([lam + 1.0]), observer=ob)["r"][0, 0]
        assert abs(near) > 1e4 * abs(away)
        plain = [evaluate_response(a.linearization, np.array([x]))["r"][0, 0] for x in (lam + 1e-7j, lam + 1.0)]
        assert abs(plain[0]) < 10 * abs(plain[1])  # not a pole of the state feedback's loop
    with pytest.raises(ConfigError, match="controller gain"):
        frequency_response(model, omega=w, observer=ob)
