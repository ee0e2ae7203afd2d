"""``singletrack phase``: β–r phase portrait with both models, equilibria and separatrices (docs/regional.md).

Registered on :data:`singletrack.cli.main` when :mod:`singletrack.cli` imports this module.
"""

from __future__ import annotations

from pathlib import Path

import click

from ._shared import eigenvalues_text, loop_options, state_value
from .app import check_angle_option, command_loop, common_options, finish, load_from_cli, loop_report, main

__all__ = ["phase_cmd", "equilibria_cmd"]


def _range(text, what):
    from ..errors import ConfigError

    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise ConfigError(what, text, "a range LO:HI of two numbers") from None
    return lo, hi


@main.command("phase")
@common_options
@click.option("--beta", "beta_range", default="-0.1:0.1", show_default=True, metavar="LO:HI",
              help="Sideslip range of the box [rad].")
@click.option("--r", "r_range", default="-0.3:0.3", show_default=True, metavar="LO:HI",
              help="Yaw-rate range of the box [rad/s].")
@click.option("--n", "n", type=int, default=8, show_default=True, help="Initial states per side of the box.")
@click.option("--t-end", type=float, default=6.0, show_default=True, help="Horizon of the trajectories [s].")
@loop_options
@click.option("--no-full", is_flag=True, help="Reduced-model trajectories only (faster).")
@click.option("--out", type=click.Path(file_okay=False), default="phase", show_default=True,
              help="Output folder: phase.png, phase.json (the summary), phase.nc (the curves).")
def phase_cmd(config, preset, sets, as_json, beta_range, r_range, n, t_end, open_loop, closed_loop, gain, poles, delay,
              saturation, delta1, no_full, out):
    """Phase portrait in the β–r plane: trajectories of the full ODE-PDE and of the reduced model,
    equilibria by type, and the saddles' stable manifolds (separatrices, backward integration of
    the reduced model). Open loop, or closed loop with the configured gain, delay and saturation.

    \b
        singletrack phase --preset paper --out phase
        singletrack phase --closed-loop --saturation 0.1745 --out phase-cl
    """
    import json

    from ..model import SingleTrack
    from ..plotting.phase import plot_phase
    from ..protocol import to_jsonable
    from ..regional import phase_portrait

    cfg = load_from_cli(config, preset, sets)
    loop = command_loop(cfg, SingleTrack(cfg.params), default="open", open_loop=open_loop, closed_loop=closed_loop,
                        gain=gain, poles=poles, delay=delay, saturation=saturation)
    gain, dly, sat = loop.gain, loop.delay, loop.saturation
    delta1 = check_angle_option(delta1, "input.delta1", "--delta1")
    P = phase_portrait(cfg, beta=_range(beta_range, "--beta"), r=_range(r_range, "--r"), n=n, t_end=t_end,
                       gain=gain, delay=dly, saturation=sat, delta=(delta1, 0.0), full=not no_full)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    fig = plot_phase(P, loop=loop_report(loop))
    fig.savefig(folder / "phase.png", dpi=150)
    (folder / "phase.json").write_text(json.dumps(to_jsonable(P.summary()), indent=1, allow_nan=False))
    nc = P.save(folder / "phase.nc")
    summary = {"status": P.status, "message": P.message, "equilibria": P.equilibria, "loop": P.loop,
               "trajectories": {"reduced": len(P.reduced), "full": len(P.full)},
               "separatrices": len(P.separatrices),
               "files": {"phase.png": str(folder / "phase.png"), "phase.json": str(folder / "phase.json"),
                         "phase.nc": str(nc)}}
    summary.update({k: v for k, v in loop_report(loop).items() if k != "loop"})  # "loop": the portrait's

    def text():
        click.echo(f"loop: {summary['loop_text']}")
        for e in P.equilibria:
            click.echo(f"{e['type']:>15}: β* = {state_value(e['beta'])} rad, r* = {state_value(e['r'])} rad/s")
        click.echo(f"{len(P.reduced)} reduced and {len(P.full)} full trajectories, {len(P.separatrices)} separatrix "
                   f"branches; {P.message}")

    finish(as_json, summary, text, failed=not P.success)


@main.command("equilibria")
@common_options
@click.option("--delta1", type=float, default=0.0, show_default=True, help="Constant front steering [rad].")
@click.option("--delta2", type=float, default=0.0, show_default=True, help="Constant rear steering [rad].")
@click.option("--beta", "beta_range", default=None, metavar="LO:HI", help="Search box on β* [rad].")
@click.option("--r", "r_range", default=None, metavar="LO:HI", help="Search box on r* [rad/s].")
@click.option("--no-spectra", is_flag=True, help="Skip the full model's spectra (faster).")
def equilibria_cmd(config, preset, sets, as_json, delta1, delta2, beta_range, r_range, no_spectra):
    """Every equilibrium at a constant steering, with its type, reduced eigenvalues and full spectrum."""
    from ..control.resolve import Loop
    from ..model import SingleTrack
    from ..regional import equilibria

    cfg = load_from_cli(config, preset, sets)
    delta1 = check_angle_option(delta1, "input.delta1", "--delta1")
    delta2 = check_angle_option(delta2, "input.delta2", "--delta2")
    E = equilibria(SingleTrack(cfg.params), (delta1, delta2),
                   beta=None if beta_range is None else _range(beta_range, "--beta"),
                   r=None if r_range is None else _range(r_range, "--r"), spectra=not no_spectra)
    open_loop = loop_report(Loop.of(None))
    if as_json:
        finish(True, {**E.to_dict(), **open_loop}, failed=not E.success)
        return
    click.echo(f"loop: {open_loop['loop_text']} (the equilibria of a constant steering)")
    click.echo(E.message)
    for p in E:
        ev = eigenvalues_text(p.reduced_eigenvalues)
        line = (f"{p.type:>15}: β* = {state_value(p.X[0])} rad, r* = {state_value(p.X[1])} rad/s; "
                f"reduced λ = {ev} 1/s")
        if p.full is not None:
            line += (f"; full max Re λ = {p.full['max_real']:.8g} 1/s ({p.full['verdict']}, "
                     f"{'certified' if p.full['certified'] else 'not certified'})")
        click.echo(line)
