"""Model commands: ``config``, ``analyze``, ``design``, ``steady``, ``schemes``."""

from __future__ import annotations

import math

import click

from ..version import __version__
from .app import common_options, finish, load_from_cli, loop_report, main, op_options, operating_point

__all__ = ["analysis_dict"]


@main.command("config")
@common_options
def config_cmd(config, preset, sets, as_json):
    """Print a complete, commented config (it loads back to the same parameters)."""
    from ..config import commented_config
    from ..params import DEFAULT_PRESET

    cfg = load_from_cli(config, preset, sets)
    name = preset or cfg.resolved.get("preset", DEFAULT_PRESET)
    finish(as_json, cfg.resolved, lambda: click.echo(commented_config(name, cfg)))


def analysis_dict(cfg, eq=None):
    """The ``analyze`` JSON (docs/interfaces.md) for a config at an equilibrium."""
    from ..assumptions import check_assumptions
    from ..control.resolve import Loop
    from ..model import SingleTrack
    from ..reduced import reduce, steering_tendency

    model = SingleTrack(cfg.params)
    red = reduce(model, eq)
    checks = check_assumptions(model, red)
    return {
        "vx": model.vx,
        "tau_z": model.tau_z,
        "cornering_stiffness": red.C.tolist(),
        "understeer_index": red.understeer_index,
        "critical_speed": red.critical_speed,
        "oversteer": steering_tendency(red.understeer_index) == "oversteer",
        "steering_tendency": steering_tendency(red.understeer_index),
        "reduced": red.to_dict(),
        "ratio_tau_z_tau_X": red.ratio,
        "assumptions": {k: v.to_dict() for k, v in checks.items()},
        "equilibrium": red.equilibrium.to_dict(),
        "status": red.equilibrium.status,
        "message": red.equilibrium.message,
        "version": __version__,
        **loop_report(Loop.of(None)),  # the reduced model of the vehicle itself
    }


@main.command("analyze")
@common_options
@op_options
def analyze_cmd(config, preset, sets, as_json, delta1, delta2, yaw_rate, ay):
    """Equilibrium, cornering stiffness, reduced model, time scales and assumption checks."""
    from ..model import SingleTrack

    cfg = load_from_cli(config, preset, sets)
    eq = operating_point(SingleTrack(cfg.params), delta1, delta2, yaw_rate, ay)
    d = analysis_dict(cfg, eq)
    finish(as_json, d, lambda: _print_analysis(d), failed=d["status"] < 0)


def _fmt_eigs(e):
    return ", ".join(f"{re:.6g}{'' if im == 0 else f' {im:+.6g}j'}" for re, im in e)


def _print_analysis(d):
    from ._shared import paragraph, state_value, table

    rows = []
    eq = d["equilibrium"]
    z = {k: state_value(eq[k]) for k in ("beta", "r", "delta1", "delta2")}
    rows.append(["equilibrium", f"β* = {z['beta']} rad, r* = {z['r']} rad/s, δ* = "
                 f"[{z['delta1']}, {z['delta2']}] rad ({eq['message']})"])
    rows.append(["cornering stiffness C̃",
                 f"[{d['cornering_stiffness'][0]:.6g}, {d['cornering_stiffness'][1]:.6g}] N/rad"])
    rows.append(["understeer index C̃1 l1/(C̃2 l2)", f"{d['understeer_index']:.6g} ({d['steering_tendency']})"])
    cs = d["critical_speed"]
    rows.append(["critical speed", f"none ({d['steering_tendency']})" if cs is None or not math.isfinite(cs)
                 else f"{cs:.6g} m/s"])
    rows.append(["reduced eigenvalues", _fmt_eigs(d["reduced"]["eigenvalues"]) + " 1/s"])
    rows.append(["Hurwitz", str(d["reduced"]["hurwitz"])])
    tX = d["reduced"]["tau_X"]
    rows.append(["τ_X, τ_z", f"{tX:.6g} s, {d['tau_z']:.6g} s" if tX else f"inf, {d['tau_z']:.6g} s"])
    rows.append(["τ_z/τ_X", f"{d['ratio_tau_z_tau_X']:.4g}"])
    for k, v in d["assumptions"].items():
        rows.append([f"ass:{k}", ("holds — " if v["holds"] else "FAILS — ") + v["reason"]])
    click.echo(paragraph(f"singletrack analyze — v_x = {d['vx']:g} m/s, {d['loop_text']}"))
    click.echo(table(rows, align="ll"))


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
    eq = operating_point(model, delta1, delta2, yaw_rate, ay)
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
    from ..control.resolve import Loop

    lp = Loop.of(d.F, 0.0, None, "design")
    out.update({k: v for k, v in loop_report(lp).items() if k not in ("gain", "delay")})

    def text():
        F = d.F
        from ._shared import paragraph

        click.echo(paragraph(f"loop of the closed-loop poles: {out['loop_text']} (reduced model)"))
        click.echo(f"F = [[{F[0, 0]:.6g}, {F[0, 1]:.6g}], [{F[1, 0]:.6g}, {F[1, 1]:.6g}]]  (rad/rad, rad·s/rad)")
        click.echo(f"closed-loop reduced poles: {_fmt_eigs(out['closed_loop_eigenvalues'])} 1/s")
        click.echo(f"τ_X* = {d.tau_X_closed:.6g} s, τ_z/τ_X* = {d.ratio_closed:.4g}")

    finish(as_json, out, text, failed=not d.success)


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
    import numpy as np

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
        finish(True, steady_state(model, np.asarray(al)).to_dict())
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
        for a, F, C in zip(ss.alpha, ss.Fy, ss.C, strict=True):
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
