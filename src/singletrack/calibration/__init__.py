"""Parameters from users' data: data-sheet values (cornering stiffness, relaxation length) and ``.tir`` files.

These maps run the model's analysis (the steady force, the tire's transfer function), so this room sits
above the analysis it calls and below the configuration that reads data-sheet keys.
"""

from __future__ import annotations

from .fitting import FrictionFit, TirImport, fit_friction, import_tir, per_tire_force
from .physical import from_physical, model_relaxation_length, model_stiffness

__all__ = ["from_physical", "model_stiffness", "model_relaxation_length", "import_tir", "fit_friction",
           "TirImport", "FrictionFit", "per_tire_force"]
