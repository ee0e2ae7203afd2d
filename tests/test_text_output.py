"""What a person reads: every number with its unit and a sensible precision, tables within 100
columns whatever the terminal, the loop of every command said the same way, and the caveats
of the handling numbers (the ISO 4138 gradient beside l·K, a bandwidth beyond the search band)."""

import json
import math
import re

import numpy as np
import pytest
from click.testing import CliRunner

import singletrack
from singletrack.cli import main
from singletrack.cli._shared import WIDTH, number, quantity, table
from singletrack.config import load_config
from singletrack.model import SingleTrack
from singletrack.response import maneuvers as mv
from singletrack.steady import equilibrium

#: a float printed with more digits than a report needs (a repr of a double: 16 digits)
LONG_FLOAT = re.compile(r"\d\.\d{11,}|\d{13,}")


def run(*args):
    r = CliRunner().invoke(main, list(args))
    assert r.exit_code == 0, r.output
    return r.output


def check_lines(text: str):
    """No line wider than the report width, no cut name, no 16-digit float."""
    for line in text.splitlines():
        assert len(line) <= WIDTH, line
    assert "…" not in text
    assert not LONG_FLOAT.search(text), LONG_FLOAT.search(text).group(0)


# ------------------------------------------------------------------------------------------
# the one format
# ------------------------------------------------------------------------------------------


def test_numbers_and_quantities():
    assert number(None) == "—" and number(-0.0) == "0" and number(True) == "yes" and number(7) == "7"
    assert number(0.1 + 0.2) == "0.3" and number(1.02634e-48) == "1.026e-48" and number("> 10 Hz") == "> 10 Hz"
    assert quantity(0.77644, "1/s") == "0.7764 1/s" and quantity(115.2, "°") == "115.2°"
    assert quantity(None, "Hz") == "—" and quantity(3.0, "-") == "3"


def test_a_table_fits_the_width_wraps_text_only_and_cuts_nothing():
    name = "lateral_acceleration_gain_handwheel"
    rows = [[name, "a description of this metric that goes on for quite a few words indeed", 4.2354321, None],
            ["r", "short", -0.0, 1.5e-7]]
    t = table(rows, ["metric", "what", "full", "reduced"], align="llrr", width=70)
    lines = t.splitlines()
    assert max(len(x) for x in lines) <= 70
    assert name in t and "4.235" in t and "1.5e-07" in t and "—" in t
    assert len(lines) > 4  # the description was wrapped, at spaces
    assert all(w in t for w in "a description of this metric that goes on for quite a few words indeed".split())


# ------------------------------------------------------------------------------------------
# the loop of every command, said one way
# ------------------------------------------------------------------------------------------


def test_every_command_states_its_loop_in_text_and_json(tmp_path):
    closed = "closed loop with the config's controller (F = [[2.038,-0.458],[0,0]], δ_U = 0.02 s)"
    for args, loop in ((["spectrum"], closed), (["frequency", "--open-loop"], "open loop"),
                       (["analyze"], "open loop"), (["equilibria", "--no-spectra"], "open loop")):
        d = json.loads(run(*args, "--json"))
        assert d["loop_text"] == loop, args
        text = run(*args)
        assert loop in " ".join(text.split()), (args, text)  # wrapped at spaces: join the lines
        check_lines(text)
    d = json.loads(run("simulate", "--set", "simulation.t_end=0.05", "--no-plot", "--json", "--out", str(tmp_path)))
    assert d["loop_text"] == closed and d["observer_outputs"] is None   # the resolved [observer] names no outputs
    d = json.loads(run("design", "--poles", "-3", "-4", "--json"))
    assert d["loop_text"].startswith("closed loop with the designed gain (F = [[0.1045,-0.04821],[0,0]]")


def test_frequency_uses_the_observer_as_spectrum_does():
    """``frequency`` ignored ``[observer]`` while ``spectrum`` used it: the same config gave two loops."""
    obs = ["--set", 'observer.outputs=["r"]', "--set", "observer.poles=[-20, -25]"]
    sp = json.loads(run("spectrum", *obs, "--json"))
    fr = json.loads(run("frequency", *obs, "--json"))
    assert fr["observer_outputs"] == sp["observer_outputs"] == ["r"]
    assert fr["loop_text"] == sp["loop_text"] and "ackermann observer of r (poles -20, -25 1/s)" in fr["loop_text"]
    plain = json.loads(run("frequency", *obs, "--no-observer", "--json"))
    assert plain["observer_outputs"] is None
    # the reduced loop is the state feedback's (separation), the full one is not
    for o in ("r", "ay", "beta"):
        red, red0 = (np.array(x["outputs"][o]["reduced"]) for x in (fr, plain))
        np.testing.assert_allclose(red, red0, rtol=1e-9, atol=1e-12 * np.abs(red0).max())
    assert abs(fr["metrics"]["full"]["resonance_frequency"] / plain["metrics"]["full"]["resonance_frequency"] - 1) > 0.1


def test_a_bandwidth_above_the_search_band_says_so():
    d = json.loads(run("frequency", "--json"))
    assert d["metrics"]["full"]["bandwidth_r"] is None and d["search_max_frequency"] == 10.0
    text = run("frequency")
    row = next(line for line in text.splitlines() if line.startswith("bandwidth_r"))
    assert "> 10 Hz" in row and "—" not in row
    check_lines(text)


def test_observer_chart_runs_the_configs_controller_with_its_delay(tmp_path):
    """It designed its own gain (poles −10, −15) without a delay, whatever the config held."""
    from singletrack.control.observer import design_observer
    from singletrack.reduced import reduce
    from singletrack.spectra import spectrum

    r = CliRunner().invoke(main, ["observer-chart", "--vx", "20:20:1", "--y", "10:10:1", "--serial", "--no-plot",
                                  "--no-progress", "--json", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["gain_source"] == "controller.gain" and d["delay"] == 0.02
    assert "config's controller" in d["loop_text"] and "δ_U = 0.02 s" in d["loop_text"]
    cfg = load_config(preset="paper", overrides=["vehicle.vx=20"])
    m = SingleTrack(cfg.params)
    ob = design_observer(m, reduce(m), ["r"], poles=[-10.0, -12.5])
    sp = spectrum(m, gain=np.array(cfg["controller"]["gain"]), delay=0.02, observer=ob, count=2, throw=False)
    assert d["max_real"][0][0] == pytest.approx(sp.max_real, rel=1e-9)


# ------------------------------------------------------------------------------------------
# the maneuvers' reports and conventions
# ------------------------------------------------------------------------------------------


def test_maneuver_step_prints_units_and_takes_handwheel_or_road_wheel_degrees(tmp_path):
    from singletrack.cli.cmd_maneuver import maneuver_text

    args = ["maneuver", "step", "--speed", "20", "--t-end", "0.6", "--open-loop", "--no-plot", "--out", str(tmp_path)]
    d = json.loads(run(*args, "--amplitude", "16", "--json"))
    text = maneuver_text(d)  # the text report of the command, from its JSON
    check_lines(text)
    assert "open loop" in text.splitlines()[0]
    row = next(line for line in text.splitlines() if line.startswith("r_ss"))
    assert row.count("rad/s") == 2
    assert d["metrics"]["delta"] == pytest.approx(math.radians(1.0), rel=1e-12)      # 16° handwheel / 16
    d = json.loads(run(*args, "--amplitude", "1", "--road-wheel", "--json"))
    assert d["metrics"]["delta"] == pytest.approx(math.radians(1.0), rel=1e-12)      # 1° road wheel
    # beyond ±π/2 of road-wheel steering: the error names the value as typed, in its unit
    r = CliRunner().invoke(main, [*args, "--amplitude", "2000"])
    assert r.exit_code == 2 and "`--amplitude` = '2000° handwheel'" in r.output and "±1440° handwheel" in r.output
    assert "2.182 rad of road-wheel steering (vehicle.steering_ratio = 16)" in r.output and "Traceback" not in r.output


def test_maneuver_frequency_prints_its_result_and_takes_degrees(tmp_path):
    args = ["maneuver", "frequency", "--speed", "20", "--period", "5", "--band", "0.2", "2", "--open-loop",
            "--no-plot", "--out", str(tmp_path)]
    text = run(*args, "--amplitude", "0.01", "--road-wheel")
    check_lines(text)
    assert "H1 gain error" in text and re.search(r"^r\s+\S+ %\s+\S+°", text, re.M)
    assert "road-wheel peak 0.0001745 rad" in text
    d = json.loads(run(*args, "--json"))    # the default: 1e-5 rad of road-wheel steering, as before
    assert d["metrics"]["amplitude"] == 1e-5


def test_sine_with_dwell_text_gives_each_verdict_with_its_margin():
    from singletrack.cli.cmd_maneuver import maneuver_text

    lim = dict(mv.FMVSS126_LIMITS)
    run_ok = {"amplitude_deg": 30.0, "amplitude_over_A": 1.5, "ratio_1_00": 0.1, "ratio_1_75": 0.15,
              "lateral_displacement": 1.2, "pass_ratio_1_00": True, "pass_ratio_1_75": True,
              "pass_responsiveness": None, "pass": True}
    run_bad = {**run_ok, "amplitude_deg": 120.0, "amplitude_over_A": 6.0, "ratio_1_75": 0.27,
               "pass_ratio_1_75": False, "lateral_displacement": 2.0, "pass_responsiveness": True, "pass": False}
    m = {"A_deg": 20.0, "A_source": "slowly increasing steer (full model)", "A_slowly_increasing_deg": 20.0,
         "A_slowly_increasing_reduced_deg": 20.1, "A_equilibrium_deg": 12.0, "A_relative_difference": 20 / 12 - 1,
         "A_gap_flag_level": 0.1, "A_gap_flagged": True, "vx": 22.22, "limits": lim, "complete": True,
         "runs_planned": 2, "loop_text": "open loop",
         "full": {"runs": [run_ok, run_bad], "pass": False}, "reduced": {"runs": [run_ok, run_ok], "pass": True}}
    d = {"maneuver": "sine-with-dwell", "status": 1, "message": "…", "wall_time": 1.0, "metrics": m, "units": {},
         "verdict_differs": ["120° (fail full, pass reduced)"]}
    text = maneuver_text(d).replace("…", "")
    check_lines(text)
    assert "FAIL: 1.75 s 0.27 > 0.2" in text
    assert "pass (closest: 1.75 s 0.15 ≤ 0.2)" in text
    assert "full ODE-PDE: series FAIL" in text and "reduced (τ_z → 0): series pass" in text
    assert "A = 20° handwheel from the slowly increasing steer" in text and "FLAGGED" in text


def test_iso4138_gradient_on_the_stable_branch_agrees_with_l_K():
    """The fit ran over 0 < a_y ≤ 0.4 g across the fold at 1.96 m/s²: −0.551 °/g against the linear
    l·K = −0.397 °/g. On the stable branch's linear range it is within 5 % of l·K (independent:
    from the cornering stiffnesses C̃ of straight running)."""
    cfg = load_config(preset="paper")
    res = mv.steady_circle_maneuver(cfg, n=40, stability=False)
    full = res.metrics["full"]
    model = SingleTrack(cfg.params)
    v = model.params.vehicle
    C = equilibrium(model, U=[0.0, 0.0]).C
    l = v.l1 + v.l2
    lK = v.m * (v.l2 * C[1] - v.l1 * C[0]) / (l * C[0] * C[1])
    assert full["understeer_gradient_linear"] == pytest.approx(lK, rel=1e-12)
    assert full["understeer_gradient"] == pytest.approx(lK, rel=0.05)
    stable_end = res.metrics["reduced"]["stable_up_to"]
    assert 1.955 < stable_end < 1.956    # refined: the branch loses stability at its fold, before 0.4 g
    assert full["fit_range"][1] <= stable_end + 1e-12 and not full["understeer_gradient_warning"]
    # the old fit across the fold is what the warning is for
    pts = res.metrics["points"]
    ay = np.array([p["ay"] for p in pts])
    across = singletrack.steady_circle_metrics(ay, [p["delta"] for p in pts], [p["beta"] for p in pts],
                                               [p["r"] for p in pts], vx=v.vx, steering_ratio=v.steering_ratio,
                                               l=l, linear_max=0.4 * 9.80665, linear_gradient=lK, tolerance=1.0)
    assert abs(across["understeer_gradient"] / lK - 1) > 0.05


def test_maneuvers_and_metrics_are_top_level_names():
    for name in ("step_maneuver", "frequency_maneuver", "sine_with_dwell_maneuver", "steady_circle_maneuver",
                 "ManeuverResult", "MANEUVERS", "frequency_metrics", "step_metrics", "sine_with_dwell_metrics",
                 "steady_circle_metrics"):
        assert name in singletrack.__all__
        assert getattr(singletrack, name) is not None
    assert singletrack.step_maneuver is mv.step_maneuver


# ------------------------------------------------------------------------------------------
# chart axes from a data sheet, folds at their roots
# ------------------------------------------------------------------------------------------


def test_data_sheet_keys_are_chart_axes():
    from singletrack.charts import stability_chart
    from singletrack.charts.axes import parse_axis
    from singletrack.spectra import spectrum

    for key in ("tire.rear.cornering_stiffness", "tire.relaxation_length", "tire.front.contact_length"):
        assert parse_axis(f"{key}:0.1:0.2:2").key == key
    cfg = load_config(preset="paper")
    res = stability_chart(cfg, "vx:30:31:2", "tire.rear.cornering_stiffness:60000:90000:2",
                          execution=singletrack.ExecutionOptions(scheduler="serial", progress=False))
    assert res.status >= 0
    for j, K in enumerate((60000.0, 90000.0)):
        p = load_config(preset="paper", overrides=["vehicle.vx=30", f"tire.rear.cornering_stiffness={K}"]).params
        assert res.max_real[j, 0] == pytest.approx(spectrum(SingleTrack(p), count=2).max_real, rel=1e-6, abs=1e-9)


def test_folds_are_roots_of_the_jacobian_determinant_and_symmetric():
    """They were grid points: +1.95692 and −1.94006 m/s² for the odd-symmetric paper vehicle."""
    from singletrack.reduced import reduced_jacobian
    from singletrack.regional.continuation import equilibrium_branches
    from singletrack.steady import steady_state

    model = SingleTrack(load_config(preset="paper").params)
    B = equilibrium_branches(model, n=301)
    folds = [f for f in B.folds if f["stability_changes"]]
    assert len(folds) == 2 and all(f["refined"] for f in folds)
    a, b = sorted(f["ay"] for f in folds)
    assert a == pytest.approx(-b, rel=1e-9)
    for f in folds:
        br = B.branches[f["branch"]]
        # the fold of δ₁: |δ₁| there is at least that of the branch points around it (an extremum)
        k = f["index"]
        assert abs(f["delta1"]) >= np.max(np.abs(br.delta1[k - 3:k + 4])) - 1e-15
    # and det Ã₁ vanishes there (relative to its scale on the branch)
    for f in folds:
        br = B.branches[f["branch"]]
        k = f["index"]
        C = steady_state(model, br.alpha[k:k + 2]).C
        dets = [np.linalg.det(reduced_jacobian(model, c)) for c in C]
        assert dets[0] * dets[1] < 0


# ------------------------------------------------------------------------------------------
# the same defects seen from outside: only the commands' text and JSON and public functions that
# existed before the fixes (each of these failed on 1bf5f6e, where the tests above fail on a
# missing name first)
# ------------------------------------------------------------------------------------------


def test_maneuver_step_text_is_a_table_with_units(tmp_path):
    """``maneuver step`` printed ``r_ss: full 0.14132740522585646   reduced 0.14123972591429892``."""
    text = run("maneuver", "step", "--speed", "20", "--t-end", "0.6", "--open-loop", "--no-plot", "--out",
               str(tmp_path))
    check_lines(text)
    row = next(line for line in text.splitlines() if line.startswith("r_ss"))
    assert row.count("rad/s") == 2


MANEUVER_FREQUENCY = ["maneuver", "frequency", "--speed", "20", "--period", "5", "--band", "0.2", "2", "--open-loop",
                      "--no-plot"]


def test_maneuver_frequency_text_has_its_result(tmp_path):
    """It printed its status and "the same verdicts", and no result."""
    text = run(*MANEUVER_FREQUENCY, "--out", str(tmp_path))
    check_lines(text)
    assert "H1 gain error" in text and re.search(r"^r\s+\S+ %\s+\S+°", text, re.M)


def test_maneuver_frequency_amplitude_is_handwheel_degrees_as_in_step(tmp_path):
    """``--amplitude`` was road-wheel radians here and handwheel degrees in ``maneuver step``."""
    d = json.loads(run(*MANEUVER_FREQUENCY, "--out", str(tmp_path), "--amplitude", "0.16", "--json"))
    i_s = load_config(preset="paper").params.vehicle.steering_ratio
    assert d["metrics"]["amplitude"] == pytest.approx(math.radians(0.16) / i_s, rel=1e-12)


def test_the_presets_closed_loop_is_said_in_the_text():
    """``spectrum`` and ``frequency`` said "closed loop, δ_U = 0.02 s": not whose controller."""
    for args in (["spectrum"], ["frequency"]):
        text = " ".join(run(*args).split())
        assert "closed loop with the config's controller (F = [[2.038,-0.458],[0,0]], δ_U = 0.02 s)" in text, args


def test_frequency_text_fits_100_columns_and_cuts_no_name():
    """The table cut its names ("lateral_acceleration…") when stdout was not a wide terminal."""
    check_lines(run("frequency"))


def test_frequency_text_says_a_bandwidth_beyond_the_band():
    """``bandwidth_r`` printed "—" for a crossing above the 10 Hz search band."""
    row = next(line for line in run("frequency").splitlines() if "bandwidth_r" in line)
    assert "> 10 Hz" in row and "—" not in row


def test_frequency_analyses_the_configs_observer_loop():
    """The same config, with and without an ``[observer]``, gave the same response in ``frequency``."""
    obs = ["--set", 'observer.outputs=["r"]', "--set", "observer.poles=[-20, -25]"]
    fr = json.loads(run("frequency", *obs, "--json"))
    plain = json.loads(run("frequency", "--json"))
    assert abs(fr["metrics"]["full"]["resonance_frequency"] / plain["metrics"]["full"]["resonance_frequency"] - 1) > 0.1


def test_observer_chart_cell_is_the_configs_loop(tmp_path):
    """``observer-chart`` designed its own gain (poles −10, −15) and left the config's delay out."""
    from singletrack.control.observer import design_observer
    from singletrack.reduced import reduce
    from singletrack.spectra import spectrum

    d = json.loads(run("observer-chart", "--vx", "20:20:1", "--y", "10:10:1", "--serial", "--no-plot",
                       "--no-progress", "--json", "--out", str(tmp_path)))
    cfg = load_config(preset="paper", overrides=["vehicle.vx=20"])
    m = SingleTrack(cfg.params)
    ob = design_observer(m, reduce(m), ["r"], poles=[-10.0, -12.5])
    sp = spectrum(m, gain=np.array(cfg["controller"]["gain"]), delay=0.02, observer=ob, count=2, throw=False)
    assert d["max_real"][0][0] == pytest.approx(sp.max_real, rel=1e-9)


def test_iso4138_gradient_is_within_5_percent_of_l_K():
    """−0.551 °/g fitted across the fold against l·K = −0.397 °/g from C̃ (independent)."""
    cfg = load_config(preset="paper")
    res = mv.steady_circle_maneuver(cfg, n=40, stability=False)
    model = SingleTrack(cfg.params)
    v = model.params.vehicle
    C = equilibrium(model, U=[0.0, 0.0]).C
    lK = v.m * (v.l2 * C[1] - v.l1 * C[0]) / ((v.l1 + v.l2) * C[0] * C[1])
    assert res.metrics["full"]["understeer_gradient"] == pytest.approx(lK, rel=0.05)


def test_the_folds_of_an_odd_symmetric_car_are_symmetric_extrema_of_delta1():
    """They were grid points: +1.99099 and −1.92332 m/s² on this branch grid."""
    from singletrack.regional.continuation import equilibrium_branches

    B = equilibrium_branches(SingleTrack(load_config(preset="paper").params), n=301)
    folds = [f for f in B.folds if f["stability_changes"]]
    assert len(folds) == 2
    a, b = sorted(f["ay"] for f in folds)
    assert a == pytest.approx(-b, rel=1e-9)
    for f in folds:
        k = f["index"]
        assert abs(f["delta1"]) >= np.max(np.abs(B.branches[f["branch"]].delta1[k - 3:k + 4])) - 1e-15
