"""The lumped tire models beside the exact distributed tire: variants, their responses and spectra, the atlas."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from singletrack.cli import main
from singletrack.errors import ConfigError
from singletrack.linearization import linearize
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.response.atlas import TireAtlas, atlas_error, tire_atlas
from singletrack.response.frequency import evaluate_response, frequency_response
from singletrack.spectra import spectrum
from singletrack.spectra.characteristic import transfer_function
from singletrack.spectra.variants import (
    TIRE_VARIANTS,
    relaxation_length,
    relaxation_time,
    tire_variant,
    variant_characteristic,
    variant_eigenvalues,
    variant_matrix,
)
from singletrack.steady import equilibrium

W = np.geomspace(0.1, 600.0, 40)


@pytest.fixture(scope="module")
def lin20():
    return linearize(SingleTrack(paper().with_vx(20.0)))


@pytest.fixture(scope="module")
def lin20_cornering():
    m = SingleTrack(paper().with_vx(20.0))
    eq = equilibrium(m, lateral_acceleration=4.0)
    assert eq.success and abs(eq.alpha[0]) > 0
    return linearize(m, eq)


def test_registry_names_and_unknown():
    assert set(TIRE_VARIANTS) == {"exact", "relaxation", "steady"}
    assert tire_variant("relaxation") is TIRE_VARIANTS["relaxation"]
    with pytest.raises(ConfigError, match="tire.*'exact', 'relaxation', 'steady'"):
        tire_variant("padé")


@pytest.mark.parametrize("which", ["lin20", "lin20_cornering"])
def test_relaxation_time_is_minus_dH_over_H(which, request):
    lin = request.getfixturevalue(which)
    for ax in lin.axles:
        h = 1e-4 * ax.c
        dH = (transfer_function(ax, h) - transfer_function(ax, -h)) / (2 * h)   # central difference, O(h²)
        fd = -float(dH.real) / float(transfer_function(ax, 0.0).real)
        tau = relaxation_time(ax)
        assert tau > 0
        assert tau == pytest.approx(fd, rel=1e-6)
        assert relaxation_length(ax) == pytest.approx(ax.axle.vx * tau, rel=1e-15)


def test_relaxation_length_does_not_depend_on_speed():
    # H depends on s only through q = s/c + a, c = v_x/L: τ ∝ 1/v_x, σ = v_x τ a length of the tire
    s1 = [relaxation_length(ax) for ax in linearize(SingleTrack(paper().with_vx(1.0))).axles]
    s50 = [relaxation_length(ax) for ax in linearize(SingleTrack(paper().with_vx(50.0))).axles]
    assert s1 == pytest.approx(s50, rel=1e-9)


@pytest.mark.parametrize("tire", ["relaxation", "steady"])
def test_variants_have_the_exact_steady_gain(tire, lin20_cornering):
    ex = evaluate_response(lin20_cornering, np.array([0.0, 1e-4j]))
    va = evaluate_response(lin20_cornering, np.array([0.0, 1e-4j]), tire=tire)
    for o in ("beta", "r", "ay", "Fy1", "Fy2"):
        assert va[o][0, 0] == pytest.approx(ex[o][0, 0], rel=1e-12)
        assert abs(va[o][0, 1] - ex[o][0, 1]) <= 1e-5 * abs(ex[o][0, 1])     # → exact as ω → 0


def test_relaxation_matches_exact_to_first_order_but_not_second(lin20):
    # H_σ agrees with H to O(s²): the error / s² tends to a nonzero constant
    ax = lin20.axles[0]
    e = [abs(TIRE_VARIANTS["relaxation"].transfer(ax, 1j * w) - transfer_function(ax, 1j * w)) / w**2
         for w in (1.0, 0.5)]
    assert e[1] == pytest.approx(e[0], rel=0.01) and e[0] > 0
    e_steady = abs(TIRE_VARIANTS["steady"].transfer(ax, 1j) - transfer_function(ax, 1j))
    assert e_steady > 10 * e[0]


def test_steady_variant_is_the_reduced_model():
    m = SingleTrack(paper().with_vx(30.0))
    fr = frequency_response(m, omega=W, tire="steady", outputs=("beta", "r", "ay", "Fy1", "Fy2"))
    assert fr.tire == "steady"
    for o in fr.outputs:
        np.testing.assert_array_equal(fr.full[o], fr.reduced[o])


def test_default_tire_is_bit_identical():
    m = SingleTrack(paper().with_vx(30.0))
    a = frequency_response(m, omega=W)
    b = frequency_response(m, omega=W, tire="exact")
    lin = linearize(m)
    ref = evaluate_response(lin, 1j * W)
    for o in a.outputs:
        np.testing.assert_array_equal(a.full[o][0], ref[o][0])
        np.testing.assert_array_equal(a.full[o], b.full[o])
    assert a.tire == "exact"


def test_relaxation_response_saved_and_loaded(tmp_path):
    m = SingleTrack(paper().with_vx(30.0))
    fr = frequency_response(m, omega=W, tire="relaxation")
    back = type(fr).load(fr.save(tmp_path / "f.nc"))
    assert back.tire == "relaxation"
    np.testing.assert_array_equal(back.full["r"], fr.full["r"])
    with pytest.raises(ConfigError, match="tire"):
        frequency_response(m, omega=W, tire="brush")


def test_lumped_spectra(lin20):
    red = np.sort_complex(np.linalg.eigvals(lin20.reduced_matrix()))
    np.testing.assert_allclose(np.sort_complex(variant_eigenvalues(lin20, "steady")), red, rtol=1e-12)
    ev = variant_eigenvalues(lin20, "relaxation")
    assert ev.size == 4
    assert np.max(np.abs(variant_characteristic(lin20, ev, "relaxation"))) <= 1e-8 * np.max(
        np.abs(variant_characteristic(lin20, 1j * np.abs(ev), "relaxation")))


def test_lumped_spectrum_with_delay():
    m = SingleTrack(paper().with_vx(20.0))
    F = np.array([[2.038, -0.458], [0.0, 0.0]])
    lin = linearize(m, gain=F, delay=0.02)
    ev = variant_eigenvalues(lin, "relaxation", n=32)
    top = ev[:4]
    chi = np.abs(variant_characteristic(lin, top, "relaxation"))
    scale = np.abs(variant_characteristic(lin, top + 0.1 * (1 + np.abs(top)), "relaxation"))
    assert np.all(chi <= 1e-8 * scale)
    A0, Ad = variant_matrix(lin, "relaxation")
    assert A0.shape == Ad.shape == (4, 4) and np.any(Ad != 0)
    with pytest.raises(ConfigError, match="lumped"):
        variant_matrix(lin, "exact")
    # the spectrum engine with the variant: two resolutions, Newton, the certificate
    sp = spectrum(m, gain=F, delay=0.02, count=3, tire="relaxation")
    assert sp.certified and sp.extra["tire"] == "relaxation"
    assert sp.eigenvalues[0] == pytest.approx(top[0], rel=1e-9)
    sp_steady = spectrum(m, gain=F, delay=0.02, count=2, tire="steady")
    assert sp_steady.certified
    exact = spectrum(m, gain=F, delay=0.02, count=2)
    assert "tire" not in exact.extra
    # the relaxation tire is the closer one at this speed
    assert abs(sp.eigenvalues[0] - exact.eigenvalues[0]) < abs(sp_steady.eigenvalues[0] - exact.eigenvalues[0])


def _error(lin, variant, output, w):
    ex = evaluate_response(lin, np.array([1j * w]))[output][0, 0]
    va = evaluate_response(lin, np.array([1j * w]), tire=variant)[output][0, 0]
    return atlas_error(ex, va)[0]


@pytest.fixture(scope="module")
def small_atlas():
    return tire_atlas(paper(), [2.0, 30.0], outputs=("beta", "r", "Fy2"), n_omega=60)


def test_atlas_frequency_is_the_crossing(small_atlas):
    a = small_atlas
    assert a.success and a.omega_fail.shape == (2, 3, 2)
    for j, vx in enumerate(a.vx):
        lin = linearize(SingleTrack(paper().with_vx(float(vx))))
        for i, v in enumerate(a.variants):
            for k, o in enumerate(a.outputs):
                w = a.omega_fail[i, k, j]
                assert math.isfinite(w)
                assert _error(lin, v, o, w * (1 - 1e-6)) < 1.0 <= _error(lin, v, o, w * (1 + 1e-6))
                # bisection on the exact functions: below the crossing the error stays under 1 on a fine grid
                below = np.geomspace(a.omega_min, w * (1 - 1e-6), 25)
                assert max(_error(lin, v, o, x) for x in below) < 1.0
    # the steady tire fails first, and both fail later at a higher speed (tire time scale L/v_x)
    assert np.all(a.omega_fail[1] < a.omega_fail[0])
    assert np.all(a.omega_fail[:, :, 1] > a.omega_fail[:, :, 0])


def test_atlas_round_trip(small_atlas, tmp_path):
    back = TireAtlas.load(small_atlas.save(tmp_path / "atlas"))
    np.testing.assert_array_equal(back.omega_fail, small_atlas.omega_fail)
    np.testing.assert_array_equal(back.kind, small_atlas.kind)
    assert back.variants == small_atlas.variants and back.outputs == small_atlas.outputs
    assert json.loads(small_atlas.to_json())["omega_fail"]["steady"]["r"]


def test_atlas_bad_arguments():
    with pytest.raises(ConfigError, match="variants"):
        tire_atlas(paper(), [10.0], variants=("exact",))
    with pytest.raises(ConfigError, match="outputs"):
        tire_atlas(paper(), [10.0], outputs=("yaw",))
    with pytest.raises(ConfigError, match="vx"):
        tire_atlas(paper(), [0.0])
    with pytest.raises(ConfigError, match="omega_max"):
        tire_atlas(paper(), [10.0], omega_max=0.01)


def test_cli_tire_models(tmp_path):
    r = CliRunner().invoke(main, ["tire-models", "--open-loop", "--vx-min", "5", "--vx-max", "25", "--n", "2",
                                  "--outputs", "r,ay", "--out", str(tmp_path), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["vx"] == [5.0, 25.0] and set(d["files"]) == {"atlas.nc", "atlas.png"}
    assert d["loop"] == "open loop"
    a = TireAtlas.load(tmp_path / "atlas.nc")
    assert a.f_fail[0, 1, 1] == pytest.approx(d["f_fail"]["relaxation"]["ay"][1], rel=1e-12)


@pytest.mark.parametrize("args, option", [
    (["--vx-min", "0"], "--vx-min"),
    (["--vx-min", "30", "--vx-max", "10"], "--vx-max"),
    (["--n", "0"], "--n"),
    (["--variants", "exact"], "--variants"),
    (["--outputs", "yaw"], "--outputs"),
    (["--omega-max", "-1"], "--omega-max"),
])
def test_cli_bad_input_names_the_option(args, option, tmp_path):
    r = CliRunner().invoke(main, ["tire-models", "--open-loop", *args, "--out", str(tmp_path)])
    assert r.exit_code == 2, r.output
    assert option in r.output
    assert "Traceback" not in r.output


def test_iso7401_metrics_with_a_variant():
    from singletrack.response.metrics import frequency_metrics

    lin = linearize(SingleTrack(paper().with_vx(30.0)))
    ex, rel, stdy = (frequency_metrics(lin, tire=t, n=600) for t in ("exact", "relaxation", "steady"))
    red = frequency_metrics(lin, reduced=True, n=600)
    assert stdy == red
    assert rel["yaw_rate_gain"] == pytest.approx(ex["yaw_rate_gain"], rel=1e-12)      # steady gains agree
    # the phase lag at 1 Hz: the relaxation tire is closer to the exact one than the steady tire
    assert abs(rel["phase_lag_r_1hz"] - ex["phase_lag_r_1hz"]) < abs(stdy["phase_lag_r_1hz"] - ex["phase_lag_r_1hz"])


def test_simulate_takes_a_tire_variant_and_runs_its_scheme():
    import singletrack as st
    from singletrack.errors import ConfigError

    kw = dict(t_end=0.2)
    a = st.simulate(None, tire="relaxation", **kw)
    b = st.simulate(None, tire="steady", **kw)
    assert (a.scheme, b.scheme) == ("relaxation", "quasi-static") and a.success and b.success
    np.testing.assert_array_equal(b.X, st.simulate(None, scheme="quasi-static", **kw).X)
    with pytest.raises(ConfigError, match="tire"):
        st.simulate(None, tire="steady", scheme="upwind", **kw)
    with pytest.raises(ConfigError, match="tire"):
        st.simulate(None, tire="exact", scheme="relaxation", **kw)
    with pytest.raises(ConfigError, match="tire"):
        st.simulate(None, tire="magic", **kw)


def test_spectrum_command_takes_tire_model():
    res = CliRunner().invoke(main, ["spectrum", "--preset", "paper", "--tire-model", "relaxation", "--count", "2",
                                    "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert d["tire"] == "relaxation"
    m = SingleTrack(paper())
    F = np.asarray(d["gain"]) if d.get("gain") is not None else None
    want = spectrum(m, gain=F, delay=d["delay"], count=2, tire="relaxation")
    np.testing.assert_allclose([complex(*e) for e in d["eigenvalues"]], want.eigenvalues, rtol=1e-12)
    bad = CliRunner().invoke(main, ["spectrum", "--preset", "paper", "--tire-model", "magic"])
    assert bad.exit_code == 2 and "--tire-model" in bad.output


def test_frequency_command_takes_tire_model():
    res = CliRunner().invoke(main, ["frequency", "--preset", "paper", "--open-loop", "--tire-model", "relaxation",
                                    "--omega", "1", "10", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    want = frequency_response(SingleTrack(paper()), omega=[1.0, 10.0], tire="relaxation")
    assert d["tire"] == "relaxation"
    np.testing.assert_allclose(complex(*d["outputs"]["r"]["full"][1]), want.full["r"][0, 1], rtol=1e-12)


def test_tire_model_with_an_observer_loop_is_refused(tmp_path):
    (tmp_path / "c.toml").write_text('preset = "paper"\n[observer]\noutputs = ["r"]\npoles = [-20.0, -25.0]\n')
    for cmd in ("spectrum", "frequency"):
        res = CliRunner().invoke(main, [cmd, str(tmp_path / "c.toml"), "--tire-model", "steady"])
        assert res.exit_code == 2 and "--tire-model" in res.output and "observer" in res.output, res.output
