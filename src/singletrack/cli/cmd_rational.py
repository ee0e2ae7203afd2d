"""``singletrack rational``: a certified finite-order model of the exact loop, for python-control and MATLAB.

The loop and the operating point are the options of ``frequency`` (the shared
`singletrack.cli.app.op_options` and `singletrack.cli.app.loop_options`, by default the
config's controller). Writes ``model.npz`` (``A, B, C, D``, ``inputs``, ``outputs``; no pickle),
``model.mat`` (the same names) and ``rational.png``. Registered on `singletrack.cli.main`.
"""

from __future__ import annotations

import click

from ..errors import ConfigError
from .app import common_options, files_of, finish, load_from_cli, loop_options, main, op_options, operating_point

__all__ = ["rational_cmd", "rational_dict"]

#: the API's argument → the option that sets it (messages name the option)
_OPTION_OF = {"omega_max": "--omega-max", "tol": "--tol", "max_order": "--max-order", "outputs": "--outputs",
              "inputs": "--inputs", "method": "--method"}


def rational_dict(cfg, *, eq=None, open_loop=False, closed_loop=False, gain=None, poles=None, delay=None,
                  omega_max, tol=1e-4, max_order=None, inputs=("delta1",), outputs=("beta", "r", "ay"),
                  method="vf"):
    """(JSON dict, RationalModel) of ``singletrack rational`` for a config."""
    from ..linearization import zero_equilibrium
    from ..model import SingleTrack
    from ..rational import rational_model
    from .cmd_spectrum import _loop

    model = SingleTrack(cfg.params)
    eq = zero_equilibrium(model) if eq is None else eq
    if not eq.success:
        raise ConfigError("equilibrium", eq.message, "a converged equilibrium (change the operating point)")
    F, d, source = _loop(cfg, model, eq, open_loop, gain, poles, delay, closed_loop)
    try:
        rm = rational_model(model, eq, gain=F, delay=d, inputs=inputs, outputs=outputs, omega_max=omega_max,
                            tol=tol, max_order=max_order, method=method)
    except ConfigError as e:
        if e.path in _OPTION_OF:
            raise ConfigError(_OPTION_OF[e.path], e.value, e.allowed, e.hint) from None
        raise
    out = rm.to_dict()
    out["gain_source"] = source
    return out, rm


@main.command("rational")
@common_options
@op_options
@loop_options
@click.option("--omega-max", type=float, required=True, help="Upper end ω_max of the certified band [rad/s].")
@click.option("--tol", type=float, default=1e-4, show_default=True,
              help="Certified bound of sup|H − Ĥ|/sup|H| over 0 ≤ ω ≤ ω_max, per channel, in (0, 1).")
@click.option("--max-order", type=int, default=None, help="Largest number of states accepted.")
@click.option("--inputs", "inputs", default="delta1", show_default=True, metavar="NAMES",
              help="Comma-separated inputs: delta1, and delta2 where vehicle.chi = 1.")
@click.option("--outputs", "outputs", default="beta,r,ay", show_default=True, metavar="NAMES",
              help="Comma-separated outputs among beta, r, ay, Fy1, Fy2.")
@click.option("--method", default="vf", show_default=True, metavar="NAME",
              help="vf (vector fitting), aaa, or balanced (truncation of the Chebyshev collocation).")
@click.option("--out", type=click.Path(file_okay=False), required=True,
              help="Folder for model.npz, model.mat and rational.png.")
def rational_cmd(config, preset, sets, as_json, delta1, delta2, yaw_rate, ay, gain, poles, open_loop, closed_loop,
                 delay, omega_max, tol, max_order, inputs, outputs, method, out):
    """Certified finite-order state-space model of the exact ODE-PDE loop (python-control / MATLAB ss).

    Example: singletrack rational --preset paper --open-loop --omega-max 300 --out rat1
    """
    from pathlib import Path

    from ..model import SingleTrack

    cfg = load_from_cli(config, preset, sets)
    model = SingleTrack(cfg.params)
    eq = None
    if yaw_rate is not None or ay is not None or delta1 != 0.0 or delta2 != 0.0:
        eq = operating_point(model, delta1, delta2, yaw_rate, ay)
    names_in = tuple(x.strip() for x in inputs.split(",") if x.strip())
    names_out = tuple(x.strip() for x in outputs.split(",") if x.strip())
    d, rm = rational_dict(cfg, eq=eq, open_loop=open_loop, closed_loop=closed_loop, gain=gain, poles=poles,
                          delay=delay, omega_max=omega_max, tol=tol, max_order=max_order, inputs=names_in,
                          outputs=names_out, method=method)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    if rm.order:
        import matplotlib.pyplot as plt

        from ..rational.figure import plot_rational

        files += [rm.save_npz(folder / "model.npz"), rm.save_mat(folder / "model.mat")]
        fig = plot_rational(rm)
        fig.savefig(folder / "rational.png", dpi=130)
        plt.close(fig)
        files.append(folder / "rational.png")
    d["files"] = files_of(files, folder)
    finish(as_json, d, lambda: _print(d), failed=not rm.success)


def _print(d):
    from ._shared import paragraph, table

    loop = "open loop" if d["loop"] == "open" else f"closed loop, δ_U = {d['delay']:g} s"
    rows = [[k, f"{v:.3g}", f"{d['sampled_errors'][k]:.3g}", f"{d['above_errors'][k]:.3g}"]
            for k, v in d["channel_bounds"].items()]
    click.echo(table(rows, ["channel", "certified bound", "sampled error", "error above ω_max (sampled)"],
                     title=f"Certified rational model — v_x = {d['vx']:g} m/s, {loop}, order {d['order']} "
                           f"({d['method']})"))
    click.echo(paragraph(f"0 ≤ ω ≤ {d['omega_max']:g} rad/s, tol {d['tol']:g}; right-half-plane poles: model "
                         f"{d['rhp_model']}, exact {d['rhp_exact']}; status {d['status']}: {d['message']}"))
