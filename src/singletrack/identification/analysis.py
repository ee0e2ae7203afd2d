r"""Identifiability at the optimum: the Fisher information in θ = ln p, its rank and null space.

With the weighted residuals :math:`e(\theta)` (each channel divided by its noise level) and their
Jacobian :math:`J`, the Fisher information is :math:`\mathcal I = J^\top J` and the covariance of
the estimate :math:`\mathcal I^{-1}` (scaled by the residuals' variance). In θ = ln p a column of
J is the change of the outputs per *relative* change of a parameter, so the eigenvectors of
:math:`\mathcal I` read as exponents: a null eigenvector v says that multiplying every p_i by
:math:`s^{v_i}` leaves the outputs unchanged.

Two such directions are exact for this model: r, a_y and β are kinematic outputs, so a common
factor on every force and every inertia, (m, I_z, F_z front, F_z rear), changes none of them;
and a tire's force is proportional to F_z and its bristle dynamics depend on σ0 and μ only
through σ0/μ (``Eq:PDEz``, ``eq:Fi``), so (m, I_z, σ0 front, σ0 rear, μ front, μ rear) is a
second one. Such a direction is reported with its members and exponents, not answered with
arbitrary numbers; a direction that the data determine only weakly shows in the intervals and
the correlations.
"""

from __future__ import annotations

import numpy as np

__all__ = ["RANK_RTOL", "identifiability", "describe_direction"]

#: an eigenvalue of the Fisher information below this fraction of the largest is numerically zero
#: (an exactly unchanged output, up to the finite-difference error of the Jacobian)
RANK_RTOL = 1e-9
#: a member of a direction has an exponent above this fraction of the largest one
MEMBER_RTOL = 0.05


def describe_direction(keys, v, log) -> dict:
    """A null direction as members, exponents and words."""
    v = np.asarray(v, dtype=float)
    big = np.abs(v) >= MEMBER_RTOL * np.max(np.abs(v))
    v = v / v[np.argmax(np.abs(v))]
    members = [k for k, b in zip(keys, big) if b]
    exps = {k: float(round(x, 3)) for k, x, b in zip(keys, v, big) if b}
    scaled = [k for k, b, lg in zip(keys, big, log) if b and lg]
    shifted = [k for k, b, lg in zip(keys, big, log) if b and not lg]
    if len(members) == 1:
        k = members[0]
        return {"parameters": members, "exponents": exps, "combination": f"{k} alone",
                "description": f"{k} changes no fitted channel: these data hold no information on it. Drop it "
                               "from --fit (keep its config value), or add an experiment that excites it."}
    parts = []
    if scaled:
        terms = ", ".join(f"{k} by s^{exps[k]:g}" if exps[k] != 1 else f"{k} by s" for k in scaled)
        parts.append(f"multiplying {terms}")
    if shifted:
        parts.append("shifting " + ", ".join(f"{k} by {exps[k]:g}·c" for k in shifted))
    text = (" and ".join(parts) + " leaves every fitted channel unchanged: the data determine only the "
            f"ratios within ({', '.join(members)}), not their common scale. Fix one of them (drop it from "
            "--fit, keeping its config value) and fit again.")
    if scaled and all(abs(exps[k] - 1.0) < 0.05 for k in scaled):
        combo = "(" + ", ".join(members) + ") scaled together"
    else:
        combo = " · ".join(f"{k}^{exps[k]:g}" for k in members)
    return {"parameters": members, "exponents": exps, "combination": combo, "description": text}


def identifiability(keys, J, log, rank_rtol: float = RANK_RTOL) -> dict:
    """The identifiability report of a weighted Jacobian J (rows: residuals, columns: θ of ``keys``).

    Returns
    -------
    dict
        ``rank``, ``parameters`` (p), ``condition_number`` (of the Fisher information, inf when
        singular), ``eigenvalues`` (ascending), ``identifiable``, ``degenerate`` (a list of
        null directions, `describe_direction`), ``undetermined`` (the keys in any of them),
        ``correlation`` (p × p, NaN in the rows of undetermined keys), ``fisher`` (p × p).
    """
    keys = list(keys)
    J = np.asarray(J, dtype=float)
    F = J.T @ J
    # scale columns before the eigen-decomposition, so that units of the biases do not decide the rank
    d = np.sqrt(np.maximum(np.diag(F), 1e-300))
    Fs = F / np.outer(d, d)
    w, V = np.linalg.eigh(Fs)
    wmax = float(w[-1]) if w.size else 0.0
    null = w <= rank_rtol * wmax
    zero_cols = np.diag(F) <= 1e-300 * max(1.0, float(np.max(np.diag(F))))
    rank = int(np.sum(~null))
    weig = np.linalg.eigvalsh(F)
    cond = float(weig[-1] / weig[0]) if weig[0] > 0 and rank == len(keys) else float("inf")
    degenerate = []
    for j in np.flatnonzero(null):
        v = V[:, j] / d  # back to θ: the direction that changes no output
        degenerate.append(describe_direction(keys, v, log))
    for j in np.flatnonzero(zero_cols):
        if not any(keys[j] in g["parameters"] for g in degenerate):
            degenerate.append({"parameters": [keys[j]], "exponents": {keys[j]: 1.0}, "combination": keys[j],
                               "description": f"{keys[j]} changes no fitted channel: these data hold no "
                                              "information on it. Drop it from --fit (keep its config value)."})
    undetermined = sorted({k for g in degenerate for k in g["parameters"]}, key=keys.index)
    corr = np.full((len(keys), len(keys)), np.nan)
    ok = np.array([k not in undetermined for k in keys])
    if ok.any():
        C = np.linalg.inv(F[np.ix_(ok, ok)])
        s = np.sqrt(np.diag(C))
        corr[np.ix_(ok, ok)] = C / np.outer(s, s)
    return {"parameters": len(keys), "rank": rank, "condition_number": cond, "eigenvalues": weig.tolist(),
            "identifiable": not degenerate, "degenerate": degenerate, "undetermined": undetermined,
            "correlation": corr, "fisher": F, "keys": keys}
