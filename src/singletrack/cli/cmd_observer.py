"""``singletrack observer``: design the ``[observer]`` of a config on the reduced model.

Prints the gain L, the observer poles eig(Ã₁ − L C_y), the method (Ackermann, python-control
``place`` or ``lqe``) and the PBH detectability witness. The outputs, poles and noise
intensities come from the config's ``[observer]`` table, with ``--set observer.KEY=VALUE``
overrides (``docs/observer.md``). Registered on :data:`singletrack.cli.main`.
"""

from __future__ import annotations

import click

from ..errors import ConfigError
from ._shared import dask_options, execution_from_cli, interrupt_note
from .app import common_options, finish, load_from_cli, main, op_options, operating_point

__all__ = ["observer_cmd", "observer_chart_cmd"]


@main.command("observer")
@common_options
@op_options
def observer_cmd(config, preset, sets, as_json, delta1, delta2, yaw_rate, ay):
    """Design the [observer] of the config on the reduced model and check detectability.

    Example: singletrack observer --set 'observer.outputs=["r"]' --set 'observer.poles=[-20, -25]' --json
    """
    from ..control.observer import observer_from_section
    from ..model import SingleTrack
    from ..reduced import reduce

    cfg = load_from_cli(config, preset, sets)
    sec = cfg["observer"]
    if "outputs" not in sec:
        raise ConfigError("observer.outputs", None, 'a list of measured outputs, e.g. ["r", "ay"]',
                          "Give an [observer] section, or --set 'observer.outputs=[\"r\"]' with poles or noise.")
    model = SingleTrack(cfg.params)
    eq = operating_point(model, delta1, delta2, yaw_rate, ay)
    red = reduce(model, eq)
    ob = observer_from_section(sec, model, red)
    out = ob.to_dict()
    out.update({"equilibrium": eq.to_dict(), "reduced_eigenvalues_open": red.to_dict()["eigenvalues"]})
    if as_json:
        finish(True, out)
        return
    click.echo(f"{ob.method} observer on outputs {list(ob.outputs)}")
    for k, o in enumerate(ob.outputs):
        click.echo(f"L[:, {k}] ({o}) = [{ob.L[0, k]:.6g}, {ob.L[1, k]:.6g}]")
    ev = ", ".join(f"{e.real:.6g}" + (f"{e.imag:+.6g}j" if e.imag else "") for e in ob.eigenvalues)
    click.echo(f"observer poles eig(Ã1 − L C_y): {ev} 1/s")
    click.echo(f"observable: {ob.detectability.observable}, detectable: {ob.detectability.detectable}")


def _chart_loop_text(gain, poles, delay, source) -> str:
    """The observer chart's loop in words (the form of :func:`~singletrack.cli.app.loop_text`): a gain
    at every speed, or the gain placing the reduced poles at each speed; the delay; the observer per cell."""
    import numpy as np

    from ..control.resolve import Loop
    from .app import loop_text

    if gain is not None:
        text = loop_text(Loop.of(np.asarray(gain, float), delay, None, source))
    else:
        whose = {"--controller-poles": "--controller-poles", "controller.poles": "the config's controller",
                 "default": "the chart's default (the config has no controller)"}[source]
        text = (f"closed loop with F placing the reduced poles {poles[0]:g}, {poles[1]:g} 1/s at each speed "
                f"({whose}; δ_U = {delay:.4g} s)")
    return text + ", observer designed per cell"


def _values(text: str, name: str, log: bool = False):
    """``LO:HI:N[:log]`` → the values (N ≥ 1; geometric with ``:log``)."""
    import numpy as np

    parts = text.split(":")
    try:
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
        geo = len(parts) == 4 and parts[3] == "log"
        if len(parts) not in (3, 4) or (len(parts) == 4 and not geo) or n < 1 or not lo <= hi or \
                (geo and lo <= 0):
            raise ValueError
    except (ValueError, IndexError):
        raise ConfigError(name, text, "LO:HI:N or LO:HI:N:log (LO ≤ HI, N ≥ 1 values; LO > 0 with :log)") from None
    return np.geomspace(lo, hi, n) if geo else np.linspace(lo, hi, n)


@main.command("observer-chart")
@common_options
@click.option("--kind", type=click.Choice(["poles", "kalman"]), default="poles", show_default=True,
              help="y axis: observer pole scale ρ (poles −ρ, −1.25ρ) or log10 of the Kalman noise ratio q/n.")
@click.option("--vx", "vx_axis", default="1:60:12:log", show_default=True, metavar="LO:HI:N[:log]",
              help="Speeds v_x [m/s].")
@click.option("--y", "y_axis", default=None, metavar="LO:HI:N[:log]",
              help="y values (default 5:200:6:log for poles [1/s], -2:4:7 for kalman).")
@click.option("--outputs", default=None, metavar="r[,ay]", help="Measured outputs (default r; r,ay for kalman).")
@click.option("--controller-poles", nargs=2, type=float, default=None,
              help="Reduced closed-loop poles of the gain designed at each speed [1/s] (default: the config's "
                   "[controller]: its gain at every speed, or its poles at each speed; -10 -15 without one).")
@click.option("--delay", type=float, default=None, help="Input delay δ_U [s] (default: the config's controller.delay).")
@click.option("--out", type=click.Path(file_okay=False), default="observer-chart", show_default=True,
              help="Output folder: chart.nc, chart.png, chart.log and checkpoints/.")
@dask_options
@click.option("--chunk", type=click.IntRange(1), default=8, show_default=True, help="Cells per chunk/checkpoint.")
@click.option("--no-plot", is_flag=True, help="Write chart.nc only.")
def observer_chart_cmd(config, preset, sets, as_json, kind, vx_axis, y_axis, outputs, controller_poles, delay, out,
                       scheduler, scheduler_file, workers, serial, local, chunk, no_resume, no_progress, no_plot):
    """Chart of the observer-based loop: max Re λ of the full model over observer design × v_x.

    The controller is the config's [controller] (its gain F at every speed, or the gain placing
    its poles at each speed) with its delay, unless --controller-poles / --delay are given; per
    cell an observer is designed on the reduced model at that speed; the cell is the rightmost
    eigenvalue of the full ODE-PDE loop with the observer, beside the separation prediction.
    Runs on the chart's Dask machinery: a local cluster for big grids (or --serial, --local,
    --scheduler), checkpoints in OUT/checkpoints (an interrupted chart resumes), OUT/chart.nc
    and OUT/chart.png. Example:

    \b
        singletrack observer-chart --vx 1:60:12:log --y 5:200:6:log --out observer-chart
        singletrack observer-chart --kind kalman --y -2:4:7 --scheduler tcp://127.0.0.1:8786
    """
    from pathlib import Path

    from ..charts.observer import observer_chart
    from ..checks import check_delay, check_poles

    execution = execution_from_cli(out, serial=serial, local=local, scheduler=scheduler, scheduler_file=scheduler_file,
                                   workers=workers, no_resume=no_resume, no_progress=no_progress, chunk=chunk)
    cfg = load_from_cli(config, preset, sets)
    vx = _values(vx_axis, "--vx")
    y = _values(y_axis or ("5:200:6:log" if kind == "poles" else "-2:4:7"), "--y")
    outs = None if outputs is None else [o.strip() for o in outputs.split(",") if o.strip()]
    sec = cfg["controller"]
    gain = None
    if controller_poles is not None:
        poles, source = tuple(check_poles(list(controller_poles), "--controller-poles")), "--controller-poles"
    elif "gain" in sec:
        poles, gain, source = (-10.0, -15.0), sec["gain"], "controller.gain"
    elif "poles" in sec:
        poles, source = tuple(float(p) for p in sec["poles"]), "controller.poles"
    else:
        poles, source = (-10.0, -15.0), "default"
    d_u = float(sec["delay"]) if delay is None else check_delay(delay, "--delay")
    loop = _chart_loop_text(gain, poles, d_u, source)
    folder = Path(out)
    with interrupt_note(folder):
        res = observer_chart(cfg, vx, y, kind=kind, outputs=outs, controller_poles=poles, delay=d_u,
                             execution=execution, controller_gain=gain)
    ds = res.to_xarray()
    files = {"chart.nc": str(folder / "chart.nc")}
    if not no_plot:
        import textwrap

        from ..plotting.observer import plot_observer_chart

        kind = {"poles": "pole-placement", "kalman": "Kalman"}.get(ds.attrs.get("kind"), ds.attrs.get("kind"))
        title = textwrap.fill(f"observer-based loop ({kind} observer of {ds.attrs.get('outputs')}), "
                              f"{loop}; black: max Re λ = 0", 80, break_long_words=False)
        fig = plot_observer_chart(ds, title=title)
        fig.savefig(folder / "chart.png", dpi=150)
        files["chart.png"] = str(folder / "chart.png")
    st = ds["status"].values
    d = dict(ds.attrs)  # numpy values: emit_json's to_jsonable converts them
    d.update({"cells": int(st.size), "cells_failed": int((st < 0).sum()), "cells_uncertified": int((st > 0).sum()),
              "unstable": int((ds["max_real"].values > 0).sum()), "files": files,
              "vx": ds["vx"].values.tolist(), "y": ds["y"].values.tolist(),
              "max_real": ds["max_real"].values.tolist(),
              "separation_max_real": ds["separation_max_real"].values.tolist(),
              "loop": "closed", "gain": gain, "delay": d_u, "gain_source": source, "loop_text": loop})

    def text():
        click.echo(f"loop: {loop}")
        click.echo(f"{d['cells']} cells ({y.size} × {vx.size}) in {d['wall_time_s']:.3g} s on {d['execution']}: "
                   f"{d['chunks_computed']} chunks computed, {d['chunks_resumed']} resumed from checkpoints")
        click.echo(f"full loop unstable in {d['unstable']} cells; {d['cells_failed']} cells failed, "
                   f"{d['cells_uncertified']} uncertified")

    finish(as_json, d, text, failed=bool(d["cells_failed"] or d["cells_raised"]))
