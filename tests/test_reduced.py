"""Reduced model: paper numbers from the equations, Jacobian check, critical speed, design."""

import dataclasses
import math

import numpy as np
import pytest

from singletrack.control.laws import feedback_law
from singletrack.control.synthesis import design
from singletrack.errors import DesignError
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.reduced import critical_speed, reduce, reduced_jacobian, reduced_rhs
from singletrack.steady import equilibrium, steady_state
from singletrack.tire.friction import Stribeck
from singletrack.tire.pressure import Exponential


def test_paper_reduced_numbers(paper_model):
    red = reduce(paper_model)
    assert red.C == pytest.approx([70224.0, 90061.2], rel=1e-14)
    assert red.tau_X == pytest.approx(2.98, abs=0.005)
    assert red.understeer_index == pytest.approx(1.0916, abs=1e-4)
    assert red.critical_speed == pytest.approx(58.27, abs=0.01)
    assert red.hurwitz
    assert sorted(red.eigenvalues.real) == pytest.approx([-4.4075, -0.33539], abs=1e-4)
    assert red.tau_z == pytest.approx(0.002)
    assert red.ratio == pytest.approx(6.7e-4, abs=1e-5)


def test_vx1_reduced_eigenvalues():
    red = reduce(SingleTrack(paper().with_vx(1.0)))
    assert sorted(red.eigenvalues.real) == pytest.approx([-125.83, -111.32], abs=0.01)
    assert red.ratio == pytest.approx(11.13, abs=0.01)


def _jacobian(f, X, h=1e-7):
    J = np.empty((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        J[:, j] = (f(X + e) - f(X - e)) / (2 * h)
    return J


@pytest.mark.parametrize("U", [(0.0, 0.0), (0.01, 0.0), (-0.02, 0.0)])
@pytest.mark.parametrize("variant", ["paper", "exponential-stribeck"])
def test_linearization_matches_numerical_jacobian(U, variant):
    p = paper().with_vx(30.0)
    if variant != "paper":
        kw = dict(carcass="rigid", phi=1.0, pressure=Exponential(decay=1.0),
                  mu=Stribeck(mu_c=0.8, mu_s=1.0, v_s=3.0, delta=2.0))
        p = dataclasses.replace(p, front=dataclasses.replace(p.front, **kw), rear=dataclasses.replace(p.rear, **kw))
    m = SingleTrack(p)
    eq = equilibrium(m, U=np.array(U))
    assert eq.success, eq.message
    red = reduce(m, eq)
    J = _jacobian(lambda X: reduced_rhs(m, X, np.array(U)), eq.X)
    assert np.allclose(red.A, J, rtol=1e-6, atol=1e-6 * np.max(np.abs(J)))
    # input matrix: derivative with respect to U
    Gnum = np.empty((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = 1e-7
        Gnum[:, j] = (reduced_rhs(m, eq.X, np.array(U) + e) - reduced_rhs(m, eq.X, np.array(U) - e)) / 2e-7
    assert np.allclose(red.G, Gnum, rtol=1e-6, atol=1e-9)


def test_critical_speed_is_where_det_vanishes(paper_model):
    red = reduce(paper_model)
    m_at = SingleTrack(paper().with_vx(red.critical_speed))
    A = reduce(m_at).A
    assert abs(np.linalg.det(A)) < 1e-9 * np.linalg.norm(A) ** 2
    above = reduce(SingleTrack(paper().with_vx(red.critical_speed * 1.01)))
    assert not above.hurwitz
    assert critical_speed(1.0, 1.0, 1000.0, 1.0, 2.0) == math.inf


def test_to_statespace(paper_model):
    import control

    sys = reduce(paper_model).to_statespace()
    assert isinstance(sys, control.StateSpace)
    assert np.allclose(np.sort(np.real(sys.poles())), np.sort(reduce(paper_model).eigenvalues.real))


def test_pole_placement_front_only(paper_model):
    red = reduce(paper_model)
    d = design(red, (-10, -15))
    assert d.F == pytest.approx(np.array([[2.033, -0.457], [0, 0]]), abs=5e-4)
    assert np.sort(d.closed_loop_eigenvalues.real) == pytest.approx([-15, -10], abs=1e-9)
    assert np.all(d.F[1] == 0)
    assert d.ratio_closed == pytest.approx(0.02, rel=1e-9)


def test_pole_placement_complex_and_vx1():
    red = reduce(SingleTrack(paper().with_vx(1.0)))
    d = design(red, (-5, -7.5))
    assert np.sort(d.closed_loop_eigenvalues.real) == pytest.approx([-7.5, -5], abs=1e-8)
    assert d.ratio_closed == pytest.approx(0.5, rel=1e-9)
    d2 = design(reduce(SingleTrack(paper())), (-3 + 2j, -3 - 2j))
    ev = sorted(d2.closed_loop_eigenvalues, key=lambda e: e.imag)
    assert np.allclose(ev, [-3 - 2j, -3 + 2j], atol=1e-8)


def _awd():
    p = paper()
    return SingleTrack(dataclasses.replace(p, vehicle=dataclasses.replace(p.vehicle, chi=1)))


def test_all_wheel_closed_form_and_place_and_lqr():
    red = reduce(_awd())
    d = design(red, method="closed_form", rho=8.0)
    assert np.allclose(d.closed_loop_eigenvalues, [-8, -8], atol=1e-9)
    F = -np.linalg.solve(red.G, 8 * np.eye(2) + red.A)
    assert np.allclose(d.F, F)
    d2 = design(red, (-6, -9))
    assert np.sort(d2.closed_loop_eigenvalues.real) == pytest.approx([-9, -6], abs=1e-8)
    d3 = design(red, method="lqr")
    assert np.all(d3.closed_loop_eigenvalues.real < 0)
    d4 = design(reduce(SingleTrack(paper().with_vx(70.0))), method="lqr")  # unstable open loop
    assert np.all(d4.closed_loop_eigenvalues.real < 0)
    assert d4.F[1].tolist() == [0.0, 0.0]


def uncontrollable_params():
    """Iz < m l1 l2 and vx² = C2 (l1+l2)(m l1 l2 − Iz)/(m² l1²) make (Ã1, b1) uncontrollable."""
    p = paper()
    v = dataclasses.replace(p.vehicle, Iz=1000.0)
    C2 = 3720 * 269 * 0.09
    vx = math.sqrt(C2 * (v.l1 + v.l2) * (v.m * v.l1 * v.l2 - v.Iz) / (v.m**2 * v.l1**2))
    return dataclasses.replace(p, vehicle=dataclasses.replace(v, vx=vx))


def test_uncontrollable_pair_raises():
    red = reduce(SingleTrack(uncontrollable_params()))
    with pytest.raises(DesignError, match="not controllable"):
        design(red, (-10, -15))
    with pytest.raises(DesignError, match="all-wheel"):
        design(reduce(SingleTrack(paper())), method="closed_form", rho=1.0)
    with pytest.raises(DesignError, match="conjugate"):
        design(reduce(SingleTrack(paper())), (-1 + 1j, -2))


def test_critical_speed_with_speed_dependent_stiffness():
    """LuGre σ1, σ2 make C̃(0) grow with v_x: the critical speed solves det Ã1(v; C̃(v)) = 0."""
    p = paper()
    kw = dict(carcass="rigid", sigma1=0.01, sigma2=0.005)
    p = dataclasses.replace(p, front=dataclasses.replace(p.front, **kw), rear=dataclasses.replace(p.rear, **kw))
    vcr = reduce(SingleTrack(p)).critical_speed
    A = reduce(SingleTrack(p.with_vx(vcr))).A
    assert abs(np.linalg.det(A)) < 1e-9 * np.linalg.norm(A) ** 2
    C = reduce(SingleTrack(p)).C
    assert vcr > critical_speed(C[0], C[1], 1300.0, 1.4, 1.0)  # the fixed-C̃ formula is off
    assert math.isnan(critical_speed(1.0, -1.0, 1000.0, 1.0, 1.0))


def test_design_refuses_failed_equilibrium_and_unstable_poles():
    m = SingleTrack(paper())
    bad = equilibrium(m, lateral_acceleration=30.0)
    with pytest.raises(DesignError, match="not an equilibrium"):
        design(reduce(m, bad), (-10, -15))
    with pytest.raises(DesignError, match="negative real part"):
        design(reduce(m), (-10, 10))


def test_results_to_xarray(paper_model, tmp_path):
    red = reduce(paper_model)
    d = design(red, (-10, -15))
    for ds in (red.to_xarray(), d.to_xarray(), red.equilibrium.to_xarray()):
        ds.to_netcdf(tmp_path / "x.nc")
    assert float(red.to_xarray().attrs["tau_X"]) == pytest.approx(red.tau_X)
    assert d.to_xarray()["F"].sel(input="delta1", state="r") == pytest.approx(d.F[0, 1])


def test_reduced_rhs_broadcasts_over_states(paper_model, rng):
    """One field for one state or a batch: with the table, a batch is exactly a loop of single
    calls; with the exact force it is equal to rounding (one quadrature matrix product)."""
    m = paper_model
    X = rng.normal(scale=[0.05, 0.3], size=(6, 20, 2))
    U = rng.normal(scale=0.02, size=(6, 20, 2))
    for force in ("table", "exact"):
        f = reduced_rhs(m, X, U, force=force)
        assert f.shape == X.shape
        singles = np.array([[reduced_rhs(m, X[i, j], U[i, j], force=force) for j in range(20)] for i in range(6)])
        if force == "table":
            assert np.array_equal(f, singles)
        else:
            assert np.allclose(f, singles, rtol=1e-13, atol=1e-13 * np.max(np.abs(f)))
    # the single state: A1 X + G1 F̂(A2 X + G2 U) with the exact steady force, as it always was
    x, u = X[0, 0], U[0, 0]
    al = m.alpha(x, u)
    assert np.array_equal(reduced_rhs(m, x, u), m.vehicle_rhs(x, steady_state(m, al[None, :]).Fy[0]))
    # the table is the exact force to its interpolation error (TABLE_RTOL × max|F̂|)
    ex, tab = reduced_rhs(m, X, U), reduced_rhs(m, X, U, force="table")
    assert np.max(np.abs(tab - ex)) <= 1e-8 * np.max(np.abs(ex))
    assert np.max(np.abs(tab - ex)) > 0        # two forces, not one
    with pytest.raises(ValueError, match="^force: 'tabulated' given"):
        reduced_rhs(m, x, u, force="tabulated")


@pytest.mark.parametrize("gain", [None, [[2.038, -0.458], [0.0, 0.0]], [[-0.3, -0.2], [0.1, 0.05]]])
def test_reduced_jacobian_is_the_closed_loop_fields_jacobian(gain):
    p = paper().with_vx(30.0)
    p = dataclasses.replace(p, vehicle=dataclasses.replace(p.vehicle, chi=1))   # both rows of F act
    m = SingleTrack(p)
    eq = equilibrium(m, U=np.array([0.01, 0.0]))
    J = _jacobian(lambda X: reduced_rhs(m, X, feedback_law(eq.U, gain, X, eq.X)), eq.X)
    A = reduced_jacobian(m, eq.C, gain)
    assert np.allclose(A, J, rtol=1e-6, atol=1e-6 * np.max(np.abs(J)))
    if gain is None:
        assert np.array_equal(A, reduce(m, eq).A)
