"""The tire's physical laws, one registry per plug-in axis: carcasses, pressure distributions and friction laws."""

from __future__ import annotations

from .carcass import CARCASSES
from .friction import FRICTION_LAWS, CallableLaw, Constant, FrictionLaw, Stribeck, friction_from_config
from .pressure import PRESSURES, Custom, Exponential, Parabolic, Pressure, Uniform, pressure_from_name

__all__ = ["CARCASSES", "FRICTION_LAWS", "FrictionLaw", "Constant", "Stribeck",
           "CallableLaw", "friction_from_config", "PRESSURES", "Pressure", "Uniform", "Exponential",
           "Parabolic", "Custom", "pressure_from_name"]
