"""`singletrack reproduce --quick`: every figure, the report table, the cache."""

import json

from click.testing import CliRunner

from singletrack.cli import main

FIGURES = ["typical_force", "spectra", "open_loop", "closed_loop", "pde_closed_loop", "initial_conditions",
           "speeds", "vx1", "stability_chart", "stability_chart_logvx",
           # output feedback (docs/observer.md)
           "observer_yaw_rate", "observer_kalman", "observer_spectrum_50_yaw_rate", "observer_spectrum_50_kalman",
           "observer_spectrum_1_yaw_rate", "observer_spectrum_1_kalman", "observer_distributed", "observer_chart",
           # beyond local stability (docs/regional.md)
           "phase_open_loop", "phase_closed_loop", "basin_open_loop", "basin_closed_loop"]


def test_reproduce_quick(tmp_path, monkeypatch):
    r = CliRunner().invoke(main, ["reproduce", "--out", str(tmp_path), "--quick", "--quiet", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["status"] == 0, d["message"]
    # its loops, stated once for the run (the preset's controller) and named again in each row
    assert d["loop_text"].startswith("open loop, and closed loop with the config's controller (F = [[2.038,-0.458]")
    for stem in FIGURES:
        assert (tmp_path / f"{stem}.png").stat().st_size > 5_000, stem
        assert (tmp_path / f"{stem}.pdf").exists(), stem
    md = (tmp_path / "report.md").read_text()
    for q in ("τ_z at 50 m/s", "τ_X(0) at 50 m/s", "τ_z/τ_X(0) at 50 m/s", "F₁₁", "F₁₂", "closed loop at 50 m/s",
              "τ_z/τ_X(0) at 1 m/s", "max |δ₁|", "open loop at 50 m/s", "k* on the ray", "basin area ratio"):
        assert q in md, q
    assert "Where the separation principle fails" in md and "yaw-rate observer: delay margin" in md
    assert (tmp_path / "report.html").read_text().count("<img") == len(FIGURES)
    # a second run reuses the cache. It builds every figure again from the cached data; writing them
    # again (about 20 s of PNG and PDF rendering) or laying out their legends again (a layout pass
    # per figure) would check nothing the first run did not
    import importlib
    import pkgutil

    import matplotlib.pyplot as plt

    import singletrack.plotting
    from singletrack.reproduce import stages

    monkeypatch.setattr(stages, "_save", lambda fig, out, stem: plt.close(fig))
    for m in pkgutil.iter_modules(singletrack.plotting.__path__):
        mod = importlib.import_module(f"singletrack.plotting.{m.name}")
        if hasattr(mod, "place_legends"):
            monkeypatch.setattr(mod, "place_legends", lambda fig, *a, **k: fig)
    r2 = CliRunner().invoke(main, ["reproduce", "--out", str(tmp_path), "--quick", "--quiet", "--json"])
    assert r2.exit_code == 0, r2.output
    d2 = json.loads(r2.stdout)
    assert d2["status"] == 0, d2["message"]
    assert all(s["info"]["cached"] or s["name"] == "stability chart" for s in d2["stages"])
    chart = [s for s in d2["stages"] if s["name"] == "stability chart"][0]
    assert chart["info"]["linear_chunks_computed"] == 0 and chart["info"]["linear_chunks_resumed"] > 0
    assert chart["info"]["log_chunks_computed"] == 0
