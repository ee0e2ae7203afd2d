"""Registry of the tire carcass parametrizations (``Parametrization`` 1 and 2 of the paper).

:data:`CARCASSES` maps the config value of ``carcass`` to what it means; the parameter
objects (:class:`~singletrack.params.TireParams`), the config loader and its commented file
read it.
"""

from __future__ import annotations

__all__ = ["CARCASSES"]

#: carcass name -> description (Parametrization 1: rigid, ``Eq:PDEz``; 2: flexible, ``Eq:PDEzFlex``)
CARCASSES: dict[str, str] = {
    "rigid": "Parametrization 1 (Eq:PDEz): rigid carcass; Dahl, LuGre (σ1, σ2) and FrBD (g ≠ μ) damping",
    "flexible": "Parametrization 2 (Eq:PDEzFlex): flexible carcass with φ ∈ (0, 1], σ1 = σ2 = 0 and g = μ",
}
