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
from dataclasses import dataclass

import numpy as np
from scipy import optimize
from scipy.integrate import solve_ivp

from ..checks import check_key, check_number
from ..control.laws import feedback_law
from ..errors import ConfigError
from ..model import SingleTrack
from ..reduced import reduced_rhs
from ..simulation import simulate
from ._outcome import Outcome
from .attraction import PAPER_X0, _config_of
from .search import equilibria, planar_type

__all__ = ["phase_portrait", "PhasePortrait", "reduced_field"]


def reduced_field(model: SingleTrack, X, delta=(0.0, 0.0), gain=None, x_star=(0.0, 0.0), saturation=None):
    """The delay-free reduced vector field ``eq:X_deltaRed0`` of the loop at states X (..., 2) (tabulated F̂).

    :func:`singletrack.reduced.reduced_rhs` (``force="table"``) under the law
    :func:`singletrack.control.laws.feedback_law` ``(delta, gain, X, x_star, saturation)``; a
    batch gives exactly the values of single states.
    """
    return reduced_rhs(model, X, feedback_law(delta, gain, X, x_star, saturation), force="table")


@dataclass(frozen=True)
class PhasePortrait(Outcome):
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
    """

    box: dict
    equilibria: list
    reduced: list
    full: list
    separatrices: list
    loop: dict

    def to_dict(self) -> dict:
        def tr(d):
            return {k: (np.asarray(v).tolist() if isinstance(v, np.ndarray) else v) for k, v in d.items()}

        return {"status": self.status, "message": self.message, "box": self.box, "loop": self.loop,
                "equilibria": self.equilibria, "reduced": [tr(d) for d in self.reduced],
                "full": [tr(d) for d in self.full], "separatrices": [tr(d) for d in self.separatrices],
                "extra": dict(self.extra)}


def _range(v, path):
    try:
        lo, hi = (float(x) for x in v)
    except (TypeError, ValueError):
        raise ConfigError(path, v, "a range (lo, hi) of finite numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ConfigError(path, list(v), "a range (lo, hi) of finite numbers with lo < hi",
                          "The range is empty or inverted.")
    return lo, hi


def _closed_loop_equilibria(model, box, delta, gain, x_star, saturation):
    (b0, b1), (r0, r1) = box
    seeds = [(b, r) for b in np.linspace(b0, b1, 9) for r in np.linspace(r0, r1, 9)]
    found = []
    for s in seeds:
        sol = optimize.root(lambda X: reduced_field(model, X, delta, gain, x_star, saturation), s, method="hybr",
                            tol=1e-13)
        if not sol.success or np.linalg.norm(reduced_field(model, sol.x, delta, gain, x_star, saturation)) > 1e-7:
            continue
        if not (b0 - 0.5 * (b1 - b0) <= sol.x[0] <= b1 + 0.5 * (b1 - b0)):
            continue
        if any(np.allclose(sol.x, q, atol=1e-8) for q in found):
            continue
        found.append(sol.x)
    out = []
    for x in found:
        h = 1e-7
        J = np.column_stack([(reduced_field(model, x + h * e, delta, gain, x_star, saturation)
                              - reduced_field(model, x - h * e, delta, gain, x_star, saturation)) / (2 * h)
                             for e in np.eye(2)])
        ev = np.linalg.eigvals(J)
        out.append({"beta": float(x[0]), "r": float(x[1]), "type": planar_type(ev), "jacobian": J})
    return out


def _separatrices(model, eqs, box, delta, gain, x_star, saturation, t_back, eps=1e-6):
    (b0, b1), (r0, r1) = box
    wb, wr = b1 - b0, r1 - r0
    lo = np.array([b0 - 0.5 * wb, r0 - 0.5 * wr])
    hi = np.array([b1 + 0.5 * wb, r1 + 0.5 * wr])
    scale = np.array([wb, wr])
    out = []
    for e in eqs:
        if e["type"] != "saddle":
            continue
        J = e["jacobian"]
        ev, V = np.linalg.eig(J)
        k = int(np.argmin(ev.real))
        v = np.real(V[:, k]) * scale
        v /= np.linalg.norm(v / scale)
        xs = np.array([e["beta"], e["r"]])

        def back(t, X):
            return -reduced_field(model, X, delta, gain, x_star, saturation)

        def leave(t, X):
            return float(np.min(np.concatenate([X - lo, hi - X])))

        leave.terminal = True
        for sgn in (1.0, -1.0):
            sol = solve_ivp(back, (0.0, t_back), xs + sgn * eps * v, method="DOP853", rtol=1e-9, atol=1e-12,
                            events=leave, dense_output=True)
            y = sol.sol(np.linspace(0.0, sol.t[-1], 400))
            out.append({"beta": np.concatenate([[xs[0]], y[0]]), "r": np.concatenate([[xs[1]], y[1]]),
                        "saddle": [float(xs[0]), float(xs[1])]})
    return out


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
        eqs = _closed_loop_equilibria(model, (bb, rb), d, gain, x_star, sat)
    seps = _separatrices(model, eqs, (bb, rb), d, gain, x_star, sat, t_back)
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
                         extra={"note": note, "paper_x0": list(PAPER_X0)})
