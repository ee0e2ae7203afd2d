r"""Any LTI output-feedback controller :math:`\delta U = K(s)\,\delta y` around the model.

A dynamic controller of order :math:`n_K` reads measured outputs y (any of β, r and
:math:`a_y`, :data:`singletrack.control.observer.OUTPUTS`) and commands the steering (δ1, and
δ2 where χ = 1), in deviations from the equilibrium :math:`(X^*, U^*, y^*)`:

.. math::

    \dot x_K = A_Kx_K + B_K\,(y - y^*), \qquad
    v = C_Kx_K + D_K\,(y - y^*), \qquad
    U(t) = \operatorname{sat}\bigl(U_{ol}(t) + v(t - \delta_U)\bigr),

the command delayed by the loop's input delay δ_U (``controller.delay``), as the state feedback
``eq:controlLwX`` is. The sign is the user's: :math:`U = K(s)y` (positive feedback as written),
so a design of python-control's ``lqr``/``lqe``, whose law is :math:`u = -K\hat x`, gives
:math:`C_K = -K`.

A controller comes from a python-control ``StateSpace`` (its ``input_labels`` and
``output_labels`` name the channels when they are output and steering names), from four
matrices, or from a file (:func:`load_controller`): ``.npz`` (loaded with
``allow_pickle=False``) or ``.mat``, with the real arrays ``A``, ``B``, ``C``, ``D`` and the
string arrays ``inputs`` (the outputs it reads) and ``outputs`` (the steering channels it
drives), the layout ``singletrack rational`` writes. ``[controller] statespace = "K.npz"``
names such a file in a config; it is a partner of ``gain`` and ``poles``.

The observer-based compensator of :mod:`singletrack.control.observer`,
:math:`\dot{\hat x} = (\tilde A_1 - LC_y)\hat x + (\tilde G_1 - LD_y)u + Ly`, :math:`u = F\hat x`, is
the controller :math:`A_K = \tilde A_1 - LC_y + (\tilde G_1 - LD_y)F`, :math:`B_K = L`,
:math:`C_K = F`, :math:`D_K = 0` (:func:`observer_compensator`). Without delay its loop is the
observer route's; with a delay the two differ: the observer route feeds its observer the
*applied* (delayed) steering, a controller the command it computes.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from .observer import OUTPUTS

__all__ = ["LTIController", "STEERING", "lti_controller", "load_controller", "observer_compensator",
           "write_statespace"]

#: the steering channels a controller can drive
STEERING = ("delta1", "delta2")
#: the largest controller order accepted (the exact loop's matrices grow with it)
MAX_ORDER = 200


def _names(v, allowed, path: str, what: str) -> tuple[str, ...]:
    if isinstance(v, str):
        v = [v]
    try:
        names = [str(x).strip() for x in np.asarray(v, dtype=object).ravel()]
    except Exception:  # noqa: BLE001 - anything that is not a list of names
        names = None
    words = ", ".join(repr(a) for a in allowed)
    if not names:
        raise ConfigError(path, v if names is None else list(v), f"a non-empty list of {what} from {words}")
    for i, n in enumerate(names):
        if n not in allowed:
            near = difflib.get_close_matches(n, list(allowed), n=1)
            raise ConfigError(f"{path}[{i}]", n, f"one of {words} ({what})",
                              f"Did you mean {near[0]!r}?" if near else "")
    if len(set(names)) != len(names):
        raise ConfigError(path, names, f"distinct {what}")
    return tuple(names)


@dataclass(frozen=True, eq=False)
class LTIController:
    r"""A dynamic output-feedback controller (module docstring), in deviations, all steering rows.

    Attributes
    ----------
    A : ndarray (n_K, n_K)
    B : ndarray (n_K, n_y)
        Per measured output of :attr:`inputs` [state unit per output unit].
    C : ndarray (2, n_K)
        Rows δ1, δ2 [rad per state unit]; a channel the controller does not drive is a zero row.
    D : ndarray (2, n_y)
        Direct feedthrough [rad per output unit].
    inputs : tuple of str
        The measured outputs it reads (β [rad], r [rad/s], a_y [m/s²]).
    outputs : tuple of str
        The steering channels it drives (``delta1``, ``delta2``).
    source : str
        Where it came from (a file path, ``"StateSpace"``, ``"matrices"``, ``"observer"``).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple
    outputs: tuple
    source: str = "matrices"

    @property
    def order(self) -> int:
        """:math:`n_K`, the number of controller states."""
        return int(self.A.shape[0])

    @property
    def channels(self) -> tuple[int, ...]:
        """The indices (0: δ1, 1: δ2) of the steering channels it drives."""
        return tuple(STEERING.index(o) for o in self.outputs)

    @property
    def poles(self) -> np.ndarray:
        """The controller's own poles eig(A_K) [1/s]."""
        return np.linalg.eigvals(self.A) if self.order else np.zeros(0, complex)

    def statespace(self):
        """The controller as a python-control ``StateSpace`` (its channels named)."""
        import control

        ch = list(self.channels)
        return control.ss(self.A, self.B, self.C[ch], self.D[ch], inputs=list(self.inputs),
                          outputs=list(self.outputs))

    def check_for(self, chi: int, path: str = "controller.statespace") -> "LTIController":
        """Itself, or ConfigError when it drives δ2 on a car without rear steering (χ = 0)."""
        if chi == 0 and "delta2" in self.outputs and np.any(self.C[1] != 0) | np.any(self.D[1] != 0):
            raise ConfigError(path, self.source, "a controller of δ1 only: this car has no rear steering "
                              "(vehicle.chi = 0)", "Drop the 'delta2' output, or set vehicle.chi = 1.")
        return self

    def describe(self) -> dict:
        """``order``, ``inputs``, ``outputs``, ``poles`` ([re, im] pairs), ``source``."""
        return {"order": self.order, "inputs": list(self.inputs), "outputs": list(self.outputs),
                "poles": [[float(p.real), float(p.imag)] for p in self.poles], "source": self.source}

    def to_dict(self) -> dict:
        d = self.describe()
        ch = list(self.channels)
        d.update({"A": self.A.tolist(), "B": self.B.tolist(), "C": self.C[ch].tolist(), "D": self.D[ch].tolist()})
        return d

    def save(self, path) -> Path:
        """``A, B, C, D`` (the driven rows) and ``inputs``, ``outputs`` in a ``.npz`` or ``.mat``
        file (:func:`write_statespace`; another suffix: ``.npz`` appended)."""
        ch = list(self.channels)
        return write_statespace(path, self.A, self.B, self.C[ch], self.D[ch], self.inputs, self.outputs)


def write_statespace(path, A, B, C, D, inputs, outputs, **extra) -> Path:
    """The state-space file of the package: real ``A, B, C, D``, string ``inputs`` and ``outputs``
    (and the numbers of ``extra``), as ``.mat`` (MATLAB's ``ss(A, B, C, D)``) or ``.npz`` (no pickle:
    :func:`load_controller` reads it back with ``allow_pickle=False``) by the suffix of ``path``.

    Returns the path written (``.npz`` appended to another suffix).
    """
    p = Path(path)
    if p.suffix.lower() == ".mat":
        import scipy.io

        scipy.io.savemat(p, {"A": A, "B": B, "C": C, "D": D, "inputs": np.array(inputs, dtype=object),
                             "outputs": np.array(outputs, dtype=object), **extra})
        return p
    np.savez(p, A=A, B=B, C=C, D=D, inputs=np.array(inputs, dtype=str), outputs=np.array(outputs, dtype=str),
             **{k: np.float64(v) for k, v in extra.items()})
    return p if p.suffix == ".npz" else p.with_name(p.name + ".npz")


def lti_controller(K=None, *, A=None, B=None, C=None, D=None, inputs=None, outputs=None,
                   path: str = "controller", source: str | None = None) -> LTIController:
    r"""An :class:`LTIController` from a python-control ``StateSpace``, an LTIController, or matrices.

    Parameters
    ----------
    K : control.StateSpace or LTIController, optional
        A ``StateSpace``'s labels name its channels when ``inputs``/``outputs`` are not given
        and its labels are output names (``beta``, ``r``, ``ay``) and steering names.
    A, B, C, D : array_like, optional
        The matrices, when no ``K`` (``A`` may be empty: a static output feedback D).
    inputs : sequence of str
        The measured outputs it reads, in the order of B's and D's columns.
    outputs : sequence of str, optional
        The steering channels in the order of C's and D's rows (default ``("delta1",)`` for one
        row, ``("delta1", "delta2")`` for two).
    path : str
        The key path named in errors.

    Raises
    ------
    ConfigError
        Naming ``path``: shapes that do not match each other or the ``inputs``/``outputs``
        names, values that are not finite, unknown or repeated names, an order above 200.
    """
    if isinstance(K, LTIController):
        return K
    if K is not None:
        if not all(hasattr(K, a) for a in ("A", "B", "C", "D")):
            raise ConfigError(path, type(K).__name__, "a python-control StateSpace, an LTIController, "
                              "or the matrices A, B, C, D with inputs and outputs")
        if getattr(K, "dt", 0) not in (0, None):
            raise ConfigError(path, f"a discrete-time system (dt = {K.dt})", "a continuous-time StateSpace (dt = 0)",
                              "Convert it with control.d2c, or design in continuous time.")
        A, B, C, D = K.A, K.B, K.C, K.D
        labels_in = list(getattr(K, "input_labels", []) or [])
        labels_out = list(getattr(K, "output_labels", []) or [])
        if inputs is None and labels_in and all(x in OUTPUTS for x in labels_in):
            inputs = labels_in
        if outputs is None and labels_out and all(x in STEERING for x in labels_out):
            outputs = labels_out
        source = source or "StateSpace"
    mats = {}
    for name, M in (("A", A), ("B", B), ("C", C), ("D", D)):
        try:
            arr = np.asarray(M if M is not None else np.zeros((0, 0)), dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"{path}.{name}", M, "a real matrix") from None
        if arr.ndim == 0:
            arr = arr.reshape(1, 1)
        if arr.ndim == 1:
            arr = arr.reshape(1, -1) if name in ("C", "D") else arr.reshape(-1, 1)
        if arr.ndim != 2:
            raise ConfigError(f"{path}.{name}", list(arr.shape), "a 2-D matrix")
        if not np.all(np.isfinite(arr)):
            raise ConfigError(f"{path}.{name}", "a non-finite entry", "finite real numbers")
        mats[name] = arr
    A, B, C, D = mats["A"], mats["B"], mats["C"], mats["D"]
    if inputs is None:
        raise ConfigError(f"{path}.inputs", None, "the measured outputs the controller reads, from "
                          + ", ".join(repr(k) for k in OUTPUTS),
                          "Name them, e.g. inputs = ['r', 'ay'] (StateSpace labels with these names work too).")
    ins = _names(inputs, tuple(OUTPUTS), f"{path}.inputs", "measured outputs")
    ny = len(ins)
    nu = D.shape[0] if D.size else (C.shape[0] if C.size else 1)
    outs = _names(outputs if outputs is not None else STEERING[:max(1, min(2, nu))], STEERING, f"{path}.outputs",
                  "steering channels")
    nu = len(outs)
    nk = A.shape[0] if A.size else 0
    if A.size and A.shape[0] != A.shape[1]:
        raise ConfigError(f"{path}.A", list(A.shape), "a square matrix (order × order)")
    if nk > MAX_ORDER:
        raise ConfigError(f"{path}.A", nk, f"a controller order ≤ {MAX_ORDER}",
                          "Reduce it first (balanced truncation: control.balred).")
    want = {"B": (nk, ny), "C": (nu, nk), "D": (nu, ny)}
    for name, shape in want.items():
        arr = mats[name]
        if arr.size == 0 and 0 in shape:
            mats[name] = np.zeros(shape)
            continue
        if name == "D" and arr.size == 0:
            mats[name] = np.zeros(shape)
            continue
        if arr.shape != shape:
            raise ConfigError(f"{path}.{name}", list(arr.shape),
                              f"shape {list(shape)}: order {nk}, {ny} input(s) {list(ins)}, {nu} output(s) "
                              f"{list(outs)}", "The matrices' dimensions must match the inputs and outputs names.")
    B, C, D = mats["B"], mats["C"], mats["D"]
    Cf, Df = np.zeros((2, nk)), np.zeros((2, ny))
    for j, o in enumerate(outs):
        Cf[STEERING.index(o)] = C[j]
        Df[STEERING.index(o)] = D[j]
    A = A.reshape(nk, nk)
    for arr in (A, B, Cf, Df):
        arr.setflags(write=False)
    return LTIController(A=A, B=B.reshape(nk, ny), C=Cf, D=Df, inputs=ins, outputs=outs,
                         source=source or "matrices")


def _strings(v) -> list[str]:
    """Names from an .npz string array or a .mat char / cell array."""
    a = np.asarray(v)
    if a.dtype == object:
        return [str(np.asarray(x).ravel()[0]) if np.asarray(x).size else "" for x in a.ravel()]
    if a.dtype.kind == "U" and a.ndim == 2 and a.shape[0] >= 1:  # a MATLAB char matrix: one name per row
        return ["".join(row).strip() for row in a]
    return [str(x).strip() for x in a.ravel()]


def load_controller(path, *, key: str = "controller.statespace") -> LTIController:
    """An :class:`LTIController` from a ``.npz`` (no pickle) or ``.mat`` file (module docstring).

    Raises
    ------
    ConfigError
        Naming ``key``: a missing or unreadable file, a missing array, or matrices whose
        dimensions do not match the ``inputs``/``outputs`` names.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(key, str(path), "an existing .npz or .mat file with A, B, C, D, inputs, outputs")
    data: dict = {}
    try:
        if p.suffix.lower() == ".mat":
            import scipy.io

            raw = scipy.io.loadmat(p)
            data = {k: v for k, v in raw.items() if not k.startswith("__")}
        else:
            with np.load(p, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as e:
        raise ConfigError(key, str(path), "a readable .npz (no pickled objects) or .mat file",
                          str(e).splitlines()[0] if str(e) else "") from None
    missing = [k for k in ("A", "B", "C", "D", "inputs", "outputs") if k not in data]
    if missing:
        raise ConfigError(key, str(path), "a file with the arrays A, B, C, D, inputs, outputs",
                          "Missing: " + ", ".join(missing) + ".")
    return lti_controller(A=data["A"], B=data["B"], C=data["C"], D=data["D"], inputs=_strings(data["inputs"]),
                          outputs=_strings(data["outputs"]), path=key, source=str(path))


def observer_compensator(design, gain) -> LTIController:
    r"""The observer-based compensator of an observer design and a gain F, as an :class:`LTIController`.

    :math:`A_K = \tilde A_1 - LC_y + (\tilde G_1 - LD_y)F`, :math:`B_K = L`, :math:`C_K = F`,
    :math:`D_K = 0` (module docstring).
    """
    F = np.asarray(gain, dtype=float)
    Ao = design.A - design.L @ design.C
    Bo = design.B - design.L @ design.D
    return lti_controller(A=Ao + Bo @ F, B=design.L, C=F, D=np.zeros((2, len(design.outputs))),
                          inputs=design.outputs, outputs=STEERING, source="observer")
