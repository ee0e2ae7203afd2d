"""Import modules on a background thread while this one runs compiled code.

A command such as ``singletrack basin --models reduced`` spends about a second in one compiled
kernel that releases the GIL, and then imports the libraries that save and draw its result:
xarray (with pandas), netCDF4, and dask with distributed, which xarray's ``to_netcdf`` imports
to choose a write lock whenever they are installed, and matplotlib. Those imports cost about as
much as the integration. :func:`warm_imports` runs them on a daemon thread started just before
the kernel, so they overlap with it on a second core.

**Join the thread when the kernel returns**, before the caller runs anything else. An
``import`` statement of a module that the thread is still importing waits for it (the import
system's per-module lock), but code that reads ``sys.modules`` directly does not:
``matplotlib.use`` calls ``sys.modules["matplotlib.pyplot"].switch_backend`` and fails on a
half-imported pyplot. During the overlapped pass the caller's thread runs only the
package's own code, numpy and the kernel, none of which looks up those modules. A failed
import is ignored here and raised again, with its own traceback, where the module is
imported for real.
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
        The started thread: join it when the overlapped work ends (module docstring).
    """
    import sys

    todo = [n for n in dict.fromkeys(names) if n not in sys.modules]
    if not todo:
        return None
    t = threading.Thread(target=_load, args=(todo,), name="singletrack-warm-imports", daemon=True)
    t.start()
    return t
