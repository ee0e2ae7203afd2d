r"""The reduced loop's vector field, its equilibria in closed loop, and the saddles' manifolds.

Shared by the phase portrait (`regional.portrait`) and the basin (`regional.attraction`), which
overlays the separatrices on its map:

* [reduced_field][singletrack.regional.manifolds.reduced_field]: the delay-free reduced vector
  field ``eq:X_deltaRed0`` under the steering law ``eq:controlLwX``;
* [closed_loop_equilibria][singletrack.regional.manifolds.closed_loop_equilibria]: its
  equilibria with saturation, by Newton from seeds on a grid, typed by their Jacobian;
* [saddle_manifolds][singletrack.regional.manifolds.saddle_manifolds]: each saddle's stable
  manifold (the separatrix, backward integration with `scipy.integrate.solve_ivp`, DOP853,
  from :math:`X_s \pm \epsilon v_s`) or unstable manifold (forward), until it leaves the box
  enlarged by 50 % or after ``t_back``;
* [separatrices_of][singletrack.regional.manifolds.separatrices_of]: the separatrices of a loop
  over a box, equilibria included.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize
from scipy.integrate import solve_ivp

from ..control.laws import feedback_law
from ..model import SingleTrack
from ..reduced import reduced_rhs
from .search import equilibria, planar_type

__all__ = ["reduced_field", "closed_loop_equilibria", "saddle_manifolds", "separatrices_of"]


def reduced_field(model: SingleTrack, X, delta=(0.0, 0.0), gain=None, x_star=(0.0, 0.0), saturation=None):
    """The delay-free reduced vector field ``eq:X_deltaRed0`` of the loop at states X (..., 2) (tabulated F̂).

    [reduced_rhs][singletrack.reduced.reduced_rhs] (``force="table"``) under the law
    [feedback_law][singletrack.control.laws.feedback_law] ``(delta, gain, X, x_star, saturation)``; a
    batch gives exactly the values of single states.
    """
    return reduced_rhs(model, X, feedback_law(delta, gain, X, x_star, saturation), force="table")


def closed_loop_equilibria(model, box, delta, gain, x_star, saturation):
    """The equilibria of the delay-free reduced loop near the box ``((β0, β1), (r0, r1))``: Newton
    from a 9 × 9 grid of seeds, each typed by its Jacobian (``beta``, ``r``, ``type``, ``jacobian``)."""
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


def saddle_manifolds(model, eqs, box, delta, gain, x_star, saturation, t_back, eps=1e-6, stable: bool = True):
    """Both branches of each saddle's stable manifold (backward in time from the saddle along the
    stable eigenvector), or with ``stable=False`` of its unstable manifold (forward along the
    unstable eigenvector), until they leave the box enlarged by half its size or ``t_back``."""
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
        k = int(np.argmin(ev.real)) if stable else int(np.argmax(ev.real))
        v = np.real(V[:, k]) * scale
        v /= np.linalg.norm(v / scale)
        xs = np.array([e["beta"], e["r"]])

        if stable:
            def back(t, X):
                return -reduced_field(model, X, delta, gain, x_star, saturation)
        else:
            def back(t, X):
                return reduced_field(model, X, delta, gain, x_star, saturation)

        def leave(t, X):
            return float(np.min(np.concatenate([X - lo, hi - X])))

        leave.terminal = True
        # the unstable branch leaves the saddle as e^{λ_u t}: start it further out and follow it
        # long enough to grow to the box's size (the stable one is unchanged)
        e0 = eps if stable else 1e-4
        t1 = t_back if stable else t_back + 2.0 * math.log(1.0 / e0) / max(float(ev.real[k]), 1e-9)
        for sgn in (1.0, -1.0):
            sol = solve_ivp(back, (0.0, t1), xs + sgn * e0 * v, method="DOP853", rtol=1e-9, atol=1e-12,
                            events=leave, dense_output=True)
            ts = np.linspace(0.0, sol.t[-1], 400)
            if not stable:   # the solver's own steps too: the run across the box is short in time
                ts = np.unique(np.concatenate([ts, sol.t]))
            y = sol.sol(ts)
            out.append({"beta": np.concatenate([[xs[0]], y[0]]), "r": np.concatenate([[xs[1]], y[1]]),
                        "saddle": [float(xs[0]), float(xs[1])]})
    return out


def separatrices_of(model, box, delta=(0.0, 0.0), gain=None, x_star=(0.0, 0.0), saturation=None,
                    t_back: float = 30.0) -> list:
    """The separatrices (the saddles' stable manifolds) of the delay-free reduced loop over ``box``.

    The equilibria as the phase portrait finds them: every equilibrium at the steering ``delta``
    in open loop (`equilibria` of `regional.search`), those of the loop with its
    saturation in closed loop (`closed_loop_equilibria`).

    Returns
    -------
    list of dict
        ``beta`` [rad], ``r`` [rad/s] arrays and ``saddle`` of each branch.
    """
    d = np.asarray(delta, dtype=float)
    if gain is None:
        eqs = [{"beta": float(p.X[0]), "r": float(p.X[1]), "type": p.type, "jacobian": p.jacobian}
               for p in equilibria(model, d, spectra=False)]
    else:
        eqs = closed_loop_equilibria(model, box, d, gain, x_star, saturation)
    return saddle_manifolds(model, eqs, box, d, gain, x_star, saturation, t_back)
