"""Test data for identification: logs (CSV) and frequency responses, read and checked.

**A log** is one experiment at constant speed: a CSV file whose header names the columns

* ``t`` [s], strictly increasing;
* the steering: ``delta1`` [rad] at the road wheel (and ``delta2`` for an all-wheel-steered
  car), or ``steering_wheel`` [rad] at the handwheel, divided by ``vehicle.steering_ratio``;
* the measured channels, any of ``r`` [rad/s], ``ay`` [m/s²] and ``beta`` [rad];
* optionally ``vx`` [m/s], constant, which replaces ``vehicle.vx`` for this experiment.

Other columns are ignored, so the ``timeseries.csv`` that ``singletrack simulate`` writes
(``t, beta, r, delta1, delta2, Fy1, …``) is read as it is. The experiment starts from rest, or
from the equilibrium at δ(0) when δ(0) ≠ 0.

**Frequency data** is a response per rad of road-wheel steering: a netCDF file of a
`FrequencyResponse` (``frequency.nc`` of
``singletrack maneuver frequency``, or the file of ``singletrack frequency``), or a CSV with
``f`` [Hz] and, per channel, ``<channel>_gain`` [unit per rad] and ``<channel>_phase`` [deg]
(optional ``vx``).

Every check names the file, the row (the header is row 1, as in a spreadsheet) and the column:
`ConfigError` with the path ``FILE, row N, column C``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..control.laws import Table
from ..errors import ConfigError
from ..response.frequency import FrequencyResponse

__all__ = ["CHANNELS", "CHANNEL_UNITS", "Log", "FrequencyData", "LoggedSteering", "read_log", "read_frequency",
           "read_data", "DEGREES_LIMIT", "SPEED_TOLERANCE"]

#: the measured channels a log or a frequency response may hold, and their units
CHANNELS = ("r", "ay", "beta")
CHANNEL_UNITS = {"r": "rad/s", "ay": "m/s^2", "beta": "rad"}
#: a steering column beyond this [rad] (28.6°) is taken for degrees: road-wheel angles of a test
#: in the model's range stay well below it
DEGREES_LIMIT = 0.5
#: the largest relative deviation from its median of a ``vx`` column that counts as a constant speed
SPEED_TOLERANCE = 0.01


class LoggedSteering(Table):
    """A logged steering signal: the table input, interpolated linearly, without break tracking.

    The knots of a sampled signal are not physical kinks of the steering; tracking each one as a
    break (`breakpoints`, which a driver input of a few knots needs) would make every
    step of a run irregular. The interpolated values are the same.
    """

    kind = "log"

    def breakpoints(self, t_end):
        return []


def _where(path, row=None, column=None) -> str:
    out = str(path)
    if row is not None:
        out += f", row {row}"
    if column is not None:
        out += f", column `{column}`"
    return out


@dataclass(frozen=True, eq=False)
class Log:
    """One logged experiment (module docstring), times shifted to start at 0.

    Attributes
    ----------
    source : str
        The file.
    t : ndarray (n,)
        [s], t[0] = 0.
    delta : ndarray (n, 2)
        Road-wheel steering δ1, δ2 [rad].
    channels : dict
        ``{name: ndarray (n,)}`` of the measured channels used.
    vx : float or None
        The log's constant speed [m/s] (None: the config's).
    """

    source: str
    t: np.ndarray
    delta: np.ndarray
    channels: dict
    vx: float | None = None
    kind = "log"

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @property
    def sample_dt(self) -> float:
        """The median sampling interval [s]."""
        return float(np.median(np.diff(self.t)))

    def steering(self) -> LoggedSteering:
        return LoggedSteering(t=self.t, delta=self.delta, source=self.source)

    def check_duration(self, slowest: float) -> None:
        """Refuse a log shorter than the model's slowest time constant ``slowest`` [s]."""
        if self.duration < slowest:
            raise ConfigError(_where(self.source, self.t.size + 1, "t"), self.duration,
                              f"a log at least as long as the model's slowest time constant, {slowest:.3g} s",
                              "Such a log cannot show the response settle; record a longer one.")

    def describe(self) -> dict:
        return {"source": self.source, "kind": "log", "duration": self.duration, "samples": int(self.t.size),
                "channels": list(self.channels), "vx": self.vx}


@dataclass(frozen=True, eq=False)
class FrequencyData:
    """A measured frequency response per rad of road-wheel steering δ1.

    Attributes
    ----------
    source : str
    f : ndarray (n,)
        [Hz], > 0.
    channels : dict
        ``{name: complex ndarray (n,)}``.
    vx : float or None
    gain, delay : the loop it was measured in (None, 0: open loop)
    """

    source: str
    f: np.ndarray
    channels: dict
    vx: float | None = None
    gain: np.ndarray | None = None
    delay: float = 0.0
    kind = "frequency"

    def describe(self) -> dict:
        return {"source": self.source, "kind": "frequency", "lines": int(self.f.size), "channels": list(self.channels),
                "vx": self.vx, "f_range": [float(self.f.min()), float(self.f.max())],
                "loop": "open" if self.gain is None else "closed"}


def _number(text, path, row, col):
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise ConfigError(_where(path, row, col), text, "a number") from None
    if not math.isfinite(v):
        raise ConfigError(_where(path, row, col), text, "a finite number (no NaN or inf)",
                          "Remove the row or fill the gap in the log.")
    return v


def _read_table(path, *, needed=(), label="a CSV file") -> tuple[list[str], dict, list[int]]:
    """Header and numeric columns of a CSV file; every cell checked. Returns (header, columns, rows)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(str(path), str(path), f"an existing {label}")
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(str(path), str(path), f"a readable {label}", f"{type(e).__name__}: {e}.") from None
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ConfigError(str(path), "an empty file", f"{label} with a header row")
    hrow, hline = lines[0]
    header = [h.strip() for h in next(csv.reader([hline]))]
    for col in needed:
        if col not in header:
            raise ConfigError(_where(path, hrow, col), "missing", f"a column `{col}` in the header",
                              f"The header names {', '.join(header)}.")
    cols: dict[str, list] = {h: [] for h in header}
    rows = []
    for row, ln in lines[1:]:
        cells = next(csv.reader([ln]))
        if len(cells) != len(header):
            raise ConfigError(_where(path, row), len(cells), f"{len(header)} cells, one per header column")
        for h, c in zip(header, cells):
            cols[h].append(c.strip())
        rows.append(row)
    if len(rows) < 2:
        raise ConfigError(str(path), f"{len(rows)} data rows", "at least two data rows below the header")
    return header, cols, rows


def _column(cols, rows, name, path) -> np.ndarray:
    return np.array([_number(v, path, r, name) for v, r in zip(cols[name], rows)])


def _increasing(t, rows, path, name="t"):
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ConfigError(_where(path, rows[i], name), t[i],
                          f"times that increase strictly (the row above has {name} = {t[i - 1]:g})")


def _constant_speed(vx, rows, path) -> float:
    med = float(np.median(vx))
    if not med > 0:
        raise ConfigError(_where(path, rows[0], "vx"), vx[0], "a speed v_x > 0 [m/s]")
    bad = np.flatnonzero(np.abs(vx - med) > SPEED_TOLERANCE * med)
    if bad.size:
        i = int(bad[0])
        raise ConfigError(_where(path, rows[i], "vx"), float(vx[i]),
                          f"a constant speed: within {SPEED_TOLERANCE:.0%} of the log's median {med:g} m/s",
                          "Each log is one experiment at constant speed; cut the log where the speed changes.")
    return float(np.mean(vx))


def _steering(cols, rows, path, steering_ratio) -> np.ndarray:
    if "delta1" in cols:
        name, d1 = "delta1", _column(cols, rows, "delta1", path)
    elif "steering_wheel" in cols:
        name, d1 = "steering_wheel", _column(cols, rows, "steering_wheel", path)
    else:
        raise ConfigError(_where(path, 1, "delta1"), "missing",
                          "a steering column: `delta1` [rad] at the road wheel or `steering_wheel` [rad]",
                          f"The header names {', '.join(cols)}.")
    d2 = _column(cols, rows, "delta2", path) if "delta2" in cols else np.zeros_like(d1)
    for col, d, lim in ((name, d1, DEGREES_LIMIT * (steering_ratio if name == "steering_wheel" else 1.0)),
                        ("delta2", d2, DEGREES_LIMIT)):
        big = np.flatnonzero(np.abs(d) > lim)
        if big.size:
            i = int(big[0])
            raise ConfigError(_where(path, rows[i], col), float(d[i]),
                              f"an angle in radians, |{col}| ≤ {lim:g} rad",
                              f"This looks like degrees ({d[i]:g}° = {math.radians(d[i]):.4g} rad); "
                              "convert the column to radians.")
    if name == "steering_wheel":
        d1 = d1 / steering_ratio
    return np.stack([d1, d2], axis=1)


def read_log(path, *, steering_ratio: float = 16.0, channels=None) -> Log:
    """Read and check one log (module docstring).

    Parameters
    ----------
    path : path
        The CSV file.
    steering_ratio : float
        ``vehicle.steering_ratio``, for a ``steering_wheel`` column.
    channels : sequence of str, optional
        The channels to use (each must be a column); default: every one of ``r``, ``ay``,
        ``beta`` in the file.

    Raises
    ------
    ConfigError
        Naming the file, the row and the column: a missing column, a cell that is not a finite
        number, ``t`` not increasing, a steering column in degrees, a ``vx`` column that is not
        constant.
    """
    header, cols, rows = _read_table(path, needed=("t",), label="CSV log with a header row")
    want = tuple(channels) if channels else tuple(c for c in CHANNELS if c in cols)
    if not want:
        raise ConfigError(_where(path, 1, "r"), "missing", "at least one measured channel among `r`, `ay`, `beta`",
                          f"The header names {', '.join(header)}.")
    for c in want:
        if c not in cols:
            raise ConfigError(_where(path, 1, c), "missing", f"a column `{c}` (asked for by the channels)",
                              f"The header names {', '.join(header)}.")
    t = _column(cols, rows, "t", path)
    _increasing(t, rows, path)
    delta = _steering(cols, rows, path, steering_ratio)
    ch = {c: _column(cols, rows, c, path) for c in want}
    vx = _constant_speed(_column(cols, rows, "vx", path), rows, path) if "vx" in cols else None
    return Log(source=str(path), t=t - t[0], delta=delta, channels=ch, vx=vx)


def read_frequency(path, *, channels=None) -> FrequencyData:
    """Read a frequency response: a FrequencyResponse netCDF file or a CSV (module docstring).

    Raises
    ------
    ConfigError
        Naming the file (and for a CSV the row and the column).
    """
    p = Path(path)
    if p.suffix.lower() == ".nc":
        try:
            fr = FrequencyResponse.load(p)
        except ConfigError:
            raise
        except Exception as e:  # noqa: BLE001 - a damaged file, said in one line
            raise ConfigError(str(path), str(path), "a frequency response file (singletrack frequency, "
                              "maneuver frequency)", f"{type(e).__name__}: {e}.") from None
        want = tuple(channels) if channels else tuple(c for c in CHANNELS if c in fr.outputs)
        for c in want:
            if c not in fr.outputs:
                raise ConfigError(_where(path, None, c), "missing", f"the output `{c}` in the response",
                                  f"It holds {', '.join(fr.outputs)}.")
        f = np.asarray(fr.frequency, dtype=float)
        ok = f > 0
        return FrequencyData(source=str(path), f=f[ok], channels={c: np.asarray(fr.full[c][0])[ok] for c in want},
                             vx=float(fr.vx) if fr.vx else None, gain=fr.gain, delay=float(fr.delay or 0.0))
    header, cols, rows = _read_table(path, needed=("f",), label="CSV of a frequency response with a header row")
    f = _column(cols, rows, "f", path)
    _increasing(f, rows, path, "f")
    if f[0] <= 0:
        raise ConfigError(_where(path, rows[0], "f"), f[0], "frequencies f > 0 [Hz]")
    present = tuple(c for c in CHANNELS if f"{c}_gain" in cols)
    want = tuple(channels) if channels else present
    if not want:
        raise ConfigError(_where(path, 1, "r_gain"), "missing",
                          "columns `<channel>_gain` and `<channel>_phase` for a channel among r, ay, beta",
                          f"The header names {', '.join(header)}.")
    ch = {}
    for c in want:
        for part in ("gain", "phase"):
            if f"{c}_{part}" not in cols:
                raise ConfigError(_where(path, 1, f"{c}_{part}"), "missing", f"a column `{c}_{part}`",
                                  f"The header names {', '.join(header)}.")
        g = _column(cols, rows, f"{c}_gain", path)
        ph = _column(cols, rows, f"{c}_phase", path)
        ch[c] = g * np.exp(1j * np.radians(ph))
    vx = _constant_speed(_column(cols, rows, "vx", path), rows, path) if "vx" in cols else None
    return FrequencyData(source=str(path), f=f, channels=ch, vx=vx)


def read_data(path, *, steering_ratio: float = 16.0, channels=None):
    """A log or frequency data, by content: a ``.nc`` file or a CSV with an ``f`` column is a
    frequency response, any other CSV a log."""
    p = Path(path)
    if p.suffix.lower() == ".nc":
        return read_frequency(p, channels=channels)
    if p.is_file():
        head = next((ln for ln in p.read_text(errors="replace").splitlines()
                     if ln.strip() and not ln.lstrip().startswith("#")), "")
        names = [h.strip() for h in next(csv.reader([head]))] if head else []
        if "f" in names and "t" not in names:
            return read_frequency(p, channels=channels)
    return read_log(p, steering_ratio=steering_ratio, channels=channels)

