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

The result, a :class:`Loop`, is the one description of a loop in the package: the gain, the
delay, ``delay_initial`` and X* (its :class:`~singletrack.control.laws.StateFeedback`), the
saturation and U*. :meth:`Loop.of` builds one from values (the maneuvers' loop),
:meth:`Loop.law` is its steering (:func:`~singletrack.control.laws.feedback_law`) and
:meth:`Loop.reduced_field` its delay-free reduced vector field (:func:`~singletrack.reduced.reduced_rhs`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_delay, check_gain, check_key
from ..errors import ConfigError
from ..reduced import reduce, reduced_rhs
from ..steady import equilibrium as solve_equilibrium
from .laws import StateFeedback, feedback_law
from .lti import LTIController, load_controller, lti_controller
from .observer import observer_from_section
from .synthesis import design

__all__ = ["Loop", "resolve_loop", "resolve_observer", "loop_words", "describe_run", "observer_parts",
           "GAIN_SOURCES"]

#: who chose a loop's gain (``Loop.source``, the ``gain_source`` of its description), in words
GAIN_SOURCES = {"controller.gain": "the config's controller", "controller.poles": "the config's controller (poles)",
                "--gain": "the gain of --gain", "--poles": "the gain placing the poles of --poles",
                "gain": "the given gain", "poles": "the given poles", "feedback": "the given feedback",
                "design": "the designed gain", "controller.statespace": "the config's dynamic controller",
                "controller": "the given dynamic controller"}


def observer_parts(observer):
    """(method, outputs, eigenvalues) of an ObserverDesign or of its ``to_dict()`` (a run's
    resolved ``[observer]`` table)."""
    if isinstance(observer, Mapping):
        eig = [complex(*e) if isinstance(e, (list, tuple)) else complex(e) for e in observer.get("eigenvalues", [])]
        return observer.get("method", "?"), list(observer.get("outputs", [])), np.array(eig, dtype=complex)
    return observer.method, list(observer.outputs), np.asarray(observer.eigenvalues)


def describe_run(config: Mapping, gain_source: str | None = None) -> dict:
    """The description (:meth:`Loop.describe`) of the loop a run applied, read from its resolved
    config (``SimulationResult.config``): the ``[controller]`` table's gain or dynamic controller,
    delay and saturation; the open loop where the table holds neither. ``gain_source`` names who
    chose a gain where the caller knows better than the resolved table (``"controller.poles"``:
    the gain was placed from the config's poles)."""
    c = config.get("controller", {}) or {}
    sat = c.get("saturation")
    d = {"loop": "open", "gain": None, "delay": 0.0, "saturation": None if sat in (None, "none") else float(sat),
         "gain_source": None}
    if isinstance(c.get("statespace"), Mapping):
        d.update(loop="closed", gain=[[0.0, 0.0], [0.0, 0.0]], delay=float(c.get("delay", 0.0)),
                 gain_source="controller.statespace", controller=dict(c["statespace"]))
    elif c.get("gain") is not None:
        d.update(loop="closed", gain=c["gain"], delay=float(c.get("delay", 0.0)),
                 gain_source=gain_source or "controller.gain")
    return d


def loop_words(d: Mapping, observer=None) -> str:
    """A loop in words, the same in every command's text, JSON and figure title.

    ``"open loop"``, or ``"closed loop with the config's controller (F = [[…], […]], δ_U = 0.02 s)"``
    with the saturation and the observer where there are any.

    Parameters
    ----------
    d : Mapping
        A loop's description (:meth:`Loop.describe`: ``loop``, ``gain``, ``delay``,
        ``saturation``, ``gain_source`` and, for a dynamic controller, ``controller``).
    observer : ObserverDesign or dict, optional
        The observer whose estimate the feedback reads (or its ``to_dict()``).
    """
    sat = d.get("saturation")
    if d.get("loop") == "open" or (d.get("gain") is None and not d.get("controller")):
        return "open loop" + ("" if sat is None else f" (steering limit {float(sat):.4g} rad)")
    if d.get("controller"):
        k = d["controller"]
        parts = [f"K(s) of order {k['order']} from {', '.join(k['inputs'])} to {', '.join(k['outputs'])}"]
    else:
        F = np.asarray(d["gain"], dtype=float)
        parts = ["F = [" + ",".join("[" + ",".join(f"{v + 0.0:.4g}" for v in row) + "]" for row in F) + "]"]
    parts.append(f"δ_U = {float(d.get('delay') or 0.0):.4g} s")
    if sat is not None:
        parts.append(f"|δ| ≤ {float(sat):.4g} rad")
    if observer is not None:
        method, outputs, eigs = observer_parts(observer)
        poles = ", ".join(f"{e.real + 0.0:.4g}" + (f"{e.imag:+.4g}j" if e.imag else "")
                          for e in sorted(eigs, key=lambda e: (-e.real, -e.imag)))
        parts.append(f"{method} observer of {', '.join(outputs)} (poles {poles} 1/s)")
    src = d.get("gain_source")
    who = GAIN_SOURCES.get(src, src) if src else "a dynamic controller" if d.get("controller") else "a state feedback"
    return f"closed loop with {who} ({', '.join(parts)})"


@dataclass(frozen=True, eq=False)
class Loop:
    r"""The steering loop :math:`U = \operatorname{sat}(U^* + F(X(t-\delta_U) - X^*))`, or the open loop.

    The one object that describes a loop. Its parts: the feedback
    (:class:`~singletrack.control.laws.StateFeedback`: the gain F, the delay δ_U, the target X* and
    ``delay_initial``), the saturation and the operating input U*.
    :func:`resolve_loop` makes it from a ``[controller]`` table, :meth:`of` from values; its law
    is :func:`~singletrack.control.laws.feedback_law` (:meth:`law`) and its delay-free reduced
    vector field :func:`~singletrack.reduced.reduced_rhs` under that law (:meth:`reduced_field`).

    Attributes
    ----------
    feedback : StateFeedback or None
        The delayed state feedback (None: open loop).
    saturation : float or None
        Steering limit |δ_i| ≤ saturation [rad] (None: no limit).
    source : str
        Where the gain came from: ``"open loop"``, ``"feedback"`` (a StateFeedback given),
        ``"gain"``, ``"poles"`` (explicit), ``"controller.gain"``, ``"controller.poles"`` (the table).
    u_star : ndarray (2,)
        The operating input U* [rad] (the constant open-loop steering; default 0).

    Raises
    ------
    ConfigError
        A ``feedback`` that is not a StateFeedback, a saturation outside (0, π/2] rad, or a
        ``u_star`` that is not two finite numbers.
    """

    feedback: StateFeedback | None = None
    saturation: float | None = None
    source: str = "open loop"
    u_star: np.ndarray = field(default_factory=lambda: np.zeros(2))
    dynamic: LTIController | None = None

    def __post_init__(self):
        if self.feedback is not None and not isinstance(self.feedback, StateFeedback):
            raise ConfigError("controller", self.feedback, "a singletrack.control.laws.StateFeedback")
        if self.dynamic is not None:
            if not isinstance(self.dynamic, LTIController):
                raise ConfigError("controller.statespace", type(self.dynamic).__name__,
                                  "a singletrack.control.lti.LTIController")
            if self.feedback is None or np.any(self.feedback.gain != 0):
                raise ConfigError("controller.statespace", self.dynamic.source,
                                  "a dynamic controller whose feedback carries only the delay (a zero gain)")
        if self.saturation is not None:
            object.__setattr__(self, "saturation", check_key(self.saturation, "controller.saturation"))
        us = np.asarray(self.u_star, dtype=float)
        if us.shape != (2,) or not np.all(np.isfinite(us)):
            raise ConfigError("u_star", us.tolist(), "two finite steering angles [delta1*, delta2*] in rad")
        object.__setattr__(self, "u_star", us)

    @classmethod
    def of(cls, gain=None, delay: float = 0.0, saturation=None, source: str | None = None, *, x_star=None,
           delay_initial: str = "zero", u_star=None) -> "Loop":
        """The loop of given values (no table, no pole placement): open when ``gain`` is None.

        Parameters
        ----------
        gain : array (2, 2), optional
            F [rad/rad, rad·s/rad]; None: open loop (``delay`` is then ignored, δ_U = 0).
        delay : float
            δ_U ≥ 0 [s].
        saturation : float or None
            Steering limit [rad].
        source : str, optional
            Where F comes from (default ``"gain"``, or ``"open loop"``).
        x_star : array (2,), optional
            Target X* (default 0).
        delay_initial : {"zero", "hold"}
            Feedback before t = δ_U.
        u_star : array (2,), optional
            Operating input U* [rad] (default 0).
        """
        us = np.zeros(2) if u_star is None else u_star
        if gain is None:
            return cls(None, saturation, "open loop" if source is None else source, us)
        fb = StateFeedback(gain=gain, delay=delay, x_star=np.zeros(2) if x_star is None else x_star,
                           delay_initial=delay_initial)
        return cls(fb, saturation, "gain" if source is None else source, us)

    @property
    def closed(self) -> bool:
        """Whether a feedback acts."""
        return self.feedback is not None

    @property
    def gain(self) -> np.ndarray | None:
        """The gain F (2×2) [rad per (rad, rad/s)], or None in open loop and with a dynamic controller."""
        return None if self.feedback is None or self.dynamic is not None else self.feedback.gain

    @property
    def delay(self) -> float:
        """The input delay δ_U [s] (0 in open loop)."""
        return 0.0 if self.feedback is None else self.feedback.delay

    @property
    def delay_initial(self) -> str:
        """The feedback before t = δ_U: ``"zero"`` or ``"hold"`` (``"zero"`` in open loop)."""
        return "zero" if self.feedback is None else self.feedback.delay_initial

    @property
    def x_star(self) -> np.ndarray:
        """The feedback's target X* [rad, rad/s] (0 in open loop)."""
        return np.zeros(2) if self.feedback is None else self.feedback.x_star

    def law(self, X, u_star=None) -> np.ndarray:
        """The steering sat(U* + F(X − X*)) at the states X (..., 2) the feedback reads
        (:func:`~singletrack.control.laws.feedback_law`); ``u_star`` replaces the loop's U*
        (an open-loop steering U_ol)."""
        if self.dynamic is not None:
            raise ConfigError("controller.statespace", self.dynamic.source,
                              "a state feedback: a dynamic controller's steering depends on its own states")
        return feedback_law(self.u_star if u_star is None else u_star, self.gain, X, self.x_star, self.saturation)

    def initial_input(self, u_ol, x0) -> np.ndarray:
        """The steering U(0+) from the open-loop steering ``u_ol`` = U_ol(0) and the initial state
        ``x0``: the law at X0 where the feedback acts at t = 0 (no delay, or ``delay_initial =
        "hold"``), else sat(U_ol(0)) (a zero feedback before δ_U), as the compiled driver applies it."""
        fb = self.feedback
        if self.dynamic is not None:  # its command starts from x_K = 0 and reads y: at t = 0 not known here
            return feedback_law(u_ol, None, x0, self.x_star, self.saturation)
        acts = fb is not None and (fb.delay == 0 or fb.delay_initial == "hold")
        return feedback_law(u_ol, fb.gain if acts else None, x0, self.x_star, self.saturation)

    def reduced_field(self, model, X, u_star=None, *, force: str = "table") -> np.ndarray:
        """The delay-free reduced vector field of the loop at the states X (..., 2):
        :func:`~singletrack.reduced.reduced_rhs` under :meth:`law` (``force``: ``"table"`` or ``"exact"``)."""
        return reduced_rhs(model, X, self.law(X, u_star), force=force)

    def text(self, observer=None) -> str:
        """The loop in words (:func:`loop_words` of :meth:`describe`), with ``observer``'s where
        the feedback reads an estimate."""
        return loop_words(self.describe(), observer)

    def describe(self) -> dict:
        """``loop`` ("open"/"closed"), ``gain``, ``delay``, ``saturation``, ``gain_source``."""
        d = {"loop": "closed" if self.closed else "open", "gain": None if self.gain is None else self.gain.tolist(),
             "delay": self.delay, "saturation": self.saturation, "gain_source": self.source}
        if self.dynamic is not None:
            d["controller"] = self.dynamic.describe()
        return d

    @classmethod
    def of_controller(cls, controller, delay: float = 0.0, saturation=None, source: str = "controller", *,
                      x_star=None, delay_initial: str = "zero", u_star=None) -> "Loop":
        """The loop of a dynamic controller (an LTIController or a python-control StateSpace) with delay δ_U.

        ``delay_initial`` must be ``"zero"``: the command starts from x_K = 0 and acts once the
        controller's first sample is taken (there is no held state to feed back before δ_U).
        """
        if delay_initial == "hold":
            raise ConfigError("controller.delay_initial", "hold", "'zero' with a dynamic controller",
                              "Its command starts from x_K = 0 and acts once its first sample is taken.")
        K = lti_controller(controller, path="controller.statespace")
        fb = StateFeedback(gain=np.zeros((2, 2)), delay=delay, x_star=np.zeros(2) if x_star is None else x_star,
                           delay_initial=delay_initial)
        return cls(fb, saturation, source, np.zeros(2) if u_star is None else u_star, dynamic=K)


def resolve_loop(section: Mapping, model, *, feedback: StateFeedback | None = None, open_loop: bool = False,
                 gain=None, poles=None, delay=None, delay_initial=None, saturation=None, x_star=None,
                 equilibrium=None, u_star=None, controller=None, dynamic: bool = False) -> Loop:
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
    controller : LTIController or control.StateSpace, optional
        An explicit dynamic controller (it replaces the table's gain, poles or ``statespace``).
    dynamic : bool
        Whether the caller's analysis takes a dynamic controller (``[controller] statespace`` or
        ``controller``); False refuses one with a ConfigError that says where it acts.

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
    us = np.zeros(2) if u_star is None else u_star
    if feedback is not None:
        if not isinstance(feedback, StateFeedback):
            raise ConfigError("controller", feedback, "a singletrack.control.laws.StateFeedback")
        return Loop(feedback, sat, "feedback", us)
    if open_loop and (gain is not None or poles is not None or controller is not None):
        raise ConfigError("controller", {"open_loop": True, "gain": gain, "poles": poles},
                          "either the open loop or a gain / poles / controller, not both")
    if controller is not None and (gain is not None or poles is not None):
        raise ConfigError("controller", "a dynamic controller with a gain or poles",
                          "either a state-feedback gain / poles or a dynamic controller, not both")
    source = "gain" if gain is not None else "poles" if poles is not None else "controller"
    if gain is None and poles is None and controller is None and not open_loop:
        gain, poles, ss = section.get("gain"), section.get("poles"), section.get("statespace")
        source = "controller.gain" if gain is not None else "controller.poles"
        if ss is not None:
            if gain is not None or poles is not None:
                raise ConfigError("controller.statespace", ss, "either `statespace` or `gain` / `poles`, not both")
            controller, source = load_controller(ss), "controller.statespace"
    if controller is not None:
        if not dynamic:
            raise ConfigError("controller.statespace", getattr(controller, "source", type(controller).__name__),
                              "a state-feedback gain or poles here: a dynamic controller acts in the spectrum, "
                              "the delay margin, the frequency response and the simulation",
                              "Run `singletrack spectrum`, `frequency` or `simulate` with it, or give --open-loop / "
                              "a gain for this command.")
        K = lti_controller(controller, path="controller.statespace").check_for(model.params.vehicle.chi)
        xs = np.zeros(2) if x_star is None else x_star
        return Loop.of_controller(K, d, sat, source, x_star=xs, delay_initial=dinit, u_star=us)
    if gain is not None and poles is not None:
        raise ConfigError("controller.poles", poles, "either `gain` or `poles`, not both")
    if gain is None and poles is None:
        return Loop(None, sat, "open loop", us)
    if poles is not None:

        if equilibrium is None:

            equilibrium = solve_equilibrium(model, U=np.zeros(2) if u_star is None else u_star)
        F = design(reduce(model, equilibrium), poles).F
    else:
        F = check_gain(gain, "controller.gain", chi=model.params.vehicle.chi)
    xs = np.zeros(2) if x_star is None else x_star
    return Loop(StateFeedback(gain=F, delay=d, x_star=xs, delay_initial=dinit), sat, source, us)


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
