"""When a packing is done: the convergence measures of an engine's state (``physics.md`` 2.4).

A packing is in static equilibrium when the largest net force on a non-rattler is a small
fraction of the mean force-bearing normal force, the largest net torque a small fraction of that
force times the mean radius (frictional packings), its kinetic energy per grain a small fraction
of the mean contact energy scale ``f_n delta``, and its pressure within a relative tolerance of
the target: the numbers of :class:`~fricjam.dem.settings.Tolerances`, recorded in every
:class:`~fricjam.core.packing.Convergence`.
"""

import math

import numpy as np

from ..core.network import force_bearing, rattlers


def residuals(engine, p_target, frictional, contacts=None):
    """Convergence measures of the engine's current state (see
    :class:`~fricjam.core.packing.Convergence`); ``contacts`` is the engine's contact table if
    already at hand.

    Returns
    -------
    dict
        ``pressure_error``, ``force_residual``, ``torque_residual``, ``kinetic``, ``rattlers``,
        ``network`` (set of force-bearing non-rattler contact keys i * N + j).
    """
    c = engine.contacts() if contacts is None else contacts
    n = engine.n
    if len(c.f_n) == 0:
        return {"pressure_error": 1.0, "force_residual": math.inf, "torque_residual": math.inf,
                "kinetic": math.inf, "rattlers": n, "network": frozenset()}
    rat = rattlers(n, c.pairs, c.f_n, frictional)
    live = ~rat
    bearing = force_bearing(c.f_n) & live[c.pairs[:, 0]] & live[c.pairs[:, 1]]
    fmean = float(c.f_n[bearing].mean()) if bearing.any() else float(c.f_n.mean())
    rmean = float(engine.radii.mean())
    dmean = float(c.overlap[bearing].mean()) if bearing.any() else float(c.overlap.mean())
    fnet = np.sqrt(np.sum(engine.force[live] ** 2, axis=1)) if live.any() else np.zeros(1)
    tnet = np.abs(engine.torque[live]) if live.any() else np.zeros(1)
    m = engine.masses[live]
    ke = 0.5 * (np.sum(m[:, None] * engine.vel[live] ** 2) + np.sum(engine.inertia[live] * engine.omega[live] ** 2))
    keys = c.pairs[bearing, 0] * n + c.pairs[bearing, 1]
    return {
        "pressure_error": abs(engine.pressure / p_target - 1.0),
        "force_residual": float(fnet.max(initial=0.0)) / fmean,
        "torque_residual": float(tnet.max(initial=0.0)) / (fmean * rmean) if frictional else 0.0,
        "kinetic": float(ke) / max(int(live.sum()), 1) / (fmean * dmean),
        "rattlers": int(rat.sum()),
        "network": frozenset(keys.tolist()),
    }


def is_balanced(res, tol):
    """Force and torque residuals within the tolerances."""
    return res["force_residual"] < tol.force and res["torque_residual"] < tol.torque


def is_converged(res, tol):
    return is_balanced(res, tol) and res["pressure_error"] < tol.pressure and res["kinetic"] < tol.kinetic
