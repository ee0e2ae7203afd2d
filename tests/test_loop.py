"""The loop in one place: the Python law against its compiled twin, and the Loop object's law and field."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from singletrack.control.laws import Constant, StateFeedback, control_input, control_spec, feedback_law
from singletrack.control.resolve import Loop
from singletrack.errors import ConfigError
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.reduced import reduced_rhs
from singletrack.regional.portrait import reduced_field

F_PAPER = np.array([[2.038, -0.458], [0.0, 0.0]])
_HIST = (np.zeros(4), np.zeros((4, 2)), np.zeros((4, 2)), np.zeros((4, 2)), np.zeros(4, dtype=np.int64))


def _compiled(u_star, gain, X, x_star, saturation):
    """U from the compiled kernel (no delay: it reads the current state), for a constant U*."""
    inp, tt, tu = Constant(*u_star).kernel_spec()
    fb = None if gain is None else StateFeedback(gain=gain, x_star=x_star)
    ctrl = control_spec(fb, saturation, np.zeros(2), x_star)
    out = np.zeros(2)
    control_input(inp, tt, tu, ctrl, *_HIST, 0.5, 0, 0.0, np.asarray(X, dtype=float), out)
    return out


def test_python_law_equals_compiled_twin_seeded(rng):
    """Bit for bit, on random gains, states, targets and limits (about a fifth of these differ in
    the last bit from the gemv form U* + F @ (X − X*), which uses fused multiply-adds)."""
    for k in range(2000):
        F = rng.normal(size=(2, 2)) * rng.choice([0.1, 1.0, 30.0])
        us = rng.normal(scale=0.05, size=2)
        X = rng.normal(scale=[0.1, 0.5])
        xs = rng.normal(scale=[0.01, 0.05])
        sat = (None, 0.02, 0.05, 0.3)[k % 4]
        gain = None if k % 7 == 0 else F
        assert np.array_equal(feedback_law(us, gain, X, xs, sat), _compiled(us, gain, X, xs, sat)), (F, us, X, xs)


_num = st.floats(-1.0, 1.0, allow_nan=False, allow_subnormal=False)


@settings(max_examples=200, deadline=None)
@given(F=st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=4, max_size=4),
       us=st.lists(_num, min_size=2, max_size=2), X=st.lists(st.floats(-10, 10, allow_nan=False), min_size=2,
                                                           max_size=2),
       xs=st.lists(_num, min_size=2, max_size=2), sat=st.one_of(st.none(), st.floats(1e-3, np.pi / 2)))
def test_python_law_equals_compiled_twin_hypothesis(F, us, X, xs, sat):
    F = np.reshape(F, (2, 2))
    assert np.array_equal(feedback_law(us, F, X, xs, sat), _compiled(us, F, X, xs, sat))


def test_law_broadcasts_and_a_batch_is_a_loop_of_singles(rng):
    X = rng.normal(scale=[0.1, 0.5], size=(3, 5, 2))
    us = rng.normal(scale=0.05, size=(5, 2))
    U = feedback_law(us, F_PAPER, X, (0.01, 0.0), 0.04)
    assert U.shape == (3, 5, 2)
    singles = np.array([[feedback_law(us[j], F_PAPER, X[i, j], (0.01, 0.0), 0.04) for j in range(5)]
                        for i in range(3)])
    assert np.array_equal(U, singles)
    assert np.max(np.abs(U)) == 0.04                       # the limit binds somewhere in this sample
    # open loop: U* broadcast to the states, clipped
    assert np.array_equal(feedback_law((0.1, -0.2), None, X, saturation=0.05), np.broadcast_to([0.05, -0.05], X.shape))
    # saturation None and 0 are "no limit", as the kernel's CT_SAT = 0
    big = np.array([3.0, -3.0])
    assert np.array_equal(feedback_law(big, None, np.zeros(2), saturation=0.0), big)


@pytest.mark.parametrize("kw, name", [(dict(u_star=(0.0,)), "u_star"), (dict(X=np.zeros((4, 3))), "X"),
                                      (dict(x_star=0.0), "x_star"), (dict(gain=np.eye(3)), "gain"),
                                      (dict(saturation=-0.1), "saturation"), (dict(saturation=np.nan), "saturation")])
def test_law_errors_name_the_argument(kw, name):
    args = dict(u_star=(0.0, 0.0), gain=F_PAPER, X=np.zeros(2), x_star=(0.0, 0.0), saturation=None) | kw
    with pytest.raises(ValueError, match=f"^{name}: "):
        feedback_law(**args)


def test_loop_of_values_and_its_parts():
    lp = Loop.of(F_PAPER, 0.02, 0.05, "controller.gain", x_star=(0.01, 0.02), delay_initial="hold",
                 u_star=(0.01, 0.0))
    assert lp.closed and lp.delay == 0.02 and lp.delay_initial == "hold" and lp.saturation == 0.05
    assert np.array_equal(lp.gain, F_PAPER) and np.array_equal(lp.x_star, [0.01, 0.02])
    assert np.array_equal(lp.u_star, [0.01, 0.0]) and lp.source == "controller.gain"
    assert lp.describe() == {"loop": "closed", "gain": F_PAPER.tolist(), "delay": 0.02, "saturation": 0.05,
                             "gain_source": "controller.gain"}
    op = Loop.of(None, 0.3)                                  # open loop: no delay acts
    assert not op.closed and op.gain is None and op.delay == 0.0 and op.source == "open loop"
    assert op.delay_initial == "zero" and np.array_equal(op.x_star, [0.0, 0.0])
    assert op.describe()["loop"] == "open"
    # positional construction as before (feedback, saturation, source)
    assert Loop(None, None, "open loop").u_star.tolist() == [0.0, 0.0]


@pytest.mark.parametrize("kw, key", [(dict(feedback="F"), "controller"), (dict(u_star=(0.0, np.inf)), "u_star"),
                                     (dict(saturation=-1.0), "controller.saturation")])
def test_loop_errors_name_the_key(kw, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        Loop(**kw)


def test_loop_law_and_reduced_field_are_the_engines(rng):
    m = SingleTrack(paper())
    X = rng.normal(scale=[0.05, 0.3], size=(40, 2))
    lp = Loop.of(F_PAPER, 0.0, 0.03, x_star=(0.001, 0.01), u_star=(0.01, 0.0))
    assert np.array_equal(lp.law(X), feedback_law((0.01, 0.0), F_PAPER, X, (0.001, 0.01), 0.03))
    assert np.array_equal(lp.law(X, u_star=(0.0, 0.0)), feedback_law((0.0, 0.0), F_PAPER, X, (0.001, 0.01), 0.03))
    f = lp.reduced_field(m, X)
    assert np.array_equal(f, reduced_rhs(m, X, lp.law(X), force="table"))
    # the phase portrait's field is the same loop's field
    assert np.array_equal(f, reduced_field(m, X, (0.01, 0.0), F_PAPER, (0.001, 0.01), 0.03))
    assert np.array_equal(lp.reduced_field(m, X, force="exact"), reduced_rhs(m, X, lp.law(X)))


def test_initial_input_is_what_the_kernel_applies_at_t0(rng):
    """U(0+): the law at X0 without delay or with a held state, the bare (clipped) open loop before
    a zero-initialized delay; bit for bit the compiled driver's value at t = 0 (right limit)."""
    x0, us = np.array([0.03, -0.25]), np.array([0.01, 0.0])
    for delay, dinit, sat in ((0.0, "zero", None), (0.02, "hold", 0.04), (0.02, "zero", 0.005)):
        lp = Loop.of(F_PAPER, delay, sat, x_star=(0.001, 0.0), delay_initial=dinit)
        inp, tt, tu = Constant(*us).kernel_spec()
        ctrl = control_spec(lp.feedback, sat, x0, lp.x_star)
        out = np.zeros(2)
        control_input(inp, tt, tu, ctrl, *_HIST, 0.0, 0, 0.0, x0, out)
        assert np.array_equal(lp.initial_input(us, x0), out)
    assert np.array_equal(Loop.of(None, saturation=0.005).initial_input(us, x0), [0.005, 0.0])
