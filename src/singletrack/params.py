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

from dataclasses import dataclass, field, replace
from typing import Literal

from .checks import check_key, check_number
from .errors import ParameterError
from .tire.carcass import CARCASSES
from .tire.friction import Constant, FrictionLaw
from .tire.loads import STANDARD_GRAVITY, static_loads
from .tire.pressure import Pressure, Uniform
from .tire.tir import MagicFormulaTire

__all__ = ["VehicleParams", "TireParams", "Params", "paper", "PRESETS", "DEFAULT_PRESET", "PRESET_SECTIONS",
           "CARCASSES", "PAPER_VEHICLE", "PAPER_TIRES", "LBARS", "commonroad_bmw320i", "COMMONROAD_BMW320I",
           "LBF", "FOOT"]

#: Table ``tab:parameters2`` of the paper: the vehicle (the ``paper`` preset; the one copy of
#: these numbers, which the dataclass defaults below also read).
PAPER_VEHICLE = {"vx": 50.0, "m": 1300.0, "Iz": 2000.0, "l1": 1.4, "l2": 1.0, "chi": 0}
#: Table ``tab:parameters2`` of the paper: the front and rear tires (flexible carcass, φ = 0.92,
#: uniform pressure, μ = g = 1).
PAPER_TIRES = {
    "front": {"Fz": 2660.0, "L": 0.11, "sigma0": 240.0, "phi": 0.92, "carcass": "flexible"},
    "rear": {"Fz": 3720.0, "L": 0.09, "sigma0": 269.0, "phi": 0.92, "carcass": "flexible"},
}
_GEOMETRY = ("Fz", "L", "sigma0")
_FLEX_HINT = 'Parametrization 2 (Eq:PDEzFlex) needs σ1 = σ2 = 0; use carcass = "rigid" for LuGre/FrBD damping.'
#: Choices of the characteristic length L̄ (config key ``model.Lbar``).
LBARS = ("mean", "max")


def _check(obj, prefix: str, key: str, name: str) -> None:
    """Check ``obj.<name>`` against the range of ``key`` (:data:`singletrack.checks.RANGES`)."""
    check_key(getattr(obj, name), key, f"{prefix}.{name}", error=ParameterError)


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body parameters of the single-track model (``eq:rigid``).

    The defaults of ``vx``, ``m``, ``Iz``, ``l1``, ``l2`` are the paper's (:data:`PAPER_VEHICLE`);
    ``chi`` defaults to 0 (front steering only). Every number is checked against its range in
    :data:`singletrack.checks.RANGES`.

    Parameters
    ----------
    vx : float
        Constant longitudinal speed :math:`v_x` [m/s], in [0.01, 1000].
    m : float
        Vehicle mass :math:`m` [kg], in [0.01, 1e7].
    Iz : float
        Yaw moment of inertia :math:`I_z` [kg m²], in [1e-5, 1e10].
    l1, l2 : float
        Distances of the front and rear axle from the centre of gravity [m], in [1e-3, 100].
    chi : int
        Rear steering actuation :math:`\\chi \\in \\{0, 1\\}` (``eq:slipAngles``).
    steering_ratio : float
        Handwheel to road-wheel angle ratio :math:`i_s` [-], in [1, 100]; default 16, a typical
        passenger car. It does not enter the model: the handling tests of
        :mod:`singletrack.response` use it for amplitudes and gains that the standards (ISO 7401,
        FMVSS 126) state in handwheel degrees.
    """

    vx: float = PAPER_VEHICLE["vx"]
    m: float = PAPER_VEHICLE["m"]
    Iz: float = PAPER_VEHICLE["Iz"]
    l1: float = PAPER_VEHICLE["l1"]
    l2: float = PAPER_VEHICLE["l2"]
    chi: int = 0
    steering_ratio: float = 16.0

    def validate(self, prefix: str = "vehicle") -> None:
        """Check every field against its physical range (:data:`singletrack.checks.RANGES`).

        Raises
        ------
        ParameterError
            Naming ``prefix.<field>``, the value, the range and its reason.
        """
        for name in ("vx", "m", "Iz", "l1", "l2", "steering_ratio"):
            _check(self, prefix, f"vehicle.{name}", name)
        if self.chi not in (0, 1) or isinstance(self.chi, bool):
            raise ParameterError(f"{prefix}.chi", self.chi, "0 (front steering only) or 1 (all-wheel steering)")


@dataclass(frozen=True)
class TireParams:
    """Distributed tire model of one axle (``eq:Fi``, ``Eq:PDEz``, ``Eq:PDEzFlex``).

    Defaults: ``Fz``, ``L`` and ``sigma0`` are the paper's front tire (:data:`PAPER_TIRES`);
    every other field defaults to the value that switches its physics off: a rigid carcass
    with σ1 = σ2 = 0, g = μ = 1 (Dahl), ε = 0, uniform pressure and φ = 1 (ψ = 0, with which a
    flexible carcass reduces to the rigid one). The config loader reads these same defaults
    for the keys a config leaves out. Every number is checked against its range in
    :data:`singletrack.checks.RANGES`.

    Parameters
    ----------
    Fz : float
        Vertical load :math:`F_{zi}` [N], in [1e-3, 1e8].
    L : float
        Contact-patch length :math:`L_i` [m], in [1e-4, 10].
    sigma0 : float
        Normalized micro-stiffness :math:`\\sigma_{0,i}` [1/m], in (0, 1e6].
    sigma1 : float
        Normalized micro-damping :math:`\\sigma_{1,i}` [s/m], in [0, 10] (rigid carcass only).
    sigma2 : float
        Viscous coefficient :math:`\\sigma_{2,i}` [s/m], in [0, 10] (rigid carcass only).
    phi : float
        Carcass structural parameter :math:`\\phi_i \\in (0, 1]`; :math:`\\psi_i = 1-\\phi_i`.
        Used by the flexible carcass only; default 1.
    mu : FrictionLaw
        Friction coefficient :math:`\\bar\\mu_i(\\alpha)`.
    g : FrictionLaw or None
        Friction function :math:`\\bar g_i(\\alpha)`; ``None`` means :math:`\\bar g = \\bar\\mu`
        (Dahl; required by the flexible carcass).
    eps : float
        Regularization :math:`\\varepsilon \\in [0, 1]` [rad²] in
        :math:`|\\alpha|_\\varepsilon = \\sqrt{\\alpha^2+\\varepsilon}`.
    pressure : Pressure
        Normalized pressure distribution :math:`\\bar p_i(\\xi)`.
    carcass : {"rigid", "flexible"}
        Parametrization 1 (rigid, default) or 2 (flexible); the registry is
        :data:`singletrack.tire.carcass.CARCASSES`.
    """

    Fz: float = PAPER_TIRES["front"]["Fz"]
    L: float = PAPER_TIRES["front"]["L"]
    sigma0: float = PAPER_TIRES["front"]["sigma0"]
    sigma1: float = 0.0
    sigma2: float = 0.0
    phi: float = 1.0
    mu: FrictionLaw = field(default_factory=lambda: Constant(1.0))
    g: FrictionLaw | None = None
    eps: float = 0.0
    pressure: Pressure = field(default_factory=Uniform)
    carcass: Literal["rigid", "flexible"] = "rigid"

    @property
    def psi(self) -> float:
        """:math:`\\psi_i = 1 - \\phi_i` for the flexible carcass, 0 for the rigid one."""
        return 1.0 - self.phi if self.carcass == "flexible" else 0.0

    @property
    def gfun(self) -> FrictionLaw:
        """The friction function :math:`\\bar g` (the friction coefficient when ``g`` is None)."""
        return self.mu if self.g is None else self.g

    def validate(self, prefix: str = "tire") -> None:
        """Check every field: numbers against their ranges, the laws, the pressure, the carcass.

        Raises
        ------
        ParameterError
            Naming ``prefix.<field>``, the value and what is allowed.
        """
        for name in ("Fz", "L", "sigma0", "sigma1", "sigma2", "eps", "phi"):
            _check(self, prefix, f"tire.{name}", name)
        if not isinstance(self.carcass, str) or self.carcass not in CARCASSES:
            raise ParameterError(f"{prefix}.carcass", self.carcass, "one of " + ", ".join(map(repr, CARCASSES)))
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
                    _FLEX_HINT,
                )
            if self.sigma2 != 0.0:
                raise ParameterError(
                    f"{prefix}.sigma2", self.sigma2, "0 for a flexible carcass",
                    _FLEX_HINT,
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
        Axle 1 (front) and axle 2 (rear); by default :class:`TireParams` with the paper's front
        and rear ``Fz``, ``L``, ``sigma0`` (the :func:`paper` preset itself has flexible carcasses).
    Lbar : {"mean", "max"}
        :math:`\\bar L = (L_1+L_2)/2` (default) or :math:`\\max(L_1, L_2)` (``eq:epsilonDef``).
    """

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    front: TireParams = field(default_factory=TireParams)
    rear: TireParams = field(default_factory=lambda: TireParams(**{k: PAPER_TIRES["rear"][k] for k in _GEOMETRY}))
    Lbar: Literal["mean", "max"] = "mean"

    def __post_init__(self) -> None:
        self.vehicle.validate("vehicle")
        self.front.validate("tire.front")
        self.rear.validate("tire.rear")
        if not isinstance(self.Lbar, str) or self.Lbar not in LBARS:
            raise ParameterError("model.Lbar", self.Lbar, "one of " + ", ".join(map(repr, LBARS)))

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
        """A copy at another longitudinal speed v_x > 0 [m/s].

        Analyses continue the model in v_x beyond the physical range of an input: the critical
        speed of a nearly neutral vehicle can exceed ``RANGES["vehicle.vx"]``, and
        :func:`singletrack.reduced.critical_speed_of` scans a bracket around it. So v_x is only
        checked finite and > 0 here; everything else is this object's, already validated.

        Raises
        ------
        ParameterError
            For a v_x that is not a finite number > 0.
        """
        check_number(vx, "vehicle.vx", lo=0.0, lo_open=True, unit="m/s", error=ParameterError)
        new = object.__new__(type(self))  # frozen dataclass: a copy without re-validation
        new.__dict__.update(self.__dict__)
        new.__dict__["vehicle"] = replace(self.vehicle, vx=vx)
        return new

    def replace(self, **kw) -> "Params":
        return replace(self, **kw)


def paper() -> Params:
    """Table ``tab:parameters2`` of the paper: flexible carcass, uniform pressure, μ = g = 1."""
    return Params(
        vehicle=VehicleParams(**PAPER_VEHICLE),
        front=TireParams(**PAPER_TIRES["front"]),
        rear=TireParams(**PAPER_TIRES["rear"]),
    )


#: 1 pound-force [N] and 1 foot [m] (exact, by definition of the international pound and foot).
LBF, FOOT = 4.4482216152605, 0.3048

#: CommonRoad vehicle ID 2 (BMW 320i), ``parameters_vehicle2``, in the source's own units and
#: names: MASS [lb s²/ft], LENA, LENB [ft], IZZ [lb ft s²], TSPRINGR [lb/ft], R_w [m], and the
#: pure-lateral Magic Formula coefficients at zero camber (PCY1, PDY1, PEY1, PKY1, PHY1, PVY1 [-]).
#: The one copy of these numbers; :func:`commonroad_bmw320i` converts them.
COMMONROAD_BMW320I = {
    "MASS": 74.91452, "LENA": 3.793293, "LENB": 4.667707, "IZZ": 1321.416, "TSPRINGR": 10842.89,
    "R_w": 0.344,
    "PCY1": 1.3507, "PDY1": 1.0489, "PEY1": -0.0074722, "PKY1": -21.92, "PHY1": 0.0026747, "PVY1": 0.037318,
}
#: the longitudinal speed [m/s] of the ``commonroad-bmw320i`` preset (the source gives none)
_BMW_VX = 30.0


def commonroad_bmw320i() -> Params:
    r"""CommonRoad vehicle ID 2 (BMW 320i) as a single-track vehicle with rigid-carcass brush tires.

    **Source.** M. Althoff, M. Koschi, S. Manzinger, "CommonRoad: Composable benchmarks for motion
    planning on roads", IEEE Intelligent Vehicles Symposium 2017, pp. 719-726; the parameter set
    is ``parameters_vehicle2`` of the CommonRoad vehicle models ("CommonRoad: Vehicle Models",
    M. Althoff, TU Munich, version 2020a), "based on the DOT vehicle dynamics, values taken from a
    BMW 320i", its tire coefficients "from the ADAMS handbook". The numbers, in the source's US
    units, are :data:`COMMONROAD_BMW320I`.

    **Conversions** (1 lb = 4.4482216152605 N, 1 ft = 0.3048 m, exact; :data:`LBF`, :data:`FOOT`):

    * m = MASS · lb/ft = 74.91452 · 4.4482216152605/0.3048 = 1093.30 kg;
    * l₁ = LENA · ft = 3.793293 · 0.3048 = 1.15620 m; l₂ = LENB · ft = 4.667707 · 0.3048 = 1.42272 m;
    * I_z = IZZ · lb · ft = 1321.416 · 4.4482216152605 · 0.3048 = 1791.60 kg m²;
    * c_z = TSPRINGR · lb/ft = 10842.89 · 4.4482216152605/0.3048 = 1.58243e5 N/m (CommonRoad's
      own conversion of this one takes 1 lb = 0.45359237 kg · 9.81 m/s², 0.034 % more; this
      preset keeps the exact pound-force).

    **Tires** (per tire, the model's convention: the axle force is twice the tire's):

    * F_z: the static load, :math:`F_{z1} = mg\,l_2/(2(l_1+l_2))`,
      :math:`F_{z2} = mg\,l_1/(2(l_1+l_2))` with g = 9.80665 m/s²
      (:func:`singletrack.tire.loads.static_loads`): 2957.4 N front, 2403.4 N rear;
    * cornering stiffness :math:`K = |p_{Ky1}|F_z` per tire (21.92 F_z), the source's own
      simplification of :math:`K_{y\alpha}` in its lateral Magic Formula; the axle's
      :math:`\tilde C(0) = 2K`. The set gives no FNOMIN and no PKY2, so no other load
      dependence of K can be taken from it;
    * peak friction μ = :math:`p_{Dy1}` = 1.0489 (the source's :math:`\mu_y` at zero camber; it
      gives no PDY2), a constant law, g = μ (Dahl);
    * contact length: the source gives no contact patch. L is the chord of the unloaded circle
      deflected by :math:`\rho_z = F_z/c_z`, :math:`L = 2\sqrt{2R_0\rho_z - \rho_z^2}`
      (:meth:`singletrack.tire.tir.MagicFormulaTire.contact_length`, an upper bound of the
      real patch), with :math:`R_0` = R_w = 0.344 m, the source's *rolling* radius, taken as the
      unloaded radius (assumption): L = 0.2237 m front, 0.2022 m rear;
    * rigid carcass, uniform pressure, σ1 = σ2 = ε = 0: the source gives no relaxation length,
      so it follows from the contact length, σ = L/3 (the rigid carcass's; docs/vehicle.md);
    * σ0 = 2K/(F_z L): the model's :math:`\tilde C(0) = F_z\sigma_0L` (``eq:matrixCorn`` at
      α = 0 with ε = 0, g = μ and the normalized pressure) equals the axle's 2K. This is the map
      of :func:`singletrack.calibration.physical.from_physical` in closed form (that function computes
      :math:`\tilde C` through the model, which this low module must not import).

    **Not used.** :math:`p_{Cy1}, p_{Ey1}` shape the Magic Formula curve beyond the linear range
    (this preset's friction law is the constant peak μ); :math:`p_{Hy1}, p_{Vy1}` enter the
    source's formula multiplied by sgn γ, so they vanish at zero camber (and the model's force
    is odd in α). The vehicle's speed is not in the source: v_x = 30 m/s here (assumption).
    I_z is the source's sprung-mass yaw inertia IZZ, taken as the vehicle's (as CommonRoad's
    own single-track parameters do). With K ∝ F_z and static loads,
    :math:`\tilde C_1l_1 = \tilde C_2l_2`: the vehicle is exactly neutral-steer in the linear
    range (no critical speed).
    """

    c = COMMONROAD_BMW320I
    m, Iz = c["MASS"] * LBF / FOOT, c["IZZ"] * LBF * FOOT
    l1, l2 = c["LENA"] * FOOT, c["LENB"] * FOOT
    cz = c["TSPRINGR"] * LBF / FOOT
    rim = MagicFormulaTire("PAC2002", {"UNLOADED_RADIUS": c["R_w"], "VERTICAL_STIFFNESS": cz}, "commonroad-bmw320i")
    tires = []
    for Fz in static_loads(m, l1, l2, STANDARD_GRAVITY):
        L = rim.contact_length(Fz)
        K = abs(c["PKY1"]) * Fz  # per tire [N/rad]
        tires.append(TireParams(Fz=Fz, L=L, sigma0=2.0 * K / (Fz * L), mu=Constant(c["PDY1"]), carcass="rigid"))
    return Params(vehicle=VehicleParams(vx=_BMW_VX, m=m, Iz=Iz, l1=l1, l2=l2, chi=0), front=tires[0], rear=tires[1])


#: Embedded presets (config ``preset = "..."``): name -> function returning the parameters.
PRESETS = {"paper": paper, "commonroad-bmw320i": commonroad_bmw320i}
#: the preset a command uses when it is given neither a config file nor ``--preset``
DEFAULT_PRESET = "paper"

#: What a preset sets beyond its parameters, as config tables (merged over the defaults of
#: the config schema, under the user's keys). The paper's closed-loop case: the gain F and
#: the input delay δ_U = 20 ms of its simulations; its initial state (β0, r0, z0) is the
#: schema's default one.
PRESET_SECTIONS: dict[str, dict] = {
    "paper": {"controller": {"gain": [[2.038, -0.458], [0.0, 0.0]], "delay": 0.02}},
}
