r"""The reproduction report: what the paper prints, what we compute, and why they differ.

:mod:`singletrack.reproduce.stages` computes; this module holds the wording. Each ``*_rows``
function turns a stage's cached data into report rows (quantity, paper value, ours, unit,
explanation), each ``*_notes`` function into paragraphs of the report's "Discrepancies
explained" section, and :func:`write_report` writes ``report.md`` and ``report.html``.

The paper's values (:data:`PAPER_VALUES`) appear only in the report's "paper" column and in
the diagnostics that measure how far a printed value is from ours; nothing is tuned to them.
The same explanations, written for readers of the documentation, are in
``docs/discrepancies.md``.
"""

from __future__ import annotations

import html
import math

import numpy as np

from ..version import __version__

__all__ = ["PAPER_VALUES", "row", "format_eigenvalues", "force_rows", "numbers_rows", "numbers_notes",
           "spectra_rows", "simulation_rows", "simulation_notes", "chart_rows", "SIGMA1_NOTE", "write_report",
           "regional_rows", "regional_notes"]

#: What the paper prints (section ``sect:numerical``), used only for the comparison column.
PAPER_VALUES = {
    "tau_z_50": 0.002,
    "tau_X0_50": 2.76,
    "ratio_50": 7.24e-4,
    "F11": 2.038,
    "F12": -0.458,
    "ratio_closed_50": 0.02,
    "ratio_1": 9.2,
    "ratio_closed_1": 0.5,
    "max_delta1_deg": 4.0,
}

#: The σ̄1 factor of Parametrization 1, which no number of the paper depends on.
SIGMA1_NOTE = (
    "The σ̄1 factor",
    "The force `eq:Fi` damps with σ̄1 times the total derivative dz/dt, and the PDE makes dz/dt = "
    "(1/τ_z)[Σ(α) z + h₂(α)]. The paper's Parametrization 1 (`eq:MatricesOOO`) writes K₂ = F_z σ̄1 p and "
    "the σ̄1 part of h₁ without this 1/τ_z, so its damping term has the unit N·s instead of N. We implement "
    "the physical force with the total derivative, and build the general form with the factor restored. "
    "The paper's simulations use σ1 = 0, so none of the numbers above depend on it.",
)


def row(quantity, paper_value, ours, unit, explanation, fmt="{:.4g}") -> dict:
    """One report row; the relative difference is computed where both values are numbers."""
    if paper_value is None or ours is None or not isinstance(paper_value, (int, float)) \
            or not isinstance(ours, (int, float)) or not math.isfinite(ours):
        rel = None
    else:
        rel = (ours - paper_value) / abs(paper_value) if paper_value != 0 else None
    return {"quantity": quantity, "paper": paper_value, "ours": ours, "unit": unit, "rel_diff": rel,
            "explanation": explanation, "fmt": fmt}


def format_eigenvalues(ev) -> str:
    """Eigenvalues (complex, or ``[re, im]`` pairs) rightmost first, a conjugate pair once as ``a ± bi``."""
    vals = [complex(*e) if isinstance(e, (list, tuple)) else complex(e) for e in ev]
    vals = sorted(vals, key=lambda z: (-z.real, -z.imag))
    out = []
    for v in vals:
        if v.imag < 0 and any(abs(w - v.conjugate()) < 1e-9 * (1 + abs(v)) for w in vals):
            continue  # shown with its conjugate
        out.append(f"{v.real:.4g}" + (f" ± {abs(v.imag):.4g}i" if v.imag else ""))
    return ", ".join(out)


# ------------------------------------------------------------------------------------------
# rows and notes per stage
# ------------------------------------------------------------------------------------------


def force_rows(d: dict) -> list[dict]:
    """Rows of the tire-curve stage (``figure:typicalForce``)."""
    return [
        row("C̃₁(0), uniform", None, d["uniform"]["C0"][0], "N/rad", "= F_z1 σ0_1 L_1 exactly (uniform pressure)",
            "{:.6g}"),
        row("C̃₂(0), uniform", None, d["uniform"]["C0"][1], "N/rad", "= F_z2 σ0_2 L_2 exactly", "{:.6g}"),
        row("C̃₁(0), exponential λ = 3", None, d["exponential"]["C0"][0], "N/rad",
            "front-loaded pressure shortens the lever ∫p ξ: lower stiffness", "{:.6g}"),
    ]


def numbers_rows(d: dict) -> list[dict]:
    """Rows of the time-scale and gain stage (``eq:tau_xOpen``, ``Fnum``)."""
    a, b, P = d["50"], d["1"], PAPER_VALUES
    g98 = d["g98"]
    return [
        row("τ_z at 50 m/s", P["tau_z_50"], a["tau_z"], "s", "L̄/v_x with L̄ = (L₁ + L₂)/2 = 0.1 m: agrees"),
        row("τ_X(0) at 50 m/s", P["tau_X0_50"], a["tau_X"], "s",
            f"the exact C̃(0) = F_zσ0L gives the reduced eigenvalues {format_eigenvalues(a['eig'])}. "
            f"Cause not identified: the printed value needs C̃ × {d['scale_for_tauX_50']:.3f} (a higher "
            f"stiffness), the 1 m/s ratio below needs C̃ × {d['scale_for_ratio_1']:.3f} (a lower one), so no "
            f"single stiffness explains both; the unrounded loads m g l/(2(l₁ + l₂)) with g = 9.8 give "
            f"{g98['tau_X']:.3f} s"),
        row("τ_z/τ_X(0) at 50 m/s", P["ratio_50"], a["ratio"], "-", "follows τ_X(0)"),
        row("F₁₁ for poles −10, −15", P["F11"], a["F"][0][0], "rad/rad",
            "pole placement on the exact (Ã₁, G̃₁) with the table's loads; the loads m g l/(2(l₁ + l₂)) with g = 9.8, "
            f"before rounding to the table, give F₁₁ = {g98['F'][0]:.4f}, F₁₂ = {g98['F'][1]:.4f}, the printed gain "
            "to its digits",
            "{:.4f}"),
        row("F₁₂ for poles −10, −15", P["F12"], a["F"][0][1], "rad s/rad", "same cause as F₁₁", "{:.4f}"),
        row("τ_z/τ_X* closed loop at 50 m/s", P["ratio_closed_50"], a["ratio_closed"], "-",
            "τ_X* = 1/10 s by construction: agrees"),
        row("τ_z/τ_X(0) at 1 m/s", P["ratio_1"], b["ratio"], "-",
            f"reduced eigenvalues {format_eigenvalues(b['eig'])}; the printed value needs C̃ × "
            f"{d['scale_for_ratio_1']:.3f}, a ≈ {100 * (1 - d['scale_for_ratio_1']):.0f} % lower stiffness, "
            "which would lengthen τ_X at 50 m/s instead of shortening it (see τ_X(0))"),
        row("τ_z/τ_X* closed loop at 1 m/s (poles −5, −7.5)", P["ratio_closed_1"], b["ratio_closed"], "-",
            "τ_X* = 1/5 s by construction: agrees"),
        row("critical speed", None, a["vcr"], "m/s", "oversteer vehicle: det Ã₁ = 0 (reduced model)"),
        row("understeer index C̃₁l₁/(C̃₂l₂)", None, a["ui"], "-", "> 1: oversteer, as the paper says"),
    ]


def numbers_notes(d: dict) -> list[tuple[str, str]]:
    """Paragraphs on τ_X(0) and on the gain F(0), with the live diagnostics."""
    a, b, P, g98 = d["50"], d["1"], PAPER_VALUES, d["g98"]
    s50, s1 = d["scale_for_tauX_50"], d["scale_for_ratio_1"]
    tau = (
        "The open-loop time scale τ_X(0)",
        f"With the exact cornering stiffnesses C̃_i(0) = F_zi σ0_i L_i = ({a['C'][0]:.6g}, {a['C'][1]:.6g}) N/rad, "
        f"the reduced matrix Ã₁ has the eigenvalues {format_eigenvalues(a['eig'])} 1/s at 50 m/s, so "
        f"τ_X(0) = {a['tau_X']:.3g} s against the printed {P['tau_X0_50']:g} s; at 1 m/s the eigenvalues are "
        f"{format_eigenvalues(b['eig'])} 1/s and τ_z/τ_X(0) = {b['ratio']:.3g} against ≈ {P['ratio_1']:g}. "
        "We have not identified the cause. Scaling both stiffnesses by one factor, the printed τ_X(0) needs "
        f"{s50:.3f} (≈ {100 * abs(s50 - 1):.0f} % higher), the printed 1 m/s ratio needs {s1:.3f} "
        f"(≈ {100 * abs(1 - s1):.0f} % lower), and a lower stiffness lengthens τ_X at 50 m/s: no single "
        "stiffness explains both numbers. The unrounded loads m g l/(2(l₁ + l₂)) with g = 9.8, which explain the "
        "printed gain, give "
        f"τ_X(0) = {g98['tau_X']:.3g} s: closer, but not the printed value.",
    )
    gain = (
        "The gain F(0)",
        f"Pole placement at −10, −15 on the exact (Ã₁, G̃₁) gives F₁ = [{a['F'][0][0]:.4f}, {a['F'][0][1]:.4f}] "
        f"against the printed [{P['F11']:g}, {P['F12']:g}]. With the loads computed from the geometry, "
        "F_z1 = m g l₂/(2(l₁ + l₂)), F_z2 = m g l₁/(2(l₁ + l₂)), g = 9.8 m/s² "
        f"(= {g98['Fz'][0]:.1f} N, {g98['Fz'][1]:.1f} N, which round to the table's values), the same placement "
        f"gives [{g98['F'][0]:.4f}, {g98['F'][1]:.4f}]: the printed gain is consistent with these unrounded "
        "loads. We keep the table's loads; the simulations use the printed gain.",
    )
    return [tau, gain]


def spectra_rows(d: dict) -> list[dict]:
    """Rows of the spectrum stage: full versus reduced spectra and the delay margin."""
    c = d["cases"]
    dm = d["delay_margin"]

    def ev(key, k=0):
        e = c[key]["eigenvalues"][k]
        return complex(e[0], e[1])

    def pair(z, digits):
        return f"{z.real:.{digits}g}" + (f" ± {abs(z.imag):.6g}i" if z.imag else "")

    return [
        row("full spectrum, 50 m/s open loop: rightmost", None, f"{ev('50_open', 0).real:.10g}", "1/s",
            f"real; reduced model: {format_eigenvalues(c['50_open']['reduced_eigenvalues'])}; the tire modes lie "
            "far to the left"),
        row("full spectrum, 50 m/s open loop: second", None, f"{ev('50_open', 1).real:.10g}", "1/s",
            "real, next to the reduced −4.4075"),
        row("full spectrum, 1 m/s open loop: rightmost", None,
            f"{ev('1_open').real:.10g} ± {abs(ev('1_open').imag):.10g}i", "1/s",
            "a complex tire mode; the reduced model predicts "
            f"{format_eigenvalues(c['1_open']['reduced_eigenvalues'])}"),
        row("full spectrum, 50 m/s closed loop (paper gain, no delay)", None, pair(ev("50_closed"), 8), "1/s",
            f"reduced closed loop: {format_eigenvalues(c['50_closed']['reduced_eigenvalues'])}"),
        row("full spectrum, 50 m/s closed loop, 0.02 s delay", None, pair(ev("50_closed_delay"), 8), "1/s",
            f"verdict {c['50_closed_delay']['verdict']}; the delay is a Chebyshev delay line, polished on the "
            "exact characteristic function"),
        row("delay margin of the paper's gain at 50 m/s", None, dm["delay_margin"], "s",
            f"root crossing at ω = {dm['crossing_frequency']:.5g} rad/s; checked by collocation just below and "
            f"above: {dm['verified']}", "{:.6g}"),
        row("full spectrum, 1 m/s closed loop (poles −5, −7.5)", None,
            format_eigenvalues(c["1_closed"]["eigenvalues"][:4]), "1/s",
            f"the reduced poles {format_eigenvalues(c['1_closed']['reduced_eigenvalues'])} do not predict these: "
            "no time-scale separation at 1 m/s (paper, figure:vx5)"),
    ]


def _speed(v: float | None) -> str:
    return f"{v:.3g} m/s" if v is not None and math.isfinite(v) else "unknown"


def simulation_rows(d: dict, gain, X0, delay: float, critical_speed: float | None = None) -> list[dict]:
    """Rows of the simulation stage: the steering peak, the open-loop divergence, the norms."""
    op, cl = d["open"], d["closed"]
    peak0 = float(np.degrees(abs(np.asarray(gain)[0] @ np.asarray(X0))))
    return [
        row("max |δ₁| in closed loop at 50 m/s", PAPER_VALUES["max_delta1_deg"], cl["max_abs_delta1_deg"], "deg",
            f"the paper says < 4°; F(0)·X₀ alone is {peak0:.1f}° when the {delay:g} s delay ends, and the state "
            "has hardly moved by then", "{:.2f}"),
        row("open loop at 50 m/s", "unstable", f"β({op['t'][-1]:.3g} s) = {op['X'][-1][0]:.3f} rad, growing", "",
            f"diverges, though the zero equilibrium is linearly stable (critical speed {_speed(critical_speed)}): "
            "the rear tire saturates at this initial condition"),
        row("closed loop at 50 m/s: norm at t_end", None, cl["norm"][-1], "-",
            f"‖(X − X*, z_δ)‖ from {cl['norm'][0]:.3g} at t = 0", "{:.3g}"),
        row("v_x = 1 m/s: norm at t_end, open / closed", None,
            f"{d['vx1_open']['norm'][-1]:.3g} / {d['vx1_closed']['norm'][-1]:.3g}", "-",
            "both decay; the closed loop (reduced poles −5, −7.5) is governed by the full spectrum (stage spectra)"),
    ]


def simulation_notes(d: dict, gain, X0, delay: float, critical_speed: float | None = None) -> list[tuple[str, str]]:
    """Paragraphs on the steering peak and on the open-loop divergence."""
    op, cl = d["open"], d["closed"]
    F1 = np.asarray(gain)[0]
    peak0 = float(np.degrees(abs(F1 @ np.asarray(X0))))
    vcr = _speed(critical_speed)
    alpha0 = op["alpha"][0]
    peak = (
        "The steering peak",
        f"In closed loop at 50 m/s with the printed gain and a {delay:g} s input delay, max |δ₁| = "
        f"{cl['max_abs_delta1_deg']:.2f}°, while the paper says it stays below {PAPER_VALUES['max_delta1_deg']:g}°. "
        f"The peak follows from the gain and the initial condition alone: when the delay ends, δ₁ ≈ F₁·X₀ = "
        f"{F1[0]:g}·{X0[0]:g} + ({F1[1]:g})·({X0[1]:g}) = {np.radians(peak0):.3f} rad = {peak0:.1f}°, and the "
        "state has hardly moved in that time. A peak below 4° is not what these equations give for this gain "
        "and initial condition.",
    )
    diverge = (
        "The open loop at 50 m/s",
        f"The open loop diverges (β = {op['X'][-1][0]:.3f} rad at t = {op['t'][-1]:.3g} s), as in the paper, but "
        f"not because the zero equilibrium is unstable: the reduced linearization at 0 is Hurwitz and the "
        f"vehicle, an oversteer one, reaches its critical speed only at {vcr}. The divergence is nonlinear. At "
        f"X₀ the slip angles are α = ({alpha0[0]:.3f}, {alpha0[1]:.3f}) rad, where the rear force curve has bent "
        "further below its tangent than the front one: the rear tire saturates, the effective understeer index "
        "grows, and the vehicle spins. The saturating tires also create two saddle equilibria besides zero, and "
        "X₀ lies outside the basin of attraction of the zero equilibrium. Every scheme agrees: this is physics, "
        "not a numerical failure.",
    )
    return [peak, diverge]


def chart_rows(label: str, missed: int, false_alarm: int, unresolved: int, vmax: float) -> list[dict]:
    """Rows of one stability chart: where the reduced and the full model disagree."""
    island = (f"micro-shimmy islands of understeer vehicles up to v_x ≈ {vmax:.3g} m/s, missed by the reduced model"
              if math.isfinite(vmax) else
              "no unstable island of an understeer vehicle at this grid resolution (the islands lie below ~1.3 m/s)")
    return [
        row(f"chart ({label}): full unstable, reduced stable", None, missed, "cells", island, "{:d}"),
        row(f"chart ({label}): reduced unstable, full stable", None, false_alarm, "cells",
            "the oversteer divergence boundary is the reduced critical speed: a real root crosses at s = 0, "
            "which only C̃(0) sees", "{:d}"),
        row(f"chart ({label}): unresolved cells", None, unresolved, "cells",
            "cells whose rightmost eigenvalue is not certified (never a silent NaN)", "{:d}"),
    ]


def _verdict(code: int) -> str:
    return {-1: "diverges", -2: "undecided", -3: "failed", -4: "not run"}.get(int(code), "converges")


def regional_rows(d: dict) -> list[dict]:
    """Rows of the regional stage: equilibria at δ = 0, basin areas, area ratio, k*, where X₀ lies."""
    eqs = d["equilibria"]["equilibria"]
    saddles = [e for e in eqs if e["type"] == "saddle"]
    zero = [e for e in eqs if abs(e["beta"]) < 1e-12]
    rows = [row("equilibria at δ = 0, 50 m/s", None, ", ".join(e["type"] for e in eqs), "",
                "every root of the 1-D equilibrium equation in α₂ on |α₂| ≤ π/2 (tire saturation creates the "
                "saddles)", "{}")]
    if zero and zero[0].get("full"):
        rows.append(row("zero equilibrium: rightmost full-model root", None, zero[0]["full"]["eigenvalues"][0][0],
                        "1/s", "stable: the paper's local result", "{:.8g}"))
    if saddles and saddles[-1].get("full"):
        s = saddles[-1]
        red = max(ev[0] for ev in s["reduced_eigenvalues"])
        rows.append(row("saddle (β*, r*)", None, f"(±{abs(s['beta']):.5g} rad, ∓{abs(s['r']):.5g} rad/s)", "",
                        "symmetric pair", "{}"))
        rows.append(row("saddle: unstable root full / reduced", None,
                        f"{s['full']['eigenvalues'][0][0]:.6g} / {red:.6g}", "1/s",
                        "agree to O(τ_z) (τ_z = 2 ms)", "{}"))
    for m in ("full", "reduced"):
        k = d["k_star"][m]["k_star"]
        lo, hi = d["k_star"][m]["bracket"]
        rows.append(row(f"k* on the ray X₀ = k(0.03, −0.25), open loop ({m})", None, f"{k:.4f} ∈ [{lo:.4f}, {hi:.4f}]",
                        "-",
                        "trajectories converge for k < k*; the paper's X₀ is k = 1: it lies outside the basin, "
                        "which is why its open-loop simulation diverges", "{}"))
    for key, lab in (("basin_open", "open loop"), ("basin_closed", "closed loop (F(0), 0.02 s, |δ₁| ≤ 10°)")):
        b = d[key]
        for m in ("full", "reduced"):
            if m in b["areas"] and b["areas"][m]:
                rows.append(row(f"basin area, {lab}, {m} model", None, b["areas"][m][0], "rad²/s",
                                f"the trapezoid rule over the converged cells of the {b['x']} × {b['y']} grid "
                                "(a lower bound where the basin leaves the grid)", "{:.4g}"))
        if "area_ratio_full_to_reduced" in b:
            rows.append(row(f"basin area ratio full / reduced, {lab}", None, b["area_ratio_full_to_reduced"], "-",
                            f"{b['disagreement_cells']} of {b['cells']} cells disagree", "{:.4g}"))
        c = b["x0_cell"]
        rows.append(row(f"paper's X₀ = (0.03, −0.25), {lab}", None,
                        f"full {_verdict(c['full'])}, reduced {_verdict(c['reduced'])}", "",
                        "verdict of the basin cell nearest to X₀ (z₀ steady)", "{}"))
    return rows


def regional_notes(d: dict) -> list[tuple[str, str]]:
    """Why the paper's open-loop run diverges although the zero equilibrium is stable."""
    ks = d["k_star"]
    return [("Local stability and the basin of attraction", (
        "At 50 m/s the zero equilibrium is linearly stable, but tire saturation creates two saddles close to it; "
        "their stable manifolds bound its basin of attraction. Along the paper's ray X₀ = k(0.03, −0.25) with "
        f"z₀ = k(0.027, 0.033), open-loop trajectories converge only for k < k* = {ks['full']['k_star']:.4f} "
        f"(full ODE-PDE; reduced model {ks['reduced']['k_star']:.4f}). The paper's initial state (k = 1) is "
        "outside the basin, so its open-loop run diverges, as the paper's figure shows, without contradicting the "
        "local result. The paper's controller (with its delay and a 10° saturation) enlarges the basin to the "
        "whole grid or most of it (areas above)."))]


# ------------------------------------------------------------------------------------------
# writing
# ------------------------------------------------------------------------------------------


def _fmt(v, fmt):
    if v is None:
        return "—"
    if isinstance(v, str):
        return v
    try:
        return fmt.format(v)
    except (ValueError, TypeError):
        return str(v)


def _rel(r) -> str:
    return "—" if r["rel_diff"] is None else f"{100 * r['rel_diff']:+.1f} %"


def _notes(rep) -> list[tuple[str, str]]:
    notes = [n for s in rep.stages for n in getattr(s, "notes", [])]
    return notes + [SIGMA1_NOTE]


def write_report(rep, cfg) -> None:
    """Write ``report.md`` and ``report.html`` (figures inline) in ``rep.out``.

    Parameters
    ----------
    rep : singletrack.reproduce.Reproduction
        The stages' outputs: their rows, notes, figures and provenance.
    cfg : singletrack.config.Config
        The resolved base config, printed as the report's provenance.
    """
    rows = [r for s in rep.stages for r in s.rows]
    notes = _notes(rep)
    md = [f"# Reproduction report (singletrack {__version__})", "",
          f"Status: **{rep.message}**.", "",
          "Every number below is computed from the paper's equations with Table `tab:parameters2`; "
          "no parameter is tuned to a printed value. Where ours differ, the last column says why, and the "
          "section *Discrepancies explained* below gives the reasoning.", "",
          "| quantity | paper | ours | unit | rel. diff. | explanation |", "|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['quantity']} | {_fmt(r['paper'], r['fmt'])} | {_fmt(r['ours'], r['fmt'])} | {r['unit']} "
                  f"| {_rel(r)} | {r['explanation']} |")
    md += ["", "## Discrepancies explained", ""]
    for title, text in notes:
        md += [f"### {title}", "", text, ""]
    md += ["## Figures", ""]
    for s in rep.stages:
        for stem, cap in s.figures:
            md += [f"### {stem}", "", f"![{stem}]({stem}.png)", "", cap, ""]
        if s.figures or s.info:
            info = ", ".join(f"{k} = {_fmt(v, '{:.3g}')}" for k, v in s.info.items())
            md += [f"*{s.name}*: {info}. Status: {s.message}.", ""]
    md += ["## Provenance", "", f"singletrack {__version__}. Resolved base config:", "", "```toml",
           cfg.to_toml().strip(), "```", ""]
    (rep.out / "report.md").write_text("\n".join(md))

    e = html.escape
    h = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>singletrack reproduction</title>",
         "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse}"
         "td,th{border:1px solid #999;padding:4px 8px}img{max-width:100%}</style></head><body>",
         f"<h1>Reproduction report (singletrack {e(__version__)})</h1>",
         f"<p>Status: <b>{e(rep.message)}</b></p>",
         "<table><tr><th>quantity</th><th>paper</th><th>ours</th><th>unit</th><th>rel. diff.</th>"
         "<th>explanation</th></tr>"]
    for r in rows:
        h.append("<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in (
            r["quantity"], _fmt(r["paper"], r["fmt"]), _fmt(r["ours"], r["fmt"]), r["unit"], _rel(r),
            r["explanation"])) + "</tr>")
    h.append("</table><h2>Discrepancies explained</h2>")
    for title, text in notes:
        h.append(f"<h3>{e(title)}</h3><p>{e(text)}</p>")
    h.append("<h2>Figures</h2>")
    for s in rep.stages:
        for stem, cap in s.figures:
            h.append(f"<h3>{e(stem)}</h3><img src='{e(stem)}.png'><p>{e(cap)}</p>")
        if s.info:
            info = ", ".join(f"{k} = {_fmt(v, '{:.3g}')}" for k, v in s.info.items())
            h.append(f"<p><i>{e(s.name)}</i>: {e(info)}. Status: {e(s.message)}.</p>")
    h.append(f"<h2>Provenance</h2><pre>{e(cfg.to_toml())}</pre></body></html>")
    (rep.out / "report.html").write_text("\n".join(h))


# ------------------------------------------------------------------------------------------
# output feedback (observers on the reduced model, checked on the full model)
# ------------------------------------------------------------------------------------------


def output_feedback_rows(d: dict) -> list[dict]:
    """Rows of the output-feedback stage: full spectrum, separation prediction, margin, estimation error."""
    rows = []
    for key, c in d["cases"].items():
        tag, name = key.split("|")
        sp = c["spectrum"]
        where = f"{tag} m/s, {name}"
        rows.append(row(f"{where}: full spectrum (rightmost)", None, format_eigenvalues(sp["eigenvalues"][:4]),
                        "1/s", f"verdict {sp['verdict']} (certified {sp['certified']}); separation prediction "
                        f"{format_eigenvalues(sp['separation_prediction'])}; state feedback on the full model: "
                        f"max Re λ = {c['sf_spectrum_max_real']:.5g}"))
        dm = c["delay_margin"]
        if dm is not None:
            rows.append(row(f"{where}: delay margin", None, dm["delay_margin"], "s",
                            f"verified by the spectrum at ±0.1 %: {dm['verified']}; the reduced model's margin "
                            f"{dm['reduced_delay_margin']:.4g} s is that of the state feedback (separation)",
                            "{:.5g}"))
        s = c["sim"]
        rows.append(row(f"{where}: estimation error in closed loop", None,
                        f"max |β̂ − β| = {s['max_abs_error'][0]:.3g} rad, max |r̂ − r| = {s['max_abs_error'][1]:.3g} "
                        f"rad/s; rms over the second half {s['rms_error_late'][0]:.2g} rad, "
                        f"{s['rms_error_late'][1]:.2g} rad/s", "",
                        f"observer started at X* = 0 (X₀ unknown), sensor noise at 1 kHz; run: {s['message']}"))
    return rows


def output_feedback_notes(d: dict) -> list[tuple[str, str]]:
    """Where the reduced prediction (separation principle) fails."""
    c = d["cases"]

    def said(key: str) -> str:  # the case key "50|yaw-rate observer" in words
        speed, _, name = key.partition("|")
        return f"the {name} at {speed} m/s" if name else key

    bad = [said(k) for k, v in c.items() if v["spectrum"]["verdict"] != "stable"]
    ch = d["chart"]
    mr = np.asarray(ch["max_real"], dtype=float)
    unstable = int(np.sum(mr > 0))
    missed = int(np.sum((mr > 0) & (np.asarray(ch["separation_max_real"], dtype=float) < 0)))
    text = (
        "On the reduced model the separation principle holds exactly: the observer-based loop has the "
        "controller's poles and the observer's. On the full ODE-PDE the tire lag couples them. At 50 m/s the "
        "full spectrum stays close to the prediction for the (r, a_y) Kalman observer, and the yaw-rate observer "
        "moves the poles much further (its gain on β̂ is large, and the tire lag enters it directly). "
        + (f"The prediction fails outright for {' and '.join(bad)}: the full loop is unstable while the reduced "
           "model says stable. " if bad else "")
        + "At 1 m/s the tire is slower than both the controller and the observer: the observer's steady-tire model "
        "is wrong in the band it acts in, and the compensator A + BF − LC is unstable on its own ("
        + "; ".join(f"{said(k)}: max Re = {_max_real(v['compensator_eigenvalues']):.4g} 1/s" for k, v in c.items())
        + "), so where the lagging tire stops feeding it back, the loop runs away. Local stability is not the "
        "whole story either: "
        + "; ".join(f"{said(k)}, the simulation from the paper's initial condition {v['sim']['message'].split(':')[0]}"
                    for k, v in c.items() if v["spectrum"]["verdict"] == "stable" and v["sim"]["status"] < 0)
        + " (a linearly stable loop whose non-normal transient drives the tires into saturation, where the unstable "
        "compensator is no longer held by the plant). "
        f"In the chart over the observer pole scale and v_x, {unstable} of {mr.size} cells are unstable on the full "
        f"model; the separation prediction calls {missed} of them stable."
    )
    notes = [("Where the separation principle fails", text)]
    if "distributed" in d:
        dd = d["distributed"]
        t = np.asarray(dd["t_z"], dtype=float)
        tr = (t >= 0.05) & (t <= 0.5)
        eo = np.asarray(dd["error_observer"], dtype=float)[tr].max(axis=0)
        eq = np.asarray(dd["error_quasi_static"], dtype=float)[tr].max(axis=0)
        late = np.median(np.asarray(dd["error_observer"], dtype=float)[t > 0.5], axis=0).round(3).tolist()
        notes.append(("The distributed estimate", (
            "Rebuilding the bristle field from the estimate as the steady profile ẑ(ξ, α(X̂, U)) ((r, a_y) Kalman at "
            f"50 m/s) is off by up to {eo[0]:.1%} (front) and {eo[1]:.1%} (rear) of max ‖z‖ between 0.05 and 0.5 s, "
            f"while the steady profile at the true slip (the tire lag alone) is off by {eq[0]:.1%} and {eq[1]:.1%}. "
            + " ".join(f"On the {ax} axle the " + ("estimation error of X dominates." if o > 2 * q else
                                                 "tire lag and the estimation error are of the same size.")
                       for ax, o, q in (("front", eo[0], eq[0]), ("rear", eo[1], eq[1])))
            + " After 0.5 s the sensor noise keeps steering the front wheels, so the field never settles: the "
            f"errors stay near {late} "
            "(median, front and rear).")))
    return notes


def _max_real(ev) -> float:
    """Largest real part of eigenvalues stored as [re, im] pairs or complex numbers."""
    return max(complex(*e).real if isinstance(e, (list, tuple)) else complex(e).real for e in ev)
