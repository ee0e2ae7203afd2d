"""A cell's parameters: one field of the base parameters replaced by an axis value.

Each axis is validated once through the config loader at both ends (the message names the
key). A cell's parameters are then a copy of the base parameters with the one field replaced,
without re-running the validation (every check is an interval, and both ends passed); the copy
is compared with the config route at LO, and keys whose value is not a plain field
(``pressure_decay``) go through the config loader for every cell.

The *setter kind* of an axis key says how its value is set:

* ``"vehicle"``: a field of :class:`~singletrack.params.VehicleParams`;
* ``"tire"``: a plain field of :class:`~singletrack.params.TireParams` (one or both axles);
* ``"law"``: a friction law ``mu`` or ``g``, a number becoming a constant law;
* ``"config"``: through the config loader, for every cell;
* ``"kernel"``: a kernel setting, not a parameter (``controller.delay``);
* ``"understeer_index"``: σ0_2 solved for the index (:mod:`singletrack.charts.understeer`).
"""

from __future__ import annotations

from ..checks import check_number
from ..config import load_config, params_to_dict
from ..errors import ConfigError
from ..tire.friction import Constant
from .axes import _TIRE_FIELDS, _TIRE_LAWS, Axis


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

        name = key.split(".")[-1]
        v = Constant(value) if kind == "law" else value
        kw = {ax: _replace(getattr(params, ax), **{name: v}) for ax in _axles(key)}
        return _replace(params, **kw)
    if kind == "config":

        data = {**resolved, **params_to_dict(params)}
        return load_config(data=data, overrides=[f"{key}={value!r}"]).params
    raise AssertionError(kind)  # pragma: no cover


def _validate_axis(cfg, axis: Axis, kind: str, what: str) -> str:
    """Check both ends through the config loader; return the setter kind to use.

    The fast setter (:func:`dataclasses.replace` on one field) is compared with the config
    route at LO; where they differ the config route is used for every cell.
    """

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
