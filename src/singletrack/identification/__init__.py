"""Parameters from test data: weighted least squares on the full ODE-PDE model, with intervals.

`identify` fits any numeric config key (vehicle, tire, data-sheet keys) and sensor
offsets to logs (step steer, random steer, sine sweep: CSV files of t, steering and r, a_y, β)
and to frequency responses, and returns an `IdentificationResult`: the values, their
95 % intervals from the Jacobian (checked by the profile likelihood where asymmetric), the
identifiability report (rank and condition of the Fisher information, the correlations, and the
parameter combinations the data do not determine), the fit quality, held-out validation, and
the fitted config (docs/identification.md).

Modules: `data` (logs and frequency data, checked), `parameters` (fitted keys,
bounds, the config of a candidate), `evaluation` (the model's channels, on the batch
engine), `analysis` (identifiability), `fitting` (`identify`), `result`,
`figures`.
"""

from __future__ import annotations

from .analysis import identifiability
from .data import CHANNELS, FrequencyData, Log, LoggedSteering, read_data, read_frequency, read_log
from .fitting import fit_quality, identify
from .parameters import BIAS_KEYS, FitParameter, fit_parameters
from .result import IdentificationResult

__all__ = ["identify", "IdentificationResult", "Log", "FrequencyData", "LoggedSteering", "read_log",
           "read_frequency", "read_data", "CHANNELS", "BIAS_KEYS", "FitParameter", "fit_parameters",
           "identifiability", "fit_quality"]
