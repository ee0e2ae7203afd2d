"""Equilibria eq:equilibrium for given steering, and the inverse problem."""

import numpy as np
import pytest

from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.steady import equilibrium, steady_state


def test_zero_steering_gives_zero_equilibrium(paper_model):
    eq = equilibrium(paper_model)
    assert eq.success and np.allclose(eq.X, 0) and np.allclose(eq.alpha, 0)


@pytest.mark.parametrize("r", [0.01, 0.05, -0.08, 0.1])
def test_yaw_target_is_an_equilibrium(paper_model, r):
    eq = equilibrium(paper_model, yaw_rate=r)
    assert eq.success, eq.message
    assert eq.X[1] == pytest.approx(r)
    assert eq.residual < 1e-10
    # forward solve from that point returns the same state
    back = equilibrium(paper_model, U=eq.U, X0=eq.X)
    assert back.success and np.allclose(back.X, eq.X, atol=1e-10)


def test_lateral_acceleration_target(paper_model):
    eq = equilibrium(paper_model, lateral_acceleration=2.0)
    assert eq.X[1] == pytest.approx(2.0 / 50)
    assert eq.success


def test_force_balance_at_equilibrium():
    m = SingleTrack(paper().with_vx(20.0))
    eq = equilibrium(m, U=[0.02, 0.0])
    assert eq.success
    Fy = steady_state(m, eq.alpha[None, :]).Fy[0]
    v = m.params.vehicle
    assert v.l1 * Fy[0] == pytest.approx(v.l2 * Fy[1], rel=1e-9)
    assert Fy.sum() == pytest.approx(-v.m * v.vx * eq.X[1], rel=1e-9)


def test_target_beyond_friction_limit_fails_with_status(paper_model):
    eq = equilibrium(paper_model, lateral_acceleration=30.0)  # > μ g
    assert not eq.success and eq.status < 0
    assert "saturates" in eq.message
    assert np.all(np.isfinite(eq.X))


def test_bad_arguments():
    m = SingleTrack(paper())
    with pytest.raises(ValueError, match="only one"):  # ParameterError is a ValueError
        equilibrium(m, U=[0, 0], yaw_rate=0.1)
    with pytest.raises(ValueError, match="two finite"):
        equilibrium(m, U=[np.nan, 0])
    with pytest.raises(ValueError, match="chi"):
        equilibrium(m, yaw_rate=0.1, steer="rear")


def test_all_equilibria_near_a_fold(paper_model):
    """Near a fold of the oversteer vehicle three equilibria coexist; all are found and verified."""
    eq = equilibrium(paper_model, U=[2.65e-4, 0.0])
    rs = [eq.X[1], *eq.extra["other_yaw_rates"]]
    assert len(rs) == 3
    for r in rs:
        e = equilibrium(paper_model, yaw_rate=r)
        assert e.success and e.U[0] == pytest.approx(2.65e-4, rel=1e-7)


def test_equilibria_with_a_non_monotone_stribeck_force():
    import dataclasses

    from singletrack.tire.friction import Stribeck

    p = paper()
    kw = dict(carcass="rigid", phi=1.0, mu=Stribeck(mu_c=0.6, mu_s=1.0, v_s=3.0, delta=2.0))
    p = dataclasses.replace(p.with_vx(20.0), front=dataclasses.replace(p.front, **kw),
                            rear=dataclasses.replace(p.rear, **kw))
    m = SingleTrack(p)
    eq = equilibrium(m, U=[0.01, 0.0])
    assert eq.success and eq.residual < 1e-9
    back = equilibrium(m, yaw_rate=eq.X[1])
    assert back.U[0] == pytest.approx(0.01, rel=1e-8)
