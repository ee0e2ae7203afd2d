r"""Chart axes: the ``KEY:LO:HI:N`` text, the keys that can be swept, and the dimension names.

An axis is written ``"KEY:LO:HI:N"`` (N equally spaced values from LO to HI, both included)
or ``"KEY:LO:HI:N:log"`` (equal ratios, LO > 0). ``KEY`` is a config key path with a numeric
value, or the special key ``understeer_index``:

* ``vx``, ``m``, ``Iz``, ``l1``, ``l2`` (short for ``vehicle.<name>``) or ``vehicle.<name>``;
* ``tire.front.<name>``, ``tire.rear.<name>`` or ``tire.<name>`` (both axles), for
  ``Fz, L, sigma0, sigma1, sigma2, phi, eps, mu, g, pressure_decay``;
* ``controller.delay``, the input delay δ_U [s] (closed-loop charts only);
* ``understeer_index``: the rear micro-stiffness σ0_2 is scaled so that
  :math:`\tilde C_1(0) l_1/(\tilde C_2(0) l_2)` equals the value, everything else comes from
  the config (:mod:`singletrack.charts.understeer`).

How a cell's parameters are built from the axis values is :mod:`singletrack.charts.setters`.

**Dimension names.** The dataset's dims are named after the parameters: the ``vehicle.``
prefix is dropped and the remaining dots become underscores (``vx``, ``understeer_index``,
``tire_rear_sigma0``, ``controller_delay``). The original key and the axis text are kept in
the coordinate's attributes ``config_key`` and ``axis_spec``. Arrays have shape (N_y, N_x).
"""

from __future__ import annotations

import difflib
import functools
import math
from dataclasses import dataclass

import numpy as np

from ..config import SCHEMA, TIRE_KEYS, VEHICLE_KEYS
from ..errors import ConfigError

__all__ = ["Axis", "parse_axis", "chart_keys"]

_VEHICLE_NUM = ("vx", "m", "Iz", "l1", "l2")
_TIRE_FIELDS = ("Fz", "L", "sigma0", "sigma1", "sigma2", "phi", "eps")  # plain dataclass fields
_TIRE_LAWS = ("mu", "g")  # a number becomes a constant law
#: built through the config loader for every cell: the exponential pressure's decay, and the data-sheet
#: keys, which the loader maps onto σ0, φ and L (singletrack.config.tire_data, docs/vehicle.md)
_TIRE_CONFIG_ONLY = ("pressure_decay", "cornering_stiffness", "relaxation_length", "contact_length")
_NON_EIGEN_SECTIONS = ("initial", "input", "simulation")


def chart_keys() -> list[str]:
    """Every key that can be a chart axis (short vehicle names included)."""
    keys = ["understeer_index", *_VEHICLE_NUM, *(f"vehicle.{k}" for k in _VEHICLE_NUM)]
    for k in (*_TIRE_FIELDS, *_TIRE_LAWS, *_TIRE_CONFIG_ONLY):
        keys += [f"tire.{k}", f"tire.front.{k}", f"tire.rear.{k}"]
    keys.append("controller.delay")
    return keys


def _field_doc(key: str) -> tuple[str, str]:
    """(label, units) of a canonical key, from the config schema's docs."""
    import re


    if key == "understeer_index":
        return "understeer index C̃₁(0)l₁/(C̃₂(0)l₂)", "1"
    parts = key.split(".")
    if parts[0] == "vehicle":
        doc = VEHICLE_KEYS[parts[1]].doc
        prefix = ""
    elif parts[0] == "tire":
        doc = TIRE_KEYS[parts[-1]].doc
        prefix = {"front": "front ", "rear": "rear "}.get(parts[1], "") if len(parts) == 3 else "both axles: "
    else:
        doc = SCHEMA[parts[0]][parts[1]].doc
        prefix = ""
    m = re.search(r"\[([^\]]+)\]", doc)
    units = m.group(1) if m else "1"
    label = re.split(r"\s*[\[:(]", doc, maxsplit=1)[0].strip()
    return prefix + label, units


def _canonical_key(key: str, what: str) -> str:
    if key in _VEHICLE_NUM:
        return f"vehicle.{key}"
    if key in chart_keys():
        return key
    parts = key.split(".")
    if parts[0] in (*_NON_EIGEN_SECTIONS, "chart", "controller"):
        raise ConfigError(what, key, "a parameter that enters the linearized spectrum",
                          f"`{key}` does not change the spectrum of the linearization at the zero "
                          "equilibrium (the gain is a kernel setting: use gain= or --closed-loop). "
                          "Valid axes: " + ", ".join(chart_keys()) + ".")
    near = difflib.get_close_matches(key, chart_keys(), n=3, cutoff=0.5)
    hint = f"Did you mean {' or '.join(f'`{n}`' for n in near)}? " if near else ""
    raise ConfigError(what, key, "a chart axis key", f"Unknown axis key `{key}`. {hint}Valid axes: "
                      + ", ".join(chart_keys()) + ".")


def _dim_name(key: str) -> str:
    if key.startswith("vehicle."):
        key = key[len("vehicle."):]
    return key.replace(".", "_")


@dataclass(frozen=True)
class Axis:
    """One chart axis: ``n`` values of a parameter from ``lo`` to ``hi``, both included.

    Attributes
    ----------
    key : str
        Canonical config key, e.g. ``"vehicle.vx"``, ``"tire.rear.sigma0"``,
        ``"understeer_index"``.
    lo, hi : float
        First and last value (LO < HI), in the parameter's SI unit.
    n : int
        Number of values, ≥ 2.
    given : str
        The key as the user wrote it (``"vx"``).
    spacing : {"linear", "log"}
        Equal steps (default) or equal ratios (``KEY:LO:HI:N:log``, LO > 0), which resolves
        the narrow low-speed islands of a v_x axis with few points.
    """

    key: str
    lo: float
    hi: float
    n: int
    given: str = ""
    spacing: str = "linear"

    @property
    def name(self) -> str:
        """Dimension name: ``vehicle.`` dropped, dots → underscores (module docstring)."""
        return _dim_name(self.key)

    @functools.cached_property
    def values(self) -> np.ndarray:
        """The ``n`` axis values, ``linspace`` or ``geomspace(lo, hi, n)`` (read-only)."""
        f = np.geomspace if self.spacing == "log" else np.linspace
        v = f(self.lo, self.hi, self.n)
        v[0], v[-1] = self.lo, self.hi
        v.flags.writeable = False
        return v

    @property
    def spec(self) -> str:
        """The axis as ``"KEY:LO:HI:N"`` (``":log"`` appended for a log axis)."""
        return f"{self.given or self.key}:{self.lo!r}:{self.hi!r}:{self.n}" + (":log" if self.spacing == "log" else "")

    @property
    def label(self) -> str:
        """Human-readable name from the config schema."""
        return _field_doc(self.key)[0]

    @property
    def units(self) -> str:
        """SI unit of the axis values (``"1"`` when dimensionless)."""
        return _field_doc(self.key)[1]


def parse_axis(text: str | Axis, what: str = "axis") -> Axis:
    """Parse ``"KEY:LO:HI:N"`` (or ``"KEY:LO:HI:N:log"``) into an :class:`Axis`.

    Parameters
    ----------
    text : str or Axis
        The axis text, e.g. ``"vx:0.2:60:200"``, ``"vx:0.2:60:200:log"`` or
        ``"tire.rear.sigma0:200:300:50"``.
    what : str
        How the argument is called in messages (``"--x"``).

    Raises
    ------
    ConfigError
        For a malformed text, an unknown key (with suggestions), LO ≥ HI or N < 2.
    """
    if isinstance(text, Axis):
        return text
    form = 'an axis "KEY:LO:HI:N" or "KEY:LO:HI:N:log", e.g. "vx:0.2:60:200"'
    if not isinstance(text, str) or text.count(":") not in (3, 4):
        raise ConfigError(what, text, form)
    key, lo, hi, n, *rest = (s.strip() for s in text.split(":"))
    spacing = {"": "linear", "lin": "linear", "linear": "linear", "log": "log"}.get(rest[0] if rest else "")
    if spacing is None:
        raise ConfigError(what, text, form, f"The spacing must be `log` or `lin`, got {rest[0]!r}.")
    canon = _canonical_key(key, what)
    try:
        lo_f, hi_f = float(lo), float(hi)
    except ValueError:
        raise ConfigError(what, text, form, "LO and HI must be numbers.") from None
    try:
        n_i = int(n)
    except ValueError:
        raise ConfigError(what, text, form, f"N must be an integer ≥ 2, got {n!r}.") from None
    if not (math.isfinite(lo_f) and math.isfinite(hi_f)):
        raise ConfigError(what, text, form, "LO and HI must be finite.")
    if not lo_f < hi_f:
        raise ConfigError(what, text, "an axis with LO < HI", f"LO = {lo_f:g} is not below HI = {hi_f:g}; "
                          "swap them.")
    if n_i < 2:
        raise ConfigError(what, text, "an axis with N ≥ 2 points", f"N = {n_i}; a chart axis needs at least 2.")
    if canon == "understeer_index" and lo_f <= 0:
        raise ConfigError(what, text, "understeer index values > 0", "C̃₁l₁/(C̃₂l₂) is positive; use LO > 0.")
    if spacing == "log" and lo_f <= 0:
        raise ConfigError(what, text, "a log axis with LO > 0", "Use a linear axis to include 0 or negative values.")
    return Axis(canon, lo_f, hi_f, n_i, given=key, spacing=spacing)
