"""Stability verdicts and their integer codes: the one table that spectra, charts and files share.

The code of a verdict is its index in :data:`VERDICTS`; ``chart.nc`` stores these codes (as
``flag_values``/``flag_meanings``), so the order never changes.
"""

from __future__ import annotations

import math

__all__ = ["VERDICTS", "VERDICT_CODES", "verdict_of"]

#: Verdicts; a verdict's integer code is its index here.
VERDICTS = ("stable", "unstable", "marginal", "unresolved")
#: verdict → integer code
VERDICT_CODES = {v: i for i, v in enumerate(VERDICTS)}


def verdict_of(max_real: float, tol: float) -> str:
    """``stable`` if max Re λ < −tol, ``unstable`` if > tol, else ``marginal``; NaN → ``unresolved``."""
    if not math.isfinite(max_real):
        return "unresolved"
    if max_real < -tol:
        return "stable"
    if max_real > tol:
        return "unstable"
    return "marginal"
