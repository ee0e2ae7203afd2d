"""``singletrack frequency``: the exact frequency response of the full ODE-PDE and the ISO 7401 metrics.

The loop and the operating point are chosen with the options of ``spectrum`` (the shared
:func:`~singletrack.cli.app.op_options` and :func:`~singletrack.cli.app.loop_options`, resolved by
:func:`singletrack.cli.cmd_spectrum._loop`). Registered on :data:`singletrack.cli.main`.
"""

from __future__ import annotations

import math

import click
import numpy as np

from ..errors import ConfigError
from .app import common_options, files_of, finish, load_from_cli, loop_options, main, op_options, operating_point

__all__ = ["frequency_cmd", "frequency_dict", "FloatList"]


def _is_number(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


class FloatList(click.Option):
    """An option that takes every following number: ``--omega 1 2 3.5`` (stops at the first non-number)."""

    def add_to_parser(self, parser, ctx):
        ret = super().add_to_parser(parser, ctx)
        for name in self.opts:
            opt = parser._long_opt.get(name) or parser._short_opt.get(name)
            if opt is None:
                continue
            previous = opt.process

            def process(value, state, previous=previous):
                vals = [value]
                while state.rargs and _is_number(state.rargs[0]):
                    vals.append(state.rargs.pop(0))
                previous(tuple(vals), state)

            opt.process = process
            break
        return ret


def frequency_dict(cfg, *, eq=None, omega=None, open_loop=False, closed_loop=False, gain=None, poles=None, delay=None,
                   outputs=("beta", "r", "ay", "Fy1", "Fy2")):
    """(JSON dict, FrequencyResponse, metrics) of ``singletrack frequency`` for a config."""
    import numpy as np

    from ..linearization import linearize, zero_equilibrium
    from ..model import SingleTrack
    from ..response.frequency import default_omega, frequency_response
    from ..response.metrics import frequency_metrics
    from .cmd_spectrum import _loop

    model = SingleTrack(cfg.params)
    eq = zero_equilibrium(model) if eq is None else eq
    if not eq.success:
        raise ConfigError("equilibrium", eq.message, "a converged equilibrium (change the operating point)")
    F, d, source = _loop(cfg, model, eq, open_loop, gain, poles, delay, closed_loop)
    if omega is None:   # the band starts two decades below the slowest pole of the (reduced, delay-free) loop
        lam = np.linalg.eigvals(linearize(model, eq, gain=F, delay=d).reduced_matrix())
        w = default_omega(slowest=float(np.min(np.abs(lam))) if lam.size else None)
    else:
        w = omega
    fr = frequency_response(model, eq, omega=w, gain=F, delay=d, outputs=outputs)
    ratio = cfg.params.vehicle.steering_ratio
    met = {"full": frequency_metrics(fr.linearization, steering_ratio=ratio),
           "reduced": frequency_metrics(fr.linearization, reduced=True, steering_ratio=ratio)}
    out = fr.to_dict()
    out["gain_source"] = source
    out["metrics"] = met
    out["metric_units"] = {
        "yaw_rate_gain": "1/s", "lateral_acceleration_gain": "m/s^2/rad", "sideslip_gain": "rad/rad",
        "yaw_rate_gain_handwheel": "(deg/s)/deg", "lateral_acceleration_gain_handwheel": "(m/s^2)/(100 deg)",
        "resonance_frequency": "Hz", "peak_ratio": "-", "phase_lag_r_1hz": "deg", "phase_lag_ay_1hz": "deg",
        "bandwidth_r": "Hz", "bandwidth_ay": "Hz"}
    return out, fr, met


@main.command("frequency")
@common_options
@op_options
@loop_options
@click.option("--omega", cls=FloatList, type=click.UNPROCESSED, default=None, metavar="W1 W2 ...",
              help="Angular frequencies ω > 0 [rad/s] (default: 400 log-spaced from 0.01 to 100 Hz).")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Folder for bode.png and frequency.nc.")
def frequency_cmd(config, preset, sets, as_json, delta1, delta2, yaw_rate, ay, gain, poles, open_loop, closed_loop,
                  delay, omega, out):
    """Exact steering frequency response of the full ODE-PDE, beside the reduced model's, with ISO 7401 metrics.

    Example: singletrack frequency --preset paper --open-loop --out freq1
    """
    from ..model import SingleTrack

    cfg = load_from_cli(config, preset, sets)
    model = SingleTrack(cfg.params)
    eq = None
    if yaw_rate is not None or ay is not None or delta1 != 0.0 or delta2 != 0.0:
        eq = operating_point(model, delta1, delta2, yaw_rate, ay)
    w = None
    if omega is not None:
        vals = omega if isinstance(omega, (tuple, list)) else (omega,)
        try:
            w = [float(v) for v in vals]
        except ValueError:
            raise ConfigError("--omega", list(vals), "numbers ω > 0 [rad/s]") from None
        if not all(math.isfinite(x) and x > 0 for x in w):
            bad = next(x for x in w if not (math.isfinite(x) and x > 0))
            raise ConfigError("--omega", bad, "finite angular frequencies ω > 0 [rad/s]",
                              "The steady-state gains (ω = 0) are reported under `metrics`.")
    d, fr, met = frequency_dict(cfg, eq=eq, omega=w, open_loop=open_loop, closed_loop=closed_loop, gain=gain,
                                poles=poles, delay=delay)
    if out is not None:
        from pathlib import Path

        import matplotlib.pyplot as plt

        from ..plotting.frequency import plot_bode

        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        loop = {"loop": "open" if fr.gain is None else "closed", "gain": fr.gain, "delay": fr.delay,
                "gain_source": d.get("gain_source")}
        fig = plot_bode(fr, metrics=met["full"], reduced_metrics=met["reduced"], loop=loop)
        fig.savefig(folder / "bode.png", dpi=150)
        plt.close(fig)
        fr.to_netcdf(folder / "frequency.nc")
        d["files"] = files_of([folder / "bode.png", folder / "frequency.nc"], folder)
    finish(as_json, d, lambda: _print(d), failed=not fr.success)


def _fmt(v, spec=".4g"):
    return "—" if v is None else format(v, spec)


def _print(d):
    from rich.console import Console
    from rich.table import Table

    c = Console()
    loop = "open loop" if d["loop"] == "open" else f"closed loop, δ_U = {d['delay']:g} s"
    t = Table(title=f"ISO 7401 frequency response — v_x = {d['vx']:g} m/s, {loop}")
    t.add_column("metric")
    t.add_column("unit")
    t.add_column("full ODE-PDE", justify="right")
    t.add_column("reduced (τ_z → 0)", justify="right")
    for k, unit in d["metric_units"].items():
        t.add_row(k, unit, _fmt(d["metrics"]["full"][k]), _fmt(d["metrics"]["reduced"][k]))
    c.print(t)
    w = np.asarray(d["omega"])
    c.print(f"{w.size} frequencies from {w.min():.4g} to {w.max():.4g} rad/s; status {d['status']}: {d['message']}")
