"""The unit of work of a chart: its pure description, the cells' parameters, one chunk.

The grid (flattened row-major, y slow) is cut into chunks by the batch engine
(:func:`singletrack.batch.plan_chunks`); :func:`compute_chunk` evaluates one chunk from a
:class:`ChartSpec` and is the Dask task, a pure function of its arguments, run inside
:class:`singletrack.batch.ChunkRun` (BLAS pinned to one thread, where and how long it ran).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from ..batch import ChunkRun
from ..reduced import critical_speed
from ..spectra.verdicts import VERDICT_CODES, VERDICTS
from .axes import Axis
from .setters import _apply, _replace
from .understeer import _other_params, _rear_for_index, _stiffness0, index_rows

__all__ = ["ChartSpec", "CELL_RAISED", "CELL_UNREACHABLE", "CHUNK_FIELDS", "cell_params", "compute_chunk"]

#: Code of the verdict ``unresolved`` (:data:`~singletrack.spectra.verdicts.VERDICT_CODES`).
_UNRESOLVED = VERDICT_CODES["unresolved"]

#: Per-cell arrays of a chunk's result besides ``message`` (and of a checkpoint): name -> (dtype, fill)
CHUNK_FIELDS = {"max_real": (float, math.nan), "max_imag": (float, math.nan), "ratio_tau_z_tau_X": (float, math.nan),
                "critical_speed": (float, math.nan), "verdict": (np.int8, _UNRESOLVED),
                "reduced_verdict": (np.int8, _UNRESOLVED), "status": (np.int32, 0)}

#: Cell status: the cell function raised (a bug, not numerical trouble); the chunk is not checkpointed.
CELL_RAISED = -90
#: Cell status: the requested understeer index needs σ0_2 ≤ 0 (or the root solve failed).
CELL_UNREACHABLE = -91

@dataclass(frozen=True)
class ChartSpec:
    """Everything a chunk needs: a pure description, sent to workers by value.

    Attributes
    ----------
    params : Params
        Base parameters (from the config).
    resolved : dict
        The resolved config (for keys built through the config loader).
    x, y : Axis
    kinds : tuple of str
        Setter kind of x and y.
    settings : dict
        Kernel settings ``gain`` (2×2 nested tuple or None), ``delay`` [s], ``n``, ``tol``.
    cell : callable
        The cell function.
    index_rows : tuple of _IndexRow
        For an ``understeer_index`` axis: C̃₁(0) and the affine law C̃₂(0)(σ0_2), one per value
        of the other axis (computed once by the driver with :func:`index_rows`).
    batch : callable, optional
        Batched variant of ``cell``, ``batch(params_list, *, gain, delay, n, tol) -> list of
        dict`` with the same results; a chunk calls it once per delay value and falls back to
        ``cell`` per cell if it raises.
    """

    params: Any
    resolved: dict
    x: Axis
    y: Axis
    kinds: tuple
    settings: dict
    cell: Callable
    index_rows: tuple = ()
    batch: Callable | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return (self.y.n, self.x.n)

    @property
    def size(self) -> int:
        return self.y.n * self.x.n


def cell_params(spec: ChartSpec, iy: Sequence[int], ix: Sequence[int]):
    """Parameters of cells ``(iy, ix)``: a pure function of the spec and the axis values.

    Returns
    -------
    list of (Params or None, delay, status, message, critical_speed)
        ``None`` with ``status = CELL_UNREACHABLE`` where the understeer index cannot be set.
    """

    xs, ys = spec.x.values, spec.y.values
    kx, ky = spec.kinds
    delay0 = float(spec.settings["delay"])
    out: list = [None] * len(iy)

    def delay_of(a, b):
        return float(xs[b]) if kx == "kernel" else float(ys[a]) if ky == "kernel" else delay0

    if "understeer_index" in spec.kinds:
        rows = spec.index_rows or index_rows(spec)
        iy, ix = np.asarray(iy), np.asarray(ix)
        ui_is_y = ky == "understeer_index"
        oth = ix if ui_is_y else iy
        ui = ys[iy] if ui_is_y else xs[ix]
        C1 = np.array([r.C1 for r in rows])[oth]
        p_of = {int(o): _other_params(spec, int(o)) for o in np.unique(oth)}
        ratio = np.array([p_of[int(o)].vehicle.l1 / p_of[int(o)].vehicle.l2 for o in oth])
        C2t = C1 * ratio / ui
        affine = np.array([r.affine for r in rows])[oth]
        s_a = np.array([r.s_a for r in rows])[oth]
        c_a = np.array([r.c_a for r in rows])[oth]
        slope = np.array([r.slope for r in rows])[oth]
        with np.errstate(divide="ignore", invalid="ignore"):
            sig = np.where(affine, s_a + (C2t - c_a) / np.where(affine, slope, 1.0), np.nan)
        msgs = [""] * len(iy)
        for j in np.nonzero(~affine)[0]:  # ε > 0: root solve to round-off
            sj, _, m = _rear_for_index(p_of[int(oth[j])], rows[oth[j]], ui[j:j + 1])
            sig[j], msgs[j] = sj[0], m
        for j in range(len(iy)):
            p_o = p_of[int(oth[j])]
            d = delay_of(iy[j], ix[j])
            s_j = sig[j]
            if not (np.isfinite(s_j) and s_j > 0):
                r = rows[oth[j]]
                out[j] = (None, d, CELL_UNREACHABLE, msgs[j] or (
                    f"understeer index {ui[j]:g} not reachable by scaling the rear micro-stiffness: it needs "
                    f"σ0_2 = {s_j:.6g} ≤ 0 (C̃₁(0) = {r.C1:.6g} N/rad, C̃₂(0) = {r.c_a:.6g} N/rad at σ0_2 = "
                    f"{r.s_a:g} 1/m)"), math.nan)
                continue
            v = p_o.vehicle
            p = _replace(p_o, rear=_replace(p_o.rear, sigma0=float(s_j)))
            out[j] = (p, d, 0, "", critical_speed(float(C1[j]), float(C2t[j]), v.m, v.l1, v.l2))
        return out

    def plain(p, axis, kind, value):
        return p if kind == "kernel" else _apply(p, axis.key, kind, value, spec.resolved)

    for j, (a, b) in enumerate(zip(iy, ix, strict=True)):
        p = plain(plain(spec.params, spec.x, kx, xs[b]), spec.y, ky, ys[a])
        v = p.vehicle
        C1 = _stiffness0(p.front, v.vx)
        C2 = _stiffness0(p.rear, v.vx)
        out[j] = (p, delay_of(a, b), 0, "", critical_speed(C1, C2, v.m, v.l1, v.l2))
    return out


def compute_chunk(spec: ChartSpec, start: int, stop: int) -> dict:
    """Evaluate cells ``start … stop-1`` of the row-major grid (y slow, x fast).

    A pure function of its arguments: this is the Dask task. A cell whose function raises
    gets ``status = CELL_RAISED`` and verdict ``unresolved``; the exception text becomes its
    message.

    Returns
    -------
    dict
        Arrays ``max_real``, ``max_imag``, ``ratio_tau_z_tau_X``, ``critical_speed`` (float),
        ``verdict``, ``reduced_verdict`` (int8 codes of :data:`VERDICTS`), ``status`` (int32),
        ``message`` (index into ``messages``), the list ``messages``, and ``raised``, ``pid``,
        ``host``, ``seconds`` (wall), ``cpu_seconds`` (this process's CPU), ``omp_num_threads``.
    """
    with ChunkRun() as run:
        idx = np.arange(start, stop)
        nx = spec.x.n
        iy, ix = idx // nx, idx % nx
        m = stop - start
        res = {k: np.full(m, fill, dtype=dtype) for k, (dtype, fill) in CHUNK_FIELDS.items()}
        res["message"] = np.zeros(m, dtype=np.int32)
        messages = {"": 0}

        def msg_id(s):
            s = "" if s is None else str(s)
            if s not in messages:
                messages[s] = len(messages)
            return messages[s]

        gain = spec.settings["gain"]
        gain = None if gain is None else np.asarray(gain, dtype=float)
        n, tol = spec.settings["n"], spec.settings["tol"]
        raised = 0
        cells = cell_params(spec, iy, ix)
        outs: list = [None] * m
        if spec.batch is not None:  # the batched kernel, one call per delay value
            groups: dict[float, list[int]] = {}
            for j, c in enumerate(cells):
                if c[0] is not None:
                    groups.setdefault(c[1], []).append(j)
            for delay, js in groups.items():
                try:
                    got = list(spec.batch([cells[j][0] for j in js], gain=gain, delay=delay, n=n, tol=tol))
                    if len(got) != len(js):
                        raise ValueError(f"the batched cell returned {len(got)} results for {len(js)} cells")
                except Exception:  # noqa: BLE001 - fall back to one call per cell, which records errors
                    continue
                for j, d in zip(js, got, strict=True):
                    outs[j] = d
        for j, (p, delay, st, msg, vcr) in enumerate(cells):
            # the open-loop divergence boundary; a closed loop has no such closed form: NaN there
            res["critical_speed"][j] = vcr if gain is None else math.nan
            if p is None:
                res["status"][j] = st
                res["message"][j] = msg_id(msg)
                continue
            try:
                d = outs[j] if outs[j] is not None else spec.cell(p, gain=gain, delay=delay, n=n, tol=tol)
                v = d["verdict"]
                rv = d["reduced_verdict"]
                if v not in VERDICT_CODES or rv not in VERDICT_CODES:
                    raise ValueError(f"the cell returned verdicts {v!r}, {rv!r}; expected one of {VERDICTS}")
                res["max_real"][j] = d["max_real"]
                res["max_imag"][j] = d["max_imag"]
                res["ratio_tau_z_tau_X"][j] = d["ratio_tau_z_tau_X"]
                res["verdict"][j] = VERDICT_CODES[v]
                res["reduced_verdict"][j] = VERDICT_CODES[rv]
                res["status"][j] = int(d["status"])
                res["message"][j] = msg_id(d.get("message", ""))
            except Exception as e:  # noqa: BLE001 - recorded per cell, see docstring
                raised += 1
                res["status"][j] = CELL_RAISED
                res["verdict"][j] = _UNRESOLVED
                res["reduced_verdict"][j] = _UNRESOLVED
                res["message"][j] = msg_id(f"cell function raised {type(e).__name__}: {e}")
        res["messages"] = list(messages)
        res["raised"] = raised
        return run.stamp(res)
