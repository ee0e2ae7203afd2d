"""Schemes: registry, declared order against an exact solution, stability refusal, agreement.

The convergence test is parametrized over the registry (a new scheme is tested the day it is
registered). Exact solution: rigid carcass on a frozen vehicle (tire test rig) with a smooth
prescribed slip α1(t) = α0 − A sin(ωt); along characteristics
z(ξ, t) = ∫ exp(−∫_s^t c a) c b(s) ds from the entry time max(0, t − ξ/c), so
F_y1(t) = F_z σ̄0 ∫_0^1 z dξ is a smooth double integral, evaluated by Gauss-Legendre to
round-off.
"""

import dataclasses
import math

import numpy as np
import pytest

from singletrack.control.laws import Sine
from singletrack.errors import SchemeError
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.schemes import SCHEMES, Characteristics, DelayReduction, Scheme, Upwind, get_scheme
from singletrack.simulation import simulate
from singletrack.steady import steady_force
from singletrack.tire.pressure import Exponential

X0_RIG = (0.05, 0.0)
AMP, FREQ = 0.02, 20.0
T_RIG = 0.03


def _rigid_model():
    p = paper()
    kw = dict(carcass="rigid", phi=1.0)
    return SingleTrack(dataclasses.replace(p, front=dataclasses.replace(p.front, **kw),
                                           rear=dataclasses.replace(p.rear, **kw)))


def _exact_force_front(model, t_eval):
    """F_y1(t) of the rigid carcass (uniform p, μ = g = 1) for α1(t) = α0 − A sin(ωt)."""
    ax = model.axles[0]
    v = model.params.vehicle
    al0 = X0_RIG[0] + v.l1 * X0_RIG[1] / v.vx
    w = 2 * math.pi * FREQ
    c, sb0 = ax.c, ax.sb0
    x, wq = np.polynomial.legendre.leggauss(48)

    def alpha(s):
        return al0 - AMP * np.sin(w * s)

    def A(s):  # ∫_0^s c a, a = σ̄0 α (α > 0)
        return c * sb0 * (al0 * s + AMP / w * (np.cos(w * s) - 1.0))

    out = []
    for t in t_eval:
        # ξ in [0, 1]: entry time τ = max(0, t − ξ/c); split at ξ = ct where τ hits 0
        def z_of_xi(xi, t=t):
            tau = np.maximum(0.0, t - xi / c)
            vals = np.empty_like(xi)
            for k, ta in enumerate(tau):
                if t - ta <= 0:
                    vals[k] = 0.0
                    continue
                s = ta + (t - ta) * 0.5 * (x + 1)
                ws = (t - ta) * 0.5 * wq
                vals[k] = np.sum(ws * np.exp(-(A(t) - A(s))) * c * 2.0 * alpha(s))
            return vals

        edges = [0.0, min(1.0, c * t), 1.0]
        tot = 0.0
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            if hi > lo:
                xi = lo + (hi - lo) * 0.5 * (x + 1)
                tot += np.sum((hi - lo) * 0.5 * wq * z_of_xi(xi))
        out.append(ax.Fz * sb0 * tot)
    return np.array(out)


def _levels(cls):
    """(settings, step) refinement levels for a scheme class."""
    if cls is Upwind:
        return [(dict(nxi=n, dt=0.5 / (n * 454.5454545454545)), 1.0 / n) for n in (40, 80, 160)]
    if cls is DelayReduction:  # fixed-step DOP853
        return [(dict(dt=dt), dt) for dt in (1.6e-3, 8e-4, 4e-4)]
    return [(dict(dt=dt), dt) for dt in (2e-4, 1e-4, 5e-5)]


def test_registry_names_classes_and_errors():
    assert "characteristics" in SCHEMES and "upwind" in SCHEMES
    assert isinstance(get_scheme("default"), Characteristics)
    assert isinstance(get_scheme(Upwind), Upwind)
    inst = Upwind()
    assert get_scheme(inst) is inst
    with pytest.raises(SchemeError) as e:
        get_scheme("lax-wendroff")
    assert "'characteristics'" in str(e.value) and "'upwind'" in str(e.value)


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_scheme_declares_itself(name):
    cls = SCHEMES[name]
    assert issubclass(cls, Scheme) and cls.name == name
    assert cls.order is None or (isinstance(cls.order, int) and cls.order >= 1)
    assert cls.reference and cls.__doc__


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_convergence_order_against_exact_solution(name):
    cls = SCHEMES[name]
    if getattr(cls, "reduced", False):
        pytest.skip("a reduced-model or lumped-tire scheme has no bristle PDE: its order is measured in its own "
                    "tests (tests/test_quasi_static.py, tests/test_relaxation.py)")
    model = _rigid_model()
    errs, steps = [], []
    exact = None
    for settings, step in _levels(cls):
        res = simulate(model, t_end=T_RIG, scheme=name, x0=X0_RIG, z0=[0.0, 0.0], frozen_vehicle=True,
                       inputs=Sine(AMP, 0.0, FREQ), output_dt=1e-3, **settings)
        assert res.success, res.message
        if exact is None:
            exact = _exact_force_front(model, res.t)
        errs.append(np.max(np.abs(res.Fy[:, 0] - exact)) / np.max(np.abs(exact)))
        steps.append(step)
    slope = np.polyfit(np.log(steps), np.log(errs), 1)[0]
    assert errs[-1] < errs[0]
    if cls.order is None:  # spectral: geometric decay
        assert errs[2] / errs[1] < errs[1] / errs[0] < 0.5
    else:
        assert cls.order - 0.35 <= slope <= cls.order + 1.0, (errs, slope)


@pytest.mark.parametrize("name", sorted(SCHEMES))
@pytest.mark.parametrize("pressure", ["uniform", "exponential"])
def test_flexible_steady_state_is_preserved(name, pressure):
    """Frozen vehicle, constant slip, z0 = ẑ: the forces must stay at F̂(α) (exact steady state)."""
    p = paper()
    if pressure == "exponential":
        pr = Exponential(decay=1.3)
        p = dataclasses.replace(p, front=dataclasses.replace(p.front, pressure=pr),
                                rear=dataclasses.replace(p.rear, pressure=pr))
    model = SingleTrack(p)
    x0 = (0.02, 0.1)
    res = simulate(model, t_end=0.01, scheme=name, x0=x0, z0="steady", frozen_vehicle=True, output_dt=1e-3,
                   rtol=1e-7)
    al = model.alpha(np.array(x0), np.zeros(2))
    Fhat = np.array([steady_force(ax, a) for ax, a in zip(model.axles, al, strict=True)])
    err = np.max(np.abs(res.Fy - Fhat) / np.abs(Fhat))
    tol = 1e-6 if (SCHEMES[name].order or 8) >= 4 else 3e-2
    assert err < tol, err
    zpart = np.sqrt(np.maximum(res.norm ** 2 - np.sum(np.square(x0)), 0.0))  # ‖z_δ‖, X* = 0
    assert np.all(zpart < (1e-7 if tol < 1e-3 else 2e-2)), zpart


def test_upwind_refuses_dt_above_cfl_before_stepping():
    model = SingleTrack(paper())
    lim = Upwind().cfl_dt(type("P", (), {"model": model})(), 50)
    with pytest.raises(SchemeError) as e:
        simulate(model, t_end=0.01, scheme="upwind", dt=1.01 * lim)
    msg = str(e.value)
    assert "CFL" in msg and f"{lim:.4g}" in msg and "simulation.dt" in msg
    res = simulate(model, t_end=2e-4, scheme="upwind", dt=0.99 * lim)
    assert res.success


def test_characteristics_refuses_inconsistent_settings():
    model = SingleTrack(paper())
    with pytest.raises(SchemeError, match="controller.delay"):
        simulate(model, t_end=0.05, gain=[[2.0, -0.4], [0, 0]], delay=1e-4, dt=2e-4)
    with pytest.raises(SchemeError, match="only one"):
        simulate(model, t_end=0.05, dt=1e-4, nxi=20)
    with pytest.raises(SchemeError, match="stability limit"):
        simulate(model, t_end=0.5, dt=0.1)


def _paper(scheme, t_end=0.06, **kw):
    return simulate(None, t_end=t_end, scheme=scheme, **kw)


def test_cross_scheme_agreement_on_paper_closed_loop():
    """Short horizon through the δ_U jump: every scheme within its stated accuracy of a fine MOC run."""
    ref = _paper("characteristics", dt=1e-3 / 40)
    scale = np.max(np.abs(ref.X), axis=0)
    moc = _paper("characteristics")  # default rtol
    e_moc = np.max(np.abs(moc.X - ref.X), axis=0) / scale
    assert np.all(e_moc < 1e-5), e_moc
    up = _paper("upwind")  # the paper's Δξ = 0.02, Δt = 1e-6
    e_up = np.max(np.abs(up.X - ref.X), axis=0) / scale
    assert np.all(e_up < 2e-2), e_up
    up4 = _paper("upwind", nxi=200, dt=1e-6)  # first order: 4x finer grid, ~4x smaller error
    e_up4 = np.max(np.abs(up4.X - ref.X), axis=0) / scale
    assert np.all(e_up4 < e_up / 2.5), (e_up, e_up4)
    dde = _paper("dde", rtol=1e-8)  # independent: exact delay reduction, no ξ grid
    e_dde = np.max(np.abs(dde.X - ref.X), axis=0) / scale
    assert np.all(e_dde < 1e-6), e_dde
    # the paper's controller switches on with the delayed initial state: same jump for all
    j = np.searchsorted(ref.t, 0.02)
    for r in (moc, up, up4, dde):
        assert r.U[j, 0] == pytest.approx(2.038 * 0.03 + 0.458 * 0.25, rel=1e-12)
        assert np.all(r.U[:j, 0] == 0.0)


@pytest.mark.slow
def test_default_scheme_within_1e4_on_paper_case_full_second():
    ref = _paper("characteristics", t_end=1.0, dt=1e-3 / 80)
    moc = _paper("characteristics", t_end=1.0)
    scale = np.max(np.abs(ref.X), axis=0)
    assert np.all(np.max(np.abs(moc.X - ref.X), axis=0) / scale < 1e-4)
    up = _paper("upwind", t_end=1.0)
    e = np.max(np.abs(up.X - ref.X), axis=0) / scale
    assert np.all((e > 1e-3) & (e < 3e-2)), e
