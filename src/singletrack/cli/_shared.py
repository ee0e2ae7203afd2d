"""Options and steps shared by the commands: the Dask options of the chunked runs (``chart``,
``basin``), the loop options of ``basin`` and ``phase``, and the one text format of every
command's report (:func:`number`, :func:`quantity`, :func:`table`): every number with its unit
and a sensible precision, in tables that fit :data:`WIDTH` columns whatever the terminal."""

from __future__ import annotations

import contextlib
import math
import sys
import textwrap
from pathlib import Path

import click

from .app import loop_options as app_loop_options

__all__ = ["dask_options", "loop_options", "choose_scheduler", "execution_from_cli",
           "interrupt_note", "grid_outputs", "grid_summary", "WIDTH", "number", "quantity", "table",
           "paragraph"]

#: the width of every text report [columns], whether stdout is a terminal or not
WIDTH = 100

#: a value printed where a number is missing (not computed, no crossing, no peak)
MISSING = "—"


def number(value, digits: int = 4) -> str:
    """A number for a person: ``digits`` significant digits, no ``-0``, ``—`` for None.

    Booleans print as ``yes``/``no``, integers as they are, a non-finite float as ``nan``/``inf``,
    and a string is returned unchanged (a value that is already text, such as "> 10 Hz").
    """
    if value is None:
        return MISSING
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    v = float(value)
    if not math.isfinite(v):
        return str(v)
    return format(v + 0.0, f".{int(digits)}g")  # + 0.0: no "-0"


#: equilibrium values below this are round-off of an exact zero [rad, rad/s]
ROUND_OFF = 1e-12


def state_value(v: float, digits: int = 6) -> str:
    """An equilibrium's coordinate for a person: round-off of zero (|v| < :data:`ROUND_OFF`) as 0,
    never "-0", ``digits`` significant digits."""
    v = float(v)
    return format(0.0 if abs(v) < ROUND_OFF else v + 0.0, f".{int(digits)}g")


def eigenvalues_text(values, digits: int = 6) -> str:
    """Eigenvalues for a person: "a" for a real one, "a ± bj" for a pair (once), "a + bj" otherwise,
    rightmost first; no "-0", no "+0j"."""
    out, seen = [], []
    for e in sorted((complex(v) for v in values), key=lambda e: (-e.real, -abs(e.imag))):
        re, im = e.real + 0.0, e.imag + 0.0
        if im == 0:
            out.append(format(re, f".{digits}g"))
        elif any(abs(re - a) <= 1e-12 * max(1.0, abs(a)) and abs(im + b) <= 1e-12 * max(1.0, abs(b))
                 for a, b in seen):
            continue   # the conjugate of a pair written already
        else:
            seen.append((re, im))
            out.append(f"{re:.{digits}g} ± {abs(im):.{digits}g}j")
    return ", ".join(out)


def quantity(value, unit: str = "", digits: int = 4) -> str:
    """``number(value)`` followed by its unit (none for ``-``, a missing value or a text value; ``°``
    written without a space)."""
    text = number(value, digits)
    if not unit or unit == "-" or value is None or isinstance(value, (str, bool)):
        return text
    return f"{text}{unit}" if unit == "°" else f"{text} {unit}"


def table(rows, headers=None, *, title: str | None = None, align: str | None = None, width: int = WIDTH) -> str:
    """Rows of cells as a plain-text table no wider than ``width`` columns.

    Parameters
    ----------
    rows : sequence of sequences
        The cells; a cell that is not a string is formatted by :func:`number`.
    headers : sequence of str, optional
    title : str, optional
        A line above the table (wrapped at ``width``).
    align : str, optional
        One letter per column, ``l`` or ``r`` (default: the first column left, the others right).
        Only left-aligned (text) columns are wrapped to fit ``width``, at spaces; numbers are never
        cut or wrapped, and no cell is truncated.

    Returns
    -------
    str
        The table, lines joined by newlines (no trailing newline).
    """
    cells = [[c if isinstance(c, str) else number(c) for c in row] for row in rows]
    ncol = max([len(r) for r in cells] + [len(headers or ())])
    cells = [list(r) + [""] * (ncol - len(r)) for r in cells]
    head = None if headers is None else list(headers) + [""] * (ncol - len(headers))
    align = (align or "l" + "r" * (ncol - 1)).ljust(ncol, "r")
    sep = "  "

    def widths():
        return [max([len(line) for r in ([head] if head else []) + cells for line in r[j].split("\n")] or [0])
                for j in range(ncol)]

    w = widths()
    over = sum(w) + len(sep) * (ncol - 1) - width
    if over > 0:
        text_cols = sorted((j for j in range(ncol) if align[j] == "l"), key=lambda j: -w[j])
        for j in text_cols:
            if over <= 0:
                break
            longest_word = max(len(x) for r in cells + ([head] if head else []) for x in (r[j].split() or [""]))
            new = max(longest_word, w[j] - over, 8)
            if new < w[j]:
                for r in cells + ([head] if head else []):
                    r[j] = "\n".join(textwrap.wrap(r[j], new, break_long_words=False)) or r[j]
                over -= w[j] - new
                w = widths()

    def render(r):
        parts = [c.split("\n") for c in r]
        n = max(len(p) for p in parts)
        out = []
        for k in range(n):
            line = [(p[k] if k < len(p) else "") for p in parts]
            out.append(sep.join(x.ljust(w[j]) if align[j] == "l" else x.rjust(w[j])
                                for j, x in enumerate(line)).rstrip())
        return out

    lines = [] if title is None else textwrap.wrap(title, width)
    if head is not None:
        lines += render(head)
        lines.append(sep.join("─" * x for x in w))
    for r in cells:
        lines += render(r)
    return "\n".join(lines)


def paragraph(text: str, width: int = WIDTH, indent: str = "") -> str:
    """``text`` wrapped at spaces to ``width`` columns (never inside a number or a word)."""
    return "\n".join(textwrap.wrap(text, width, initial_indent=indent, subsequent_indent=indent + "  ",
                                    break_long_words=False, break_on_hyphens=False))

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
    """On Ctrl-C: say how many chunks are checkpointed under ``folder/checkpoints`` and exit 130.

    Further Ctrl-C presses while it shuts down are ignored (a person presses it until the run
    stops; a second press would otherwise kill the process mid-exit, status −2 instead of 130).
    """
    try:
        yield
    except KeyboardInterrupt:
        import signal

        signal.signal(signal.SIGINT, signal.SIG_IGN)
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
