r"""TOML configs ↔ parameter objects (docs/interfaces.md).

* ``preset = "paper"`` inherits Table ``tab:parameters2`` (and the paper's simulation case);
  the keys given override it.
* ``[tire]`` applies to both axles, ``[tire.front]`` / ``[tire.rear]`` to one.
* ``--set key=value`` overrides any key (the value is read as TOML, else as a string).
* Unknown keys are errors that name the key and the allowed ones; every value is checked for
  type and range, and the message names the key path, the value and the allowed range.
* :func:`commented_config` prints a complete, commented file that loads back to the same
  parameters.

The schema :data:`SCHEMA` is the single source for validation, the commented file and the
test that enumerates every field with a bad value.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import tomllib

from .checks import check_gain, check_number, check_poles
from .errors import ConfigError
from .params import PRESETS, Params, TireParams, VehicleParams
from .tire.friction import friction_from_config
from .tire.pressure import Custom, pressure_from_name

__all__ = ["Config", "load_config", "commented_config", "SCHEMA", "params_to_dict",
           "TIRE_KEYS", "VEHICLE_KEYS"]


# ------------------------------------------------------------------------------------------
# value checks
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Field:
    """One config key: its check, its default comment and a bad value for tests."""

    name: str
    doc: str
    check: Callable[[Any, str], Any]
    bad: tuple = ()
    optional: bool = False


def _num(lo=None, hi=None, lo_open=False, hi_open=False, unit="", integer=False):
    return lambda v, p: check_number(v, p, lo, hi, lo_open, hi_open, unit, integer)


def _choice(*opts):
    def f(v, p):
        if v not in opts or isinstance(v, bool):
            raise ConfigError(p, v, "one of " + ", ".join(repr(o) for o in opts))
        return v
    return f


def _bool(v, p):
    if not isinstance(v, bool):
        raise ConfigError(p, v, "true or false")
    return v


def _list_of_numbers(n=None, lo=None, unit=""):
    def f(v, p):
        if not isinstance(v, list) or (n is not None and len(v) != n):
            raise ConfigError(p, v, f"a list of {n if n else 'some'} numbers" + (f" [{unit}]" if unit else ""))
        return [check_number(x, f"{p}[{i}]", lo=lo, unit=unit) for i, x in enumerate(v)]
    return f


def _friction(v, p):
    return friction_from_config(v, p)


def _g(v, p):
    if v == "mu":
        return "mu"
    return friction_from_config(v, p)


def _z0(v, p):
    if v == "steady":
        return v
    if isinstance(v, list) and len(v) == 2:
        out = []
        for i, x in enumerate(v):
            if isinstance(x, list):
                out.append([check_number(y, f"{p}[{i}][{j}]") for j, y in enumerate(x)])
            else:
                out.append(check_number(x, f"{p}[{i}]"))
        return out
    raise ConfigError(p, v, '"steady" or [z1, z2] (a number or a list of samples per axle)')


def _gain(v, p):
    return check_gain(v, p).tolist()


def _poles(v, p):
    return check_poles(v, p)


def _saturation(v, p):
    if v is False or v == "none":
        return None
    return check_number(v, p, lo=0.0, lo_open=True, unit="rad")


def _str(v, p):
    if not isinstance(v, str) or not v:
        raise ConfigError(p, v, "a non-empty string")
    return v


def _dt(v, p):
    if v == "auto":
        return v
    return check_number(v, p, lo=0.0, lo_open=True, unit="s")


def _axis(v, p):
    bad = 'an axis "KEY:LO:HI:N" or "KEY:LO:HI:N:log" with numbers LO < HI and an integer N ≥ 2'
    if not isinstance(v, str) or v.count(":") not in (3, 4):
        raise ConfigError(p, v, 'an axis "KEY:LO:HI:N[:log]", e.g. "vx:0.2:60:200"')
    key, lo, hi, n, *spacing = v.split(":")
    try:
        lo_f, hi_f, n_i = float(lo), float(hi), int(n)
    except ValueError:
        raise ConfigError(p, v, bad) from None
    if not (math.isfinite(lo_f) and math.isfinite(hi_f) and lo_f < hi_f and n_i >= 2):
        raise ConfigError(p, v, bad)
    if spacing and spacing[0] not in ("log", "lin"):
        raise ConfigError(p, v, bad, "The optional fifth field is 'log' or 'lin'.")
    if spacing and spacing[0] == "log" and lo_f <= 0:
        raise ConfigError(p, v, "LO > 0 for a log axis")
    return v


VEHICLE_KEYS = {
    "vx": Field("vx", "longitudinal speed v_x [m/s]", _num(0, lo_open=True, unit="m/s"), (0.0, -5.0, "fast")),
    "m": Field("m", "vehicle mass m [kg]", _num(0, lo_open=True, unit="kg"), (0.0, -1.0, float("nan"))),
    "Iz": Field("Iz", "yaw moment of inertia I_z [kg m^2]", _num(0, lo_open=True, unit="kg m^2"), (0.0, -2.0)),
    "l1": Field("l1", "CG to front axle l_1 [m]", _num(0, lo_open=True, unit="m"), (0.0, "1.4")),
    "l2": Field("l2", "CG to rear axle l_2 [m]", _num(0, lo_open=True, unit="m"), (-1.0,)),
    "chi": Field("chi", "rear steering actuation χ: 0 front only, 1 all-wheel [-]", _choice(0, 1), (2, 0.5)),
}

TIRE_KEYS = {
    "Fz": Field("Fz", "vertical load F_z [N]", _num(0, lo_open=True, unit="N"), (0.0, -100.0)),
    "L": Field("L", "contact-patch length L [m]", _num(0, lo_open=True, unit="m"), (0.0, -0.1, float("nan"))),
    "sigma0": Field("sigma0", "normalized micro-stiffness σ0 [1/m]", _num(0, lo_open=True, unit="1/m"), (0.0, -3.0)),
    "sigma1": Field("sigma1", "normalized micro-damping σ1 [s/m] (rigid carcass only)",
                    _num(0, unit="s/m"), (-1.0,)),
    "sigma2": Field("sigma2", "viscous coefficient σ2 [s/m] (rigid carcass only)", _num(0, unit="s/m"), (-1.0,)),
    "phi": Field("phi", "carcass structural parameter φ in (0, 1], ψ = 1 − φ (flexible carcass)",
                 _num(0, 1, lo_open=True), (0.0, 1.5, -0.2)),
    "mu": Field("mu", 'friction coefficient μ: a number, or {law = "stribeck", mu_c, mu_s, v_s, delta}',
                _friction, (0.0, -1.0, "high", {"law": "magic"})),
    "g": Field("g", 'friction function g: "mu" (g = μ, Dahl), a number or a Stribeck table', _g, (0.0, "nu")),
    "eps": Field("eps", "regularization ε ≥ 0 in |α|_ε = sqrt(α² + ε)", _num(0), (-1e-3,)),
    "pressure": Field("pressure", 'pressure distribution: "uniform", "exponential", "parabolic" or "table"',
                      _choice("uniform", "exponential", "parabolic", "table"), ("triangular", 3)),
    "pressure_decay": Field("pressure_decay", "decay λ > 0 of the exponential pressure [-]",
                            _num(0, lo_open=True), (0.0, -1.0), optional=True),
    "pressure_xi": Field("pressure_xi", "table pressure: ξ samples from 0 to 1", _list_of_numbers(lo=0.0),
                         ("x",), optional=True),
    "pressure_p": Field("pressure_p", "table pressure: p(ξ) samples (∫p = 1)", _list_of_numbers(lo=0.0),
                        ("x",), optional=True),
    "pressure_normalize": Field("pressure_normalize", "rescale a table pressure to ∫p = 1", _bool, ("yes",),
                                optional=True),
    "carcass": Field("carcass", 'tire carcass: "rigid" (Parametrization 1) or "flexible" (Parametrization 2)',
                     _choice("rigid", "flexible"), ("stiff",)),
}

SCHEMA: dict[str, dict[str, Field]] = {
    "vehicle": VEHICLE_KEYS,
    "model": {"Lbar": Field("Lbar", 'characteristic length L̄: "mean" = (L1+L2)/2 or "max"',
                            _choice("mean", "max"), ("min",))},
    "initial": {
        "beta": Field("beta", "initial sideslip angle β0 [rad]", _num(unit="rad"), ("a", float("inf"))),
        "r": Field("r", "initial yaw rate r0 [rad/s]", _num(unit="rad/s"), (float("nan"),)),
        "z": Field("z", 'initial bristle deflection: [z1, z2] (uniform) or "steady" (ẑ(ξ, α(X0)))', _z0,
                   ("flat", [1.0])),
    },
    "controller": {
        "gain": Field("gain", "state-feedback gain F, U = U* + F (X(t−δ_U) − X*)", _gain,
                      ([[1.0, 2.0]], "big"), optional=True),
        "poles": Field("poles", "or: reduced closed-loop poles [p1, p2] [1/s] for pole placement", _poles,
                       ([-1.0], [1.0, -2.0]), optional=True),
        "delay": Field("delay", "input delay δ_U [s]", _num(0, unit="s"), (-0.01,)),
        "saturation": Field("saturation", 'steering saturation |δ| ≤ value [rad], or "none"', _saturation,
                            (0.0, -1.0)),
        "delay_initial": Field("delay_initial", 'feedback before t = δ_U: "zero" (Simulink Transport Delay) or "hold"',
                               _choice("zero", "hold"), ("keep",)),
    },
    "input": {
        "kind": Field("kind", 'open-loop steering profile: "constant", "step", "sine", "ramp" or "csv"',
                      _choice("constant", "step", "sine", "ramp", "csv"), ("square",)),
        "delta1": Field("delta1", "front steering amplitude or value [rad]", _num(unit="rad"), ("x",)),
        "delta2": Field("delta2", "rear steering amplitude or value [rad] (χ = 1)", _num(unit="rad"), ("x",)),
        "t0": Field("t0", "start time of step / sine / ramp [s]", _num(0, unit="s"), (-1.0,)),
        "frequency": Field("frequency", "sine frequency [Hz]", _num(0, lo_open=True, unit="Hz"), (0.0,)),
        "rate": Field("rate", "ramp rate [rad/s]", _num(unit="rad/s"), ("x",)),
        "file": Field("file", "CSV file with columns t, delta1[, delta2] (kind = \"csv\")", _str, (3,),
                      optional=True),
    },
    "simulation": {
        "t_end": Field("t_end", "final time [s]", _num(0, lo_open=True, unit="s"), (0.0, -1.0)),
        "scheme": Field("scheme", "PDE scheme (see `singletrack schemes`)", _str, (3,)),
        "nxi": Field("nxi", "grid cells / collocation points per tire (0 = scheme default)",
                     _num(0, integer=True), (-3, 2.5)),
        "dt": Field("dt", 'time step [s] or "auto"', _dt, (0.0, -1e-6)),
        "rtol": Field("rtol", "requested relative accuracy of β, r (sets grid and step)",
                      _num(0, 1, lo_open=True, hi_open=True), (0.0, 2.0)),
        "output_dt": Field("output_dt", "sampling interval of the saved results [s]",
                           _num(0, lo_open=True, unit="s"), (0.0,)),
        "bound_beta": Field("bound_beta", "divergence bound |β| [rad]", _num(0, lo_open=True, unit="rad"), (0.0,)),
        "bound_r": Field("bound_r", "divergence bound |r| [rad/s]", _num(0, lo_open=True, unit="rad/s"), (0.0,)),
        "bound_z": Field("bound_z", "divergence bound |z| [-]", _num(0, lo_open=True), (0.0,)),
    },
    "chart": {
        "x": Field("x", 'x axis "KEY:LO:HI:N[:log]"', _axis, ("vx:1:2", "vx:2:1:10", "vx:1:2:10:cubic", "vx:0:2:10:log")),
        "y": Field("y", 'y axis "KEY:LO:HI:N"', _axis, ("understeer_index",)),
        "n": Field("n", "Chebyshev points per tire for the spectrum", _num(4, integer=True), (2, 4.5)),
        "chunk": Field("chunk", "cells per checkpointed chunk", _num(1, integer=True), (0,)),
        "tolerance": Field("tolerance", "marginal band |max Re λ| < tolerance [1/s]", _num(0, lo_open=True),
                           (0.0,)),
    },
}

_DEFAULT_SECTIONS = {
    "initial": {"beta": 0.03, "r": -0.25, "z": [0.027, 0.033]},
    "controller": {"delay": 0.0, "saturation": "none", "delay_initial": "zero"},
    "input": {"kind": "constant", "delta1": 0.0, "delta2": 0.0, "t0": 0.0, "frequency": 1.0, "rate": 0.0},
    "simulation": {"t_end": 1.0, "scheme": "default", "nxi": 0, "dt": "auto", "rtol": 1e-5,
                   "output_dt": 1e-3, "bound_beta": 1.5, "bound_r": 20.0, "bound_z": 50.0},
    "chart": {"x": "vx:0.2:60:200", "y": "understeer_index:0.4:1.6:200", "n": 24, "chunk": 400,
              "tolerance": 1e-6},
}

_PAPER_CASE = {
    "initial": {"beta": 0.03, "r": -0.25, "z": [0.027, 0.033]},
    "controller": {"gain": [[2.038, -0.458], [0.0, 0.0]], "delay": 0.02},
}


# ------------------------------------------------------------------------------------------
# parameters <-> dict
# ------------------------------------------------------------------------------------------


def _tire_to_dict(t: TireParams) -> dict:
    d = {"Fz": t.Fz, "L": t.L, "sigma0": t.sigma0, "sigma1": t.sigma1, "sigma2": t.sigma2, "phi": t.phi,
         "mu": t.mu.to_config(), "g": "mu" if t.g is None else t.g.to_config(), "eps": t.eps,
         "carcass": t.carcass}
    d.update(t.pressure.to_config())
    return d


def params_to_dict(p: Params) -> dict:
    """Parameter object → nested config dict (vehicle, model, tire.front, tire.rear)."""
    v = p.vehicle
    return {
        "vehicle": {"vx": v.vx, "m": v.m, "Iz": v.Iz, "l1": v.l1, "l2": v.l2, "chi": v.chi},
        "model": {"Lbar": p.Lbar},
        "tire": {"front": _tire_to_dict(p.front), "rear": _tire_to_dict(p.rear)},
    }


def _preset_dict(name: str, path: str = "preset") -> dict:
    if name not in PRESETS:
        raise ConfigError(path, name, "one of " + ", ".join(repr(k) for k in PRESETS))
    d = params_to_dict(PRESETS[name]())
    if name == "paper":
        for k, v in _PAPER_CASE.items():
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
    for k, v in _parse_overrides(overrides):
        _set_path(user, k, v)

    _check_unknown(user, ["preset", *SCHEMA, "tire"], "")
    name = user.pop("preset", preset)
    base = _preset_dict(name) if name is not None else {}

    merged: dict = {}
    for sec in SCHEMA:
        t = user.get(sec, {})
        if not isinstance(t, dict):
            raise ConfigError(sec, t, f"a table [{sec}]")
        _check_unknown(t, SCHEMA[sec], sec)
        inherited = dict(base.get(sec, {}))
        if sec == "controller" and ("gain" in t or "poles" in t):
            # the user's choice of feedback replaces the preset's, instead of clashing with it
            inherited.pop("gain", None)
            inherited.pop("poles", None)
        merged[sec] = {**_DEFAULT_SECTIONS.get(sec, {}), **inherited, **t}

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

    params = _build_params(merged, tires)
    sections = {}
    for sec in ("initial", "controller", "input", "simulation", "chart"):
        sections[sec] = {k: SCHEMA[sec][k].check(v, f"{sec}.{k}") for k, v in merged[sec].items()}
    c = sections["controller"]
    if "gain" in c and "poles" in c:
        raise ConfigError("controller.poles", merged["controller"]["poles"],
                          "either `gain` or `poles`, not both", "Remove one of the two keys.")
    if sections["input"]["kind"] == "csv" and "file" not in sections["input"]:
        raise ConfigError("input.file", None, 'a CSV file path when input.kind = "csv"')

    resolved = {"preset": name} if name else {}
    resolved.update(params_to_dict(params))
    for sec in ("initial", "controller", "input", "simulation", "chart"):
        resolved[sec] = copy.deepcopy(merged[sec])
    if resolved.get("preset") is None:
        resolved.pop("preset", None)
    return Config(params=params, sections=sections, resolved=resolved, source=source)


def _require(t: dict, key: str, path: str, doc: str):
    if key not in t:
        raise ConfigError(path, None, doc, 'The key is missing: add it, or start from `preset = "paper"`.')
    return t[key]


def _build_tire(t: dict, prefix: str) -> TireParams:
    vals = {}
    for k in ("Fz", "L", "sigma0", "sigma1", "sigma2", "phi", "eps", "carcass", "mu", "g", "pressure"):
        f = TIRE_KEYS[k]
        if k in ("sigma1", "sigma2", "eps") and k not in t:
            vals[k] = 0.0
            continue
        if k == "phi" and k not in t:
            vals[k] = 1.0
            continue
        if k == "g" and k not in t:
            vals[k] = "mu"
            continue
        if k == "pressure" and k not in t:
            vals[k] = "uniform"
            continue
        if k == "carcass" and k not in t:
            vals[k] = "rigid"
            continue
        vals[k] = f.check(_require(t, k, f"{prefix}.{k}", f.doc), f"{prefix}.{k}")
    for k in ("pressure_decay", "pressure_xi", "pressure_p", "pressure_normalize"):
        if k in t:
            vals[k] = TIRE_KEYS[k].check(t[k], f"{prefix}.{k}")
    kind = vals["pressure"]
    normalize = vals.get("pressure_normalize", False)
    if kind == "exponential":
        lam = vals.get("pressure_decay")
        if lam is None:
            raise ConfigError(f"{prefix}.pressure_decay", None, "a number > 0 when pressure = \"exponential\"")
        pr = pressure_from_name("exponential", f"{prefix}.pressure", decay=lam)
    elif kind == "table":
        if "pressure_xi" not in vals or "pressure_p" not in vals:
            raise ConfigError(f"{prefix}.pressure_xi", vals.get("pressure_xi"),
                              'two lists `pressure_xi` and `pressure_p` when pressure = "table"')
        pr = Custom.from_table(vals["pressure_xi"], vals["pressure_p"], f"{prefix}.pressure_xi")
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


def _build_params(merged: dict, tires: dict) -> Params:
    v = merged["vehicle"]
    vals = {}
    for k, f in VEHICLE_KEYS.items():
        if k == "chi" and k not in v:
            vals[k] = 0
            continue
        vals[k] = f.check(_require(v, k, f"vehicle.{k}", f.doc), f"vehicle.{k}")
    veh = VehicleParams(**vals)
    front = _build_tire(tires["front"], "tire.front")
    rear = _build_tire(tires["rear"], "tire.rear")
    Lbar = SCHEMA["model"]["Lbar"].check(merged["model"].get("Lbar", "mean"), "model.Lbar")
    return Params(vehicle=veh, front=front, rear=rear, Lbar=Lbar)


# ------------------------------------------------------------------------------------------
# commented output
# ------------------------------------------------------------------------------------------


def _toml_value(v) -> str:
    """One TOML value on one line (tables inline)."""
    import tomli_w

    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return tomli_w.dumps({"v": v}).split("=", 1)[1].strip()


def commented_config(preset: str = "paper", cfg: Config | None = None) -> str:
    """A complete, commented TOML config that loads back to the same parameters."""
    cfg = cfg if cfg is not None else load_config(preset=preset)
    r = cfg.resolved
    lines = [
        "# singletrack configuration (docs/interfaces.md). Units are SI; angles in rad.",
        f"# Generated from preset {preset!r}. Every key is listed; delete what you do not change",
        '# and keep `preset = "..."` to inherit the rest.',
        f"preset = {_toml_value(preset)}",
        "",
    ]

    def section(title, table, fields):
        lines.append(f"[{title}]")
        for k, f in fields.items():
            if k in table:
                lines.append(f"# {f.doc}")
                lines.append(f"{k} = {_toml_value(table[k])}")
            elif f.optional:
                lines.append(f"# {f.doc}  (optional, unset)")
        lines.append("")

    section("vehicle", r["vehicle"], VEHICLE_KEYS)
    section("model", r["model"], SCHEMA["model"])
    lines.append("# [tire] would apply to both axles; [tire.front] / [tire.rear] to one.")
    for axle in ("front", "rear"):
        section(f"tire.{axle}", r["tire"][axle], TIRE_KEYS)
    for sec in ("initial", "controller", "input", "simulation", "chart"):
        section(sec, r[sec], SCHEMA[sec])
    return "\n".join(lines)
