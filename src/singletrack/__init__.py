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
    "simulate": ("singletrack.simulate", None),
    "SimulationResult": ("singletrack.results", "SimulationResult"),
    "SCHEMES": ("singletrack.schemes", "SCHEMES"),
    "spectrum": ("singletrack.spectrum", None),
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
        module = importlib.import_module(mod)  # binds (and, for _CALLABLE, wraps) the submodule
        value = module if attr is None else getattr(module, attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'singletrack' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)


class _CallableModule(types.ModuleType):
    """A submodule that can be called as the function of the same name.

    ``singletrack.simulate`` and ``singletrack.spectrum`` are both modules and the functions of
    SPEC §5: ``st.simulate(model, ...)`` calls ``singletrack.simulate.simulate`` while
    ``import singletrack.spectrum as S; S.chart_cell`` keeps working, whatever the import order.
    """

    def __call__(self, *args, **kwargs):
        return getattr(self, self.__name__.rsplit(".", 1)[1])(*args, **kwargs)


class _Package(types.ModuleType):
    """Makes the submodules named in ``_CALLABLE`` callable when the import system binds them."""

    def __setattr__(self, name, value):
        if name in _CALLABLE and isinstance(value, types.ModuleType) and not isinstance(value, _CallableModule):
            value.__class__ = _CallableModule
        super().__setattr__(name, value)


_CALLABLE = {"simulate", "spectrum"}
sys.modules[__name__].__class__ = _Package
