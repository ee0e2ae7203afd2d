"""Every example runs (py-pde's tests/test_examples.py habit)."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ARGS = {"chart_two_parameters.py": ["{tmp}/chart", "12"], "custom_vehicle.py": ["{tmp}"]}


@pytest.mark.parametrize("script", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_example_runs(script, tmp_path):
    args = [a.format(tmp=tmp_path) for a in ARGS.get(script, [])]
    p = subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True,
                       timeout=240, cwd=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert p.stdout.strip()
