"""``singletrack chart``: stability chart over two parameters (docs/charts.md).

Registered on :data:`singletrack.cli.main` when :mod:`singletrack.cli` imports this module.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import click

from ._shared import dask_options, execution_from_cli, grid_outputs, grid_summary, interrupt_note
from .app import command_loop, common_options, finish, load_from_cli, loop_options, loop_report, main

__all__ = ["chart_cmd"]


def _load_cell(ref: str):
    """``MODULE:FUNCTION`` → the function (for user kernels).

    The current directory is searched first, as ``python -m`` does; local Dask workers inherit
    the search path, remote workers must be able to import MODULE themselves.
    """
    import os

    from ..errors import ConfigError

    if ref.count(":") != 1:
        raise ConfigError("--cell", ref, "MODULE:FUNCTION, e.g. mypkg.kernels:my_cell")
    mod, name = ref.split(":")
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        fn = getattr(importlib.import_module(mod), name)
    except (ImportError, AttributeError) as e:
        raise ConfigError("--cell", ref, "an importable MODULE:FUNCTION", f"{type(e).__name__}: {e}.") from None
    if not callable(fn):
        raise ConfigError("--cell", ref, "a callable cell(params, *, gain, delay, n, tol) -> dict")
    return fn


@main.command("chart")
@common_options
@click.option("--x", "x_axis", default=None, metavar="KEY:LO:HI:N[:log]",
              help="x axis (default chart.x, vx:0.2:60:200). KEY is any numeric config key, e.g. "
                   "tire.rear.sigma0, or understeer_index; ':log' spaces the values geometrically.")
@click.option("--y", "y_axis", default=None, metavar="KEY:LO:HI:N[:log]",
              help="y axis (default chart.y, understeer_index:0.4:1.6:200).")
@click.option("--out", type=click.Path(file_okay=False), default="chart", show_default=True,
              help="Output folder: chart.nc, chart.png, chart.log and checkpoints/.")
@dask_options
@click.option("--chunk", type=click.IntRange(1), default=None, help="Cells per chunk/checkpoint (default chart.chunk).")
@loop_options
@click.option("--cell", "cell_ref", default=None, metavar="MODULE:FUNCTION",
              help="Cell function to map instead of singletrack.spectra.roots.chart_cell.")
@click.option("--no-plot", is_flag=True, help="Write chart.nc only.")
def chart_cmd(config, preset, sets, as_json, x_axis, y_axis, out, scheduler, scheduler_file, workers, serial, local,
              chunk, no_resume, open_loop, closed_loop, gain, poles, delay, cell_ref, no_progress, no_plot):
    """Stability chart of the full ODE-PDE over two parameters (figureForcePostdocrg).

    Each cell holds the rightmost eigenvalue of the linearization at the zero equilibrium, the
    full and reduced verdicts and τ_z/τ_X. Writes OUT/chart.nc and OUT/chart.png; an interrupted
    chart resumes from OUT/checkpoints. Examples:

    \b
        singletrack chart --preset paper --x vx:0.2:60:200 --y understeer_index:0.4:1.6:200 --out chart
        singletrack chart --x vx:0.2:60:200:log --out chart-log    # resolves the low-speed islands
        singletrack chart --x vx:1:60:60 --y tire.rear.sigma0:150:350:40 --scheduler tcp://127.0.0.1:8786
    """
    from ..charts import stability_chart
    from ..model import SingleTrack

    execution = execution_from_cli(out, serial=serial, local=local, scheduler=scheduler, scheduler_file=scheduler_file,
                                   workers=workers, no_resume=no_resume, no_progress=no_progress, chunk=chunk)
    cfg = load_from_cli(config, preset, sets)
    loop = command_loop(cfg, SingleTrack(cfg.params), default="open", open_loop=open_loop, closed_loop=closed_loop,
                        gain=gain, poles=poles, delay=delay)  # the default: open loop, as in figureForcePostdocrg
    gain, delay = loop.gain, (loop.delay if loop.closed else None)
    cell = _load_cell(cell_ref) if cell_ref else None
    folder = Path(out)
    with interrupt_note(folder):
        res = stability_chart(cfg, x_axis, y_axis, execution=execution, cell=cell, gain=gain, delay=delay)
    d = grid_outputs(res, folder, "chart", "chart:plot_chart", no_plot)
    d.update(loop_report(loop))

    def text():
        c = d["counts"]
        click.echo(grid_summary(d, res))
        click.echo(f"loop: {d['loop_text']}")
        click.echo(f"full model: {c['stable']} stable, {c['unstable']} unstable, {c['marginal']} marginal, "
                   f"{c['unresolved']} unresolved; reduced model misses {c['full_unstable_reduced_stable']} "
                   f"unstable cells and flags {c['full_stable_reduced_unstable']} stable ones as unstable")
        if res.status != 0:
            click.echo(f"note: {res.message}", err=True)

    finish(as_json, d, text, failed=res.status < 0)
