"""The config schema: every section and key, its check, its default and a bad value for tests."""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass
from typing import Any, Callable

from ..checks import check_gain, check_key, check_poles, range_of
from ..control import laws
from ..control.observer import check_outputs
from ..errors import ConfigError
from ..params import LBARS, Params, TireParams, VehicleParams
from ..schemes import SCHEMES
from ..tire.carcass import CARCASSES
from ..tire.friction import friction_from_config
from ..tire.loads import STANDARD_GRAVITY
from ..tire.pressure import PRESSURES

__all__ = ["SCHEMA", "SECTIONS", "TIRE_KEYS", "VEHICLE_KEYS", "Field", "REQUIRED", "UNSET", "default_sections"]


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


def _observer_outputs(v, p):

    return list(check_outputs(v, p))


def _observer_list(key: str, n: int | None = None):
    def f(v, p):
        rng = range_of(key)
        if not isinstance(v, list) or (n is not None and len(v) != n) or not v:
            raise ConfigError(p, v, f"a list of {n if n is not None else 'one or two'} numbers, each {rng.text()}")
        return [check_key(x, key, f"{p}[{i}]") for i, x in enumerate(v)]
    return f


def _observer_initial(v, p):
    if v in ("equilibrium", "truth"):
        return v
    if isinstance(v, list) and len(v) == 2:
        return [check_key(x, "observer.initial", f"{p}[{i}]") for i, x in enumerate(v)]
    raise ConfigError(p, v, '"equilibrium", "truth" or [beta_hat, r_hat]')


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

    return tuple(laws.INPUT_KINDS)


def _delay_initial() -> tuple:

    return laws.DELAY_INITIAL


def _schemes() -> tuple:

    return (*SCHEMES, "default")


def _choice_words(options: Callable[[], tuple]) -> Callable[[], str]:
    return lambda: _words(options())


def _param_defaults() -> tuple[dict, dict]:
    """Config form of the parameter dataclasses' defaults: (vehicle and model, tire)."""
    v = VehicleParams()
    return ({"chi": v.chi, "Lbar": Params.__dataclass_fields__["Lbar"].default, "steering_ratio": v.steering_ratio},
            _tire_to_dict(TireParams()))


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
    "steering_ratio": Field("steering_ratio", "handwheel to road-wheel steering ratio i_s [-] (handling tests only)",
                            _num("vehicle.steering_ratio"), (0.0, 0.5, "x"), _VEHICLE_DEFAULT["steering_ratio"],
                            _range_words("vehicle.steering_ratio")),
}
# gravity for `Fz = "static"` (not a parameter of the model: only the static loads read it)
VEHICLE_KEYS["g"] = Field("g", 'gravity g [m/s^2] of the static loads (tire Fz = "static")', _num("vehicle.g"),
                          (0.0, -9.8), STANDARD_GRAVITY, _range_words("vehicle.g"))

TIRE_KEYS = {
    "Fz": _tnum("Fz", 'vertical load F_z of one tire [N], or "static" (from m, l1, l2, vehicle.g)', (0.0, -100.0)),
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

# physical tire data instead of σ0, L, φ, μ (docs/vehicle.md; resolved by config.tire_data)
TIRE_KEYS.update({
    "cornering_stiffness": _tnum("cornering_stiffness", "cornering stiffness K [N/rad] instead of sigma0 "
                                 "(per tire or axle: cornering_stiffness_per)", (0.0, -1.0, "stiff"), UNSET),
    "cornering_stiffness_per": Field("cornering_stiffness_per", 'cornering_stiffness is per "tire" (axle = 2 K) '
                                     'or per "axle"', _choice(lambda: ("tire", "axle")), ("wheel", 2), "tire",
                                     lambda: "'tire' or 'axle'"),
    "relaxation_length": _tnum("relaxation_length", "lateral relaxation length σ [m] instead of phi (flexible "
                               "carcass) or of L (rigid)", (0.0, -0.5), UNSET),
    "contact_length": _tnum("contact_length", "contact-patch length [m] (the same as L)", (0.0, -0.1), UNSET),
    "peak_mu": _tnum("peak_mu", "peak friction μ_y instead of mu (a constant law)", (0.0, -1.0, "grippy"), UNSET),
    "tir": Field("tir", "Magic Formula property file (.tir, relative to the config file) instead of sigma0, L, "
                 "phi, mu; needs Fz", _str, (3, "", "no_such_file.tir"), UNSET),
    "tir_friction": Field("tir_friction", 'friction law fitted to the .tir curve: "constant" (μ) or "stribeck"',
                          _choice(lambda: ("constant", "stribeck")), ("magic",), "constant",
                          lambda: "'constant' or 'stribeck'"),
})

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
        "statespace": Field("statespace", "or: a dynamic controller δU = K(s) δy, a .npz or .mat file with A, B, C, D, "
                            "inputs (of beta, r, ay) and outputs (of delta1, delta2), relative to the config file",
                            _str, (3, ""), UNSET),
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
        "rise_time": _snum("input", "rise_time", "rise time of the ISO 7401 ramp-step [s]", (0.0, -0.1), 0.1),
        "dwell": _snum("input", "dwell", "dwell at the second peak of the sine with dwell [s] (FMVSS 126: 0.5)",
                       (-0.5,), 0.5),
        "frequency_end": _snum("input", "frequency_end", "end frequency of the swept sine [Hz]", (0.0,), 2.0),
        "duration": _snum("input", "duration", "duration of the swept sine / random steer [s]", (0.0,), 60.0),
        "band_low": _snum("input", "band_low", "lowest frequency of the random steer's band [Hz]", (0.0,), UNSET),
        "band_high": _snum("input", "band_high", "highest frequency of the random steer's band [Hz]", (0.0,), UNSET),
        "period": _snum("input", "period", "period of the random multisine steer [s] (lines at k/period)", (0.0,),
                        10.0),
        "seed": _snum("input", "seed", "seed of the random steer (exactly repeatable)", (-1, 0.5), 0),
        "width": _snum("input", "width", "width of the triangular pulse [s]", (0.0,), 0.4),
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
    "observer": {
        "outputs": Field("outputs", 'measured outputs of the observer: a list from "r", "ay", "beta" (none: state '
                         'feedback on X)', _observer_outputs, (["yaw"], [], ["r", "r"], 3), UNSET,
                         lambda: '"r" (yaw rate), "ay" (lateral acceleration), "beta" (sideslip sensor)'),
        "poles": Field("poles", "observer poles [p1, p2] [1/s] (pole placement on the reduced model)",
                       _observer_list("observer.poles", 2), ([-1.0], [1.0, -2.0]), UNSET,
                       _range_words("observer.poles")),
        "process_noise": Field("process_noise", "or Kalman: process-noise intensities [q_beta, q_r]",
                               _observer_list("observer.process_noise", 2), ([-1.0, 1.0], [1.0]), UNSET,
                               _range_words("observer.process_noise")),
        "measurement_noise": Field("measurement_noise", "Kalman: measurement-noise intensity per output",
                                   _observer_list("observer.measurement_noise"), ([-1.0],), UNSET,
                                   _range_words("observer.measurement_noise")),
        "noise": Field("noise", "simulation: Gaussian sensor-noise standard deviation per output",
                       _observer_list("observer.noise"), ([-0.1],), UNSET, _range_words("observer.noise")),
        "bias": Field("bias", "simulation: constant sensor bias per output", _observer_list("observer.bias"),
                      (["x"],), UNSET, _range_words("observer.bias")),
        "sample_rate": _snum("observer", "sample_rate",
                             "simulation: sensor sample-and-hold rate [Hz] (0: at every output time, output_dt)",
                             (-1.0,), 0.0),
        "seed": _snum("observer", "seed", "simulation: seed of the sensor noise", (-1, 0.5), 0),
        "initial": Field("initial",
                         'simulation: initial estimate [beta_hat, r_hat], "equilibrium" (X*) or "truth" (X0)',
                         _observer_initial, ("guess", [1.0]), "equilibrium", _range_words("observer.initial")),
    },
}

#: The sections of run settings (not parameters), in the order of the resolved config.
SECTIONS = ("initial", "controller", "input", "simulation", "chart", "observer")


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
    return {sec: {k: _copy(v) for k, v in vals.items()} for sec, vals in _checked_defaults(tuple(sections)).items()}


def _copy(v):
    # the defaults are numbers, strings and (nested) lists of numbers: copy the lists only
    return [_copy(x) for x in v] if isinstance(v, list) else v


@functools.lru_cache(maxsize=16)
def _checked_defaults(sections: tuple) -> dict:
    # the defaults are constants of the schema: check them once per process (simulate reads them on every call)
    raw = _default_tables()
    return {sec: {k: SCHEMA[sec][k].check(v, f"{sec}.{k}") for k, v in raw[sec].items()} for sec in sections}
