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
``Type.load(path)`` reads it back into a ``Type``. Every file carries the same attributes:
:data:`ATTR_KIND` (the result type), :data:`ATTR_VERSION` (the package version), :data:`ATTR_STATUS`,
:data:`ATTR_MESSAGE` and, where the result knows its inputs, :data:`ATTR_CONFIG` (the resolved
config as TOML). Files of earlier versions spelled some of them differently
(:data:`LEGACY_ATTRS`); :func:`read_attr` reads either spelling. Folders of files for people
(CSV, ``.mat``, figures) are written by the CLI or by a result's ``export(folder)``, never by
``save``.

**What a file can hold.** netCDF has no complex type: :func:`save_dataset` stores a complex
variable ``v`` as ``v_real`` and ``v_imag`` (attribute ``part``) and :func:`open_dataset` joins
them again. A result made of other results and nested data (a maneuver: its runs, metrics,
the exact response) is stored by :func:`tree_to_dataset` and read by :func:`tree_from_dataset`:
arrays become variables, nested gridded results their own (prefixed) variables, and the rest
JSON, with the layout beside them.
"""

from __future__ import annotations

import json
import math
import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Callable, ClassVar

import numpy as np

from .errors import ConfigError
from .version import __version__

__all__ = ["Result", "GriddedResult", "to_jsonable", "json_attr", "read_json_attr", "read_attr",
           "save_dataset", "open_dataset", "nc_path", "tree_to_dataset", "tree_from_dataset", "TREE_LAYOUT",
           "ATTR_KIND", "ATTR_VERSION", "ATTR_CONFIG", "ATTR_STATUS", "ATTR_MESSAGE", "LEGACY_ATTRS"]

#: netCDF attribute names, the same in every file the package writes
ATTR_KIND = "singletrack_result"
ATTR_VERSION = "singletrack_version"
ATTR_CONFIG = "config_toml"
ATTR_STATUS = "status"
ATTR_MESSAGE = "message"

#: the spellings earlier versions wrote (simulation, frequency, branches and basin files):
#: :func:`read_attr` still reads them
LEGACY_ATTRS: dict[str, tuple[str, ...]] = {ATTR_VERSION: ("version",), ATTR_CONFIG: ("config",)}

_NONFINITE = ("null", "string", "keep")
_MISSING = object()


def to_jsonable(obj, nonfinite: str = "null", default: Callable | None = None):
    """Convert numpy / complex / non-finite values to JSON-safe Python (the package's one encoder).

    Parameters
    ----------
    obj : object
        Dicts (keys become strings), lists, tuples, numpy arrays and scalars, complex numbers,
        paths and :class:`Result` objects (through :meth:`Result.to_dict`), nested.
    nonfinite : {"null", "string", "keep"}
        inf and NaN as None (``"null"``: CLI output, strict JSON), as "inf", "-inf", "nan"
        (``"string"``: caches read by people), or as floats (``"keep"``: for
        :func:`json_attr`, whose JSON writes them as ``Infinity``/``NaN`` and reads them back).
    default : callable, optional
        Applied to any other object (as :func:`json.dumps`'s ``default``; its value is converted
        in turn); without it such an object is returned as it is.

    Returns
    -------
    object
        Complex numbers become ``[real, imag]``.
    """
    if nonfinite not in _NONFINITE:
        raise ConfigError("nonfinite", nonfinite, " or ".join(repr(v) for v in _NONFINITE))
    return _jsonable(obj, nonfinite, default)


def _jsonable(obj, nonfinite, default):
    if isinstance(obj, Result):
        return obj.to_dict(nonfinite)
    if isinstance(obj, dict):
        return {str(k): _jsonable(v, nonfinite, default) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v, nonfinite, default) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist(), nonfinite, default)
    if isinstance(obj, (complex, np.complexfloating)):
        return [_jsonable(float(obj.real), nonfinite, default), _jsonable(float(obj.imag), nonfinite, default)]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        if math.isfinite(f) or nonfinite == "keep":
            return f
        if nonfinite == "null":
            return None
        return "inf" if f > 0 else "-inf" if f < 0 else "nan"
    if isinstance(obj, np.str_):
        return str(obj)
    if isinstance(obj, Path):
        return str(obj)
    if obj is None or isinstance(obj, (str, int)) or default is None:
        return obj
    return _jsonable(default(obj), nonfinite, default)


def json_attr(obj) -> str:
    """``obj`` as the JSON text of a netCDF attribute, exact: :func:`read_json_attr` gives it back.

    Non-finite floats are written as ``Infinity``/``NaN`` (Python's JSON reads them back); arrays
    come back as lists.
    """
    return json.dumps(to_jsonable(obj, nonfinite="keep"))


def read_json_attr(text):
    """The value of an attribute written by :func:`json_attr`."""
    return json.loads(str(text))


def read_attr(attrs, name: str, default=_MISSING):
    """Attribute ``name`` of a file, under its current or a legacy spelling (:data:`LEGACY_ATTRS`).

    Raises
    ------
    KeyError
        When the file has neither spelling and no ``default`` is given.
    """
    for key in (name, *LEGACY_ATTRS.get(name, ())):
        if key in attrs:
            return attrs[key]
    if default is _MISSING:
        raise KeyError(name)
    return default


@dataclass(frozen=True)
class Result:
    """Base of every result: ``status``, ``message``, ``success`` and :meth:`to_dict`.

    ``status`` ≥ 0 is a success (0: plain success; > 0: a success with a remark, said in
    ``message``); < 0 a failure, with everything computed up to it kept. The fields are
    keyword-only, so a result dataclass deriving from this one keeps its own fields first.

    A subclass says what its dictionary holds by overriding :meth:`_payload` (default: its
    fields but :attr:`_dict_exclude`); :meth:`to_dict` adds ``status``, ``success`` and
    ``message`` and converts it, so no subclass defines ``success`` or ``to_dict`` itself.
    """

    status: int = field(default=0, kw_only=True)
    message: str = field(default="ok", kw_only=True)

    @property
    def success(self) -> bool:
        """True when ``status`` ≥ 0."""
        return self.status >= 0

    #: fields left out of the default :meth:`_payload` (large arrays that belong in ``to_xarray``)
    _dict_exclude: ClassVar[tuple] = ()

    def _payload(self) -> dict:
        """What :meth:`to_dict` holds before conversion: the fields but :attr:`_dict_exclude`."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in self._dict_exclude}

    def to_dict(self, nonfinite: str = "null") -> dict:
        """The result as plain JSON-safe Python: :meth:`_payload` with ``status``, ``success``, ``message``.

        ``nonfinite`` as in :func:`to_jsonable` (default: inf and NaN as None, strict JSON).
        """
        out = dict(self._payload())
        out.setdefault("status", self.status)
        out["success"] = self.success
        out.setdefault("message", self.message)
        return to_jsonable(out, nonfinite)

    def to_json(self, **kwargs) -> str:
        """:meth:`to_dict` as strict JSON text (non-finite numbers as null)."""
        return json.dumps(self.to_dict(), allow_nan=False, **kwargs)


class GriddedResult(Result):
    """A result on a grid: :meth:`to_xarray`, and :meth:`save` / :meth:`load` as one netCDF file.

    Subclasses implement :meth:`to_xarray` and its inverse :meth:`from_xarray`; the protocol
    attributes are added by :meth:`file_dataset` (what :meth:`save` writes) and checked by
    :meth:`load`. Every subclass is registered by name (:meth:`registered`), so a file or a
    :func:`tree_to_dataset` layout that names its type can be read back.
    """

    #: the ``title`` attribute of the files this type wrote before it had :data:`ATTR_KIND`
    #: (None: no such files); :meth:`load` accepts a file without ``ATTR_KIND`` only by it
    legacy_title: ClassVar[str | None] = None
    #: what :meth:`load` asks for when it refuses a file (default: "a file written by Type.save")
    file_description: ClassVar[str] = ""

    _registry: ClassVar[dict[str, type]] = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        GriddedResult._registry[cls.__name__] = cls

    @staticmethod
    def registered(kind: str) -> type:
        """The :class:`GriddedResult` subclass named ``kind`` (the value of :data:`ATTR_KIND`)."""
        cls = GriddedResult._registry.get(kind)
        if cls is None:
            raise ConfigError(ATTR_KIND, kind, "one of " + ", ".join(sorted(GriddedResult._registry)))
        return cls

    def to_xarray(self):
        """The result as an :class:`xarray.Dataset` (implemented by each subclass)."""
        raise NotImplementedError(f"{type(self).__name__}.to_xarray")

    @classmethod
    def from_xarray(cls, ds):
        """The result of a dataset written by :meth:`to_xarray` (implemented by each subclass)."""
        raise NotImplementedError(f"{cls.__name__}.from_xarray")

    def file_dataset(self):
        """:meth:`to_xarray` with the protocol attributes: the dataset :meth:`save` writes.

        :data:`ATTR_VERSION` is the version that computed the result where the result records
        it (``to_xarray`` sets it), else this package's.
        """
        ds = self.to_xarray()
        ds.attrs[ATTR_KIND] = type(self).__name__
        ds.attrs.setdefault(ATTR_VERSION, __version__)
        ds.attrs[ATTR_STATUS] = int(self.status)
        ds.attrs[ATTR_MESSAGE] = str(self.message)
        return ds

    def to_netcdf(self, path) -> Path:
        """Write the file of :meth:`save` at exactly ``path`` (no suffix rule); returns the path."""
        return save_dataset(self.file_dataset(), path)

    def save(self, path) -> Path:
        """Write the result as one netCDF file at ``path`` (``.nc`` appended when it has no suffix)."""
        return self.to_netcdf(nc_path(path))

    @classmethod
    def load(cls, path):
        """Read a file written by :meth:`save` back into a result of this type.

        Raises
        ------
        ConfigError
            For a path that is not a file, or a file written for another type.
        """
        path = nc_path(path)
        ds = open_dataset(path)
        cls.check_file(ds, path)
        return cls.from_xarray(ds)

    @classmethod
    def check_file(cls, ds, path="path") -> None:
        """Refuse (:class:`ConfigError`) a dataset that is not a file of this type."""
        kind = ds.attrs.get(ATTR_KIND)
        ok = (kind is None and cls.legacy_title is not None and ds.attrs.get("title") == cls.legacy_title) or (
            kind is not None and issubclass(GriddedResult._registry.get(str(kind), type(None)), cls))
        if not ok:
            what = f"{ATTR_KIND} {kind!r}" if kind is not None else f"title {ds.attrs.get('title')!r}"
            raise ConfigError("path", str(path), cls.file_description or f"a file written by {cls.__name__}.save",
                              f"It holds {what}.")


def nc_path(path) -> Path:
    """``path`` with ``.nc`` appended when it has no suffix (the one rule of :meth:`GriddedResult.save`)."""
    p = Path(path)
    return p if p.suffix else p.with_name(p.name + ".nc")


def save_dataset(ds, path) -> Path:
    """Write an :class:`xarray.Dataset` to netCDF atomically (a temporary file, then a rename).

    A complex variable ``v`` is written as ``v_real`` and ``v_imag`` (attribute ``part``), the
    form :func:`open_dataset` joins again.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ds = _split_complex(ds)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    if "distributed" in sys.modules:  # a live distributed Client would make xarray take a cluster-wide lock
        import dask

        with dask.config.set(scheduler="synchronous"):
            ds.to_netcdf(tmp)
    else:
        with _distributed_unimportable():
            ds.to_netcdf(tmp)
    os.replace(tmp, path)
    return path


@contextmanager
def _distributed_unimportable():
    """Make ``import distributed`` fail inside the block; only for use when it is not loaded.

    To choose its write lock, xarray's netCDF writer asks whether a ``dask.distributed`` client is
    the scheduler in use, and to ask it imports ``distributed`` (about 0.3 s of a command's start on
    a 2-core machine, the largest part of writing a small file) even when nothing in the process
    uses dask. With ``distributed`` not loaded no client can exist, so the answer is known: xarray
    takes the lock it takes anyway (the threaded one) and writes the same file. The failed import
    leaves nothing in ``sys.modules``; a later ``import distributed`` works as usual.
    """
    before = {k for k in sys.modules if k.split(".")[0] == "distributed" or k == "dask.distributed"}
    sys.modules["distributed"] = None  # the import system's documented "not importable" marker
    try:
        yield
    finally:
        for k in [k for k in sys.modules if (k.split(".")[0] == "distributed" or k == "dask.distributed")
                  and k not in before]:
            del sys.modules[k]


def open_dataset(path):
    """Read a netCDF file written by the package into memory (the file is closed on return).

    Complex variables stored by :func:`save_dataset` are joined again.

    Raises
    ------
    ConfigError
        For a path that is not an existing file.
    """
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise ConfigError("path", str(path), "an existing netCDF file")
    with xr.open_dataset(path) as ds:
        return _join_complex(ds.load())


def _split_complex(ds):
    cx = [n for n, v in ds.data_vars.items() if np.iscomplexobj(v.values)]
    if not cx:
        return ds
    out = ds.copy()
    for name in cx:
        var = ds[name]
        attrs = dict(var.attrs)
        out = out.drop_vars(name)
        out[f"{name}_real"] = var.real.assign_attrs({**attrs, "part": "real"})
        out[f"{name}_imag"] = var.imag.assign_attrs({**attrs, "part": "imaginary"})
    out.attrs["complex_storage"] = "each complex variable v is stored as v_real and v_imag"
    return out


def _join_complex(ds):
    pairs = [n[:-5] for n, v in ds.data_vars.items()
             if n.endswith("_real") and v.attrs.get("part") == "real"
             and ds.data_vars.get(n[:-5] + "_imag") is not None
             and ds[n[:-5] + "_imag"].attrs.get("part") == "imaginary"]
    if not pairs:
        return ds
    out = ds.copy()
    for base in pairs:
        re, im = ds[base + "_real"], ds[base + "_imag"]
        z = np.empty(re.shape, dtype=np.result_type(re.dtype, np.complex64))
        z.real, z.imag = re.values, im.values  # not re + 1j·im: 1j·inf would be nan + inf·j
        attrs = {k: v for k, v in re.attrs.items() if k != "part"}
        out = out.drop_vars([base + "_real", base + "_imag"])
        out[base] = re.copy(data=z).assign_attrs(attrs)
    return out


# ------------------------------------------------------------------------------------------
# nested data in one dataset
# ------------------------------------------------------------------------------------------

#: the attribute that holds the layout of :func:`tree_to_dataset`
TREE_LAYOUT = "tree_layout"


def tree_to_dataset(tree: dict, attrs: dict | None = None):
    """One :class:`xarray.Dataset` holding a nested dict exactly (:func:`tree_from_dataset` reads it).

    Arrays become variables (``a0``, ``a1``, … with dimensions ``a0_0``, …); a
    :class:`GriddedResult` its :meth:`~GriddedResult.to_xarray` with every name prefixed
    (``r0_t``, …) and its attributes in the layout; numbers, strings, booleans and None are
    kept in the layout (JSON, :func:`json_attr`); dicts, lists and tuples nest. The layout is
    the attribute :data:`TREE_LAYOUT`.

    Raises
    ------
    TypeError
        For any other object, naming where it is in the tree.
    """
    import xarray as xr

    arrays: dict = {}
    parts: list = []
    layout = _encode(tree, "", arrays, parts)
    ds = xr.Dataset(arrays)
    if parts:
        ds = xr.merge([ds, *parts], combine_attrs="drop", join="exact", compat="no_conflicts")
    ds.attrs.update(attrs or {})
    ds.attrs[TREE_LAYOUT] = json_attr(layout)
    return ds


def tree_from_dataset(ds) -> dict:
    """The nested dict stored by :func:`tree_to_dataset` (arrays as numpy arrays, results rebuilt)."""
    return _decode(read_json_attr(ds.attrs[TREE_LAYOUT]), ds)


def _encode(obj, where, arrays, parts):
    import xarray as xr

    if isinstance(obj, dict):
        return {"dict": {str(k): _encode(v, f"{where}.{k}", arrays, parts) for k, v in obj.items()}}
    if isinstance(obj, (list, tuple)):
        tag = "list" if isinstance(obj, list) else "tuple"
        return {tag: [_encode(v, f"{where}[{i}]", arrays, parts) for i, v in enumerate(obj)]}
    if isinstance(obj, GriddedResult):
        prefix = f"r{len(parts)}_"
        inner = obj.file_dataset()
        names = {n: prefix + n for n in [*inner.variables, *inner.dims]}
        part = inner.rename(names)
        part.attrs = {}
        parts.append(part)
        return {"result": type(obj).__name__, "prefix": prefix, "vars": list(inner.data_vars),
                "coords": list(inner.coords), "attrs": to_jsonable(dict(inner.attrs), nonfinite="keep")}
    if isinstance(obj, np.ndarray):
        name = f"a{len(arrays)}"
        arrays[name] = xr.Variable(tuple(f"{name}_{i}" for i in range(obj.ndim)), obj)
        return {"array": name}
    if obj is None or isinstance(obj, (str, bool, int, float, np.generic)):
        return {"value": to_jsonable(obj, nonfinite="keep")}
    raise TypeError(f"tree_to_dataset: cannot store a {type(obj).__name__} at {where.lstrip('.') or 'the top'}; "
                    "allowed: dict, list, tuple, numpy array, number, string, bool, None, GriddedResult")


def _decode(entry, ds):
    import xarray as xr

    if "dict" in entry:
        return {k: _decode(v, ds) for k, v in entry["dict"].items()}
    if "list" in entry:
        return [_decode(v, ds) for v in entry["list"]]
    if "tuple" in entry:
        return tuple(_decode(v, ds) for v in entry["tuple"])
    if "array" in entry:
        return np.asarray(ds[entry["array"]].values)
    if "value" in entry:
        return entry["value"]
    p = entry["prefix"]
    inner = xr.Dataset({p + v: ds[p + v].variable for v in entry["vars"]},
                       coords={p + c: ds[p + c].variable for c in entry["coords"]})
    inner = inner.rename({n: n[len(p):] for n in {*inner.variables, *inner.dims}})
    inner.attrs.update(entry["attrs"])
    return GriddedResult.registered(entry["result"]).from_xarray(inner)
