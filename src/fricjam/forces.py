"""The DEM force loop: contact geometry -> contact law -> forces, torques and virial.

One function, :func:`contact_forces`, serves the time stepper, the packing's contact table and the
tests: it evaluates every listed pair with the law of :mod:`fricjam.contact`, advances the
tangential history by the position and angle increments of the last step, and optionally records
per-contact data.
"""

import math

import numpy as np

from ._jit import njit
from .box import min_image
from .contact import H_A, H_FT, H_XI, hertz, hertz_energy, lever_arms, tangential_update

# columns of the per-pair record written when ``record`` is True
(R_DELTA, R_FN, R_FT, R_KN, R_KT, R_NX, R_NY, R_R, R_LI, R_LJ, R_LAM_I, R_LAM_J,
 R_SLIDE) = range(13)
N_RECORD = 13
#: the ``affine`` argument of :func:`contact_forces` when the cell does not deform (read-only by
#: convention: a read-only flag would make numba compile a second specialization)
NO_STRAIN = np.zeros((2, 2))


@njit
def contact_forces(pos, du, dtheta, affine, radii, h, hinv, pi, pj, n_pairs, hist, law, inv_ci,
                   force, torque, stiff, record, out):
    """Evaluate all contacts of a half pair list, in place.

    Parameters
    ----------
    pos : ndarray, shape (N, 2)
        Positions after the step [length].
    du : ndarray, shape (N, 2)
        Displacements of the last step, the source of the tangential slip [length].
    dtheta : ndarray, shape (N,)
        Rotations of the last step, counter-clockwise [rad].
    affine : ndarray, shape (2, 2)
        Affine part of the relative displacements, as a map from the current branch vector r of
        a pair to its increment: ``I - (I + eps)^-1`` after a homogeneous strain ``eps`` of cell
        and positions (images follow, so a pair across the boundary gets ``eps r_old`` too), zero
        otherwise (:data:`NO_STRAIN`).
    radii : ndarray, shape (N,)
        Current radii [length].
    h, hinv : ndarray, shape (2, 2)
        Cell matrix and inverse.
    pi, pj : ndarray of int64
        Pair list (first ``n_pairs`` entries used).
    hist : ndarray, shape (capacity, 3)
        Contact history (see :mod:`fricjam.contact`), advanced in place; rows of open pairs are
        reset to zero.
    law : LawParams
    inv_ci : float
        1 / c_I, with I = c_I m R^2; enters the stiffness rate used for the time step.
    force : ndarray, shape (N, 2)
        Output net contact force per grain [force] (overwritten).
    torque : ndarray, shape (N,)
        Output net contact torque per grain [force * length] (overwritten).
    stiff : ndarray, shape (N,)
        Output sum over the grain's contacts of k_n + k_t / c_I [force / length] (overwritten).
    record : bool
        If True, write per-pair data into ``out`` (columns ``R_*`` of this module).
    out : ndarray, shape (capacity, 13)
        Per-pair record; untouched when ``record`` is False.

    Returns
    -------
    virial : float
        Sum over contacts of f_n r [force * length]; the pressure is virial / (2 A).
    n_contacts : int
        Number of overlapping pairs.
    """
    force[:] = 0.0
    torque[:] = 0.0
    stiff[:] = 0.0
    virial = 0.0
    n_contacts = 0
    for p in range(n_pairs):
        i = pi[p]
        j = pj[p]
        dx, dy = min_image(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1], h, hinv)
        r2 = dx * dx + dy * dy
        rsum = radii[i] + radii[j]
        if r2 >= rsum * rsum:
            hist[p, H_FT] = 0.0
            hist[p, H_XI] = 0.0
            hist[p, H_A] = 0.0
            if record:
                out[p, :] = 0.0
            continue
        n_contacts += 1
        r = math.sqrt(r2)
        nx = dx / r
        ny = dy / r
        delta = rsum - r
        rstar = radii[i] * radii[j] / rsum
        f_n, k_n = hertz(delta, rstar, law)
        fx = f_n * nx
        fy = f_n * ny
        f_t = 0.0
        k_t = 0.0
        l_i = 0.0
        l_j = 0.0
        lam_i = 0.0
        lam_j = 0.0
        sliding = False
        if law.frictional:
            k_t = law.kt_ratio * k_n
            l_i, l_j, lam_i, lam_j = lever_arms(radii[i], radii[j], r, delta, law)
            # t = (-ny, nx); slip of the contact point of j relative to i
            rel_x = du[j, 0] - du[i, 0] + affine[0, 0] * dx + affine[0, 1] * dy
            rel_y = du[j, 1] - du[i, 1] + affine[1, 0] * dx + affine[1, 1] * dy
            dxi = -ny * rel_x + nx * rel_y - (l_i * dtheta[i] + l_j * dtheta[j])
            f_t, sliding = tangential_update(hist[p], math.sqrt(rstar * delta), k_t, dxi, f_n, law)
            fx -= f_t * ny
            fy += f_t * nx
            torque[i] -= l_i * f_t
            torque[j] -= l_j * f_t
        force[j, 0] += fx
        force[j, 1] += fy
        force[i, 0] -= fx
        force[i, 1] -= fy
        ks = k_n + k_t * inv_ci
        stiff[i] += ks
        stiff[j] += ks
        virial += f_n * r
        if record:
            out[p, R_DELTA] = delta
            out[p, R_FN] = f_n
            out[p, R_FT] = f_t
            out[p, R_KN] = k_n
            out[p, R_KT] = k_t
            out[p, R_NX] = nx
            out[p, R_NY] = ny
            out[p, R_R] = r
            out[p, R_LI] = l_i
            out[p, R_LJ] = l_j
            out[p, R_LAM_I] = lam_i
            out[p, R_LAM_J] = lam_j
            out[p, R_SLIDE] = 1.0 if sliding else 0.0
    return virial, n_contacts


@njit
def elastic_energy(pos, radii, h, hinv, pi, pj, n_pairs, law):
    """Total Hertz energy sum (2/5) f_n delta over the listed pairs [force * length].

    The normal part only: the energy of a frictionless packing, used to check the virial pressure
    and energy conservation.
    """
    u = 0.0
    for p in range(n_pairs):
        i = pi[p]
        j = pj[p]
        dx, dy = min_image(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1], h, hinv)
        rsum = radii[i] + radii[j]
        r2 = dx * dx + dy * dy
        if r2 < rsum * rsum:
            u += hertz_energy(rsum - math.sqrt(r2), radii[i] * radii[j] / rsum, law)
    return u
