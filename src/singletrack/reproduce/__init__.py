"""End-to-end reproduction of the paper: cached stages, figures and the report."""

from __future__ import annotations

from .stages import PAPER_VALUES, STAGES, Reproduction, reproduce

__all__ = ["reproduce", "Reproduction", "PAPER_VALUES", "STAGES"]
