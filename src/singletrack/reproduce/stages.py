r"""Reproduction of the paper end to end: the stages and the driver.

:func:`reproduce` runs a list of *stages* (:data:`STAGES`). Each stage computes its data once
(cached under ``OUT/cache`` by the SHA-256 of its inputs, of its own source code and of the
package version; ``force=True`` recomputes), then draws its figures from the data as PNG and
PDF, and hands its numbers to :mod:`singletrack.reproduce.report`, which words the report
(``OUT/report.md`` and ``OUT/report.html``): every number the paper states beside ours, the
relative difference, the explanation of each discrepancy, and the scheme, grid, tolerance and
wall time behind each figure, the package version and the resolved config.

Nothing here is tuned to a paper number: the paper's values
(:data:`singletrack.reproduce.report.PAPER_VALUES`) appear only in the report's "paper" column
and in diagnostics of how far a printed value is from ours.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..batch import ExecutionOptions
from ..charts import stability_chart
from ..config import load_config
from ..control.resolve import Loop
from ..control.synthesis import design, place_single
from ..model import SingleTrack
from ..plotting.basin import plot_basin
from ..plotting.chart import plot_chart
from ..plotting.paper import plot_ics, plot_pde, plot_spectra, plot_speeds, plot_states, plot_typical_force, plot_vx1
from ..plotting.phase import plot_phase
from ..protocol import Result, to_jsonable
from ..reduced import reduce
from ..regional import basin, equilibria, load_basin, phase_portrait, ray_threshold
from ..regional.attraction import PAPER_X0
from ..simulation import simulate
from ..spectra import delay_margin, spectrum
from ..steady import steady_state
from ..tire.pressure import Exponential
from ..version import __version__
from . import output_feedback as OF
from . import report as R
from .report import PAPER_VALUES

__all__ = ["reproduce", "Reproduction", "STAGES", "StageOutput"]

@dataclass
class StageOutput:
    """What a stage leaves: figures, report rows, notes and its provenance."""

    name: str
    figures: list = field(default_factory=list)  # (file stem, caption)
    rows: list = field(default_factory=list)  # report table rows (report.row)
    info: dict = field(default_factory=dict)  # scheme, grid, tolerance, wall time
    notes: list = field(default_factory=list)  # (title, paragraph) for "Discrepancies explained"
    status: int = 0
    message: str = "ok"


@dataclass(frozen=True)
class Reproduction(Result):
    """Result of :func:`reproduce`: where everything is, and how each stage went.

    Attributes
    ----------
    out : Path
        The output folder (report, figures, cache).
    stages : tuple of StageOutput
    status : int
        0 every stage succeeded; −1 some failed (``message`` names them, the others ran).
    message : str
    """

    out: Path
    stages: tuple
    loop_text: str = ""

    def _payload(self) -> dict:
        return {
            "out": str(self.out), "status": self.status, "message": self.message, "version": __version__,
            "loop_text": self.loop_text,
            "stages": [{"name": s.name, "status": s.status, "message": s.message,
                        "figures": [f for f, _ in s.figures], "info": s.info} for s in self.stages],
        }


# ------------------------------------------------------------------------------------------
# cache
# ------------------------------------------------------------------------------------------


class Cache:
    """JSON cache keyed by the stage name, its inputs and the package version."""

    def __init__(self, folder: Path, force: bool):
        self.folder = folder / "cache"
        self.folder.mkdir(parents=True, exist_ok=True)
        self.force = force
        self.hits: list[str] = []

    def key(self, name: str, inputs) -> str:
        blob = json.dumps(to_jsonable({"stage": name, "inputs": inputs, "version": __version__}, default=str),
                          sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def get(self, name: str, inputs, compute: Callable[[], dict]) -> dict:
        """Cached ``compute()``; the key also covers the source code of ``compute``."""
        import inspect

        try:
            code = inspect.getsource(compute)
        except (OSError, TypeError):  # pragma: no cover
            code = ""
        path = self.folder / f"{name}-{self.key(name, {'inputs': inputs, 'code': code})}.json"
        if path.exists() and not self.force:
            self.hits.append(name)
            return json.loads(path.read_text())
        t0 = time.perf_counter()
        data = compute()
        data["_wall_s"] = time.perf_counter() - t0
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(to_jsonable(data, nonfinite="string")))
        tmp.replace(path)
        return json.loads(path.read_text())


def _save(fig, out: Path, stem: str) -> None:
    fig.savefig(out / f"{stem}.png", dpi=150)
    fig.savefig(out / f"{stem}.pdf")
    import matplotlib.pyplot as plt

    plt.close(fig)


# ------------------------------------------------------------------------------------------
# stages
# ------------------------------------------------------------------------------------------


def stage_force(ctx) -> StageOutput:
    """F̂_y(α) for uniform and exponential pressure, both axles (``figure:typicalForce``)."""
    import dataclasses


    decay = 3.0
    inputs = {"decay": decay, "params": ctx.base.resolved}

    def compute():
        al = np.linspace(-0.25, 0.25, 501)
        out = {"alpha": al}
        for name, pr in (("uniform", None), ("exponential", Exponential(decay=decay))):
            p = ctx.params
            if pr is not None:
                p = dataclasses.replace(p, front=dataclasses.replace(p.front, pressure=pr),
                                        rear=dataclasses.replace(p.rear, pressure=pr))
            ss = steady_state(SingleTrack(p), al)
            out[name] = {"Fy": ss.Fy, "C0": ss.C[np.argmin(np.abs(al))]}
        return out

    d = ctx.cache.get("force", inputs, compute)

    _save(plot_typical_force(d, decay), ctx.out, "typical_force")
    rows = R.force_rows(d)
    return StageOutput("force", [("typical_force", "F̂_y(α) for uniform and exponential (λ = 3) pressure, "
                                  "both axles, with the cornering stiffness C̃(0)α dashed (figure:typicalForce).")],
                       rows, {"method": "exact steady state (graded Gauss-Legendre to round-off)",
                              "wall_s": d["_wall_s"]})


def stage_numbers(ctx) -> StageOutput:
    """The paper's time scales and gains from the reduced model (``eq:tau_xOpen``, ``Fnum``)."""
    inputs = {"params": ctx.base.resolved}

    def compute():
        out = {}
        for vx, poles in ((50.0, (-10.0, -15.0)), (1.0, (-5.0, -7.5))):
            m = SingleTrack(ctx.params.with_vx(vx))
            red = reduce(m)
            d = design(red, poles)
            out[str(int(vx))] = {
                "tau_z": m.tau_z, "tau_X": red.tau_X, "ratio": red.ratio, "eig": red.eigenvalues,
                "F": d.F, "ratio_closed": d.ratio_closed, "C": red.C, "ui": red.understeer_index,
                "vcr": red.critical_speed,
            }
        # diagnostics of the paper's τ_X values (never used for results): the uniform factor on
        # C̃(0) that would give the printed value, and τ_X with loads m g l/(2L), g = 9.8
        from scipy.optimize import brentq

        C0 = np.asarray(out["50"]["C"])

        def tX(vx, C):
            m = SingleTrack(ctx.params.with_vx(vx))
            return 1.0 / abs(float(np.max(np.linalg.eigvals(m.A1 + m.G1 @ np.diag(C) @ m.A2).real)))

        P = PAPER_VALUES
        out["scale_for_tauX_50"] = brentq(lambda s: tX(50.0, s * C0) - P["tau_X0_50"], 0.5, 2.0)
        out["scale_for_ratio_1"] = brentq(lambda s: out["1"]["tau_z"] / tX(1.0, s * C0) - P["ratio_1"], 0.3, 1.0)
        v = ctx.params.vehicle
        l = v.l1 + v.l2
        Fz = np.array([v.m * 9.8 * v.l2 / l / 2, v.m * 9.8 * v.l1 / l / 2])
        Cg = Fz * np.array([t.sigma0 * t.L for t in ctx.params.tires])
        m50 = SingleTrack(ctx.params)
        A = m50.A1 + m50.G1 @ np.diag(Cg) @ m50.A2
        b = (m50.G1 @ np.diag(Cg) @ m50.G2)[:, 0]

        out["g98"] = {"Fz": Fz, "tau_X": tX(50.0, Cg), "F": place_single(A, b, (-10.0, -15.0))}
        return out

    d = ctx.cache.get("numbers", inputs, compute)
    rows = R.numbers_rows(d)
    return StageOutput("numbers", [], rows, {"method": "reduced model, exact C̃(0)", "wall_s": d["_wall_s"]},
                       notes=R.numbers_notes(d))


def stage_spectra(ctx) -> StageOutput:
    """Full versus reduced spectra at 50 and 1 m/s, open and closed loop, and the delay margin."""

    gain50 = ctx.base["controller"]["gain"]
    delay50 = ctx.base["controller"]["delay"]
    inputs = {"params": ctx.base.resolved, "gain": gain50, "delay": delay50}

    def compute():
        cases = {}
        F1 = design(reduce(SingleTrack(ctx.params.with_vx(1.0))), (-5.0, -7.5)).F
        plan = [("50_open", 50.0, None, 0.0), ("50_closed", 50.0, gain50, 0.0),
                ("50_closed_delay", 50.0, gain50, delay50), ("1_open", 1.0, None, 0.0), ("1_closed", 1.0, F1, 0.0)]
        for key, vx, F, dl in plan:
            r = spectrum(SingleTrack(ctx.params.with_vx(vx)), gain=F, delay=dl, count=40)
            cases[key] = {**r.to_dict("keep"), "label": key}
        dm = delay_margin(SingleTrack(ctx.params), gain=np.asarray(gain50))
        return {"cases": cases, "delay_margin": dm.to_dict("keep"), "gain_1": F1}

    d = ctx.cache.get("spectra", inputs, compute)

    _save(plot_spectra(d), ctx.out, "spectra")
    rows = R.spectra_rows(d)
    c = d["cases"]
    res = c["50_open"]["resolution"]
    return StageOutput("spectra", [("spectra", "Rightmost eigenvalues of the full linearized ODE-PDE (dots) and of "
                                    "the reduced model (crosses), at 50 and 1 m/s, open and closed loop.")],
                       rows, {"method": c["50_open"]["method"], "chebyshev_n": res.get("n"),
                              "check_n": res.get("n_check"), "wall_s": d["_wall_s"]})


def _sim_record(r, zfull: bool = False) -> dict:
    """What the figures need from a SimulationResult (JSON-cacheable)."""
    d = {"t": r.t, "X": r.X, "U": r.U, "Fy": r.Fy, "alpha": r.alpha, "norm": r.norm,
         "status": r.status, "message": r.message, "grid": r.grid, "wall_s": r.stats.get("wall_time_s"),
         "scheme": r.scheme,
         "max_abs_delta1_deg": float(np.degrees(np.max(np.abs(r.U[:, 0])))) if len(r.t) else float("nan")}
    if r.status < 0:
        raise RuntimeError(f"simulation failed: {r.message}")
    if zfull:
        d.update({"t_z": r.t_z, "xi": r.xi, "z": r.z, "z_delta": r.z_delta})
    return d


def stage_simulations(ctx) -> StageOutput:
    """Time histories: open and closed loop at 50 m/s, z_δ(ξ, t), initial conditions, speeds, 1 m/s."""

    c = ctx.base
    X0 = np.array([c["initial"]["beta"], c["initial"]["r"]])
    z0 = c["initial"]["z"]
    gain = np.asarray(c["controller"]["gain"])
    delay = c["controller"]["delay"]
    T_open, T_closed, T_vx1 = (1.0, 0.5, 1.0) if ctx.quick else (4.0, 1.5, 3.0)
    inputs = {"params": c.resolved, "T": [T_open, T_closed, T_vx1]}
    zero = np.zeros((2, 2))

    def compute():
        out = {}
        out["open"] = _sim_record(simulate(c, t_end=T_open, gain=zero, delay=0.0))
        out["closed"] = _sim_record(simulate(c, t_end=T_closed, gain=gain, delay=delay))
        # the bristle transients last a transit time L/v_x ≈ 2 ms: sample them finely on a short window
        out["pde"] = _sim_record(simulate(c, t_end=3 * delay, gain=gain, delay=delay, output_dt=1e-4,
                                          z_output_dt=1e-4), zfull=True)
        out["ics"] = {}
        for k in (1, 3, 6):
            out["ics"][str(k)] = _sim_record(simulate(c, t_end=T_closed, x0=-k * X0, z0=z0, gain=gain, delay=delay))
        out["speeds"] = {}
        for vx in (10.0, 20.0, 50.0):
            cv = load_config(preset="paper", overrides=[f"vehicle.vx={vx}"])
            Fv = design(reduce(SingleTrack(cv.params)), (-10.0, -15.0)).F
            out["speeds"][str(int(vx))] = {**_sim_record(simulate(cv, t_end=T_closed, gain=Fv, delay=delay)),
                                          "gain": Fv}
        c1 = load_config(preset="paper", overrides=["vehicle.vx=1.0"])
        F1 = design(reduce(SingleTrack(c1.params)), (-5.0, -7.5)).F
        out["vx1_open"] = _sim_record(simulate(c1, t_end=T_vx1, gain=zero, delay=0.0))
        out["vx1_closed"] = {**_sim_record(simulate(c1, t_end=T_vx1, gain=F1, delay=0.0)), "gain": F1}
        return out

    d = ctx.cache.get("simulations", inputs, compute)

    _save(plot_states(d["open"], "Open loop at 50 m/s (F = 0) from X₀ = (0.03, −0.25), z₀ = (0.027, 0.033)"),
          ctx.out, "open_loop")
    _save(plot_states(d["closed"], f"Closed loop at 50 m/s: paper gain, {delay:g} s input delay"),
          ctx.out, "closed_loop")
    _save(plot_pde(d["pde"]), ctx.out, "pde_closed_loop")
    _save(plot_ics(d["ics"]), ctx.out, "initial_conditions")
    _save(plot_speeds(d["speeds"]), ctx.out, "speeds")
    _save(plot_vx1(d["vx1_open"], d["vx1_closed"]), ctx.out, "vx1")
    vcr = reduce(SingleTrack(ctx.params)).critical_speed
    rows = R.simulation_rows(d, gain, X0, delay, vcr)
    notes = R.simulation_notes(d, gain, X0, delay, vcr)
    cl = d["closed"]
    g = cl["grid"]
    figs = [
        ("open_loop", "Open loop at 50 m/s (figure:StatesOpen): (a) β, r; (b) F_y1, F_y2; (c) δ₁, δ₂."),
        ("closed_loop", "Closed loop at 50 m/s with F(0) = [[2.038, −0.458], [0, 0]] and a 0.02 s input delay "
                        "(figure:StatesClosed)."),
        ("pde_closed_loop", "z_δ(ξ, t) = z − ẑ(ξ, α(t)) in closed loop (figure:PDEs), with the initial condition "
                            "(blue) and the boundary value at ξ = 0 (orange)."),
        ("initial_conditions", "‖(X − X*, z_δ)‖ for X₀ = −k(0.03, −0.25), k = 1, 3, 6 (figure:ICs)."),
        ("speeds", "‖(X − X*, z_δ)‖ at v_x = 10, 20, 50 m/s, each with a gain placing the reduced poles at "
                   "−10, −15, 0.02 s delay (figure:vx)."),
        ("vx1", "v_x = 1 m/s, open loop and closed loop with reduced poles −5, −7.5, no delay (figure:vx5)."),
    ]
    info = {"scheme": cl["scheme"], "dt": g.get("dt"), "cells": g.get("cells"), "rtol": g.get("rtol"),
            "wall_s": d["_wall_s"]}
    return StageOutput("simulations", figs, rows, info, notes=notes)


def stage_chart(ctx) -> StageOutput:
    """The stability chart v_x × understeer index (``figureForcePostdocrg``) and the disagreement map.

    The chart driver checkpoints its chunks under ``OUT/chart`` keyed by the resolved config,
    so an unchanged chart is read back, not recomputed (``--force`` recomputes it).
    """

    nx, ny = (40, 30) if ctx.quick else (ctx.chart_n, ctx.chart_n)
    charts = {}
    for key, spacing in (("linear", ""), ("log", ":log")):
        x, y = f"vx:0.2:60:{nx}{spacing}", f"understeer_index:0.4:1.6:{ny}"
        res = stability_chart(ctx.base, x, y, execution=ExecutionOptions(
            out=ctx.out / f"chart_{key}", progress=ctx.progress, resume=not ctx.cache.force))
        charts[key] = (res, res.to_xarray())
    _save(plot_chart(charts["linear"][1]), ctx.out, "stability_chart")
    _save(plot_chart(charts["log"][1]), ctx.out, "stability_chart_logvx")
    rows, info = [], {}
    for key, (res, ds) in charts.items():
        v = np.asarray(ds["verdict"]).astype(str)
        rv = np.asarray(ds["reduced_verdict"]).astype(str)
        missed = int(np.sum((v == "unstable") & (rv == "stable")))
        false_alarm = int(np.sum((v == "stable") & (rv == "unstable")))
        vx = np.broadcast_to(np.asarray(ds["vx"])[None, :], v.shape)
        ui = np.broadcast_to(np.asarray(ds["understeer_index"])[:, None], v.shape)
        isl = (v == "unstable") & (ui < 1.0)
        vmax = float(np.max(vx[isl])) if np.any(isl) else float("nan")
        lab = "linear v_x axis" if key == "linear" else "log v_x axis"
        rows += R.chart_rows(lab, missed, false_alarm, int(np.sum(v == "unresolved")), vmax)
        info[f"{key}_grid"] = f"{nx} × {ny}"
        info[f"{key}_wall_s"] = res.wall_time
        info[f"{key}_chunks_computed"] = res.chunks_computed
        info[f"{key}_chunks_resumed"] = res.chunks_resumed
    info["kernel"] = charts["linear"][1].attrs.get("kernel", "")
    figs = [("stability_chart", "Local stability chart of the full ODE-PDE at the zero equilibrium over v_x and the "
             "understeer index (rear σ0 scaled): (a) full-model verdict, unstable white; (b) where the reduced "
             "model's verdict differs (figureForcePostdocrg)."),
            ("stability_chart_logvx", "The same chart on a logarithmic v_x axis, which resolves the low-speed "
             "micro-shimmy islands.")]
    return StageOutput("stability chart", figs, rows, info)


def stage_output_feedback(ctx) -> StageOutput:
    """Observers on the reduced model, checked on the full model (:mod:`.output_feedback`)."""

    c = ctx.base
    inputs = {"params": c.resolved, "gain": c["controller"]["gain"], "delay": c["controller"]["delay"],
              "quick": ctx.quick}
    X0 = (c["initial"]["beta"], c["initial"]["r"])

    def compute():
        return OF.compute(ctx.params, c["controller"]["gain"], c["controller"]["delay"], X0, c["initial"]["z"],
                          ctx.quick)

    d = ctx.cache.get("output_feedback", inputs, compute)
    figs = OF.figures(d, ctx.out, _save)
    return StageOutput("output feedback", figs, R.output_feedback_rows(d), {"wall_s": d["_wall_s"]},
                       notes=R.output_feedback_notes(d))


def stage_regional(ctx) -> StageOutput:
    """Beyond local stability at 50 m/s: equilibria, phase portraits, basins (open vs closed loop), k*.

    The basins run on the chart's Dask machinery with checkpoints under ``OUT/basin_open`` and
    ``OUT/basin_closed`` (a coarse grid: 30 × 30, 12 × 12 with ``quick``).
    """

    v = ctx.params.vehicle
    gain = [[float(f) for f in row] for row in np.asarray(ctx.base["controller"]["gain"], dtype=float)]
    delay, sat = float(ctx.base["controller"]["delay"]), float(np.deg2rad(10.0))
    n = 12 if ctx.quick else 30
    grids = {"open": (f"beta:-0.1:0.1:{n}", f"r:-0.4:0.4:{n}"), "closed": (f"beta:-0.4:0.4:{n}", f"r:-1.6:1.6:{n}")}
    t_end = 15.0 if ctx.quick else 30.0

    def compute():
        E = equilibria(SingleTrack(ctx.params), (0.0, 0.0))
        ks = {m: ray_threshold(ctx.base, model=m, tol=2e-4, t_end=40.0) for m in ("full", "reduced")}
        out = {"equilibria": E.to_dict("keep"), "k_star": ks, "gain": gain, "delay": delay, "saturation": sat}
        for key, kw in (("open", {}), ("closed", {"gain": gain, "delay": delay, "saturation": sat})):
            res = basin(ctx.base, *grids[key], t_end=t_end, execution=ExecutionOptions(
                out=ctx.out / f"basin_{key}", progress=False, resume=not ctx.cache.force), **kw)
            d = res.to_dict()
            ix = int(np.argmin(np.abs(res.x.values - PAPER_X0[0])))
            iy = int(np.argmin(np.abs(res.y.values - PAPER_X0[1])))
            d["x0_cell"] = {"full": int(res.full_verdict[iy, ix]), "reduced": int(res.reduced_verdict[iy, ix])}
            d["wall_time"] = res.wall_time
            out[f"basin_{key}"] = d
            P = phase_portrait(ctx.base, beta=(-0.1, 0.1), r=(-0.3, 0.3), n=4 if ctx.quick else 6,
                               t_end=4.0 if ctx.quick else 6.0, **kw)
            out[f"phase_{key}"] = P.to_dict("keep")
        return out

    d = ctx.cache.get("regional", {"params": str(ctx.params), "grids": grids, "t_end": t_end, "gain": gain}, compute)

    figs = []
    for key in ("open", "closed"):
        ds = load_basin(ctx.out / f"basin_{key}" / "basin.nc")
        _save(plot_basin(ds), ctx.out, f"basin_{key}_loop")
        _save(plot_phase(d[f"phase_{key}"]), ctx.out, f"phase_{key}_loop")
    figs += [("phase_open_loop", f"β–r phase portrait at v_x = {v.vx:g} m/s, open loop: trajectories of the full "
              "ODE-PDE (dashed) and of the reduced model (solid), the stable node, the two saddles and their stable "
              "manifolds (separatrices); the star is the paper's X₀ = (0.03, −0.25), outside the basin."),
             ("phase_closed_loop", "The same with the paper's gain F(0), delay 0.02 s and |δ₁| ≤ 10°."),
             ("basin_open_loop", "Basin of attraction, open loop, full and reduced model and their disagreement "
              "(z₀ steady); the dotted line is the ray X₀ = k(0.03, −0.25)."),
             ("basin_closed_loop", "Basin of attraction with the paper's controller (delay 0.02 s, |δ₁| ≤ 10°), on a "
              "grid four times wider in β and r than the open-loop one.")]
    rows = R.regional_rows(d)
    info = {"grid": f"{n} × {n}", "t_end_s": t_end, "basin_open_wall_s": d["basin_open"]["wall_time"],
            "basin_closed_wall_s": d["basin_closed"]["wall_time"], "wall_s": d.get("_wall_s", 0.0)}
    return StageOutput("beyond local stability", figs, rows, info, R.regional_notes(d))


STAGES: list[tuple[str, Callable]] = [
    ("tire curves", stage_force),
    ("time scales and gains", stage_numbers),
    ("spectra", stage_spectra),
    ("simulations", stage_simulations),
    ("stability chart", stage_chart),
    ("output feedback", stage_output_feedback),
    ("beyond local stability", stage_regional),
]


# ------------------------------------------------------------------------------------------
# driver
# ------------------------------------------------------------------------------------------


@dataclass
class Context:
    out: Path
    cache: Cache
    base: object  # Config
    params: object
    quick: bool
    progress: bool
    chart_n: int = 200


def reproduce(out="out", *, force: bool = False, progress: bool = True, quick: bool = False,
              stages: list[str] | None = None, chart_n: int = 200) -> Reproduction:
    """Regenerate every figure and number of the paper from the embedded ``paper`` preset.

    Parameters
    ----------
    out : path
        Output folder (PNG and PDF figures, ``report.md``, ``report.html``, ``cache/``).
    force : bool
        Recompute every stage even if its cached result matches its inputs.
    progress : bool
        A progress bar per stage on stderr.
    quick : bool
        Coarser charts and shorter horizons (for tests); the report says so.
    stages : list of str, optional
        Only these stages (names as in :data:`STAGES`).
    chart_n : int
        Points per axis of the stability chart (default 200 × 200).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = load_config(preset="paper")
    ctx = Context(out, Cache(out, force), base, base.params, quick, progress, chart_n)
    todo = [(n, f) for n, f in STAGES if stages is None or n in stages or f.__name__ in stages]
    results = []
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TimeElapsedColumn(), disable=not progress, transient=False) as bar:
        task = bar.add_task("reproduce", total=len(todo))
        for name, fn in todo:
            bar.update(task, description=f"reproduce: {name}")
            t0 = time.perf_counter()
            try:
                so = fn(ctx)
            except Exception as e:  # a failed stage is reported, the others still run
                so = StageOutput(name, status=-1, message=f"{type(e).__name__}: {e}")
            so.info.setdefault("stage_wall_s", time.perf_counter() - t0)
            so.info["cached"] = fn.__name__.removeprefix("stage_") in ctx.cache.hits
            results.append(so)
            bar.advance(task)
    failed = [s for s in results if s.status < 0]
    status = -1 if failed else 0
    msg = "all stages succeeded" if not failed else "failed stages: " + "; ".join(
        f"{s.name} ({s.message})" for s in failed)
    c = base["controller"]
    paper_loop = Loop.of(np.asarray(c["gain"]), c["delay"], None, "controller.gain").text()
    words = (f"open loop, and {paper_loop}; each row of report.md names its own loop (the paper's delay-free "
             "cases, the other speeds' gains, the observers)")
    rep = Reproduction(out, tuple(results), status=status, message=msg, loop_text=words)
    R.write_report(rep, base)
    return rep

