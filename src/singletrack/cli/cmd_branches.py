"""``singletrack branches``: equilibrium branches through folds, the handling and bifurcation diagrams
(docs/regional.md).

Registered on :data:`singletrack.cli.main` when :mod:`singletrack.cli` imports this module.
"""

from __future__ import annotations

import math
from pathlib import Path

import click

from .app import common_options, finish, load_from_cli, loop_report, main

__all__ = ["branches_cmd", "parse_speeds"]


def parse_speeds(text, what: str = "--values"):
    """The speeds of ``"LO:HI:N"``: N equally spaced values from LO to HI, both included [m/s].

    Raises
    ------
    ConfigError
        Naming ``what``, for a malformed text, LO ≥ HI, N < 2 or a speed that is not > 0
        (:func:`~singletrack.regional.continuation.check_speeds`).
    """
    import numpy as np

    from ..errors import ConfigError
    from ..regional.continuation import check_speeds

    form = 'speeds "LO:HI:N" [m/s] with 0 < LO < HI and N ≥ 2, e.g. "20:80:31"'
    parts = text.split(":") if isinstance(text, str) else []
    if len(parts) != 3:
        raise ConfigError(what, text, form)
    try:
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ConfigError(what, text, form, "LO and HI must be numbers and N an integer.") from None
    if n < 2:
        raise ConfigError(what, text, form, f"N = {n}: a continuation needs at least 2 speeds.")
    if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
        raise ConfigError(what, text, form, "LO and HI must be finite with LO < HI.")
    vals = np.linspace(lo, hi, n)
    try:
        return check_speeds(vals, what)
    except ConfigError:
        raise ConfigError(what, text, form, f"LO = {lo:g} m/s: every speed must be > 0.") from None


def _not_with(option, value, parameter, allowed):
    from ..errors import ConfigError

    raise ConfigError(option, value, f"{option} only with --parameter {allowed}",
                      f"--parameter {parameter} does not use it; drop it.")


def _text(s: dict) -> list[str]:
    """The summary in words: one line per branch, one per change of type."""
    from ._shared import state_value as g

    vx_sweep = s["parameter"] == "vx"
    lines = [f"loop: {s['loop_text']} (equilibria of a constant steering, the reduced model's types)", s["message"]]
    for b in s["branches"]:
        rng = (f"v_x ∈ [{g(b['vx'][0])}, {g(b['vx'][1])}] m/s" if vx_sweep else
               f"δ₁ ∈ [{g(b['delta1'][0])}, {g(b['delta1'][1])}] rad, a_y ∈ [{g(b['ay'][0])}, {g(b['ay'][1])}] m/s²")
        lines.append(f"branch {b['branch']}: {b['points']} points, {rng}, β* ∈ [{g(b['beta'][0])}, "
                     f"{g(b['beta'][1])}] rad; {' → '.join(b['types'])}")
    for f in s["folds"]:
        where = (f"between v_x = {g(f['vx'])} and {g(f['next']['vx'])} m/s: at {g(f['vx'])} m/s"
                 if vx_sweep else f"at δ₁ = {g(f['delta1'])} rad:")
        change = "stability changes" if f["stability_changes"] else "stability unchanged"
        lines.append(f"change of type on branch {f['branch']} {where} a_y = {g(f['ay'])} m/s², "
                     f"β* = {g(f['beta'])} rad, r* = {g(f['r'])} rad/s; {f['from']} → {f['to']} ({change})")
    return lines


@main.command("branches")
@common_options
@click.option("--parameter", default="delta1", show_default=True, metavar="NAME",
              help="Continuation parameter: delta1, lateral_acceleration (the same curves, through the "
                   "folds in the steering) or vx (the speed, at constant steering).")
@click.option("--values", "values", default=None, metavar="LO:HI:N",
              help="Speeds of a vx continuation [m/s]: N values from LO to HI (required with vx).")
@click.option("--delta1", type=float, default=None, help="Constant front steering of a vx continuation [rad] "
              "(default 0).")
@click.option("--alpha-max", type=float, default=None,
              help="Rear-slip range |α₂| ≤ ALPHA_MAX of the delta1 branches [rad], in (0, π/2] (default 0.5).")
@click.option("--out", type=click.Path(file_okay=False), default="branches", show_default=True,
              help="Output folder: branches.nc, handling.png, bifurcation.png.")
@click.option("--no-plot", is_flag=True, help="Write branches.nc only.")
def branches_cmd(config, preset, sets, as_json, parameter, values, delta1, alpha_max, out, no_plot):
    """Branches of equilibria through folds, with the reduced model's stability along them.

    In the steering (delta1, lateral_acceleration) the branches are parametrized by the rear slip
    angle, so a fold in δ₁ is an ordinary point; in the speed (vx) the equilibria at each speed
    are joined by nearest neighbour. Writes OUT/branches.nc (every branch point, its type and
    stability, the changes of type), OUT/bifurcation.png (β* against δ₁ or v_x; stable solid,
    unstable dashed) and, in the steering, OUT/handling.png (δ₁ against a_y).

    \b
        singletrack branches --preset paper --out branches
        singletrack branches --set vehicle.vx=20 --alpha-max 0.3 --out branches-20
        singletrack branches --parameter vx --values 20:80:31 --out branches-vx
    """
    from ..model import SingleTrack
    from ..regional.continuation import check_alpha_max, check_parameter, equilibrium_branches

    check_parameter(parameter, "--parameter")
    kw = {}
    if parameter == "vx":
        if alpha_max is not None:
            _not_with("--alpha-max", alpha_max, parameter, "delta1 or lateral_acceleration")
        if values is None:
            from ..errors import ConfigError

            raise ConfigError("--values", None, 'the speeds "LO:HI:N" [m/s] of a vx continuation',
                              "Add e.g. --values 20:80:31.")
        kw["values"] = parse_speeds(values)
        if delta1 is not None:
            from ..checks import check_key

            kw["delta1"] = check_key(delta1, "input.delta1", "--delta1")
    else:
        if values is not None:
            _not_with("--values", values, parameter, "vx")
        if delta1 is not None:
            _not_with("--delta1", delta1, parameter, "vx")
        if alpha_max is not None:
            kw["alpha_max"] = check_alpha_max(alpha_max, "--alpha-max")
    cfg = load_from_cli(config, preset, sets)
    B = equilibrium_branches(SingleTrack(cfg.params), parameter, **kw)
    folder = Path(out)
    files = {"branches.nc": str(B.save(folder / "branches.nc"))}
    if not no_plot:
        from ..plotting.branches import plot_bifurcation, plot_handling

        figures = (("bifurcation.png", plot_bifurcation),) if parameter == "vx" else \
            (("handling.png", plot_handling), ("bifurcation.png", plot_bifurcation))
        for name, plot in figures:
            plot(B).savefig(folder / name, dpi=150)
            files[name] = str(folder / name)
    from ..control.resolve import Loop

    s = B.summary()
    s.update(loop_report(Loop.of(None)))  # the branches of the vehicle's equilibria, open loop
    s["files"] = files
    finish(as_json, s, "\n".join(_text(s)), failed=not B.success)

