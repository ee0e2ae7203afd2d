"""Spectrum of the full linearized ODE-PDE (the room of ``eq:originalSystems`` linearized).

* :mod:`.chebyshev` — Chebyshev–Gauss–Lobatto nodes, differentiation and quadrature;
* :mod:`.characteristic` — the exact characteristic function χ(s) and tire transfer functions,
  Newton polishing (numpy reference and compiled twins);
* :mod:`.collocation` — route 1, Chebyshev collocation (one compiled matrix builder);
* :mod:`.argument` — the argument-principle root count (the certificate);
* :mod:`.roots` — :func:`spectrum` (both routes, cross-checked) and the chart cell;
* :mod:`.margin` — :func:`delay_margin`;
* :mod:`.verdicts` — the verdict table shared with the charts.
"""

from __future__ import annotations

from .argument import count_roots_right
from .margin import DelayMargin, delay_margin
from .roots import SpectrumResult, chart_cell, chart_cells, spectrum
from .verdicts import VERDICTS, verdict_of

__all__ = ["spectrum", "SpectrumResult", "delay_margin", "DelayMargin", "count_roots_right", "chart_cell",
           "chart_cells", "VERDICTS", "verdict_of"]
