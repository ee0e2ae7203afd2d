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
@click.option("--controller-poles", nargs=2, type=float, default=(-10.0, -15.0), show_default=True,
              help="Reduced closed-loop poles of the gain designed at each speed [1/s].")
@click.option("--delay", type=float, default=0.0, show_default=True, help="Input delay δ_U [s].")
@click.option("--out", type=click.Path(file_okay=False), default="observer-chart", show_default=True,
              help="Output folder: chart.nc, chart.png, chart.log and checkpoints/.")
@dask_options
@click.option("--chunk", type=click.IntRange(1), default=8, show_default=True, help="Cells per chunk/checkpoint.")
@click.option("--no-plot", is_flag=True, help="Write chart.nc only.")
def observer_chart_cmd(config, preset, sets, as_json, kind, vx_axis, y_axis, outputs, controller_poles, delay, out,
                       scheduler, scheduler_file, workers, serial, local, chunk, no_resume, no_progress, no_plot):
    """Chart of the observer-based loop: max Re λ of the full model over observer design × v_x.

    Per cell a gain (reduced poles --controller-poles) and an observer are designed on the
    reduced model at that speed; the cell is the rightmost eigenvalue of the full ODE-PDE loop
    with the observer, beside the separation prediction. Runs on the chart's Dask machinery:
    a local cluster for big grids (or --serial, --local, --scheduler), checkpoints in
    OUT/checkpoints (an interrupted chart resumes), OUT/chart.nc and OUT/chart.png. Example:

    \b
        singletrack observer-chart --vx 1:60:12:log --y 5:200:6:log --out observer-chart
        singletrack observer-chart --kind kalman --y -2:4:7 --scheduler tcp://127.0.0.1:8786
    """
    from pathlib import Path

    from ..charts.observer import observer_chart

    execution = execution_from_cli(out, serial=serial, local=local, scheduler=scheduler, scheduler_file=scheduler_file,
                                   workers=workers, no_resume=no_resume, no_progress=no_progress, chunk=chunk)
    cfg = load_from_cli(config, preset, sets)
    vx = _values(vx_axis, "--vx")
    y = _values(y_axis or ("5:200:6:log" if kind == "poles" else "-2:4:7"), "--y")
    outs = None if outputs is None else [o.strip() for o in outputs.split(",") if o.strip()]
    folder = Path(out)
    with interrupt_note(folder):
        res = observer_chart(cfg, vx, y, kind=kind, outputs=outs, controller_poles=controller_poles, delay=delay,
                             execution=execution)
    ds = res.to_xarray()
    files = {"chart.nc": str(folder / "chart.nc")}
    if not no_plot:
        from ..plotting.observer import plot_observer_chart

        fig = plot_observer_chart(ds)
        fig.savefig(folder / "chart.png", dpi=150)
        files["chart.png"] = str(folder / "chart.png")
    st = ds["status"].values
    d = dict(ds.attrs)  # numpy values: emit_json's to_jsonable converts them
    d.update({"cells": int(st.size), "cells_failed": int((st < 0).sum()), "cells_uncertified": int((st > 0).sum()),
              "unstable": int((ds["max_real"].values > 0).sum()), "files": files,
              "vx": ds["vx"].values.tolist(), "y": ds["y"].values.tolist(),
              "max_real": ds["max_real"].values.tolist(),
              "separation_max_real": ds["separation_max_real"].values.tolist()})

    def text():
        click.echo(f"{d['cells']} cells ({y.size} × {vx.size}) in {d['wall_time_s']:.3g} s on {d['execution']}: "
                   f"{d['chunks_computed']} chunks computed, {d['chunks_resumed']} resumed from checkpoints")
        click.echo(f"full loop unstable in {d['unstable']} cells; {d['cells_failed']} cells failed, "
                   f"{d['cells_uncertified']} uncertified")

    finish(as_json, d, text, failed=bool(d["cells_failed"] or d["cells_raised"]))
