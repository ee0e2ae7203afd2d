r"""Rational fits in real (conjugate-symmetric) form: vector fitting, AAA, and the realization.

A model is a list of poles (real, or complex with Im > 0 standing for a conjugate pair) and, per
channel, real coefficients of the real basis

```
1/(s − a)                                   a real,
1/(s − a) + 1/(s − ā),  i/(s − a) − i/(s − ā)   Im a > 0,
```

so every fit is real on the real axis and its realization (`realize`) has real A, B, C.

* `vector_fit`: relaxed vector fitting (Gustavsen and Semlyen 1999; Gustavsen 2006) with
  common poles over the channels, unstable poles reflected into the left half-plane at every
  relocation, and optional *fixed* poles (the certified unstable roots of the exact loop) that
  stay where they are: the relocation fits fσ ≈ N with the fixed poles in N
  only, so the zeros of σ are the new free poles and the fixed ones are kept.
* `aaa_poles`: the poles of scipy's AAA (``scipy.interpolate.AAA``) on the conjugate-symmetric
  samples of one weighted combination of the channels, made real-symmetric and stable.
* `fit_residues`: linear least squares of the coefficients for given poles.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import ConfigError

__all__ = ["basis", "vector_fit", "aaa_poles", "fit_residues", "realize", "residues_of", "initial_poles",
           "tidy_poles"]


def tidy_poles(poles, keep_unstable: int = 0, omega_scale: float = 1.0, real_tol: float = 1e-10) -> np.ndarray:
    """One representative per conjugate pair (Im ≥ 0), near-real poles made real, unstable ones reflected.

    The first ``keep_unstable`` poles are kept as given (fixed unstable poles); the rest have
    Re ≤ −1e-9·scale. A pole with |Im| ≤ ``real_tol``·max(1, |p|) is real.
    """
    p = np.asarray(poles, dtype=complex)
    fixed, free = p[:keep_unstable], p[keep_unstable:]
    tiny = 1e-9 * max(1.0, omega_scale)
    free = np.where(np.abs(free.imag) <= real_tol * np.maximum(1.0, np.abs(free)), free.real + 0j, free)
    free = free[free.imag >= 0]
    re = -np.maximum(np.abs(free.real), tiny)
    free = re + 1j * free.imag
    return np.concatenate([fixed, free])


def basis(s, poles) -> np.ndarray:
    """The real basis (module docstring) at ``s``: a complex array (len(s), n), n = number of states."""
    s = np.asarray(s, dtype=complex)[:, None]
    cols = []
    for a in poles:
        if a.imag == 0:
            cols.append(1.0 / (s - a.real))
        else:
            u, v = 1.0 / (s - a), 1.0 / (s - np.conj(a))
            cols.extend([u + v, 1j * (u - v)])
    return np.hstack(cols) if cols else np.zeros((s.shape[0], 0), dtype=complex)


def _n_states(poles) -> int:
    return int(sum(1 if a.imag == 0 else 2 for a in poles))


def initial_poles(n: int, omega_max: float) -> np.ndarray:
    """n states of starting poles: pairs −β/100 ± iβ, β linear over (0, ω_max], and one real pole if n is odd."""
    npair = n // 2
    b = np.linspace(omega_max / max(npair, 1), omega_max, npair) if npair else np.array([])
    poles = list(-b / 100.0 + 1j * b)
    if n % 2:
        poles.append(complex(-omega_max / 10.0, 0.0))
    return np.asarray(poles, dtype=complex)


def _companion(poles):
    """Real (A, b) with eig(A) the poles (each pair once as a 2×2 block) and b the basis' input."""
    n = _n_states(poles)
    A = np.zeros((n, n))
    b = np.zeros(n)
    k = 0
    for a in poles:
        if a.imag == 0:
            A[k, k], b[k] = a.real, 1.0
            k += 1
        else:
            A[k:k + 2, k:k + 2] = [[a.real, a.imag], [-a.imag, a.real]]
            b[k] = 2.0
            k += 2
    return A, b


def vector_fit(s, F, n: int, omega_max: float, *, fixed=(), iterations: int = 8) -> np.ndarray:
    r"""Common poles of the channels ``F`` (rows) sampled at ``s`` (on the upper imaginary axis).

    Parameters
    ----------
    s : array (k,) complex
    F : array (channels, k) complex
        Samples, each row scaled to its size (relative fit), strictly proper (direct term removed).
    n : int
        Number of free states (poles counted with their conjugates).
    fixed : sequence of complex
        Poles kept where they are (Im ≥ 0 representatives); they add to the order.
    iterations : int
        Pole relocations.

    Returns
    -------
    ndarray complex
        The fixed poles then the free ones (Im ≥ 0 representatives), every free pole in Re < 0.
    """
    s = np.asarray(s, dtype=complex)
    F = np.atleast_2d(np.asarray(F, dtype=complex))
    fixed = np.asarray(list(fixed), dtype=complex)
    poles = initial_poles(n, omega_max)
    k = s.size
    for _ in range(iterations):
        Phi = basis(s, poles)
        Pfix = basis(s, fixed)
        N = Phi.shape[1]
        Pnum = np.hstack([Phi, Pfix])
        # eliminate each channel's numerator coefficients: project onto the complement of span(Pnum)
        Q, _ = np.linalg.qr(np.vstack([Pnum.real, Pnum.imag]))
        blocks = []
        for f in F:
            Mc = -f[:, None] * np.hstack([Phi, np.ones((k, 1))])
            Mr = np.vstack([Mc.real, Mc.imag])
            blocks.append(Mr - Q @ (Q.T @ Mr))
        Acat = np.vstack(blocks)
        # the relaxation's normalization: Re Σ_k σ(s_k) = k (Gustavsen 2006)
        cons = np.concatenate([np.sum(Phi.real, axis=0), [float(k)]])
        w = np.linalg.norm(Acat) / k
        Acat = np.vstack([Acat, w * cons])
        rhs = np.zeros(Acat.shape[0])
        rhs[-1] = w * k
        x = np.linalg.lstsq(Acat, rhs, rcond=None)[0]
        ct, dt = x[:N], x[N]
        if abs(dt) < 1e-8:
            dt = 1e-8 if dt >= 0 else -1e-8
        A, b = _companion(poles)
        z = np.linalg.eigvals(A - np.outer(b, ct) / dt)
        poles = tidy_poles(z, 0, omega_max)
        poles = poles[np.argsort(np.abs(poles))]
        if _n_states(poles) != n:  # a pair split into two reals (or the reverse): keep the count
            poles = _fix_count(poles, n, omega_max)
    return np.concatenate([fixed, poles])


def _fix_count(poles, n, omega_max):
    """Make the number of states ``n`` again after a relocation merged or split real poles."""
    poles = list(poles)
    while _n_states(poles) > n:
        reals = [p for p in poles if p.imag == 0]
        poles.remove(reals[-1] if reals else poles[-1])
    while _n_states(poles) < n:
        poles.append(complex(-omega_max, 0.0))
    return np.asarray(poles, dtype=complex)


def aaa_poles(s, F, n: int, omega_max: float, *, seed: int = 0) -> np.ndarray:
    """Poles from scipy's AAA on ±ω samples of a random real combination of the rows of ``F``.

    The AAA degree is n/2 on the symmetric data (so n poles in conjugate pairs); poles are then
    paired (Im ≥ 0 kept), made stable (reflected) and completed to n states.
    """
    try:
        from scipy.interpolate import AAA
    except ImportError:  # scipy < 1.15
        raise ConfigError("method", "aaa", "'vf' or 'balanced' (AAA needs scipy ≥ 1.15)") from None

    rng = np.random.default_rng(seed)
    wts = rng.uniform(0.5, 1.5, size=F.shape[0])
    g = wts @ F
    z = np.concatenate([s, np.conj(s[s.imag > 0])])
    v = np.concatenate([g, np.conj(g[s.imag > 0])])
    with warnings.catch_warnings():  # "failed to converge": the degree is capped on purpose
        warnings.simplefilter("ignore", RuntimeWarning)
        r = AAA(z, v, rtol=0.0, max_terms=n + 1)
    p = tidy_poles(r.poles(), 0, omega_max, real_tol=1e-6)   # AAA's real poles carry a rounding Im part
    p = p[np.argsort(np.abs(p))]
    return _fix_count(p, n, omega_max)


def fit_residues(s, F, poles) -> np.ndarray:
    """Real coefficients (channels, states) of the basis of ``poles`` by least squares on ``s``."""
    Phi = basis(s, poles)
    A = np.vstack([Phi.real, Phi.imag])
    B = np.vstack([np.asarray(F).real.T, np.asarray(F).imag.T])
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    x = np.linalg.lstsq(A / scale, B, rcond=None)[0] / scale[:, None]
    return x.T


def residues_of(poles, coef) -> tuple[np.ndarray, np.ndarray]:
    """Every pole (conjugates included) and the complex residues (channels, poles) of ``coef``."""
    P, Rcols = [], []
    k = 0
    coef = np.atleast_2d(coef)
    for a in poles:
        if a.imag == 0:
            P.append(complex(a.real))
            Rcols.append(coef[:, k].astype(complex))
            k += 1
        else:
            r = coef[:, k] + 1j * coef[:, k + 1]
            P.extend([a, np.conj(a)])
            Rcols.extend([r, np.conj(r)])
            k += 2
    return np.asarray(P), np.array(Rcols).T


def realize(poles, coef) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Real (A, b, C) of one input: C (channels, states) times (sI − A)⁻¹ b is the fit."""
    A, b = _companion(poles)
    return A, b, np.atleast_2d(coef)
