"""Chunk keys and checkpoints: finished chunks written atomically and found again by key.

With ``out`` (or ``checkpoint_dir``) every finished chunk is written atomically (temporary file
+ :func:`os.replace`) to ``checkpoints/chunk-<key>.npz``. The key is the SHA-256 of the resolved
config (chart section excluded), the cell function's name, the kernel settings, the package
version and the axis values of the chunk's cells. A run finds its finished chunks by key and
recomputes none of them; ``ChartResult.chunks_computed`` / ``chunks_resumed`` and the log
``chart.log`` in the output folder say which chunks were computed and which were read back.
A chunk in which a cell function *raised* is not checkpointed, so it is retried next time.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..version import __version__
from .tasks import _ARRAYS, ChartSpec, _cell_name


@dataclass(frozen=True)
class _Chunk:
    index: int
    start: int
    stop: int
    key: str


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return repr(o)


def _chart_identity(spec: ChartSpec) -> dict:
    resolved = {k: v for k, v in spec.resolved.items() if k != "chart"}
    return {"config": resolved, "cell": _cell_name(spec.cell), "settings": spec.settings,
            "version": __version__, "x": spec.x.key, "y": spec.y.key}


def _chunks(spec: ChartSpec, chunk: int) -> list[_Chunk]:
    ident = json.dumps(_chart_identity(spec), sort_keys=True, default=_json_default).encode()
    base = hashlib.sha256(ident)
    xs, ys = spec.x.values, spec.y.values
    nx = spec.x.n
    out = []
    for i, start in enumerate(range(0, spec.size, chunk)):
        stop = min(start + chunk, spec.size)
        idx = np.arange(start, stop)
        h = base.copy()
        h.update(np.ascontiguousarray(xs[idx % nx]).tobytes())
        h.update(np.ascontiguousarray(ys[idx // nx]).tobytes())
        out.append(_Chunk(i, start, stop, h.hexdigest()[:32]))
    return out


def _ckpt_path(folder: Path, ck: _Chunk) -> Path:
    return folder / f"chunk-{ck.key}.npz"


def _write_checkpoint(folder: Path, ck: _Chunk, res: dict, names: tuple = _ARRAYS) -> Path:
    """Write a chunk atomically: a temporary file in the same folder, then :func:`os.replace`.

    ``names`` are the per-cell arrays of ``res`` to keep (default: a chart's).
    """
    final = _ckpt_path(folder, ck)
    tmp = folder / f".{final.name}.{os.getpid()}.tmp"
    arrays = {k: res[k] for k in names}
    meta = {"key": ck.key, "start": ck.start, "stop": ck.stop, "messages": res["messages"],
            "pid": res["pid"], "host": res["host"], "seconds": res["seconds"],
            "omp_num_threads": res["omp_num_threads"], "version": __version__}
    with open(tmp, "wb") as f:
        np.savez(f, meta=np.array(json.dumps(meta)), **arrays)
    # atomic against a killed process (the case resume handles); no fsync: after an OS crash a
    # damaged file fails the read-back checks and is recomputed
    os.replace(tmp, final)
    return final


def _read_checkpoint(folder: Path, ck: _Chunk, stacklevel: int = 3, names: tuple = _ARRAYS) -> dict | None:
    """A chunk's result read back from its checkpoint; None if there is none or it is damaged.

    A damaged file (wrong key or size, truncated, unreadable) warns with a
    :class:`RuntimeWarning` (``stacklevel`` as in :func:`warnings.warn`) and gives None.
    """
    path = _ckpt_path(folder, ck)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            res = {k: np.array(z[k]) for k in names}
        m = ck.stop - ck.start
        if meta["key"] != ck.key or meta["start"] != ck.start or any(len(res[k]) != m for k in names):
            raise ValueError("its key or size does not match")
    except Exception as e:  # noqa: BLE001 - a damaged checkpoint is recomputed, said as such
        warnings.warn(f"checkpoint {path} is unreadable ({e}); recomputing that chunk", RuntimeWarning,
                      stacklevel=stacklevel)
        return None
    res.update({k: meta[k] for k in ("messages", "pid", "host", "seconds", "omp_num_threads")})
    res["raised"] = 0
    return res
