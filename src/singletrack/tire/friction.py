r"""Friction laws :math:`\bar\mu(\alpha)` and friction functions :math:`\bar g(\alpha)`.

A law is a function of the apparent slip angle α [rad] and of the longitudinal speed
v_x [m/s] (the sliding speed is :math:`v_s = v_x|\alpha|`, docs/model.md). Each law also gives its
derivative, which the exact cornering stiffness :math:`\tilde C = d\hat F/d\alpha`
(``eq:matrixCorn``) needs.

The registry :data:`FRICTION_LAWS` is read by the config loader.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, ClassVar

import numpy as np

from ..checks import check_key
from ..errors import ParameterError
from ..layout import (
    LAW_CONSTANT,
    LAW_PYTHON,  # the kernels' code table (loaded with the schemes)
    LAW_STRIBECK,
)

__all__ = ["FrictionLaw", "Constant", "Stribeck", "CallableLaw", "FRICTION_LAWS", "friction_from_config"]


@dataclass(frozen=True)
class FrictionLaw:
    """Base class: ``value(alpha, vx)`` and ``deriv(alpha, vx)`` = d value / d alpha."""

    name: ClassVar[str] = "abstract"
    #: integer code for compiled kernels (0 constant, 1 Stribeck, -1 Python only)
    code: ClassVar[int] = -1

    def value(self, alpha, vx):  # pragma: no cover
        raise NotImplementedError

    def deriv(self, alpha, vx):  # pragma: no cover
        raise NotImplementedError

    def kernel_params(self) -> tuple[int, float, float, float, float]:
        """(code, p1, p2, p3, p4) for numba kernels; code -1 means 'call Python'."""

        return (LAW_PYTHON, 0.0, 0.0, 0.0, 0.0)

    @property
    def lower_bound(self) -> float:
        """A positive lower bound of the law over all α (μ_min in the paper)."""
        raise NotImplementedError  # pragma: no cover

    def to_config(self):  # pragma: no cover
        raise NotImplementedError


@dataclass(frozen=True)
class Constant(FrictionLaw):
    """Constant coefficient ``mu`` [-], in the range ``RANGES["tire.mu"]`` ([1e-3, 10])."""

    mu: float = 1.0
    name: ClassVar[str] = "constant"
    code: ClassVar[int] = 0

    def __post_init__(self):
        check_key(self.mu, "tire.mu", error=ParameterError)

    def value(self, alpha, vx):
        return self.mu + 0.0 * np.asarray(alpha, dtype=float)

    def deriv(self, alpha, vx):
        return 0.0 * np.asarray(alpha, dtype=float)

    def kernel_params(self):

        return (LAW_CONSTANT, float(self.mu), 0.0, 0.0, 0.0)

    @property
    def lower_bound(self) -> float:
        return self.mu

    def to_config(self):
        return self.mu


#: the parameters of a Stribeck table (config ``mu = {law = "stribeck", ...}``)
_STRIBECK_KEYS = ("mu_c", "mu_s", "v_s", "delta")


@dataclass(frozen=True)
class Stribeck(FrictionLaw):
    r"""Stribeck law :math:`\mu = \mu_c + (\mu_s-\mu_c)\exp(-(v_s/v_S)^\delta)`, :math:`v_s = v_x|\alpha|`.

    Parameters
    ----------
    mu_c : float
        Coulomb (kinetic) coefficient [-], in [1e-3, 10].
    mu_s : float
        Static coefficient [-], in [1e-3, 10].
    v_s : float
        Stribeck speed :math:`v_S` [m/s], in [1e-3, 1000].
    delta : float
        Stribeck exponent [-], in [1, 10] (at δ = 1 μ has a kink at α = 0, but F̂ ∝ αμ stays C¹).

    Notes
    -----
    The ranges are ``RANGES["tire.mu.<key>"]`` of :mod:`singletrack.checks`.
    """

    mu_c: float = 0.8
    mu_s: float = 1.0
    v_s: float = 3.0
    delta: float = 2.0
    name: ClassVar[str] = "stribeck"
    code: ClassVar[int] = 1

    def __post_init__(self):
        for k in _STRIBECK_KEYS:
            check_key(getattr(self, k), f"tire.mu.{k}", error=ParameterError)

    def value(self, alpha, vx):
        x = vx * np.abs(np.asarray(alpha, dtype=float)) / self.v_s
        return self.mu_c + (self.mu_s - self.mu_c) * np.exp(-(x ** self.delta))

    def deriv(self, alpha, vx):
        alpha = np.asarray(alpha, dtype=float)
        x = vx * np.abs(alpha) / self.v_s
        e = np.exp(-(x ** self.delta))
        with np.errstate(divide="ignore", invalid="ignore"):
            dx = np.where(x > 0, self.delta * x ** (self.delta - 1.0), 1.0 if self.delta == 1.0 else 0.0)
        return -(self.mu_s - self.mu_c) * e * dx * (vx / self.v_s) * np.sign(alpha)

    def kernel_params(self):

        return (LAW_STRIBECK, float(self.mu_c), float(self.mu_s), float(self.v_s), float(self.delta))

    @property
    def lower_bound(self) -> float:
        return min(self.mu_c, self.mu_s)

    def to_config(self):
        return {"law": "stribeck", "mu_c": self.mu_c, "mu_s": self.mu_s, "v_s": self.v_s,
                "delta": self.delta}


@dataclass(frozen=True)
class CallableLaw(FrictionLaw):
    """Any user callable ``f(alpha, vx)``; derivative by central differences unless given."""

    func: Callable = None  # type: ignore[assignment]
    dfunc: Callable | None = None
    label: str = "callable"
    name: ClassVar[str] = "callable"

    @staticmethod
    def _call(f, alpha, vx) -> np.ndarray:
        """``f(alpha, vx)`` on an array; element by element (``np.vectorize``) for a function
        written for scalars (one that raises on an array or returns another shape)."""
        alpha = np.asarray(alpha, dtype=float)
        try:
            out = np.asarray(f(alpha, vx), dtype=float)
            if out.shape == alpha.shape:
                return out
            if out.ndim == 0:   # a constant law
                return np.full(alpha.shape, float(out))
        except (TypeError, ValueError):
            pass
        return np.vectorize(lambda a: float(f(a, vx)), otypes=[float])(alpha)

    def value(self, alpha, vx):
        return self._call(self.func, alpha, vx)

    def deriv(self, alpha, vx):
        if self.dfunc is not None:
            return self._call(self.dfunc, alpha, vx)
        alpha = np.asarray(alpha, dtype=float)
        h = 1e-6 * np.maximum(1.0, np.abs(alpha))
        return (self.value(alpha + h, vx) - self.value(alpha - h, vx)) / (2 * h)

    @property
    def lower_bound(self) -> float:
        a = np.linspace(-math.pi / 2, math.pi / 2, 2001)
        return float(np.min(self.value(a, 30.0)))

    def to_config(self):
        return {"law": "callable"}


#: Registry of friction laws (config ``mu = {law = "stribeck", ...}``).
FRICTION_LAWS: dict[str, type[FrictionLaw]] = {"constant": Constant, "stribeck": Stribeck}



def friction_from_config(value, path: str) -> FrictionLaw:
    """A number → :class:`Constant`; a table ``{law = "stribeck", ...}`` → :class:`Stribeck`."""

    if isinstance(value, FrictionLaw):
        return value
    if callable(value):
        return CallableLaw(func=value)
    if isinstance(value, dict):
        law = value.get("law", Constant.name)
        if not isinstance(law, str) or law not in FRICTION_LAWS:
            raise ParameterError(f"{path}.law", law, "one of " + ", ".join(repr(k) for k in FRICTION_LAWS))
        if FRICTION_LAWS[law] is Constant:
            unknown = set(value) - {"law", "mu"}
            if unknown:
                raise ParameterError(f"{path}.{sorted(unknown)[0]}", value[sorted(unknown)[0]],
                                     "one of the keys 'law', 'mu'")
            return Constant(check_key(value.get("mu"), "tire.mu.mu", f"{path}.mu", error=ParameterError))
        unknown = set(value) - {"law", *_STRIBECK_KEYS}
        if unknown:
            k = sorted(unknown)[0]
            raise ParameterError(f"{path}.{k}", value[k], "one of the keys 'law', " +
                                 ", ".join(repr(k) for k in _STRIBECK_KEYS))
        kw = {}
        defaults = Stribeck()
        for k in _STRIBECK_KEYS:
            v = value.get(k, getattr(defaults, k))
            kw[k] = check_key(v, f"tire.mu.{k}", f"{path}.{k}", error=ParameterError)
        return Stribeck(**kw)
    return Constant(check_key(value, "tire.mu", path, error=ParameterError))
