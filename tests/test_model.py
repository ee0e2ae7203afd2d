"""The general state-space form eq:originalSystems against the physical per-axle equations."""


import numpy as np
import pytest

from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.tire.pressure import gauss_legendre_panels

from .cases import CASES, case_params


def _model(case, vx=50.0):
    return SingleTrack(case_params(case, vx))


def _random_state(rng):
    """Smooth random z_i(ξ) = ξ Σ c_k ξ^k (z(0) = 0), with exact derivative."""
    coef = rng.normal(scale=0.05, size=(2, 5))

    def z(x):
        x = np.asarray(x)
        return np.stack([x * np.polynomial.polynomial.polyval(x, coef[i]) for i in range(2)], axis=-1)

    def dz(x):
        x = np.asarray(x)
        out = []
        for i in range(2):
            c = coef[i]
            out.append(np.polynomial.polynomial.polyval(x, c) + x * np.polynomial.polynomial.polyval(
                x, np.polynomial.polynomial.polyder(c)))
        return np.stack(out, axis=-1)

    X = rng.normal(scale=[0.05, 0.3])
    U = rng.normal(scale=0.03, size=2)
    return X, U, z, dz


@pytest.mark.parametrize("case", list(CASES))
def test_general_form_equals_physical_equations(case, rng):
    for vx in (50.0, 3.0):
        m = _model(case, vx)
        gf = m.general_form()
        xi, w = gauss_legendre_panels(np.linspace(0, 1, 5), n=24)
        for _ in range(5):
            X, U, z, dz = _random_state(rng)
            Xdot_g, zt_g = gf.rhs(X, U, xi, w, z(xi), dz(xi), z(np.array([1.0]))[0])
            Pz, z1, Pdpz = [], [], []
            for i, ax in enumerate(m.axles):
                f = lambda x, i=i, z=z: z(x)[..., i]  # noqa: E731
                a, b, c = ax.functionals(f)
                Pz.append(a), z1.append(b), Pdpz.append(c)
            Xdot_p, gam, a, Fy = m.rhs_from_functionals(X, U, Pz, z1, Pdpz)
            al = m.alpha(X, U)
            zt_p = np.stack([m.axles[i].pde_rhs(al[i], z(xi)[:, i], dz(xi)[:, i], Pz[i], z1[i], Pdpz[i])
                             for i in range(2)], axis=-1)
            assert np.allclose(Xdot_g, Xdot_p, rtol=1e-11, atol=1e-13)
            assert np.allclose(zt_g, zt_p, rtol=1e-11, atol=1e-9 * np.max(np.abs(zt_p)))


def test_physical_force_uses_total_derivative(rng):
    """F = Fz ∫p[σ̄0 z + σ̄1 dz/dt] + 2Fzσ̄2 α, with dz/dt = ∂z/∂t + c ∂z/∂ξ (eq:Fi)."""
    m = _model("rigid-lugre")
    xi, w = gauss_legendre_panels(np.linspace(0, 1, 5), n=24)
    X, U, z, dz = _random_state(rng)
    al = m.alpha(X, U)
    for i, ax in enumerate(m.axles):
        f = lambda x, i=i: z(x)[..., i]  # noqa: E731
        Pz, z1, Pdpz = ax.functionals(f)
        zt = ax.pde_rhs(al[i], z(xi)[:, i], dz(xi)[:, i], Pz, z1, Pdpz)
        total = zt + ax.c * dz(xi)[:, i]
        pw = w * ax.pressure.p(xi)
        F = ax.Fz * np.dot(pw, ax.sb0 * z(xi)[:, i] + ax.sb1 * total) + 2 * ax.Fz * ax.sb2 * al[i]
        assert ax.force(al[i], Pz, z1, Pdpz) == pytest.approx(F, rel=1e-12)


def test_paper_literal_K2_h1_miss_one_over_tau_z(rng):
    """docs/discrepancies.md: eq:MatricesOOO drops 1/τ_z on the σ̄1 terms; restoring it gives our form."""
    m = _model("rigid-lugre")
    tz = m.tau_z
    lit = m.general_form(paper_literal=True)
    ours = m.general_form()
    xi = np.linspace(0, 1, 7)
    assert np.allclose(lit.K2(xi) / tz, ours.K2(xi), rtol=1e-14)
    # h1 = 2Fz(σ̄1 μ/(L̄_i g)/τ_z + σ̄2)α: subtract the σ̄2 part, then compare
    al = np.array([0.02, -0.01])
    h2part = np.array([2 * ax.Fz * ax.sb2 * al[i] for i, ax in enumerate(m.axles)])
    assert np.allclose((lit.h1(al) - h2part) / tz, ours.h1(al) - h2part, rtol=1e-12)
    # and the literal form does not match the physical force when σ1 > 0
    xi, w = gauss_legendre_panels(np.linspace(0, 1, 5), n=24)
    X, U, z, dz = _random_state(rng)
    Xl, _ = lit.rhs(X, U, xi, w, z(xi), dz(xi), z(np.array([1.0]))[0])
    Xo, _ = ours.rhs(X, U, xi, w, z(xi), dz(xi), z(np.array([1.0]))[0])
    assert not np.allclose(Xl, Xo, rtol=1e-3)


def test_flexible_kernels_match_parametrization_2():
    m = _model("flexible-exponential")
    gf = m.general_form()
    Lb = m.params.Lbar_value
    xi = np.array([0.0, 0.4, 1.0])
    for i, ax in enumerate(m.axles):
        Lbi = ax.L / Lb
        assert np.allclose(gf.K3(xi)[:, i, i], -ax.psi * ax.pressure.p(xi))
        assert np.allclose(gf.K4(xi)[:, i, i], -ax.psi / Lbi * ax.pressure.dp(xi))
        assert gf.K5[i, i] == pytest.approx(ax.psi / Lbi * ax.pressure.p1)
        assert gf.Lam[i, i] == pytest.approx(1 / Lbi)
        assert np.allclose(gf.K2(xi), 0.0)
        assert gf.h2(np.array([0.01, 0.02]))[i] == pytest.approx(2 * ax.phi / Lbi * [0.01, 0.02][i])
    assert m.tau_z == pytest.approx(0.1 / 50)


def test_vehicle_matrices():
    m = SingleTrack(paper())
    X = np.array([0.01, 0.2])
    F = np.array([1000.0, -500.0])
    beta_dot = -(F[0] + F[1]) / (1300 * 50) - X[1]
    r_dot = -(1.4 * F[0] - 1.0 * F[1]) / 2000
    assert np.allclose(m.vehicle_rhs(X, F), [beta_dot, r_dot])
    al = m.alpha(X, [0.02, 0.05])
    assert np.allclose(al, [X[0] + 1.4 * X[1] / 50 - 0.02, X[0] - 1.0 * X[1] / 50])  # χ = 0


def test_sigma_and_h2_match_the_printed_parametrizations():
    """Σ and h2 against eq:MatricesOOO / eq:MatricesOOO2 typed from the paper (not from AxleModel)."""
    Lb = 0.1
    al = np.array([0.03, -0.02])
    m = _model("rigid-lugre")
    gf = m.general_form()
    for i, (t, Lbi) in enumerate(((m.params.front, 0.11 / Lb), (m.params.rear, 0.09 / Lb))):
        mu = g = 1.0
        assert gf.Sigma(al)[i, i] == pytest.approx(-(t.sigma0 * t.L) * abs(al[i]) / (Lbi * g), rel=1e-14)
        assert gf.h2(al)[i] == pytest.approx(2 * mu / (Lbi * g) * al[i], rel=1e-14)
    m = _model("flexible-uniform")
    gf = m.general_form()
    for i, (t, Lbi) in enumerate(((m.params.front, 0.11 / Lb), (m.params.rear, 0.09 / Lb))):
        assert gf.Sigma(al)[i, i] == pytest.approx(-(t.sigma0 * t.L) * abs(al[i]) / (Lbi * 1.0), rel=1e-14)
        assert gf.h2(al)[i] == pytest.approx(2 * 0.92 / Lbi * al[i], rel=1e-14)


def test_alpha_and_vehicle_rhs_broadcast_a_batch_is_a_loop_of_singles(rng):
    """α = A2 X + G2 U and Ẋ = A1 X + G1 F over leading dimensions, state by state the same bits as
    single calls (a stacked matrix-vector product, not X @ A.T, whose rounding differs)."""
    for case in ("paper", *CASES):
        m = _model(case) if case != "paper" else SingleTrack(paper())
        X = rng.normal(scale=[0.05, 0.3], size=(4, 25, 2))
        U = rng.normal(scale=0.03, size=(4, 25, 2))
        Fy = rng.normal(scale=3e3, size=(4, 25, 2))
        al, xd = m.alpha(X, U), m.vehicle_rhs(X, Fy)
        assert al.shape == xd.shape == X.shape
        assert np.array_equal(al, np.array([[m.alpha(X[i, j], U[i, j]) for j in range(25)] for i in range(4)]))
        assert np.array_equal(xd, np.array([[m.vehicle_rhs(X[i, j], Fy[i, j]) for j in range(25)] for i in range(4)]))
        # one steering for many states, and the single state as before: A2 @ X + G2 @ U
        u = U[0, 0]
        assert np.array_equal(m.alpha(X, u), np.array([[m.alpha(x, u) for x in row] for row in X]))
        x = X[0, 0]
        assert np.array_equal(m.alpha(x, u), m.A2 @ x + m.G2 @ u)
        assert np.array_equal(m.vehicle_rhs(x, Fy[0, 0]), m.A1 @ x + m.G1 @ Fy[0, 0])
        # a non-contiguous batch (every other column of a Fortran array) as well
        Xf = np.asfortranarray(rng.normal(scale=[0.05, 0.3], size=(30, 2)))[::2]
        assert np.array_equal(m.alpha(Xf, u), np.array([m.alpha(x_, u) for x_ in Xf]))


@pytest.mark.parametrize("X, U, name", [(np.zeros(3), np.zeros(2), "X"), (np.zeros((4, 2)), np.zeros((4, 1)), "U"),
                                        (0.0, np.zeros(2), "X")])
def test_alpha_shape_error_names_the_argument(paper_model, X, U, name):
    with pytest.raises(ValueError, match=f"^{name}: shape"):
        paper_model.alpha(X, U)
