"""Figures of a :class:`~singletrack.results.SimulationResult` (drawing only, no computation).

:func:`plot_simulation` draws the three panels of the paper's ``figure:StatesOpen`` /
``figure:StatesClosed``: (a) kinematic variables β, r; (b) axle forces F_y1, F_y2;
(c) steering inputs δ1, δ2; and (d) the norm ‖(X − X*, z_δ)‖_𝒳 of ``figure:ICs``.
`plot_bristles` draws z_δ(ξ, t) (``figure:PDEs``) and
:func:`plot_norm` the norm ‖(X − X*, z_δ)‖_𝒳 of one or more runs (``figure:ICs``).
"""

from __future__ import annotations

import math

import numpy as np

from ..control.resolve import describe_run, loop_words
from ._style import log_ticks, loop_text, place_legends, style

__all__ = ["plot_simulation", "plot_bristles", "plot_norm", "align_zeros", "run_heading"]


def run_heading(result, what: str, loop: dict | None = None) -> str:
    """The heading of a run's figure: ``what``, the speed and scheme, the loop in words and, for a
    run that stopped early, its message.

    ``loop``: the command's loop entries (``loop_text``, ``singletrack.cli.app.loop_report``);
    default: the words of the loop the run applied, read from its resolved config
    (:func:`~singletrack.control.resolve.describe_run`), with its observer where it had one.
    """
    if loop:
        words = loop_text(loop)
    else:
        obs = (result.config or {}).get("observer") or {}
        words = loop_words(describe_run(result.config or {}), obs if "method" in obs else None)
    vx = (result.config or {}).get("vehicle", {}).get("vx")
    head = f"{what} — " + (f"v$_x$ = {vx:g} m/s, " if vx is not None else "") + f"scheme {result.scheme}\n{words}"
    if not result.success:
        head += "\n" + _wrap(result.message, 95)
    return head


def align_zeros(ax, twin):
    """Set the y limits of ``ax`` and its twin ``twin`` so that y = 0 lies at the same height on both.

    Each range is widened to hold zero; both then put zero at the mean of their two fractions of
    the height below zero, kept within 10 … 90 % of the height (a range only grows, so no data
    leaves the axes; data of opposite signs share the height).
    """
    lims = []
    for a in (ax, twin):
        lo, hi = a.get_ylim()
        lo, hi = min(lo, 0.0), max(hi, 0.0)
        lims.append((lo, hi) if hi > lo else (-1.0, 1.0))
    f = min(max(float(np.mean([-lo / (hi - lo) for lo, hi in lims])), 0.1), 0.9)
    for a, (lo, hi) in zip((ax, twin), lims, strict=True):
        top = max(hi, -lo * (1.0 - f) / f)
        a.set_ylim(-top * f / (1.0 - f), top)


def plot_simulation(result, title: str | None = None, loop: dict | None = None):
    """Four stacked panels: (a) β [rad] and r [rad/s] (zeros aligned); (b) F_y [kN]; (c) δ [deg];
    (d) the norm ‖(X − X*, z_δ)‖_𝒳 (log scale). The heading names the loop (`run_heading`;
    ``loop``: the command's loop entries)."""
    plt = style()
    fig, (a, b, c, d) = plt.subplots(4, 1, figsize=(8.5, 11.0), sharex=True)
    t = result.t
    lb = a.plot(t, result.beta, color="C0", lw=1.6, label="β (sideslip) [rad]")
    a.set_ylabel("sideslip angle β [rad]", color="C0")
    a.tick_params(axis="y", labelcolor="C0")
    a2 = a.twinx()
    a2.grid(False)
    lr = a2.plot(t, result.r, color="C3", lw=1.6, label="r (yaw rate) [rad/s]")
    a2.set_ylabel("yaw rate r [rad/s]", color="C3")
    a2.tick_params(axis="y", labelcolor="C3")
    align_zeros(a, a2)
    a.axhline(0.0, color="0.5", lw=0.8)
    a.legend(lb + lr, [ln.get_label() for ln in lb + lr], loc="best")
    a.set_title("(a) kinematic variables (both zeros on the grey line)", loc="left")
    b.plot(t, result.Fy[:, 0] / 1e3, color="C0", lw=1.6, label="front axle F$_{y1}$")
    b.plot(t, result.Fy[:, 1] / 1e3, color="C1", lw=1.6, label="rear axle F$_{y2}$")
    b.set_ylabel("axle force [kN]")
    b.legend(loc="best")
    b.set_title("(b) axle forces", loc="left")
    c.plot(t, np.degrees(result.U[:, 0]), color="C0", lw=1.6, label="front δ$_1$")
    c.plot(t, np.degrees(result.U[:, 1]), color="C1", lw=1.6, ls="--", label="rear δ$_2$")
    c.set_ylabel("steering angle [deg]")
    c.legend(loc="best")
    c.set_title("(c) steering inputs", loc="left")
    n = np.asarray(result.norm, dtype=float)
    ok = np.isfinite(n) & (n > 0)
    if np.any(ok):
        d.semilogy(t[ok], n[ok], color="k", lw=1.6, label="‖(X − X*, z$_δ$)‖$_𝒳$")
    else:
        d.text(0.5, 0.5, "the norm is zero or not finite throughout", ha="center", va="center", transform=d.transAxes)
    d.set_ylabel("‖(X − X*, z$_δ$)‖$_𝒳$ [-]")
    if np.any(ok):
        log_ticks(d.yaxis)
    d.set_xlabel("time t [s]")
    d.set_title("(d) distance from the equilibrium X*", loc="left")
    head = title or run_heading(result, "singletrack simulation", loop)
    if not result.success:
        fig.suptitle(head, fontsize=10, color="C3")
    else:
        fig.suptitle(head, fontsize=12)
    return place_legends(fig)


def _wrap(text, width):
    import textwrap

    return "\n".join(textwrap.wrap(text, width)[:3])


def plot_bristles(result, axle: int = 0, delta: bool = True):
    """z_δ(ξ, t) (or z) of one axle as a colour map over (t, ξ), with the IC and BC lines."""
    plt = style()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    Zs = result.z_delta if delta else result.z
    data = Zs[:, axle, :].T
    if result.t_z.size >= 2:
        m = ax.pcolormesh(result.t_z, result.xi, data, shading="nearest", cmap="RdBu_r",
                          vmin=-np.max(np.abs(data)), vmax=np.max(np.abs(data)))
        fig.colorbar(m, ax=ax, label=("z$_δ$" if delta else "z") + " [-]")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("contact-patch coordinate ξ [-]")
    ax.set_title(f"{'z_δ = z − ẑ' if delta else 'z'} of the {'front' if axle == 0 else 'rear'} tire")
    return fig


def plot_norm(results, labels=None):
    """‖(X − X*, z_δ)‖_𝒳 against time for one or more results (log scale)."""
    plt = style()
    if not isinstance(results, (list, tuple)):
        results = [results]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for k, r in enumerate(results):
        lab = labels[k] if labels else f"run {k + 1}"
        ok = np.isfinite(r.norm) & (r.norm > 0)
        ax.semilogy(r.t[ok], r.norm[ok], lw=1.6, label=lab)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("‖(X − X*, z$_δ$)‖$_𝒳$")
    ax.legend(loc="best")
    if math.isfinite(ax.get_ylim()[0]):
        ax.set_title("distance from the equilibrium")
    return place_legends(fig)
