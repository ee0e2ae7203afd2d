"""The ``singletrack`` command line (docs/interfaces.md), built on :mod:`click`.

Every command takes ``CONFIG`` or ``--preset NAME``, any number of ``--set key=value``
overrides and ``--json``. Bad input exits with status 2 and a one-paragraph message that names
the key path, the value and what is allowed; no traceback (``--debug`` shows one).

Each group of commands lives in a module of its own (``cmd_model``, ``cmd_simulate``, ``cmd_spectrum``,
``cmd_chart``, ``cmd_reproduce``) and registers itself on :data:`main`; the package
``__init__`` imports them all.
"""

from __future__ import annotations

import functools
import json
import sys

import click

from ..errors import SingletrackError
from ..version import __version__

__all__ = ["main", "common_options", "load_from_cli", "emit_json", "fail", "op_options",
           "operating_point", "loop_options"]


def emit_json(obj) -> None:
    """Print ``obj`` as strict JSON (non-finite numbers as null) on stdout."""
    from ..protocol import to_jsonable  # the package's one JSON encoder

    click.echo(json.dumps(to_jsonable(obj), indent=2, allow_nan=False))


def fail(message: str, code: int = 2):
    """Print one paragraph to stderr and exit with ``code``."""
    click.echo(f"singletrack: error: {message}", err=True)
    sys.exit(code)


def _guard(f):
    """Turn SingletrackError (and stray exceptions) into a message and an exit status."""

    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        ctx = click.get_current_context()
        debug = ctx.find_root().params.get("debug", False)
        try:
            return f(*args, **kwargs)
        except SingletrackError as e:
            if debug:
                raise
            fail(str(e))
        except (KeyboardInterrupt, click.exceptions.Exit, click.ClickException, SystemExit):
            raise
        except Exception as e:  # pragma: no cover - a bug, said as such
            if debug:
                raise
            fail(f"internal error ({type(e).__name__}: {e}). This is a bug in singletrack; "
                 "rerun with `singletrack --debug ...` for the traceback and report it.", code=3)

    return wrapper


def common_options(f):
    """CONFIG, --preset, --set, --json, and error handling."""
    f = _guard(f)
    f = click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON on stdout.")(f)
    f = click.option("--set", "sets", multiple=True, metavar="KEY=VALUE",
                     help="Override a config key, e.g. --set vehicle.vx=20 (repeatable).")(f)
    f = click.option("--preset", default=None, metavar="NAME",
                     help="Embedded parameter preset (default 'paper' when no CONFIG is given).")(f)
    f = click.argument("config", required=False, type=click.Path(dir_okay=False))(f)
    return f


def load_from_cli(config, preset, sets):
    from ..config import load_config
    from ..params import DEFAULT_PRESET

    if config is None and preset is None:
        preset = DEFAULT_PRESET
    return load_config(config, preset=preset, overrides=list(sets))


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="singletrack")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of short error messages.")
def main(debug):
    """Single-track vehicle models with distributed tire friction dynamics."""


def operating_point(model, delta1, delta2, yaw_rate, ay):
    """The equilibrium of the CLI's ``--delta1/--delta2`` or ``--yaw-rate``/``--lateral-acceleration``."""
    from ..steady import equilibrium

    if yaw_rate is not None or ay is not None:
        if yaw_rate is not None and ay is not None:
            raise click.UsageError("give only one of --yaw-rate and --lateral-acceleration")
        return equilibrium(model, yaw_rate=yaw_rate, lateral_acceleration=ay)
    return equilibrium(model, U=[delta1, delta2])


_op_options = [
    click.option("--delta1", type=float, default=0.0, show_default=True, help="Constant front steering U* [rad]."),
    click.option("--delta2", type=float, default=0.0, show_default=True, help="Constant rear steering [rad]."),
    click.option("--yaw-rate", type=float, default=None, help="Target yaw rate r* [rad/s] (solves δ1)."),
    click.option("--lateral-acceleration", "ay", type=float, default=None,
                 help="Target lateral acceleration a_y = v_x r* [m/s²] (solves δ1)."),
]


def op_options(f):
    for o in reversed(_op_options):
        f = o(f)
    return f


#: the controller options of every command that linearizes a loop (``spectrum``, ``frequency``);
#: read by :func:`singletrack.cli.cmd_spectrum._loop` with the precedence of ``resolve_loop``
_loop_options = [
    click.option("--gain", nargs=4, type=float, default=None, metavar="F11 F12 F21 F22",
                 help="State-feedback gain F, row-major (rows δ1, δ2) [rad/rad, rad·s/rad]."),
    click.option("--poles", nargs=2, type=float, default=None, metavar="P1 P2",
                 help="Design F by placing the reduced closed-loop poles [1/s]."),
    click.option("--open-loop", is_flag=True, help="Ignore any [controller] gain in the config."),
    click.option("--delay", type=float, default=None, help="Input delay δ_U [s] (closed loop)."),
]


def loop_options(f):
    """``--gain``, ``--poles``, ``--open-loop``, ``--delay`` (the loop of a linearization)."""
    for o in reversed(_loop_options):
        f = o(f)
    return f
