"""End-to-end reproduction of the paper: cached stages and figures (``stages``), and the report
that puts the paper's numbers beside ours and explains each difference (``report``)."""

from __future__ import annotations

from .report import PAPER_VALUES
from .stages import STAGES, Reproduction, reproduce

__all__ = ["reproduce", "Reproduction", "PAPER_VALUES", "STAGES"]
