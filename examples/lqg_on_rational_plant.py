"""An LQG yaw-rate controller designed in python-control, verified on the exact ODE-PDE.

The paper's car at v_x = 5 m/s, where the tire's lag (the patch transit L/v_x) is as slow as a
fast yaw controller. The same LQG recipe is applied to two finite-order plants of the car:

* the **reduced** model (τ_z → 0: instantaneous tire forces, 2 states), and
* the **certified rational** model of the exact transfer functions (``singletrack.rational_model``,
  error ≤ 1e-4 up to 300 rad/s).

Each design is then closed around the *exact* ODE-PDE: its certified spectrum, its delay margin
and a simulation. The reduced design predicts a stable loop and destabilizes the car; the
rational design's predicted poles are the exact ones. Run:

    python examples/lqg_on_rational_plant.py [OUTDIR]

and look at OUTDIR/lqg.png (default: the current folder).
"""

import sys
from pathlib import Path

import control as ct
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import singletrack as st  # noqa: E402
from singletrack.control.lti import lti_controller  # noqa: E402
from singletrack.control.observer import output_matrices  # noqa: E402

OUT = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
VX = 5.0                     # [m/s]
OUTPUTS = ["r", "ay"]        # the measured outputs: gyro and accelerometer
R0, T_END = 1e-4, 1.5        # initial yaw rate [rad/s] and horizon [s] of the simulations
PERIOD = 5e-5                # the digital controller's sample period [s] (simulation.output_dt)


def lqg(P, q_r=1e4, rho=1.0, q_noise=1e-2, r_noise=(1e-5, 1e-1)):
    """LQG on a plant P (python-control StateSpace, input δ1, outputs r and a_y): the law
    u = −K x̂ with the Kalman estimate x̂, written as the controller δU = K(s) δy."""
    A, B, C, D = P.A, P.B, P.C, P.D
    n = A.shape[0]
    Q = C.T @ np.diag([q_r, 0.0]) @ C                  # weight on the yaw rate
    Q = 0.5 * (Q + Q.T) + 1e-9 * np.eye(n)
    K, _, _ = ct.lqr(A, B, Q, rho * np.eye(1))
    W = q_noise * (B @ B.T)                            # process noise: a steering disturbance
    L, _, _ = ct.lqe(A, np.eye(n), C, 0.5 * (W + W.T), np.diag(r_noise))
    # x̂' = A x̂ + B u + L (y − C x̂ − D u), u = −K x̂
    return lti_controller(A=A - B @ K - L @ C + L @ D @ K, B=L, C=-K, D=np.zeros((1, 2)),
                          inputs=OUTPUTS, outputs=["delta1"])


def predicted(P, K):
    """The rightmost pole the design predicts: the controller closed around its own plant."""
    Kss = ct.ss(K.A, K.B, K.C[:1], K.D[:1])
    return float(np.max(np.linalg.eigvals(ct.feedback(P, Kss, sign=1).A).real))


model = st.SingleTrack(st.paper().with_vx(VX))
red = st.reduce(model)
Cy, Dy = output_matrices(model, red, OUTPUTS)
plants = {
    "reduced": ct.ss(red.A, red.G[:, :1], Cy, Dy[:, :1], inputs=["delta1"], outputs=OUTPUTS),
    "rational": st.rational_model(model, outputs=tuple(OUTPUTS), omega_max=300.0, tol=1e-4).statespace,
}
rows, runs = [], {}
for name, P in plants.items():
    K = lqg(P)
    sp = st.spectrum(model, controller=K, count=3, throw=False)
    dm = st.delay_margin(model, controller=K) if sp.verdict == "stable" else None
    run = st.simulate(model, t_end=T_END, controller=K, x0=[0.0, R0], z0=[0, 0], output_dt=PERIOD)
    runs[name] = run
    rows.append((name, P.nstates, predicted(P, K), sp.max_real, sp.verdict, sp.certified,
                 None if dm is None else dm.delay_margin, run.status, run.message))

print(f"LQG on two plants of the paper's car at v_x = {VX:g} m/s, closed around the exact ODE-PDE")
print(f"{'plant':9s} {'order':>5s} {'predicted max Re':>17s} {'exact max Re':>13s} {'verdict':>9s} "
      f"{'certified':>9s} {'delay margin':>13s}")
for name, n, pred, exact, verdict, cert, dmar, *_ in rows:
    dms = "—" if dmar is None else f"{dmar * 1e3:.2f} ms"
    print(f"{name:9s} {n:5d} {pred:17.4g} {exact:13.4g} {verdict:>9s} {str(cert):>9s} {dms:>13s}")
for name, *_, _status, msg in rows:
    print(f"simulation with the {name} design: {msg}")

fig, (ax, axl) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
colors = {"reduced": "C3", "rational": "C0"}
for (name, *_rest), (_, run) in zip(rows, runs.items(), strict=True):
    exact = _rest[2]
    ax.plot(run.t, np.degrees(run.X[:, 1]), color=colors[name], lw=1.0,
            label=f"{name}-model LQG (exact max Re λ = {exact:+.3g} 1/s)")
    axl.semilogy(run.t, np.abs(run.X[:, 1]), color=colors[name], lw=0.8)
    axl.semilogy(run.t, R0 * np.exp(exact * run.t), color=colors[name], ls="--", lw=1.2,
                 label=f"R0·exp({exact:+.3g} t): the exact spectrum's rate, {name} design")
ax.set_xlabel("time t [s]")
ax.set_ylabel("yaw rate r [°/s]")
ax.set_title("(a) yaw rate on the exact ODE-PDE")
axl.set_xlabel("time t [s]")
axl.set_ylabel("|r| [rad/s]")
axl.set_ylim(1e-9, 1e-1)
axl.set_title("(b) |r| and the certified spectrum's growth or decay")
fig.suptitle(f"Yaw-rate LQG at v_x = {VX:g} m/s from r(0) = {R0:g} rad/s "
             f"(digital controller, T = {PERIOD * 1e6:.0f} µs)")
fig.legend(loc="outside lower center", ncols=2, fontsize=8)
OUT.mkdir(parents=True, exist_ok=True)
fig.savefig(OUT / "lqg.png", dpi=120)
print(f"figure: {OUT / 'lqg.png'}")
