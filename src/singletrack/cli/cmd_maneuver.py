"""``singletrack maneuver NAME``: a whole handling test (ISO 7401, ISO 4138, FMVSS 126), full and reduced model.

Writes ``metrics.json``, the figures and the simulation files into ``--out``. The drivers are
:data:`singletrack.response.maneuvers.MANEUVERS`. Registered on :data:`singletrack.cli.main`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from ..errors import ConfigError
from .app import common_options, files_of, finish, load_from_cli, loop_options, loop_text, main

__all__ = ["maneuver_cmd", "save_maneuver"]

_NAMES = ("step", "frequency", "sine-with-dwell", "steady-circle")


def _save_fig(fig, path, dpi=150):
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return str(path)


def save_maneuver(res, folder, plot: bool = True) -> list[str]:
    """``metrics.json``, figures and data files of a :class:`~singletrack.response.maneuvers.ManeuverResult`."""
    from ..plotting import maneuver as pm

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    (folder / "metrics.json").write_text(res.to_json(indent=2))
    files.append(str(folder / "metrics.json"))
    if res.name == "step":
        files += [str(p) for p in res.runs[0].export(folder / "full", plot=plot)]
        files += [str(p) for p in res.reduced_runs[0].export(folder / "reduced", plot=False)]
        if plot:
            files.append(_save_fig(pm.plot_step(res), folder / "step.png"))
    elif res.name == "frequency":
        files += [str(p) for p in res.runs[0].export(folder / "full", plot=False)]
        files.append(str(res.data["exact"].to_netcdf(folder / "frequency.nc")))
        if plot:
            files.append(_save_fig(pm.plot_frequency_check(res), folder / "frequency_check.png"))
    elif res.name == "sine-with-dwell":
        files.append(_series_netcdf(res, folder / "series.nc"))
        if plot:
            import matplotlib.pyplot as plt

            fig = None
            for k, fig in pm.sine_with_dwell_run_figures(res):
                amp = res.metrics["full"]["runs"][k]["amplitude_deg"]
                path = folder / f"run_{k:02d}_{amp:.0f}deg.png"
                fig.savefig(path)   # the figures' common resolution (savefig.dpi of plotting.style)
                files.append(str(path))
            if fig is not None:
                plt.close(fig)
            files.append(_save_fig(pm.plot_sine_with_dwell_summary(res), folder / "summary.png"))
    elif res.name == "steady-circle":
        files.append(_points_csv(res.metrics["points"], folder / "steady_circle.csv"))
        if plot:
            files.append(_save_fig(pm.plot_steady_circle(res), folder / "steady_circle.png"))
    return files


def _points_csv(points, path):
    keys = list(points[0])
    lines = [",".join(keys)] + [",".join(str(p.get(k)) for k in keys) for p in points]
    Path(path).write_text("\n".join(lines) + "\n")
    return str(path)


def _series_netcdf(res, path):
    import numpy as np
    import xarray as xr

    from ..protocol import ATTR_VERSION, save_dataset
    from ..version import __version__

    runs, reds = res.runs, res.reduced_runs
    longest = max([*runs, *reds], key=lambda r: r.t.size)
    t = longest.t
    amp = np.array(res.metrics["amplitudes_deg"])

    def stack(f):
        # a run that stopped early (the vehicle spins) is NaN after its last sample
        out = np.full((len(runs), t.size), np.nan)
        for k in range(len(runs)):
            v = f(k)
            out[k, : v.size] = v
        return out

    ds = xr.Dataset(
        {"delta1": (("amplitude", "t"), stack(lambda k: runs[k].U[:, 0]), {"units": "rad",
                                                                           "long_name": "applied front steering"}),
         "r_full": (("amplitude", "t"), stack(lambda k: runs[k].r), {"units": "rad/s"}),
         "beta_full": (("amplitude", "t"), stack(lambda k: runs[k].beta), {"units": "rad"}),
         "y_full": (("amplitude", "t"), stack(lambda k: runs[k].path[:, 2]), {"units": "m"}),
         "r_reduced": (("amplitude", "t"), stack(lambda k: reds[k].r), {"units": "rad/s"}),
         "y_reduced": (("amplitude", "t"), stack(lambda k: reds[k].path[:, 2]), {"units": "m"})},
        coords={"amplitude": ("amplitude", amp, {"units": "deg (handwheel)"}), "t": ("t", t, {"units": "s"})},
        attrs={"title": "FMVSS 126 sine-with-dwell series", ATTR_VERSION: __version__, "A_deg": res.metrics["A_deg"],
               "status": res.status, "message": res.message, "metrics": json.dumps(res.to_dict()["metrics"])})
    save_dataset(ds, path)
    return str(path)


@main.command("maneuver")
@click.argument("name", type=click.Choice(_NAMES), metavar="NAME")
@common_options
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Folder for metrics.json, figures and simulation files (default: maneuver_NAME).")
@click.option("--speed", type=float, default=None,
              help="Speed v_x [m/s] (default: the config's; sine-with-dwell: FMVSS 126's 80 km/h).")
@click.option("--amplitude", type=float, default=None,
              help="step: the driver's steering; frequency: its peak (default 1e-5 rad of road-wheel steering) "
                   "[° handwheel; ° road wheel with --road-wheel].")
@click.option("--road-wheel", "road_wheel", is_flag=True,
              help="--amplitude and --steer are road-wheel angles [°], not handwheel angles.")
@click.option("--amplitude-rad", type=float, default=None, hidden=True,
              help="Deprecated: frequency's road-wheel peak [rad] (the meaning of its --amplitude before).")
@click.option("--lateral-acceleration", "ay", type=float, default=4.0, show_default=True,
              help="step: steady a_y that sets the steering when --amplitude is not given [m/s²].")
@click.option("--rise-time", type=float, default=0.1, show_default=True, help="step: ramp time [s].")
@click.option("--t-end", type=float, default=None, help="step: run length [s] (default: settled).")
@click.option("--kind", type=click.Choice(["random", "swept"]), default="random", show_default=True,
              help="frequency: random multisine or swept sine.")
@click.option("--band", nargs=2, type=float, default=(0.05, 2.5), show_default=True, metavar="F_LOW F_HIGH",
              help="frequency: excited band [Hz].")
@click.option("--period", type=float, default=20.0, show_default=True, help="frequency: multisine period [s].")
@click.option("--seed", type=int, default=0, show_default=True, help="frequency: seed of the random steer.")
@click.option("--radius", type=float, default=None, help="steady-circle: constant radius [m] (else constant speed).")
@click.option("--steer", type=float, default=None,
              help="steady-circle: constant steer angle [° handwheel; ° road wheel with --road-wheel]; the speed "
                   "is swept up to --speed.")
@click.option("--points", type=int, default=40, show_default=True, help="steady-circle: a_y points.")
@click.option("--max-runs", type=int, default=None, help="sine-with-dwell: stop the series after N runs.")
@click.option("--a-from", "a_from", type=click.Choice(["slowly-increasing", "equilibrium"]),
              default="slowly-increasing", show_default=True,
              help="sine-with-dwell: A from the slowly increasing steer (FMVSS 126 S7.6) or the steady 0.3 g turn.")
@click.option("--no-plot", is_flag=True, help="Skip the figures.")
@loop_options
def maneuver_cmd(name, config, preset, sets, as_json, out, speed, amplitude, road_wheel, amplitude_rad, ay, rise_time,
                 t_end, kind, band, period, seed, radius, steer, points, max_runs, a_from, no_plot, gain, poles,
                 open_loop, closed_loop, delay):
    """Run a handling test: step, frequency, sine-with-dwell (FMVSS 126) or steady-circle (ISO 4138).

    The steering loop is the config's [controller] (the paper preset's gain and delay: closed
    loop), as for spectrum and frequency; --open-loop tests the bare vehicle, --gain/--poles/--delay
    override it. The maneuver is the driver's steering; the controller adds its feedback.
    steady-circle reports equilibria and their open-loop stability only. Steering angles are
    handwheel degrees (--road-wheel: road-wheel degrees), as the standards state them.

    Example: singletrack maneuver sine-with-dwell --preset paper --out swd
    """
    from ..checks import check_key
    from ..control.resolve import Loop
    from ..response import maneuvers as mv

    cfg = load_from_cli(config, preset, sets)
    if speed is not None:
        check_key(speed, "vehicle.vx", "--speed")
    ratio = cfg.params.vehicle.steering_ratio

    def road_wheel_rad(value, option, saturation=None):
        """A steering option [° handwheel, or ° road wheel with --road-wheel] as road-wheel radians,
        within ±π/2 (or the loop's steering limit ``saturation`` [rad]) of road-wheel steering; the
        error names the value as given, in the option's unit."""
        if value is None:
            return None
        if not math.isfinite(value):
            raise ConfigError(option, value, "a finite steering angle [° handwheel; ° road wheel with --road-wheel]")
        rad = math.radians(value) if road_wheel else math.radians(value) / ratio
        lim = math.pi / 2 if saturation is None else float(saturation)
        if abs(rad) > lim:
            unit, per = ("° road wheel", 1.0) if road_wheel else ("° handwheel", ratio)
            raise ConfigError(option, f"{value:g}{unit}",
                              f"a steering angle within ±{math.degrees(lim) * per:.4g}{unit} (±{lim:.4g} rad of "
                              "road-wheel steering" + (", controller.saturation)" if saturation is not None else ")"),
                              f"{value:g}{unit} is {rad:.4g} rad of road-wheel steering"
                              + ("" if road_wheel else f" (vehicle.steering_ratio = {ratio:g})") + ".")
        return rad

    if amplitude_rad is not None:
        import warnings

        if amplitude is not None:
            raise ConfigError("--amplitude-rad", amplitude_rad, "either --amplitude [°] or the deprecated "
                              "--amplitude-rad [rad], not both")
        warnings.warn("--amplitude-rad is deprecated: give --road-wheel --amplitude DEG (road-wheel degrees) or "
                      "--amplitude DEG (handwheel degrees)", DeprecationWarning, stacklevel=1)
    loop = None
    if name != "steady-circle":
        from ..linearization import zero_equilibrium
        from .cmd_spectrum import _loop

        v = speed if speed is not None else (mv.FMVSS126["speed"] if name == "sine-with-dwell" else None)
        model = mv._model(cfg, v)
        F, d, source = _loop(cfg, model, zero_equilibrium(model), open_loop, gain, poles, delay, closed_loop)
        loop = Loop.of(F, float(d) if F is not None else 0.0, mv.maneuver_loop(cfg, model, open_loop=True).saturation,
                       "open loop" if F is None else source)
        if loop.closed and "outputs" in cfg["observer"]:
            import warnings

            warnings.warn("the maneuvers feed back the state X itself: the config's [observer] is not used "
                          "(spectrum and frequency use it)", stacklevel=1)
    elif open_loop or closed_loop or gain is not None or poles is not None or delay is not None:
        raise ConfigError("--gain/--poles/--open-loop/--closed-loop/--delay", "given",
                          "no loop options for steady-circle",
                          "steady-circle reports the equilibria and their open-loop stability; the loop "
                          "options apply to step, frequency and sine-with-dwell.")
    if name == "step":
        if rise_time is None or not (math.isfinite(rise_time) and rise_time > 0):
            raise ConfigError("--rise-time", rise_time, "a rise time > 0 [s]")
        check_key(rise_time, "input.rise_time", "--rise-time")
        delta = road_wheel_rad(amplitude, "--amplitude", loop.saturation)
        res = mv.step_maneuver(cfg, delta=delta, lateral_acceleration=ay, rise_time=rise_time, t_end=t_end,
                               speed=speed, loop=loop)
    elif name == "frequency":
        if band[0] <= 0 or band[1] <= band[0]:
            raise ConfigError("--band", list(band), "0 < F_LOW < F_HIGH [Hz]",
                              "A random steer needs its band of frequencies.")
        amp = amplitude_rad if amplitude_rad is not None else road_wheel_rad(amplitude, "--amplitude", loop.saturation)
        res = mv.frequency_maneuver(cfg, amplitude=1e-5 if amp is None else amp, kind=kind, band=band,
                                    period=period, seed=seed, speed=speed, loop=loop)
    elif name == "sine-with-dwell":
        res = mv.sine_with_dwell_maneuver(cfg, speed=speed, max_runs=max_runs, loop=loop, a_source=a_from)
    else:
        st = road_wheel_rad(steer, "--steer")
        res = mv.steady_circle_maneuver(cfg, radius=radius, speed=speed, n=points, steer=st)
    res.metrics["loop_text"] = loop_text(loop) if loop is not None else (
        "open loop (steady states: equilibria and their open-loop stability)")
    folder = Path(out) if out is not None else Path(f"maneuver_{name}")
    files = save_maneuver(res, folder, plot=not no_plot)
    d = res.to_dict()
    d["files"] = files_of(files, folder)
    finish(as_json, d, lambda: _print(d), failed=not res.success,
           wrote=f"wrote {len(files)} files into {folder}" if files else None)


#: what each maneuver is, for the first line of its report
_TITLES = {"step": "ISO 7401 step steer", "frequency": "ISO 7401 random/swept steer against the exact response",
           "sine-with-dwell": "FMVSS 126 sine with dwell", "steady-circle": "ISO 4138 steady-state circular driving"}


def unit_of(units: dict, key: str) -> str:
    """The unit of a metric from a result's ``units`` (patterns such as ``response_time_*`` included)."""
    if key in units:
        return units[key]
    for pat, u in units.items():
        if pat.endswith("*") and key.startswith(pat[:-1]):
            return u
    return ""


def _scalars(full: dict, red: dict, units: dict, skip=()) -> list[list[str]]:
    """Rows (metric, full, reduced) of the scalar metrics, with their units."""
    from ._shared import quantity

    rows = []
    for k, v in full.items():
        if k in skip or not (v is None or isinstance(v, (int, float))) or isinstance(v, bool):
            continue
        rv = red.get(k) if isinstance(red, dict) else None
        u = unit_of(units, k)
        rows.append([k, quantity(v, u), quantity(rv, u)])
    return rows


def _verdict(v) -> str:
    return "incomplete" if v is None else ("pass" if v else "FAIL")


def _swd_run(row: dict, lim: dict) -> list[str]:
    """One sine-with-dwell run: the three S5.2 values, the verdict and the criterion that decided it."""
    from ._shared import number

    if "error" in row or row.get("ratio_1_00") is None:
        return [number(row["amplitude_deg"]), number(row["amplitude_over_A"], 3), "—", "—", "—",
                f"FAIL: {row.get('run_message') or row.get('error', 'no metrics')}"]
    crit = [("1.00 s", row["ratio_1_00"], lim["ratio_1_00"], row["pass_ratio_1_00"], "≤", ">"),
            ("1.75 s", row["ratio_1_75"], lim["ratio_1_75"], row["pass_ratio_1_75"], "≤", ">")]
    if row["pass_responsiveness"] is not None:
        crit.append(("Y", row["lateral_displacement"], lim["lateral_displacement"], row["pass_responsiveness"], "≥",
                     "<"))
    failed = [c for c in crit if not c[3]]
    if row.get("run_status", 0) < 0:
        why = f"FAIL: {row.get('run_message', 'the run stopped')}"
    elif failed:
        why = "FAIL: " + ", ".join(f"{n} {number(v, 3)} {bad} {number(lm, 3)}" for n, v, lm, _, _, bad in failed)
    else:
        # the closest criterion: the smallest margin relative to its limit
        n, v, lm, _, op, _ = min(crit, key=lambda c: abs(c[2] - c[1]) / c[2])
        why = f"pass (closest: {n} {number(v, 3)} {op} {number(lm, 3)})"
    return [number(row["amplitude_deg"]), number(row["amplitude_over_A"], 3), number(row["ratio_1_00"], 3),
            number(row["ratio_1_75"], 3), number(row["lateral_displacement"], 3), why]


def maneuver_text(d) -> str:
    """The text report of ``singletrack maneuver`` from its JSON ``d``: one fact per line, every
    number with its unit, tables within 100 columns, the verdicts with the margins that decided them."""
    from ._shared import paragraph, quantity, table

    m, units = d["metrics"], d["units"]
    out = [paragraph(f"{d['maneuver']} ({_TITLES.get(d['maneuver'], d['maneuver'])}), "
                     f"{m.get('loop_text', '')}"),
           paragraph(f"status {d['status']}: {d['message']} ({d['wall_time']:.3g} s)")]
    full, red = m.get("full", {}), m.get("reduced", {})
    head = ["metric", "full ODE-PDE", "reduced (τ_z → 0)"]
    if d["maneuver"] == "step":
        out.append(f"v_x = {quantity(m['vx'], 'm/s')}; the driver's step δ1 = {quantity(m['delta'], 'rad', 5)} "
                   f"(handwheel {quantity(m['delta_handwheel_deg'], '°')}), rise time {quantity(m['rise_time'], 's')}")
        out.append(table(_scalars(full, red, units), head))
        out.append(f"exact zero-frequency yaw-rate gain {quantity(m['exact_zero_frequency_yaw_rate_gain'], '1/s', 6)}")
    elif d["maneuver"] == "frequency":
        out.append(paragraph(f"v_x = {quantity(m['vx'], 'm/s')}; {m['kind']} steer, road-wheel peak "
                             f"{quantity(m['amplitude'], 'rad')}, band {m['band'][0]:g} to {m['band'][1]:g} Hz; "
                             f"{m['lines']} lines compared up to {m['f_max']:g} Hz"))
        rows = []
        for o, w in full.items():
            r = red.get(o, {})
            rows.append([o, quantity(None if w["max_abs_gain_error"] is None else 100 * w["max_abs_gain_error"], "%"),
                         quantity(w["max_abs_phase_error_deg"], "°"), quantity(w["min_coherence"], "", 5),
                         quantity(100 * r["max_abs_gain_difference_to_full"], "%"),
                         quantity(r["max_abs_phase_difference_to_full_deg"], "°")])
        out.append(table(rows, ["output", "H1 gain error", "phase error", "min coherence", "reduced gain",
                                "reduced phase"]))
        out.append(paragraph("errors: max |H1/G − 1| and max |arg(H1/G)| against the exact full response G; "
                             "reduced: its difference to G"))
    elif d["maneuver"] == "sine-with-dwell":
        gap = m["A_relative_difference"]
        out.append(paragraph(
            f"v_x = {quantity(m['vx'], 'm/s')}; A = {quantity(m['A_deg'], '°')} handwheel from the {m['A_source']}; "
            f"slowly increasing steer {quantity(m['A_slowly_increasing_deg'], '°')} (reduced "
            f"{quantity(m['A_slowly_increasing_reduced_deg'], '°')}), steady 0.3 g turn "
            f"{quantity(m['A_equilibrium_deg'], '°')}"
            + ("" if gap is None else f"; gap {100 * gap:+.1f} %"
               + (f" (FLAGGED: above {100 * m['A_gap_flag_level']:.0f} %)" if m["A_gap_flagged"] else ""))))
        lim = m["limits"]
        out.append(paragraph(f"limits (S5.2): r(COS + 1.00 s)/ψ̇_peak ≤ {lim['ratio_1_00']:g}, r(COS + 1.75 s)/ψ̇_peak "
                             f"≤ {lim['ratio_1_75']:g}, Y(BOS + 1.07 s) ≥ {lim['lateral_displacement']:g} m from "
                             f"{lim['responsiveness_from']:g}A on"))
        hdr = ["amp. [°]", "/A", "ratio 1.00", "ratio 1.75", "Y [m]", "verdict"]
        for which, mm in (("full ODE-PDE", full), ("reduced (τ_z → 0)", red)):
            out.append(f"{which}: series {_verdict(mm['pass'])}"
                       + ("" if m["complete"] else f" ({len(mm['runs'])} of {m['runs_planned']} runs)"))
            out.append(table([_swd_run(r, lim) for r in mm["runs"]], hdr, align="rrrrrl"))
    elif d["maneuver"] == "steady-circle":
        what = {"constant speed": f"constant speed v_x = {quantity(m['vx'], 'm/s')}",
                "constant radius": f"constant radius R = {quantity(m['radius'], 'm')}",
                "constant steer angle": f"constant steer angle {quantity(m['steer_handwheel_deg'], '°')} handwheel"}
        out.append(f"{what[m['method']]}; {len(m['points'])} steady turns"
                   + ("; the friction limit was reached" if m["limit_reached"] else ""))
        out.append(table(_scalars(full, red, units, skip=("linear_max", "fit_points")), head))
        if "understeer_gradient_linear" in full:
            fr = full["fit_range"]
            out.append(paragraph(
                f"understeer gradient fitted on the stable branch over a_y = {fr[0]:.3g} to {fr[1]:.3g} m/s² "
                f"({full['fit_points']} points, the linear range): {full['understeer_gradient_deg_per_g']:.4g} °/g; "
                f"linear value l·K from C̃: {full['understeer_gradient_linear_deg_per_g']:.4g} °/g "
                f"({100 * full['understeer_gradient_difference']:+.1f} %"
                + (", WARNING: above 5 %)" if full["understeer_gradient_warning"] else ")")))
        if full.get("folds"):
            pts = m["points"]
            at = full.get("fold_ay") or [pts[k]["ay"] for k in full["folds"]]
            out.append(("folds of the steering curve (roots of dδ/da_y) at a_y = " if "fold_ay" in full
                        else "folds of the steering curve between the sweep's points at a_y = ")
                       + ", ".join(f"{a:.7g} m/s²" for a in at))
    if d["verdict_differs"]:
        out.append(paragraph("the distributed tire changes the verdict at: " + "; ".join(d["verdict_differs"])))
    else:
        out.append("the full and the reduced model give the same verdicts")
    return "\n".join(out)


def _print(d):
    click.echo(maneuver_text(d))
