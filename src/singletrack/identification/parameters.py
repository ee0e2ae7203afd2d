"""The parameters to fit: config keys with first guesses, ranges and a positive parametrization.

A fitted key is any numeric key of ``[vehicle]`` and of the tire tables (``tire.K`` for both
axles, ``tire.front.K``, ``tire.rear.K``), the data-sheet keys ``cornering_stiffness``,
``relaxation_length``, ``contact_length``, ``peak_mu`` included, or a sensor offset
``bias.r``, ``bias.ay``, ``bias.beta`` (added to the model's channel in every log).

A physical key is fitted in θ = ln p (p > 0 always, and the steps are relative), with the
key's range from `RANGES` as bounds; a bias is fitted as it is. A
candidate p is turned into a config by the config loader with the key as an override
(``--set KEY=VALUE``), so every value the fit tries passes the same checks as the config key.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomllib

from ..checks import range_of
from ..config import TIRE_KEYS, VEHICLE_KEYS, Config, load_config
from ..errors import ConfigError
from .data import CHANNEL_UNITS, CHANNELS

__all__ = ["FitParameter", "Base", "fit_parameters", "BIAS_KEYS"]

#: the sensor offsets that can be fitted
BIAS_KEYS = tuple(f"bias.{c}" for c in CHANNELS)
_NOT_FITTABLE = {"chi", "steering_ratio", "vx"}


@dataclass(frozen=True)
class FitParameter:
    """One fitted key.

    Attributes
    ----------
    key : str
    initial : float
        The first guess (from the config).
    lo, hi : float
        Bounds in the parameter's own units (the key's range).
    log : bool
        Fitted as θ = ln p (physical keys) or as p (biases).
    unit : str
    """

    key: str
    initial: float
    lo: float
    hi: float
    log: bool = True
    unit: str = ""

    @property
    def is_bias(self) -> bool:
        return self.key.startswith("bias.")

    def to_theta(self, p):
        return np.log(p) if self.log else np.asarray(p, dtype=float)

    def from_theta(self, th):
        return np.exp(th) if self.log else np.asarray(th, dtype=float)

    @property
    def theta_bounds(self) -> tuple[float, float]:
        if not self.log:
            return self.lo, self.hi
        return (math.log(self.lo) if self.lo > 0 else -np.inf), math.log(self.hi)


@dataclass(frozen=True, eq=False)
class Base:
    """The config the fit starts from: a file (with its folder for relative paths) or data.

    Attributes
    ----------
    path : str or None
        The TOML file, re-read with overrides for every candidate.
    data : dict
        Its parsed content (or the config's resolved data when there is no file).
    overrides : tuple of str
        ``--set`` overrides given by the user, applied before the fitted values.
    """

    path: str | None
    data: dict
    overrides: tuple = ()

    @classmethod
    def of(cls, config, overrides=()) -> Base:
        if isinstance(config, Config):
            if config.source:
                return cls(config.source, tomllib.loads(Path(config.source).read_text()), tuple(overrides))
            return cls(None, copy.deepcopy(config.resolved), tuple(overrides))
        if isinstance(config, (str, Path)):
            load_config(config, overrides=list(overrides))  # the same errors as every command
            return cls(str(config), tomllib.loads(Path(config).read_text()), tuple(overrides))
        if isinstance(config, dict):
            load_config(data=config, overrides=list(overrides))
            return cls(None, copy.deepcopy(config), tuple(overrides))
        raise ConfigError("config", type(config).__name__, "a Config, a TOML path or a config dict")

    def load(self, values: dict | None = None, vx: float | None = None) -> Config:
        """The config with the fitted ``values`` ({key: number}, biases left out) and the speed ``vx``."""
        ov = list(self.overrides)
        for k, v in (values or {}).items():
            if not k.startswith("bias."):
                ov.append(f"{k}={float(v)!r}")
        if vx is not None:
            ov.append(f"vehicle.vx={float(vx)!r}")
        if self.path is not None:
            return load_config(self.path, overrides=ov)
        return load_config(data=self.data, overrides=ov)

    def user_value(self, key: str):
        """The value the user's config gives to ``key`` (``tire.front.K`` falls back on ``tire.K``), or None."""
        d = self.data
        parts = key.split(".")
        cands = [parts]
        if parts[0] == "tire" and len(parts) == 3:
            cands.append(["tire", parts[2]])
        for c in cands:
            cur = d
            for k in c:
                cur = cur.get(k) if isinstance(cur, dict) else None
            if cur is not None and not isinstance(cur, dict):
                return cur
        for o in self.overrides:
            k, _, v = o.partition("=")
            if k.strip() == key:
                try:
                    return float(v)
                except ValueError:
                    return v
        return None


def _resolved_value(cfg: Config, key: str):
    parts = key.split(".")
    if parts[0] == "tire" and len(parts) == 2:  # both axles: one number only if they agree
        f, r = cfg.resolved["tire"]["front"].get(parts[1]), cfg.resolved["tire"]["rear"].get(parts[1])
        return f if f == r else None
    cur = cfg.resolved
    for k in parts:
        cur = cur.get(k) if isinstance(cur, dict) else None
    return cur


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _allowed_text() -> str:
    veh = ", ".join(f"vehicle.{k}" for k in VEHICLE_KEYS if k not in _NOT_FITTABLE and range_of(f"vehicle.{k}"))
    return (f"a numeric config key: {veh}; tire.K, tire.front.K or tire.rear.K for a numeric tire key K "
            "(Fz, L, sigma0, sigma1, sigma2, phi, mu, eps, pressure_decay, cornering_stiffness, relaxation_length, "
            "contact_length, peak_mu); or a sensor offset " + ", ".join(BIAS_KEYS))


def fit_parameters(base: Base, keys, option: str = "--fit") -> tuple[FitParameter, ...]:
    """The fitted keys with their first guesses and bounds (module docstring).

    Raises
    ------
    ConfigError
        Naming ``option`` and the key: not a numeric key of the config, given twice, or without
        a numeric first guess.
    """
    keys = list(keys)
    if not keys:
        raise ConfigError(option, None, "at least one key to fit, e.g. --fit vehicle.Iz")
    cfg = base.load()
    out = []
    for key in keys:
        if not isinstance(key, str):
            raise ConfigError(option, key, _allowed_text())
        if key in [p.key for p in out]:
            raise ConfigError(option, key, "each key once")
        if key in BIAS_KEYS:
            ch = key.split(".")[1]
            out.append(FitParameter(key, 0.0, -np.inf, np.inf, log=False, unit=CHANNEL_UNITS[ch]))
            continue
        parts = key.split(".")
        ok = (len(parts) == 2 and parts[0] == "vehicle" and parts[1] in VEHICLE_KEYS) or \
             (parts[0] == "tire" and len(parts) == 2 and parts[1] in TIRE_KEYS) or \
             (parts[0] == "tire" and len(parts) == 3 and parts[1] in ("front", "rear") and parts[2] in TIRE_KEYS)
        rng = range_of(key) if ok else None
        if not ok or rng is None or rng.integer or parts[-1] in _NOT_FITTABLE:
            raise ConfigError(option, key, _allowed_text())
        v = base.user_value(key)
        if not _is_number(v):
            v = _resolved_value(cfg, key)
        if not _is_number(v):
            raise ConfigError(option, key, "a key whose config value is a number (its first guess)",
                              f"Give `{key}` a first guess in the config (or with --set {key}=VALUE).")
        v = float(v)
        if not v > 0:
            raise ConfigError(option, key, f"a key with a first guess > 0 (it is fitted as ln p; the config has {v:g})",
                              f"Set `{key}` to a positive first guess.")
        lo = rng.lo if rng.lo is not None else 0.0
        hi = rng.hi if rng.hi is not None else np.inf
        out.append(FitParameter(key, v, max(lo, 0.0), hi, log=True, unit=rng.unit))
    return tuple(out)
