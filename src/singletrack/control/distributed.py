r"""The distributed estimate: bristle field and tire forces reconstructed from the estimated state.

The observer of :mod:`singletrack.control.observer` estimates X = (β, r) only. The simplest
estimate of the bristle field is the steady profile of Lemma ``prop:pass`` at the estimated slip
angles,

.. math:: \hat z_i(\xi, t) = z^{ss}_i\bigl(\xi, \hat\alpha_i(t)\bigr), \qquad
          \hat\alpha = A_2\hat X + G_2U, \qquad \hat F_i = \hat F_{y,i}(\hat\alpha_i)

(``eq:functionPhi`` for the force), which is exact in steady state and wrong in transients by
two parts: the tire lag (z is not at its steady profile, what z_δ = z − ẑ(ξ, α(X)) measures)
and the estimation error of X. :func:`distributed_estimate` computes both against the true
field of a simulation.
"""

from __future__ import annotations

import numpy as np

from ..steady import steady_force, steady_profile

__all__ = ["distributed_estimate"]


def distributed_estimate(result, model):
    r"""ẑ(ξ, α(X̂)) and F̂(α(X̂)) of a simulation against the true z and F (module docstring).

    Parameters
    ----------
    result : SimulationResult
        A run (with an observer: ``X_hat``; without one the estimate is the state itself).
    model : SingleTrack
        The model of the run.

    Returns
    -------
    xarray.Dataset
        On (``t_z``, ``axle``, ``xi``): ``z``, ``z_hat``; on (``t_z``, ``axle``): ``error_observer``
        = ‖ẑ(·, α(X̂)) − z‖ / max_t ‖z‖ and ``error_quasi_static`` = ‖ẑ(·, α(X)) − z‖ / max_t ‖z‖ (L²
        norms in ξ, trapezoid rule), ``Fy``, ``Fy_hat`` [N].
    """
    import xarray as xr

    tz, xi, z = np.asarray(result.t_z), np.asarray(result.xi), np.asarray(result.z)
    t = np.asarray(result.t)
    Xh = result.X if result.X_hat is None else result.X_hat

    def at(a):
        return np.column_stack([np.interp(tz, t, a[:, j]) for j in range(a.shape[1])])

    Xh_z, X_z, U_z, F_z = at(Xh), at(result.X), at(result.U), at(result.Fy)
    al_hat = model.alpha(Xh_z, U_z)
    al = model.alpha(X_z, U_z)
    zh = np.empty_like(z)
    zq = np.empty_like(z)
    Fh = np.empty((tz.size, 2))
    for i, ax in enumerate(model.axles):
        for k in range(tz.size):
            zh[k, i] = steady_profile(ax, float(al_hat[k, i]), xi)
            zq[k, i] = steady_profile(ax, float(al[k, i]), xi)
        Fh[:, i] = steady_force(ax, al_hat[:, i])

    def l2(a):
        return np.sqrt(np.trapezoid(a * a, xi, axis=-1))

    scale = np.maximum(l2(z).max(axis=0), 1e-300)
    return xr.Dataset(
        {"z": (("t_z", "axle", "xi"), z), "z_hat": (("t_z", "axle", "xi"), zh),
         "error_observer": (("t_z", "axle"), l2(zh - z) / scale),
         "error_quasi_static": (("t_z", "axle"), l2(zq - z) / scale),
         "Fy": (("t_z", "axle"), F_z, {"units": "N"}), "Fy_hat": (("t_z", "axle"), Fh, {"units": "N"})},
        coords={"t_z": ("t_z", tz, {"units": "s"}), "axle": ["front", "rear"], "xi": xi},
        attrs={"definition": "z_hat = steady profile at alpha(X_hat, U); errors relative to max_t ||z||_L2"},
    )
