"""``singletrack simulate CONFIG --out DIR``: run a simulation and write its results (docs/interfaces.md).

Writes ``DIR/timeseries.csv``, ``DIR/result.nc``, ``DIR/result.mat`` and ``DIR/simulation.png``.
With ``--json`` prints a summary (``status``, ``message``, ``t_end``, ``max_abs_delta1_deg``, ...).
The files are written also when the run stops early (divergence): they hold everything up
to the last good step, and the exit status is 1.
"""

from __future__ import annotations

import math
import sys

import click

from .app import common_options, files_of, finish, load_from_cli, loop_report, main


@main.command("simulate")
@common_options
@click.option("--out", type=click.Path(file_okay=False), default="out", show_default=True,
              help="Folder for timeseries.csv, result.nc, result.mat and simulation.png.")
@click.option("--quiet", is_flag=True, help="No progress bar and no text summary.")
@click.option("--no-plot", is_flag=True, help="Skip simulation.png.")
def simulate_cmd(config, preset, sets, as_json, out, quiet, no_plot):
    """Simulate the ODE-PDE model (schemes: `singletrack schemes`; see [simulation] in the config)."""
    from ..control.resolve import describe_run
    from ..simulation import simulate

    cfg = load_from_cli(config, preset, sets)
    res = simulate(cfg, progress=False if quiet else None)
    summary = res.summary()
    obs = res.config.get("observer")  # the resolved config always holds the table; a run's observer has a method
    c = cfg["controller"]   # a gain placed from the config's poles is recorded as a gain: say where it came from
    placed = "controller.poles" if "poles" in c and "gain" not in c else None
    summary.update(loop_report(describe_run(res.config, placed), obs if isinstance(obs, dict) and "method" in obs
                               else None))
    files = res.export(out, plot=not no_plot, loop=summary)
    summary["files"] = files_of(files, out)

    def text():
        click.echo(f"{'ok' if res.success else 'STOPPED'}: {res.message}")
        click.echo(f"loop: {summary['loop_text']}")
        d1 = summary["max_abs_delta1_deg"]
        click.echo(f"scheme {res.scheme}, Δt = {res.grid['dt']:.4g} s, cells {res.grid['cells']}, "
                   f"{res.stats['steps']} steps in {res.stats['wall_time_s']:.3g} s")
        if d1 is not None and math.isfinite(d1):
            click.echo(f"max |δ1| = {d1:.4g} deg, max |β| = {summary['max_abs_beta']:.4g} rad, "
                       f"max |r| = {summary['max_abs_r']:.4g} rad/s")

    if quiet and not as_json:
        if not res.success:
            sys.exit(1)
        return
    finish(as_json, summary, text, failed=not res.success)
