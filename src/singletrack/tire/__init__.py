"""The tire's physical laws, one registry per plug-in axis: carcasses, pressure distributions and friction laws.

Also the numbers-only pieces of users' tire data: ``.tir`` files read as data (:mod:`~singletrack.tire.tir`)
and static loads (:mod:`~singletrack.tire.loads`). Mapping such data onto the model's parameters
needs the analysis rooms, so it lives above them, in :mod:`singletrack.calibration`.
"""

from __future__ import annotations

from .carcass import CARCASSES
from .friction import FRICTION_LAWS, CallableLaw, Constant, FrictionLaw, Stribeck, friction_from_config
from .loads import STANDARD_GRAVITY, static_loads
from .pressure import PRESSURES, Custom, Exponential, Parabolic, Pressure, Uniform, pressure_from_name
from .tir import TIR_FORMATS, MagicFormulaTire, parse_tir, read_tir

__all__ = ["CARCASSES", "FRICTION_LAWS", "FrictionLaw", "Constant", "Stribeck",
           "CallableLaw", "friction_from_config", "PRESSURES", "Pressure", "Uniform", "Exponential",
           "Parabolic", "Custom", "pressure_from_name",
           "static_loads", "STANDARD_GRAVITY", "read_tir", "parse_tir",
           "MagicFormulaTire", "TIR_FORMATS"]
