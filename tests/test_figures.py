"""Every figure type of `singletrack.plotting`, drawn on small cases: no legend covers data.

The check is `singletrack.plotting.legend_overlaps`: each legend's window extent against the
display geometry of every data artist (line vertices and segments, scatter offsets, contour and
filled paths, meshes, images, patches) of every axes of the figure. Set
``SINGLETRACK_FIGURES=DIR`` to keep each figure as ``DIR/<case>.png`` for viewing.

Beside the legend rule, each figure's own test checks what the figure must show (labels of the
criteria lines, the markers, the panels), read back from the drawn artists.
"""

from __future__ import annotations

import functools
import math
import os
import types
from pathlib import Path

import matplotlib
import numpy as np
import pytest

import singletrack as st
from singletrack.config import load_config
from singletrack.params import paper
from singletrack.plotting import legend_overlaps, place_legends, style

matplotlib.use("Agg")
TIR = Path(__file__).parent / "data" / "pac2002_test.tir"
SERIAL = st.ExecutionOptions(scheduler="serial", progress=False)
OUT = os.environ.get("SINGLETRACK_FIGURES")


# --- small result objects, built once ---------------------------------------------------------


@functools.cache
def _model(vx: float = 50.0):
    return st.SingleTrack(paper().with_vx(vx))


@functools.cache
def _cfg20():
    return load_config(preset="paper", overrides=["vehicle.vx=20"])


@functools.cache
def _maneuver(name: str, open_loop: bool = False):
    from singletrack.response import maneuvers as mv

    loop = {"open_loop": open_loop}
    if name == "step":
        return mv.step_maneuver(_cfg20(), t_end=1.5, loop=loop)
    if name == "frequency":
        return mv.frequency_maneuver(_cfg20(), period=4.0, band=(0.25, 2.0), loop=loop)
    if name == "sine-with-dwell":
        return mv.sine_with_dwell_maneuver(_cfg20(), max_runs=2, loop=loop)
    return mv.steady_circle_maneuver(_cfg20(), n=16)


@functools.cache
def _simulation():
    return st.simulate(_model(), t_end=0.3, x0=(0.03, -0.25))


@functools.cache
def _frequency():
    from singletrack.cli.cmd_frequency import frequency_dict

    _, fr, met = frequency_dict(load_config(preset="paper"), open_loop=True)
    return fr, met


@functools.cache
def _observer_case():
    from singletrack.control.observer import design_observer

    m = _model()
    red = st.reduce(m)
    F = st.design(red, (-10, -15)).F
    ob = design_observer(m, red, ["r"], poles=(-20.0, -25.0), sim={"initial": "equilibrium"})
    res = st.simulate(m, t_end=0.4, gain=F, observer=ob, x0=(0.003, -0.025), z0="steady")
    ref = st.simulate(m, t_end=0.4, gain=F, x0=(0.003, -0.025), z0="steady")
    return m, F, ob, res, ref


def _paper_dicts():
    """The dictionaries the reproduction's stages hand to `plotting.paper`, from small runs."""
    from singletrack.steady import steady_state
    from tests.cases import case_params

    al = np.linspace(-0.3, 0.3, 121)
    force = {}
    for name, params in (("uniform", paper()), ("exponential", case_params("flexible-exponential", 50.0))):
        ss = steady_state(st.SingleTrack(params), al)
        force[name] = {"Fy": ss.Fy, "C0": ss.C[60]}
    force["alpha"] = al
    cases = {}
    F = st.design(st.reduce(_model()), (-10, -15)).F
    for key, vx, gain, delay in (("50_open", 50.0, None, 0.0), ("50_closed", 50.0, F, 0.0),
                                 ("50_closed_delay", 50.0, F, 0.02), ("1_open", 1.0, None, 0.0),
                                 ("1_closed", 1.0, st.design(st.reduce(_model(1.0)), (-5, -7.5)).F, 0.0)):
        sp = st.spectrum(_model(vx), gain=gain, delay=delay, count=4)
        cases[key] = {"eigenvalues": [[e.real, e.imag] for e in sp.eigenvalues],
                      "reduced_eigenvalues": [[e.real, e.imag] for e in sp.reduced_eigenvalues]}
    s = _simulation()
    run = {"t": s.t, "X": s.X, "Fy": s.Fy, "U": s.U, "norm": s.norm}
    pde = {"t_z": s.t_z, "xi": s.xi, "z_delta": s.z_delta}
    return force, {"cases": cases}, run, pde


# --- the figures, by name ---------------------------------------------------------------------


def _figures_of(name):
    """The figures of one case (a list): each plotting function on its small result."""
    from singletrack.plotting import basin, branches, chart, frequency, maneuver, observer, paper as pp
    from singletrack.plotting import phase, simulation, spectrum, steady, tire

    if name == "steady":
        return [steady.plot_steady(_model(), marks=[0.01, 0.05])]
    if name == "tire_fit":
        from singletrack.calibration.fitting import import_tir

        return [tire.plot_tire_fit(import_tir(TIR, 4000.0))]
    if name == "spectrum":
        return [spectrum.plot_spectrum(st.spectrum(_model(), count=40))]
    if name == "spectrum_closed":
        F = st.design(st.reduce(_model()), (-10, -15)).F
        return [spectrum.plot_spectrum(st.spectrum(_model(), gain=F, delay=0.02, count=40))]
    if name == "bode":
        fr, met = _frequency()
        return [frequency.plot_bode(fr, metrics=met["full"], reduced_metrics=met["reduced"])]
    if name == "simulation":
        return [simulation.plot_simulation(_simulation())]
    if name == "bristles":
        return [simulation.plot_bristles(_simulation())]
    if name == "norm":
        return [simulation.plot_norm([_simulation(), _simulation()], labels=["a", "b"])]
    if name == "phase_open":
        return [phase.plot_phase(st.phase_portrait(paper(), n=3, t_end=1.5, full=True))]
    if name == "phase_closed":
        F = st.design(st.reduce(_model()), (-10, -15)).F
        return [phase.plot_phase(st.phase_portrait(paper(), n=2, t_end=1.0, full=True, gain=F, delay=0.0,
                                                   saturation=0.2))]
    if name == "basin":
        res = st.basin(None, "beta:-0.1:0.1:5", "r:-0.3:0.3:5", t_end=1.0, refine=2, execution=SERIAL)
        return [basin.plot_basin(res.to_xarray())]
    if name == "branches":
        B = st.equilibrium_branches(_model(), "delta1", alpha_max=0.3)
        V = st.equilibrium_branches(_model(), "vx", values=[40.0, 50.0, 60.0])
        return [branches.plot_handling(B), branches.plot_bifurcation(B), branches.plot_bifurcation(V)]
    if name == "chart":
        res = st.stability_chart(None, "vx:10:60:3", "understeer_index:0.5:1.5:3", execution=SERIAL)
        return [chart.plot_chart(res.to_xarray())]
    if name == "chart_stable":
        res = st.stability_chart(None, "vx:5:20:2", "understeer_index:0.6:0.8:2", execution=SERIAL)
        return [chart.plot_chart(res.to_xarray())]
    if name == "observer":
        m, F, ob, res, ref = _observer_case()
        from singletrack.control.distributed import distributed_estimate
        import xarray as xr

        d = distributed_estimate(res, m)
        dz = xr.Dataset({k: (("t_z", "axle"), np.asarray(d[k], dtype=float)) for k in d if k != "t_z"},
                        coords={"t_z": np.asarray(d["t_z"], dtype=float)})
        sp = types.SimpleNamespace(eigenvalues=np.array([-3 + 4j, -10 + 0j, -40 + 80j]),
                                   reduced_eigenvalues=np.array([-10 + 0j, -15 + 0j, -20 + 0j, -25 + 0j]),
                                   vx=50.0, delay=0.0, verdict="stable", extra={"observer": {"method": "poles",
                                                                                             "outputs": ["r"]}})
        ds = xr.Dataset({"max_real": (("y", "vx"), np.array([[-1.0, -2.0, 0.5], [-3.0, -4.0, -0.2]])),
                         "status": (("y", "vx"), np.zeros((2, 3), int))},
                        coords={"vx": [10.0, 30.0, 50.0], "y": ("y", [1.0, 2.0], {"long_name": "pole scale ρ [1/s]"})},
                        attrs={"kind": "poles", "outputs": "r", "controller_poles": [-10.0, -15.0]})
        return [observer.plot_estimate(res, ref), observer.plot_observer_spectrum(sp),
                observer.plot_distributed_estimate(dz), observer.plot_observer_chart(ds)]
    if name == "step":
        return [maneuver.plot_step(_maneuver("step")), maneuver.plot_step(_maneuver("step", True))]
    if name == "frequency_check":
        return [maneuver.plot_frequency_check(_maneuver("frequency"))]
    if name in ("sine_with_dwell", "sine_with_dwell_open"):
        res = _maneuver("sine-with-dwell", name.endswith("open"))
        figs = []
        for _, fig in maneuver.sine_with_dwell_run_figures(res):   # the same figure, redrawn per run
            figs.append(_snapshot(fig))
        return [*figs, maneuver.plot_sine_with_dwell_summary(res)]
    if name == "steady_circle":
        return [maneuver.plot_steady_circle(_maneuver("steady-circle"))]
    if name == "paper":
        force, spectra, run, pde = _paper_dicts()
        return [pp.plot_typical_force(force, 1.3), pp.plot_spectra(spectra), pp.plot_states(run, "states"),
                pp.plot_pde(pde), pp.plot_ics({"1": run, "2": run}), pp.plot_speeds({"10": run, "50": run}),
                pp.plot_vx1(run, run)]
    raise KeyError(name)


class _Snapshot:
    """The overlaps (and, with SINGLETRACK_FIGURES, the PNG) of a figure that is redrawn in place."""

    def __init__(self, fig):
        self.problems = legend_overlaps(fig)
        self.png = None
        if OUT:
            import io

            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=150)
            self.png = buf.getvalue()
        self.fig = fig


def _snapshot(fig):
    return _Snapshot(fig)


CASES = ["steady", "tire_fit", "spectrum", "spectrum_closed", "bode", "simulation", "bristles", "norm", "phase_open",
         "phase_closed", "basin", "branches", "chart", "chart_stable", "observer", "step", "frequency_check",
         "sine_with_dwell", "sine_with_dwell_open", "steady_circle", "paper"]


@functools.cache
def drawn(name):
    """(figures, overlaps of each) of one case; the PNGs kept under $SINGLETRACK_FIGURES."""
    plt = style()
    out = []
    for k, f in enumerate(_figures_of(name)):
        snap = f if isinstance(f, _Snapshot) else _Snapshot(f)
        if OUT:
            Path(OUT).mkdir(parents=True, exist_ok=True)
            (Path(OUT) / f"{name}_{k}.png").write_bytes(snap.png)
        out.append(snap)
    figs = {id(s.fig): s.fig for s in out}
    for fig in figs.values():
        plt.close(fig)
    return out


@pytest.mark.parametrize("name", CASES)
def test_no_legend_covers_data(name):
    problems = [f"{name}[{k}]: {p}" for k, s in enumerate(drawn(name)) for p in s.problems]
    assert not problems, "\n".join(problems)


def test_the_overlap_check_sees_a_legend_over_a_point_a_line_and_an_image():
    """The check itself: a legend planted over a marker, over a segment between two far vertices and over
    an image is found; moved by `place_legends`, it is not."""
    plt = style()
    fig, ax = plt.subplots()
    ax.plot([0.0, 1.0], [0.98, 0.98], "-", label="a line crossing the top")   # no vertex under the legend
    ax.plot([0.9], [0.1], "o", label="a point")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.legend(loc="upper center")
    assert any("a line crossing" in p for p in legend_overlaps(fig))
    ax.legend(loc="lower right")
    assert any("a point" in p for p in legend_overlaps(fig))
    place_legends(fig)
    assert legend_overlaps(fig) == []
    fig2, ax2 = plt.subplots()
    ax2.imshow(np.zeros((3, 3)))
    ax2.plot([0, 1], [0, 1], label="x")
    ax2.legend(loc="upper right")
    assert any("AxesImage" in p for p in legend_overlaps(fig2))
    place_legends(fig2)
    assert legend_overlaps(fig2) == []
    plt.close(fig)
    plt.close(fig2)


# --- what each figure must show ----------------------------------------------------------------


def _labels(fig):
    out = []
    for ax in fig.axes:
        lg = ax.get_legend()
        if lg is not None:
            out += [t.get_text() for t in lg.get_texts()]
    for lg in fig.legends:
        out += [t.get_text() for t in lg.get_texts()]
    return out


def _texts(fig):
    return [t.get_text() for ax in fig.axes for t in ax.texts] + [t.get_text() for t in fig.texts] + \
        [fig.get_suptitle()] + [ax.get_title() for ax in fig.axes]
