"""Every config key with hostile values, through ``singletrack analyze`` and ``singletrack simulate``.

For each key of the schema (every section and field; tire keys for ``tire``, ``tire.front``
and ``tire.rear``; and ``preset``) and each of 1e308, −1e308, 1e−308, NaN, a string, a list
and a boolean, both commands run through click's CliRunner on the ``paper`` preset. Allowed
outcomes:

* exit 0;
* exit 2 with one paragraph that names the key path (the config error);
* for ``simulate`` only, exit 1 with a JSON result whose status is negative and whose message says
  where the run stopped: an allowed value that makes the run diverge (``observer.initial`` far
  from the state), the documented outcome of a failed computation.

Never exit 3 ("internal error ... This is a bug") and never a traceback.

Cost. The values the loader rejects cost a millisecond each. For the ones it accepts the
commands run for real, with ``simulation.t_end = 0.01`` (the key under test aside), and two
caches skip repeats that cannot differ: ``analyze`` reads only the parameters, so it runs once
per distinct parameter set; ``simulate`` reads everything but ``[chart]``, so it runs once per
distinct resolved config without it.

A key only matters when the config uses it, so :data:`ACTIVATE` sets what makes each key act
(a sine input for ``input.frequency``, a rigid carcass for ``sigma1``, ...).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from singletrack.cli import main
from singletrack.config import SCHEMA, TIRE_KEYS, load_config, params_to_dict
from singletrack.errors import ConfigError

#: hostile values as TOML text for ``--set KEY=VALUE``
VALUES = {"1e308": "1e308", "-1e308": "-1e308", "1e-308": "1e-308", "nan": "nan", "string": '"fuzz"',
          "list": "[1.0, 2.0]", "bool": "true"}

_TABLE_XI = "[0.0, 0.25, 0.5, 0.75, 1.0]"
_TABLE_P = "[1.0, 1.0, 1.0, 1.0, 1.0]"


def _activate(key: str) -> list[str]:
    """``--set`` values that make ``key`` act on the result (before the key's own value)."""
    parts = key.split(".")
    if parts[0] == "tire":
        prefix, name = ".".join(parts[:-1]), parts[-1]
        if name in ("sigma1", "sigma2", "g"):
            return [f'{prefix}.carcass="rigid"']
        if name == "pressure_decay":
            return [f'{prefix}.pressure="exponential"', f"{prefix}.pressure_decay=1.5"]
        if name in ("pressure_xi", "pressure_p", "pressure_normalize"):
            return [f'{prefix}.pressure="table"', f"{prefix}.pressure_xi={_TABLE_XI}",
                    f"{prefix}.pressure_p={_TABLE_P}"]
        if name == "cornering_stiffness_per":
            return [f"{prefix}.cornering_stiffness=30000.0"]
        if name == "tir_friction":
            return [f"{prefix}.tir={json.dumps(str(TIR))}"]
        return []
    if parts[0] == "observer" and key != "observer.outputs":
        return ['observer.outputs=["r"]'] + _OBSERVER_DESIGN.get(key, ["observer.poles=[-20.0, -25.0]"])
    if parts[0] == "input" and key in _INPUT_KIND:
        band = ["input.band_low=0.1", "input.band_high=2.0"] if _INPUT_KIND[key] == "random" else []
        return [f'input.kind="{_INPUT_KIND[key]}"', "input.delta1=0.01", *band]
    return {
        "input.delta2": ["vehicle.chi=1"],
        "input.file": ['input.kind="csv"'],
        "vehicle.g": ['tire.Fz="static"'],
        "observer.outputs": ["observer.poles=[-20.0, -25.0]"],
    }.get(key, [])


#: the input profile that reads each input key
_INPUT_KIND = {"input.frequency": "sine", "input.rate": "ramp", "input.t0": "step", "input.rise_time": "ramp-step",
               "input.dwell": "sine-with-dwell", "input.frequency_end": "swept-sine", "input.duration": "swept-sine",
               "input.band_low": "random", "input.band_high": "random", "input.period": "random",
               "input.seed": "random", "input.width": "pulse"}
#: observer keys that design the observer (instead of its poles), with their partners
_OBSERVER_DESIGN = {"observer.poles": [], "observer.process_noise": ["observer.measurement_noise=[1e-6]"],
                    "observer.measurement_noise": ["observer.process_noise=[1e-4, 1e-2]"]}
#: the Magic Formula property file written for the tests
TIR = Path(__file__).parent / "data" / "pac2002_test.tir"


def _keys() -> list[str]:
    keys = ["preset"]
    for sec, fields in SCHEMA.items():
        keys += [f"{sec}.{k}" for k in fields]
    for prefix in ("tire", "tire.front", "tire.rear"):
        keys += [f"{prefix}.{k}" for k in TIRE_KEYS]
    return keys


KEYS = _keys()
#: under xdist the tests of this file share one worker, and so the two caches below (tests/conftest.py)
pytestmark = pytest.mark.xdist_group("config_fuzz")
_PATH = re.compile(r"singletrack: error: `([^`]+)`")
_ANALYZE: dict[str, tuple] = {}
_SIMULATE: dict[str, tuple] = {}


def _names_key(path: str, key: str) -> bool:
    """True when an error's path is the key (or inside it: ``key[0]``, ``key.mu_c``)."""
    if key.startswith("tire.") and key.count(".") == 1:  # [tire] applies to both axles
        candidates = [key.replace("tire.", "tire.front.", 1), key.replace("tire.", "tire.rear.", 1)]
    else:
        candidates = [key]
    return any(path == c or path.startswith((c + "[", c + ".")) for c in candidates)


def _invoke(args: list[str]):
    r = CliRunner().invoke(main, args)
    out = r.output
    assert "Traceback" not in out and "internal error" not in out, out
    assert r.exception is None or isinstance(r.exception, SystemExit), (args, repr(r.exception))
    return r.exit_code, r.stdout, out


def _check(code: int, stdout: str, out: str, key: str, label: str) -> None:
    if code == 1 and label.startswith("simulate"):
        # an allowed value whose run stops (a far-off initial estimate diverges): the documented
        # exit 1 of a failed computation, with its status and message and what it kept
        res = json.loads(stdout)
        assert res["status"] < 0 and not res["success"] and res["message"].startswith("stopped"), (label, out)
        return
    assert code in (0, 2), (label, code, out)
    if code == 2:
        m = _PATH.search(out)
        assert m and _names_key(m.group(1), key), (label, out)
        assert out.count("singletrack: error:") == 1, (label, out)


def _cache_keys(sets: list[str]):
    """Cache keys of the two commands, or None when the loader rejects the config."""
    try:
        cfg = load_config(preset="paper", overrides=sets)
    except ConfigError:
        return None
    params = json.dumps(params_to_dict(cfg.params), sort_keys=True, default=repr)
    run = json.dumps({k: v for k, v in cfg.resolved.items() if k != "chart"}, sort_keys=True, default=repr)
    return params, run


@pytest.mark.parametrize("key", KEYS)
def test_hostile_values_exit_cleanly(key, tmp_path):
    _fuzz(key, _activate(key), tmp_path)


#: vehicle keys that the static loads read (``Fz = "static"``): hostile values must not crash them
STATIC_KEYS = ("vehicle.m", "vehicle.l1", "vehicle.l2", "vehicle.g")


@pytest.mark.parametrize("key", STATIC_KEYS)
def test_hostile_values_with_static_loads(key, tmp_path):
    _fuzz(key, ['tire.Fz="static"'], tmp_path)


def _fuzz(key: str, activate: list[str], tmp_path) -> None:
    """Run ``analyze`` and ``simulate`` with each hostile value of ``key`` after ``activate``."""
    for name, text in VALUES.items():
        sets = activate + [f"{key}={text}"]
        if key != "simulation.t_end":
            sets = ["simulation.t_end=0.01", *sets]
        opts = [a for s in sets for a in ("--set", s)]
        label = f"{key}={name}"
        keys = _cache_keys(sets)

        if keys is not None and keys[0] in _ANALYZE:
            got = _ANALYZE[keys[0]]
        else:
            got = _invoke(["analyze", "--json", *opts])
            if keys is not None:
                _ANALYZE[keys[0]] = got
        _check(*got, key, f"analyze {label}")

        if keys is not None and keys[1] in _SIMULATE:
            got = _SIMULATE[keys[1]]
        else:
            got = _invoke(["simulate", "--json", "--quiet", "--no-plot", "--out", str(tmp_path / name), *opts])
            if keys is not None:
                _SIMULATE[keys[1]] = got
        _check(*got, key, f"simulate {label}")


def test_every_schema_key_is_fuzzed():
    """The key list follows the schema: a new field is fuzzed without editing this file."""
    n = 1 + sum(len(f) for f in SCHEMA.values()) + 3 * len(TIRE_KEYS)
    assert len(KEYS) == len(set(KEYS)) == n
    assert len(VALUES) == 7


#: hostile values inside lists and tables (the elements have ranges too)
NESTED = [
    ("controller.gain", "[[1e308, 0.0], [0.0, 0.0]]", "controller.gain[0][0]"),
    ("controller.gain", "[[0.0, 0.0], [nan, 0.0]]", "controller.gain"),
    ("controller.poles", "[-1e308, -1.0]", "controller.poles[0]"),
    ("controller.poles", "[-1.0, 1e-308]", "controller.poles[1]"),
    ("initial.z", "[1e308, 0.0]", "initial.z[0]"),
    ("initial.z", "[[0.0, -1e308, 0.0], [0.0, 0.0]]", "initial.z[0][1]"),
    ("tire.mu", "{law = \"stribeck\", mu_c = 1e308}", "tire.front.mu.mu_c"),
    ("tire.rear.mu", "{law = \"stribeck\", v_s = 1e-308}", "tire.rear.mu.v_s"),
    ("tire.front.mu", "{law = \"stribeck\", delta = 1e308}", "tire.front.mu.delta"),
    ("tire.mu", "{law = [1.0]}", "tire.front.mu.law"),
    ("tire.rear.pressure_p", "[1e308, 1.0, 1.0, 1.0, 1.0]", "tire.rear.pressure_p[0]"),
]


@pytest.mark.parametrize("key,text,path", NESTED, ids=[f"{k}={t}" for k, t, _ in NESTED])
def test_hostile_elements_name_their_index(key, text, path, tmp_path):
    sets = [*_activate(key), f"{key}={text}", "simulation.t_end=0.01"]
    opts = [a for s in sets for a in ("--set", s)]
    for args in (["analyze", "--json"], ["simulate", "--json", "--quiet", "--no-plot", "--out", str(tmp_path)]):
        code, _, out = _invoke([*args, *opts])
        assert code == 2, out
        assert _PATH.search(out).group(1) == path, out
