"""``singletrack identify``: parameters from test logs, with intervals and an identifiability report.

``singletrack identify CONFIG --data F.csv [--data F2.csv ...] --fit KEY [--fit KEY ...] [--validate H.csv]
[--out DIR] [--json]`` runs `identify` and writes, in ``DIR``:
``fitted.toml`` (the input config with the fitted values, for every other command),
``identification.json`` (what ``--json`` prints), ``identification.nc`` (the result file),
``fit.png``, ``correlation.png`` and ``parameters.png``. Bad input exits 2 before anything is
written; a fit whose parameters the data do not determine exits 1 and writes no ``fitted.toml``.
"""

from __future__ import annotations

import click

from .app import common_options, files_of, finish, main

__all__ = ["identify_cmd"]

_OUTPUTS = ("fitted.toml", "identification.json", "identification.nc", "fit.png", "correlation.png",
            "parameters.png")


@main.command("identify")
@common_options
@click.option("--data", "data", multiple=True, metavar="FILE",
              help="A log (CSV: t, delta1 or steering_wheel, r/ay/beta, optional vx) or a frequency response "
                   "(frequency.nc, or CSV: f, <channel>_gain, <channel>_phase [deg]); repeatable.")
@click.option("--fit", "fit", multiple=True, metavar="KEY",
              help="A config key to fit (e.g. vehicle.Iz, tire.front.sigma0, tire.rear.mu, tire.front.L, "
                   "tire.front.cornering_stiffness, bias.r); repeatable.")
@click.option("--validate", "validate", multiple=True, metavar="FILE",
              help="A held-out log: simulated with the fitted values and scored, not fitted; repeatable.")
@click.option("--channels", default=None, metavar="C1,C2",
              help="The channels to fit, from r, ay, beta (default: every one a file holds).")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Folder for fitted.toml, identification.json/.nc and the figures.")
@click.option("--no-figures", is_flag=True, help="Write no figures.")
@click.option("--serial", is_flag=True, help="Run every simulation in this process (no Dask cluster).")
@click.option("--workers", type=int, default=None, help="Workers of a local Dask cluster, if one is started.")
def identify_cmd(config, preset, sets, as_json, data, fit, validate, channels, out, no_figures, serial, workers):
    """Fit config keys to test logs by weighted least squares on the full ODE-PDE model.

    Prints each parameter with its 95 % interval, the identifiability report (rank and condition of
    the Fisher information, correlations, the combinations the data do not determine) and the fit
    quality (docs/identification.md).

    Example: singletrack identify car.toml --data step.csv --data random.csv --fit vehicle.Iz
    --fit tire.front.sigma0 --fit tire.rear.sigma0 --validate sweep.csv --out fit1
    """
    from pathlib import Path

    from ..batch import ExecutionOptions
    from ..config import load_config
    from ..errors import ConfigError
    from ..identification import identify

    if config is None:
        if preset is None:
            raise ConfigError("CONFIG", None, "a TOML config with the known values and the first guesses",
                              "Start from `singletrack config --preset NAME > car.toml`.")
        cfg = load_config(preset=preset, overrides=list(sets))
        base, overrides = cfg, ()
    else:
        base, overrides = config, tuple(sets)
    if not data:
        raise ConfigError("--data", None, "at least one log or frequency response, e.g. --data step.csv")
    ch = None
    if channels is not None:
        ch = tuple(c.strip() for c in channels.split(",") if c.strip())
        bad = [c for c in ch if c not in ("r", "ay", "beta")]
        if bad or not ch:
            raise ConfigError("--channels", channels, "a comma-separated list from r, ay, beta")
    execution = ExecutionOptions(scheduler="serial" if serial else None, workers=workers)
    res = identify(base, list(data), list(fit), channels=ch, overrides=overrides, validate=list(validate),
                   execution=execution)
    payload = res.to_dict()
    files = []
    if out is not None:
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        for name in _OUTPUTS:  # no stale file of an earlier run may look like this run's output
            (folder / name).unlink(missing_ok=True)
        if not no_figures:
            from ..identification.figures import save_figures

            files += save_figures(res, folder)
        files.append(res.save(folder / "identification.nc"))
        if res.success:
            files.append(res.write_fitted(folder / "fitted.toml"))
        payload["files"] = files_of([*files, folder / "identification.json"], folder)
        tmp = folder / ".identification.json.tmp"
        tmp.write_text(_json(payload))
        tmp.replace(folder / "identification.json")
    else:
        payload["files"] = {}
    finish(as_json, payload, lambda: _print(res), failed=not res.success)


def _json(payload) -> str:
    import json

    from ..protocol import to_jsonable

    return json.dumps(to_jsonable(payload), indent=2, allow_nan=False)


def _g(v, spec=".5g"):
    return "—" if v is None else format(v, spec)


def _print(res):
    from ._shared import paragraph, table

    rows = []
    for k, p in res.parameters.items():
        ci = f"[{p['ci95'][0]:.5g}, {p['ci95'][1]:.5g}]" if p["ci95"] else "not determined"
        rows.append([k, _g(p["value"]), _g(p["initial"]), ci, _g(p["std"], ".3g"), p.get("unit", "") or "-",
                     p.get("interval") or "—"])
    click.echo(table(rows, ["key", "value", "initial", "ci95", "std", "unit", "interval"],
                     title="identified parameters (95 % intervals)", align="lrrlrll"))
    idf = res.identifiability
    click.echo(paragraph(f"Fisher information: rank {idf['rank']} of {idf['parameters']}, condition number "
                         f"{_g(idf['condition_number'], '.3g')}"))
    for g in idf["degenerate"]:
        click.echo(paragraph(f"not determined: {g['combination']}. {g['description']}"))
    q = []
    for kind, rows_ in (("fit", res.quality), ("held out", res.validation)):
        for row in rows_:
            for ch, v in row.items():
                if isinstance(v, dict):
                    q.append([f"{row['source']} ({kind})", ch, _g(v["rmse"], ".3g"), _g(v["fit_percent"], ".2f"),
                              _g(v.get("noise"), ".3g")])
            if "error" in row:
                q.append([f"{row['source']} ({kind})", "—", row["error"], "", ""])
    click.echo(table(q, ["experiment", "channel", "rmse", "fit %", "noise"],
                     title="fit quality (fit % = 100 (1 − NRMSE))", align="llrrr"))
    click.echo(paragraph(f"status {res.status}: {res.message} ({res.wall_time:.1f} s)"))
