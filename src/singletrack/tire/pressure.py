r"""Pressure distributions :math:`\bar p(\xi)` on the contact patch, :math:`\xi \in [0, 1]`.

Every distribution is C¹ on [0, 1], non-negative and normalized, :math:`\int_0^1 \bar p = 1`
(paper, section ``sect:exampleEqs``). What the model needs from a distribution is

* point values ``p(xi)`` and derivative ``dp(xi)`` (the flexible carcass uses
  :math:`\bar p(1)` and :math:`\int \bar p' z`, ``eq:MatricesOOO2``);
* weighted integrals :math:`\int_0^1 \bar p(\xi) f(\xi)\,d\xi` to round-off, which
  :meth:`Pressure.integrate` computes with composite Gauss-Legendre quadrature graded
  towards ξ = 0 where the steady profiles :math:`e^{-a\xi}` have their boundary layer.

The registry :data:`PRESSURES` is read by the config loader and the CLI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, ClassVar

import numpy as np

from ..checks import check_key
from ..errors import ParameterError
from ..special import phi1

__all__ = [
    "Pressure",
    "Uniform",
    "Exponential",
    "Parabolic",
    "Custom",
    "PRESSURES",
    "pressure_from_name",
    "gauss_legendre_panels",
    "grading_level",
]

_GL_N = 32
_GL_X, _GL_W = np.polynomial.legendre.leggauss(_GL_N)


def gauss_legendre_panels(breaks: np.ndarray, n: int = _GL_N) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of composite Gauss-Legendre quadrature on the given breakpoints."""
    if n == _GL_N:
        x, w = _GL_X, _GL_W
    else:
        x, w = np.polynomial.legendre.leggauss(n)
    breaks = np.asarray(breaks, dtype=float)
    lo, hi = breaks[:-1, None], breaks[1:, None]
    half = 0.5 * (hi - lo)
    nodes = (lo + half * (x[None, :] + 1.0)).ravel()
    weights = (half * w[None, :]).ravel()
    return nodes, weights


def grading_level(scale: float) -> int:
    """Number of geometric panels towards 0 needed for exp(-scale*xi) (0 for scale ≤ 8).

    The quadrature rule of an integrand exp(−scale·ξ)·… depends on the scale only through this
    level, so callers group their evaluations by it (the steady force vectorized over α).
    """
    if not scale > 8.0:
        return 0
    return int(math.ceil(math.log(scale / 2.0, 4.0)))


def _graded_breaks(scale: float, extra: np.ndarray | None = None) -> np.ndarray:
    """Breakpoints on [0, 1] graded towards 0 for integrands like exp(-scale*xi).

    The panels are 4^-k, k = 1..K, with K from :func:`grading_level`, so rules can be cached.
    """
    pts = [0.0, 1.0] + [4.0 ** -k for k in range(1, grading_level(scale) + 1)]
    if extra is not None:
        pts.extend(np.asarray(extra, dtype=float).tolist())
    return np.unique(np.clip(pts, 0.0, 1.0))


@dataclass(frozen=True)
class Pressure:
    """Base class of normalized pressure distributions.

    Subclasses implement :meth:`p` and :meth:`dp` (vectorized in ξ) and set ``name``.
    """

    name: ClassVar[str] = "abstract"

    def p(self, xi):  # pragma: no cover - abstract
        raise NotImplementedError

    def dp(self, xi):  # pragma: no cover - abstract
        raise NotImplementedError

    # Breakpoints where p is only piecewise smooth (tables); none for analytic laws.
    def breakpoints(self) -> np.ndarray | None:
        return None

    @property
    def p1(self) -> float:
        r""":math:`\bar p(1)`, the trailing-edge value (``K_5`` in ``eq:MatricesOOO2``)."""
        return float(self.p(np.array([1.0]))[0])

    def rule(self, scale: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Plain composite Gauss-Legendre nodes and weights on [0, 1] suited to this pressure."""
        return gauss_legendre_panels(_graded_breaks(scale, self.breakpoints()))

    def quadrature(self, scale: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Nodes ξ_j and weights w_j·p(ξ_j) so that Σ w_j f(ξ_j) = ∫ p f to round-off (cached)."""
        key = grading_level(scale)
        cache = self.__dict__.setdefault("_qcache", {})  # frozen dataclass: private cache
        hit = cache.get(key)
        if hit is None:
            nodes, w = self.rule(scale)
            hit = cache[key] = (nodes, w * self.p(nodes))
            for arr in hit:
                arr.setflags(write=False)
        return hit

    def integrate(self, f: Callable[[np.ndarray], np.ndarray], scale: float = 0.0) -> float:
        r""":math:`\int_0^1 \bar p(\xi) f(\xi)\,d\xi`; ``scale`` grades the panels near 0."""
        nodes, w = self.quadrature(scale)
        return float(np.dot(w, f(nodes)))

    def check(self, path: str = "tire.pressure", normalize: bool = False) -> "Pressure":
        """Validate non-negativity, C¹ values and normalization; name ``path`` in errors.

        A pressure that passed once is remembered as checked (the check is on every Params).
        """
        if not normalize and self.__dict__.get("_checked"):
            return self
        xs = np.linspace(0.0, 1.0, 401)
        vals = np.asarray(self.p(xs), dtype=float)
        dvals = np.asarray(self.dp(xs), dtype=float)
        if not (np.all(np.isfinite(vals)) and np.all(np.isfinite(dvals))):
            raise ParameterError(path, self.describe(), "a pressure with finite p(ξ) and p'(ξ) on [0, 1]")
        if np.min(vals) < -1e-12:
            raise ParameterError(
                path, self.describe(), "a pressure p(ξ) ≥ 0 on [0, 1]",
                f"min p = {np.min(vals):.4g} at ξ = {xs[np.argmin(vals)]:.3g}.",
            )
        total = self.integrate(lambda x: np.ones_like(x))
        if not math.isclose(total, 1.0, rel_tol=1e-6, abs_tol=0.0):
            if normalize:
                return Scaled(self, 1.0 / total)
            raise ParameterError(
                path, self.describe(), "a normalized pressure, ∫₀¹ p(ξ) dξ = 1",
                f"This one integrates to {total:.6g}. Rescale it, or set "
                f"`pressure_normalize = true` to let singletrack divide by {total:.6g}.",
            )
        self.__dict__["_checked"] = True
        return self

    def describe(self) -> str:
        return self.name

    def to_config(self) -> dict:
        return {"pressure": self.name}


@dataclass(frozen=True)
class Uniform(Pressure):
    r"""Uniform pressure :math:`\bar p(\xi) = 1`."""

    name: ClassVar[str] = "uniform"

    def p(self, xi):
        return np.ones_like(np.asarray(xi, dtype=float))

    def dp(self, xi):
        return np.zeros_like(np.asarray(xi, dtype=float))


@dataclass(frozen=True)
class Exponential(Pressure):
    r"""Exponentially decreasing pressure :math:`\bar p = \lambda e^{-\lambda\xi}/(1-e^{-\lambda})`.

    Parameters
    ----------
    decay : float
        :math:`\lambda \in (0, 100]` [-], key ``pressure_decay`` (``RANGES["tire.pressure_decay"]``).
    """

    decay: float = 1.0
    name: ClassVar[str] = "exponential"

    def __post_init__(self):
        check_key(self.decay, "tire.pressure_decay", error=ParameterError)

    def _c(self) -> float:
        return 1.0 / float(phi1(self.decay))

    def p(self, xi):
        return self._c() * np.exp(-self.decay * np.asarray(xi, dtype=float))

    def dp(self, xi):
        return -self.decay * self.p(xi)

    def rule(self, scale: float = 0.0):
        return gauss_legendre_panels(_graded_breaks(max(scale, self.decay)))

    def describe(self) -> str:
        return f"exponential(decay={self.decay:g})"

    def to_config(self) -> dict:
        return {"pressure": self.name, "pressure_decay": self.decay}


@dataclass(frozen=True)
class Parabolic(Pressure):
    r"""Parabolic pressure :math:`\bar p(\xi) = 6\xi(1-\xi)`."""

    name: ClassVar[str] = "parabolic"

    def p(self, xi):
        xi = np.asarray(xi, dtype=float)
        return 6.0 * xi * (1.0 - xi)

    def dp(self, xi):
        return 6.0 - 12.0 * np.asarray(xi, dtype=float)


@dataclass(frozen=True)
class Custom(Pressure):
    r"""User pressure: a callable ``p(xi)`` (with optional ``dp``), or a sampled table.

    A table ``(xi, p)`` is interpolated by a C² cubic spline (:class:`scipy.interpolate.CubicSpline`),
    so :math:`\bar p'` exists as the model requires. Build it with :meth:`from_table`.
    """

    func: Callable = None  # type: ignore[assignment]
    dfunc: Callable | None = None
    label: str = "custom"
    knots: tuple = ()
    name: ClassVar[str] = "custom"

    @classmethod
    def from_table(cls, xi, p, path: str = "tire.pressure_table") -> "Custom":
        from scipy.interpolate import CubicSpline

        xi = np.asarray(xi, dtype=float)
        p = np.asarray(p, dtype=float)
        if xi.ndim != 1 or xi.shape != p.shape or xi.size < 4:
            raise ParameterError(path, {"xi": xi.tolist(), "p": p.tolist()},
                                 "two lists of equal length ≥ 4")
        if not (np.all(np.isfinite(xi)) and np.all(np.isfinite(p))):
            raise ParameterError(path, {"xi": xi.tolist(), "p": p.tolist()}, "finite numbers")
        if not (np.isclose(xi[0], 0.0) and np.isclose(xi[-1], 1.0) and np.all(np.diff(xi) > 0)):
            raise ParameterError(path + ".xi", xi.tolist(), "strictly increasing values from 0 to 1")
        spl = CubicSpline(xi, p)
        dspl = spl.derivative()
        return cls(func=spl, dfunc=dspl, label="table", knots=tuple(xi.tolist()))

    def p(self, xi):
        return np.asarray(self.func(np.asarray(xi, dtype=float)), dtype=float) * np.ones_like(
            np.asarray(xi, dtype=float))

    def dp(self, xi):
        xi = np.asarray(xi, dtype=float)
        if self.dfunc is not None:
            return np.asarray(self.dfunc(xi), dtype=float) * np.ones_like(xi)
        h = 1e-6
        return (self.p(np.minimum(xi + h, 1.0)) - self.p(np.maximum(xi - h, 0.0))) / (
            np.minimum(xi + h, 1.0) - np.maximum(xi - h, 0.0))

    def breakpoints(self):
        return np.asarray(self.knots) if self.knots else None

    def describe(self) -> str:
        return self.label

    def to_config(self) -> dict:
        if self.knots:
            xs = np.asarray(self.knots)
            return {"pressure": "table", "pressure_xi": xs.tolist(), "pressure_p": self.p(xs).tolist()}
        return {"pressure": "custom"}


@dataclass(frozen=True)
class Scaled(Pressure):
    """A pressure multiplied by a constant (used for ``pressure_normalize = true``)."""

    base: Pressure = field(default_factory=Uniform)
    factor: float = 1.0
    name: ClassVar[str] = "scaled"

    def p(self, xi):
        return self.factor * self.base.p(xi)

    def dp(self, xi):
        return self.factor * self.base.dp(xi)

    def breakpoints(self):
        return self.base.breakpoints()

    def describe(self) -> str:
        return f"{self.base.describe()} × {self.factor:.6g}"

    def to_config(self) -> dict:
        d = self.base.to_config()
        d["pressure_normalize"] = True
        return d


#: Registry of named pressure distributions (config key ``pressure``).
PRESSURES: dict[str, type[Pressure]] = {
    "uniform": Uniform,
    "exponential": Exponential,
    "parabolic": Parabolic,
}


def pressure_from_name(name: str, path: str = "tire.pressure", **kwargs) -> Pressure:
    """Build a registered pressure by name; unknown names list the registered ones."""
    if isinstance(name, Pressure):
        return name
    try:
        cls = PRESSURES[name]
    except (KeyError, TypeError):
        raise ParameterError(path, name, "one of " + ", ".join(repr(k) for k in [*PRESSURES, "table"])) from None
    return cls(**kwargs)
