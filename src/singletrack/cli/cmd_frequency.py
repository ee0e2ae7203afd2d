"""``singletrack frequency``: the exact frequency response of the full ODE-PDE and the ISO 7401 metrics.

The loop and the operating point are chosen with the options of ``spectrum`` (the shared
:func:`~singletrack.cli.app.op_options` and :func:`~singletrack.cli.app.loop_options`, resolved by
:func:`~singletrack.cli.app.command_loop`), and the config's ``[observer]`` acts as in ``spectrum``:
the same loop for the same config. Registered on :data:`singletrack.cli.main`.
"""

from __future__ import annotations

import atexit
import functools
import gc
import math
from contextlib import contextmanager

import click

from ..errors import ConfigError
from .app import (
    common_options,
    files_of,
    finish,
    load_from_cli,
    loop_options,
    main,
    op_options,
    operating_point,
    tire_model_option,
)

__all__ = ["frequency_cmd", "frequency_dict", "FloatList", "collector_paused"]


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


@contextmanager
def collector_paused():
    """Python's cyclic garbage collector paused inside the block, and idle at the process's exit.

    The command imports scipy, xarray and matplotlib and builds a figure of thousands of
    artists: each full collection walks all of those objects again and frees next to nothing.
    Inside the block the collector is off (reference counting still frees what it frees; the
    cycles left are collected after the block, when it is on again as before). At the exit of
    the process the objects still alive are frozen (:func:`gc.freeze`, an :mod:`atexit` hook
    registered once): the interpreter's shutdown would otherwise walk them in collection after
    collection, 0.5 s or more after the command has finished. Memory is not kept longer than the
    process; only cycles alive at its exit are left to the operating system.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()
        _freeze_at_exit()


@functools.cache
def _freeze_at_exit() -> None:
    atexit.register(gc.freeze)


#: the ISO 7401 metrics of the text report and the JSON's ``metric_units``, in order
METRIC_UNITS = {
    "yaw_rate_gain": "1/s", "lateral_acceleration_gain": "m/s^2/rad", "sideslip_gain": "rad/rad",
    "yaw_rate_gain_handwheel": "(deg/s)/deg", "lateral_acceleration_gain_handwheel": "(m/s^2)/(100 deg)",
    "resonance_frequency": "Hz", "peak_ratio": "-", "phase_lag_r_1hz": "deg", "phase_lag_ay_1hz": "deg",
    "bandwidth_r": "Hz", "bandwidth_ay": "Hz"}

#: the highest frequency searched for the resonance and the bandwidths [Hz]
#: (:func:`singletrack.response.metrics.frequency_metrics`)
SEARCH_MAX_HZ = 10.0


def frequency_dict(cfg, *, eq=None, omega=None, open_loop=False, closed_loop=False, gain=None, poles=None, delay=None,
                   outputs=("beta", "r", "ay", "Fy1", "Fy2"), no_observer=False, tire_model="exact"):
    """(JSON dict, FrequencyResponse, metrics) of ``singletrack frequency`` for a config.

    The loop is that of ``spectrum`` for the same config and options (the config's controller by
    default, :func:`~singletrack.cli.app.command_loop`), with its ``[observer]`` when the table names
    outputs (:func:`singletrack.control.resolve.resolve_observer`) unless ``no_observer``.
    """
    import numpy as np

    from ..control.resolve import Loop, resolve_observer
    from ..linearization import linearize, zero_equilibrium
    from ..model import SingleTrack
    from ..response.frequency import default_omega, frequency_response
    from ..response.metrics import frequency_metrics
    from ..spectra.dynamic import dynamic_loop
    from .app import check_tire_model, command_loop, loop_report

    model = SingleTrack(cfg.params)
    eq = zero_equilibrium(model) if eq is None else eq
    if not eq.success:
        raise ConfigError("equilibrium", eq.message, "a converged equilibrium (change the operating point)")
    lp = command_loop(cfg, model, default="config", open_loop=open_loop, closed_loop=closed_loop, gain=gain,
                      poles=poles, delay=delay, equilibrium=eq, dynamic=True)
    K = lp.dynamic
    # a linearization: no saturation acts
    lp = Loop.of(lp.gain, lp.delay, None, lp.source) if K is None else Loop.of_controller(K, lp.delay, None,
                                                                                           lp.source)
    ob = None if no_observer or K is not None else resolve_observer(cfg["observer"], model, lp.gain,
                                                                    open_loop=open_loop, equilibrium=eq)
    if omega is None:   # the band starts two decades below the slowest pole of the (reduced, delay-free) loop
        if K is None:
            lam = np.linalg.eigvals(linearize(model, eq, gain=lp.gain, delay=lp.delay).reduced_matrix())
        else:
            lam = dynamic_loop(linearize(model, eq), K).reduced_eigenvalues()
        w = default_omega(slowest=float(np.min(np.abs(lam))) if lam.size else None)
    else:
        w = omega
    tire_model = check_tire_model(tire_model, exact_loop=ob is not None or K is not None)
    fr = frequency_response(model, eq, omega=w, gain=lp.gain, delay=lp.delay, outputs=outputs, observer=ob,
                            controller=K, tire=tire_model)
    ratio = cfg.params.vehicle.steering_ratio
    kw = {"steering_ratio": ratio, "f_max": SEARCH_MAX_HZ, "observer": ob, "controller": K}
    met = {"full": frequency_metrics(fr.linearization, tire=tire_model, **kw),
           "reduced": frequency_metrics(fr.linearization, reduced=True, **kw)}
    out = fr.to_dict()
    out.update(loop_report(lp, ob))
    if ob is not None:
        out["observer"] = ob.to_dict()
    out["metrics"] = met
    out["metric_units"] = dict(METRIC_UNITS)
    out["search_max_frequency"] = SEARCH_MAX_HZ
    return out, fr, met


@main.command("frequency")
@common_options
@op_options
@loop_options
@click.option("--omega", cls=FloatList, type=click.UNPROCESSED, default=None, metavar="W1 W2 ...",
              help="Angular frequencies ω > 0 [rad/s] (default: 400 log-spaced from 0.01 to 100 Hz).")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Folder for bode.png and frequency.nc.")
@click.option("--no-observer", "no_observer", is_flag=True,
              help="Feed back X itself even when the config has an [observer] section (as spectrum).")
@tire_model_option
@collector_paused()
def frequency_cmd(config, preset, sets, as_json, delta1, delta2, yaw_rate, ay, gain, poles, open_loop, closed_loop,
                  delay, omega, out, no_observer, tire_model):
    """Exact steering frequency response of the full ODE-PDE, beside the reduced model's, with ISO 7401 metrics.

    The loop is that of spectrum for the same config: the config's [controller] (and its
    [observer], unless --no-observer) by default; --open-loop, --gain, --poles, --delay override it.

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
                                poles=poles, delay=delay, no_observer=no_observer, tire_model=tire_model)
    if out is not None:
        from pathlib import Path

        import matplotlib.pyplot as plt

        from ..plotting import save_figure
        from ..plotting.frequency import plot_bode

        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        fig = plot_bode(fr, metrics=met["full"], reduced_metrics=met["reduced"], loop=d)   # d: its loop_text
        save_figure(fig, folder / "bode.png")   # at savefig.dpi, as plot_bode laid it out: one layout, one draw
        plt.close(fig)
        fr.to_netcdf(folder / "frequency.nc")
        d["files"] = files_of([folder / "bode.png", folder / "frequency.nc"], folder)
    finish(as_json, d, lambda: _print(d), failed=not fr.success)


def metric_value(d, key, which="full"):
    """The text of one ISO 7401 metric of ``d`` (the JSON): the number with its unit, or what its
    absence means (no resonance, or a −3 dB crossing above the search band: "> 10 Hz")."""
    from ._shared import quantity

    v = d["metrics"][which].get(key)
    if v is None and key.startswith("bandwidth_"):
        return f"> {d['search_max_frequency']:g} Hz"
    if v is None and key == "resonance_frequency":
        return f"none below {d['search_max_frequency']:g} Hz"
    return quantity(v, METRIC_UNITS[key])


def frequency_text(d) -> str:
    """The text report of ``singletrack frequency`` (and of ``maneuver frequency``'s exact response)."""
    import numpy as np

    from ._shared import paragraph, table

    rows = [[k, metric_value(d, k, "full"), metric_value(d, k, "reduced")] for k in METRIC_UNITS]
    tire = "" if d.get("tire", "exact") == "exact" else f"{d['tire']} tire, "
    head = paragraph(f"ISO 7401 frequency response at v_x = {d['vx']:.4g} m/s, {tire}{d['loop_text']}")
    w = np.asarray(d["omega"])
    tail = paragraph(f"{w.size} frequencies from {w.min():.4g} to {w.max():.4g} rad/s; status {d['status']}: "
                     f"{d['message']}")
    full = "full ODE-PDE" if d.get("tire", "exact") == "exact" else f"{d['tire']} tire"
    return "\n".join([head, table(rows, ["metric", full, "reduced (τ_z → 0)"]), tail])


def _print(d):
    click.echo(frequency_text(d))
