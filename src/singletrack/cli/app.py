"""The ``singletrack`` command line (docs/interfaces.md), built on :mod:`click`.

Every command takes ``CONFIG`` or ``--preset NAME``, any number of ``--set key=value``
overrides and ``--json``. Bad input exits with status 2 and a one-paragraph message that names
the key path, the value and what is allowed; no traceback (``--debug`` shows one).

Each group of commands lives in a module of its own (``cmd_simulate``, ``cmd_spectrum``,
``cmd_chart``, ``cmd_reproduce``) and registers itself on :data:`main`; the package
``__init__`` imports them all.
"""

from __future__ import annotations

import functools
import json
import math
import sys

import click
import numpy as np

from .. import __version__
from ..errors import SingletrackError

__all__ = ["main", "common_options", "load_from_cli", "emit_json", "to_jsonable", "fail"]


def to_jsonable(obj, nonfinite: str = "null"):
    """Convert numpy / complex / non-finite values to JSON-safe Python.

    ``nonfinite="null"`` maps inf and NaN to None (CLI output, strict JSON); ``"string"`` keeps
    them as "inf", "-inf", "nan" (caches that must round-trip the value).
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v, nonfinite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v, nonfinite) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), nonfinite)
    if isinstance(obj, (complex, np.complexfloating)):
        return [to_jsonable(float(obj.real), nonfinite), to_jsonable(float(obj.imag), nonfinite)]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        if math.isfinite(f):
            return f
        if nonfinite == "null":
            return None
        return "inf" if f > 0 else "-inf" if f < 0 else "nan"
    return obj


def emit_json(obj) -> None:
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

    if config is None and preset is None:
        preset = "paper"
    return load_config(config, preset=preset, overrides=list(sets))


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="singletrack")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of short error messages.")
def main(debug):
    """Single-track vehicle models with distributed tire friction dynamics."""


@main.command("config")
@common_options
def config_cmd(config, preset, sets, as_json):
    """Print a complete, commented config (it loads back to the same parameters)."""
    from ..config import commented_config

    cfg = load_from_cli(config, preset, sets)
    if as_json:
        emit_json(cfg.resolved)
    else:
        click.echo(commented_config(preset or cfg.resolved.get("preset", "paper"), cfg))


def _operating_point(model, delta1, delta2, yaw_rate, ay):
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


def analysis_dict(cfg, eq=None):
    """The ``analyze`` JSON (docs/interfaces.md) for a config at an equilibrium."""
    from ..assumptions import check_assumptions
    from ..model import SingleTrack
    from ..reduced import reduce

    model = SingleTrack(cfg.params)
    red = reduce(model, eq)
    checks = check_assumptions(model, red)
    return {
        "vx": model.vx,
        "tau_z": model.tau_z,
        "cornering_stiffness": red.C.tolist(),
        "understeer_index": red.understeer_index,
        "critical_speed": red.critical_speed,
        "oversteer": bool(red.understeer_index > 1),
        "reduced": red.to_dict(),
        "ratio_tau_z_tau_X": red.ratio,
        "assumptions": {k: v.to_dict() for k, v in checks.items()},
        "equilibrium": red.equilibrium.to_dict(),
        "status": red.equilibrium.status,
        "message": red.equilibrium.message,
        "version": __version__,
    }


@main.command("analyze")
@common_options
@op_options
def analyze_cmd(config, preset, sets, as_json, delta1, delta2, yaw_rate, ay):
    """Equilibrium, cornering stiffness, reduced model, time scales and assumption checks."""
    from ..model import SingleTrack

    cfg = load_from_cli(config, preset, sets)
    eq = _operating_point(SingleTrack(cfg.params), delta1, delta2, yaw_rate, ay)
    d = analysis_dict(cfg, eq)
    if as_json:
        emit_json(d)
    else:
        _print_analysis(d)
    if d["status"] < 0:
        sys.exit(1)


def _fmt_eigs(e):
    return ", ".join(f"{re:.6g}{'' if im == 0 else f' {im:+.6g}j'}" for re, im in e)


def _print_analysis(d):
    from rich.console import Console
    from rich.table import Table

    c = Console()
    t = Table(title=f"singletrack analyze — v_x = {d['vx']:g} m/s", show_header=False)
    t.add_column(style="bold")
    t.add_column()
    eq = d["equilibrium"]
    z = {k: eq[k] + 0.0 for k in ("beta", "r", "delta1", "delta2")}  # no "-0"
    t.add_row("equilibrium", f"β* = {z['beta']:.6g} rad, r* = {z['r']:.6g} rad/s, δ* = "
              f"[{z['delta1']:.6g}, {z['delta2']:.6g}] rad ({eq['message']})")
    t.add_row("cornering stiffness C̃", f"[{d['cornering_stiffness'][0]:.6g}, {d['cornering_stiffness'][1]:.6g}] N/rad")
    t.add_row("understeer index C̃1 l1/(C̃2 l2)", f"{d['understeer_index']:.6g} "
              f"({'oversteer' if d['oversteer'] else 'understeer'})")
    cs = d["critical_speed"]
    t.add_row("critical speed", "none (understeer)" if cs is None or not math.isfinite(cs) else f"{cs:.6g} m/s")
    t.add_row("reduced eigenvalues", _fmt_eigs(d["reduced"]["eigenvalues"]) + " 1/s")
    t.add_row("Hurwitz", str(d["reduced"]["hurwitz"]))
    tX = d["reduced"]["tau_X"]
    t.add_row("τ_X, τ_z", f"{tX:.6g} s, {d['tau_z']:.6g} s" if tX else f"inf, {d['tau_z']:.6g} s")
    t.add_row("τ_z/τ_X", f"{d['ratio_tau_z_tau_X']:.4g}")
    for k, v in d["assumptions"].items():
        t.add_row(f"ass:{k}", ("holds — " if v["holds"] else "FAILS — ") + v["reason"])
    c.print(t)


@main.command("design")
@common_options
@op_options
@click.option("--poles", nargs=2, type=float, default=None, metavar="P1 P2",
              help="Reduced closed-loop poles [1/s].")
@click.option("--method", type=click.Choice(["place", "closed_form", "lqr"]), default=None,
              help="Design method (default: place with --poles, closed_form with --rho, else lqr).")
@click.option("--rho", type=float, default=None, help="Decay rate of the all-wheel closed form [1/s].")
def design_cmd(config, preset, sets, as_json, delta1, delta2, yaw_rate, ay, poles, method, rho):
    """Design a steering gain F on the reduced model (pole placement, closed form, LQR)."""
    from ..control.synthesis import design
    from ..model import SingleTrack
    from ..reduced import reduce

    cfg = load_from_cli(config, preset, sets)
    model = SingleTrack(cfg.params)
    eq = _operating_point(model, delta1, delta2, yaw_rate, ay)
    if poles is None and method is None and rho is None:
        cp = cfg["controller"].get("poles")
        poles = tuple(cp) if cp is not None else None
        if poles is None:
            raise click.UsageError("give --poles P1 P2, --rho, --method lqr, or controller.poles in the config")
    red = reduce(model, eq)
    d = design(red, poles, method=method, rho=rho)
    out = d.to_dict()
    out.update({"reduced_eigenvalues_open": red.to_dict()["eigenvalues"], "tau_z": red.tau_z,
                "equilibrium": eq.to_dict()})
    if as_json:
        emit_json(out)
    else:
        F = d.F
        click.echo(f"F = [[{F[0, 0]:.6g}, {F[0, 1]:.6g}], [{F[1, 0]:.6g}, {F[1, 1]:.6g}]]  (rad/rad, rad·s/rad)")
        click.echo(f"closed-loop reduced poles: {_fmt_eigs(out['closed_loop_eigenvalues'])} 1/s")
        click.echo(f"τ_X* = {d.tau_X_closed:.6g} s, τ_z/τ_X* = {d.ratio_closed:.4g}")


class _GreedyFloats(click.Option):
    """An option that takes every following number: ``--alpha 0 0.01 0.05``."""

    def add_to_parser(self, parser, ctx):
        super().add_to_parser(parser, ctx)
        name = self.opts[0]
        opt = parser._long_opt.get(name) or parser._short_opt.get(name)
        orig = opt.process

        def process(value, state):
            vals = [value]
            while state.rargs:
                nxt = state.rargs[0]
                try:
                    float(nxt)
                except ValueError:
                    break
                vals.append(state.rargs.pop(0))
            orig(tuple(vals), state)

        opt.process = process

    def type_cast_value(self, ctx, value):
        if value is None:
            return ()
        vals = value if isinstance(value, (tuple, list)) else (value,)
        out = []
        for v in vals:
            try:
                out.append(float(v))
            except (TypeError, ValueError):
                raise click.BadParameter(f"{v!r} is not allowed: expected slip angles in rad, e.g. --alpha 0 0.01",
                                         ctx=ctx, param=self) from None
        return tuple(out)


@main.command("steady")
@common_options
@click.option("--alpha", "alphas", cls=_GreedyFloats, default=None, metavar="A1 [A2 ...]",
              help="Slip angles [rad] (any number).")
@click.option("--out", type=click.Path(file_okay=False), default=None, help="Folder for steady.png.")
def steady_cmd(config, preset, sets, as_json, alphas, out):
    """Steady tire forces F̂_y(α) and cornering stiffnesses C̃(α) at given slip angles [rad].

    Example: singletrack steady --alpha 0 0.01 0.05 --json. Without --json it plots the tire
    curves to OUT/steady.png.
    """
    from ..model import SingleTrack
    from ..steady import steady_state

    cfg = load_from_cli(config, preset, sets)
    model = SingleTrack(cfg.params)
    al = list(alphas or ())
    for i, a in enumerate(al):
        if not math.isfinite(a):
            raise click.BadParameter(f"alpha[{i}] = {a} is not allowed: expected finite slip angles [rad]")
    if as_json:
        if not al:
            raise click.UsageError("give slip angles: --alpha A1 A2 ... [rad]")
        emit_json(steady_state(model, np.asarray(al)).to_dict())
        return
    from pathlib import Path

    from ..plotting import plot_steady

    fig = plot_steady(model, marks=al)
    folder = Path(out or ".")
    folder.mkdir(parents=True, exist_ok=True)
    fig.savefig(folder / "steady.png", dpi=150)
    click.echo(f"wrote {folder / 'steady.png'}")
    if al:
        ss = steady_state(model, np.asarray(al))
        for a, F, C in zip(ss.alpha, ss.Fy, ss.C):
            click.echo(f"α = {a:+.6g} rad: F̂ = [{F[0]:.6g}, {F[1]:.6g}] N, C̃ = [{C[0]:.6g}, {C[1]:.6g}] N/rad")


@main.command("schemes")
def schemes_cmd():
    """List the registered PDE schemes."""
    try:
        from ..schemes import SCHEMES
    except ImportError:  # pragma: no cover
        click.echo("no schemes registered")
        return
    for name, cls in SCHEMES.items():
        click.echo(f"{name:16s} order {getattr(cls, 'order', None)!s:6s} {(cls.__doc__ or '').strip().splitlines()[0]}")
