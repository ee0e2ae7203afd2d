"""The cross-file invalidation of numba's cache (singletrack.jitcache), checked at the first kernel load."""

import os
import subprocess
import sys

from singletrack import jitcache as _jitcache


def _pkg(tmp_path):
    root = tmp_path / "pkg"
    (root / "sub" / "__pycache__").mkdir(parents=True)
    (root / "a.py").write_text("x = 1\n")
    (root / "sub" / "b.py").write_text("y = 2\n")
    return root


def _cache_files(root):
    files = [root / "sub" / "__pycache__" / "b.k-1.py312.nbi", root / "sub" / "__pycache__" / "b.k-1.py312.1.nbc"]
    for f in files:
        f.write_bytes(b"stale")
    return files


def test_cache_kept_while_sources_unchanged_and_dropped_after_an_edit_elsewhere(tmp_path):
    root = _pkg(tmp_path)
    assert _jitcache.check(root) is True  # no fingerprint yet
    files = _cache_files(root)
    assert _jitcache.check(root) is False
    assert all(f.exists() for f in files)
    # an edit of another file than the one that holds the cached kernel (a layout constant)
    a = root / "a.py"
    a.write_text("x = 22\n")
    st = a.stat()
    os.utime(a, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert _jitcache.check(root) is True
    assert not any(f.exists() for f in files)
    assert _jitcache.check(root) is False


def test_the_package_fingerprint_is_current_after_a_kernel_loads():
    import singletrack as st

    st.simulate(st.SingleTrack(st.paper()), t_end=0.01)
    assert _jitcache.STAMP.read_text() == _jitcache.fingerprint()


PROBE = """
from singletrack import jitcache
calls = []
jitcache.check = lambda *a, **k: calls.append(1) or False   # count the checks, delete nothing
import singletrack as st
import singletrack.cli, singletrack.charts, singletrack.regional, singletrack.response, singletrack.simulation
m = st.SingleTrack(st.paper())           # import and model building load no kernel
at_import = len(calls)
st.simulate(m, t_end=0.01)               # the first kernel load runs the check, once
st.simulate(m, t_end=0.01)
print(at_import, len(calls))
"""


def test_import_writes_nothing_and_the_first_kernel_load_checks_the_cache():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0", "1"]
