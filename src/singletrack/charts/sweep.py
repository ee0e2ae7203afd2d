r"""Stability charts over any two parameters: sweep kernels, serial and Dask drivers, checkpoints.

A chart maps a *cell function* over a grid of two named parameters (docs/charts.md, "Stability
charts"; the paper's ``figureForcePostdocrg``). The cell function is a pure function of the
parameter object and the kernel settings,

.. code-block:: python

    cell(params, *, gain=None, delay=0.0, n=24, tol=1e-6) -> dict

returning at least ``max_real``, ``max_imag``, ``verdict``, ``reduced_verdict``,
``ratio_tau_z_tau_X``, ``status`` and ``message``. The default cell is
:func:`singletrack.spectra.roots.chart_cell` (the rightmost eigenvalue of the full linearized
ODE-PDE at the zero equilibrium); any function with that signature can be given instead.

Axes
----
An axis is written ``"KEY:LO:HI:N"`` (N equally spaced values from LO to HI, both included)
or ``"KEY:LO:HI:N:log"`` (equal ratios, LO > 0). ``KEY`` is a config key path with a numeric
value, or the special key ``understeer_index``:

* ``vx``, ``m``, ``Iz``, ``l1``, ``l2`` (short for ``vehicle.<name>``) or ``vehicle.<name>``;
* ``tire.front.<name>``, ``tire.rear.<name>`` or ``tire.<name>`` (both axles), for
  ``Fz, L, sigma0, sigma1, sigma2, phi, eps, mu, g, pressure_decay``;
* ``controller.delay``, the input delay δ_U [s] (closed-loop charts only);
* ``understeer_index``: the rear micro-stiffness σ0_2 is scaled so that
  :math:`\tilde C_1(0) l_1/(\tilde C_2(0) l_2)` equals the value, everything else comes from
  the config. :math:`\tilde C_2(0)` is affine in σ0_2 when ε = 0 (``steady.py``), so the
  scaling is solved exactly from two evaluations (checked at a third); with ε > 0 it is a
  root solve to round-off.

Each axis is validated once through the config loader at both ends (the message names the
key). A cell's parameters are then a copy of the base parameters with the one field replaced,
without re-running the validation (every check is an interval, and both ends passed); the copy
is compared with the config route at LO, and keys whose value is not a plain field
(``pressure_decay``) go through the config loader for every cell.

**Dimension names.** The dataset's dims are named after the parameters: the ``vehicle.``
prefix is dropped and the remaining dots become underscores (``vx``, ``understeer_index``,
``tire_rear_sigma0``, ``controller_delay``). The original key and the axis text are kept in
the coordinate's attributes ``config_key`` and ``axis_spec``. Arrays have shape (N_y, N_x).

Execution
---------
The grid (flattened row-major, y slow) is cut into chunks of ``chunk`` cells; a chunk is the
unit of work and of checkpointing. Chunks run

* serially in this process (``scheduler="serial"``),
* on a local Dask cluster, ``LocalCluster(n_workers=workers, threads_per_worker=1)``
  (``scheduler="local"``),
* on an existing Dask cluster (``scheduler="tcp://HOST:PORT"``, ``scheduler_file=...`` or a
  :class:`distributed.Client`),
* or, by default (``scheduler=None``), serially for the first chunk, which times the cell,
  and on a local cluster for the rest if the estimated serial time of what is left exceeds
  ``auto_parallel_s`` (big grids).

When a worker dies the scheduler hands its tasks to the remaining workers; tasks are also
submitted with ``retries`` for errors raised inside a task. Workers of a local cluster start with one BLAS/OpenMP thread
(``OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = MKL_NUM_THREADS = 1``); each chunk also limits
the BLAS pools with :mod:`threadpoolctl` when that package is installed, and reports the
worker's ``OMP_NUM_THREADS``.

Checkpoints
-----------
With ``out`` (or ``checkpoint_dir``) every finished chunk is written atomically (temporary file
+ :func:`os.replace`) to ``checkpoints/chunk-<key>.npz``. The key is the SHA-256 of the resolved
config (chart section excluded), the cell function's name, the kernel settings, the package
version and the axis values of the chunk's cells. A run finds its finished chunks by key and
recomputes none of them; ``ChartResult.chunks_computed`` / ``chunks_resumed`` and the log
``chart.log`` in the output folder say which chunks were computed and which were read back.
A chunk in which a cell function *raised* is not checkpointed, so it is retried next time.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import hashlib
import json
import logging
import math
import os
import socket
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .. import __version__
from ..checks import check_gain, check_number
from ..errors import ConfigError, SingletrackError
from ..spectra.verdicts import VERDICT_CODES, VERDICTS

__all__ = [
    "Axis",
    "ChartError",
    "ChartResult",
    "ChartSpec",
    "VERDICTS",
    "CELL_RAISED",
    "CELL_UNREACHABLE",
    "parse_axis",
    "chart_keys",
    "stability_chart",
    "compute_chunk",
    "cell_params",
    "load_chart",
]

#: Verdict names; arrays store their index (int8) until :meth:`ChartResult.to_xarray`.
_VCODE = VERDICT_CODES
_UNRESOLVED = _VCODE["unresolved"]

#: Cell status: the cell function raised (a bug, not numerical trouble); the chunk is not checkpointed.
CELL_RAISED = -90
#: Cell status: the requested understeer index needs σ0_2 ≤ 0 (or the root solve failed).
CELL_UNREACHABLE = -91

#: Environment that pins BLAS/OpenMP pools to one thread in worker processes.
BLAS_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

_log = logging.getLogger("singletrack.charts.sweep")


class ChartError(SingletrackError, RuntimeError):
    """A chart cannot run: unreachable scheduler, missing kernel, broken checkpoints."""


# ------------------------------------------------------------------------------------------
# axes
# ------------------------------------------------------------------------------------------

_VEHICLE_NUM = ("vx", "m", "Iz", "l1", "l2")
_TIRE_FIELDS = ("Fz", "L", "sigma0", "sigma1", "sigma2", "phi", "eps")  # plain dataclass fields
_TIRE_LAWS = ("mu", "g")  # a number becomes a constant law
_TIRE_CONFIG_ONLY = ("pressure_decay",)  # built through the config loader per cell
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

    from ..config import SCHEMA, TIRE_KEYS, VEHICLE_KEYS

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


# ------------------------------------------------------------------------------------------
# per-cell parameters
# ------------------------------------------------------------------------------------------


def _setter_kind(key: str) -> str:
    if key == "understeer_index":
        return "understeer_index"
    if key == "controller.delay":
        return "kernel"
    parts = key.split(".")
    if parts[0] == "vehicle":
        return "vehicle"
    if parts[-1] in _TIRE_FIELDS:
        return "tire"
    if parts[-1] in _TIRE_LAWS:
        return "law"
    return "config"


def _axles(key: str) -> tuple[str, ...]:
    parts = key.split(".")
    return ("front", "rear") if len(parts) == 2 else (parts[1],)


def _replace(obj, **changes):
    """:func:`dataclasses.replace` without re-running ``__post_init__`` validation.

    Used for cell parameters only: every axis value lies between two ends that the config
    loader validated, and every parameter check is an interval, so the cell's values are valid
    too (the understeer-index σ0_2 is checked > 0 separately). Params and TireParams hold no
    derived state, so the copy equals what :func:`dataclasses.replace` returns (a test checks).
    """
    new = object.__new__(type(obj))
    new.__dict__.update(obj.__dict__)
    new.__dict__.update(changes)
    return new


def _apply(params, key: str, kind: str, value: float, resolved: dict):
    """Parameters with ``key`` set to ``value`` (kinds from :func:`_setter_kind`)."""
    value = float(value)
    if kind == "vehicle":
        name = key.split(".")[1]
        return _replace(params, vehicle=_replace(params.vehicle, **{name: value}))
    if kind in ("tire", "law"):
        from ..tire.friction import Constant

        name = key.split(".")[-1]
        v = Constant(value) if kind == "law" else value
        kw = {ax: _replace(getattr(params, ax), **{name: v}) for ax in _axles(key)}
        return _replace(params, **kw)
    if kind == "config":
        from ..config import load_config, params_to_dict

        data = {**resolved, **params_to_dict(params)}
        return load_config(data=data, overrides=[f"{key}={value!r}"]).params
    raise AssertionError(kind)  # pragma: no cover


_C0_CACHE: dict = {}
_C0_CACHE_MAX = 200_000


def _stiffness_exact(tire, vx: float) -> float:
    from ..model import AxleModel
    from ..steady import cornering_stiffness

    return float(cornering_stiffness(AxleModel(tire, vx), 0.0))


def _stiffness0(tire, vx: float) -> float:
    """:math:`\tilde C(0)` of one tire at speed ``vx`` [N/rad], exact (``steady.py``).

    Two structural facts of the steady force ``eq:functionPhi`` make this cheap on a grid:
    :math:`\tilde C` is proportional to :math:`F_z`, and at α = 0 with ε = 0 the relaxation
    coefficient a vanishes, so :math:`\tilde C(0)` is affine in σ0. Per tire with
    ``Fz = 1`` (and, when ε = 0, ``sigma0`` factored out) and speed, the law is evaluated by
    :func:`steady.cornering_stiffness` at σ0 = 1, 2 and checked at σ0 = 1/2; the result is
    memoized per process (a cache of a pure function, so chunks stay pure).
    """
    fz, s0 = float(tire.Fz), float(tire.sigma0)
    affine = tire.eps == 0.0
    unit = _replace(tire, Fz=1.0, sigma0=1.0) if affine else _replace(tire, Fz=1.0)
    try:
        key = (unit, float(vx))
        law = _C0_CACHE.get(key)
    except TypeError:  # unhashable user law or pressure
        return _stiffness_exact(tire, vx)
    if law is None:
        if affine:
            c1 = _stiffness_exact(unit, vx)
            c2 = _stiffness_exact(_replace(unit, sigma0=2.0), vx)
            ch = _stiffness_exact(_replace(unit, sigma0=0.5), vx)
            slope, icpt = c2 - c1, 2.0 * c1 - c2
            if abs(ch - (icpt + 0.5 * slope)) > 1e-12 * max(abs(c1), abs(c2)):  # pragma: no cover
                raise AssertionError("C̃(0) is not affine in σ0 at ε = 0; steady.py changed?")
            law = (icpt, slope)
        else:
            law = {}
        if len(_C0_CACHE) >= _C0_CACHE_MAX:
            _C0_CACHE.clear()
        _C0_CACHE[key] = law
    if affine:
        return fz * (law[0] + law[1] * s0)
    c = law.get(s0)
    if c is None:
        c = law[s0] = _stiffness_exact(_replace(unit, sigma0=s0), vx)
    return fz * c


@dataclass(frozen=True)
class _IndexRow:
    """How σ0_2 sets the understeer index for one value of the other axis."""

    C1: float  # C̃1(0) [N/rad]
    s_a: float  # reference σ0_2 [1/m]
    c_a: float  # C̃2(0) at s_a [N/rad]
    slope: float  # dC̃2(0)/dσ0_2 [N/rad m]
    affine: bool  # C̃2(0) affine in σ0_2 (ε = 0), checked at a third point


def _index_row(params) -> _IndexRow:
    v = params.vehicle
    rear = params.rear
    C1 = _stiffness0(params.front, v.vx)
    s_a = rear.sigma0

    def C2(s):
        return _stiffness0(dataclasses.replace(rear, sigma0=float(s)), v.vx)

    c_a, c_b = C2(s_a), C2(2.0 * s_a)
    slope = (c_b - c_a) / s_a
    affine = rear.eps == 0.0 and slope > 0
    if affine:
        c_c = C2(0.5 * s_a)
        affine = abs(c_c - (c_a - 0.5 * s_a * slope)) <= 1e-11 * max(abs(c_a), abs(c_b))
    return _IndexRow(C1, s_a, c_a, slope, bool(affine))


def _rear_for_index(params, row: _IndexRow, index: np.ndarray):
    """σ0_2 values giving understeer indices ``index``, everything else from ``params``.

    Returns
    -------
    sigma0 : ndarray
        Rear micro-stiffness [1/m]; NaN where unreachable.
    C2 : ndarray
        The target :math:`\\tilde C_2(0) = \\tilde C_1(0) l_1/(\\mathrm{index}\\, l_2)` [N/rad].
    message : str
        Empty, or why some indices are unreachable.
    """
    v = params.vehicle
    C2t = row.C1 * v.l1 / (np.asarray(index, dtype=float) * v.l2)
    if row.affine:
        sig = row.s_a + (C2t - row.c_a) / row.slope
    else:
        from scipy.optimize import brentq

        rear = params.rear

        def f(s, t):
            return _stiffness0(dataclasses.replace(rear, sigma0=float(s)), v.vx) - t

        sig = np.full(C2t.shape, np.nan)
        for j, t in enumerate(C2t.ravel()):
            lo = hi = row.s_a
            k = 0
            while f(lo, t) > 0 and k < 200:
                lo *= 0.5
                k += 1
            k = 0
            while f(hi, t) < 0 and k < 200:
                hi *= 2.0
                k += 1
            if f(lo, t) <= 0 <= f(hi, t):
                sig.flat[j] = brentq(f, lo, hi, args=(t,), xtol=1e-15 * hi, rtol=4 * np.finfo(float).eps)
    msg = ""
    bad = ~(np.isfinite(sig) & (sig > 0))
    if np.any(bad):
        sig = np.where(bad, np.nan, sig)
        msg = ("understeer index not reachable by scaling the rear micro-stiffness σ0_2 > 0 "
               f"(C̃₁(0) = {row.C1:.6g} N/rad, C̃₂(0) = {row.c_a:.6g} N/rad at σ0_2 = {row.s_a:g} 1/m)")
    return sig, C2t, msg


@dataclass(frozen=True)
class ChartSpec:
    """Everything a chunk needs: a pure description, sent to workers by value.

    Attributes
    ----------
    params : Params
        Base parameters (from the config).
    resolved : dict
        The resolved config (for keys built through the config loader).
    x, y : Axis
    kinds : tuple of str
        Setter kind of x and y.
    settings : dict
        Kernel settings ``gain`` (2×2 nested tuple or None), ``delay`` [s], ``n``, ``tol``.
    cell : callable
        The cell function.
    index_rows : tuple of _IndexRow
        For an ``understeer_index`` axis: C̃₁(0) and the affine law C̃₂(0)(σ0_2), one per value
        of the other axis (computed once by the driver with :func:`index_rows`).
    batch : callable, optional
        Batched variant of ``cell``, ``batch(params_list, *, gain, delay, n, tol) -> list of
        dict`` with the same results; a chunk calls it once per delay value and falls back to
        ``cell`` per cell if it raises.
    """

    params: Any
    resolved: dict
    x: Axis
    y: Axis
    kinds: tuple
    settings: dict
    cell: Callable
    index_rows: tuple = ()
    batch: Callable | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return (self.y.n, self.x.n)

    @property
    def size(self) -> int:
        return self.y.n * self.x.n


def _cell_name(cell) -> str:
    mod = getattr(cell, "__module__", None)
    qn = getattr(cell, "__qualname__", None)
    return f"{mod}.{qn}" if mod and qn else repr(cell)


def _other_params(spec: ChartSpec, i_other: int):
    """Base parameters with the non-index axis set to its ``i_other``-th value."""
    if spec.kinds[1] == "understeer_index":
        axis, kind = spec.x, spec.kinds[0]
    else:
        axis, kind = spec.y, spec.kinds[1]
    if kind == "kernel":
        return spec.params
    return _apply(spec.params, axis.key, kind, axis.values[i_other], spec.resolved)


def index_rows(spec: ChartSpec) -> tuple:
    """The :class:`_IndexRow` of every value of the non-index axis (empty without one)."""
    if "understeer_index" not in spec.kinds:
        return ()
    other = spec.x if spec.kinds[1] == "understeer_index" else spec.y
    return tuple(_index_row(_other_params(spec, i)) for i in range(other.n))


def cell_params(spec: ChartSpec, iy: Sequence[int], ix: Sequence[int]):
    """Parameters of cells ``(iy, ix)``: a pure function of the spec and the axis values.

    Returns
    -------
    list of (Params or None, delay, status, message, critical_speed)
        ``None`` with ``status = CELL_UNREACHABLE`` where the understeer index cannot be set.
    """
    from ..reduced import critical_speed

    xs, ys = spec.x.values, spec.y.values
    kx, ky = spec.kinds
    delay0 = float(spec.settings["delay"])
    out: list = [None] * len(iy)

    def delay_of(a, b):
        return float(xs[b]) if kx == "kernel" else float(ys[a]) if ky == "kernel" else delay0

    if "understeer_index" in spec.kinds:
        rows = spec.index_rows or index_rows(spec)
        iy, ix = np.asarray(iy), np.asarray(ix)
        ui_is_y = ky == "understeer_index"
        oth = ix if ui_is_y else iy
        ui = ys[iy] if ui_is_y else xs[ix]
        C1 = np.array([r.C1 for r in rows])[oth]
        p_of = {int(o): _other_params(spec, int(o)) for o in np.unique(oth)}
        ratio = np.array([p_of[int(o)].vehicle.l1 / p_of[int(o)].vehicle.l2 for o in oth])
        C2t = C1 * ratio / ui
        affine = np.array([r.affine for r in rows])[oth]
        s_a = np.array([r.s_a for r in rows])[oth]
        c_a = np.array([r.c_a for r in rows])[oth]
        slope = np.array([r.slope for r in rows])[oth]
        with np.errstate(divide="ignore", invalid="ignore"):
            sig = np.where(affine, s_a + (C2t - c_a) / np.where(affine, slope, 1.0), np.nan)
        msgs = [""] * len(iy)
        for j in np.nonzero(~affine)[0]:  # ε > 0: root solve to round-off
            sj, _, m = _rear_for_index(p_of[int(oth[j])], rows[oth[j]], ui[j:j + 1])
            sig[j], msgs[j] = sj[0], m
        for j in range(len(iy)):
            p_o = p_of[int(oth[j])]
            d = delay_of(iy[j], ix[j])
            s_j = sig[j]
            if not (np.isfinite(s_j) and s_j > 0):
                r = rows[oth[j]]
                out[j] = (None, d, CELL_UNREACHABLE, msgs[j] or (
                    f"understeer index {ui[j]:g} not reachable by scaling the rear micro-stiffness: it needs "
                    f"σ0_2 = {s_j:.6g} ≤ 0 (C̃₁(0) = {r.C1:.6g} N/rad, C̃₂(0) = {r.c_a:.6g} N/rad at σ0_2 = "
                    f"{r.s_a:g} 1/m)"), math.nan)
                continue
            v = p_o.vehicle
            p = _replace(p_o, rear=_replace(p_o.rear, sigma0=float(s_j)))
            out[j] = (p, d, 0, "", critical_speed(float(C1[j]), float(C2t[j]), v.m, v.l1, v.l2))
        return out

    def plain(p, axis, kind, value):
        return p if kind == "kernel" else _apply(p, axis.key, kind, value, spec.resolved)

    for j, (a, b) in enumerate(zip(iy, ix, strict=True)):
        p = plain(plain(spec.params, spec.x, kx, xs[b]), spec.y, ky, ys[a])
        v = p.vehicle
        C1 = _stiffness0(p.front, v.vx)
        C2 = _stiffness0(p.rear, v.vx)
        out[j] = (p, delay_of(a, b), 0, "", critical_speed(C1, C2, v.m, v.l1, v.l2))
    return out


def _pin_blas():
    """Limit BLAS pools of this process to one thread (threadpoolctl if installed)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return None
    return threadpool_limits(1)


def compute_chunk(spec: ChartSpec, start: int, stop: int) -> dict:
    """Evaluate cells ``start … stop-1`` of the row-major grid (y slow, x fast).

    A pure function of its arguments: this is the Dask task. A cell whose function raises
    gets ``status = CELL_RAISED`` and verdict ``unresolved``; the exception text becomes its
    message.

    Returns
    -------
    dict
        Arrays ``max_real``, ``max_imag``, ``ratio_tau_z_tau_X``, ``critical_speed`` (float),
        ``verdict``, ``reduced_verdict`` (int8 codes of :data:`VERDICTS`), ``status`` (int32),
        ``message`` (index into ``messages``), the list ``messages``, and ``raised``, ``pid``,
        ``host``, ``seconds`` (wall), ``cpu_seconds`` (this process's CPU), ``omp_num_threads``.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    limiter = _pin_blas()
    try:
        idx = np.arange(start, stop)
        nx = spec.x.n
        iy, ix = idx // nx, idx % nx
        m = stop - start
        res = {
            "max_real": np.full(m, np.nan),
            "max_imag": np.full(m, np.nan),
            "ratio_tau_z_tau_X": np.full(m, np.nan),
            "critical_speed": np.full(m, np.nan),
            "verdict": np.full(m, _UNRESOLVED, dtype=np.int8),
            "reduced_verdict": np.full(m, _UNRESOLVED, dtype=np.int8),
            "status": np.zeros(m, dtype=np.int32),
            "message": np.zeros(m, dtype=np.int32),
        }
        messages = {"": 0}

        def msg_id(s):
            s = "" if s is None else str(s)
            if s not in messages:
                messages[s] = len(messages)
            return messages[s]

        gain = spec.settings["gain"]
        gain = None if gain is None else np.asarray(gain, dtype=float)
        n, tol = spec.settings["n"], spec.settings["tol"]
        raised = 0
        cells = cell_params(spec, iy, ix)
        outs: list = [None] * m
        if spec.batch is not None:  # the batched kernel, one call per delay value
            groups: dict[float, list[int]] = {}
            for j, c in enumerate(cells):
                if c[0] is not None:
                    groups.setdefault(c[1], []).append(j)
            for delay, js in groups.items():
                try:
                    got = list(spec.batch([cells[j][0] for j in js], gain=gain, delay=delay, n=n, tol=tol))
                    if len(got) != len(js):
                        raise ValueError(f"the batched cell returned {len(got)} results for {len(js)} cells")
                except Exception:  # noqa: BLE001 - fall back to one call per cell, which records errors
                    continue
                for j, d in zip(js, got, strict=True):
                    outs[j] = d
        for j, (p, delay, st, msg, vcr) in enumerate(cells):
            # the open-loop divergence boundary; a closed loop has no such closed form: NaN there
            res["critical_speed"][j] = vcr if gain is None else math.nan
            if p is None:
                res["status"][j] = st
                res["message"][j] = msg_id(msg)
                continue
            try:
                d = outs[j] if outs[j] is not None else spec.cell(p, gain=gain, delay=delay, n=n, tol=tol)
                v = d["verdict"]
                rv = d["reduced_verdict"]
                if v not in _VCODE or rv not in _VCODE:
                    raise ValueError(f"the cell returned verdicts {v!r}, {rv!r}; expected one of {VERDICTS}")
                res["max_real"][j] = d["max_real"]
                res["max_imag"][j] = d["max_imag"]
                res["ratio_tau_z_tau_X"][j] = d["ratio_tau_z_tau_X"]
                res["verdict"][j] = _VCODE[v]
                res["reduced_verdict"][j] = _VCODE[rv]
                res["status"][j] = int(d["status"])
                res["message"][j] = msg_id(d.get("message", ""))
            except Exception as e:  # noqa: BLE001 - recorded per cell, see docstring
                raised += 1
                res["status"][j] = CELL_RAISED
                res["verdict"][j] = _UNRESOLVED
                res["reduced_verdict"][j] = _UNRESOLVED
                res["message"][j] = msg_id(f"cell function raised {type(e).__name__}: {e}")
        res["messages"] = list(messages)
        res["raised"] = raised
        res["pid"] = os.getpid()
        res["host"] = socket.gethostname()
        res["omp_num_threads"] = os.environ.get("OMP_NUM_THREADS", "")
        res["seconds"] = time.perf_counter() - t0
        res["cpu_seconds"] = time.process_time() - c0
        return res
    finally:
        if limiter is not None:
            limiter.restore_original_limits()


# ------------------------------------------------------------------------------------------
# checkpoints
# ------------------------------------------------------------------------------------------

_ARRAYS = ("max_real", "max_imag", "ratio_tau_z_tau_X", "critical_speed", "verdict", "reduced_verdict",
           "status", "message")


@dataclass(frozen=True)
class _Chunk:
    index: int
    start: int
    stop: int
    key: str


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return repr(o)


def _chart_identity(spec: ChartSpec) -> dict:
    resolved = {k: v for k, v in spec.resolved.items() if k != "chart"}
    return {"config": resolved, "cell": _cell_name(spec.cell), "settings": spec.settings,
            "version": __version__, "x": spec.x.key, "y": spec.y.key}


def _chunks(spec: ChartSpec, chunk: int) -> list[_Chunk]:
    ident = json.dumps(_chart_identity(spec), sort_keys=True, default=_json_default).encode()
    base = hashlib.sha256(ident)
    xs, ys = spec.x.values, spec.y.values
    nx = spec.x.n
    out = []
    for i, start in enumerate(range(0, spec.size, chunk)):
        stop = min(start + chunk, spec.size)
        idx = np.arange(start, stop)
        h = base.copy()
        h.update(np.ascontiguousarray(xs[idx % nx]).tobytes())
        h.update(np.ascontiguousarray(ys[idx // nx]).tobytes())
        out.append(_Chunk(i, start, stop, h.hexdigest()[:32]))
    return out


def _ckpt_path(folder: Path, ck: _Chunk) -> Path:
    return folder / f"chunk-{ck.key}.npz"


def _write_checkpoint(folder: Path, ck: _Chunk, res: dict) -> Path:
    """Write a chunk atomically: a temporary file in the same folder, then :func:`os.replace`."""
    final = _ckpt_path(folder, ck)
    tmp = folder / f".{final.name}.{os.getpid()}.tmp"
    arrays = {k: res[k] for k in _ARRAYS}
    meta = {"key": ck.key, "start": ck.start, "stop": ck.stop, "messages": res["messages"],
            "pid": res["pid"], "host": res["host"], "seconds": res["seconds"],
            "omp_num_threads": res["omp_num_threads"], "version": __version__}
    with open(tmp, "wb") as f:
        np.savez(f, meta=np.array(json.dumps(meta)), **arrays)
    # atomic against a killed process (the case resume handles); no fsync: after an OS crash a
    # damaged file fails the read-back checks and is recomputed
    os.replace(tmp, final)
    return final


def _read_checkpoint(folder: Path, ck: _Chunk) -> dict | None:
    path = _ckpt_path(folder, ck)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            res = {k: np.array(z[k]) for k in _ARRAYS}
        m = ck.stop - ck.start
        if meta["key"] != ck.key or meta["start"] != ck.start or any(len(res[k]) != m for k in _ARRAYS):
            raise ValueError("its key or size does not match")
    except Exception as e:  # noqa: BLE001 - a damaged checkpoint is recomputed, said as such
        warnings.warn(f"checkpoint {path} is unreadable ({e}); recomputing that chunk", RuntimeWarning,
                      stacklevel=3)
        return None
    res.update({k: meta[k] for k in ("messages", "pid", "host", "seconds", "omp_num_threads")})
    res["raised"] = 0
    return res


# ------------------------------------------------------------------------------------------
# result
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ChartResult:
    """A stability chart: per-cell rightmost eigenvalue, verdicts and time-scale ratio.

    Arrays have shape ``(y.n, x.n)``.

    Attributes
    ----------
    x, y : Axis
    max_real, max_imag : ndarray
        Rightmost eigenvalue of the full model [1/s].
    verdict, reduced_verdict : ndarray of str
        Full-model and reduced-model verdicts, from :data:`VERDICTS`.
    ratio_tau_z_tau_X : ndarray
        :math:`\\tau_z/\\tau_X` [-].
    critical_speed : ndarray
        Reduced model's open-loop critical speed :math:`v_{cr}` from :math:`\\tilde C(0)` [m/s]
        (inf for understeer, NaN in a closed-loop chart); the oversteer divergence boundary is
        where v_x = v_cr.
    cell_status : ndarray of int
        The cell function's status, :data:`CELL_RAISED` or :data:`CELL_UNREACHABLE`.
    cell_message : ndarray of str
    settings : dict
        Kernel settings (gain, delay, n, tol).
    kernel : str
        Dotted name of the cell function.
    config_toml : str
        The resolved config, with the chart section set to the axes used.
    chart_key : str
        Hash of the chart's identity (config, kernel, settings, axes).
    status : int
        0 every cell resolved; 1 some cells unresolved or with a kernel status < 0;
        -1 some cell function raised (see ``message``).
    message : str
    chunks_total, chunks_computed, chunks_resumed : int
    computed_chunks : tuple of int
        Indices of the chunks computed by this run (the others were read from checkpoints).
    chunk_workers : tuple of str
        ``"host:pid"`` that computed each chunk (checkpointed ones included).
    execution : str
        ``"serial"``, ``"local dask (K workers)"``, ``"dask ADDRESS"`` or a combination.
    wall_time : float
        Seconds spent in :func:`stability_chart`.
    version : str
    extra : dict
        ``timing``: seconds of ``setup``, ``cluster_start``, ``run`` (computing, cluster start
        included), ``save``, ``chunk_seconds`` and ``chunk_cpu_seconds`` (the computed chunks'
        wall and CPU times summed over workers; on a busy machine the two differ).
        A local cluster is shut down in the background after ``run``.
    """

    x: Axis
    y: Axis
    max_real: np.ndarray
    max_imag: np.ndarray
    verdict: np.ndarray
    reduced_verdict: np.ndarray
    ratio_tau_z_tau_X: np.ndarray
    critical_speed: np.ndarray
    cell_status: np.ndarray
    cell_message: np.ndarray
    settings: dict
    kernel: str
    config_toml: str
    chart_key: str
    status: int
    message: str
    chunks_total: int = 0
    chunks_computed: int = 0
    chunks_resumed: int = 0
    computed_chunks: tuple = ()
    chunk_workers: tuple = ()
    execution: str = "serial"
    wall_time: float = 0.0
    version: str = __version__
    extra: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True unless a cell function raised."""
        return self.status >= 0

    def counts(self) -> dict:
        """Number of cells per full-model verdict, and of reduced/full disagreements."""
        c = {v: int(np.sum(self.verdict == v)) for v in VERDICTS}
        full_u = self.verdict == "unstable"
        full_s = self.verdict == "stable"
        red_u = self.reduced_verdict == "unstable"
        red_s = self.reduced_verdict == "stable"
        c["full_unstable_reduced_stable"] = int(np.sum(full_u & red_s))
        c["full_stable_reduced_unstable"] = int(np.sum(full_s & red_u))
        return c

    def to_dict(self) -> dict:
        """JSON summary (no arrays)."""
        return {"status": self.status, "success": self.success, "message": self.message,
                "x": self.x.spec, "y": self.y.spec, "dims": [self.y.name, self.x.name],
                "cells": int(self.max_real.size), "counts": self.counts(), "kernel": self.kernel,
                "settings": self.settings, "chart_key": self.chart_key, "chunks_total": self.chunks_total,
                "chunks_computed": self.chunks_computed, "chunks_resumed": self.chunks_resumed,
                "execution": self.execution, "wall_time": self.wall_time, "version": self.version,
                "timing": self.extra.get("timing", {})}

    def to_xarray(self):
        """Labelled dataset: dims/coords named after the parameters (``chart.nc`` layout)."""
        import xarray as xr

        dims = (self.y.name, self.x.name)

        def coord(a: Axis):
            return (a.name, a.values, {"units": a.units, "long_name": a.label, "config_key": a.key,
                                       "axis_spec": a.spec, "spacing": a.spacing})

        verdict_doc = "one of " + ", ".join(VERDICTS)
        ds = xr.Dataset(
            {
                "max_real": (dims, self.max_real, {"units": "1/s", "long_name":
                                                   "spectral abscissa max Re λ of the full linearized ODE-PDE"}),
                "max_imag": (dims, self.max_imag, {"units": "rad/s", "long_name":
                                                   "imaginary part of the rightmost eigenvalue"}),
                "verdict": (dims, self.verdict.astype(str), {"long_name": "full-model verdict",
                                                                "flag_meanings": verdict_doc}),
                "reduced_verdict": (dims, self.reduced_verdict.astype(str),
                                    {"long_name": "reduced-model verdict (eq:X_deltaRed0)",
                                     "flag_meanings": verdict_doc}),
                "ratio_tau_z_tau_X": (dims, self.ratio_tau_z_tau_X, {"units": "1", "long_name": "τ_z/τ_X"}),
                "reduced_critical_speed": (dims, self.critical_speed, {
                    "units": "m/s", "long_name": "open-loop critical speed of the reduced model from C̃(0) "
                    "(inf: understeer, no divergence; NaN: closed-loop chart, not applicable)"}),
                "status": (dims, self.cell_status, {"long_name": "cell status (< 0: failed; "
                                                    f"{CELL_RAISED}: cell raised; {CELL_UNREACHABLE}: "
                                                    "understeer index unreachable)"}),
                "message": (dims, self.cell_message.astype(str), {"long_name": "cell message"}),
            },
            coords={self.x.name: coord(self.x), self.y.name: coord(self.y)},
            attrs={
                "title": "singletrack stability chart",
                "singletrack_version": self.version,
                "kernel": self.kernel,
                "kernel_settings": json.dumps(self.settings, default=_json_default),
                "n": int(self.settings["n"]),
                "tolerance": float(self.settings["tol"]),
                "delay": float(self.settings["delay"]),
                "gain": json.dumps(self.settings["gain"]),
                "x_key": self.x.key,
                "y_key": self.y.key,
                "x_axis": self.x.spec,
                "y_axis": self.y.spec,
                "config_toml": self.config_toml,
                "chart_key": self.chart_key,
                "status": int(self.status),
                "message": self.message,
                "dim_naming": "dims are the config keys with the 'vehicle.' prefix dropped and dots replaced "
                              "by underscores; the original key is the coordinate attribute config_key",
            },
        )
        return ds

    def save(self, path) -> Path:
        """Write the dataset to netCDF (``chart.nc``), atomically."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        ds = self.to_xarray()
        if "dask" in sys.modules:  # a live distributed Client would make xarray take a cluster-wide lock
            import dask

            with dask.config.set(scheduler="synchronous"):
                ds.to_netcdf(tmp)
        else:
            ds.to_netcdf(tmp)
        os.replace(tmp, path)
        return path


def load_chart(path):
    """Open a ``chart.nc`` written by :meth:`ChartResult.save` (an :class:`xarray.Dataset`)."""
    import xarray as xr

    with xr.open_dataset(path) as ds:
        return ds.load()


# ------------------------------------------------------------------------------------------
# driver
# ------------------------------------------------------------------------------------------


def _default_cell():
    """(chart_cell, chart_cells or None) from :mod:`singletrack.spectra.roots`."""
    import importlib

    try:
        # not `from . import spectrum`: the package's lazy attribute `spectrum` is the function
        spectrum = importlib.import_module("singletrack.spectra.roots")
        cell = spectrum.chart_cell
    except (ImportError, AttributeError) as e:
        raise ChartError(
            "the spectrum kernel `singletrack.spectra.roots.chart_cell` is not available "
            f"({e}); pass `cell=` (a function cell(params, *, gain, delay, n, tol) -> dict)") from None
    return cell, getattr(spectrum, "chart_cells", None)


def _config_of(cfg_or_params):
    from ..config import Config, load_config, params_to_dict
    from ..params import Params

    if cfg_or_params is None:
        return load_config(preset="paper")
    if isinstance(cfg_or_params, Config):
        return cfg_or_params
    if isinstance(cfg_or_params, Params):
        cfg = load_config(data=params_to_dict(cfg_or_params))
        return dataclasses.replace(cfg, params=cfg_or_params)
    if isinstance(cfg_or_params, (str, Path)):
        return load_config(cfg_or_params)
    raise TypeError(f"`cfg_or_params` must be a Config, Params, a TOML path or None, got {type(cfg_or_params)!r}")


def _validate_axis(cfg, axis: Axis, kind: str, what: str) -> str:
    """Check both ends through the config loader; return the setter kind to use.

    The fast setter (:func:`dataclasses.replace` on one field) is compared with the config
    route at LO; where they differ the config route is used for every cell.
    """
    from ..config import load_config

    if kind == "understeer_index":
        return kind
    if kind == "kernel":
        for v in (axis.lo, axis.hi):
            check_number(v, f"{what} ({axis.key})", lo=0.0, unit="s")
        return kind
    ref = None
    for v in (axis.lo, axis.hi):
        try:
            p = load_config(data=cfg.resolved, overrides=[f"{axis.key}={v!r}"]).params
        except ConfigError as e:
            raise ConfigError(what, axis.spec, f"axis values that are valid for `{axis.key}`", str(e)) from None
        ref = p if ref is None else ref
    if kind != "config":
        try:
            same = _apply(cfg.params, axis.key, kind, axis.lo, cfg.resolved) == ref
        except Exception:  # noqa: BLE001 - e.g. array-valued fields: use the config route
            same = False
        if not same:
            return "config"
    return kind


def _resolved_with_axes(cfg, x: Axis, y: Axis, settings: dict, chunk: int) -> dict:
    import copy

    r = copy.deepcopy(cfg.resolved)
    ch = dict(r.get("chart", {}))
    ch.update({"x": x.spec, "y": y.spec, "n": int(settings["n"]), "tolerance": float(settings["tol"]),
               "chunk": int(chunk)})
    r["chart"] = ch
    return r


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _serial(spec, todo):
    for ck in todo:
        yield ck, compute_chunk(spec, ck.start, ck.stop)


def _probe(address: str, timeout: float) -> None:
    """Fail fast when nothing listens at a ``tcp://HOST:PORT`` address (connection refused)."""
    from urllib.parse import urlsplit

    if "://" not in address:
        address = "tcp://" + address
    u = urlsplit(address)
    if u.scheme != "tcp" or u.hostname is None or u.port is None:
        return  # other protocols: let distributed try
    with socket.create_connection((u.hostname, u.port), timeout=timeout):
        pass


def _connect(scheduler, scheduler_file, connect_timeout):
    from distributed import Client

    where = scheduler if scheduler is not None else f"scheduler file {scheduler_file}"
    try:
        if scheduler_file is None:
            _probe(str(scheduler), connect_timeout)
        if scheduler_file is not None:
            if not Path(scheduler_file).is_file():
                raise OSError(f"no such file {scheduler_file}")
            return Client(scheduler_file=str(scheduler_file), timeout=connect_timeout)
        return Client(scheduler, timeout=connect_timeout)
    except (OSError, TimeoutError, ValueError) as e:
        raise ChartError(
            f"cannot connect to the Dask scheduler at {where} within {connect_timeout:g} s ({type(e).__name__}: "
            f"{e}). Check that `dask scheduler` runs there and the address is right, or drop --scheduler to "
            "use a local cluster (--serial for none).") from None


def _local_cluster(workers: int):
    """``LocalCluster(n_workers=workers, threads_per_worker=1)`` on 127.0.0.1, BLAS pinned."""
    from distributed import Client, LocalCluster

    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL, env=dict(BLAS_ENV))
    except Exception as e:  # noqa: BLE001 - said in one paragraph
        raise ChartError(f"cannot start a local Dask cluster with {workers} workers ({type(e).__name__}: {e}); "
                         "use --serial, or start one with `dask scheduler` / `dask worker` and pass "
                         "--scheduler ADDRESS") from None
    return cluster, Client(cluster)


def _close_quietly(cluster) -> None:
    """Close a local cluster, ignoring errors of the teardown."""
    try:
        cluster.close()
    except Exception:  # noqa: BLE001 - nothing useful to report after the chart is done
        pass


def _dask(client, spec, todo, retries):
    from distributed import as_completed

    futs = {}
    for ck in todo:
        f = client.submit(compute_chunk, spec, ck.start, ck.stop, retries=retries, pure=False,
                          key=f"singletrack-chart-{ck.index}-{ck.key[:16]}")
        futs[f] = ck
    try:
        for f in as_completed(list(futs)):
            ck = futs[f]
            try:
                res = f.result()
            except Exception as e:
                raise ChartError(f"chunk {ck.index} (cells {ck.start}-{ck.stop - 1}) failed on the Dask cluster "
                                 f"after {retries} retries: {type(e).__name__}: {e}") from None
            yield ck, res
    finally:
        client.cancel([f for f in futs if not f.done()])


def stability_chart(cfg_or_params=None, x: str | Axis | None = None, y: str | Axis | None = None, *,
                    out=None, checkpoint_dir=None, scheduler=None, scheduler_file=None, workers: int | None = None,
                    chunk: int | None = None, resume: bool = True, progress: bool = True,
                    cell: Callable | None = None, batch: Callable | None = None, gain=None,
                    delay: float | None = None, n: int | None = None,
                    tol: float | None = None, retries: int = 3, connect_timeout: float = 10.0,
                    auto_parallel_s: float = 5.0) -> ChartResult:
    """Stability chart of the full model over two parameters (``figureForcePostdocrg``, docs/charts.md).

    Parameters
    ----------
    cfg_or_params : Config, Params, path or None
        Base parameters; None means preset ``paper``. Everything not on an axis comes from here.
    x, y : str or Axis, optional
        Axes ``"KEY:LO:HI:N"`` (module docstring); default the config's ``chart.x`` / ``chart.y``
        (``vx:0.2:60:200`` and ``understeer_index:0.4:1.6:200``).
    out : path, optional
        Output folder: writes ``out/chart.nc``, checkpoints under ``out/checkpoints`` and the log
        ``out/chart.log``.
    checkpoint_dir : path, optional
        Checkpoint folder (default ``out/checkpoints``; none without ``out``).
    scheduler : None, "serial", "local", address or distributed.Client
        Where chunks run (module docstring); None chooses serial or a local cluster by grid cost.
    scheduler_file : path, optional
        Connect to the cluster described by this ``dask scheduler --scheduler-file``.
    workers : int, optional
        Workers of a local cluster (default: the CPUs available to this process).
    chunk : int, optional
        Cells per chunk and checkpoint (default ``chart.chunk``, 400).
    resume : bool
        Read finished chunks from checkpoints (True) or recompute them all.
    progress : bool
        Progress bar on stderr.
    cell : callable, optional
        Cell function; default :func:`singletrack.spectra.roots.chart_cell`.
    batch : callable, optional
        Batched variant of ``cell`` with identical results (default
        :func:`singletrack.spectra.roots.chart_cells` with the default cell, else none).
    gain : array_like (2, 2), optional
        State-feedback gain F for closed-loop charts (rad/rad, rad·s/rad); None is open loop.
    delay : float, optional
        Input delay δ_U [s] (default 0).
    n : int, optional
        Chebyshev points per tire (default ``chart.n``).
    tol : float, optional
        Marginal band on max Re λ [1/s] (default ``chart.tolerance``).
    retries : int
        Automatic retries of a Dask task (worker death, errors).
    connect_timeout : float
        Seconds to wait for a remote scheduler.
    auto_parallel_s : float
        With ``scheduler=None``: start a local cluster when the estimated serial time of the
        chunks left after the first exceeds this [s].

    Returns
    -------
    ChartResult

    Raises
    ------
    ConfigError
        Bad axes (unknown key, LO ≥ HI, N < 2, values outside the key's range).
    ChartError
        Unreachable scheduler, missing kernel, or a chunk that failed on every retry.
    """
    t_start = time.perf_counter()

    cfg = _config_of(cfg_or_params)
    csec = cfg.sections["chart"]
    x = parse_axis(x if x is not None else csec["x"], "--x")
    y = parse_axis(y if y is not None else csec["y"], "--y")
    if x.key == y.key:
        raise ConfigError("--y", y.spec, "a key different from the x axis", f"Both axes set `{x.key}`.")
    keys = {x.key, y.key}
    if "understeer_index" in keys and keys & {"tire.rear.sigma0"}:
        raise ConfigError("--y" if y.key != "understeer_index" else "--x", (keys - {"understeer_index"}).pop(),
                          "an axis other than the rear micro-stiffness",
                          "The understeer_index axis sets σ0_2 itself; sweep `tire.front.sigma0` instead.")
    chunk = int(check_number(chunk if chunk is not None else csec["chunk"], "chunk", lo=1, integer=True))
    n = int(check_number(n if n is not None else csec["n"], "n", lo=4, integer=True))
    tol = float(check_number(tol if tol is not None else csec["tolerance"], "tol", lo=0, lo_open=True))
    delay = float(check_number(0.0 if delay is None else delay, "delay", lo=0.0, unit="s"))
    if gain is not None:
        g = check_gain(gain, "gain")
        gain = tuple(tuple(float(v) for v in row) for row in g)
    if "controller.delay" in keys and gain is None:
        raise ConfigError("--x" if x.key == "controller.delay" else "--y", "controller.delay",
                          "a closed-loop chart for a delay axis",
                          "The delay acts through the feedback only: give gain= (CLI --closed-loop).")
    kinds = (_validate_axis(cfg, x, _setter_kind(x.key), "--x"), _validate_axis(cfg, y, _setter_kind(y.key), "--y"))
    if cell is None:
        cell, default_batch = _default_cell()
        batch = default_batch if batch is None else batch
    if not callable(cell) or (batch is not None and not callable(batch)):
        raise TypeError(f"`cell` and `batch` must be callable, got {cell!r}, {batch!r}")
    settings = {"gain": gain, "delay": delay, "n": n, "tol": tol}
    resolved = _resolved_with_axes(cfg, x, y, settings, chunk)
    spec = ChartSpec(params=cfg.params, resolved=cfg.resolved, x=x, y=y, kinds=kinds, settings=settings, cell=cell,
                     batch=batch)
    spec = dataclasses.replace(spec, index_rows=index_rows(spec))

    chunks = _chunks(spec, chunk)
    chart_key = hashlib.sha256("".join(c.key for c in chunks).encode()).hexdigest()[:16]
    out = Path(out) if out is not None else None
    ck_dir = Path(checkpoint_dir) if checkpoint_dir is not None else (out / "checkpoints" if out else None)
    if ck_dir is not None:
        ck_dir.mkdir(parents=True, exist_ok=True)
    log_path = out / "chart.log" if out is not None else None

    def log(line):
        _log.info(line)
        if log_path is not None:
            with open(log_path, "a") as f:
                f.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {line}\n")

    shape = spec.shape
    size = spec.size
    arrays = {k: np.empty(size, dtype=np.int8 if k.endswith("verdict") else np.int32 if k in ("status", "message")
                          else float) for k in _ARRAYS}
    messages = np.empty(size, dtype=object)
    workers_of = [""] * len(chunks)
    raised_total = 0

    def store(ck, res):
        nonlocal raised_total
        sl = slice(ck.start, ck.stop)
        for k in _ARRAYS:
            if k != "message":
                arrays[k][sl] = res[k]
        table = np.asarray(res["messages"], dtype=object)
        messages[sl] = table[np.asarray(res["message"], dtype=int)]
        workers_of[ck.index] = f"{res['host']}:{res['pid']}"
        raised_total += int(res["raised"])

    log(f"chart {chart_key}: x = {x.spec}, y = {y.spec}, {size} cells in {len(chunks)} chunks, "
        f"kernel {_cell_name(cell)}, settings {json.dumps(settings)}")
    todo = []
    resumed = 0
    for ck in chunks:
        res = _read_checkpoint(ck_dir, ck) if (ck_dir is not None and resume) else None
        if res is None:
            todo.append(ck)
        else:
            store(ck, res)
            resumed += 1
    if resumed:
        log(f"resumed {resumed} of {len(chunks)} chunks from checkpoints in {ck_dir}")

    from tqdm import tqdm

    bar = tqdm(total=size, initial=size - sum(c.stop - c.start for c in todo), unit="cell", desc="chart",
               file=sys.stderr, disable=not progress, dynamic_ncols=True, mininterval=0.25, leave=True)
    computed: list[int] = []
    execution: list[str] = []
    omp_seen: set = set()

    chunk_seconds = chunk_cpu = 0.0

    def finish(ck, res):
        nonlocal chunk_seconds, chunk_cpu
        chunk_seconds += float(res["seconds"])
        chunk_cpu += float(res.get("cpu_seconds", math.nan))
        store(ck, res)
        computed.append(ck.index)
        omp_seen.add(res["omp_num_threads"])
        if ck_dir is not None and res["raised"] == 0:
            _write_checkpoint(ck_dir, ck, res)
        log(f"computed chunk {ck.index} (cells {ck.start}-{ck.stop - 1}, key {ck.key}) on "
            f"{res['host']}:{res['pid']} in {res['seconds']:.3f} s"
            + (f"; {res['raised']} cells raised, not checkpointed" if res["raised"] else ""))
        bar.update(ck.stop - ck.start)

    client = cluster = None
    own_client = False
    timing = {"setup": time.perf_counter() - t_start}
    t_run = time.perf_counter()
    try:
        mode = scheduler
        if mode is None and scheduler_file is None and todo:
            # auto: time the first chunk here; a big grid goes on to a local cluster. (Computing
            # here while the cluster boots was tried: the boot runs on this process's event-loop
            # thread and starves for the GIL, so it gained nothing.)
            ck = todo.pop(0)
            t0 = time.perf_counter()
            finish(ck, compute_chunk(spec, ck.start, ck.stop))
            execution.append("serial")
            per_cell = (time.perf_counter() - t0) / max(ck.stop - ck.start, 1)
            k = workers or _cpu_count()
            left = sum(c.stop - c.start for c in todo)
            mode = "local" if (k >= 2 and len(todo) >= 2 and per_cell * left > auto_parallel_s) else "serial"
        if not todo:
            pass
        elif mode == "serial":
            for ck, res in _serial(spec, todo):
                finish(ck, res)
            if "serial" not in execution:
                execution.append("serial")
        else:
            if mode == "local":
                k = workers or _cpu_count()
                t_boot = time.perf_counter()
                cluster, client = _local_cluster(k)
                timing["cluster_start"] = time.perf_counter() - t_boot
                own_client = True
                execution.append(f"local dask ({k} workers)")
            elif scheduler_file is not None or isinstance(mode, str):
                client = _connect(mode, scheduler_file, connect_timeout)
                own_client = True
                execution.append(f"dask {client.scheduler.address}")
            else:  # a distributed.Client
                client = mode
                execution.append(f"dask {client.scheduler.address}")
            for ck, res in _dask(client, spec, todo, retries):
                finish(ck, res)
    finally:
        bar.close()
        t_close = time.perf_counter()
        timing["run"] = t_close - t_run
        if own_client and client is not None:
            client.close()
        if cluster is not None:
            # a local cluster takes seconds to shut down: do it while the result is assembled and
            # saved (a non-daemon thread, so the interpreter still waits for it at exit)
            import threading

            threading.Thread(target=_close_quietly, args=(cluster,), name="singletrack-cluster-close",
                             daemon=False).start()

    bad_omp = sorted(s for s in omp_seen if s not in ("1",))
    if any(e.startswith("dask") for e in execution) and bad_omp:
        warnings.warn(f"Dask workers run with OMP_NUM_THREADS = {bad_omp!r}; start them with "
                      "OMP_NUM_THREADS=OPENBLAS_NUM_THREADS=MKL_NUM_THREADS=1 (or install threadpoolctl) to pin "
                      "BLAS to one thread per worker", RuntimeWarning, stacklevel=2)
    verdict = np.asarray(VERDICTS, dtype=object)[arrays["verdict"].astype(int)].reshape(shape)
    rverdict = np.asarray(VERDICTS, dtype=object)[arrays["reduced_verdict"].astype(int)].reshape(shape)
    status_arr = arrays["status"].reshape(shape)
    n_unres = int(np.sum(verdict == "unresolved"))
    n_fail = int(np.sum(status_arr < 0))
    if raised_total:
        first = next(m for m, s in zip(messages, arrays["status"], strict=True) if s == CELL_RAISED)
        status, message = -1, (f"{raised_total} of {size} cells raised in the cell function (not checkpointed); "
                               f"first: {first}")
    elif n_unres or n_fail:
        status, message = 1, f"{size} cells; {n_unres} unresolved, {n_fail} with status < 0"
    else:
        status, message = 0, f"{size} cells, all resolved"
    import tomli_w

    result = ChartResult(
        x=x, y=y, max_real=arrays["max_real"].reshape(shape), max_imag=arrays["max_imag"].reshape(shape),
        verdict=verdict, reduced_verdict=rverdict, ratio_tau_z_tau_X=arrays["ratio_tau_z_tau_X"].reshape(shape),
        critical_speed=arrays["critical_speed"].reshape(shape), cell_status=status_arr,
        cell_message=messages.reshape(shape), settings=settings, kernel=_cell_name(cell),
        config_toml=tomli_w.dumps(_tomlable(resolved)), chart_key=chart_key, status=status, message=message,
        chunks_total=len(chunks), chunks_computed=len(computed), chunks_resumed=resumed,
        computed_chunks=tuple(sorted(computed)), chunk_workers=tuple(workers_of),
        execution=" + ".join(execution) if execution else "checkpoints", wall_time=0.0,
    )
    log(f"chart {chart_key}: {len(computed)} chunks computed, {resumed} resumed; {message}")
    t_save = time.perf_counter()
    if out is not None:
        result.save(out / "chart.nc")
    timing["save"] = time.perf_counter() - t_save
    timing["chunk_seconds"] = chunk_seconds
    timing["chunk_cpu_seconds"] = chunk_cpu
    return dataclasses.replace(result, wall_time=time.perf_counter() - t_start, extra={"timing": timing})


def _tomlable(obj):
    if isinstance(obj, dict):
        return {str(k): _tomlable(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [_tomlable(v) for v in obj]
    return obj
