"""Figures from results. Plotting only draws; it computes nothing of its own (docs/architecture.md).

Every function returns a `matplotlib.figure.Figure`; the caller saves it. One module per kind of
result (``steady``, ``simulation``, ``spectrum``, ``chart``, …). Every figure follows one legend
rule before it is returned: [place_legends][singletrack.plotting.place_legends] puts each legend
where no data lies (inside when a corner is free, else outside the axes), and
[legend_overlaps][singletrack.plotting.legend_overlaps] is the check a test holds every figure to;
it also wraps a title that would reach beyond the figure's edge, and
[text_outside][singletrack.plotting.text_outside] is that rule's check.
[save_figure][singletrack.plotting.save_figure] saves a figure as ``savefig`` does, from the pixels of
that rule's draw where nothing changed since (a figure made at the file's resolution is drawn once).
"""

from ._style import legend_outside, legend_overlaps, place_legends, save_figure, style, text_outside
from .steady import plot_steady
from .tire import plot_tire_fit

__all__ = ["style", "place_legends", "legend_overlaps", "text_outside", "legend_outside", "save_figure", "plot_steady",
           "plot_tire_fit"]
