"""A custom vehicle from a TOML file: a lighter car on LuGre tires with parabolic pressure.

Run: python examples/custom_vehicle.py [OUTDIR]
"""

import sys
from pathlib import Path

import singletrack as st

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/examples")
out.mkdir(parents=True, exist_ok=True)
toml = out / "my_car.toml"
toml.write_text('''
preset = "paper"          # inherit what is not given here

[vehicle]
vx = 30.0
m = 1100.0
Iz = 1600.0
l1 = 1.1
l2 = 1.3

[tire]                    # both axles
carcass = "rigid"         # Parametrization 1 (LuGre damping allowed)
sigma1 = 0.0005           # micro-damping [s/m]
sigma2 = 0.0002           # viscous coefficient [s/m]
pressure = "parabolic"
mu = {law = "stribeck", mu_c = 0.8, mu_s = 1.0, v_s = 3.0, delta = 2.0}

[tire.front]
Fz = 2900.0
[tire.rear]
Fz = 2500.0
sigma0 = 300.0
''')

cfg = st.load_config(toml)
model = st.SingleTrack(cfg.params)
red = st.reduce(model)
print(f"C̃(0) = {red.C.round(1)} N/rad, understeer index {red.understeer_index:.3f}, "
      f"critical speed {red.critical_speed:.4g} m/s")
print(f"reduced eigenvalues {red.eigenvalues.round(4)}, τ_X = {red.tau_X:.4g} s, τ_z/τ_X = {red.ratio:.3g}")
for name, chk in st.check_assumptions(model, red).items():
    print(f"  ass:{name}: {'holds' if chk.holds else 'FAILS'} — {chk.reason}")
eq = st.equilibrium(model, lateral_acceleration=4.0)
print(f"steady cornering at 4 m/s²: δ1 = {eq.U[0]:.5f} rad, β = {eq.X[0]:.5f} rad ({eq.message})")
print(f"cornering stiffness there: {eq.C.round(1)} N/rad")
