r"""Magic Formula tire property files (``.tir``): parsing, format detection, the pure-lateral curve.

A ``.tir`` file (TYDEX / MF-Tyre / ADAMS property file) is a list of ``[SECTION]`` headers
followed by ``KEY = value`` lines. ``$`` and ``!`` start comments (whole lines or the rest of a
line outside quotes); string values are quoted (``'PAC2002'`` or ``"PAC2002"``); numbers take any
float form (``-1.5``, ``.5``, ``5.``, ``1e-3``, ``1.0E+03``, Fortran's ``1.0D-3``). Lines without
``=`` (the ``{...}`` tables of ``[SHAPE]``) are skipped.

**Formats.** Supported: PAC2002 (``PROPERTY_FILE_FORMAT = 'PAC2002'``), MF 5.2
(``FITTYP = 52``, or 6 and 21 as MF-Tyre writes it), MF 6.1 (``FITTYP = 61``) and MF 6.2
(``FITTYP = 62``). Every other format named in the file (PAC89, PAC94, PAC-MC, FTire, Fiala,
another ``FITTYP``) is refused by name; a file that names no format is refused too (never
guessed).

**Units.** The ``[UNITS]`` section must be SI (meter, newton, radian, kg, second); a file in
other units is refused (convert it first), so every coefficient is read as written.

**The pure-lateral Magic Formula** at zero camber γ = 0 and nominal pressure (dpi = 0), with
:math:`F_{z0}' = F_{nom}\lambda_{Fz0}` and :math:`df_z = (F_z - F_{z0}')/F_{z0}'`:

.. math::

    K_{y\alpha} &= p_{Ky1}F_{z0}'\sin\bigl(p_{Ky4}\arctan\frac{F_z}{p_{Ky2}F_{z0}'}\bigr)\lambda_{Ky}
        \quad(p_{Ky4} = 2 \text{ for PAC2002 and MF 5.2}),\\
    \mu_y &= (p_{Dy1} + p_{Dy2}df_z)\lambda_{\mu y},\qquad D_y = \mu_yF_z,\qquad
        C_y = p_{Cy1}\lambda_{Cy},\qquad B_y = K_{y\alpha}/(C_yD_y),\\
    E_y &= (p_{Ey1} + p_{Ey2}df_z)(1 - p_{Ey3}\operatorname{sgn}\alpha_y)\lambda_{Ey},\qquad
        \alpha_y = \alpha + S_{Hy},\\
    F_{y0} &= D_y\sin\bigl[C_y\arctan\{B_y\alpha_y - E_y(B_y\alpha_y - \arctan B_y\alpha_y)\}\bigr] + S_{Vy},

with :math:`S_{Hy} = (p_{Hy1} + p_{Hy2}df_z)\lambda_{Hy}`,
:math:`S_{Vy} = F_z(p_{Vy1} + p_{Vy2}df_z)\lambda_{Vy}\lambda_{\mu y}`. The relaxation length is
:math:`\sigma_\alpha = p_{Ty1}\sin(2\arctan\frac{F_z}{p_{Ty2}F_{z0}'})R_0\lambda_{Fz0}\lambda_{\sigma\alpha}`
(PAC2002, MF 5.2) or :math:`\sigma_\alpha = |K_{y\alpha}|/C_{Fy}` with the lateral carcass
stiffness :math:`C_{Fy} = c_{y0}(1 + p_{cFy1}df_z + p_{cFy2}df_z^2)` (MF 6.x, ``LATERAL_STIFFNESS``).
The contact length is :math:`2a`, :math:`a = R_0(q_{ra2}\rho + q_{ra1}\sqrt\rho)`,
:math:`\rho = F_z/(c_zR_0)`, from ``[CONTACT_PATCH]``; without it, the chord of the unloaded
circle deflected by :math:`\rho_z = F_z/c_z`: :math:`2\sqrt{2R_0\rho_z - \rho_z^2}` (an upper
bound: the real patch is shorter).

**Signs.** The file's axes are ISO/TYDEX (W-axis system): y to the left, the slip angle
:math:`\alpha = \arctan(v_{sy}/|v_x|)` of the contact point's lateral slip velocity, and the
lateral force on the tire along +y, so a positive slip angle gives a *negative* force and
:math:`p_{Ky1} < 0`. This model's slip angle (``eq:slipAngles``) is the same lateral velocity
over v_x, but its force :math:`F_y` is counted positive in the direction opposing it (it enters
``eq:rigid`` as :math:`-F_y`). Hence :math:`\alpha_{ours} = \alpha_{ISO}` and
:math:`F_y^{ours}(\alpha) = -F_y^{ISO}(\alpha)`: the stiffness this module returns is
:math:`-K_{y\alpha} > 0`. The model's steady force is odd in α, so the curve it is compared with
is the odd part :math:`-\tfrac12[F_{y0}(\alpha) - F_{y0}(-\alpha)]`: the shifts
:math:`S_{Hy}, S_{Vy}` (ply-steer, conicity), the asymmetry :math:`p_{Ey3}` and the mounting side
(``TYRESIDE``) only enter its even part. A file with :math:`p_{Ky1} > 0` is not in ISO axes and
is refused.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..checks import check_key
from ..errors import ConfigError

__all__ = ["read_tir", "parse_tir", "MagicFormulaTire", "TIR_FORMATS"]

#: The formats this module reads (names as reported).
TIR_FORMATS = ("PAC2002", "MF 5.2", "MF 6.1", "MF 6.2")
_FITTYP = {6: "MF 5.2", 21: "MF 5.2", 52: "MF 5.2", 61: "MF 6.1", 62: "MF 6.2"}
_SI_UNITS = {
    "LENGTH": ("meter", "meters", "metre", "metres", "m"),
    "FORCE": ("newton", "newtons", "n"),
    "ANGLE": ("radian", "radians", "rad"),
    "MASS": ("kg", "kilogram", "kilograms"),
    "TIME": ("second", "seconds", "sec", "s"),
}
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?$")
_SECTION = re.compile(r"^\[\s*([A-Za-z0-9_]+)\s*\]")


def _strip_comment(line: str) -> str:
    """The line up to the first ``$`` or ``!`` outside quotes."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch in "$!":
            return line[:i]
    return line


def _value(text: str):
    text = text.strip()
    if len(text) >= 2 and text[0] in "'\"" and text[-1] == text[0]:
        return text[1:-1].strip()
    if _NUMBER.match(text):
        return float(text.replace("d", "e").replace("D", "e"))
    return text


def parse_tir(path, key: str = "tir") -> dict[str, dict[str, object]]:
    """Read a ``.tir`` file into ``{SECTION: {KEY: value}}`` (numbers as float, strings unquoted).

    Section and key names are upper-cased. A key before the first section goes to ``""``.

    Raises
    ------
    ConfigError
        Naming ``key`` for a missing or unreadable file, or a file with no section.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(key, str(path), "an existing Magic Formula property file (.tir)",
                          "The file does not exist (a path in a config is relative to the config file).")
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise ConfigError(key, str(path), "a readable .tir file", f"It cannot be read: {e}.") from None
    sections: dict[str, dict[str, object]] = {}
    current = ""
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line[0] in "$!":
            continue
        m = _SECTION.match(line)
        if m:
            current = m.group(1).upper()
            sections.setdefault(current, {})
            continue
        line = _strip_comment(line)
        if "=" not in line:
            continue
        k, v = line.split("=", 1)
        k = k.strip().upper()
        if k:
            sections.setdefault(current, {})[k] = _value(v)
    if not any(sections.get(s) for s in sections if s):
        raise ConfigError(key, str(path), "a Magic Formula property file with [SECTION] headers and KEY = value lines",
                          "No section was found: is this a .tir file?")
    return sections


def _detect_format(sec: dict, path: str, key: str) -> str:
    model = sec.get("MODEL", {})
    fmt = model.get("PROPERTY_FILE_FORMAT")
    fittyp = model.get("FITTYP")
    if isinstance(fmt, str) and fmt.upper().replace(" ", "") not in ("", "USER"):
        name = fmt.upper().replace(" ", "")
        if name == "PAC2002":
            return "PAC2002"
        if name in ("MF_05", "MF05", "MF52", "MF5.2"):
            return "MF 5.2"
        if name in ("MF61", "MF6.1", "MF_61"):
            return "MF 6.1"
        if name in ("MF62", "MF6.2", "MF_62"):
            return "MF 6.2"
        if fittyp is None:
            raise ConfigError(key, path, "a property file in one of the formats " + ", ".join(TIR_FORMATS),
                              f"The file declares PROPERTY_FILE_FORMAT = {fmt!r}, which is not supported.")
    if fittyp is not None:
        if isinstance(fittyp, float) and fittyp.is_integer() and int(fittyp) in _FITTYP:
            return _FITTYP[int(fittyp)]
        raise ConfigError(key, path, "a property file in one of the formats " + ", ".join(TIR_FORMATS),
                          f"The file declares FITTYP = {fittyp!r}, which is not supported "
                          "(6, 21, 52: MF 5.2; 61: MF 6.1; 62: MF 6.2).")
    raise ConfigError(key, path, "a property file in one of the formats " + ", ".join(TIR_FORMATS),
                      "The [MODEL] section names no format (PROPERTY_FILE_FORMAT or FITTYP); "
                      "the format is never guessed.")


def _check_units(sec: dict, path: str, key: str) -> None:
    units = sec.get("UNITS")
    if units is None:
        raise ConfigError(key, path, "a property file with a [UNITS] section in SI units",
                          "The file has no [UNITS] section, so its units are unknown.")
    for name, ok in _SI_UNITS.items():
        v = units.get(name)
        if v is not None and (not isinstance(v, str) or v.lower() not in ok):
            raise ConfigError(f"{key} [UNITS] {name}", v, f"SI units ({ok[0]!r})",
                              f"{path} is not in SI units; convert it (every coefficient that carries "
                              "a unit) before importing.")


@dataclass(frozen=True)
class MagicFormulaTire:
    """The pure-lateral Magic Formula of one ``.tir`` file at zero camber and nominal pressure.

    Every quantity is per tire and in this model's sign convention (module docstring).

    Attributes
    ----------
    format : str
        One of :data:`TIR_FORMATS`.
    coefficients : dict
        Every ``KEY = number`` of the file (all sections merged).
    path : str
        The file read.
    """

    format: str
    coefficients: dict = field(repr=False)
    path: str = ""

    # --- coefficients -------------------------------------------------------------------
    def _c(self, name: str, default: float | None = None) -> float:
        v = self.coefficients.get(name, default)
        if v is None:
            raise ConfigError(f"tir {name}", None, f"the coefficient {name} in {self.path}",
                              f"The {self.format} lateral force needs {name}; the file does not give it.")
        if not isinstance(v, float) or not math.isfinite(v):
            raise ConfigError(f"tir {name}", v, "a finite number", f"In {self.path}.")
        return v

    @property
    def nominal_load(self) -> float:
        """:math:`F_{z0}' = F_{nom}\\lambda_{Fz0}` [N]."""
        return self._c("FNOMIN") * self._c("LFZO", 1.0)

    def _dfz(self, Fz):
        return (np.asarray(Fz, dtype=float) - self.nominal_load) / self.nominal_load

    # --- the quantities the model needs --------------------------------------------------
    def stiffness(self, Fz) -> float:
        """Cornering stiffness :math:`-K_{y\\alpha}(F_z) > 0` [N/rad] per tire."""
        Fz0 = self.nominal_load
        pky4 = self._c("PKY4", 2.0) if self.format.startswith("MF 6") else 2.0
        K = self._c("PKY1") * Fz0 * math.sin(pky4 * math.atan(Fz / (self._c("PKY2") * Fz0))) * self._c("LKY", 1.0)
        return -K

    def peak_mu(self, Fz) -> float:
        """Peak friction :math:`\\mu_y(F_z) = (p_{Dy1} + p_{Dy2}df_z)\\lambda_{\\mu y}` [-]."""
        return (self._c("PDY1") + self._c("PDY2", 0.0) * float(self._dfz(Fz))) * self._c("LMUY", 1.0)

    def relaxation_length(self, Fz) -> float:
        """Lateral relaxation length :math:`\\sigma_\\alpha(F_z)` [m] (module docstring)."""
        if self.format.startswith("MF 6"):
            dfz = float(self._dfz(Fz))
            Cy = self._c("LATERAL_STIFFNESS") * (1.0 + self._c("PCFY1", 0.0) * dfz + self._c("PCFY2", 0.0) * dfz * dfz)
            return abs(self.stiffness(Fz)) / Cy
        Fz0 = self.nominal_load
        return (self._c("PTY1") * math.sin(2.0 * math.atan(Fz / (self._c("PTY2") * Fz0)))
                * self._c("UNLOADED_RADIUS") * self._c("LFZO", 1.0) * self._c("LSGAL", 1.0))

    def contact_length(self, Fz) -> float:
        """Contact-patch length 2a [m] (``[CONTACT_PATCH]``, else the deflected chord)."""
        R0 = self._c("UNLOADED_RADIUS")
        cz = self._c("VERTICAL_STIFFNESS")
        if "Q_RA1" in self.coefficients or "Q_RA2" in self.coefficients:
            rho = Fz / (cz * R0)
            return 2.0 * R0 * (self._c("Q_RA2", 0.0) * rho + self._c("Q_RA1", 0.0) * math.sqrt(rho))
        rz = Fz / cz
        return 2.0 * math.sqrt(max(2.0 * R0 * rz - rz * rz, 0.0))

    def force_iso(self, alpha, Fz):
        """:math:`F_{y0}(\\alpha)` [N] in the file's ISO axes, γ = 0, nominal pressure (module docstring)."""
        alpha = np.asarray(alpha, dtype=float)
        dfz = float(self._dfz(Fz))
        K = -self.stiffness(Fz)
        C = self._c("PCY1") * self._c("LCY", 1.0)
        mu = self.peak_mu(Fz)
        D = mu * Fz
        B = K / (C * D)
        SH = (self._c("PHY1", 0.0) + self._c("PHY2", 0.0) * dfz) * self._c("LHY", 1.0)
        SV = Fz * (self._c("PVY1", 0.0) + self._c("PVY2", 0.0) * dfz) * self._c("LVY", 1.0) * self._c("LMUY", 1.0)
        ay = alpha + SH
        E = (self._c("PEY1") + self._c("PEY2", 0.0) * dfz) * (1.0 - self._c("PEY3", 0.0) * np.sign(ay)) \
            * self._c("LEY", 1.0)
        Ba = B * ay
        return D * np.sin(C * np.arctan(Ba - E * (Ba - np.arctan(Ba)))) + SV

    def force(self, alpha, Fz):
        """The odd part of the curve in this model's signs [N].

        :math:`-\\tfrac12[F_{y0}(\\alpha) - F_{y0}(-\\alpha)]` (module docstring).
        """
        alpha = np.asarray(alpha, dtype=float)
        return -0.5 * (self.force_iso(alpha, Fz) - self.force_iso(-alpha, Fz))

    def peak_slip(self, Fz) -> float:
        """The slip angle α_peak ∈ (0, π/2] [rad] of the largest :meth:`force` (π/2 if it keeps rising)."""
        from scipy import optimize

        grid = np.linspace(0.0, math.pi / 2, 3001)[1:]
        f = self.force(grid, Fz)
        j = int(np.argmax(f))
        if j == len(grid) - 1:
            return float(grid[-1])
        lo, hi = grid[max(j - 1, 0)], grid[j + 1]
        r = optimize.minimize_scalar(lambda a: -float(self.force(a, Fz)), bounds=(lo, hi), method="bounded",
                                     options={"xatol": 1e-12})
        return float(r.x)

    def check_load(self, Fz, path: str = "load") -> float:
        """``Fz`` as a load > 0 [N] (the range of ``tire.Fz``)."""

        return check_key(Fz, "tire.Fz", path)


def read_tir(path, key: str = "tir") -> MagicFormulaTire:
    """Read and check a ``.tir`` file: format, SI units, a lateral section, ISO signs.

    Parameters
    ----------
    path : str or Path
    key : str
        Config key path named in errors (``tire.front.tir``).

    Raises
    ------
    ConfigError
        A missing file, an unsupported or unnamed format, non-SI units, no
        ``[LATERAL_COEFFICIENTS]`` section, missing coefficients, or a positive PKY1.
    """
    sec = parse_tir(path, key)
    _check_units(sec, str(path), key)
    fmt = _detect_format(sec, str(path), key)
    if not sec.get("LATERAL_COEFFICIENTS"):
        raise ConfigError(key, str(path), "a property file with a [LATERAL_COEFFICIENTS] section",
                          "The file has no lateral coefficients, so it has no cornering stiffness to import.")
    coeffs = {}
    for s in sec.values():
        coeffs.update({k: v for k, v in s.items() if isinstance(v, float)})
    tire = MagicFormulaTire(fmt, coeffs, str(path))
    for name in ("FNOMIN", "PKY1", "PKY2", "PDY1", "PCY1", "PEY1"):
        tire._c(name)
    if tire._c("PKY1") >= 0:
        raise ConfigError(f"{key} PKY1", tire._c("PKY1"), "PKY1 < 0 (ISO/TYDEX axes: a positive slip angle "
                          "gives a negative lateral force)", "The file is not in ISO axes; this is never guessed.")
    if tire.nominal_load <= 0:
        raise ConfigError(f"{key} FNOMIN", tire._c("FNOMIN"), "a nominal load FNOMIN·LFZO > 0 [N]")
    return tire
