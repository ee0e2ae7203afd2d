"""Shared figure style."""

from __future__ import annotations


def style():
    """Select the Agg backend when no display is set and apply readable defaults."""
    import os

    import matplotlib

    if not os.environ.get("DISPLAY"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({
        "font.size": 11, "axes.titlesize": 12, "axes.labelsize": 11, "legend.fontsize": 10,
        "axes.grid": True, "grid.alpha": 0.3, "figure.constrained_layout.use": True,
        "savefig.dpi": 150,
    })
    return plt
