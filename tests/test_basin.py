"""Basins of attraction (st.basin): verdicts against brute force, the k* ray, Dask, resume, bad input."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from singletrack.batch import ExecutionOptions
from singletrack.errors import ConfigError
from singletrack.model import SingleTrack
from singletrack.params import paper
from singletrack.regional import basin, load_basin, ray_threshold
from singletrack.regional.attraction import BasinResult, compute_basin_chunk
from singletrack.simulation import simulate

from .helpers import kill_after_checkpoints, kill_busy_worker

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
XB, YR = "beta:-0.06:0.06:8", "r:-0.2:0.2:8"
#: in this process
SERIAL = ExecutionOptions(scheduler="serial")


def slow_task(spec, start, stop):
    """``compute_basin_chunk`` that also sleeps ``SLOW_TASK_S`` seconds (env var, default 0)."""
    time.sleep(float(os.environ.get("SLOW_TASK_S", "0")))
    return compute_basin_chunk(spec, start, stop)


@pytest.fixture(scope="module")
def reduced_ref():
    return basin(None, XB, YR, models="reduced", execution=SERIAL.replace(chunk=8))


def _same(a, b):
    np.testing.assert_array_equal(a.full_verdict, b.full_verdict)
    np.testing.assert_array_equal(a.reduced_verdict, b.reduced_verdict)


def _brute(model, X0, scheme, t_end, bounds, rtol):
    """Verdict of one long run without early termination: 0 converged, -1 diverged, -2 neither."""
    kw = {} if scheme == "quasi-static" else {"z0": "steady"}
    r = simulate(model, t_end=t_end, scheme=scheme, x0=X0, rtol=rtol, output_dt=0.5,
                 bounds=(bounds[0], bounds[1], 50.0), **kw)
    if not r.success:
        return -1
    return 0 if np.max(np.abs(r.X[-1])) < 1e-4 else -2


def _near_boundary(v, i, j):
    """A cell next to one with another verdict."""
    sl = v[max(0, i - 1):i + 2, max(0, j - 1):j + 2]
    return np.any(sl != v[i, j])


def test_reduced_verdicts_equal_brute_force(reduced_ref):
    res = reduced_ref
    assert set(np.unique(res.reduced_verdict)) <= {0, -1, -2}
    assert np.any(res.reduced_verdict == 0) and np.any(res.reduced_verdict == -1)
    m = SingleTrack(paper())
    b = res.settings["bounds"]
    bad = []
    for i, r0 in enumerate(res.y.values):
        for j, b0 in enumerate(res.x.values):
            v = int(res.reduced_verdict[i, j])
            if v == -2:
                continue
            ref = _brute(m, (b0, r0), "quasi-static", 40.0, b, 1e-8)
            if ref != v and not _near_boundary(res.reduced_verdict, i, j):
                bad.append((i, j, v, ref))
    assert not bad, bad


def test_full_verdicts_equal_brute_force_and_disagreement_map():
    res = basin(None, "beta:-0.05:0.05:4", "r:-0.16:0.16:4", execution=SERIAL.replace(chunk=16))
    assert set(np.unique(res.full_verdict)) <= {0, -1, -2}
    m = SingleTrack(paper())
    b = res.settings["bounds"]
    for i, r0 in enumerate(res.y.values):
        for j, b0 in enumerate(res.x.values):
            v = int(res.full_verdict[i, j])
            if v != -2 and not _near_boundary(res.full_verdict, i, j):
                assert _brute(m, (b0, r0), "characteristics", 40.0, b, 1e-7) == v, (i, j, v)
    np.testing.assert_array_equal(res.disagreement, res.full_verdict != res.reduced_verdict)
    d = res.to_dict()
    assert d["areas"]["full"][0] == pytest.approx(np.sum(res.cell_weights()[res.full_verdict == 0]))


def test_seeded_refinement_equals_every_cell_run():
    """The full model's verdicts with the refinement seeded by the reduced basin equal a run that
    simulates every cell, except at most one cell from the boundary."""
    kw = dict(execution=SERIAL.replace(chunk=64), t_end=12.0)
    grid = ("beta:-0.07:0.07:8", "r:-0.28:0.28:8")
    ref = basin(None, *grid, models="full", refine=0, **kw)
    res = basin(None, *grid, refine=2, **kw)
    assert res.full_inferred.any() and not res.full_inferred.all()
    assert np.any(ref.full_verdict == 0) and np.any(ref.full_verdict == -1)
    bad = [(i, j) for i, j in np.argwhere(res.full_verdict != ref.full_verdict)
           if not _near_boundary(ref.full_verdict, i, j)]
    assert not bad, (bad, res.full_verdict, ref.full_verdict)


def test_ray_k_star_and_basin_cells_on_the_right_side():
    """X0 = k (0.03, -0.25), z0 = k (0.027, 0.033): converged below k*, not above."""
    ks = {m: ray_threshold(None, model=m, tol=2e-3) for m in ("reduced", "full")}
    for r in ks.values():
        assert 0.05 < r["k_star"] < 1.0, r
    k = np.array([0.2, 0.3, 0.45, 0.6])
    for m, r in ks.items():
        kstar = r["k_star"]
        for kk in k:
            v = basin(None, f"beta:{0.03 * kk}:{0.03 * kk + 1e-3}:2", f"r:{-0.25 * kk}:{-0.25 * kk + 1e-3}:2",
                      models=m, z0="scaled", t_end=40.0, execution=SERIAL)
            cell = (v.full_verdict if m == "full" else v.reduced_verdict)[0, 0]
            if kk < 0.95 * kstar:
                assert cell == 0, (m, kk, kstar)
            elif kk > 1.05 * kstar:
                assert cell != 0, (m, kk, kstar)


def test_closed_loop_basin_covers_the_open_loop_one(reduced_ref):
    """The paper's gain with 0.02 s delay and |δ1| ≤ 10°: every cell of the grid converges."""
    g = [[2.038, -0.458], [0.0, 0.0]]
    cl = basin(None, XB, YR, models="reduced", gain=g, delay=0.02, saturation=np.deg2rad(10), execution=SERIAL)
    assert cl.attractors[0]["type"] == "closed-loop target"
    assert np.all(cl.reduced_verdict == 0)
    assert np.any(reduced_ref.reduced_verdict == -1) and cl.area("reduced") > reduced_ref.area("reduced")


def test_basin_nc_round_trip(tmp_path, reduced_ref):
    res = basin(None, XB, YR, models="reduced", execution=SERIAL.replace(chunk=8, out=tmp_path))
    ds = load_basin(tmp_path / "basin.nc")
    np.testing.assert_array_equal(ds["reduced_verdict"].values, reduced_ref.reduced_verdict)
    assert ds["beta"].attrs["units"] == "rad" and ds["r"].attrs["units"] == "rad/s"
    assert set(np.unique(ds["reduced_verdict_name"].values)) <= {"converged:0", "diverged", "undecided"}
    again = basin(None, XB, YR, models="reduced", execution=SERIAL.replace(chunk=8, out=tmp_path))
    assert again.chunks_resumed == res.chunks_total and again.chunks_computed == 0
    _same(res, again)


@pytest.mark.parametrize("kw, match", [
    (dict(x="beta:0.1:-0.1:10"), "LO < HI"),
    (dict(x="beta:0.1:0.1:10"), "LO < HI"),
    (dict(x="vx:10:20:5"), "not a state"),
    (dict(x="r:-1:1:5", y="r:-1:1:5"), "other state"),
    (dict(t_end=0.0), "t_end"),
    (dict(t_end=-1.0), "t_end"),
    (dict(z0="hot"), "z0"),
    (dict(models=("full", "mid")), "models"),
])
def test_bad_input_is_a_clear_error(kw, match):
    args = {"x": XB, "y": YR, **kw}
    with pytest.raises(ConfigError, match=match):
        basin(None, args.pop("x"), args.pop("y"), execution=SERIAL, **args)


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), str(HERE), env.get("PYTHONPATH", "")])
    return env


def test_resume_after_sigkill(tmp_path, reduced_ref):
    out = tmp_path / "basin"
    code = (f"import sys; sys.path[:0] = [{str(ROOT / 'src')!r}, {str(ROOT)!r}]\n"
            "from tests.test_basin import slow_task, XB, YR\n"
            "from singletrack.batch import ExecutionOptions\n"
            "from singletrack.regional import basin\n"
            f"ex = ExecutionOptions(scheduler='serial', chunk=4, out={str(out)!r})\n"
            "basin(None, XB, YR, models='reduced', execution=ex, task=slow_task)\n")
    env = _env()
    env["SLOW_TASK_S"] = "0.2"  # 16 chunks, ~3 s in all
    done = kill_after_checkpoints(code, env, out / "checkpoints", 4, 120, "basin")
    assert 4 <= len(done) < 16, len(done)
    mtimes = {p.name: p.stat().st_mtime_ns for p in done}
    assert not (out / "basin.nc").exists()
    res = basin(None, XB, YR, models="reduced", execution=SERIAL.replace(chunk=4, out=out))
    assert res.chunks_resumed == len(done) and res.chunks_computed == 16 - len(done)
    assert {p.name: p.stat().st_mtime_ns for p in done} == mtimes  # finished chunks are not rewritten
    _same(reduced_ref, res)
    assert f"resumed {len(done)} of 16 chunks" in (out / "basin.log").read_text()


@pytest.fixture
def bare_cluster(tmp_path):
    from .test_charts import _CliCluster

    c = _CliCluster(tmp_path, nanny=False)
    try:
        yield c
    finally:
        c.close()


@pytest.mark.xdist_group("dask")  # starts a Dask cluster: one at a time (tests/conftest.py)
def test_killed_worker_loses_no_cell(tmp_path, bare_cluster, reduced_ref):
    c = bare_cluster
    pids = c.client.run(os.getpid)
    victim = c.workers[0]
    addr = next(a for a, pid in pids.items() if pid == victim.pid)
    c.client.run(lambda: os.environ.__setitem__("SLOW_TASK_S", "0.2"))
    box = {}

    def run():
        try:
            box["res"] = basin(None, XB, YR, models="reduced", task=slow_task,
                               execution=ExecutionOptions(scheduler=c.client, chunk=4, out=tmp_path))
        except BaseException as e:  # noqa: BLE001 - re-raised below
            box["err"] = e

    t = threading.Thread(target=run)
    t.start()
    kill_busy_worker(c.client, victim, addr, t, tmp_path / "checkpoints", 3, 120, 120)
    if "err" in box:
        raise box["err"]
    res = box["res"]
    assert res.chunks_computed == 16 and res.status >= 0
    _same(reduced_ref, res)


def test_cli_basin_writes_files_and_json(tmp_path):
    import json

    from click.testing import CliRunner

    from singletrack.cli import main

    out = tmp_path / "b"
    r = CliRunner().invoke(main, ["basin", "--x", "beta:-0.06:0.06:6", "--y", "r:-0.2:0.2:5", "--models", "reduced",
                                  "--serial", "--no-progress", "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["cells"] == 30 and set(d["counts"]) == {"reduced"}
    assert (out / "basin.nc").is_file() and (out / "basin.png").stat().st_size > 5_000
    for args, what in ((["--x", "beta:0.1:-0.1:5"], "LO < HI"), (["--y", "m:1000:1200:5"], "not a state"),
                       (["--t-end", "0"], "t_end"), (["--z0", "warm"], "--z0")):
        r = CliRunner().invoke(main, ["basin", "--models", "reduced", "--serial", "--out", str(out), *args])
        assert r.exit_code == 2 and what in r.output and "Traceback" not in r.output, r.output


def test_warm_is_deprecated_and_no_import_thread_runs(tmp_path, monkeypatch):
    """``basin(warm=...)`` warns and is ignored: no background thread imports anything while the
    reduced pass runs (the old importer raced matplotlib.use on a half-imported pyplot)."""
    started = []
    real_start = threading.Thread.start

    def spy_start(self):
        started.append(self.name)
        return real_start(self)

    monkeypatch.setattr(threading.Thread, "start", spy_start)
    with pytest.warns(DeprecationWarning, match="warm"):
        res = basin(None, "beta:-0.06:0.06:4", "r:-0.2:0.2:4", models="reduced", warm=("some.figure.module",),
                    execution=SERIAL.replace(out=tmp_path / "b"))
    assert res.status >= 0 and (tmp_path / "b" / "basin.nc").is_file()
    assert started == [], started
    import singletrack
    assert not (Path(singletrack.__file__).parent / "_warm.py").exists()


def test_deprecated_execution_keywords_still_work(reduced_ref):
    with pytest.warns(DeprecationWarning, match=r"basin\(\): the keywords scheduler=, chunk= are deprecated"):
        res = basin(None, XB, YR, models="reduced", scheduler="serial", chunk=8)
    _same(reduced_ref, res)
    with pytest.raises(TypeError, match="not both"):
        basin(None, XB, YR, models="reduced", execution=SERIAL, chunk=8)
    with pytest.raises(TypeError, match="unexpected keyword argument 'chunks'"):
        basin(None, XB, YR, models="reduced", chunks=8)


def test_area_of_a_model_not_run_is_an_error(reduced_ref):
    with pytest.raises(ValueError, match="the full model was not run"):
        reduced_ref.area("full")
    with pytest.raises(ValueError, match="'full' or 'reduced'"):
        reduced_ref.area("mid")
    with pytest.raises(ValueError, match="attractor = 3"):
        reduced_ref.area("reduced", 3)
    assert reduced_ref.area("reduced") == np.sum(reduced_ref.cell_weights()[reduced_ref.reduced_verdict == 0]) > 0
    assert set(reduced_ref.to_dict()["areas"]) == {"reduced"}


def test_result_protocol_save_and_load(tmp_path, reduced_ref):
    import xarray as xr

    from singletrack.protocol import ATTR_CONFIG, ATTR_KIND, ATTR_VERSION

    path = reduced_ref.save(tmp_path / "b")  # no suffix: .nc appended
    assert path == tmp_path / "b.nc" and path.is_file() and not (tmp_path / "b").exists()
    ds = xr.load_dataset(path)
    assert ds.attrs[ATTR_KIND] == "BasinResult" and ds.attrs[ATTR_VERSION] and "[vehicle]" in ds.attrs[ATTR_CONFIG]
    back = BasinResult.load(tmp_path / "b")
    _same(reduced_ref, back)
    np.testing.assert_array_equal(back.reduced_time, reduced_ref.reduced_time)
    assert (back.x, back.y, back.basin_key, back.status, back.message) == (
        reduced_ref.x, reduced_ref.y, reduced_ref.basin_key, reduced_ref.status, reduced_ref.message)
    assert (back.chunks_total, back.execution) == (reduced_ref.chunks_total, "serial")
    assert back.area("reduced") == reduced_ref.area("reduced")
    # the file as before the protocol, for one release
    with pytest.warns(DeprecationWarning, match="legacy"):
        old = reduced_ref.save(tmp_path / "old", legacy=True)
    assert old == tmp_path / "old"
    attrs = xr.load_dataset(old).attrs
    assert "version" in attrs and "config" in attrs and ATTR_KIND not in attrs and ATTR_CONFIG not in attrs


def test_cli_basin_small_grid_fresh_process(tmp_path):
    """A reduced pass shorter than the import warm-up (8 × 8) still writes its figure: the race of
    a half-imported pyplot, seen once in a fresh process, is gone."""
    import subprocess
    import sys
    from pathlib import Path

    exe = Path(sys.executable).parent / "singletrack"
    out = tmp_path / "b"
    p = subprocess.run([str(exe), "basin", "--x", "beta:-0.08:0.08:8", "--y", "r:-0.3:0.3:8", "--models",
                        "reduced", "--no-progress", "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert (out / "basin.png").stat().st_size > 5_000


def test_a_fully_converged_box_reports_its_own_area():
    """The grid's points sit on the box's edges: with the trapezoid weights a box that converges
    everywhere has exactly the box's area (counting N×N cells of (hi − lo)/(N − 1) gave (N/(N − 1))² of it)."""
    import singletrack as st

    b = st.basin(None, "beta:-0.004:0.004:5", "r:-0.01:0.01:4", models="reduced", t_end=10.0,
                 execution=st.ExecutionOptions(scheduler="serial", progress=False))
    assert np.all(b.reduced_verdict == 0)
    assert b.area("reduced") == pytest.approx(0.008 * 0.02, rel=1e-12)
    assert b.cell_weights().sum() == pytest.approx(0.008 * 0.02, rel=1e-12)


def test_counts_say_which_full_cells_were_simulated_and_which_inferred():
    import singletrack as st

    b = st.basin(None, "beta:-0.07:0.07:8", "r:-0.28:0.28:8", t_end=12.0, refine=2,
                 execution=st.ExecutionOptions(scheduler="serial", progress=False, chunk=64))
    c = b.counts()["full"]
    inferred = int(np.sum(b.full_inferred))
    assert 0 < inferred < 64
    assert c["inferred"]["cells"] == inferred and c["simulated"]["cells"] == 64 - inferred
    for k in ("converged", "diverged", "undecided", "failed"):
        assert c["simulated"][k] + c["inferred"][k] == c[k]
    assert c["inferred"]["converged"] == int(np.sum((b.full_verdict >= 0) & b.full_inferred))


def test_basin_command_reports_a_fully_converged_box_s_own_area(tmp_path):
    """Seen from outside: the command's ``areas`` of a box that converges everywhere was
    N_x N_y/((N_x − 1)(N_y − 1)) times its area (here 5 · 4/(4 · 3): 2.667e-4 for 1.6e-4)."""
    import json

    from click.testing import CliRunner

    from singletrack.cli import main

    r = CliRunner().invoke(main, ["basin", "--x", "beta:-0.004:0.004:5", "--y", "r:-0.01:0.01:4", "--models",
                                  "reduced", "--t-end", "10", "--serial", "--no-plot", "--no-progress", "--json",
                                  "--out", str(tmp_path)])
    d = json.loads(r.stdout)
    assert d["counts"]["reduced"]["converged"] == 20
    assert d["areas"]["reduced"][0] == pytest.approx(0.008 * 0.02, rel=1e-12)
