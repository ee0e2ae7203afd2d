"""Invalidate numba's on-disk cache of singletrack's kernels when any package source changes.

numba keys a cached kernel (``cache=True``: ``__pycache__/*.nbi`` index, ``*.nbc`` code) by the
source file that *defines* it. It does not notice when a function or a module constant the
kernel uses changes in *another* file: after an edit of ``layout.py`` (record slots)
or of ``control/laws.py`` (the input kernel), the compiled schemes would silently load code
built against the old layout. numba documents this limitation ("Cache invalidation fails to
recognize changes in functions defined in a different file").

:func:`check` fingerprints every ``.py`` file of the package (path, size and modification
time, so it costs one ``stat`` per file) and, when the fingerprint differs from the one stored
beside the cache, deletes the package's ``*.nbi``/``*.nbc`` files before any kernel is loaded.
The next call of each kernel recompiles it. An installed, unedited package never pays this.
It is hand-written because numba offers no cross-file invalidation.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ["check", "fingerprint", "STAMP"]

_ROOT = Path(__file__).resolve().parent
#: the file that holds the fingerprint of the sources the cache was built from
STAMP = _ROOT / "__pycache__" / "numba-sources.sha1"


def fingerprint(root: Path = _ROOT) -> str:
    """SHA-1 of (relative path, size, mtime in ns) of every ``.py`` file under ``root``."""
    h = hashlib.sha1()
    for p in sorted(root.rglob("*.py")):
        st = p.stat()
        h.update(f"{p.relative_to(root)}\0{st.st_size}\0{st.st_mtime_ns}\n".encode())
    return h.hexdigest()


def check(root: Path = _ROOT, stamp: Path | None = None) -> bool:
    """Delete the package's numba cache files if the sources changed since they were built.

    Parameters
    ----------
    root : Path
        The package folder (the default is singletrack's).
    stamp : Path, optional
        Where the fingerprint is kept (default :data:`STAMP` for the package).

    Returns
    -------
    bool
        True when cache files were deleted (or there was no fingerprint yet).
    """
    stamp = stamp or (root / "__pycache__" / STAMP.name)
    fp = fingerprint(root)
    try:
        if stamp.read_text() == fp:
            return False
    except OSError:
        pass
    for pattern in ("*.nbi", "*.nbc"):
        for f in root.rglob(pattern):
            try:
                f.unlink()
            except OSError:  # another process deleted it first, or a read-only install
                pass
    try:
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(fp)
        tmp.replace(stamp)
    except OSError:  # a read-only install: numba then caches in its user folder, keyed by its own rules
        pass
    return True
