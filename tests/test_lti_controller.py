"""Any LTI output-feedback controller around the exact ODE-PDE (docs/controllers.md).

Oracles: a static controller δU = F(β, r) is the state feedback (spectrum, delay margin,
frequency response, to round-off); the observer-based compensator written as a controller has
the observer route's spectrum without delay (1e-10); the two spectral routes agree with each
other under delay; the sampled controller of the simulation tends to the continuous loop
(route-1 matrix, integrated exactly) at first order in its period, on every scheme; and the bad
inputs name their key.
"""

import json

import numpy as np
import pytest
from click.testing import CliRunner

import singletrack as st
from singletrack.cli import main
from singletrack.config import load_config
from singletrack.control.lti import LTIController, load_controller, lti_controller, observer_compensator
from singletrack.control.observer import design_observer
from singletrack.errors import ConfigError
from singletrack.spectra.characteristic import newton_root
from singletrack.spectra.dynamic import dynamic_loop
from singletrack.spectra.observed import observed_loop

KALMAN = dict(process_noise=[1e-4, 1e-2], measurement_noise=[1e-6, 1e-3])


def _static(F):
    return lti_controller(D=F, inputs=["beta", "r"], outputs=["delta1", "delta2"])


# ------------------------------------------------------------------------------------------
# oracles: the state feedback and the observer route
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("delay", [0.0, 0.02])
def test_static_controller_of_beta_and_r_is_the_state_feedback(case50, delay):
    m, _, F = case50
    a = st.spectrum(m, controller=_static(F), delay=delay, count=4)
    b = st.spectrum(m, gain=F, delay=delay, count=4)
    assert a.certified and b.certified
    np.testing.assert_allclose(a.eigenvalues, b.eigenvalues, rtol=1e-12)
    w = np.geomspace(0.1, 300.0, 40)
    fa = st.frequency_response(m, omega=w, controller=_static(F), delay=delay)
    fb = st.frequency_response(m, omega=w, gain=F, delay=delay)
    assert fa.loop == "closed" and fa.to_dict()["controller"]["order"] == 0
    for o in fa.outputs:
        scale = np.abs(fb.full[o]).max()
        np.testing.assert_allclose(fa.full[o], fb.full[o], rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(fa.reduced[o], fb.reduced[o], rtol=0, atol=1e-12 * np.abs(fb.reduced[o]).max())


def test_static_controller_has_the_state_feedbacks_delay_margins(case50):
    m, _, F = case50
    a = st.delay_margin(m, controller=_static(F))
    b = st.delay_margin(m, gain=F)
    assert a.verified and b.verified
    assert a.delay_margin == pytest.approx(b.delay_margin, rel=1e-10)
    assert a.reduced_delay_margin == pytest.approx(b.reduced_delay_margin, rel=1e-10)


@pytest.mark.parametrize("outs, kw", [(["r"], dict(poles=[-20, -25])), (["r", "ay"], KALMAN)])
def test_observer_compensator_gives_the_observer_routes_spectrum(case50, outs, kw):
    m, red, F = case50
    ob = design_observer(m, red, outs, **kw)
    K = observer_compensator(ob, F)
    assert K.order == 2 and K.inputs == tuple(outs)
    ol = observed_loop(st.linearize(m, gain=F), ob)
    dl = dynamic_loop(st.linearize(m), K)
    s = np.array([0.3 + 2j, -5 + 40j, 1 + 0.5j, -20 + 300j])
    np.testing.assert_allclose(dl.chi(s), ol.chi(s), rtol=1e-12)
    a = st.spectrum(m, controller=K, count=5)
    b = st.spectrum(m, gain=F, observer=ob, count=5)
    assert a.certified and b.certified
    rel = np.abs(a.eigenvalues - b.eigenvalues) / np.abs(b.eigenvalues)
    assert np.max(rel) < 1e-10, rel
    np.testing.assert_allclose(np.sort_complex(dl.reduced_eigenvalues()),
                               np.sort_complex(ol.reduced_eigenvalues()), rtol=1e-10)


def test_two_routes_agree_with_delay_and_the_margin_is_verified(case50):
    m, red, F = case50
    K = observer_compensator(design_observer(m, red, ["r", "ay"], **KALMAN), F)
    sp = st.spectrum(m, controller=K, delay=0.02, count=4)
    assert sp.stable and sp.certified and np.all(sp.polished[:4])
    fine = dynamic_loop(st.linearize(m), K, 0.02).discrete_eigenvalues(44, 36)
    for lam in sp.eigenvalues[:4]:
        assert np.min(np.abs(fine - lam)) / abs(lam) < 1e-9
    dm = st.delay_margin(m, controller=K)
    assert dm.verified and 0.02 < dm.delay_margin < 0.05
    # at the margin a root sits on the imaginary axis
    root, conv, _ = newton_root(dynamic_loop(st.linearize(m), K, dm.delay_margin).chi,
                                np.array([1j * dm.crossing_frequency]), scale=1.0)
    assert conv[0] and abs(root[0].real) < 1e-8 * dm.crossing_frequency


# ------------------------------------------------------------------------------------------
# simulation: the sampled controller on every scheme, against the continuous loop
# ------------------------------------------------------------------------------------------


def _linear_reference(m, K, delay, a, ts):
    from scipy.linalg import expm

    A = dynamic_loop(st.linearize(m), K, delay).matrix(40, 24)
    x = np.zeros(A.shape[0])
    x[0] = a
    E = expm(A * (ts[1] - ts[0]))
    out = [x]
    for _ in ts[1:]:
        out.append(E @ out[-1])
    return np.array(out)[:, :2]


def test_sampled_controller_tends_to_the_continuous_loop_at_first_order(case50):
    m, red, F = case50
    K = observer_compensator(design_observer(m, red, ["r", "ay"], **KALMAN), F)
    a, d, t_end = 1e-4, 0.02, 0.3
    ts = np.arange(0.0, t_end + 1e-12, 0.01)
    ref = _linear_reference(m, K, d, a, ts)
    errs = []
    for T in (2e-3, 1e-3, 5e-4):
        r = st.simulate(m, t_end=t_end, controller=K, delay=d, x0=[a, 0.0], z0=[0, 0], output_dt=T, dt=1e-4)
        assert r.success, r.message
        errs.append(np.max(np.abs(r.X[np.searchsorted(r.t, ts - 1e-12)] - ref)) / a)
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 0.8) & (orders < 1.5)), (errs, orders)


def _sampled_reference(m, K, delay, a, T, t_end, n=56):
    """The sampled loop integrated exactly on the linear collocation: the plant's ZOH over each
    period with the held command, the controller's ZOH with the held reading (as the driver runs it)."""
    from scipy.linalg import expm

    from singletrack.control.observer import output_split
    from singletrack.spectra.collocation import plant_io

    CX, CF = output_split(K.inputs, m.params.vehicle.m)
    A, B, Cp, Dp = plant_io(st.linearize(m), CX, CF, n)
    N, nk, ny = A.shape[0], K.order, len(K.inputs)

    def zoh(a_, b_):
        M = np.zeros((a_.shape[0] + b_.shape[1],) * 2)
        M[:a_.shape[0], :a_.shape[0]], M[:a_.shape[0], a_.shape[0]:] = a_, b_
        E = expm(M * T)
        return E[:a_.shape[0], :a_.shape[0]], E[:a_.shape[0], a_.shape[0]:]

    Pp, Gp = zoh(A, B)
    Pk, Gk = zoh(K.A, K.B)
    p, xk, U, cmds, X = np.zeros(N), np.zeros(nk), np.zeros(2), [], []
    p[0] = a
    X.append(p[:2].copy())
    dlag = int(round(delay / T))
    for k in range(int(round(t_end / T))):
        y = Cp @ p + Dp @ U
        cmds.append(K.C @ xk + K.D @ y)
        xk = Pk @ xk + Gk @ y
        p = Pp @ p + Gp @ U
        X.append(p[:2].copy())
        j = min(k, k + 1 - dlag)
        U = cmds[j] if j >= 0 else np.zeros(2)
    assert ny == len(K.inputs)
    return np.array(X)


def test_schemes_integrate_the_sampled_loop_as_its_exact_linear_integration(case50):
    m, red, F = case50
    K = observer_compensator(design_observer(m, red, ["r", "ay"], **KALMAN), F)
    a, d, T, t_end = 1e-6, 0.02, 1e-3, 0.3
    ref = _sampled_reference(m, K, d, a, T, t_end)
    kw = dict(t_end=t_end, controller=K, delay=d, x0=[a, 0.0], z0=[0, 0], output_dt=T)
    # characteristics: the command's jumps are untracked kinks of z (quadrature across them);
    # dde restarts at the kinks one transit after each sample
    for scheme, tol in (("characteristics", 5e-4), ("dde", 1e-4)):
        r = st.simulate(m, scheme=scheme, **kw)
        assert r.success and r.config["controller"]["statespace"]["order"] == 2
        assert np.any(r.U[:, 0] != 0)
        err = np.max(np.abs(r.X - ref)) / a
        assert err < tol, (scheme, err)
    # the feedback is the controller's: without it the loop is the open one
    open_ = st.simulate(m, t_end=t_end, x0=[a, 0.0], z0=[0, 0])
    assert np.max(np.abs(open_.X - ref)) / a > 1e-2


# ------------------------------------------------------------------------------------------
# files, config, CLI and bad input
# ------------------------------------------------------------------------------------------


def test_file_round_trip_npz_and_mat(case50, tmp_path):
    import scipy.io

    m, red, F = case50
    K = observer_compensator(design_observer(m, red, ["r"], poles=[-20, -25]), F)
    p = K.save(tmp_path / "K.npz")
    back = load_controller(p)
    for name in "ABCD":
        np.testing.assert_array_equal(getattr(back, name), getattr(K, name))
    assert back.inputs == ("r",) and back.outputs == ("delta1", "delta2")
    scipy.io.savemat(tmp_path / "K.mat", {"A": K.A, "B": K.B, "C": K.C[:1], "D": K.D[:1],
                                          "inputs": np.array(["r"], dtype=object),
                                          "outputs": np.array(["delta1"], dtype=object)})
    km = load_controller(tmp_path / "K.mat")
    assert km.outputs == ("delta1",) and np.all(km.C[1] == 0)
    ss = km.statespace()
    assert ss.input_labels == ["r"] and ss.output_labels == ["delta1"]
    assert isinstance(lti_controller(ss), LTIController)
    back_mat = load_controller(K.save(tmp_path / "K2.mat"))
    for name in "ABCD":
        np.testing.assert_array_equal(getattr(back_mat, name), getattr(K, name))
    assert back_mat.inputs == K.inputs and back_mat.outputs == K.outputs


def _write(tmp_path, K, name="K.npz", **over):
    ch = list(K.channels)
    arrays = {"A": K.A, "B": K.B, "C": K.C[ch], "D": K.D[ch], "inputs": np.array(K.inputs),
              "outputs": np.array(K.outputs)}
    arrays.update(over)
    np.savez(tmp_path / name, **arrays)
    return tmp_path / name


def test_config_statespace_replaces_the_presets_gain_and_runs_in_spectrum(case50, tmp_path):
    m, red, F = case50
    K = observer_compensator(design_observer(m, red, ["r", "ay"], **KALMAN), F)
    _write(tmp_path, K)
    (tmp_path / "c.toml").write_text('preset = "paper"\n[controller]\nstatespace = "K.npz"\ndelay = 0.02\n')
    cfg = load_config(tmp_path / "c.toml")
    assert "gain" not in cfg["controller"] and cfg["controller"]["statespace"] == str(tmp_path / "K.npz")
    res = CliRunner().invoke(main, ["spectrum", str(tmp_path / "c.toml"), "--json", "--count", "3"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert d["loop"] == "closed" and d["gain_source"] == "controller.statespace"
    assert "K(s) of order 2" in d["loop_text"] and d["delay"] == 0.02
    want = st.spectrum(m, controller=K, delay=0.02, count=3)
    np.testing.assert_allclose([complex(*e) for e in d["eigenvalues"]], want.eigenvalues, rtol=1e-12)
    # commands whose analysis takes a state feedback only say so
    res = CliRunner().invoke(main, ["basin", str(tmp_path / "c.toml"), "--closed-loop", "--json"])
    assert res.exit_code == 2 and "controller.statespace" in res.output


def test_bad_controller_files_exit_2_naming_the_key(case50, tmp_path):
    m, red, F = case50
    K = observer_compensator(design_observer(m, red, ["r"], poles=[-20, -25]), F)
    cases = {
        "dims.npz": dict(B=np.zeros((2, 2))),                 # B has two columns, inputs one name
        "names.npz": dict(inputs=np.array(["yaw"])),           # not an output of the model
        "pickle.npz": dict(inputs=np.array(["r"], dtype=object)),
    }
    for name, over in cases.items():
        _write(tmp_path, K, name, **over)
        (tmp_path / "c.toml").write_text(f'preset = "paper"\n[controller]\nstatespace = "{name}"\n')
        res = CliRunner().invoke(main, ["spectrum", str(tmp_path / "c.toml"), "--json"])
        assert res.exit_code == 2, (name, res.output)
        assert "controller.statespace" in res.output and "Traceback" not in res.output, res.output
    (tmp_path / "both.toml").write_text('preset = "paper"\n[controller]\nstatespace = "dims.npz"\n'
                                        'gain = [[0.1, 0.0], [0.0, 0.0]]\n')
    res = CliRunner().invoke(main, ["spectrum", str(tmp_path / "both.toml")])
    assert res.exit_code == 2 and "statespace" in res.output and "not both" in res.output
    # δ2 on a car without rear steering (χ = 0)
    _write(tmp_path, K, "rear.npz", C=np.array([[0.0, 0.0], [1.0, 0.0]]), D=np.zeros((2, 1)))
    (tmp_path / "rear.toml").write_text('preset = "paper"\n[vehicle]\nchi = 0\n[controller]\nstatespace = "rear.npz"\n')
    res = CliRunner().invoke(main, ["spectrum", str(tmp_path / "rear.toml")])
    assert res.exit_code == 2 and "rear steering" in res.output


def test_matrix_checks_name_the_matrix_and_the_shape():
    with pytest.raises(ConfigError, match=r"controller\.B.*shape \[2, 1\]"):
        lti_controller(A=np.eye(2), B=np.ones((2, 2)), C=np.ones((1, 2)), D=np.zeros((1, 1)), inputs=["r"])
    with pytest.raises(ConfigError, match="inputs"):
        lti_controller(A=np.eye(2), B=np.ones((2, 1)), C=np.ones((1, 2)), D=np.zeros((1, 1)))
    with pytest.raises(ConfigError, match="finite"):
        lti_controller(D=[[np.nan]], inputs=["r"])
    with pytest.raises(ConfigError, match="controller alone"):
        st.spectrum(st.paper(), gain=[[0.01, 0.0], [0.0, 0.0]], controller=lti_controller(D=[[0.1]], inputs=["r"]))


def test_simulate_and_frequency_commands_run_the_configs_controller(case50, tmp_path):
    m, red, F = case50
    K = observer_compensator(design_observer(m, red, ["r", "ay"], **KALMAN), F)
    _write(tmp_path, K)
    (tmp_path / "c.toml").write_text('preset = "paper"\n[controller]\nstatespace = "K.npz"\ndelay = 0.02\n'
                                     '[simulation]\nt_end = 0.2\n')
    res = CliRunner().invoke(main, ["simulate", str(tmp_path / "c.toml"), "--json", "--no-plot",
                                    "--out", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert d["loop"] == "closed" and "dynamic controller" in d["loop_text"]
    res = CliRunner().invoke(main, ["frequency", str(tmp_path / "c.toml"), "--json", "--omega", "1", "10"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    want = st.frequency_response(m, omega=[1.0, 10.0], controller=K, delay=0.02)
    assert d["loop"] == "closed" and d["controller"]["order"] == 2
    np.testing.assert_allclose(complex(*d["outputs"]["r"]["full"][1]), want.full["r"][0, 1], rtol=1e-12)


def test_figure_titles_name_the_dynamic_controller(case50):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from singletrack.plotting.frequency import plot_bode
    from singletrack.plotting.spectrum import plot_spectrum

    m, red, F = case50
    K = observer_compensator(design_observer(m, red, ["r"], poles=[-20, -25]), F)
    for fig in (plot_spectrum(st.spectrum(m, controller=K, count=3)),
                plot_bode(st.frequency_response(m, omega=np.geomspace(1.0, 100.0, 20), controller=K))):
        title = fig.get_suptitle().replace("\n", " ")
        assert "dynamic controller (K(s) of order 2" in title and "open loop" not in title, title
        plt.close(fig)


def test_every_registered_scheme_runs_a_dynamic_controller(case50):
    from singletrack.schemes import SCHEMES

    m, red, F = case50
    K = observer_compensator(design_observer(m, red, ["r", "ay"], **KALMAN), F)
    for name in SCHEMES:
        r = st.simulate(m, scheme=name, t_end=0.04, controller=K, delay=0.02, x0=[0.01, 0.0], z0=[0, 0])
        assert r.success, (name, r.message)
        late = r.t > 0.0215
        assert np.all(r.U[r.t < 0.02, 0] == 0) and np.all(r.U[late, 0] != 0), name


def test_sample_period_off_the_lattice_is_refused(case50):
    from singletrack.errors import SchemeError

    m, red, F = case50
    K = observer_compensator(design_observer(m, red, ["r"], poles=[-20, -25]), F)
    with pytest.raises(SchemeError, match=r"controller's sample period .* not a multiple"):
        st.simulate(m, t_end=0.01, controller=K, dt=3e-4, output_dt=1e-3)


def test_hold_before_the_delay_is_refused_for_a_dynamic_controller(case50):
    m, red, F = case50
    K = observer_compensator(design_observer(m, red, ["r"], poles=[-20, -25]), F)
    with pytest.raises(ConfigError, match=r"controller\.delay_initial"):
        st.simulate(m, t_end=0.01, controller=K, delay=0.02, delay_initial="hold")
