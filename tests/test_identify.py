"""Identification (`singletrack identify`, `st.identify`): data checks, identifiability, fits, files.

Fast cases: short noise-free or lightly noisy logs of the benchmark's test car, fits that start
near the truth. The must-show recovery (7 parameters from guesses 15–30 % off) is the slow test at
the end; coverage is in ``benchmarks/bench_identify.py``.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import singletrack as st
from benchmarks import bench_identify as bi
from singletrack.cli import main
from singletrack.identification import identify, read_frequency, read_log

TRUTH = tomllib.loads(bi.truth_config())


def _explicit_loads(data: dict) -> dict:
    """The truth with its static loads written as numbers (so that F_z can be fitted)."""
    cfg = st.load_config(data=data)
    d = json.loads(json.dumps(data))
    d["tire"].pop("Fz")
    d["tire"]["front"]["Fz"] = cfg.params.front.Fz
    d["tire"]["rear"]["Fz"] = cfg.params.rear.Fz
    return d


@pytest.fixture(scope="module")
def short_runs():
    """Noise-free truth channels of a 3 s step and a 4 s multisine at 100 Hz (the multisine's table step)."""
    from singletrack.control.laws import RampStep, RandomSteer

    model = st.SingleTrack(st.load_config(data=TRUTH).params)
    out = {}
    for name, prof, t_end in (("step", RampStep(0.035, 0.0, 0.1, 0.2), 3.0),
                              ("multisine", RandomSteer(0.035, 0.0, 0.5, 3.0, 4.0, 1.0, 3, 0.0), 4.0)):
        r = st.simulate(model, t_end=t_end, inputs=prof, x0=(0.0, 0.0), z0=[0.0, 0.0], rtol=1e-6, output_dt=0.01)
        ay = -(r.Fy[:, 0] + r.Fy[:, 1]) / model.params.vehicle.m
        out[name] = (r.t.copy(), r.U[:, 0].copy(), r.X[:, 1].copy(), ay)
    return out


def _logs(runs, noise=0.0, seed=0, bias_r=0.0):
    logs = bi.noisy_logs(runs, seed, noise)
    if bias_r:
        for lg in logs:
            lg.channels["r"] = lg.channels["r"] + bias_r
    return logs


def _write(path: Path, header: str, rows) -> Path:
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


# -- identifiability ----------------------------------------------------------------------


def test_force_and_inertia_scaling_is_flagged(short_runs):
    data = _explicit_loads(TRUTH)
    res = identify(data, _logs(short_runs), ["vehicle.m", "vehicle.Iz", "tire.front.Fz", "tire.rear.Fz"])
    idf = res.identifiability
    assert res.status == -1 and not idf["identifiable"] and idf["rank"] == 3
    (g,) = idf["degenerate"]
    assert set(g["parameters"]) == {"vehicle.m", "vehicle.Iz", "tire.front.Fz", "tire.rear.Fz"}
    assert all(abs(e - 1.0) < 0.01 for e in g["exponents"].values())
    assert "scaled together" in g["combination"] and "vehicle.m" in res.message
    assert all(res.parameters[k]["ci95"] is None for k in g["parameters"])


def test_stiffness_friction_scaling_is_flagged(short_runs):
    data = _explicit_loads(TRUTH)
    keys = ["vehicle.m", "vehicle.Iz", "tire.front.sigma0", "tire.rear.sigma0", "tire.front.mu", "tire.rear.mu"]
    res = identify(data, _logs(short_runs), keys)
    idf = res.identifiability
    assert res.status == -1 and idf["rank"] == 5
    (g,) = idf["degenerate"]
    assert set(g["parameters"]) == set(keys)
    assert all(abs(e - 1.0) < 0.01 for e in g["exponents"].values())


def test_seven_parameters_are_identifiable_and_recovered_from_quiet_data(short_runs):
    res = identify(TRUTH, _logs(short_runs, noise=1e-4, seed=2), bi.FIT, profile=False)
    idf = res.identifiability
    assert res.success and idf["identifiable"] and idf["rank"] == 7 and not idf["degenerate"]
    assert math.isfinite(idf["condition_number"])
    for k in bi.FIT:
        p = res.parameters[k]
        assert p["value"] == pytest.approx(bi.TRUTH[k], rel=2e-3)
        assert p["ci95"][0] < p["value"] < p["ci95"][1]
    C = np.array(idf["correlation"])
    assert np.allclose(np.diag(C), 1.0) and np.allclose(C, C.T)


# -- fits -----------------------------------------------------------------------------------


def test_bias_is_fitted(short_runs):
    res = identify(TRUTH, _logs(short_runs, noise=0.005, seed=3, bias_r=0.004), ["vehicle.Iz", "bias.r"],
                   profile=False)
    b = res.parameters["bias.r"]
    assert res.success and b["ci95"][0] <= 0.004 <= b["ci95"][1]
    assert b["value"] == pytest.approx(0.004, abs=1e-3)


def test_frequency_data_fit(tmp_path):
    cfg = st.load_config(data=TRUTH)
    fr = st.frequency_response(st.SingleTrack(cfg.params), omega=2 * np.pi * np.geomspace(0.2, 10.0, 25),
                               outputs=("r", "ay"))
    p = fr.save(tmp_path / "frequency.nc")
    guess = json.loads(json.dumps(TRUTH))
    guess["vehicle"]["Iz"] *= 1.2
    guess["tire"]["rear"]["L"] *= 0.9
    res = identify(guess, [p], ["vehicle.Iz", "tire.rear.L"], profile=False)
    assert res.success, res.message
    assert res.parameters["vehicle.Iz"]["value"] == pytest.approx(bi.TRUTH["vehicle.Iz"], rel=1e-5)
    assert res.parameters["tire.rear.L"]["value"] == pytest.approx(bi.TRUTH["tire.rear.L"], rel=1e-5)
    # the same response as a CSV of gain and phase
    f = fr.frequency
    rows = [(f[i], abs(fr.full["r"][0][i]), math.degrees(np.angle(fr.full["r"][0][i]))) for i in range(f.size)]
    csvp = _write(tmp_path / "bode.csv", "f,r_gain,r_phase", rows)
    fd = read_frequency(csvp)
    assert list(fd.channels) == ["r"] and np.allclose(fd.channels["r"], fr.full["r"][0], rtol=1e-12)
    # μ does not enter the linearization at straight running: flagged, not answered
    res3 = identify(guess, [p], ["vehicle.Iz", "tire.front.mu"])
    assert res3.status == -1 and res3.identifiability["undetermined"] == ["tire.front.mu"]
    assert "tire.front.mu alone" in res3.message and res3.parameters["vehicle.Iz"]["ci95"] is None


def test_simulate_timeseries_and_steering_wheel_are_read(tmp_path, short_runs):
    cfg = st.load_config(data=TRUTH)
    r = st.simulate(st.SingleTrack(cfg.params), t_end=1.0, inputs=(0.01, 0.0), x0=(0.0, 0.0), z0=[0.0, 0.0],
                    output_dt=0.01)
    lg = read_log(r.to_csv(tmp_path / "timeseries.csv"))
    assert set(lg.channels) == {"beta", "r"} and lg.t.size == r.t.size
    t, d, yr, _ = short_runs["step"]
    p = _write(tmp_path / "sw.csv", "t,steering_wheel,r", zip(t, 16.0 * d, yr))
    lg2 = read_log(p, steering_ratio=16.0)
    assert np.allclose(lg2.delta[:, 0], d) and list(lg2.channels) == ["r"]


# -- the command ----------------------------------------------------------------------------


def _case(tmp_path, short_runs):
    (tmp_path / "car.toml").write_text(bi.truth_config().replace("Iz = 2300.0", "Iz = 2600.0"))
    paths = {}
    for lg in _logs(short_runs, noise=0.003, seed=5):
        rows = zip(lg.t, lg.delta[:, 0], lg.channels["r"], lg.channels["ay"])
        paths[lg.source] = _write(tmp_path / f"{lg.source}.csv", "t,delta1,r,ay", rows)
    return tmp_path / "car.toml", paths


def test_command_writes_fitted_config_and_validates(tmp_path, short_runs):
    car, paths = _case(tmp_path, short_runs)
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["identify", str(car), "--data", str(paths["step"]), "--fit", "vehicle.Iz",
                                  "--validate", str(paths["multisine"]), "--out", str(out), "--json",
                                  "--no-figures"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    p = d["parameters"]["vehicle.Iz"]
    assert set(p) >= {"value", "initial", "ci95", "std"} and p["initial"] == 2600.0
    assert abs(p["value"] - 2300.0) < 4 * p["std"] and p["ci95"][0] < p["value"] < p["ci95"][1]
    assert d["validation"][0]["r"]["fit_percent"] > 95
    assert set(d["files"]) == {"fitted.toml", "identification.nc", "identification.json"}
    fitted = st.load_config(out / "fitted.toml")
    assert fitted.params.vehicle.Iz == pytest.approx(p["value"], rel=1e-5)
    back = st.IdentificationResult.load(out / "identification.nc")
    assert back.parameters["vehicle.Iz"]["value"] == p["value"] and back.status == d["status"]


def _bad(tmp_path, short_runs):
    """The seven bad inputs: (name, args, what the message names)."""
    car, paths = _case(tmp_path, short_runs)
    t, d, yr, ay = short_runs["step"]
    rows = [list(x) for x in zip(t, d, yr, ay)]
    cases = []
    cases.append(("missing column", _write(tmp_path / "m.csv", "t,delta1,yaw", [r[:3] for r in rows]), ["row 1", "`r`"]))
    bad_t = [list(r) for r in rows]
    bad_t[10][0] = bad_t[9][0]
    cases.append(("t not increasing", _write(tmp_path / "t.csv", "t,delta1,r,ay", bad_t), ["row 12", "`t`"]))
    nan = [list(r) for r in rows]
    nan[20][2] = "nan"
    cases.append(("NaN", _write(tmp_path / "n.csv", "t,delta1,r,ay", nan), ["row 22", "`r`"]))
    deg = [[r[0], math.degrees(r[1]), r[2], r[3]] for r in rows]
    cases.append(("degrees", _write(tmp_path / "d.csv", "t,delta1,r,ay", deg), ["`delta1`", "degrees"]))
    vx = [[*r, 15.0 + (3.0 if i > 250 else 0.0)] for i, r in enumerate(rows)]
    cases.append(("speed not constant", _write(tmp_path / "v.csv", "t,delta1,r,ay,vx", vx), ["row 253", "`vx`"]))
    cases.append(("short log", _write(tmp_path / "s.csv", "t,delta1,r,ay", rows[:4]), ["`t`", "time constant"]))
    return car, paths, cases


def test_bad_input_exits_2_naming_file_row_column(tmp_path, short_runs):
    car, paths, cases = _bad(tmp_path, short_runs)
    runner = CliRunner()
    for name, path, words in cases:
        out = tmp_path / f"out-{name.replace(' ', '_')}"
        r = runner.invoke(main, ["identify", str(car), "--data", str(path), "--fit", "vehicle.Iz", "--out", str(out)])
        assert r.exit_code == 2, (name, r.output)
        assert str(path) in r.output, (name, r.output)
        for w in words:
            assert w in r.output, (name, w, r.output)
        assert "Traceback" not in r.output and not out.exists(), name
    # a --fit key that is not a number of the config
    for key in ("vehicle.chi", "tire.front.pressure", "vehicle.mass"):
        r = runner.invoke(main, ["identify", str(car), "--data", str(paths["step"]), "--fit", key])
        assert r.exit_code == 2 and "`--fit`" in r.output and key in r.output, (key, r.output)


# -- the must-show recovery ---------------------------------------------------------------


@pytest.mark.slow
def test_recovery_of_seven_parameters(tmp_path):
    paths = bi.write_case(tmp_path, seed=0)
    res = identify(paths["guess"], [paths["multisine"], paths["step"]], bi.FIT, validate=[paths["sweep"]])
    assert res.success and res.identifiability["identifiable"]
    for row in bi.recovery(res):
        assert abs(row["error_%"]) < 2.0 and row["contains"], row
    assert all(v["fit_percent"] > 90 for v in res.validation[0].values() if isinstance(v, dict))


@pytest.mark.slow
def test_asymmetric_interval_is_checked_by_the_profile_likelihood():
    """Rear σ0 and L from one noisy step: wide, asymmetric Wald intervals, replaced by profile ones."""
    from singletrack.control.laws import RampStep

    model = st.SingleTrack(st.load_config(data=TRUTH).params)
    r = st.simulate(model, t_end=3.0, inputs=RampStep(0.035, 0.0, 0.1, 0.2), x0=(0.0, 0.0), z0=[0.0, 0.0],
                    rtol=1e-6, output_dt=0.01)
    ay = -(r.Fy[:, 0] + r.Fy[:, 1]) / model.params.vehicle.m
    logs = bi.noisy_logs({"step": (r.t, r.U[:, 0], r.X[:, 1], ay)}, 0, 0.05)
    res = identify(TRUTH, logs, ["tire.rear.sigma0", "tire.rear.L"])
    assert res.status == 1 and "profile-likelihood" in res.message
    for k in ("tire.rear.sigma0", "tire.rear.L"):
        p = res.parameters[k]
        assert p["interval"] == "profile" and p["ci95"][0] < p["value"] < p["ci95"][1]
        assert p["ci95"] != p["ci95_wald"]
