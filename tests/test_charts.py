"""Stability charts: axes, per-cell parameters, checkpoints and resume, Dask execution, CLI, figure.

The infrastructure tests map cheap deterministic cell functions defined here (a legitimate
stand-in: they test the driver, not the physics). The tests at the end use the real kernel
:func:`singletrack.spectra.roots.chart_cell` and are skipped only while it does not exist.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import tomllib

from singletrack.batch import ExecutionOptions
from singletrack.charts import (
    CELL_RAISED,
    CELL_UNREACHABLE,
    ChartError,
    cell_params,
    load_chart,
    parse_axis,
    stability_chart,
)
from singletrack.config import load_config
from singletrack.errors import ConfigError
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.steady import steady_state

from .helpers import kill_after_checkpoints, kill_busy_worker

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BIN = Path(sys.executable).parent
X = "vx:0.2:60:20"
Y = "understeer_index:0.4:1.6:15"
#: counts calls of the test cells in this process
CALLS = {"n": 0}
#: the toy charts' execution: in this process, 20 cells per chunk, no progress bar
SERIAL = ExecutionOptions(scheduler="serial", chunk=20, progress=False)
#: no progress bar, the rest the defaults
QUIET = ExecutionOptions(progress=False)


# ------------------------------------------------------------------------------------------
# cheap deterministic cells (pure functions of the parameters)
# ------------------------------------------------------------------------------------------


def toy_cell(params, *, gain=None, delay=0.0, n=24, tol=1e-6):
    """A smooth made-up 'spectral abscissa' of (v_x, σ0_1, σ0_2, m) with islands and a boundary."""
    CALLS["n"] += 1
    v = params.vehicle
    s1, s2 = params.front.sigma0, params.rear.sigma0
    mr = math.sin(v.vx / 7.0) * math.cos(s2 / 40.0) - 0.3 + 1e-4 * (v.m - 1300.0) + 1e-3 * (s1 - 240.0)
    mr += 0.0 if gain is None else 0.01 * gain[0][0] - delay
    verdict = "unstable" if mr > tol else "stable" if mr < -tol else "marginal"
    return {"max_real": mr, "max_imag": 0.1 * v.vx, "verdict": verdict,
            "reduced_verdict": "stable" if s2 > 250.0 else "unstable",
            "ratio_tau_z_tau_X": params.tau_z * s2, "status": 0, "message": f"toy n={n}"}


def slow_cell(params, **kw):
    """``toy_cell`` that takes ``SLOW_CELL_S`` seconds (env var, default 5 ms)."""
    time.sleep(float(os.environ.get("SLOW_CELL_S", "0.005")))
    return toy_cell(params, **kw)


def interrupting_cell(params, **kw):
    """``toy_cell`` that raises KeyboardInterrupt (a Ctrl-C) at call number ``STOP_AT``."""
    if CALLS["n"] >= CALLS.get("stop_at", 10**9):
        raise KeyboardInterrupt
    return toy_cell(params, **kw)


def raising_cell(params, **kw):
    """``toy_cell`` with a bug at high speed."""
    if params.vehicle.vx > 50.0:
        raise ZeroDivisionError("boom")
    return toy_cell(params, **kw)


def toy_cells(params_list, **kw):
    """Batched ``toy_cell``; counts its calls in ``CALLS['batches']``."""
    CALLS["batches"] = CALLS.get("batches", 0) + 1
    return [toy_cell(p, **kw) for p in params_list]


def broken_batch(params_list, **kw):
    raise RuntimeError("batch kernel bug")


def _module_env():
    """Environment in which worker processes can import this module by its name."""
    env = dict(os.environ)
    paths = [str(ROOT), str(HERE), str(ROOT / "src")]
    env["PYTHONPATH"] = os.pathsep.join(paths + [env.get("PYTHONPATH", "")])
    env.update({"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"})
    return env


def _same(a, b):
    """Cell-for-cell equality of two charts (exact)."""
    for k in ("max_real", "max_imag", "ratio_tau_z_tau_X", "critical_speed"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    for k in ("verdict", "reduced_verdict", "cell_status", "cell_message"):
        assert (getattr(a, k) == getattr(b, k)).all(), k


@pytest.fixture(scope="module")
def reference():
    """The uninterrupted serial chart (toy cell), no checkpoints."""
    return stability_chart(paper(), X, Y, cell=toy_cell, execution=SERIAL)


# ------------------------------------------------------------------------------------------
# axes
# ------------------------------------------------------------------------------------------


def test_parse_axis_names_and_values():
    a = parse_axis("vx:0.2:60:200")
    assert (a.key, a.name, a.n, a.units) == ("vehicle.vx", "vx", 200, "m/s")
    assert a.values[0] == 0.2 and a.values[-1] == 60.0 and len(a.values) == 200
    b = parse_axis("tire.rear.sigma0:200:300:50")
    assert (b.key, b.name, b.units) == ("tire.rear.sigma0", "tire_rear_sigma0", "1/m")
    assert parse_axis("understeer_index:0.4:1.6:3").name == "understeer_index"
    assert parse_axis("tire.Fz:1000:2000:3").name == "tire_Fz"
    g = parse_axis("vx:0.2:60:5:log")
    assert g.spacing == "log" and g.values[0] == 0.2 and g.values[-1] == 60.0
    np.testing.assert_allclose(g.values[1:] / g.values[:-1], (60 / 0.2) ** 0.25, rtol=1e-12)
    assert parse_axis(g.spec) == g


@pytest.mark.parametrize("text, words", [
    ("vxx:0.2:60:10", ["vxx", "Did you mean", "`vx`"]),
    ("tire.rear.sigma:1:2:3", ["tire.rear.sigma", "tire.rear.sigma0"]),
    ("vx:60:0.2:10", ["LO = 60", "HI = 0.2"]),
    ("vx:1:1:10", ["LO < HI"]),
    ("vx:0.2:60:1", ["N = 1", "at least 2"]),
    ("vx:0.2:60", ["KEY:LO:HI:N"]),
    ("vx:a:60:10", ["numbers"]),
    ("initial.beta:0:1:3", ["initial.beta", "does not change the spectrum"]),
    ("understeer_index:0:1:3", ["> 0"]),
    ("vx:0.2:60:10:cubic", ["`log` or `lin`", "cubic"]),
    ("tire.sigma1:0:1:10:log", ["LO > 0"]),
])
def test_bad_axes_are_named(text, words):
    with pytest.raises(ConfigError) as e:
        parse_axis(text, "--x")
    msg = str(e.value)
    assert "--x" in msg
    for w in words:
        assert w in msg, (w, msg)


def test_axis_values_are_validated_through_the_config():
    with pytest.raises(ConfigError) as e:
        stability_chart(paper(), "vx:-1:60:5", Y, cell=toy_cell, execution=SERIAL.replace(chunk=None))
    assert "vehicle.vx" in str(e.value) and "> 0" in str(e.value)
    with pytest.raises(ConfigError, match="tire.front.phi"):
        stability_chart(paper(), "tire.front.phi:0.5:1.5:5", Y, cell=toy_cell, execution=SERIAL.replace(chunk=None))
    with pytest.raises(ConfigError, match="sets σ0_2 itself"):
        stability_chart(paper(), "tire.rear.sigma0:100:200:5", Y, cell=toy_cell, execution=QUIET)
    with pytest.raises(ConfigError, match="closed-loop"):
        stability_chart(paper(), "controller.delay:0:0.1:5", Y, cell=toy_cell, execution=QUIET)


# ------------------------------------------------------------------------------------------
# per-cell parameters
# ------------------------------------------------------------------------------------------


def _spec(cfg, x, y):
    """A ChartSpec built the way the driver builds it (through a 1-cell chart's internals)."""
    from singletrack.charts.setters import _setter_kind, _validate_axis
    from singletrack.charts.tasks import ChartSpec
    from singletrack.charts.understeer import index_rows

    x, y = parse_axis(x), parse_axis(y)
    kinds = (_validate_axis(cfg, x, _setter_kind(x.key), "--x"),
             _validate_axis(cfg, y, _setter_kind(y.key), "--y"))
    spec = ChartSpec(params=cfg.params, resolved=cfg.resolved, x=x, y=y, kinds=kinds,
                     settings={"gain": None, "delay": 0.0, "n": 24, "tol": 1e-6}, cell=toy_cell)
    return dataclasses.replace(spec, index_rows=index_rows(spec))


def _index_of(p):
    C = steady_state(SingleTrack(p), 0.0).C[0]
    return C[0] * p.vehicle.l1 / (C[1] * p.vehicle.l2)


@pytest.mark.parametrize("sets", [
    [],  # paper: uniform pressure, flexible carcass, C̃ = Fz σ0 L
    ["tire.carcass=\"rigid\"", "tire.rear.sigma1=0.002", "tire.pressure=\"exponential\"",
     "tire.pressure_decay=2.0"],  # affine with an intercept σ1 v_x
    ["tire.carcass=\"rigid\"", "tire.rear.eps=1e-4"],  # not affine: root solve
])
def test_understeer_index_is_set_exactly(sets):
    cfg = load_config(preset="paper", overrides=sets)
    spec = _spec(cfg, "vx:0.5:60:4", "understeer_index:0.4:1.6:5")
    iy, ix = np.divmod(np.arange(20), 4)
    cells = cell_params(spec, iy, ix)
    for (p, _, st, msg, vcr), a, b in zip(cells, iy, ix, strict=True):
        assert st == 0, msg
        assert p.vehicle.vx == spec.x.values[b]
        assert math.isclose(_index_of(p), spec.y.values[a], rel_tol=1e-12)
        # everything but σ0_2 comes from the config
        assert p.front == cfg.params.front and p.rear.Fz == cfg.params.rear.Fz
        # the fast copy equals a validated dataclasses.replace
        q = dataclasses.replace(cfg.params, vehicle=dataclasses.replace(cfg.params.vehicle, vx=p.vehicle.vx),
                                rear=dataclasses.replace(cfg.params.rear, sigma0=p.rear.sigma0))
        assert p == q
        # reduced critical speed from C̃(0), compared as 1/v_cr² [s²/m²]: at neutral steer
        # (index 1) C̃1l1 − C̃2l2 is round-off, so v_cr is inf or ~1e9 m/s; 1/v_cr² ~ 1e-19 either way
        from singletrack.reduced import critical_speed

        C = steady_state(SingleTrack(p), 0.0).C[0]
        ref = critical_speed(C[0], C[1], p.vehicle.m, p.vehicle.l1, p.vehicle.l2)
        assert vcr ** -2 == pytest.approx(ref ** -2, rel=1e-12, abs=1e-16)


def test_unreachable_understeer_index_is_a_cell_status():
    # with a large σ1 v_x intercept, small C̃2 targets need σ0_2 < 0
    cfg = load_config(preset="paper", overrides=["tire.carcass=\"rigid\"", "tire.rear.sigma1=0.5"])
    spec = _spec(cfg, "vx:50:60:2", "understeer_index:0.1:50:2")
    out = cell_params(spec, [0, 1], [1, 1])
    assert out[0][2] == 0
    assert out[1][0] is None and out[1][2] == CELL_UNREACHABLE and "not reachable" in out[1][3]


@pytest.mark.parametrize("x, y", [("m:1000:2000:3", "tire.rear.Fz:3000:4000:2"),
                                  ("tire.mu:0.6:1.0:3", "tire.front.L:0.1:0.12:2"),
                                  ("tire.pressure_decay:1:3:2", "vx:1:10:2")])
def test_cell_params_equal_the_config_route(x, y):
    sets = ["tire.pressure=\"exponential\"", "tire.pressure_decay=2.0"] if "decay" in x else []
    cfg = load_config(preset="paper", overrides=sets)
    spec = _spec(cfg, x, y)
    ny, nx = spec.shape
    iy, ix = np.divmod(np.arange(nx * ny), nx)
    for (p, *_), a, b in zip(cell_params(spec, iy, ix), iy, ix, strict=True):
        ref = load_config(data=cfg.resolved, overrides=[f"{spec.x.key}={float(spec.x.values[b])!r}",
                                                       f"{spec.y.key}={float(spec.y.values[a])!r}"]).params
        assert p == ref


# ------------------------------------------------------------------------------------------
# results, chunks, checkpoints, resume
# ------------------------------------------------------------------------------------------


def test_chunking_does_not_change_cells(reference):
    other = stability_chart(paper(), X, Y, cell=toy_cell, execution=SERIAL.replace(chunk=7))
    _same(reference, other)
    assert reference.chunks_total == 15 and other.chunks_total == 43
    assert reference.status == 0 and reference.success


def test_batched_cell_gives_the_same_chart(reference):
    CALLS["batches"] = 0
    res = stability_chart(paper(), X, Y, cell=toy_cell, batch=toy_cells, execution=SERIAL)
    assert CALLS["batches"] == 15  # one call per chunk
    _same(reference, res)
    # a batch that raises falls back to one call per cell
    res = stability_chart(paper(), X, Y, cell=toy_cell, batch=broken_batch, execution=SERIAL)
    _same(reference, res)
    assert res.success


def test_netcdf_layout_and_provenance(tmp_path, reference):
    path = reference.save(tmp_path / "chart.nc")
    ds = load_chart(path)
    assert ds["max_real"].dims == ("understeer_index", "vx")
    for v in ("max_real", "max_imag", "verdict", "reduced_verdict", "ratio_tau_z_tau_X", "status",
              "reduced_critical_speed", "message"):
        assert v in ds, v
    assert ds["vx"].attrs["units"] == "m/s" and ds["vx"].attrs["config_key"] == "vehicle.vx"
    assert set(np.unique(ds["verdict"].values)) <= {"stable", "unstable", "marginal", "unresolved"}
    np.testing.assert_array_equal(ds["max_real"].values, reference.max_real)
    assert (ds["verdict"].values == reference.verdict).all()
    assert ds.attrs["singletrack_version"] and ds.attrs["kernel"].endswith("toy_cell")
    settings = json.loads(ds.attrs["kernel_settings"])
    assert settings == {"gain": None, "delay": 0.0, "n": 24, "tol": 1e-6}
    # the stored config loads back to the same parameters and names the axes used
    data = tomllib.loads(ds.attrs["config_toml"])
    assert data["chart"]["x"].startswith("vx:0.2:60") and data["chart"]["y"].startswith("understeer_index")
    assert load_config(data=data).params == paper()


def test_dotted_keys_become_dims(tmp_path):
    res = stability_chart(paper(), "tire.rear.sigma0:200:300:4", "m:1000:1500:3", cell=toy_cell,
                          execution=SERIAL.replace(chunk=None))
    ds = res.to_xarray()
    assert ds["max_real"].dims == ("m", "tire_rear_sigma0")
    assert ds["tire_rear_sigma0"].attrs["config_key"] == "tire.rear.sigma0"
    res.save(tmp_path / "c.nc")
    assert load_chart(tmp_path / "c.nc")["tire_rear_sigma0"].attrs["axis_spec"].startswith("tire.rear.sigma0")


def test_rerun_reads_every_chunk_back(tmp_path, reference):
    first = stability_chart(paper(), X, Y, cell=toy_cell, execution=SERIAL.replace(out=tmp_path))
    CALLS["n"] = 0
    again = stability_chart(paper(), X, Y, cell=toy_cell, execution=SERIAL.replace(out=tmp_path))
    assert CALLS["n"] == 0 and again.chunks_computed == 0 and again.chunks_resumed == 15
    _same(first, again)
    _same(reference, again)
    assert (tmp_path / "chart.nc").is_file()
    # a different kernel setting is a different chart: nothing is reused
    other = stability_chart(paper(), X, Y, cell=toy_cell, n=16, execution=SERIAL.replace(out=tmp_path))
    assert other.chunks_resumed == 0 and other.chunks_computed == 15
    assert not (other.cell_message == again.cell_message).any()


def test_resume_after_sigkill(tmp_path, reference):
    """Kill a chart mid-way with SIGKILL; the rerun recomputes only the missing chunks."""
    out = tmp_path / "chart"
    mod = __name__
    code = (f"import sys; sys.path[:0] = [{str(ROOT)!r}, {str(HERE)!r}]\n"
            f"from {mod} import slow_cell, X, Y\n"
            "from singletrack.batch import ExecutionOptions\n"
            "from singletrack.charts import stability_chart\n"
            "from singletrack.params import paper\n"
            f"ex = ExecutionOptions(scheduler='serial', chunk=20, out={str(out)!r}, progress=False)\n"
            "stability_chart(paper(), X, Y, cell=slow_cell, execution=ex)\n")
    env = _module_env()
    env["SLOW_CELL_S"] = "0.01"  # 0.2 s per chunk, 3 s in all
    done = kill_after_checkpoints(code, env, out / "checkpoints", 4, 60, "chart")
    assert 4 <= len(done) < 15, len(done)
    mtimes = {p.name: p.stat().st_mtime_ns for p in done}
    assert not (out / "chart.nc").exists()

    CALLS["n"] = 0
    os.environ["SLOW_CELL_S"] = "0"
    try:
        res = stability_chart(paper(), X, Y, cell=slow_cell, execution=SERIAL.replace(out=out))
    finally:
        del os.environ["SLOW_CELL_S"]
    assert res.chunks_resumed == len(done)
    assert res.chunks_computed == 15 - len(done)
    assert CALLS["n"] == 300 - 20 * len(done)  # no finished chunk was recomputed
    assert {p.name: p.stat().st_mtime_ns for p in done} == mtimes  # nor rewritten
    assert len(set(res.computed_chunks)) == res.chunks_computed
    _same(reference, res)
    log = (out / "chart.log").read_text()
    assert f"resumed {len(done)} of 15 chunks" in log


def test_resume_after_ctrl_c(tmp_path, reference):
    """Ctrl-C inside the sweep: partial checkpoints stay, the rerun completes them."""
    CALLS.update(n=0, stop_at=95)
    with pytest.raises(KeyboardInterrupt):
        stability_chart(paper(), X, Y, cell=interrupting_cell, execution=SERIAL.replace(out=tmp_path))
    assert len(list((tmp_path / "checkpoints").glob("chunk-*.npz"))) == 4  # 95 calls = 4 full chunks
    CALLS.update(n=0, stop_at=10**9)
    res = stability_chart(paper(), X, Y, cell=interrupting_cell, execution=SERIAL.replace(out=tmp_path))
    assert (res.chunks_resumed, res.chunks_computed, CALLS["n"]) == (4, 11, 220)
    assert res.computed_chunks == tuple(range(4, 15))
    _same(reference, res)


def test_damaged_checkpoint_is_recomputed(tmp_path, reference):
    stability_chart(paper(), X, Y, cell=toy_cell, execution=SERIAL.replace(out=tmp_path))
    victim = sorted((tmp_path / "checkpoints").glob("chunk-*.npz"))[3]
    victim.write_bytes(victim.read_bytes()[:100])
    (tmp_path / "checkpoints" / ".chunk-x.npz.123.tmp").write_bytes(b"half-written")
    with pytest.warns(RuntimeWarning, match="unreadable"):
        res = stability_chart(paper(), X, Y, cell=toy_cell, execution=SERIAL.replace(out=tmp_path))
    assert (res.chunks_resumed, res.chunks_computed) == (14, 1)
    _same(reference, res)


def test_raising_cell_is_recorded_and_not_checkpointed(tmp_path):
    res = stability_chart(paper(), X, Y, cell=raising_cell, execution=SERIAL.replace(out=tmp_path))
    bad = res.cell_status == CELL_RAISED
    assert bad.any() and (res.verdict[bad] == "unresolved").all()
    assert not res.success and "ZeroDivisionError: boom" in res.message
    assert np.all(res.x.values[np.nonzero(bad)[1]] > 50)
    again = stability_chart(paper(), X, Y, cell=raising_cell, execution=SERIAL.replace(out=tmp_path))
    assert again.chunks_computed == len({i // 20 for i in np.flatnonzero(bad)})  # only the chunks that raised


# ------------------------------------------------------------------------------------------
# the driver's steps: validate → plan → execute → assemble
# ------------------------------------------------------------------------------------------


def test_validate_chart_gives_the_spec_and_chunk():
    from singletrack.charts.driver import validate_chart

    spec, chunk = validate_chart(paper(), X, Y, chunk=20, cell=toy_cell, gain=[[1, 2], [0, 0]])
    assert chunk == 20 and spec.cell is toy_cell and spec.batch is None
    assert (spec.x.key, spec.y.key, spec.kinds) == ("vehicle.vx", "understeer_index", ("vehicle", "understeer_index"))
    assert spec.settings == {"gain": ((1.0, 2.0), (0.0, 0.0)), "delay": 0.0, "n": 24, "tol": 1e-6}
    assert spec.index_rows == ()  # filled in by plan_chart
    spec, chunk = validate_chart(paper(), X, Y, cell=toy_cell)
    assert chunk == 400 and spec.settings["gain"] is None  # the config's chart section
    with pytest.raises(ConfigError, match="Both axes set `vehicle.vx`"):
        validate_chart(paper(), X, "vx:1:2:3", cell=toy_cell)
    with pytest.raises(ConfigError, match="chunk"):
        validate_chart(paper(), X, Y, chunk=0, cell=toy_cell)
    with pytest.raises(TypeError, match="callable"):
        validate_chart(paper(), X, Y, cell=toy_cell, batch="no")


def test_plan_chart_names_chunks_and_files_and_creates_nothing(tmp_path, reference):
    from singletrack.charts.driver import plan_chart, validate_chart

    spec, chunk = validate_chart(paper(), X, Y, chunk=20, cell=toy_cell)
    plan = plan_chart(spec, chunk, out=tmp_path / "c")
    assert not (tmp_path / "c").exists()
    assert plan.key == reference.chart_key and len(plan.chunks) == 15
    assert [(c.index, c.start, c.stop) for c in plan.chunks[:2]] == [(0, 0, 20), (1, 20, 40)]
    assert plan.chunks[-1].stop == 300 and len({c.key for c in plan.chunks}) == 15
    assert len(plan.spec.index_rows) == spec.x.n  # one per v_x value
    assert (plan.checkpoint_dir, plan.log_path) == (tmp_path / "c" / "checkpoints", tmp_path / "c" / "chart.log")
    assert plan.resolved["chart"]["x"] == spec.x.spec and plan.resolved["chart"]["chunk"] == 20
    assert spec.resolved["chart"]["x"] != spec.x.spec  # the config itself is not changed
    other = plan_chart(spec, chunk, checkpoint_dir=tmp_path / "k")
    assert (other.out, other.checkpoint_dir, other.log_path) == (None, tmp_path / "k", None)
    assert plan_chart(spec, 7).key != plan.key


def test_pipeline_steps_rebuild_the_chart(tmp_path, reference):
    from singletrack.charts.driver import ChunkCollector, assemble_chart, plan_chart, resume_chunks, validate_chart
    from singletrack.charts.tasks import compute_chunk

    spec, chunk = validate_chart(paper(), X, Y, chunk=20, cell=toy_cell)
    plan = plan_chart(spec, chunk, out=tmp_path)
    assert resume_chunks(plan) == {}  # no checkpoint folder yet
    plan.checkpoint_dir.mkdir(parents=True)
    cells = ChunkCollector(plan)
    for ck in plan.chunks[::-1]:  # the order chunks finish in does not matter
        cells.finish(ck, compute_chunk(plan.spec, ck.start, ck.stop))
    res = assemble_chart(plan, cells, ["serial"], resumed=0)
    _same(reference, res)
    assert (res.status, res.message, res.chart_key) == (reference.status, reference.message, reference.chart_key)
    assert res.config_toml == reference.config_toml and res.execution == "serial"
    assert res.computed_chunks == tuple(range(15)) and cells.computed == list(range(14, -1, -1))
    assert len(list(plan.checkpoint_dir.glob("chunk-*.npz"))) == 15
    assert (tmp_path / "chart.log").read_text().count("computed chunk") == 15
    # the checkpoints read back give the same chart
    found = resume_chunks(plan)
    assert sorted(found) == list(range(15))
    again = ChunkCollector(plan)
    for ck in plan.chunks:
        again.store(ck, found[ck.index])
    back = assemble_chart(plan, again, [], resumed=15)
    _same(reference, back)
    assert (back.execution, back.chunks_resumed, back.chunks_computed) == ("checkpoints", 15, 0)


def test_chart_status_counts_raised_unresolved_and_failed_cells():
    from singletrack.charts.driver import _chart_status

    v = np.array([["stable", "unresolved"], ["unstable", "marginal"]], dtype=object)
    st = np.array([[0, 0], [CELL_RAISED, -2]])
    msg = np.array([["", ""], ["cell function raised KeyError: 'a'", ""]], dtype=object)
    assert _chart_status(v, st, msg, raised=1) == (
        -1, "1 of 4 cells raised in the cell function (not checkpointed); first: cell function raised KeyError: 'a'")
    failed = np.array([[0, 0], [0, -2]])
    assert _chart_status(v, failed, msg, raised=0) == (1, "4 cells; 1 unresolved, 1 with status < 0")
    ok = np.full((2, 2), "stable", dtype=object)
    assert _chart_status(ok, np.zeros((2, 2)), msg, raised=0) == (0, "4 cells, all resolved")


def test_deprecated_execution_keywords_build_the_options(reference):
    with pytest.warns(DeprecationWarning, match=r"stability_chart\(\): the keywords scheduler=, chunk=, progress="):
        res = stability_chart(paper(), X, Y, cell=toy_cell, scheduler="serial", chunk=20, progress=False)
    _same(reference, res)
    assert res.chart_key == reference.chart_key
    with pytest.raises(TypeError, match="not both"):
        stability_chart(paper(), X, Y, cell=toy_cell, execution=SERIAL, progress=False)
    with pytest.raises(ConfigError, match="`workers` = 0"):
        stability_chart(paper(), X, Y, cell=toy_cell, execution=SERIAL.replace(workers=0))


def test_chart_error_is_the_batch_error():
    from singletrack.batch import BatchError

    assert ChartError is BatchError and issubclass(ChartError, RuntimeError)


def test_result_protocol_save_and_load(tmp_path, reference):
    import xarray as xr

    from singletrack.charts import ChartResult
    from singletrack.protocol import ATTR_CONFIG, ATTR_KIND, ATTR_VERSION, GriddedResult

    assert isinstance(reference, GriddedResult)
    path = reference.save(tmp_path / "chart")  # no suffix: .nc appended
    assert path == tmp_path / "chart.nc" and not (tmp_path / "chart").exists()
    attrs = xr.load_dataset(path).attrs
    assert attrs[ATTR_KIND] == "ChartResult" and attrs[ATTR_VERSION] and attrs[ATTR_CONFIG] == reference.config_toml
    back = ChartResult.load(tmp_path / "chart")
    _same(reference, back)
    assert (back.x, back.y, back.settings, back.kernel, back.chart_key, back.status, back.message) == (
        reference.x, reference.y, reference.settings, reference.kernel, reference.chart_key, reference.status,
        reference.message)
    assert (back.chunks_total, back.chunks_computed, back.execution) == (15, 15, "serial")
    assert back.counts() == reference.counts()
    # the file as before the protocol (the exact path), for one release
    with pytest.warns(DeprecationWarning, match="legacy"):
        old = reference.save(tmp_path / "old", legacy=True)
    assert old == tmp_path / "old" and ATTR_KIND not in xr.load_dataset(old).attrs


# ------------------------------------------------------------------------------------------
# Dask
# ------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def local_result(tmp_path_factory):
    """The toy chart on a local cluster (2 workers), with checkpoints."""
    return stability_chart(paper(), X, Y, cell=toy_cell,
                           execution=SERIAL.replace(scheduler="local", workers=2, out=tmp_path_factory.mktemp("local")))


@pytest.mark.xdist_group("dask")  # starts a Dask cluster: one at a time (tests/conftest.py)
def test_local_cluster_equals_serial(local_result, reference):
    res = local_result
    assert res.execution == "local dask (2 workers)"
    assert len(set(res.chunk_workers)) == 2  # both workers took part
    assert os.getpid() not in {int(w.split(":")[1]) for w in res.chunk_workers}
    _same(reference, res)


class _CliCluster:
    """`dask scheduler` + two `dask worker` processes on 127.0.0.1, started from the command line."""

    def __init__(self, tmp_path, nanny=True):
        self.file = tmp_path / "scheduler.json"
        self.env = _module_env()
        self.procs = []
        exe = str(BIN / "dask")
        self.scheduler = self._start([exe, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                      "--scheduler-file", str(self.file)])
        deadline = time.monotonic() + 60
        while not self.file.is_file() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert self.file.is_file(), "dask scheduler did not start"
        self.workers = [self._start([exe, "worker", "--scheduler-file", str(self.file), "--nthreads", "1",
                                     "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{i}",
                                     "--nanny" if nanny else "--no-nanny"]) for i in range(2)]
        from distributed import Client

        self.client = Client(scheduler_file=str(self.file), timeout=30)
        self.client.wait_for_workers(2, timeout=60)
        self.address = self.client.scheduler.address

    def _start(self, cmd):
        p = subprocess.Popen(cmd, env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
        self.procs.append(p)
        return p

    def close(self):
        try:
            self.client.close()
        finally:
            for p in self.procs:
                if p.poll() is None:
                    os.killpg(p.pid, signal.SIGTERM)
            # they exit within a second; a worker without nanny that outlived a killed peer
            # sometimes ignores SIGTERM until killed, so the grace is short and shared
            deadline = time.monotonic() + 3.0
            for p in self.procs:
                try:
                    p.wait(max(0.1, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    os.killpg(p.pid, signal.SIGKILL)
                    p.wait(10)


@pytest.fixture
def cli_cluster(tmp_path):
    c = _CliCluster(tmp_path, nanny=True)
    try:
        yield c
    finally:
        c.close()


@pytest.fixture
def bare_cluster(tmp_path):
    c = _CliCluster(tmp_path, nanny=False)
    try:
        yield c
    finally:
        c.close()


@pytest.mark.xdist_group("dask")  # starts a Dask cluster: one at a time (tests/conftest.py)
def test_cli_started_cluster_equals_local(tmp_path, cli_cluster, local_result, reference):
    res = stability_chart(paper(), X, Y, cell=toy_cell,
                          execution=SERIAL.replace(scheduler=cli_cluster.address, out=tmp_path / "remote"))
    assert res.execution == f"dask {cli_cluster.address}"
    assert len(set(res.chunk_workers)) == 2
    _same(local_result, res)
    _same(reference, res)
    # also through the scheduler file
    by_file = stability_chart(paper(), X, Y, cell=toy_cell,
                              execution=SERIAL.replace(scheduler=None, scheduler_file=cli_cluster.file))
    _same(reference, by_file)


@pytest.mark.xdist_group("dask")  # starts a Dask cluster: one at a time (tests/conftest.py)
def test_killed_worker_loses_no_cell(tmp_path, bare_cluster, reference):
    c = bare_cluster
    pids = c.client.run(os.getpid)  # worker address -> pid (no nanny: the worker is the CLI process)
    victim = c.workers[0]
    addr = next(a for a, pid in pids.items() if pid == victim.pid)
    os.environ["SLOW_CELL_S"] = "0.01"  # 0.2 s per chunk
    box = {}

    def run():
        try:
            box["res"] = stability_chart(paper(), X, Y, cell=slow_cell,
                                         execution=SERIAL.replace(scheduler=c.client, out=tmp_path))
        except BaseException as e:  # noqa: BLE001 - re-raised below
            box["err"] = e

    t = threading.Thread(target=run)
    try:
        t.start()
        in_flight = kill_busy_worker(c.client, victim, addr, t, tmp_path / "checkpoints", 3, 60, 90)
    finally:
        del os.environ["SLOW_CELL_S"]
    if "err" in box:
        raise box["err"]
    res = box["res"]
    assert res.status == 0 and res.chunks_computed == 15
    assert not (res.verdict == "unresolved").any()
    _same(reference, res)
    # the chunks the victim was running were computed again, by the other worker
    survivor = {pid for a, pid in pids.items() if a != addr}.pop()
    lost = [int(str(k).split("-")[2]) for k in in_flight]
    assert all(res.chunk_workers[i].endswith(f":{survivor}") for i in lost), (lost, res.chunk_workers)


@pytest.mark.xdist_group("dask")  # a freed port must stay free: no cluster starts meanwhile
def test_unreachable_scheduler_is_named():
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    with pytest.raises(ChartError) as e:
        stability_chart(paper(), X, Y, cell=toy_cell,
                        execution=QUIET.replace(scheduler=f"tcp://127.0.0.1:{port}", connect_timeout=2))
    assert f"tcp://127.0.0.1:{port}" in str(e.value)


# ------------------------------------------------------------------------------------------
# CLI and figure
# ------------------------------------------------------------------------------------------


def _cli(args, env_extra=None):
    env = _module_env()
    env.update(env_extra or {})
    return subprocess.run([str(BIN / "singletrack"), *args], env=env, capture_output=True, text=True, timeout=120)


def test_cli_chart_writes_and_resumes(tmp_path, reference):
    out = tmp_path / "c"
    args = ["chart", "--preset", "paper", "--x", X, "--y", Y, "--out", str(out), "--serial", "--chunk", "20",
            "--cell", f"{__name__}:toy_cell", "--json"]
    r = _cli(args)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["status"] == 0 and d["chunks_computed"] == 15 and d["dims"] == ["understeer_index", "vx"]
    assert (out / "chart.nc").is_file() and (out / "chart.png").stat().st_size > 10_000
    assert "cell" in r.stderr and "300/300" in r.stderr  # the progress bar
    ds = load_chart(out / "chart.nc")
    np.testing.assert_array_equal(ds["max_real"].values, reference.max_real)
    r2 = _cli([*args, "--no-plot"])
    d2 = json.loads(r2.stdout)
    assert (d2["chunks_computed"], d2["chunks_resumed"]) == (0, 15)


def test_cli_ctrl_c_says_how_to_resume(tmp_path, reference):
    out = tmp_path / "c"
    args = [str(BIN / "singletrack"), "chart", "--x", X, "--y", Y, "--out", str(out), "--serial", "--chunk", "20",
            "--cell", f"{__name__}:slow_cell", "--no-progress", "--json", "--no-plot"]
    env = _module_env()
    env["SLOW_CELL_S"] = "0.03"  # 0.6 s per chunk, 9 s in all: the signal lands mid-run even on a busy machine
    p = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and p.poll() is None:
            if len(list((out / "checkpoints").glob("chunk-*.npz"))) >= 3:
                break
            time.sleep(0.01)
        # Ctrl-C, again every 0.5 s while the chart runs (a person presses it until it stops; a
        # single signal was seen lost at 1bf5f6e too, the chart then finishing with status 0)
        for _ in range(20):
            p.send_signal(signal.SIGINT)
            try:
                p.wait(0.5)
                break
            except subprocess.TimeoutExpired:
                pass
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(10)
    assert p.returncode == 130, err
    assert "interrupted" in err and "Run the same command again to resume" in err and "Traceback" not in err
    env["SLOW_CELL_S"] = "0"
    r = subprocess.run(args, env=env, capture_output=True, text=True, timeout=120)
    d = json.loads(r.stdout)
    assert d["chunks_resumed"] >= 3 and d["chunks_resumed"] + d["chunks_computed"] == 15
    np.testing.assert_array_equal(load_chart(out / "chart.nc")["max_real"].values, reference.max_real)


@pytest.mark.parametrize("args, words", [
    (["--x", "speed:0:1:3"], ["speed", "Valid axes", "vx"]),
    (["--y", "understeer_index:1.6:0.4:10"], ["LO = 1.6", "HI = 0.4"]),
    (["--x", "vx:0.2:60:1"], ["N = 1"]),
    (["--scheduler", "tcp://127.0.0.1:9"], ["tcp://127.0.0.1:9", "dask scheduler"]),
])
def test_cli_errors_are_one_paragraph(tmp_path, args, words):
    r = _cli(["chart", "--out", str(tmp_path), "--cell", f"{__name__}:toy_cell", "--no-progress", *args])
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    assert r.stderr.startswith("singletrack: error:")
    for w in words:
        assert w in r.stderr, (w, r.stderr)


def test_plot_draws_verdicts_and_the_critical_speed(reference):
    from singletrack.plotting.chart import plot_chart

    fig = plot_chart(reference.to_xarray())
    a1, a2 = fig.axes[:2]
    assert a1.get_xlabel().startswith("longitudinal speed") and "[m/s]" in a1.get_xlabel()
    assert "understeer index" in a1.get_ylabel()
    lines = [ln for ln in a1.get_lines() if ln.get_linestyle() == "--"]
    assert lines, "no critical-speed curve"
    xs, ys = lines[0].get_data()
    vcr = reference.critical_speed
    # the drawn boundary is the reduced model's critical speed, row by row
    rows = [int(np.argmin(np.abs(reference.y.values - yv))) for yv in ys]
    np.testing.assert_allclose(xs, vcr[rows, 0])
    texts = " ".join(t.get_text() for t in a2.get_legend().get_texts())
    assert "missed by the reduced model" in texts


def test_closed_loop_chart_over_the_delay(tmp_path):
    gain = [[2.038, -0.458], [0.0, 0.0]]
    res = stability_chart(paper(), "vx:1:60:6", "controller.delay:0:0.1:4", cell=toy_cell, gain=gain, delay=0.02,
                          execution=SERIAL.replace(chunk=None))
    ds = res.to_xarray()
    assert ds["max_real"].dims == ("controller_delay", "vx")
    # the cell saw the axis' delay, not the default one
    expected = [[toy_cell(paper().with_vx(v), gain=gain, delay=d)["max_real"] for v in res.x.values]
                for d in res.y.values]
    np.testing.assert_array_equal(res.max_real, expected)
    assert np.isnan(res.critical_speed).all()  # the open-loop v_cr does not apply
    assert json.loads(ds.attrs["gain"]) == gain


def test_log_axis_chart_and_figure():
    from singletrack.plotting.chart import plot_chart

    res = stability_chart(paper(), "vx:0.2:60:12:log", Y, cell=toy_cell, execution=SERIAL.replace(chunk=None))
    ds = res.to_xarray()
    assert ds["vx"].attrs["spacing"] == "log" and ds.attrs["x_axis"].endswith(":log")
    fig = plot_chart(ds)
    assert fig.axes[0].get_xscale() == "log" and fig.axes[0].get_yscale() == "linear"


# ------------------------------------------------------------------------------------------
# the real kernel (skipped only until singletrack.spectra.roots.chart_cell exists)
# ------------------------------------------------------------------------------------------


def _real_cell():
    spectrum = pytest.importorskip("singletrack.spectra.roots")
    if not hasattr(spectrum, "chart_cell"):
        pytest.skip("singletrack.spectra.roots.chart_cell does not exist yet")
    return spectrum.chart_cell


def test_real_kernel_divergence_boundary_is_the_reduced_critical_speed():
    """A real root crossing s = 0 sees only C̃(0): the full model diverges exactly at v_cr."""
    cell = _real_cell()
    res = stability_chart(paper(), "vx:20:60:21", "understeer_index:1.1:1.5:5", cell=cell,
                          execution=SERIAL.replace(chunk=None))
    assert res.success, res.message
    dv = res.x.values[1] - res.x.values[0]
    for i in range(res.y.n):
        vcr = res.critical_speed[i, 0]
        above = res.x.values > vcr + 1e-9
        if not above.any() or above.all():
            continue
        v = res.verdict[i]
        assert (v[above] == "unstable").all(), (res.y.values[i], vcr, v)
        assert np.all(np.abs(res.max_imag[i][above]) == 0.0)  # a real root
        # below v_cr, no real root is to the right of 0 within one grid step
        well_below = res.x.values < vcr - dv
        real_unstable = (v == "unstable") & (res.max_imag[i] == 0.0)
        assert not real_unstable[well_below].any(), (res.y.values[i], vcr, res.max_real[i])
        # the reduced verdict switches at the same speed
        assert (res.reduced_verdict[i][above] == "unstable").all()
        assert (res.reduced_verdict[i][well_below] == "stable").all()


@pytest.mark.xdist_group("dask")  # starts a Dask cluster: one at a time (tests/conftest.py)
def test_real_kernel_chart_on_local_cluster_equals_serial(tmp_path):
    cell = _real_cell()
    a = stability_chart(paper(), "vx:0.5:40:6", "understeer_index:0.6:1.4:5", cell=cell,
                        execution=SERIAL.replace(chunk=10))
    b = stability_chart(paper(), "vx:0.5:40:6", "understeer_index:0.6:1.4:5", cell=cell,
                        execution=SERIAL.replace(chunk=10, scheduler="local", workers=2, out=tmp_path))
    assert a.success and b.success
    _same(a, b)


def test_real_kernel_finds_low_speed_islands_for_understeer_vehicles():
    """Micro-shimmy: oscillatory instability at low v_x with C̃1l1 < C̃2l2, missed by the reduced model."""
    _real_cell()
    res = stability_chart(paper(), "vx:0.2:2.0:37", "understeer_index:0.4:0.95:6", n=12,
                          execution=SERIAL.replace(chunk=None))  # the default cell
    assert res.kernel == "singletrack.spectra.roots.chart_cell"
    assert res.success, res.message
    missed = (res.verdict == "unstable") & (res.reduced_verdict == "stable")
    assert missed.any(), res.counts()
    assert np.all(res.max_imag[missed] > 0)  # oscillatory: a tire mode, not divergence
    assert (res.reduced_verdict == "stable").all()  # an understeer vehicle is stable for the reduced model
    fast = res.x.values >= 1.6
    assert (res.verdict[:, fast] == "stable").all()  # islands: bounded in speed


def test_real_kernel_is_the_cli_default(tmp_path):
    _real_cell()
    r = _cli(["chart", "--x", "vx:20:60:5", "--y", "understeer_index:1.1:1.5:3", "--out", str(tmp_path), "--serial",
              "--json", "--no-plot"])
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["kernel"] == "singletrack.spectra.roots.chart_cell" and d["status"] == 0
    assert d["counts"]["unstable"] > 0 and d["counts"]["stable"] > 0
