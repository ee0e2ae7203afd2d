"""Design a steering controller on the reduced model and check it on the full ODE-PDE model.

At 50 m/s the time scales separate and the reduced poles predict the full loop; at 1 m/s they
do not. The check uses the full spectrum (two independent routes), the delay margin, and a
simulation with the paper's initial condition.

Run: python examples/controller_on_full_model.py
"""

import numpy as np

import singletrack as st
from singletrack import delay_margin, spectrum

for vx, poles in ((50.0, (-10.0, -15.0)), (1.0, (-5.0, -7.5))):
    model = st.SingleTrack(st.paper().with_vx(vx))
    red = st.reduce(model)
    d = st.design(red, poles=poles)
    F = d.F
    print(f"v_x = {vx:g} m/s: F = {F[0].round(4)}, reduced closed-loop poles {np.sort(d.closed_loop_eigenvalues.real)}")
    full = spectrum(model, gain=F, count=4)
    print(f"  full closed loop: {full.verdict}, rightmost {full.eigenvalues[:3].round(4)} ({full.method})")
    if vx == 50.0:
        dm = delay_margin(model, gain=F)
        print(f"  delay margin {dm.delay_margin:.4f} s (crossing at {dm.crossing_frequency:.3f} rad/s)")
        sim = st.simulate(model, t_end=1.0, x0=(0.03, -0.25), z0=[0.027, 0.033], gain=F, delay=0.02)
        print(f"  simulation with 0.02 s delay: {sim.message}; max |δ1| = "
              f"{np.degrees(np.max(np.abs(sim.U[:, 0]))):.2f}°, final norm {sim.norm[-1]:.2e}")
