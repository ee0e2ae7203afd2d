"""Identification benchmarks: ``python -m benchmarks identify [--quick]``.

The test car (not the paper's: 1450 kg, rigid carcass, Dahl friction, front and rear tires that
differ) at 15 m/s, two logs from the product's own simulator: a multisine random steer (8 s,
0.5–10 Hz, 2°) and a 2° ramp step (4 s), sampled at 1 kHz, with Gaussian noise of 1 % of each
channel's RMS on r and a_y. Seven parameters (I_z, σ0, μ and L front and rear) start 15–30 % off.
The band and the rate are what the rear tire needs: its σ0 and L are told apart only by its lag
L/v_x ≈ 14 ms (the steady force depends on σ̄0 and μ alone), which a steering input reaches through
the vehicle's motion, attenuated above a few Hz; with a 0.5–3 Hz multisine at 100 Hz the rear σ0
and L come back with ±6 % intervals and a correlation of −1.0 (the identifiability report says so).

Rows:

* ``identify/command``: the whole ``singletrack identify`` command in a fresh process (import,
  kernel load, fit, intervals, identifiability, figures, files) on the two logs: the issue asks
  for ≤ 30 s on the 2-core machine;
* ``identify/recovery``: the same fit in process: the worst relative error and whether every ci95
  holds the truth;
* ``identify/coverage`` (not with ``--quick``): ``REPEATS`` seeded noise draws on the same truth
  runs, refitted each time: per parameter, how many ci95 hold the truth (expected 90–99 of 100).

The helpers :func:`truth_config`, :func:`guess_config`, :func:`truth_runs`, :func:`noisy_logs`
and :func:`write_case` build the case for the tests too.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: the truth of the test car (the config keys the tests fit, and what they know)
TRUTH = {"vehicle.Iz": 2300.0, "tire.front.sigma0": 230.0, "tire.rear.sigma0": 260.0, "tire.front.mu": 0.95,
         "tire.rear.mu": 1.05, "tire.front.L": 0.18, "tire.rear.L": 0.21}
#: the first guesses: 15–30 % off, in both directions
GUESS_FACTORS = {"vehicle.Iz": 1.25, "tire.front.sigma0": 0.8, "tire.rear.sigma0": 1.2, "tire.front.mu": 1.15,
                 "tire.rear.mu": 0.78, "tire.front.L": 1.3, "tire.rear.L": 0.85}
FIT = tuple(TRUTH)
SPEED = 15.0
SAMPLE_DT = 0.001
NOISE = 0.01
REPEATS = 100

_CAR = """\
[vehicle]
vx = 15.0
m = 1450.0
Iz = {Iz}
l1 = 1.15
l2 = 1.55
chi = 0

[tire]
Fz = "static"
carcass = "rigid"

[tire.front]
L = {fL}
sigma0 = {fs}
mu = {fmu}

[tire.rear]
L = {rL}
sigma0 = {rs}
mu = {rmu}
"""


def _car(values: dict) -> str:
    return _CAR.format(Iz=values["vehicle.Iz"], fL=values["tire.front.L"], fs=values["tire.front.sigma0"],
                       fmu=values["tire.front.mu"], rL=values["tire.rear.L"], rs=values["tire.rear.sigma0"],
                       rmu=values["tire.rear.mu"])


def truth_config() -> str:
    """The test car's TOML."""
    return _car(TRUTH)


def guess_config() -> str:
    """The same car with the fitted keys 15–30 % off."""
    return _car({k: v * GUESS_FACTORS[k] for k, v in TRUTH.items()})


def profiles() -> dict:
    """The steering of the experiments: two to fit, a third (a sine sweep) held out."""
    from singletrack.control.laws import RampStep, RandomSteer, SweptSine

    deg2 = np.radians(2.0)
    return {"multisine": (RandomSteer(deg2, 0.0, 0.5, 10.0, 8.0, 2.0, 1, 0.0), 8.0),
            "step": (RampStep(deg2, 0.0, 0.1, 0.5), 4.0),
            "sweep": (SweptSine(deg2, 0.0, 0.2, 2.0, 6.0, 0.5), 7.0)}


def truth_runs(names=("multisine", "step")) -> dict:
    """Noise-free channels of the truth: ``{name: (t, delta1, r, ay)}`` sampled at 100 Hz."""
    import singletrack as st

    cfg = st.load_config(data=_toml(truth_config()))
    model = st.SingleTrack(cfg.params)
    out = {}
    for name in names:
        prof, t_end = profiles()[name]
        res = st.simulate(model, t_end=t_end, inputs=prof, x0=(0.0, 0.0), z0=[0.0, 0.0], rtol=1e-6,
                          output_dt=SAMPLE_DT)
        assert res.success, res.message
        ay = -(res.Fy[:, 0] + res.Fy[:, 1]) / model.params.vehicle.m
        out[name] = (res.t.copy(), res.U[:, 0].copy(), res.X[:, 1].copy(), ay)
    return out


def noisy_logs(runs: dict, seed: int, noise: float = NOISE) -> list:
    """:class:`~singletrack.identification.Log` objects: the truth plus Gaussian noise of ``noise`` × RMS."""
    from singletrack.identification import Log

    rng = np.random.default_rng(seed)
    logs = []
    for name, (t, d, r, ay) in runs.items():
        ch = {c: y + noise * np.sqrt(np.mean(y ** 2)) * rng.standard_normal(y.size) for c, y in (("r", r), ("ay", ay))}
        logs.append(Log(source=name, t=t, delta=np.stack([d, np.zeros_like(d)], axis=1), channels=ch))
    return logs


def write_case(folder, seed: int = 0, names=("multisine", "step", "sweep")) -> dict:
    """Write ``truth.toml``, ``guess.toml`` and one noisy CSV log per experiment; returns their paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "truth.toml").write_text(truth_config())
    (folder / "guess.toml").write_text(guess_config())
    paths = {"truth": folder / "truth.toml", "guess": folder / "guess.toml"}
    for log in noisy_logs(truth_runs(names), seed):
        p = folder / f"{log.source}.csv"
        rows = np.column_stack([log.t, log.delta[:, 0], log.channels["r"], log.channels["ay"]])
        np.savetxt(p, rows, delimiter=",", header="t,delta1,r,ay", comments="", fmt="%.10g")
        paths[log.source] = p
    return paths


def _toml(text: str) -> dict:
    import tomllib

    return tomllib.loads(text)


def recovery(res) -> list[dict]:
    """One row per parameter: truth, guess, value, relative error, ci95, contains."""
    rows = []
    for k, v in TRUTH.items():
        p = res.parameters[k]
        lo, hi = p["ci95"] if p["ci95"] else (np.nan, np.nan)
        rows.append({"key": k, "truth": v, "guess": p["initial"], "value": p["value"],
                     "error_%": 100 * (p["value"] / v - 1), "ci95_lo": lo, "ci95_hi": hi,
                     "contains": bool(lo <= v <= hi)})
    return rows


def coverage(repeats: int = REPEATS) -> tuple[dict, float]:
    """ci95 hits per parameter over ``repeats`` seeded noise draws, and the wall time [s]."""
    from singletrack.identification import identify

    runs = truth_runs()
    base = _toml(guess_config())
    hits = dict.fromkeys(TRUTH, 0)
    t0 = time.perf_counter()
    for seed in range(repeats):
        res = identify(base, noisy_logs(runs, 1000 + seed), FIT, profile=False)
        for k, v in TRUTH.items():
            lo, hi = res.parameters[k]["ci95"]
            hits[k] += int(lo <= v <= hi)
    return hits, time.perf_counter() - t0


def run(quick: bool = False) -> list[dict]:
    from singletrack.identification import identify

    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="bench_identify_"))
    try:
        paths = write_case(tmp)
        cmd = [sys.executable, "-m", "singletrack.cli", "identify", str(paths["guess"]), "--data",
               str(paths["multisine"]), "--data", str(paths["step"]), "--validate", str(paths["sweep"]),
               *sum((["--fit", k] for k in FIT), []), "--out", str(tmp / "out"), "--json"]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        rows.append({"case": "identify/command", "what": "7 parameters, 2 logs + 1 held out, fresh process, figures",
                     "wall_s": time.perf_counter() - t0, "result": "target ≤ 30 s"})
        t0 = time.perf_counter()
        res = identify(paths["guess"], [paths["multisine"], paths["step"]], FIT)
        rec = recovery(res)
        worst = max(abs(r["error_%"]) for r in rec)
        rows.append({"case": "identify/recovery", "what": f"in process, {res.optimizer['evaluations']} simulations",
                     "wall_s": time.perf_counter() - t0,
                     "result": f"worst error {worst:.2f} %, all ci95 hold the truth: "
                               f"{all(r['contains'] for r in rec)}"})
        if not quick:
            hits, wall = coverage()
            rows.append({"case": "identify/coverage", "what": f"{REPEATS} seeded noise draws", "wall_s": wall,
                         "result": ", ".join(f"{k.replace('tire.', '')}: {v}" for k, v in hits.items())})
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return rows
