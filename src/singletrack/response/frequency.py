r"""Exact frequency response of the full linearized ODE-PDE (``docs/handling.md``).

About an equilibrium :math:`(X^*, U^*, \alpha^*)` the linearized model of
:mod:`singletrack.linearization` reads, in the Laplace domain with zero initial data,

.. math::

    s\hat X = A_1\hat X + G_1\hat F, \qquad \hat F = H(s)\,\hat\alpha, \qquad
    \hat\alpha = M(s)\hat X + G_2\hat U_{ol}, \qquad M(s) = K_x + K_d e^{-s\delta_U},

with :math:`H(s) = \operatorname{diag}(H_1, H_2)` the exact tire transfer functions of
:func:`singletrack.spectra.characteristic.transfer_function` (:math:`H_i(0) = \tilde C_i(\alpha^*)`,
``eq:matrixCorn``) and :math:`K_x, K_d` the loop of ``eq:controlLwX`` (open loop: :math:`K_x = A_2`,
:math:`K_d = 0`). The open-loop steering :math:`U_{ol}` enters the slip angles without the delay
(the delay acts on the fed-back state). Hence

.. math::

    \hat X = T(s)^{-1} G_1 H(s) G_2\,\hat U_{ol}, \qquad T(s) = sI - A_1 - G_1H(s)M(s),

:math:`\hat F = H(s)(M\hat X + G_2\hat U_{ol})` and the lateral acceleration
:math:`a_y = v_x(\dot\beta + r) = -(F_{y1} + F_{y2})/m` (``eq:rigid``). :math:`\det T = \Delta(s)` is the
characteristic function whose zeros the spectrum computes. The **reduced** response (τ_z → 0,
``eq:X_deltaRed0``) replaces :math:`H(s)` by :math:`\tilde C(\alpha^*)`, with the same loop.

**With an observer** (``docs/observer.md``) the feedback reads the estimate,
:math:`U = U_{ol} + F\hat x(t - \delta_U)`, and the observer sees the applied steering and the
exact output :math:`y = C_X X + C_F F_y` (:func:`singletrack.control.observer.output_split`):

.. math::

    \begin{pmatrix} sI - A_1 & -G_1 & 0 \\ -HA_2 & I & -HG_2K \\
    -LC_X & -LC_F & sI - (\tilde A_1 - LC_y) - (\tilde G_1 - LD_y)K \end{pmatrix}
    \begin{pmatrix}\hat X \\ \hat F \\ \hat{\hat x}\end{pmatrix}
    = \begin{pmatrix} 0 \\ HG_2 \\ \tilde G_1 - LD_y \end{pmatrix}\hat U_{ol},
    \qquad K = Fe^{-s\delta_U},

the matrix of :mod:`singletrack.spectra.observed` (route 2), whose determinant the spectrum of the
observer-based loop zeroes. For the reduced model the estimation error is not excited by the
steering, so its response equals the state feedback's (the separation principle).

Every evaluation is a closed form (uniform pressure) or a Gauss–Legendre quadrature to round-off,
vectorized over the frequencies: 10⁴ frequencies take milliseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_delay, check_gain
from ..errors import ConfigError
from ..linearization import linearize
from ..model import SingleTrack
from ..params import Params
from ..protocol import ATTR_VERSION, GriddedResult, json_attr, open_dataset, read_json_attr
from ..spectra.characteristic import transfer_function
from ..spectra.dynamic import dynamic_loop
from ..spectra.observed import observed_loop
from ..spectra.variants import tire_variant, variant_transfer_function
from ..steady import Equilibrium
from ..version import __version__

__all__ = ["FrequencyResponse", "frequency_response", "OUTPUTS", "evaluate_response", "default_omega",
           "check_omega", "read_netcdf"]

#: output name -> (unit per rad of steering, long name)
OUTPUTS = {
    "beta": ("rad/rad", "sideslip angle β per steering angle"),
    "r": ("1/s", "yaw rate r per steering angle [(rad/s)/rad]"),
    "ay": ("m/s^2/rad", "lateral acceleration a_y = v_x(β' + r) per steering angle"),
    "Fy1": ("N/rad", "front axle force F_y1 per steering angle"),
    "Fy2": ("N/rad", "rear axle force F_y2 per steering angle"),
}

#: the input channels: front steering δ1, and δ2 where χ = 1
INPUTS = ("delta1", "delta2")


def default_omega(n: int = 400, slowest: float | None = None) -> np.ndarray:
    """Logarithmic grid of ``n`` points from 0.01 to 100 Hz, in rad/s (the CLI's default).

    With ``slowest``, the modulus of the loop's slowest pole [rad/s], the grid starts two decades
    below it when that is below 0.01 Hz (a first-order lag is then 0.6° from its steady phase at
    the left edge).
    """
    lo = 0.01
    if slowest is not None and math.isfinite(slowest) and slowest > 0:
        lo = min(lo, slowest / (2.0 * math.pi) / 100.0)
    return 2.0 * math.pi * np.geomspace(lo, 100.0, int(n))


def check_omega(omega, path: str = "omega") -> np.ndarray:
    """Angular frequencies: a non-empty 1-D array of finite numbers > 0 [rad/s]."""
    try:
        w = np.atleast_1d(np.asarray(omega, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError(path, omega, "finite angular frequencies ω > 0 [rad/s]") from None
    if w.ndim != 1 or w.size == 0:
        raise ConfigError(path, np.asarray(omega).tolist(), "a non-empty list of angular frequencies ω > 0 [rad/s]")
    bad = ~np.isfinite(w) | (w <= 0)
    if np.any(bad):
        raise ConfigError(path, float(w[np.argmax(bad)]), "finite angular frequencies ω > 0 [rad/s]",
                          "The response at ω = 0 is the steady-state gain (see the metrics); negative "
                          "frequencies are the complex conjugates of positive ones.")
    return w


def evaluate_response(lin, s, *, reduced: bool = False, observer=None, tire="exact",
                      controller=None) -> dict[str, np.ndarray]:
    r"""Transfer functions of every output at the Laplace variables ``s`` (module docstring).

    Parameters
    ----------
    lin : LinearizedSystem
        From :func:`singletrack.linearization.linearize` (open or closed loop, with delay).
    s : array_like complex
        Laplace variables (s = iω for the frequency response; s = 0 gives the steady gains).
    reduced : bool
        Use the quasi-static tire :math:`H = \tilde C(\alpha^*)` (τ_z → 0).
    observer : ObserverDesign, optional
        The feedback reads this observer's estimate (module docstring); ``lin`` must hold the gain.
    tire : str or TireVariant
        The tire dynamics of the response when not ``reduced``: a name of
        `singletrack.spectra.variants.TIRE_VARIANTS` (``exact``, ``relaxation``, ``steady``).
    controller : LTIController or control.StateSpace, optional
        A dynamic output-feedback controller with the input delay ``lin.delay``
        (`singletrack.spectra.dynamic.DynamicLoop.response`); ``lin`` is then the open loop.

    Returns
    -------
    dict
        ``{output: array (2, len(s))}``: row j is the response to input channel j (δ1, δ2).
    """

    s = np.atleast_1d(np.asarray(s, dtype=complex))
    if reduced:
        H = [np.full(s.shape, complex(ax.C)) for ax in lin.axles]
    elif tire != "exact":
        H = [variant_transfer_function(ax, s, tire) for ax in lin.axles]
    else:
        H = [transfer_function(ax, s) for ax in lin.axles]
    if observer is not None:
        return _observed_response(lin, s, H, observer)
    if controller is not None:
        X, F = dynamic_loop(lin, controller, lin.delay).response(s, H)
        return _outputs(lin, s, X, F)
    z = np.exp(-s * lin.delay) if lin.delayed else np.zeros_like(s)
    Kx, Kd, A1, G1, G2 = lin.Kx, lin.Kd, lin.A1, lin.G1, lin.G2
    n = s.size
    M = Kx[None, :, :] + Kd[None, :, :] * z[:, None, None]                      # (n, 2, 2)
    Hd = np.zeros((n, 2, 2), dtype=complex)
    Hd[:, 0, 0], Hd[:, 1, 1] = H
    GH = G1[None, :, :] @ Hd                                                     # (n, 2, 2)
    T = s[:, None, None] * np.eye(2)[None] - A1[None] - GH @ M
    rhs = GH @ G2[None]                                                          # (n, 2, 2) columns: inputs
    with np.errstate(all="ignore"):
        X = np.linalg.solve(T, rhs)                                              # (n, 2 states, 2 inputs)
    alpha = M @ X + G2[None]
    F = Hd @ alpha                                                               # (n, 2 axles, 2 inputs)
    vx = lin.model.params.vehicle.vx
    out = {
        "beta": X[:, 0, :].T,
        "r": X[:, 1, :].T,
        "ay": (vx * (s[:, None] * X[:, 0, :] + X[:, 1, :])).T,
        "Fy1": F[:, 0, :].T,
        "Fy2": F[:, 1, :].T,
    }
    return out  # a_y = -(F1 + F2)/m as well (eq:rigid; the tests check the identity)


def _outputs(lin, s, X, F) -> dict[str, np.ndarray]:
    """The outputs of the states X and forces F (n, 2, inputs) at s: ``{output: (inputs, n)}``."""
    vx = lin.model.params.vehicle.vx
    return {"beta": X[:, 0, :].T, "r": X[:, 1, :].T, "ay": (vx * (s[:, None] * X[:, 0, :] + X[:, 1, :])).T,
            "Fy1": F[:, 0, :].T, "Fy2": F[:, 1, :].T}


def _observed_response(lin, s, H, ob) -> dict[str, np.ndarray]:
    """The responses of the observer-based loop (module docstring), H the per-axle tire transfer functions.

    The matrix is the one whose determinant the observer loop's spectrum zeroes
    (`singletrack.spectra.observed.ObservedLoop.system_matrix`), with each force row divided by D_i.
    """
    loop = observed_loop(lin, ob)                      # the checks of an observer and its gain
    one = np.ones_like(s)
    M, c = loop.system_matrix(s, (one, one), H)
    Hd = np.zeros((s.size, 2, 2), dtype=complex)
    Hd[:, 0, 0], Hd[:, 1, 1] = H
    rhs = np.zeros((s.size, 6, 2), dtype=complex)
    rhs[:, 2:4, :] = Hd @ lin.G2
    rhs[:, 4:6, :] = ob.B - ob.L @ ob.D
    rhs[:, 2:4, :] /= c[:, None]
    with np.errstate(all="ignore"):
        sol = np.linalg.solve(M, rhs)                                            # (n, 6, 2 inputs)
    return _outputs(lin, s, sol[:, 0:2, :], sol[:, 2:4, :] * c[None, :, None])


@dataclass(frozen=True)
class FrequencyResponse(GriddedResult):
    """The exact frequency response of the full model and of the reduced one.

    Attributes
    ----------
    omega : ndarray (n,)
        Angular frequencies ω [rad/s] (f = ω/2π [Hz] is :attr:`frequency`).
    full, reduced : dict
        ``{output: complex array (k, n)}``: the full ODE-PDE (exact tire transfer functions) and the
        reduced model (τ_z → 0, :math:`\\tilde C(\\alpha^*)`), per input channel (row 0: δ1; row 1: δ2
        where χ = 1) and frequency. Units per rad of road-wheel steering (:data:`OUTPUTS`).
    outputs : tuple of str
    inputs : tuple of str
        ``("delta1",)`` or ``("delta1", "delta2")`` (χ = 1).
    steady_full, steady_reduced : dict
        ``{output: complex array (k,)}``: the responses at ω = 0 (steady-state gains; equal for
        the two models since :math:`H(0) = \\tilde C`).
    gain, delay : ndarray or None, float
        The loop (None: open loop) [rad per (rad, rad/s)], [s].
    equilibrium : Equilibrium
    vx, tau_z : float
        [m/s], [s].
    status : int
        0 success; -1 a non-finite value (a pole of the loop on the imaginary axis: the values there
        are NaN and the others are kept).
    message : str
    linearization : LinearizedSystem or None
        The loop it was computed on (:meth:`evaluate` needs it; None for a loaded result).
    observer : ObserverDesign or None
        The observer whose estimate the feedback reads (None: the state itself). The file of
        :meth:`save` records its outputs (attribute ``observer_outputs``); a loaded result has none.
    tire : str
        The tire dynamics of ``full`` (`singletrack.spectra.variants.TIRE_VARIANTS`; default ``exact``).
    controller : LTIController or None
        The dynamic output-feedback controller of the loop (None: the gain, or the open loop);
        the file records its description (attribute ``controller``), a loaded result has none.
    """

    omega: np.ndarray
    full: dict
    reduced: dict
    outputs: tuple
    inputs: tuple
    steady_full: dict
    steady_reduced: dict
    gain: np.ndarray | None
    delay: float
    equilibrium: object = field(repr=False)
    vx: float = 0.0
    tau_z: float = 0.0
    linearization: object = field(default=None, repr=False, compare=False)
    observer: object = field(default=None, repr=False, compare=False)
    tire: str = "exact"
    controller: object = field(default=None, repr=False, compare=False)

    @property
    def observer_outputs(self) -> list | None:
        """The observer's measured outputs, None without an observer."""
        return None if self.observer is None else list(self.observer.outputs)

    @property
    def loop(self) -> str:
        """``"open"``, or ``"closed"`` (a gain or a dynamic controller)."""
        return "open" if self.gain is None and self.controller is None else "closed"

    @property
    def frequency(self) -> np.ndarray:
        """f = ω/2π [Hz]."""
        return self.omega / (2.0 * math.pi)

    def response(self, output: str = "r", model: str = "full", input: str = "delta1") -> np.ndarray:
        """One complex response over ω: ``model`` is "full" or "reduced"."""
        if output not in self.outputs:
            raise ConfigError("output", output, "one of " + ", ".join(repr(o) for o in self.outputs))
        if input not in self.inputs:
            raise ConfigError("input", input, "one of " + ", ".join(repr(i) for i in self.inputs))
        d = {"full": self.full, "reduced": self.reduced}.get(model)
        if d is None:
            raise ConfigError("model", model, "'full' or 'reduced'")
        return d[output][self.inputs.index(input)]

    def evaluate(self, omega, *, reduced: bool = False) -> dict[str, np.ndarray]:
        """The responses at other frequencies ω [rad/s] (same loop and equilibrium)."""
        if self.linearization is None:
            raise ConfigError("linearization", None, "the linearized loop of the response",
                              "A response read from a file has none: compute it with frequency_response().")
        w = check_omega(omega)
        return evaluate_response(self.linearization, 1j * w, reduced=reduced, observer=self.observer,
                                 tire=self.tire, controller=self.controller)

    def to_xarray(self):
        """:class:`xarray.Dataset` of complex responses over (``input``, ``omega``), ``f`` [Hz] as coordinate.

        Per output ``v``: ``v_full``, ``v_reduced`` and the steady gains ``v_steady``,
        ``v_steady_reduced``; the equilibrium's variables prefixed ``equilibrium_`` (over
        ``equilibrium_axle``) and its attributes as ``equilibrium_beta``, ``equilibrium_r``, …
        """
        import xarray as xr

        data = {}
        for name in self.outputs:
            unit, long = OUTPUTS[name]
            data[f"{name}_full"] = (("input", "omega"), self.full[name], {"units": unit, "long_name": long + " (full)"})
            data[f"{name}_reduced"] = (("input", "omega"), self.reduced[name],
                                       {"units": unit, "long_name": long + " (reduced, τ_z → 0)"})
            data[f"{name}_steady"] = (("input",), self.steady_full[name], {"units": unit,
                                                                          "long_name": long + " at ω = 0"})
            data[f"{name}_steady_reduced"] = (("input",), self.steady_reduced[name],
                                              {"units": unit, "long_name": long + " at ω = 0 (reduced)"})
        eq = self.equilibrium.to_xarray()
        for k, v in eq.data_vars.items():
            data[f"equilibrium_{k}"] = (("equilibrium_axle",), v.values, dict(v.attrs))

        return xr.Dataset(
            data,
            coords={"omega": ("omega", self.omega, {"units": "rad/s", "long_name": "angular frequency ω"}),
                    "f": ("omega", self.frequency, {"units": "Hz", "long_name": "frequency f = ω/2π"}),
                    "input": list(self.inputs)},
            attrs={"title": "singletrack exact frequency response", ATTR_VERSION: __version__,
                   "status": int(self.status), "message": self.message, "vx": self.vx, "tau_z": self.tau_z,
                   "tire": self.tire,
                   "outputs": json_attr(list(self.outputs)),
                   "loop": self.loop, "delay": self.delay,
                   "observer_outputs": json_attr(self.observer_outputs),
                   "controller": json_attr(None if self.controller is None else self.controller.describe()),
                   "gain": [] if self.gain is None else np.asarray(self.gain).ravel().tolist(),
                   "equilibrium_beta": float(self.equilibrium.X[0]), "equilibrium_r": float(self.equilibrium.X[1]),
                   "equilibrium_delta1": float(self.equilibrium.U[0]),
                   "equilibrium_delta2": float(self.equilibrium.U[1]),
                   **{f"equilibrium_{k}": v for k, v in eq.attrs.items() if k not in ("beta", "r")}},
        )

    @classmethod
    def from_xarray(cls, ds) -> "FrequencyResponse":
        """The inverse of :meth:`to_xarray` (``linearization`` is None: :meth:`evaluate` needs a new one)."""
        import xarray as xr

        a = ds.attrs
        outputs = tuple(read_json_attr(a["outputs"]))
        gain = np.asarray(a["gain"], dtype=float).ravel()
        eq = xr.Dataset({k[len("equilibrium_"):]: ("axle", ds[k].values, dict(ds[k].attrs)) for k in ds.data_vars
                         if k.startswith("equilibrium_")}, coords={"axle": ["front", "rear"]},
                        attrs={"beta": a["equilibrium_beta"], "r": a["equilibrium_r"],
                               **{k[len("equilibrium_"):]: v for k, v in a.items() if k.startswith("equilibrium_")}})

        def col(suffix):
            return {o: np.asarray(ds[f"{o}{suffix}"].values) for o in outputs}

        return cls(omega=np.asarray(ds["omega"].values), full=col("_full"), reduced=col("_reduced"), outputs=outputs,
                   inputs=tuple(str(i) for i in ds["input"].values), steady_full=col("_steady"),
                   steady_reduced=col("_steady_reduced"), gain=gain.reshape(2, -1) if gain.size else None,
                   delay=float(a["delay"]), equilibrium=Equilibrium.from_xarray(eq), vx=float(a["vx"]),
                   tau_z=float(a["tau_z"]), status=int(a["status"]), message=str(a["message"]),
                   tire=str(a.get("tire", "exact")))

    def _payload(self) -> dict:
        """The CLI's JSON: ``omega``, ``f`` and ``outputs.<name>.full`` / ``.reduced`` as [re, im] lists (δ1)."""
        out = {
            "status": self.status, "success": self.success, "message": self.message,
            "omega": self.omega, "f": self.frequency, "inputs": list(self.inputs),
            "outputs": {n: {"full": self.full[n][0], "reduced": self.reduced[n][0],
                            "steady": self.steady_full[n][0], "unit": OUTPUTS[n][0]}
                        for n in self.outputs},
            "vx": self.vx, "tau_z": self.tau_z, "tire": self.tire, "loop": self.loop,
            "gain": self.gain, "delay": self.delay, "observer_outputs": self.observer_outputs,
            "controller": None if self.controller is None else self.controller.describe(),
            "equilibrium": self.equilibrium.to_dict(),
        }
        if "delta2" in self.inputs:
            out["outputs_delta2"] = {n: {"full": self.full[n][1], "reduced": self.reduced[n][1]}
                                     for n in self.outputs}
        return out


def frequency_response(model, equilibrium=None, *, omega, gain=None, delay: float = 0.0,
                       outputs=("beta", "r", "ay"), observer=None, tire="exact",
                       controller=None) -> FrequencyResponse:
    """Exact frequency response of the full ODE-PDE, and beside it the reduced model's (module docstring).

    Parameters
    ----------
    model : SingleTrack or Params
    equilibrium : Equilibrium, optional
        Operating point (default: straight running, U* = 0); any converged equilibrium of
        :func:`singletrack.steady.equilibrium`, α* ≠ 0 included.
    omega : array_like
        Angular frequencies ω > 0 [rad/s].
    gain : array_like (2, 2), optional
        State feedback F of ``eq:controlLwX``; None: open loop.
    delay : float
        Input delay δ_U ≥ 0 [s] of the feedback.
    outputs : sequence of str
        Any of ``beta``, ``r``, ``ay``, ``Fy1``, ``Fy2`` (:data:`OUTPUTS`).
    observer : ObserverDesign, optional
        The feedback reads this observer's estimate, U = U_ol + F x̂(t − δ_U) (module docstring;
        :func:`singletrack.control.resolve.resolve_observer` designs it from an ``[observer]`` table).
    tire : str
        The tire dynamics of ``full``: ``exact`` (default, the distributed tire), ``relaxation``
        (first-order relaxation-length tire) or ``steady`` (= the reduced model), the registry
        `singletrack.spectra.variants.TIRE_VARIANTS`; ``reduced`` is always the steady tire.
    controller : LTIController or control.StateSpace, optional
        Any LTI output-feedback controller δU = K(s) δy with the input delay ``delay``
        (`singletrack.spectra.dynamic`), instead of ``gain``; ``reduced`` closes it around the
        reduced model.

    Returns
    -------
    FrequencyResponse
        Input δ1 (and δ2 where χ = 1); ``status < 0`` when a value is not finite (a pole on the
        imaginary axis), with every finite value kept.

    Raises
    ------
    ConfigError
        ω not finite or ≤ 0, an unknown output, a bad gain or delay, a failed equilibrium.
    """

    if isinstance(model, Params):
        model = SingleTrack(model)
    w = check_omega(omega)
    if isinstance(outputs, str):
        outputs = (outputs,)
    outputs = tuple(outputs)
    for o in outputs:
        if o not in OUTPUTS:
            raise ConfigError("outputs", o, "any of " + ", ".join(repr(k) for k in OUTPUTS))
    if not outputs:
        raise ConfigError("outputs", [], "at least one of " + ", ".join(repr(k) for k in OUTPUTS))
    F = check_gain(gain, "gain", chi=model.params.vehicle.chi)
    d = check_delay(delay, "delay")
    tire = tire_variant(tire).name
    lin = linearize(model, equilibrium, gain=F, delay=d)
    if controller is not None:
        if F is not None or observer is not None:
            raise ConfigError("controller", "a dynamic controller with a gain or an observer",
                              "a dynamic controller alone (it replaces the gain and the observer)")
        controller = dynamic_loop(lin, controller, d).controller      # its checks, once
    k = 2 if model.params.vehicle.chi == 1 else 1
    s = 1j * w
    kw = {"observer": observer, "controller": controller}
    full = evaluate_response(lin, s, tire=tire, **kw)
    red = evaluate_response(lin, s, reduced=True, **kw)
    st_full = evaluate_response(lin, np.zeros(1), tire=tire, **kw)
    st_red = evaluate_response(lin, np.zeros(1), reduced=True, **kw)
    pick = lambda d_: {o: np.ascontiguousarray(d_[o][:k]) for o in outputs}  # noqa: E731
    full, red = pick(full), pick(red)
    st_full = {o: st_full[o][:k, 0] for o in outputs}
    st_red = {o: st_red[o][:k, 0] for o in outputs}
    status, msg = 0, "ok"
    bad = [(o, m) for m, dd in (("full", full), ("reduced", red)) for o in outputs if not np.all(np.isfinite(dd[o]))]
    if bad:
        o, m = bad[0]
        arr = (full if m == "full" else red)[o]
        j = int(np.argmax(~np.isfinite(arr).all(axis=0)))
        status = -1
        msg = (f"non-finite {m} response of {o} at ω = {w[j]:.6g} rad/s: a pole of the linearized loop lies on "
               "the imaginary axis there (a marginally stable loop); the other frequencies are kept")
    return FrequencyResponse(omega=w, full=full, reduced=red, outputs=outputs, inputs=INPUTS[:k],
                             steady_full=st_full, steady_reduced=st_red, gain=F, delay=d,
                             equilibrium=lin.equilibrium, vx=model.params.vehicle.vx, tau_z=model.tau_z,
                             status=status, message=msg, linearization=lin, observer=observer, tire=tire,
                             controller=controller)


def read_netcdf(path):
    """A ``frequency.nc`` (of :meth:`FrequencyResponse.save`, or of an earlier version) as a dataset,
    complex variables joined again (:func:`singletrack.protocol.open_dataset`); the result object
    itself is :meth:`FrequencyResponse.load`."""
    return open_dataset(path)
