"""A stability chart over two user-chosen parameters: speed and the carcass parameter φ.

Run: python examples/chart_two_parameters.py [OUTDIR] [N]
"""

import sys
from pathlib import Path

import numpy as np

import singletrack as st
from singletrack.plotting.chart import plot_chart

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/examples/chart_phi")
n = int(sys.argv[2]) if len(sys.argv) > 2 else 40
cfg = st.load_config(preset="paper")
res = st.stability_chart(cfg, x=f"vx:0.2:6:{n}", y=f"tire.phi:0.5:1.0:{max(4, n // 2)}",
                         execution=st.ExecutionOptions(out=out, progress=False))
ds = res.to_xarray()
v = np.asarray(ds["verdict"])
print(f"{res.message}: {np.sum(v == 2)} unstable of {v.size} cells; chart in {out}")
plot_chart(ds).savefig(out / "chart.png", dpi=120)
