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
