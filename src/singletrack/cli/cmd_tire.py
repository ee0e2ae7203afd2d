"""Tire data commands: ``tire import`` (a Magic Formula ``.tir`` file → the model's tire parameters)."""

from __future__ import annotations

from pathlib import Path

import click

from .app import _guard, files_of, finish, main

__all__ = ["tire_group"]


@main.group("tire")
def tire_group():
    """Tires from the data users have (Magic Formula .tir files)."""


@tire_group.command("import")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--load", "load", type=float, required=True, metavar="FZ",
              help="Vertical load of one tire F_z [N].")
@click.option("--friction", type=click.Choice(["constant", "stribeck"]), default="constant", show_default=True,
              help="Friction law fitted to the Magic Formula curve.")
@click.option("--carcass", type=click.Choice(["flexible", "rigid"]), default="flexible", show_default=True,
              help="Flexible: σ0, L, φ reproduce K, σ_α and 2a; rigid: L = 2a and σ0 reproduce K.")
@click.option("--vx", type=float, default=20.0, show_default=True,
              help="Speed [m/s] of the Stribeck law's sliding speed v_x|α|.")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Folder for tire_fit.png (both curves).")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON on stdout.")
@_guard
def tire_import_cmd(file, load, friction, carcass, vx, out, as_json):
    """Read a .tir FILE and print the per-tire data at --load and the resulting σ0, L, φ and μ."""

    from ..calibration.fitting import import_tir
    from ..checks import check_key

    check_key(vx, "vehicle.vx", "--vx")
    imp = import_tir(file, load, carcass=carcass, law=friction, vx=vx, key="FILE", load_key="--load")
    d = imp.to_dict()
    if out is not None:
        from ..plotting.tire import plot_tire_fit

        Path(out).mkdir(parents=True, exist_ok=True)
        fig = plot_tire_fit(imp)
        png = Path(out) / "tire_fit.png"
        fig.savefig(png)
        d["files"] = files_of([png], out)
    finish(as_json, d, lambda: _print(d), failed=imp.status < 0)


def _print(d):
    from ._shared import table

    f, m = d["from_file"], d["model"]
    rows = [["cornering stiffness K (per tire)", f"{f['cornering_stiffness_per_tire']:.6g} N/rad"],
            ["peak friction μ_y", f"{f['peak_mu']:.6g}"],
            ["relaxation length σ_α", f"{f['relaxation_length']:.6g} m"],
            ["contact length 2a", f"{f['contact_length']:.6g} m"],
            ["peak slip angle α_peak", f"{d['fit']['alpha_peak_deg']:.4g}°"],
            ["→ sigma0", f"{m['sigma0']:.6g} 1/m"],
            ["→ L", f"{m['L']:.6g} m"],
            ["→ phi", f"{m['phi']:.6g} ({m['carcass']} carcass)"],
            ["→ mu", str(m["mu"])],
            ["model relaxation length", f"{m['relaxation_length']:.6g} m"],
            ["fit", d["fit"]["message"]]]
    click.echo(table(rows, title=f"{d['file']} ({d['format']}) at F_z = {d['load']:g} N per tire", align="ll"))
