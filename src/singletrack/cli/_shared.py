"""Options and steps shared by the commands that run chunks on Dask (``chart``, ``basin``) and
by those that take a feedback loop from the config (``chart``, ``basin``, ``phase``)."""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

import click

from .app import loop_options as app_loop_options

__all__ = ["dask_options", "loop_options", "choose_scheduler", "execution_from_cli",
           "interrupt_note", "grid_outputs", "grid_summary"]

_DASK_OPTIONS = (
    click.option("--scheduler", default=None, metavar="ADDRESS",
                 help="Run on an existing Dask cluster, e.g. tcp://127.0.0.1:8786."),
    click.option("--scheduler-file", type=click.Path(dir_okay=False), default=None,
                 help="Run on the Dask cluster described by `dask scheduler --scheduler-file`."),
    click.option("--workers", type=click.IntRange(1), default=None,
                 help="Workers of the local Dask cluster (default: the CPUs available)."),
    click.option("--serial", is_flag=True, help="Run in this process, no Dask."),
    click.option("--local", "local", is_flag=True, help="Always use a local Dask cluster."),
    click.option("--no-resume", is_flag=True, help="Ignore existing checkpoints and recompute every chunk."),
    click.option("--no-progress", is_flag=True, help="No progress bar on stderr."),
)

_DELTA1_OPTION = click.option("--delta1", type=float, default=0.0, show_default=True,
                              help="Constant front steering U* [rad].")


def _apply(options, f):
    for opt in reversed(options):
        f = opt(f)
    return f


def dask_options(f):
    """``--scheduler``, ``--scheduler-file``, ``--workers``, ``--serial``, ``--local``, ``--no-resume``,
    ``--no-progress``."""
    return _apply(_DASK_OPTIONS, f)


def loop_options(f):
    """The loop options of :func:`singletrack.cli.app.loop_options` with ``--saturation``, and ``--delta1``
    (the commands that run the nonlinear model from many states: ``basin``, ``phase``)."""
    return app_loop_options(_DELTA1_OPTION(f), saturation=True)


def choose_scheduler(serial, local, scheduler, scheduler_file):
    """The ``scheduler`` argument of the chunk runners; a usage error when more than one is given."""
    chosen = [n for n, v in (("--serial", serial), ("--local", local), ("--scheduler", scheduler),
                             ("--scheduler-file", scheduler_file)) if v]
    if len(chosen) > 1:
        raise click.UsageError(f"give only one of {', '.join(chosen)}")
    return "serial" if serial else "local" if local else scheduler


def execution_from_cli(out, *, serial=False, local=False, scheduler=None, scheduler_file=None, workers=None,
                       no_resume=False, no_progress=False, chunk=None):
    """The :class:`~singletrack.batch.ExecutionOptions` of a command from its :func:`dask_options`,
    ``--out`` and ``--chunk`` (a usage error when more than one of --serial, --local, --scheduler,
    --scheduler-file is given)."""
    from ..batch import ExecutionOptions

    return ExecutionOptions(out=out, scheduler=choose_scheduler(serial, local, scheduler, scheduler_file),
                            scheduler_file=scheduler_file, workers=workers, chunk=chunk, resume=not no_resume,
                            progress=not no_progress)


@contextlib.contextmanager
def interrupt_note(folder):
    """On Ctrl-C: say how many chunks are checkpointed under ``folder/checkpoints`` and exit 130."""
    try:
        yield
    except KeyboardInterrupt:
        folder = Path(folder)
        done = len(list((folder / "checkpoints").glob("chunk-*.npz")))
        click.echo(f"singletrack: interrupted; {done} finished chunks are checkpointed in {folder / 'checkpoints'}. "
                   "Run the same command again to resume.", err=True)
        sys.exit(130)


def grid_outputs(res, folder, stem: str, plot: str, no_plot: bool) -> dict:
    """``res.to_dict()`` with ``files``: ``folder/stem.nc`` (written by the run) and, unless
    ``no_plot``, ``folder/stem.png`` drawn by ``plot(res.to_xarray())``, where ``plot`` names
    a function of :mod:`singletrack.plotting` as ``"module:function"`` (imported only when drawn)."""
    folder = Path(folder)
    files = {f"{stem}.nc": str(folder / f"{stem}.nc")}
    if not no_plot:
        import importlib

        mod, name = plot.split(":")
        fig = getattr(importlib.import_module(f"singletrack.plotting.{mod}"), name)(res.to_xarray())
        fig.savefig(folder / f"{stem}.png", dpi=150)
        files[f"{stem}.png"] = str(folder / f"{stem}.png")
    d = res.to_dict()
    d["files"] = files
    return d


def grid_summary(d: dict, res) -> str:
    """The first line of a chunked run's text report: cells, time, where, chunks computed and resumed."""
    return (f"{d['cells']} cells ({res.y.n} × {res.x.n}) in {res.wall_time:.3g} s on {res.execution}: "
            f"{res.chunks_computed} chunks computed, {res.chunks_resumed} resumed from checkpoints")
