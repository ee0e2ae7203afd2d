"""singletrack: single-track vehicle models with distributed tire friction dynamics.

Public API (docs/interfaces.md). ``import singletrack`` binds names only: every public name
(:data:`__all__`) loads its module on first use (PEP 562 ``__getattr__``), and so does a room
used as an attribute (``singletrack.regional``). The command line therefore starts without
numba, scipy or matplotlib (``singletrack --help``), and a script pays only for what it uses.
"""

from __future__ import annotations

import importlib
import importlib.util

from .version import __version__

#: public name → (module, attribute), loaded on first use
_LAZY = {
    # parameters, model, steady state, reduced model, design, config, errors
    "check_assumptions": ("singletrack.assumptions", "check_assumptions"),
    "Config": ("singletrack.config", "Config"),
    "commented_config": ("singletrack.config", "commented_config"),
    "load_config": ("singletrack.config", "load_config"),
    "Design": ("singletrack.control.synthesis", "Design"),
    "design": ("singletrack.control.synthesis", "design"),
    "ConfigError": ("singletrack.errors", "ConfigError"),
    "DesignError": ("singletrack.errors", "DesignError"),
    "ParameterError": ("singletrack.errors", "ParameterError"),
    "SchemeError": ("singletrack.errors", "SchemeError"),
    "SingletrackError": ("singletrack.errors", "SingletrackError"),
    "AxleModel": ("singletrack.model", "AxleModel"),
    "GeneralForm": ("singletrack.model", "GeneralForm"),
    "SingleTrack": ("singletrack.model", "SingleTrack"),
    "build_model": ("singletrack.model", "build_model"),
    "PRESETS": ("singletrack.params", "PRESETS"),
    "Params": ("singletrack.params", "Params"),
    "TireParams": ("singletrack.params", "TireParams"),
    "VehicleParams": ("singletrack.params", "VehicleParams"),
    "paper": ("singletrack.params", "paper"),
    "ReducedModel": ("singletrack.reduced", "ReducedModel"),
    "reduce": ("singletrack.reduced", "reduce"),
    "Equilibrium": ("singletrack.steady", "Equilibrium"),
    "SteadyState": ("singletrack.steady", "SteadyState"),
    "cornering_stiffness": ("singletrack.steady", "cornering_stiffness"),
    "equilibrium": ("singletrack.steady", "equilibrium"),
    "steady_force": ("singletrack.steady", "steady_force"),
    "steady_state": ("singletrack.steady", "steady_state"),
    "FRICTION_LAWS": ("singletrack.tire.friction", "FRICTION_LAWS"),
    "CallableLaw": ("singletrack.tire.friction", "CallableLaw"),
    "Constant": ("singletrack.tire.friction", "Constant"),
    "Stribeck": ("singletrack.tire.friction", "Stribeck"),
    "PRESSURES": ("singletrack.tire.pressure", "PRESSURES"),
    "Custom": ("singletrack.tire.pressure", "Custom"),
    "Exponential": ("singletrack.tire.pressure", "Exponential"),
    "Parabolic": ("singletrack.tire.pressure", "Parabolic"),
    "Uniform": ("singletrack.tire.pressure", "Uniform"),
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
    "rational_model": ("singletrack.rational", "rational_model"),
    "RationalModel": ("singletrack.rational", "RationalModel"),
    "identify": ("singletrack.identification.fitting", "identify"),
    "IdentificationResult": ("singletrack.identification.result", "IdentificationResult"),
    "tire_atlas": ("singletrack.response.atlas", "tire_atlas"),
    "TireAtlas": ("singletrack.response.atlas", "TireAtlas"),
    "TIRE_VARIANTS": ("singletrack.spectra.variants", "TIRE_VARIANTS"),
    "relaxation_length": ("singletrack.spectra.variants", "relaxation_length"),
    "design_observer": ("singletrack.control.observer", "design_observer"),
    "ObserverDesign": ("singletrack.control.observer", "ObserverDesign"),
    "equilibria": ("singletrack.regional", "equilibria"),
    "EquilibriumSet": ("singletrack.regional", "EquilibriumSet"),
    "basin": ("singletrack.regional", "basin"),
    "BasinResult": ("singletrack.regional", "BasinResult"),
    "phase_portrait": ("singletrack.regional", "phase_portrait"),
    "equilibrium_branches": ("singletrack.regional", "equilibrium_branches"),
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        mod, attr = _LAZY[name]
        value = getattr(importlib.import_module(mod), attr)
        globals()[name] = value
        return value
    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")  # a room (binds itself as an attribute)
    raise AttributeError(f"module 'singletrack' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
