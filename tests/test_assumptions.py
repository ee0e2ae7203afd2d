"""Assumption checks ass:ODEf–ass:stabilizability: pass for the paper, fail on built cases."""

import dataclasses
import math

import pytest

from singletrack.assumptions import check_assumptions
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.tire.pressure import Exponential

from .test_reduced import uncontrollable_params


def test_paper_preset_satisfies_all(paper_model):
    checks = check_assumptions(paper_model)
    assert all(c.holds for c in checks.values()), {k: c.reason for k, c in checks.items()}
    w = checks["ODEf"].witness
    # ψ = 0.08 is small enough for the exponential weight's optimum at ν = 1
    assert w["omega"] == pytest.approx(1 / (2 * math.e * 1.1), rel=1e-6)
    assert checks["ODEf2"].witness["L_Sigma"] == pytest.approx(269 * 0.09 / 0.9, rel=1e-9)
    assert checks["differ"].witness["M_z"] == pytest.approx(2.0, rel=1e-9)
    assert checks["stabilizability"].witness["controllability_rank"] == 2


def test_rigid_carcass_omega_is_one_over_2e():
    p = paper()
    p = dataclasses.replace(p, front=dataclasses.replace(p.front, carcass="rigid"),
                            rear=dataclasses.replace(p.rear, carcass="rigid"))
    c = check_assumptions(SingleTrack(p))["ODEf"]
    assert c.holds
    assert c.witness["omega"] == pytest.approx(1 / (2 * math.e * 1.1), rel=1e-7)


def test_strong_carcass_coupling_breaks_dissipativity():
    p = paper()
    p = dataclasses.replace(p, front=dataclasses.replace(p.front, phi=0.1), rear=dataclasses.replace(p.rear, phi=0.1))
    c = check_assumptions(SingleTrack(p))["ODEf"]
    assert not c.holds
    assert "ψ" in c.reason and c.witness["omega"] < 0


def test_threshold_of_exponential_family():
    """For uniform p the family e^{−νξ} works iff ψ² min_ν (e^ν − 1)/ν² < 1, i.e. ψ < 0.8048."""
    for phi, ok in ((0.2, True), (0.19, False)):
        p = paper()
        p = dataclasses.replace(p, front=dataclasses.replace(p.front, phi=phi),
                                rear=dataclasses.replace(p.rear, phi=phi))
        assert check_assumptions(SingleTrack(p))["ODEf"].holds is ok


def test_nonuniform_pressure_checked():
    p = paper()
    p = dataclasses.replace(p, front=dataclasses.replace(p.front, pressure=Exponential(decay=1.0)),
                            rear=dataclasses.replace(p.rear, pressure=Exponential(decay=1.0)))
    checks = check_assumptions(SingleTrack(p))
    assert checks["ODEf"].holds and checks["ODEf2"].holds
    assert checks["ODEf"].witness["resolution_checked"]


def test_uncontrollable_case_reported():
    c = check_assumptions(SingleTrack(uncontrollable_params()))["stabilizability"]
    assert c.witness["controllability_rank"] < 2
    assert not c.witness["controllable"]
    assert c.holds  # the uncontrollable mode is stable at this low speed
    assert "not controllable" in c.reason


def test_differ_says_the_value_of_M_z(paper_model):
    """ass:differ said "… = M_z" (the symbol, not its value)."""
    c = check_assumptions(paper_model)["differ"]
    assert f"M_z = {c.witness['M_z']:.4g}" in c.reason
