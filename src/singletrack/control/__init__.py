"""Control: the laws the driver applies (steering profiles, delayed state feedback) and gain synthesis.

* :mod:`.laws` — open-loop steering profiles and the delayed, saturated state-feedback law
  :math:`U = U^* + F(X(t-\\delta_U) - X^*)`, with their compiled evaluators;
* :mod:`.synthesis` — gain design on the reduced pair (Ã₁, G̃₁) (``sect:Controllllll``).
"""

from __future__ import annotations

from .synthesis import Design, controllability_rank, design

__all__ = ["Design", "design", "controllability_rank"]
