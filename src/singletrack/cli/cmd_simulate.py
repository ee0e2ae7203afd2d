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


def run_loop(cfg, res):
    """The loop a run applied (its resolved ``[controller]``), as a :class:`~singletrack.control.resolve.Loop`."""
    from ..control.resolve import Loop

    c = res.config.get("controller", {})
    sat = c.get("saturation")
    sat = None if sat in (None, "none") else float(sat)
    if "statespace" in c:  # a dynamic controller: the config's file (the run records its description)
        from ..control.lti import load_controller

        K = load_controller(cfg["controller"]["statespace"])
        return Loop.of_controller(K, c["delay"], sat, "controller.statespace")
    if "gain" not in c:
        return Loop.of(None, 0.0, sat)
    src = "controller.poles" if "poles" in cfg["controller"] and "gain" not in cfg["controller"] else "controller.gain"
    return Loop.of(c["gain"], c["delay"], sat, src, delay_initial=c.get("delay_initial", "zero"))


@main.command("simulate")
@common_options
@click.option("--out", type=click.Path(file_okay=False), default="out", show_default=True,
              help="Folder for timeseries.csv, result.nc, result.mat and simulation.png.")
@click.option("--quiet", is_flag=True, help="No progress bar and no text summary.")
@click.option("--no-plot", is_flag=True, help="Skip simulation.png.")
def simulate_cmd(config, preset, sets, as_json, out, quiet, no_plot):
    """Simulate the ODE-PDE model (schemes: `singletrack schemes`; see [simulation] in the config)."""
    from ..simulation import simulate

    cfg = load_from_cli(config, preset, sets)
    res = simulate(cfg, progress=False if quiet else None)
    summary = res.summary()
    obs = res.config.get("observer")  # the resolved config always holds the table; a run's observer has a method
    summary.update(loop_report(run_loop(cfg, res), obs if isinstance(obs, dict) and "method" in obs else None))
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
