r"""The model's channels for one candidate and one experiment, and many of them on the batch engine.

A log is simulated with the public `simulate` on the full ODE-PDE
(``eq:originalSystems``), scheme ``characteristics`` (order 4, exact transport; docs/schemes.md),
from rest or from the equilibrium at δ(0) (``eq:equilibrium``, steady bristle profiles), with the
logged steering as the table input. The lateral acceleration is
:math:`a_y = v_x(\dot\beta + r) = -(F_{y1} + F_{y2})/m` (``eq:rigid``).

**One grid for the whole fit.** The least-squares problem must be a smooth function of the
parameters, so the time step of each log is fixed once, at the first guess: the step that
``rtol`` (`GRID_RTOL`) asks for, shortened to divide the log's sampling interval, so that
the records fall on the samples. The cells per patch follow from it and from each candidate's
contact length; the lattice changes continuously with the parameters.

A frequency-response experiment is the exact response of the linearized ODE-PDE at straight
running (`frequency_response`), in the loop it was
measured in.

`evaluate_cells` runs a grid of (candidate, experiment) cells as chunks on the batch
engine (`Engine`): here when the batch is short, on a local Dask
cluster when its estimated serial time exceeds ``auto_parallel_s`` (the engine's rule), so the
simulations of one Jacobian run in parallel when they are worth it.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

import numpy as np

from ..batch import Chunk, Engine, cpu_count
from ..errors import SingletrackError
from ..linearization import zero_equilibrium
from ..model import SingleTrack
from ..reduced import reduce
from ..response.frequency import frequency_response
from ..simulation import prepare_run, simulate
from ..steady import equilibrium
from .data import FrequencyData, Log
from .parameters import Base

__all__ = ["GRID_RTOL", "EvalSpec", "log_grid", "simulate_log", "respond", "evaluate_cell", "evaluate_task",
           "evaluate_cells", "slowest_time", "start_state"]

#: the accuracy asked of the simulator for the fit's grid: its error (~1e-5 relative, docs/schemes.md)
#: stays far below any sensor's noise
GRID_RTOL = 1e-4


def start_state(model: SingleTrack, delta0) -> tuple:
    """(x0, z0) of an experiment: rest, or the equilibrium at the steering δ(0) ≠ 0 with steady profiles."""
    d0 = np.asarray(delta0, dtype=float)
    if np.all(np.abs(d0) < 1e-12):
        return (0.0, 0.0), [0.0, 0.0]
    eq = equilibrium(model, U=d0)
    if not eq.success:
        raise SingletrackError(f"no equilibrium at the log's initial steering δ(0) = {d0.tolist()} rad "
                               f"({eq.message}); start the log from rest or from steady cornering")
    return (float(eq.X[0]), float(eq.X[1])), "steady"


def slowest_time(model: SingleTrack) -> float:
    """The slowest time constant of the reduced linearization at straight running, 1/min|Re λ| [s]."""
    re = np.abs(np.real(reduce(model, zero_equilibrium(model)).eigenvalues))
    re = re[re > 0]
    return float(1.0 / re.min()) if re.size else math.inf


def log_grid(model: SingleTrack, log: Log) -> float:
    """The fixed time step of a log's simulations (module docstring) [s]."""
    x0, z0 = start_state(model, log.delta[0])
    with prepare_run(model, t_end=log.duration, scheme="characteristics", inputs=log.steering(), x0=x0, z0=z0,
                     rtol=GRID_RTOL, output_dt=log.sample_dt) as run:
        dt = run.dt
    h = log.sample_dt
    return h / math.ceil(h / dt - 1e-9)


def simulate_log(model: SingleTrack, log: Log, dt: float) -> dict:
    """The model's channels of ``log`` at its sample times ({name: ndarray}; NaN after a failed step)."""
    x0, z0 = start_state(model, log.delta[0])
    res = simulate(model, t_end=log.duration, scheme="characteristics", inputs=log.steering(), x0=x0, z0=z0,
                   dt=dt, output_dt=log.sample_dt, controller=None)
    t = res.t
    n = t.size
    out = {}
    for c in log.channels:
        if c == "r":
            y = res.X[:, 1]
        elif c == "beta":
            y = res.X[:, 0]
        else:  # ay = vx(β' + r) = −(Fy1 + Fy2)/m (eq:rigid)
            y = -(res.Fy[:, 0] + res.Fy[:, 1]) / model.params.vehicle.m
        if n == log.t.size and np.allclose(t, log.t, rtol=0, atol=1e-9 * max(1.0, log.duration)):
            v = np.array(y, dtype=float)
        else:
            v = np.interp(log.t, t, y, right=np.nan)
        if not res.success:
            v[log.t > t[-1] + 1e-12] = np.nan
        out[c] = v
    return out


def respond(model: SingleTrack, fd: FrequencyData) -> dict:
    """The model's frequency response at the data's frequencies ({name: complex ndarray})."""
    fr = frequency_response(model, omega=2 * math.pi * fd.f, gain=fd.gain, delay=fd.delay,
                            outputs=tuple(fd.channels))
    return {c: np.asarray(fr.full[c][0]) for c in fd.channels}


@dataclass(frozen=True, eq=False)
class EvalSpec:
    """A batch of cells: every candidate with every experiment (experiment fast), sent to the workers.

    Attributes
    ----------
    base : Base
    keys : tuple of str
        The fitted keys (biases are not simulated: they are added by the caller).
    candidates : ndarray (n, p)
        Parameter values, in the order of ``keys``.
    data : tuple of Log or FrequencyData
    grids : tuple of float or None
        The fixed step of each log (None for frequency data).
    """

    base: Base
    keys: tuple
    candidates: np.ndarray
    data: tuple
    grids: tuple

    @property
    def size(self) -> int:
        return self.candidates.shape[0] * len(self.data)


def evaluate_cell(spec: EvalSpec, cell: int) -> dict | str:
    """One cell's channels, or the message of the error that stopped it."""
    i, e = divmod(cell, len(spec.data))
    values = {k: float(v) for k, v in zip(spec.keys, spec.candidates[i]) if not k.startswith("bias.")}
    d = spec.data[e]
    try:
        cfg = spec.base.load(values, vx=d.vx)
        model = SingleTrack(cfg.params)
        if isinstance(d, FrequencyData):
            return respond(model, d)
        return simulate_log(model, d, spec.grids[e])
    except SingletrackError as err:
        return f"{type(err).__name__}: {err}"


def evaluate_task(spec: EvalSpec, start: int, stop: int) -> dict:
    """The batch task: cells ``start … stop-1`` → ``{"cells": [...]}``."""
    return {"cells": [evaluate_cell(spec, c) for c in range(start, stop)]}


def evaluate_cells(engine: Engine | None, spec: EvalSpec) -> list:
    """Every cell of ``spec`` (candidate-major), on ``engine`` (None: in this process)."""
    n = spec.size
    if engine is None:
        return evaluate_task(spec, 0, n)["cells"]
    per = max(1, math.ceil(n / (2 * cpu_count())))
    tag = hashlib.sha256(np.ascontiguousarray(spec.candidates).tobytes()).hexdigest()
    chunks = [Chunk(k, s, min(s + per, n), f"{tag[:16]}{k:08d}") for k, s in enumerate(range(0, n, per))]
    out: list = [None] * n

    def finish(ck, res):
        out[ck.start:ck.stop] = res["cells"]

    engine.run(spec, chunks, finish, evaluate_task, auto="time")
    return out
