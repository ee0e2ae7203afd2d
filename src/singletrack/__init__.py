"""singletrack: single-track vehicle models with distributed tire friction dynamics.

Public API (SPEC §5). The parameter objects, the model and the analysis functions are imported
eagerly; the heavier capabilities (``simulate``, ``spectrum``, ``stability_chart``) load on
first use so that ``import singletrack`` and the CLI stay fast.
"""

from __future__ import annotations

import importlib
import sys
import types

__version__ = "0.1.0"

from .assumptions import check_assumptions
from .config import Config, commented_config, load_config
from .control import Design, design
from .errors import ConfigError, DesignError, ParameterError, SchemeError, SingletrackError
from .model import AxleModel, GeneralForm, SingleTrack, build_model
from .params import PRESETS, Params, TireParams, VehicleParams, paper
from .reduced import ReducedModel, reduce
from .steady import Equilibrium, SteadyState, cornering_stiffness, equilibrium, steady_force, steady_state
from .tire.friction import FRICTION_LAWS, CallableLaw, Constant, Stribeck
from .tire.pressure import PRESSURES, Custom, Exponential, Parabolic, Uniform

_LAZY = {
    "simulate": ("singletrack.simulate", "simulate"),
    "SimulationResult": ("singletrack.results", "SimulationResult"),
    "SCHEMES": ("singletrack.schemes", "SCHEMES"),
    "spectrum": ("singletrack.spectrum", "spectrum"),
    "SpectrumResult": ("singletrack.spectrum", "SpectrumResult"),
    "delay_margin": ("singletrack.spectrum", "delay_margin"),
    "linearize": ("singletrack.linearize", "linearize"),
    "stability_chart": ("singletrack.charts", "stability_chart"),
    "ChartResult": ("singletrack.charts", "ChartResult"),
}

__all__ = [
    "__version__", "paper", "PRESETS", "Params", "VehicleParams", "TireParams",
    "Uniform", "Exponential", "Parabolic", "Custom", "PRESSURES", "Constant", "Stribeck", "CallableLaw",
    "FRICTION_LAWS", "SingleTrack", "AxleModel", "GeneralForm", "build_model",
    "steady_state", "steady_force", "cornering_stiffness", "SteadyState", "equilibrium", "Equilibrium",
    "reduce", "ReducedModel", "design", "Design", "check_assumptions",
    "load_config", "commented_config", "Config",
    "SingletrackError", "ConfigError", "ParameterError", "DesignError", "SchemeError",
    *_LAZY,
]


def __getattr__(name):
    if name in _LAZY:
        mod, attr = _LAZY[name]
        value = getattr(importlib.import_module(mod), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'singletrack' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)


class _Package(types.ModuleType):
    """Keep ``singletrack.simulate`` / ``singletrack.spectrum`` the *functions* (SPEC §5).

    Importing a submodule makes the import system set the parent's attribute of the same name
    to the submodule, which would shadow the function of that name depending on import order.
    This module class ignores that one assignment; the submodules stay reachable as usual
    through ``import singletrack.simulate`` / ``from singletrack.simulate import ...``.
    """

    def __setattr__(self, name, value):
        if name in _SHADOWED and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


_SHADOWED = {"simulate", "spectrum"}
sys.modules[__name__].__class__ = _Package
