"""Spectrum of the full linearized ODE-PDE (the room of ``eq:originalSystems`` linearized).

* :mod:`.chebyshev` — Chebyshev–Gauss–Lobatto nodes, differentiation and quadrature;
* :mod:`.characteristic` — the exact characteristic function χ(s) and tire transfer functions,
  Newton polishing (numpy reference and compiled twins);
* :mod:`.roots` — :func:`spectrum` (both routes, cross-checked), :func:`delay_margin`, the
  argument-principle root count and the chart cell.
"""

from __future__ import annotations

from .roots import (
                    VERDICTS,
                    DelayMargin,
                    SpectrumResult,
                    chart_cell,
                    chart_cells,
                    count_roots_right,
                    delay_margin,
                    spectrum,
                    verdict_of,
)

__all__ = ["spectrum", "SpectrumResult", "delay_margin", "DelayMargin", "count_roots_right", "chart_cell",
           "chart_cells", "VERDICTS", "verdict_of"]
