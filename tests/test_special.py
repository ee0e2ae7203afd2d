"""The φ-functions: the numpy functions against their definitions and against their compiled twins."""

from __future__ import annotations

import numpy as np
import pytest

from singletrack.schemes._physics import nb_phi1
from singletrack.special import dphi1, phi1, phik
from singletrack.spectra.kernels import nb_phi12


def test_phi1_real_and_complex_keep_dtype():
    assert phi1(np.array([0.5])).dtype == float
    assert phi1(np.array([0.5 + 0j])).dtype == complex
    assert phi1(np.array([0.0]))[0] == 1.0
    assert dphi1(np.array([0.0]))[0] == -0.5


@pytest.mark.parametrize("x", [0.0, 1e-12, 3e-6, 1e-5, 0.3, 1.7, 2.0, 2.3, 9.0, 60.0, 700.0, -0.4, -3.0])
def test_numba_phi1_twin(x):
    assert nb_phi1(x) == pytest.approx(float(phi1(np.array([x]))[0]), rel=1e-15, abs=0)


@pytest.mark.parametrize("x", [1e-9, 1e-3 + 2e-3j, 0.7 - 0.4j, 0.99j, 1.01, 1.9j, 5 + 7j, -3 + 30j, 40.0 + 0j])
def test_numba_phi12_twin(x):
    p1, p2 = nb_phi12(complex(x))
    assert p1 == pytest.approx(phik(np.array([x], dtype=complex), 1)[0], rel=1e-14)
    assert p2 == pytest.approx(phik(np.array([x], dtype=complex), 2)[0], rel=1e-13)


def test_dphi1_is_the_derivative():
    x = np.linspace(-1.0, 8.0, 37)
    h = 1e-6
    fd = (phi1(x + h) - phi1(x - h)) / (2 * h)
    assert np.allclose(dphi1(x), fd, rtol=1e-8, atol=1e-10)
