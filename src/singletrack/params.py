r"""Frozen parameter objects with SI units, their validation, and the ``paper`` preset.

Symbol table (code name ↔ paper symbol ↔ unit); the full table is in ``docs/symbols.md``.

=========  ==============================  ==========
code       paper                           unit
=========  ==============================  ==========
vx         :math:`v_x`                     m/s
m          :math:`m`                       kg
Iz         :math:`I_z`                     kg m²
l1, l2     :math:`l_1, l_2`                m
chi        :math:`\chi`                    -
Fz         :math:`F_{zi}`                  N
L          :math:`L_i`                     m
sigma0     :math:`\sigma_{0,i}`            1/m
sigma1     :math:`\sigma_{1,i}`            s/m
sigma2     :math:`\sigma_{2,i}`            s/m
phi        :math:`\phi_i`                  -
mu, g      :math:`\bar\mu_i, \bar g_i`     -
eps        :math:`\varepsilon`             -
=========  ==============================  ==========
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

from .errors import ParameterError
from .tire.friction import Constant, FrictionLaw
from .tire.pressure import Pressure, Uniform

__all__ = ["VehicleParams", "TireParams", "Params", "paper", "PRESETS", "CARCASSES"]

#: Registry of carcass parametrizations (``Parametrization`` 1 and 2 of the paper).
CARCASSES = ("rigid", "flexible")


def _pos(path, v, unit=""):
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
        raise ParameterError(path, v, f"a finite number > 0{(' [' + unit + ']') if unit else ''}")


def _nonneg(path, v, unit=""):
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0):
        raise ParameterError(path, v, f"a finite number ≥ 0{(' [' + unit + ']') if unit else ''}")


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body parameters of the single-track model (``eq:rigid``).

    Parameters
    ----------
    vx : float
        Constant longitudinal speed :math:`v_x` [m/s], > 0.
    m : float
        Vehicle mass :math:`m` [kg], > 0.
    Iz : float
        Yaw moment of inertia :math:`I_z` [kg m²], > 0.
    l1, l2 : float
        Distances of the front and rear axle from the centre of gravity [m], > 0.
    chi : int
        Rear steering actuation :math:`\\chi \\in \\{0, 1\\}` (``eq:slipAngles``).
    """

    vx: float = 50.0
    m: float = 1300.0
    Iz: float = 2000.0
    l1: float = 1.4
    l2: float = 1.0
    chi: int = 0

    def validate(self, prefix: str = "vehicle") -> None:
        _pos(f"{prefix}.vx", self.vx, "m/s")
        _pos(f"{prefix}.m", self.m, "kg")
        _pos(f"{prefix}.Iz", self.Iz, "kg m^2")
        _pos(f"{prefix}.l1", self.l1, "m")
        _pos(f"{prefix}.l2", self.l2, "m")
        if self.chi not in (0, 1) or isinstance(self.chi, bool):
            raise ParameterError(f"{prefix}.chi", self.chi, "0 (front steering only) or 1 (all-wheel steering)")


@dataclass(frozen=True)
class TireParams:
    """Distributed tire model of one axle (``eq:Fi``, ``Eq:PDEz``, ``Eq:PDEzFlex``).

    Parameters
    ----------
    Fz : float
        Vertical load :math:`F_{zi}` [N], > 0.
    L : float
        Contact-patch length :math:`L_i` [m], > 0.
    sigma0 : float
        Normalized micro-stiffness :math:`\\sigma_{0,i}` [1/m], > 0.
    sigma1 : float
        Normalized micro-damping :math:`\\sigma_{1,i}` [s/m], ≥ 0 (rigid carcass only).
    sigma2 : float
        Viscous coefficient :math:`\\sigma_{2,i}` [s/m], ≥ 0 (rigid carcass only).
    phi : float
        Carcass structural parameter :math:`\\phi_i \\in (0, 1]`; :math:`\\psi_i = 1-\\phi_i`.
        Used by the flexible carcass only.
    mu : FrictionLaw
        Friction coefficient :math:`\\bar\\mu_i(\\alpha)`.
    g : FrictionLaw or None
        Friction function :math:`\\bar g_i(\\alpha)`; ``None`` means :math:`\\bar g = \\bar\\mu`
        (Dahl; required by the flexible carcass).
    eps : float
        Regularization :math:`\\varepsilon \\ge 0` in :math:`|\\alpha|_\\varepsilon = \\sqrt{\\alpha^2+\\varepsilon}`.
    pressure : Pressure
        Normalized pressure distribution :math:`\\bar p_i(\\xi)`.
    carcass : {"rigid", "flexible"}
        Parametrization 1 (rigid) or 2 (flexible).
    """

    Fz: float = 2660.0
    L: float = 0.11
    sigma0: float = 240.0
    sigma1: float = 0.0
    sigma2: float = 0.0
    phi: float = 0.92
    mu: FrictionLaw = field(default_factory=lambda: Constant(1.0))
    g: FrictionLaw | None = None
    eps: float = 0.0
    pressure: Pressure = field(default_factory=Uniform)
    carcass: Literal["rigid", "flexible"] = "flexible"

    @property
    def psi(self) -> float:
        """:math:`\\psi_i = 1 - \\phi_i` for the flexible carcass, 0 for the rigid one."""
        return 1.0 - self.phi if self.carcass == "flexible" else 0.0

    @property
    def gfun(self) -> FrictionLaw:
        """The friction function :math:`\\bar g` (the friction coefficient when ``g`` is None)."""
        return self.mu if self.g is None else self.g

    def validate(self, prefix: str = "tire") -> None:
        _pos(f"{prefix}.Fz", self.Fz, "N")
        _pos(f"{prefix}.L", self.L, "m")
        _pos(f"{prefix}.sigma0", self.sigma0, "1/m")
        _nonneg(f"{prefix}.sigma1", self.sigma1, "s/m")
        _nonneg(f"{prefix}.sigma2", self.sigma2, "s/m")
        _nonneg(f"{prefix}.eps", self.eps)
        if not (isinstance(self.phi, (int, float)) and math.isfinite(self.phi) and 0.0 < self.phi <= 1.0):
            raise ParameterError(f"{prefix}.phi", self.phi, "a number in (0, 1] (ψ = 1 − φ ∈ [0, 1))")
        if self.carcass not in CARCASSES:
            raise ParameterError(f"{prefix}.carcass", self.carcass, "one of 'rigid', 'flexible'")
        if not isinstance(self.mu, FrictionLaw):
            raise ParameterError(f"{prefix}.mu", self.mu, "a friction law (number or table)")
        if self.g is not None and not isinstance(self.g, FrictionLaw):
            raise ParameterError(f"{prefix}.g", self.g, "a friction law (number or table) or \"mu\"")
        for key, law in (("mu", self.mu), ("g", self.g)):
            if law is not None and law.lower_bound <= 0:
                raise ParameterError(f"{prefix}.{key}", law.to_config(), "a law with values > 0 for every α")
        if self.carcass == "flexible":
            if self.sigma1 != 0.0:
                raise ParameterError(
                    f"{prefix}.sigma1", self.sigma1, "0 for a flexible carcass",
                    "Parametrization 2 (Eq:PDEzFlex) needs σ1 = σ2 = 0; use carcass = \"rigid\" for LuGre/FrBD damping.",
                )
            if self.sigma2 != 0.0:
                raise ParameterError(
                    f"{prefix}.sigma2", self.sigma2, "0 for a flexible carcass",
                    "Parametrization 2 (Eq:PDEzFlex) needs σ1 = σ2 = 0; use carcass = \"rigid\" for LuGre/FrBD damping.",
                )
            if self.g is not None and self.g != self.mu:
                raise ParameterError(
                    f"{prefix}.g", self.g.to_config(), "\"mu\" (g = μ) for a flexible carcass",
                    "Parametrization 2 requires the Dahl form g = μ.",
                )
        if not isinstance(self.pressure, Pressure):
            raise ParameterError(f"{prefix}.pressure", self.pressure, "a pressure distribution")
        self.pressure.check(f"{prefix}.pressure")


@dataclass(frozen=True)
class Params:
    """Complete parameter set: vehicle, front and rear tires, and the choice of :math:`\\bar L`.

    Parameters
    ----------
    vehicle : VehicleParams
    front, rear : TireParams
        Axle 1 (front) and axle 2 (rear).
    Lbar : {"mean", "max"}
        :math:`\\bar L = (L_1+L_2)/2` (default) or :math:`\\max(L_1, L_2)` (``eq:epsilonDef``).
    """

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    front: TireParams = field(default_factory=TireParams)
    rear: TireParams = field(default_factory=lambda: TireParams(Fz=3720.0, L=0.09, sigma0=269.0))
    Lbar: Literal["mean", "max"] = "mean"

    def __post_init__(self) -> None:
        self.vehicle.validate("vehicle")
        self.front.validate("tire.front")
        self.rear.validate("tire.rear")
        if self.Lbar not in ("mean", "max"):
            raise ParameterError("model.Lbar", self.Lbar, "'mean' or 'max'")

    @property
    def tires(self) -> tuple[TireParams, TireParams]:
        return (self.front, self.rear)

    @property
    def Lbar_value(self) -> float:
        """:math:`\\bar L` [m]."""
        L1, L2 = self.front.L, self.rear.L
        return 0.5 * (L1 + L2) if self.Lbar == "mean" else max(L1, L2)

    @property
    def tau_z(self) -> float:
        """Time-scale parameter :math:`\\tau_z = \\bar L / v_x` [s] (``eq:epsilonDef``)."""
        return self.Lbar_value / self.vehicle.vx

    def with_vx(self, vx: float) -> "Params":
        """A copy at another longitudinal speed."""
        return replace(self, vehicle=replace(self.vehicle, vx=vx))

    def replace(self, **kw) -> "Params":
        return replace(self, **kw)


def paper() -> Params:
    """Table ``tab:parameters2`` of the paper: flexible carcass, uniform pressure, μ = g = 1."""
    return Params(
        vehicle=VehicleParams(vx=50.0, m=1300.0, Iz=2000.0, l1=1.4, l2=1.0, chi=0),
        front=TireParams(Fz=2660.0, L=0.11, sigma0=240.0, phi=0.92, carcass="flexible"),
        rear=TireParams(Fz=3720.0, L=0.09, sigma0=269.0, phi=0.92, carcass="flexible"),
    )


#: Embedded presets (config ``preset = "..."``).
PRESETS = {"paper": paper}
