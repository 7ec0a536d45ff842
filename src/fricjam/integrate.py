"""The time stepper: velocity Verlet with rotations, background drag, radius inflation and FIRE.

:func:`advance` runs many steps inside one compiled call.  One step (time step ``dt``):

1. half kick with drag, explicit half: ``v <- (1 - g dt/2) v + (dt/2) F/m`` (and likewise
   ``omega`` with ``tau/I`` and ``g_r``);
2. drift: ``du = dt v``, ``x <- x + du``, ``dtheta = dt omega``; while inflating, the common radius
   scale ``s`` grows by ``exp(r dt)`` with the pressure-feedback rate ``r`` below;
3. Verlet-list check: rebuild when ``2 max|x - x_build| + 2 (s - s_build) R0_max > skin``;
4. forces from :func:`fricjam.forces.contact_forces` with the increments ``du, dtheta``;
5. half kick with drag, implicit half: ``v <- (v + (dt/2) F/m) / (1 + g dt/2)``;
6. in FIRE mode (Bitzek et al. 2006), velocity mixing and time-step adaptation;
7. the next ``dt``: ``c_dt / sqrt(max_i sum_c (k_n + k_t/c_I) / m_i)`` (``physics.md`` 2.4), never
   above the cap set for the dilute state, unless a fixed ``dt`` is requested.

Steps 1 and 5 together are the semi-implicit damped leapfrog of ``physics.md`` 2.4; with ``g = 0``
they are plain velocity Verlet (symplectic, energy error ~ dt^2).

Radius inflation: radii are ``s R0`` and masses ``s^3 m0`` (density stays 1).  The rate is
``r = rate_fast`` while ``p < p_switch p_target`` (dilute, no percolating network), else
``r = rate_slow (1 - p / p_target)``, clipped to ``[-rate_fast, rate_fast]``: inflation slows as the
target is approached and turns into deflation on overshoot.  Rates are per unit of the current
time scale ``t0 = <D> sqrt(rho / E_eff)``.

The mutable scalars of a run live in one float64 array (indices ``S_*``), so that a run can be
stopped and resumed between calls with bit-identical results.
"""

import math
from typing import NamedTuple


from ._jit import njit
from .box import wrap_inplace
from .forces import NO_STRAIN, contact_forces
from .neighbors import OK, OVERFLOW, build_pairs, remap_history

# indices into the scalar state array
(S_SCALE, S_SCALE_BUILD, S_DT, S_PRESSURE, S_RATE, S_FIRE_DT, S_FIRE_ALPHA, S_FIRE_NPOS,
 S_CONTACTS, S_BUILDS, S_TIME, S_STEPS, S_PENDING, S_NPAIRS, S_VIRIAL, S_NEEDED) = range(16)
N_SCALARS = 16

MODE_MD, MODE_FIRE = 0, 1


class Control(NamedTuple):
    """Numbers that steer :func:`advance` (all in current simulation units)."""

    mode: int  # MODE_MD (damped dynamics) or MODE_FIRE
    gamma: float  # translational drag rate [1/time]
    gamma_r: float  # rotational drag rate [1/time]
    dt_fixed: float  # > 0: use this time step; 0: adaptive
    c_dt: float  # time-step factor for damped dynamics
    c_fire: float  # largest time-step factor in FIRE
    rate_floor: float  # lower bound of the stiffness rate k/m used for dt [1/time^2]
    skin: float  # Verlet skin [length]
    inflate: bool  # grow radii with pressure feedback
    p_target: float  # target pressure p / (E_eff <D>)
    p_switch: float  # below p_switch * p_target: inflate at rate_fast
    rate_fast: float  # inflation rate in the dilute state [1/t0]
    rate_slow: float  # feedback gain near the target [1/t0]
    fire_nmin: int
    fire_finc: float
    fire_fdec: float
    fire_alpha0: float
    fire_falpha: float


@njit
def _rebuild(pos, radii, h, hinv, skin, pi, pj, hist, n_pairs, spi, spj, shist, xb):
    """Rebuild the pair list into the scratch arrays, carry history over, copy back."""
    wrap_inplace(pos, h, hinv)
    count, status = build_pairs(pos, radii, h, hinv, skin, spi, spj)
    if status != OK:
        return count, OVERFLOW
    remap_history(pi, pj, hist, n_pairs, spi, spj, shist, count)
    pi[:count] = spi[:count]
    pj[:count] = spj[:count]
    hist[:count] = shist[:count]
    xb[:] = pos
    return count, OK


@njit
def _finish_step(st, ctl, law, inv_ci, h, hinv, p_norm, sc):
    """Forces, implicit half kick, FIRE and the next time step (steps 4-7)."""
    (pos, vel, theta, omega, force, torque, stiff, du, dth, r0, radii, inv_m0, inv_i0, xb,
     pi, pj, hist, spi, spj, shist, record) = st
    n = pos.shape[0]
    s = sc[S_SCALE]
    dt = sc[S_DT]
    n_pairs = int(sc[S_NPAIRS])
    virial, ncont = contact_forces(pos, du, dth, NO_STRAIN, radii, h, hinv, pi, pj, n_pairs, hist,
                                   law, inv_ci, force, torque, stiff, False, record)
    sc[S_VIRIAL] = virial
    sc[S_PRESSURE] = virial * p_norm / s
    sc[S_CONTACTS] = ncont
    inv_s3 = 1.0 / (s * s * s)
    inv_s5 = inv_s3 / (s * s)
    half = 0.5 * dt
    damp = 1.0 / (1.0 + ctl.gamma * half)
    damp_r = 1.0 / (1.0 + ctl.gamma_r * half)
    rate = 0.0
    for i in range(n):
        im = inv_m0[i] * inv_s3
        vel[i, 0] = (vel[i, 0] + half * force[i, 0] * im) * damp
        vel[i, 1] = (vel[i, 1] + half * force[i, 1] * im) * damp
        rate = max(rate, stiff[i] * im)
    if law.frictional:
        for i in range(n):
            omega[i] = (omega[i] + half * torque[i] * inv_i0[i] * inv_s5) * damp_r
    rate = max(rate, ctl.rate_floor)
    sc[S_RATE] = rate
    if ctl.dt_fixed > 0.0:
        sc[S_DT] = ctl.dt_fixed
        return
    if ctl.mode == MODE_FIRE:
        power = 0.0
        for i in range(n):
            power += force[i, 0] * vel[i, 0] + force[i, 1] * vel[i, 1] + torque[i] * omega[i]
        if power > 0.0:
            a = sc[S_FIRE_ALPHA]
            vv = 0.0
            ff = 0.0
            ww = 0.0
            tt = 0.0
            for i in range(n):
                vv += vel[i, 0] ** 2 + vel[i, 1] ** 2
                ff += force[i, 0] ** 2 + force[i, 1] ** 2
                ww += omega[i] ** 2
                tt += torque[i] ** 2
            cv = a * math.sqrt(vv / ff) if ff > 0.0 else 0.0
            cw = a * math.sqrt(ww / tt) if tt > 0.0 else 0.0
            for i in range(n):
                vel[i, 0] = (1.0 - a) * vel[i, 0] + cv * force[i, 0]
                vel[i, 1] = (1.0 - a) * vel[i, 1] + cv * force[i, 1]
                omega[i] = (1.0 - a) * omega[i] + cw * torque[i]
            sc[S_FIRE_NPOS] += 1.0
            if sc[S_FIRE_NPOS] > ctl.fire_nmin:
                sc[S_FIRE_DT] = sc[S_FIRE_DT] * ctl.fire_finc
                sc[S_FIRE_ALPHA] = a * ctl.fire_falpha
        else:
            vel[:] = 0.0
            omega[:] = 0.0
            sc[S_FIRE_DT] = sc[S_FIRE_DT] * ctl.fire_fdec
            sc[S_FIRE_ALPHA] = ctl.fire_alpha0
            sc[S_FIRE_NPOS] = 0.0
        dt_max = ctl.c_fire / math.sqrt(rate)
        sc[S_FIRE_DT] = min(sc[S_FIRE_DT], dt_max)
        sc[S_DT] = sc[S_FIRE_DT]
    else:
        sc[S_DT] = ctl.c_dt / math.sqrt(rate)


@njit
def advance(st, ctl, law, inv_ci, h, hinv, p_norm, sc, n_steps):
    """Run up to ``n_steps`` steps in place.

    Parameters
    ----------
    st : tuple of ndarray
        The state arrays ``(pos, vel, theta, omega, force, torque, stiff, du, dth, r0, radii,
        inv_m0, inv_i0, xb, pi, pj, hist, spi, spj, shist, record)`` (see
        :class:`fricjam.engine.Engine`).  Forces must be those of the current positions.
    ctl : Control
    law : LawParams
    inv_ci : float
        1 / c_I.
    h, hinv : ndarray, shape (2, 2)
        Cell matrix and inverse.
    p_norm : float
        ``1 / (2 A E_eff <D0>)``: the pressure p / (E_eff <D>) is ``virial * p_norm / s``.
    sc : ndarray, shape (N_SCALARS,)
        Scalar state, updated in place.
    n_steps : int

    Returns
    -------
    status : int
        0 when all steps ran; :data:`fricjam.neighbors.OVERFLOW` if the pair arrays must grow
        (the step in progress is completed by the next call, after reallocation).
    """
    (pos, vel, theta, omega, force, torque, stiff, du, dth, r0, radii, inv_m0, inv_i0, xb,
     pi, pj, hist, spi, spj, shist, record) = st
    n = pos.shape[0]
    r0max = r0.max()
    if sc[S_PENDING] > 0.0:  # a rebuild that overflowed: redo it with the larger arrays
        count, status = _rebuild(pos, radii, h, hinv, ctl.skin, pi, pj, hist, int(sc[S_NPAIRS]),
                                 spi, spj, shist, xb)
        if status != OK:
            sc[S_NEEDED] = count
            return OVERFLOW
        sc[S_NPAIRS] = count
        sc[S_SCALE_BUILD] = sc[S_SCALE]
        sc[S_BUILDS] += 1.0
        sc[S_PENDING] = 0.0
        _finish_step(st, ctl, law, inv_ci, h, hinv, p_norm, sc)
        sc[S_STEPS] += 1.0
        n_steps -= 1
    for _ in range(n_steps):
        dt = sc[S_DT]
        half = 0.5 * dt
        s = sc[S_SCALE]
        inv_s3 = 1.0 / (s * s * s)
        keep = 1.0 - ctl.gamma * half
        keep_r = 1.0 - ctl.gamma_r * half
        dmax2 = 0.0
        for i in range(n):
            im = inv_m0[i] * inv_s3
            vel[i, 0] = keep * vel[i, 0] + half * force[i, 0] * im
            vel[i, 1] = keep * vel[i, 1] + half * force[i, 1] * im
            du[i, 0] = dt * vel[i, 0]
            du[i, 1] = dt * vel[i, 1]
            pos[i, 0] += du[i, 0]
            pos[i, 1] += du[i, 1]
            ex = pos[i, 0] - xb[i, 0]
            ey = pos[i, 1] - xb[i, 1]
            dmax2 = max(dmax2, ex * ex + ey * ey)
        if law.frictional:
            inv_s5 = inv_s3 / (s * s)
            for i in range(n):
                omega[i] = keep_r * omega[i] + half * torque[i] * inv_i0[i] * inv_s5
                dth[i] = dt * omega[i]
                theta[i] += dth[i]
        if ctl.inflate:
            x = sc[S_PRESSURE] / ctl.p_target
            if x < ctl.p_switch:
                rate = ctl.rate_fast
            else:
                rate = min(max(ctl.rate_slow * (1.0 - x), -ctl.rate_fast), ctl.rate_fast)
            s *= math.exp(rate * dt / s)
            sc[S_SCALE] = s
            for i in range(n):
                radii[i] = s * r0[i]
        sc[S_TIME] += dt
        growth = 2.0 * max(s - sc[S_SCALE_BUILD], 0.0) * r0max
        if 2.0 * math.sqrt(dmax2) + growth > ctl.skin:
            count, status = _rebuild(pos, radii, h, hinv, ctl.skin, pi, pj, hist, int(sc[S_NPAIRS]),
                                     spi, spj, shist, xb)
            if status != OK:
                sc[S_PENDING] = 1.0
                sc[S_NEEDED] = count
                return OVERFLOW
            sc[S_NPAIRS] = count
            sc[S_SCALE_BUILD] = s
            sc[S_BUILDS] += 1.0
        _finish_step(st, ctl, law, inv_ci, h, hinv, p_norm, sc)
        sc[S_STEPS] += 1.0
    return 0
