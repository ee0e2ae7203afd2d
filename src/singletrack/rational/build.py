r"""Certified finite-order models of the linearized ODE-PDE: `rational_model` (``docs/rational.md``).

The exact transfer functions of `singletrack.response.frequency` (the full ODE-PDE about an
equilibrium, open or closed loop, with the input delay) are sampled on a certification grid
(`singletrack.rational.bound.sample_grid`), fitted by a real rational function of the
lowest order that meets the tolerance, and the error is certified between the samples
(`singletrack.rational.bound`). The model

* has the exact direct term D (H_i(∞) = F_α,i: β, r are strictly proper;
  a_y and the axle forces carry the direct feed-through of the tire's F_α),
* is stable where the exact loop is (certified by the argument principle on χ), and where it is
  not, holds the exact unstable roots themselves as its unstable poles (same count),
* is real: A, B, C, D real, every complex pole with its conjugate.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_delay, check_gain
from ..config import Config
from ..control.lti import write_statespace
from ..errors import ConfigError
from ..linearization import LinearizedSystem, linearize
from ..model import SingleTrack
from ..params import Params
from ..protocol import ATTR_VERSION, GriddedResult, json_attr, read_json_attr
from ..response.frequency import INPUTS, OUTPUTS, evaluate_response
from ..spectra import count_roots_right, spectrum
from ..spectra.characteristic import characteristic_entire
from ..spectra.chebyshev import cheb_grid
from ..spectra.collocation import axle_rows, collocation_matrix
from ..version import __version__
from .bound import interval_bound, rational_curvature, sample_grid
from .fit import aaa_poles, fit_residues, residues_of, vector_fit

__all__ = ["RationalModel", "rational_model", "METHODS", "direct_terms", "rhp_count", "chebyshev_system",
           "balanced_truncation", "MAX_ORDER"]

#: the fitting methods (``docs/rational.md`` compares them): vector fitting is the default
METHODS = ("vf", "aaa", "balanced")

#: the largest order searched (per input) when no ``max_order`` is given
MAX_ORDER = 80

#: at most this many of the certification grid's frequencies enter the least-squares fits
_FIT_POINTS = 600


def _channel(o, i):
    return f"{o}/{i}"


@dataclass(frozen=True)
class RationalModel(GriddedResult):
    """A certified finite-order model of the exact linearized loop (module docstring).

    Attributes
    ----------
    A, B, C, D : ndarray
        Real state-space matrices: x' = Ax + Bu, y = Cx + Du; u the ``inputs`` [rad], y the
        ``outputs`` (units of `singletrack.response.frequency.OUTPUTS` per rad).
    inputs, outputs : tuple of str
    omega_max : float
        The band [0, ω_max] of the certificate [rad/s].
    tol : float
        The tolerance asked for (relative to each channel's peak).
    channel_bounds : dict
        ``{"output/input": certified sup over 0 ≤ ω ≤ ω_max of |H − Ĥ| / sup |H|}``.
    sampled_errors : dict
        The same ratio's maximum over the certification grid's samples (``grid_points`` of them).
    above_errors : dict
        The ratio's maximum sampled on ω_max ≤ ω ≤ 10 ω_max (not certified: no bound holds there).
    peaks : dict
        Sampled sup |H| per channel (a lower bound of the true sup, so the ratios are upper bounds).
    exact_roots : ndarray complex
        The exact loop's rightmost roots (`singletrack.spectra.spectrum`).
    pole_distance : ndarray
        For each exact root with |λ| ≤ ω_max, the distance to the nearest model pole [1/s].
    rhp_exact, rhp_model : int
        Right-half-plane roots of the exact loop (argument principle on χ, certified) and poles of
        the model.
    method : str
        ``vf`` (vector fitting), ``aaa`` or ``balanced`` (`METHODS`).
    gain, delay, vx : ndarray or None, float, float
        The loop the model is of.
    elapsed : float
        Seconds to build it.
    plot_omega, plot_exact : ndarray
        Log-spaced frequencies to 10 ω_max and the exact response there (channels × ω) for the
        figure; ``grid_omega``, ``grid_error`` the certification grid and the relative error on it.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple
    outputs: tuple
    omega_max: float
    tol: float
    channel_bounds: dict
    sampled_errors: dict
    above_errors: dict
    peaks: dict
    exact_roots: np.ndarray
    pole_distance: np.ndarray
    rhp_exact: int
    rhp_model: int
    method: str
    gain: np.ndarray | None
    delay: float
    vx: float
    elapsed: float = 0.0
    grid_points: int = 0
    plot_omega: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    plot_exact: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), complex), repr=False)
    grid_omega: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    grid_error: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)

    _dict_exclude = ("plot_omega", "plot_exact", "grid_omega", "grid_error")

    @property
    def order(self) -> int:
        """The number of states."""
        return int(self.A.shape[0])

    @property
    def error_bound(self) -> float:
        """The largest certified channel bound (the model's certificate, ≤ ``tol`` on success)."""
        return float(max(self.channel_bounds.values())) if self.channel_bounds else math.nan

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of A, rightmost first."""
        p = np.linalg.eigvals(self.A) if self.order else np.zeros(0, complex)
        return p[np.lexsort((-p.imag, -p.real))]

    @property
    def statespace(self):
        """The model as a python-control ``StateSpace`` (input and output names set)."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, inputs=list(self.inputs), outputs=list(self.outputs))

    def evaluate(self, omega) -> np.ndarray:
        """The model's frequency response at ω [rad/s]: complex (outputs, inputs, len(ω))."""
        s = 1j * np.atleast_1d(np.asarray(omega, dtype=float))
        n = self.order
        out = np.empty((len(self.outputs), len(self.inputs), s.size), dtype=complex)
        if n:
            lam, V = np.linalg.eig(self.A)
            CV, VB = self.C @ V, np.linalg.solve(V, self.B)
            for j in range(len(self.inputs)):
                out[:, j, :] = (CV * VB[:, j][None, :]) @ (1.0 / (s[None, :] - lam[:, None]))
        else:
            out[:] = 0.0
        return out + self.D[:, :, None]

    def _payload(self) -> dict:
        return {"order": self.order, "error_bound": self.error_bound, "omega_max": self.omega_max, "tol": self.tol,
                "inputs": list(self.inputs), "outputs": list(self.outputs), "method": self.method,
                "channel_bounds": self.channel_bounds, "sampled_errors": self.sampled_errors,
                "above_errors": self.above_errors, "peaks": self.peaks, "grid_points": self.grid_points,
                "poles": self.poles, "exact_roots": self.exact_roots, "pole_distance": self.pole_distance,
                "max_pole_distance": float(np.max(self.pole_distance)) if self.pole_distance.size else None,
                "rhp_exact": self.rhp_exact, "rhp_model": self.rhp_model, "gain": self.gain, "delay": self.delay,
                "loop": "open" if self.gain is None else "closed", "vx": self.vx, "elapsed_s": self.elapsed,
                "version": __version__}

    def to_xarray(self):
        """A, B, C, D over (``state``, ``input``, ``output``), the figure's data, the rest as attributes."""
        import xarray as xr

        chans = [_channel(o, i) for i in self.inputs for o in self.outputs]
        return xr.Dataset(
            {"A": (("state", "state_col"), self.A), "B": (("state", "input"), self.B),
             "C": (("output", "state"), self.C), "D": (("output", "input"), self.D),
             "plot_exact_real": (("channel", "plot_omega"), self.plot_exact.real),
             "plot_exact_imag": (("channel", "plot_omega"), self.plot_exact.imag),
             "grid_error": (("channel", "grid_omega"), self.grid_error),
             "exact_roots_real": ("root", self.exact_roots.real), "exact_roots_imag": ("root", self.exact_roots.imag),
             "pole_distance": ("near_root", self.pole_distance)},
            coords={"input": list(self.inputs), "output": list(self.outputs), "channel": chans,
                    "plot_omega": ("plot_omega", self.plot_omega, {"units": "rad/s"}),
                    "grid_omega": ("grid_omega", self.grid_omega, {"units": "rad/s"})},
            attrs={"title": "singletrack certified rational model", ATTR_VERSION: __version__,
                   "omega_max": self.omega_max, "tol": self.tol, "method": self.method,
                   "channel_bounds": json_attr(self.channel_bounds), "sampled_errors": json_attr(self.sampled_errors),
                   "above_errors": json_attr(self.above_errors), "peaks": json_attr(self.peaks),
                   "rhp_exact": self.rhp_exact, "rhp_model": self.rhp_model, "gain": json_attr(self.gain),
                   "delay": self.delay, "vx": self.vx, "elapsed": self.elapsed, "grid_points": self.grid_points,
                   "status": int(self.status), "message": self.message},
        )

    @classmethod
    def from_xarray(cls, ds) -> "RationalModel":
        """The inverse of `to_xarray`."""
        a = ds.attrs
        gain = read_json_attr(a["gain"])
        return cls(A=np.asarray(ds["A"].values, float).reshape(ds.sizes.get("state", 0), -1),
                   B=np.asarray(ds["B"].values, float), C=np.asarray(ds["C"].values, float),
                   D=np.asarray(ds["D"].values, float), inputs=tuple(str(v) for v in ds["input"].values),
                   outputs=tuple(str(v) for v in ds["output"].values), omega_max=float(a["omega_max"]),
                   tol=float(a["tol"]), channel_bounds=read_json_attr(a["channel_bounds"]),
                   sampled_errors=read_json_attr(a["sampled_errors"]), above_errors=read_json_attr(a["above_errors"]),
                   peaks=read_json_attr(a["peaks"]),
                   exact_roots=np.asarray(ds["exact_roots_real"].values)
                   + 1j * np.asarray(ds["exact_roots_imag"].values),
                   pole_distance=np.asarray(ds["pole_distance"].values, float), rhp_exact=int(a["rhp_exact"]),
                   rhp_model=int(a["rhp_model"]), method=str(a["method"]),
                   gain=None if gain is None else np.asarray(gain, float), delay=float(a["delay"]), vx=float(a["vx"]),
                   elapsed=float(a["elapsed"]), grid_points=int(a["grid_points"]),
                   plot_omega=np.asarray(ds["plot_omega"].values, float),
                   plot_exact=np.asarray(ds["plot_exact_real"].values) + 1j * np.asarray(ds["plot_exact_imag"].values),
                   grid_omega=np.asarray(ds["grid_omega"].values, float),
                   grid_error=np.asarray(ds["grid_error"].values, float),
                   status=int(a["status"]), message=str(a["message"]))

    def save_npz(self, path) -> "Path":  # noqa: F821
        """``A, B, C, D`` (real), ``inputs``, ``outputs`` (string arrays), ``omega_max`` and
        ``error_bound`` in one ``.npz``, no pickle (`singletrack.control.lti.write_statespace`)."""
        return write_statespace(path, self.A, self.B, self.C, self.D, self.inputs, self.outputs,
                                omega_max=self.omega_max, error_bound=self.error_bound)

    def save_mat(self, path) -> "Path":  # noqa: F821
        """The same names in a MATLAB ``.mat`` file (``ss(A, B, C, D)``; ``.mat`` appended to another suffix)."""
        from pathlib import Path

        p = Path(path)
        p = p if p.suffix.lower() == ".mat" else p.with_name(p.name + ".mat")
        return write_statespace(p, self.A, self.B, self.C, self.D, self.inputs, self.outputs,
                                omega_max=self.omega_max, error_bound=self.error_bound)


# ------------------------------------------------------------------------------------------
# the pieces
# ------------------------------------------------------------------------------------------


def direct_terms(lin: LinearizedSystem, outputs, inputs) -> np.ndarray:
    r"""The exact direct terms lim_{ω→∞} H(iω) (outputs, inputs).

    H_i(∞) = F_α,i (D → 1, N → g_α, every φ-term → 0), so
    sX → G₁ diag(F_α) G₂ U: β and r are strictly proper,
    a_y → v_x [G₁ diag(F_α) G₂]₀ and F_y → diag(F_α) G₂.
    """
    Fa = np.diag([ax.Falpha for ax in lin.axles])
    vx = lin.model.params.vehicle.vx
    full = {"beta": np.zeros(2), "r": np.zeros(2), "ay": vx * (lin.G1 @ Fa @ lin.G2)[0],
            "Fy1": (Fa @ lin.G2)[0], "Fy2": (Fa @ lin.G2)[1]}
    return np.array([[full[o][l] for l in inputs] for o in outputs], dtype=float)


def _scale_of(lin):
    red = np.linalg.eigvals(lin.reduced_matrix())
    return float(max([1.0, *np.abs(red)]))


def rhp_count(lin: LinearizedSystem) -> tuple[float, str]:
    """Roots of χ with Re s > 0 by the argument principle (NaN and why when it cannot be certified)."""
    cap = 2.0 * math.pi * min(ax.c for ax in lin.axles) / 16.0
    if lin.delayed:
        cap = min(cap, 2.0 * math.pi / lin.delay / 16.0)
    return count_roots_right(lambda s: characteristic_entire(lin, s), 0.0, omega_scale=_scale_of(lin), step_cap=cap)


def chebyshev_system(lin: LinearizedSystem, n: int, outputs, inputs):
    r"""(A, B, C, D) of the Chebyshev collocation of `singletrack.spectra.collocation.chebyshev_matrix`.

    B is read off the matrix' linearity in K_x (the input enters the slip angles as
    G₂U where the state enters as K_x X); β, r are states and
    a_y = v_x(β′ + r). Axle forces are not offered here.
    """
    for o in outputs:
        if o not in ("beta", "r", "ay"):
            raise ConfigError("outputs", o, "'beta', 'r' or 'ay' for method 'balanced'")
    g = cheb_grid(n)
    rows = [axle_rows(ax, g.nodes[1:], g.weights[1:]) for ax in lin.axles]
    m = n if lin.delayed else 0
    args = (lin.Kd, lin.delay if lin.delayed else 0.0, n, m)
    A = collocation_matrix(rows, lin.A1, lin.G1, lin.Kx, *args)
    B = np.zeros((A.shape[0], len(inputs)))
    for j, l in enumerate(inputs):
        K = lin.Kx.copy()
        K[:, 0] += lin.G2[:, l]
        B[:, j] = (collocation_matrix(rows, lin.A1, lin.G1, K, *args) - A)[:, 0]
    vx = lin.model.params.vehicle.vx
    rowsC, rowsD = [], []
    for o in outputs:
        if o == "beta":
            c, d = np.eye(A.shape[0])[0], np.zeros(len(inputs))
        elif o == "r":
            c, d = np.eye(A.shape[0])[1], np.zeros(len(inputs))
        else:
            c, d = vx * (A[0] + np.eye(A.shape[0])[1]), vx * B[0]
        rowsC.append(c)
        rowsD.append(d)
    return A, B, np.array(rowsC), np.array(rowsD)


def balanced_truncation(A, B, C, k: int):
    """Square-root balanced truncation to k states (stable A); returns (A_k, B_k, C_k) and the Hankel values."""
    import scipy.linalg as sl

    P = sl.solve_continuous_lyapunov(A, -B @ B.T)
    Q = sl.solve_continuous_lyapunov(A.T, -C.T @ C)
    P, Q = 0.5 * (P + P.T), 0.5 * (Q + Q.T)
    Lp = _psd_factor(P)
    Lq = _psd_factor(Q)
    U, hsv, Vt = np.linalg.svd(Lq.T @ Lp)
    k = min(k, int(np.sum(hsv > hsv[0] * 1e-15)))
    S = np.diag(hsv[:k] ** -0.5)
    T = Lp @ Vt[:k].T @ S
    Ti = S @ U[:, :k].T @ Lq.T
    return Ti @ A @ T, Ti @ B, C @ T, hsv


def _psd_factor(P):
    w, V = np.linalg.eigh(P)
    w = np.clip(w, 0.0, None)
    return V * np.sqrt(w)[None, :]


# ------------------------------------------------------------------------------------------
# the API
# ------------------------------------------------------------------------------------------


def _as_lin(model_or_config, equilibrium, gain, delay) -> LinearizedSystem:
    if isinstance(model_or_config, LinearizedSystem):
        if gain is not None or delay:
            raise ConfigError("gain", gain, "None with a LinearizedSystem (its loop is its own)")
        return model_or_config
    m = model_or_config
    if isinstance(m, Config):
        m = m.params
    if isinstance(m, Params):
        m = SingleTrack(m)
    if not isinstance(m, SingleTrack):
        raise ConfigError("model_or_config", type(model_or_config).__name__,
                          "a SingleTrack, Params, Config or LinearizedSystem")
    F = check_gain(gain, "gain", chi=m.params.vehicle.chi)
    d = check_delay(delay, "delay")
    if d > 0 and F is None:
        raise ConfigError("delay", d, "0 in open loop (the delay acts through the feedback)", "Give a gain.")
    return linearize(m, equilibrium, gain=F, delay=d)


def _check_args(lin, inputs, outputs, omega_max, tol, max_order, method):
    if isinstance(inputs, str):
        inputs = (inputs,)
    if isinstance(outputs, str):
        outputs = (outputs,)
    inputs, outputs = tuple(inputs), tuple(outputs)
    chi = lin.model.params.vehicle.chi
    allowed_in = INPUTS if chi == 1 else INPUTS[:1]
    if not inputs or len(set(inputs)) != len(inputs):
        raise ConfigError("inputs", list(inputs), "distinct names among " + ", ".join(map(repr, allowed_in)))
    for i in inputs:
        if i not in allowed_in:
            raise ConfigError("inputs", i, "one of " + ", ".join(map(repr, allowed_in)),
                              "δ2 acts only with rear steering (vehicle.chi = 1)." if i == "delta2" else "")
    if not outputs or len(set(outputs)) != len(outputs):
        raise ConfigError("outputs", list(outputs), "distinct names among " + ", ".join(map(repr, OUTPUTS)))
    for o in outputs:
        if o not in OUTPUTS:
            raise ConfigError("outputs", o, "one of " + ", ".join(map(repr, OUTPUTS)))
    if isinstance(omega_max, bool) or not isinstance(omega_max, (int, float, np.floating, np.integer)) \
            or not math.isfinite(omega_max) or omega_max <= 0:
        raise ConfigError("omega_max", omega_max, "a finite angular frequency > 0 [rad/s]")
    if isinstance(tol, bool) or not isinstance(tol, (int, float, np.floating)) or not (0 < tol < 1):
        raise ConfigError("tol", tol, "a number in (0, 1) (the error relative to each channel's peak)")
    if tol < 1e-9:
        raise ConfigError("tol", tol, "at least 1e-9", "Below it floating-point rounding of the exact evaluation "
                          "is no longer negligible against the certificate.")
    if max_order is not None and (isinstance(max_order, bool) or not isinstance(max_order, (int, np.integer))
                                  or max_order < 1):
        raise ConfigError("max_order", max_order, "an integer ≥ 1 (states of the model)")
    if method not in METHODS:
        raise ConfigError("method", method, "one of " + ", ".join(map(repr, METHODS)))
    return inputs, outputs, float(omega_max), float(tol)


class _Channels:
    """The exact samples of every channel (input-major: for each input, every output) on the grid."""

    def __init__(self, omega, Y, D, peaks, m2, lo, hi):
        self.omega, self.Y, self.D, self.peaks, self.m2, self.lo, self.hi = omega, Y, D, peaks, m2, lo, hi

    def certify(self, P, Rz):
        """(bounds, sampled) relative to the peaks for poles ``P`` and residues ``Rz`` (channels, poles)."""
        s = 1j * self.omega
        bounds, sampled = [], []
        G = 1.0 / (s[None, :] - P[:, None])                      # (poles, ω)
        for c in range(self.Y.shape[0]):
            yhat = self.D[c] + Rz[c] @ G
            g = self.Y[c] - yhat
            m2r = rational_curvature(P, Rz[c], self.lo, self.hi)
            bounds.append(interval_bound(g, self.omega, self.m2[c] + m2r) / self.peaks[c])
            sampled.append(float(np.max(np.abs(g))) / self.peaks[c])
        return np.array(bounds), np.array(sampled)


def _realize_residues(poles, coef, ny, nu, rank_tol):
    """A real minimal-rank realization of Σ_p R_p/(s − p) (+ conjugates) from the fit's coefficients.

    Each pole's residue matrix R_p (outputs × inputs) is factored by its SVD, singular values below
    ``rank_tol`` times the largest dropped; a real pole gives one state per kept rank, a pair two
    (C = [Re u, Im u], B = [2 Re vᵀ; −2 Im vᵀ] realize u vᵀ/(s − a) + conj). Returns (A, B, C) and the
    residues (channels, every pole) of what was realized.
    """
    P, R = residues_of(poles, coef)                     # R: (channels, every pole), input-major channels
    blocks = []
    Pall, Rall = [], []
    k = 0
    for a in poles:
        Rp = R[:, k].reshape(nu, ny).T                  # (ny, nu)
        U, sv, Vh = np.linalg.svd(Rp, full_matrices=False)
        keep = sv > rank_tol * max(sv[0], 1e-300) if sv.size else np.zeros(0, bool)
        for r in np.flatnonzero(keep):
            u, v = U[:, r] * sv[r], Vh[r]
            if a.imag == 0:
                blocks.append((np.array([[a.real]]), np.real(v)[None, :], np.real(u)[:, None]))
            else:
                Ab = np.array([[a.real, a.imag], [-a.imag, a.real]])
                blocks.append((Ab, np.vstack([2 * v.real, -2 * v.imag]), np.column_stack([u.real, u.imag])))
        Rt = (U[:, keep] * sv[keep]) @ Vh[keep]
        Pall.append(a)
        Rall.append(Rt.T.ravel())
        if a.imag != 0:
            Pall.append(np.conj(a))
            Rall.append(np.conj(Rt.T.ravel()))
        k += 1 if a.imag == 0 else 2
    n = sum(b[0].shape[0] for b in blocks)
    A, B, C = np.zeros((n, n)), np.zeros((n, nu)), np.zeros((ny, n))
    i = 0
    for Ab, Bb, Cb in blocks:
        m = Ab.shape[0]
        A[i:i + m, i:i + m], B[i:i + m], C[:, i:i + m] = Ab, Bb, Cb
        i += m
    return (A, B, C), np.asarray(Pall, complex), np.array(Rall).T


def _fit(method, ch, n, fixed, omega_max, lin, outputs, idx_in, tol):
    """Realization (A, B, C), poles and residues (channels, every pole) for ``n`` free pole states."""
    ny, nu = len(outputs), len(idx_in)
    take = np.unique(np.linspace(0, ch.omega.size - 1, min(_FIT_POINTS, ch.omega.size)).astype(int))
    s = 1j * ch.omega[take]
    F = (ch.Y[:, take] - ch.D[:, None]) / ch.peaks[:, None]
    if method == "balanced":
        Ac, Bc, Cc, _ = chebyshev_system(lin, _auto_intervals(lin, omega_max), outputs, idx_in)
        if np.max(np.linalg.eigvals(Ac).real) >= 0:
            raise ConfigError("method", "balanced", "a stable loop (balanced truncation needs one)",
                              "Use method 'vf', which keeps the exact unstable roots.")
        Ak, Bk, Ck, _ = balanced_truncation(Ac, Bc, Cc, n)
        lam, V = np.linalg.eig(Ak)
        CV, VB = Ck @ V, np.linalg.solve(V, Bk)
        Rz = np.array([CV[o] * VB[:, l] for l in range(nu) for o in range(ny)])
        return (Ak, Bk, Ck), lam, Rz
    if method == "aaa":
        poles = np.concatenate([np.asarray(fixed, complex), aaa_poles(s, F, n, omega_max)])
    else:
        poles = vector_fit(s, F, n, omega_max, fixed=fixed)
    coef = fit_residues(s, F, poles) * ch.peaks[:, None]
    return _realize_residues(poles, coef, ny, nu, 1e-3 * tol)


def _auto_intervals(lin, omega_max):
    """Chebyshev intervals per tire resolving e^{-s/c} to ω_max (about 8 per tire period, at least 24)."""
    return int(min(160, max(24, math.ceil(8 + 1.5 * omega_max / min(ax.c for ax in lin.axles)))))


def _states(fixed):
    return int(sum(1 if p.imag == 0 else 2 for p in fixed))


def rational_model(model_or_config, equilibrium=None, *, gain=None, delay: float = 0.0, inputs=("delta1",),
                   outputs=("beta", "r", "ay"), omega_max, tol: float = 1e-4, max_order: int | None = None,
                   method: str = "vf") -> RationalModel:
    r"""A certified finite-order model of the full linearized ODE-PDE (module docstring, ``docs/rational.md``).

    Parameters
    ----------
    model_or_config : SingleTrack, Params, Config or LinearizedSystem
        A config gives its parameters; the loop is ``gain`` and ``delay`` (a LinearizedSystem
        brings its own).
    equilibrium : Equilibrium, optional
        Operating point (default: straight running); α* ≠ 0 included.
    gain : array_like (2, 2), optional
        State feedback F of ``eq:controlLwX``; None: open loop.
    delay : float
        Input delay δ_U ≥ 0 [s] of the feedback.
    inputs : sequence of str
        ``delta1`` and, where χ = 1, ``delta2`` (the open-loop steering) [rad].
    outputs : sequence of str
        Any of ``beta``, ``r``, ``ay``, ``Fy1``, ``Fy2``.
    omega_max : float
        The band [0, ω_max] of the certificate [rad/s].
    tol : float
        In (0, 1): the certified bound of sup |H − Ĥ| / sup |H| over the band, per channel.
    max_order : int, optional
        The largest order accepted; a ConfigError names the order the tolerance needs.
    method : {"vf", "aaa", "balanced"}
        Vector fitting (default), AAA, or balanced truncation of the Chebyshev collocation.

    Returns
    -------
    RationalModel
        ``status`` 0 when every channel's bound is ≤ tol; −1 when no order up to
        `MAX_ORDER` per input reaches it (the best model is returned), −2 when the exact
        loop has a root on the imaginary axis or its unstable roots could not be certified.

    Raises
    ------
    ConfigError
        Bad arguments; ``max_order`` below the order the tolerance needs.
    """
    t0 = time.perf_counter()
    lin = _as_lin(model_or_config, equilibrium, gain, delay)
    inputs, outputs, omega_max, tol = _check_args(lin, inputs, outputs, omega_max, tol, max_order, method)
    idx_in = [INPUTS.index(i) for i in inputs]
    cnt, note = rhp_count(lin)
    sp = spectrum(lin, count=12, throw=False)
    roots = np.asarray(sp.eigenvalues, dtype=complex)
    common = dict(inputs=inputs, outputs=outputs, omega_max=omega_max, tol=tol, method=method, gain=lin.gain,
                  delay=lin.delay, vx=lin.model.params.vehicle.vx, exact_roots=roots)
    if math.isnan(cnt):
        return _failed(common, -2, f"the right-half-plane roots of the exact loop cannot be counted ({note}): a root "
                       "on or next to the imaginary axis leaves no finite-order model with the same unstable poles",
                       t0)
    cnt = int(cnt)
    unstable = roots[roots.real > 0]
    if unstable.size != cnt:
        return _failed(common, -2, f"the argument principle counts {cnt} right-half-plane root(s) of the exact loop, "
                       f"the spectrum found {unstable.size}", t0)
    fixed = unstable[unstable.imag >= 0]
    fixed = np.where(np.abs(fixed.imag) <= 1e-12 * np.abs(fixed), fixed.real + 0j, fixed)
    if cnt and method != "vf":
        raise ConfigError("method", method, "'vf' for an unstable loop (it keeps the exact unstable roots)")
    D = direct_terms(lin, outputs, idx_in)
    w_coarse = np.linspace(0.0, omega_max, 2001)
    yc = evaluate_response(lin, 1j * w_coarse)
    peak = {(o, l): max(float(np.max(np.abs(yc[o][l]))), 1e-300) for o in outputs for l in idx_in}
    try:
        omega, lo, hi, m2, ok = sample_grid(lin, omega_max, outputs, idx_in, peak, tol)
    except ValueError as e:
        return _failed(common, -1, str(e), t0)
    if not ok:
        return _failed(common, -2, "a pole of the exact loop lies on or too close to the imaginary axis inside the "
                       "band: no bound holds there", t0)
    y = evaluate_response(lin, 1j * omega)
    Y = np.array([y[o][l] for l in idx_in for o in outputs])
    pk = np.maximum(np.max(np.abs(Y), axis=1), [peak[(o, l)] for l in idx_in for o in outputs])
    Dv = np.array([D[c, j] for j in range(len(idx_in)) for c in range(len(outputs))])
    ch = _Channels(omega, Y, Dv, pk, np.array([m2[(o, l)] for l in idx_in for o in outputs]), lo, hi)
    nfix = _states(fixed)
    limit = MAX_ORDER if max_order is None else max(MAX_ORDER, int(max_order))
    cache = {}

    def trial(n):
        if n not in cache:
            try:
                real, P, Rz = _fit(method, ch, n, fixed, omega_max, lin, outputs, idx_in, tol)
                b, smp = ch.certify(P, Rz)
            except (np.linalg.LinAlgError, FloatingPointError, ValueError):
                real, b, smp = None, np.full(Y.shape[0], np.inf), np.full(Y.shape[0], np.inf)
            cache[n] = (b, smp, real)
        return cache[n]

    passed = None
    lo_n, n = 0, 2
    while n + nfix <= limit:
        if np.max(trial(n)[0]) <= tol:
            passed = n
            break
        lo_n, n = n, (n * 2 if n < 32 else n + 16)
    if passed is not None:
        a, b = lo_n, passed
        while b - a > 1:
            mid = (a + b) // 2
            if np.max(trial(mid)[0]) <= tol:
                b = mid
            else:
                a = mid
        passed = b
        best = passed
    else:
        best = min(cache, key=lambda k: np.max(cache[k][0]))
    b, smp, real = trial(best)
    if real is None:
        return _failed(common, -1, f"every fit with method {method!r} failed numerically", t0)
    A, B, C = real
    all_passed = passed is not None
    if max_order is not None and A.shape[0] > max_order:
        why = (f"The tolerance {tol:g} needs order {A.shape[0]}" if all_passed else
               f"No order up to {limit} reaches the tolerance {tol:g}")
        raise ConfigError("max_order", max_order, f"at least {A.shape[0]}" if all_passed else f"more than {limit}",
                          f"{why} over 0 ≤ ω ≤ {omega_max:g} rad/s; allow a higher order, loosen the tolerance or "
                          "lower omega_max.")
    keys = [_channel(o, inputs[j]) for j in range(len(idx_in)) for o in outputs]
    bounds = {k: float(v) for k, v in zip(keys, b, strict=False)}
    sampled = {k: float(v) for k, v in zip(keys, smp, strict=False)}
    A, B, C = (np.real_if_close(x).astype(float) for x in (A, B, C))
    poles = np.linalg.eigvals(A)
    rhp_model = int(np.sum(poles.real > 0))
    band = roots[np.abs(roots) <= omega_max]
    dist = np.array([float(np.min(np.abs(poles - r))) for r in band]) if poles.size else np.full(band.size, np.inf)
    # the figure's data and the sampled error above the band (not certified)
    above = np.geomspace(omega_max, 10.0 * omega_max, 800)
    plot_w = np.unique(np.concatenate([np.geomspace(omega_max * 1e-3, 10 * omega_max, 700), [omega_max]]))
    yp = evaluate_response(lin, 1j * plot_w)
    plot_exact = np.array([yp[o][l] for l in idx_in for o in outputs])
    model = RationalModel(A=A, B=B, C=C, D=D, peaks={}, channel_bounds=bounds, sampled_errors=sampled,
                          above_errors={}, pole_distance=dist, rhp_exact=cnt, rhp_model=rhp_model, **common)
    ya = evaluate_response(lin, 1j * above)
    ha = model.evaluate(above)
    hg = model.evaluate(omega)
    above_err, peaks, grid_err = {}, {}, []
    for j, l in enumerate(idx_in):
        for c, o in enumerate(outputs):
            key = _channel(o, inputs[j])
            peaks[key] = float(ch.peaks[j * len(outputs) + c])
            above_err[key] = float(np.max(np.abs(ya[o][l] - ha[c, j]))) / peaks[key]
            grid_err.append(np.abs(ch.Y[j * len(outputs) + c] - hg[c, j]) / peaks[key])
    ok_all = all_passed and all(v <= tol for v in bounds.values())
    stable_ok = rhp_model == cnt
    if ok_all and stable_ok:
        status, msg = 0, (f"order {A.shape[0]}: certified error ≤ {max(bounds.values()):.3g} (tol {tol:g}) over "
                          f"0 ≤ ω ≤ {omega_max:g} rad/s; {cnt} right-half-plane pole(s) as the exact loop")
    elif not stable_ok:
        status, msg = -1, f"the model has {rhp_model} right-half-plane pole(s), the exact loop {cnt}"
    else:
        status, msg = -1, (f"no order up to {limit} reaches tol {tol:g} with method {method!r} (best: order "
                           f"{A.shape[0]}, certified error {max(bounds.values()):.3g}); loosen tol or lower omega_max")
    import dataclasses

    return dataclasses.replace(model, peaks=peaks, above_errors=above_err, elapsed=time.perf_counter() - t0,
                               grid_points=int(omega.size), plot_omega=plot_w, plot_exact=plot_exact,
                               grid_omega=omega, grid_error=np.array(grid_err), status=status, message=msg)


def _failed(common, status, message, t0):
    k = len(common["inputs"])
    return RationalModel(A=np.zeros((0, 0)), B=np.zeros((0, k)), C=np.zeros((len(common["outputs"]), 0)),
                         D=np.zeros((len(common["outputs"]), k)), channel_bounds={}, sampled_errors={},
                         above_errors={}, peaks={}, pole_distance=np.zeros(0), rhp_exact=-1, rhp_model=0,
                         elapsed=time.perf_counter() - t0, status=status, message=message, **common)
