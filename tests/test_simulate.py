"""The simulation driver: paper case, delayed feedback, inputs, initial profiles, failures, I/O."""

import dataclasses
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from singletrack.cli import main
from singletrack.config import default_sections
from singletrack.control.laws import CallableProfile, Constant, Ramp, Sine, Step, Table
from singletrack.errors import ConfigError, SchemeError
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.results import CSV_COLUMNS, SimulationResult
from singletrack.simulation import SimulationError, simulate
from singletrack.tire.friction import CallableLaw

F_PAPER = [[2.038, -0.458], [0.0, 0.0]]


@pytest.fixture(scope="module")
def paper_run():
    return simulate(None, t_end=1.0)


def test_paper_closed_loop_case(paper_run):
    r = paper_run
    assert r.success and r.status == 0 and r.scheme == "characteristics"
    assert isinstance(r, SimulationResult)
    assert r.t[0] == 0.0 and r.t[-1] == pytest.approx(1.0) and r.t.size == 1001
    assert np.all(np.isfinite(r.X)) and np.all(np.isfinite(r.norm))
    # the equations give ≈ 10.4° (docs/discrepancies.md; the paper says < 4°)
    d1 = math.degrees(np.max(np.abs(r.U[:, 0])))
    assert 10.2 < d1 < 10.6
    assert np.all(r.U[:, 1] == 0.0)
    # the feedback is zero before δ_U and switches on with F X(0)
    j = int(round(0.02 / 1e-3))
    assert np.all(r.U[:j, 0] == 0.0)
    assert r.U[j, 0] == pytest.approx(2.038 * 0.03 + 0.458 * 0.25, rel=1e-12)
    # converges to the equilibrium
    assert r.norm[-1] < 1e-3 * r.norm[0]
    assert abs(r.X[-1, 0]) < 1e-4 and abs(r.X[-1, 1]) < 1e-3
    assert r.version and r.config["controller"]["delay"] == 0.02
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.status = 3


def test_norm_definition_at_t0(paper_run):
    """‖(X0 − X*, z0 − ẑ(·, α(X0, U(0))))‖ computed by hand (uniform z0, U(0) = 0)."""
    from singletrack.steady import steady_profile

    model = SingleTrack(paper())
    al = model.alpha(np.array([0.03, -0.25]), np.zeros(2))
    xi = np.linspace(0, 1, 20001)
    zpart = 0.0
    for ax, z0, a in zip(model.axles, (0.027, 0.033), al, strict=True):
        zpart += np.trapezoid((z0 - steady_profile(ax, a, xi)) ** 2, xi)
    expect = math.sqrt(0.03 ** 2 + 0.25 ** 2 + zpart)
    assert paper_run.norm[0] == pytest.approx(expect, rel=1e-6)


def test_hold_option_and_no_delay():
    r = simulate(None, t_end=0.03, delay_initial="hold")
    assert r.U[0, 0] == pytest.approx(2.038 * 0.03 + 0.458 * 0.25, rel=1e-12)
    r0 = simulate(None, t_end=0.03, delay=0.0)
    assert r0.U[0, 0] == pytest.approx(2.038 * 0.03 + 0.458 * 0.25, rel=1e-12)
    assert r0.success


def test_delay_not_a_multiple_of_dt_is_accurate():
    """Stage-time interpolation of the delayed state keeps the accuracy for δ_U = 0.0203 s."""
    kw = dict(t_end=0.2, delay=0.0203)
    fine = simulate(None, dt=1e-3 / 40, **kw)
    coarse = simulate(None, dt=1e-4, **kw)  # 0.0203 / 1e-4 = 203: aligned, and ...
    odd = simulate(None, dt=1.7e-4, output_dt=1.7e-4 * 10, **kw)  # not a multiple: interpolated
    s = np.max(np.abs(fine.X), axis=0)
    assert np.all(np.max(np.abs(coarse.X - fine.X), axis=0) / s < 1e-5)
    ti = odd.t
    ref = np.stack([np.interp(ti, fine.t, fine.X[:, k]) for k in range(2)], axis=1)
    # compare at common sample times only (interp of the fine run is exact there up to 1e-6)
    mask = np.isclose((ti / 1e-3) % 1.0, 0.0, atol=1e-6) | np.isclose((ti / 1e-3) % 1.0, 1.0, atol=1e-6)
    assert mask.sum() > 10
    assert np.all(np.max(np.abs(odd.X[mask] - ref[mask]), axis=0) / s < 1e-4)


def test_open_loop_at_50_diverges_as_physics():
    r = simulate(None, t_end=1.0, gain=[[0, 0], [0, 0]], delay=0.0)
    r2 = simulate(SingleTrack(paper()), t_end=1.0)  # a model alone means open loop
    assert r.success and r2.success
    assert np.allclose(r.X, r2.X)
    beta = r.X[:, 0]
    assert abs(beta[-1]) > 3 * abs(beta[0])
    assert np.all(np.diff(np.abs(beta[-200:])) > 0)  # still growing at the end
    assert np.all(r.U == 0)


def test_divergence_stops_with_status_and_keeps_results():
    r = simulate(SingleTrack(paper()), t_end=1.0, bounds=(0.06, 20.0, 50.0))
    assert r.status == -2 and not r.success
    assert "beta" in r.message and "simulation.bound_beta" in r.message and "t = " in r.message
    t_fail = float(r.message.split("t = ")[1].split(" s")[0])
    assert 0 < t_fail < 1.0
    assert r.t[-1] <= t_fail and np.all(np.abs(r.X[:, 0]) <= 0.06)
    assert np.all(np.isfinite(r.X)) and np.all(np.isfinite(r.norm))
    with pytest.raises(SimulationError) as e:
        simulate(SingleTrack(paper()), t_end=1.0, bounds=(0.06, 20.0, 50.0), throw=True)
    assert e.value.result.status == -2


def test_a_bound_given_as_none_is_the_configs_and_three_bounds_are_required():
    m = SingleTrack(paper())
    ss = default_sections(("simulation",))["simulation"]      # a model runs on the schema's defaults
    a = simulate(m, t_end=1.0, bounds=(0.06, None, None))
    b = simulate(m, t_end=1.0, bounds=(0.06, ss["bound_r"], ss["bound_z"]))
    assert a.status == -2 and np.array_equal(a.X, b.X) and a.message == b.message
    assert a.config["simulation"]["bound_r"] == ss["bound_r"]
    for bad in ((0.06, 20.0), 0.06, (0.06, 20.0, 50.0, 1.0)):
        with pytest.raises(ConfigError, match="`bounds`"):
            simulate(m, t_end=1.0, bounds=bad)


def test_non_finite_values_are_reported_never_success():
    p = paper()
    bad = CallableLaw(func=lambda a, v: np.where(np.abs(a) > 0.1, np.nan, 1.0))
    tire = dataclasses.replace(p.front, mu=bad)
    model = SingleTrack(dataclasses.replace(p, front=tire))
    r = simulate(model, t_end=0.1, gain=F_PAPER, delay=0.02)
    assert r.status == -1 and not r.success
    assert "non-finite" in r.message
    assert r.t.size > 10 and np.all(np.isfinite(r.X))


def test_python_callable_friction_matches_builtin():
    p = paper()
    law = CallableLaw(func=lambda a, v: 1.0 + 0.0 * np.asarray(a))
    tires = {k: dataclasses.replace(getattr(p, k), mu=law) for k in ("front", "rear")}
    m_py = SingleTrack(dataclasses.replace(p, **tires))
    a = simulate(m_py, t_end=0.05, gain=F_PAPER, delay=0.02)
    b = simulate(SingleTrack(p), t_end=0.05, gain=F_PAPER, delay=0.02)
    assert np.allclose(a.X, b.X, rtol=0, atol=1e-15)


@pytest.mark.parametrize("profile, check", [
    (Constant(0.01, 0.0), lambda t: np.full_like(t, 0.01)),
    (Step(0.02, 0.0, 0.0105), lambda t: np.where(t >= 0.0105, 0.02, 0.0)),
    (Sine(0.01, 0.0, 5.0, 0.002), lambda t: np.where(t > 0.002, 0.01 * np.sin(2 * np.pi * 5 * (t - 0.002)), 0.0)),
    (Ramp(0.03, 0.0, 1.0, 0.01), lambda t: 0.03 * np.clip((t - 0.01) / 0.03, 0, 1)),
    (Table.checked([0, 0.02, 0.05], [[0, 0], [0.01, 0], [-0.01, 0]]),
     lambda t: np.interp(t, [0, 0.02, 0.05], [0, 0.01, -0.01])),
    (CallableProfile(lambda t: (0.005 * t, 0.0)), lambda t: 0.005 * t),
])
def test_open_loop_profiles_are_applied(profile, check):
    r = simulate(SingleTrack(paper()), t_end=0.06, inputs=profile, output_dt=5e-4)
    assert r.success, r.message
    assert np.allclose(r.U[:, 0], check(r.t), atol=1e-14)


def test_saturation_limits_steering():
    r = simulate(None, t_end=0.1, saturation=math.radians(4.0))
    assert np.max(np.abs(r.U[:, 0])) == pytest.approx(math.radians(4.0))


def test_csv_input_file(tmp_path):
    f = tmp_path / "steer.csv"
    f.write_text("t,delta1\n0,0\n0.01,0.01\n0.1,0.01\n")
    cfg = tmp_path / "c.toml"
    cfg.write_text(f'preset = "paper"\n[input]\nkind = "csv"\nfile = "{f}"\n[controller]\ndelay = 0.0\n'
                   "gain = [[0.0, 0.0], [0.0, 0.0]]\n[simulation]\nt_end = 0.02\n")
    r = simulate(str(cfg))
    assert np.allclose(r.U[:, 0], np.interp(r.t, [0, 0.01, 0.1], [0, 0.01, 0.01]), atol=1e-15)
    f.write_text("t,delta1\n0,0\n0,1\n")
    with pytest.raises(ConfigError, match="input.file"):
        simulate(str(cfg))


@pytest.mark.parametrize("z0", ["steady", [0.0, 0.0], [[0.0, 0.01, 0.02, 0.02, 0.03], [0.0, 0.02, 0.03, 0.04, 0.04]],
                                [lambda x: 0.03 * x, lambda x: 0.02 * x]])
def test_initial_profiles(z0):
    r = simulate(None, t_end=0.01, z0=z0)
    assert r.success
    z_t0 = r.z[0]
    if isinstance(z0, str):
        assert r.norm[0] == pytest.approx(math.hypot(0.03, 0.25), rel=1e-9)  # z_δ(·, 0) = 0
    elif callable(z0[0]):
        assert np.allclose(z_t0[0], 0.03 * r.xi, atol=1e-12)
    elif np.ndim(z0[0]) == 0:
        assert np.allclose(z_t0, 0.0)


def test_bad_inputs_are_clear_errors():
    m = SingleTrack(paper())
    with pytest.raises(ConfigError, match="initial.z"):
        simulate(m, z0="flat")
    with pytest.raises(ConfigError, match="controller.gain"):
        simulate(m, gain=[[1.0, 2.0]])
    with pytest.raises(ConfigError, match="initial.beta"):
        simulate(m, x0=(np.nan, 0.0))
    with pytest.raises(ConfigError, match="simulation.t_end"):
        simulate(m, t_end=-1.0)
    with pytest.raises(SchemeError, match="Registered schemes"):
        simulate(m, scheme="spectral-magic")
    with pytest.raises(ConfigError, match="input.rate"):
        Ramp(0.1, 0.0, 0.0)


def test_poles_design_gives_the_paper_gain():
    r = simulate(None, t_end=0.03, poles=[-10.0, -15.0])
    F = np.asarray(r.config["controller"]["gain"])
    assert F[0] == pytest.approx([2.033, -0.457], abs=2e-3)


def test_cli_simulate_writes_everything(tmp_path):
    out = tmp_path / "run"
    res = CliRunner().invoke(main, ["simulate", "--preset", "paper", "--out", str(out), "--json", "--quiet",
                                    "--set", "simulation.t_end=0.05"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert d["status"] == 0 and d["t_end"] == pytest.approx(0.05)
    assert d["max_abs_delta1_deg"] == pytest.approx(10.36, abs=0.05)  # peak at t ≈ 0.04 s
    for f in ("timeseries.csv", "result.nc", "result.mat", "simulation.png"):
        assert (out / f).stat().st_size > 0
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert header.startswith("t,beta,r,delta1,delta2,Fy1,Fy2,alpha1,alpha2,norm")
    assert header.split(",") == CSV_COLUMNS
    import xarray as xr
    from scipy.io import loadmat

    ds = xr.open_dataset(out / "result.nc")
    assert ds.attrs["singletrack_version"] and "[vehicle]" in ds.attrs["config_toml"]
    assert ds.attrs["scheme"] == "characteristics" and ds.attrs["singletrack_result"] == "SimulationResult"
    assert ds["z"].dims == ("t_z", "axle", "xi") and ds["beta"].size == 51
    ds.close()
    mat = loadmat(out / "result.mat")
    assert mat["beta"].shape == (51, 1) and mat["z_front"].shape[1] == 51


def test_cli_diverged_run_writes_and_exits_1(tmp_path):
    out = tmp_path / "div"
    res = CliRunner().invoke(main, ["simulate", "--preset", "paper", "--out", str(out), "--quiet", "--set",
                                    "controller.gain=[[0.0,0.0],[0.0,0.0]]", "--set", "simulation.bound_beta=0.05"])
    assert res.exit_code == 1
    assert (out / "timeseries.csv").exists() and (out / "simulation.png").exists()


def test_cli_bad_input_is_one_paragraph(tmp_path):
    res = CliRunner().invoke(main, ["simulate", "--preset", "paper", "--out", str(tmp_path), "--set",
                                    "simulation.scheme=magic"])
    assert res.exit_code == 2
    assert "Registered schemes" in res.output and "Traceback" not in res.output
    res = CliRunner().invoke(main, ["simulate", "--preset", "paper", "--out", str(tmp_path), "--set",
                                    "simulation.scheme=upwind", "--set", "simulation.dt=1e-4"])
    assert res.exit_code == 2 and "CFL" in res.output


def test_numpy_port_of_upwind_matches_compiled():
    from benchmarks.upwind_numpy import upwind_numpy

    model = SingleTrack(paper())
    t, X = upwind_numpy(model, x0=(0.03, -0.25), z0=(0.027, 0.033), gain=F_PAPER, delay=0.02, t_end=0.002,
                        output_dt=1e-3)
    r = simulate(None, t_end=0.002, scheme="upwind")
    assert np.allclose(X, r.X, rtol=1e-12, atol=1e-15)


def test_progress_bar_on_stderr_and_schemes_listed(capsys):
    simulate(None, t_end=0.002, scheme="upwind", progress=True)
    assert "simulate" in capsys.readouterr().err
    simulate(None, t_end=0.002, scheme="upwind", progress=False)
    assert capsys.readouterr().err == ""
    res = CliRunner().invoke(main, ["schemes"])
    assert res.exit_code == 0
    for name in ("characteristics", "upwind", "dde"):
        assert name in res.output


def test_keyword_arguments_meet_the_config_ranges():
    """simulate() called from Python checks its arguments against the same range table as a config."""
    with pytest.raises(ConfigError, match="simulation.t_end"):
        simulate(None, t_end=1e308)
    with pytest.raises(ConfigError, match="simulation.nxi"):
        simulate(None, t_end=0.01, nxi=1e308)
    with pytest.raises(ConfigError, match="controller.delay"):
        simulate(None, t_end=0.01, delay=1e308)
    with pytest.raises(ConfigError, match=r"controller.gain\[0\]\[0\]"):
        simulate(None, t_end=0.01, gain=[[1e308, 0.0], [0.0, 0.0]])


def test_second_gain_row_must_vanish_without_rear_steering():
    with pytest.raises(ConfigError, match="second row"):
        simulate(None, t_end=0.01, gain=[[2.0, -0.4], [0.1, 0.0]])


def test_a_run_too_stiff_for_its_horizon_is_refused_before_allocating():
    p = paper()
    stiff = dataclasses.replace(p, vehicle=dataclasses.replace(p.vehicle, Iz=1e-5))
    with pytest.raises(SchemeError, match="cell updates"):
        simulate(stiff, t_end=1.0)
