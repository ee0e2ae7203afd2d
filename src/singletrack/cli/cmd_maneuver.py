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
from .app import common_options, files_of, finish, load_from_cli, loop_options, main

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
              help="step: handwheel angle [°]; frequency: road-wheel peak [rad] (default 1e-5).")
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
              help="steady-circle: constant steer angle, handwheel [°]; the speed is swept up to --speed.")
@click.option("--points", type=int, default=40, show_default=True, help="steady-circle: a_y points.")
@click.option("--max-runs", type=int, default=None, help="sine-with-dwell: stop the series after N runs.")
@click.option("--no-plot", is_flag=True, help="Skip the figures.")
@loop_options
def maneuver_cmd(name, config, preset, sets, as_json, out, speed, amplitude, ay, rise_time, t_end, kind, band, period,
                 seed, radius, steer, points, max_runs, no_plot, gain, poles, open_loop, closed_loop, delay):
    """Run a handling test: step, frequency, sine-with-dwell (FMVSS 126) or steady-circle (ISO 4138).

    The steering loop is the config's [controller] (the paper preset's gain and delay: closed
    loop), as for spectrum and frequency; --open-loop tests the bare vehicle, --gain/--poles/--delay
    override it. The maneuver is the driver's steering; the controller adds its feedback.
    steady-circle reports equilibria and their open-loop stability only.

    Example: singletrack maneuver sine-with-dwell --preset paper --out swd
    """
    from ..checks import check_key
    from ..control.resolve import Loop
    from ..response import maneuvers as mv

    cfg = load_from_cli(config, preset, sets)
    if speed is not None:
        check_key(speed, "vehicle.vx", "--speed")
    loop = None
    if name != "steady-circle":
        from ..linearization import zero_equilibrium
        from .cmd_spectrum import _loop

        v = speed if speed is not None else (mv.FMVSS126["speed"] if name == "sine-with-dwell" else None)
        model = mv._model(cfg, v)
        F, d, source = _loop(cfg, model, zero_equilibrium(model), open_loop, gain, poles, delay, closed_loop)
        loop = Loop.of(F, float(d) if F is not None else 0.0, mv.maneuver_loop(cfg, model, open_loop=True).saturation,
                       "open loop" if F is None else source)
    elif open_loop or closed_loop or gain is not None or poles is not None or delay is not None:
        raise ConfigError("--gain/--poles/--open-loop/--closed-loop/--delay", "given",
                          "no loop options for steady-circle",
                          "steady-circle reports the equilibria and their open-loop stability; the loop "
                          "options apply to step, frequency and sine-with-dwell.")
    if name == "step":
        if rise_time is None or not (math.isfinite(rise_time) and rise_time > 0):
            raise ConfigError("--rise-time", rise_time, "a rise time > 0 [s]")
        check_key(rise_time, "input.rise_time", "--rise-time")
        delta = None if amplitude is None else math.radians(amplitude) / cfg.params.vehicle.steering_ratio
        res = mv.step_maneuver(cfg, delta=delta, lateral_acceleration=ay, rise_time=rise_time, t_end=t_end,
                               speed=speed, loop=loop)
    elif name == "frequency":
        if band[0] <= 0 or band[1] <= band[0]:
            raise ConfigError("--band", list(band), "0 < F_LOW < F_HIGH [Hz]",
                              "A random steer needs its band of frequencies.")
        res = mv.frequency_maneuver(cfg, amplitude=1e-5 if amplitude is None else amplitude, kind=kind, band=band,
                                    period=period, seed=seed, speed=speed, loop=loop)
    elif name == "sine-with-dwell":
        res = mv.sine_with_dwell_maneuver(cfg, speed=speed, max_runs=max_runs, loop=loop)
    else:
        st = None if steer is None else math.radians(steer) / cfg.params.vehicle.steering_ratio
        res = mv.steady_circle_maneuver(cfg, radius=radius, speed=speed, n=points, steer=st)
    folder = Path(out) if out is not None else Path(f"maneuver_{name}")
    files = save_maneuver(res, folder, plot=not no_plot)
    d = res.to_dict()
    d["files"] = files_of(files, folder)
    finish(as_json, d, lambda: _print(d), failed=not res.success,
           wrote=f"wrote {len(files)} files into {folder}" if files else None)


def _print(d):
    from rich.console import Console

    c = Console()
    c.print(f"[bold]{d['maneuver']}[/bold]: status {d['status']} ({d['message']}), {d['wall_time']:.2f} s")
    m = d["metrics"]
    if "loop" in m:
        c.print("open loop" if m["loop"] == "open" else
                f"closed loop: F = {m['gain']} from {m['gain_source']}, δ_U = {m['delay']:g} s")
    full, red = m.get("full", {}), m.get("reduced", {})
    if "pass" in full:
        def verdict(v):
            return "incomplete" if v is None else ("pass" if v else "FAIL")

        c.print(f"  verdict: full {verdict(full['pass'])}   reduced {verdict(red.get('pass'))}")
    for k, v in full.items():
        if k == "pass":
            continue
        if isinstance(v, (int, float)) or v is None:
            rv = red.get(k) if isinstance(red, dict) else None
            c.print(f"  {k}: full {v}   reduced {rv}")
    if d["verdict_differs"]:
        c.print("distributed tire changes the verdict at: " + "; ".join(d["verdict_differs"]))
    else:
        c.print("the full and the reduced model give the same verdicts")
