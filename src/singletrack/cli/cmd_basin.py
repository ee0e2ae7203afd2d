"""``singletrack basin``: basin of attraction over a grid of initial states, on Dask (docs/regional.md).

Registered on :data:`singletrack.cli.main` when :mod:`singletrack.cli` imports this module.
"""

from __future__ import annotations

from pathlib import Path

import click

from ._shared import (
    dask_options,
    execution_from_cli,
    grid_outputs,
    grid_summary,
    interrupt_note,
    loop_options,
)
from .app import check_angle_option, command_loop, common_options, finish, load_from_cli, loop_report, main

__all__ = ["basin_cmd"]


def _z0(text):
    if text in ("steady", "scaled"):
        return text
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = None
    if not vals or len(vals) != 2:
        from ..errors import ConfigError

        raise ConfigError("--z0", text, '"steady", "scaled" or "z1,z2" (uniform bristle deflections)')
    return vals


@main.command("basin")
@common_options
@click.option("--x", "x_axis", default="beta:-0.08:0.08:50", show_default=True, metavar="KEY:LO:HI:N",
              help="x axis of initial states: beta [rad] or r [rad/s].")
@click.option("--y", "y_axis", default="r:-0.3:0.3:50", show_default=True, metavar="KEY:LO:HI:N",
              help="y axis of initial states.")
@click.option("--out", type=click.Path(file_okay=False), default="basin", show_default=True,
              help="Output folder: basin.nc, basin.png, basin.log and checkpoints/.")
@click.option("--models", default="full,reduced", show_default=True, help="full, reduced, or both (comma-separated).")
@click.option("--z0", "z0_text", default="steady", show_default=True,
              help='Initial bristle state of the full model: "steady" (ẑ(ξ, α(X0))), "scaled" '
                   '(k·(0.027, 0.033) for X0 ≈ k·(0.03, −0.25)) or "z1,z2".')
@click.option("--t-end", type=float, default=30.0, show_default=True, help="Horizon [s].")
@loop_options
@dask_options
@click.option("--chunk", type=click.IntRange(1), default=1000, show_default=True,
              help="Cells per chunk/checkpoint of the reduced model (the full model's chunks hold at most 32).")
@click.option("--refine", type=click.IntRange(0, 64), default=8, show_default=True,
              help="Full model on every K-th row and column and on both sides of the reduced model's basin "
                   "boundary, grown wherever the models disagree; the other cells take the reduced verdict "
                   "(with --models full: a quadtree of stride K). 0 simulates every cell.")
@click.option("--no-plot", is_flag=True, help="Write basin.nc only.")
def basin_cmd(config, preset, sets, as_json, x_axis, y_axis, out, models, z0_text, t_end, open_loop, closed_loop,
              gain, poles, delay, saturation, delta1, scheduler, scheduler_file, workers, serial, local, chunk, refine,
              no_resume, no_progress, no_plot):
    """Basin of attraction of the full ODE-PDE and of the reduced model (docs/regional.md).

    Each cell of the grid of initial states X0 = (β0, r0) is simulated until it enters a
    certified neighbourhood of a stable equilibrium (converged), leaves the divergence bounds
    (diverged) or reaches the horizon (undecided). Writes OUT/basin.nc and OUT/basin.png; an
    interrupted run resumes from OUT/checkpoints. Examples:

    \b
        singletrack basin --x beta:-0.08:0.08:100 --y r:-0.3:0.3:100 --out basin
        singletrack basin --closed-loop --saturation 0.1745 --models reduced --out basin-cl
    """
    from ..model import SingleTrack
    from ..regional import basin

    execution = execution_from_cli(out, serial=serial, local=local, scheduler=scheduler, scheduler_file=scheduler_file,
                                   workers=workers, no_resume=no_resume, no_progress=no_progress, chunk=chunk)
    cfg = load_from_cli(config, preset, sets)
    loop = command_loop(cfg, SingleTrack(cfg.params), default="open", open_loop=open_loop, closed_loop=closed_loop,
                        gain=gain, poles=poles, delay=delay, saturation=saturation)
    gain, dly, sat = loop.gain, loop.delay, loop.saturation
    delta1 = check_angle_option(delta1, "input.delta1", "--delta1")
    folder = Path(out)
    with interrupt_note(folder):
        res = basin(cfg, x_axis, y_axis, models=tuple(m.strip() for m in models.split(",") if m.strip()),
                    z0=_z0(z0_text), t_end=t_end, gain=gain, delay=dly, saturation=sat, delta=(delta1, 0.0),
                    refine=refine, execution=execution)
    d = grid_outputs(res, folder, "basin", "basin:plot_basin", no_plot)
    d.update(loop_report(loop))

    def text():
        click.echo(grid_summary(d, res))
        click.echo(f"loop: {d['loop_text']}")
        def line(c):
            return (f"{c['converged']} converged, {c['diverged']} diverged, {c['undecided']} undecided, "
                    f"{c['failed']} failed")

        for name, c in d["counts"].items():
            area = f"; basin area {d['areas'][name][0]:.4g} rad²/s" if d["areas"][name] else ""
            click.echo(f"{name}: {line(c)} of {c['cells']} cells{area}")
            if "simulated" in c and c["inferred"]["cells"]:
                click.echo(f"  simulated {c['simulated']['cells']} cells: {line(c['simulated'])}")
                click.echo(f"  inferred from the reduced map {c['inferred']['cells']} cells: {line(c['inferred'])}")
        if "area_ratio_full_to_reduced" in d:
            click.echo(f"full-to-reduced area ratio {d['area_ratio_full_to_reduced']:.4g}; "
                       f"{d['disagreement_cells']} cells disagree")
        if res.status != 0:
            click.echo(f"note: {res.message}", err=True)

    finish(as_json, d, text, failed=res.status < 0)
