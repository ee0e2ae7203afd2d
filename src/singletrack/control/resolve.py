r"""The steering loop of a run, resolved in one place from a ``[controller]`` table and overrides.

The loop is the delayed, saturated state feedback ``eq:controlLwX``

.. math:: U(t) = \operatorname{sat}\bigl(U_{ol}(t) + F\,(X(t-\delta_U) - X^*)\bigr)

or the open loop (no F). :func:`resolve_loop` applies the one precedence rule used by
:func:`singletrack.simulation.simulate` and by ``singletrack spectrum``:

1. a given :class:`~singletrack.control.laws.StateFeedback` is used as it is;
2. ``open_loop`` ignores any gain of the table;
3. an explicit ``gain`` or ``poles`` (not both) replaces the table's;
4. else the table's ``gain`` or ``poles``; else the open loop.

Poles are turned into a gain by pole placement on the reduced model at the operating point
(:func:`singletrack.control.synthesis.design`, section ``sect:Controllllll``). The delay is the
explicit one, else the table's ``delay``; it acts only through the feedback, so the open loop
has δ_U = 0. The saturation and ``delay_initial`` come from the overrides or the table.

Validation of command-line options (their names in messages, the rule "the gain's second row
must be zero when vehicle.chi = 0" of :func:`singletrack.checks.check_gain`) stays with the
command that reads them; the values here are checked under their config key paths.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..checks import check_delay, check_gain, check_key
from ..errors import ConfigError
from ..reduced import reduce
from ..steady import equilibrium as solve_equilibrium
from .laws import StateFeedback
from .observer import observer_from_section
from .synthesis import design

__all__ = ["Loop", "resolve_loop", "resolve_observer"]


@dataclass(frozen=True, eq=False)
class Loop:
    """A resolved steering loop.

    Attributes
    ----------
    feedback : StateFeedback or None
        The delayed state feedback (None: open loop).
    saturation : float or None
        Steering limit |δ_i| ≤ saturation [rad] (None: no limit).
    source : str
        Where the gain came from: ``"open loop"``, ``"feedback"`` (a StateFeedback given),
        ``"gain"``, ``"poles"`` (explicit), ``"controller.gain"``, ``"controller.poles"`` (the table).
    """

    feedback: StateFeedback | None
    saturation: float | None
    source: str

    @property
    def closed(self) -> bool:
        """Whether a feedback acts."""
        return self.feedback is not None

    @property
    def gain(self) -> np.ndarray | None:
        """The gain F (2×2) [rad per (rad, rad/s)], or None in open loop."""
        return None if self.feedback is None else self.feedback.gain

    @property
    def delay(self) -> float:
        """The input delay δ_U [s] (0 in open loop)."""
        return 0.0 if self.feedback is None else self.feedback.delay


def resolve_loop(section: Mapping, model, *, feedback: StateFeedback | None = None, open_loop: bool = False,
                 gain=None, poles=None, delay=None, delay_initial=None, saturation=None, x_star=None,
                 equilibrium=None, u_star=None) -> Loop:
    """The steering loop from a ``[controller]`` table and explicit overrides (module docstring).

    Parameters
    ----------
    section : mapping
        A validated ``[controller]`` table with its defaults filled in
        (:func:`singletrack.config.default_sections`): ``delay``, ``saturation``,
        ``delay_initial``, and optionally ``gain`` or ``poles``.
    model : SingleTrack
        The model (for pole placement).
    feedback : StateFeedback, optional
        A complete feedback law: used as it is (its delay, x_star and delay_initial).
    open_loop : bool
        Ignore the table's gain or poles.
    gain : array (2, 2), optional
        Explicit gain F, rows δ1, δ2 [rad/rad, rad·s/rad].
    poles : sequence of 2, optional
        Explicit reduced closed-loop poles [1/s] (pole placement).
    delay : float, optional
        Input delay δ_U ≥ 0 [s].
    delay_initial : {"zero", "hold"}, optional
        Feedback before t = δ_U.
    saturation : float, "none" or None, optional
        Steering limit [rad]; ``"none"``, False or 0 mean no limit.
    x_star : array (2,), optional
        Target X* of the feedback [rad, rad/s] (default 0).
    equilibrium : Equilibrium, optional
        Operating point of the pole placement; default: the equilibrium of ``u_star``.
    u_star : array (2,), optional
        Operating input U* [rad] (default 0).

    Returns
    -------
    Loop

    Raises
    ------
    ConfigError
        Naming ``controller.*``: a bad delay, saturation or gain, both gain and poles, or a
        ``feedback`` that is not a StateFeedback.
    DesignError
        The poles cannot be placed.
    """
    d = float(section["delay"] if delay is None else delay)
    d = check_delay(d, "controller.delay")
    dinit = section["delay_initial"] if delay_initial is None else delay_initial
    sat = section["saturation"] if saturation is None else saturation
    if sat in ("none", False):
        sat = None
    if sat is not None:
        sat = check_key(sat, "controller.saturation")
    if feedback is not None:
        if not isinstance(feedback, StateFeedback):
            raise ConfigError("controller", feedback, "a singletrack.control.laws.StateFeedback")
        return Loop(feedback, sat, "feedback")
    if open_loop and (gain is not None or poles is not None):
        raise ConfigError("controller", {"open_loop": True, "gain": gain, "poles": poles},
                          "either the open loop or a gain / poles, not both")
    source = "gain" if gain is not None else "poles"
    if gain is None and poles is None and not open_loop:
        gain, poles = section.get("gain"), section.get("poles")
        source = "controller.gain" if gain is not None else "controller.poles"
    if gain is not None and poles is not None:
        raise ConfigError("controller.poles", poles, "either `gain` or `poles`, not both")
    if gain is None and poles is None:
        return Loop(None, sat, "open loop")
    if poles is not None:

        if equilibrium is None:

            equilibrium = solve_equilibrium(model, U=np.zeros(2) if u_star is None else u_star)
        F = design(reduce(model, equilibrium), poles).F
    else:
        F = check_gain(gain, "controller.gain", chi=model.params.vehicle.chi)
    xs = np.zeros(2) if x_star is None else x_star
    return Loop(StateFeedback(gain=F, delay=d, x_star=xs, delay_initial=dinit), sat, source)


def resolve_observer(section: Mapping, model, gain, *, open_loop: bool = False, equilibrium=None, u_star=None):
    r"""The observer of a run from an ``[observer]`` table (None when the table names no ``outputs``).

    The observer is designed on the reduced linearization at the operating point
    (:func:`singletrack.control.observer.design_observer`) and feeds the gain F:
    :math:`U = U^* + F\hat x(t - \delta_U)`. ``open_loop`` (``--open-loop``) ignores the table, as it
    ignores the controller's gain.

    Raises
    ------
    ConfigError
        ``observer.outputs`` given without a controller gain (an observer without a controller),
        or a bad ``[observer]`` value.
    DesignError
        An unobservable (pole placement) or undetectable (Kalman) output set, with the witness.
    """

    if not section or "outputs" not in section or open_loop:
        return None
    if gain is None:
        raise ConfigError("observer.outputs", list(section["outputs"]), "an observer together with a controller",
                          "An observer feeds its estimate to the state-feedback gain F: give [controller] gain or "
                          "poles (or --gain / --poles), or remove the [observer] outputs.")

    if equilibrium is None:

        equilibrium = solve_equilibrium(model, U=np.zeros(2) if u_star is None else u_star)
    return observer_from_section(section, model, reduce(model, equilibrium))
