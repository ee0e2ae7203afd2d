"""The compiled physics mirror (schemes._physics) against the model's Python equations."""

import dataclasses

import numpy as np
import pytest

from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.schemes._physics import (
    axle_terms,
    pack_physics,
    pressure_eval,
    release_callables,
    slip_angles,
    steady_z,
    vehicle_rhs,
)
from singletrack.steady import steady_profile
from singletrack.tire.friction import CallableLaw, Constant, Stribeck
from singletrack.tire.pressure import Custom, Exponential, Parabolic

CASES = {
    "flexible-uniform": dict(carcass="flexible"),
    "flexible-exponential": dict(carcass="flexible", pressure=Exponential(decay=1.3)),
    "flexible-parabolic-eps": dict(carcass="flexible", pressure=Parabolic(), eps=1e-3),
    "rigid-lugre": dict(carcass="rigid", sigma1=0.004, sigma2=0.002, pressure=Parabolic()),
    "rigid-frbd-stribeck": dict(carcass="rigid", sigma1=0.001, mu=Constant(1.05),
                                g=Stribeck(mu_c=0.7, mu_s=1.0, v_s=2.0, delta=2.0), pressure=Exponential(decay=0.7)),
    "rigid-callables": dict(carcass="rigid", mu=CallableLaw(func=lambda a, v: 1.0 + 0.1 * np.cos(a)),
                            pressure=Custom(func=lambda x: 6 * x * (1 - x), dfunc=lambda x: 6 - 12 * x)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_axle_terms_match_model(case, rng):
    p = paper()
    kw = CASES[case]
    model = SingleTrack(dataclasses.replace(p, front=dataclasses.replace(p.front, **kw),
                                            rear=dataclasses.replace(p.rear, **kw)))
    ph, ids = pack_physics(model)
    try:
        out = np.zeros((2, 4))
        for _ in range(20):
            X = rng.normal(scale=[0.05, 0.3])
            U = rng.normal(scale=0.03, size=2)
            al = np.zeros(2)
            slip_angles(ph, X, U, al)
            assert np.allclose(al, model.alpha(X, U), rtol=1e-15, atol=1e-17)
            Pz, z1, Pd = rng.normal(scale=0.02, size=(3, 2))
            Xd_m, gam, a, Fy = model.rhs_from_functionals(X, U, Pz, z1, Pd)
            for i in range(2):
                axle_terms(ph, i, al[i], Pz[i], z1[i], Pd[i], out)
                assert out[i, 0] == pytest.approx(a[i], rel=1e-13)
                assert out[i, 1] == pytest.approx(gam[i], rel=1e-12, abs=1e-15)
                assert out[i, 2] == pytest.approx(Fy[i], rel=1e-12, abs=1e-9)
                xi = np.linspace(0, 1, 7)
                ref = steady_profile(model.axles[i], al[i], xi)
                assert np.allclose([steady_z(out[i, 3], out[i, 0], x) for x in xi], ref, rtol=1e-10, atol=1e-16)
                pv = np.zeros(xi.size)
                pressure_eval(ph, i, xi, pv, 0)
                assert np.allclose(pv, model.axles[i].pressure.p(xi), rtol=1e-13)
                pressure_eval(ph, i, xi, pv, 1)
                assert np.allclose(pv, model.axles[i].pressure.dp(xi), rtol=1e-12, atol=1e-13)
            Xd = np.zeros(2)
            vehicle_rhs(ph, X, Fy[0], Fy[1], Xd)
            assert np.allclose(Xd, Xd_m, rtol=1e-13, atol=1e-15)
    finally:
        release_callables(ids)
