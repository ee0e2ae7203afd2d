r"""Steering inputs: open-loop profiles and the delayed state-feedback law (``eq:controlLwX``).

The steering applied to the vehicle is

.. math::

    U(t) = \operatorname{sat}\bigl(U_{ol}(t) + F\,(X(t-\delta_U) - X^*)\bigr),

where :math:`U_{ol}` is an open-loop profile (with a constant profile it is the operating
input :math:`U^*` of ``eq:controlLwX``), :math:`F` the gain, :math:`\delta_U` the input delay
and sat an optional symmetric saturation :math:`|\delta_i| \le \delta_{max}`. For
:math:`t < \delta_U` the feedback part is zero (a Simulink *Transport Delay* with initial output
0, ``delay_initial="zero"``) or uses the held initial state :math:`X(t-\delta_U) = X_0`
(``"hold"``). The delayed state is interpolated from the driver's history with cubic Hermite
polynomials at the integrator's stage times, so delays that are not multiples of Δt keep the
order of the time integrator.

Python objects (:class:`Constant`, :class:`Step`, :class:`Sine`, :class:`Ramp`, :class:`Table`,
:class:`CallableProfile`, :class:`StateFeedback`) describe the inputs; their ``kernel_spec``
(and :func:`control_spec`) turn them into flat arrays, with the slots named in
:mod:`singletrack.layout` (``INP_*``, ``CT_*``), evaluated by the compiled functions
:func:`open_loop`, :func:`delayed_state` and :func:`control_input`. The delay history is a
:class:`~singletrack.schemes.base.History` (``HIST_*``). :func:`feedback_law` is the law's one
Python form (broadcasting over states), the twin of :func:`control_input`'s arithmetic: every
Python user of sat(U* + F(X − X*)) calls it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from numba import njit, objmode

from .. import jitcache  # noqa: F401 - the cache check runs before this room's kernels load
from ..checks import check_delay, check_gain, check_key, check_number
from ..errors import ConfigError
from ..layout import (
    CT_BETA0,
    CT_BETA_STAR,
    CT_CMD_DELTA1,
    CT_CMD_DELTA2,
    CT_DELAY,
    CT_F11,
    CT_F12,
    CT_F21,
    CT_F22,
    CT_HOLD,
    CT_OBS,
    CT_ON,
    CT_R0,
    CT_R_STAR,
    CT_SAT,
    CT_XHAT_BETA,
    CT_XHAT_R,
    CT_XHAT_USE,
    HIST_CAP,
    HIST_COUNT,
    HIST_LAST,
    HIST_START,
    INP_DELTA1,
    INP_DELTA2,
    INP_DURATION,
    INP_DWELL,
    INP_FREQUENCY,
    INP_FREQUENCY2,
    INP_KIND,
    INP_PYID,
    INP_RATE,
    INP_T0,
    NCTRL,
    NINP,
    OBS_COMMAND,
    PROFILE_CONSTANT,
    PROFILE_PULSE,
    PROFILE_PYTHON,
    PROFILE_RAMP,
    PROFILE_SINE,
    PROFILE_SINE_DWELL,
    PROFILE_SINE_PERIOD,
    PROFILE_STEP,
    PROFILE_SWEPT_SINE,
    PROFILE_TABLE,
)

__all__ = ["SteeringProfile", "Constant", "Step", "Sine", "Ramp", "Table", "CallableProfile",
           "StateFeedback", "profile_from_config", "as_profile", "control_spec", "feedback_law", "NCTRL", "NINP",
           "RampStep", "SinePeriod", "SineWithDwell", "SweptSine", "RandomSteer", "TriangularPulse",
           "SlowlyIncreasing"]

_PY_INPUTS: dict[int, Callable] = {}
_NEXT = [1]


def _call_input(idx, t):
    v = np.asarray(_PY_INPUTS[idx](t), dtype=np.float64).ravel()
    out = np.zeros(2)
    out[: min(2, v.size)] = v[:2]
    return out


def _finite(v, path, unit="rad"):
    return check_number(v, path, unit=unit)


class SteeringProfile:
    """Base of the open-loop steering profiles :math:`U_{ol}(t) = (\\delta_1, \\delta_2)` [rad]."""

    kind = "abstract"

    def value(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def breakpoints(self, t_end: float) -> list[tuple[float, str]]:
        """Times in (0, t_end) where the profile jumps ("jump") or has a kink ("kink")."""
        return []

    def kernel_spec(self):
        """(inp, table_t, table_u) arrays for :func:`open_loop`."""
        raise NotImplementedError  # pragma: no cover

    def release(self) -> None:
        """Free kernel resources (registered callables)."""

    def check_run(self, t_end: float, saturation: float | None) -> None:
        """Check the profile against a run: horizon ``t_end`` [s] and steering limit [rad] (the
        maneuver profiles refuse a steer that does not fit the run or exceeds the saturation)."""

    def describe(self) -> dict:
        return {"kind": self.kind}


def _inp(code, d1=0.0, d2=0.0, t0=0.0, f=0.0, rate=0.0, pyid=0.0, T=0.0, f2=0.0, dwell=0.0):
    """(inp, table_t, table_u) of a profile without a table (slots INP_*)."""
    a = np.zeros(NINP)
    a[INP_FREQUENCY2] = f2
    a[INP_DWELL] = dwell
    a[INP_KIND] = code
    a[INP_DELTA1] = d1
    a[INP_DELTA2] = d2
    a[INP_T0] = t0
    a[INP_FREQUENCY] = f
    a[INP_RATE] = rate
    a[INP_PYID] = pyid
    a[INP_DURATION] = T
    return a, np.zeros(1), np.zeros((1, 2))


@dataclass(frozen=True)
class Constant(SteeringProfile):
    """Constant steering :math:`(\\delta_1, \\delta_2)` [rad] (the operating input :math:`U^*`)."""

    delta1: float = 0.0
    delta2: float = 0.0
    kind = "constant"

    def value(self, t):
        return np.array([self.delta1, self.delta2])

    def kernel_spec(self):
        return _inp(PROFILE_CONSTANT, self.delta1, self.delta2)

    def describe(self):
        return {"kind": self.kind, "delta1": self.delta1, "delta2": self.delta2}


@dataclass(frozen=True)
class Step(SteeringProfile):
    """Zero before ``t0`` [s], :math:`(\\delta_1, \\delta_2)` [rad] from ``t0`` on."""

    delta1: float = 0.0
    delta2: float = 0.0
    t0: float = 0.0
    kind = "step"

    def value(self, t):
        return np.array([self.delta1, self.delta2]) * (1.0 if t >= self.t0 else 0.0)

    def breakpoints(self, t_end):
        return [(self.t0, "jump")] if 0.0 < self.t0 < t_end else []

    def kernel_spec(self):
        return _inp(PROFILE_STEP, self.delta1, self.delta2, self.t0)

    def describe(self):
        return {"kind": self.kind, "delta1": self.delta1, "delta2": self.delta2, "t0": self.t0}


@dataclass(frozen=True)
class Sine(SteeringProfile):
    """:math:`(\\delta_1, \\delta_2)\\sin(2\\pi f(t-t_0))` for :math:`t \\ge t_0`, zero before."""

    delta1: float = 0.0
    delta2: float = 0.0
    frequency: float = 1.0
    t0: float = 0.0
    kind = "sine"

    def value(self, t):
        s = t - self.t0
        return np.array([self.delta1, self.delta2]) * (math.sin(2 * math.pi * self.frequency * s) if s > 0 else 0.0)

    def breakpoints(self, t_end):
        return [(self.t0, "kink")] if 0.0 < self.t0 < t_end else []

    def kernel_spec(self):
        return _inp(PROFILE_SINE, self.delta1, self.delta2, self.t0, self.frequency)

    def describe(self):
        return {"kind": self.kind, "delta1": self.delta1, "delta2": self.delta2, "frequency": self.frequency,
                "t0": self.t0}


@dataclass(frozen=True)
class Ramp(SteeringProfile):
    """Ramp-and-hold: from 0 at ``t0`` to :math:`(\\delta_1, \\delta_2)`, the larger channel moving at
    ``rate`` [rad/s] (ISO ramp steer), then held."""

    delta1: float = 0.0
    delta2: float = 0.0
    rate: float = 0.0
    t0: float = 0.0
    kind = "ramp"

    def __post_init__(self):
        if not self.rate > 0:
            raise ConfigError("input.rate", self.rate, "a ramp rate > 0 [rad/s] when input.kind = \"ramp\"")
        if self.delta1 == 0 and self.delta2 == 0:
            raise ConfigError("input.delta1", self.delta1, "a nonzero ramp target (delta1 or delta2) [rad]")

    @property
    def duration(self) -> float:
        return max(abs(self.delta1), abs(self.delta2)) / self.rate

    def value(self, t):
        s = min(1.0, max(0.0, t - self.t0) / self.duration)
        return np.array([self.delta1, self.delta2]) * s

    def breakpoints(self, t_end):
        out = []
        for tb in (self.t0, self.t0 + self.duration):
            if 0.0 < tb < t_end:
                out.append((tb, "kink"))
        return out

    def kernel_spec(self):
        return _inp(PROFILE_RAMP, self.delta1, self.delta2, self.t0, 0.0, self.rate, 0.0, self.duration)

    def describe(self):
        return {"kind": self.kind, "delta1": self.delta1, "delta2": self.delta2, "rate": self.rate, "t0": self.t0}


@dataclass(frozen=True)
class Table(SteeringProfile):
    """Tabulated steering, linear interpolation in t, held constant outside the table.

    Parameters
    ----------
    t : array (n,)
        Strictly increasing times [s].
    delta : array (n, 2)
        :math:`\\delta_1, \\delta_2` [rad].
    """

    t: np.ndarray = field(default_factory=lambda: np.zeros(1))
    delta: np.ndarray = field(default_factory=lambda: np.zeros((1, 2)))
    source: str = ""
    kind = "csv"

    @classmethod
    def from_csv(cls, path, key: str = "input.file") -> "Table":
        """Read columns ``t, delta1[, delta2]`` (an optional header line is skipped)."""
        p = Path(path)
        if not p.is_file():
            raise ConfigError(key, str(path), "an existing CSV file with columns t, delta1[, delta2]")
        try:
            lines = [ln for ln in p.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
            try:
                [float(x) for x in lines[0].split(",")]
            except ValueError:
                lines = lines[1:]
            data = np.array([[float(x) for x in ln.split(",")] for ln in lines], dtype=float)
        except (ValueError, IndexError) as e:
            raise ConfigError(key, str(path), "a CSV file of numbers: t, delta1[, delta2] per line",
                              f"Could not parse it: {e}.") from None
        if data.ndim != 2 or data.shape[1] not in (2, 3) or data.shape[0] < 2:
            raise ConfigError(key, str(path), "at least two rows of 2 or 3 columns: t, delta1[, delta2]")
        delta = np.zeros((data.shape[0], 2))
        delta[:, : data.shape[1] - 1] = data[:, 1:]
        return cls.checked(data[:, 0], delta, key, str(path))

    @classmethod
    def checked(cls, t, delta, key="input.file", source=""):
        t = np.asarray(t, dtype=float)
        delta = np.asarray(delta, dtype=float)
        if delta.ndim == 1:
            delta = np.stack([delta, np.zeros_like(delta)], axis=1)
        if t.ndim != 1 or delta.shape != (t.size, 2) or t.size < 2:
            raise ConfigError(key, source or t.tolist(), "a table of n ≥ 2 times and (n, 2) steering angles")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(delta))):
            raise ConfigError(key, source or t.tolist(), "finite times and angles (no NaN/inf)")
        if not np.all(np.diff(t) > 0):
            raise ConfigError(key, source or t.tolist(), "strictly increasing times in the first column")
        return cls(t=t, delta=delta, source=source)

    def value(self, t):
        return np.array([np.interp(t, self.t, self.delta[:, 0]), np.interp(t, self.t, self.delta[:, 1])])

    def breakpoints(self, t_end):
        inside = self.t[(self.t > 0) & (self.t < t_end)]
        if inside.size > 2000:  # too many to align steps with; linear interpolation is still exact
            return []
        return [(float(x), "kink") for x in inside]

    def kernel_spec(self):
        a = np.zeros(NINP)
        a[INP_KIND] = PROFILE_TABLE
        return a, np.ascontiguousarray(self.t), np.ascontiguousarray(self.delta)

    def describe(self):
        return {"kind": self.kind, "file": self.source, "n": int(self.t.size)}


class CallableProfile(SteeringProfile):
    """Any Python callable ``f(t) -> (delta1, delta2)`` [rad] (slower: called from compiled code)."""

    kind = "callable"

    def __init__(self, func: Callable, breaks=()):
        if not callable(func):
            raise ConfigError("inputs", func, "a callable f(t) -> (delta1, delta2)")
        self.func = func
        self._breaks = list(breaks)
        self._id: int | None = None

    def value(self, t):
        v = np.asarray(self.func(t), dtype=float).ravel()
        out = np.zeros(2)
        out[: min(2, v.size)] = v[:2]
        return out

    def breakpoints(self, t_end):
        return [(float(b), "jump") for b in self._breaks if 0 < b < t_end]

    def kernel_spec(self):
        if self._id is None:
            self._id = _NEXT[0]
            _NEXT[0] += 1
            _PY_INPUTS[self._id] = self.func
        return _inp(PROFILE_PYTHON, pyid=float(self._id))

    def release(self):
        if self._id is not None:
            _PY_INPUTS.pop(self._id, None)
            self._id = None

    def describe(self):
        return {"kind": self.kind, "func": getattr(self.func, "__name__", repr(self.func))}


# ------------------------------------------------------------------------------------------
# maneuver profiles of the handling standards (ISO 7401, FMVSS 126); kernel codes PROFILE_*
# ------------------------------------------------------------------------------------------


def _key(v, key):

    return check_key(v, key)


class _Maneuver(SteeringProfile):
    """Shared checks of the maneuver profiles: their time and frequency keys at construction, the
    amplitude against the steering saturation."""

    #: fields checked at construction against their range ``input.<name>`` (:data:`singletrack.checks.RANGES`)
    _checked = ()

    def __post_init__(self):
        for name in self._checked:
            object.__setattr__(self, name, _key(getattr(self, name), f"input.{name}"))

    @property
    def amplitude(self) -> float:
        """Largest |δ| the profile commands [rad]."""
        return max(abs(self.delta1), abs(self.delta2))

    def check_run(self, t_end, saturation):
        if saturation is not None and self.amplitude > saturation:
            raise ConfigError("input.delta1", self.amplitude,
                              f"a steering amplitude ≤ controller.saturation = {saturation:g} rad",
                              "The saturation would clip the maneuver; lower the amplitude or raise the limit.")

    def _kinks(self, times, t_end):
        return [(float(tb), "kink") for tb in times if 0.0 < tb < t_end]

    def _d(self):
        return {"kind": self.kind, "delta1": self.delta1, "delta2": self.delta2, "t0": self.t0}


@dataclass(frozen=True)
class RampStep(_Maneuver):
    r"""ISO 7401 step input: a ramp from 0 at ``t0`` to :math:`(\delta_1, \delta_2)` [rad] in ``rise_time`` [s],
    then held."""

    delta1: float = 0.0
    delta2: float = 0.0
    rise_time: float = 0.1
    t0: float = 0.0
    kind = "ramp-step"
    _checked = ("rise_time",)

    def value(self, t):
        return np.array([self.delta1, self.delta2]) * min(1.0, max(0.0, (t - self.t0) / self.rise_time))

    def breakpoints(self, t_end):
        return self._kinks((self.t0, self.t0 + self.rise_time), t_end)

    def kernel_spec(self):
        return _inp(PROFILE_RAMP, self.delta1, self.delta2, self.t0, 0.0, self.amplitude / self.rise_time, 0.0,
                    self.rise_time)

    def describe(self):
        return {**self._d(), "rise_time": self.rise_time}


@dataclass(frozen=True)
class SinePeriod(_Maneuver):
    r"""One period of :math:`(\delta_1, \delta_2)\sin(2\pi f(t - t_0))` (ISO 7401 single sine), zero outside."""

    delta1: float = 0.0
    delta2: float = 0.0
    frequency: float = 0.5
    t0: float = 0.0
    kind = "sine-period"

    _checked = ("frequency",)

    def value(self, t):
        s = t - self.t0
        v = math.sin(2 * math.pi * self.frequency * s) if 0.0 < s < 1.0 / self.frequency else 0.0
        return np.array([self.delta1, self.delta2]) * v

    def breakpoints(self, t_end):
        return self._kinks((self.t0, self.t0 + 1.0 / self.frequency), t_end)

    def kernel_spec(self):
        return _inp(PROFILE_SINE_PERIOD, self.delta1, self.delta2, self.t0, self.frequency)

    def describe(self):
        return {**self._d(), "frequency": self.frequency}


@dataclass(frozen=True)
class SineWithDwell(_Maneuver):
    """FMVSS 126 / UN R140 sine with dwell: a sine of ``frequency`` [Hz] (0.7 Hz in the standard),
    held at its second peak for ``dwell`` [s] (0.5 s), then the last quarter period back to zero.

    ``t0`` is the beginning of steer (BOS); :attr:`t_cos` the completion of steer (COS).
    """

    delta1: float = 0.0
    delta2: float = 0.0
    frequency: float = 0.7
    dwell: float = 0.5
    t0: float = 0.0
    kind = "sine-with-dwell"

    _checked = ("frequency", "dwell")

    @property
    def t_cos(self) -> float:
        """Completion of steer [s]: t0 + 1/f + dwell."""
        return self.t0 + 1.0 / self.frequency + self.dwell

    @property
    def t_reversal(self) -> float:
        """The steering reversal (zero crossing after the first peak) [s]."""
        return self.t0 + 0.5 / self.frequency

    def value(self, t):
        return np.array([self.delta1, self.delta2]) * _sine_dwell(t - self.t0, self.frequency, self.dwell)

    def breakpoints(self, t_end):
        T = 1.0 / self.frequency
        return self._kinks((self.t0, self.t0 + 0.75 * T, self.t0 + 0.75 * T + self.dwell, self.t_cos), t_end)

    def check_run(self, t_end, saturation):
        super().check_run(t_end, saturation)
        room = t_end - self.t0 - 1.0 / self.frequency
        if self.dwell > room:
            raise ConfigError("input.dwell", self.dwell,
                              f"a dwell ≤ t_end − t0 − 1/f = {room:.6g} s (simulation.t_end = {t_end:g} s)",
                              "The dwell is longer than the simulation: the steer would not be completed. "
                              "Raise simulation.t_end or shorten the dwell.")

    def kernel_spec(self):
        return _inp(PROFILE_SINE_DWELL, self.delta1, self.delta2, self.t0, self.frequency, dwell=self.dwell)

    def describe(self):
        return {**self._d(), "frequency": self.frequency, "dwell": self.dwell}


@dataclass(frozen=True)
class SweptSine(_Maneuver):
    """Linear swept sine (ISO 7401 continuous sinusoidal input, swept): frequency from
    ``frequency`` to ``frequency_end`` [Hz] over ``duration`` [s] from ``t0``, zero outside."""

    delta1: float = 0.0
    delta2: float = 0.0
    frequency: float = 0.1
    frequency_end: float = 2.0
    duration: float = 20.0
    t0: float = 0.0
    kind = "swept-sine"

    _checked = ("frequency", "frequency_end", "duration")

    def instantaneous_frequency(self, t):
        """f(t) = f0 + (f1 − f0)(t − t0)/T [Hz] during the sweep."""
        s = np.clip(np.asarray(t, dtype=float) - self.t0, 0.0, self.duration)
        return self.frequency + (self.frequency_end - self.frequency) * s / self.duration

    def value(self, t):
        s = t - self.t0
        f0, f1, T = self.frequency, self.frequency_end, self.duration
        v = math.sin(2 * math.pi * s * (f0 + 0.5 * (f1 - f0) * s / T)) if 0.0 < s < T else 0.0
        return np.array([self.delta1, self.delta2]) * v

    def breakpoints(self, t_end):
        return self._kinks((self.t0, self.t0 + self.duration), t_end)

    def kernel_spec(self):
        return _inp(PROFILE_SWEPT_SINE, self.delta1, self.delta2, self.t0, self.frequency, T=self.duration,
                    f2=self.frequency_end)

    def describe(self):
        return {**self._d(), "frequency": self.frequency, "frequency_end": self.frequency_end,
                "duration": self.duration}


@dataclass(frozen=True)
class RandomSteer(_Maneuver):
    """Band-limited random steer (ISO 7401 random input), exactly repeatable from ``seed``.

    A periodic random-phase multisine: equal amplitudes at every frequency k/``period`` in
    [``band_low``, ``band_high``] [Hz], phases from ``numpy.random.default_rng(seed)``, scaled so
    that max|δ| = |(δ1, δ2)| over a period, repeated over ``duration`` [s] with a raised-cosine fade
    in over the first period and out over the last one (the steer starts and ends at zero). Between
    the fades the input is exactly periodic, so an H1 estimate over whole periods has no leakage.
    Tabulated with a step that divides the period (at most 0.01 s and 1/(20 f_high)) and
    interpolated linearly by the kernel (the table input).
    """

    delta1: float = 0.0
    delta2: float = 0.0
    band_low: float = 0.1
    band_high: float = 2.0
    duration: float = 60.0
    period: float = 10.0
    seed: int = 0
    t0: float = 0.0
    kind = "random"

    def __post_init__(self):
        lo = _key(self.band_low, "input.band_low")
        hi = _key(self.band_high, "input.band_high")
        if not hi > lo:
            raise ConfigError("input.band_high", hi,
                              f"a band [band_low, band_high] with band_high > band_low = {lo:g} Hz")
        P = _key(self.period, "input.period")
        T = _key(self.duration, "input.duration")
        if T < 3 * P:
            raise ConfigError("input.duration", T, f"a duration ≥ 3 periods = {3 * P:g} s",
                              "The steer fades in over the first period and out over the last one.")
        object.__setattr__(self, "band_low", lo)
        object.__setattr__(self, "band_high", hi)
        object.__setattr__(self, "period", P)
        object.__setattr__(self, "duration", T)
        if self.frequencies.size == 0:
            raise ConfigError("input.period", P, f"a period ≥ 1/band_high = {1 / hi:g} s",
                              "No multiple of 1/period falls inside the band; lengthen the period or widen the band.")
        object.__setattr__(self, "seed", int(_key(self.seed, "input.seed")))
        object.__setattr__(self, "_table", self._build())

    @property
    def frequencies(self) -> np.ndarray:
        """The multisine's frequencies k/period in the band [Hz]."""
        P = self.period
        k = np.arange(max(1, math.ceil(self.band_low * P - 1e-9)), math.floor(self.band_high * P + 1e-9) + 1)
        return k / P

    @property
    def sample_dt(self) -> float:
        """Step of the table [s]: divides the period."""
        return self.period / math.ceil(self.period / min(0.01, 1.0 / (20.0 * self.band_high)))

    def _build(self):
        P, T = self.period, self.duration
        dt = self.sample_dt
        n = int(round(T / dt)) + 1
        s = np.arange(n) * dt
        f = self.frequencies
        phases = np.random.default_rng(self.seed).uniform(0.0, 2 * math.pi, f.size)
        x = np.cos(2 * math.pi * np.outer(s, f) + phases).sum(axis=1)
        x /= np.max(np.abs(x[s <= P]))
        fade = np.clip(np.minimum(s, T - s) / P, 0.0, 1.0)
        x *= 0.5 * (1.0 - np.cos(math.pi * fade))
        t = self.t0 + s
        if self.t0 > 0:
            t, x = np.concatenate([[0.0], t]), np.concatenate([[0.0], x])
        return Table.checked(t, np.stack([self.delta1 * x, self.delta2 * x], axis=1), "input", "random")

    def value(self, t):
        return self._table.value(t)

    def kernel_spec(self):
        return self._table.kernel_spec()

    def describe(self):
        return {**self._d(), "band_low": self.band_low, "band_high": self.band_high, "duration": self.duration,
                "period": self.period, "seed": self.seed}


@dataclass(frozen=True)
class TriangularPulse(_Maneuver):
    r"""ISO 7401 pulse input: a triangle from 0 at ``t0`` to :math:`(\delta_1, \delta_2)` [rad] at
    t0 + width/2 and back to 0 at t0 + ``width`` [s]."""

    delta1: float = 0.0
    delta2: float = 0.0
    width: float = 0.4
    t0: float = 0.0
    kind = "pulse"
    _checked = ("width",)

    def value(self, t):
        s = (t - self.t0) / self.width
        v = 2 * s if 0.0 < s <= 0.5 else (2 * (1 - s) if 0.5 < s < 1.0 else 0.0)
        return np.array([self.delta1, self.delta2]) * v

    def breakpoints(self, t_end):
        return self._kinks((self.t0, self.t0 + 0.5 * self.width, self.t0 + self.width), t_end)

    def kernel_spec(self):
        return _inp(PROFILE_PULSE, self.delta1, self.delta2, self.t0, T=self.width)

    def describe(self):
        return {**self._d(), "width": self.width}


@dataclass(frozen=True)
class SlowlyIncreasing(Ramp):
    """FMVSS 126 slowly increasing steer (S7.6: 13.5 °/s at the handwheel): the ramp at ``rate``
    [rad/s] from ``t0`` up to (δ1, δ2) [rad], then held (the ramp's kernel)."""

    kind = "slowly-increasing"

    @property
    def amplitude(self) -> float:
        return max(abs(self.delta1), abs(self.delta2))

    def check_run(self, t_end, saturation):
        _Maneuver.check_run(self, t_end, saturation)


def _random_from_section(s, p, b):
    for k in ("band_low", "band_high"):
        if s.get(k) is None:
            raise ConfigError(f"{p}.{k}", None, f'a frequency [Hz] when {p}.kind = "random"',
                              "A random steer needs its band: give input.band_low and input.band_high.")
    return RandomSteer(_finite(s["delta1"], f"{p}.delta1"), _finite(s["delta2"], f"{p}.delta2"),
                       float(s["band_low"]), float(s["band_high"]), float(s["duration"]), float(s["period"]), s["seed"],
                       float(s["t0"]))


def as_profile(obj) -> SteeringProfile:
    """A profile from a profile, a callable, a pair of numbers or a config-like dict."""
    if obj is None:
        return Constant()
    if isinstance(obj, SteeringProfile):
        return obj
    if isinstance(obj, dict):
        return profile_from_config(obj)  # a complete table: the driver fills it from the config defaults
    if callable(obj):
        return CallableProfile(obj)
    arr = np.asarray(obj, dtype=float).ravel()
    if arr.size in (1, 2) and np.all(np.isfinite(arr)):
        return Constant(float(arr[0]), float(arr[1]) if arr.size == 2 else 0.0)
    raise ConfigError("inputs", obj, "a steering profile, a callable f(t), or constant [delta1, delta2] in rad")


def _table_from_section(sec: dict, path: str, base_dir) -> Table:
    f = sec.get("file")
    if f is None:
        raise ConfigError(f"{path}.file", None, 'a CSV file path when input.kind = "csv"')
    p = Path(f)
    if not p.is_absolute() and base_dir is not None and not p.is_file():
        p = Path(base_dir) / p
    return Table.from_csv(p, f"{path}.file")


#: Registry of the open-loop profiles a config can build: ``input.kind`` → how to build it from
#: the complete ``[input]`` table (the config's schema holds the defaults and the checks).
INPUT_KINDS = {
    Constant.kind: lambda s, p, b: Constant(_finite(s["delta1"], f"{p}.delta1"), _finite(s["delta2"], f"{p}.delta2")),
    Step.kind: lambda s, p, b: Step(_finite(s["delta1"], f"{p}.delta1"), _finite(s["delta2"], f"{p}.delta2"),
                                    float(s["t0"])),
    Sine.kind: lambda s, p, b: Sine(_finite(s["delta1"], f"{p}.delta1"), _finite(s["delta2"], f"{p}.delta2"),
                                    float(s["frequency"]), float(s["t0"])),
    Ramp.kind: lambda s, p, b: Ramp(_finite(s["delta1"], f"{p}.delta1"), _finite(s["delta2"], f"{p}.delta2"),
                                    float(s["rate"]), float(s["t0"])),
    Table.kind: _table_from_section,
    RampStep.kind: lambda s, p, b: RampStep(_finite(s["delta1"], f"{p}.delta1"), _finite(s["delta2"], f"{p}.delta2"),
                                            s["rise_time"], float(s["t0"])),
    SinePeriod.kind: lambda s, p, b: SinePeriod(_finite(s["delta1"], f"{p}.delta1"),
                                                _finite(s["delta2"], f"{p}.delta2"), s["frequency"], float(s["t0"])),
    SineWithDwell.kind: lambda s, p, b: SineWithDwell(_finite(s["delta1"], f"{p}.delta1"),
                                                      _finite(s["delta2"], f"{p}.delta2"), s["frequency"], s["dwell"],
                                                      float(s["t0"])),
    SweptSine.kind: lambda s, p, b: SweptSine(_finite(s["delta1"], f"{p}.delta1"), _finite(s["delta2"], f"{p}.delta2"),
                                              s["frequency"], s["frequency_end"], s["duration"], float(s["t0"])),
    RandomSteer.kind: _random_from_section,
    TriangularPulse.kind: lambda s, p, b: TriangularPulse(_finite(s["delta1"], f"{p}.delta1"),
                                                          _finite(s["delta2"], f"{p}.delta2"), s["width"],
                                                          float(s["t0"])),
    SlowlyIncreasing.kind: lambda s, p, b: SlowlyIncreasing(_finite(s["delta1"], f"{p}.delta1"),
                                                            _finite(s["delta2"], f"{p}.delta2"), float(s["rate"]),
                                                            float(s["t0"])),
}

#: Feedback before t = δ_U: ``"zero"`` (Simulink Transport Delay with initial output 0) or
#: ``"hold"`` (computed from the held initial state).
DELAY_INITIAL = ("zero", "hold")


def profile_from_config(sec: dict, path: str = "input", base_dir: str | Path | None = None) -> SteeringProfile:
    """The open-loop profile of a complete, validated ``[input]`` table (:data:`INPUT_KINDS`)."""
    kind = sec["kind"]
    build = INPUT_KINDS.get(kind) if isinstance(kind, str) else None
    if build is None:
        raise ConfigError(f"{path}.kind", kind, "one of " + ", ".join(repr(k) for k in INPUT_KINDS))
    try:
        return build(sec, path, base_dir)
    except KeyError as e:
        raise ConfigError(f"{path}.{e.args[0]}", None, f"a value when {path}.kind = {kind!r}") from None


@dataclass(frozen=True)
class StateFeedback:
    """Delayed state feedback :math:`U = U_{ol}(t) + F(X(t-\\delta_U) - X^*)` (``eq:controlLwX``).

    Parameters
    ----------
    gain : array (2, 2)
        :math:`F` [rad per (rad, rad/s)]; rows δ1, δ2.
    delay : float
        Input delay :math:`\\delta_U \\ge 0` [s].
    x_star : array (2,)
        Target equilibrium :math:`X^*` [rad, rad/s].
    delay_initial : {"zero", "hold"}
        Feedback before :math:`t = \\delta_U`: zero (Simulink Transport Delay with initial output
        0) or computed from the held initial state.
    """

    gain: np.ndarray
    delay: float = 0.0
    x_star: np.ndarray = field(default_factory=lambda: np.zeros(2))
    delay_initial: str = "zero"

    def __post_init__(self):
        object.__setattr__(self, "gain", check_gain(self.gain, "controller.gain"))
        object.__setattr__(self, "delay", check_delay(self.delay, "controller.delay"))
        xs = np.asarray(self.x_star, dtype=float)
        if xs.shape != (2,) or not np.all(np.isfinite(xs)):
            raise ConfigError("controller.x_star", xs.tolist(), "two finite numbers [beta*, r*]")
        object.__setattr__(self, "x_star", xs)
        if self.delay_initial not in DELAY_INITIAL:
            raise ConfigError("controller.delay_initial", self.delay_initial,
                              " or ".join(repr(v) for v in DELAY_INITIAL))

    def describe(self) -> dict:
        return {"gain": self.gain.tolist(), "delay": self.delay, "x_star": self.x_star.tolist(),
                "delay_initial": self.delay_initial}


def control_spec(feedback: StateFeedback | None, saturation: float | None, x0, x_star) -> np.ndarray:
    """The control vector of :func:`control_input` (slots ``CT_*``).

    Parameters
    ----------
    feedback : StateFeedback or None
        The delayed state feedback ``eq:controlLwX`` (None: open loop).
    saturation : float or None
        Steering limit [rad].
    x0 : (2,)
        Initial state, held before δ_U with ``delay_initial = "hold"``.
    x_star : (2,)
        Target X* of the feedback and of the norm (also in open loop).
    """
    c = np.zeros(NCTRL)
    if feedback is not None:
        F = feedback.gain
        c[CT_ON] = 1.0
        c[CT_F11] = F[0, 0]
        c[CT_F12] = F[0, 1]
        c[CT_F21] = F[1, 0]
        c[CT_F22] = F[1, 1]
        c[CT_DELAY] = feedback.delay
        c[CT_HOLD] = 1.0 if feedback.delay_initial == "hold" else 0.0
    xs = np.asarray(x_star, dtype=float)
    c[CT_BETA_STAR] = xs[0]
    c[CT_R_STAR] = xs[1]
    c[CT_SAT] = 0.0 if saturation is None else float(saturation)
    x0 = np.asarray(x0, dtype=float)
    c[CT_BETA0] = x0[0]
    c[CT_R0] = x0[1]
    return c


# ------------------------------------------------------------------------------------------
# compiled evaluation
# ------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy", inline="never")
def _py_input(idx, t, out):
    with objmode(r="float64[:]"):
        r = _call_input(idx, t)
    out[0] = r[0]
    out[1] = r[1]


@njit(cache=True, error_model="numpy")
def _sine_dwell(s, f, dwell):
    """FMVSS 126 sine with dwell of unit amplitude at time s after the beginning of steer.

    sin(2πfs) up to the second peak (s = 3/(4f)), held at −1 for ``dwell`` seconds, then the last
    quarter period sin(2πf(s − dwell)) back to zero at s = 1/f + dwell; zero before and after.
    """
    T = 1.0 / f
    if s <= 0.0 or s >= T + dwell:
        return 0.0
    if s <= 0.75 * T:
        return math.sin(2.0 * math.pi * f * s)
    if s <= 0.75 * T + dwell:
        return -1.0
    return math.sin(2.0 * math.pi * f * (s - dwell))


@njit(cache=True, error_model="numpy")
def open_loop(inp, tt, tu, t, side, out, tol=0.0):
    """U_ol(t) from the input vector (INP_*); side 0 = right limit, 1 = left limit (matters at jumps only).

    ``tol`` [s] absorbs the rounding of lattice times n·Δt against the step time t0.
    """
    code = inp[INP_KIND]
    d1 = inp[INP_DELTA1]
    d2 = inp[INP_DELTA2]
    t0 = inp[INP_T0]
    if code == PROFILE_CONSTANT:
        out[0] = d1
        out[1] = d2
    elif code == PROFILE_STEP:
        on = (t > t0 + tol) if side == 1 else (t >= t0 - tol)
        out[0] = d1 if on else 0.0
        out[1] = d2 if on else 0.0
    elif code == PROFILE_SINE:
        s = t - t0
        v = math.sin(2.0 * math.pi * inp[INP_FREQUENCY] * s) if s > 0.0 else 0.0
        out[0] = d1 * v
        out[1] = d2 * v
    elif code == PROFILE_RAMP:
        s = (t - t0) / inp[INP_DURATION]
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        out[0] = d1 * s
        out[1] = d2 * s
    elif code == PROFILE_TABLE:
        n = tt.shape[0]
        if t <= tt[0]:
            out[0] = tu[0, 0]
            out[1] = tu[0, 1]
        elif t >= tt[n - 1]:
            out[0] = tu[n - 1, 0]
            out[1] = tu[n - 1, 1]
        else:
            lo = 0
            hi = n - 1
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if tt[mid] <= t:
                    lo = mid
                else:
                    hi = mid
            w = (t - tt[lo]) / (tt[hi] - tt[lo])
            out[0] = tu[lo, 0] + w * (tu[hi, 0] - tu[lo, 0])
            out[1] = tu[lo, 1] + w * (tu[hi, 1] - tu[lo, 1])
    elif code == PROFILE_SINE_PERIOD:
        s = t - t0
        f = inp[INP_FREQUENCY]
        v = math.sin(2.0 * math.pi * f * s) if 0.0 < s < 1.0 / f else 0.0
        out[0] = d1 * v
        out[1] = d2 * v
    elif code == PROFILE_SINE_DWELL:
        v = _sine_dwell(t - t0, inp[INP_FREQUENCY], inp[INP_DWELL])
        out[0] = d1 * v
        out[1] = d2 * v
    elif code == PROFILE_SWEPT_SINE:
        s = t - t0
        T = inp[INP_DURATION]
        f0 = inp[INP_FREQUENCY]
        v = math.sin(2.0 * math.pi * s * (f0 + 0.5 * (inp[INP_FREQUENCY2] - f0) * s / T)) if 0.0 < s < T else 0.0
        out[0] = d1 * v
        out[1] = d2 * v
    elif code == PROFILE_PULSE:
        s = (t - t0) / inp[INP_DURATION]
        v = 2.0 * s if 0.0 < s <= 0.5 else (2.0 * (1.0 - s) if 0.5 < s < 1.0 else 0.0)
        out[0] = d1 * v
        out[1] = d2 * v
    else:
        _py_input(int(inp[INP_PYID]), t, out)


@njit(cache=True, error_model="numpy")
def hist_push(ht, hX, hdl, hdr, hinfo, t, X, dl, dr):
    """Append (t, X, Ẋ(t−), Ẋ(t+)) to the ring-buffer history (overwrites the oldest).

    ``ht, hX, hdl, hdr, hinfo`` are the fields of a :class:`~singletrack.schemes.base.History`
    (passed one by one: the compiled callers are faster with flat array arguments).
    """
    start, count, cap = hinfo[HIST_START], hinfo[HIST_COUNT], hinfo[HIST_CAP]
    if count > 0:
        last = (start + count - 1) % cap
        if t <= ht[last]:  # same point again: refresh it
            hX[last, 0] = X[0]
            hX[last, 1] = X[1]
            hdr[last, 0] = dr[0]
            hdr[last, 1] = dr[1]
            return
    idx = (start + count) % cap
    if count == cap:
        hinfo[HIST_START] = (start + 1) % cap
    else:
        hinfo[HIST_COUNT] = count + 1
    ht[idx] = t
    hX[idx, 0] = X[0]
    hX[idx, 1] = X[1]
    hdl[idx, 0] = dl[0]
    hdl[idx, 1] = dl[1]
    hdr[idx, 0] = dr[0]
    hdr[idx, 1] = dr[1]


@njit(cache=True, error_model="numpy")
def delayed_state(ht, hX, hdl, hdr, hinfo, td):
    """X(td) by cubic Hermite interpolation of the history (4th order, dense output)."""
    start, count, cap = hinfo[HIST_START], hinfo[HIST_COUNT], hinfo[HIST_CAP]
    i0 = start
    il = (start + count - 1) % cap
    if count == 1 or td <= ht[i0]:
        return hX[i0, 0], hX[i0, 1]
    if td >= ht[il]:
        return hX[il, 0], hX[il, 1]
    # logical index lo with t(lo) <= td < t(lo+1); start the walk at the last answer
    lo = hinfo[HIST_LAST] - start
    if lo < 0:
        lo += cap
    if lo > count - 2:
        lo = count - 2
    while lo > 0 and ht[(start + lo) % cap] > td:
        lo -= 1
    while lo < count - 2 and ht[(start + lo + 1) % cap] <= td:
        lo += 1
    a = (start + lo) % cap
    b = (start + lo + 1) % cap
    hinfo[HIST_LAST] = a
    h = ht[b] - ht[a]
    s = (td - ht[a]) / h
    h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s)
    h10 = s * (1.0 - s) * (1.0 - s)
    h01 = s * s * (3.0 - 2.0 * s)
    h11 = s * s * (s - 1.0)
    x0 = h00 * hX[a, 0] + h10 * h * hdr[a, 0] + h01 * hX[b, 0] + h11 * h * hdl[b, 0]
    x1 = h00 * hX[a, 1] + h10 * h * hdr[a, 1] + h01 * hX[b, 1] + h11 * h * hdl[b, 1]
    return x0, x1


@njit(cache=True, error_model="numpy")
def control_input(inp, tt, tu, ctrl, ht, hX, hdl, hdr, hinfo, t, side, tol, Xcur, out):
    """U(t) = sat(U_ol(t) + F (X(t − δ_U) − X*)) (``eq:controlLwX``); side 0/1 = right/left limit at t.

    The arrays are passed one by one, not as the named tuples that hold them (the compiled
    callers are about 10 % faster with flat array arguments, ``docs/schemes.md``).

    Parameters
    ----------
    inp, tt, tu : ndarray
        The open loop: :attr:`KernelInputs.inp` (INP_*), ``table_t``, ``table_u``.
    ctrl : ndarray
        The control vector (CT_*).
    ht, hX, hdl, hdr, hinfo : ndarray
        The delayed state: the fields of a :class:`~singletrack.schemes.base.History`.
    t : float
        Time [s].
    side : int
        0 right limit, 1 left limit.
    tol : float
        Time tolerance [s] of the lattice (rounding of n·Δt against t0 and δ_U).
    Xcur : (2,)
        Current state (used without delay).
    out : (2,)
        U(t) [rad].
    """
    open_loop(inp, tt, tu, t, side, out, tol)
    if ctrl[CT_ON] != 0.0:
        d = ctrl[CT_DELAY]
        x0 = 0.0
        x1 = 0.0
        use = True
        if ctrl[CT_OBS] == OBS_COMMAND:  # a dynamic controller: the driver sets its delayed command δU
            if ctrl[CT_XHAT_USE] != 0.0:
                out[0] += ctrl[CT_CMD_DELTA1]
                out[1] += ctrl[CT_CMD_DELTA2]
            use = False
        elif ctrl[CT_OBS] != 0.0:  # output feedback: the driver sets x̂(t − δ_U) per sensor sample
            x0 = ctrl[CT_XHAT_BETA]
            x1 = ctrl[CT_XHAT_R]
            use = ctrl[CT_XHAT_USE] != 0.0
        elif d == 0.0:
            x0 = Xcur[0]
            x1 = Xcur[1]
        else:
            td = t - d
            on = (td > tol) if side == 1 else (td > -tol)
            if on:
                x0, x1 = delayed_state(ht, hX, hdl, hdr, hinfo, td)
            elif ctrl[CT_HOLD] != 0.0:
                x0 = ctrl[CT_BETA0]
                x1 = ctrl[CT_R0]
            else:
                use = False
        if use:
            e0 = x0 - ctrl[CT_BETA_STAR]
            e1 = x1 - ctrl[CT_R_STAR]
            out[0] += ctrl[CT_F11] * e0 + ctrl[CT_F12] * e1
            out[1] += ctrl[CT_F21] * e0 + ctrl[CT_F22] * e1
    s = ctrl[CT_SAT]
    if s > 0.0:
        for j in range(2):
            if out[j] > s:
                out[j] = s
            elif out[j] < -s:
                out[j] = -s


def _pairs(v, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.ndim == 0 or v.shape[-1] != 2:
        raise ValueError(f"{name}: shape {v.shape} given; allowed: (2,) or (..., 2)")
    return v


def feedback_law(u_star, gain, X, x_star=(0.0, 0.0), saturation=None) -> np.ndarray:
    r"""The saturated state-feedback law :math:`U = \operatorname{sat}(U^* + F(X - X^*))` (``eq:controlLwX``).

    The one Python form of the law, the twin of the compiled :func:`control_input`: the same
    operations in the same order (:math:`e = X - X^*`,
    :math:`U_j = U^*_j + (F_{j1}e_1 + F_{j2}e_2)`, then :math:`|U_j| \le` ``saturation``), so the
    two give the same bits. It broadcasts over leading dimensions: one state, or a batch whose
    rows are exactly the single results. The delay is the caller's: ``X`` is the state the
    feedback reads (:math:`X(t - \delta_U)` in a delayed loop).

    Parameters
    ----------
    u_star : array (..., 2)
        The operating input :math:`U^*`, or the open-loop steering :math:`U_{ol}(t)` [rad].
    gain : array (2, 2) or None
        The gain F [rad per (rad, rad/s)], rows δ1, δ2; None: no feedback, U = sat(U*).
    X : array (..., 2)
        States (β [rad], r [rad/s]) the feedback reads.
    x_star : array (..., 2)
        The target :math:`X^*` [rad, rad/s].
    saturation : float or None
        Steering limit :math:`|\delta_j| \le` saturation [rad]; None or 0: no limit (as
        :func:`control_spec` packs it).

    Returns
    -------
    ndarray (..., 2)
        U [rad], of the broadcast shape of ``u_star``, ``X`` and ``x_star``.

    Raises
    ------
    ValueError
        Naming the argument: an array whose last dimension is not 2, a gain that is not 2 × 2,
        a saturation that is negative or NaN.
    """
    u = _pairs(u_star, "u_star")
    X = _pairs(X, "X")
    xs = _pairs(x_star, "x_star")
    shape = np.broadcast_shapes(u.shape, X.shape, xs.shape)
    if gain is None:
        U = np.array(np.broadcast_to(u, shape), dtype=float)
    else:
        F = np.asarray(gain, dtype=float)
        if F.shape != (2, 2):
            raise ValueError(f"gain: shape {F.shape} given; allowed: (2, 2)")
        e0 = X[..., 0] - xs[..., 0]
        e1 = X[..., 1] - xs[..., 1]
        U = np.empty(shape)
        U[..., 0] = u[..., 0] + (F[0, 0] * e0 + F[0, 1] * e1)
        U[..., 1] = u[..., 1] + (F[1, 0] * e0 + F[1, 1] * e1)
    if saturation is not None:
        s = float(saturation)
        if not s >= 0.0:
            raise ValueError(f"saturation: {saturation!r} given; allowed: None, 0 (no limit) or a limit > 0 [rad]")
        if s > 0.0:
            np.clip(U, -s, s, out=U)
    return U
