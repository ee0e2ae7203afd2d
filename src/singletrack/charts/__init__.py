"""Stability charts: a cell function mapped over a grid of two named parameters, serially or on Dask."""

from __future__ import annotations

from .sweep import (
                    CELL_RAISED,
                    CELL_UNREACHABLE,
                    VERDICTS,
                    Axis,
                    ChartError,
                    ChartResult,
                    ChartSpec,
                    cell_params,
                    chart_keys,
                    compute_chunk,
                    load_chart,
                    parse_axis,
                    stability_chart,
)

__all__ = ["Axis", "ChartError", "ChartResult", "ChartSpec", "VERDICTS", "CELL_RAISED", "CELL_UNREACHABLE",
           "parse_axis", "chart_keys", "stability_chart", "compute_chunk", "cell_params", "load_chart"]
