"""Value checks shared by every layer: numbers, gains, delays, poles.

A leaf module: it imports only :mod:`singletrack.errors`, so the parameter objects, the
config loader, the tire registries, the control laws, the spectrum and the CLI can all use
it without an import cycle. Every check raises :class:`~singletrack.errors.ConfigError`
naming the key path (or argument), the value given and what is allowed.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ConfigError

__all__ = ["check_number", "range_text", "check_gain", "check_delay", "check_poles", "is_number"]

#: Text of the gain's shape and units, used by every message about a gain.
GAIN_TEXT = "a 2×2 gain [[F11, F12], [F21, F22]] (rad/rad, rad·s/rad)"


def is_number(v) -> bool:
    """True for a real int/float (numpy scalars included), False for bool, str, lists and None."""
    return not isinstance(v, (bool, np.bool_)) and isinstance(v, (int, float, np.integer, np.floating))


def range_text(lo=None, hi=None, lo_open=False, hi_open=False, unit: str = "", integer: bool = False) -> str:
    """Words for an interval: ``"a finite number > 0 [m]"``, ``"an integer in [4, 128]"``."""
    what = "an integer" if integer else "a finite number"
    if lo is not None and hi is not None:
        r = f"{what} in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    elif lo is not None:
        r = f"{what} {'>' if lo_open else '≥'} {lo:g}"
    elif hi is not None:
        r = f"{what} {'<' if hi_open else '≤'} {hi:g}"
    else:
        r = what
    return r + (f" [{unit}]" if unit else "")


def check_number(v, path: str, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
                 hi_open: bool = False, unit: str = "", integer: bool = False) -> float:
    """A finite real number in the given range, else :class:`ConfigError` naming ``path``.

    Returns ``int`` when ``integer`` is set, else ``float``.
    """
    rng = range_text(lo, hi, lo_open, hi_open, unit, integer)
    if not is_number(v):
        raise ConfigError(path, v, rng)
    if not math.isfinite(v):
        raise ConfigError(path, v, rng, "NaN and infinity are not allowed.")
    if integer and int(v) != v:
        raise ConfigError(path, v, rng)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ConfigError(path, v, rng)
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ConfigError(path, v, rng)
    return int(v) if integer else float(v)


def check_gain(gain, path: str = "gain", chi: int | None = None) -> np.ndarray | None:
    """A finite 2×2 state-feedback gain F (rows δ1, δ2), or None.

    Four numbers are read row-major. With ``chi = 0`` (front steering only, ``vehicle.chi``)
    the second row must be zero: δ2 does not act on the vehicle.

    Raises
    ------
    ConfigError
        Naming ``path`` for a wrong shape, a non-number, NaN/inf, or a non-zero second row
        when ``chi == 0``.
    """
    if gain is None:
        return None
    shown = np.asarray(gain, dtype=object).tolist() if isinstance(gain, (list, tuple, np.ndarray)) else gain
    try:
        elements = np.asarray(gain, dtype=object).ravel()
        if not all(is_number(x) for x in elements):
            raise TypeError
        F = np.asarray(gain, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(path, shown, GAIN_TEXT + " of numbers") from None
    if F.size == 4 and F.ndim == 1:
        F = F.reshape(2, 2)
    if F.shape != (2, 2):
        raise ConfigError(path, shown, GAIN_TEXT + " (or four numbers F11 F12 F21 F22, row-major)")
    if not np.all(np.isfinite(F)):
        raise ConfigError(path, F.tolist(), "finite numbers", "NaN and infinity are not allowed.")
    if chi == 0 and np.any(F[1] != 0):
        raise ConfigError(path, F.tolist(), "a zero second row [F21, F22] = [0, 0] when vehicle.chi = 0",
                          "Without rear steering δ2 does not act; set vehicle.chi = 1 or zero the second row.")
    return F


def check_delay(delay, path: str = "delay") -> float:
    """An input delay δ_U ≥ 0 [s]; else :class:`ConfigError` naming ``path``."""
    if not is_number(delay) or not math.isfinite(delay) or delay < 0:
        raise ConfigError(path, delay, "a finite number ≥ 0 [s]", "The input delay δ_U cannot be negative.")
    return float(delay)


def check_poles(poles, path: str = "poles") -> list[float]:
    """Two stable reduced closed-loop poles (real, < 0) [1/s]."""
    if not (isinstance(poles, (list, tuple, np.ndarray)) and len(poles) == 2):
        raise ConfigError(path, poles, "a list of two closed-loop poles [p1, p2] in 1/s")
    return [check_number(p, f"{path}[{i}]", hi=0.0, hi_open=True, unit="1/s") for i, p in enumerate(poles)]
