r"""Basins of attraction in the β–r plane, for the full ODE-PDE and the reduced model, on Dask.

Every cell of a grid of initial states :math:`X_0 = (\beta_0, r_0)` is simulated and gets a
verdict (:data:`VERDICTS`): *converged* to one of the attractors (stable equilibria at the
steering δ, or the target X* of the feedback in closed loop), *diverged*, or *undecided* at the
horizon; a cell whose run fails is *failed* with its message. Verdicts are integers, never NaN.

Initial bristle state of the full model (``z0``):

* ``"steady"`` (default): :math:`z_0 = \hat z(\xi, \alpha(X_0, U(0)))`, on the slow manifold;
* ``"scaled"``: uniform :math:`z_0 = k\,z_{ref}` with :math:`k = X_0\cdot X_{ref}/|X_{ref}|^2`,
  the paper's scaling :math:`X_0 = k(0.03, -0.25)`, :math:`z_0 = k(0.027, 0.033)` on its ray;
* ``(z1, z2)``: uniform values.

The reduced model has no bristle state (:mod:`singletrack.schemes.quasi_static`).

Early termination
-----------------
Every ``check_dt`` the state is tested:

* **converged to j** when :math:`V_j(X - X_j^*) \le c_j` on the certified sub-level set of the
  reduced loop's Lyapunov function (:func:`singletrack.regional.certificate.certify`). For the
  reduced model without delay this decides (V decreases inside). For the **full model** the
  test is stricter: :math:`V_j \le c_j/2` *and* the bristle deviation
  :math:`\|z_\delta\| \le` ``zeta`` (from the run's norm ``eq:ODeredudec2``), held over two
  consecutive tests. With an **input delay** (both models) the state must stay in the set for
  a dwell time of max(4 δ_U, 0.5 s). These two cases are conservative tests, not proofs; the
  tests compare them with long brute-force runs.
* **diverged** when :math:`|\beta| >` ``bounds[0]`` or :math:`|r| >` ``bounds[1]`` (default:
  the larger of twice the grid's extent and three times the largest equilibrium), or when the
  run stops on the simulation's own bounds;
* otherwise **undecided** at ``t_end``.

Execution
---------
The grid (row-major, y slow) is cut into chunks; :func:`compute_basin_chunk` is the Dask task.
A basin runs on the batch engine (:mod:`singletrack.batch`), as the stability charts do: chunk
keys (:func:`~singletrack.batch.plan_chunks`), atomic checkpoints, resume after a kill, serial /
local-cluster / remote execution with retries (:class:`~singletrack.batch.Engine`, one client
for every stage), one collector (:class:`~singletrack.batch.Collector`), all set by
:class:`~singletrack.batch.ExecutionOptions`. The reduced model runs a whole chunk in one compiled call
(:func:`~singletrack.simulation.reduced_batch`); the full model is one run of the run API per
cell with stop rules (:func:`~singletrack.simulation.prepare_run`, :meth:`~singletrack.simulation.Run.until`).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from ..batch import (
    BatchLog,
    BatchResult,
    ChunkRun,
    Collector,
    Engine,
    ExecutionOptions,
    execution_options,
    job_key,
    plan_chunks,
    progress_bar,
)
from ..charts.driver import LOGGER, config_of
from ..checks import check_gain, check_key, check_number
from ..config.loader import toml_clean
from ..errors import ConfigError
from ..model import SingleTrack
from ..protocol import ATTR_CONFIG, ATTR_VERSION, open_dataset, to_jsonable
from ..schemes import get_scheme
from ..simulation import (
    Attractors,
    Converged,
    Diverged,
    NonFinite,
    prepare_run,
    reduced_batch,
    vehicle_time_scale,
)
from ..version import __version__
from .certificate import certify
from .manifolds import separatrices_of
from .search import equilibria

__all__ = ["basin", "BasinResult", "BasinSpec", "StateAxis", "parse_state_axis", "compute_basin_chunk",
           "load_basin", "VERDICTS", "ray_threshold", "PAPER_X0", "PAPER_Z0", "CHUNK_FIELDS"]

#: verdict names; code j ≥ 0 means "converged to attractor j" (name ``converged``)
VERDICTS = {-1: "diverged", -2: "undecided", -3: "failed"}
#: the paper's initial state and bristle state (the ray X0 = k·PAPER_X0, z0 = k·PAPER_Z0)
PAPER_X0 = (0.03, -0.25)
PAPER_Z0 = (0.027, 0.033)
#: default bristle-deviation threshold of the full model's convergence test [-]
ZETA = 1e-3
#: the per-cell arrays of a basin chunk besides ``message`` (and of its checkpoints): name -> (dtype, fill)
CHUNK_FIELDS = {"full_verdict": (np.int8, -4), "full_time": (float, math.nan), "reduced_verdict": (np.int8, -4),
                "reduced_time": (float, math.nan), "full_status": (np.int32, 0)}
#: the arrays each model's stage fills
_MODEL_FIELDS = {"full": ("full_verdict", "full_time", "full_status"), "reduced": ("reduced_verdict", "reduced_time")}
#: cell status: the cell's run raised (not checkpointed)
CELL_RAISED = -90
_STATES = {"beta": ("beta", "sideslip angle β₀", "rad"), "initial.beta": ("beta", "sideslip angle β₀", "rad"),
           "r": ("r", "yaw rate r₀", "rad/s"), "initial.r": ("r", "yaw rate r₀", "rad/s")}
#: most cells per axis
MAX_N = 4000
#: largest chunk of a full-model stage (its cells cost 20-100 ms each)
FULL_CHUNK = 32
#: cells per contact patch of the full model in basins (``simulation.nxi``; the step follows,
#: Δt = 1/(c_max·nxi)). Measured on the paper's 100 × 100 basin: the verdicts equal those with the
#: scheme's choice from rtol = 1e-4 (9 cells) in every cell; β, r of a 5 s run differ from a
#: 36-cell run by 7e-6 of their amplitude (1.7e-6 with 6 cells, 2.3e-5 with 3), far below the
#: O(τ_z) ≈ 1e-3 difference between the full and the reduced model that a basin map compares
FULL_NXI = 4
#: RK4 step of the reduced model in basins, as a fraction of 1/|λ|max of its linearization (|hλ| ≤ 0.4,
#: well inside RK4's stability limit 2.78). Measured on the paper's 100 × 100 basin against steps of
#: 0.05/|λ|max: 2 cells differ at 0.2 and at 0.4, 10 at 0.6, all next to the boundary; the tests
#: compare the verdicts with runs at rtol = 1e-8
REDUCED_STEP = 0.4


# ------------------------------------------------------------------------------------------
# axes
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StateAxis:
    """An axis of initial states ``KEY:LO:HI:N`` with KEY ``beta`` [rad] or ``r`` [rad/s]."""

    key: str
    lo: float
    hi: float
    n: int
    given: str = ""

    @property
    def values(self) -> np.ndarray:
        v = np.linspace(self.lo, self.hi, self.n)
        v.flags.writeable = False
        return v

    @property
    def name(self) -> str:
        return self.key

    @property
    def spec(self) -> str:
        return f"{self.given or self.key}:{self.lo!r}:{self.hi!r}:{self.n}"

    @property
    def label(self) -> str:
        return _STATES[self.key][1]

    @property
    def units(self) -> str:
        return _STATES[self.key][2]


def parse_state_axis(text, what: str = "--x") -> StateAxis:
    """Parse ``"beta:LO:HI:N"`` or ``"r:LO:HI:N"``.

    Raises
    ------
    ConfigError
        Malformed text, a key that is not a state, LO ≥ HI (an empty or inverted axis), N < 2.
    """
    if isinstance(text, StateAxis):
        return text
    form = 'an axis "KEY:LO:HI:N" with KEY beta [rad] or r [rad/s], e.g. "beta:-0.1:0.1:100"'
    if not isinstance(text, str) or text.count(":") != 3:
        raise ConfigError(what, text, form)
    key, lo, hi, n = (s.strip() for s in text.split(":"))
    if key not in _STATES:
        raise ConfigError(what, text, "an axis on a state of the vehicle: beta or r",
                          f"`{key}` is not a state; a basin varies the initial state X0 = (β0, r0). For a "
                          "parameter sweep use `singletrack chart`.")
    try:
        lo_f, hi_f = float(lo), float(hi)
        n_i = int(n)
    except ValueError:
        raise ConfigError(what, text, form, "LO and HI must be numbers and N an integer.") from None
    if not (math.isfinite(lo_f) and math.isfinite(hi_f)):
        raise ConfigError(what, text, form, "LO and HI must be finite.")
    if not lo_f < hi_f:
        raise ConfigError(what, text, "an axis with LO < HI",
                          f"LO = {lo_f:g} is not below HI = {hi_f:g}: the axis is empty or inverted; swap them.")
    if not 2 <= n_i <= MAX_N:
        raise ConfigError(what, text, f"an axis with 2 ≤ N ≤ {MAX_N} points")
    return StateAxis(_STATES[key][0], lo_f, hi_f, n_i, given=key)


# ------------------------------------------------------------------------------------------
# the spec and the task
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BasinSpec:
    """Everything a chunk needs, sent to workers by value (the shape of a chart's spec).

    Attributes
    ----------
    params : Params
    resolved : dict
        The resolved config (provenance and the checkpoint key).
    x, y : StateAxis
    settings : dict
        JSON-able run settings: ``t_end``, ``check_dt``, ``z0``, ``gain``, ``delay``,
        ``saturation``, ``delta``, ``models``, ``bounds``, ``rtol``, ``scheme``, ``zeta``,
        ``attractors`` (x_star, P, c of each).
    cell : callable
        The task (:func:`compute_basin_chunk`); named in the checkpoint key.
    cells : tuple of int, optional
        The flat grid indices this spec computes (a refinement stage); None: every cell. The
        stage and a hash of the list are in ``settings`` (so in the checkpoint keys).
    """

    params: object
    resolved: dict
    x: StateAxis
    y: StateAxis
    settings: dict
    cell: object = None
    cells: tuple | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return (self.y.n, self.x.n)

    @property
    def size(self) -> int:
        """Cells to compute: the subset ``cells`` (flat grid indices) or the whole grid."""
        return len(self.cells) if self.cells is not None else self.y.n * self.x.n

    def indices(self, start: int, stop: int) -> np.ndarray:
        """Flat grid indices (row-major, y slow) of positions start … stop-1."""
        if self.cells is None:
            return np.arange(start, stop)
        return np.asarray(self.cells[start:stop], dtype=np.int64)


def _z0_of(settings, X0):
    z = settings["z0"]
    if z == "steady":
        return "steady"
    if z == "scaled":
        xr, zr = np.asarray(settings["x_ref"]), np.asarray(settings["z_ref"])
        k = float(np.dot(X0, xr) / np.dot(xr, xr))
        return [k * float(zr[0]), k * float(zr[1])]
    return [float(z[0]), float(z[1])]


def _attr_arrays(settings) -> Attractors:
    """The attractors' certified sets of ``settings`` (:class:`~singletrack.simulation.Attractors`)."""
    return Attractors.of(settings["attractors"])


def _dwell(settings) -> float:
    """The dwell of the convergence test [s]: max(4 δ_U, 0.5 s) with an input delay, else 0."""
    d = settings["delay"] if settings["gain"] is not None else 0.0
    return max(4.0 * d, 0.5) if d > 0 else 0.0


def reduced_trajectories(params, settings, X0s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Verdict codes, decision times and final states of the reduced model from ``X0s`` (n, 2).

    One compiled call of the reduced batch (:func:`singletrack.simulation.reduced_batch`) with
    the RK4 step :data:`REDUCED_STEP` × the vehicle time scale
    (:func:`~singletrack.simulation.vehicle_time_scale`), made to divide the delay.
    """

    model = SingleTrack(params)
    gain = settings["gain"]
    delay = float(settings["delay"]) if gain is not None else 0.0
    h = REDUCED_STEP * vehicle_time_scale(model, None if gain is None else np.asarray(gain, float))
    if delay > 0:
        h = delay / math.ceil(delay / h)
    res = reduced_batch(model, np.asarray(X0s, float).reshape(-1, 2), attractors=_attr_arrays(settings),
                        t_end=float(settings["t_end"]), check_dt=settings["check_dt"], dwell=_dwell(settings),
                        bounds=tuple(settings["bounds"]), inputs=tuple(settings["delta"]),
                        gain=None if gain is None else np.asarray(gain, float),
                        delay=delay if gain is not None else None,
                        saturation="none" if settings["saturation"] is None else settings["saturation"],
                        x_star=np.asarray(settings["x_target"], float), dt=h)
    return res.verdict, res.t, res.X


def full_trajectory(model, settings, X0) -> tuple[int, float, str]:
    """Verdict code, decision time [s] and message of one full-model trajectory from ``X0``.

    A run of the run API (:func:`singletrack.simulation.prepare_run`) with the stop rules of
    the module docstring, tested every ``check_dt`` on the last sample
    (:meth:`~singletrack.simulation.Run.until`): :class:`~singletrack.simulation.Diverged` at
    ``bounds``, :class:`~singletrack.simulation.NonFinite`, and
    :class:`~singletrack.simulation.Converged` on the sets shrunk by 1/2 with the bristle bound
    ``zeta``, held over two consecutive tests and the dwell. The run's own bounds are twice
    ``bounds``. The verdict is :meth:`~singletrack.simulation.Run.outcome`.
    """

    T = float(settings["t_end"])
    gain = settings["gain"]
    b = settings["bounds"]
    rules = [Diverged(b), NonFinite(),
             Converged(_attr_arrays(settings), _dwell(settings), scale=0.5, zeta=float(settings["zeta"]),
                       min_checks=2)]
    with prepare_run(model, t_end=T, scheme=settings["scheme"], x0=np.asarray(X0, float), z0=_z0_of(settings, X0),
                     inputs=tuple(settings["delta"]), gain=None if gain is None else np.asarray(gain, float),
                     delay=settings["delay"] if gain is not None else None,
                     saturation=settings["saturation"] if settings["saturation"] is not None else "none",
                     x_star=np.asarray(settings["x_target"]), nxi=settings.get("nxi") or None, rtol=settings["rtol"],
                     output_dt=settings["check_dt"], z_output_dt=T, nxi_out=2,
                     bounds=(2.0 * b[0], 2.0 * b[1], None), observer=False) as run:
        run.until(rules, every=settings["check_dt"])
        return tuple(run.outcome())


def compute_basin_chunk(spec: BasinSpec, start: int, stop: int) -> dict:
    """Cells ``start … stop-1`` of the row-major grid (y slow): the Dask task, a pure function.

    Returns
    -------
    dict
        ``full_verdict``, ``reduced_verdict`` (int8 codes; −4 where a model was not asked
        for), ``full_time``, ``reduced_time`` (decision times [s]), ``full_status``, ``message``
        (index into ``messages``), and ``messages``, ``raised``, ``pid``, ``host``, ``seconds``,
        ``cpu_seconds``, ``omp_num_threads`` as a chart's chunk.
    """

    with ChunkRun() as run:
        idx = spec.indices(start, stop)
        nx = spec.x.n
        X0s = np.stack([spec.x.values[idx % nx], spec.y.values[idx // nx]], axis=1)
        if spec.x.key == "r":
            X0s = X0s[:, ::-1].copy()
        m = stop - start
        st = spec.settings
        res = {k: np.full(m, fill, dtype=dtype) for k, (dtype, fill) in CHUNK_FIELDS.items()}
        res["message"] = np.zeros(m, dtype=np.int32)
        messages = {"": 0}
        raised = 0
        if "reduced" in st["models"]:
            v, t, _ = reduced_trajectories(spec.params, st, X0s)
            res["reduced_verdict"][:] = v
            res["reduced_time"][:] = t
        if "full" in st["models"]:
            model = SingleTrack(spec.params)
            for j in range(m):
                try:
                    v, t, msg = full_trajectory(model, st, X0s[j])
                except Exception as e:  # noqa: BLE001 - recorded per cell, the chunk is not checkpointed
                    raised += 1
                    v, t, msg = -3, math.nan, f"the run raised {type(e).__name__}: {e}"
                    res["full_status"][j] = CELL_RAISED
                res["full_verdict"][j] = v
                res["full_time"][j] = t
                if msg:
                    if msg not in messages:
                        messages[msg] = len(messages)
                    res["message"][j] = messages[msg]
        res["messages"] = list(messages)
        res["raised"] = raised
        return run.stamp(res)


# ------------------------------------------------------------------------------------------
# the result
# ------------------------------------------------------------------------------------------


def verdict_names(codes, n_attr: int) -> np.ndarray:
    """Names of verdict codes: ``converged:j``, ``diverged``, ``undecided``, ``failed``, ``not run``."""
    names = {**VERDICTS, -4: "not run", **{j: f"converged:{j}" for j in range(n_attr)}}
    return np.vectorize(lambda c: names.get(int(c), "failed"), otypes=[object])(codes)


@dataclass(frozen=True)
class BasinResult(BatchResult):
    """A basin map: per-cell verdicts of the full and the reduced model, arrays (y.n, x.n).

    A :class:`~singletrack.batch.BatchResult`: ``save(path)`` writes one netCDF file
    (``basin.nc``) and ``BasinResult.load(path)`` reads it back.

    Attributes
    ----------
    x, y : StateAxis
    full_verdict, reduced_verdict : ndarray of int8
        j ≥ 0 converged to ``attractors[j]``, −1 diverged, −2 undecided, −3 failed, −4 not run.
    full_time, reduced_time : ndarray
        Time of the decision [s] (t_end when undecided).
    cell_message : ndarray of str
    attractors : tuple of dict
        ``x_star`` [rad, rad/s], ``P``, ``c`` (certified set), ``type``.
    equilibria : tuple of dict
        Every equilibrium at the steering (:func:`~singletrack.regional.search.equilibria`).
    settings : dict
    config_toml : str
        The resolved config with the ``basin`` section set to the axes used.
    basin_key : str
        Hash of the chunks' keys of every stage.
    status : int
        0 all cells decided; 1 some undecided or failed; −1 some cell raised.
    message : str
    full_inferred : ndarray of bool, optional
        Full-model cells filled from a refinement block's corners (``refine``), not simulated.
    separatrices : tuple of dict
        The saddles' stable manifolds of the delay-free reduced loop over the box (``beta`` [rad],
        ``r`` [rad/s] lists, ``saddle``;
        [separatrices_of][singletrack.regional.manifolds.separatrices_of]),
        drawn over the map.
    chunks_total, chunks_computed, chunks_resumed, computed_chunks, execution, wall_time, extra
        How the basin ran (:class:`~singletrack.batch.BatchResult`).
    """

    x: StateAxis
    y: StateAxis
    full_verdict: np.ndarray
    reduced_verdict: np.ndarray
    full_time: np.ndarray
    reduced_time: np.ndarray
    cell_message: np.ndarray
    attractors: tuple
    equilibria: tuple
    settings: dict
    config_toml: str
    basin_key: str
    full_inferred: np.ndarray | None = None
    separatrices: tuple = ()

    #: the attribute names of ``basin.nc`` before the result protocol (``save(path, legacy=True)``)
    _legacy_attrs = {ATTR_VERSION: "version", ATTR_CONFIG: "config"}

    @property
    def cell_area(self) -> float:
        """Area of one interior cell [rad²/s]: the grid spacings' product (edge cells count half, corners a quarter)."""
        return (self.x.hi - self.x.lo) / (self.x.n - 1) * (self.y.hi - self.y.lo) / (self.y.n - 1)

    def cell_weights(self) -> np.ndarray:
        """The area each grid point stands for [rad²/s], (y, x): the trapezoid rule's weights.

        The initial states sit on the box's corners and edges, so a point on an edge stands for half
        an interior cell and a corner for a quarter; the weights sum to the box's area
        (hi − lo)_x · (hi − lo)_y exactly, so a fully converged box reports its own area.
        """
        def w(ax):
            h = (ax.hi - ax.lo) / (ax.n - 1)
            v = np.full(ax.n, h)
            v[[0, -1]] = 0.5 * h
            return v

        return np.outer(w(self.y), w(self.x))

    def verdicts(self, model: str) -> np.ndarray:
        """The verdict codes of ``model`` ("full" or "reduced").

        Raises
        ------
        ValueError
            Another model name, or a model this basin did not run (its cells are all −4).
        """
        if model not in ("full", "reduced"):
            raise ValueError(f"model = {model!r} is not allowed: expected 'full' or 'reduced'")
        v = self.full_verdict if model == "full" else self.reduced_verdict
        if np.all(v == -4):
            raise ValueError(f"model = {model!r}: the {model} model was not run in this basin (models "
                             f"{self.settings.get('models')}), so it has no verdicts; run basin(models=...) with it")
        return v

    def area(self, model: str = "full", attractor: int = 0) -> float:
        """Area of the basin of ``attractor`` [rad²/s]: the trapezoid rule over the grid (:meth:`cell_weights`).

        Raises
        ------
        ValueError
            A model that was not run (its area is unknown, not 0), another model name, or an
            attractor index outside ``0 … len(attractors)-1``.
        """
        v = self.verdicts(model)
        if not (isinstance(attractor, (int, np.integer)) and 0 <= attractor < len(self.attractors)):
            raise ValueError(f"attractor = {attractor!r} is not allowed: expected an index 0 … "
                             f"{len(self.attractors) - 1} into the {len(self.attractors)} attractors")
        return float(np.sum(self.cell_weights()[v == attractor]))

    @property
    def disagreement(self) -> np.ndarray:
        """Cells where both models ran and their verdicts differ."""
        both = (self.full_verdict != -4) & (self.reduced_verdict != -4)
        return both & (self.full_verdict != self.reduced_verdict)

    def counts(self) -> dict:
        """Cells per verdict for each model that ran; the full model's also split into ``simulated``
        cells and those ``inferred`` from the reduced model's map (same keys)."""
        out = {}
        for name, v in (("full", self.full_verdict), ("reduced", self.reduced_verdict)):
            if np.all(v == -4):
                continue
            d = self._count(v)
            if name == "full":  # the cells simulated and those that took the reduced model's verdict, apart
                inferred = (np.zeros(v.shape, bool) if self.full_inferred is None
                            else np.asarray(self.full_inferred, bool))
                d["simulated"] = self._count(v[~inferred])
                d["inferred"] = self._count(v[inferred])
            out[name] = d
        return out

    def _count(self, v) -> dict:
        d = {"cells": int(v.size), "converged": int(np.sum(v >= 0)), "diverged": int(np.sum(v == -1)),
             "undecided": int(np.sum(v == -2)), "failed": int(np.sum(v == -3))}
        for j in range(len(self.attractors)):
            d[f"converged:{j}"] = int(np.sum(v == j))
        return d

    def to_xarray(self):
        """Labelled dataset (``basin.nc``): verdict codes with their meanings, times, messages.

        Built once per result (the command writes it and draws it); each call returns a shallow copy,
        so a caller that adds or drops variables does not change the next one's.
        """
        return self._dataset.copy()

    @functools.cached_property
    def _dataset(self):
        import xarray as xr

        dims = (self.y.name, self.x.name)
        meaning = ("j >= 0: converged to attractor j (attribute attractors); -1 diverged; -2 undecided at "
                   "t_end; -3 failed (see cell_message); -4 model not run")

        def coord(a):
            return (a.name, np.asarray(a.values), {"units": a.units, "long_name": a.label, "axis_spec": a.spec})

        def js(obj):
            return json.dumps(to_jsonable(obj))

        n = len(self.attractors)
        ds = xr.Dataset(
            {"full_verdict": (dims, self.full_verdict, {"long_name": "full ODE-PDE verdict", "flag_meanings": meaning}),
             "reduced_verdict": (dims, self.reduced_verdict, {"long_name": "reduced model verdict (eq:X_deltaRed0)",
                                                              "flag_meanings": meaning}),
             "full_verdict_name": (dims, verdict_names(self.full_verdict, n).astype(str)),
             "reduced_verdict_name": (dims, verdict_names(self.reduced_verdict, n).astype(str)),
             "disagreement": (dims, self.disagreement.astype(np.int8),
                              {"long_name": "full and reduced verdicts differ"}),
             "full_time": (dims, self.full_time, {"units": "s", "long_name": "time of the full model's decision"}),
             "reduced_time": (dims, self.reduced_time, {"units": "s", "long_name": "time of the reduced decision"}),
             "cell_message": (dims, self.cell_message.astype(str)),
             "full_inferred": (dims, (np.zeros(self.full_verdict.shape, bool) if self.full_inferred is None
                                      else self.full_inferred).astype(np.int8),
                               {"long_name": "full verdict inferred from the corners of a refinement block"})},
            coords={self.y.name: coord(self.y), self.x.name: coord(self.x)},
            attrs={"title": "singletrack basin of attraction", ATTR_VERSION: __version__, "status": self.status,
                   "message": self.message, "settings": js(self.settings), "attractors": js(list(self.attractors)),
                   "equilibria": js(list(self.equilibria)), ATTR_CONFIG: self.config_toml,
                   "basin_key": self.basin_key, **self.provenance_attrs(), "wall_time": self.wall_time,
                   "cell_area": self.cell_area, "separatrices": js(list(self.separatrices))},
        )
        return ds

    @classmethod
    def from_xarray(cls, ds) -> BasinResult:
        """The basin of a dataset written by :meth:`save` (``computed_chunks`` and ``extra`` are not in the file)."""
        a = ds.attrs
        names = list(ds["full_verdict"].dims)  # (y, x)
        ya, xa = (parse_state_axis(ds[d].attrs["axis_spec"], d) for d in names)

        def arr(name):
            return np.asarray(ds[name].transpose(*names).values)

        return cls(x=xa, y=ya, full_verdict=arr("full_verdict"), reduced_verdict=arr("reduced_verdict"),
                   full_time=arr("full_time"), reduced_time=arr("reduced_time"),
                   cell_message=arr("cell_message").astype(object), attractors=tuple(json.loads(a["attractors"])),
                   equilibria=tuple(json.loads(a["equilibria"])), settings=json.loads(a["settings"]),
                   config_toml=str(a[ATTR_CONFIG]), basin_key=str(a["basin_key"]),
                   full_inferred=arr("full_inferred").astype(bool),
                   separatrices=tuple(json.loads(a.get("separatrices", "[]"))), status=int(a["status"]),
                   message=str(a["message"]), **{"wall_time": float(a.get("wall_time", 0.0)), **cls.provenance_from(a)})

    def to_dict(self, nonfinite: str = "null") -> dict:
        """JSON summary (no arrays): counts, areas of the models that ran, settings, provenance."""
        d = {"status": self.status, "success": self.success, "message": self.message, "x": self.x.spec,
             "y": self.y.spec, "cells": int(self.full_verdict.size), "counts": self.counts(),
             "cell_area": self.cell_area, "attractors": list(self.attractors), "equilibria": list(self.equilibria),
             "settings": self.settings, "chunks_total": self.chunks_total, "chunks_computed": self.chunks_computed,
             "chunks_resumed": self.chunks_resumed, "execution": self.execution, "wall_time": self.wall_time,
             "disagreement_cells": int(np.sum(self.disagreement)),
             "full_cells_inferred": 0 if self.full_inferred is None else int(np.sum(self.full_inferred)),
             "timing": self.extra.get("timing", {})}
        areas = {}
        for name in ("full", "reduced"):
            if name in d["counts"]:
                areas[name] = [self.area(name, j) for j in range(len(self.attractors))]
        d["areas"] = areas
        if "full" in areas and "reduced" in areas and areas["reduced"] and areas["reduced"][0] > 0:
            d["area_ratio_full_to_reduced"] = areas["full"][0] / areas["reduced"][0]
        return to_jsonable(d, nonfinite)


def load_basin(path):
    """Open a ``basin.nc`` (an :class:`xarray.Dataset`; :meth:`BasinResult.load` gives the result object)."""
    return open_dataset(path)


# ------------------------------------------------------------------------------------------
# validation and the driver
# ------------------------------------------------------------------------------------------


def _config_of(cfg):
    """:func:`singletrack.charts.driver.config_of`, also for a :class:`SingleTrack` (its parameters)."""
    if isinstance(cfg, SingleTrack):
        cfg = cfg.params
    return config_of(cfg)


def _attractors(model, E, gain, saturation, x_target):
    """(attractors, equilibria dicts) from the equilibrium set ``E``: stable equilibria (open
    loop) or the target (closed loop)."""

    eqs = tuple({"beta": float(p.X[0]), "r": float(p.X[1]), "type": p.type,
                 "reduced_eigenvalues": [[float(e.real), float(e.imag)] for e in p.reduced_eigenvalues]}
                for p in E)
    out = []
    if gain is None:
        for p in E:
            if p.type.startswith("stable"):
                cert = certify(model, p.equilibrium)
                out.append({"x_star": cert.x_star.tolist(), "P": cert.P.tolist(), "c": cert.c, "type": p.type,
                            "certificate": cert.message})
    else:
        best = min(E.points, key=lambda p: float(np.linalg.norm(p.X - x_target))) if len(E) else None
        if best is not None and np.allclose(best.X, x_target, atol=1e-9):
            cert = certify(model, best.equilibrium, gain=gain, saturation=saturation)
            out.append({"x_star": cert.x_star.tolist(), "P": cert.P.tolist(), "c": cert.c, "type": "closed-loop target",
                        "certificate": cert.message})
    return tuple(out), eqs


def validate_basin(cfg=None, x=None, y=None, *, models=("full", "reduced"), z0="steady", t_end=30.0,
                   check_dt=0.05, gain=None, delay=0.0, saturation=None, delta=(0.0, 0.0), bounds=None,
                   rtol=1e-4, scheme="default", zeta=ZETA, x_ref=PAPER_X0, z_ref=PAPER_Z0,
                   nxi=FULL_NXI) -> BasinSpec:
    """Check the arguments of :func:`basin`; return its spec (attractors certified once here).

    Raises
    ------
    ConfigError
        An empty or inverted axis, an axis key that is not a state, both axes on one state, a
        horizon ≤ 0, a bad z0, gain, delay, saturation, steering or model list, or no attractor
        at all (no stable equilibrium and open loop).
    """

    cfg = _config_of(cfg)
    xa = parse_state_axis(x if x is not None else "beta:-0.08:0.08:50", "--x")
    ya = parse_state_axis(y if y is not None else "r:-0.3:0.3:50", "--y")
    if xa.key == ya.key:
        raise ConfigError("--y", ya.spec, "the other state than the x axis", f"Both axes vary `{xa.key}`.")
    t_end = check_key(t_end, "simulation.t_end", "t_end")
    check_dt = float(check_key(check_dt, "basin.check_dt", "check_dt"))
    if check_dt > t_end:
        raise ConfigError("check_dt", check_dt, f"an interval ≤ the horizon t_end = {t_end:g} s")
    rtol = check_key(rtol, "simulation.rtol", "rtol")
    nxi = int(check_key(nxi, "simulation.nxi", "nxi")) if nxi else 0
    zeta = float(check_key(zeta, "basin.zeta", "zeta"))
    if isinstance(models, str):
        models = (models,)
    models = tuple(models)
    if not models or any(m not in ("full", "reduced") for m in models):
        raise ConfigError("models", list(models), "one or both of 'full', 'reduced'")
    if isinstance(z0, str):
        if z0 not in ("steady", "scaled"):
            raise ConfigError("z0", z0, '"steady", "scaled" or two numbers (z1, z2)')
    else:
        try:
            zz = [float(v) for v in z0]
        except (TypeError, ValueError):
            raise ConfigError("z0", z0, '"steady", "scaled" or two numbers (z1, z2)') from None
        if len(zz) != 2 or not all(math.isfinite(v) for v in zz):
            raise ConfigError("z0", z0, '"steady", "scaled" or two finite numbers (z1, z2)')
        z0 = zz
    d = np.asarray(delta, dtype=float).ravel()
    if d.shape != (2,) or not np.all(np.isfinite(d)):
        raise ConfigError("delta", delta, "two finite steering angles (δ1, δ2) [rad]")
    g = None if gain is None else tuple(tuple(float(v) for v in row) for row in check_gain(gain, "gain"))
    delay = float(check_key(0.0 if delay is None else delay, "controller.delay", "delay"))
    if saturation in (None, "none", False, 0, 0.0):
        saturation = None
    else:
        saturation = float(check_key(saturation, "controller.saturation", "saturation"))
    model = SingleTrack(cfg.params)

    E = equilibria(model, d, spectra=False)
    x_target = np.zeros(2)
    if (np.any(d != 0) or g is not None) and len(E):
        st_ = [p for p in E if p.type.startswith("stable")] or list(E)
        x_target = min(st_, key=lambda p: float(np.linalg.norm(p.X))).X
    attractors, eqs = _attractors(model, E, None if g is None else np.asarray(g), saturation, x_target)
    if not attractors:
        raise ConfigError("delta" if g is None else "gain", d.tolist() if g is None else [list(r) for r in g],
                          "a steering (open loop) or a loop (closed loop) with a stable equilibrium to converge to",
                          "No stable equilibrium was found: every cell would diverge. Types found: "
                          + (", ".join(e["type"] for e in eqs) or "none") + ".")
    if bounds is None:
        ext_b = max(abs(xa.lo), abs(xa.hi)) if xa.key == "beta" else max(abs(ya.lo), abs(ya.hi))
        ext_r = max(abs(xa.lo), abs(xa.hi)) if xa.key == "r" else max(abs(ya.lo), abs(ya.hi))
        bb = max([2 * ext_b] + [3 * abs(e["beta"]) for e in eqs])
        br = max([2 * ext_r] + [3 * abs(e["r"]) for e in eqs])
        bounds = (bb, br)
    else:
        bounds = tuple(float(check_number(v, f"bounds[{i}]", lo=0.0, lo_open=True)) for i, v in enumerate(bounds))

    sch = get_scheme(scheme).name
    if "full" in models and getattr(get_scheme(sch), "reduced", False):
        raise ConfigError("scheme", scheme, "a scheme of the full ODE-PDE for the full model (the reduced model "
                          "always runs the quasi-static kernel)")
    settings = {"t_end": float(t_end), "check_dt": check_dt, "z0": z0, "x_ref": list(x_ref), "z_ref": list(z_ref),
                "gain": g, "delay": delay if g is not None else 0.0, "saturation": saturation, "delta": d.tolist(),
                "models": list(models), "bounds": list(bounds), "rtol": float(rtol), "scheme": sch,
                "zeta": zeta, "nxi": nxi, "x_target": [float(v) for v in x_target],
                "attractors": [dict(a) for a in attractors]}
    return BasinSpec(params=cfg.params, resolved=cfg.resolved, x=xa, y=ya, settings=settings,
                     cell=compute_basin_chunk), eqs


def _separatrices(spec) -> tuple:
    """The separatrices over the basin's box (for the figure), as JSON-ready lists."""
    axes = {a.name: (a.lo, a.hi) for a in (spec.x, spec.y)}
    st = spec.settings
    gain = None if st["gain"] is None else np.asarray(st["gain"], dtype=float)
    seps = separatrices_of(SingleTrack(spec.params), (axes["beta"], axes["r"]), np.asarray(st["delta"], dtype=float),
                           gain, np.asarray(st["x_target"], dtype=float), st["saturation"])
    return tuple({"beta": np.asarray(s["beta"]).tolist(), "r": np.asarray(s["r"]).tolist(), "saddle": s["saddle"]}
                 for s in seps)


def _coarse(n: int, stride: int) -> list:
    idx = list(range(0, n, stride))
    if idx[-1] != n - 1:
        idx.append(n - 1)
    return idx


def _uniform(full, reduced, y0, y1, x0, x1) -> int | None:
    """The common decided verdict of a block's four corners (and of its reduced cells), else None."""
    c = {int(full[y0, x0]), int(full[y0, x1]), int(full[y1, x0]), int(full[y1, x1])}
    if len(c) != 1 or min(c) < -1:
        return None
    if reduced is not None:
        blk = reduced[y0:y1 + 1, x0:x1 + 1]
        if not np.all(blk == blk.flat[0]):
            return None
    return c.pop()


def _split(y0, y1, x0, x1):
    """The four (or two) sub-blocks of a block, through its midpoints."""
    ys = sorted({y0, (y0 + y1) // 2, y1})
    xs = sorted({x0, (x0 + x1) // 2, x1})
    return [(a, b, c, d) for a, b in zip(ys[:-1], ys[1:], strict=True) for c, d in zip(xs[:-1], xs[1:], strict=True)]


def _band(v: np.ndarray) -> np.ndarray:
    """Cells of a verdict map with a 4-neighbour of another verdict (both sides of its boundaries)."""
    b = np.zeros(v.shape, dtype=bool)
    dy, dx = v[:-1] != v[1:], v[:, :-1] != v[:, 1:]
    b[:-1] |= dy
    b[1:] |= dy
    b[:, :-1] |= dx
    b[:, 1:] |= dx
    return b


def _open_edges(v: np.ndarray, done: np.ndarray) -> np.ndarray:
    """Cells not ``done`` with a 4-neighbour that is ``done`` and carries another verdict in ``v``."""
    out = np.zeros(v.shape, dtype=bool)
    for a, b in (((slice(None, -1), slice(None)), (slice(1, None), slice(None))),
                 ((slice(None), slice(None, -1)), (slice(None), slice(1, None)))):
        edge = v[a] != v[b]
        out[a] |= edge & ~done[a] & done[b]
        out[b] |= edge & ~done[b] & done[a]
    return out


def _dilate(m: np.ndarray) -> np.ndarray:
    """``m`` grown by one cell in the 8 directions."""
    out = m.copy()
    out[1:] |= m[:-1]
    out[:-1] |= m[1:]
    g = out.copy()
    out[:, 1:] |= g[:, :-1]
    out[:, :-1] |= g[:, 1:]
    return out


def _seeded(stage, cells, ny: int, nx: int, stride: int) -> np.ndarray:
    """Full-model refinement seeded by the reduced basin; returns the inferred cells.

    The full model runs on every ``stride``-th row and column (the far field) and on both
    sides of every boundary of the reduced model's verdict map. Wherever a simulated cell's
    full verdict differs from its reduced verdict its 8 neighbours are simulated too, and so
    is every cell next to a simulated one across a boundary of the combined map (full verdict
    where simulated, reduced elsewhere), until every boundary runs between simulated cells and
    the region where the models disagree is closed by simulated cells on which they agree. Every cell left takes the
    reduced model's verdict (``full_inferred``).
    """
    rv = cells.arrays["reduced_verdict"].reshape(ny, nx)
    done = np.zeros((ny, nx), dtype=bool)
    done[np.ix_(_coarse(ny, stride), _coarse(nx, stride))] = True
    done |= _band(rv)
    stage("full-L0", ["full"], np.flatnonzero(done))
    level = 0
    while True:
        fv = cells.arrays["full_verdict"].reshape(ny, nx)
        known = np.where(done, fv, rv)
        new = _dilate(done & (fv != rv)) | _open_edges(known, done)
        new &= ~done
        if not new.any():
            break
        level += 1
        stage(f"full-G{level}", ["full"], np.flatnonzero(new))
        done |= new
    rest = ~done.ravel()
    cells.arrays["full_verdict"][rest] = rv.ravel()[rest]
    return rest


def basin(cfg=None, x=None, y=None, *, models=("full", "reduced"), z0="steady", t_end: float = 30.0,
          check_dt: float = 0.05, gain=None, delay: float = 0.0, saturation=None, delta=(0.0, 0.0), bounds=None,
          rtol: float = 1e-4, scheme="default", zeta: float = ZETA, refine: int = 8,
          nxi: int | None = FULL_NXI, execution: ExecutionOptions | None = None, task=None, warm=None,
          **deprecated) -> BasinResult:
    """Basin of attraction over a grid of initial states (module docstring).

    Parameters
    ----------
    cfg : Config, Params, SingleTrack, path or None
        The vehicle (None: preset ``paper``).
    x, y : str or StateAxis
        ``"beta:LO:HI:N"`` [rad] and ``"r:LO:HI:N"`` [rad/s] (either order).
    models : "full", "reduced" or both
    z0 : "steady", "scaled" or (z1, z2)
        Initial bristle state of the full model.
    t_end : float
        Horizon [s] (> 0).
    check_dt : float
        Interval of the convergence/divergence tests [s].
    gain, delay, saturation : optional
        Closed loop U = U* + F(X(t − δ_U) − X*), |δ_i| ≤ saturation [rad]; None: open loop.
    delta : (δ1, δ2)
        Constant steering U* [rad].
    bounds : (β, r), optional
        Divergence bounds [rad, rad/s].
    rtol : float
        Accuracy of the time steps (both models).
    scheme : str
        Scheme of the full model (default: the registry's default).
    zeta : float
        Bristle-deviation threshold of the full model's convergence test.
    nxi : int or None
        Cells per contact patch of the full model's scheme (default :data:`FULL_NXI`; None or 0:
        the scheme's choice from ``rtol``).
    refine : int
        0 or 1: every cell of the full model is simulated. k ≥ 2 (default 8, used when both axes
        have at least 3k points): with both models, the refinement seeded by the reduced basin
        (:func:`_seeded`: every k-th row and column, both sides of the reduced model's
        boundaries, grown wherever the models disagree; the other cells take the reduced
        verdict). With the full model alone, a quadtree: the full model runs first on every k-th
        row and column; a block whose four corners carry the same decided verdict is filled
        with it; every other block is split at its midpoints and the new nodes are simulated,
        down to neighbouring cells. ``full_inferred`` marks the cells not simulated.
    execution : ExecutionOptions, optional
        Where and how the chunks run (:class:`singletrack.batch.ExecutionOptions`; ``out/basin.nc``,
        ``out/basin.log``, ``out/checkpoints``). ``chunk`` (default 1000) is the reduced model's;
        the full model's chunks hold at most :data:`FULL_CHUNK` cells. ``progress`` defaults to
        False. With ``scheduler=None`` the full model runs on a local cluster (one for every
        stage, booted while the reduced pass runs) when it has two chunks or more, the reduced
        model in this process.
    task : callable, optional
        The chunk task (default :func:`compute_basin_chunk`); a wrapper of it with the same
        results may be given (instrumentation, tests).
    warm : optional
        Deprecated and ignored (a :class:`DeprecationWarning`): the background import of the
        output libraries is gone.
    **deprecated
        ``out``, ``checkpoint_dir``, ``scheduler``, ``scheduler_file``, ``workers``, ``chunk``,
        ``resume``, ``progress``, ``retries``, ``connect_timeout``, ``auto_parallel_s``: the fields
        of ``execution``, deprecated (a :class:`DeprecationWarning`; they go away in the next release).

    Returns
    -------
    BasinResult

    Raises
    ------
    ConfigError
        Bad axes, settings or execution options (:func:`validate_basin`).
    singletrack.batch.BatchError
        An unreachable scheduler, a local cluster that does not start, or a chunk that failed on
        every retry.
    """
    import tomli_w

    opts = execution_options(execution, deprecated, "basin").with_defaults(chunk=1000, progress=False)
    if warm is not None:
        warnings.warn("basin(warm=...) is deprecated and ignored (the background import of the output libraries "
                      "is gone); drop the argument", DeprecationWarning, stacklevel=2)
    t_start = time.perf_counter()
    spec, eqs = validate_basin(cfg, x, y, models=models, z0=z0, t_end=t_end, check_dt=check_dt, gain=gain,
                               delay=delay, saturation=saturation, delta=delta, bounds=bounds, rtol=rtol,
                               scheme=scheme, zeta=zeta, nxi=nxi)

    chunk = int(check_key(opts.chunk, "basin.chunk", "chunk"))
    refine = int(check_key(refine, "basin.refine", "refine"))
    if refine == 1:
        refine = 0
    ckdir = opts.checkpoint_folder
    for folder in (opts.out, ckdir):
        if folder is not None:
            folder.mkdir(parents=True, exist_ok=True)
    ny, nx = spec.shape
    cells = Collector(ny * nx, CHUNK_FIELDS, checkpoint_dir=ckdir, log=BatchLog(opts.file("basin.log"), LOGGER))
    cells.log(f"basin: x = {spec.x.spec}, y = {spec.y.spec}, {spec.size} cells, models "
              f"{spec.settings['models']}, refine {refine}")
    cells.bar = bar = progress_bar("basin", opts.progress)
    task = task or compute_basin_chunk
    keys: list = []
    inferred = np.zeros(ny * nx, dtype=bool)
    engine = Engine(opts)

    def stage(name, mods, subset=None):
        st = dict(spec.settings, models=list(mods), stage=name)
        if subset is not None:
            st["cells_sha"] = hashlib.sha256(np.asarray(subset, np.int64).tobytes()).hexdigest()[:16]
        sp = dataclasses.replace(spec, settings=st, cells=None if subset is None else tuple(int(i) for i in subset))
        full = "full" in mods
        # a full-model cell costs 20-100 ms: small chunks keep every worker busy
        chunks = plan_chunks(sp, min(chunk, FULL_CHUNK) if full else chunk)
        keys.extend(c.key for c in chunks)
        cells.stage(name, positions=sp.indices, names=[k for m in mods for k in _MODEL_FIELDS[m]], messages=full)
        cells.run_stage(engine, sp, chunks, task, resume=opts.resume, auto="local" if full else "serial")

    seps = None
    try:
        want = spec.settings["models"]
        quad = bool(refine) and min(nx, ny) >= 3 * refine
        if "full" in want:
            first = (len(_coarse(ny, refine)) * len(_coarse(nx, refine))) if quad else spec.size
            if first > FULL_CHUNK:
                engine.prestart()  # the local cluster boots while the reduced pass runs here
        if "reduced" in want:
            stage("reduced", ["reduced"])
        if engine.booting:   # the cluster still boots: do now what the result needs at the end
            import xarray  # noqa: F401 - the result's netCDF/xarray writer, a heavy library loaded once

            seps = _separatrices(spec)
        if "full" in want:
            if quad and "reduced" in want:
                inferred = _seeded(stage, cells, ny, nx, refine)
            elif quad:
                # quadtree: every refine-th node first, then the midpoints of every block whose
                # corners (or reduced cells) differ, down to neighbouring cells
                ry, rx = _coarse(ny, refine), _coarse(nx, refine)
                done = np.zeros((ny, nx), dtype=bool)
                done[np.ix_(ry, rx)] = True
                stage("full-L0", ["full"], np.flatnonzero(done))
                rv = cells.arrays["reduced_verdict"].reshape(ny, nx) if "reduced" in want else None
                blocks = [(a, b, c, e) for a, b in zip(ry[:-1], ry[1:], strict=True)
                          for c, e in zip(rx[:-1], rx[1:], strict=True)]
                fill = np.full((ny, nx), -4, dtype=np.int8)
                level = 0
                while blocks:
                    fv = cells.arrays["full_verdict"].reshape(ny, nx)
                    flagged = []
                    for blk in blocks:
                        u = _uniform(fv, rv, *blk)
                        y0, y1, x0, x1 = blk
                        if u is not None:
                            sub = fill[y0:y1 + 1, x0:x1 + 1]
                            sub[sub == -4] = u
                        elif y1 - y0 > 1 or x1 - x0 > 1:
                            flagged.append(blk)
                    blocks = [sb for blk in flagged for sb in _split(*blk)]
                    new = np.zeros((ny, nx), dtype=bool)
                    for y0, y1, x0, x1 in blocks:
                        new[[y0, y0, y1, y1], [x0, x1, x0, x1]] = True
                    new &= ~done
                    level += 1
                    if new.any():
                        stage(f"full-L{level}", ["full"], np.flatnonzero(new))
                        done |= new
                rest = ~done.ravel() & (fill.ravel() != -4)
                cells.arrays["full_verdict"][rest] = fill.ravel()[rest]
                inferred = rest
            else:
                stage("full", ["full"])
    finally:
        bar.close()
        engine.close()
    key = job_key(keys)
    shape = spec.shape
    A = {k: v.reshape(shape) for k, v in cells.arrays.items()}
    fv, rv = A["full_verdict"], A["reduced_verdict"]
    ran = np.concatenate([v[v != -4] for v in (fv, rv)])
    n_und = int(np.sum(ran == -2))
    n_fail = int(np.sum(ran == -3))
    if cells.raised:
        status, message = -1, f"{cells.raised} cells raised (not checkpointed; rerun to retry them)"
    elif n_und or n_fail:
        status = 1
        message = f"{spec.size} cells; {n_und} undecided at t_end = {spec.settings['t_end']:g} s, {n_fail} failed"
    else:
        status, message = 0, f"{spec.size} cells, all decided"
    if inferred.any():
        message += f"; {int(inferred.sum())} full-model cells inferred by refinement (stride {refine})"
    resolved = dict(spec.resolved)
    resolved["basin"] = {"x": spec.x.spec, "y": spec.y.spec}
    settings = dict(spec.settings, refine=refine)
    res = BasinResult(
        x=spec.x, y=spec.y, full_verdict=fv, reduced_verdict=rv, full_time=A["full_time"],
        reduced_time=A["reduced_time"], cell_message=cells.messages.reshape(shape).astype(str),
        attractors=tuple(spec.settings["attractors"]), equilibria=tuple(eqs), settings=settings,
        config_toml=tomli_w.dumps(toml_clean(resolved)), basin_key=key, status=status, message=message,
        chunks_total=cells.total, chunks_computed=len(cells.computed), chunks_resumed=cells.resumed,
        execution=cells.execution, full_inferred=inferred.reshape(shape),
        separatrices=_separatrices(spec) if seps is None else seps)
    cells.log(f"basin {key}: {len(cells.computed)} chunks computed, {cells.resumed} resumed; {message}")
    if opts.out is not None:
        res.save(opts.out / "basin.nc")
    return dataclasses.replace(res, wall_time=time.perf_counter() - t_start,
                               extra={"timing": {"chunk_seconds": cells.chunk_seconds, **cells.timing}})


def ray_threshold(cfg=None, direction=PAPER_X0, z_direction=PAPER_Z0, *, model: str = "full", k_max: float = 2.0,
                  tol: float = 1e-3, t_end: float = 40.0, **kw) -> dict:
    """The critical k* along X0 = k·direction (z0 = k·z_direction) where trajectories stop converging.

    Bisection on k in (0, k_max] on the basin's verdicts (one-cell runs, divergence bounds
    |β| ≤ 0.5 rad, |r| ≤ 2 rad/s unless ``bounds`` is given): converged below k*, not converged
    (diverged or undecided at ``t_end``) above. Near k* trajectories linger at the saddle, so
    ``t_end`` must be long (default 40 s). Returns ``k_star``, the bracket and the verdict above.
    """
    d = np.asarray(direction, dtype=float)
    kw.setdefault("bounds", (0.5, 2.0))
    spec, _ = validate_basin(cfg, "beta:-1:1:2", "r:-1:1:2", models=(model,), z0="scaled", t_end=t_end,
                             x_ref=tuple(d), z_ref=tuple(z_direction), **kw)
    st = spec.settings

    def conv(k):
        X0 = k * d
        if model == "reduced":
            v = int(reduced_trajectories(spec.params, st, X0[None, :])[0][0])
        else:
            v = full_trajectory(SingleTrack(spec.params), st, X0)[0]
        return v

    lo, hi = 0.0, float(k_max)
    v_hi = conv(hi)
    if v_hi >= 0:
        return {"model": model, "k_star": math.inf, "bracket": [hi, math.inf], "message": f"converged up to k = {hi:g}"}
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        v = conv(mid)
        if v >= 0:
            lo = mid
        else:
            hi, v_hi = mid, v
    return {"model": model, "k_star": 0.5 * (lo + hi), "bracket": [lo, hi],
            "verdict_above": VERDICTS.get(v_hi, "failed"), "message": "ok"}
