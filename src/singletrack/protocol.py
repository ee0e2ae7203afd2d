"""The result protocol: one base for every result, one JSON encoder, one rule for ``save``.

Every computation returns a result object (never None, never a tuple that a flag changes), as
scipy's ``OptimizeResult`` and diffrax's ``Solution`` do:

* :class:`Result` holds ``status`` (≥ 0 success, < 0 failure), ``message`` (what happened, and
  on failure what to do) and the derived ``success``, and gives :meth:`Result.to_dict` (plain,
  JSON-safe Python through :func:`to_jsonable`, the package's one JSON encoder);
* :class:`GriddedResult` adds :meth:`~GriddedResult.to_xarray` and the round trip
  :meth:`~GriddedResult.save` / :meth:`~GriddedResult.load`.

**What ``save`` writes.** ``result.save(path)`` writes exactly one netCDF file, at ``path``
(``.nc`` is appended when the path has no suffix), atomically, and returns its path;
``Type.load(path)`` reads it back. Every file carries the same attributes: :data:`ATTR_KIND`
(the result type), :data:`ATTR_VERSION` (the package version), :data:`ATTR_STATUS`,
:data:`ATTR_MESSAGE` and, where the result knows its inputs, :data:`ATTR_CONFIG` (the resolved
config as TOML). Folders of files for people (CSV, ``.mat``, figures) are written by the CLI or
by a result's ``export(folder)``, never by ``save``.
"""

from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import ClassVar

import numpy as np

from .version import __version__

__all__ = ["Result", "GriddedResult", "to_jsonable", "save_dataset", "open_dataset", "nc_path",
           "ATTR_KIND", "ATTR_VERSION", "ATTR_CONFIG", "ATTR_STATUS", "ATTR_MESSAGE"]

#: netCDF attribute names, the same in every file the package writes
ATTR_KIND = "singletrack_result"
ATTR_VERSION = "singletrack_version"
ATTR_CONFIG = "config_toml"
ATTR_STATUS = "status"
ATTR_MESSAGE = "message"


def to_jsonable(obj, nonfinite: str = "null"):
    """Convert numpy / complex / non-finite values to JSON-safe Python (the package's one encoder).

    ``nonfinite="null"`` maps inf and NaN to None (CLI output, strict JSON); ``"string"`` keeps
    them as "inf", "-inf", "nan" (caches that must round-trip the value). Complex numbers become
    ``[real, imag]``; a :class:`Result` becomes its :meth:`~Result.to_dict`.
    """
    if isinstance(obj, Result):
        return obj.to_dict(nonfinite)
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v, nonfinite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v, nonfinite) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), nonfinite)
    if isinstance(obj, (complex, np.complexfloating)):
        return [to_jsonable(float(obj.real), nonfinite), to_jsonable(float(obj.imag), nonfinite)]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        if math.isfinite(f):
            return f
        if nonfinite == "null":
            return None
        return "inf" if f > 0 else "-inf" if f < 0 else "nan"
    if isinstance(obj, Path):
        return str(obj)
    return obj


@dataclass(frozen=True)
class Result:
    """Base of every result: ``status``, ``message``, ``success`` and :meth:`to_dict`.

    ``status`` ≥ 0 is a success (0: plain success; > 0: a success with a remark, said in
    ``message``); < 0 a failure, with everything computed up to it kept. The fields are
    keyword-only, so a result dataclass deriving from this one keeps its own fields first.
    """

    status: int = field(default=0, kw_only=True)
    message: str = field(default="ok", kw_only=True)

    @property
    def success(self) -> bool:
        """True when ``status`` ≥ 0."""
        return self.status >= 0

    #: fields left out of :meth:`to_dict` (large arrays that belong in :meth:`GriddedResult.to_xarray`)
    _dict_exclude: ClassVar[tuple] = ()

    def to_dict(self, nonfinite: str = "null") -> dict:
        """The result as plain JSON-safe Python: its fields, and ``success``."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in self._dict_exclude}
        out["success"] = self.success
        return to_jsonable(out, nonfinite)

    def to_json(self, **kwargs) -> str:
        """:meth:`to_dict` as strict JSON text (non-finite numbers as null)."""
        return json.dumps(self.to_dict(), allow_nan=False, **kwargs)


class GriddedResult(Result):
    """A result on a grid: :meth:`to_xarray`, and :meth:`save` / :meth:`load` as one netCDF file.

    Subclasses implement :meth:`to_xarray` and :meth:`from_xarray`; the protocol attributes are
    added by :meth:`save` and read back by :meth:`load`.
    """

    def to_xarray(self):
        raise NotImplementedError(f"{type(self).__name__}.to_xarray")

    @classmethod
    def from_xarray(cls, ds):
        raise NotImplementedError(f"{cls.__name__}.from_xarray")

    def save(self, path) -> Path:
        """Write the result as one netCDF file at ``path`` (``.nc`` appended when it has no suffix)."""
        ds = self.to_xarray()
        ds.attrs.setdefault(ATTR_KIND, type(self).__name__)
        ds.attrs.setdefault(ATTR_VERSION, __version__)
        ds.attrs.setdefault(ATTR_STATUS, int(self.status))
        ds.attrs.setdefault(ATTR_MESSAGE, str(self.message))
        return save_dataset(ds, nc_path(path))

    @classmethod
    def load(cls, path):
        """Read a file written by :meth:`save` back into a result of this type."""
        return cls.from_xarray(open_dataset(nc_path(path)))


def nc_path(path) -> Path:
    """``path`` with ``.nc`` appended when it has no suffix (the one rule of :meth:`GriddedResult.save`)."""
    p = Path(path)
    return p if p.suffix else p.with_name(p.name + ".nc")


def save_dataset(ds, path) -> Path:
    """Write an :class:`xarray.Dataset` to netCDF atomically (a temporary file, then a rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    if "dask" in sys.modules:  # a live distributed Client would make xarray take a cluster-wide lock
        import dask

        with dask.config.set(scheduler="synchronous"):
            ds.to_netcdf(tmp)
    else:
        ds.to_netcdf(tmp)
    os.replace(tmp, path)
    return path


def open_dataset(path):
    """Read a netCDF file written by the package into memory (the file is closed on return)."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no result file at {str(path)!r}")
    with xr.open_dataset(path) as ds:
        return ds.load()
