"""Abstract scheme interface: a scheme turns each tire PDE into a semi-discrete system.

The driver (:func:`singletrack.simulation.simulate`) owns the time lattice, the inputs, the
delay history, the events (outputs, input discontinuities) and the saved results. A scheme

* declares what it is: ``name``, ``order`` (None for spectral), ``reference``;
* checks that it can run a problem and that the step is stable (:meth:`Scheme.check_step`),
  *before* the first step, raising :class:`~singletrack.errors.SchemeError` with the limit;
* proposes a lattice step for a requested accuracy (:meth:`Scheme.suggest_step`);
* builds a :class:`Stepper` that advances the state over lattice steps with compiled code.

Register a new scheme with :func:`singletrack.schemes.register`; the convergence tests are
parametrized over the registry, so a new scheme is tested the day it is registered.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

__all__ = ["Scheme", "Stepper", "Grid", "EV_OUTPUT", "EV_ZOUT", "EV_BREAK", "EV_SPLIT", "EV_JUMP"]

#: event flags (bit field) handled by the steppers
EV_OUTPUT = 1   #: record the time series
EV_ZOUT = 2     #: record the bristle profiles z(ξ, t)
EV_BREAK = 4    #: the input has a jump or a kink: step boundary, and a characteristic break
EV_JUMP = 8     #: the input jumps: the state derivative has left and right limits
EV_SPLIT = 16   #: a scheme-internal step boundary (e.g. a profile jump leaving the patch)


@dataclass(frozen=True)
class Grid:
    """The discretization a scheme chose: lattice step and per-axle spatial resolution."""

    dt: float
    cells: tuple[int, int]
    dxi: tuple[float, float]
    info: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"dt": self.dt, "cells": list(self.cells), "dxi": list(self.dxi), **self.info}


class Stepper(ABC):
    """Advance the coupled state over lattice steps ``[n0, n1)`` (compiled inner loop)."""

    @abstractmethod
    def advance(self, n0: int, n1: int, ev_t: np.ndarray, ev_f: np.ndarray) -> None: ...

    def close(self) -> None:
        """Release resources (registered callables)."""


class Scheme(ABC):
    """Base class of the PDE schemes. Subclasses are small final classes (STYLE.md)."""

    #: registry name
    name: ClassVar[str] = "abstract"
    #: convergence order in Δt at fixed ratios (None for spectral schemes)
    order: ClassVar[int | None] = None
    #: literature reference
    reference: ClassVar[str] = ""
    #: whether ``rtol`` sets the grid
    supports_rtol: ClassVar[bool] = False

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"

    @abstractmethod
    def grid(self, problem, dt: float | None, nxi: int, rtol: float | None) -> Grid:
        """Choose (or validate) the discretization; raise SchemeError before any step."""

    def extra_events(self, problem, grid: Grid) -> list[tuple[float, int]]:
        """Scheme-internal step boundaries (time, flag) the driver should add."""
        return []

    @abstractmethod
    def stepper(self, problem, grid: Grid, buffers) -> Stepper:
        """A stepper holding the semi-discrete state, initialized from ``problem``."""
