r"""Static tire loads from the mass and the axle distances, and the standard gravity they use.

A low module (numbers only, no model imports), so that the parameter presets of
:mod:`singletrack.params` can use it; :mod:`singletrack.calibration.physical` re-exports both names and
derives the formula in its docstring. The model's :math:`F_{zi}` is the load of *one* tire of axle
i (the axle force ``eq:Fi`` is twice the tire's):

.. math::

    F_{z1} = \frac{mg\,l_2}{2(l_1+l_2)}, \qquad F_{z2} = \frac{mg\,l_1}{2(l_1+l_2)} .
"""

from __future__ import annotations

__all__ = ["STANDARD_GRAVITY", "static_loads"]

#: Standard gravity g_n [m/s²] (ISO 80000-3): the default of ``vehicle.g`` for static loads.
STANDARD_GRAVITY = 9.80665


def static_loads(m: float, l1: float, l2: float, g: float = STANDARD_GRAVITY) -> tuple[float, float]:
    """Per-tire static loads (F_z1, F_z2) [N] from m [kg], l1, l2 [m] and g [m/s²] (module docstring)."""
    w = m * g / (2.0 * (l1 + l2))
    return w * l2, w * l1
