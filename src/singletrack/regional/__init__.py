"""Beyond local stability: every equilibrium, branches, phase portraits and basins of attraction.

The modules:

* :mod:`.search` — :func:`equilibria`: every equilibrium at a constant steering, typed, with spectra;
* :mod:`.certificate` — certified sub-level sets of the linearization's Lyapunov function;
* :mod:`.attraction` — :func:`basin`: basins of attraction of the full and the reduced model on Dask,
  :func:`ray_threshold`: the critical scale k* along a ray of initial states;
* :mod:`.portrait` — :func:`phase_portrait`: trajectories of both models, equilibria, separatrices;
* :mod:`.continuation` — :func:`equilibrium_branches`: branches through folds (handling and
  bifurcation diagrams).
"""

from __future__ import annotations

from .attraction import BasinResult, basin, load_basin, parse_state_axis, ray_threshold
from .certificate import Certificate, certify
from .continuation import Branch, EquilibriumBranches, equilibrium_branches, load_branches
from .portrait import PhasePortrait, phase_portrait
from .search import TYPES, EquilibriumPoint, EquilibriumSet, equilibria, planar_type

__all__ = ["equilibria", "EquilibriumPoint", "EquilibriumSet", "TYPES", "planar_type", "basin", "BasinResult",
           "load_basin", "parse_state_axis", "ray_threshold", "Certificate", "certify",
           "phase_portrait", "PhasePortrait", "equilibrium_branches", "EquilibriumBranches", "Branch", "load_branches"]
