"""TOML configs: presets, merging, overrides, round trip, and every field with a bad value."""

import math

import numpy as np
import pytest

from singletrack.config import SCHEMA, TIRE_KEYS, commented_config, load_config
from singletrack.errors import ConfigError
from singletrack.params import paper
from singletrack.tire.friction import Stribeck
from singletrack.tire.pressure import Exponential


def test_preset_is_table_tab_parameters2():
    cfg = load_config(preset="paper")
    assert cfg.params == paper()
    assert cfg["initial"] == {"beta": 0.03, "r": -0.25, "z": [0.027, 0.033]}
    assert cfg["controller"]["gain"] == [[2.038, -0.458], [0.0, 0.0]]
    assert cfg["controller"]["delay"] == 0.02


def test_commented_config_round_trips(tmp_path):
    text = commented_config("paper")
    assert text.count("#") > 30  # every key is commented
    f = tmp_path / "c.toml"
    f.write_text(text)
    cfg = load_config(f)
    ref = load_config(preset="paper")
    assert cfg.params == ref.params
    assert cfg.resolved == ref.resolved


def test_round_trip_of_a_custom_config(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('''
preset = "paper"
[vehicle]
vx = 20.0
[tire]
carcass = "rigid"
sigma1 = 0.001
pressure = "exponential"
pressure_decay = 1.5
mu = {law = "stribeck", mu_c = 0.8, mu_s = 1.0, v_s = 3.0, delta = 2.0}
[tire.rear]
L = 0.1
''')
    cfg = load_config(f)
    p = cfg.params
    assert p.vehicle.vx == 20.0
    for t in p.tires:
        assert t.carcass == "rigid" and t.sigma1 == 0.001
        assert t.pressure == Exponential(decay=1.5)
        assert t.mu == Stribeck(0.8, 1.0, 3.0, 2.0)
    assert p.front.L == 0.11 and p.rear.L == 0.1
    g = tmp_path / "d.toml"
    g.write_text(commented_config("paper", cfg))
    assert load_config(g).params == p


def test_set_overrides_and_shared_tire():
    cfg = load_config(preset="paper", overrides=["vehicle.vx=20", "tire.sigma0=250", "tire.rear.L=0.1"])
    assert cfg.params.vehicle.vx == 20.0
    assert cfg.params.front.sigma0 == 250 and cfg.params.rear.sigma0 == 250
    assert cfg.params.rear.L == 0.1
    cfg2 = load_config(preset="paper", overrides=['tire.front.pressure="parabolic"'])
    assert cfg2.params.front.pressure.name == "parabolic"


def test_table_pressure_and_normalization():
    xi = np.linspace(0, 1, 11).tolist()
    p2 = [2 * 6 * x * (1 - x) for x in xi]
    data = {"preset": "paper", "tire": {"front": {"pressure": "table", "pressure_xi": xi, "pressure_p": p2}}}
    with pytest.raises(ConfigError) as e:
        load_config(data=data)
    assert e.value.path == "tire.front.pressure" and "pressure_normalize" in str(e.value)
    data["tire"]["front"]["pressure_normalize"] = True
    cfg = load_config(data=data)
    assert cfg.params.front.pressure.integrate(lambda x: np.ones_like(x)) == pytest.approx(1.0, rel=1e-12)


def test_without_preset_missing_keys_are_named():
    with pytest.raises(ConfigError) as e:
        load_config(data={"vehicle": {"vx": 10.0}})
    assert e.value.path == "vehicle.m"
    assert "preset" in str(e.value)


@pytest.mark.parametrize("bad,path,words", [
    ({"vehicle": {"m": 0.0}}, "vehicle.m", "> 0"),
    ({"vehicle": {"m": -1300}}, "vehicle.m", "> 0"),
    ({"vehicle": {"vx": 0}}, "vehicle.vx", "> 0"),
    ({"vehicle": {"vx": -3.0}}, "vehicle.vx", "> 0"),
    ({"tire": {"front": {"L": 0.0}}}, "tire.front.L", "> 0"),
    ({"tire": {"rear": {"L": -0.09}}}, "tire.rear.L", "> 0"),
    ({"tire": {"front": {"phi": 0.0}}}, "tire.front.phi", "(0, 1]"),
    ({"tire": {"rear": {"phi": 1.2}}}, "tire.rear.phi", "(0, 1]"),
    ({"tire": {"front": {"sigma1": 0.01}}}, "tire.front.sigma1", "flexible"),
    ({"vehicle": {"m": math.nan}}, "vehicle.m", "NaN"),
    ({"vehicle": {"m": "heavy"}}, "vehicle.m", "number"),
    ({"vehicle": {"mass": 1300}}, "vehicle.mass", "Did you mean"),
    ({"tire": {"front": {"sigma_0": 240}}}, "tire.front.sigma_0", "sigma0"),
    ({"vehicel": {}}, "vehicel", "vehicle"),
])
def test_bad_values_name_path_value_and_range(bad, path, words):
    with pytest.raises(ConfigError) as e:
        load_config(data={"preset": "paper", **bad})
    assert e.value.path == path
    msg = str(e.value)
    assert f"`{path}`" in msg and words in msg


def _bad_cases():
    for sec, fields in SCHEMA.items():
        for k, f in fields.items():
            for v in f.bad:
                yield pytest.param({sec: {k: v}}, f"{sec}.{k}", id=f"{sec}.{k}={v!r}")
    for prefix in ("tire", "tire.front", "tire.rear"):
        for k, f in TIRE_KEYS.items():
            for v in f.bad:
                table = {k: v}
                if k == "pressure_decay":
                    table["pressure"] = "exponential"
                if k in ("pressure_xi", "pressure_p"):
                    table.update(pressure="table")
                data = {"tire": table} if prefix == "tire" else {"tire": {prefix.split(".")[1]: table}}
                yield pytest.param(data, f"{prefix}.{k}", id=f"{prefix}.{k}={v!r}")


@pytest.mark.parametrize("data,path", list(_bad_cases()))
def test_every_field_rejects_a_bad_value(data, path):
    """Enumerates every schema field (SCHEMA and TIRE_KEYS) with each of its bad values."""
    with pytest.raises(ConfigError) as e:
        load_config(data={"preset": "paper", **data})
    got = e.value.path
    if path.startswith("tire."):
        axle_paths = [path] if path.count(".") == 2 else [path.replace("tire.", "tire.front."),
                                                           path.replace("tire.", "tire.rear.")]
        assert any(got.startswith(p) for p in axle_paths), (got, path)
    else:
        assert got.startswith(path), (got, path)
    assert "expected" in str(e.value)


def test_every_schema_field_has_a_bad_value():
    for sec, fields in SCHEMA.items():
        for k, f in fields.items():
            assert f.bad, f"{sec}.{k} has no bad value to test"
    for k, f in TIRE_KEYS.items():
        assert f.bad, f"tire.{k} has no bad value to test"


def test_gain_and_poles_together_rejected():
    with pytest.raises(ConfigError, match="either"):
        load_config(data={"preset": "paper", "controller": {"poles": [-1.0, -2.0], "gain": [[1.0, 0.0], [0.0, 0.0]]}})


def test_user_poles_replace_the_preset_gain():
    cfg = load_config(data={"preset": "paper", "controller": {"poles": [-5.0, -7.5]}})
    assert "gain" not in cfg["controller"] and cfg["controller"]["poles"] == [-5.0, -7.5]
    assert cfg["controller"]["delay"] == 0.02


def test_bad_override_syntax():
    with pytest.raises(ConfigError) as e:
        load_config(preset="paper", overrides=["vehicle.vx"])
    assert e.value.path == "--set"


def test_unknown_preset_and_file(tmp_path):
    with pytest.raises(ConfigError, match="'paper'"):
        load_config(preset="papr")
    with pytest.raises(ConfigError, match="existing"):
        load_config(tmp_path / "nope.toml")
    f = tmp_path / "broken.toml"
    f.write_text("vehicle = [")
    with pytest.raises(ConfigError, match="TOML"):
        load_config(f)


def test_hash_changes_with_content():
    a = load_config(preset="paper").hash()
    b = load_config(preset="paper", overrides=["vehicle.vx=20"]).hash()
    assert a != b and a == load_config(preset="paper").hash()


# ------------------------------------------------------------------------------------------
# one home for the defaults
# ------------------------------------------------------------------------------------------


def test_default_sections_are_the_schema_defaults_and_the_simulation_reads_them():
    from singletrack.config import SECTIONS, default_sections
    from singletrack.model import SingleTrack
    from singletrack.simulation import _sections

    d = default_sections()
    assert set(d) == set(SECTIONS)
    for sec in SECTIONS:
        for k, f in SCHEMA[sec].items():
            if f.has_default:
                assert d[sec][k] == f.check(f.default, f"{sec}.{k}")
            else:
                assert k not in d[sec]
    assert d["controller"]["saturation"] is None and d["simulation"]["dt"] == "auto"
    # a config without the sections loads to the defaults
    cfg = load_config(data={"preset": "paper", "controller": {"delay": 0.0}})
    for sec in ("initial", "input", "simulation", "chart"):
        assert cfg[sec] == d[sec]
    # the simulation driver's defaults for a bare model are the same
    _, secs, _, _ = _sections(SingleTrack(paper()))
    assert secs == default_sections(("initial", "controller", "input", "simulation", "observer"))


def test_missing_tire_keys_default_like_tire_params():
    """A config that leaves out the optional tire keys and TireParams() agree: rigid, φ = 1."""
    from singletrack.params import TireParams, VehicleParams
    from singletrack.tire.friction import Constant

    data = {"vehicle": {"vx": 20.0, "m": 1000.0, "Iz": 1500.0, "l1": 1.2, "l2": 1.3},
            "tire": {"Fz": 3000.0, "L": 0.1, "sigma0": 250.0, "mu": 0.9}}
    p = load_config(data=data).params
    for t in p.tires:
        assert t == TireParams(Fz=3000.0, L=0.1, sigma0=250.0, mu=Constant(0.9))
        assert t.carcass == "rigid" and t.phi == 1.0 and t.psi == 0.0
    assert p.vehicle == VehicleParams(vx=20.0, m=1000.0, Iz=1500.0, l1=1.2, l2=1.3)
    assert p.Lbar == "mean"
    assert TireParams().carcass == "rigid" and TireParams().phi == 1.0
    for axle in ("front", "rear"):
        assert TIRE_KEYS["carcass"].default == "rigid" and TIRE_KEYS["phi"].default == 1.0
        assert getattr(paper(), axle).carcass == "flexible" and getattr(paper(), axle).phi == 0.92


def test_flexible_carcass_with_phi_one_is_the_rigid_one():
    """The default φ = 1 (ψ = 0) switches the carcass compliance off: same model either way."""
    from singletrack.model import SingleTrack
    from singletrack.steady import steady_force

    base = {"vehicle": {"vx": 20.0, "m": 1000.0, "Iz": 1500.0, "l1": 1.2, "l2": 1.3},
            "tire": {"Fz": 3000.0, "L": 0.1, "sigma0": 250.0, "mu": 0.9}}
    rigid = SingleTrack(load_config(data=base).params)
    flex = SingleTrack(load_config(data={**base, "tire": {**base["tire"], "carcass": "flexible"}}).params)
    for a, b in zip(rigid.axles, flex.axles, strict=True):
        for alpha in (-0.2, 0.01, 0.3):
            assert steady_force(a, alpha) == pytest.approx(steady_force(b, alpha), rel=1e-13)


def test_preset_values_live_in_the_preset():
    from singletrack.params import PAPER_TIRES, PAPER_VEHICLE, PRESET_SECTIONS

    p = paper()
    assert p.vehicle.vx == PAPER_VEHICLE["vx"] and p.rear.sigma0 == PAPER_TIRES["rear"]["sigma0"]
    cfg = load_config(preset="paper")
    for sec, table in PRESET_SECTIONS["paper"].items():
        for k, v in table.items():
            assert cfg.resolved[sec][k] == v


# ------------------------------------------------------------------------------------------
# allowed values from the registries
# ------------------------------------------------------------------------------------------


def _error(**data):
    with pytest.raises(ConfigError) as e:
        load_config(data={"preset": "paper", **data})
    return e.value


def test_allowed_names_are_read_from_the_registries():
    from singletrack.control import laws
    from singletrack.schemes import SCHEMES
    from singletrack.tire.carcass import CARCASSES
    from singletrack.tire.pressure import PRESSURES

    msg = str(_error(tire={"pressure": "triangular"}))
    assert all(repr(k) in msg for k in [*PRESSURES, "table"])
    msg = str(_error(tire={"carcass": "stiff"}))
    assert all(repr(k) in msg for k in CARCASSES)
    msg = str(_error(simulation={"scheme": "magic"}))
    assert all(repr(k) in msg for k in SCHEMES) and "Registered schemes" in msg
    msg = str(_error(input={"kind": "square"}))
    kinds = getattr(laws, "INPUT_KINDS", None) or [c.kind for c in (laws.Constant, laws.Step, laws.Sine,
                                                                    laws.Ramp, laws.Table)]
    assert all(repr(k) in msg for k in kinds)


def test_a_registered_pressure_and_scheme_are_accepted(monkeypatch):
    from singletrack.schemes import SCHEMES, Characteristics
    from singletrack.tire.pressure import PRESSURES, Uniform

    monkeypatch.setitem(PRESSURES, "flat", Uniform)
    monkeypatch.setitem(SCHEMES, "moc-copy", Characteristics)
    cfg = load_config(data={"preset": "paper", "tire": {"pressure": "flat"}, "simulation": {"scheme": "moc-copy"}})
    assert cfg.params.front.pressure == Uniform() and cfg["simulation"]["scheme"] == "moc-copy"


def test_carcass_registry_is_re_exported_by_params():
    from singletrack import params, tire
    from singletrack.tire.carcass import CARCASSES

    assert params.CARCASSES is CARCASSES is tire.CARCASSES
    assert list(CARCASSES) == ["rigid", "flexible"]


# ------------------------------------------------------------------------------------------
# physical ranges
# ------------------------------------------------------------------------------------------

_HUGE_KEYS = ["vehicle.vx", "vehicle.m", "vehicle.l1", "vehicle.l2", "tire.front.Fz", "tire.rear.L",
              "tire.front.sigma0", "tire.rear.mu", "initial.beta", "initial.r", "controller.delay",
              "input.delta1", "simulation.t_end", "simulation.nxi"]


@pytest.mark.parametrize("key", _HUGE_KEYS)
@pytest.mark.parametrize("value", [1e308, -1e308])
def test_huge_values_name_the_key_the_range_and_its_reason(key, value):
    from singletrack.checks import range_of

    data: dict = {}
    cur = data
    parts = key.split(".")
    for p in parts[:-1]:
        cur = cur.setdefault(p, {})
    cur[parts[-1]] = value
    e = _error(**data)
    rng = range_of(key)
    assert e.path == key and e.value == value
    msg = str(e)
    assert f"`{key}`" in msg and rng.text() in msg and rng.why in msg
    if rng.unit:
        assert f"[{rng.unit}]" in msg


def test_every_number_of_the_schema_has_a_range_with_a_reason():
    from singletrack.checks import RANGES, range_of

    for key, rng in RANGES.items():
        assert rng.why and rng.why[-1] == ".", key
        assert rng.lo is not None and rng.hi is not None, key
    numeric = sorted(set(_numeric_fields()))
    assert len(numeric) >= 30
    for key in numeric:
        assert range_of(key) is not None, key
    for k in ("Fz", "L", "sigma0", "sigma1", "sigma2", "phi", "eps", "mu", "pressure_decay"):
        assert range_of(f"tire.front.{k}") is range_of(f"tire.{k}") is not None
    assert range_of("tire.rear.g.mu_c") is range_of("tire.mu.mu_c") is not None
    assert range_of("initial.z[1][3]") is range_of("initial.z") is not None


#: a value each numeric field accepts (to tell the numeric fields from the others)
_PROBES = {"chi": 0, "nxi": 0, "n": 24, "chunk": 400, "beta": 0.0, "r": 0.0, "delay": 0.0, "delta1": 0.0,
           "delta2": 0.0, "t0": 0.0, "rate": 0.0, "tolerance": 1e-6, "rtol": 1e-5, "output_dt": 1e-3}


def _numeric_fields():
    for sec, fields in SCHEMA.items():
        for k, f in fields.items():
            try:
                ok = isinstance(f.check(_PROBES.get(k, 1.0), "probe"), (int, float)) and k != "chi"
            except ConfigError:
                ok = False
            if ok:
                yield f"{sec}.{k}"
    for k in ("Fz", "L", "sigma0", "sigma1", "sigma2", "phi", "eps", "pressure_decay"):
        yield f"tire.{k}"


#: what a key needs to be read at all (and a sampling that keeps t_end/output_dt small)
_EDGE_CONTEXT = {"tire.sigma1": {"carcass": "rigid"}, "tire.sigma2": {"carcass": "rigid"},
                 "tire.pressure_decay": {"pressure": "exponential", "pressure_decay": 1.0}}
_EDGE_SIM = {"simulation.t_end": {"output_dt": 1.0}, "simulation.output_dt": {"t_end": 1e-3}}


@pytest.mark.parametrize("key", sorted(set(_numeric_fields())))
def test_range_edges_load_and_values_beyond_are_rejected(key):
    """Each range is the loader's: its closed ends load, a value just outside names the key."""
    from singletrack.checks import range_of

    rng = range_of(key)
    sec, name = key.split(".")

    def data(v):
        if sec == "tire":
            return {"tire": {**_EDGE_CONTEXT.get(key, {}), "rear": {name: v}}}
        table = {name: v, **({} if sec != "simulation" else _EDGE_SIM.get(key, {}))}
        return {sec: table}

    path = f"tire.rear.{name}" if sec == "tire" else key
    for end, is_open, outward in ((rng.lo, rng.lo_open, -1), (rng.hi, rng.hi_open, 1)):
        beyond = end + outward * max(abs(end) * 1e-6, 1 if rng.integer else 1e-12)
        if rng.integer:
            beyond = int(round(beyond))
        if not is_open:
            load_config(data={"preset": "paper", **data(end)})
        e = _error(**data(beyond if not is_open else end))
        assert e.path == path, (e.path, path)


def test_parameter_objects_check_the_same_ranges():
    import dataclasses

    from singletrack.checks import range_of
    from singletrack.errors import ParameterError
    from singletrack.tire.friction import Constant

    p = paper()
    with pytest.raises(ParameterError) as e:
        dataclasses.replace(p, vehicle=dataclasses.replace(p.vehicle, m=1e8))
    assert e.value.path == "vehicle.m" and range_of("vehicle.m").why in str(e.value)
    with pytest.raises(ParameterError) as e:
        dataclasses.replace(p, rear=dataclasses.replace(p.rear, L=20.0))
    assert e.value.path == "tire.rear.L"
    with pytest.raises(ParameterError):
        Constant(100.0)
    with pytest.raises(ParameterError):
        Exponential(decay=1e3)


def test_with_vx_continues_the_model_beyond_the_input_range():
    """Critical-speed brackets evaluate the model at any v_x > 0, not only at inputs."""
    from singletrack.errors import ParameterError

    assert paper().with_vx(5000.0).vehicle.vx == 5000.0
    assert paper().with_vx(5000.0).with_vx(50.0) == paper()
    for bad in (0.0, -1.0, math.nan, "fast"):
        with pytest.raises(ParameterError):
            paper().with_vx(bad)


def test_time_series_must_fit_in_memory():
    from singletrack.checks import MAX_SAMPLES

    e = _error(simulation={"t_end": 1e5, "output_dt": 1e-3})
    assert e.path == "simulation.output_dt" and f"{MAX_SAMPLES:g}" in str(e)
    # output_dt above t_end samples at t_end (as the driver does)
    load_config(data={"preset": "paper", "simulation": {"t_end": 1e-3, "output_dt": 10.0}})


def test_pressure_table_lengths_name_the_right_key():
    xi = [0.0, 0.25, 0.5, 0.75, 1.0]
    e = _error(tire={"pressure": "table", "pressure_xi": xi, "pressure_p": [1.0, 1.0]})
    assert e.path == "tire.front.pressure_p"
    e = _error(tire={"pressure": "table", "pressure_xi": [0.0, 1.0], "pressure_p": [1.0, 1.0]})
    assert e.path == "tire.front.pressure_xi"


@pytest.mark.parametrize("preset", [[1, 2], 3, True, {"a": 1}])
def test_preset_must_be_a_name(preset):
    with pytest.raises(ConfigError) as e:
        load_config(data={"preset": preset})
    assert e.value.path == "preset" and "'paper'" in str(e.value)


def test_a_per_tire_load_in_kn_is_refused_naming_the_key_and_the_slip():
    """``tire.front.Fz = 2.66`` (kN) used to load silently: a car on 2.66 N tires."""
    with pytest.raises(ConfigError, match=r"tire\.front\.Fz.*looks like kN: 2\.66 kN = 2660 N"):
        load_config(preset="paper", overrides=["tire.front.Fz=2.66"])
    with pytest.warns(UserWarning, match=r"tire\.rear\.Fz.*whole axle's load"):
        load_config(preset="paper", overrides=["tire.rear.Fz=7440"])


def test_a_load_far_from_the_static_share_warns_and_a_plausible_one_does_not(recwarn):
    load_config(preset="paper")
    assert not [w for w in recwarn if "Fz" in str(w.message)]
    with pytest.warns(UserWarning, match=r"tire\.front\.Fz: 8000 N per tire is 3\.01 × the static load"):
        load_config(preset="paper", overrides=["tire.front.Fz=8000"])


def test_the_cli_says_the_load_warning_in_one_line():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "singletrack.cli", "analyze", "--set", "tire.front.Fz=8000", "--json"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stderr.startswith("singletrack: warning: tire.front.Fz: 8000 N per tire") and "UserWarning" not in r.stderr
