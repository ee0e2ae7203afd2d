"""Vehicles and tires from users' data: static loads, the physical map, .tir import, the fit, bad input.

Oracles: the static-load formula, the closed-form relaxation length L(1/3 + ψ/(2φ)) of the
uniform-pressure tire, the Magic Formula evaluated here from the coefficients typed below
(the test file ``data/pac2002_test.tir`` was written for these tests), and a complex-step
derivative of the tire transfer function (independent of the contour integral the map uses).
"""

import json
import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from singletrack.calibration.fitting import fit_friction, import_tir
from singletrack.calibration.physical import from_physical, static_loads
from singletrack.cli import main
from singletrack.config import load_config
from singletrack.errors import ConfigError
from singletrack.linearization import linearize_axle
from singletrack.model import AxleModel
from singletrack.params import TireParams
from singletrack.spectra.characteristic import transfer_function
from singletrack.steady import cornering_stiffness, steady_force
from singletrack.tire.friction import Constant
from singletrack.tire.pressure import PRESSURES, Custom, pressure_from_name
from singletrack.tire.tir import read_tir

DATA = Path(__file__).parent / "data"
TIR = DATA / "pac2002_test.tir"

# the coefficients written in data/pac2002_test.tir (typed here, not read by the parser)
FNOMIN, R0, CZ = 4000.0, 0.316, 200000.0
LFZO, LMUY, LKY, LCY, LEY, LSGAL, LHY, LVY = 1.0, 1.05, 0.95, 1.0, 1.0, 1.0, 1.0, 1.0
PCY1, PDY1, PDY2 = 1.3, 1.0, -0.08
PEY1, PEY2, PEY3 = -0.8, -0.6, 0.1
PKY1, PKY2 = -18.0, 1.8
PHY1, PHY2, PVY1, PVY2 = 0.002, 0.0005, 0.01, -0.005
PTY1, PTY2 = 2.0, 2.2


def mf_K(Fz):
    Fz0 = FNOMIN * LFZO
    return PKY1 * Fz0 * math.sin(2 * math.atan(Fz / (PKY2 * Fz0))) * LKY


def mf_mu(Fz):
    dfz = (Fz - FNOMIN * LFZO) / (FNOMIN * LFZO)
    return (PDY1 + PDY2 * dfz) * LMUY


def mf_sigma(Fz):
    return PTY1 * math.sin(2 * math.atan(Fz / (PTY2 * FNOMIN * LFZO))) * R0 * LFZO * LSGAL


def mf_Fy_iso(alpha, Fz):
    dfz = (Fz - FNOMIN * LFZO) / (FNOMIN * LFZO)
    C = PCY1 * LCY
    D = mf_mu(Fz) * Fz
    B = mf_K(Fz) / (C * D)
    ay = alpha + (PHY1 + PHY2 * dfz) * LHY
    E = (PEY1 + PEY2 * dfz) * (1 - PEY3 * math.copysign(1.0, ay)) * LEY
    SV = Fz * (PVY1 + PVY2 * dfz) * LVY * LMUY
    return D * math.sin(C * math.atan(B * ay - E * (B * ay - math.atan(B * ay)))) + SV


def complex_step_relaxation(tire, vx=17.0):
    """σ = v_x(−H'(0)/H(0)) with H'(0) = Im H(ih)/h: an independent derivative of the transfer function."""
    ax = AxleModel(tire, vx)
    lin = linearize_axle(ax, 0.0)
    h = 1e-7 * ax.c
    H = complex(transfer_function(lin, np.array([1j * h]))[0])
    H0 = complex(transfer_function(lin, np.array([0.0]))[0]).real
    return vx * (-(H.imag / h) / H0)


def _pressures():
    out = [pytest.param(pressure_from_name(n, "p", **({"decay": 3.0} if n == "exponential" else {})), id=n)
           for n in PRESSURES]
    xi = np.linspace(0, 1, 11)
    p = 1.0 + 0.5 * np.sin(np.pi * xi)
    out.append(pytest.param(Custom.from_table(xi, p / np.trapezoid(p, xi)).check("p", normalize=True), id="table"))
    return out


# ------------------------------------------------------------------------------------------
# static loads
# ------------------------------------------------------------------------------------------


def test_static_loads_from_mass_and_axle_distances():
    m, l1, l2 = 1450.0, 1.1, 1.5
    c = load_config(data={"preset": "paper", "vehicle": {"m": m, "l1": l1, "l2": l2}, "tire": {"Fz": "static"}})
    g = 9.80665
    assert c.params.front.Fz == pytest.approx(m * g * l2 / (2 * (l1 + l2)), rel=1e-15)
    assert c.params.rear.Fz == pytest.approx(m * g * l1 / (2 * (l1 + l2)), rel=1e-15)
    # two tires per axle carry the weight; the moments about the CG balance
    assert 2 * (c.params.front.Fz + c.params.rear.Fz) == pytest.approx(m * g, rel=1e-15)
    assert c.params.front.Fz * l1 == pytest.approx(c.params.rear.Fz * l2, rel=1e-15)
    moon = load_config(data={"preset": "paper", "vehicle": {"g": 1.62}, "tire": {"rear": {"Fz": "static"}}})
    assert moon.params.rear.Fz == pytest.approx(static_loads(1300.0, 1.4, 1.0, 1.62)[1], rel=1e-15)
    assert moon.params.front.Fz == 2660.0  # the other axle keeps the preset's load


def test_static_load_needs_the_vehicle():
    with pytest.raises(ConfigError) as e:
        load_config(data={"vehicle": {"vx": 20.0}, "tire": {"Fz": "static"}})
    assert e.value.path == "vehicle.m"
    with pytest.raises(ConfigError, match="static"):
        load_config(data={"preset": "paper", "tire": {"Fz": "statik"}})


# ------------------------------------------------------------------------------------------
# the physical map: round trip to 1e-10
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("pressure", _pressures())
@pytest.mark.parametrize("carcass", ["flexible", "rigid"])
@pytest.mark.parametrize("K,sigma_over_L", [(25000.0, 1.2), (60000.0, 3.5), (150000.0, 12.0)])
def test_round_trip_stiffness_and_relaxation(pressure, carcass, K, sigma_over_L):
    L = 0.14
    base = TireParams(Fz=3500.0, L=0.1, sigma0=100.0, phi=0.7, carcass=carcass, pressure=pressure)
    if carcass == "rigid":  # one length: σ fixes L
        sigma = sigma_over_L * 0.05
        t = from_physical(base, cornering_stiffness=K, relaxation_length=sigma)
    else:
        sigma = sigma_over_L * L
        t = from_physical(base, cornering_stiffness=K, relaxation_length=sigma, contact_length=L)
        assert t.L == L and 0.0 < t.phi < 1.0
    C = cornering_stiffness(AxleModel(t, 23.0), 0.0)
    assert C / 2 == pytest.approx(K, rel=1e-10, abs=0)  # per tire: the axle force is twice the tire's
    assert complex_step_relaxation(t) == pytest.approx(sigma, rel=1e-10, abs=0)


@pytest.mark.parametrize("phi", [1.0, 0.8, 0.3, 0.05])
def test_uniform_flexible_relaxation_closed_form(phi):
    """σ = L(1/3 + ψ/(2φ)) for uniform pressure (docs/vehicle.md); the map inverts it."""
    L = 0.12
    sigma = L * (1 / 3 + (1 - phi) / (2 * phi))
    base = TireParams(Fz=3000.0, L=L, sigma0=200.0, carcass="flexible")
    t = from_physical(base, cornering_stiffness=40000.0, relaxation_length=sigma, contact_length=L, per="axle")
    assert t.phi == pytest.approx(phi, rel=1e-12)
    assert t.sigma0 == pytest.approx(40000.0 / (3000.0 * L), rel=1e-12)  # C̃ = F_z σ0 L (axle)


def test_map_refuses_unreachable_relaxation_length():
    base = TireParams(Fz=3000.0, L=0.15, carcass="flexible")
    with pytest.raises(ConfigError) as e:
        from_physical(base, cornering_stiffness=4e4, relaxation_length=0.04, contact_length=0.15, path="tire.front")
    assert e.value.path == "tire.front.relaxation_length" and "0.05 m" in str(e.value) and "φ" in str(e.value)
    rigid = replace(base, carcass="rigid")
    with pytest.raises(ConfigError, match="rigid carcass has one length"):
        from_physical(rigid, cornering_stiffness=4e4, relaxation_length=0.4, contact_length=0.15)


# ------------------------------------------------------------------------------------------
# config: the physical keys and their precedence
# ------------------------------------------------------------------------------------------


def test_config_physical_keys_reproduce_the_data():
    c = load_config(data={"preset": "paper", "tire": {
        "front": {"cornering_stiffness": 5.0e4, "relaxation_length": 0.45, "contact_length": 0.16, "peak_mu": 1.1},
        "rear": {"cornering_stiffness": 1.3e5, "cornering_stiffness_per": "axle", "relaxation_length": 0.5,
                 "contact_length": 0.15}}})
    f, r = c.params.front, c.params.rear
    assert cornering_stiffness(AxleModel(f, 50.0), 0.0) == pytest.approx(1.0e5, rel=1e-12)
    assert cornering_stiffness(AxleModel(r, 50.0), 0.0) == pytest.approx(1.3e5, rel=1e-12)
    assert complex_step_relaxation(f) == pytest.approx(0.45, rel=1e-10)
    assert f.L == 0.16 and f.mu.mu == 1.1 and r.mu.mu == 1.0
    # the resolved config holds the model's keys and loads back to the same parameters
    again = load_config(data=c.resolved)
    assert again.params == c.params


def test_preset_values_are_replaced_user_pairs_conflict():
    c = load_config(data={"preset": "paper", "tire": {"sigma0": 300.0, "front": {"cornering_stiffness": 3e4}}})
    assert c.params.rear.sigma0 == 300.0 and c.params.front.sigma0 != 300.0
    for table, path in (({"front": {"sigma0": 200.0, "cornering_stiffness": 3e4}}, "tire.front.cornering_stiffness"),
                        ({"L": 0.1, "contact_length": 0.1}, "tire.contact_length"),
                        ({"rear": {"tir": str(TIR), "mu": 1.0}}, "tire.rear.tir")):
        with pytest.raises(ConfigError) as e:
            load_config(data={"preset": "paper", "tire": table})
        assert e.value.path == path and "not both" in str(e.value)


def test_set_is_a_layer_above_the_file():
    """`--set` replaces the file's partner key (a resolved config holds sigma0 in every tire table)."""
    resolved = load_config(preset="paper").resolved
    c = load_config(data=resolved, overrides=["tire.front.cornering_stiffness=5e4"])
    assert cornering_stiffness(AxleModel(c.params.front, 50.0), 0.0) == pytest.approx(1e5, rel=1e-12)
    assert c.params.rear == load_config(preset="paper").params.rear
    with pytest.raises(ConfigError, match="not both"):
        load_config(data=resolved, overrides=["tire.front.peak_mu=1.1", "tire.front.mu=1.2"])


def test_config_tir_bad_load():
    with pytest.raises(ConfigError) as e:
        load_config(data={"preset": "paper", "tire": {"rear": {"tir": str(TIR), "Fz": -4000.0}}})
    assert e.value.path == "tire.rear.Fz" and "-4000" in str(e.value)


def test_config_relaxation_length_no_phi_can_reach():
    with pytest.raises(ConfigError) as e:
        load_config(data={"preset": "paper", "tire": {"front": {"relaxation_length": 0.02}}})
    assert e.value.path == "tire.front.relaxation_length" and "rigid-carcass value" in str(e.value)


# ------------------------------------------------------------------------------------------
# .tir: parser and Magic Formula oracle
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("Fz", [1500.0, 4000.0, 6500.0])
def test_tir_gives_the_magic_formula_quantities(Fz):
    mf = read_tir(TIR)
    assert mf.format == "PAC2002"
    assert mf.stiffness(Fz) == pytest.approx(-mf_K(Fz), rel=1e-14)  # ISO PKY1 < 0 → ours > 0
    assert mf.peak_mu(Fz) == pytest.approx(mf_mu(Fz), rel=1e-14)
    assert mf.relaxation_length(Fz) == pytest.approx(mf_sigma(Fz), rel=1e-14)
    rz = Fz / CZ
    assert mf.contact_length(Fz) == pytest.approx(2 * math.sqrt(2 * R0 * rz - rz * rz), rel=1e-14)
    for a in (-0.2, -0.03, 0.01, 0.1, 0.5):
        assert float(mf.force_iso(a, Fz)) == pytest.approx(mf_Fy_iso(a, Fz), rel=1e-13)
        odd = -0.5 * (mf_Fy_iso(a, Fz) - mf_Fy_iso(-a, Fz))
        assert float(mf.force(a, Fz)) == pytest.approx(odd, rel=1e-13)


def _variant(tmp_path, name, subs, drop=()):
    text = TIR.read_text()
    for a, b in subs:
        assert a in text, a
        text = text.replace(a, b)
    lines = [ln for ln in text.splitlines() if not any(ln.startswith(d) for d in drop)]
    p = tmp_path / name
    p.write_text("\n".join(lines))
    return p


def test_tir_mf61_relaxation_from_lateral_stiffness(tmp_path):
    p = _variant(tmp_path, "mf61.tir", [("PROPERTY_FILE_FORMAT     = 'PAC2002'", "FITTYP = 61"),
                                        ("PTY1", "PKY4 = 1.9\nPTY1"),
                                        ("[SCALING_COEFFICIENTS]",
                                         "[STRUCTURAL]\nLATERAL_STIFFNESS = 1.5e5\nPCFY1 = 0.2\nPCFY2 = 0.05\n"
                                         "[CONTACT_PATCH]\nQ_RA1 = 0.6\nQ_RA2 = 0.9\n[SCALING_COEFFICIENTS]")])
    mf = read_tir(p)
    assert mf.format == "MF 6.1"
    Fz = 5000.0
    dfz = (Fz - FNOMIN) / FNOMIN
    K = -PKY1 * FNOMIN * math.sin(1.9 * math.atan(Fz / (PKY2 * FNOMIN))) * LKY
    assert mf.stiffness(Fz) == pytest.approx(K, rel=1e-14)
    assert mf.relaxation_length(Fz) == pytest.approx(K / (1.5e5 * (1 + 0.2 * dfz + 0.05 * dfz ** 2)), rel=1e-14)
    rho = Fz / (CZ * R0)
    assert mf.contact_length(Fz) == pytest.approx(2 * R0 * (0.9 * rho + 0.6 * math.sqrt(rho)), rel=1e-14)
    assert read_tir(_variant(tmp_path, "mf52.tir", [("PROPERTY_FILE_FORMAT     = 'PAC2002'", "FITTYP = 52")])).format \
        == "MF 5.2"


@pytest.mark.parametrize("subs,drop,path,words", [
    ([("PROPERTY_FILE_FORMAT     = 'PAC2002'", "PROPERTY_FILE_FORMAT = 'PAC94'")], (), "tir", "'PAC94'"),
    ([("PROPERTY_FILE_FORMAT     = 'PAC2002'", "FITTYP = 5")], (), "tir", "FITTYP = 5.0"),
    ([], ("PROPERTY_FILE_FORMAT",), "tir", "never guessed"),
    ([("LENGTH                   = 'meter'", "LENGTH = 'mm'")], (), "tir [UNITS] LENGTH", "SI"),
    ([("[LATERAL_COEFFICIENTS]", "[OTHER_COEFFICIENTS]")], (), "tir", "LATERAL_COEFFICIENTS"),
    ([("PKY1                     = -1.8E+01", "PKY1 = 18.0")], (), "tir PKY1", "ISO"),
    ([], ("PDY1",), "tir PDY1", "PDY1"),
    ([("PKY2                     = 1.8", "PKY2 = 0.0")], (), "tir", "finite values"),
    ([("PCY1                     = 1.3", "PCY1 = -1.3")], (), "tir PCY1", "C_y"),
])
def test_tir_refusals_name_what_is_wrong(tmp_path, subs, drop, path, words):
    with pytest.raises(ConfigError) as e:
        import_tir(_variant(tmp_path, "bad.tir", subs, drop), FNOMIN)
    assert e.value.path == path and words in str(e.value)


def test_tir_missing_file():
    with pytest.raises(ConfigError) as e:
        read_tir(DATA / "no_such.tir", "tire.front.tir")
    assert e.value.path == "tire.front.tir" and "does not exist" in str(e.value)


# ------------------------------------------------------------------------------------------
# import and fit
# ------------------------------------------------------------------------------------------

#: stated before the fit is judged: the brush model's constant-μ curve rises to F_zμ only as
#: α → ∞ while the Magic Formula peaks at α_peak; within 10 % of the peak force (RMS) it is
#: usable for handling up to the peak; a Stribeck law must do better than 3 %.
RMS_CONSTANT, RMS_STRIBECK = 10.0, 3.0


def test_import_reproduces_the_file_and_fits_within_the_stated_rms():
    imp = import_tir(TIR, FNOMIN)
    t = imp.tire
    assert cornering_stiffness(AxleModel(t, 20.0), 0.0) / 2 == pytest.approx(-mf_K(FNOMIN), rel=1e-10)
    assert complex_step_relaxation(t) == pytest.approx(mf_sigma(FNOMIN), rel=1e-10)
    fit = imp.fit
    # the reported errors, recomputed here from the steady force
    a = fit.alpha
    F_mf = np.array([-0.5 * (mf_Fy_iso(x, FNOMIN) - mf_Fy_iso(-x, FNOMIN)) for x in a])
    F_model = 0.5 * steady_force(AxleModel(t, 20.0), a)
    F_pk = float(imp.mf.force(fit.alpha_peak, FNOMIN))
    rms = 100 * math.sqrt(np.mean(((F_model - F_mf) / F_pk) ** 2))
    assert fit.rms_percent == pytest.approx(rms, rel=1e-9)
    assert a[-1] == fit.alpha_peak and F_pk >= F_mf.max()
    assert fit.rms_percent < RMS_CONSTANT
    # a least-squares optimum: moving μ either way makes it worse
    for s in (0.99, 1.01):
        worse = fit_friction(imp.mf, replace(t, mu=type(t.mu)(t.mu.mu * s)), FNOMIN)  # refit from a new start
        assert worse.rms_percent == pytest.approx(fit.rms_percent, rel=1e-6)
        off = 0.5 * steady_force(AxleModel(replace(t, mu=type(t.mu)(t.mu.mu * s)), 20.0), a)
        assert math.sqrt(np.mean(((off - F_mf) / F_pk) ** 2)) * 100 > fit.rms_percent


def test_stribeck_fit_is_closer():
    imp = import_tir(TIR, FNOMIN, law="stribeck", vx=20.0)
    assert imp.fit.law.to_config()["law"] == "stribeck"
    assert imp.fit.rms_percent < RMS_STRIBECK
    assert imp.fit.rms_percent < import_tir(TIR, FNOMIN).fit.rms_percent


# ------------------------------------------------------------------------------------------
# command line
# ------------------------------------------------------------------------------------------


def run(*args, code=0):
    r = CliRunner().invoke(main, [str(a) for a in args])
    assert r.exit_code == code, r.output
    return r


def test_cli_tire_import_json(tmp_path):
    d = json.loads(run("tire", "import", TIR, "--load", 4000, "--json", "--out", tmp_path).stdout)
    assert d["format"] == "PAC2002"
    assert d["from_file"]["cornering_stiffness_per_tire"] == pytest.approx(-mf_K(4000.0), rel=1e-14)
    assert d["from_file"]["peak_mu"] == pytest.approx(mf_mu(4000.0), rel=1e-14)
    assert d["from_file"]["relaxation_length"] == pytest.approx(mf_sigma(4000.0), rel=1e-14)
    assert {"sigma0", "L", "phi", "mu"} <= set(d["model"])
    assert d["model"]["relaxation_length"] == pytest.approx(mf_sigma(4000.0), rel=1e-10)
    assert (tmp_path / "tire_fit.png").stat().st_size > 10_000


@pytest.mark.parametrize("args,words", [
    (["no_such.tir", "--load", "4000"], "does not exist"),
    ([TIR, "--load", "-4000"], "`--load` = -4000.0"),
])
def test_cli_tire_import_bad_input(args, words):
    r = run("tire", "import", *args, code=2)
    assert words in r.output and "Traceback" not in r.output


def test_cli_config_errors_exit_2(tmp_path):
    for sets, words in ((["tire.front.sigma0=200", "tire.front.cornering_stiffness=3e4"], "not both"),
                        (["tire.front.relaxation_length=0.01"], "No φ ∈ (0, 1]")):
        r = run("analyze", "--preset", "paper", *sum((["--set", s] for s in sets), []), code=2)
        assert words in r.output and "Traceback" not in r.output
    (tmp_path / "nolat.tir").write_text(TIR.read_text().replace("[LATERAL_COEFFICIENTS]", "[X]"))
    (tmp_path / "car.toml").write_text('preset = "paper"\n[tire]\ntir = "nolat.tir"\n')
    r = run("analyze", tmp_path / "car.toml", code=2)
    assert "`tire.front.tir`" in r.output and "LATERAL_COEFFICIENTS" in r.output


def test_imported_vehicle_runs_analyze_simulate_spectrum_frequency(tmp_path):
    shutil.copy(TIR, tmp_path / "my.tir")
    cfg = tmp_path / "car.toml"
    cfg.write_text('preset = "paper"\n[vehicle]\nm = 1500.0\nIz = 2500.0\nl1 = 1.2\nl2 = 1.4\nvx = 30.0\n'
                   '[tire]\ntir = "my.tir"\nFz = "static"\n[simulation]\nt_end = 0.05\n')
    a = json.loads(run("analyze", cfg, "--json").stdout)
    c = load_config(cfg)
    Fz1 = 1500.0 * 9.80665 * 1.4 / (2 * 2.6)
    assert c.params.front.Fz == pytest.approx(Fz1, rel=1e-15)
    assert a["cornering_stiffness"][0] == pytest.approx(-2 * mf_K(Fz1), rel=1e-10)
    assert load_config(data=c.resolved).params == c.params  # `singletrack config` output loads back
    s = json.loads(run("simulate", cfg, "--out", tmp_path / "run", "--no-plot", "--json").stdout)
    assert s["status"] == 0 and s["t_end"] == pytest.approx(0.05)
    sp = json.loads(run("spectrum", cfg, "--open-loop", "--json").stdout)
    assert sp["verdict"] == "stable" and sp["certified"]
    fr = json.loads(run("frequency", cfg, "--open-loop", "--json", "--omega", 0.01, 6.0, 60.0).stdout)
    assert fr["status"] == 0 and fr["success"]
    # ω → 0: the textbook steady yaw-rate gain v_x/(l(1 + K_us v_x²)) of the file's stiffnesses
    Fz2 = 1500.0 * 9.80665 * 1.2 / (2 * 2.6)
    C1, C2 = -2 * mf_K(Fz1), -2 * mf_K(Fz2)
    Kus = 1500.0 * (1.4 * C2 - 1.2 * C1) / (2.6**2 * C1 * C2)
    assert fr["metrics"]["full"]["yaw_rate_gain"] == pytest.approx(30.0 / (2.6 * (1 + Kus * 30.0**2)), rel=1e-9)


# ------------------------------------------------------------------------------------------
# ready vehicles: CommonRoad vehicle ID 2 (BMW 320i)
# ------------------------------------------------------------------------------------------

# parameters_vehicle2 of the CommonRoad vehicle models, typed here in the source's US units
LB, FT = 4.4482216152605, 0.3048
CR_MASS, CR_LENA, CR_LENB, CR_IZZ, CR_TSPRINGR, CR_RW = 74.91452, 3.793293, 4.667707, 1321.416, 10842.89, 0.344
CR_PKY1, CR_PDY1 = -21.92, 1.0489


def _commonroad_expected():
    m, l1, l2 = CR_MASS * LB / FT, CR_LENA * FT, CR_LENB * FT
    cz = CR_TSPRINGR * LB / FT
    out = {"m": m, "l1": l1, "l2": l2, "Iz": CR_IZZ * LB * FT}
    for axle, Fz in (("front", m * 9.80665 * l2 / (2 * (l1 + l2))), ("rear", m * 9.80665 * l1 / (2 * (l1 + l2)))):
        rz = Fz / cz
        out[axle] = {"Fz": Fz, "C": 2 * -CR_PKY1 * Fz, "L": 2 * math.sqrt(2 * CR_RW * rz - rz * rz)}
    return out


def test_commonroad_preset_reproduces_the_source():
    p = load_config(preset="commonroad-bmw320i").params
    want = _commonroad_expected()
    v = p.vehicle
    for k in ("m", "l1", "l2", "Iz"):
        assert getattr(v, k) == pytest.approx(want[k], rel=1e-14), k
    assert (round(v.m, 1), round(v.l1, 4), round(v.l2, 4), round(v.Iz, 1)) == (1093.3, 1.1562, 1.4227, 1791.6)
    for axle, t in zip(("front", "rear"), p.tires, strict=True):
        w = want[axle]
        assert t.Fz == pytest.approx(w["Fz"], rel=1e-14)
        assert t.L == pytest.approx(w["L"], rel=1e-14)
        assert t.carcass == "rigid" and t.mu == Constant(CR_PDY1) and t.g is None
        assert cornering_stiffness(AxleModel(t, v.vx), 0.0) == pytest.approx(w["C"], rel=1e-10)
        assert complex_step_relaxation(t) == pytest.approx(t.L / 3.0, rel=1e-6)   # rigid: σ = L/3
    # K ∝ F_z with static loads: C̃1 l1 = C̃2 l2, an exactly neutral-steer vehicle
    assert want["front"]["C"] * want["l1"] == pytest.approx(want["rear"]["C"] * want["l2"], rel=1e-14)


def test_commonroad_preset_runs_analyze_simulate_spectrum_frequency(tmp_path):
    pre = ("--preset", "commonroad-bmw320i")
    want = _commonroad_expected()
    a = json.loads(run("analyze", *pre, "--json").stdout)
    assert a["status"] == 0
    assert a["cornering_stiffness"] == pytest.approx([want["front"]["C"], want["rear"]["C"]], rel=1e-10)
    assert a["understeer_index"] == pytest.approx(1.0, abs=1e-12) and a["critical_speed"] is None
    s = json.loads(run("simulate", *pre, "--set", "simulation.t_end=0.05", "--out", tmp_path / "run",
                       "--no-plot", "--json").stdout)
    assert s["status"] == 0 and s["t_end"] == pytest.approx(0.05)
    sp = json.loads(run("spectrum", *pre, "--open-loop", "--json").stdout)
    assert sp["verdict"] == "stable" and sp["certified"]
    fr = json.loads(run("frequency", *pre, "--open-loop", "--json", "--omega", 0.01, 6.0, 60.0).stdout)
    assert fr["status"] == 0
    # a neutral-steer vehicle's steady yaw-rate gain is v_x/(l1 + l2), whatever its stiffnesses
    assert fr["metrics"]["full"]["yaw_rate_gain"] == pytest.approx(30.0 / (want["l1"] + want["l2"]), rel=1e-9)


def test_a_tir_load_in_kn_names_the_load_and_its_ratio_to_fnomin():
    """``tire import --load 4`` (kN) used to blame the relaxation length."""
    from click.testing import CliRunner

    from singletrack.cli import main

    r = CliRunner().invoke(main, ["tire", "import", str(TIR), "--load", "4"])
    assert r.exit_code == 2
    assert "--load" in r.output and "0.001 × FNOMIN" in r.output and "looks like kN" in r.output
    assert "relaxation" not in r.output
