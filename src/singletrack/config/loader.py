"""Loading a TOML config: presets, ``[tire]`` sharing, ``--set`` overrides, unknown keys, parameter objects."""

from __future__ import annotations

import copy
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomllib

from ..checks import check_samples, range_of
from ..control.lti import load_controller
from ..errors import ConfigError
from ..params import PRESET_SECTIONS, PRESETS, Params, TireParams, VehicleParams
from ..tire.loads import STANDARD_GRAVITY, static_loads
from ..tire.pressure import Custom, pressure_from_name
from .schema import SCHEMA, SECTIONS, TIRE_KEYS, VEHICLE_KEYS, Field, _default_tables, _tire_to_dict, _words
from .tire_data import resolve_tire_data

__all__ = ["Config", "load_config", "params_to_dict", "toml_clean"]


def toml_clean(obj):
    """``obj`` for TOML (and JSON): no None values (TOML has no null), string keys, lists for
    tuples and arrays, Python numbers for numpy ones, non-finite floats as strings."""
    if isinstance(obj, dict):
        return {str(k): toml_clean(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [toml_clean(v) for v in obj if v is not None]
    if isinstance(obj, np.ndarray):
        return toml_clean(obj.tolist())
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    return obj


# ------------------------------------------------------------------------------------------
# parameters <-> dict
# ------------------------------------------------------------------------------------------


def params_to_dict(p: Params) -> dict:
    """Parameter object → nested config dict (vehicle, model, tire.front, tire.rear)."""
    v = p.vehicle
    return {
        "vehicle": {"vx": v.vx, "m": v.m, "Iz": v.Iz, "l1": v.l1, "l2": v.l2, "chi": v.chi,
                    "steering_ratio": v.steering_ratio},
        "model": {"Lbar": p.Lbar},
        "tire": {"front": _tire_to_dict(p.front), "rear": _tire_to_dict(p.rear)},
    }


def _preset_dict(name, path: str = "preset") -> dict:
    if not isinstance(name, str) or name not in PRESETS:
        raise ConfigError(path, name, _words(PRESETS))
    d = params_to_dict(PRESETS[name]())
    for k, v in PRESET_SECTIONS.get(name, {}).items():
        d[k] = copy.deepcopy(v)
    return d


# ------------------------------------------------------------------------------------------
# loading
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Config:
    """A validated configuration.

    Attributes
    ----------
    params : Params
    sections : dict
        Validated ``initial``, ``controller``, ``input``, ``simulation``, ``chart`` tables
        (defaults filled in).
    resolved : dict
        The complete resolved config as plain TOML-serializable data.
    """

    params: Params
    sections: dict = field(default_factory=dict)
    resolved: dict = field(default_factory=dict)
    source: str = ""

    def __getitem__(self, key):
        return self.sections[key]

    def to_toml(self) -> str:
        import tomli_w

        return tomli_w.dumps(self.resolved)

    def hash(self) -> str:
        """SHA-256 of the resolved config (cache and checkpoint key)."""
        import hashlib
        import json

        return hashlib.sha256(json.dumps(self.resolved, sort_keys=True).encode()).hexdigest()[:16]


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _set_path(d: dict, path: str, value) -> None:
    keys = path.split(".")
    cur = d
    for k in keys[:-1]:
        nxt = cur.get(k)
        if nxt is None:
            nxt = cur[k] = {}
        if not isinstance(nxt, dict):
            raise ConfigError(path, value, f"a key inside a table, but `{k}` is a value")
        cur = nxt
    cur[keys[-1]] = value


def _parse_overrides(overrides) -> list[tuple[str, Any]]:
    out = []
    for o in overrides or []:
        if "=" not in o:
            raise ConfigError("--set", o, "KEY=VALUE, e.g. --set vehicle.vx=20")
        k, v = o.split("=", 1)
        k = k.strip()
        if not k:
            raise ConfigError("--set", o, "KEY=VALUE with a non-empty key")
        out.append((k, _parse_value(v.strip())))
    return out


def _check_unknown(table: dict, allowed, prefix: str) -> None:
    for k in table:
        if k not in allowed:
            import difflib

            near = difflib.get_close_matches(k, list(allowed), n=1) or \
                [a for a in allowed if k.lower().startswith(a.lower()) or a.lower().startswith(k.lower())][:1]
            hint = f" Did you mean `{prefix + '.' if prefix else ''}{near[0]}`?" if near else ""
            raise ConfigError(f"{prefix + '.' if prefix else ''}{k}", table[k],
                              "one of the keys " + ", ".join(repr(a) for a in allowed), "Unknown key." + hint)


def load_config(path: str | Path | None = None, *, preset: str | None = None, overrides=(),
                data: dict | None = None) -> Config:
    """Load, merge and validate a config.

    Parameters
    ----------
    path : path, optional
        TOML file.
    preset : str, optional
        Preset name used when the file names none (CLI ``--preset``).
    overrides : sequence of str
        ``"key.path=value"`` strings (CLI ``--set``).
    data : dict, optional
        An already-parsed config (instead of ``path``).

    Raises
    ------
    ConfigError
        Naming the key path, the value given and what is allowed.
    """
    source = ""
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise ConfigError("CONFIG", str(path), "an existing TOML file")
        try:
            user = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as e:
            raise ConfigError("CONFIG", str(path), "a valid TOML file", f"TOML syntax error: {e}.") from None
        source = str(p)
    else:
        user = copy.deepcopy(data) if data is not None else {}
    set_paths = set()  # the keys --set gives: a layer above the file's tables (config.tire_data)
    for k, v in _parse_overrides(overrides):
        _set_path(user, k, v)
        set_paths.add(k)

    _check_unknown(user, ["preset", *SCHEMA, "tire"], "")
    name = user.pop("preset", preset)
    base = _preset_dict(name) if name is not None else {}

    merged: dict = {}
    defaults = _default_tables()
    for sec in SCHEMA:
        t = user.get(sec, {})
        if not isinstance(t, dict):
            raise ConfigError(sec, t, f"a table [{sec}]")
        _check_unknown(t, SCHEMA[sec], sec)
        inherited = dict(base.get(sec, {}))
        if sec == "controller" and ("gain" in t or "poles" in t or "statespace" in t):
            # the user's choice of feedback replaces the preset's, instead of clashing with it
            inherited.pop("gain", None)
            inherited.pop("poles", None)
            inherited.pop("statespace", None)
        merged[sec] = {**defaults.get(sec, {}), **inherited, **t}

    # tires: preset.tire.<axle> <- user.tire (shared keys) <- user.tire.<axle>
    ut = user.get("tire", {})
    if not isinstance(ut, dict):
        raise ConfigError("tire", ut, "a table [tire] (with optional [tire.front] / [tire.rear])")
    _check_unknown(ut, [*TIRE_KEYS, "front", "rear"], "tire")
    shared = {k: v for k, v in ut.items() if k not in ("front", "rear")}
    tires = {}
    for axle in ("front", "rear"):
        ua = ut.get(axle, {})
        if not isinstance(ua, dict):
            raise ConfigError(f"tire.{axle}", ua, f"a table [tire.{axle}]")
        _check_unknown(ua, TIRE_KEYS, f"tire.{axle}")
        tires[axle] = {**base.get("tire", {}).get(axle, {}), **shared, **ua}
        # changing the pressure kind drops the old kind's extra keys
        if "pressure" in shared or "pressure" in ua:
            kind = tires[axle]["pressure"]
            for extra in ("pressure_decay", "pressure_xi", "pressure_p", "pressure_normalize"):
                if extra in tires[axle] and extra not in ua and extra not in shared:
                    if not (kind == "exponential" and extra == "pressure_decay") and \
                       not (kind == "table" and extra != "pressure_decay"):
                        tires[axle].pop(extra)
        # physical tire data (Fz = "static", cornering_stiffness, ..., tir) → σ0, L, φ, μ
        tires[axle] = resolve_tire_data(axle, tires[axle], shared, ua, merged["vehicle"], source, _build_tire,
                                        set_paths)

    params = _build_params(merged, tires)
    check_load_plausible(params, g=merged["vehicle"].get("g", STANDARD_GRAVITY))
    sections = {}
    for sec in SECTIONS:
        sections[sec] = {k: SCHEMA[sec][k].check(v, f"{sec}.{k}") for k, v in merged[sec].items()}
    c = sections["controller"]
    if "gain" in c and "poles" in c:
        raise ConfigError("controller.poles", merged["controller"]["poles"],
                          "either `gain` or `poles`, not both", "Remove one of the two keys.")
    if "statespace" in c:
        if "gain" in c or "poles" in c:
            other = "gain" if "gain" in c else "poles"
            raise ConfigError("controller.statespace", c["statespace"], f"either `statespace` or `{other}`, not both",
                              "A dynamic controller replaces the state-feedback gain: remove one of the two keys.")
        ss = Path(c["statespace"]).expanduser()
        if not ss.is_absolute() and source:
            ss = Path(source).parent / ss
        load_controller(ss).check_for(params.vehicle.chi)  # its checks now, with the key named
        c["statespace"] = str(ss)
    if sections["input"]["kind"] == "csv" and "file" not in sections["input"]:
        raise ConfigError("input.file", None, 'a CSV file path when input.kind = "csv"')
    s = sections["simulation"]
    # the driver samples at min(output_dt, t_end): the time series must fit in memory
    check_samples(s["t_end"], min(s["output_dt"], s["t_end"]))

    resolved = {"preset": name} if name else {}
    resolved.update(params_to_dict(params))
    for sec in SECTIONS:
        resolved[sec] = copy.deepcopy(merged[sec])
    if resolved.get("preset") is None:
        resolved.pop("preset", None)
    return Config(params=params, sections=sections, resolved=resolved, source=source)


def _value(t: dict, f: Field, path: str):
    """The checked value of key ``f.name`` of table ``t``, else its default (:attr:`Field.default`).

    Raises
    ------
    ConfigError
        For a bad value, or a missing key without a default (:data:`REQUIRED`).
    """
    if f.name in t:
        return f.check(t[f.name], path)
    if f.required:
        raise ConfigError(path, None, f.doc, 'The key is missing: add it, or start from `preset = "paper"`.')
    return f.check(copy.deepcopy(f.default), path)


def _build_tire(t: dict, prefix: str) -> TireParams:
    vals = {}
    for k in ("Fz", "L", "sigma0", "sigma1", "sigma2", "phi", "eps", "carcass", "mu", "g", "pressure"):
        vals[k] = _value(t, TIRE_KEYS[k], f"{prefix}.{k}")
    for k in ("pressure_decay", "pressure_xi", "pressure_p", "pressure_normalize"):
        if k in t:
            vals[k] = TIRE_KEYS[k].check(t[k], f"{prefix}.{k}")
    kind = vals["pressure"]
    normalize = vals.get("pressure_normalize", TIRE_KEYS["pressure_normalize"].default)
    if kind == "exponential":
        lam = vals.get("pressure_decay")
        if lam is None:
            raise ConfigError(f"{prefix}.pressure_decay", None,
                              f'{range_of("tire.pressure_decay").text()} when pressure = "exponential"')
        pr = pressure_from_name("exponential", f"{prefix}.pressure", decay=lam)
    elif kind == "table":
        if "pressure_xi" not in vals or "pressure_p" not in vals:
            raise ConfigError(f"{prefix}.pressure_xi", vals.get("pressure_xi"),
                              'two lists `pressure_xi` and `pressure_p` when pressure = "table"')
        xi, pv = vals["pressure_xi"], vals["pressure_p"]
        if len(xi) < 4:
            raise ConfigError(f"{prefix}.pressure_xi", xi, "a list of ≥ 4 samples ξ from 0 to 1")
        if len(pv) != len(xi):
            raise ConfigError(f"{prefix}.pressure_p", pv, f"a list of {len(xi)} samples p(ξ), one per pressure_xi")
        pr = Custom.from_table(xi, pv, f"{prefix}.pressure_xi")
    else:
        for k in ("pressure_decay", "pressure_xi", "pressure_p"):
            if k in vals:
                raise ConfigError(f"{prefix}.{k}", vals[k], f"no `{k}` with pressure = {kind!r}",
                                  "Remove the key or change `pressure`.")
        pr = pressure_from_name(kind, f"{prefix}.pressure")
    pr = pr.check(f"{prefix}.pressure", normalize=normalize)
    g = None if vals["g"] == "mu" else vals["g"]
    return TireParams(Fz=vals["Fz"], L=vals["L"], sigma0=vals["sigma0"], sigma1=vals["sigma1"],
                      sigma2=vals["sigma2"], phi=vals["phi"], mu=vals["mu"], g=g, eps=vals["eps"],
                      pressure=pr, carcass=vals["carcass"])


#: a per-tire load within [1/LOAD_TOLERANCE, LOAD_TOLERANCE] × its static share of m·g passes silently
LOAD_TOLERANCE = 1.5


def check_load_plausible(params: Params, g: float = STANDARD_GRAVITY) -> None:
    """``tire.*.Fz`` [N per tire] against the static share of the vehicle's weight m·g.

    The static per-tire loads are m g l₂/(2l) (front) and m g l₁/(2l) (rear). A load that is
    plausible only in kN (1000 × it is within :data:`LOAD_TOLERANCE` of the static load:
    ``Fz = 2.66``) is refused. Any other load more than :data:`LOAD_TOLERANCE` off warns: it could
    be meant (a load transfer, a test rig), or be the whole axle's load (said when a factor 2 fits).

    Raises
    ------
    ConfigError
        Naming ``tire.front.Fz`` or ``tire.rear.Fz``, the value, the static load and the kN slip.
    """
    v = params.vehicle
    loads = static_loads(v.m, v.l1, v.l2, g)

    def near(ratio):
        return 1.0 / LOAD_TOLERANCE <= ratio <= LOAD_TOLERANCE

    for axle, tire, ref in (("front", params.front, loads[0]), ("rear", params.rear, loads[1])):
        ratio = tire.Fz / ref
        if near(ratio):
            continue
        key = f"tire.{axle}.Fz"
        what = (f"{tire.Fz:g} N per tire is {ratio:.3g} × the static load m·g·l_{2 if axle == 'front' else 1}/(2l) "
                f"= {ref:.5g} N of vehicle.m = {v.m:g} kg")
        if near(1000.0 * ratio):
            raise ConfigError(key, tire.Fz, f"a per-tire load in newtons near the static {ref:.5g} N",
                              f"This looks like kN: {tire.Fz:g} kN = {1000.0 * tire.Fz:g} N. {what}. Give the "
                              "load in N per tire, or `Fz = \"static\"`.")
        hint = ("the whole axle's load? Fz is per tire" if near(ratio / 2.0)
                else "a load transfer or another axle split?")
        warnings.warn(f"{key}: {what}; {hint} (`Fz = \"static\"` gives the static share)", UserWarning, stacklevel=3)


def _build_params(merged: dict, tires: dict) -> Params:
    v = merged["vehicle"]
    veh = VehicleParams(**{k: _value(v, f, f"vehicle.{k}") for k, f in VEHICLE_KEYS.items()
                           if k in VehicleParams.__dataclass_fields__})
    _value(v, VEHICLE_KEYS["g"], "vehicle.g")  # gravity of the static loads: checked, not a parameter
    front = _build_tire(tires["front"], "tire.front")
    rear = _build_tire(tires["rear"], "tire.rear")
    Lbar = _value(merged["model"], SCHEMA["model"]["Lbar"], "model.Lbar")
    return Params(vehicle=veh, front=front, rear=rear, Lbar=Lbar)
