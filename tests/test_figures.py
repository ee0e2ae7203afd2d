"""Every figure type of `singletrack.plotting`, drawn on small cases: no legend covers data, and
no title, label, text or legend reaches beyond the figure (`singletrack.plotting.text_outside`).

The check is `singletrack.plotting.legend_overlaps`: each legend's window extent against the
display geometry of every data artist (line vertices and segments, scatter offsets, contour and
filled paths, meshes, images, patches) of every axes of the figure. Set
``SINGLETRACK_FIGURES=DIR`` to keep each figure as ``DIR/<case>.png`` for viewing.

Beside the legend rule, each figure's own test checks what the figure must show (labels of the
criteria lines, the markers, the panels), read back from the drawn artists. (`plot_speeds` of
`plotting.paper` is `plot_ics`' drawing, `_norm_plot`, with other labels: it is not drawn twice.)
"""

from __future__ import annotations

import functools
import math
import os
import types
import warnings
from pathlib import Path

import matplotlib
import numpy as np
import pytest

import singletrack as st
from singletrack.config import load_config
from singletrack.params import paper
from singletrack.plotting import legend_overlaps, place_legends, style, text_outside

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
    if name == "sine-with-dwell":   # two runs in closed loop: the figure redrawn in place once
        with warnings.catch_warnings():   # "A of the slowly increasing steer … differ": the maneuver's own note
            warnings.simplefilter("ignore", UserWarning)
            return mv.sine_with_dwell_maneuver(_cfg20(), max_runs=1 if open_loop else 2, loop=loop)
    return mv.steady_circle_maneuver(_cfg20(), n=16)


@functools.cache
def _basin_case():
    return st.basin(None, "beta:-0.1:0.1:7", "r:-0.3:0.3:7", t_end=1.0, refine=2, execution=SERIAL)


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
    ob = design_observer(m, red, ["r", "ay"], sim={"initial": "equilibrium"}, process_noise=[1e-4, 1e-2],
                         measurement_noise=[1e-6, 1e-3])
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
    from singletrack.plotting import (
        basin,
        branches,
        chart,
        frequency,
        maneuver,
        observer,
        phase,
        simulation,
        spectrum,
        steady,
        tire,
    )
    from singletrack.plotting import paper as pp

    if name == "steady":
        return [steady.plot_steady(_model(), marks=[0.01, 0.05])]
    if name == "tire_fit":
        from singletrack.calibration.fitting import import_tir

        return [tire.plot_tire_fit(import_tir(TIR, 4000.0))]
    if name == "spectrum":
        return [spectrum.plot_spectrum(st.spectrum(_model(), count=40))]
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
        from singletrack.cli.app import loop_report
        from singletrack.control.resolve import Loop

        F = st.design(st.reduce(_model()), (-10, -15)).F
        P = st.phase_portrait(paper(), n=2, t_end=1.0, full=True, gain=F, delay=0.0, saturation=0.2)
        # the command's title: its loop in words, long enough to reach past the narrowed axes
        return [phase.plot_phase(P, loop=loop_report(Loop.of(F, 0.0, 0.2, "controller.gain")))]
    if name == "basin":
        return [basin.plot_basin(_basin_case().to_xarray())]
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
        import xarray as xr

        from singletrack.control.distributed import distributed_estimate

        d = distributed_estimate(res, m)
        keep = [k for k in ("error_observer", "error_quasi_static", "Fy", "Fy_hat") if k in d]
        dz = xr.Dataset({k: (("t_z", "axle"), np.asarray(d[k], dtype=float)) for k in keep},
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
        return [maneuver.plot_step(_maneuver("step"))]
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
                pp.plot_pde(pde), pp.plot_ics({"1": run, "2": run}), pp.plot_vx1(run, run)]
    raise KeyError(name)


class _Snapshot:
    """The overlaps (and, with SINGLETRACK_FIGURES, the PNG) of a figure that is redrawn in place."""

    def __init__(self, fig):
        self.problems = legend_overlaps(fig)
        self.problems += text_outside(fig, draw=fig.stale)
        self.png = None
        if OUT:
            import io

            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=150)
            self.png = buf.getvalue()
        self.fig = fig


def _snapshot(fig):
    return _Snapshot(fig)


CASES = ["steady", "tire_fit", "spectrum", "bode", "simulation", "bristles", "norm", "phase_open",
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


def test_a_title_too_wide_for_the_figure_is_seen_and_wrapped_by_the_title_rule():
    """The check itself: a centred title wider than the figure, and a suptitle with mathtext, are
    found cut; `place_legends` wraps both at spaces (never inside $…$) and then nothing is cut."""
    plt = style()
    fig, ax = plt.subplots(figsize=(4.0, 3.0))
    ax.plot([0, 1], [0, 1], label="a line")
    ax.legend(loc="upper left")
    long = "closed loop with the config's controller (F = [[2.038,-0.458],[0,0]], δ_U = 0.02 s), " * 2
    ax.set_title(long.strip())
    fig.suptitle("Spectrum at $v_x = 50$ m/s and " + "a long tail of words " * 6)
    cut = text_outside(fig)
    assert any("title" in c for c in cut) and any("figure text" in c for c in cut), cut
    place_legends(fig)
    assert text_outside(fig) == []
    assert "\n" in ax.get_title() and ax.get_title().replace("\n", " ") == long.strip()
    assert "$v_x = 50$" in fig.get_suptitle()
    plt.close(fig)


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


def _fig(name, k=0):
    """The k-th figure of a case (drawn and checked once, by `drawn`)."""
    return drawn(name)[k].fig


def test_sine_with_dwell_run_marks_the_criteria_and_the_driver_steering():
    """The lines COS + 1.00 s, COS + 1.75 s, BOS + 1.07 s labelled with their values, BOS, COS and
    ψ̇_peak marked, the 1.83 m limit drawn; in closed loop the driver's sine with dwell beside the
    applied steering; the size of the other figures."""
    res = _maneuver("sine-with-dwell")
    fig = _fig("sine_with_dwell")   # the series' figure, redrawn in place: it shows the last run
    labels = " | ".join(_labels(fig))
    row = res.metrics["full"]["runs"][-1]
    for words in ("COS + 1.00 s: r/ψ̇_peak", "COS + 1.75 s: r/ψ̇_peak", "BOS + 1.07 s: |Y| =", "BOS (beginning",
                  "COS (completion", "ψ̇_peak =", "1.83 m", "driver's sine with dwell", "applied steering"):
        assert words in labels, words
    assert f"COS + 1.00 s: r/ψ̇_peak = {round(100 * row['ratio_1_00'], 1) + 0.0:.1f} % full" in labels
    assert tuple(fig.get_size_inches()) == (11.0, 8.0)
    # the driver's steering is the maneuver's (A/i_s sine with dwell), the applied one adds the feedback
    drv = np.asarray(res.data["driver_steering"][-1])
    run = res.runs[-1]
    assert np.max(np.abs(drv)) == pytest.approx(math.radians(row["amplitude_deg"]) / res.metrics["steering_ratio"])
    assert np.max(np.abs(run.U[:, 0] - drv)) > 1e-3
    # open loop: one steering line, the handwheel angle
    assert "driver's sine with dwell" in " | ".join(_labels(_fig("sine_with_dwell_open")))


def test_sine_with_dwell_summary_says_a_cut_series_has_no_verdict_and_where_5A_lies():
    res = _maneuver("sine-with-dwell")   # max_runs = 2: the series is cut short
    assert not res.metrics["complete"]
    fig = drawn("sine_with_dwell")[-1].fig
    head = fig.get_suptitle().replace("\n", " ")
    assert f"series incomplete (2 of {res.metrics['runs_planned']} amplitudes): no FMVSS 126 verdict" in head
    assert "PASS" not in head and "FAIL" not in head
    assert any(lab.startswith("5A = ") and "not tested" in lab for lab in _labels(fig))


def test_a_failed_sine_with_dwell_run_says_which_criterion_failed():
    from singletrack.plotting.maneuver import plot_sine_with_dwell_run

    res = _maneuver("sine-with-dwell")
    m = res.metrics
    bad = dict(m["full"]["runs"][0], ratio_1_75=0.31, pass_ratio_1_75=False, **{"pass": False})
    fig = plot_sine_with_dwell_run(res.runs[0], res.reduced_runs[0], bad, m["reduced"]["runs"][0],
                                   steering_ratio=m["steering_ratio"], t_bos=m["t_bos"], t_cos=m["t_cos"],
                                   limits=m["limits"], loop=m)
    head = fig.get_suptitle()
    assert "full FAIL (r(COS+1.75 s)/ψ̇_peak = 31.0 % > 20.0 %)" in head and "reduced pass" in head
    style().close(fig)


def test_bode_starts_below_the_slowest_pole_draws_beta_and_labels_1_hz():
    fr, met = _frequency()
    fig = _fig("bode")
    titles = [ax.get_title() for ax in fig.axes]
    assert any(t.startswith("β/δ₁") for t in titles)
    labels = " | ".join(_labels(fig))
    assert f"1 Hz: ISO 7401 phase lag {met['full']['phase_lag_r_1hz']:.3g}°" in labels
    assert "resonance (full)" in labels or "full: no resonance" in labels
    assert "resonance (reduced)" in labels or "reduced: no resonance" in labels
    # the default band starts two decades below the slowest pole: the phase of r/δ₁ within 1° of its steady value
    g = fr.response("r", "full", "delta1")
    assert abs(math.degrees(np.angle(g[0] / fr.steady_full["r"][0]))) < 1.0
    # one tick style per axis: all decades plain or all 10ⁿ
    for axis in [a for ax in fig.axes for a in (ax.xaxis, ax.yaxis)]:
        texts = [t.get_text() for t in axis.get_ticklabels() if t.get_text()]
        powers = [any(c in t for c in "⁰¹²³⁴⁵⁶⁷⁸⁹") for t in texts]
        assert all(powers) or not any(powers), texts


def test_bode_marks_each_models_resonance_where_there_is_one():
    from singletrack.cli.cmd_frequency import frequency_dict
    from singletrack.plotting.frequency import plot_bode

    _, fr, met = frequency_dict(load_config(preset="paper"))   # the config's controller: a resonance
    assert met["full"]["resonance_frequency"] is not None and met["reduced"]["resonance_frequency"] is not None
    fig = plot_bode(fr, metrics=met["full"], reduced_metrics=met["reduced"])
    labels = " | ".join(_labels(fig))
    assert f"resonance (full): {met['full']['resonance_frequency']:.3g} Hz" in labels
    assert f"resonance (reduced): {met['reduced']['resonance_frequency']:.3g} Hz" in labels
    assert "closed loop" in fig.get_suptitle()
    style().close(fig)


def test_frequency_check_errors_on_log_axes_with_the_tolerance():
    fig = _fig("frequency_check")
    gain_ax, phase_ax = fig.axes[1], fig.axes[2]
    for ax in (gain_ax, phase_ax):
        assert ax.get_yscale() == "log"
        assert any(str(ln.get_label()).startswith("tolerance") for ln in ax.get_lines())
        ys = np.concatenate([ln.get_ydata() for ln in ax.get_lines() if str(ln.get_label()).endswith("/δ₁")])
        lo, hi = ax.get_ylim()
        assert np.all(ys > 0) and lo <= ys.min() and hi >= ys.max()


def test_steady_circle_labels_the_fold_draws_the_fit_and_flags_large_sideslip():
    res = _maneuver("steady-circle")
    fig = _fig("steady_circle")
    labels = " | ".join(_labels(fig))
    assert "fitted steering gradient" in labels
    if res.metrics["full"]["folds"]:
        assert "fold of the equilibrium branch" in labels
    beta = np.degrees([p["beta"] for p in res.metrics["points"]])
    assert np.max(np.abs(beta)) > 10.0    # this small case reaches beyond the small-angle range
    assert "beyond the small-angle model" in labels and "small-angle range" in fig.get_suptitle()


def test_phase_portrait_marks_undecided_ends_unstable_manifolds_and_the_closed_loop_from_x0():
    fig = _fig("phase_open")
    labels = " | ".join(_labels(fig))
    assert "unstable manifold of a saddle" in labels and "separatrix" in labels
    assert "undecided" in labels           # t_end = 1.5 s: some trajectories end between attractors
    closed = _fig("phase_closed")
    labels = " | ".join(_labels(closed))
    assert "trajectories from X₀" in labels
    assert any(type(t).__name__ == "Annotation" for t in closed.axes[0].texts)   # arrows


def test_basin_legend_names_every_marker_hatches_inferred_cells_and_overlays_separatrices():
    fig = _fig("basin")
    labels = " | ".join(t.get_text() for lg in fig.legends for t in lg.get_texts())
    for words in ("saddle", "stable node", "X₀", "ray", "separatrix", "inferred from the reduced map"):
        assert words in labels, words
    # the hatch covers exactly the inferred cells: each inferred cell's centre, no simulated one's
    ds = _basin_case().to_xarray()
    inf = np.asarray(ds["full_inferred"].values, dtype=bool)
    assert 0 < inf.sum() < inf.size
    hatched = [p for p in fig.axes[0].patches if p.get_hatch()]
    assert len(hatched) == 1
    path = hatched[0].get_path()
    B, R = np.meshgrid(np.degrees(ds["beta"].values), np.degrees(ds["r"].values))
    inside = path.contains_points(np.column_stack([B.ravel(), R.ravel()])).reshape(inf.shape)
    assert np.array_equal(inside, inf)


def test_branch_insets_have_axis_labels():
    fig = _fig("branches")
    insets = [a for ax in fig.axes for a in ax.child_axes]
    assert insets and all(a.get_xlabel() and a.get_ylabel() for a in insets)


def test_observer_errors_one_unit_per_axis_and_the_loop_with_its_observer_in_the_heading():
    fig = _fig("observer")
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    assert "β̂ − β [rad]" in ylabels and "r̂ − r [rad/s]" in ylabels
    head = fig.get_suptitle().replace("\n", " ")
    assert "closed loop with" in head and "δ_U = 0 s" in head and "observer of r, ay" in head, head


def test_simulation_has_the_norm_panel_aligned_zeros_and_its_loop_in_the_heading():
    fig = _fig("simulation")
    assert any("‖" in ax.get_ylabel() for ax in fig.axes)
    assert "\nopen loop" in fig.get_suptitle()   # the run's loop, read from its resolved config
    a = fig.axes[0]
    twin = next(ax for ax in fig.axes[1:] if np.allclose(ax.get_position().bounds, a.get_position().bounds))
    assert a.transData.transform((0.0, 0.0))[1] == pytest.approx(twin.transData.transform((0.0, 0.0))[1], abs=0.5)


def test_chart_panel_a_is_coloured_by_max_real():
    """An all-stable chart shows the values of max Re λ (a colour per cell), not one grey square."""
    from matplotlib.collections import QuadMesh

    for name in ("chart", "chart_stable"):
        fig = _fig(name)
        mesh = next(c for c in fig.axes[0].collections if isinstance(c, QuadMesh))
        vals = np.asarray(mesh.get_array(), dtype=float)
        assert np.unique(vals[np.isfinite(vals)]).size > 2, name
        assert any("max Re λ" in ax.get_ylabel() for ax in fig.axes)   # the colour bar


def test_save_figure_writes_the_pixels_savefig_writes(tmp_path):
    """`save_figure` writes the pixels of the legend check's draw where nothing drew the figure since,
    byte for byte what ``savefig`` writes; after a draw without rendering (which blanks those pixels) or
    a change it draws again. (Each file from a fresh figure without a layout engine: ``savefig`` lays
    out nothing, and leaves the engine of ``figure.constrained_layout.use`` behind it.)"""
    from singletrack.plotting import save_figure

    plt = style()

    def figure(title=""):
        fig, ax = plt.subplots(figsize=(3.0, 2.0), dpi=150, layout="none")
        ax.plot([0.0, 1.0], [0.0, 1.0], label="a line")
        ax.legend()
        ax.set_title(title)
        return fig

    def saved(name, fig, how):
        how(fig, tmp_path / name)
        plt.close(fig)
        return (tmp_path / name).read_bytes()

    def checked(fig, then=None):
        place_legends(fig)
        if then is not None:
            then(fig)
        return fig

    plain = saved("plain.png", figure(), lambda f, p: f.savefig(p, dpi=150))
    assert saved("a.png", checked(figure()), save_figure) == plain
    assert saved("b.png", checked(figure(), lambda f: f.draw_without_rendering()), save_figure) == plain
    changed = saved("c.png", checked(figure(), lambda f: f.axes[0].set_title("changed")), save_figure)
    assert changed == saved("d.png", figure("changed"), lambda f, p: f.savefig(p, dpi=150)) != plain


@functools.cache
def _closed_frequency():
    """``frequency``'s (JSON, response, metrics) of the preset: its controller's closed loop."""
    from singletrack.cli.cmd_frequency import frequency_dict

    return frequency_dict(load_config(preset="paper"))


def test_closed_loop_bode_log_ticks_are_not_mixed():
    """The closed-loop Bode (the preset's controller) labelled the a_y gain axis "10⁰, 2×10⁰, … 6×10¹, 10²":
    decades and multiples of them in one axis. Minor ticks count too; interfaces of 1bf5f6e only."""
    from singletrack.plotting.frequency import plot_bode

    _, fr, met = _closed_frequency()
    fig = plot_bode(fr, metrics=met["full"])
    fig.canvas.draw()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            texts = [t.get_text() for minor in (False, True) for t in axis.get_ticklabels(minor=minor)
                     if t.get_text()]
            assert not [t for t in texts if "×" in t or "times" in t], texts
            powers = [any(c in t for c in "⁰¹²³⁴⁵⁶⁷⁸⁹") or "^" in t for t in texts]
            assert all(powers) or not any(powers), texts
    style().close(fig)


def test_closed_loop_bode_title_states_the_controller():
    """The preset's closed loop was titled "(closed loop, δ_U = 0.02 s)": not which controller; interfaces
    of 1bf5f6e only."""
    from singletrack.plotting.frequency import plot_bode

    _, fr, met = _closed_frequency()
    fig = plot_bode(fr, metrics=met["full"])
    F = np.array(load_config(preset="paper")["controller"]["gain"])
    head = fig.get_suptitle()
    assert "closed loop" in head and "δ_U = 0.02 s" in head
    assert "F = " in head and all(f"{g:.4g}" in head for g in F[0])   # the gain's values, in whatever layout
    style().close(fig)
