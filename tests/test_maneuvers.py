"""Maneuver profiles, heading and path, and the handling tests against independent routes."""

import json
import math
import re

import numpy as np
import pytest
from click.testing import CliRunner

import singletrack as st
from singletrack import layout
from singletrack.cli import main
from singletrack.config import load_config
from singletrack.control import laws as L
from singletrack.errors import ConfigError
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.reduced import reduced_rhs
from singletrack.response import maneuvers as mv
from singletrack.response.frequency import frequency_response
from singletrack.response.metrics import G, crossing_time, sine_with_dwell_metrics, steady_circle_metrics
from singletrack.results import integrate_path
from singletrack.simulation import simulate
from singletrack.steady import equilibrium

PROFILES = [L.RampStep(0.01, 0.0, 0.1, 0.2), L.SinePeriod(0.01, 0.0, 0.8, 0.2),
            L.SineWithDwell(0.01, 0.0, 0.7, 0.5, 0.1),
            L.SweptSine(0.005, 0.0, 0.2, 2.0, 2.0, 0.2), L.RandomSteer(0.004, 0.0, 0.5, 3.0, 3.0, 1.0, 7, 0.2),
            L.TriangularPulse(0.01, 0.0, 0.4, 0.2), L.SlowlyIncreasing(0.05, 0.0, 0.02, 0.2)]


@pytest.fixture(scope="module")
def model20():
    return SingleTrack(paper().with_vx(20.0))


# ------------------------------------------------------------------------------------------
# profiles
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("prof", PROFILES, ids=lambda p: p.kind)
def test_compiled_profile_equals_python_profile(model20, prof):
    r = simulate(model20, t_end=2.5, x0=(0, 0), z0=[0, 0], inputs=prof, output_dt=1e-3)
    assert r.success
    ref = np.array([prof.value(t) for t in r.t])
    assert np.max(np.abs(r.U - ref)) <= 1e-15
    assert np.max(np.abs(r.U[:, 0])) > 0.5 * prof.amplitude


def test_sine_with_dwell_shape():
    p = L.SineWithDwell(0.1, 0.0, 0.7, 0.5, 0.3)
    T = 1 / 0.7
    assert p.value(0.3)[0] == 0.0 and p.value(0.3 + 0.25 * T)[0] == pytest.approx(0.1)
    for s in (0.75 * T, 0.75 * T + 0.2, 0.75 * T + 0.5):
        assert p.value(0.3 + s)[0] == pytest.approx(-0.1, abs=1e-14)
    assert p.t_cos == pytest.approx(0.3 + T + 0.5) and p.value(p.t_cos + 1e-9)[0] == 0.0
    assert p.value(p.t_cos - 1e-6)[0] == pytest.approx(0.0, abs=1e-6)
    assert p.t_reversal == pytest.approx(0.3 + 0.5 * T) and abs(p.value(p.t_reversal)[0]) < 1e-14


def test_random_steer_is_repeatable_band_limited_and_periodic():
    a = L.RandomSteer(0.01, 0.0, 0.3, 2.0, 40.0, 10.0, 5)
    b = L.RandomSteer(0.01, 0.0, 0.3, 2.0, 40.0, 10.0, 5)
    c = L.RandomSteer(0.01, 0.0, 0.3, 2.0, 40.0, 10.0, 6)
    _, _, ua = a.kernel_spec()
    assert np.array_equal(ua, b.kernel_spec()[2]) and not np.array_equal(ua, c.kernel_spec()[2])
    dt = a.sample_dt
    n = int(round(10.0 / dt))
    x = a._table.delta[:, 0]
    one, two = x[n:2 * n], x[2 * n:3 * n]         # between the fades: exactly periodic
    assert np.allclose(one, two, rtol=0, atol=1e-15)
    spec = np.abs(np.fft.rfft(one))
    f = np.fft.rfftfreq(n, dt)
    out = (f < 0.3 - 1e-9) | (f > 2.0 + 1e-9)
    assert spec[out].max() < 1e-9 * spec.max()
    assert np.max(np.abs(x)) == pytest.approx(0.01, rel=1e-12) and x[0] == 0.0 and abs(x[-1]) < 1e-15


@pytest.mark.parametrize("kw, key", [
    ({"kind": "ramp-step", "delta1": 0.01, "rise_time": 0.0}, "input.rise_time"),
    ({"kind": "ramp-step", "delta1": 0.01, "rise_time": -0.1}, "input.rise_time"),
    ({"kind": "random", "delta1": 0.01}, "input.band_low"),
    ({"kind": "random", "delta1": 0.01, "band_low": 1.0, "band_high": 0.5}, "input.band_high"),
    ({"kind": "pulse", "delta1": 0.01, "width": 0.0}, "input.width"),
])
def test_bad_profile_keys_name_the_key(kw, key):
    sets = [f"input.{k}={json.dumps(v)}" for k, v in kw.items()]
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        cfg = load_config(preset="paper", overrides=sets)
        simulate(cfg, t_end=0.1)


def test_dwell_longer_than_the_run_and_amplitude_beyond_saturation(model20):
    with pytest.raises(ConfigError, match="input.dwell"):
        simulate(model20, t_end=2.0, inputs=L.SineWithDwell(0.01, 0.0, 0.7, 1.5, 0.0))
    with pytest.raises(ConfigError, match="saturation"):
        simulate(model20, t_end=2.0, inputs=L.SineWithDwell(0.2, 0.0, 0.7, 0.5, 0.0), saturation=0.1)
    with pytest.raises(ConfigError, match="rise_time"):
        L.RampStep(0.01, 0.0, 0.0)


@pytest.mark.parametrize("args", [["step", "--rise-time", "0"], ["step", "--amplitude", "2000"],
                                  ["frequency", "--band", "2", "1"], ["bogus"], ["sine-with-dwell", "--speed", "-3"],
                                  ["step", "--set", "controller.saturation=0.001", "--amplitude", "30"],
                                  ["step", "--lateral-acceleration", "4", "--open-loop"],  # unstable turn at 50 m/s
                                  ["steady-circle", "--open-loop"], ["step", "--open-loop", "--delay", "0.02"],
                                  ["frequency", "--gain", "1", "0", "0", "0", "--poles", "-3", "-4"]])
def test_cli_maneuver_bad_input_exits_2(args, tmp_path):
    r = CliRunner().invoke(main, ["maneuver", *args, "--out", str(tmp_path)])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output


# ------------------------------------------------------------------------------------------
# heading and path
# ------------------------------------------------------------------------------------------


def test_path_of_a_steady_turn_is_the_analytic_circle(model20):
    eq = equilibrium(model20, lateral_acceleration=3.0)
    r = simulate(model20, t_end=3.0, x0=eq.X, z0="steady", inputs=eq.U)
    b, w = eq.X
    psi = w * r.t
    X = 20.0 / w * (np.sin(psi) + b * (np.cos(psi) - 1))
    Y = 20.0 / w * (1 - np.cos(psi) + b * np.sin(psi))
    assert np.max(np.abs(r.path[:, 0] - psi)) < 1e-7   # the simulated r drifts ~1e-8 rad/s off r*
    assert np.max(np.abs(r.path[:, 1] - X)) < 1e-6 and np.max(np.abs(r.path[:, 2] - Y)) < 1e-6
    cols = r.columns()
    assert np.array_equal(cols["y_path"], r.path[:, 2]) and "psi" in r.to_xarray()


def test_integrate_path_is_fourth_order():
    def err(n):
        t = np.linspace(0, 2, n)
        r_ = np.sin(3 * t)
        out = integrate_path(t, 0.0 * t, r_, 10.0)
        return abs(out[-1, 0] - (1 - math.cos(6)) / 3)
    e = [err(n) for n in (41, 81, 161)]
    assert all(np.log2(np.array(e[:-1]) / np.array(e[1:])) > 3.5), e


# ------------------------------------------------------------------------------------------
# reduced model
# ------------------------------------------------------------------------------------------


def test_reduced_runs_are_the_quasi_static_scheme_and_settle_on_the_equilibrium():
    """The maneuvers' reduced model is the registered quasi-static scheme; after a finite step its
    state is the nonlinear equilibrium of the driver's steering (equilibrium solver), open and closed loop."""
    cfg = load_config(preset="paper", overrides=["vehicle.vx=20"])
    for open_loop in (True, False):
        res = mv.step_maneuver(cfg, lateral_acceleration=3.0, loop={"open_loop": open_loop})
        red, run = res.reduced_runs[0], res.runs[0]
        assert red.scheme == "quasi-static" and run.scheme != "quasi-static" and red.success
        assert red.t.shape == run.t.shape and np.allclose(red.t, run.t, rtol=0, atol=1e-9)
        eq = equilibrium(SingleTrack(cfg.params), lateral_acceleration=3.0)
        # settled for 14 τ (e⁻¹⁴ ≈ 8e-7 of the step is left)
        assert np.max(np.abs(red.X[-1] - eq.X)) < 2e-6 * abs(eq.X[1])
        assert np.max(np.abs(run.X[-1] - eq.X)) < 2e-6 * abs(eq.X[1])
        # applied steering = driver's + feedback = the equilibrium's steering
        U = eq.U
        # (the feedback adds F times the state's unsettled part; |F| ≤ 2.04 for the preset)
        assert np.max(np.abs(red.U[-1] - U)) < 2e-6 * abs(U[0]) + 3.0 * np.max(np.abs(red.X[-1] - eq.X))
        assert (res.metrics["delta"] == pytest.approx(eq.U[0], rel=1e-12)) == open_loop


# ------------------------------------------------------------------------------------------
# Must-show: step and frequency maneuvers against the exact response
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("vx, delta", [(20.0, 1e-6), (50.0, 1e-8)])
@pytest.mark.parametrize("open_loop", [True, False], ids=["open", "closed"])
def test_small_step_steady_gain_equals_exact_zero_frequency_gain(vx, delta, open_loop):
    cfg = load_config(preset="paper", overrides=[f"vehicle.vx={vx}"])
    res = mv.step_maneuver(cfg, delta=delta, loop={"open_loop": open_loop})
    assert res.metrics["loop"] == ("open" if open_loop else "closed")
    g = res.metrics["exact_zero_frequency_yaw_rate_gain"]
    assert abs(res.metrics["full"]["yaw_rate_gain"] / g - 1) < 1e-4
    assert abs(res.metrics["reduced"]["yaw_rate_gain"] / g - 1) < 1e-4
    assert res.metrics["full"]["response_time_r"] > 0


@pytest.mark.parametrize("vx", [50.0, 20.0])
def test_h1_estimate_of_random_steer_matches_exact_response(vx):
    cfg = load_config(preset="paper", overrides=[f"vehicle.vx={vx}"])
    res = mv.frequency_maneuver(cfg, amplitude=1e-5, f_max=2.0, loop={"open_loop": True})
    m = res.metrics
    assert m["loop"] == "open"
    assert m["lines"] >= 30 and max(m["per_frequency"]["f"]) == pytest.approx(2.0)
    for name in ("r", "ay", "beta"):
        assert m["full"][name]["max_abs_gain_error"] < 0.01, (name, m["full"][name])
        assert m["full"][name]["max_abs_phase_error_deg"] < 1.0, (name, m["full"][name])
        assert m["full"][name]["min_coherence"] > 0.999


def test_closed_loop_h1_of_random_steer_matches_closed_loop_exact_response_at_20():
    """The paper's controller (the preset's [controller]: gain and 0.02 s delay) adds its feedback to
    the random steer; H1 from the driver's steering matches frequency_response(gain=, delay=)."""
    cfg = load_config(preset="paper", overrides=["vehicle.vx=20"])
    res = mv.frequency_maneuver(cfg, amplitude=1e-5, f_max=2.0)   # default: the config's loop
    m = res.metrics
    assert m["loop"] == "closed" and m["delay"] == 0.02 and m["gain_source"] == "controller.gain"
    assert res.data["exact"].gain is not None and res.data["exact"].delay == 0.02
    run = res.runs[0]
    assert np.max(np.abs(run.U[:, 0] - np.array([res.data["profile"].value(t)[0] for t in run.t]))) > 1e-7
    assert m["lines"] >= 30 and max(m["per_frequency"]["f"]) == pytest.approx(2.0)
    for name in ("r", "ay", "beta"):
        assert m["full"][name]["max_abs_gain_error"] < 0.01, (name, m["full"][name])
        assert m["full"][name]["max_abs_phase_error_deg"] < 1.0, (name, m["full"][name])
        assert m["full"][name]["min_coherence"] > 0.999
    # the closed loop changes the response: the open-loop exact response is far from this estimate
    f = np.asarray(m["per_frequency"]["f"])
    open_r = frequency_response(SingleTrack(cfg.params), omega=2 * np.pi * f).full["r"][0]
    assert np.max(np.abs(res.data["per_frequency"]["r"]["H1"] / open_r - 1)) > 0.1


@pytest.mark.parametrize("vx, open_loop", [(50.0, True), (20.0, True), (20.0, False)])
def test_h1_of_swept_sine_matches_exact_response(vx, open_loop):
    """The swept-sine path: one transient record from rest to rest, H = Y/X on every line of the band."""
    cfg = load_config(preset="paper", overrides=[f"vehicle.vx={vx}"])
    res = mv.frequency_maneuver(cfg, amplitude=1e-5, kind="swept", band=(0.2, 2.5), f_max=2.0,
                                loop={"open_loop": open_loop})
    m = res.metrics
    assert res.success and m["kind"] == "swept" and m["loop"] == ("open" if open_loop else "closed")
    f = np.asarray(m["per_frequency"]["f"])
    assert f.min() == pytest.approx(0.2, abs=0.01) and f.max() == pytest.approx(2.0, abs=0.01) and f.size > 100
    for name in ("r", "ay", "beta"):
        assert m["full"][name]["max_abs_gain_error"] < 0.01, (name, m["full"][name])
        assert m["full"][name]["max_abs_phase_error_deg"] < 1.0, (name, m["full"][name])
        assert m["full"][name]["min_coherence"] is None           # one record: no coherence
    # the estimate resolves the distributed tire: the reduced model's a_y response is farther off
    assert m["full"]["ay"]["reduced_max_abs_gain_difference"] > 10 * m["full"]["ay"]["max_abs_gain_error"]


def test_h1_error_grows_with_amplitude_at_50():
    """The tire's |α| kink at α = 0 (ε = 0) makes the nonlinearity first order in the amplitude."""
    cfg = load_config(preset="paper")
    e = [mv.frequency_maneuver(cfg, amplitude=a, period=10.0, loop={"open_loop": True}).metrics["full"]["ay"][
        "max_abs_gain_error"]
         for a in (1e-5, 1e-4)]
    assert 5 < e[1] / e[0] < 20


# ------------------------------------------------------------------------------------------
# FMVSS 126 and ISO 4138
# ------------------------------------------------------------------------------------------


def test_fmvss126_amplitude_series():
    a = mv.fmvss126_amplitudes(10.0)
    assert a[0] == 15.0 and a[1] == 20.0 and a[-1] == 270.0 and np.all(np.diff(a) > 0)
    assert mv.fmvss126_amplitudes(45.0)[-1] == pytest.approx(292.5)
    b = mv.fmvss126_amplitudes(50.0)
    assert b[-1] == 300.0 and max(b) == 300.0


def test_sine_with_dwell_metrics_on_a_known_signal():
    t = np.linspace(0, 5, 5001)
    r = -np.exp(-((t - 2.0) ** 2))   # one negative peak at t = 2 after the reversal at 1
    y = 0.5 * t
    m = sine_with_dwell_metrics(t, r, y, t_bos=0.0, t_cos=2.5, t_reversal=1.0, amplitude_ratio=6.0)
    assert m["peak_yaw_rate"] == pytest.approx(-1.0) and m["t_peak"] == pytest.approx(2.0, abs=1e-3)
    assert m["ratio_1_00"] == pytest.approx(math.exp(-2.25), rel=1e-6)
    assert m["lateral_displacement"] == pytest.approx(0.535)
    assert m["pass_ratio_1_00"] and m["pass_ratio_1_75"] and m["pass_responsiveness"] is False and not m["pass"]


@pytest.mark.parametrize("loop_args", [[], ["--open-loop"]], ids=["closed", "open"])
def test_cli_sine_with_dwell_writes_a_figure_per_amplitude(tmp_path, loop_args):
    r = CliRunner().invoke(main, ["maneuver", "sine-with-dwell", "--max-runs", "3", "--out", str(tmp_path), "--json",
                                  *loop_args])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    m = d["metrics"]
    assert m["loop"] == ("open" if loop_args else "closed")
    assert len(m["full"]["runs"]) == 3 and len(list(tmp_path.glob("run_*.png"))) == 3
    assert (tmp_path / "summary.png").is_file() and (tmp_path / "series.nc").is_file()
    # 3 of the series' amplitudes: no verdict for the series, said with a status (not "ok"/"pass")
    assert m["complete"] is False and m["runs_planned"] > 3
    assert m["full"]["pass"] is None and m["reduced"]["pass"] is None
    assert d["status"] == 1 and d["message"].startswith("incomplete: 3 of the series'")
    # the series' A is the slowly increasing steer's (FMVSS 126 S7.6), the other A beside it
    assert m["A_deg"] == m["A_slowly_increasing_deg"] and m["A_source"].startswith("slowly increasing steer")
    assert m["full"]["runs"][0]["amplitude_deg"] == pytest.approx(1.5 * m["A_deg"], rel=1e-12)
    assert m["A_relative_difference"] == pytest.approx(m["A_slowly_increasing_deg"] / m["A_equilibrium_deg"] - 1)
    assert m["A_gap_flagged"] == (abs(m["A_relative_difference"]) > 0.10)
    if loop_args:  # the bare vehicle: 18.2° against 10.7°, flagged in the message
        assert m["A_gap_flagged"] and "differ by +70" in d["message"]
    # A by the equilibrium solver: the driver's steering A/i_s holds a steady 0.3 g turn, the
    # feedback F X* added in closed loop (the reduced right-hand side vanishes there)
    cfg = load_config(preset="paper", overrides=[f"vehicle.vx={80 / 3.6}"])
    model = SingleTrack(cfg.params)
    F = np.zeros((2, 2)) if m["gain"] is None else np.array(m["gain"])
    U_ol = np.array([math.radians(m["A_equilibrium_deg"]) / m["steering_ratio"], 0.0])
    eq = equilibrium(model, lateral_acceleration=0.3 * G)
    assert np.max(np.abs(reduced_rhs(model, eq.X, U_ol + F @ eq.X))) < 1e-9
    if loop_args:
        assert equilibrium(model, U=U_ol).X[1] * 80 / 3.6 == pytest.approx(0.3 * G, rel=1e-9)
    else:
        assert abs(U_ol[0] - eq.U[0]) > 0.1 * abs(eq.U[0])       # the feedback carries part of the turn
    assert m["A_slowly_increasing_deg"] > m["A_equilibrium_deg"]   # the ramp lags the steady state
    for f, red in zip(m["full"]["runs"], m["reduced"]["runs"], strict=True):
        assert f["ratio_1_00"] == pytest.approx(red["ratio_1_00"], abs=5e-3)


@pytest.mark.parametrize("open_loop", [True, False], ids=["open", "closed"])
def test_slowly_increasing_steer_stops_at_0_3_g_and_reads_the_same_A(open_loop):
    """The FMVSS 126 slowly increasing steer runs until a_y reaches 0.3 g (a stop rule of the run
    API): each run is the uninterrupted run's prefix up to that sample, so A reads the same."""
    cfg = load_config(preset="paper", overrides=[f"vehicle.vx={80 / 3.6}"])
    model = SingleTrack(cfg.params)
    lp = mv.maneuver_loop(cfg, model, open_loop=open_loop)
    eq = equilibrium(model, lateral_acceleration=0.3 * G)
    F = np.zeros((2, 2)) if lp.gain is None else lp.gain
    d_max = 2.0 * abs(float(eq.U[0] - (F @ eq.X)[0]))     # twice the driver's share, as the maneuver
    rate = math.radians(mv.FMVSS126["sis_rate_deg"]) / model.params.vehicle.steering_ratio
    sis = L.SlowlyIncreasing(d_max, 0.0, rate, 0.2)
    t_end = 0.2 + d_max / rate
    stopped = mv._run_pair(model, sis, t_end, lp, 1e-2, stop=lambda m: mv._LateralAccelerationReaches(m, 0.3 * G))
    whole = mv._run_pair(model, sis, t_end, lp, 1e-2)
    for s, w in zip(stopped, whole, strict=True):
        assert s.scheme == w.scheme and w.status == 0 and s.status == layout.STATUS_STOPPED and s.success
        ay_s, ay_w = mv._ay(model, s.Fy), mv._ay(model, w.Fy)
        assert ay_s[-1] >= 0.3 * G > np.max(ay_s[:-1]) and s.t[-1] < w.t[-1]
        np.testing.assert_array_equal(s.X, w.X[:s.t.size])
        assert crossing_time(s.t, ay_s, 0.3 * G) == crossing_time(w.t, ay_w, 0.3 * G)


def test_steady_circle_gradient_and_fold(model20):
    l = 2.4
    ays = np.linspace(1e-4, 1e-3, 5)
    eqs = [equilibrium(model20, lateral_acceleration=a) for a in ays]
    m = steady_circle_metrics(ays, [e.U[0] for e in eqs], [e.X[0] for e in eqs], [e.X[1] for e in eqs],
                              vx=20.0, steering_ratio=16.0, l=l, linear_max=1.0)
    C = eqs[0].C
    v = model20.params.vehicle
    K_us = v.m * (v.l2 * C[1] - v.l1 * C[0]) / (l * C[0] * C[1])
    assert m["understeer_gradient"] == pytest.approx(K_us, rel=1e-3)
    cfg = load_config(preset="paper", overrides=["vehicle.vx=20"])
    res = mv.steady_circle_maneuver(cfg, n=24)
    pts, folds = res.metrics["points"], res.metrics["full"]["folds"]
    assert len(folds) == 1
    k = folds[0]
    # the fold of the steering curve is where the equilibria lose stability (a real eigenvalue crosses 0)
    assert pts[k - 1]["reduced_stable"] and not pts[k + 1]["reduced_stable"]
    assert pts[k - 1]["full_stable"] and not pts[k + 1]["full_stable"]
    # refined, not a grid point: the root of dδ/da_y agrees with the fold of the branches in the
    # steering (a root of det Ã₁, an independent computation), and the stable branch of both models
    # ends there (the root of max Re λ)
    B = st.equilibrium_branches(SingleTrack(cfg.params), "delta1", alpha_max=0.3)
    fold = next(f["ay"] for f in B.folds if f["refined"] and f["ay"] > 0)
    assert res.metrics["full"]["fold_ay"] == [pytest.approx(fold, rel=1e-8)]
    assert pts[k - 1]["ay"] < fold < pts[k + 1]["ay"] and min(abs(p["ay"] - fold) for p in pts) > 1e-3
    assert res.metrics["full"]["stable_up_to"] == pytest.approx(fold, rel=1e-8)
    assert res.metrics["reduced"]["stable_up_to"] == pytest.approx(fold, rel=1e-8)


def test_constant_steer_angle_method_gives_the_textbook_understeer_gradient():
    """ISO 4138 constant steer angle: δ fixed, v_x swept; K = −d(l/R)/da_y equals m(l₂C̃₂ − l₁C̃₁)/(l C̃₁C̃₂)."""
    cfg = load_config(preset="paper", overrides=["vehicle.vx=20"])
    res = mv.steady_circle_maneuver(cfg, steer=1e-5, n=5, stability=False)
    m, pts = res.metrics, res.metrics["points"]
    assert m["method"] == "constant steer angle" and len(pts) == 5
    assert all(p["delta"] == pytest.approx(1e-5, rel=1e-12) for p in pts)
    assert np.all(np.diff([p["vx"] for p in pts]) > 0) and np.all(np.diff([p["ay"] for p in pts]) > 0)
    model = SingleTrack(cfg.params)
    C = equilibrium(model, lateral_acceleration=1e-4).C
    v = model.params.vehicle
    l = v.l1 + v.l2
    K_us = v.m * (v.l2 * C[1] - v.l1 * C[0]) / (l * C[0] * C[1])
    assert m["full"]["understeer_gradient"] == pytest.approx(K_us, rel=1e-3)


def test_cli_steady_circle_constant_steer(tmp_path):
    r = CliRunner().invoke(main, ["maneuver", "steady-circle", "--steer", "10", "--points", "4", "--speed", "25",
                                  "--out", str(tmp_path), "--json", "--no-plot"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["metrics"]["method"] == "constant steer angle" and d["metrics"]["steer_handwheel_deg"] == pytest.approx(10)
    assert [p["vx"] for p in d["metrics"]["points"]] == pytest.approx([6.25, 12.5, 18.75, 25.0])
    # up to the limit: the sweep stops where a_y stops growing on the steering's branch
    steer = math.radians(40) / paper().vehicle.steering_ratio
    # its stable points lie far from a_y = 0: the fit differs from l·K by more than 5 %, and says so
    with pytest.warns(UserWarning, match=r"differs from the linear value l·K = -0.3971 °/g by \+1\d\.\d %"):
        res = mv.steady_circle_maneuver(load_config(preset="paper"), steer=steer, speed=40.0, n=8, stability=False)
    assert res.status == 1 and res.metrics["full"]["understeer_gradient_warning"]
    assert res.metrics["full"]["understeer_gradient_difference"] > 0.05
    ay = np.array([p["ay"] for p in res.metrics["points"]])
    assert res.metrics["limit_reached"] and 3 <= ay.size < 8 and np.all(ay > 0) and np.all(np.diff(ay) > 0)
    for bad in (["--steer", "0"], ["--steer", "10", "--radius", "40"], ["--steer", "10", "--open-loop"]):
        r = CliRunner().invoke(main, ["maneuver", "steady-circle", *bad, "--out", str(tmp_path)])
        assert r.exit_code == 2 and "Traceback" not in r.output, r.output


def test_the_maneuver_drivers_take_none_as_the_preset_and_refuse_other_types_clearly():
    """``steady_circle_maneuver(None, ...)`` used to raise AttributeError with a traceback."""
    res = mv.steady_circle_maneuver(None, n=4)
    assert res.success
    for fn in (mv.step_maneuver, mv.frequency_maneuver, mv.sine_with_dwell_maneuver, mv.steady_circle_maneuver):
        with pytest.raises(ConfigError, match=r"`cfg` = 'int'.*a Config"):
            fn(3)


@pytest.fixture(scope="module")
def one_run_series(tmp_path_factory):
    """(JSON, text) of ``maneuver sine-with-dwell --max-runs 1 --open-loop``: the defects below seen from
    outside, as before the fixes (each of these tests failed on 1bf5f6e)."""
    import warnings

    out = tmp_path_factory.mktemp("swd1")
    args = ["maneuver", "sine-with-dwell", "--max-runs", "1", "--open-loop", "--no-plot", "--out", str(out)]
    with warnings.catch_warnings():   # "A of the slowly increasing steer … differ": the maneuver's own note
        warnings.simplefilter("ignore", UserWarning)
        d = json.loads(CliRunner().invoke(main, [*args, "--json"]).stdout)
        text = CliRunner().invoke(main, args).output
    return d, text


def test_cli_sine_with_dwell_cut_by_max_runs_is_incomplete(one_run_series):
    """``--max-runs`` cut the series, and the result said "ok" and "pass"."""
    d, _ = one_run_series
    assert d["status"] != 0 and "incomplete" in d["message"]


def test_cli_sine_with_dwell_takes_A_from_the_slowly_increasing_steer_and_says_the_gap(one_run_series):
    """The series took A from the equilibrium (10.7° against the slowly increasing steer's 18.2° for the
    bare vehicle), with no warning."""
    d, _ = one_run_series
    # A by the equilibrium solver: the handwheel angle i_s δ₁ of a steady 0.3 g turn
    model = SingleTrack(load_config(preset="paper", overrides=[f"vehicle.vx={80 / 3.6}"]).params)
    A_eq = math.degrees(equilibrium(model, lateral_acceleration=0.3 * G).U[0]) * model.params.vehicle.steering_ratio
    A = d["metrics"]["full"]["runs"][0]["amplitude_deg"] / 1.5
    assert A > 1.1 * A_eq                          # the ramp lags the steady state: A is the ramp's
    assert "differ" in d["message"]                # and the gap of the two A's is said


def test_cli_sine_with_dwell_text_prints_the_deciding_margins(one_run_series):
    """The text was ``pass: full True reduced True``."""
    _, text = one_run_series
    assert "pass: full" not in text
    assert re.search(r"(FAIL: |pass \(closest: )\d\.\d+ s \d", text), text
