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
from pathlib import Path

import click

from ..errors import SingletrackError
from ..version import __version__

__all__ = ["main", "common_options", "load_from_cli", "emit_json", "fail", "op_options",
           "operating_point", "loop_options", "finish", "files_of", "command_loop", "loop_report", "loop_text",
           "tire_model_option", "check_tire_model"]


def emit_json(obj) -> None:
    """Print ``obj`` as strict JSON (non-finite numbers as null) on stdout."""
    from ..protocol import to_jsonable  # the package's one JSON encoder

    click.echo(json.dumps(to_jsonable(obj), indent=2, allow_nan=False))


def files_of(paths, folder=None) -> dict[str, str]:
    """The ``files`` entry of every command's JSON: ``{name: path}``.

    The name is the path relative to the command's output ``folder`` (``full/timeseries.csv``),
    or the file name when no folder is given; one shape for every command.
    """
    out = {}
    for p in paths:
        p = Path(p)
        try:
            name = p.relative_to(folder).as_posix() if folder is not None else p.name
        except ValueError:
            name = p.name
        out[name] = str(p)
    return out


def finish(as_json: bool, payload: dict, text=None, *, failed: bool = False, wrote: str | None = None) -> None:
    """The one output tail of every command: JSON or the text report, the files written, the exit status.

    Parameters
    ----------
    as_json : bool
        ``--json``: print ``payload`` as strict JSON on stdout (and nothing else there).
    payload : dict
        The command's result as plain data; its ``files`` entry (``{name: path}``,
        :func:`files_of`) is listed as ``wrote PATH`` lines after the text report.
    text : callable or str, optional
        The text report: a function that prints it, or the text itself.
    failed : bool
        The computation failed (its status < 0): exit with status 1 after the output. Bad input
        never reaches here: it exits with status 2 through :func:`fail`.
    wrote : str, optional
        One line in place of the ``wrote PATH`` list (a command that writes many files).
    """
    if as_json:
        emit_json(payload)
    else:
        if callable(text):
            text()
        elif text:
            click.echo(text)
        if wrote is not None:
            click.echo(wrote)
        else:
            for path in (payload.get("files") or {}).values():
                click.echo(f"wrote {path}")
    if failed:
        sys.exit(1)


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
    import warnings

    # a warning is one line for the person at the terminal, like an error (not a source line)
    warnings.formatwarning = lambda message, category, *args, **kwargs: (
        f"singletrack: warning: {message}\n")


def tire_model_option(f):
    """``--tire-model NAME``: the tire dynamics of a linear analysis (the registry
    `singletrack.spectra.variants.TIRE_VARIANTS`; checked by :func:`check_tire_model`)."""
    return click.option("--tire-model", "tire_model", default="exact", show_default=True, metavar="NAME",
                        help="Tire dynamics: exact (the distributed tire), relaxation (first-order "
                             "relaxation length) or steady (the reduced model).")(f)


def check_tire_model(value, exact_loop: bool = False) -> str:
    """The variant's name, or ConfigError naming ``--tire-model``: not a registered name, or a
    lumped tire where the loop (``exact_loop``: an observer or a dynamic controller) is built on the
    exact one."""
    from ..errors import ConfigError
    from ..spectra.variants import TIRE_VARIANTS

    if value not in TIRE_VARIANTS:
        raise ConfigError("--tire-model", value, "one of " + ", ".join(repr(k) for k in TIRE_VARIANTS),
                          "For a simulation, pick its scheme: --set simulation.scheme=relaxation (or quasi-static).")
    if exact_loop and value != "exact":
        raise ConfigError("--tire-model", value, "'exact' with an observer or a dynamic controller",
                          "Their loops are built on the exact tire; give --no-observer, or another controller.")
    return value


def check_angle_option(value, key: str, option: str):
    """A road-wheel angle option [rad] checked as the config key it sets, with the degree slip named.

    ``--delta1 5`` is 5 rad, beyond ±π/2: the message names the option and the key, and, when the
    value would be in range as degrees, says so (5° = 0.0873 rad).
    """
    import math

    from ..checks import check_key
    from ..errors import ConfigError

    if value is None:
        return None
    try:
        return check_key(value, key, option)
    except ConfigError as e:
        rad = math.radians(value) if math.isfinite(value) else math.nan
        if math.isfinite(rad) and abs(rad) <= math.pi / 2:
            raise ConfigError(option, value, f"an angle in radians within ±π/2 (the key {key})",
                              f"This looks like degrees: {value:g}° = {rad:.4g} rad. Give {option} {rad:.4g}.") \
                from None
        raise e from None


def operating_point(model, delta1, delta2, yaw_rate, ay):
    """The equilibrium of the CLI's ``--delta1/--delta2`` or ``--yaw-rate``/``--lateral-acceleration``."""
    from ..steady import equilibrium

    delta1 = check_angle_option(delta1, "input.delta1", "--delta1")
    delta2 = check_angle_option(delta2, "input.delta2", "--delta2")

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


#: the loop options, the same in every command that takes a loop (docs/interfaces.md, "The loop
#: of a command"); ``--saturation`` only where a saturation acts (nonlinear runs)
_LOOP_OPTIONS = (
    click.option("--open-loop", is_flag=True, help="No feedback: ignore any [controller] of the config."),
    click.option("--closed-loop", is_flag=True,
                 help="Feedback with the config's [controller] (gain or poles, delay, saturation)."),
    click.option("--gain", nargs=4, type=float, default=None, metavar="F11 F12 F21 F22",
                 help="Closed loop with this state-feedback gain F, row-major (rows δ1, δ2) [rad/rad, rad·s/rad]."),
    click.option("--poles", nargs=2, type=float, default=None, metavar="P1 P2",
                 help="Closed loop with F placing the reduced closed-loop poles [1/s]."),
    click.option("--delay", type=float, default=None,
                 help="Input delay δ_U [s] of the feedback (overrides the config)."),
)
_SATURATION_OPTION = click.option("--saturation", type=float, default=None,
                                  help="Steering limit |δ| [rad] of the feedback (overrides the config).")


def loop_options(f=None, *, saturation: bool = False):
    """``--open-loop``, ``--closed-loop``, ``--gain``, ``--poles``, ``--delay`` [, ``--saturation``].

    They mean the same in every command; what a command does without any of them (its default
    loop) is its own, said in its help and in its output (:func:`command_loop`).
    """
    def deco(g):
        opts = (*_LOOP_OPTIONS, _SATURATION_OPTION) if saturation else _LOOP_OPTIONS
        for o in reversed(opts):
            g = o(g)
        return g

    return deco if f is None else deco(f)


def command_loop(cfg, model, *, default: str, open_loop=False, closed_loop=False, gain=None, poles=None,
                 delay=None, saturation=None, equilibrium=None, dynamic: bool = False):
    """The loop of a command from its loop options and the config's ``[controller]``.

    Parameters
    ----------
    default : {"config", "open"}
        Without ``--open-loop``, ``--closed-loop``, ``--gain`` or ``--poles``: ``"config"`` runs the
        config's controller when it has a gain or poles (linearizations, handling tests), ``"open"``
        runs without feedback (sweeps over states and parameters: chart, phase, basin).
    dynamic : bool
        Whether the command takes a dynamic controller (``[controller] statespace``: spectrum,
        frequency, simulate); otherwise such a controller in the config is refused where it
        would act.

    Returns
    -------
    singletrack.control.resolve.Loop
        With ``source`` ``"--gain"``, ``"--poles"``, the config's key, or ``"open loop"``.

    Raises
    ------
    ConfigError
        Naming the options: more than one of ``--open-loop``, ``--closed-loop``, ``--gain``,
        ``--poles``; ``--closed-loop`` with a config without a controller; ``--delay`` in open
        loop; a bad gain, pole pair or delay.
    """
    from ..checks import check_delay, check_gain, check_poles
    from ..control.resolve import Loop, resolve_loop
    from ..errors import ConfigError

    given = {"--open-loop": open_loop, "--closed-loop": closed_loop, "--gain": gain is not None,
             "--poles": poles is not None}
    chosen = [k for k, v in given.items() if v]
    if len(chosen) > 1:
        raise ConfigError("/".join(chosen), " ".join(chosen), "at most one of --open-loop, --closed-loop, "
                          "--gain F11 F12 F21 F22, --poles P1 P2")
    sec = cfg["controller"]
    has_controller = "gain" in sec or "poles" in sec or "statespace" in sec
    if closed_loop and not has_controller:
        raise ConfigError("controller.gain", None, "a [controller] gain or poles for --closed-loop",
                          "Set it with --set 'controller.gain=[[F11, F12], [F21, F22]]' (or controller.poles), "
                          "or give --gain / --poles.")
    saturation = check_angle_option(saturation, "controller.saturation", "--saturation")
    F = check_gain(list(gain), "--gain", chi=model.params.vehicle.chi) if gain is not None else None
    P = check_poles(list(poles), "--poles") if poles is not None else None
    d = check_delay(delay, "--delay") if delay is not None else None
    if default == "open" and not chosen:
        open_loop = True
    loop = resolve_loop(sec, model, open_loop=open_loop, gain=F, poles=P, delay=d, equilibrium=equilibrium,
                        saturation=saturation, dynamic=dynamic)
    if d is not None and d > 0 and not loop.closed:
        raise ConfigError("--delay", delay, "0 in open loop (the delay acts through the feedback)",
                          "Give --closed-loop, --gain or --poles (or a [controller] gain in the config).")
    if not loop.closed:  # the config's saturation belongs to its controller: in open loop only the option's
        return Loop.of(None, 0.0, saturation, "open loop")
    source = {"gain": "--gain", "poles": "--poles"}.get(loop.source, loop.source)
    return Loop(loop.feedback, loop.saturation, source, loop.u_star, dynamic=loop.dynamic)


#: where a loop's gain came from (``Loop.source``) → the words of the report
def loop_text(loop, observer=None) -> str:
    """The loop of a command in words, the same in every command's text, JSON and figure title
    (:meth:`singletrack.control.resolve.Loop.text`).

    Parameters
    ----------
    loop : Loop
        The resolved loop (:func:`command_loop`).
    observer : ObserverDesign or dict, optional
        The observer whose estimate the feedback reads (or its ``to_dict()``).
    """
    return loop.text(observer)


def loop_report(loop, observer=None) -> dict:
    """The loop entries of a command's JSON: :meth:`~singletrack.control.resolve.Loop.describe`
    (``loop``, ``gain``, ``delay``, ``saturation``, ``gain_source``), ``observer_outputs`` (None
    without an observer) and ``loop_text`` (:func:`~singletrack.control.resolve.loop_words`).
    ``loop``: a Loop, or such a description (a run's, :func:`~singletrack.control.resolve.describe_run`)."""
    from collections.abc import Mapping

    from ..control.resolve import loop_words, observer_parts

    d = dict(loop) if isinstance(loop, Mapping) else loop.describe()
    d["observer_outputs"] = None if observer is None else observer_parts(observer)[1]
    d["loop_text"] = loop_words(d, observer)
    return d
