"""The private numba option ``_nrt=False`` of the run kernels (written once, in schemes._jit).

If a numba release drops the option, numba refuses it; if it ignores it, the kernels would
silently run with NRT reference counting (several times slower). Both fail here.
"""

import inspect
from pathlib import Path

import numpy as np
import pytest
from numba import njit

import singletrack
from singletrack.schemes._jit import JIT_OPTIONS, NO_NRT, run_kernel


def _sum(a):
    s = 0.0
    for x in a:
        s += x
    return s


def _allocates(n):
    return np.zeros(n).sum()


def _nrt_calls(dispatcher):
    ir = dispatcher.inspect_llvm(dispatcher.signatures[0])
    return [ln for ln in ir.splitlines() if "NRT_" in ln]


def test_run_kernel_compiles_and_runs_without_nrt():
    f = run_kernel(_sum, cache=False)
    assert f.targetoptions.get("_nrt") is False
    assert f(np.arange(4.0)) == 6.0
    assert _nrt_calls(f) == []
    # the check can fail: the same function with NRT calls NRT_* (array unboxing, decref)
    g = njit(cache=False)(_sum)
    assert g(np.arange(4.0)) == 6.0
    assert _nrt_calls(g) != []


def test_run_kernel_refuses_allocation():
    """Without NRT numba cannot allocate: a kernel that does must fail to compile."""
    f = run_kernel(cache=False)(_allocates)
    with pytest.raises(Exception, match="NRT required but not enabled|No implementation"):
        f(3)


def test_both_run_kernels_use_it():
    from singletrack.schemes.characteristics import moc_run
    from singletrack.schemes.upwind import upwind_run

    for k in (moc_run, upwind_run):
        assert k.targetoptions.get("_nrt") is False
        assert k.targetoptions.get("error_model") == JIT_OPTIONS["error_model"]
        assert JIT_OPTIONS["cache"] and type(k._cache).__name__ != "NullCache"  # cached on disk


def test_nrt_option_is_written_in_one_place():
    src = Path(singletrack.__file__).parent
    hits = [p.relative_to(src).as_posix() for p in src.rglob("*.py") if '"_nrt"' in p.read_text(encoding="utf-8")
            or "_nrt=" in p.read_text(encoding="utf-8")]
    assert hits == ["schemes/_jit.py"], hits
    assert NO_NRT == {"_nrt": False}
    assert "NO_NRT" in inspect.getsource(run_kernel)
