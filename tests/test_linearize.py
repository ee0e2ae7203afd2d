"""Linearization of the full ODE-PDE: coefficients against the model's own functions, input checks."""


import numpy as np
import pytest

from singletrack.errors import ConfigError
from singletrack.linearization import da_dalpha, db_dalpha, linearize, linearize_axle, zero_equilibrium
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.spectra.chebyshev import ChebyshevGrid, cheb_grid
from singletrack.steady import cornering_stiffness, equilibrium, steady_profile

from .cases import CASES, case_params


def _fd(f, x, h):
    return (f(x + h) - f(x - h)) / (2 * h)


# ------------------------------------------------------------------------------------------
# Chebyshev grid data (checked when built)
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 3, 8, 17, 40])
def test_chebyshev_grid_exact_on_polynomials(n):
    g = cheb_grid(n)
    x = g.nodes
    assert x[0] == 0.0 and x[-1] == 1.0 and np.all(np.diff(x) > 0)
    for k in range(n + 1):
        assert np.max(np.abs(g.D @ x**k - k * x ** max(k - 1, 0) * (k > 0))) < 1e-9 * n**2
    # Clenshaw-Curtis is exact on polynomials up to degree n
    for k in range(n + 1):
        assert g.weights @ x**k == pytest.approx(1.0 / (k + 1), rel=1e-13, abs=1e-15)


def test_chebyshev_grid_rejects_bad_data():
    g = cheb_grid(6)
    D = g.D.copy()
    D[2, 3] += 1e-3
    with pytest.raises(ValueError, match="rows of D"):
        ChebyshevGrid(6, g.nodes.copy(), D, g.weights.copy())
    w = g.weights.copy()
    w[1] += 1e-6
    with pytest.raises(ValueError, match="Clenshaw"):
        ChebyshevGrid(6, g.nodes.copy(), g.D.copy(), w)


def test_chebyshev_spectral_accuracy():
    errs = []
    for n in (6, 10, 14, 18):
        g = cheb_grid(n)
        f = np.exp(-3.0 * g.nodes) * np.cos(5 * g.nodes)
        df = -3 * f - 5 * np.exp(-3.0 * g.nodes) * np.sin(5 * g.nodes)
        errs.append(np.max(np.abs(g.D @ f - df)))
    assert errs[-1] < 1e-7
    assert all(b < 0.1 * a for a, b in zip(errs, errs[1:], strict=False))  # geometric decay


# ------------------------------------------------------------------------------------------
# coefficients against the model's functions
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("alpha", [0.0, 0.021, -0.047])
def test_axle_coefficients_match_model_functions(case, alpha):
    m = SingleTrack(case_params(case))
    for ax in m.axles:
        lin = linearize_axle(ax, alpha)
        # steady profile and its functionals
        nodes, w = ax.pressure.quadrature(scale=max(lin.a, 1.0))
        zs = steady_profile(ax, alpha, nodes)
        Pz = float(w @ zs)
        assert lin.Pz == pytest.approx(Pz, rel=1e-12, abs=1e-16)
        Pd = float(np.dot(w / ax.pressure.p(nodes) * ax.pressure.dp(nodes), zs)) if not np.any(
            ax.pressure.p(nodes) == 0) else 0.0
        z1 = float(steady_profile(ax, alpha, np.array([1.0]))[0])
        # the functionals' coefficients: finite differences of the model's source and force
        for fun, coefs in ((ax.source, (lin.gP, lin.g1, lin.gD)), (ax.force, (lin.FP, lin.F1, lin.FD))):
            base = np.array([Pz, z1, Pd])
            for j in range(3):
                e = np.zeros(3)
                e[j] = 1e-3
                d = (fun(alpha, *(base + e)) - fun(alpha, *(base - e))) / 2e-3
                assert coefs[j] == pytest.approx(float(d), rel=1e-9, abs=1e-9 * (1 + abs(float(d))))
        if alpha != 0.0:
            h = 1e-6 * abs(alpha)
            assert lin.da == pytest.approx(float(_fd(ax.a, alpha, h)), rel=1e-7)
            assert lin.db == pytest.approx(float(_fd(ax.b, alpha, h)), rel=1e-7)
            # α-derivative of source and force at fixed functionals
            dg = _fd(lambda a, ax=ax, v=(Pz, z1, Pd): ax.source(a, *v), alpha, h)
            dF = _fd(lambda a, ax=ax, v=(Pz, z1, Pd): ax.force(a, *v), alpha, h)
            assert lin.galpha == pytest.approx(float(dg), rel=1e-7)
            assert lin.Falpha == pytest.approx(float(dF), rel=1e-7, abs=1e-6 * abs(lin.FP))
        else:
            assert lin.Pz == 0.0 and lin.k == 0.0 and not lin.forced
            assert lin.db == pytest.approx(float(_fd(ax.b, 0.0, 1e-7)), rel=1e-7)
        assert lin.C == pytest.approx(float(cornering_stiffness(ax, alpha)), rel=1e-14)


def test_abs_derivative_at_zero_is_irrelevant():
    """At α* = 0, ε = 0 the value used for a'(0) multiplies z* = 0: no effect on any coefficient."""
    m = SingleTrack(paper())
    ax = m.axles[0]
    assert da_dalpha(ax, 0.0) == 0.0
    lin = linearize_axle(ax, 0.0)
    assert lin.forcing(np.linspace(0, 1, 5)).tolist() == [0.0] * 5
    assert db_dalpha(ax, 0.0) == pytest.approx(2 * 0.92)


@pytest.mark.parametrize("case", ["flexible-uniform", "rigid-lugre", "flexible-parabolic-eps"])
def test_linearized_pde_matches_nonlinear_rhs(case, rng):
    """J·v of the collocated linear operator equals the directional derivative of the model's pde_rhs."""
    from singletrack.spectra.collocation import chebyshev_matrix

    m = SingleTrack(case_params(case, 20.0))
    eq = equilibrium(m, yaw_rate=0.25)
    assert eq.success
    lin = linearize(m, eq)
    n = 40
    A = chebyshev_matrix(lin, n)
    g = cheb_grid(n)
    xi = g.nodes
    # a smooth perturbation with z(0) = 0 and a state perturbation
    dX = rng.normal(scale=[1e-2, 1e-1])
    cz = rng.normal(size=(2, 4))
    dz = np.stack([xi * np.polynomial.polynomial.polyval(xi, cz[i]) for i in range(2)], axis=1)
    v = np.concatenate([dX, dz[1:, 0], dz[1:, 1]])
    Jv = A @ v
    # directional derivative of the nonlinear model, by central differences
    h = 1e-6

    def rhs(eps):
        X = eq.X + eps * dX
        al = m.alpha(X, eq.U)
        Fy, zt = [], []
        for i, ax in enumerate(m.axles):
            zi = steady_profile(ax, eq.alpha[i], xi) + eps * dz[:, i]
            dzi = g.D @ zi
            w = g.weights
            Pz = float(w @ (ax.pressure.p(xi) * zi))
            Pd = float(w @ (ax.pressure.dp(xi) * zi))
            z1 = float(zi[-1])
            Fy.append(ax.force(al[i], Pz, z1, Pd))
            zt.append(ax.pde_rhs(al[i], zi, dzi, Pz, z1, Pd)[1:])
        return np.concatenate([m.vehicle_rhs(X, np.array(Fy)), *zt])

    fd = (rhs(h) - rhs(-h)) / (2 * h)
    assert np.max(np.abs(Jv - fd)) < 1e-5 * np.max(np.abs(fd))


def test_zero_equilibrium_is_exact(paper_model):
    eq = zero_equilibrium(paper_model)
    assert eq.success and np.all(eq.X == 0) and np.all(eq.alpha == 0)
    ref = equilibrium(paper_model, yaw_rate=0.0)
    assert np.allclose(ref.X, 0.0, atol=1e-15)
    assert eq.C == pytest.approx(ref.C, rel=1e-14)


# ------------------------------------------------------------------------------------------
# input checks
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("gain, what", [
    ([[1.0, 2.0]], "2×2"),
    ([1.0, 2.0, 3.0], "2×2"),
    ([[1.0, float("nan")], [0.0, 0.0]], "finite"),
    ("big", "2×2"),
])
def test_bad_gain_names_argument(paper_model, gain, what):
    with pytest.raises(ConfigError, match=what) as e:
        linearize(paper_model, gain=gain)
    assert "`gain`" in str(e.value)


def test_gain_second_row_needs_rear_steering(paper_model):
    with pytest.raises(ConfigError, match="chi"):
        linearize(paper_model, gain=[[2.0, -0.4], [0.1, 0.0]])


@pytest.mark.parametrize("delay", [-0.01, float("inf"), "soon"])
def test_bad_delay_names_argument(paper_model, delay):
    with pytest.raises(ConfigError, match="delay"):
        linearize(paper_model, gain=[[2.0, -0.4], [0.0, 0.0]], delay=delay)


def test_delay_structure(paper_model):
    F = [[2.038, -0.458], [0.0, 0.0]]
    lin0 = linearize(paper_model, gain=F)
    lind = linearize(paper_model, gain=F, delay=0.02)
    assert not lin0.delayed and lind.delayed
    assert np.allclose(lin0.Kx, lind.Kx + lind.Kd)
    assert np.all(lin0.Kd == 0)
    assert not linearize(paper_model, delay=0.02).delayed  # no gain: the delay does nothing
