"""``singletrack spectrum``: eigenvalues of the full linearized ODE-PDE, verdict, delay margin.

The loop is taken, in this order, from ``--open-loop``; ``--gain F11 F12 F21 F22`` (row-major);
``--poles P1 P2`` (pole placement on the reduced pair, ``sect:Controllllll``); the config's
``[controller]`` ``gain``, ``poles`` or ``statespace`` (a dynamic controller δU = K(s) δy,
:mod:`singletrack.spectra.dynamic`); else open loop. The input delay is ``--delay`` or the
config's ``controller.delay`` (closed loop only). Registered on :data:`singletrack.cli.main`.
"""

from __future__ import annotations

import math

import click

from ..errors import ConfigError
from .app import (
    command_loop,
    common_options,
    files_of,
    finish,
    load_from_cli,
    loop_options,
    loop_report,
    main,
    op_options,
    operating_point,
    tire_model_option,
)

__all__ = ["spectrum_cmd", "spectrum_dict", "linear_loop"]


def linear_loop(cfg, model, eq, open_loop, gain, poles, delay, closed_loop=False, dynamic=False):
    """The loop of a linearization's loop options: :func:`~singletrack.cli.app.command_loop`, by
    default the config's controller, without its saturation (which does not act on a linearization);
    ``dynamic`` takes a ``[controller] statespace`` (else it is refused)."""
    from ..control.resolve import Loop

    loop = command_loop(cfg, model, default="config", open_loop=open_loop, closed_loop=closed_loop, gain=gain,
                        poles=poles, delay=delay, equilibrium=eq, dynamic=dynamic)
    if loop.dynamic is not None:
        return Loop.of_controller(loop.dynamic, loop.delay, None, loop.source)
    return Loop.of(loop.gain, loop.delay, None, loop.source)


def _loop(cfg, model, eq, open_loop, gain, poles, delay, closed_loop=False):
    """(F, δ_U, source) of :func:`linear_loop`."""
    loop = linear_loop(cfg, model, eq, open_loop, gain, poles, delay, closed_loop)
    return loop.gain, loop.delay, loop.source


def spectrum_dict(cfg, *, eq=None, open_loop=False, closed_loop=False, gain=None, poles=None, delay=None, count=6,
                  n=None,
                  tol=None, want_margin=False, no_observer=False, tire_model="exact"):
    """The ``spectrum`` JSON for a config (see module docstring for the loop).

    With an ``[observer]`` table naming ``outputs`` (and not ``no_observer``), the loop feeds back
    the observer's estimate (:func:`singletrack.control.resolve.resolve_observer`).
    """
    from ..control.resolve import resolve_observer
    from ..linearization import zero_equilibrium
    from ..model import SingleTrack
    from ..spectra import delay_margin, spectrum

    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ConfigError("--count", count, "an integer ≥ 1 (how many eigenvalues to report)")
    if n is not None and not (4 <= n <= 128):
        raise ConfigError("--n", n, "an integer in [4, 128] (Chebyshev intervals per tire)")
    model = SingleTrack(cfg.params)
    eq = zero_equilibrium(model) if eq is None else eq
    if not eq.success:
        raise ConfigError("equilibrium", eq.message, "a converged equilibrium (change the operating point)")
    lp = linear_loop(cfg, model, eq, open_loop, gain, poles, delay, closed_loop, dynamic=True)
    F, d, source = lp.gain, lp.delay, lp.source
    tol = float(cfg["chart"]["tolerance"]) if tol is None else tol
    if not (math.isfinite(tol) and tol > 0):
        raise ConfigError("--tolerance", tol, "a finite number > 0 [1/s]")
    K = lp.dynamic
    ob = None if no_observer or K is not None else resolve_observer(cfg["observer"], model, F, open_loop=open_loop,
                                                                    equilibrium=eq)
    from .app import check_tire_model

    tire_model = check_tire_model(tire_model, exact_loop=ob is not None or K is not None)
    sp = spectrum(model, eq, gain=F, delay=d, count=count, n=n, tol=tol, throw=False, observer=ob, controller=K,
                  tire=tire_model)
    out = sp.to_dict()
    out.update({
        "loop": "closed" if lp.closed else "open",
        "gain_source": source,
        "equilibrium": eq.to_dict(),
        "tau_z": model.tau_z,
        "delay_margin": None,
        "tire": tire_model,
    })
    out.update({k: v for k, v in loop_report(lp, ob).items() if k not in ("gain", "delay")})
    if want_margin:
        if not lp.closed:
            raise ConfigError("--delay-margin", True, "a closed loop (give --gain or --poles)",
                              "The delay margin is a property of the feedback loop.")
        if tire_model != "exact":
            raise ConfigError("--delay-margin", True, "the exact tire (--tire-model exact)",
                              "The delay margin is computed on the distributed tire's loop.")
        dm = delay_margin(model, eq, gain=F, tol=tol, observer=ob, controller=K)
        out["delay_margin"] = dm.delay_margin if math.isfinite(dm.delay_margin) else None
        out["delay_margin_detail"] = dm.to_dict()
    return out, sp


@main.command("spectrum")
@common_options
@op_options
@loop_options
@click.option("--count", type=int, default=6, show_default=True, help="Eigenvalues to report.")
@click.option("--n", "n", type=int, default=None, help="Chebyshev intervals per tire (default from v_x/L).")
@click.option("--tolerance", "tol", type=float, default=None,
              help="Marginal band |max Re λ| ≤ tolerance [1/s] (default chart.tolerance).")
@click.option("--delay-margin", "want_margin", is_flag=True, help="Also compute the delay margin.")
@click.option("--out", type=click.Path(file_okay=False), default=None, help="Folder for spectrum.png.")
@click.option("--no-observer", "no_observer", is_flag=True,
              help="Feed back X itself even when the config has an [observer] section.")
@tire_model_option
def spectrum_cmd(config, preset, sets, as_json, delta1, delta2, yaw_rate, ay, gain, poles, open_loop, closed_loop,
                 delay, count, n, tol, want_margin, out, no_observer, tire_model):
    """Rightmost eigenvalues of the full linearized ODE-PDE (two routes), verdict, delay margin.

    Example: singletrack spectrum --preset paper --open-loop --json
    """
    from ..model import SingleTrack

    cfg = load_from_cli(config, preset, sets)
    model = SingleTrack(cfg.params)
    # the operating point of the other linearizing commands; none given: the zero equilibrium
    given = yaw_rate is not None or ay is not None or delta1 != 0.0 or delta2 != 0.0
    eq = operating_point(model, delta1, delta2, yaw_rate, ay) if given else None
    d, sp = spectrum_dict(cfg, eq=eq, open_loop=open_loop, closed_loop=closed_loop, gain=gain, poles=poles,
                          delay=delay, count=count, n=n, tol=tol, want_margin=want_margin, no_observer=no_observer,
                          tire_model=tire_model)
    if out is not None:
        from pathlib import Path

        from ..control.resolve import resolve_observer
        from ..plotting.spectrum import plot_spectrum
        from ..spectra import spectrum

        K = linear_loop(cfg, model, eq, open_loop, gain, poles, delay, closed_loop, dynamic=True).dynamic
        ob = None if no_observer or K is not None else resolve_observer(cfg["observer"], model, sp.gain,
                                                                        open_loop=open_loop, equilibrium=eq)
        wide = spectrum(model, eq, gain=sp.gain, delay=sp.delay, count=max(count, 40), n=n, tol=sp.tolerance,
                        throw=False, observer=ob, controller=K, tire=tire_model)
        fig = plot_spectrum(wide, highlight=count, loop=d)
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        fig.savefig(folder / "spectrum.png", dpi=150)
        d["files"] = files_of([folder / "spectrum.png"], folder)
        d["figure"] = str(folder / "spectrum.png")  # the earlier spelling of files["spectrum.png"], for one release
    finish(as_json, d, lambda: _print(d), failed=d["verdict"] == "unresolved")


def _print(d):
    import numpy as np

    from ._shared import paragraph, table

    out = []
    rows = [[str(k), f"{re:.10g}", f"{im:.10g}", "yes" if pol else "no"]
            for k, ((re, im), pol) in enumerate(zip(d["eigenvalues"], d["polished"], strict=True), 1)]
    tire = "" if d.get("tire", "exact") == "exact" else f"{d['tire']} tire, "
    out.append(paragraph(f"singletrack spectrum — v_x = {d['vx']:g} m/s, {tire}{d['loop_text']}"))
    out.append(table(rows, ["#", "Re λ [1/s]", "Im λ [1/s]", "polished"], align="rrrl"))
    red = ", ".join(f"{re:.6g}{'' if im == 0 else f' {im:+.6g}j'}" for re, im in d["reduced_eigenvalues"])
    out.append(paragraph(f"reduced model (τ_z → 0): {red} 1/s"
                         + (" (separation principle: controller and observer poles)" if "observer" in d else "")))
    if "observer" in d:
        o = d["observer"]
        out.append(paragraph(f"observer: {o['method']} on outputs {o['outputs']}, "
                             f"L = {np.round(np.asarray(o['L']), 6).tolist()}"))
    out.append(paragraph(f"verdict: {d['verdict']} (tolerance {d['tolerance']:g} 1/s); method {d['method']}; "
                         f"resolution n = {d['resolution']['n']} (check {d['resolution']['n_check']})"
                         + (f", delay line m = {d['resolution']['m']}" if d["resolution"]["m"] else "")
                         + f"; dropped {d['dropped']}; certified {d['certified']}"))
    if "delay_margin_detail" in d:
        dm = d["delay_margin_detail"]
        if dm["delay_margin_infinite"]:
            out.append("delay margin: infinite (no delay destabilizes the loop)")
        else:
            out.append(paragraph(f"delay margin: {dm['delay_margin']:.10g} s at ω = {dm['crossing_frequency']:.10g} "
                                 f"rad/s (verified by route 1: {dm['verified']})"))
    if d["message"] != "converged":
        out.append(paragraph(f"note: {d['message']}"))
    click.echo("\n".join(out))
