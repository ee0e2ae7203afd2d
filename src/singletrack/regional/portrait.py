r"""Phase portraits in the β–r plane: trajectories, equilibria by type, separatrices.

:func:`phase_portrait` collects, for the configured loop (open loop, or the state feedback
``eq:controlLwX`` with its delay and saturation):

* **trajectories** of the reduced model (scheme ``quasi-static``) and of the full ODE-PDE (the
  default scheme, ``initial.z`` steady unless given) from initial states on the border of the
  box and on a few interior points, all through :func:`singletrack.simulation.simulate`;
* the **equilibria**, typed (:func:`singletrack.regional.search.equilibria` in open loop; in
  closed loop the equilibria of the delay-free reduced loop with saturation, found by Newton
  from seeds on a grid and typed by their Jacobian);
* the **separatrices**: the stable manifolds of the saddles of the reduced model, by backward
  integration (:func:`scipy.integrate.solve_ivp`, DOP853) of the reduced vector field from
  :math:`X_s \pm \epsilon v_s` (:math:`v_s` the stable eigenvector), until they leave the box
  enlarged by 50 % or after ``t_back``. With a delay the separatrices are those of the
  delay-free loop (a planar picture of an infinite-dimensional system): the figure says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_key, check_number
from ..errors import ConfigError
from ..model import SingleTrack
from ..protocol import GriddedResult, tree_from_dataset, tree_to_dataset
from ..simulation import simulate
from ._outcome import Outcome
from .attraction import PAPER_X0, _config_of
from .manifolds import closed_loop_equilibria, reduced_field, saddle_manifolds
from .search import equilibria

__all__ = ["phase_portrait", "PhasePortrait", "reduced_field"]


@dataclass(frozen=True)
class PhasePortrait(Outcome, GriddedResult):
    """The data of a β–r phase portrait (plotted by :func:`singletrack.plotting.phase.plot_phase`).

    Attributes
    ----------
    box : dict
        ``beta`` [rad] and ``r`` [rad/s] ranges.
    equilibria : list of dict
        ``beta``, ``r``, ``type``, ``eigenvalues``.
    reduced, full : list of dict
        Trajectories: ``t`` [s], ``beta``, ``r``, ``x0``, ``status``, ``message``.
    separatrices : list of dict
        ``beta``, ``r`` arrays of each branch of each saddle's stable manifold.
    loop : dict
        ``gain``, ``delay``, ``saturation``, ``delta``.
    status, message
    unstable_manifolds : list of dict
        ``beta``, ``r`` arrays of each branch of each saddle's unstable manifold (forward in time
        from the saddle, until it leaves the enlarged box or ``t_back``), ``saddle``.
    """

    box: dict
    equilibria: list
    reduced: list
    full: list
    separatrices: list
    loop: dict
    unstable_manifolds: list = field(default_factory=list)

    def _payload(self) -> dict:
        return {"status": self.status, "message": self.message, "box": self.box, "loop": self.loop,
                "equilibria": self.equilibria, "reduced": self.reduced, "full": self.full,
                "separatrices": self.separatrices, "unstable_manifolds": self.unstable_manifolds,
                "extra": dict(self.extra)}

    def summary(self) -> dict:
        """What a person reads: everything but the samples of the curves (``phase.json`` of the CLI).

        Each trajectory keeps ``x0``, ``status``, ``message``, its number of ``samples``, its
        last time ``t_end`` [s] and last state ``end`` (β [rad], r [rad/s]); each manifold branch
        its ``samples`` and ``end``. The curves themselves are in the file of :meth:`save`.
        """
        def curve(c: dict) -> dict:
            beta, r = np.asarray(c["beta"]), np.asarray(c["r"])
            out = {k: v for k, v in c.items() if k not in ("t", "beta", "r")}
            out["samples"] = int(beta.size)
            out["end"] = [float(beta[-1]), float(r[-1])] if beta.size else None
            if "t" in c:
                out["t_end"] = float(np.asarray(c["t"])[-1]) if beta.size else None
            return out

        out = dict(self._payload())
        for key in ("reduced", "full", "separatrices", "unstable_manifolds"):
            out[key] = [curve(c) for c in out[key]]
        out["curves_file"] = "the trajectories and manifolds sample by sample: PhasePortrait.save / phase.nc"
        return out

    def to_xarray(self):
        """One dataset holding the whole portrait, every curve sample by sample
        (:func:`singletrack.protocol.tree_to_dataset`)."""
        tree = {k: v for k, v in self._payload().items() if k not in ("status", "message")}
        return tree_to_dataset(tree, {"title": "singletrack phase portrait", "status": int(self.status),
                                      "message": self.message})

    @classmethod
    def from_xarray(cls, ds) -> "PhasePortrait":
        """The inverse of :meth:`to_xarray`."""
        t = tree_from_dataset(ds)
        return cls(t["box"], t["equilibria"], t["reduced"], t["full"], t["separatrices"], t["loop"],
                   t["unstable_manifolds"], status=int(ds.attrs["status"]), message=str(ds.attrs["message"]),
                   extra=t["extra"])


def _range(v, path):
    try:
        lo, hi = (float(x) for x in v)
    except (TypeError, ValueError):
        raise ConfigError(path, v, "a range (lo, hi) of finite numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ConfigError(path, list(v), "a range (lo, hi) of finite numbers with lo < hi",
                          "The range is empty or inverted.")
    return lo, hi


def phase_portrait(cfg=None, *, beta=(-0.1, 0.1), r=(-0.3, 0.3), n: int = 8, t_end: float = 6.0, gain=None,
                   delay: float = 0.0, saturation=None, delta=(0.0, 0.0), full: bool = True, z0="steady",
                   t_back: float = 30.0, starts=None) -> PhasePortrait:
    """Phase portrait of the reduced and the full model in the β–r plane (module docstring).

    Parameters
    ----------
    cfg : Config, Params, SingleTrack, path or None
    beta, r : (lo, hi)
        The box [rad], [rad/s].
    n : int
        Initial states per side of the box border (4n − 4 in all, plus the paper's X0 when it
        lies in the box), unless ``starts`` gives them.
    t_end : float
        Horizon of the trajectories [s].
    gain, delay, saturation : optional
        Closed loop (``eq:controlLwX``); None: open loop.
    delta : (δ1, δ2)
        Constant steering [rad].
    full : bool
        Also the full ODE-PDE trajectories.
    z0 : "steady" or (z1, z2)
        Initial bristle state of the full model.
    t_back : float
        Longest backward integration of a separatrix [s].
    starts : array (k, 2), optional
        Initial states instead of the border points.
    """

    cfg = _config_of(cfg)
    model = SingleTrack(cfg.params)
    bb, rb = _range(beta, "beta"), _range(r, "r")
    t_end = check_key(t_end, "simulation.t_end", "t_end")
    n = int(check_number(n, "n", lo=2, hi=100, integer=True))
    d = np.asarray(delta, dtype=float)
    sat = None if saturation in (None, "none", 0, 0.0) else float(saturation)
    if starts is None:
        bs, rs = np.linspace(*bb, n), np.linspace(*rb, n)
        pts = [(b, rb[0]) for b in bs] + [(b, rb[1]) for b in bs] + [(bb[0], q) for q in rs[1:-1]] + \
              [(bb[1], q) for q in rs[1:-1]]
        if bb[0] <= PAPER_X0[0] <= bb[1] and rb[0] <= PAPER_X0[1] <= rb[1]:
            pts.append(PAPER_X0)
    else:
        pts = [tuple(map(float, p)) for p in np.asarray(starts, dtype=float).reshape(-1, 2)]
    x_star = np.zeros(2)
    if gain is None:

        E = equilibria(model, d, spectra=False)
        eqs = [{"beta": float(p.X[0]), "r": float(p.X[1]), "type": p.type, "jacobian": p.jacobian} for p in E]
        if len(E):
            st = E.of_type("stable") or list(E)
            x_star = min(st, key=lambda p: float(np.linalg.norm(p.X))).X
    else:
        if np.any(d != 0):

            E = equilibria(model, d, spectra=False)
            if len(E):
                st = E.of_type("stable") or list(E)
                x_star = min(st, key=lambda p: float(np.linalg.norm(p.X))).X
        eqs = closed_loop_equilibria(model, (bb, rb), d, gain, x_star, sat)
    seps = saddle_manifolds(model, eqs, (bb, rb), d, gain, x_star, sat, t_back)
    unstable = saddle_manifolds(model, eqs, (bb, rb), d, gain, x_star, sat, t_back, stable=False)
    bounds = (max(1.5, 3 * max(abs(bb[0]), abs(bb[1]))), max(20.0, 3 * max(abs(rb[0]), abs(rb[1]))), 50.0)
    common = dict(t_end=t_end, inputs=tuple(d), output_dt=min(0.002, t_end / 50), bounds=bounds,
                  x_star=x_star)
    if gain is not None:
        common.update(gain=np.asarray(gain, float), delay=delay)
    common["saturation"] = "none" if sat is None else sat
    red, fl = [], []
    for p in pts:
        res = simulate(model, scheme="quasi-static", x0=p, **common)
        red.append({"t": res.t, "beta": res.X[:, 0], "r": res.X[:, 1], "x0": list(p), "status": res.status,
                    "message": res.message})
        if full:
            res = simulate(model, x0=p, z0=z0, **common)
            fl.append({"t": res.t, "beta": res.X[:, 0], "r": res.X[:, 1], "x0": list(p), "status": res.status,
                       "message": res.message})
    loop = {"gain": None if gain is None else np.asarray(gain, float).tolist(),
            "delay": float(delay) if gain is not None else 0.0, "saturation": sat, "delta": d.tolist(),
            "vx": model.params.vehicle.vx}
    eq_out = [{"beta": e["beta"], "r": e["r"], "type": e["type"],
               "eigenvalues": [[float(v.real), float(v.imag)] for v in np.linalg.eigvals(e["jacobian"])]}
              for e in eqs]
    note = ""
    if gain is not None and delay > 0:
        note = "separatrices and equilibrium types of the delay-free reduced loop"
    return PhasePortrait({"beta": list(bb), "r": list(rb)}, eq_out, red, fl, seps, loop,
                         message="ok" + (f"; {note}" if note else ""),
                         extra={"note": note, "paper_x0": list(PAPER_X0)}, unstable_manifolds=unstable)
