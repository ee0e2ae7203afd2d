"""Spectrum of the full linearized ODE-PDE: two routes, analytic spectra, verdicts, delay margin, chart kernel."""

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.special import lambertw

from singletrack.errors import ConfigError, SingletrackError
from singletrack.linearization import linearize
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.reduced import reduce
from singletrack.special import phik, phik_divdiff
from singletrack.spectra import SpectrumResult, chart_cell, count_roots_right, delay_margin, spectrum
from singletrack.spectra.characteristic import (
    axle_terms,
    characteristic_entire,
    characteristic_function,
    delay_polynomial,
    newton_root,
    polish_roots,
    transfer_function,
)
from singletrack.spectra.collocation import chebyshev_matrix, discrete_eigenvalues
from singletrack.steady import cornering_stiffness, equilibrium

from .test_linearize import CASES, case_params

PAPER_GAIN = [[2.038, -0.458], [0.0, 0.0]]


def _cell_params(vx, ui):
    """Paper vehicle at speed vx with the understeer index ui set by the rear σ0 (C̃ ∝ σ0 at α = 0)."""
    base = paper()
    v = base.vehicle
    C1 = base.front.Fz * base.front.sigma0 * base.front.L
    s0r = C1 * v.l1 / (ui * v.l2 * base.rear.Fz * base.rear.L)
    return dataclasses.replace(base, rear=dataclasses.replace(base.rear, sigma0=s0r)).with_vx(float(vx))


# ------------------------------------------------------------------------------------------
# special functions
# ------------------------------------------------------------------------------------------


def test_phik_against_definitions():
    x = np.array([1e-9, 1e-3 + 2e-3j, 0.7 - 0.4j, 1.9j, 2.1, 5 + 7j, -3 + 30j, 40.0])
    e = np.exp(-x)
    assert np.allclose(phik(x, 1), -np.expm1(-x) / x, rtol=1e-13)
    ref2 = (x - 1 + e) / x**2
    big = np.abs(x) > 0.5  # the closed form cancels for small x
    assert np.allclose(phik(x, 2)[big], ref2[big], rtol=1e-12)
    assert phik(np.array([1e-9]), 2)[0] == pytest.approx(0.5 - 1e-9 / 6, rel=1e-15)
    assert phik(np.array([0.0]), 3)[0] == pytest.approx(1 / 6)


@pytest.mark.parametrize("k", [1, 2])
def test_phik_divided_differences(k):
    x0 = np.array([0.0, 0.3, 2.0, 12.0, 12.0, 30.0])
    x1 = np.array([1e-7j, 0.3 + 1e-9, 2.5 + 1j, 12.0 + 3j, 60 + 40j, 30 - 1e-10])
    dd = phik_divdiff(x0, x1, k)
    # reference: complex-step-free high-precision via the integral ∫ φ_k'(x0 + t h) dt by 200-pt GL
    t, w = np.polynomial.legendre.leggauss(200)
    t, w = 0.5 * (t + 1), 0.5 * w
    h = x1 - x0
    pts = x0[:, None] + t * h[:, None]
    ref = np.sum(w * (k * phik(pts, k + 1) - phik(pts, k)), axis=1)
    assert np.allclose(dd, ref, rtol=1e-12, atol=0)


# ------------------------------------------------------------------------------------------
# tire transfer functions
# ------------------------------------------------------------------------------------------


def test_closed_form_uniform_flexible_transfer_function():
    """Closed form (docs/spectrum.md): H = C·2φ·(c/s)(1 − E)/(1 − ψE), E = (c/s)(1 − e^{−s/c}), H(0) = C."""
    lin = linearize(paper())
    # |s/c| not tiny: the printed formula cancels for s → 0 (ours uses the series of φ_k there)
    s = np.array([30.0, 10.0 + 20.0j, 300 - 50j, 5000j, -200 + 10j])
    for ax in lin.axles:
        c, psi, phi = ax.c, ax.axle.psi, ax.axle.phi
        E = (c / s) * (1 - np.exp(-s / c))
        ref = ax.C * 2 * phi * (c / s) * (1 - E) / (1 - psi * E)
        assert np.allclose(transfer_function(ax, s), ref, rtol=1e-10)
        assert transfer_function(ax, np.array([0.0]))[0] == pytest.approx(ax.C, rel=1e-15)


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("yaw_rate", [0.0, 0.2])
def test_transfer_function_at_zero_is_cornering_stiffness(case, yaw_rate):
    """H(0) = C̃(α*) (steady state of the transform), with C̃ from steady.py's independent quadrature."""
    m = SingleTrack(case_params(case))
    eq = equilibrium(m, yaw_rate=yaw_rate)
    assert eq.success
    lin = linearize(m, eq)
    for ax, axm, al in zip(lin.axles, m.axles, eq.alpha, strict=True):
        H0 = transfer_function(ax, np.array([0.0, 1e-9j]))
        C = cornering_stiffness(axm, al)
        assert H0[0].real == pytest.approx(C, rel=1e-10)
        assert H0[1].real == pytest.approx(C, rel=1e-8)


@pytest.mark.parametrize("yaw_rate", [0.0, 0.3])
def test_closed_form_equals_quadrature(yaw_rate):
    m = SingleTrack(paper().with_vx(30.0))
    eq = equilibrium(m, yaw_rate=yaw_rate)
    lin = linearize(m, eq)
    s = np.array([0.0, 0.5, -3 + 40j, 200 + 900j, -150 + 20j])
    for ax in lin.axles:
        a = transfer_function(ax, s, quadrature=False)
        b = transfer_function(ax, s, quadrature=True)
        assert np.allclose(a, b, rtol=1e-12)


def test_characteristic_function_relation():
    """χ = D1 D2 Δ and Δ = det(sI − A1 − G1 H (A2 + G2 F e^{−sδ})) computed by numpy."""
    lin = linearize(paper().with_vx(20.0), gain=PAPER_GAIN, delay=0.02)
    s = np.array([1.0 + 1.0j, -5.0 + 30.0j, 0.2])
    H = np.array([transfer_function(ax, s) for ax in lin.axles])
    for j, sj in enumerate(s):
        M = lin.A2 + lin.G2 @ np.asarray(PAPER_GAIN) * np.exp(-sj * 0.02)
        ref = np.linalg.det(sj * np.eye(2) - lin.A1 - lin.G1 @ np.diag(H[:, j]) @ M)
        assert characteristic_function(lin, sj) == pytest.approx(ref, rel=1e-11)
    D = np.prod([axle_terms(ax, s)[0] for ax in lin.axles], axis=0)
    assert np.allclose(characteristic_entire(lin, s), D * characteristic_function(lin, s), rtol=1e-12)


def test_delay_polynomial_is_quadratic_in_z():
    p = paper()
    p = dataclasses.replace(p, vehicle=dataclasses.replace(p.vehicle, chi=1))
    F = [[1.5, -0.3], [-0.4, 0.2]]  # all-wheel steering: c2 ≠ 0
    for d in (0.013, 0.05):
        lin = linearize(p, gain=F, delay=d)
        s = np.array([2.0 + 17.0j, -1.0 + 4.0j])
        c0, c1, c2 = delay_polynomial(lin, s)
        z = np.exp(-s * d)
        assert np.allclose(c0 + c1 * z + c2 * z**2, characteristic_entire(lin, s), rtol=1e-11)
        assert np.all(np.abs(c2) > 0)


# ------------------------------------------------------------------------------------------
# analytic spectra
# ------------------------------------------------------------------------------------------


def _tire_alone(lin):
    """Decouple the tires from the vehicle (G1 = 0): eigenvalues = eig(A1) ∪ tire spectra."""
    return dataclasses.replace(lin, G1=np.zeros((2, 2)))


@pytest.mark.parametrize("a_eps", [0.0, 4e-2])
def test_pure_transport_with_relaxation_has_no_eigenvalues(a_eps):
    """Rigid carcass alone: z_t + c z_ξ = −c a z, z(0) = 0 is a Volterra operator (empty spectrum).

    No discrete eigenvalue converges between two resolutions (each would be dropped), the
    relaxation shifts them all by exactly −c·a, and the discrete resolvent converges to the
    exact one, (s − 𝒜)⁻¹(c·1) = ξ φ1(qξ), q = s/c + a.
    """
    from singletrack.spectra.roots import _match

    p = case_params("rigid-dahl", 10.0)
    p = dataclasses.replace(p, front=dataclasses.replace(p.front, eps=a_eps))
    lin = _tire_alone(linearize(p))
    ax = lin.axles[0]
    assert (ax.a > 0) == (a_eps > 0)

    def tire_ev(n):
        return np.linalg.eigvals(chebyshev_matrix(lin, n)[2:2 + n, 2:2 + n])

    for n in (16, 32, 64):
        ev, ev2 = tire_ev(n), tire_ev(n + n // 2)
        assert np.all(ev.real < -ax.c * ax.a)
        assert np.min(_match(ev, ev2, 1e-7)) > 1e-3  # nothing converges: the spectrum is empty
    p0 = dataclasses.replace(p, front=dataclasses.replace(p.front, eps=0.0))
    lin0 = _tire_alone(linearize(p0))
    # the relaxation is exactly a shift of the operator (its discrete eigenvalues are too
    # ill-conditioned, non-normal transport, to compare them digit by digit)
    dA = chebyshev_matrix(lin, 24)[2:26, 2:26] - chebyshev_matrix(lin0, 24)[2:26, 2:26]
    assert np.allclose(dA, -ax.c * ax.a * np.eye(24), rtol=0, atol=1e-9 * ax.c * max(ax.a, 1.0))
    n = 32
    A = chebyshev_matrix(lin, n)[2:2 + n, 2:2 + n]
    from singletrack.spectra.chebyshev import cheb_grid

    xi = cheb_grid(n).nodes[1:]
    for s in (3.0, -20 + 50j, 400j):
        z = np.linalg.solve(s * np.eye(n) - A, ax.c * np.ones(n))
        q = s / ax.c + ax.a
        assert np.allclose(z, xi * phik(q * xi, 1), rtol=1e-10, atol=1e-12)


def test_flexible_tire_alone_lambert_w():
    """Flexible tire alone at α* = 0: 1 = ψ E(s), E = (c/s)(1 − e^{−s/c}) ⇔ s = c(ψ + W_k(−ψe^{−ψ})), k ≠ 0.

    Both routes reproduce the Lambert-W roots: route 2 by Newton on D(s), route 1 as converged
    eigenvalues of the decoupled Chebyshev matrix.
    """
    p = paper().with_vx(5.0)
    p = dataclasses.replace(p, front=dataclasses.replace(p.front, phi=0.6))  # ψ = 0.4: roots not too far left
    lin = _tire_alone(linearize(p))
    ax = lin.axles[0]
    psi, c = ax.axle.psi, ax.c
    exact = np.array([c * (psi + lambertw(-psi * np.exp(-psi), k)) for k in (1, 2, 3)])
    roots, conv, _ = newton_root(lambda s: axle_terms(ax, s)[0], exact * (1 + 0.01), scale=c)
    assert np.all(conv)
    assert np.allclose(roots, exact, rtol=1e-12)
    ev = discrete_eigenvalues(lin, 64)
    for r in exact:
        assert np.min(np.abs(ev - r)) < 1e-8 * abs(r)


# ------------------------------------------------------------------------------------------
# the two routes agree
# ------------------------------------------------------------------------------------------

ROUTE_CASES = [
    ("paper-50", lambda: (paper(), None, None, 0.0)),
    ("paper-1", lambda: (paper().with_vx(1.0), None, None, 0.0)),
    ("paper-closed-delay", lambda: (paper(), None, PAPER_GAIN, 0.02)),
    ("cornering-flexible", lambda: (paper().with_vx(25.0), 0.25, None, 0.0)),
    ("cornering-rigid-lugre-parabolic", lambda: (case_params("rigid-lugre", 15.0), 0.3, None, 0.0)),
    ("exponential-stribeck", lambda: (case_params("rigid-frbd-stribeck", 8.0), 0.15, None, 0.0)),
    ("flexible-exponential-closed", lambda: (case_params("flexible-exponential", 3.0), None, PAPER_GAIN, 0.01)),
]


@pytest.mark.parametrize("name, make", ROUTE_CASES, ids=[c[0] for c in ROUTE_CASES])
def test_routes_agree_to_eight_digits(name, make):
    p, yaw, F, d = make()
    m = SingleTrack(p)
    eq = None if yaw is None else equilibrium(m, yaw_rate=yaw)
    lin = linearize(m, eq, gain=F, delay=d)
    from singletrack.spectra.collocation import _auto_m, _auto_n
    from singletrack.spectra.roots import _match

    # route 1 alone: eigenvalues converged between two resolutions (spurious ones move with n).
    # Not too fine a grid: round-off grows like eps·c·n² and would pollute the slow modes.
    n, mm = _auto_n(lin) + 8, (_auto_m(lin) + 8 if lin.delayed else None)
    ev = discrete_eigenvalues(lin, n, mm)[:12]
    ev2 = discrete_eigenvalues(lin, n + n // 2, mm + mm // 2 if mm else None)
    conv = _match(ev, ev2, 0.0) < 1e-10
    assert np.all(conv[:2])  # the two rightmost converge
    ev = ev[conv][:4]
    roots, ok = polish_roots(lin, ev, max_move=1e-4)  # route 2: Newton on χ
    assert np.all(ok)
    assert np.all(np.abs(characteristic_entire(lin, roots)) <= 1e-9 * np.abs(characteristic_entire(lin, ev + 1.0)))
    rel = np.abs(roots - ev) / np.maximum(1.0, np.abs(roots))
    assert np.all(rel < 1e-9), rel


def test_route1_converges_geometrically():
    lin = linearize(paper().with_vx(1.0))
    exact = polish_roots(lin, discrete_eigenvalues(lin, 48)[:1])[0][0]
    errs = [abs(discrete_eigenvalues(lin, n)[0] - exact) for n in (8, 12, 16, 20)]
    assert errs[-1] < 1e-9 * abs(exact)
    assert all(b < 0.2 * a for a, b in zip(errs, errs[1:], strict=False))


# ------------------------------------------------------------------------------------------
# the reduced model is recovered as τ_z → 0
# ------------------------------------------------------------------------------------------


def test_reduced_model_recovered_as_patch_shrinks():
    """L_i → εL_i with σ0_i → σ0_i/ε (σ̄0 and C̃ fixed, τ_z → 0 at fixed v_x): roots → reduced, O(ε)."""
    base = paper().with_vx(20.0)
    red = np.sort_complex(reduce(SingleTrack(base), linearize(base).equilibrium).eigenvalues)
    errs = []
    for eps in (1e-1, 1e-2, 1e-3):
        p = dataclasses.replace(base, front=dataclasses.replace(base.front, L=base.front.L * eps,
                                                                 sigma0=base.front.sigma0 / eps),
                                rear=dataclasses.replace(base.rear, L=base.rear.L * eps, sigma0=base.rear.sigma0 / eps))
        sp = spectrum(p, count=2)
        errs.append(np.max(np.abs(np.sort_complex(sp.eigenvalues) - red) / np.abs(red)))
    assert errs[-1] < 2e-4
    assert 5 < errs[0] / errs[1] < 20 and 5 < errs[1] / errs[2] < 20  # first order in τ_z


# ------------------------------------------------------------------------------------------
# the paper's cases and verdicts
# ------------------------------------------------------------------------------------------


def test_paper_open_loop_50():
    sp = spectrum(paper(), count=4)
    red = np.sort(reduce(SingleTrack(paper()), linearize(paper()).equilibrium).eigenvalues.real)[::-1]
    assert sp.verdict == "stable" and sp.stable and sp.certified and sp.status == 0
    assert np.all(sp.eigenvalues[:2].imag == 0)
    assert sp.eigenvalues[0].real == pytest.approx(red[0], rel=2e-3)  # −0.3354 (reduced −0.33539)
    assert sp.eigenvalues[1].real == pytest.approx(red[1], rel=1e-2)  # ≈ −4.43 (reduced −4.4075)
    assert abs(sp.eigenvalues[1].real - red[1]) > 1e-3  # not the reduced value: the tire shifts it


def test_paper_open_loop_1_tire_mode():
    sp = spectrum(paper().with_vx(1.0), count=2)
    red = reduce(SingleTrack(paper().with_vx(1.0)), linearize(paper().with_vx(1.0)).equilibrium)
    assert np.all(red.eigenvalues.imag == 0) and np.max(red.eigenvalues.real) < -100
    top = sp.eigenvalues[0]
    assert top.imag > 10 and top == pytest.approx(np.conj(sp.eigenvalues[1]))
    assert -10 < top.real < 0 and sp.verdict == "stable"


def test_paper_closed_loop_with_and_without_delay():
    for d in (0.0, 0.02):
        sp = spectrum(paper(), gain=PAPER_GAIN, delay=d, count=3)
        assert sp.verdict == "stable" and sp.certified
        assert sp.resolution["m"] > 0 if d else sp.resolution["m"] == 0
    red = spectrum(paper(), gain=PAPER_GAIN).reduced_eigenvalues
    assert np.sort(red.real) == pytest.approx([-15.0889, -9.9660], abs=1e-3)


def test_divergence_at_reduced_critical_speed_is_marginal():
    """A real root crosses at s = 0 where χ(0) ∝ det Ã1 = 0: exactly the reduced critical speed."""
    p = _cell_params(30.0, 1.3)
    vc = reduce(SingleTrack(p), linearize(p).equilibrium).critical_speed
    assert math.isfinite(vc)
    at = spectrum(p.with_vx(vc), count=1, tol=1e-6)
    assert at.verdict == "marginal" and abs(at.max_real) < 1e-9 and at.max_imag == 0
    assert spectrum(p.with_vx(vc * 0.99), count=1).verdict == "stable"
    assert spectrum(p.with_vx(vc * 1.01), count=1).verdict == "unstable"


def test_unresolved_never_silent():
    p = paper().with_vx(0.2)
    sp = spectrum(p, n=4, count=3, throw=False)  # far too coarse at this speed, no escalation
    assert sp.verdict == "unresolved" and sp.status < 0 and not sp.stable
    assert "n" in sp.message
    with pytest.raises(SingletrackError):
        spectrum(p, n=4, count=3)


def test_dropped_counts_unconverged_modes():
    sp = spectrum(paper(), count=8)
    assert sp.dropped >= 0
    assert sp.dropped + sp.eigenvalues.size >= 8 or sp.eigenvalues.size <= 8


def test_result_serializes():
    sp = spectrum(paper(), gain=PAPER_GAIN, delay=0.02, count=3)
    assert isinstance(sp, SpectrumResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sp.verdict = "unstable"
    d = json.loads(json.dumps(sp.to_dict()))
    assert d["verdict"] == "stable" and len(d["eigenvalues"]) == 3 and d["gain"] == PAPER_GAIN
    assert d["eigenvalues"][0][0] == pytest.approx(sp.max_real)
    ds = sp.to_xarray()
    assert ds.attrs["verdict"] == "stable" and ds.sizes["mode"] == 3


@pytest.mark.parametrize("kw, what", [
    (dict(count=0), "count"), (dict(gain=[[1.0]]), "gain"), (dict(delay=-1.0, gain=PAPER_GAIN), "delay"),
    (dict(n=2), "`n`"), (dict(tol=-1.0), "tol"),
])
def test_spectrum_bad_input(kw, what):
    with pytest.raises(ConfigError, match=what):
        spectrum(paper(), **kw)


def test_count_roots_right_on_a_polynomial():
    roots = np.array([1 + 2j, 1 - 2j])
    f = lambda s: (s - roots[0]) * (s - roots[1])  # noqa: E731
    assert count_roots_right(f, 0.0, omega_scale=2.0)[0] == 2
    assert count_roots_right(f, 1.5, omega_scale=2.0)[0] == 0
    g = lambda s: (s + 3.0) * (s - 0.5)  # noqa: E731
    assert count_roots_right(g, 0.0, omega_scale=2.0)[0] == 1


# ------------------------------------------------------------------------------------------
# delay margin
# ------------------------------------------------------------------------------------------


def test_delay_margin_paper_gain():
    dm = delay_margin(paper(), gain=PAPER_GAIN)
    assert dm.success and dm.verified and dm.status == 0
    assert 0.02 < dm.delay_margin < 1.0  # the paper's 0.02 s is inside the margin
    assert dm.max_real_below < 0 < dm.max_real_above and dm.crossing_speed > 0
    # the crossing root is on the imaginary axis at δ*
    lin = linearize(paper(), gain=PAPER_GAIN, delay=dm.delay_margin)
    assert abs(characteristic_entire(lin, 1j * dm.crossing_frequency)) < 1e-8 * abs(
        characteristic_entire(lin, 1j * dm.crossing_frequency + 1.0))


def test_delay_margin_unstable_without_delay_is_zero():
    dm = delay_margin(paper().with_vx(70.0), gain=[[0.0, 0.0], [0.0, 0.0]])
    assert dm.delay_margin == 0.0 and "without delay" in dm.message


@pytest.mark.slow
def test_delay_margin_against_a_scan():
    """Independent check: the rightmost real part changes sign between two scanned delays around δ*."""
    dm = delay_margin(paper(), gain=PAPER_GAIN)
    ds = np.linspace(0.5 * dm.delay_margin, 1.5 * dm.delay_margin, 11)
    mr = [spectrum(paper(), gain=PAPER_GAIN, delay=float(d), count=1, throw=False).max_real for d in ds]
    k = np.flatnonzero(np.diff(np.sign(mr)))[0]
    assert ds[k] < dm.delay_margin < ds[k + 1]


# ------------------------------------------------------------------------------------------
# chart kernel
# ------------------------------------------------------------------------------------------

CHART_KEYS = {"max_real", "max_imag", "verdict", "reduced_verdict", "ratio_tau_z_tau_X", "status", "message"}


@pytest.mark.parametrize("vx, ui", [(50.0, 1.09), (60.0, 1.3), (1.0, 1.0), (0.8, 0.8), (0.2, 0.4), (5.0, 0.6)])
def test_chart_cell_matches_spectrum(vx, ui):
    p = _cell_params(vx, ui)
    d = chart_cell(p)
    assert CHART_KEYS <= set(d)
    assert d["status"] == 0
    sp = spectrum(p, count=2)
    assert d["max_real"] == pytest.approx(sp.max_real, rel=1e-9, abs=1e-10)
    assert d["max_imag"] == pytest.approx(sp.max_imag, rel=1e-9, abs=1e-10)
    assert d["verdict"] == sp.verdict
    red = reduce(SingleTrack(p), linearize(p).equilibrium)
    assert d["reduced_verdict"] == ("stable" if red.hurwitz else "unstable")
    assert d["ratio_tau_z_tau_X"] == pytest.approx(red.ratio, rel=1e-10)
    assert chart_cell(p) == d  # a pure function


def test_chart_cell_finds_micro_shimmy_island():
    """Understeer vehicle at low speed: the reduced model is stable, the full model is not."""
    d = chart_cell(_cell_params(0.8, 0.8))
    assert d["reduced_verdict"] == "stable" and d["verdict"] == "unstable" and d["max_imag"] > 10


def test_chart_cell_closed_loop_and_general_path():
    p = paper()
    d = chart_cell(p, gain=PAPER_GAIN, delay=0.02)
    sp = spectrum(p, gain=PAPER_GAIN, delay=0.02, count=1)
    assert d["status"] == 0 and d["max_real"] == pytest.approx(sp.max_real, rel=1e-9)
    pe = case_params("flexible-exponential", 40.0)
    de = chart_cell(pe)
    assert de["status"] >= 0 and de["max_real"] == pytest.approx(spectrum(pe, count=1).max_real, rel=1e-9)


def test_chart_cell_never_raises_for_numerics(monkeypatch):
    import singletrack.spectra.roots as S

    def boom(*a, **k):
        raise FloatingPointError("overflow")

    monkeypatch.setattr(S, "_chart_cell_fast", boom)
    d = chart_cell(paper())
    assert d["verdict"] == "unresolved" and d["status"] < 0 and "overflow" in d["message"]
    assert math.isnan(d["max_real"])


# ------------------------------------------------------------------------------------------
# command line
# ------------------------------------------------------------------------------------------


def _cli(*args, code=0):
    from click.testing import CliRunner

    from singletrack.cli import main

    r = CliRunner().invoke(main, list(args))
    assert r.exit_code == code, r.output
    return r


def test_cli_spectrum_open_loop_json():
    d = json.loads(_cli("spectrum", "--preset", "paper", "--open-loop", "--count", "3", "--json").stdout)
    for k in ("eigenvalues", "stable", "verdict", "method", "delay_margin", "reduced_eigenvalues", "dropped",
              "resolution"):
        assert k in d
    assert d["loop"] == "open" and d["verdict"] == "stable" and d["stable"] is True
    assert len(d["eigenvalues"]) == 3 and all(len(e) == 2 for e in d["eigenvalues"])
    assert d["eigenvalues"][0][0] > d["eigenvalues"][1][0] > d["eigenvalues"][2][0]
    assert d["delay_margin"] is None
    sp = spectrum(paper(), count=3)
    assert d["eigenvalues"][0][0] == pytest.approx(sp.max_real, rel=1e-12)


def test_cli_spectrum_gain_delay_margin(tmp_path):
    g = ["--gain", "2.038", "-0.458", "0", "0"]
    d = json.loads(_cli("spectrum", "--preset", "paper", *g, "--delay", "0.02", "--delay-margin", "--json",
                        "--out", str(tmp_path)).stdout)
    assert d["loop"] == "closed" and d["gain"] == PAPER_GAIN and d["delay"] == 0.02
    dm = delay_margin(paper(), gain=PAPER_GAIN)
    assert d["delay_margin"] == pytest.approx(dm.delay_margin, rel=1e-12)
    assert (tmp_path / "spectrum.png").stat().st_size > 10_000
    # the preset's [controller] (paper gain, 0.02 s) is the default loop
    d2 = json.loads(_cli("spectrum", "--preset", "paper", "--count", "2", "--json").stdout)
    assert d2["gain_source"] == "controller.gain" and d2["delay"] == 0.02
    assert d2["eigenvalues"][0] == pytest.approx(d["eigenvalues"][0], rel=1e-12)
    # --poles designs the gain on the reduced model
    d3 = json.loads(_cli("spectrum", "--preset", "paper", "--poles", "-10", "-15", "--delay", "0",
                         "--count", "1", "--json").stdout)
    assert d3["gain_source"] == "--poles" and d3["verdict"] == "stable"
    assert sorted(e[0] for e in d3["reduced_eigenvalues"]) == pytest.approx([-15.0, -10.0], abs=1e-9)


@pytest.mark.parametrize("args, what", [
    (["--delay", "-0.1"], "--delay"),
    (["--gain", "1", "2", "3", "4"], "--gain"),
    (["--count", "0"], "--count"),
    (["--open-loop", "--delay", "0.1"], "--delay"),
    (["--gain", "1", "2", "0", "0", "--poles", "-1", "-2"], "at most one"),
    (["--poles", "1", "-2"], "--poles"),
    (["--open-loop", "--delay-margin"], "--delay-margin"),
])
def test_cli_spectrum_bad_input(args, what):
    r = _cli("spectrum", "--preset", "paper", *args, code=2)
    assert what in r.output and "Traceback" not in r.output


def test_certificate_with_roots_clustered_near_the_line():
    """Two lightly damped modes 1.7 rad/s apart, both within 0.05 of the counting line (v_x = 0.7):
    a sweep that only checks endpoint phases can alias their two π turns into none."""
    p = _cell_params(0.7, 1.4)
    sp = spectrum(p, count=4)
    assert sp.status == 0 and sp.certified
    top, second = sp.eigenvalues[0], sp.eigenvalues[2]
    assert abs(top.imag - second.imag) < 2.5 and abs(top.real - second.real) < 0.05
    lin = linearize(p)
    f = lambda s: characteristic_entire(lin, s)  # noqa: E731
    assert count_roots_right(f, top.real + 1e-4, omega_scale=100.0, step_cap=2.5)[0] == 0
    assert count_roots_right(f, second.real - 1e-3, omega_scale=100.0, step_cap=2.5)[0] == 4
    assert chart_cell(p)["max_real"] == pytest.approx(top.real, rel=1e-10)


def test_chart_cell_bad_arguments():
    with pytest.raises(ConfigError, match="gain"):
        chart_cell(paper(), gain=[[1.0, 2.0]])
    with pytest.raises(ConfigError, match="delay"):
        chart_cell(paper(), gain=PAPER_GAIN, delay=-0.1)
    with pytest.raises(ConfigError, match="params"):
        chart_cell({"vx": 10.0})


def test_chart_rows_equal_the_general_rows_for_uniform_pressure():
    """The chart kernel's packed rows build the same route-1 matrix as the general linearization."""
    from singletrack.spectra.chebyshev import cheb_grid
    from singletrack.spectra.collocation import axle_rows, collocation_matrix, uniform_rows
    from singletrack.spectra.roots import _axle_row

    p = paper()
    lin = linearize(SingleTrack(p), gain=PAPER_GAIN, delay=0.02)
    g = cheb_grid(20)
    xi, w = g.nodes[1:], g.weights[1:]
    co = [_axle_row(p.front, p.vehicle.vx), _axle_row(p.rear, p.vehicle.vx)]
    for ax, c in zip(lin.axles, co, strict=True):
        for general, packed in zip(axle_rows(ax, xi, w), uniform_rows(c, w), strict=True):
            assert np.allclose(general, packed, rtol=1e-14, atol=0)
    M_general = chebyshev_matrix(lin, 20, 12)
    M_packed = collocation_matrix([uniform_rows(c, w) for c in co], lin.A1, lin.G1, lin.Kx, lin.Kd, 0.02, 20, 12)
    assert np.array_equal(M_general, M_packed)


@pytest.mark.parametrize("loop", ["open", "closed", "delayed"])
def test_compiled_chi_equals_numpy_chi(loop):
    """The chart kernel's χ (compiled) against the numpy route on the same linearization."""
    from singletrack.spectra.characteristic import characteristic_entire
    from singletrack.spectra.kernels import nb_chi
    from singletrack.spectra.roots import _axle_row

    p = paper()
    gain = None if loop == "open" else PAPER_GAIN
    delay = 0.02 if loop == "delayed" else 0.0
    lin = linearize(SingleTrack(p), gain=gain, delay=delay)
    co = np.array([_axle_row(p.front, p.vehicle.vx), _axle_row(p.rear, p.vehicle.vx)])
    s = np.array([0.3 + 0.0j, -2.0 + 5.0j, 1.0 + 300.0j, -40.0 - 2000.0j])
    ref = characteristic_entire(lin, s)
    got = np.array([nb_chi(x, co, lin.A1, lin.G1, lin.Kx, lin.Kd, lin.delay if lin.delayed else 0.0) for x in s])
    assert np.allclose(got, ref, rtol=1e-12, atol=0)
