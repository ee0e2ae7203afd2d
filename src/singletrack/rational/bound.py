r"""The certified error bound of a rational model between its sample points (``docs/rational.md``).

For one channel g(ω) = H(iω) − Ĥ(iω) on an interval [ω_j, ω_{j+1}] of length h, the linear
interpolant ℓ of the two end values satisfies |ℓ| ≤ max(|g_j|, |g_{j+1}|) and

```
g(ω) − ℓ(ω) = −∫ K(ω, t) g″(t) dt over [ω_j, ω_{j+1}],
K ≥ 0,  ∫ K dt = (ω − ω_j)(ω_{j+1} − ω)/2 ≤ h²/8,
```

so sup|g| ≤ max(|g_j|, |g_{j+1}|) + h²/8 · (sup|H″| + sup|Ĥ″|) on the
interval. The rational part is exact: |Ĥ″(iω)| ≤ Σ_k 2|r_k|/|iω − p_k|³
over its poles and residues. The exact part comes from enclosures:

1. **Per axle** the entire terms D and Ĥ of
   `singletrack.spectra.characteristic.axle_terms` (the tire transfer function is
   Ĥ/D) have explicit bounds on any disk |s − s₀| ≤ R from their integral representations
   (`axle_disk_bounds`: every term is an integral of e^{−qξ} against a bounded weight, and
   |e^{−qξ}| ≤ e^{ξm} with m = max(0, −min Re q)). Cauchy's estimates on that disk
   give |a_k| ≤ B/R^k for the Taylor coefficients, so on a disk of radius ρ < R
   around s₀ the term lies within
   |f′(s₀)|ρ + B(ρ/R)²/(1 − ρ/R) of f(s₀); f′(s₀) is the four-point mean on
   a circle of radius R/64, whose error is itself bounded by B·64⁻⁴/(R(1 − 64⁻⁴)).
2. **The vehicle** (the 2×2 solve of
   [evaluate_response][singletrack.response.frequency.evaluate_response], by Cramer's rule, with the
   delay factor e^{−sδ_U} enclosed exactly) is evaluated in complex disk arithmetic
   (sums, products and inverses of disks are disks that contain every value), which gives a disk
   |y(s) − y(s₀)| ≤ r_y for every output on |s − s₀| ≤ ρ, or fails when a
   denominator disk holds 0 (a pole of the loop may lie there: the block is split).
3. By Cauchy's estimate applied to y − y(s₀), for |s − s₀| ≤ ρ/2:
   |y″(s)| ≤ 2r_yρ/(ρ/2)³ = 16r_y/ρ².

A block is the segment of the imaginary axis within ρ/2 of its centre; its sample spacing h is
chosen so that h²/8 · sup|H''| is a quarter of the tolerance budget. Floating-point rounding of
the evaluations themselves is not enclosed (its relative size, 10⁻¹³ at most here, lies far
below any tolerance the model accepts, which starts at 10⁻⁹ times the channel's size).
"""

from __future__ import annotations

import math

import numpy as np

from ..linearization import AxleLinearization, LinearizedSystem
from ..spectra.characteristic import axle_terms
from ..tire.pressure import gauss_legendre_panels

__all__ = ["Disk", "axle_disk_bounds", "axle_enclosures", "vehicle_enclosures", "exact_curvature",
           "rational_curvature", "interval_bound", "sample_grid"]

#: the derivative of an entire term at a centre: four points on a circle of this fraction of R
_DERIV_FRACTION = 1.0 / 64.0


class Disk:
    """Complex disk arithmetic: arrays of centres ``c`` and radii ``r`` ≥ 0 (every value of the
    operands gives a value inside the result; Gargantini–Henrici)."""

    __slots__ = ("c", "r")

    def __init__(self, c, r=0.0):
        self.c = np.asarray(c, dtype=complex)
        self.r = np.broadcast_to(np.asarray(r, dtype=float), self.c.shape).copy()

    @staticmethod
    def of(x):
        return x if isinstance(x, Disk) else Disk(x, 0.0)

    def __add__(self, o):
        o = Disk.of(o)
        return Disk(self.c + o.c, self.r + o.r)

    __radd__ = __add__

    def __neg__(self):
        return Disk(-self.c, self.r)

    def __sub__(self, o):
        return self + (-Disk.of(o))

    def __rsub__(self, o):
        return Disk.of(o) + (-self)

    def __mul__(self, o):
        if not isinstance(o, Disk):
            a = np.asarray(o)
            return Disk(self.c * a, self.r * np.abs(a))
        return Disk(self.c * o.c, np.abs(self.c) * o.r + np.abs(o.c) * self.r + self.r * o.r)

    __rmul__ = __mul__

    def inverse(self):
        """1/disk: the exact image disk where |c| > r; centre NaN and radius inf where the disk holds 0."""
        den = np.abs(self.c) ** 2 - self.r ** 2
        ok = den > 0
        with np.errstate(all="ignore"):
            c = np.where(ok, np.conj(self.c) / np.where(ok, den, 1.0), np.nan)
            r = np.where(ok, self.r / np.where(ok, den, 1.0), np.inf)
        return Disk(c, r)

    def __truediv__(self, o):
        if not isinstance(o, Disk):
            return self * (1.0 / np.asarray(o))
        return self * o.inverse()


def _weights(ax: AxleLinearization):
    """∫|p̄|ξ, ∫|p̄'|ξ, ∫|p̄|ξ², ∫|p̄'|ξ² (exact for uniform pressure, 24-point panels otherwise)."""
    if ax.uniform:
        return 0.5, 0.0, 1.0 / 3.0, 0.0
    pr = ax.axle.pressure
    breaks = np.linspace(0.0, 1.0, 33)
    extra = pr.breakpoints()
    if extra is not None:
        breaks = np.unique(np.concatenate([breaks, np.asarray(extra, dtype=float)]))
    x, w = gauss_legendre_panels(breaks, 24)
    p, dp = np.abs(pr.p(x)), np.abs(pr.dp(x))
    return float(w @ (p * x)), float(w @ (dp * x)), float(w @ (p * x * x)), float(w @ (dp * x * x))


def axle_disk_bounds(ax: AxleLinearization, R: float, sigma0: float = 0.0) -> tuple[float, float]:
    r"""Upper bounds of |D − 1| and |Ĥ − F_α| on every disk |s − s₀| ≤ R with Re s₀ = σ₀.

    With q = s/c + a*, Re q ≥ q_min = a* + (σ₀ − R)/c on the disk and m = max(0, −min(a*, q_min)):
    |φ₁(q)| ≤ e^m; |ξφ₁(qξ)| ≤ ξe^m, so
    |J₀| ≤ e^m ∫|p̄|ξ and |J₀′| ≤ e^m ∫|p̄′|ξ; the forced
    profile Y = a′kξ²φ₁[a*ξ, qξ] has |Y| ≤ |a′k|ξ²e^m/2 (mean
    value of φ₁′, |φ₁′(x)| ≤ e^{max(0, −Re x)}/2),
    whence the bounds of J_Y, J_Y′, Y(1). Then D, N, Ĥ of
    `singletrack.spectra.characteristic.axle_terms` by the triangle inequality.
    """
    qmin = ax.a + (sigma0 - R) / ax.c
    E = math.exp(max(0.0, -min(ax.a, qmin)))
    wp1, wd1, wp2, wd2 = _weights(ax)
    ak = abs(ax.da * ax.k)
    J0, J0d, E1 = E * wp1, E * wd1, E
    JY, JYd, Y1 = ak * E / 2 * wp2, ak * E / 2 * wd2, ak * E / 2
    Dm1 = abs(ax.gP) * J0 + abs(ax.g1) * E1 + abs(ax.gD) * J0d
    Nm = abs(ax.gP) * JY + abs(ax.g1) * Y1 + abs(ax.gD) * JYd
    N = abs(ax.galpha) + Nm
    hG = abs(ax.FP) * J0 + abs(ax.F1) * E1 + abs(ax.FD) * J0d
    hAm = abs(ax.FP) * JY + abs(ax.F1) * Y1 + abs(ax.FD) * JYd
    # Ĥ − F_α = (h_A − F_α) D + F_α (D − 1) + h_G N
    Hm = hAm * (1.0 + Dm1) + abs(ax.Falpha) * Dm1 + hG * N
    return Dm1, Hm


def axle_enclosures(ax: AxleLinearization, s0, rho) -> tuple[Disk, Disk]:
    """Disks holding D(s) and Ĥ(s) of one axle for every |s − s₀| ≤ ρ (module docstring, step 1).

    ``s0`` on the imaginary axis; ``rho`` (array or scalar) below R = c (the axle's transport rate).
    """
    s0 = np.asarray(s0, dtype=complex)
    rho = np.broadcast_to(np.asarray(rho, dtype=float), s0.shape)
    R = ax.c
    if np.any(rho >= R):
        raise ValueError("enclosure radius ρ must lie below the axle's transport rate c")
    BD, BH = axle_disk_bounds(ax, R)
    hd = _DERIV_FRACTION * R
    ring = hd * np.array([1.0, 1j, -1.0, -1j])
    pts = np.concatenate([s0[:, None], s0[:, None] + ring[None, :]], axis=1)
    D, _, H = axle_terms(ax, pts.ravel())
    D, H = D.reshape(pts.shape), H.reshape(pts.shape)
    eta = _DERIV_FRACTION ** 4 / (1.0 - _DERIV_FRACTION ** 4) / R

    def enclose(vals, B):
        d1 = np.sum(vals[:, 1:] / ring[None, :], axis=1) / 4.0
        x = rho / R
        return Disk(vals[:, 0], (np.abs(d1) + B * eta) * rho + B * x * x / (1.0 - x))

    return enclose(D, BD), enclose(H, BH)


def vehicle_enclosures(lin: LinearizedSystem, s0, rho, outputs, inputs) -> dict:
    """Disks holding every output/input channel on |s − s₀| ≤ ρ (module docstring, step 2).

    Returns ``{(output, input_index): Disk}``; radii are inf where a denominator disk holds 0.
    """
    s0 = np.asarray(s0, dtype=complex)
    rho = np.broadcast_to(np.asarray(rho, dtype=float), s0.shape)
    s = Disk(s0, rho)
    Hs = []
    for ax in lin.axles:
        D, Hh = axle_enclosures(ax, s0, rho)
        Hs.append(Hh / D)
    if lin.delayed:
        zc = np.exp(-s0 * lin.delay)
        z = Disk(zc, np.abs(zc) * np.expm1(rho * lin.delay))
    else:
        z = Disk(np.zeros_like(s0))
    Kx, Kd, A1, G1, G2 = lin.Kx, lin.Kd, lin.A1, lin.G1, lin.G2
    M = [[Kd[j, k] * z + Kx[j, k] for k in range(2)] for j in range(2)]
    GH = [[Hs[j] * G1[i, j] for j in range(2)] for i in range(2)]          # G1 diag(H)
    T = [[(s if i == k else Disk(np.zeros_like(s0))) - A1[i, k] - (GH[i][0] * M[0][k] + GH[i][1] * M[1][k])
          for k in range(2)] for i in range(2)]
    det_inv = (T[0][0] * T[1][1] - T[0][1] * T[1][0]).inverse()
    out = {}
    vx = lin.model.params.vehicle.vx
    for l in inputs:
        r0 = GH[0][0] * G2[0, l] + GH[0][1] * G2[1, l]
        r1 = GH[1][0] * G2[0, l] + GH[1][1] * G2[1, l]
        X0 = (T[1][1] * r0 - T[0][1] * r1) * det_inv
        X1 = (T[0][0] * r1 - T[1][0] * r0) * det_inv
        vals = {"beta": X0, "r": X1}
        if "ay" in outputs:
            vals["ay"] = (s * X0 + X1) * vx
        for j, name in ((0, "Fy1"), (1, "Fy2")):
            if name in outputs:
                alpha = M[j][0] * X0 + M[j][1] * X1 + G2[j, l]
                vals[name] = Hs[j] * alpha
        for o in outputs:
            out[(o, l)] = vals[o]
    return out


def exact_curvature(lin: LinearizedSystem, omega0, half_width, outputs, inputs) -> dict:
    """Upper bounds of |d²y/dω²| on [ω₀ − w, ω₀ + w] per channel (module docstring, step 3).

    ``{(output, input_index): array}``; inf where the enclosure failed (split the block).
    """
    rho = 2.0 * np.asarray(half_width, dtype=float)
    enc = vehicle_enclosures(lin, 1j * np.asarray(omega0, dtype=float), rho, outputs, inputs)
    return {k: np.where(np.isfinite(d.r), 16.0 * d.r / rho ** 2, np.inf) for k, d in enc.items()}


def rational_curvature(poles, residues, lo, hi) -> np.ndarray:
    r"""Upper bounds of |Ĥ″(iω)| on the segments [lo, hi] of the imaginary axis.

    ``poles`` (n,), ``residues`` (n,) complex (every pole listed, conjugates included): the sum
    Σ_k 2|r_k|/dist(p_k, i[lo, hi])³.
    """
    p = np.asarray(poles, dtype=complex)[None, :]
    r = np.abs(np.asarray(residues, dtype=complex))[None, :]
    lo, hi = np.asarray(lo, dtype=float)[:, None], np.asarray(hi, dtype=float)[:, None]
    near = np.clip(p.imag, lo, hi)
    dist = np.hypot(p.real, p.imag - near)
    with np.errstate(divide="ignore"):
        return np.sum(2.0 * r / dist ** 3, axis=1)


def interval_bound(g, omega, curvature) -> float:
    r"""sup over the sampled range of |g|, from samples ``g`` on ``omega`` (sorted) and, per interval,
    an upper bound ``curvature`` (len(omega) − 1) of |g''|: max(|g_j|, |g_{j+1}|) + h_j²/8 · M_j."""
    a = np.abs(g)
    h = np.diff(omega)
    return float(np.max(np.maximum(a[:-1], a[1:]) + h * h / 8.0 * curvature))


def sample_grid(lin: LinearizedSystem, omega_max: float, outputs, inputs, scale: dict, tol: float, *,
                max_depth: int = 14, max_points: int = 2_000_000):
    """The certification grid on [0, ω_max] and per-interval curvature bounds of the exact response.

    Blocks of half-width w start at w = min(c)/32 (and 1/(32 δ_U) with a delay); a block whose
    enclosure fails, or whose enclosure radius exceeds a quarter of a channel's size, is halved
    (down to ``max_depth`` times). Each block gets a uniform spacing h with
    h²/8 · sup|H''| ≤ ``tol``·``scale[channel]``/4 for every channel (``scale``: the channel's
    sampled maximum modulus).

    Returns
    -------
    (omega, lo, hi, M2, ok) :
        ``omega`` the sorted grid (0 and ω_max included); per interval its block's ``lo``, ``hi``
        and ``M2`` ``{channel: array}`` (the exact curvature bound); ``ok`` False when some block
        could not be enclosed at the finest depth (a pole on or next to the axis).
    """
    R = min(ax.c for ax in lin.axles)
    if lin.delayed:
        R = min(R, 1.0 / lin.delay)
    w0 = R / 32.0
    nb = max(1, int(math.ceil(omega_max / (2 * w0))))
    w0 = omega_max / (2 * nb)
    centers = (2 * np.arange(nb) + 1) * w0
    widths = np.full(nb, w0)
    keys = [(o, l) for l in inputs for o in outputs]
    done_c, done_w, done_m = [], [], {k: [] for k in keys}
    ok = True
    for depth in range(max_depth + 1):
        M2 = exact_curvature(lin, centers, widths, outputs, inputs)
        enc_r = {k: M2[k] * (2 * widths) ** 2 / 16.0 for k in keys}
        bad = np.zeros(centers.shape, dtype=bool)
        for k in keys:
            bad |= ~np.isfinite(M2[k]) | (enc_r[k] > 0.25 * scale[k])
        if depth == max_depth:
            ok = not np.any(~np.all([np.isfinite(M2[k]) for k in keys], axis=0))
            bad[:] = False
        good = ~bad
        done_c.append(centers[good])
        done_w.append(widths[good])
        for k in keys:
            done_m[k].append(M2[k][good])
        if not np.any(bad):
            break
        c, w = centers[bad], widths[bad] / 2.0
        centers = np.concatenate([c - w, c + w])
        widths = np.concatenate([w, w])
    centers = np.concatenate(done_c)
    widths = np.concatenate(done_w)
    order = np.argsort(centers)
    centers, widths = centers[order], widths[order]
    M2 = {k: np.concatenate(done_m[k])[order] for k in keys}
    with np.errstate(divide="ignore", invalid="ignore"):
        hs = np.min([np.where(M2[k] > 0, np.sqrt(2.0 * tol * scale[k] / M2[k]), np.inf) for k in keys], axis=0)
    counts = np.maximum(1, np.ceil(2 * widths / np.minimum(hs, 2 * widths))).astype(np.int64)
    counts = np.where(np.isfinite(hs), counts, 1)
    if int(counts.sum()) > max_points:
        raise ValueError(f"the certification grid would need {int(counts.sum())} frequencies "
                         f"(more than {max_points}): lower omega_max or loosen tol")
    lo_b, hi_b = centers - widths, centers + widths
    pieces = [np.linspace(a, b, n + 1)[:-1] for a, b, n in zip(lo_b, hi_b, counts)]
    omega = np.concatenate(pieces + [np.array([hi_b[-1]])])
    idx = np.repeat(np.arange(centers.size), counts)
    m2 = {k: M2[k][idx] for k in keys}
    return omega, lo_b[idx], hi_b[idx], m2, ok
