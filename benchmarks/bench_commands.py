"""Speed of whole commands, as a user meets them: ``python -m benchmarks commands [--quick]``.

Each command runs in a fresh process (``python -m singletrack.cli …`` with this process's
``PYTHONPATH``, so ``python -m benchmarks.compare --base REV commands`` times the base tree's
package with the same commands). Rows:

* ``--help``: ``singletrack --help`` (the start of every command: what the CLI imports);
* ``frequency --out``: the exact frequency response of the ``paper`` preset with its figures and
  ``frequency.nc``;
* ``observer-chart``: the whole command on its default grid (72 cells) with ``--serial`` and the
  controller ``--controller-poles -10 -15 --delay 0`` on both sides (the cost per cell, old route
  against new, is ``benchmarks/bench_observer_chart.py``: in process, where it is not lost in the
  start of a process);
* ``phase.json``: the size of the default ``singletrack phase --out DIR`` JSON file [MB] (no timing).
"""

from __future__ import annotations

import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: times whole commands only, so it runs against any tree's package (benchmarks/compare.py)
PORTABLE = True


def _cli(*args, check: bool = True) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "singletrack.cli", *args], check=check, capture_output=True)
    return time.perf_counter() - t0


def _median(fn, repeats: int) -> float:
    return statistics.median(fn() for _ in range(repeats))


def run(quick: bool = False) -> list[dict]:
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="bench_commands_"))
    try:
        _cli("--help")  # the .pyc files of this tree
        rows.append({"case": "singletrack --help", "wall_s": _median(lambda: _cli("--help"), 3 if quick else 7),
                     "note": "fresh process"})
        out = tmp / "freq"
        rows.append({"case": "singletrack frequency --out DIR",
                     "wall_s": _median(lambda: _cli("frequency", "--out", str(out)), 2 if quick else 3),
                     "note": "paper preset, figures and frequency.nc"})
        # the whole default command (72 cells): the per-cell cost is below a process start's noise; it
        # is timed in process, old route against new, by benchmarks/bench_observer_chart.py
        common = ["observer-chart", "--serial", "--controller-poles", "-10", "-15", "--delay", "0"]
        rows.append({"case": "observer-chart --out DIR (default grid, 72 cells)",
                     "wall_s": _median(lambda: _cli(*common, "--out", str(tmp / "oc")), 1 if quick else 2),
                     "note": "--serial, poles -10 -15, no delay (ms per cell: benchmarks observer_chart)"})
        _cli("phase", "--out", str(tmp / "phase"), check=False)
        p = tmp / "phase" / "phase.json"
        size = p.stat().st_size / 1e6 if p.exists() else float("nan")
        files = sorted(f.name for f in (tmp / "phase").iterdir()) if (tmp / "phase").exists() else []
        rows.append({"case": "singletrack phase --out DIR: phase.json", "wall_s": None,
                     "note": f"{size:.3g} MB; files {json.dumps(files)}"})
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return rows
