"""``singletrack reproduce``: every figure and number of the paper (module :mod:`singletrack.reproduce.stages`)."""

from __future__ import annotations

import sys

import click

from .app import _guard, finish, main


@main.command("reproduce")
@click.option("--out", type=click.Path(file_okay=False), default="out", show_default=True,
              help="Output folder for figures (PNG + PDF), report.md and report.html.")
@click.option("--force", is_flag=True, help="Recompute every stage (ignore the cache).")
@click.option("--quick", is_flag=True, help="Coarse charts and short horizons (smoke test).")
@click.option("--stage", "stages", multiple=True, help="Run only this stage (repeatable).")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@click.option("--json", "as_json", is_flag=True, help="Summary as JSON on stdout.")
@_guard
def reproduce_cmd(out, force, quick, stages, quiet, as_json):
    """Reproduce the paper end to end from the embedded `paper` preset."""
    from ..reproduce.stages import reproduce

    rep = reproduce(out, force=force, progress=not quiet and sys.stderr.isatty(), quick=quick,
                    stages=list(stages) or None)
    finish(as_json, rep.to_dict(), f"{rep.message}; report: {rep.out / 'report.md'} (and report.html)\n"
                                   f"loops: {rep.loop_text}", failed=not rep.success)
