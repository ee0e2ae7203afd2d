"""The batch engine (singletrack.batch): options, chunk keys, checkpoints, the engine, the collector.

A toy job (a grid of x + 10 y, a pure task defined here) exercises the engine without any
physics; the charts and basins that run on it are tested in their own files.
"""

from __future__ import annotations

import math
import socket
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from singletrack.batch import (
    BatchError,
    BatchLog,
    Chunk,
    ChunkRun,
    Collector,
    Engine,
    ExecutionOptions,
    auto_mode,
    execution_options,
    job_key,
    plan_chunks,
    read_checkpoint,
    run_chunks,
    write_checkpoint,
)
from singletrack.errors import ConfigError

HERE = Path(__file__).resolve()
FIELDS = {"value": (float, math.nan), "status": (np.int32, 0)}


@dataclass(frozen=True)
class Axis:
    key: str
    values: np.ndarray

    @property
    def n(self) -> int:
        return int(self.values.size)


@dataclass(frozen=True)
class ToySpec:
    """The shape of a job's spec (:class:`singletrack.batch.GridSpec`)."""

    x: Axis
    y: Axis
    settings: dict
    resolved: dict
    cell: object = None
    cells: tuple | None = None

    @property
    def size(self) -> int:
        return len(self.cells) if self.cells is not None else self.x.n * self.y.n

    def indices(self, start, stop):
        return np.arange(start, stop) if self.cells is None else np.asarray(self.cells[start:stop])


def toy_task(spec, start, stop):
    """value = x + 10 y at each cell; a cell with x < 0 "raises" (status -90, counted in ``raised``)."""
    with ChunkRun() as run:
        idx = spec.indices(start, stop)
        x, y = spec.x.values[idx % spec.x.n], spec.y.values[idx // spec.x.n]
        res = {"value": x + 10.0 * y, "status": np.where(x < 0, -90, 0).astype(np.int32),
               "message": np.where(x < 0, 1, 0).astype(np.int32), "messages": ["", "negative x"],
               "raised": int(np.sum(x < 0))}
        return run.stamp(res)


def _spec(nx=5, ny=4, settings=None, lo=0.0):
    return ToySpec(x=Axis("a", np.linspace(lo, 1.0, nx)), y=Axis("b", np.arange(float(ny))),
                   settings=settings or {"k": 1}, resolved={"vehicle": {"vx": 50.0}, "chart": {"x": "ignored"}},
                   cell=toy_task)


def _expected(spec):
    xs, ys = np.meshgrid(spec.x.values, spec.y.values)
    return (xs + 10.0 * ys).ravel()


# ------------------------------------------------------------------------------------------
# options
# ------------------------------------------------------------------------------------------


def test_options_defaults_paths_and_job_defaults(tmp_path):
    o = ExecutionOptions(out=str(tmp_path))
    assert o.out == tmp_path and o.checkpoint_folder == tmp_path / "checkpoints"
    assert o.file("x.log") == tmp_path / "x.log"
    assert ExecutionOptions().checkpoint_folder is None and ExecutionOptions().file("x.log") is None
    assert ExecutionOptions(out=tmp_path, checkpoint_dir=tmp_path / "k").checkpoint_folder == tmp_path / "k"
    d = ExecutionOptions(chunk=7).with_defaults(chunk=400, progress=True)
    assert (d.chunk, d.progress) == (7, True)
    assert ExecutionOptions(progress=False).with_defaults(progress=True).progress is False
    assert ExecutionOptions(scheduler=" local ").scheduler == "local"
    assert ExecutionOptions(auto_parallel_s=math.inf).auto_parallel_s == math.inf
    assert ExecutionOptions(workers=np.int64(3)).workers == 3 and isinstance(ExecutionOptions(workers=3.0).workers, int)
    with pytest.raises(AttributeError):
        o.workers = 2  # frozen
    assert o.replace(workers=2).workers == 2


@pytest.mark.parametrize("kw, words", [
    (dict(workers=0), ["`workers` = 0", "≥ 1"]),
    (dict(workers=1.5), ["`workers` = 1.5", "integer"]),
    (dict(chunk=0), ["`chunk` = 0"]),
    (dict(chunk="10"), ["`chunk` = '10'"]),
    (dict(retries=-1), ["`retries` = -1"]),
    (dict(connect_timeout=0), ["`connect_timeout` = 0"]),
    (dict(auto_parallel_s=-1.0), ["`auto_parallel_s` = -1.0"]),
    (dict(auto_parallel_s=math.nan), ["`auto_parallel_s`"]),
    (dict(resume="yes"), ["`resume` = 'yes'", "True or False"]),
    (dict(progress=1), ["`progress` = 1", "True or False"]),
    (dict(scheduler=3), ["`scheduler` = 3", '"serial", "local"']),
    (dict(scheduler=""), ["`scheduler` = ''"]),
    (dict(out=5), ["`out` = 5", "path"]),
    (dict(scheduler="local", scheduler_file="s.json"), ["`scheduler_file` = 's.json'", "scheduler = 'local'"]),
])
def test_bad_options_name_the_option_the_value_and_what_is_allowed(kw, words):
    with pytest.raises(ConfigError) as e:
        ExecutionOptions(**kw)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_a_client_is_a_scheduler():
    fake = SimpleNamespace(submit=lambda *a, **k: None, scheduler=SimpleNamespace(address="tcp://x:1"))
    assert ExecutionOptions(scheduler=fake).scheduler is fake


def _job(execution=None, **deprecated):
    """A job's entry point, as stability_chart calls execution_options."""
    return execution_options(execution, deprecated, "job")


def test_deprecated_keywords_build_the_options_and_name_the_caller():
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        o = _job(scheduler="serial", chunk=3)
    assert o == ExecutionOptions(scheduler="serial", chunk=3)
    assert len(w) == 1 and w[0].category is DeprecationWarning
    assert "job(): the keywords scheduler=, chunk= are deprecated" in str(w[0].message)
    assert Path(w[0].filename).resolve() == HERE  # stacklevel: the job's caller, this file
    assert _job() == ExecutionOptions()
    given = ExecutionOptions(workers=2)
    assert _job(given) is given
    with pytest.raises(TypeError, match="not both"):
        _job(given, chunk=3)
    with pytest.raises(TypeError, match="unexpected keyword argument 'chunks'"):
        _job(chunks=3)
    with pytest.raises(TypeError, match="must be a singletrack.batch.ExecutionOptions"):
        _job({"scheduler": "serial"})


# ------------------------------------------------------------------------------------------
# chunks, keys, checkpoints
# ------------------------------------------------------------------------------------------


def test_chunks_cover_the_grid_and_keys_follow_the_inputs():
    spec = _spec()
    chunks = plan_chunks(spec, 6)
    assert [(c.index, c.start, c.stop) for c in chunks] == [(0, 0, 6), (1, 6, 12), (2, 12, 18), (3, 18, 20)]
    assert chunks[-1].size == 2 and len({c.key for c in chunks}) == 4
    assert plan_chunks(spec, 6) == chunks  # deterministic
    assert plan_chunks(_spec(settings={"k": 2}), 6)[0].key != chunks[0].key  # settings
    assert plan_chunks(_spec(lo=0.5), 6)[0].key != chunks[0].key  # axis values
    other_chart = ToySpec(**{**spec.__dict__, "resolved": {**spec.resolved, "chart": {"x": "else"}}})
    assert plan_chunks(other_chart, 6) == chunks  # the run-description section is not keyed
    other_cfg = ToySpec(**{**spec.__dict__, "resolved": {"vehicle": {"vx": 40.0}}})
    assert plan_chunks(other_cfg, 6)[0].key != chunks[0].key
    assert job_key([c.key for c in chunks]) != job_key([c.key for c in chunks[::-1]])
    assert len(job_key([c.key for c in chunks])) == 16


def test_checkpoint_round_trip_and_damaged_files(tmp_path):
    spec = _spec()
    ck = plan_chunks(spec, 6)[1]
    res = toy_task(spec, ck.start, ck.stop)
    path = write_checkpoint(tmp_path, ck, res, ("value", "status", "message"))
    assert path == tmp_path / f"chunk-{ck.key}.npz" and not list(tmp_path.glob(".*.tmp"))
    back = read_checkpoint(tmp_path, ck, ("value", "status", "message"))
    np.testing.assert_array_equal(back["value"], res["value"])
    assert (back["messages"], back["pid"], back["raised"]) == (res["messages"], res["pid"], 0)
    assert read_checkpoint(tmp_path, plan_chunks(spec, 6)[0], ("value",)) is None  # none written
    wrong = Chunk(ck.index, ck.start, ck.stop + 1, ck.key)  # same file, another size
    with pytest.warns(RuntimeWarning, match="unreadable") as w:
        assert read_checkpoint(tmp_path, wrong, ("value",)) is None
    assert Path(w[0].filename).resolve() == HERE  # the warning names the caller outside the package
    path.write_bytes(path.read_bytes()[:50])
    with pytest.warns(RuntimeWarning, match="unreadable"):
        assert read_checkpoint(tmp_path, ck, ("value",)) is None


def test_chunk_run_stamps_where_and_how_long():
    import os

    res = toy_task(_spec(), 0, 3)
    assert res["pid"] == os.getpid() and res["host"] == socket.gethostname()
    assert res["seconds"] >= 0 and res["cpu_seconds"] >= 0 and "omp_num_threads" in res


# ------------------------------------------------------------------------------------------
# the engine
# ------------------------------------------------------------------------------------------


def test_serial_and_the_auto_choices():
    spec = _spec()
    chunks = plan_chunks(spec, 5)
    got = []
    run = run_chunks(spec, chunks[:3], lambda ck, res: got.append(ck.index), toy_task,
                     ExecutionOptions(scheduler="serial"))
    assert got == [0, 1, 2] and run.labels == ("serial",) and set(run.timing) == {"run"}
    got.clear()
    run = run_chunks(spec, chunks[:3], lambda ck, res: got.append(ck.index), toy_task,
                     ExecutionOptions(auto_parallel_s=math.inf))
    assert got == [0, 1, 2] and run.labels == ("serial",)  # auto: the first chunk timed, the rest cheap
    for auto in ("serial", "local"):  # "local" with one chunk left stays here
        got.clear()
        run = run_chunks(spec, chunks[:1], lambda ck, res: got.append(ck.index), toy_task, auto=auto)
        assert got == [0] and run.labels == ("serial",)
    assert run_chunks(spec, [], got.append, toy_task).labels == ()
    with pytest.raises(ValueError, match="auto = 'never'"):
        run_chunks(spec, chunks, got.append, toy_task, auto="never")
    left = [SimpleNamespace(start=0, stop=100), SimpleNamespace(start=100, stop=200)]
    assert auto_mode(0.1, left, 2, 5.0) == "local"  # 20 s of serial work left
    assert auto_mode(0.01, left, 2, 5.0) == "serial"  # 2 s
    assert auto_mode(0.1, left, 1, 5.0) == "serial"  # one worker
    assert auto_mode(1.0, left[:1], 2, 5.0) == "serial"  # one chunk left


def test_unreachable_scheduler_is_a_batch_error_naming_it(tmp_path):
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    spec = _spec()
    with pytest.raises(BatchError, match=f"tcp://127.0.0.1:{port}"):
        run_chunks(spec, plan_chunks(spec, 5), lambda *a: None, toy_task,
                   ExecutionOptions(scheduler=f"tcp://127.0.0.1:{port}", connect_timeout=2))
    with pytest.raises(BatchError, match="no such file"):
        run_chunks(spec, plan_chunks(spec, 5), lambda *a: None, toy_task,
                   ExecutionOptions(scheduler_file=tmp_path / "missing.json", connect_timeout=2))
    # an engine that never needed a client closes without one
    Engine(ExecutionOptions(scheduler="serial")).close()


# ------------------------------------------------------------------------------------------
# the collector
# ------------------------------------------------------------------------------------------


def test_collector_fills_checkpoints_logs_and_resumes(tmp_path):
    spec = _spec(lo=-0.5)  # the first column has x < 0: those cells "raise"
    chunks = plan_chunks(spec, 5)
    log = BatchLog(tmp_path / "job.log", "singletrack.test")

    class Bar:
        n = 0

        def update(self, k):
            self.n += k

    bar = Bar()
    cells = Collector(spec.size, FIELDS, checkpoint_dir=tmp_path, log=log, bar=bar)
    with Engine(ExecutionOptions(scheduler="serial")) as engine:
        ex = cells.run_stage(engine, spec, chunks, toy_task)
    assert ex.labels == ("serial",) and cells.execution == "serial" and bar.n == spec.size
    np.testing.assert_array_equal(cells.arrays["value"], _expected(spec))
    neg = np.tile(spec.x.values < 0, spec.y.n)  # two columns
    assert (cells.messages[neg] == "negative x").all() and (cells.messages[~neg] == "").all()
    assert cells.raised == neg.sum() == 8 and (cells.arrays["status"][neg] == -90).all()
    assert cells.computed == [0, 1, 2, 3] and (cells.total, cells.resumed) == (4, 0)
    assert not list(tmp_path.glob("chunk-*.npz"))  # every chunk had a raising cell: none checkpointed
    text = (tmp_path / "job.log").read_text()
    assert text.count("computed chunk") == 4 and "2 cells raised, not checkpointed" in text

    spec = _spec()  # no raising cell
    chunks = plan_chunks(spec, 5)
    cells = Collector(spec.size, FIELDS, checkpoint_dir=tmp_path, log=log)
    with Engine(ExecutionOptions(scheduler="serial")) as engine:
        cells.run_stage(engine, spec, chunks, toy_task)
    assert len(list(tmp_path.glob("chunk-*.npz"))) == 4 and cells.raised == 0
    again = Collector(spec.size, FIELDS, checkpoint_dir=tmp_path, log=log)
    assert again.read_back(chunks) == [] and (again.total, again.resumed) == (4, 4)
    np.testing.assert_array_equal(again.arrays["value"], _expected(spec))
    assert again.execution == "checkpoints" and set(again.workers) == {0, 1, 2, 3}
    assert "resumed 4 of 4 chunks" in (tmp_path / "job.log").read_text()
    assert len(Collector(spec.size, FIELDS, checkpoint_dir=tmp_path).read_back(chunks, resume=False)) == 4


def test_collector_stages_land_on_their_cells(tmp_path):
    """A stage over a subset of cells fills only its cells and the arrays it names (a basin's stages)."""
    base = _spec()
    cells = Collector(base.size, FIELDS, log=BatchLog(tmp_path / "s.log"))
    subset = (3, 7, 11, 19)
    spec = ToySpec(**{**base.__dict__, "cells": subset, "settings": {"stage": "s1"}})
    cells.stage("s1", positions=spec.indices, names=["value"], messages=False)
    with Engine(ExecutionOptions(scheduler="serial")) as engine:
        cells.run_stage(engine, spec, plan_chunks(spec, 3), toy_task)
    v = cells.arrays["value"]
    np.testing.assert_array_equal(v[list(subset)], _expected(base)[list(subset)])
    assert np.isnan(np.delete(v, subset)).all() and (cells.arrays["status"] == 0).all()
    assert "computed chunk 0 of stage s1 (cells 0-2" in (tmp_path / "s.log").read_text()
