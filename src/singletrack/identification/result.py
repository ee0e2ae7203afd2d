"""The result of an identification: values, intervals, identifiability, fit quality, the fitted config."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomllib

from ..config.loader import toml_clean
from ..config.tire_data import PHYSICAL_PARTNERS
from ..protocol import GriddedResult, tree_from_dataset, tree_to_dataset

__all__ = ["IdentificationResult"]


def _set(d: dict, key: str, value) -> None:
    cur = d
    parts = key.split(".")
    for k in parts[:-1]:
        cur = cur.setdefault(k, {})
    cur[parts[-1]] = value


@dataclass(frozen=True)
class IdentificationResult(GriddedResult):
    """What `identify` found.

    Attributes
    ----------
    parameters : dict
        ``{key: {"value", "initial", "ci95": [lo, hi], "std", "unit", "determined", "interval",
        "ci95_wald"}}``; ``ci95`` and ``std`` are None for a parameter of a degenerate set;
        ``interval`` says how ``ci95`` was computed (``"wald"``: from the Jacobian,
        ``"profile"``: the profile likelihood).
    identifiability : dict
        ``rank``, ``parameters``, ``condition_number``, ``eigenvalues`` of the Fisher information
        in θ = ln p, ``identifiable``, ``degenerate`` (each with ``parameters``, ``exponents``,
        ``combination``, ``description``), ``undetermined``, ``correlation``, ``fisher``, ``keys``.
    noise : list of dict
        The noise level estimated per experiment and channel (channel units; relative for a
        frequency response).
    experiments, quality : list of dict
        Each fitted experiment's description and its fit quality per channel (``rmse``, ``nrmse``,
        ``fit_percent``, ``noise``).
    series : list of dict
        Measured and fitted channels per experiment (``t`` or ``f``, ``<c>_measured``, ``<c>_model``).
    validation, validation_series : list
        The same for the held-out logs (``--validate``).
    fitted_values : dict
        ``{key: value}``.
    config_path, config_data, overrides :
        The input config (file and content) and the ``--set`` overrides.
    optimizer : dict
        Passes, model evaluations, χ², residuals, s² = χ²/(N − p), the grid steps.
    wall_time : float
        [s].
    """

    parameters: dict = field(default_factory=dict)
    identifiability: dict = field(default_factory=dict)
    noise: list = field(default_factory=list)
    experiments: list = field(default_factory=list)
    quality: list = field(default_factory=list)
    series: list = field(default_factory=list, repr=False)
    validation: list = field(default_factory=list)
    validation_series: list = field(default_factory=list, repr=False)
    fitted_values: dict = field(default_factory=dict)
    config_path: str | None = None
    config_data: dict = field(default_factory=dict, repr=False)
    overrides: list = field(default_factory=list)
    optimizer: dict = field(default_factory=dict)
    wall_time: float = 0.0

    _dict_exclude = ("series", "validation_series", "config_data")

    def _payload(self) -> dict:
        ident = {k: v for k, v in self.identifiability.items() if k != "fisher"}
        return {"parameters": self.parameters, "identifiability": ident, "noise": self.noise,
                "experiments": self.experiments, "quality": self.quality, "validation": self.validation,
                "optimizer": self.optimizer, "config": self.config_path, "wall_time": self.wall_time}

    def fitted_config(self) -> dict:
        """The input config with the fitted values (biases left out): TOML-ready data.

        A fitted ``tire.front.K`` replaces the partner key it stands for (a fitted
        ``cornering_stiffness`` drops ``sigma0`` from that table, and the reverse), as ``--set`` does.
        """
        d = copy.deepcopy(self.config_data)
        for o in self.overrides:
            k, _, v = o.partition("=")
            try:  # a --set value is read as TOML, else as a string (as the config loader does)
                value = tomllib.loads(f"v = {v.strip()}")["v"]
            except tomllib.TOMLDecodeError:
                value = v.strip()
            _set(d, k.strip(), value)
        partners = {**PHYSICAL_PARTNERS, **{v: k for k, v in PHYSICAL_PARTNERS.items()}}
        for k, v in self.fitted_values.items():
            if k.startswith("bias."):
                continue
            parts = k.split(".")
            if parts[0] == "tire":
                name = parts[-1]
                tire = d.setdefault("tire", {})
                axles = ("front", "rear") if len(parts) == 2 else (parts[1],)
                own = tire if len(parts) == 2 else tire.setdefault(parts[1], {})
                own.pop(partners.get(name, ""), None)
                if len(parts) == 2:  # both axles: the axle tables would win over [tire]
                    for a in axles:
                        if isinstance(tire.get(a), dict):
                            tire[a].pop(name, None)
                            tire[a].pop(partners.get(name, ""), None)
            _set(d, k, float(v))
        return d

    def fitted_toml(self) -> str:
        """`fitted_config` as TOML text, with a header naming its source."""
        import tomli_w

        head = (f"# fitted by `singletrack identify` from {self.config_path or 'a config'}: "
                + ", ".join(f"{k} = {v:.6g}" for k, v in self.fitted_values.items()) + "\n")
        return head + tomli_w.dumps(toml_clean(self.fitted_config()))

    def write_fitted(self, path) -> Path:
        """Write `fitted_toml` to ``path`` (atomically); relative paths of the input config
        (a ``.tir`` file, an input CSV) are left as they are, so write it beside the input."""
        import os

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text(self.fitted_toml())
        os.replace(tmp, path)
        return path

    def to_xarray(self):
        """One dataset holding everything (`tree_to_dataset`)."""
        tree = {"parameters": self.parameters, "identifiability": self.identifiability, "noise": self.noise,
                "experiments": self.experiments, "quality": self.quality, "series": self.series,
                "validation": self.validation,
                "validation_series": [s if s is not None else {} for s in self.validation_series],
                "fitted_values": self.fitted_values, "config_path": self.config_path,
                "config_data": self.config_data, "overrides": self.overrides, "optimizer": self.optimizer}
        return tree_to_dataset(_plain(tree), {"title": "singletrack identification", "wall_time": float(self.wall_time)})

    @classmethod
    def from_xarray(cls, ds) -> IdentificationResult:
        t = tree_from_dataset(ds)
        return cls(parameters=t["parameters"], identifiability=t["identifiability"], noise=t["noise"],
                   experiments=t["experiments"], quality=t["quality"], series=t["series"],
                   validation=t["validation"], validation_series=t["validation_series"],
                   fitted_values=t["fitted_values"], config_path=t["config_path"], config_data=t["config_data"],
                   overrides=t["overrides"], optimizer=t["optimizer"], wall_time=float(ds.attrs.get("wall_time", 0.0)),
                   status=int(ds.attrs["status"]), message=str(ds.attrs["message"]))


def _plain(obj):
    """numpy scalars as Python numbers (the tree's layout is JSON); arrays stay arrays."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj
