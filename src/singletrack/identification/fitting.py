r"""Weighted least squares on the full ODE-PDE model: `identify`.

**The problem.** For the fitted parameters θ (θ = ln p for a physical key, p for a sensor
offset) the residual of channel c of experiment e at sample k is

.. math::

    e_{eck}(\theta) = \bigl(y^{\rm model}_{ec}(t_k; \theta) + b_c - y^{\rm meas}_{eck}\bigr) / \sigma_{ec},

with the model's channel from the simulator (`evaluation`), the offset b_c of a fitted
``bias.c`` and the noise level σ_ec of that channel in that experiment. A frequency response
contributes the real and imaginary parts of :math:`(H^{\rm model} - H^{\rm meas})/|H^{\rm meas}|`.
The noise levels are not known beforehand: they are estimated from the residuals,
:math:`\sigma_{ec}^2 = \sum_k r_{eck}^2 / (n_{ec} - p\, n_{ec}/N)`, and the fit is repeated with
them until they change by less than 5 % (iteratively reweighted least squares; every pass starts
from the last optimum, so the later ones take a few iterations).

**The optimizer.** `least_squares` (trust-region reflective) within the
keys' ranges. The Jacobian is computed here by forward differences in θ (relative steps of
`FD_STEP` for physical keys), all candidates of one Jacobian as one batch of simulations on
the batch engine; a bias's column is exact (−1/σ on its channel's rows).

**Intervals.** At the optimum the Jacobian is taken again by central differences and the
covariance of θ is :math:`s^2 (J^\top J)^{-1}`, :math:`s^2 = \chi^2/(N - p)`. A 95 % interval is
:math:`\hat\theta \pm 1.96\,\sigma_\theta`, i.e. :math:`[\hat p e^{-1.96\sigma}, \hat p e^{1.96\sigma}]`
for a positive parameter: not symmetric about p̂. Where the asymmetry exceeds
`PROFILE_ASYMMETRY`, the interval is checked by the profile likelihood: the other
parameters are refitted with that one held at trial values, and the interval's ends are where
the weighted χ² has risen by 3.84 (χ²₁ at 95 %); the profile interval is reported then.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..batch import Engine, ExecutionOptions
from ..errors import ConfigError
from ..model import SingleTrack
from .analysis import identifiability
from .data import FrequencyData, Log, read_data
from .evaluation import EvalSpec, evaluate_cells, log_grid, slowest_time
from .parameters import Base, FitParameter, fit_parameters
from .result import IdentificationResult

__all__ = ["identify", "FD_STEP", "PROFILE_ASYMMETRY", "Z95", "CHI2_95", "fit_quality"]

#: relative step of the finite differences in θ = ln p
FD_STEP = 1e-3
#: a positive parameter's interval [p e^{-zσ}, p e^{zσ}] whose upper half exceeds the lower by more
#: than this fraction is checked by the profile likelihood
PROFILE_ASYMMETRY = 0.1
#: the 97.5 % quantile of the normal distribution, and the 95 % quantile of χ² with one degree of freedom
Z95 = 1.959963984540054
CHI2_95 = 3.841458820694124
#: most refits per end of a profile interval, and the accepted relative miss of the χ² rise 3.84 there
PROFILE_STEPS = 5
PROFILE_RTOL = 0.1
_BAD = 1e3  # weighted residual of a sample the model could not compute (a failed run)


def fit_quality(measured, model) -> dict:
    """Fit quality of one channel: ``rmse``, ``nrmse`` (rmse / rms of the measured signal about its
    mean) and ``fit_percent`` = 100 (1 − nrmse) (MATLAB ``compare``'s NRMSE fit)."""
    y = np.asarray(measured)
    yh = np.asarray(model)
    res = y - yh
    rmse = float(np.sqrt(np.mean(np.abs(res) ** 2)))
    spread = float(np.sqrt(np.mean(np.abs(y - np.mean(y)) ** 2)))
    nrmse = rmse / spread if spread > 0 else math.inf
    return {"rmse": rmse, "nrmse": nrmse, "fit_percent": 100.0 * (1.0 - nrmse)}


class _Problem:
    """The residuals of one identification, with a cache of the last evaluations."""

    def __init__(self, base: Base, params, data, grids, engine):
        self.base, self.params, self.data, self.grids, self.engine = base, params, tuple(data), tuple(grids), engine
        self.sim = [i for i, p in enumerate(params) if not p.is_bias]
        self.bias = [i for i, p in enumerate(params) if p.is_bias]
        self.sim_keys = tuple(params[i].key for i in self.sim)
        self.sigma = [self._initial_sigma(d) for d in self.data]
        self.n_eval = 0
        self.failures: list[str] = []

    # -- noise levels ---------------------------------------------------------------------

    @staticmethod
    def _initial_sigma(d) -> dict:
        if isinstance(d, FrequencyData):
            return {c: 0.01 for c in d.channels}
        return {c: max(float(np.sqrt(np.mean(y ** 2))) * 0.01, 1e-12) for c, y in d.channels.items()}

    def update_sigma(self, outs, theta) -> float:
        """Noise levels from the residuals at θ; returns the largest relative change."""
        raw = self.raw_residuals(outs, theta)
        N = sum(r.size for per in raw for r in per.values())
        p = len(self.params)
        change = 0.0
        for e, per in enumerate(raw):
            for c, r in per.items():
                n = r.size
                dof = max(n - p * n / N, 1.0)
                s = float(np.sqrt(np.sum(r ** 2) / dof))
                s = max(s, 1e-12 * max(1e-300, float(np.sqrt(np.mean(self._measured(e, c) ** 2)))))
                change = max(change, abs(s / self.sigma[e][c] - 1.0))
                self.sigma[e][c] = s
        return change

    def _measured(self, e, c):
        d = self.data[e]
        return np.abs(d.channels[c]) if isinstance(d, FrequencyData) else d.channels[c]

    # -- evaluations ----------------------------------------------------------------------

    def values(self, theta) -> dict:
        return {p.key: float(p.from_theta(t)) for p, t in zip(self.params, theta)}

    def outputs(self, thetas) -> list:
        """The model's channels for each θ in ``thetas`` (a list per θ, one entry per experiment)."""
        thetas = np.atleast_2d(thetas)
        cands = np.array([[self.params[i].from_theta(th[i]) for i in self.sim] for th in thetas])
        if not self.sim:
            cands = np.zeros((thetas.shape[0], 0))
        spec = EvalSpec(self.base, self.sim_keys, cands, self.data, self.grids)
        cells = evaluate_cells(self.engine, spec)
        self.n_eval += len(cells)
        E = len(self.data)
        out = []
        for i in range(thetas.shape[0]):
            row = cells[i * E:(i + 1) * E]
            for c in row:
                if isinstance(c, str) and c not in self.failures:
                    self.failures.append(c)
            out.append(row)
        return out

    def raw_residuals(self, outs, theta) -> list:
        """Unweighted residuals per experiment and channel (model + bias − measured)."""
        b = {self.params[i].key.split(".")[1]: float(theta[i]) for i in self.bias}
        res = []
        for d, o in zip(self.data, outs):
            per = {}
            for c, y in d.channels.items():
                if isinstance(o, str):
                    per[c] = np.full(2 * y.size if isinstance(d, FrequencyData) else y.size, np.nan)
                elif isinstance(d, FrequencyData):
                    z = (o[c] - y) / np.abs(y)
                    per[c] = np.concatenate([z.real, z.imag])
                else:
                    per[c] = o[c] + b.get(c, 0.0) - y
            res.append(per)
        return res

    def weighted(self, outs, theta) -> np.ndarray:
        raw = self.raw_residuals(outs, theta)
        v = np.concatenate([r / self.sigma[e][c] for e, per in enumerate(raw) for c, r in per.items()])
        return np.where(np.isfinite(v), v, _BAD)

    def bias_column(self, i) -> np.ndarray:
        ch = self.params[i].key.split(".")[1]
        cols = []
        for e, d in enumerate(self.data):
            for c, y in d.channels.items():
                n = 2 * y.size if isinstance(d, FrequencyData) else y.size
                on = (c == ch) and not isinstance(d, FrequencyData)
                cols.append(np.full(n, 1.0 / self.sigma[e][c] if on else 0.0))
        return np.concatenate(cols)

    def jacobian(self, theta, f0=None, central: bool = False) -> np.ndarray:
        """Finite differences of the weighted residuals in θ (biases exact), one batch per Jacobian."""
        theta = np.asarray(theta, dtype=float)
        lo, hi = self.bounds()
        steps, cands = [], []
        for i in self.sim:
            h = FD_STEP * (1.0 if self.params[i].log else max(1.0, abs(theta[i])))
            if not central and theta[i] + h > hi[i]:
                h = -h
            steps.append(h)
            up = theta.copy()
            up[i] += h
            cands.append(up)
            if central:
                dn = theta.copy()
                dn[i] -= h
                cands.append(dn)
        J = np.zeros((0, len(self.params)))
        if f0 is None and not central:
            f0 = self.weighted(self.outputs(theta)[0], theta)
        outs = self.outputs(np.array(cands)) if cands else []
        cols = {}
        for k, i in enumerate(self.sim):
            if central:
                fu = self.weighted(outs[2 * k], cands[2 * k])
                fd = self.weighted(outs[2 * k + 1], cands[2 * k + 1])
                cols[i] = (fu - fd) / (2 * steps[k])
            else:
                cols[i] = (self.weighted(outs[k], cands[k]) - f0) / steps[k]
        for i in self.bias:
            cols[i] = self.bias_column(i)
        J = np.stack([cols[i] for i in range(len(self.params))], axis=1)
        return J

    def bounds(self):
        b = [p.theta_bounds for p in self.params]
        return np.array([x[0] for x in b]), np.array([x[1] for x in b])


def _solve(prob: _Problem, theta0, fixed: dict | None = None, max_nfev: int = 60, J0=None):
    """least_squares over the free θ (``fixed``: {index: value} held); ``J0``: the Jacobian at θ0,
    already computed."""
    from scipy.optimize import least_squares

    fixed = fixed or {}
    free = [i for i in range(len(prob.params)) if i not in fixed]
    cache: dict = {}

    def full(x):
        th = np.array(theta0, dtype=float)
        th[free] = x
        for i, v in fixed.items():
            th[i] = v
        return th

    def fun(x):
        key = x.tobytes()
        if key not in cache:
            th = full(x)
            cache.clear()
            cache[key] = prob.weighted(prob.outputs(th)[0], th)
        return cache[key]

    x_first = None

    def jac(x):
        th = full(x)
        if J0 is not None and x_first is not None and np.array_equal(x, x_first):
            return J0[:, free]
        return prob.jacobian(th, fun(x))[:, free]

    lo, hi = prob.bounds()
    x0 = np.clip(np.asarray(theta0, dtype=float)[free], lo[free] + 1e-12, hi[free] - 1e-12)
    x_first = x0.copy()
    if not free:
        return full(x0), fun(x0), None
    sol = least_squares(fun, x0, jac=jac, bounds=(lo[free], hi[free]), method="trf", x_scale="jac",
                        ftol=1e-10, xtol=1e-10, gtol=1e-10, max_nfev=max_nfev)
    return full(sol.x), sol.fun, sol


def _profile_interval(prob: _Problem, theta, chi2_min, i, sd):
    """The 95 % profile-likelihood interval of θ_i: where the refitted χ² rises by 3.84."""
    ends = []
    for sign in (-1.0, 1.0):
        lo, hi = prob.bounds()
        a, fa = 0.0, 0.0  # offsets from θ̂_i and the χ² rise there
        b = Z95 * sd
        th_b = None
        for _ in range(PROFILE_STEPS):
            v = float(np.clip(theta[i] + sign * b, lo[i], hi[i]))
            th_b, f, _ = _solve(prob, theta, fixed={i: v}, max_nfev=20)
            fb = float(f @ f) - chi2_min
            if abs(fb - CHI2_95) < PROFILE_RTOL * CHI2_95 or v in (lo[i], hi[i]):
                break
            # secant on the rise (≈ quadratic in the offset: interpolate its square root)
            ra, rb = math.sqrt(max(fa, 0.0)), math.sqrt(max(fb, 1e-300))
            nb = a + (b - a) * (math.sqrt(CHI2_95) - ra) / (rb - ra) if rb != ra else 2 * b
            a, fa, b = b, fb, float(np.clip(nb, 0.2 * b, 5.0 * b))
        ends.append(theta[i] + sign * b)
    return ends[0], ends[1]


def _as_data(items, steering_ratio, channels):
    out = []
    for it in items:
        if isinstance(it, (Log, FrequencyData)):
            out.append(it)
        elif isinstance(it, (str, Path)):
            out.append(read_data(it, steering_ratio=steering_ratio, channels=channels))
        else:
            raise ConfigError("data", type(it).__name__, "a CSV log, a frequency-response file, a Log or FrequencyData")
    return out


def identify(config, data, fit, *, channels=None, overrides=(), validate=(), execution: ExecutionOptions | None = None,
             profile: bool = True, max_passes: int = 4) -> IdentificationResult:
    """Identify parameters of the config from logs and frequency responses (module docstring).

    Parameters
    ----------
    config : Config, TOML path or dict
        What is known (mass, geometry, loads, carcass) and the first guesses of the fitted keys.
    data : sequence of path, Log or FrequencyData
        The experiments (`singletrack.identification.data`): CSV logs, ``frequency.nc``
        files, CSV frequency responses.
    fit : sequence of str
        The keys to fit (`singletrack.identification.parameters`): e.g. ``vehicle.Iz``,
        ``tire.front.sigma0``, ``tire.rear.mu``, ``tire.front.L``, ``bias.r``.
    channels : sequence of str, optional
        The channels used (default every one of r, ay, beta that an experiment holds).
    overrides : sequence of str
        ``KEY=VALUE`` overrides of the config (``--set``).
    validate : sequence of path or Log
        Held-out logs: simulated with the fitted values and scored, not fitted.
    execution : ExecutionOptions, optional
        Where the simulations run (the batch engine's options; default: here, or a local Dask
        cluster when a Jacobian's simulations would take longer than ``auto_parallel_s``).
    profile : bool
        Check asymmetric intervals by the profile likelihood.
    max_passes : int
        Most reweighting passes.

    Returns
    -------
    IdentificationResult
        ``status`` 0 success; 1 success with a note (profile intervals, a parameter at a bound);
        −1 a degenerate set (``identifiability["degenerate"]`` names the combination; the
        parameters in it get no interval); −2 the optimizer or the simulations failed.

    Raises
    ------
    ConfigError
        Bad input, naming the file, row and column of a log, or the key of ``fit``.
    """
    wall = time.perf_counter()
    base = Base.of(config, overrides)
    cfg0 = base.load()
    if channels is not None:
        channels = tuple(channels)
        for c in channels:
            if c not in ("r", "ay", "beta"):
                raise ConfigError("--channels", c, "channels among r, ay, beta")
    ratio = cfg0.params.vehicle.steering_ratio
    items = _as_data(list(data), ratio, channels)
    if not items:
        raise ConfigError("--data", None, "at least one log or frequency response")
    held = _as_data(list(validate), ratio, channels)
    for h in held:
        if not isinstance(h, Log):
            raise ConfigError("--validate", h.source, "a CSV log (a held-out experiment)")
    params = fit_parameters(base, fit)
    logged = {c for d in items if isinstance(d, Log) for c in d.channels}
    for p in params:
        if p.is_bias and p.key.split(".")[1] not in logged:
            raise ConfigError("--fit", p.key, f"the offset of a channel measured by a log ({', '.join(sorted(logged))})",
                              "A frequency response holds no sensor offset.")
    init = {p.key: p.initial for p in params}
    grids = []
    for d in (*items, *held):
        model = SingleTrack(base.load(init, vx=d.vx).params)
        if isinstance(d, Log):
            d.check_duration(slowest_time(model))
            grids.append(log_grid(model, d))
        else:
            grids.append(None)
    fit_grids, held_grids = grids[:len(items)], grids[len(items):]

    with Engine(execution if execution is not None else ExecutionOptions()) as engine:
        prob = _Problem(base, params, items, fit_grids, engine)
        theta = np.array([p.to_theta(p.initial) for p in params], dtype=float)
        keys, logs = [p.key for p in params], [p.log for p in params]
        # an exact degeneracy (a scaling that changes no output) holds at every point: found at the
        # first guess, it is reported without a fit, whose values along it would be arbitrary
        # central differences: forward ones leave O(h) in the direction of an exact scaling; it serves
        # as the first Jacobian of the fit too
        J = prob.jacobian(theta, central=True)
        report = identifiability(keys, J, logs)
        passes, sol = 0, None
        if report["identifiable"]:
            for passes in range(1, max_passes + 1):
                theta, fvec, sol = _solve(prob, theta, J0=J if passes == 1 else None)
                change = prob.update_sigma(prob.outputs(theta)[0], theta)
                if change < 0.05:
                    break
        outs = prob.outputs(theta)[0]
        f = prob.weighted(outs, theta)
        if passes:
            J = prob.jacobian(theta, central=True)
            report = identifiability(keys, J, logs)
        N, P = f.size, len(params)
        chi2 = float(f @ f)
        s2 = chi2 / max(N - P, 1)
        und = set(report["undetermined"])
        ok = np.array([p.key not in und for p in params])
        sd = np.full(P, np.nan)
        if ok.any():
            cov = np.linalg.inv(J[:, ok].T @ J[:, ok]) * s2
            sd[ok] = np.sqrt(np.diag(cov))
        notes = []
        table = {}
        lo_b, hi_b = prob.bounds()
        for i, p in enumerate(params):
            val = float(p.from_theta(theta[i]))
            entry = {"value": val, "initial": p.initial, "unit": p.unit, "determined": bool(ok[i]),
                     "ci95": None, "std": None, "interval": None}
            if ok[i] and passes:  # no interval at a first guess that was not fitted
                a, b = theta[i] - Z95 * sd[i], theta[i] + Z95 * sd[i]
                entry["ci95_wald"] = [float(p.from_theta(a)), float(p.from_theta(b))]
                entry["ci95"] = entry["ci95_wald"]
                entry["std"] = float(val * sd[i]) if p.log else float(sd[i])
                entry["interval"] = "wald"
                if p.log and profile and math.expm1(Z95 * sd[i]) > PROFILE_ASYMMETRY and report["identifiable"]:
                    pa, pb = _profile_interval(prob, theta, chi2, i, sd[i])
                    entry["ci95"] = [float(p.from_theta(pa)), float(p.from_theta(pb))]
                    entry["interval"] = "profile"
                    notes.append(f"{p.key}: profile-likelihood interval (the linearized one is asymmetric)")
                if theta[i] <= lo_b[i] + 1e-9 or theta[i] >= hi_b[i] - 1e-9:
                    notes.append(f"{p.key} = {val:g} is at the bound of its range")
            table[p.key] = entry
        # fit quality and series
        quality, series = [], []
        bias = {p.key.split(".")[1]: float(theta[i]) for i, p in enumerate(params) if p.is_bias}
        for e, (d, o) in enumerate(zip(items, outs)):
            quality.append(_quality(d, o, bias, prob.sigma[e]))
            series.append(_series(d, o, bias))
        vq, vseries = [], []
        if held:
            vals = prob.values(theta)
            spec = EvalSpec(base, prob.sim_keys, np.array([[vals[k] for k in prob.sim_keys]]), tuple(held),
                            tuple(held_grids))
            vouts = evaluate_cells(engine, spec)
            for d, o in zip(held, vouts):
                if isinstance(o, str):
                    vq.append({"source": d.source, "error": o})
                    vseries.append(None)
                    continue
                vq.append(_quality(d, o, bias, None))
                vseries.append(_series(d, o, bias))

    if not report["identifiable"]:
        names = "; ".join(g["combination"] for g in report["degenerate"])
        status, message = -1, (f"not identifiable from these data: {names}. "
                               + " ".join(g["description"] for g in report["degenerate"])
                               + ("" if passes else " (found at the first guess: no fit was run; the values "
                                  "reported are the first guesses)"))
    elif prob.failures:
        status, message = -2, "simulations failed during the fit: " + prob.failures[0]
    elif sol is not None and sol.status <= 0:
        status, message = -2, f"the optimizer stopped: {sol.message}"
    else:
        status = 1 if notes else 0
        message = (f"identified {P} parameters from {len(items)} experiments "
                   f"({N} residuals, χ²/(N−p) = {s2:.3g}, {prob.n_eval} model evaluations)")
        if notes:
            message += "; " + "; ".join(notes)
    return IdentificationResult(
        parameters=table, identifiability=report, noise=[dict(s) for s in prob.sigma],
        experiments=[d.describe() for d in items], quality=quality, series=series,
        validation=vq, validation_series=vseries, fitted_values=prob.values(theta),
        config_path=base.path, config_data=base.data, overrides=list(base.overrides),
        optimizer={"passes": passes, "evaluations": prob.n_eval, "chi2": chi2, "residuals": N, "s2": s2,
                   "nfev": int(sol.nfev) if sol is not None else 0,
                   "optimizer_message": str(sol.message) if sol is not None else "", "grid_dt": fit_grids},
        wall_time=time.perf_counter() - wall, status=status, message=message)


def _quality(d, o, bias, sigma) -> dict:
    out = {"source": d.source}
    for c, y in d.channels.items():
        if isinstance(d, FrequencyData):
            q = fit_quality(y, o[c])
        else:
            q = fit_quality(y, o[c] + bias.get(c, 0.0))
        if sigma is not None:
            q["noise"] = sigma[c]
        out[c] = q
    return out


def _series(d, o, bias) -> dict:
    if isinstance(d, FrequencyData):
        return {"f": d.f, **{f"{c}_measured": y for c, y in d.channels.items()},
                **{f"{c}_model": np.asarray(o[c]) for c in d.channels}}
    return {"t": d.t, "delta1": d.delta[:, 0], **{f"{c}_measured": y for c, y in d.channels.items()},
            **{f"{c}_model": np.asarray(o[c]) + bias.get(c, 0.0) for c in d.channels}}

