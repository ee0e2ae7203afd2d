r"""Measured outputs and observers designed on the reduced linearization (output feedback).

A production car measures the yaw rate r (gyro) and the lateral acceleration
:math:`a_y = v_x(\dot\beta + r) = -(F_{y1} + F_{y2})/m` (accelerometer; ``eq:rigid`` in our sign
convention), not the sideslip angle β. About an equilibrium, the reduced model
(``eq:X_deltaRed0``, ``eq:A1tilde``) gives the steady forces :math:`\delta F = \tilde C(\alpha^*)\,
\delta\alpha`, :math:`\delta\alpha = A_2\,\delta X + G_2\,\delta U`, so the outputs are

.. math::

    \delta y = C_y\,\delta X + D_y\,\delta U, \qquad
    C_{a_y} = -\tfrac1m\mathbf 1^\top\tilde C A_2, \quad D_{a_y} = -\tfrac1m\mathbf 1^\top\tilde C G_2,
    \qquad C_r = (0, 1), \quad D_r = 0,

and β itself (an optical or GNSS sideslip sensor of a test vehicle) is :math:`C_\beta = (1, 0)`.
The lateral acceleration has a direct feedthrough :math:`D_{a_y}` from the steering.

The observer of the reduced model, run on the applied (delayed) input u,

.. math::

    \dot{\hat x} = \tilde A_1\hat x + \tilde G_1 u + L\,(y - C_y\hat x - D_y u), \qquad
    u(t) = F\,\hat x(t - \delta_U),

(deviations from :math:`X^*, U^*`) has the error dynamics :math:`\dot e = (\tilde A_1 - LC_y)e` on
the reduced model: the separation principle predicts the closed-loop poles
:math:`\operatorname{eig}(\tilde A_1 + \tilde G_1F) \cup \operatorname{eig}(\tilde A_1 - LC_y)`. On
the full ODE-PDE the tire lag couples the two (``singletrack.spectra.observed``).

Gains:

* **pole placement** with one output: the gain is unique, computed by Ackermann's formula
  (python-control ``acker`` on the dual pair); with two outputs the gain is not unique and
  python-control's ``place`` (the Kautsky–Nichols robust assignment of
  :func:`scipy.signal.place_poles`) picks one;
* **Kalman** (steady-state Kalman–Bucy filter): python-control ``lqe(A, G, C, QN, RN)`` with
  G = I, :math:`Q_N = \operatorname{diag}(q_\beta, q_r)` (process-noise intensities) and
  :math:`R_N = \operatorname{diag}(n_y)` (measurement-noise intensities).

Detectability (and, for pole placement, observability) is checked by the PBH test: a mode λ of
:math:`\tilde A_1` is unobservable when :math:`[\lambda I - \tilde A_1;\ C_y]` loses rank; the
witness is λ with its eigenvector v (:math:`C_yv = 0`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..checks import RANGES
from ..errors import ConfigError, DesignError
from ..protocol import Result

__all__ = ["OUTPUTS", "ObserverDesign", "Detectability", "output_matrices", "output_split", "check_detectability",
           "design_observer", "observer_from_section", "check_outputs"]

#: Measured outputs: name → (description, unit). β is a test-vehicle sensor (optical / GNSS).
OUTPUTS = {
    "r": ("yaw rate (gyro)", "rad/s"),
    "ay": ("lateral acceleration a_y = v_x (β' + r) = −(F_y1 + F_y2)/m (accelerometer)", "m/s^2"),
    "beta": ("sideslip angle (optical or GNSS sensor of a test vehicle)", "rad"),
}

#: relative singular value below which the PBH matrix counts as rank deficient
_PBH_TOL = 1e-9


def check_outputs(outputs, path: str = "observer.outputs") -> tuple[str, ...]:
    """A non-empty list of distinct output names from :data:`OUTPUTS`, else :class:`ConfigError`."""
    allowed = ", ".join(repr(k) for k in OUTPUTS)
    if isinstance(outputs, str):
        outputs = [outputs]
    if not isinstance(outputs, (list, tuple)) or not (1 <= len(outputs) <= 2):
        raise ConfigError(path, outputs, f"a list of one or two output names from {allowed}",
                          'A car measures the yaw rate and the lateral acceleration: outputs = ["r", "ay"].')
    for i, o in enumerate(outputs):
        if o not in OUTPUTS:
            import difflib

            near = difflib.get_close_matches(str(o), list(OUTPUTS), n=1)
            raise ConfigError(f"{path}[{i}]", o, f"one of {allowed}",
                              f"Did you mean {near[0]!r}?" if near else "")
    if len(set(outputs)) != len(outputs):
        raise ConfigError(path, list(outputs), "distinct output names")
    return tuple(outputs)


def output_matrices(model, red, outputs) -> tuple[np.ndarray, np.ndarray]:
    r"""(C_y, D_y) of the measured outputs on the reduced linearization (module docstring).

    Parameters
    ----------
    model : SingleTrack
        For m, A₂, G₂.
    red : ReducedModel
        For :math:`\tilde C(\alpha^*)`.
    outputs : sequence of str
        Names from :data:`OUTPUTS`.

    Returns
    -------
    C : ndarray (ny, 2), D : ndarray (ny, 2)
        Units: rad, rad/s or m/s² per (rad, rad/s) and per rad of steering.
    """
    CX, CF = output_split(outputs, model.params.vehicle.m)
    # the reduced model's forces are the steady ones, δF = C̃ (A2 δX + G2 δU)
    CFd = CF @ np.diag(np.asarray(red.C, dtype=float))
    return CX + CFd @ np.asarray(model.A2, dtype=float), CFd @ np.asarray(model.G2, dtype=float)


def output_split(outputs, mass: float) -> tuple[np.ndarray, np.ndarray]:
    r"""(C_X, C_F) of the measured outputs: y = C_X X + C_F F_y, the one definition of each output.

    ``beta`` and ``r`` are states; ``ay`` = −(F_y1 + F_y2)/m (module docstring). The reduced
    model (:func:`output_matrices`) substitutes its steady forces for F_y, the full model's
    spectrum (:mod:`singletrack.spectra.observed`) its bristle forces.

    Parameters
    ----------
    outputs : sequence of str
        Names from :data:`OUTPUTS`.
    mass : float
        Vehicle mass m [kg].

    Returns
    -------
    C_X : ndarray (ny, 2), C_F : ndarray (ny, 2)
    """
    rows = {"beta": ([1.0, 0.0], [0.0, 0.0]), "r": ([0.0, 1.0], [0.0, 0.0]),
            "ay": ([0.0, 0.0], [-1.0 / mass, -1.0 / mass])}
    pairs = [rows[o] for o in check_outputs(outputs)]
    return np.array([p[0] for p in pairs], dtype=float), np.array([p[1] for p in pairs], dtype=float)


@dataclass(frozen=True)
class Detectability:
    """PBH test of (A, C) with its witnesses.

    Attributes
    ----------
    observable, detectable : bool
    modes : list of dict
        Per eigenvalue λ of A: ``eigenvalue`` [re, im], ``pbh_sigma_min`` (smallest singular value
        of [λI − A; C] relative to ‖[A; C]‖), ``observable`` and, when unobservable, the
        ``eigenvector`` v with C v ≈ 0 (the witness).
    """

    observable: bool
    detectable: bool
    modes: list

    def witness(self) -> str:
        """The unobservable modes in words (empty when observable)."""
        bad = [m for m in self.modes if not m["observable"]]
        return "; ".join(f"mode λ = {complex(*m['eigenvalue']):.6g} with eigenvector "
                         f"{np.round(np.array(m['eigenvector_real']), 6).tolist()} is not seen by the outputs "
                         f"(PBH σ_min = {m['pbh_sigma_min']:.2e})" for m in bad)

    def to_dict(self) -> dict:
        return {"observable": self.observable, "detectable": self.detectable, "modes": self.modes}


def check_detectability(A, C, tol: float = _PBH_TOL) -> Detectability:
    r"""PBH observability and detectability test of (A, C), with the unobservable modes as witness.

    A mode λ is unobservable when :math:`\sigma_{min}([\lambda I - A;\ C]) \le`
    ``tol`` :math:`\cdot\|[A; C]\|`; (A, C) is detectable when every unobservable mode has
    Re λ < 0.
    """
    A = np.asarray(A, dtype=float)
    C = np.atleast_2d(np.asarray(C, dtype=float))
    n = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(np.vstack([A, C]), 2)))
    lam, V = np.linalg.eig(A)
    modes = []
    for k in range(n):
        M = np.vstack([lam[k] * np.eye(n) - A, C])
        s = np.linalg.svd(M, compute_uv=False)
        smin = float(s[-1]) / scale
        obs = smin > tol
        v = V[:, k] / np.linalg.norm(V[:, k])
        modes.append({"eigenvalue": [float(lam[k].real), float(lam[k].imag)], "pbh_sigma_min": smin,
                      "observable": bool(obs), "eigenvector_real": [float(x) for x in v.real],
                      "eigenvector_imag": [float(x) for x in v.imag]})
    observable = all(m["observable"] for m in modes)
    detectable = all(m["observable"] or m["eigenvalue"][0] < 0 for m in modes)
    return Detectability(observable, detectable, modes)


@dataclass(frozen=True)
class ObserverDesign(Result):
    r"""An observer :math:`\dot{\hat x} = A\hat x + Bu + L(y - C\hat x - Du)` of the reduced model.

    Attributes
    ----------
    L : ndarray (2, ny)
        Observer gain [per output unit].
    A, B, C, D : ndarray
        The reduced model it was designed on: :math:`\tilde A_1` (2×2), :math:`\tilde G_1` (2×2),
        :math:`C_y`, :math:`D_y` (ny×2).
    outputs : tuple of str
    eigenvalues : ndarray complex
        :math:`\operatorname{eig}(\tilde A_1 - LC_y)` [1/s].
    method : str
        ``"ackermann"``, ``"place"`` (python-control, two outputs) or ``"kalman"`` (python-control lqe, G = I).
    detectability : Detectability
    covariance : ndarray or None
        Kalman: the steady error covariance P.
    process_noise, measurement_noise : tuple or None
        Kalman intensities.
    status, message
        0 and "ok" for a design (a design that cannot be made raises :class:`DesignError`).
    sim : dict
        Options of the sampled observer of a simulation (noise, bias, sample rate, seed, initial).
    """

    L: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    outputs: tuple
    eigenvalues: np.ndarray
    method: str
    detectability: Detectability
    covariance: np.ndarray | None = None
    poles: tuple | None = None
    process_noise: tuple | None = None
    measurement_noise: tuple | None = None
    sim: dict = field(default_factory=dict)

    @property
    def error_matrix(self) -> np.ndarray:
        r""":math:`\tilde A_1 - LC_y`: the reduced estimation-error dynamics."""
        return self.A - self.L @ self.C

    def _payload(self) -> dict:
        return {
            "outputs": list(self.outputs), "method": self.method, "L": self.L, "C": self.C, "D": self.D,
            "eigenvalues": np.asarray(sorted(self.eigenvalues, key=lambda e: (-e.real, -e.imag)), dtype=complex),
            "poles": self.poles, "process_noise": self.process_noise, "measurement_noise": self.measurement_noise,
            "covariance": self.covariance,
            "detectability": self.detectability.to_dict(), "status": self.status, "message": self.message,
        }


def _noise(v, n, key):
    rng = RANGES[key]
    if not isinstance(v, (list, tuple, np.ndarray)) or len(v) != n:
        raise ConfigError(key, v if not isinstance(v, np.ndarray) else v.tolist(),
                          f"a list of {n} intensities, each {rng.text()}")
    return tuple(rng.check(x, f"{key}[{i}]") for i, x in enumerate(v))


def _poles(v, key="observer.poles"):
    rng = RANGES[key]
    if not isinstance(v, (list, tuple, np.ndarray)) or len(v) != 2:
        raise ConfigError(key, v if not isinstance(v, np.ndarray) else v.tolist(),
                          f"a list of two observer poles [p1, p2], each {rng.text()}",
                          "The reduced model has two states (β, r): an observer has two poles.")
    return tuple(rng.check(x, f"{key}[{i}]") for i, x in enumerate(v))


def design_observer(model, red, outputs, *, poles=None, process_noise=None, measurement_noise=None,
                    sim: Mapping | None = None) -> ObserverDesign:
    r"""Design an observer of the reduced linearization (module docstring).

    Parameters
    ----------
    model : SingleTrack
    red : ReducedModel
        The reduced linearization at the operating point (``eq:A1tilde``).
    outputs : sequence of str
        Measured outputs, a subset of :data:`OUTPUTS` (``"r"``, ``"ay"``, ``"beta"``).
    poles : sequence of 2 floats, optional
        Observer poles :math:`\operatorname{eig}(\tilde A_1 - LC_y)` [1/s] (pole placement).
    process_noise : sequence of 2 floats, optional
        Kalman: intensities :math:`(q_\beta, q_r)` of white noise on β', r' [rad²/s, rad²/s³].
    measurement_noise : sequence of ny floats, optional
        Kalman: intensities of white noise on each output [output unit² · s].
    sim : mapping, optional
        Simulation options carried with the design (sensor noise, bias, rate, seed, initial
        estimate), see ``[observer]``.

    Raises
    ------
    ConfigError
        Unknown outputs, poles of the wrong count or with Re ≥ 0, negative noise intensities,
        both poles and noise intensities, neither.
    DesignError
        An unobservable output set (pole placement) or an undetectable one (Kalman), with the
        PBH witness.
    """
    outputs = check_outputs(outputs)
    A, B = np.asarray(red.A, dtype=float), np.asarray(red.G, dtype=float)
    C, D = output_matrices(model, red, outputs)
    det = check_detectability(A, C)
    kalman = process_noise is not None or measurement_noise is not None
    if poles is not None and kalman:
        raise ConfigError("observer.poles", list(poles), "either `poles` (pole placement) or "
                          "`process_noise` and `measurement_noise` (Kalman), not both")
    if poles is None and not kalman:
        raise ConfigError("observer", {"outputs": list(outputs)},
                          "`poles` = [p1, p2] (pole placement) or `process_noise` = [q_beta, q_r] and "
                          "`measurement_noise` (Kalman)")
    names = ", ".join(outputs)
    P = None
    if poles is not None:
        pl = _poles(poles)
        if not det.observable:
            raise DesignError(f"observer poles cannot be placed with outputs [{names}]: (Ã1, C_y) is not "
                              f"observable: {det.witness()}. Measure another output (e.g. \"r\").")
        import control

        if len(outputs) == 1:
            L = np.asarray(control.acker(A.T, C.T, list(pl))).T
            method = "ackermann"
        else:
            if pl[0] == pl[1]:
                raise ConfigError("observer.poles", list(pl), "two distinct poles with two outputs",
                                  "python-control's place (Kautsky–Nichols) needs distinct poles; "
                                  "separate them slightly.")
            L = np.asarray(control.place(A.T, C.T, list(pl))).T
            method = "place"
    else:
        if process_noise is None or measurement_noise is None:
            missing = "process_noise" if process_noise is None else "measurement_noise"
            raise ConfigError(f"observer.{missing}", None, "both `process_noise` and `measurement_noise` "
                              "for a Kalman observer")
        q = _noise(process_noise, 2, "observer.process_noise")
        rn = _noise(measurement_noise, len(outputs), "observer.measurement_noise")
        if any(x == 0 for x in rn):
            raise ConfigError("observer.measurement_noise", list(rn), "intensities > 0",
                              "A Kalman filter needs every measurement noisy (R > 0).")
        if not det.detectable:
            raise DesignError(f"no Kalman observer with outputs [{names}]: (Ã1, C_y) is not detectable: "
                              f"{det.witness()} and it is not stable.")
        import control

        try:
            L, P, _ = control.lqe(A, np.eye(2), C, np.diag(q), np.diag(rn))
        except Exception as e:  # python-control raises several types (ControlArgument, LinAlgError, ValueError)
            raise DesignError(f"the Kalman gain could not be computed for outputs [{names}], "
                              f"process_noise {list(q)}, measurement_noise {list(rn)}: {e}") from None
        L, P = np.asarray(L, dtype=float), np.asarray(P, dtype=float)
        method = "kalman"
        pl = None
    L = np.asarray(L, dtype=float).reshape(2, len(outputs))
    eig = np.linalg.eigvals(A - L @ C)
    status, msg = 0, f"{method} observer on outputs [{names}]"
    if np.any(eig.real >= 0):  # pragma: no cover - placement and lqe return stable observers
        status, msg = -1, f"the observer is not stable: eig(Ã1 − L C_y) = {eig.tolist()}"
    return ObserverDesign(L=L, A=A, B=B, C=C, D=D, outputs=outputs, eigenvalues=eig, method=method,
                          detectability=det, covariance=P, poles=pl,
                          process_noise=None if pl is not None else q,
                          measurement_noise=None if pl is not None else rn, status=status, message=msg,
                          sim=dict(sim or {}))


def observer_from_section(section: Mapping, model, red) -> ObserverDesign | None:
    """The observer of a validated ``[observer]`` table (None when it names no ``outputs``)."""
    if not section or "outputs" not in section:
        return None
    sim = {k: section[k] for k in ("noise", "bias", "sample_rate", "seed", "initial") if k in section}
    ny = len(check_outputs(section["outputs"]))
    for k in ("noise", "bias"):
        if k in sim and len(sim[k]) != ny:
            raise ConfigError(f"observer.{k}", sim[k], f"one value per output ({ny}: {list(section['outputs'])})")
    return design_observer(model, red, section["outputs"], poles=section.get("poles"),
                           process_noise=section.get("process_noise"),
                           measurement_noise=section.get("measurement_noise"), sim=sim)

