r"""Spectrum of the observer-based loop on the full ODE-PDE (``docs/observer.md``).

The plant is the linearized ODE-PDE (:mod:`singletrack.linearization`) in open loop, driven by
the steering deviation :math:`\delta U`; the controller is the finite-dimensional observer of
:mod:`singletrack.control.observer` with the delayed feedback of its estimate,

.. math::

    \dot{\hat x} = (\tilde A_1 - LC_y)\hat x + (\tilde G_1 - LD_y)\,\delta U + L\,y, \qquad
    \delta U(t) = F\hat x(t - \delta_U),

where y is the *exact* output of the full model: :math:`\delta r` or
:math:`\delta a_y = -(\delta F_1 + \delta F_2)/m` with the forces of the PDE state (``eq:Fi``).

**Route 1** (:meth:`ObservedLoop.matrix`): the Chebyshev collocation matrix of the open-loop
plant (:func:`~singletrack.spectra.collocation.collocation_matrix`), its input columns, the
output rows read off the same per-axle rows, the two observer states, and a Chebyshev delay
line that carries :math:`\hat x` (not X: the delay acts on the command).

**Route 2** (:meth:`ObservedLoop.chi`): eliminating the tire PDEs by their Laplace transform
(:func:`~singletrack.spectra.characteristic.axle_terms`: :math:`D_i\,\delta\hat F_i = \hat H_i\,
\delta\hat\alpha_i`) leaves six linear equations in :math:`(\delta X, \delta F, \hat x)`, with
:math:`K = Fe^{-s\delta_U}`:

.. math::

    \mathcal M(s) = \begin{pmatrix}
        sI - A_1 & -G_1 & 0 \\
        -\operatorname{diag}(\hat H)A_2 & \operatorname{diag}(D) & -\operatorname{diag}(\hat H)G_2K \\
        -LC_X & -LC_F & sI - (\tilde A_1 - LC_y) - (\tilde G_1 - LD_y)K
    \end{pmatrix},

:math:`y = C_X\delta X + C_F\delta F`. Its determinant is entire and equals
:math:`D_1D_2\,\Delta_{ol}(s)\det\bigl(sI - (\tilde A_1 - LC_y) - (\tilde G_1 - LD_y)K - LP(s)K\bigr)`
(Schur complement), :math:`P(s)` the exact plant transfer u → y; its zeros are the eigenvalues.
It is quadratic in the delay factor :math:`z = e^{-s\delta_U}` (z enters the two :math:`\hat x`
columns only), which the delay margin uses. It grows as :math:`s^4`; the argument-principle
certificate counts the zeros of :math:`\det\mathcal M(s)/(s + \omega_0)^2`, whose double pole lies
left of the counting line.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..control.observer import ObserverDesign, output_split
from ..errors import ConfigError
from ..linearization import LinearizedSystem
from .characteristic import axle_terms
from .chebyshev import cheb_grid
from .collocation import _auto_m, _auto_n, plant_io
from .kernels import ObservedBlock, nb_observed_core
from .verdicts import verdict_of

__all__ = ["ObservedLoop", "observed_loop", "separation_prediction", "COMPILED_STATUS", "LoopMatrices",
           "balance_forces"]


#: route-1 eigenvalues (Im ≥ 0, rightmost first) that seed the compiled route's second try
_CHEB_SEEDS = 8
#: status of `ObservedLoop.rightmost_compiled` → its message (the codes of ``nb_find_rightmost``)
COMPILED_STATUS = {0: "certified (compiled route)", 1: "an argument-principle sweep was inconclusive",
                   2: "the argument principle finds roots right of the best one that no sweep seed reached",
                   3: "no seed converged under Newton on det M"}


def separation_prediction(lin: LinearizedSystem, obs) -> np.ndarray:
    r"""The reduced prediction :math:`\mathrm{eig}(\tilde A_1 + \tilde G_1F) \cup \mathrm{eig}(\tilde A_1 - LC_y)`.

    The separation principle of the reduced observer-based loop (delay ignored, as for
    :meth:`~singletrack.linearization.LinearizedSystem.reduced_matrix`).
    """
    ev = np.concatenate([np.linalg.eigvals(obs.A + obs.B @ lin.gain), np.linalg.eigvals(obs.error_matrix)])
    return ev[np.lexsort((-ev.imag, -ev.real))]


def balance_forces(M, axles) -> np.ndarray:
    """Balance the force unknowns of a loop matrix 𝓜 (n, k, k) in place: columns 2, 3 × C̃_i and their
    rows ÷ C̃_i (the determinant is unchanged); returns the factors (1 where C̃_i is 0 or not finite)."""
    c = np.array([abs(ax.C) if np.isfinite(ax.C) and ax.C != 0 else 1.0 for ax in axles])
    for i in range(2):
        M[:, :, 2 + i] *= c[i]
        M[:, 2 + i, :] /= c[i]
    return c


class LoopMatrices:
    """What a loop with a route-1 ``matrix(n, m)`` and a route-2 ``system_matrix(s, D, H, z)`` offers:
    its discrete eigenvalues, the entire characteristic function det 𝓜 and its quadratic in z
    (the observer-based loop, and any LTI controller's, `singletrack.spectra.dynamic`)."""

    def plant_rows(self, s, D, H, size: int):
        r"""𝓜 (n, size, size) with the plant's rows filled, and diag(Ĥ) (n, 2, 2).

        Rows 0–1: :math:`(sI - A_1)\delta X - G_1\delta F`; rows 2–3 without the steering:
        :math:`D_i\delta F_i - \hat H_i(A_2\delta X)_i`. The loop adds its steering and its own rows.
        """
        lin = self.lin
        M = np.zeros(s.shape + (size, size), dtype=complex)
        M[:, 0:2, 0:2] = s[:, None, None] * np.eye(2) - lin.A1
        M[:, 0:2, 2:4] = -lin.G1
        Hd = np.zeros(s.shape + (2, 2), dtype=complex)
        Hd[:, 0, 0], Hd[:, 1, 1] = H
        M[:, 2:4, 0:2] = -Hd @ lin.A2
        M[:, 2, 2], M[:, 3, 3] = D
        return M, Hd

    def discrete_eigenvalues(self, n: int, m: int | None = None) -> np.ndarray:
        """Eigenvalues of ``matrix``, rightmost first."""
        ev = np.linalg.eigvals(self.matrix(n, m))
        return ev[np.lexsort((-ev.imag, -ev.real))]

    def chi(self, s, z=None):
        r"""The entire characteristic function :math:`\det\mathcal M(s)`; ``z`` replaces the delay factor."""
        s = np.asarray(s, dtype=complex)
        shape = s.shape
        s = s.ravel()
        (D1, _, H1), (D2, _, H2) = (axle_terms(ax, s) for ax in self.lin.axles)
        M, _ = self.system_matrix(s, (D1, D2), (H1, H2), z)
        return np.linalg.det(M).reshape(shape)

    def delay_polynomial(self, s):
        r"""Coefficients :math:`(c_0, c_1, c_2)` with :math:`\det\mathcal M(s; z) = c_0 + c_1z + c_2z^2`."""
        s = np.asarray(s, dtype=complex)
        p0 = self.chi(s, np.zeros_like(s))
        p1 = self.chi(s, np.ones_like(s))
        pm = self.chi(s, -np.ones_like(s))
        return p0, 0.5 * (p1 - pm), 0.5 * (p1 + pm) - p0


@dataclass(frozen=True, eq=False)
class ObservedLoop(LoopMatrices):
    """The full linearized ODE-PDE with an observer-based delayed feedback (module docstring).

    Attributes
    ----------
    lin : LinearizedSystem
        The plant with the state-feedback gain F and the delay δ_U it is to use.
    observer : ObserverDesign
    """

    lin: LinearizedSystem
    observer: object
    _cache: dict = field(default_factory=dict, repr=False)

    # --- plant output in the full model -----------------------------------------------------

    def _output_split(self):
        r"""(C_X, C_F): y = C_X δX + C_F δF on the full model (per output row)."""

        return output_split(self.observer.outputs, self.lin.model.params.vehicle.m)

    @property
    def delayed(self) -> bool:
        return self.lin.delayed

    @property
    def delay(self) -> float:
        """δ_U [s]."""
        return self.lin.delay

    # --- route 1 --------------------------------------------------------------------------

    def matrix(self, n: int, m: int | None = None) -> np.ndarray:
        r"""Route-1 matrix. State: :math:`[\delta X, z_1, z_2, \hat x, w_{\hat\beta}(\theta), w_{\hat r}(\theta)]`."""
        lin, ob = self.lin, self.observer
        delayed = self.delayed
        m = (int(m) if m is not None else int(n)) if delayed else 0
        n = int(n)
        CX, CF = self._output_split()
        Apl, Bpl, Cp, Dp = plant_io(lin, CX, CF, n)
        npl = Apl.shape[0]
        size = npl + 2 + 2 * m
        A = np.zeros((size, size))
        ix = slice(npl, npl + 2)
        S = np.zeros((2, size))  # the delayed estimate x̂(t − δ_U)
        if m:
            for j in range(2):
                S[j, npl + 2 + j * m + m - 1] = 1.0
        else:
            S[:, ix] = np.eye(2)
        U = lin.gain @ S  # δU = F x̂(t − δ_U)
        A[:npl, :npl] = Apl
        A[:npl] += Bpl @ U
        L = ob.L
        A[ix, ix] += ob.A - L @ ob.C
        A[ix] += (ob.B - L @ ob.D) @ U + L @ Dp @ U
        A[ix, :npl] += L @ Cp
        if m:
            Dm = cheb_grid(m).D
            d = lin.delay
            for j in range(2):
                off = npl + 2 + j * m
                A[off:off + m, off:off + m] += -Dm[1:, 1:] / d
                A[off:off + m, npl + j] += -Dm[1:, 0] / d
        return A

    # --- route 2 --------------------------------------------------------------------------

    def system_matrix(self, s, D, H, z=None):
        r"""The matrix :math:`\mathcal M(s)` (module docstring) at the points ``s``, forces balanced by C̃.

        Parameters
        ----------
        s : ndarray (n,) complex
        D, H : sequences of two arrays (n,)
            Per axle, the force's coefficient on the diagonal and the slip's gain: ``D_i`` and
            :math:`\hat H_i` for the entire function (:meth:`chi`), or 1 and the tire's transfer
            function :math:`\hat H_i/D_i` for the response (``response.frequency``).
        z : array (n,) complex, optional
            The delay factor (default :math:`e^{-s\delta_U}`).

        Returns
        -------
        M : ndarray (n, 6, 6) complex
            Unknowns :math:`(\delta X, \delta F/\tilde C, \hat x)`: the force columns are
            multiplied and their rows divided by :math:`\tilde C_i` (the determinant is unchanged).
        c : ndarray (2,)
            The balancing :math:`|\tilde C_i|` (1 where it is 0 or not finite).
        """
        lin, ob = self.lin, self.observer
        if z is None:
            z = np.exp(-s * lin.delay) if self.delayed else np.ones_like(s)
        z = np.broadcast_to(np.asarray(z, dtype=complex), s.shape)
        F = lin.gain
        CX, CF = self._output_split()
        L = ob.L
        Ao = ob.A - L @ ob.C
        Bo = ob.B - L @ ob.D
        M, Hd = self.plant_rows(s, D, H, 6)
        eye = np.eye(2)
        K = z[:, None, None] * F
        M[:, 2:4, 4:6] = -Hd @ lin.G2 @ K
        M[:, 4:6, 0:2] = -L @ CX
        M[:, 4:6, 2:4] = -L @ CF
        M[:, 4:6, 4:6] = s[:, None, None] * eye - Ao - Bo @ K
        return M, balance_forces(M, lin.axles)

    def certificate_function(self, sigma: float, scale: float):
        r""":math:`\det\mathcal M(s)/(s + \omega_0)^2`, :math:`\omega_0 = |\sigma| + \text{scale} + 1` (≈ s² at ∞)."""
        w0 = abs(sigma) + scale + 1.0
        return lambda s: self.chi(s) / (np.asarray(s, dtype=complex) + w0) ** 2

    # --- route 2 compiled (the chart's route) ----------------------------------------------

    def block(self) -> ObservedBlock | None:
        """The loop as a parameter block of the compiled kernels (``docs/observer.md``, "The
        chart's compiled route"); None unless both axles have uniform pressure and no ξ-dependent
        forcing (the zero equilibrium α* = 0)."""
        lin, ob = self.lin, self.observer
        if not all(ax.uniform and not ax.forced for ax in lin.axles):
            return None
        co = np.array([[ax.c, ax.a, ax.gP, ax.g1, ax.galpha, ax.FP, ax.F1, ax.Falpha] for ax in lin.axles])
        cbal = np.array([abs(ax.C) if np.isfinite(ax.C) and ax.C != 0 else 1.0 for ax in lin.axles])
        CX, CF = self._output_split()
        L = ob.L
        F = lin.gain
        sep = self.reduced_eigenvalues()
        return ObservedBlock(co=co, cbal=cbal, A1=np.ascontiguousarray(lin.A1, dtype=float),
                             G1=np.ascontiguousarray(lin.G1, dtype=float),
                             A2=np.ascontiguousarray(lin.A2, dtype=float), G2F=lin.G2 @ F, LCX=L @ CX, LCF=L @ CF,
                             Ao=ob.A - L @ ob.C, BoF=(ob.B - L @ ob.D) @ F,
                             delay=float(lin.delay) if self.delayed else 0.0,
                             scale=float(max([1.0, *np.abs(sep)])), work=np.zeros((6, 6), dtype=complex))

    def rightmost_compiled(self, tol: float = 1e-6) -> dict | None:
        r"""The certified rightmost root of det 𝓜 by the compiled route (no collocation matrix).

        Newton from the separation prediction and the compensator's poles eig(A_o + B_oF), then
        argument-principle sweeps of det 𝓜(s)/(s + ω₀)² with a rigorous tail bound, as the
        state-feedback chart cell does (``docs/spectrum.md``, "Chart kernel"). If that leaves
        roots no seed reaches, the rightmost route-1 eigenvalues seed a second search. None
        where [block][singletrack.spectra.observed.ObservedLoop.block] is None.

        Returns
        -------
        dict or None
            ``max_real``, ``max_imag`` [1/s] (Im ≥ 0), ``verdict`` (``unresolved`` unless
            ``status`` is 0), ``status`` (0 certified; 1, 2, 3 of `COMPILED_STATUS`),
            ``message``, ``evaluations`` (of det 𝓜).
        """
        P = self.block()
        if P is None:
            return None
        # seeds: the separation prediction, and the compensator's own poles eig(A_o + B_oF) (where
        # the lagging tire stops feeding the plant back, the compensator runs on its own: the
        # large real roots at low speed, docs/observer.md)
        ev = np.concatenate([self.reduced_eigenvalues(), np.linalg.eigvals(P.Ao + P.BoF)])
        up = ev[ev.imag >= 0]
        # real seeds stay real under Newton; two close real predictions (an observer as fast
        # as the controller) split into a complex pair on the full model, so each real seed
        # is also tried a tenth of its modulus off the axis
        real = up[up.imag == 0]
        seeds = np.ascontiguousarray(np.concatenate([up, real + 0.1j * np.maximum(1.0, np.abs(real))]),
                                     dtype=complex)
        with np.errstate(all="ignore"):
            mr, mi, status, nev = nb_observed_core(seeds, P)
        message = COMPILED_STATUS[int(status)]
        if status != 0:
            # as the state-feedback chart cell does: seeds from a route-1 matrix instead (the
            # rightmost few of one resolution; the certificate decides, not their convergence)
            with np.errstate(all="ignore"):
                ev = self.discrete_eigenvalues(_auto_n(self.lin), _auto_m(self.lin) or None)
                ev = ev[ev.imag >= 0][:_CHEB_SEEDS]
                mr, mi, status, nev2 = nb_observed_core(np.ascontiguousarray(ev, dtype=complex), P)
            nev += nev2
            message = COMPILED_STATUS[int(status)] + (" (Chebyshev seeds)" if status == 0 else "")
        status = int(status)
        return {"max_real": float(mr), "max_imag": float(mi),
                "verdict": verdict_of(float(mr), tol) if status == 0 else "unresolved", "status": status,
                "message": message, "evaluations": int(nev)}

    def with_delay(self, delay: float) -> "ObservedLoop":
        return ObservedLoop(self.lin.with_delay(delay), self.observer)

    # --- the reduced prediction -------------------------------------------------------------

    def reduced_eigenvalues(self) -> np.ndarray:
        """:func:`separation_prediction`."""
        return separation_prediction(self.lin, self.observer)

    def scale(self, ev) -> float:
        """Frequency scale of the loop [rad/s]: the largest of 1, the reduced poles and |λ| of ``ev[:4]``."""
        return float(max([1.0, *np.abs(self.reduced_eigenvalues())] + [abs(e) for e in np.asarray(ev)[:4]]))

    def describe(self) -> dict:
        return {"observer": self.observer.to_dict(),
                "separation_prediction": [[float(e.real), float(e.imag)] for e in self.reduced_eigenvalues()]}


def observed_loop(lin: LinearizedSystem, observer) -> ObservedLoop:
    """The observer-based loop of a closed-loop linearization; ConfigError without a gain."""

    if not isinstance(observer, ObserverDesign):
        raise ConfigError("observer", type(observer).__name__, "a singletrack.control.observer.ObserverDesign")
    if lin.gain is None:
        raise ConfigError("observer", list(observer.outputs), "an observer together with a controller gain",
                          "An observer feeds its estimate to the state-feedback gain F: give [controller] "
                          "gain or poles (or --gain / --poles).")
    return ObservedLoop(lin, observer)
