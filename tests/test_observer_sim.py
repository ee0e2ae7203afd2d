"""The observer inside `simulate`, for every registered scheme (control.sampled).

Oracles: the state-feedback run and the reduced model's closed-form trajectory (what "the
accuracy of the reduced model" means), a modal fit of the estimation error with the full
spectrum's eigenvalues against one with the separation prediction, and the exact steady
offset that a constant sensor bias causes (H(0) = C̃: at DC the full model is the reduced one).
"""

import numpy as np
import pytest
from scipy.linalg import expm

import singletrack as st
from singletrack.config import load_config
from singletrack.control.observer import design_observer
from singletrack.errors import ConfigError
from singletrack.schemes import SCHEMES

KALMAN = dict(process_noise=[1e-4, 1e-2], measurement_noise=[1e-6, 1e-3])
X0 = np.array([0.003, -0.025])


@pytest.fixture(scope="module")
def case():
    m = st.SingleTrack(st.paper())
    red = st.reduce(m)
    return m, red, st.design(red, (-10, -15)).F


def _grid(name):
    # upwind is the paper's first-order scheme: a coarser step than its default 1e-6 s keeps it short;
    # dde steps by the patch transit time (1.8 ms), so its sensors run at 1 kHz on a 1 ms lattice
    if name == "upwind":
        return dict(dt=2e-5, t_end=0.15, output_dt=1e-4)
    if name == "dde":
        return dict(dt=1e-3, t_end=0.25, output_dt=1e-3)
    return dict(t_end=0.4, output_dt=1e-4)


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_zero_noise_exact_start_reproduces_state_feedback(case, scheme):
    m, red, F = case
    kw = dict(gain=F, x0=X0, z0="steady", scheme=scheme, **_grid(scheme))
    sf = st.simulate(m, **kw)
    ob = design_observer(m, red, ["r", "ay"], sim={"initial": "truth"}, **KALMAN)
    obs = st.simulate(m, observer=ob, **kw)
    assert sf.success and obs.success
    Xr = np.array([expm((red.A + red.G @ F) * t) @ X0 for t in sf.t])
    reduced_accuracy = np.abs(sf.X - Xr).max(axis=0)
    diff = np.abs(obs.X - sf.X).max(axis=0)
    assert np.all(diff <= reduced_accuracy), (diff, reduced_accuracy)
    assert np.all(diff > 0)  # the estimate, not X, is fed back
    np.testing.assert_array_equal(obs.X_hat[0], X0)
    assert np.abs(obs.X_hat - obs.X).max() > 0
    # without an observer the estimate columns are the state itself
    np.testing.assert_array_equal(sf.X_hat, sf.X)


def _basis(t, lams):
    cols = []
    for lam in lams:
        if lam.imag < 0:
            continue
        g = np.exp(lam.real * t)
        cols += [g] if lam.imag == 0 else [g * np.cos(lam.imag * t), g * np.sin(lam.imag * t)]
    return np.column_stack(cols)


def _misfit(t, e, lams):
    B = _basis(t, lams)
    c = np.linalg.lstsq(B, e, rcond=None)[0]
    return np.linalg.norm(B @ c - e) / np.linalg.norm(e)


@pytest.mark.parametrize("delay", [0.0, 0.02])
def test_estimation_error_decays_with_the_full_spectrum(case, delay):
    m, red, F = case
    ob = design_observer(m, red, ["r", "ay"], sim={"initial": [1e-3, 5e-3]}, **KALMAN)
    res = st.simulate(m, t_end=0.8, gain=F, delay=delay, observer=ob, x0=[0.0, 0.0], z0=[0.0, 0.0], output_dt=1e-4)
    sp = st.spectrum(m, gain=F, delay=delay, observer=ob, count=8)
    full = [lam for lam in sp.eigenvalues if lam.real > -150]
    sel = res.t >= 0.05 + delay
    t, E = res.t[sel], (res.X_hat - res.X)[sel]
    for j in range(2):
        mf, ms = _misfit(t, E[:, j], full), _misfit(t, E[:, j], sp.reduced_eigenvalues)
        assert mf < 1e-2 and mf < ms / 3, (j, mf, ms)


def test_sensor_bias_gives_the_exact_steady_offset(case):
    m, red, F = case
    b = 1e-7  # rad/s on the gyro (small: the tire curve is linear to ~σ̄0|α|/3 relative)
    ob = design_observer(m, red, ["r", "ay"], sim={"initial": "equilibrium", "bias": [b, 0.0], "sample_rate": 200.0},
                         **KALMAN)
    res = st.simulate(m, t_end=3.0, gain=F, observer=ob, x0=[0.0, 0.0], z0=[0.0, 0.0])
    assert res.success and res.config["observer"]["period"] == pytest.approx(5e-3)
    # steady state of plant + observer (u = F x̂, y = C x + D u + bias): linear equations
    A, B, L, C = ob.A, ob.B, ob.L, ob.C
    M = np.block([[A, B @ F], [L @ C, A + B @ F - L @ C]])
    rhs = -np.concatenate([np.zeros(2), L @ np.array([b, 0.0])])
    xs = np.linalg.solve(M, rhs)
    np.testing.assert_allclose(res.X[-1], xs[:2], rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(res.X_hat[-1], xs[2:], rtol=1e-5, atol=1e-12)
    # sample-and-hold: the estimate changes only at the sensor times (every 5 ms)
    changes = np.flatnonzero(np.any(np.diff(res.X_hat, axis=0) != 0, axis=1)) + 1
    np.testing.assert_allclose(np.round(res.t[changes] / 5e-3), res.t[changes] / 5e-3, atol=1e-6)


def test_sensor_noise_is_seeded(case):
    m, red, F = case
    runs = []
    for seed in (1, 1, 2):
        ob = design_observer(m, red, ["r", "ay"], sim={"noise": [1e-3, 0.05], "seed": seed}, **KALMAN)
        runs.append(st.simulate(m, t_end=0.2, gain=F, observer=ob, x0=X0, z0="steady"))
    np.testing.assert_array_equal(runs[0].X_hat, runs[1].X_hat)
    assert np.abs(runs[0].X_hat - runs[2].X_hat).max() > 0
    assert runs[0].config["observer"]["noise"] == [1e-3, 0.05]


def test_observer_from_config_and_csv_columns(tmp_path):
    cfg = load_config(preset="paper", overrides=['observer.outputs=["r"]', "observer.poles=[-20, -25]",
                                                 "simulation.t_end=0.1", 'observer.initial="truth"'])
    res = st.simulate(cfg)
    assert res.success and res.config["observer"]["method"] == "ackermann"
    res.to_csv(tmp_path / "ts.csv")
    header = (tmp_path / "ts.csv").read_text().splitlines()[0].split(",")
    assert header[:10] == ["t", "beta", "r", "delta1", "delta2", "Fy1", "Fy2", "alpha1", "alpha2", "norm"]
    assert header[-4:] == ["beta_hat", "r_hat", "error_beta", "error_r"]
    ds = res.to_xarray()
    assert ds["error_beta"].attrs["units"] == "rad"
    # simulate(observer=False) ignores the table
    assert np.array_equal(st.simulate(cfg, observer=False).X_hat, st.simulate(cfg, observer=False).X)


def test_simulation_observer_errors(case):
    m, red, _ = case
    ob = design_observer(m, red, ["r"], poles=[-20, -25])
    with pytest.raises(ConfigError, match="together with a controller"):
        st.simulate(m, t_end=0.1, observer=ob)
    ob3 = design_observer(m, red, ["r"], poles=[-20, -25], sim={"sample_rate": 300.0})
    with pytest.raises(ConfigError) as e:
        st.simulate(m, t_end=0.1, gain=[[2.0, -0.45], [0, 0]], observer=ob3)
    assert e.value.path == "observer.sample_rate"
    with pytest.raises(ConfigError) as e:
        load_config(preset="paper", overrides=['observer.outputs=["r"]', "observer.poles=[-20, -25]",
                                                "observer.noise=[0.1, 0.1]"])["observer"]
        from singletrack.control.observer import observer_from_section

        cfg = load_config(preset="paper", overrides=['observer.outputs=["r"]', "observer.poles=[-20, -25]",
                                                      "observer.noise=[0.1, 0.1]"])
        observer_from_section(cfg["observer"], m, red)
    assert e.value.path == "observer.noise"


def test_distributed_estimate_is_the_steady_profile_at_the_estimated_slip(case):
    from singletrack.control.distributed import distributed_estimate

    m, red, F = case
    sf = st.simulate(m, t_end=0.2, gain=F, x0=X0, z0=[0.0, 0.0])
    d = distributed_estimate(sf, m)
    # without an observer X̂ = X: the estimate is the quasi-static profile, its error the norm of z_δ
    np.testing.assert_array_equal(d["error_observer"], d["error_quasi_static"])
    zd = np.sqrt(np.trapezoid(sf.z_delta ** 2, sf.xi, axis=-1))
    sc = np.sqrt(np.trapezoid(sf.z ** 2, sf.xi, axis=-1)).max(axis=0)
    # (z − ẑ cancels: the kernel and numpy evaluate ẑ with different rounding)
    np.testing.assert_allclose(d["error_quasi_static"], zd / sc, rtol=1e-8, atol=1e-13)
    ob = design_observer(m, red, ["r", "ay"], sim={"initial": "equilibrium"}, **KALMAN)
    res = st.simulate(m, t_end=1.5, gain=F, observer=ob, x0=X0, z0="steady")
    d = distributed_estimate(res, m)
    e = np.asarray(d["error_observer"])
    assert e[0].max() > 10 * e[-1].max()  # wrong at the start (X̂(0) = 0), exact in the steady state
    np.testing.assert_allclose(d["Fy_hat"][-1], d["Fy"][-1], rtol=1e-2, atol=1e-2)


# --- a diverging estimate stops the run, for every scheme -------------------------------------

YAW_ONLY = dict(outputs=["r"], poles=[-20, -25])


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_diverging_estimate_stops_the_run(case, scheme):
    # the yaw-rate-only observer at 50 m/s from a state with a bristle offset: its sideslip estimate
    # runs away (to ~1e14 rad in 1 s on the quasi-static model) while the true state stays small
    from singletrack import layout

    m, red, F = case
    from singletrack.config import default_sections

    ob = design_observer(m, red, YAW_ONLY["outputs"], poles=YAW_ONLY["poles"], sim={"initial": "equilibrium"})
    bz = default_sections(("simulation",))["simulation"]["bound_z"]
    grid = {"upwind": dict(dt=2e-5), "dde": dict(dt=1e-3)}.get(scheme, {})
    bound = 0.5  # rad: the state stays ~100x below it, the estimate crosses it at ~0.12 s
    res = st.simulate(m, gain=F, x0=X0, z0=[0.0027, 0.0033], scheme=scheme, t_end=0.25, output_dt=1e-3,
                      observer=ob, bounds=(bound, 20.0, bz), **grid)
    assert res.status == layout.STATUS_BOUND and not res.success, res.message
    assert "beta_hat" in res.message and "simulation.bound_beta" in res.message
    assert res.t[-1] < 0.25
    assert np.abs(res.X_hat[:, 0]).max() <= bound  # the rows kept were fed back with bounded estimates
    assert np.abs(res.X[:, 0]).max() < bound / 20  # the state itself is far from its bound
    t_stop = float(res.message.split("t = ")[1].split(" s")[0])
    assert res.t[-1] < t_stop <= res.t[-1] + 1e-3 + 1e-9  # stopped at the sensor time after the last row


def test_initial_estimate_beyond_the_bounds_is_refused(case):
    m, red, F = case
    ob = design_observer(m, red, ["r"], poles=[-20, -25], sim={"initial": [2.0, 0.0]})
    with pytest.raises(ConfigError) as e:
        st.simulate(m, t_end=0.1, gain=F, observer=ob)
    assert e.value.path == "observer.initial" and "bound_beta" in str(e.value)


# --- the observer on the quasi-static model (the reduced model in time) -----------------------


def test_quasi_static_observer_reproduces_state_feedback_to_the_nonlinearity(case):
    # zero noise, x̂(0) = X(0): observer and state feedback differ only by the nonlinearity of F̂
    # (the observer is linear) and the sampling; shrinking X(0) makes the linearization exact
    m, red, F = case
    ob = design_observer(m, red, ["r"], poles=[-20, -25], sim={"initial": "truth"})
    rel = []
    for eps in (1.0, 0.5, 0.25):
        kw = dict(gain=F, x0=eps * X0, scheme="quasi-static", t_end=0.3, output_dt=1e-4)
        sf, obs = st.simulate(m, **kw), st.simulate(m, observer=ob, **kw)
        assert sf.success and obs.success and obs.grid["dt"] == pytest.approx(1e-4)  # on the sensor lattice
        np.testing.assert_array_equal(obs.X_hat[0], eps * X0)
        rel.append(np.abs(obs.X - sf.X).max(axis=0) / np.abs(sf.X).max(axis=0))
    rel = np.array(rel)
    assert np.all(rel > 0)
    assert np.all(rel[1:] < rel[:-1] / 1.8), rel  # → 0 (order ≥ 1 in the amplitude, the α|α| term of F̂)
    assert np.all(rel[-1] < 0.1), rel


def test_quasi_static_estimation_error_decays_at_the_separation_prediction(case):
    # on the linearization the error obeys e' = (Ã₁ − L C_y) e whatever the controller does: the
    # reduced separation prediction's observer poles; the controller's modes do not fit it
    m, red, F = case
    errs = []
    for eps in (1.0, 0.25):
        e0 = eps * np.array([1e-4, 5e-4])
        ob = design_observer(m, red, ["r"], poles=[-20, -25], sim={"initial": e0.tolist()})
        res = st.simulate(m, gain=F, x0=[0.0, 0.0], scheme="quasi-static", t_end=0.3, output_dt=1e-4, observer=ob)
        assert res.success
        E = res.X_hat - res.X
        sep = np.array([expm(ob.error_matrix * t) @ e0 for t in res.t])
        ctl = np.array([expm((red.A + red.G @ F) * t) @ e0 for t in res.t])
        scale = np.abs(sep).max(axis=0)
        errs.append(np.abs(E - sep).max(axis=0) / scale)
        assert np.all(np.abs(E - ctl).max(axis=0) / scale > 0.5)
    sp = st.spectrum(m, gain=F, observer=ob, count=2)
    pred = np.sort_complex(sp.reduced_eigenvalues)
    for lam in np.linalg.eigvals(ob.error_matrix):
        assert np.min(np.abs(pred - lam)) < 1e-8 * abs(lam)
    errs = np.array(errs)
    assert np.all(errs[0] < 0.05) and np.all(errs[1] < errs[0] / 2), errs


def test_observer_figure_only_for_a_run_with_an_observer(tmp_path):
    """The resolved config always holds an [observer] table: observer.png only when one ran."""
    import singletrack as st

    plain = st.simulate(None, t_end=0.05)
    assert not plain.had_observer
    assert "observer.png" not in {p.name for p in plain.export(tmp_path / "plain")}
    cfg = st.load_config(preset="paper", overrides=['observer.outputs=["r"]', "observer.poles=[-20.0, -25.0]",
                                                    "simulation.t_end=0.05"])
    fed = st.simulate(cfg)
    assert fed.had_observer
    assert "observer.png" in {p.name for p in fed.export(tmp_path / "fed")}


def test_simulate_command_writes_no_observer_png_without_an_observer(tmp_path):
    """Seen from outside: ``simulate --out`` wrote observer.png ("None on") for every run, the resolved
    config always holding an ``[observer]`` table. (With an observer it is written:
    `test_observer_figure_only_for_a_run_with_an_observer`.)"""
    from click.testing import CliRunner

    from singletrack.cli import main

    r = CliRunner().invoke(main, ["simulate", "--set", "simulation.t_end=0.05", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "simulation.png").is_file() and not (tmp_path / "observer.png").exists()
