"""Invalidate numba's on-disk cache of singletrack's kernels when a source they can depend on changes.

numba keys a cached kernel (``cache=True``: ``__pycache__/*.nbi`` index, ``*.nbc`` code) by the
source file that *defines* it. It does not notice when a function or a module constant the
kernel uses changes in *another* file: after an edit of ``layout.py`` (record slots)
or of ``control/laws.py`` (the input kernel), the compiled schemes would silently load code
built against the old layout. numba documents this limitation ("Cache invalidation fails to
recognize changes in functions defined in a different file").

:func:`check` fingerprints the ``.py`` files a kernel can depend on (path, size and modification
time, so it costs one ``stat`` per file) and, when the fingerprint differs from the one stored
beside the cache, deletes the package's ``*.nbi``/``*.nbc`` files before any kernel is loaded.
The next call of each kernel recompiles it. An installed, unedited package never pays this.
It is hand-written because numba offers no cross-file invalidation.

**Which files.** A module imports only its own room and the rooms below it
(:data:`singletrack.layers.ROOMS`, held by ``tests/test_layers.py``), so a kernel's code, and
every constant and function it compiles in, lies in a room at or below the room that defines it.
Every module that uses numba lies at or below :data:`KERNEL_TOP` (a test holds that too), so the
files of the rooms up to :data:`KERNEL_TOP` are all a kernel can depend on. An edit of the rooms
above (the CLI, the figures, the results, the regional and response analyses, the reproduction)
keeps the compiled kernels, which is most edits.

**When it runs.** Not at import: importing the package reads and writes nothing. Every module
that defines cached kernels imports this one, which registers a listener on numba's documented
event API (``numba.core.event``, event ``"numba:compiler_lock"``). numba takes its compiler lock
before it looks up a kernel in the on-disk cache, so the listener runs :func:`check` once, at the
first kernel load of the process, and is a no-op after that (:func:`ensure_fresh`). numba also
takes that lock once to build its CPU target context, at the first ``@njit`` decoration; this
module builds the context before it listens, so that only kernel loads are heard.
"""

from __future__ import annotations

import hashlib
import os
import threading
from pathlib import Path

from numba.core import event as _event

from .layers import ROOMS

__all__ = ["check", "fingerprint", "ensure_fresh", "kernel_rooms", "KERNEL_TOP", "STAMP"]

_ROOT = Path(__file__).resolve().parent
#: the file that holds the fingerprint of the sources the cache was built from
STAMP = _ROOT / "__pycache__" / "numba-sources.sha1"


#: the highest room that holds a module using numba (module docstring: the files fingerprinted)
KERNEL_TOP = "spectra"


def kernel_rooms() -> frozenset[str]:
    """The rooms a compiled kernel can depend on: :data:`KERNEL_TOP` and every room below it."""
    names = [r.name for r in ROOMS]
    return frozenset(names[: names.index(KERNEL_TOP) + 1])


def _room_of_file(rel: Path) -> str:
    """The room of a file by its path under the package (``schemes/upwind.py`` → ``schemes``)."""
    if len(rel.parts) > 1:
        return rel.parts[0]
    return "singletrack" if rel.stem == "__init__" else rel.stem


def fingerprint(root: Path = _ROOT, rooms=None) -> str:
    """SHA-1 of (relative path, size, mtime in ns) of the ``.py`` files under ``root``.

    Parameters
    ----------
    root : Path
    rooms : collection of str, optional
        Only the files of these rooms (the first part of the relative path, or a top-level
        module's name); None for every file.
    """
    h = hashlib.sha1()
    for p in sorted(root.rglob("*.py")):
        rel = p.relative_to(root)
        if rooms is not None and _room_of_file(rel) not in rooms:
            continue
        st = p.stat()
        h.update(f"{rel}\0{st.st_size}\0{st.st_mtime_ns}\n".encode())
    return h.hexdigest()


def check(root: Path = _ROOT, stamp: Path | None = None, rooms=None) -> bool:
    """Delete the package's numba cache files if the sources changed since they were built.

    Parameters
    ----------
    root : Path
        The package folder (the default is singletrack's).
    stamp : Path, optional
        Where the fingerprint is kept (default :data:`STAMP` for the package).
    rooms : collection of str, optional
        The rooms whose files are fingerprinted (:func:`fingerprint`); None for all.

    Returns
    -------
    bool
        True when cache files were deleted (or there was no fingerprint yet).
    """
    stamp = stamp or (root / "__pycache__" / STAMP.name)
    fp = fingerprint(root, rooms)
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


_state = {"done": False}
_lock = threading.Lock()


def ensure_fresh() -> None:
    """Run :func:`check` on the package once per process (later calls return at once)."""
    if _state["done"]:
        return
    with _lock:
        if not _state["done"]:
            check(rooms=kernel_rooms())
            _state["done"] = True


class _FirstKernelLoad(_event.Listener):
    """numba's compiler lock is taken before every cache look-up: check the cache the first time."""

    def on_start(self, event):
        ensure_fresh()

    def on_end(self, event):
        pass


def _arm() -> None:
    # numba builds its CPU target context under the compiler lock once, at the first @njit
    # decoration (an import); build it before listening, so that only kernel loads are heard
    try:
        from numba.core.registry import cpu_target

        cpu_target.target_context  # noqa: B018 - the property builds the context
    except (ImportError, AttributeError):  # another numba layout: the check then runs at that first decoration
        pass
    _event.register("numba:compiler_lock", _FirstKernelLoad())


_arm()
