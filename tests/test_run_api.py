"""The run API (prepare_run → Run → result) and the reduced batch with stop rules.

Oracles: one uninterrupted ``simulate`` call (a run stepped in pieces must equal it bit for bit,
and a run stopped by a rule must be its prefix up to the first sample where the rule holds), and
runs of the registered ``quasi-static`` scheme one initial state at a time (the compiled batch
must give their verdicts).
"""

import dataclasses
import math

import numpy as np
import pytest

import singletrack as st
from singletrack import callbacks, layout
from singletrack.control.laws import Step
from singletrack.control.observer import design_observer
from singletrack.errors import ConfigError
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.schemes import SCHEMES
from singletrack.schemes.base import (
    TRAJECTORY_VERDICTS,
    VERDICT_DIVERGED,
    VERDICT_FAILED,
    VERDICT_UNDECIDED,
    Grid,
    Scheme,
    Stepper,
)
from singletrack.simulation import (
    Attractors,
    Converged,
    Diverged,
    NonFinite,
    RunError,
    prepare_run,
    reduced_batch,
    simulate,
    verdict_name,
)
from singletrack.tire.friction import CallableLaw

FIELDS = ("t", "X", "U", "Fy", "alpha", "norm", "z1", "t_z", "z", "z_delta", "X_hat")
GAIN = np.array([[2.038, -0.458], [0.0, 0.0]])
#: a small ellipsoid around straight running: (β/0.01)² + (r/0.05)² ≤ 1
ORIGIN = Attractors.of([{"x_star": [0.0, 0.0], "P": [[1e4, 0.0], [0.0, 400.0]], "c": 1.0}])


@pytest.fixture(scope="module")
def model():
    return SingleTrack(paper())


def _case(scheme):
    """A closed loop with an input delay and a steering step (events inside the run)."""
    grid = {"upwind": dict(dt=2e-5, output_dt=2e-3), "dde": dict(dt=1e-3, output_dt=1e-3)}.get(
        scheme, dict(output_dt=2e-3))
    return dict(t_end=0.3, scheme=scheme, x0=(0.03, -0.25), z0=[0.027, 0.033], gain=GAIN, delay=0.02,
                inputs=Step(0.002, 0.0, 0.1), **grid)


def _same(a, b):
    assert a.status == b.status and a.message == b.message
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        assert x.shape == y.shape and np.array_equal(x, y), f


def _prefix(stopped, full):
    """``stopped`` is ``full`` up to its last sample, bit for bit."""
    n = stopped.t.size
    for f in ("t", "X", "U", "Fy", "alpha", "norm", "z1"):
        np.testing.assert_array_equal(getattr(stopped, f), getattr(full, f)[:n], err_msg=f)


# ------------------------------------------------------------------------------------------
# stepping in pieces is one simulate call
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_stepping_in_pieces_equals_one_simulate_call(model, scheme):
    kw = _case(scheme)
    ref = simulate(model, **kw)
    assert ref.success, ref.message
    with prepare_run(model, **kw) as run:
        assert run.last is None and run.step == 0 and not run.done
        run.advance(steps=3)
        run.advance(steps=1)
        run.advance(to=run.t)                   # no step
        rec = run.advance(to=round(0.1 / run.dt) * run.dt)   # the step of the input
        assert run.t == pytest.approx(0.1) and rec.t < run.t
        assert run.until(lambda r: False, every=0.013) is None   # tested, never fires: to t_end
        assert run.done and run.step == run.nsteps and run.t == run.t_end and run.event is None
        assert run.outcome() == (VERDICT_UNDECIDED, run.t_end, "")
    res = run.result()
    assert res is run.result()
    if scheme == "dde":
        # the Python reference restarts DOP853 at every window end (as at simulate's own chunk
        # ends): pieces agree to its tolerance (rtol 1e-7), not bit for bit
        assert res.status == ref.status and res.t.shape == ref.t.shape
        np.testing.assert_allclose(res.X, ref.X, rtol=0, atol=1e-6 * np.max(np.abs(ref.X)))
        assert not np.array_equal(res.X, ref.X)
        return
    _same(res, ref)


def test_the_last_record_is_the_newest_sample(model):
    with prepare_run(model, t_end=0.5, output_dt=0.01, gain=GAIN, delay=0.02) as run:
        rec = run.advance(to=0.2)
        # the sample at 0.2 is written by the step that starts there: the newest is 0.19
        assert rec.t == pytest.approx(0.19) and run.t == pytest.approx(0.2)
        run.advance()
        res = run.result()
    last = run.last
    k = res.t.size - 1
    assert last.t == res.t[k] == 0.5
    for f in ("X", "U", "Fy", "alpha", "z1"):
        np.testing.assert_array_equal(getattr(last, f), getattr(res, f)[k])
    assert last.norm == res.norm[k] and np.array_equal(last.x_star, res.x_star)
    assert last.z_delta2 == pytest.approx(res.norm[k] ** 2 - np.sum((res.X[k] - res.x_star) ** 2), abs=0)


def test_observer_run_in_pieces_equals_simulate(model):
    red = st.reduce(model)
    F = st.design(red, (-10, -15)).F
    ob = design_observer(model, red, ["r", "ay"], process_noise=[1e-4, 1e-2], measurement_noise=[1e-6, 1e-3],
                         sim={"noise": [1e-4, 1e-3], "seed": 3})
    kw = dict(t_end=0.2, output_dt=1e-3, gain=F, x0=(0.003, -0.025), z0="steady", observer=ob)
    ref = simulate(model, **kw)
    with prepare_run(model, **kw) as run:
        for n in (1, 7, 3, 13, 250):            # pieces across the sensor periods
            run.advance(steps=n)
        run.advance()
    _same(run.result(), ref)


# ------------------------------------------------------------------------------------------
# stop rules
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("scheme", ["characteristics", "quasi-static"])
def test_a_stop_rule_stops_at_the_first_sample_where_it_holds(model, scheme):
    kw = dict(t_end=2.0, scheme=scheme, x0=(0.03, -0.25), gain=GAIN, delay=0.02, output_dt=0.01)
    full = simulate(model, **kw)
    level = 0.2 * abs(full.X[0, 1])
    first = int(np.flatnonzero(np.abs(full.X[:, 1]) < level)[0])

    def settled(rec):
        return abs(rec.X[1]) < level

    with prepare_run(model, **kw) as run:
        ev = run.until([Diverged((1.0, 5.0)), settled])     # every sample is tested (every = output_dt)
        with pytest.raises(RunError, match="done"):
            run.advance()
    res = run.result()
    assert ev.name == "settled" and ev.index == 1 and ev.rule is settled
    assert ev.t == full.t[first] and res.t[-1] == full.t[first]
    _prefix(res, full)
    assert res.status == layout.STATUS_STOPPED and res.success and run.status == layout.STATUS_STOPPED
    assert "'settled'" in res.message and f"{full.t[first]:.6g} s" in res.message
    assert res.stats["stop"] == {"rule": "settled", "index": 1, "t": full.t[first]}
    assert run.outcome() == (VERDICT_UNDECIDED, full.t[first], "")    # a plain callable has no verdict


def test_a_coarser_check_interval_fires_at_its_first_check_where_the_rule_holds(model):
    kw = dict(t_end=1.0, scheme="quasi-static", x0=(0.03, -0.25), gain=GAIN, output_dt=0.01)
    full = simulate(model, **kw)
    with prepare_run(model, **kw) as run:
        ev = run.until(lambda r: r.t >= 0.33, every=0.1)
    # checks after 0.1, 0.2, … s; each reads the newest sample, 0.01 s before the check
    assert ev.t == pytest.approx(0.39) and run.t == pytest.approx(0.4)
    _prefix(run.result(), full)


def test_diverged_rule_and_the_run_bounds_give_the_verdicts(model):
    # open loop at 50 m/s from this state the vehicle spins (docs/discrepancies.md)
    kw = dict(t_end=3.0, scheme="quasi-static", x0=(0.2, -0.4), gain=np.zeros((2, 2)), output_dt=0.01)
    with prepare_run(model, **kw) as run:
        ev = run.until([Diverged((0.35, 10.0)), NonFinite(), Converged(ORIGIN)])
        assert isinstance(ev.rule, Diverged) and abs(run.last.X[0]) > 0.35
        assert run.outcome() == (VERDICT_DIVERGED, ev.t, "")
    # the same bound as the run's own bound: it fails there, diverged at the end of its interval
    with prepare_run(model, bounds=(0.35, 10.0, 1.0), **kw) as run:
        assert run.until([Converged(ORIGIN)], every=0.1) is None
        assert run.status == layout.STATUS_BOUND and not run.success
        assert run.outcome() == (VERDICT_DIVERGED, run.t, "")
    res = run.result()
    assert not res.success and res.t[-1] <= ev.t
    assert math.isclose(run.t / 0.1, round(run.t / 0.1)) and res.t[-1] <= run.t < res.t[-1] + 0.1 + 1e-9


def test_converged_rule_dwell_and_consecutive_checks():
    rec = lambda t, X: st.RunRecord(t, np.asarray(X, float), np.zeros(2), np.zeros(2), np.zeros(2),  # noqa: E731
                                    0.0, np.zeros(2), np.zeros(2))
    inside, outside = (0.001, 0.0), (0.05, 0.0)
    assert Converged(ORIGIN)(rec(0.0, inside))                               # one check is enough
    two = Converged(ORIGIN, min_checks=2)
    assert not two(rec(0.0, inside)) and two(rec(0.1, inside)) and two.verdict == 0
    dw = Converged(ORIGIN, dwell=0.25)
    hits = [dw(rec(0.1 * k, X)) for k, X in enumerate([inside, inside, outside, inside, inside, inside, inside])]
    assert hits == [False, False, False, False, False, False, True]          # 0.3 … 0.6 s in the set
    assert not Converged(ORIGIN, scale=1e-3)(rec(0.0, inside))               # shrunk set
    z = Converged(ORIGIN, zeta=1e-3)
    far = st.RunRecord(0.0, np.asarray(inside), np.zeros(2), np.zeros(2), np.zeros(2), 1.0, np.zeros(2), np.zeros(2))
    assert not z(far) and Converged(ORIGIN, zeta=2.0)(far)                   # ‖z_δ‖ ≈ 1


def test_stop_by_hand_and_the_result_of_an_unfinished_run(model):
    with prepare_run(model, t_end=1.0, scheme="quasi-static", output_dt=0.01) as run:
        run.advance(to=0.5)
        with pytest.raises(RunError, match="not finished"):
            run.result()
        with pytest.raises(RunError, match="not finished"):
            run.outcome()
        ev = run.stop("enough")
        assert ev.rule is None and ev.index == -1 and ev.t == pytest.approx(0.49)
    res = run.result()
    assert res.status == layout.STATUS_STOPPED and "'enough'" in res.message and res.t[-1] == ev.t


def test_the_context_manager_releases_the_registered_callables(model):
    law = CallableLaw(func=lambda a, v: 1.0 + 0.0 * np.asarray(a))
    p = paper()
    tires = {k: dataclasses.replace(getattr(p, k), mu=law) for k in ("front", "rear")}
    m = SingleTrack(dataclasses.replace(p, **tires))
    before = set(callbacks.CALLABLES)
    with prepare_run(m, t_end=0.01, scheme="quasi-static") as run:
        assert set(callbacks.CALLABLES) - before                             # registered for the kernels
        run.advance()
    assert set(callbacks.CALLABLES) == before and run.closed
    assert run.result().success
    with pytest.raises(RunError, match="closed"):
        run.stop()


class _Overflowing(Scheme):
    """A scheme whose stepper records t = 0 and t = 0.5, then overflows (a Python scheme's exp of a
    runaway slip, as the dde scheme can)."""

    name = "overflowing"

    def __init__(self):
        self.closed = []

    def grid(self, problem, dt, nxi, rtol):
        return Grid(dt=0.5, cells=(0, 0), dxi=(0.0, 0.0))

    def stepper(self, problem, grid, buffers):
        rec, closed = buffers.records, self.closed

        class _S(Stepper):
            def advance(self, n0, n1, ev_t, ev_f):
                for n in range(n0, n1):
                    if n == 2:
                        raise OverflowError("math range error")
                    rec.t[n] = 0.5 * n
                    rec.info[layout.OUT_COUNT] = n + 1

            def close(self):
                closed.append(True)

        return _S()


def test_an_overflow_inside_a_scheme_is_a_status_not_a_traceback(model):
    """The driver loop (state and output feedback alike) turns a Python scheme's OverflowError into
    the non-finite status, keeping the rows recorded so far."""
    scheme = _Overflowing()
    with prepare_run(model, t_end=2.0, scheme=scheme, output_dt=0.5) as run:
        run.advance(steps=1)
        assert run.status == 0
        run.advance()
        assert run.status == layout.STATUS_NONFINITE and run.done and not scheme.closed
    assert scheme.closed == [True]
    res = run.result()
    assert not res.success and np.array_equal(res.t, [0.0, 0.5]) and "t = 0.5 s" in res.message


# ------------------------------------------------------------------------------------------
# the reduced batch: the runs' verdicts in one compiled call
# ------------------------------------------------------------------------------------------


def _run_verdicts(model, X0s, res, att, dwell, **kw):
    """Verdicts and times of quasi-static runs, one initial state at a time, with the batch's rules."""
    every = res.check * res.dt
    out = []
    for X0 in X0s:
        with prepare_run(model, scheme="quasi-static", x0=X0, dt=res.dt, output_dt=every, **kw) as run:
            run.until([Converged(att, dwell)], every=every)
            out.append(run.outcome()[:2])
    return np.array([v for v, _ in out]), np.array([t for _, t in out])


@pytest.mark.parametrize("loop", ["open", "delayed"])
def test_reduced_batch_equals_per_trajectory_quasi_static_runs(model, loop):
    kw = dict(t_end=4.0, inputs=(0.0, 0.0), x_star=(0.0, 0.0))
    span, dwell = (0.06, 0.2), 0.0
    if loop == "delayed":   # saturated: the states far out diverge
        kw.update(gain=GAIN, delay=0.02, saturation=0.01)
        span, dwell = (0.2, 0.6), 0.08
    b, r = np.meshgrid(np.linspace(-span[0], span[0], 7), np.linspace(-span[1], span[1], 6))
    X0s = np.stack([b.ravel(), r.ravel()], axis=1)
    res = reduced_batch(model, X0s, attractors=ORIGIN, check_dt=0.04, dwell=dwell, bounds=(0.3, 1.0),
                        dt=0.005, **kw)
    assert res.success and res.verdict.dtype == np.int64 and res.X.shape == (X0s.shape[0], 2)
    v, t = _run_verdicts(model, X0s, res, ORIGIN, dwell, bounds=(0.3, 1.0, None), **kw)
    np.testing.assert_array_equal(res.verdict, v)
    assert {0, VERDICT_DIVERGED, VERDICT_UNDECIDED} <= set(v.tolist())    # converged, diverged and undecided all occur
    start_outside = np.array([ORIGIN.index(X) < 0 for X in X0s])
    conv = (v >= 0) & start_outside
    assert conv.any()
    np.testing.assert_array_equal(res.t[conv], t[conv])
    assert sum(res.counts().values()) == X0s.shape[0] and set(res.names()) <= {"converged:0", "diverged",
                                                                                "undecided"}


def test_reduced_batch_default_step_is_the_scheme_step(model):
    res = reduced_batch(model, [0.01, -0.05], attractors=ORIGIN, t_end=10.0, check_dt=0.05, rtol=1e-6)
    with prepare_run(model, scheme="quasi-static", t_end=10.0, output_dt=0.05, rtol=1e-6) as run:
        assert res.dt == run.dt
    assert res.verdict[0] == 0 and 0 < res.t[0] < 10.0


def test_verdict_table_is_one_fact():
    assert {VERDICT_DIVERGED, VERDICT_UNDECIDED, VERDICT_FAILED} == set(TRAJECTORY_VERDICTS)
    assert [verdict_name(c) for c in (2, -1, -2, -3)] == ["converged:2", "diverged", "undecided", "failed"]
    with pytest.raises(ValueError, match="unknown verdict"):
        verdict_name(-7)
    assert st.TRAJECTORY_VERDICTS is TRAJECTORY_VERDICTS and st.prepare_run is prepare_run


# ------------------------------------------------------------------------------------------
# bad arguments
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kw, name", [
    (dict(steps=0), "steps"), (dict(steps=1.5), "steps"), (dict(steps=True), "steps"),
    (dict(steps=2, to=0.1), "steps"), (dict(to=0.0105), "to"), (dict(to=2.0), "to"), (dict(to=float("nan")), "to"),
])
def test_bad_advance_arguments_name_the_argument(model, kw, name):
    with prepare_run(model, t_end=1.0, scheme="quasi-static", dt=0.01) as run:
        with pytest.raises(ConfigError, match=f"`{name}`"):
            run.advance(**kw)


def test_bad_until_and_rule_arguments_name_the_argument(model):
    with prepare_run(model, t_end=1.0, scheme="quasi-static", dt=0.01) as run:
        run.advance(to=0.5)
        with pytest.raises(ConfigError, match="`to`.*reached"):
            run.advance(to=0.2)
        for rules in (5, [], [Diverged((1, 1)), "x"]):
            with pytest.raises(ConfigError, match="`rules`"):
                run.until(rules)
        for every in (0.0, -1.0, "often"):
            with pytest.raises(ConfigError, match="`every`"):
                run.until(NonFinite(), every=every)
    for bad, name in ((lambda: Diverged((1.0,)), "bounds"), (lambda: Diverged((1.0, -2.0)), "bounds.r_max"),
                      (lambda: Converged(ORIGIN, dwell=-1.0), "dwell"),
                      (lambda: Converged(ORIGIN, min_checks=0), "min_checks"),
                      (lambda: Attractors.of([{"x_star": [0, 0], "P": [[1, 0], [0, 1]]}]), "attractors"),
                      (lambda: Attractors.of([{"x_star": [0, 0], "P": np.eye(2), "c": -1.0}]), "attractors"),
                      (lambda: prepare_run(model, bounds=(1.0, 2.0)), "bounds")):
        with pytest.raises(ConfigError, match=f"`{name}`"):
            bad()


@pytest.mark.parametrize("kw, name", [
    (dict(X0=np.zeros((3, 3))), "X0"), (dict(X0=[[0.0, np.nan]]), "X0"), (dict(X0=None), "X0"),
    (dict(attractors=[{"x_star": [0, 0]}]), "attractors"), (dict(check_dt=9.0), "check_dt"),
    (dict(dwell=-0.1), "dwell"), (dict(bounds=(1.0,)), "bounds"), (dict(bounds=(1.0, float("inf"))), "bounds.r_max"),
    (dict(inputs=Step(0.01, 0.0, 0.5)), "inputs"), (dict(gain=GAIN, delay=0.02, dt=0.003), "dt"),
])
def test_bad_batch_arguments_name_the_argument(model, kw, name):
    args = dict(X0=np.zeros((2, 2)), attractors=ORIGIN, t_end=2.0, check_dt=0.05, dt=0.005)
    args.update(kw)
    with pytest.raises(ConfigError, match=f"`{name}`"):
        reduced_batch(model, **args)
