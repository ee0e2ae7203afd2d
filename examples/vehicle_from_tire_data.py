"""Your own vehicle from the data you have: a data sheet, or a Magic Formula .tir file (docs/vehicle.md).

Run: python examples/vehicle_from_tire_data.py [OUTDIR]
"""

import sys
from pathlib import Path

import singletrack as st
from singletrack.calibration import model_relaxation_length
from singletrack.plotting import plot_tire_fit

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/examples")
out.mkdir(parents=True, exist_ok=True)
tir = Path(__file__).resolve().parents[1] / "tests" / "data" / "pac2002_test.tir"  # a tire written for the tests

# 1. a data sheet: per-tire cornering stiffness, relaxation length, contact length, peak friction
sheet = out / "data_sheet.toml"
sheet.write_text('''
preset = "paper"
[vehicle]
vx = 30.0
m = 1500.0
Iz = 2500.0
l1 = 1.2
l2 = 1.4
[tire]
Fz = "static"                 # from m, l1, l2 and vehicle.g (default 9.80665 m/s^2)
cornering_stiffness = 55000.0 # N/rad per tire
relaxation_length = 0.45      # m
contact_length = 0.16         # m
peak_mu = 1.0
[tire.rear]
cornering_stiffness = 60000.0
''')
cfg = st.load_config(sheet)
for name, t in (("front", cfg.params.front), ("rear", cfg.params.rear)):
    print(f"{name}: F_z = {t.Fz:.1f} N -> sigma0 = {t.sigma0:.2f} 1/m, L = {t.L} m, phi = {t.phi:.4f}; "
          f"model relaxation length {model_relaxation_length(t):.4f} m")
red = st.reduce(st.SingleTrack(cfg.params))
print(f"C̃(0) = {red.C.round(1)} N/rad (twice the per-tire K), understeer index {red.understeer_index:.3f}")

# 2. a .tir file: what it gives at one load, the exact map and the friction fit
imp = st.import_tir(tir, 4000.0)
print(f"{imp.format}: K = {imp.cornering_stiffness:.0f} N/rad, mu_y = {imp.peak_mu:.3f}, "
      f"sigma_a = {imp.relaxation_length:.4f} m, 2a = {imp.contact_length:.4f} m")
print(f"-> sigma0 = {imp.tire.sigma0:.2f} 1/m, L = {imp.tire.L:.4f} m, phi = {imp.tire.phi:.4f}, "
      f"mu = {imp.tire.mu.mu:.4f}; {imp.fit.message}")
plot_tire_fit(imp).savefig(out / "tire_fit.png")
print(f"wrote {out / 'tire_fit.png'}")

# 3. the same file in a config, on both axles at their static loads
car = out / "tir_car.toml"
car.write_text(f'preset = "paper"\n[vehicle]\nvx = 30.0\nm = 1500.0\nIz = 2500.0\nl1 = 1.2\nl2 = 1.4\n'
               f'[tire]\ntir = "{tir.as_posix()}"\nFz = "static"\n')
red = st.reduce(st.SingleTrack(st.load_config(car).params))
print(f"from the .tir: C̃(0) = {red.C.round(1)} N/rad, reduced eigenvalues {red.eigenvalues.round(3)}")
