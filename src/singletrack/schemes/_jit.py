"""The numba decorator of the schemes' top-level run kernels (the one place ``_nrt`` is written).

The run kernels (:func:`singletrack.schemes.characteristics.moc_run`,
:func:`singletrack.schemes.upwind.upwind_run`) are compiled without NRT reference counting:
``perf`` showed 70 % of their time in ``NRT_incref``/``NRT_decref`` with it (``docs/schemes.md``,
benchmarks). Without NRT a kernel cannot allocate, so the steppers allocate every scratch array
and pass it in.

``_nrt`` is a private numba option. ``tests/test_jit.py`` compiles a small function with
:func:`run_kernel` and checks that it runs, that its code calls no ``NRT_*`` function, and that
an allocating function is refused, so a numba release that drops or ignores the option fails
loudly instead of silently making the kernels several times slower.
"""

from __future__ import annotations

from numba import njit

from .. import jitcache  # noqa: F401 - the cache check runs before this room's kernels load

__all__ = ["JIT_OPTIONS", "NO_NRT", "run_kernel"]

#: options of every compiled function of the schemes
JIT_OPTIONS = {"cache": True, "error_model": "numpy"}
#: the private numba option that compiles without NRT reference counting
NO_NRT = {"_nrt": False}


def run_kernel(fn=None, **options):
    """``numba.njit`` with :data:`JIT_OPTIONS` and without NRT (:data:`NO_NRT`).

    Parameters
    ----------
    fn : callable, optional
        The function to compile; without it, returns the decorator.
    **options
        Overrides of :data:`JIT_OPTIONS` (e.g. ``cache=False`` in tests).
    """
    opts = {**JIT_OPTIONS, **options, **NO_NRT}
    if fn is None:
        return njit(**opts)
    return njit(**opts)(fn)
