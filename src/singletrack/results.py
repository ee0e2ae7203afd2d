"""Simulation results: a frozen dataclass with status, provenance and standard-format writers.

:class:`SimulationResult` holds the time series of docs/interfaces.md (t, β, r, δ₁, δ₂, F_y1, F_y2, α₁,
α₂, ‖(X − X*, z_δ)‖_𝒳), the decimated bristle profiles z(ξ, t) and z_δ = z − ẑ(ξ, α(t)),
``status``/``message``/``success`` (:class:`singletrack.protocol.GriddedResult`), the package
version and the resolved config. :meth:`~SimulationResult.save` writes one netCDF file and
:meth:`SimulationResult.load` reads it back; :meth:`~SimulationResult.export` writes the folder
for people: :meth:`~SimulationResult.to_csv` (``timeseries.csv``), the netCDF file
(``result.nc``), :meth:`~SimulationResult.to_mat` (``result.mat``) and the figures
(``simulation.png``).
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomllib

from .config.loader import toml_clean
from .layout import REC_COLUMNS, STATUS_MESSAGES
from .plotting.observer import plot_estimate
from .plotting.simulation import plot_simulation
from .protocol import (
    ATTR_CONFIG,
    ATTR_VERSION,
    GriddedResult,
    json_attr,
    read_attr,
    read_json_attr,
    to_jsonable,  # noqa: F401 - the package's one JSON encoder, re-exported
)

__all__ = ["SimulationResult", "STATUS_MESSAGES", "CSV_COLUMNS", "to_jsonable", "integrate_path"]

#: ``timeseries.csv`` header: t, then the record columns in slot order (``REC_*``)
CSV_COLUMNS = ["t", *REC_COLUMNS]

_UNITS = {"t": "s", "beta": "rad", "r": "rad/s", "delta1": "rad", "delta2": "rad", "Fy1": "N", "Fy2": "N",
          "alpha1": "rad", "alpha2": "rad", "norm": "-", "z1_front": "-", "z1_rear": "-",
          "psi": "rad", "x_path": "m", "y_path": "m",
          "beta_hat": "rad", "r_hat": "rad/s", "error_beta": "rad", "error_r": "rad/s"}
_LONG = {"beta": "sideslip angle β", "r": "yaw rate r", "delta1": "front steering angle δ1",
         "delta2": "rear steering angle δ2", "Fy1": "front axle force F_y1", "Fy2": "rear axle force F_y2",
         "alpha1": "front slip angle α1", "alpha2": "rear slip angle α2",
         "norm": "‖(X − X*, z_δ)‖_𝒳 (paper eq:ODeredudec2)", "z1_front": "front bristle deflection z1(1, t)",
         "z1_rear": "rear bristle deflection z2(1, t)", "psi": "heading ψ (ψ' = r)",
         "x_path": "CG path X along the initial heading",
         "y_path": "CG path Y: lateral displacement from the initial path",
         "beta_hat": "observer estimate β̂ (β without an observer)", "r_hat": "observer estimate r̂ (r without one)",
         "error_beta": "estimation error β̂ − β", "error_r": "estimation error r̂ − r"}



@dataclass(frozen=True)
class SimulationResult(GriddedResult):
    """Outcome of :func:`singletrack.simulation` (never None; check ``success``).

    Attributes
    ----------
    t : ndarray (n,)
        Sample times [s] (``simulation.output_dt``; the last good step is appended on failure).
    X : ndarray (n, 2)
        β [rad], r [rad/s].
    U : ndarray (n, 2)
        δ₁, δ₂ [rad] (right limits at the sample times).
    Fy : ndarray (n, 2)
        Axle forces [N] (``eq:Fi``).
    alpha : ndarray (n, 2)
        Slip angles [rad] (``eq:slipAngles``).
    norm : ndarray (n,)
        :math:`\\sqrt{|X-X^*|^2 + \\sum_i\\int_0^1 (z_i - \\hat z_i(\\xi, \\alpha_i(t)))^2 d\\xi}`.
    z1 : ndarray (n, 2)
        Trailing-edge deflections z_i(1, t).
    t_z, xi : ndarray
        Times of the decimated profiles [s] and the ξ grid [-].
    z, z_delta : ndarray (m, 2, k)
        z_i(ξ, t) and z_δ = z − ẑ(ξ, α(X(t), U(t))).
    status : int
        0 completed; < 0 stopped (see :data:`STATUS_MESSAGES`, the summaries of
        :data:`singletrack.layout.STATUS`); ``message`` says when and why.
    """

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    Fy: np.ndarray
    alpha: np.ndarray
    norm: np.ndarray
    z1: np.ndarray
    t_z: np.ndarray
    xi: np.ndarray
    z: np.ndarray
    z_delta: np.ndarray
    t_end: float
    scheme: str
    grid: dict
    x_star: np.ndarray
    version: str
    config: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)
    #: longitudinal speed v_x [m/s] of the run: the heading and path (:attr:`path`) follow from it
    vx: float | None = None
    #: observer estimate (β̂, r̂) (n, 2): the state itself without an observer (None: not recorded)
    X_hat: np.ndarray | None = None

    # --- convenience -----------------------------------------------------------------------
    @functools.cached_property
    def path(self) -> np.ndarray:
        """(n, 3): heading ψ [rad] and CG path X, Y [m] from ψ(0) = X(0) = Y(0) = 0.

        Integrated from β, r and v_x by :func:`integrate_path` on first use (a run that nobody
        asks for its path does not pay the quadrature); NaN without ``vx``.
        """
        if self.vx is None:
            return np.full((self.t.size, 3), np.nan)
        return integrate_path(self.t, self.X[:, 0], self.X[:, 1], self.vx)

    @property
    def beta(self) -> np.ndarray:
        return self.X[:, 0]

    @property
    def r(self) -> np.ndarray:
        return self.X[:, 1]

    @property
    def delta1(self) -> np.ndarray:
        return self.U[:, 0]

    @property
    def delta2(self) -> np.ndarray:
        return self.U[:, 1]

    @property
    def t_reached(self) -> float:
        return float(self.t[-1]) if self.t.size else 0.0

    def columns(self) -> dict[str, np.ndarray]:
        return {"t": self.t, "beta": self.X[:, 0], "r": self.X[:, 1], "delta1": self.U[:, 0],
                "delta2": self.U[:, 1], "Fy1": self.Fy[:, 0], "Fy2": self.Fy[:, 1], "alpha1": self.alpha[:, 0],
                "alpha2": self.alpha[:, 1], "norm": self.norm, "z1_front": self.z1[:, 0], "z1_rear": self.z1[:, 1],
                **self._path_columns(), **self._estimate_columns()}

    def _path_columns(self) -> dict[str, np.ndarray]:
        p = self.path
        return {"psi": p[:, 0], "x_path": p[:, 1], "y_path": p[:, 2]}

    def _estimate_columns(self) -> dict[str, np.ndarray]:
        Xh = self.X if self.X_hat is None else self.X_hat
        return {"beta_hat": Xh[:, 0], "r_hat": Xh[:, 1], "error_beta": Xh[:, 0] - self.X[:, 0],
                "error_r": Xh[:, 1] - self.X[:, 1]}

    def config_toml(self) -> str:
        import tomli_w

        return tomli_w.dumps(toml_clean(self.config))

    def _payload(self) -> dict:
        return self.summary()

    def summary(self) -> dict:
        """The ``--json`` summary: status, message, t_end, max |δ₁| [deg] and more (:meth:`to_dict`)."""
        def mx(a):
            return float(np.max(np.abs(a))) if a.size else None

        return {
            "status": self.status,
            "success": self.success,
            "message": self.message,
            "t_end": self.t_reached,
            "t_end_requested": self.t_end,
            "max_abs_delta1_deg": None if not self.t.size else math.degrees(mx(self.U[:, 0])),
            "max_abs_delta2_deg": None if not self.t.size else math.degrees(mx(self.U[:, 1])),
            "max_abs_beta": mx(self.X[:, 0]),
            "max_abs_r": mx(self.X[:, 1]),
            "max_abs_Fy": [mx(self.Fy[:, 0]), mx(self.Fy[:, 1])],
            "final": {"beta": float(self.X[-1, 0]), "r": float(self.X[-1, 1]), "norm": float(self.norm[-1])}
            if self.t.size else None,
            "x_star": self.x_star.tolist(),
            "scheme": self.scheme,
            "grid": self.grid,
            "samples": int(self.t.size),
            "profiles": int(self.t_z.size),
            "stats": self.stats,
            "version": self.version,
        }

    # --- xarray / files -------------------------------------------------------------------
    legacy_title = "singletrack ODE-PDE simulation"

    def to_xarray(self):
        """An :class:`xarray.Dataset`: time series over ``t``, profiles over (``t_z``, ``axle``, ``xi``).

        Attributes: ``singletrack_version`` (the version that ran it), ``config_toml`` (the
        resolved config), ``status``, ``message``, ``scheme``, ``grid`` and ``stats`` (JSON),
        ``t_end``, ``x_star``, ``vx`` (NaN: not recorded) and ``has_estimate`` (1: ``beta_hat``,
        ``r_hat`` are an observer's estimate; 0: the state itself).
        """
        import xarray as xr

        cols = self.columns()
        data = {k: ("t", v, {"units": _UNITS[k], "long_name": _LONG[k]}) for k, v in cols.items() if k != "t"}
        data["z"] = (("t_z", "axle", "xi"), self.z, {"units": "-", "long_name": "bristle deflection z_i(ξ, t)"})
        data["z_delta"] = (("t_z", "axle", "xi"), self.z_delta,
                           {"units": "-", "long_name": "z_δ = z − ẑ(ξ, α(X(t), U(t)))"})
        attrs = {
            "title": self.legacy_title,
            ATTR_VERSION: self.version,
            "status": int(self.status),
            "message": self.message,
            "scheme": self.scheme,
            "grid": json_attr(self.grid),
            "dt": float(self.grid.get("dt", float("nan"))),
            "t_end": float(self.t_end),
            "x_star": [float(v) for v in self.x_star],
            ATTR_CONFIG: self.config_toml(),
            "stats": json_attr(self.stats),
            "vx": float("nan") if self.vx is None else float(self.vx),
            "has_estimate": int(self.X_hat is not None),
            "norm_definition": "sqrt(|X-X*|^2 + sum_i int_0^1 (z_i - zhat_i(xi, alpha_i(t)))^2 dxi)",
        }
        return xr.Dataset(
            data,
            coords={"t": ("t", self.t, {"units": "s"}), "t_z": ("t_z", self.t_z, {"units": "s"}),
                    "xi": ("xi", self.xi, {"units": "-", "long_name": "normalized contact-patch coordinate"}),
                    "axle": ["front", "rear"]},
            attrs=attrs,
        )

    @classmethod
    def from_xarray(cls, ds) -> "SimulationResult":
        """The inverse of :meth:`to_xarray` (files of earlier versions too: ``version``, ``config``).

        The arrays are the stored ones, bit for bit; the path (:attr:`path`) is integrated
        again from them and ``vx``.
        """
        a = ds.attrs

        def pair(x, y):
            return np.column_stack([ds[x].values, ds[y].values]) if ds.sizes.get("t", 0) else np.zeros((0, 2))

        vx = float(a.get("vx", float("nan")))
        has_est = int(a["has_estimate"]) if "has_estimate" in a else int("beta_hat" in ds)
        return cls(
            t=np.asarray(ds["t"].values), X=pair("beta", "r"), U=pair("delta1", "delta2"), Fy=pair("Fy1", "Fy2"),
            alpha=pair("alpha1", "alpha2"), norm=np.asarray(ds["norm"].values), z1=pair("z1_front", "z1_rear"),
            t_z=np.asarray(ds["t_z"].values), xi=np.asarray(ds["xi"].values), z=np.asarray(ds["z"].values),
            z_delta=np.asarray(ds["z_delta"].values), t_end=float(a["t_end"]), scheme=str(a["scheme"]),
            grid=read_json_attr(a["grid"]), x_star=np.asarray(a["x_star"], dtype=float).reshape(2),
            version=str(read_attr(a, ATTR_VERSION, "")),
            config=tomllib.loads(str(read_attr(a, ATTR_CONFIG, ""))),
            stats=read_json_attr(a["stats"]) if "stats" in a else {},
            vx=None if math.isnan(vx) else vx, X_hat=pair("beta_hat", "r_hat") if has_est else None,
            status=int(a["status"]), message=str(a["message"]))

    @classmethod
    def load(cls, path) -> "SimulationResult":
        """Read a file written by :meth:`save`, or the ``result.nc`` of a folder written by :meth:`export`."""
        p = Path(path)
        return super().load(p / "result.nc" if p.is_dir() else p)

    def to_csv(self, path) -> Path:
        """``timeseries.csv``: header ``t,beta,r,delta1,delta2,Fy1,Fy2,alpha1,alpha2,norm,...``."""
        path = Path(path)
        cols = self.columns()
        arr = np.column_stack([cols[k] for k in CSV_COLUMNS]) if self.t.size else np.zeros((0, len(CSV_COLUMNS)))
        np.savetxt(path, arr, delimiter=",", header=",".join(CSV_COLUMNS), comments="", fmt="%.17g")
        return path

    def to_mat(self, path) -> Path:
        """MATLAB file: every column, the profiles, and the status, message and config as strings."""
        from scipy.io import savemat

        path = Path(path)
        d = {k: np.asarray(v, dtype=float).reshape(-1, 1) for k, v in self.columns().items()}
        d.update({"t_z": self.t_z.reshape(-1, 1), "xi": self.xi.reshape(1, -1), "z_front": self.z[:, 0, :],
                  "z_rear": self.z[:, 1, :], "z_delta_front": self.z_delta[:, 0, :],
                  "z_delta_rear": self.z_delta[:, 1, :], "x_star": self.x_star.reshape(1, -1),
                  "status": float(self.status), "message": self.message, "scheme": self.scheme,
                  "version": self.version, "config": self.config_toml(), "dt": float(self.grid.get("dt", np.nan))})
        savemat(path, d, do_compression=True)
        return path

    def plot(self, loop: dict | None = None):
        """`plot_simulation` of this run (``loop``: a command's loop entries for the heading)."""
        return plot_simulation(self, loop=loop)

    def save(self, path, plot=None):
        """Write the result as one netCDF file at ``path`` (``.nc`` appended when it has no suffix).

        ``save(folder)`` on an existing folder, or with ``plot``, is the folder export of
        earlier versions: deprecated, it warns and calls :meth:`export`.
        """
        if plot is not None or Path(path).is_dir():
            warnings.warn("SimulationResult.save(folder) writing the CSV, .mat, netCDF and figure files is "
                          "deprecated: call export(folder) for the folder, save(path) for one netCDF file",
                          DeprecationWarning, stacklevel=2)
            return self.export(path, plot=True if plot is None else plot)
        return super().save(path)

    @property
    def had_observer(self) -> bool:
        """True when the run fed back an observer's estimate (its ``[observer]`` named outputs).

        The resolved config always holds an ``[observer]`` table (its defaults); only a run with
        output feedback records the observer's outputs there.
        """
        return bool((self.config or {}).get("observer", {}).get("outputs"))

    def export(self, folder, plot: bool = True, loop: dict | None = None) -> list[Path]:
        """Write ``timeseries.csv``, ``result.nc`` (the file of :meth:`save`), ``result.mat`` and,
        with ``plot``, ``simulation.png`` (and ``observer.png`` with an observer) into ``folder``.
        ``loop``: a command's loop entries (``loop_text``) for the figures' headings; default: the
        run's loop in words."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        out = [self.to_csv(folder / "timeseries.csv"), self.to_netcdf(folder / "result.nc"),
               self.to_mat(folder / "result.mat")]
        if plot:
            import matplotlib.pyplot as plt

            fig = self.plot(loop)
            fig.savefig(folder / "simulation.png", dpi=150)
            plt.close(fig)
            out.append(folder / "simulation.png")
            if self.had_observer:  # output feedback: estimate against truth, and the steering
                fig = plot_estimate(self, loop=loop)
                fig.savefig(folder / "observer.png", dpi=150)
                plt.close(fig)
                out.append(folder / "observer.png")
        return out


def integrate_path(t, beta, r, vx: float) -> np.ndarray:
    r"""Heading and CG path from the sampled β, r at constant v_x (docs/handling.md).

    .. math::

        \psi' = r, \qquad X' = v_x(\cos\psi - \beta\sin\psi), \qquad Y' = v_x(\sin\psi + \beta\cos\psi)

    (body velocity (v_x, v_y = v_xβ) turned by ψ), from ψ = X = Y = 0 at the first sample. Each
    quadrature integrates the not-a-knot cubic spline of the integrand through the samples
    (:class:`scipy.interpolate.CubicSpline`), fourth order in the sampling interval (``output_dt``:
    at the default 1 ms the quadrature error is far below the scheme's); fewer than four samples use
    the trapezoid rule.

    Returns
    -------
    ndarray (n, 3)
        ψ [rad], X [m], Y [m].
    """
    t = np.asarray(t, dtype=float)
    out = np.zeros((t.size, 3))
    if t.size < 2:
        return out

    def cumint(y):
        if t.size < 4:
            from scipy.integrate import cumulative_trapezoid

            return cumulative_trapezoid(y, t, axis=0, initial=0.0)
        from scipy.interpolate import CubicSpline

        return CubicSpline(t, y, axis=0).antiderivative()(t)

    beta = np.asarray(beta, dtype=float)
    psi = cumint(np.asarray(r, dtype=float))
    out[:, 0] = psi
    # X and Y in one spline of the (n, 2) integrand (one banded solve instead of two per simulate)
    c, s = np.cos(psi), np.sin(psi)
    out[:, 1:] = cumint(vx * np.column_stack([c - beta * s, s + beta * c]))
    return out
