"""The steering loop resolved in one place (control.resolve) for simulate and ``singletrack spectrum``."""

import numpy as np
import pytest

from singletrack.config import load_config
from singletrack.control.laws import StateFeedback
from singletrack.control.resolve import Loop, resolve_loop
from singletrack.control.synthesis import design
from singletrack.errors import ConfigError
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.reduced import reduce
from singletrack.simulation import simulate
from singletrack.steady import equilibrium

F_PAPER = [[2.038, -0.458], [0.0, 0.0]]


@pytest.fixture(scope="module")
def model():
    return SingleTrack(paper())


def _table(**kw):
    """A validated [controller] table without a gain (the paper preset's, gain removed)."""
    t = {k: v for k, v in load_config(preset="paper")["controller"].items() if k not in ("gain", "poles")}
    t.update({"delay": 0.0, **kw})
    return t


def test_table_gain_and_delay_make_the_closed_loop(model):
    loop = resolve_loop(load_config(preset="paper")["controller"], model)
    assert isinstance(loop, Loop) and loop.closed and loop.source == "controller.gain"
    assert np.array_equal(loop.gain, np.asarray(F_PAPER)) and loop.delay == 0.02
    assert loop.feedback.delay_initial == "zero" and loop.saturation is None


def test_explicit_values_override_the_table(model):
    t = _table(gain=F_PAPER, delay=0.02)
    loop = resolve_loop(t, model, gain=[[1.0, 0.0], [0.0, 0.0]], delay=0.01, delay_initial="hold", saturation=0.1,
                        x_star=[0.01, 0.02])
    assert loop.source == "gain" and loop.gain[0, 0] == 1.0 and loop.delay == 0.01
    assert loop.feedback.delay_initial == "hold" and loop.saturation == 0.1
    assert np.array_equal(loop.feedback.x_star, [0.01, 0.02])


def test_poles_are_placed_on_the_reduced_model_at_the_operating_point(model):
    eq = equilibrium(model, U=np.zeros(2))
    expect = design(reduce(model, eq), [-10.0, -15.0]).F
    for loop, source in ((resolve_loop(_table(), model, poles=[-10.0, -15.0]), "poles"),
                         (resolve_loop(_table(poles=[-10.0, -15.0]), model, equilibrium=eq), "controller.poles")):
        assert loop.source == source and np.allclose(loop.gain, expect, rtol=0, atol=0)


def test_open_loop(model):
    t = _table(gain=F_PAPER, delay=0.02)
    loop = resolve_loop(t, model, open_loop=True)
    assert not loop.closed and loop.gain is None and loop.delay == 0.0 and loop.source == "open loop"
    # no gain anywhere: open loop, and the delay (acting only through a feedback) is 0
    loop = resolve_loop(_table(delay=0.05), model)
    assert loop.source == "open loop" and loop.delay == 0.0
    with pytest.raises(ConfigError, match="open loop"):
        resolve_loop(t, model, open_loop=True, gain=F_PAPER)


def test_a_given_feedback_is_used_as_it_is(model):
    fb = StateFeedback(gain=F_PAPER, delay=0.03, x_star=[0.0, 0.1], delay_initial="hold")
    loop = resolve_loop(_table(gain=[[9.0, 9.0], [0.0, 0.0]], delay=0.5), model, feedback=fb, gain=[[1.0, 1.0], [0, 0]])
    assert loop.feedback is fb and loop.source == "feedback" and loop.delay == 0.03
    with pytest.raises(ConfigError, match="StateFeedback"):
        resolve_loop(_table(), model, feedback="F")


@pytest.mark.parametrize("sat, expect", [("none", None), (None, None), (False, None), (0, None), (0.07, 0.07)])
def test_saturation(model, sat, expect):
    assert resolve_loop(_table(saturation=sat), model).saturation == expect


@pytest.mark.parametrize("kw, key", [
    (dict(gain=F_PAPER, poles=[-1.0, -2.0]), "controller.poles"),
    (dict(gain=[[1.0, 2.0]]), "controller.gain"),
    (dict(delay=-0.1), "controller.delay"),
    (dict(delay=float("nan")), "controller.delay"),
    (dict(saturation=-1.0), "controller.saturation"),
])
def test_errors_name_the_controller_key(model, kw, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        resolve_loop(_table(), model, **kw)


def test_simulate_and_spectrum_share_the_rule(model):
    """The same config gives the same loop to the driver and to the spectrum command."""
    from singletrack.cli.cmd_spectrum import _loop
    from singletrack.linearization import zero_equilibrium

    cfg = load_config(preset="paper", overrides=["controller.gain=[[1.5,-0.4],[0.0,0.0]]", "controller.delay=0.01"])
    r = simulate(cfg, t_end=0.02)
    F, d, source = _loop(cfg, model, zero_equilibrium(model), False, None, None, None)
    assert np.array_equal(np.asarray(r.config["controller"]["gain"]), F) and r.config["controller"]["delay"] == d
    assert source == "controller.gain"
    F2, d2, source2 = _loop(cfg, model, zero_equilibrium(model), False, (2.038, -0.458, 0.0, 0.0), None, 0.02)
    assert source2 == "--gain" and d2 == 0.02 and F2[0, 0] == 2.038


def test_the_loop_is_the_one_description(model):
    """resolve_loop's Loop holds every part (gain, delay, delay_initial, saturation, X*, U*); Loop.of
    builds the same loop from values."""
    loop = resolve_loop(_table(gain=F_PAPER, delay=0.02), model, saturation=0.05, x_star=[0.001, 0.0],
                        u_star=[0.01, 0.0], delay_initial="hold")
    assert loop.delay_initial == "hold" and np.array_equal(loop.x_star, [0.001, 0.0])
    assert np.array_equal(loop.u_star, [0.01, 0.0]) and loop.saturation == 0.05
    same = Loop.of(F_PAPER, 0.02, 0.05, "controller.gain", x_star=[0.001, 0.0], delay_initial="hold",
                   u_star=[0.01, 0.0])
    X = np.array([[0.02, -0.1], [0.0, 0.3]])
    assert np.array_equal(loop.law(X), same.law(X)) and loop.describe() == same.describe()
    assert np.array_equal(resolve_loop(_table(), model).u_star, [0.0, 0.0])
