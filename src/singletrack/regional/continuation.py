r"""Branches of equilibria through folds: the handling diagram and the bifurcation diagrams.

**In the steering (``delta1``) or the lateral acceleration.** The equilibria of
``eq:equilibrium`` form curves that fold in δ₁ (two equilibria merge and vanish, as the stable
node and a saddle of an oversteer vehicle near its critical speed do). Parametrizing them by
δ₁ breaks at every fold; parametrizing by the rear slip angle does not. For every α₂ of a
graded grid on :math:`|\alpha_2| \le` ``alpha_max``, moment and force balance give
:math:`r = -\hat F_2(\alpha_2)/w_2` and the front slip angles solve
:math:`\hat F_1(\alpha_1) = (l_2/l_1)\hat F_2(\alpha_2)` (one root for a monotone F̂, two when
it has a peak, e.g. Stribeck: every root is kept), so that

.. math::

    \beta = \alpha_2 + \frac{l_2 r}{v_x} + \chi\delta_2,\qquad
    \delta_1 = \beta + \frac{l_1 r}{v_x} - \alpha_1,\qquad a_y = v_x r .

Each root family is a branch, continuous in α₂, through every fold of δ₁. Stability along it
is that of the reduced model (eigenvalues of Ã₁(α*), ``eq:A1tilde``): the type of
:func:`~singletrack.regional.search.planar_type`.

**In the speed (``vx``).** At fixed steering the equilibria are found at every speed of a
grid by :func:`~singletrack.regional.search.equilibria` and joined into branches by
nearest neighbour in (β, r) from one speed to the next.

**Output.** :meth:`EquilibriumBranches.to_xarray` is one dataset (``branches.nc``): the
branches concatenated along a ``point`` dimension with a ``branch`` index, the type and
stability at each point, and the changes of type along the ``fold`` dimension;
:func:`load_branches` reads it back into an :class:`EquilibriumBranches`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_key, check_number
from ..config import params_to_dict
from ..config.loader import toml_clean
from ..errors import ConfigError
from ..model import SingleTrack
from ..protocol import ATTR_CONFIG, ATTR_VERSION, GriddedResult, json_attr, read_attr, read_json_attr
from ..reduced import reduced_jacobian
from ..steady import steady_state
from ..tabulated import force_many
from ..version import __version__
from ._outcome import Outcome
from .search import equilibria, planar_type

__all__ = ["equilibrium_branches", "EquilibriumBranches", "Branch", "PARAMETERS", "load_branches",
           "check_parameter", "check_speeds", "check_alpha_max"]

#: continuation parameters
PARAMETERS = ("delta1", "lateral_acceleration", "vx")

#: units and long names of the per-point variables of ``branches.nc`` (the fields of :class:`Branch`)
_VARS = {"delta1": ("rad", "front steering angle δ1"), "beta": ("rad", "equilibrium sideslip β*"),
         "r": ("rad/s", "equilibrium yaw rate r*"), "ay": ("m/s^2", "lateral acceleration a_y = v_x r*"),
         "vx": ("m/s", "longitudinal speed v_x")}


def check_parameter(parameter, path: str = "parameter") -> str:
    """``parameter`` if it is one of :data:`PARAMETERS`, else a :class:`ConfigError` naming ``path``."""
    if parameter not in PARAMETERS:
        raise ConfigError(path, parameter, "one of " + ", ".join(repr(p) for p in PARAMETERS))
    return parameter


def check_speeds(values, path: str = "values") -> np.ndarray:
    """The speeds of a ``vx`` continuation, sorted: at least two finite speeds > 0 [m/s].

    Raises
    ------
    ConfigError
        Naming ``path``, for None, fewer than two values, or a value that is not finite and > 0.
    """
    allowed = "at least two finite speeds > 0 [m/s]"
    if values is None:
        raise ConfigError(path, None, allowed, "A vx continuation needs the speeds it runs through.")
    try:
        vals = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ConfigError(path, values, allowed) from None
    if vals.size < 2 or not np.all(np.isfinite(vals)) or np.any(vals <= 0):
        raise ConfigError(path, np.asarray(values).tolist(), allowed)
    return np.sort(vals)


def check_alpha_max(alpha_max, path: str = "alpha_max") -> float:
    """The rear-slip range of the ``delta1`` branches: a number in (0, π/2] [rad], the range of the
    equilibrium search (``RANGES["equilibria.alpha_max"]``)."""

    return check_key(alpha_max, "equilibria.alpha_max", path)


@dataclass(frozen=True)
class Branch:
    """One branch: arrays along it (same length).

    Attributes
    ----------
    delta1 : ndarray
        Front steering [rad].
    beta, r : ndarray
        β* [rad], r* [rad/s].
    ay : ndarray
        Lateral acceleration v_x r* [m/s²].
    vx : ndarray
        Speed [m/s].
    alpha : ndarray (n, 2)
        α* [rad].
    types : ndarray of str
        Planar type at each point.
    """

    delta1: np.ndarray
    beta: np.ndarray
    r: np.ndarray
    ay: np.ndarray
    vx: np.ndarray
    alpha: np.ndarray
    types: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        return np.char.startswith(self.types.astype(str), "stable")

    def to_dict(self) -> dict:
        return {k: np.asarray(getattr(self, k)).tolist() for k in ("delta1", "beta", "r", "ay", "vx", "alpha", "types")}


@dataclass(frozen=True)
class EquilibriumBranches(Outcome, GriddedResult):
    """Branches of equilibria in one parameter.

    Attributes
    ----------
    parameter : str
        One of :data:`PARAMETERS`.
    branches : tuple of Branch
    folds : list of dict
        Points where the type changes along a branch: ``branch`` (its index), ``index`` (the
        last point of the old type), ``delta1``, ``beta``, ``r``, ``ay``, ``vx`` at the change,
        ``from`` and ``to`` (the types), ``stability_changes`` (stable on one side only) and
        ``refined``: the values are those of the root between the points ``index`` and
        ``index + 1`` (:func:`_refine_change`; in the steering), else of the point ``index``.
        A fold in δ₁ (two equilibria merge) is such a point: a real eigenvalue of Ã₁ crosses 0.
    settings : dict
        The arguments of the continuation (``alpha_max``, ``n``, ``delta1``, ``delta2``, ``values``).
    config_toml : str
        The vehicle and tire parameters as TOML.
    status, message, extra
    """

    parameter: str
    branches: tuple
    folds: list
    settings: dict = field(default_factory=dict)
    config_toml: str = ""

    legacy_title = "singletrack equilibrium branches"
    file_description = "a branches.nc written by `singletrack branches`"

    def _payload(self) -> dict:
        return {"parameter": self.parameter, "status": self.status, "message": self.message,
                "branches": [b.to_dict() for b in self.branches], "folds": self.folds}

    def summary(self) -> dict:
        """Per branch its points, ranges and the runs of types along it, and the changes of type.

        Returns
        -------
        dict
            ``parameter``, ``status``, ``message``, ``settings``, ``branches`` (per branch:
            ``branch``, ``points``, ``delta1``, ``ay``, ``beta``, ``vx`` as [min, max] in SI
            units, ``types``: the types in the order met along it, ``stable_points``), ``folds``
            (as the attribute, each with ``next``: ``delta1``, ``beta``, ``r``, ``ay``, ``vx`` at the
            first point of the new type) and ``stability_changes`` (the folds where stability changes).
        """
        def span(a):
            return [float(np.min(a)), float(np.max(a))]

        out = []
        for i, b in enumerate(self.branches):
            t = b.types.astype(str)
            runs = [str(t[0])] + [str(x) for k, x in enumerate(t[1:], 1) if x != t[k - 1]] if t.size else []
            out.append({"branch": i, "points": int(t.size), "delta1": span(b.delta1), "ay": span(b.ay),
                        "beta": span(b.beta), "vx": span(b.vx), "types": runs, "stable_points": int(b.stable.sum())})
        folds = []
        for f in self.folds:
            b, k = self.branches[f["branch"]], f["index"] + 1
            folds.append({**f, "next": {n: float(getattr(b, n)[k]) for n in _VARS}})
        return {"parameter": self.parameter, "status": self.status, "message": self.message,
                "settings": self.settings, "branches": out, "folds": folds,
                "stability_changes": [f for f in folds if f["stability_changes"]]}

    def to_xarray(self):
        """One dataset (``branches.nc``): the branches along ``point``, the changes of type along ``fold``.

        Per point: ``branch`` (coordinate: the branch index), ``delta1``, ``beta``, ``r``, ``ay``,
        ``vx``, ``alpha`` (on ``axle``), ``type`` and ``stable`` (1 where the reduced model is
        stable, ``eq:A1tilde``). Per fold: ``fold_branch``, ``fold_index`` (the point within its
        branch), ``fold_delta1``, …, ``fold_from``, ``fold_to``, ``fold_stability_changes``, ``fold_refined``.
        Attributes: ``parameter``, ``status``, ``message``, ``settings`` and ``extra`` (JSON),
        ``config_toml`` (:data:`~singletrack.protocol.ATTR_CONFIG`: TOML) and
        ``singletrack_version``.
        """
        import xarray as xr

        bs = self.branches
        idx = np.concatenate([np.full(len(b.delta1), i) for i, b in enumerate(bs)]) if bs else np.zeros(0, int)

        def cat(name):
            return np.concatenate([np.asarray(getattr(b, name), dtype=float) for b in bs]) if bs else np.zeros(0)

        data = {k: ("point", cat(k), {"units": u, "long_name": ln}) for k, (u, ln) in _VARS.items()}
        alpha = np.concatenate([np.asarray(b.alpha, dtype=float) for b in bs]) if bs else np.zeros((0, 2))
        data["alpha"] = (("point", "axle"), alpha, {"units": "rad", "long_name": "equilibrium slip angles α*"})
        types = np.concatenate([b.types.astype(str) for b in bs]) if bs else np.zeros(0, dtype=str)
        data["type"] = ("point", types.astype(str), {"long_name": "planar type of the reduced model (eq:A1tilde)"})
        data["stable"] = ("point", np.char.startswith(types.astype(str), "stable").astype(np.int8),
                          {"long_name": "reduced model stable (eq:A1tilde)", "flag_meanings": "1 stable, 0 not"})
        F = self.folds
        data["fold_branch"] = ("fold", np.array([f["branch"] for f in F], dtype=np.int64),
                               {"long_name": "branch of the change of type"})
        data["fold_index"] = ("fold", np.array([f["index"] for f in F], dtype=np.int64),
                              {"long_name": "last point of the old type, counted along its branch"})
        for k, (u, ln) in _VARS.items():
            data[f"fold_{k}"] = ("fold", np.array([f[k] for f in F], dtype=float),
                                 {"units": u, "long_name": f"{ln} at the change of type"})
        for k in ("from", "to"):
            data[f"fold_{k}"] = ("fold", np.array([f[k] for f in F], dtype=str),
                                 {"long_name": f"type {'before' if k == 'from' else 'after'} the change"})
        data["fold_stability_changes"] = ("fold", np.array([f["stability_changes"] for f in F], dtype=np.int8),
                                          {"long_name": "stable on one side of the change only"})
        data["fold_refined"] = ("fold", np.array([f.get("refined", False) for f in F], dtype=np.int8),
                                {"long_name": "located at the root between two branch points (1) or at the "
                                              "last point before the change (0)"})
        return xr.Dataset(
            data, coords={"branch": ("point", idx.astype(np.int64), {"long_name": "branch index"}),
                          "axle": ["front", "rear"]},
            attrs={"title": self.legacy_title, ATTR_VERSION: __version__,
                   "parameter": self.parameter, "status": int(self.status), "message": self.message,
                   "branches": len(bs), "settings": json_attr(self.settings), ATTR_CONFIG: self.config_toml,
                   "extra": json_attr(self.extra)})

    @classmethod
    def from_xarray(cls, ds) -> "EquilibriumBranches":
        """The result of a dataset written by :meth:`to_xarray` (the inverse, to round-off: exact)."""
        idx = ds["branch"].values
        branches = []
        for i in range(int(ds.attrs["branches"])):
            sel = idx == i
            branches.append(Branch(*(ds[k].values[sel] for k in _VARS), ds["alpha"].values[sel],
                                   ds["type"].values[sel].astype(str).astype(object)))
        folds = []
        for j in range(ds.sizes.get("fold", 0)):
            f = {"branch": int(ds["fold_branch"].values[j]), "index": int(ds["fold_index"].values[j])}
            f.update({k: float(ds[f"fold_{k}"].values[j]) for k in _VARS})
            f.update({"from": str(ds["fold_from"].values[j]), "to": str(ds["fold_to"].values[j]),
                      "stability_changes": bool(ds["fold_stability_changes"].values[j]),
                      "refined": bool(ds["fold_refined"].values[j]) if "fold_refined" in ds else False})
            folds.append(f)
        a = ds.attrs
        return cls(str(a["parameter"]), tuple(branches), folds, settings=read_json_attr(a["settings"]),
                   config_toml=str(read_attr(a, ATTR_CONFIG, "")), status=int(a["status"]),
                   message=str(a["message"]), extra=read_json_attr(a["extra"]) if "extra" in a else {})


def load_branches(path) -> EquilibriumBranches:
    """Read a ``branches.nc``: :meth:`EquilibriumBranches.load` (kept for its callers).

    Raises
    ------
    ConfigError
        For a file that does not exist or is not a dataset of equilibrium branches.
    """
    return EquilibriumBranches.load(path)


def _types_along(model, alpha):

    C = steady_state(model, alpha).C
    out = []
    for c in C:
        out.append(planar_type(np.linalg.eigvals(reduced_jacobian(model, c))))
    return np.array(out, dtype=object)


def _type_function(a: str, b: str):
    """The function of the reduced Jacobian J whose sign changes between the types ``a`` and ``b``:
    det J (a real eigenvalue through 0: a saddle on one side, the fold of δ₁), tr J (a complex pair
    through the imaginary axis), or the discriminant tr² − 4 det (a node becoming a focus); None
    when the change is none of these (a non-hyperbolic point)."""
    if "non-hyperbolic" in (a, b):
        return None
    if (a == "saddle") != (b == "saddle"):
        return lambda J: float(np.linalg.det(J))
    if a.split()[0] != b.split()[0]:
        return lambda J: float(np.trace(J))
    return lambda J: float(np.trace(J) ** 2 - 4.0 * np.linalg.det(J))


def _refine_change(model, b, k, fn, delta2: float = 0.0):
    """The point between the branch points k and k + 1 where ``fn`` of the reduced Jacobian vanishes
    (a branch in the steering, parametrized by α₂): (δ₁, β, r, a_y) there, or None.

    Along the branch α₁(α₂) solves F̂₁(α₁) = (l₂/l₁)F̂₂(α₂) (the exact steady forces of
    :func:`~singletrack.steady.steady_state`), and the change of type is the root in α₂ of
    ``fn(Ã₁(α₁(α₂), α₂))`` (``eq:A1tilde``), by Brent's method: a fold in δ₁ is a root of det Ã₁,
    located to round-off rather than at a grid point (an odd-symmetric model gets symmetric folds).
    """
    from scipy.optimize import brentq

    v = model.params.vehicle
    lo2, hi2 = float(b.alpha[k, 1]), float(b.alpha[k + 1, 1])
    a1k, a1n = float(b.alpha[k, 0]), float(b.alpha[k + 1, 0])
    w = abs(a1n - a1k) + 1e-12

    def front(a1, a2):
        return steady_state(model, np.array([[a1, a2]])).Fy[0]

    def alpha1(a2):
        t = front(0.0, a2)[1] * v.l2 / v.l1
        guess = a1k + (a1n - a1k) * (a2 - lo2) / (hi2 - lo2) if hi2 != lo2 else a1k
        lo1, hi1 = guess - 2.0 * w, guess + 2.0 * w
        h = lambda a1: front(a1, a2)[0] - t  # noqa: E731
        if h(lo1) * h(hi1) > 0:
            raise ValueError("no bracket of α₁")
        return brentq(h, lo1, hi1, xtol=1e-15, rtol=4 * np.finfo(float).eps)

    def g(a2):
        C = steady_state(model, np.array([[alpha1(a2), a2]])).C[0]
        return fn(reduced_jacobian(model, C))

    try:
        if g(lo2) * g(hi2) > 0:
            return None
        a2 = brentq(g, lo2, hi2, xtol=1e-15, rtol=4 * np.finfo(float).eps)
        a1 = alpha1(a2)
    except ValueError:
        return None
    r = -front(a1, a2)[1] / (v.m * v.vx * v.l1 / (v.l1 + v.l2))  # as in _in_slip: r = −F̂₂/w₂
    beta = a2 + v.l2 * r / v.vx + v.chi * delta2
    d1 = beta + v.l1 * r / v.vx - a1
    return {"delta1": float(d1), "beta": float(beta), "r": float(r), "ay": float(v.vx * r), "vx": float(v.vx),
            "alpha1": float(a1), "alpha2": float(a2)}


def _folds(branches, model=None, delta2: float = 0.0):
    """The changes of type along each branch; with ``model`` (branches in the steering) each is
    refined to the root between its two grid points (:func:`_refine_change`, ``refined`` True)."""
    out = []
    for i, b in enumerate(branches):
        t, st = b.types, b.stable
        for k in np.nonzero(t[1:] != t[:-1])[0]:
            f = {"branch": i, "index": int(k), "delta1": float(b.delta1[k]), "beta": float(b.beta[k]),
                 "r": float(b.r[k]), "ay": float(b.ay[k]), "vx": float(b.vx[k]), "from": str(t[k]),
                 "to": str(t[k + 1]), "stability_changes": bool(st[k] != st[k + 1]), "refined": False}
            fn = None if model is None else _type_function(str(t[k]), str(t[k + 1]))
            ref = None if fn is None else _refine_change(model, b, int(k), fn, delta2)
            if ref is not None:
                f.update({n: ref[n] for n in _VARS}, refined=True)
            out.append(f)
    return out


def _in_slip(model, alpha_max, n, delta2, delta1_range, ay_range):

    v = model.params.vehicle
    l = v.l1 + v.l2
    w2 = v.m * v.vx * v.l1 / l
    s_ = np.linspace(-1.0, 1.0, n)
    a2 = alpha_max * np.sinh(6.0 * s_) / math.sinh(6.0)
    F2 = force_many(model, 1, a2)
    r = -F2 / w2
    target = F2 * v.l2 / v.l1
    g1 = alpha_max * np.sinh(6.0 * np.linspace(-1.0, 1.0, 4 * n + 1)) / math.sinh(6.0)
    F1 = force_many(model, 0, g1)
    roots = []  # per α₂ point: list of α₁ roots, in increasing α₁
    for t in target:
        h = F1 - t
        idx = np.nonzero(h[:-1] * h[1:] <= 0)[0]
        rs = []
        for j in idx:
            if h[j] == h[j + 1]:
                continue
            rs.append(g1[j] - h[j] * (g1[j + 1] - g1[j]) / (h[j + 1] - h[j]))
        roots.append(sorted(set(np.round(rs, 15))))
    kmax = max((len(x) for x in roots), default=0)
    branches = []
    for k in range(kmax):
        sel = [i for i, x in enumerate(roots) if len(x) > k]
        if len(sel) < 2:
            continue
        # contiguous runs of α₂ indices carrying a k-th root
        runs = np.split(np.asarray(sel), np.nonzero(np.diff(sel) > 1)[0] + 1)
        for run in runs:
            if run.size < 2:
                continue
            a1 = np.array([roots[i][k] for i in run])
            rr = r[run]
            beta = a2[run] + v.l2 * rr / v.vx + v.chi * delta2
            d1 = beta + v.l1 * rr / v.vx - a1
            ay = v.vx * rr
            keep = np.ones(run.size, dtype=bool)
            if delta1_range is not None:
                keep &= (d1 >= delta1_range[0]) & (d1 <= delta1_range[1])
            if ay_range is not None:
                keep &= (ay >= ay_range[0]) & (ay <= ay_range[1])
            if keep.sum() < 2:
                continue
            al = np.stack([a1, a2[run]], axis=1)[keep]
            branches.append(Branch(d1[keep], beta[keep], rr[keep], ay[keep], np.full(int(keep.sum()), v.vx), al,
                                   _types_along(model, al)))
    return branches


def _in_speed(params, values, delta):

    pts = []
    for vx in values:
        m = SingleTrack(params.with_vx(float(vx)))
        E = equilibria(m, delta, spectra=False)
        pts.append([(p.X.copy(), p.equilibrium.alpha.copy(), p.type) for p in E])
    open_b: list = []
    done: list = []
    for k, vx in enumerate(values):
        cur = pts[k]
        # greedy matching by increasing distance (scaled: 0.05 rad in β, 0.2 rad/s in r)
        pairs = sorted((float(np.linalg.norm((x - b[-1][1]) / np.array([0.05, 0.2]))), ib, j)
                       for ib, b in enumerate(open_b) for j, (x, _, _) in enumerate(cur))
        took_b, took_j = {}, set()
        for d, ib, j in pairs:
            if d < 1.0 and ib not in took_b and j not in took_j:
                took_b[ib] = j
                took_j.add(j)
        nxt = []
        for ib, b in enumerate(open_b):
            if ib in took_b:
                b.append((vx, *cur[took_b[ib]]))
                nxt.append(b)
            else:
                done.append(b)
        for j, p in enumerate(cur):
            if j not in took_j:
                nxt.append([(vx, *p)])
        open_b = nxt
    done.extend(open_b)
    out = []
    for b in done:
        if len(b) < 2:
            continue
        vx = np.array([p[0] for p in b])
        X = np.array([p[1] for p in b])
        al = np.array([p[2] for p in b])
        out.append(Branch(np.full(vx.size, float(delta[0])), X[:, 0], X[:, 1], vx * X[:, 1], vx, al,
                          np.array([p[3] for p in b], dtype=object)))
    return out


def equilibrium_branches(model: SingleTrack, parameter: str = "delta1", values=None, *, delta2: float = 0.0,
                         delta1: float = 0.0, alpha_max: float = 0.5, n: int = 1201, delta1_range=None,
                         ay_range=None) -> EquilibriumBranches:
    """Branches of equilibria in ``parameter`` through folds, with stability (module docstring).

    Parameters
    ----------
    model : SingleTrack
    parameter : {"delta1", "lateral_acceleration", "vx"}
        ``delta1`` and ``lateral_acceleration`` give the same curves (parametrized by α₂),
        ``vx`` sweeps the speed at steering (``delta1``, ``delta2``).
    values : array, optional
        Speeds [m/s] for ``vx`` (required there).
    delta2 : float
        Rear steering [rad] (χ = 1 vehicles).
    delta1 : float
        Front steering for a ``vx`` sweep [rad].
    alpha_max : float
        Rear-slip range |α₂| ≤ alpha_max [rad] of the ``delta1`` branches.
    n : int
        Points in α₂.
    delta1_range, ay_range : (lo, hi), optional
        Keep the part of the branches inside these ranges [rad], [m/s²].

    Returns
    -------
    EquilibriumBranches
        ``status`` −1 when no branch is found; ``settings`` and ``config_toml`` record the inputs.

    Raises
    ------
    ConfigError
        For an unknown ``parameter`` (:func:`check_parameter`), ``vx`` without two speeds > 0
        (:func:`check_speeds`), ``alpha_max`` outside (0, π/2] (:func:`check_alpha_max`), a
        steering outside ±π/2 rad or ``n`` outside [11, 100001].
    """
    import tomli_w


    check_parameter(parameter)
    delta1, delta2 = check_key(delta1, "input.delta1", "delta1"), check_key(delta2, "input.delta2", "delta2")
    if parameter == "vx":
        vals = check_speeds(values)
        settings = {"values": vals.tolist(), "delta1": float(delta1), "delta2": float(delta2)}
        br = _in_speed(model.params, vals, (float(delta1), float(delta2)))
    else:
        alpha_max = check_alpha_max(alpha_max)
        n = int(check_number(n, "n", lo=11, hi=100001, integer=True))
        settings = {"alpha_max": alpha_max, "n": n, "delta2": float(delta2)}
        settings.update({k: [float(x) for x in v] for k, v in (("delta1_range", delta1_range),
                                                                 ("ay_range", ay_range)) if v is not None})
        br = _in_slip(model, alpha_max, n, float(delta2), delta1_range, ay_range)
    folds = _folds(br, model if parameter != "vx" else None, float(delta2))
    msg = (f"{len(br)} branch{'' if len(br) == 1 else 'es'}, {len(folds)} change{'' if len(folds) == 1 else 's'} "
           f"of type along {'it' if len(br) == 1 else 'them'}")
    return EquilibriumBranches(parameter, tuple(br), folds, settings=settings,
                               config_toml=tomli_w.dumps(toml_clean(params_to_dict(model.params))),
                               status=0 if br else -1, message=msg if br else "no branch found")
