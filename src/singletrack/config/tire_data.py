r"""Tire sections given as physical data: ``Fz = "static"``, cornering stiffness, relaxation length, ``.tir``.

One tire section of a config may give, instead of the model's σ0, L, φ and μ:

* ``cornering_stiffness`` [N/rad] (per tire, or per axle with ``cornering_stiffness_per = "axle"``)
  instead of ``sigma0``;
* ``relaxation_length`` [m] instead of ``phi`` (flexible carcass; of ``L`` for a rigid one);
* ``contact_length`` [m] instead of ``L``;
* ``peak_mu`` instead of ``mu``;
* ``tir = "file.tir"`` instead of all of them (path relative to the config file), with
  ``tir_friction = "constant" | "stribeck"`` for the friction law fitted to its curve;

and ``Fz = "static"`` for the per-tire static load :math:`mgl_2/(2(l_1+l_2))` (front),
:math:`mgl_1/(2(l_1+l_2))` (rear), with g = ``vehicle.g`` (default standard gravity 9.80665 m/s²).

**Precedence.** A pair such as ``sigma0`` and ``cornering_stiffness`` set by the user in the same
table (``[tire]`` or ``[tire.front]`` of the file, or both by ``--set``) is a conflict; so is
``tir`` with any of the keys it sets. A key in a higher layer (preset → ``[tire]`` →
``[tire.<axle>]`` → ``--set tire.…`` → ``--set tire.<axle>.…``) replaces its partner from a
lower one. The resolved config holds the
model's σ0, L, φ and μ; the map is :func:`singletrack.calibration.physical.from_physical` and the
import :func:`singletrack.calibration.fitting.import_tir`.
"""

from __future__ import annotations

from pathlib import Path

from ..calibration.fitting import import_tir
from ..calibration.physical import from_physical, model_stiffness
from ..errors import ConfigError
from ..tire.loads import static_loads
from .schema import TIRE_KEYS, VEHICLE_KEYS, _tire_to_dict

__all__ = ["resolve_tire_data", "PHYSICAL_PARTNERS", "TIR_SETS"]

#: physical key → the model key it replaces
PHYSICAL_PARTNERS = {"cornering_stiffness": "sigma0", "relaxation_length": "phi", "contact_length": "L",
                     "peak_mu": "mu"}
#: the keys a ``tir`` file sets (a conflict when set beside it)
TIR_SETS = ("sigma0", "L", "phi", "mu", *PHYSICAL_PARTNERS)
_DATA_KEYS = ("cornering_stiffness", "cornering_stiffness_per", "relaxation_length", "contact_length", "peak_mu",
              "tir", "tir_friction")


def _partners(k: str) -> tuple:
    out = []
    if k in PHYSICAL_PARTNERS:
        out += [PHYSICAL_PARTNERS[k], "tir"]
    if k in PHYSICAL_PARTNERS.values():
        out += [p for p, m in PHYSICAL_PARTNERS.items() if m == k] + ["tir"]
    if k == "tir":
        out += list(TIR_SETS)
    return tuple(out)


def _conflicts(table: dict, where: str) -> None:
    for k in table:
        for p in _partners(k):
            if p in table and (k == "tir" or k in PHYSICAL_PARTNERS):
                raise ConfigError(f"{where}.{k}", table[k], f"either `{p}` or `{k}` in [{where}], not both",
                                  f"`{k}` sets what `{p}` sets; remove one of the two.")


def resolve_tire_data(axle: str, merged: dict, shared: dict, own: dict, vehicle: dict, source: str, build,
                      set_paths=()) -> dict:
    """The tire table of one axle with its physical data resolved to model keys (module docstring).

    Parameters
    ----------
    axle : {"front", "rear"}
    merged : dict
        preset ← ``[tire]`` ← ``[tire.<axle>]``, as merged by the loader.
    shared, own : dict
        The user's ``[tire]`` and ``[tire.<axle>]`` tables (for conflicts and precedence).
    vehicle : dict
        The merged ``[vehicle]`` table (m, l1, l2, g, vx).
    source : str
        The config file ("" for none): ``tir`` paths are relative to its folder.
    build : callable
        ``build(table, prefix)`` → :class:`~singletrack.params.TireParams` (the loader's).
    set_paths : collection of str
        The key paths given by ``--set``: a layer above the file's tables (a ``--set`` key
        replaces its partner from the file instead of clashing with it).

    Raises
    ------
    ConfigError
        Naming the key path, the value and what is allowed.
    """
    prefix = f"tire.{axle}"
    set_paths = set(set_paths)
    layers = [  # lowest first, after the preset: the file's [tire], [tire.<axle>], then --set's
        ({k: v for k, v in shared.items() if f"tire.{k}" not in set_paths}, "tire"),
        ({k: v for k, v in own.items() if f"{prefix}.{k}" not in set_paths}, prefix),
        ({k: v for k, v in shared.items() if f"tire.{k}" in set_paths}, "tire"),
        ({k: v for k, v in own.items() if f"{prefix}.{k}" in set_paths}, prefix),
    ]
    for table, where in layers:
        _conflicts(table, where)
    t = dict(merged)
    # a key of a higher layer replaces its partners from the layers below it
    for i, (table, _) in enumerate(layers):
        above = set().union(*(tb for tb, _ in layers[i + 1:]))
        for k in table:
            for p in _partners(k):
                if p not in table and p not in above:
                    t.pop(p, None)
    for k in _DATA_KEYS:
        if k in t:
            t[k] = TIRE_KEYS[k].check(t[k], f"{prefix}.{k}")
    if isinstance(t.get("Fz"), str):
        if t["Fz"] != "static":
            raise ConfigError(f"{prefix}.Fz", t["Fz"], f'{TIRE_KEYS["Fz"].allowed()}, or "static"')
        t["Fz"] = _static_load(axle, vehicle)
    if not any(k in t for k in (*PHYSICAL_PARTNERS, "tir")):
        for k in _DATA_KEYS:
            t.pop(k, None)
        return t
    user = {**shared, **own}
    if "tir" in t:
        tire = _from_tir(t, user, prefix, vehicle, source, build)
    else:
        tire = _from_physical(t, user, prefix, build)
    out = {k: v for k, v in t.items() if k not in _DATA_KEYS}
    out.update(_tire_to_dict(tire))
    return out


def _vx(vehicle: dict) -> float:
    try:
        return VEHICLE_KEYS["vx"].check(vehicle["vx"], "vehicle.vx")
    except (KeyError, ConfigError):
        return 20.0


def _static_load(axle: str, vehicle: dict) -> float:

    vals = {}
    for k in ("m", "l1", "l2", "g"):
        f = VEHICLE_KEYS[k]
        if k not in vehicle and not f.has_default:
            raise ConfigError(f"vehicle.{k}", None, f.doc, f'`tire.{axle}.Fz = "static"` needs m, l1 and l2.')
        vals[k] = f.check(vehicle.get(k, f.default), f"vehicle.{k}")
    F1, F2 = static_loads(vals["m"], vals["l1"], vals["l2"], vals["g"])
    return F1 if axle == "front" else F2


def _from_physical(t: dict, user: dict, prefix: str, build):
    from dataclasses import replace


    rigid = t.get("carcass", TIRE_KEYS["carcass"].default) == "rigid"
    relax = t.get("relaxation_length")
    tmp = {k: v for k, v in t.items() if k not in _DATA_KEYS}
    tmp.setdefault("sigma0", 1.0)
    if "peak_mu" in t:
        tmp["mu"] = t["peak_mu"]
    contact_key = "contact_length" if "contact_length" in t else "L"
    if "contact_length" in t:
        tmp["L"] = t["contact_length"]
    # the contact length the map must keep: given, or (flexible) inherited; a rigid carcass's
    # relaxation length sets L unless the user gave one
    keep_L = "contact_length" in t or (not rigid and "L" in tmp) or (rigid and "L" in user)
    if relax is not None and not keep_L:
        if not rigid:
            raise ConfigError(f"{prefix}.contact_length", None, "a contact length [m] (or L)",
                              "A flexible carcass needs the contact length to turn the relaxation length into φ.")
        tmp["L"] = 0.1  # replaced by σ/ρ
    base = build(tmp, prefix)
    if "cornering_stiffness" not in t and relax is None:
        return base  # contact_length, peak_mu: plain substitutions
    K = t.get("cornering_stiffness")
    per = t.get("cornering_stiffness_per", TIRE_KEYS["cornering_stiffness_per"].default) if K is not None else "tire"
    out = from_physical(base, cornering_stiffness=K if K is not None else model_stiffness(base) / 2.0,
                        relaxation_length=relax, contact_length=base.L if keep_L else None, per=per,
                        path=prefix, contact_key=contact_key)
    return out if K is not None else replace(out, sigma0=base.sigma0)


def _from_tir(t: dict, user: dict, prefix: str, vehicle: dict, source: str, build):

    if "Fz" not in t:
        raise ConfigError(f"{prefix}.Fz", None, 'the tire\'s load [N] or "static"',
                          "A .tir file describes the tire at every load: give the one it carries.")
    path = Path(t["tir"])
    if not path.is_absolute() and source:
        path = Path(source).parent / path
    carcass = user.get("carcass", "flexible")
    tmp = {**t, "sigma0": 1.0, "L": 0.1, "mu": 1.0, "carcass": carcass}
    base = build(tmp, prefix)
    for name in ("sigma1", "sigma2", "eps"):
        if getattr(base, name) != 0.0:
            raise ConfigError(f"{prefix}.{name}", getattr(base, name), "0 with `tir`",
                              "The .tir import maps to a tire with σ1 = σ2 = ε = 0.")
    law = t.get("tir_friction", TIRE_KEYS["tir_friction"].default)
    imp = import_tir(path, t["Fz"], tire=base, carcass=carcass, law=law, vx=_vx(vehicle), key=f"{prefix}.tir",
                     load_key=f"{prefix}.Fz")
    return imp.tire
