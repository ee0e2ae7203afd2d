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
    assert _jitcache.STAMP.read_text() == _jitcache.fingerprint(rooms=_jitcache.kernel_rooms())


def test_an_edit_above_the_kernel_rooms_keeps_the_cache(tmp_path):
    root = _pkg(tmp_path)  # rooms "a" (a.py) and "sub" (sub/b.py, which holds the cached kernel)
    (root / "cli").mkdir()
    (root / "cli" / "c.py").write_text("z = 3\n")
    rooms = {"a", "sub"}
    assert _jitcache.check(root, rooms=rooms) is True
    files = _cache_files(root)
    c = root / "cli" / "c.py"
    c.write_text("z = 33\n")
    os.utime(c, ns=(c.stat().st_atime_ns, c.stat().st_mtime_ns + 1_000_000))
    assert _jitcache.check(root, rooms=rooms) is False  # a room no kernel can depend on
    assert all(f.exists() for f in files)
    a = root / "a.py"
    a.write_text("x = 22\n")
    os.utime(a, ns=(a.stat().st_atime_ns, a.stat().st_mtime_ns + 1_000_000))
    assert _jitcache.check(root, rooms=rooms) is True  # a room below the kernels
    assert not any(f.exists() for f in files)


def test_every_module_that_uses_numba_lies_in_a_kernel_room():
    """What makes the fingerprint's file set complete: no room above KERNEL_TOP uses numba."""
    import ast
    from pathlib import Path

    root = Path(_jitcache.__file__).parent
    rooms = _jitcache.kernel_rooms()
    assert "schemes" in rooms and "spectra" in rooms and "cli" not in rooms and "regional" not in rooms
    users = set()
    for p in root.rglob("*.py"):
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else [])
            if any(n == "numba" or n.startswith("numba.") for n in names):
                users.add(_jitcache._room_of_file(p.relative_to(root)))
    assert {"schemes", "spectra", "control", "jitcache"} <= users  # the scan sees them
    assert users <= rooms, f"rooms above {_jitcache.KERNEL_TOP} that use numba: {sorted(users - rooms)}"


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
