"""Tire variants shared by the model and linearization tests: every carcass, pressure and law."""

import dataclasses

from singletrack.params import paper
from singletrack.tire.friction import Constant, Stribeck
from singletrack.tire.pressure import Exponential, Parabolic

CASES = {
    "flexible-uniform": dict(carcass="flexible"),
    "flexible-exponential": dict(carcass="flexible", pressure=Exponential(decay=1.3)),
    "flexible-parabolic-eps": dict(carcass="flexible", pressure=Parabolic(), eps=1e-3),
    "rigid-dahl": dict(carcass="rigid", phi=1.0),
    "rigid-lugre": dict(carcass="rigid", sigma1=0.004, sigma2=0.002, pressure=Parabolic()),
    "rigid-frbd-stribeck": dict(carcass="rigid", sigma1=0.001, mu=Constant(1.05),
                                g=Stribeck(mu_c=0.7, mu_s=1.0, v_s=2.0, delta=2.0),
                                pressure=Exponential(decay=0.7)),
}


def case_params(case, vx=30.0):
    """Preset `paper` at speed ``vx`` with both tires set to the variant ``case``."""
    p = paper().with_vx(vx)
    kw = CASES[case]
    return dataclasses.replace(p, front=dataclasses.replace(p.front, **kw), rear=dataclasses.replace(p.rear, **kw))
