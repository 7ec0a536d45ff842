"""The time stepper: velocity Verlet with rotations, background drag, radius inflation and FIRE.

:func:`advance` runs many steps inside one compiled call.  One step (time step ``dt``):

1. half kick with drag, explicit half: ``v <- (1 - g dt/2) v + (dt/2) F/m`` (and likewise
   ``omega`` with ``tau/I`` and ``g_r``);
2. drift: ``du = dt v``, ``x <- x + du``, ``dtheta = dt omega``; while inflating, the common radius
   scale ``s`` grows by ``exp(r dt)`` with the pressure-feedback rate ``r`` below;
3. Verlet-list check: rebuild when ``2 max|x - x_build| + 2 (s - s_build) R0_max > skin``;
4. forces from :func:`fricjam.core.forces.contact_forces` with the increments ``du, dtheta``;
5. half kick with drag, implicit half: ``v <- (v + (dt/2) F/m) / (1 + g dt/2)``;
6. in FIRE mode, velocity mixing and time-step adaptation (below);
7. the next ``dt``: ``c_dt / sqrt(max_i sum_c (k_n + k_t/c_I) / m_i)``, never above the cap set
   for the dilute state, unless a fixed ``dt`` is requested.  The largest eigenvalue of the
   mass-weighted dynamical matrix is 0.78-0.98 times ``max_i sum_c (k_n + k_t/c_I) / m_i`` on
   jammed packings (measured, mu = 0 ... 1, p = 1e-5 ... 1e-2), so ``c_dt`` is the product
   ``omega_max dt`` of the stiffest mode, and velocity Verlet is stable for ``c_dt < 2``.

Steps 1 and 5 together are the semi-implicit damped leapfrog of ``physics.md`` 2.4; with ``g = 0``
they are plain velocity Verlet (symplectic, energy error ~ dt^2).

**Radius inflation.** Radii are ``s R0``; masses scale as ``s^3`` for spheres and ``s^2`` for
discs (``mass_exp``), moments of inertia as ``s^(mass_exp + 2)``, so the density stays fixed.
With ``x = p / p_target`` the rate (per unit of the current time scale ``t0 = <D> sqrt(rho /
E_eff)``) is, for :data:`INFLATE_SWITCH` (fricjam 0.1),
``r = rate_fast`` while ``x < p_switch`` and ``r = rate_slow (1 - x)`` above, and for
:data:`INFLATE_RAMP` (the default since protocol 2)
``r = rate_slow (1 - x) * max(1, p_slow / x)``: the same linear feedback near the target, and a
rate that falls as 1/x while the pressure (then dynamic, from the inflation itself) is below
``p_slow`` of the target, instead of a jump by a factor ``rate_fast / rate_slow``.  Both are
clipped to ``[-r_max, r_max]`` with ``r_max = min(rate_fast, grow_max s / dt)`` (rates are per
t0, which grows with s): one step never grows the radii by more than ``grow_max`` in ``ln s``, a fixed fraction of the target overlap,
so that a step cannot jump across the whole target pressure range (which at p = 1e-6 and
``rate_fast`` was 4 target overlaps per step).  Inflation slows as the target is approached
and turns into deflation on overshoot.

**FIRE** (Bitzek et al. 2006, with the FIRE 2.0 refinements of Guenole et al., Comput. Mater.
Sci. 175, 109584 (2020) when ``fire_delay`` and ``fire_backtrack`` are set): after each step the
power ``P = F.v + tau.omega`` decides.  ``P > 0``: mix ``v <- (1 - a) v + a |v| F/|F|``
(likewise for omega), and after ``fire_nmin`` positive steps grow ``dt`` by ``fire_finc`` (up to
``c_fire / sqrt(max k/m)``) and shrink ``a`` by ``fire_falpha``.  ``P <= 0``: move back half a
step (``x <- x - dt v / 2``, the inertia correction), stop (v = omega = 0), shrink ``dt`` by
``fire_fdec`` (not below ``fire_dtmin`` times the MD step, and not during the first
``fire_nmin`` steps after a restart) and reset ``a``.  The backtrack is a displacement like any
other: the forces are evaluated again at once, advancing the tangential springs by it (on the
same pair list: half a step back stays within the skin of the previous step's check; the time
and the next dt are not rewound).

**Determinism and threads.** :func:`advance` and :func:`advance_threaded` are one source
compiled twice: the second calls the threaded loops over grains and the threaded force loop of
:mod:`fricjam.core.forces`.  Loops over grains run over fixed blocks of :data:`BLOCK` grains and their
sums are added block by block in order, in both variants, so that the results are bit-identical
for any number of threads, and between the two variants.  The threaded variant runs three
parallel regions per step of damped dynamics (kick and drift; the force loop's pass over pairs;
the gather of each block's loads followed at once by its half kick, with FIRE's sums) and one
more for FIRE's velocity update: each region ends in a barrier, which costs more than the
arithmetic at a few thousand grains, so the passes that can share one do.

The mutable scalars of a run live in one float64 array (indices ``S_*``), so that a run can be
stopped and resumed between calls with bit-identical results.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import prange

from .._jit import njit, njit_parallel, variant
from ..core.box import wrap_inplace
from ..core.forces import (
    Gather,
    GrainLoads,
    Increments,
    PairList,
    contact_forces,
    contact_forces_threaded,
    gather_grain,
    incidence,
    pair_pass,
    pair_totals,
)
from .neighbors import OK, OVERFLOW, build_pairs, remap_history

# indices into the scalar state array
(S_SCALE, S_SCALE_BUILD, S_DT, S_PRESSURE, S_RATE, S_FIRE_DT, S_FIRE_ALPHA, S_FIRE_NPOS,
 S_CONTACTS, S_BUILDS, S_TIME, S_STEPS, S_PENDING, S_NPAIRS, S_VIRIAL, S_NEEDED,
 S_FIRE_AGE) = range(17)
N_SCALARS = 17

MODE_MD, MODE_FIRE = 0, 1
INFLATE_SWITCH, INFLATE_RAMP = 0, 1
#: status codes of :func:`advance` (``OK`` and ``OVERFLOW`` are those of the neighbour list)
NONFINITE = 2
#: grains per block of the blocked loops and sums
BLOCK = 256


class State(NamedTuple):
    """The arrays :func:`advance` works on, in place (owned by :class:`fricjam.dem.engine.Engine`)."""

    pos: np.ndarray  # (N, 2) positions [length]
    vel: np.ndarray  # (N, 2) velocities
    theta: np.ndarray  # (N,) rotation angles [rad]
    omega: np.ndarray  # (N,) angular velocities
    r0: np.ndarray  # (N,) reference radii; the radii are s r0
    radii: np.ndarray  # (N,) current radii
    inv_m0: np.ndarray  # (N,) 1 / mass at s = 1
    inv_i0: np.ndarray  # (N,) 1 / moment of inertia at s = 1
    xb: np.ndarray  # (N, 2) positions at the last list build
    loads: GrainLoads  # forces, torques, stiffness sums of the current positions
    moved: Increments  # the last step's displacements and rotations (affine: NO_STRAIN)
    pairs: PairList  # the Verlet list and its contact history
    scratch: PairList  # where a rebuild writes the new list before it is copied back
    gather: Gather  # the threaded force loop's incidence list (length-1 arrays when serial)
    table: np.ndarray  # (0, N_RECORD): the stepper records no contact table


class Control(NamedTuple):
    """Numbers that steer :func:`advance` (all in current simulation units).

    The fields after ``fire_falpha`` default to fricjam 0.1's behaviour.
    """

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
    p_switch: float  # INFLATE_SWITCH: below p_switch * p_target inflate at rate_fast
    rate_fast: float  # largest inflation rate [1/t0]
    rate_slow: float  # feedback gain near the target [1/t0]
    fire_nmin: int  # FIRE: positive steps before dt grows (and the FIRE 2.0 initial delay)
    fire_finc: float
    fire_fdec: float
    fire_alpha0: float
    fire_falpha: float
    inflation: int = INFLATE_SWITCH  # inflation law (INFLATE_SWITCH or INFLATE_RAMP)
    p_slow: float = 1.0  # INFLATE_RAMP: below p_slow * p_target the rate grows as 1 / x
    grow_max: float = 0.0  # largest d ln s per step (0: no cap)
    fire_dtmin: float = 0.0  # FIRE: smallest dt, in units of the MD step c_dt / sqrt(k/m)
    fire_backtrack: bool = False  # FIRE 2.0 inertia correction on P <= 0
    fire_delay: bool = False  # FIRE 2.0: no dt decrease in the first fire_nmin steps


@njit
def _inverse_mass_scale(s, mass_exp):
    """``s^-mass_exp`` for the exponents of :data:`fricjam.core.grains.MASS_EXPONENT` (3 or 2), by
    multiplication."""
    return 1.0 / (s * s * s) if mass_exp == 3.0 else 1.0 / (s * s)


@njit
def rebuild(st, h, hinv, skin, n_pairs):
    """Rebuild the pair list into the scratch arrays, carry history over, copy back (positions
    are wrapped into the cell first).  Returns ``(count, status)``; on :data:`OVERFLOW` the list
    is unchanged and the pair arrays must hold ``count`` rows."""
    pos, pairs, new = st.pos, st.pairs, st.scratch
    wrap_inplace(pos, h, hinv)
    count, status = build_pairs(pos, st.radii, h, hinv, skin, new.i, new.j)
    if status != OK:
        return count, OVERFLOW
    remap_history(pairs, n_pairs, new, count)
    pairs.i[:count] = new.i[:count]
    pairs.j[:count] = new.j[:count]
    pairs.hist[:count] = new.hist[:count]
    st.xb[:] = pos
    return count, OK


@njit
def rebuild_threaded(st, h, hinv, skin, n_pairs):
    """:func:`rebuild`, plus the incidence list of the threaded force loop."""
    count, status = rebuild(st, h, hinv, skin, n_pairs)
    if status == OK:
        incidence(st.pos.shape[0], st.pairs, count, st.gather)
    return count, status


# -- the loops over grains, each compiled serial and threaded --------------------------------
# (they take their arrays one by one: numba 0.68's parallel code lost writes to arrays unpacked
# from a tuple argument)

def _kick_drift_py(pos, vel, theta, omega, force, torque, du, dth, xb, inv_m0, inv_i0, dt, keep,
                   keep_r, inv_sm, inv_si, frictional, grow, s, r0, radii, partial):
    """Steps 1-2 in place, the inflated radii ``s r0`` included if ``grow``; per block, the
    largest squared displacement since the last list build and the sum of the positions (a
    non-finite check) in ``partial[:, :2]``."""
    n = pos.shape[0]
    half = 0.5 * dt
    for b in prange(partial.shape[0]):
        dmax2 = 0.0
        chk = 0.0
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            im = inv_m0[i] * inv_sm
            vel[i, 0] = keep * vel[i, 0] + half * force[i, 0] * im
            vel[i, 1] = keep * vel[i, 1] + half * force[i, 1] * im
            du[i, 0] = dt * vel[i, 0]
            du[i, 1] = dt * vel[i, 1]
            pos[i, 0] += du[i, 0]
            pos[i, 1] += du[i, 1]
            ex = pos[i, 0] - xb[i, 0]
            ey = pos[i, 1] - xb[i, 1]
            dmax2 = max(dmax2, ex * ex + ey * ey)
            chk += pos[i, 0] + pos[i, 1]
            if frictional:
                omega[i] = keep_r * omega[i] + half * torque[i] * inv_i0[i] * inv_si
                dth[i] = dt * omega[i]
                theta[i] += dth[i]
            if grow:
                radii[i] = s * r0[i]
        partial[b, 0] = dmax2
        partial[b, 1] = chk


@njit(inline="always")
def _kick_block(b, vel, omega, force, torque, stiff, inv_m0, inv_i0, half, damp, damp_r, inv_sm,
                inv_si, frictional, fire, partial):
    """Step 5 in place for the grains of block ``b``; in ``partial[b]`` the largest k/m, the sum
    of forces and torques (a non-finite check) and, if ``fire``, FIRE's sums F.v + tau.omega,
    |v|^2, |F|^2, |omega|^2, |tau|^2 of the kicked velocities."""
    rate = 0.0
    chk = 0.0
    pw = 0.0
    vv = 0.0
    ff = 0.0
    ww = 0.0
    tt = 0.0
    for i in range(b * BLOCK, min(vel.shape[0], (b + 1) * BLOCK)):
        im = inv_m0[i] * inv_sm
        vel[i, 0] = (vel[i, 0] + half * force[i, 0] * im) * damp
        vel[i, 1] = (vel[i, 1] + half * force[i, 1] * im) * damp
        rate = max(rate, stiff[i] * im)
        chk += force[i, 0] + force[i, 1]
        if frictional:
            omega[i] = (omega[i] + half * torque[i] * inv_i0[i] * inv_si) * damp_r
            chk += torque[i]
        if fire:
            pw += force[i, 0] * vel[i, 0] + force[i, 1] * vel[i, 1] + torque[i] * omega[i]
            vv += vel[i, 0] ** 2 + vel[i, 1] ** 2
            ff += force[i, 0] ** 2 + force[i, 1] ** 2
            ww += omega[i] ** 2
            tt += torque[i] ** 2
    partial[b, 0] = rate
    partial[b, 1] = chk
    partial[b, 2] = pw
    partial[b, 3] = vv
    partial[b, 4] = ff
    partial[b, 5] = ww
    partial[b, 6] = tt


@njit
def _kick(vel, omega, force, torque, stiff, inv_m0, inv_i0, half, damp, damp_r, inv_sm, inv_si,
          frictional, fire, partial):
    """Step 5 in place, block by block (:func:`_kick_block`; serial: the threaded stepper kicks in
    :func:`_gather_and_kick`)."""
    for b in range(partial.shape[0]):
        _kick_block(b, vel, omega, force, torque, stiff, inv_m0, inv_i0, half, damp, damp_r,
                    inv_sm, inv_si, frictional, fire, partial)


def _fire_update_py(pos, vel, theta, omega, force, torque, du, dth, keep, cv, cw, back):
    """FIRE's velocity update ``v <- keep v + cv F`` (omega likewise with ``cw``), after moving
    back by ``back v`` (recorded as the displacement ``du``) if ``back > 0``."""
    for i in prange(pos.shape[0]):
        if back > 0.0:
            du[i, 0] = -back * vel[i, 0]
            du[i, 1] = -back * vel[i, 1]
            pos[i, 0] += du[i, 0]
            pos[i, 1] += du[i, 1]
            dth[i] = -back * omega[i]
            theta[i] += dth[i]
        vel[i, 0] = keep * vel[i, 0] + cv * force[i, 0]
        vel[i, 1] = keep * vel[i, 1] + cv * force[i, 1]
        omega[i] = keep * omega[i] + cw * torque[i]


_kick_drift, _fire_update = (njit(f) for f in (_kick_drift_py, _fire_update_py))
_kick_drift_threaded, _fire_update_threaded = (
    njit_parallel(variant(f, f.__name__[:-3] + "_threaded"))
    for f in (_kick_drift_py, _fire_update_py))


@njit
def _evaluate(st, law, inv_ci, h, hinv, n_pairs):
    """Forces of the current state (serial)."""
    return contact_forces(st.pos, st.radii, h, hinv, st.pairs, n_pairs, st.moved, law, inv_ci,
                          st.loads, st.table)


@njit
def _evaluate_threaded(st, law, inv_ci, h, hinv, n_pairs):
    """Forces of the current state (threaded, bit-identical to :func:`_evaluate`)."""
    return contact_forces_threaded(st.pos, st.radii, h, hinv, st.pairs, n_pairs, st.moved, law,
                                   inv_ci, st.loads, st.gather)


@njit
def _forces_and_kick(st, law, inv_ci, h, hinv, n_pairs, half, damp, damp_r, inv_sm, inv_si,
                     frictional, fire, partial):
    """Steps 4-5, serial: the forces of the current state, then the implicit half kick
    (:func:`_kick_block`).  Returns ``(virial, n_contacts)``."""
    virial, ncont = _evaluate(st, law, inv_ci, h, hinv, n_pairs)
    _kick(st.vel, st.omega, st.loads.force, st.loads.torque, st.loads.stiff, st.inv_m0,
          st.inv_i0, half, damp, damp_r, inv_sm, inv_si, frictional, fire, partial)
    return virial, ncont


@njit_parallel
def _gather_and_kick(vel, omega, force, torque, stiff, inv_m0, inv_i0, half, damp, damp_r, inv_sm,
                     inv_si, frictional, fire, partial, first, offsets, entries, buf):
    # one parallel region: each block gathers its grains' loads, then kicks them
    n = vel.shape[0]
    for b in prange(partial.shape[0]):
        for g in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            gather_grain(g, force, torque, stiff, first, offsets, entries, buf)
        _kick_block(b, vel, omega, force, torque, stiff, inv_m0, inv_i0, half, damp, damp_r,
                    inv_sm, inv_si, frictional, fire, partial)


@njit
def _forces_and_kick_threaded(st, law, inv_ci, h, hinv, n_pairs, half, damp, damp_r, inv_sm,
                              inv_si, frictional, fire, partial):
    """:func:`_forces_and_kick` on all threads, bit for bit: the pair pass of the threaded force
    loop, then the gather and the kick of each block of grains in one parallel region."""
    pairs, loads, gather = st.pairs, st.loads, st.gather
    pair_pass(st.pos, st.radii, h, hinv, pairs.i, pairs.j, pairs.hist, n_pairs, st.moved, law,
              inv_ci, gather.buf)
    _gather_and_kick(st.vel, st.omega, loads.force, loads.torque, loads.stiff, st.inv_m0,
                     st.inv_i0, half, damp, damp_r, inv_sm, inv_si, frictional, fire, partial,
                     gather.first, gather.offsets, gather.entries, gather.buf)
    return pair_totals(gather.buf, n_pairs)


# -- one step and many: one source each, compiled with the serial or the threaded loops -------

def _finish_step_py(st, ctl, law, inv_ci, mass_exp, h, hinv, p_norm, sc, partial):
    """Forces, implicit half kick, FIRE and the next time step (steps 4-7).

    Returns False if a force or the virial is not finite.
    """
    pos, vel, theta, omega = st.pos, st.vel, st.theta, st.omega
    force, torque, _ = st.loads
    du, dth, _ = st.moved
    nb = partial.shape[0]
    s = sc[S_SCALE]
    dt = sc[S_DT]
    inv_sm = _inverse_mass_scale(s, mass_exp)
    half = 0.5 * dt
    fire = ctl.dt_fixed <= 0.0 and ctl.mode == MODE_FIRE
    virial, ncont = _forces_and_kick(st, law, inv_ci, h, hinv, int(sc[S_NPAIRS]), half,
                                     1.0 / (1.0 + ctl.gamma * half), 1.0 / (1.0 + ctl.gamma_r * half),
                                     inv_sm, inv_sm / (s * s), law.frictional, fire, partial)
    sc[S_VIRIAL] = virial
    sc[S_PRESSURE] = virial * p_norm / s
    sc[S_CONTACTS] = ncont
    rate = ctl.rate_floor
    chk = virial
    for b in range(nb):
        rate = max(rate, partial[b, 0])
        chk += partial[b, 1]
    sc[S_RATE] = rate
    if not math.isfinite(chk):
        return False
    if ctl.dt_fixed > 0.0:
        sc[S_DT] = ctl.dt_fixed
        return True
    if ctl.mode != MODE_FIRE:
        sc[S_DT] = ctl.c_dt / math.sqrt(rate)
        return True
    power = 0.0
    vv = 0.0
    ff = 0.0
    ww = 0.0
    tt = 0.0
    for b in range(nb):
        power += partial[b, 2]
        vv += partial[b, 3]
        ff += partial[b, 4]
        ww += partial[b, 5]
        tt += partial[b, 6]
    sc[S_FIRE_AGE] += 1.0
    a = sc[S_FIRE_ALPHA]
    if power > 0.0:  # mix: v <- (1 - a) v + a |v| F / |F|
        _fire_update(pos, vel, theta, omega, force, torque, du, dth, 1.0 - a,
                     a * math.sqrt(vv / ff) if ff > 0.0 else 0.0,
                     a * math.sqrt(ww / tt) if tt > 0.0 else 0.0, 0.0)
        sc[S_FIRE_NPOS] += 1.0
        if sc[S_FIRE_NPOS] > ctl.fire_nmin:
            sc[S_FIRE_DT] = sc[S_FIRE_DT] * ctl.fire_finc
            sc[S_FIRE_ALPHA] = a * ctl.fire_falpha
    else:  # stop, after half a step back with the FIRE 2.0 inertia correction
        back = half if ctl.fire_backtrack else 0.0
        _fire_update(pos, vel, theta, omega, force, torque, du, dth, 0.0, 0.0, 0.0, back)
        if back > 0.0:
            # the backtrack is a displacement like any other: the tangential springs are
            # advanced by it at once, with the forces of the new positions
            virial, ncont = _evaluate(st, law, inv_ci, h, hinv, int(sc[S_NPAIRS]))
            sc[S_VIRIAL] = virial
            sc[S_PRESSURE] = virial * p_norm / s
            sc[S_CONTACTS] = ncont
            chk = virial
            for i in range(force.shape[0]):
                chk += force[i, 0] + force[i, 1] + torque[i]
            if not math.isfinite(chk):
                return False
        if not (ctl.fire_delay and sc[S_FIRE_AGE] <= ctl.fire_nmin):
            sc[S_FIRE_DT] = max(sc[S_FIRE_DT] * ctl.fire_fdec,
                                ctl.fire_dtmin * ctl.c_dt / math.sqrt(rate))
            sc[S_FIRE_ALPHA] = ctl.fire_alpha0
        sc[S_FIRE_NPOS] = 0.0
    sc[S_FIRE_DT] = min(sc[S_FIRE_DT], ctl.c_fire / math.sqrt(rate))
    sc[S_DT] = sc[S_FIRE_DT]
    return True


@njit
def _inflated_scale(ctl, x, s, dt):
    """The radius scale after one inflation step of ``dt`` from ``s`` at pressure ``x`` p_target
    (step 2)."""
    r_max = ctl.rate_fast
    if ctl.grow_max > 0.0:
        r_max = min(r_max, ctl.grow_max * s / dt)
    if ctl.inflation == INFLATE_SWITCH:
        rate = ctl.rate_fast if x < ctl.p_switch else ctl.rate_slow * (1.0 - x)
    elif x >= ctl.p_slow:
        rate = ctl.rate_slow * (1.0 - x)
    elif x * r_max <= ctl.rate_slow * (1.0 - x) * ctl.p_slow:  # x = 0 included
        rate = r_max
    else:
        rate = ctl.rate_slow * (1.0 - x) * ctl.p_slow / x
    rate = min(max(rate, -r_max), r_max)
    return s * math.exp(rate * dt / s)


def _advance_py(st, ctl, law, inv_ci, mass_exp, h, hinv, p_norm, sc, n_steps):
    """Run up to ``n_steps`` steps in place.

    Parameters
    ----------
    st : State
        The arrays, advanced in place; ``st.loads`` must be those of the current positions.
    ctl : Control
    law : LawParams
    inv_ci : float
        1 / c_I.
    mass_exp : float
        Masses scale as ``s^mass_exp`` with the radius scale (3 for spheres, 2 for discs).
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
        0 when all steps ran; :data:`fricjam.dem.neighbors.OVERFLOW` if the pair arrays must grow
        (the step in progress is completed by the next call, after reallocation);
        :data:`NONFINITE` if a position, force or torque stopped being finite in step
        ``sc[S_STEPS]`` (counted; the state is that of the failed step).
    """
    pos, vel, theta, omega, r0, radii = st.pos, st.vel, st.theta, st.omega, st.r0, st.radii
    force, torque, _ = st.loads
    du, dth, _ = st.moved
    nb = (pos.shape[0] + BLOCK - 1) // BLOCK
    partial = np.zeros((nb, 7))
    r0max = r0.max()
    if sc[S_PENDING] > 0.0 and n_steps > 0:  # a rebuild that overflowed: redo it, larger
        count, status = rebuild(st, h, hinv, ctl.skin, int(sc[S_NPAIRS]))
        if status != OK:
            sc[S_NEEDED] = count
            return OVERFLOW
        sc[S_NPAIRS] = count
        sc[S_SCALE_BUILD] = sc[S_SCALE]
        sc[S_BUILDS] += 1.0
        sc[S_PENDING] = 0.0
        ok = _finish_step(st, ctl, law, inv_ci, mass_exp, h, hinv, p_norm, sc, partial)
        sc[S_STEPS] += 1.0
        if not ok:
            return NONFINITE
        n_steps -= 1
    for _ in range(n_steps):
        dt = sc[S_DT]
        s = sc[S_SCALE]
        inv_sm = _inverse_mass_scale(s, mass_exp)
        # the inflated scale depends only on the last pressure, so the drift loop sets the radii
        grown = _inflated_scale(ctl, sc[S_PRESSURE] / ctl.p_target, s, dt) if ctl.inflate else s
        _kick_drift(pos, vel, theta, omega, force, torque, du, dth, st.xb, st.inv_m0, st.inv_i0, dt,
                    1.0 - ctl.gamma * 0.5 * dt, 1.0 - ctl.gamma_r * 0.5 * dt, inv_sm,
                    inv_sm / (s * s), law.frictional, ctl.inflate, grown, r0, radii, partial)
        s = grown
        sc[S_SCALE] = s
        dmax2 = 0.0
        chk = 0.0
        for b in range(nb):
            dmax2 = max(dmax2, partial[b, 0])
            chk += partial[b, 1]
        if not math.isfinite(chk):
            sc[S_STEPS] += 1.0
            return NONFINITE
        sc[S_TIME] += dt
        growth = 2.0 * max(s - sc[S_SCALE_BUILD], 0.0) * r0max
        if 2.0 * math.sqrt(dmax2) + growth > ctl.skin:
            count, status = rebuild(st, h, hinv, ctl.skin, int(sc[S_NPAIRS]))
            if status != OK:
                sc[S_PENDING] = 1.0
                sc[S_NEEDED] = count
                return OVERFLOW
            sc[S_NPAIRS] = count
            sc[S_SCALE_BUILD] = s
            sc[S_BUILDS] += 1.0
        ok = _finish_step(st, ctl, law, inv_ci, mass_exp, h, hinv, p_norm, sc, partial)
        sc[S_STEPS] += 1.0
        if not ok:
            return NONFINITE
    return 0


_finish_step = njit(_finish_step_py)
advance = njit(_advance_py)
_finish_step_threaded = njit(variant(
    _finish_step_py, "_finish_step_threaded", _evaluate=_evaluate_threaded,
    _forces_and_kick=_forces_and_kick_threaded, _fire_update=_fire_update_threaded))
advance_threaded = njit(variant(
    _advance_py, "advance_threaded", _finish_step=_finish_step_threaded,
    rebuild=rebuild_threaded, _kick_drift=_kick_drift_threaded))
