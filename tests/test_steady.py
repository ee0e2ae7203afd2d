"""Steady state and cornering stiffness: analytic oracles, properties, finite differences."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from singletrack.model import SingleTrack
from singletrack.params import TireParams, paper
from singletrack.special import dphi1 as dphi_fun
from singletrack.special import phi1 as phi_fun
from singletrack.steady import cornering_stiffness, steady_force, steady_profile, steady_state
from singletrack.tire.friction import Constant, Stribeck
from singletrack.tire.pressure import Custom, Exponential, Parabolic, Uniform, grading_level


def _model(**tire_kw):
    p = paper()
    front = dataclasses.replace(p.front, **tire_kw)
    rear = dataclasses.replace(p.rear, **tire_kw)
    return SingleTrack(dataclasses.replace(p, front=front, rear=rear))


PRESSURES = [Uniform(), Exponential(decay=2.0), Exponential(decay=0.3), Parabolic()]
CASES = [
    dict(carcass="flexible"),
    dict(carcass="rigid", phi=1.0),
    dict(carcass="rigid", sigma1=0.002, sigma2=0.0005),
    dict(carcass="rigid", mu=Stribeck(mu_c=0.7, mu_s=1.0, v_s=3.0, delta=2.0)),
    dict(carcass="rigid", mu=Constant(1.1), g=Stribeck(mu_c=0.8, mu_s=1.1, v_s=4.0, delta=1.5)),
    dict(carcass="flexible", eps=1e-4),
]


def test_phi_series_matches_direct():
    x = np.linspace(0.3, 0.7, 41)
    direct = -np.expm1(-x) / x
    dd = (np.exp(-x) * (1 + x) - 1) / x**2
    assert np.allclose(phi_fun(x), direct, rtol=1e-14, atol=0)
    assert np.allclose(dphi_fun(x), dd, rtol=1e-11, atol=0)
    assert phi_fun(np.array([0.0]))[0] == 1.0
    assert dphi_fun(np.array([0.0]))[0] == -0.5


@pytest.mark.parametrize("carcass", ["flexible", "rigid"])
def test_uniform_closed_form(carcass):
    """Uniform-pressure oracle: F̂ = 2 Fz μ [1 − (1 − e^{−a})/a] sign(α), a = σ̄0|α|/μ; ẑ = 2α(1 − e^{−aξ})/a."""
    m = _model(carcass=carcass, phi=0.92 if carcass == "flexible" else 1.0, mu=Constant(0.9))
    xi = np.linspace(0, 1, 11)
    for ax in m.axles:
        for alpha in (-0.3, -0.02, 1e-5, 0.004, 0.1, 0.7, 1.4):
            a = ax.sb0 * abs(alpha) / 0.9
            F = 2 * ax.Fz * 0.9 * (1 - (-math.expm1(-a)) / a) * math.copysign(1, alpha)
            assert steady_force(ax, alpha) == pytest.approx(F, rel=1e-12)
            z = 2 * alpha * (-np.expm1(-a * xi)) / a
            assert np.allclose(steady_profile(ax, alpha, xi), z, rtol=1e-12, atol=1e-16)


def test_cornering_stiffness_at_zero_is_FzsigmaL():
    m = SingleTrack(paper())
    C = steady_state(m, 0.0).C[0]
    assert C[0] == pytest.approx(2660 * 240 * 0.11, rel=1e-14)
    assert C[1] == pytest.approx(3720 * 269 * 0.09, rel=1e-14)


@pytest.mark.parametrize("pressure", PRESSURES, ids=lambda p: p.describe())
@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(f"{k}" for k in c))
def test_stiffness_matches_finite_differences(pressure, case):
    m = _model(pressure=pressure, **case)
    for ax in m.axles:
        for alpha in (-0.2, -0.03, 0.001, 0.02, 0.15, 0.5):
            h = 1e-6
            fd = (steady_force(ax, alpha + h) - steady_force(ax, alpha - h)) / (2 * h)
            C = cornering_stiffness(ax, alpha)
            assert C == pytest.approx(fd, rel=2e-7, abs=1e-3)


@pytest.mark.parametrize("pressure", PRESSURES, ids=lambda p: p.describe())
@pytest.mark.parametrize("case", CASES[:3], ids=lambda c: "-".join(c))
def test_profile_solves_nonlocal_ode(pressure, case):
    """ẑ solves Lemma prop:pass: ẑ' = −a ẑ + γ(ẑ), ẑ(0) = 0 (quadrature for the functionals)."""
    m = _model(pressure=pressure, **case)
    for ax in m.axles:
        for alpha in (-0.1, 0.01, 0.3):
            xi = np.linspace(1e-3, 1 - 1e-3, 201)
            z = lambda x, ax=ax, alpha=alpha: steady_profile(ax, alpha, x)  # noqa: E731
            Pz, z1, Pdpz = ax.functionals(z)
            gam = ax.source(alpha, Pz, z1, Pdpz)
            h = 1e-6
            dz = (z(xi + h) - z(xi - h)) / (2 * h)
            resid = dz - (-ax.a(alpha) * z(xi) + gam)
            assert np.max(np.abs(resid)) < 1e-7 * max(1.0, abs(gam))
            assert z(np.array([0.0]))[0] == 0.0


def test_force_from_profile_equals_steady_force():
    """F̂ by eq:functionPhi (force of the steady profile) equals the closed expression."""
    for case in CASES:
        for pr in PRESSURES:
            m = _model(pressure=pr, **case)
            for ax in m.axles:
                for alpha in (-0.2, 0.05):
                    z = lambda x, ax=ax, alpha=alpha: steady_profile(ax, alpha, x)  # noqa: E731
                    Pz, z1, Pdpz = ax.functionals(z)
                    assert ax.force(alpha, Pz, z1, Pdpz) == pytest.approx(steady_force(ax, alpha), rel=1e-11)


def test_exponential_pressure_laplace_closed_form():
    lam = 1.7
    pr = Exponential(decay=lam)
    for a in (0.0, 0.3, 5.0, 60.0):
        exact = lam / (-math.expm1(-lam)) * (-math.expm1(-(lam + a))) / (lam + a)
        assert pr.integrate(lambda x, a=a: np.exp(-a * x), scale=a) == pytest.approx(exact, rel=1e-13)


def test_table_pressure_reproduces_parabolic():
    xi = np.linspace(0, 1, 41)
    tab = Custom.from_table(xi, 6 * xi * (1 - xi)).check("tire.front.pressure")
    m1 = _model(pressure=tab, carcass="flexible")
    m2 = _model(pressure=Parabolic(), carcass="flexible")
    for a in (0.01, 0.2):
        assert steady_force(m1.axles[0], a) == pytest.approx(steady_force(m2.axles[0], a), rel=1e-10)


alphas = st.floats(min_value=-1.5, max_value=1.5, allow_nan=False)
tire_st = st.builds(
    dict,
    Fz=st.floats(100, 1e4),
    L=st.floats(0.02, 0.3),
    sigma0=st.floats(10, 2000),
    mu=st.floats(0.2, 1.5).map(Constant),
    carcass=st.sampled_from(["rigid", "flexible"]),
    pressure=st.sampled_from(PRESSURES),
)


@settings(max_examples=60, deadline=None)
@given(tire=tire_st, alpha=alphas)
def test_force_is_odd_and_bounded(tire, alpha):
    """F̂ is odd in α and bounded by 2 μ F_z (Dahl laws: σ1 = σ2 = 0, g = μ)."""
    p = paper()
    t = dataclasses.replace(p.front, phi=0.9 if tire["carcass"] == "flexible" else 1.0, **tire)
    m = SingleTrack(dataclasses.replace(p, front=t))
    ax = m.axles[0]
    F, Fm = steady_force(ax, alpha), steady_force(ax, -alpha)
    assert F == pytest.approx(-Fm, rel=1e-13, abs=1e-9)
    assert abs(F) <= 2 * t.mu.mu * t.Fz * (1 + 1e-13)
    assert cornering_stiffness(ax, alpha) >= 0.0


def test_rigid_sigma_terms_add_linear_stiffness():
    """With σ1, σ2 > 0 (LuGre), C̃(0) = 2Fz[σ̄0∫pξ + σ1 vx] + 2 Fz σ2 vx (μ = g)."""
    m = _model(carcass="rigid", phi=1.0, sigma1=0.003, sigma2=0.001)
    ax = m.axles[0]
    exp = 2 * ax.Fz * (ax.sb0 * 0.5 + 0.003 * ax.vx) + 2 * ax.Fz * 0.001 * ax.vx
    assert cornering_stiffness(ax, 0.0) == pytest.approx(exp, rel=1e-13)


def test_tire_params_default_g_is_mu():
    t = TireParams()
    assert t.gfun is t.mu


def _laplace(pr, a):
    """∫p e^{−aξ} in closed form (uniform, exponential, parabolic)."""
    if pr.name == "uniform":
        return -math.expm1(-a) / a
    if pr.name == "exponential":
        lam = pr.decay
        return lam / (-math.expm1(-lam)) * (-math.expm1(-(lam + a))) / (lam + a)
    e = math.exp(-a)
    return 6 * ((1 - e * (1 + a)) / a**2 - (2 - e * (a * a + 2 * a + 2)) / a**3)


@pytest.mark.parametrize("pressure", PRESSURES, ids=lambda p: p.describe())
@pytest.mark.parametrize("carcass", ["flexible", "rigid"])
def test_dahl_force_oracle_every_pressure(pressure, carcass):
    """For Dahl laws F̂ = 2 F_z μ (1 − ∫p e^{−aξ}) sign α, with closed-form Laplace transforms."""
    m = _model(pressure=pressure, carcass=carcass, phi=0.9 if carcass == "flexible" else 1.0, mu=Constant(0.8))
    for ax in m.axles:
        for alpha in (-0.4, -0.05, 0.02, 0.3, 1.5):
            a = ax.sb0 * abs(alpha) / 0.8
            F = 2 * ax.Fz * 0.8 * (1 - _laplace(pressure, a)) * math.copysign(1, alpha)
            assert steady_force(ax, alpha) == pytest.approx(F, rel=1e-10)


def test_large_a_accuracy():
    """σ0 = 2000 /m, L = 0.3 m, μ = 0.2, α = π/2: a ≈ 4700, still exact."""
    t = dataclasses.replace(paper().front, sigma0=2000.0, L=0.3, mu=Constant(0.2))
    m = SingleTrack(dataclasses.replace(paper(), front=t))
    ax = m.axles[0]
    a = 2000 * 0.3 * (math.pi / 2) / 0.2
    assert steady_force(ax, math.pi / 2) == pytest.approx(2 * t.Fz * 0.2 * (1 - (-math.expm1(-a)) / a), rel=1e-13)


def test_invalid_laws_and_pressures_rejected():
    from singletrack.errors import ParameterError

    with pytest.raises(ParameterError):
        Exponential(decay=0.0)
    with pytest.raises(ParameterError):
        Stribeck(delta=0.5)
    with pytest.raises(ParameterError):
        Constant(float("nan"))
    xi = np.linspace(0, 1, 11)
    bad = Custom.from_table(xi, 2 * np.ones_like(xi))
    with pytest.raises(ParameterError, match="normalized"):
        dataclasses.replace(paper().front, pressure=bad).validate("tire.front")


ALPHAS_ALL_LEVELS = np.concatenate([[0.0, 1e-12, -1e-7], np.geomspace(1e-5, 1.5, 60), -np.geomspace(3e-4, 1.2, 17)])


@pytest.mark.parametrize("carcass", ["flexible", "rigid"])
def test_uniform_closed_form_on_arrays(carcass):
    """One array call mixes every quadrature grading level: it still meets the closed form."""
    m = _model(carcass=carcass, phi=0.92 if carcass == "flexible" else 1.0, mu=Constant(0.9))
    al = ALPHAS_ALL_LEVELS[np.abs(ALPHAS_ALL_LEVELS) >= 1e-5]   # below, the closed form itself cancels
    for ax in m.axles:
        a = ax.sb0 * np.abs(al) / 0.9
        assert len({grading_level(float(v)) for v in a}) >= 3
        F = 2 * ax.Fz * 0.9 * (1 - (-np.expm1(-a)) / a) * np.sign(al)
        np.testing.assert_allclose(steady_force(ax, al), F, rtol=1e-12, atol=0)


@pytest.mark.parametrize("pressure", PRESSURES, ids=lambda p: type(p).__name__)
@pytest.mark.parametrize("case", CASES, ids=range(len(CASES)))
def test_array_equals_elementwise(pressure, case):
    """steady_state / steady_force / cornering_stiffness on an array = the same calls per element."""
    m = _model(pressure=pressure, **case)
    ss = steady_state(m, ALPHAS_ALL_LEVELS)
    for i, ax in enumerate(m.axles):
        one_F = np.array([steady_force(ax, float(v)) for v in ALPHAS_ALL_LEVELS])
        one_C = np.array([cornering_stiffness(ax, float(v)) for v in ALPHAS_ALL_LEVELS])
        np.testing.assert_allclose(ss.Fy[:, i], one_F, rtol=1e-14, atol=1e-12 * ax.Fz)
        np.testing.assert_allclose(ss.C[:, i], one_C, rtol=1e-14, atol=1e-12 * ax.Fz)


def test_scalar_only_callable_law():
    """A user friction law written for scalars (math.cos) gives the same forces as its numpy twin."""
    from singletrack.tire.friction import CallableLaw

    scalar = CallableLaw(func=lambda a, v: 0.9 + 0.1 * math.cos(a), dfunc=lambda a, v: -0.1 * math.sin(a))
    vector = CallableLaw(func=lambda a, v: 0.9 + 0.1 * np.cos(a), dfunc=lambda a, v: -0.1 * np.sin(a))
    al = np.linspace(-0.8, 0.8, 33)
    no_deriv = CallableLaw(func=lambda a, v: 0.9 + 0.1 * math.cos(a))
    ms, mv, mn = (_model(carcass="rigid", mu=law) for law in (scalar, vector, no_deriv))
    a, b, c = steady_state(ms, al), steady_state(mv, al), steady_state(mn, al)
    np.testing.assert_allclose(a.Fy, b.Fy, rtol=1e-14, atol=0)
    np.testing.assert_allclose(a.C, b.C, rtol=1e-14, atol=0)
    np.testing.assert_allclose(c.C, b.C, rtol=1e-8, atol=0)   # central differences of the law
