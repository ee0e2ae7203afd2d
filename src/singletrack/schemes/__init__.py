"""Registry of PDE schemes (one plug-in axis: a name or a class both work).

``SCHEMES`` maps names to scheme classes; :func:`get_scheme` accepts a registered name,
``"default"``, a :class:`~singletrack.schemes.base.Scheme` subclass or an instance. Unknown
names fail with the list of registered ones. The CLI (``singletrack schemes``), the TOML key
``simulation.scheme`` and the tests read this registry.

:func:`pack_physics` (the physics vector of the compiled kernels, from
:mod:`singletrack.schemes._physics`) is the public path for the driver and for batch engines.
"""

from __future__ import annotations

from ..errors import SchemeError
from ._physics import pack_physics
from .base import Grid, Scheme, Stepper
from .characteristics import Characteristics
from .delay import DelayReduction
from .quasi_static import QuasiStatic
from .relaxation import Relaxation
from .upwind import Upwind

__all__ = ["SCHEMES", "DEFAULT_SCHEME", "get_scheme", "register", "Scheme", "Stepper", "Grid",
           "Characteristics", "Upwind", "DelayReduction", "QuasiStatic", "Relaxation",
           "pack_physics"]

#: registered schemes, name -> class
SCHEMES: dict[str, type[Scheme]] = {}
#: the scheme used for ``scheme = "default"``
DEFAULT_SCHEME = "characteristics"


def register(cls: type[Scheme]) -> type[Scheme]:
    """Register a scheme class under ``cls.name`` (usable as a decorator)."""
    if not (isinstance(cls, type) and issubclass(cls, Scheme)):
        raise SchemeError(f"cannot register {cls!r}: expected a subclass of singletrack.schemes.Scheme")
    SCHEMES[cls.name] = cls
    return cls


register(Characteristics)
register(Upwind)
register(DelayReduction)
register(QuasiStatic)
register(Relaxation)


def get_scheme(spec="default", **options) -> Scheme:
    """A scheme instance from a name, ``"default"``, a Scheme subclass or an instance."""
    if isinstance(spec, Scheme):
        return spec
    if isinstance(spec, type) and issubclass(spec, Scheme):
        return spec(**options)
    if spec is None or spec == "default":
        spec = DEFAULT_SCHEME
    if isinstance(spec, str) and spec in SCHEMES:
        return SCHEMES[spec](**options)
    raise SchemeError(
        f"`simulation.scheme` = {spec!r} is not allowed: unknown scheme. Registered schemes are "
        + ", ".join(repr(k) for k in SCHEMES) + " (or 'default' = " + repr(DEFAULT_SCHEME) + ")")
