"""The command line: JSON contracts of docs/interfaces.md and clean errors for bad input."""

import json
import math
import subprocess
import sys

import pytest
from click.testing import CliRunner

from singletrack.cli import main

from .test_reduced import uncontrollable_params


def run(*args, ok=True):
    r = CliRunner().invoke(main, list(args))
    if ok:
        assert r.exit_code == 0, r.output
    return r


def test_analyze_paper_json():
    d = json.loads(run("analyze", "--preset", "paper", "--json").stdout)
    assert d["cornering_stiffness"] == pytest.approx([70224.0, 90061.2], rel=1e-12)
    assert d["reduced"]["tau_X"] == pytest.approx(2.98, abs=0.005)
    assert d["critical_speed"] == pytest.approx(58.3, abs=0.05)
    assert d["understeer_index"] == pytest.approx(1.092, abs=5e-4)
    assert d["tau_z"] == pytest.approx(0.002)
    assert d["ratio_tau_z_tau_X"] == pytest.approx(6.7e-4, abs=1e-5)
    assert d["reduced"]["hurwitz"] is True
    assert len(d["reduced"]["eigenvalues"]) == 2 and len(d["reduced"]["eigenvalues"][0]) == 2
    assert all(d["assumptions"][k]["holds"] for k in ("ODEf", "ODEf2", "differ", "stabilizability"))
    assert "omega" in d["assumptions"]["ODEf"] and "L_Sigma" in d["assumptions"]["ODEf2"]
    assert d["assumptions"]["stabilizability"]["controllability_rank"] == 2
    for k in ("A", "G"):
        assert len(d["reduced"][k]) == 2


def test_analyze_understeer_has_no_critical_speed():
    d = json.loads(run("analyze", "--set", "tire.rear.sigma0=400", "--json").stdout)
    assert d["critical_speed"] is None and d["understeer_index"] < 1


def test_analyze_human_readable_and_operating_point():
    r = run("analyze", "--lateral-acceleration", "3")
    assert "cornering stiffness" in r.stdout
    d = json.loads(run("analyze", "--yaw-rate", "0.05", "--json").stdout)
    assert d["equilibrium"]["r"] == pytest.approx(0.05)
    assert d["cornering_stiffness"][0] < 70224.0


def test_design_paper_json():
    d = json.loads(run("design", "--preset", "paper", "--poles", "-10", "-15", "--json").stdout)
    F = d["F"]
    assert F[0] == pytest.approx([2.033, -0.457], abs=5e-4) and F[1] == [0.0, 0.0]
    eig = sorted(e[0] for e in d["closed_loop_eigenvalues"])
    assert eig == pytest.approx([-15, -10], abs=1e-9)
    assert d["ratio_tau_z_tau_X_closed"] == pytest.approx(0.02, rel=1e-9)
    assert d["tau_X_closed"] == pytest.approx(0.1)


def test_steady_json():
    d = json.loads(run("steady", "--alpha", "0", "0.01", "-0.05", "--json").stdout)
    assert d["alpha"] == [0.0, 0.01, -0.05]
    assert d["C_front"][0] == pytest.approx(70224.0) and d["C_rear"][0] == pytest.approx(90061.2)
    assert d["Fy_front"][2] < 0 < d["Fy_rear"][1]


def test_steady_plot(tmp_path):
    run("steady", "--alpha", "0.05", "--out", str(tmp_path))
    assert (tmp_path / "steady.png").stat().st_size > 10_000


def test_config_prints_loadable_file(tmp_path):
    text = run("config", "--preset", "paper").stdout
    f = tmp_path / "paper.toml"
    f.write_text(text)
    d = json.loads(run("analyze", str(f), "--json").stdout)
    assert d["cornering_stiffness"] == pytest.approx([70224.0, 90061.2])


BAD = [
    (["--set", "vehicle.m=0"], "vehicle.m"),
    (["--set", "vehicle.m=-5"], "vehicle.m"),
    (["--set", "tire.front.L=0"], "tire.front.L"),
    (["--set", "vehicle.vx=-1"], "vehicle.vx"),
    (["--set", "tire.rear.phi=1.5"], "tire.rear.phi"),
    (["--set", "tire.front.phi=0"], "tire.front.phi"),
    (["--set", "tire.front.sigma1=0.01"], "tire.front.sigma1"),
    (["--set", "vehicle.m=nan"], "vehicle.m"),
    (["--set", "vehicle.m=heavy"], "vehicle.m"),
    (["--set", "vehicle.mas=1"], "vehicle.mas"),
    (["--set", "tire.front.pressure=\"table\"", "--set", "tire.front.pressure_xi=[0, 0.5, 0.7, 1]",
      "--set", "tire.front.pressure_p=[2, 2, 2, 2]"], "tire.front.pressure"),
]


@pytest.mark.parametrize("args,path", BAD, ids=[b[1] + str(i) for i, b in enumerate(BAD)])
def test_bad_input_is_one_paragraph_no_traceback(args, path):
    r = run("analyze", *args, "--json", ok=False)
    assert r.exit_code == 2
    err = r.stderr
    assert f"`{path}`" in err and "expected" in err
    assert "Traceback" not in err and "\n" not in err.strip()


def test_uncontrollable_poles_error(tmp_path):
    p = uncontrollable_params()
    r = run("design", "--set", f"vehicle.Iz={p.vehicle.Iz}", "--set", f"vehicle.vx={p.vehicle.vx!r}",
            "--poles", "-10", "-15", "--json", ok=False)
    assert r.exit_code == 2
    assert "not controllable" in r.stderr and "Traceback" not in r.stderr


def test_real_executable_no_traceback():
    """The installed console script, in a real process, on a bad config."""
    exe = [sys.executable, "-m", "singletrack.cli"]
    p = subprocess.run(exe + ["analyze", "--set", "tire.front.L=-1", "--json"], capture_output=True, text=True)
    assert p.returncode == 2
    assert "tire.front.L" in p.stderr and "-1" in p.stderr and "> 0" in p.stderr
    assert "Traceback" not in p.stderr
    assert p.stdout == ""


def test_json_has_no_nan():
    out = run("analyze", "--set", "tire.rear.sigma0=400", "--json").stdout
    assert "NaN" not in out and "Infinity" not in out
    assert math.isfinite(json.loads(out)["tau_z"])


@pytest.mark.parametrize("args,words", [
    (["analyze", "--delta1", "nan"], "finite"),
    (["design", "--poles", "-10", "10"], "negative real part"),
    (["design", "--poles", "-10", "-15", "--lateral-acceleration", "30"], "not an equilibrium"),
])
def test_cli_option_errors(args, words):
    r = run(*args, ok=False)
    assert r.exit_code == 2, r.output
    assert words in r.stderr and "Traceback" not in r.stderr
