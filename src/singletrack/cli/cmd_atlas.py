"""``singletrack tire-models``: the atlas of the lumped tire models against the exact distributed tire.

A sweep over the speed, so a command of its own beside ``frequency`` (which answers one speed):
for each lumped variant (relaxation-length tire, steady tire = reduced model) and output, the
frequency above which its response leaves the exact one by more than 5 % in gain or 5° in
phase (`singletrack.response.atlas.tire_atlas`). The loop and the operating point are the
options of ``frequency`` (the shared `singletrack.cli.app.op_options` and
`singletrack.cli.app.loop_options`, by default the config's controller), applied at every speed.
Writes ``atlas.nc`` (`singletrack.response.atlas.TireAtlas.save`) and ``atlas.png``.
Registered on `singletrack.cli.main`.
"""

from __future__ import annotations

import math

import click

from ..errors import ConfigError
from .app import common_options, files_of, finish, load_from_cli, loop_options, main, op_options, operating_point

__all__ = ["tire_models_cmd", "tire_models_dict"]

#: the API's argument → the option that sets it (messages name the option)
_OPTION_OF = {"vx": "--vx-min/--vx-max", "omega_min": "--omega-min", "omega_max": "--omega-max",
              "variants": "--variants", "outputs": "--outputs", "n_omega": "--n-omega"}


def _names(text: str) -> tuple:
    return tuple(x.strip() for x in text.split(",") if x.strip())


def tire_models_dict(cfg, *, vx_min=1.0, vx_max=60.0, n=60, op=None, open_loop=False, closed_loop=False,
                     gain=None, poles=None, delay=None, variants=("relaxation", "steady"),
                     outputs=("beta", "r", "ay", "Fy1", "Fy2"), omega_min=2 * math.pi * 0.01,
                     omega_max=2 * math.pi * 100.0, n_omega=400):
    """(JSON dict, TireAtlas) of ``singletrack tire-models`` for a config.

    ``op`` is ``(delta1, delta2, yaw_rate, ay)`` of the operating-point options (None: straight
    running); it and the loop are resolved at every speed.
    """
    import numpy as np

    from ..checks import check_number
    from ..response.atlas import tire_atlas
    from .cmd_spectrum import _loop

    lo = check_number(vx_min, "--vx-min", lo=0.0, lo_open=True, unit="m/s")
    hi = check_number(vx_max, "--vx-max", lo=lo, unit="m/s", hint="--vx-max must not be below --vx-min.")
    if isinstance(n, bool) or not isinstance(n, int) or not (1 <= n <= 1000):
        raise ConfigError("--n", n, "an integer in [1, 1000] (speeds of the atlas)")
    if hi == lo and n != 1:
        n = 1
    sources = []

    def loop(model, eq):
        F, d, source = _loop(cfg, model, eq, open_loop, gain, poles, delay, closed_loop)
        sources.append((source, d))
        return F, d

    eq_of = None if op is None else (lambda model: operating_point(model, *op))
    try:
        atlas = tire_atlas(cfg.params, np.linspace(lo, hi, n), variants=variants, outputs=outputs,
                           equilibrium=eq_of, loop=loop, omega_min=omega_min, omega_max=omega_max,
                           n_omega=n_omega, loop_text="(loop per speed)")
    except ConfigError as e:
        if e.path in _OPTION_OF:
            raise ConfigError(_OPTION_OF[e.path], e.value, e.allowed, e.hint) from None
        raise
    src, d = sources[0] if sources else ("open loop", 0.0)
    text = "open loop" if src == "open loop" else f"closed loop ({src}, δ_U = {d:g} s, at every speed)"
    from dataclasses import replace

    atlas = replace(atlas, loop=text)
    out = atlas.to_dict()
    out["gain_source"] = src
    return out, atlas


@main.command("tire-models")
@common_options
@op_options
@loop_options
@click.option("--vx-min", type=float, default=1.0, show_default=True, help="Lowest speed of the atlas [m/s].")
@click.option("--vx-max", type=float, default=60.0, show_default=True, help="Highest speed of the atlas [m/s].")
@click.option("--n", "n", type=int, default=60, show_default=True, help="Number of speeds (evenly spaced).")
@click.option("--variants", default="relaxation,steady", show_default=True, metavar="NAMES",
              help="Comma-separated lumped tires: relaxation (first-order, σ = −v_x H′(0)/H(0)), steady (reduced).")
@click.option("--outputs", default="beta,r,ay,Fy1,Fy2", show_default=True, metavar="NAMES",
              help="Comma-separated outputs among beta, r, ay, Fy1, Fy2 (per front steering δ1).")
@click.option("--omega-max", type=float, default=2 * math.pi * 100.0, show_default="2π·100 Hz",
              help="Upper end of the searched band [rad/s] (the lower end is 2π·0.01 rad/s).")
@click.option("--out", type=click.Path(file_okay=False), required=True, help="Folder for atlas.nc and atlas.png.")
def tire_models_cmd(config, preset, sets, as_json, delta1, delta2, yaw_rate, ay, gain, poles, open_loop,
                    closed_loop, delay, vx_min, vx_max, n, variants, outputs, omega_max, out):
    """Atlas of the lumped tire models: where the relaxation-length and the steady tire leave the exact
    response (5 % in gain or 5° in phase), over the speed.

    Example: singletrack tire-models --preset paper --open-loop --vx-min 1 --vx-max 60 --n 60 --out atlas1
    """
    from pathlib import Path

    op = None
    if yaw_rate is not None or ay is not None or delta1 != 0.0 or delta2 != 0.0:
        op = (delta1, delta2, yaw_rate, ay)
    cfg = load_from_cli(config, preset, sets)
    d, atlas = tire_models_dict(cfg, vx_min=vx_min, vx_max=vx_max, n=n, op=op, open_loop=open_loop,
                                closed_loop=closed_loop, gain=gain, poles=poles, delay=delay,
                                variants=_names(variants), outputs=_names(outputs), omega_max=omega_max)
    import matplotlib.pyplot as plt

    from ..response.atlas import plot_atlas

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    files = [atlas.save(folder / "atlas.nc")]
    fig = plot_atlas(atlas)
    fig.savefig(folder / "atlas.png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    files.append(folder / "atlas.png")
    d["files"] = files_of(files, folder)
    finish(as_json, d, lambda: _print(d, atlas), failed=not atlas.success)


def _print(d, atlas):
    import numpy as np

    from ._shared import paragraph, table

    idx = np.unique(np.linspace(0, atlas.vx.size - 1, min(atlas.vx.size, 12)).round().astype(int))
    fmax = atlas.omega_max / (2 * math.pi)
    for i, name in enumerate(atlas.variants):
        rows = []
        for j in idx:
            cells = []
            for k in range(len(atlas.outputs)):
                f = atlas.f_fail[i, k, j]
                cells.append(f"> {fmax:g}" if np.isinf(f) else ("—" if np.isnan(f) else f"{f:.3g}"))
            rows.append([f"{atlas.vx[j]:g}", *cells])
        click.echo(table(rows, ["v_x [m/s]", *atlas.outputs], align="r" * (1 + len(atlas.outputs)),
                         title=f"{name} tire: frequency of failure f [Hz] (> {100 * atlas.gain_tol:g} % gain or "
                               f"> {atlas.phase_tol_deg:g}° phase against the exact tire) — {atlas.loop}"))
    s = atlas.relaxation_length
    click.echo(paragraph(f"relaxation length σ: front {np.nanmin(s[0]):.4g}–{np.nanmax(s[0]):.4g} m, rear "
                         f"{np.nanmin(s[1]):.4g}–{np.nanmax(s[1]):.4g} m; status {d['status']}: {d['message']}"))
    for note in atlas.notes[:5]:
        click.echo(paragraph(note))
