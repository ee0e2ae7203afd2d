"""The compiled route of the observer chart (spectra.kernels: ObservedBlock, nb_chi_observed, nb_observed_core).

The compiled det 𝓜(s) against ObservedLoop.chi, the LU determinant against numpy, the tail bound
of the certificate against the function it bounds, and the chart cell against
`spectrum(..., observer=...)` (both routes) on stable and unstable cells, poles and Kalman, with
and without delay.
"""

import dataclasses

import numpy as np
import pytest

import singletrack as st
from singletrack.charts.observer import observer_cell
from singletrack.control.observer import design_observer
from singletrack.linearization import linearize, zero_equilibrium
from singletrack.spectra import kernels as K
from singletrack.spectra.observed import observed_loop
from singletrack.tire.pressure import Parabolic


def _design(vx, kind, y, params=None):
    """The chart cell's design (charts.observer module docstring) at speed ``vx``."""
    m = st.SingleTrack((params or st.paper()).with_vx(vx))
    red = st.reduce(m, zero_equilibrium(m))
    F = st.design(red, (-10.0, -15.0)).F
    if kind == "poles":
        ob = design_observer(m, red, ["r"], poles=[-y, -1.25 * y])
    else:
        q = 1e-4 * 10.0 ** y
        ob = design_observer(m, red, ["r", "ay"], process_noise=[q, q], measurement_noise=[1e-4, 1e-4])
    return m, F, ob


def _loop(vx, kind, y, delay):
    m, F, ob = _design(vx, kind, y)
    return observed_loop(linearize(m, gain=F, delay=delay), ob)


def test_lu_determinant_equals_numpy():
    rng = np.random.default_rng(3)
    for _ in range(20):
        A = rng.normal(size=(6, 6)) + 1j * rng.normal(size=(6, 6))
        A[0, 0] = 0.0  # the first pivot needs a row swap
        assert K._nb_det_lu(A.copy()) == pytest.approx(np.linalg.det(A), rel=1e-12)
    S = rng.normal(size=(6, 6)).astype(complex)
    S[:, 3] = S[:, 1]
    assert abs(K._nb_det_lu(S.copy())) < 1e-12 * np.prod(np.linalg.norm(S, axis=0))
    S[0, 1] = np.nan
    assert np.isnan(K._nb_det_lu(S.copy()))


@pytest.mark.parametrize("vx, kind, y, delay", [(50.0, "poles", 20.0, 0.0), (3.0, "kalman", 2.0, 0.02),
                                                (20.0, "kalman", 4.0, 0.0), (1.0, "poles", 200.0, 0.05)])
def test_compiled_det_equals_observed_loop_chi(vx, kind, y, delay):
    loop = _loop(vx, kind, y, delay)
    P = loop.block()
    s = np.array([0.3 + 2j, -5.0 + 40j, 10.0 - 300j, -50.0 + 1e3j, 2.0 + 0j, -40.0 + 5e4j])
    got = np.array([K.nb_chi_observed(x, P) for x in s])
    np.testing.assert_allclose(got, loop.chi(s), rtol=1e-11)


@pytest.mark.parametrize("vx, kind, y, delay", [(50.0, "poles", 20.0, 0.0), (1.0, "kalman", 3.0, 0.02),
                                                (60.0, "poles", 200.0, 0.0), (20.0, "kalman", -2.0, 0.05)])
def test_tail_bound_bounds_the_certificate_function(vx, kind, y, delay):
    """Where the bound is finite it is ≥ |g/s² − 1| (g = det 𝓜/(s + ω₀)²), and it decreases with ω.

    (Far left, with a delay, |e^{−sδ_U}| is too large for any finite bound: the floor line
    −2c_min is swept only when no root was found right of it.)
    """
    P = _loop(vx, kind, y, delay).block()
    for sigma in (-2.0 * P.co[:, 0].min(), -9.0, 0.0, 40.0):
        w = np.geomspace(1.0, 1e7, 300)
        bound = np.array([K._nb_tail_bound_observed(sigma, x, P) for x in w])
        s = sigma + 1j * w
        true = np.abs(np.array([K._nb_cert_observed(x, sigma, P) for x in s]) / s**2 - 1.0)
        fin = np.isfinite(bound)
        if sigma >= -9.0:  # near the chart's lines the bound does get finite, and below 1/2, on the grid
            assert fin.sum() > 50 and np.min(bound[fin]) < 0.5
        assert np.all(true[fin] <= bound[fin]), (sigma, w[fin][true[fin] > bound[fin]])
        assert np.all(np.diff(bound[fin]) <= 1e-12 * bound[fin][:-1])


CELLS = [  # (v_x, kind, y, delay): stable and unstable, poles and Kalman, with and without delay
    (50.0, "poles", 20.0, 0.0), (3.0, "poles", 20.0, 0.0), (20.0, "poles", 20.0, 0.03), (3.0, "poles", 40.0, 0.02),
    (50.0, "kalman", 2.0, 0.02), (3.0, "kalman", 2.0, 0.0), (10.0, "kalman", 0.0, 0.0), (1.0, "kalman", 1.0, 0.02),
    (60.0, "poles", 5.0, 0.0),  # close real predictions that split into a complex pair
    (60.0, "poles", 200.0, 0.0),  # roots no sweep seed reaches: Chebyshev seeds
]


@pytest.mark.parametrize("vx, kind, y, delay", CELLS)
def test_compiled_cell_equals_spectrum(vx, kind, y, delay):
    c = observer_cell(st.paper().with_vx(vx), y, kind=kind, delay=delay)
    assert c["status"] == 0 and c["message"].startswith("certified (compiled route"), c
    m, F, ob = _design(vx, kind, y)
    sp = st.spectrum(m, gain=F, delay=delay, observer=ob, count=2)
    assert sp.certified and c["verdict"] == sp.verdict
    assert c["max_real"] == pytest.approx(sp.max_real, rel=1e-8, abs=1e-9)
    assert c["max_imag"] == pytest.approx(sp.max_imag, rel=1e-8, abs=1e-6)
    assert c["separation_max_real"] == pytest.approx(float(np.max(sp.reduced_eigenvalues.real)), rel=1e-12)


def test_both_verdicts_occur_among_the_cells():
    verdicts = {observer_cell(st.paper().with_vx(vx), y, kind=kind, delay=d)["verdict"] for vx, kind, y, d in CELLS}
    assert verdicts == {"stable", "unstable"}


def test_compiled_route_finds_delay_modes_that_route_1_misses_at_its_default_resolution():
    """Kalman (q/n = 10⁴) at 60 m/s with δ_U = 0.02 s: a lightly damped pair near 2836 rad/s.

    `spectrum` at its default resolution counts roots right of its best one (unresolved); the
    compiled route certifies −0.4722 ± 2836.5i, which route 1 confirms at a finer resolution.
    """
    loop = _loop(60.0, "kalman", 4.0, 0.02)
    c = loop.rightmost_compiled()
    assert c["status"] == 0 and c["verdict"] == "stable"
    lam = complex(c["max_real"], c["max_imag"])
    assert lam.real == pytest.approx(-0.47223, abs=1e-4) and lam.imag == pytest.approx(2836.499, abs=1e-2)
    ev = loop.discrete_eigenvalues(64, 96)
    assert np.min(np.abs(ev - lam)) < 1e-9 * abs(lam)
    assert ev[0].real == pytest.approx(lam.real, rel=1e-9)  # and it is route 1's rightmost there
    m, F, ob = _design(60.0, "kalman", 4.0)
    sp = st.spectrum(m, gain=F, delay=0.02, observer=ob, count=2, throw=False)
    assert sp.verdict == "unresolved" and "right of" in sp.message


def test_non_uniform_pressure_goes_through_spectrum():
    p = st.paper()
    p = dataclasses.replace(p, front=dataclasses.replace(p.front, pressure=Parabolic()),
                            rear=dataclasses.replace(p.rear, pressure=Parabolic()))
    m, F, ob = _design(50.0, "poles", 20.0, params=p)
    assert observed_loop(linearize(m, gain=F), ob).block() is None
    c = observer_cell(p.with_vx(50.0), 20.0)
    assert c["message"].startswith("compiled route: non-uniform pressure;") and c["status"] == 0
    sp = st.spectrum(m, gain=F, observer=ob, count=2)
    assert c["max_real"] == sp.max_real
