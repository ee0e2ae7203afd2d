"""The observer chart on the batch engine (charts.observer on singletrack.batch).

Mirrors the resume-after-SIGKILL test of tests/test_charts.py with a toy cell (fast), checks the
real cells against `observer_cell` called directly, a local cluster against serial, the result
object (protocol save and load, the dataset it returns), and the CLI.
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from singletrack.batch import ExecutionOptions
from singletrack.charts.observer import ObserverChartResult, observer_cell, observer_chart
from singletrack.errors import ConfigError
from singletrack.params import paper

from .helpers import kill_after_checkpoints

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BIN = Path(sys.executable).parent
VX = [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
Y = [5.0, 10.0, 20.0, 40.0, 80.0]
CALLS = {"n": 0}
#: in this process, 2 cells per chunk
SERIAL = ExecutionOptions(scheduler="serial", chunk=2)


def toy_cell(params, y_value, *, kind, outputs, controller_poles, delay, tol):
    """A cheap cell: a known function of (v_x, y), slowed by $OBS_SLOW_CELL_S."""
    CALLS["n"] += 1
    time.sleep(float(os.environ.get("OBS_SLOW_CELL_S", "0")))
    vx = params.vehicle.vx
    return {"max_real": -y_value / vx, "max_imag": vx * 1e-3, "verdict": "stable",
            "separation_max_real": float(controller_poles[0]), "status": 0, "message": f"vx={vx:g}"}


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), str(HERE), env.get("PYTHONPATH", "")])
    env.update({"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"})
    return env


@pytest.fixture(scope="module")
def reference():
    return observer_chart(paper(), VX, Y, cell=toy_cell, execution=SERIAL)


def _same(a, b):
    """Cell-for-cell equality of two observer charts (results or datasets)."""
    a, b = (r.to_xarray() if isinstance(r, ObserverChartResult) else r for r in (a, b))
    for k in ("max_real", "max_imag", "separation_max_real", "verdict", "status", "message"):
        np.testing.assert_array_equal(a[k].values, b[k].values)


def test_toy_cells_land_where_they_belong(reference):
    vx, y = np.meshgrid(VX, Y)
    np.testing.assert_array_equal(reference.max_real, -y / vx)
    assert reference.chunks_total == 15 and reference.execution == "serial"
    assert (reference.status, reference.success) == (0, True)
    ds = reference.to_xarray()  # the dataset observer_chart returned before the result object
    np.testing.assert_array_equal(ds["max_real"].values, -y / vx)
    assert ds["max_real"].dims == ("y", "vx") and ds.attrs["chunks_total"] == 15
    assert ds["y"].attrs["long_name"] == "observer pole scale ρ [1/s]" and ds.attrs["outputs"] == "r"


def test_result_protocol_save_and_load(tmp_path, reference):
    from singletrack.protocol import ATTR_KIND, GriddedResult

    assert isinstance(reference, GriddedResult)
    path = reference.save(tmp_path / "oc")
    assert path == tmp_path / "oc.nc" and xr.load_dataset(path).attrs[ATTR_KIND] == "ObserverChartResult"
    back = ObserverChartResult.load(path)
    _same(reference, back)
    np.testing.assert_array_equal(back.vx, reference.vx)
    assert (back.kind, back.outputs, back.controller_poles, back.delay, back.tol, back.chart_key) == (
        "poles", ("r",), (-10.0, -15.0), 0.0, 1e-6, reference.chart_key)
    assert (back.status, back.message, back.chunks_total, back.execution) == (
        reference.status, reference.message, 15, "serial")
    assert reference.to_dict()["cells"] == 30 and json.loads(json.dumps(reference.to_dict()))["unstable"] == 0


def test_deprecated_execution_keywords_build_the_options(reference):
    with pytest.warns(DeprecationWarning, match=r"observer_chart\(\): the keywords scheduler=, chunk="):
        res = observer_chart(paper(), VX, Y, cell=toy_cell, scheduler="serial", chunk=2)
    _same(reference, res)
    assert res.chart_key == reference.chart_key
    with pytest.raises(ConfigError, match="`chunk` = 0"):
        observer_chart(paper(), VX, Y, cell=toy_cell, execution=ExecutionOptions(chunk=0))


def test_resume_after_sigkill(tmp_path, reference):
    """Kill the chart mid-way with SIGKILL; the rerun recomputes only the missing chunks."""
    out = tmp_path / "oc"
    code = (f"import sys; sys.path[:0] = [{str(ROOT / 'src')!r}, {str(HERE)!r}]\n"
            f"from {__name__} import toy_cell, VX, Y\n"
            "from singletrack.batch import ExecutionOptions\n"
            "from singletrack.charts.observer import observer_chart\n"
            "from singletrack.params import paper\n"
            f"ex = ExecutionOptions(scheduler='serial', chunk=2, out={str(out)!r})\n"
            "observer_chart(paper(), VX, Y, cell=toy_cell, execution=ex)\n")
    env = _env()
    env["OBS_SLOW_CELL_S"] = "0.05"  # 0.1 s per chunk, 1.5 s in all
    done = kill_after_checkpoints(code, env, out / "checkpoints", 4, 60, "chart")
    assert 4 <= len(done) < 15, len(done)
    mtimes = {p.name: p.stat().st_mtime_ns for p in done}
    assert not (out / "chart.nc").exists()

    CALLS["n"] = 0
    res = observer_chart(paper(), VX, Y, cell=toy_cell, execution=SERIAL.replace(out=out))
    assert res.chunks_resumed == len(done)
    assert res.chunks_computed == 15 - len(done)
    assert CALLS["n"] == 30 - 2 * len(done)  # no finished chunk was recomputed
    assert {p.name: p.stat().st_mtime_ns for p in done} == mtimes  # nor rewritten
    _same(reference, res)
    _same(reference, xr.load_dataset(out / "chart.nc"))
    assert f"resumed {len(done)} of 15 chunks" in (out / "chart.log").read_text()
    # another design is another chart: nothing is reused
    other = observer_chart(paper(), VX, Y, cell=toy_cell, delay=0.01, execution=SERIAL.replace(out=out))
    assert other.chunks_resumed == 0


@pytest.mark.xdist_group("dask")  # starts a Dask cluster: one at a time (tests/conftest.py)
def test_local_cluster_equals_serial(tmp_path, reference, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", _env()["PYTHONPATH"])  # the workers import this module
    res = observer_chart(paper(), VX, Y, cell=toy_cell,
                         execution=ExecutionOptions(scheduler="local", workers=2, chunk=5, out=tmp_path))
    assert res.execution == "local dask (2 workers)"
    _same(reference, res)


def test_real_cells_are_observer_cell():
    res = observer_chart(paper(), [20.0, 50.0], [20.0], execution=SERIAL.replace(chunk=1))
    for j, v in enumerate((20.0, 50.0)):
        c = observer_cell(paper().with_vx(v), 20.0)
        assert res.max_real[0, j] == c["max_real"] and res.cell_status[0, j] == c["status"] == 0
        assert res.cell_message[0, j] == c["message"] == "certified (compiled route)"
        assert res.separation_max_real[0, j] == pytest.approx(-10.0, rel=1e-9)  # the controller poles


def _cli(args):
    return subprocess.run([str(BIN / "singletrack"), *args], env=_env(), capture_output=True, text=True, timeout=300)


def test_cli_observer_chart_writes_and_resumes(tmp_path):
    out = tmp_path / "c"
    args = ["observer-chart", "--vx", "50:50:1", "--y", "20:20:1", "--out", str(out), "--serial", "--chunk", "1",
            "--json"]
    r = _cli(args)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["cells"] == 1 and d["chunks_computed"] == 1 and d["cells_failed"] == 0
    assert (out / "chart.nc").is_file() and (out / "chart.png").stat().st_size > 10_000
    r2 = _cli([*args, "--no-plot"])
    d2 = json.loads(r2.stdout)
    assert (d2["chunks_computed"], d2["chunks_resumed"]) == (0, 1)
    assert d2["max_real"] == d["max_real"]


def test_cli_observer_chart_bad_input():
    r = _cli(["observer-chart", "--vx", "60:1:5", "--serial", "--no-plot"])
    assert r.returncode == 2 and "--vx" in r.stderr and "Traceback" not in r.stderr
    r = _cli(["observer-chart", "--vx", "1:60:2", "--y", "-5:5:2", "--serial", "--no-plot"])
    assert r.returncode == 2 and "ρ > 0" in r.stderr and "Traceback" not in r.stderr


def test_the_chart_figure_title_states_the_configs_controller_and_its_delay(tmp_path, monkeypatch):
    """``observer-chart``'s figure named its own poles (−10, −15) and left the delay out of its title. The
    figure the command draws is read back through the plotting function it calls (the same on 1bf5f6e)."""
    from click.testing import CliRunner

    import singletrack.plotting.observer as po
    from singletrack.cli import main

    drawn = []
    original = po.plot_observer_chart

    def kept(*args, **kwargs):
        fig = original(*args, **kwargs)
        fig.savefig = lambda *a, **k: None   # the title is what is read: no PNG to render
        drawn.append(fig)
        return fig

    monkeypatch.setattr(po, "plot_observer_chart", kept)
    r = CliRunner().invoke(main, ["observer-chart", "--vx", "20:20:1", "--y", "10:10:1", "--serial", "--no-progress",
                                  "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    (fig,) = drawn
    title = " ".join(" ".join(ax.get_title() for ax in fig.axes).split())
    assert "δ_U = 0.02 s" in title and "config's controller" in title, title
