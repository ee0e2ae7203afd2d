"""Certified finite-order models of the exact linearized ODE-PDE (``docs/rational.md``).

* `.build` — `rational_model` and `RationalModel` (the result), direct terms,
  the Chebyshev state-space and balanced truncation compared with the fits;
* `.fit` — vector fitting and AAA in real form, least-squares residues, realizations;
* `.bound` — the certified error bound between samples (enclosures, disk arithmetic);
* `.pade` — the closed loop with delay: the rational model against a Padé approximation of
  the delay of the same order;
* `.figure` — the exact-against-rational figure.
"""

from __future__ import annotations

from .build import METHODS, RationalModel, rational_model

__all__ = ["rational_model", "RationalModel", "METHODS"]
