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
test that enumerates every field with a bad value. It is also the one home of the defaults:

* every key of ``[initial]``, ``[controller]``, ``[input]``, ``[simulation]`` and ``[chart]``
  has its :attr:`Field.default` (:func:`default_sections`; the simulation driver reads them
  too);
* the optional keys of ``[vehicle]``, ``[model]`` and ``[tire]`` take their defaults from the
  parameter dataclasses (:class:`~singletrack.params.TireParams` and friends), so a config
  that leaves a key out and ``TireParams()`` agree;
* the physical values of a preset live in the preset (:data:`singletrack.params.PRESETS`,
  :data:`singletrack.params.PRESET_SECTIONS`).

Numbers are checked against their physical ranges, :data:`singletrack.checks.RANGES`, the
table the parameter objects use too; the allowed names of pressures, carcasses, input kinds
and schemes are read from their registries.
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import tomllib

from .checks import check_gain, check_key, check_poles, check_samples, range_of
from .errors import ConfigError
from .params import LBARS, PRESET_SECTIONS, PRESETS, Params, TireParams, VehicleParams
from .tire.carcass import CARCASSES
from .tire.friction import friction_from_config
from .tire.pressure import PRESSURES, Custom, pressure_from_name

__all__ = ["Config", "load_config", "commented_config", "SCHEMA", "params_to_dict", "default_sections",
           "TIRE_KEYS", "VEHICLE_KEYS", "Field", "REQUIRED", "UNSET"]


# ------------------------------------------------------------------------------------------
# fields
# ------------------------------------------------------------------------------------------


class _Marker:
    """A default that is no value: :data:`REQUIRED` or :data:`UNSET`."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return self.name


#: Default of a key that must be given (or inherited from a preset).
REQUIRED = _Marker("REQUIRED")
#: Default of an optional key that is absent unless given (``controller.gain``, ``input.file``, ...).
UNSET = _Marker("UNSET")


@dataclass(frozen=True)
class Field:
    """One config key: its check, its default, its comment and bad values for tests.

    Parameters
    ----------
    name : str
        The key.
    doc : str
        What the key is, with its unit (the comment of the commented config).
    check : callable
        ``check(value, path)`` → the validated value, or :class:`ConfigError` naming ``path``.
    bad : tuple
        Values the check must reject (the schema test enumerates them).
    default : object
        The value of a key left out: a TOML value, :data:`REQUIRED` or :data:`UNSET`.
    allowed : callable, optional
        ``allowed()`` → the allowed values in words, for the comment (registries, ranges).
    """

    name: str
    doc: str
    check: Callable[[Any, str], Any]
    bad: tuple = ()
    default: Any = UNSET
    allowed: Callable[[], str] | None = None

    @property
    def optional(self) -> bool:
        """An optional key without a default (absent unless given)."""
        return self.default is UNSET

    @property
    def required(self) -> bool:
        """A key without a default that must be given or inherited from a preset."""
        return self.default is REQUIRED

    @property
    def has_default(self) -> bool:
        """A key that takes :attr:`default` when left out."""
        return not (self.default is UNSET or self.default is REQUIRED)


def _words(opts) -> str:
    return "one of " + ", ".join(repr(o) for o in opts)


def _num(key: str) -> Callable[[Any, str], Any]:
    """A number in the physical range of ``key`` (:data:`singletrack.checks.RANGES`)."""
    if range_of(key) is None:  # pragma: no cover - a schema bug
        raise KeyError(f"no range for {key!r}")
    return lambda v, p: check_key(v, key, p)


def _range_words(key: str) -> Callable[[], str]:
    return lambda: range_of(key).text()


def _choice(options: Callable[[], tuple], hint: str = "") -> Callable[[Any, str], Any]:
    """One of ``options()`` (read when checking, so registries extended at run time count)."""

    def f(v, p):
        opts = options()
        if isinstance(v, bool) or not isinstance(v, (str, int)) or v not in opts:
            raise ConfigError(p, v, _words(opts), hint)
        return v

    return f


def _bool(v, p):
    if not isinstance(v, bool):
        raise ConfigError(p, v, "true or false")
    return v


def _list_of_numbers(key: str):
    def f(v, p):
        if not isinstance(v, list):
            rng = range_of(key)
            raise ConfigError(p, v, f"a list of numbers, each {rng.text()}")
        return [check_key(x, key, f"{p}[{i}]") for i, x in enumerate(v)]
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
                out.append([check_key(y, "initial.z", f"{p}[{i}][{j}]") for j, y in enumerate(x)])
            else:
                out.append(check_key(x, "initial.z", f"{p}[{i}]"))
        return out
    raise ConfigError(p, v, '"steady" or [z1, z2] (a number or a list of samples per axle)')


def _gain(v, p):
    F = check_gain(v, p).tolist()
    return [[check_key(x, "controller.gain", f"{p}[{i}][{j}]") for j, x in enumerate(row)] for i, row in enumerate(F)]


def _poles(v, p):
    return check_poles(v, p)


def _saturation(v, p):
    if v is False or v == "none":
        return None
    return check_key(v, "controller.saturation", p)


def _str(v, p):
    if not isinstance(v, str) or not v:
        raise ConfigError(p, v, "a non-empty string")
    return v


def _dt(v, p):
    if v == "auto":
        return v
    return check_key(v, "simulation.dt", p)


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


# registries read when a value is checked (lazily: the control laws and the schemes are
# compiled code that importing the config must not load)


def _pressures() -> tuple:
    return (*PRESSURES, "table")


def _carcasses() -> tuple:
    return tuple(CARCASSES)


def _input_kinds() -> tuple:
    from .control import laws

    return tuple(laws.INPUT_KINDS)


def _delay_initial() -> tuple:
    from .control import laws

    return laws.DELAY_INITIAL


def _schemes() -> tuple:
    from .schemes import SCHEMES

    return (*SCHEMES, "default")


def _choice_words(options: Callable[[], tuple]) -> Callable[[], str]:
    return lambda: _words(options())


def _param_defaults() -> tuple[dict, dict]:
    """Config form of the parameter dataclasses' defaults: (vehicle and model, tire)."""
    v = VehicleParams()
    return {"chi": v.chi, "Lbar": Params.__dataclass_fields__["Lbar"].default}, _tire_to_dict(TireParams())


def _tire_to_dict(t: TireParams) -> dict:
    d = {"Fz": t.Fz, "L": t.L, "sigma0": t.sigma0, "sigma1": t.sigma1, "sigma2": t.sigma2, "phi": t.phi,
         "mu": t.mu.to_config(), "g": "mu" if t.g is None else t.g.to_config(), "eps": t.eps,
         "carcass": t.carcass}
    d.update(t.pressure.to_config())
    return d


_VEHICLE_DEFAULT, _TIRE_DEFAULT = _param_defaults()


def _vnum(name: str, doc: str, bad: tuple) -> Field:
    key = f"vehicle.{name}"
    return Field(name, doc, _num(key), bad, REQUIRED, _range_words(key))


def _tnum(name: str, doc: str, bad: tuple, default=REQUIRED) -> Field:
    key = f"tire.{name}"
    return Field(name, doc, _num(key), bad, default, _range_words(key))


def _snum(sec: str, name: str, doc: str, bad: tuple, default) -> Field:
    key = f"{sec}.{name}"
    return Field(name, doc, _num(key), bad, default, _range_words(key))


VEHICLE_KEYS = {
    "vx": _vnum("vx", "longitudinal speed v_x [m/s]", (0.0, -5.0, "fast")),
    "m": _vnum("m", "vehicle mass m [kg]", (0.0, -1.0, float("nan"))),
    "Iz": _vnum("Iz", "yaw moment of inertia I_z [kg m^2]", (0.0, -2.0)),
    "l1": _vnum("l1", "CG to front axle l_1 [m]", (0.0, "1.4")),
    "l2": _vnum("l2", "CG to rear axle l_2 [m]", (-1.0,)),
    "chi": Field("chi", "rear steering actuation χ: 0 front only, 1 all-wheel [-]", _choice(lambda: (0, 1)),
                 (2, 0.5), _VEHICLE_DEFAULT["chi"], lambda: "0 or 1"),
}

TIRE_KEYS = {
    "Fz": _tnum("Fz", "vertical load F_z [N]", (0.0, -100.0)),
    "L": _tnum("L", "contact-patch length L [m]", (0.0, -0.1, float("nan"))),
    "sigma0": _tnum("sigma0", "normalized micro-stiffness σ0 [1/m]", (0.0, -3.0)),
    "sigma1": _tnum("sigma1", "normalized micro-damping σ1 [s/m] (rigid carcass only)", (-1.0,),
                    _TIRE_DEFAULT["sigma1"]),
    "sigma2": _tnum("sigma2", "viscous coefficient σ2 [s/m] (rigid carcass only)", (-1.0,), _TIRE_DEFAULT["sigma2"]),
    "phi": _tnum("phi", "carcass structural parameter φ, ψ = 1 − φ (flexible carcass)", (0.0, 1.5, -0.2),
                 _TIRE_DEFAULT["phi"]),
    "mu": Field("mu", 'friction coefficient μ: a number, or {law = "stribeck", mu_c, mu_s, v_s, delta}',
                _friction, (0.0, -1.0, "high", {"law": "magic"}), REQUIRED, _range_words("tire.mu")),
    "g": Field("g", 'friction function g: "mu" (g = μ, Dahl), a number or a Stribeck table', _g, (0.0, "nu"),
               _TIRE_DEFAULT["g"]),
    "eps": _tnum("eps", "regularization ε [rad²] in |α|_ε = sqrt(α² + ε)", (-1e-3,), _TIRE_DEFAULT["eps"]),
    "pressure": Field("pressure", "pressure distribution", _choice(_pressures), ("triangular", 3),
                      _TIRE_DEFAULT["pressure"], _choice_words(_pressures)),
    "pressure_decay": Field("pressure_decay", "decay λ of the exponential pressure [-]",
                            _num("tire.pressure_decay"), (0.0, -1.0), UNSET, _range_words("tire.pressure_decay")),
    "pressure_xi": Field("pressure_xi", "table pressure: ξ samples from 0 to 1", _list_of_numbers("tire.pressure_xi"),
                         ("x",), UNSET),
    "pressure_p": Field("pressure_p", "table pressure: p(ξ) samples (∫p = 1)", _list_of_numbers("tire.pressure_p"),
                        ("x",), UNSET),
    "pressure_normalize": Field("pressure_normalize", "rescale a table pressure to ∫p = 1", _bool, ("yes",),
                                False, lambda: "true or false"),
    "carcass": Field("carcass", 'tire carcass: "rigid" (Parametrization 1) or "flexible" (Parametrization 2)',
                     _choice(_carcasses), ("stiff",), _TIRE_DEFAULT["carcass"], _choice_words(_carcasses)),
}

SCHEMA: dict[str, dict[str, Field]] = {
    "vehicle": VEHICLE_KEYS,
    "model": {"Lbar": Field("Lbar", 'characteristic length L̄: "mean" = (L1+L2)/2 or "max"',
                            _choice(lambda: LBARS), ("min",), _VEHICLE_DEFAULT["Lbar"], _choice_words(lambda: LBARS))},
    "initial": {
        "beta": _snum("initial", "beta", "initial sideslip angle β0 [rad] (default: the paper's case)",
                      ("a", float("inf")), 0.03),
        "r": _snum("initial", "r", "initial yaw rate r0 [rad/s] (default: the paper's case)", (float("nan"),), -0.25),
        "z": Field("z", 'initial bristle deflection: [z1, z2] (uniform) or "steady" (ẑ(ξ, α(X0)))', _z0,
                   ("flat", [1.0]), [0.027, 0.033], _range_words("initial.z")),
    },
    "controller": {
        "gain": Field("gain", "state-feedback gain F, U = U* + F (X(t−δ_U) − X*)", _gain,
                      ([[1.0, 2.0]], "big", [[1e4, 0.0], [0.0, 0.0]]), UNSET, _range_words("controller.gain")),
        "poles": Field("poles", "or: reduced closed-loop poles [p1, p2] [1/s] for pole placement", _poles,
                       ([-1.0], [1.0, -2.0]), UNSET, _range_words("controller.poles")),
        "delay": _snum("controller", "delay", "input delay δ_U [s]", (-0.01,), 0.0),
        "saturation": Field("saturation", 'steering saturation |δ| ≤ value [rad], or "none"', _saturation,
                            (0.0, -1.0), "none", _range_words("controller.saturation")),
        "delay_initial": Field("delay_initial", 'feedback before t = δ_U: "zero" (Simulink Transport Delay) or "hold"',
                               _choice(_delay_initial), ("keep",), "zero"),
    },
    "input": {
        "kind": Field("kind", "open-loop steering profile", _choice(_input_kinds), ("square",), "constant",
                      _choice_words(_input_kinds)),
        "delta1": _snum("input", "delta1", "front steering amplitude or value [rad]", ("x",), 0.0),
        "delta2": _snum("input", "delta2", "rear steering amplitude or value [rad] (χ = 1)", ("x",), 0.0),
        "t0": _snum("input", "t0", "start time of step / sine / ramp [s]", (-1.0,), 0.0),
        "frequency": _snum("input", "frequency", "sine frequency [Hz]", (0.0,), 1.0),
        "rate": _snum("input", "rate", "ramp rate [rad/s]", ("x",), 0.0),
        "file": Field("file", "CSV file with columns t, delta1[, delta2] (kind = \"csv\")", _str, (3,), UNSET),
    },
    "simulation": {
        "t_end": _snum("simulation", "t_end", "final time [s]", (0.0, -1.0), 1.0),
        "scheme": Field("scheme", "PDE scheme (see `singletrack schemes`)",
                        _choice(_schemes, "Registered schemes are listed by `singletrack schemes`."), (3,),
                        "default", _choice_words(_schemes)),
        "nxi": _snum("simulation", "nxi", "grid cells / collocation points per tire (0 = scheme default)",
                     (-3, 2.5), 0),
        "dt": Field("dt", 'time step [s] or "auto"', _dt, (0.0, -1e-6), "auto", _range_words("simulation.dt")),
        "rtol": _snum("simulation", "rtol", "requested relative accuracy of β, r (sets grid and step)", (0.0, 2.0),
                      1e-5),
        "output_dt": _snum("simulation", "output_dt", "sampling interval of the saved results [s]", (0.0,), 1e-3),
        "bound_beta": _snum("simulation", "bound_beta", "divergence bound |β| [rad]", (0.0,), 1.5),
        "bound_r": _snum("simulation", "bound_r", "divergence bound |r| [rad/s]", (0.0,), 20.0),
        "bound_z": _snum("simulation", "bound_z", "divergence bound |z| [-]", (0.0,), 50.0),
    },
    "chart": {
        "x": Field("x", 'x axis "KEY:LO:HI:N[:log]"', _axis,
                   ("vx:1:2", "vx:2:1:10", "vx:1:2:10:cubic", "vx:0:2:10:log"), "vx:0.2:60:200"),
        "y": Field("y", 'y axis "KEY:LO:HI:N"', _axis, ("understeer_index",), "understeer_index:0.4:1.6:200"),
        "n": _snum("chart", "n", "Chebyshev points per tire for the spectrum", (2, 4.5), 24),
        "chunk": _snum("chart", "chunk", "cells per checkpointed chunk", (0,), 400),
        "tolerance": _snum("chart", "tolerance", "marginal band |max Re λ| < tolerance [1/s]", (0.0,), 1e-6),
    },
}

#: The sections of run settings (not parameters), in the order of the resolved config.
SECTIONS = ("initial", "controller", "input", "simulation", "chart")


def _default_tables() -> dict[str, dict]:
    """The defaults of the run-settings sections as TOML values (``saturation = "none"``)."""
    return {sec: {k: copy.deepcopy(f.default) for k, f in SCHEMA[sec].items() if f.has_default}
            for sec in SECTIONS}


def default_sections(sections=SECTIONS) -> dict[str, dict]:
    """The validated defaults of the run-settings sections (what a config without them loads to).

    Parameters
    ----------
    sections : sequence of str
        Which of ``initial``, ``controller``, ``input``, ``simulation``, ``chart``.

    Returns
    -------
    dict
        ``{section: {key: value}}``, each value as :attr:`Field.check` returns it
        (``controller.saturation`` is None for ``"none"``); optional keys without a default
        (``controller.gain``, ``input.file``) are absent.
    """
    return copy.deepcopy(_checked_defaults(tuple(sections)))


@functools.lru_cache(maxsize=16)
def _checked_defaults(sections: tuple) -> dict:
    # the defaults are constants of the schema: check them once per process (simulate reads them on every call)
    raw = _default_tables()
    return {sec: {k: SCHEMA[sec][k].check(v, f"{sec}.{k}") for k, v in raw[sec].items()} for sec in sections}


# ------------------------------------------------------------------------------------------
# parameters <-> dict
# ------------------------------------------------------------------------------------------


def params_to_dict(p: Params) -> dict:
    """Parameter object → nested config dict (vehicle, model, tire.front, tire.rear)."""
    v = p.vehicle
    return {
        "vehicle": {"vx": v.vx, "m": v.m, "Iz": v.Iz, "l1": v.l1, "l2": v.l2, "chi": v.chi},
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
    for k, v in _parse_overrides(overrides):
        _set_path(user, k, v)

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
        if sec == "controller" and ("gain" in t or "poles" in t):
            # the user's choice of feedback replaces the preset's, instead of clashing with it
            inherited.pop("gain", None)
            inherited.pop("poles", None)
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

    params = _build_params(merged, tires)
    sections = {}
    for sec in SECTIONS:
        sections[sec] = {k: SCHEMA[sec][k].check(v, f"{sec}.{k}") for k, v in merged[sec].items()}
    c = sections["controller"]
    if "gain" in c and "poles" in c:
        raise ConfigError("controller.poles", merged["controller"]["poles"],
                          "either `gain` or `poles`, not both", "Remove one of the two keys.")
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


def _build_params(merged: dict, tires: dict) -> Params:
    v = merged["vehicle"]
    veh = VehicleParams(**{k: _value(v, f, f"vehicle.{k}") for k, f in VEHICLE_KEYS.items()})
    front = _build_tire(tires["front"], "tire.front")
    rear = _build_tire(tires["rear"], "tire.rear")
    Lbar = _value(merged["model"], SCHEMA["model"]["Lbar"], "model.Lbar")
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
            doc = f.doc + (f"; allowed: {f.allowed()}" if f.allowed is not None else "")
            if k in table:
                lines.append(f"# {doc}")
                lines.append(f"{k} = {_toml_value(table[k])}")
            elif f.optional:
                lines.append(f"# {doc}  (optional, unset)")
            elif f.has_default:
                lines.append(f"# {doc}  (optional, default {_toml_value(f.default)})")
        lines.append("")

    section("vehicle", r["vehicle"], VEHICLE_KEYS)
    section("model", r["model"], SCHEMA["model"])
    lines.append("# [tire] would apply to both axles; [tire.front] / [tire.rear] to one.")
    for axle in ("front", "rear"):
        section(f"tire.{axle}", r["tire"][axle], TIRE_KEYS)
    for sec in SECTIONS:
        section(sec, r[sec], SCHEMA[sec])
    return "\n".join(lines)
