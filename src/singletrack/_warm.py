"""Import modules on a background thread while this one runs compiled code.

A command such as ``singletrack basin --models reduced`` spends about a second in one compiled
kernel that releases the GIL, and then imports the libraries that save and draw its result:
xarray (with pandas), netCDF4, and dask with distributed, which xarray's ``to_netcdf`` imports
to choose a write lock whenever they are installed, and matplotlib. Those imports cost about as
much as the integration. :func:`warm_imports` runs them on a daemon thread started just before
the kernel, so they overlap with it on a second core; a later ``import`` of the same module in
the caller's thread waits for the thread's import to finish (the import system's per-module
lock) and then gets the module. Nothing else changes: a failed import is ignored here and
raised again, with its own traceback, where the module is imported for real.
"""

from __future__ import annotations

import importlib
import threading

__all__ = ["warm_imports", "OUTPUT_MODULES", "FIGURE_MODULES"]

#: what writing a result's netCDF file imports (xarray's writer imports dask and distributed)
OUTPUT_MODULES = ("xarray", "netCDF4", "dask", "distributed")
#: what drawing a figure imports
FIGURE_MODULES = ("matplotlib.pyplot",)


def _load(names) -> None:
    for name in names:
        try:
            importlib.import_module(name)
        except Exception:  # noqa: BLE001 - raised again where the module is imported for real
            pass


def warm_imports(names) -> threading.Thread | None:
    """Start a daemon thread that imports ``names`` in order; None when there is nothing to do.

    Parameters
    ----------
    names : iterable of str
        Module names; those already imported are skipped.

    Returns
    -------
    threading.Thread or None
        The started thread (joining it is optional).
    """
    import sys

    todo = [n for n in dict.fromkeys(names) if n not in sys.modules]
    if not todo:
        return None
    t = threading.Thread(target=_load, args=(todo,), name="singletrack-warm-imports", daemon=True)
    t.start()
    return t
