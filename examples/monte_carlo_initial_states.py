"""A Monte Carlo of initial states: how often does the saturated, delayed loop recover?

The paper's closed loop at 50 m/s (gain F(0), input delay 0.02 s) with the steering limited to
|δ1| ≤ 0.02 rad, from random initial states X0 = (β0, r0). Each trajectory runs with stop rules:
converged (in a small ellipse around straight running for 0.2 s, longer than the delay),
diverged (|β| > 0.3 rad or |r| > 1 rad/s), or undecided at the horizon.

1. The reduced model decides every sample in one compiled call: ``st.reduced_batch``.
2. A few samples run with the full ODE-PDE model through the run API, ``st.prepare_run`` and
   ``Run.until``, with the same rules; ``Run.outcome`` gives a verdict of the same table
   (``st.TRAJECTORY_VERDICTS``), so the two models can be compared sample by sample.

Run: python examples/monte_carlo_initial_states.py [N_REDUCED] [N_FULL]
"""

import math
import sys

import numpy as np

import singletrack as st

n_reduced = int(sys.argv[1]) if len(sys.argv) > 1 else 400
n_full = int(sys.argv[2]) if len(sys.argv) > 2 else 8

cfg = st.load_config(preset="paper")        # its [controller]: F(0) and the 0.02 s delay
rng = np.random.default_rng(7)
X0 = np.column_stack([rng.uniform(-0.2, 0.2, n_reduced), rng.uniform(-0.6, 0.6, n_reduced)])

# the target (β/0.005)² + (r/0.02)² ≤ 1 around straight running, the bounds, the checks
target = st.Attractors.of([{"x_star": [0.0, 0.0], "P": [[0.005 ** -2, 0.0], [0.0, 0.02 ** -2]], "c": 1.0}])
run_kw = dict(t_end=5.0, saturation=0.02)
bounds, check, dwell = (0.3, 1.0), 0.05, 0.2

# 1. the reduced model: every sample in one compiled call (RK4 step δ_U/4)
red = st.reduced_batch(cfg, X0, attractors=target, check_dt=check, dwell=dwell, bounds=bounds, dt=0.005, **run_kw)
p = float(np.mean(red.verdict == 0))
half = 1.96 * math.sqrt(p * (1 - p) / n_reduced)
print(f"reduced model, {n_reduced} random initial states: {red.counts()}")
print(f"  P(recovers) = {p:.3f} ± {half:.3f} (95 %)")

# 2. the full ODE-PDE model, one run per sample, with the same stop rules
print(f"full model on the first {n_full} samples (steady initial bristle profile, 4 cells per patch):")
print("   beta0 [rad]   r0 [rad/s]   reduced          full             decided at [s]")
agree = 0
for j in range(n_full):
    rules = [st.Diverged(bounds), st.NonFinite(), st.Converged(target, dwell)]
    with st.prepare_run(cfg, x0=X0[j], z0="steady", nxi=4, output_dt=check,
                        bounds=(2 * bounds[0], 2 * bounds[1], None), **run_kw) as run:
        run.until(rules, every=check)
        verdict, t_dec, _ = run.outcome()
    agree += verdict == red.verdict[j]
    print(f"   {X0[j, 0]:+.4f}       {X0[j, 1]:+.4f}      {st.verdict_name(red.verdict[j]):16s} "
          f"{st.verdict_name(verdict):16s} {t_dec:.2f}")
print(f"  the models agree on {agree} of {n_full} samples")
