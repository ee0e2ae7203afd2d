"""singletrack: single-track vehicle models with distributed tire friction dynamics.

Public API (docs/interfaces.md). The parameter objects, the model and the analysis functions are imported
eagerly; the heavier capabilities (``simulate``, ``spectrum``, ``stability_chart``) load on
first use so that ``import singletrack`` and the CLI stay fast.
"""

from __future__ import annotations

import importlib

from .assumptions import check_assumptions
from .config import Config, commented_config, load_config
from .control.synthesis import Design, design
from .errors import ConfigError, DesignError, ParameterError, SchemeError, SingletrackError
from .model import AxleModel, GeneralForm, SingleTrack, build_model
from .params import PRESETS, Params, TireParams, VehicleParams, paper
from .reduced import ReducedModel, reduce
from .steady import Equilibrium, SteadyState, cornering_stiffness, equilibrium, steady_force, steady_state
from .tire.friction import FRICTION_LAWS, CallableLaw, Constant, Stribeck
from .tire.pressure import PRESSURES, Custom, Exponential, Parabolic, Uniform
from .version import __version__  # noqa: E402 - first, so the lazy names below can read it

_LAZY = {
    "simulate": ("singletrack.simulation", "simulate"),
    # the run API (docs/interfaces.md, "Stepping a run")
    "prepare_run": ("singletrack.simulation", "prepare_run"),
    "Run": ("singletrack.simulation", "Run"),
    "RunRecord": ("singletrack.simulation", "RunRecord"),
    "RunError": ("singletrack.simulation", "RunError"),
    "StopRule": ("singletrack.simulation", "StopRule"),
    "StopEvent": ("singletrack.simulation", "StopEvent"),
    "Converged": ("singletrack.simulation", "Converged"),
    "Diverged": ("singletrack.simulation", "Diverged"),
    "NonFinite": ("singletrack.simulation", "NonFinite"),
    "Attractors": ("singletrack.simulation", "Attractors"),
    "Outcome": ("singletrack.simulation", "Outcome"),
    "reduced_batch": ("singletrack.simulation", "reduced_batch"),
    "TrajectoryBatch": ("singletrack.simulation", "TrajectoryBatch"),
    "TRAJECTORY_VERDICTS": ("singletrack.simulation", "TRAJECTORY_VERDICTS"),
    "vehicle_time_scale": ("singletrack.simulation", "vehicle_time_scale"),
    "verdict_name": ("singletrack.simulation", "verdict_name"),
    "VERDICT_DIVERGED": ("singletrack.simulation", "VERDICT_DIVERGED"),
    "VERDICT_UNDECIDED": ("singletrack.simulation", "VERDICT_UNDECIDED"),
    "VERDICT_FAILED": ("singletrack.simulation", "VERDICT_FAILED"),
    "SimulationResult": ("singletrack.results", "SimulationResult"),
    "SCHEMES": ("singletrack.schemes", "SCHEMES"),
    "spectrum": ("singletrack.spectra", "spectrum"),
    "SpectrumResult": ("singletrack.spectra", "SpectrumResult"),
    "delay_margin": ("singletrack.spectra", "delay_margin"),
    "linearize": ("singletrack.linearization", "linearize"),
    "stability_chart": ("singletrack.charts", "stability_chart"),
    "ExecutionOptions": ("singletrack.batch", "ExecutionOptions"),
    "BatchError": ("singletrack.batch", "BatchError"),
    "ChartResult": ("singletrack.charts", "ChartResult"),
    # tires from users' data (docs/vehicle.md)
    "import_tir": ("singletrack.calibration.fitting", "import_tir"),
    "read_tir": ("singletrack.tire.tir", "read_tir"),
    "from_physical": ("singletrack.calibration.physical", "from_physical"),
    "static_loads": ("singletrack.calibration.physical", "static_loads"),
    "frequency_response": ("singletrack.response.frequency", "frequency_response"),
    "FrequencyResponse": ("singletrack.response.frequency", "FrequencyResponse"),
    # the handling tests and their metrics (docs/handling.md)
    "ManeuverResult": ("singletrack.response.maneuvers", "ManeuverResult"),
    "MANEUVERS": ("singletrack.response.maneuvers", "MANEUVERS"),
    "step_maneuver": ("singletrack.response.maneuvers", "step_maneuver"),
    "frequency_maneuver": ("singletrack.response.maneuvers", "frequency_maneuver"),
    "sine_with_dwell_maneuver": ("singletrack.response.maneuvers", "sine_with_dwell_maneuver"),
    "steady_circle_maneuver": ("singletrack.response.maneuvers", "steady_circle_maneuver"),
    "frequency_metrics": ("singletrack.response.metrics", "frequency_metrics"),
    "step_metrics": ("singletrack.response.metrics", "step_metrics"),
    "sine_with_dwell_metrics": ("singletrack.response.metrics", "sine_with_dwell_metrics"),
    "steady_circle_metrics": ("singletrack.response.metrics", "steady_circle_metrics"),
    "design_observer": ("singletrack.control.observer", "design_observer"),
    "ObserverDesign": ("singletrack.control.observer", "ObserverDesign"),
    "equilibria": ("singletrack.regional", "equilibria"),
    "EquilibriumSet": ("singletrack.regional", "EquilibriumSet"),
    "basin": ("singletrack.regional", "basin"),
    "BasinResult": ("singletrack.regional", "BasinResult"),
    "phase_portrait": ("singletrack.regional", "phase_portrait"),
    "equilibrium_branches": ("singletrack.regional", "equilibrium_branches"),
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
