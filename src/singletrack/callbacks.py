"""Python callables reachable from compiled kernels: an id ↔ callable registry.

A kernel cannot hold a Python object, so a user's friction law or pressure function, and the
exact steady force beyond a force table, are registered here and passed to the kernel as an
integer id; the kernel calls back through ``objmode`` (:mod:`singletrack.schemes._physics`,
:mod:`singletrack.tabulated`). This is a leaf: it loads no scheme and no physics.
"""

from __future__ import annotations

__all__ = ["CALLABLES", "register_callable", "release_callables"]

#: id -> callable, for the kernels' ``objmode`` calls
CALLABLES: dict[int, object] = {}
_NEXT = [1]


def register_callable(fn) -> int:
    """Register a Python callable for use in compiled kernels; returns its integer id."""
    i = _NEXT[0]
    _NEXT[0] += 1
    CALLABLES[i] = fn
    return i


def release_callables(ids) -> None:
    """Forget the callables of these ids (a finished run releases what it registered)."""
    for i in ids:
        CALLABLES.pop(int(i), None)
