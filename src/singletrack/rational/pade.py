r"""The closed loop with the input delay: a rational model of it against a Padé approximation of the delay.

What a control engineer does without the exact loop: take a finite-order plant, replace
e^{−sδ_U} in the feedback U = U_ol + F X(t − δ_U) (``eq:controlLwX``) by a
Padé approximant P_q(s) of order q, and close the loop. `pade_comparison` does that
with the certified open-loop model of `singletrack.rational.build.rational_model` as the plant
(so the plant error is at most the tolerance) and q chosen so that the closed loop has the same
number of states as the certified closed-loop model, and measures both against the exact
closed-loop response (`singletrack.response.frequency.evaluate_response`) on the band.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError
from ..linearization import linearize
from ..model import SingleTrack
from ..params import Params
from ..protocol import Result
from ..response.frequency import INPUTS, evaluate_response
from .build import RationalModel, rational_model

__all__ = ["PadeComparison", "pade_comparison", "pade_statespace", "close_with_pade"]


def pade_statespace(delay: float, q: int):
    """Real (A, b, c, d) of the order-q Padé approximant of e^{-sδ} (python-control's ``pade``)."""
    import control

    num, den = control.pade(delay, q)
    ss = control.tf2ss(control.tf(num, den))
    return np.asarray(ss.A), np.asarray(ss.B)[:, 0], np.asarray(ss.C)[0], float(np.asarray(ss.D)[0, 0])


def close_with_pade(plant: RationalModel, gain, delay: float, q: int):
    r"""(A, B, C, D) of the plant with U = U_ol + P_q(s) F [β, r]ᵀ.

    The plant must have ``beta`` and ``r`` among its outputs and every input the gain feeds.
    Each fed-back input gets its own order-q Padé block; outputs and inputs are the plant's.
    """
    F = np.asarray(gain, dtype=float)
    ib, ir = plant.outputs.index("beta"), plant.outputs.index("r")
    Cx = plant.C[[ib, ir]]
    if np.any(plant.D[[ib, ir]] != 0):
        raise ConfigError("plant", "D", "strictly proper β and r")
    rows = [INPUTS.index(i) for i in plant.inputs]
    fed = [j for j, l in enumerate(rows) if np.any(F[l] != 0)]
    Ap, bp, cp, dp = pade_statespace(delay, q)
    n, k = plant.order, Ap.shape[0]
    N = n + k * len(fed)
    A = np.zeros((N, N))
    A[:n, :n] = plant.A
    C = np.zeros((plant.C.shape[0], N))
    C[:, :n] = plant.C
    for b, j in enumerate(fed):
        v = F[rows[j]] @ Cx                                   # the fed-back signal, v = F_j [β, r]
        sl = slice(n + b * k, n + (b + 1) * k)
        A[:n, :n] += np.outer(plant.B[:, j], dp * v)
        A[:n, sl] += np.outer(plant.B[:, j], cp)
        A[sl, :n] = np.outer(bp, v)
        A[sl, sl] = Ap
        C[:, :n] += np.outer(plant.D[:, j], dp * v)
        C[:, sl] += np.outer(plant.D[:, j], cp)
    B = np.zeros((N, len(plant.inputs)))
    B[:n] = plant.B
    return A, B, C, plant.D.copy()


def _response(A, B, C, D, omega):
    s = 1j * omega
    lam, V = np.linalg.eig(A)
    CV, VB = C @ V, np.linalg.solve(V, B)
    G = 1.0 / (s[None, :] - lam[:, None])
    return np.array([[(CV[c] * VB[:, j]) @ G + D[c, j] for j in range(B.shape[1])] for c in range(C.shape[0])])


@dataclass(frozen=True)
class PadeComparison(Result):
    """The certified closed-loop model against the Padé-closed loop of the same order.

    Attributes
    ----------
    rational : RationalModel
        The certified model of the exact closed loop.
    plant : RationalModel
        The certified open-loop model closed through the Padé approximant.
    pade_order : int
        q of the Padé approximant per fed-back input (the equal-order choice).
    orders : dict
        ``{"rational": n, "pade": n}`` states of the two closed-loop models.
    errors : dict
        ``{"rational" | "pade": {channel: max |H − Ĥ| / sup |H|}}`` sampled on ``n_check``
        frequencies over [0, ω_max] (the rational model's certified bounds are in ``rational``).
    sweep : list of dict
        ``{"q", "order", "error"}`` for the Padé loop over several q (the largest channel error).
    """

    rational: RationalModel
    plant: RationalModel
    pade_order: int
    orders: dict
    errors: dict
    sweep: list
    omega_max: float
    n_check: int
    extra: dict = field(default_factory=dict)

    def _payload(self) -> dict:
        return {"rational": {"order": self.rational.order, "error_bound": self.rational.error_bound,
                             "channel_bounds": self.rational.channel_bounds},
                "plant": {"order": self.plant.order, "error_bound": self.plant.error_bound},
                "pade_order": self.pade_order, "orders": self.orders, "errors": self.errors, "sweep": self.sweep,
                "omega_max": self.omega_max, "n_check": self.n_check, "gain": self.rational.gain,
                "delay": self.rational.delay, "vx": self.rational.vx}


def pade_comparison(model, equilibrium=None, *, gain, delay: float, omega_max: float, tol: float = 1e-4,
                    outputs=("beta", "r", "ay"), n_check: int = 10_000, sweep=(1, 2, 3, 4, 6, 8)) -> PadeComparison:
    """The rational model of the exact delayed closed loop against the Padé-closed plant (module docstring).

    Parameters
    ----------
    model : SingleTrack or Params
    gain : array_like (2, 2)
        State feedback F of ``eq:controlLwX``.
    delay : float
        Input delay δ_U > 0 [s].
    omega_max, tol, outputs :
        As `singletrack.rational.build.rational_model` (input δ1).
    n_check : int
        Uniform frequencies on [0, ω_max] for the sampled errors.
    sweep : sequence of int
        Padé orders of the extra comparison rows.
    """
    if isinstance(model, Params):
        model = SingleTrack(model)
    if not delay or delay <= 0:
        raise ConfigError("delay", delay, "a delay δ_U > 0 [s] (the comparison is about the delay)")
    outputs = tuple(outputs)
    cl = rational_model(model, equilibrium, gain=gain, delay=delay, outputs=outputs, omega_max=omega_max, tol=tol)
    F = np.asarray(cl.gain)
    ins = ("delta1",) + (("delta2",) if np.any(F[1] != 0) else ())
    pouts = tuple(dict.fromkeys(("beta", "r") + outputs))
    plant = rational_model(model, equilibrium, inputs=ins, outputs=pouts, omega_max=omega_max, tol=tol)
    nfed = int(sum(np.any(F[INPUTS.index(i)] != 0) for i in ins))
    q = max(1, (cl.order - plant.order) // max(nfed, 1))
    lin = linearize(model, equilibrium, gain=F, delay=delay)
    w = np.linspace(0.0, omega_max, int(n_check))
    y = evaluate_response(lin, 1j * w)
    ex = np.array([y[o][0] for o in outputs])
    peaks = np.max(np.abs(ex), axis=1)
    h_cl = cl.evaluate(w)[:, 0, :]

    def errs(h):
        return {f"{o}/delta1": float(np.max(np.abs(ex[c] - h[c])) / peaks[c]) for c, o in enumerate(outputs)}

    def pade_loop(qq):
        A, B, C, D = close_with_pade(plant, F, delay, qq)
        h = _response(A, B, C, D, w)
        return A.shape[0], np.array([h[pouts.index(o), 0] for o in outputs])

    n_p, h_p = pade_loop(q)
    rows = []
    for qq in sorted(set(int(v) for v in sweep) | {q}):
        n_q, h_q = pade_loop(qq)
        rows.append({"q": qq, "order": n_q, "error": max(errs(h_q).values())})
    ok = cl.success and plant.success
    msg = (f"closed loop at δ_U = {delay:g} s: rational order {cl.order}, max error {max(errs(h_cl).values()):.3g}; "
           f"Padé (q = {q}) order {n_p}, max error {max(errs(h_p).values()):.3g}")
    return PadeComparison(rational=cl, plant=plant, pade_order=q, orders={"rational": cl.order, "pade": n_p},
                          errors={"rational": errs(h_cl), "pade": errs(h_p)}, sweep=rows, omega_max=float(omega_max),
                          n_check=int(n_check), status=0 if ok else -1,
                          message=msg if ok else f"a certified model failed: {cl.message}; {plant.message}")
