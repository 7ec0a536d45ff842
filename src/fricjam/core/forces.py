"""The DEM force loop: contact geometry -> contact law -> forces, torques and virial.

:func:`frictional_contact` (and :func:`frictionless_contact`) evaluate one overlapping pair with
the law of :mod:`fricjam.core.contact`, advancing its tangential history by the position and angle
increments of the last step.  Two loops use them:

* :func:`contact_forces`, serial: scatters each pair's force into both grains, in pair order, and
  optionally records per-contact data (the packing's contact table, the tests);
* :func:`contact_forces_threaded`: one parallel pass over pairs writes each pair's contribution,
  then one parallel pass over grains gathers them *in pair order*.  The list is sorted by
  (i, j), so the pairs in which grain g is the second grain (i < g) all come before those in
  which it is the first: the gather adds the former through the incidence list of
  :func:`incidence` (ascending), then the latter, which are the contiguous rows
  ``first[g]:first[g + 1]``.  Every grain therefore adds the same numbers in the same order as
  the serial scatter, and the virial is summed serially over pairs: the two loops give
  bit-identical forces, torques, stiffnesses and virials, for any number of threads.  (An open
  pair contributes zeros, so the gather does not branch on it: from a sum that starts at +0.0,
  adding +-0.0 changes no bit.)  Its parts, :func:`pair_pass`, :func:`gather_grain` and
  :func:`pair_totals`, are also what the threaded time stepper calls, with the gather and the
  velocity kick of each block of grains in one parallel region (:mod:`fricjam.dem.integrate`).

The loops take their arrays in named bundles: the pair list with its history
(:class:`PairList`), the motion since the last evaluation (:class:`Increments`), the per-grain
outputs (:class:`GrainLoads`) and the threaded loop's incidence list (:class:`Gather`).
"""

import math
from typing import NamedTuple

import numpy as np
from numba import prange

from .._jit import njit, njit_parallel
from .box import min_image
from . import contact as _law
from .contact import H_A, H_FT, H_XI

# the contact law's pair functions, compiled (their one definition is in fricjam.core.contact)
hertz, hertz_energy, lever_arms, tangential_update = (
    njit(f) for f in (_law.hertz, _law.hertz_energy, _law.lever_arms, _law.tangential_update))

# columns of the per-pair record written into a non-empty ``table``
(R_DELTA, R_FN, R_FT, R_KN, R_KT, R_NX, R_NY, R_R, R_LI, R_LJ, R_LAM_I, R_LAM_J,
 R_SLIDE) = range(13)
N_RECORD = 13
# columns of the per-pair contributions of the threaded loop (all zero for an open pair, but for
# B_TOUCH: 1 for a contact)
B_FX, B_FY, B_TI, B_TJ, B_KS, B_VIR, B_TOUCH = range(7)
N_BUFFER = 7
#: the ``affine`` increment of :class:`Increments` when the cell does not deform (read-only by
#: convention: a read-only flag would make numba compile a second specialization)
NO_STRAIN = np.zeros((2, 2))


# -- the bundles the kernels take (numba compiles a NamedTuple of arrays like the arrays) --------
class PairList(NamedTuple):
    """A half pair list (i < j, sorted by (i, j)) and the contact history of its rows.

    The first ``n_pairs`` rows are in use; the arrays have room for more.
    """

    i: np.ndarray  # int64, (capacity,)
    j: np.ndarray  # int64, (capacity,)
    hist: np.ndarray  # float64, (capacity, N_HISTORY): tangential history (fricjam.core.contact)


class Increments(NamedTuple):
    """How the grains and the cell moved since the contacts were last evaluated: the source of
    tangential slip."""

    du: np.ndarray  # (N, 2) displacements [length]
    dtheta: np.ndarray  # (N,) rotations, counter-clockwise [rad]
    # (2, 2) affine part of the relative displacements, a map from the current branch vector r of
    # a pair to its increment: I - (I + eps)^-1 after a homogeneous strain eps of cell and
    # positions (images follow, so a pair across the boundary gets eps r_old too), else NO_STRAIN
    affine: np.ndarray


class GrainLoads(NamedTuple):
    """Per-grain sums of the force loop (overwritten by every evaluation)."""

    force: np.ndarray  # (N, 2) net contact force [force]
    torque: np.ndarray  # (N,) net contact torque [force * length]
    stiff: np.ndarray  # (N,) sum over contacts of k_n + k_t / c_I [force / length]


class Gather(NamedTuple):
    """The incidence list of the threaded loop (:func:`incidence`) and its scratch."""

    first: np.ndarray  # int64, (N + 1,): the pairs (g, j) are rows first[g]:first[g + 1]
    offsets: np.ndarray  # int64, (N + 1,): the pairs (i, g) are entries[offsets[g]:offsets[g + 1]]
    entries: np.ndarray  # int64, (>= n_pairs,): pair indices, ascending within each grain
    buf: np.ndarray  # (>= n_pairs, N_BUFFER): per-pair contributions


@njit
def separation(p, pos, radii, h, hinv, pairs):
    """Minimum-image branch vector (dx, dy) from i to j of listed pair ``p``, its square length
    and the sum of the radii."""
    i = pairs.i[p]
    j = pairs.j[p]
    dx, dy = min_image(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1], h, hinv)
    return dx, dy, dx * dx + dy * dy, radii[i] + radii[j]


@njit
def open_pair(p, hist):
    """Delete the tangential history of a listed pair that does not touch."""
    hist[p, H_FT] = 0.0
    hist[p, H_XI] = 0.0
    hist[p, H_A] = 0.0


@njit
def normal_contact(p, dx, dy, r2, rsum, radii, pairs, law):
    """Normal part of listed pair ``p`` whose grains overlap (``r2 < rsum^2``, from
    :func:`separation`): ``(delta, f_n, k_n, nx, ny, r, rstar)``, the overlap, Hertz force and
    stiffness, unit normal i -> j, centre distance and effective radius."""
    r = math.sqrt(r2)
    delta = rsum - r
    rstar = radii[pairs.i[p]] * radii[pairs.j[p]] / rsum
    f_n, k_n = hertz(delta, rstar, law)
    return delta, f_n, k_n, dx / r, dy / r, r, rstar


@njit
def frictionless_contact(p, dx, dy, r2, rsum, radii, pairs, moved, law):
    """:func:`frictional_contact` for a law without tangential force (no history is kept)."""
    delta, f_n, k_n, nx, ny, r, rstar = normal_contact(p, dx, dy, r2, rsum, radii, pairs, law)
    return delta, f_n, 0.0, k_n, 0.0, nx, ny, r, 0.0, 0.0, 0.0, 0.0, False


@njit
def frictional_contact(p, dx, dy, r2, rsum, radii, pairs, moved, law):
    """Evaluate listed pair ``p`` whose grains overlap, advancing its history row in place.

    ``dx, dy, r2, rsum`` come from :func:`separation`; the other arguments are those of
    :func:`contact_forces`.  (The loops branch on ``law.frictional`` between this function and
    :func:`frictionless_contact`: a branch inside one function made numba's code 4x slower.)

    Returns
    -------
    tuple
        ``(delta, f_n, f_t, k_n, k_t, nx, ny, r, l_i, l_j, lam_i, lam_j, sliding)``: the overlap,
        normal and tangential force (on j, along n and t = z x n), stiffnesses, unit normal
        i -> j, centre distance, lever arms and their rates d l / d r, and whether the Coulomb
        cap was hit.
    """
    delta, f_n, k_n, nx, ny, r, rstar = normal_contact(p, dx, dy, r2, rsum, radii, pairs, law)
    i = pairs.i[p]
    j = pairs.j[p]
    du, dtheta, affine = moved
    k_t = law.kt_ratio * k_n
    l_i, l_j, lam_i, lam_j = lever_arms(radii[i], radii[j], r, delta, law)
    # t = (-ny, nx); slip of the contact point of j relative to i
    rel_x = du[j, 0] - du[i, 0] + affine[0, 0] * dx + affine[0, 1] * dy
    rel_y = du[j, 1] - du[i, 1] + affine[1, 0] * dx + affine[1, 1] * dy
    dxi = -ny * rel_x + nx * rel_y - (l_i * dtheta[i] + l_j * dtheta[j])
    f_t, sliding = tangential_update(pairs.hist[p], math.sqrt(rstar * delta), k_t, dxi, f_n, law)
    return delta, f_n, f_t, k_n, k_t, nx, ny, r, l_i, l_j, lam_i, lam_j, sliding


@njit
def pair_contact(p, dx, dy, r2, rsum, radii, pairs, moved, law):
    """One overlapping pair by the law's kind (:func:`frictional_contact` or
    :func:`frictionless_contact`), the same tuple from both; the serial and threaded loops share it."""
    if law.frictional:
        return frictional_contact(p, dx, dy, r2, rsum, radii, pairs, moved, law)
    return frictionless_contact(p, dx, dy, r2, rsum, radii, pairs, moved, law)


@njit
def contact_forces(pos, radii, h, hinv, pairs, n_pairs, moved, law, inv_ci, loads, table):
    """Evaluate all contacts of a half pair list, in place (serial).

    Parameters
    ----------
    pos : ndarray, shape (N, 2)
        Positions after the step [length].
    radii : ndarray, shape (N,)
        Current radii [length].
    h, hinv : ndarray, shape (2, 2)
        Cell matrix and inverse.
    pairs : PairList
        The pair list, first ``n_pairs`` rows used; its contact history is advanced in place, and
        the rows of open pairs are reset to zero.
    n_pairs : int
    moved : Increments
        The motion since the last evaluation, the source of the tangential slip.
    law : LawParams
    inv_ci : float
        1 / c_I, with I = c_I m R^2; enters the stiffness rate used for the time step.
    loads : GrainLoads
        Output per-grain force, torque and stiffness sums (overwritten).
    table : ndarray, shape (capacity, N_RECORD) or (0, N_RECORD)
        Per-pair record (columns ``R_*`` of this module), written when it has rows.

    Returns
    -------
    virial : float
        Sum over contacts of f_n r [force * length]; the pressure is virial / (2 A).
    n_contacts : int
        Number of overlapping pairs.
    """
    force, torque, stiff = loads
    force[:] = 0.0
    torque[:] = 0.0
    stiff[:] = 0.0
    record = table.shape[0] > 0
    virial = 0.0
    n_contacts = 0
    for p in range(n_pairs):
        dx, dy, r2, rsum = separation(p, pos, radii, h, hinv, pairs)
        if r2 >= rsum * rsum:
            open_pair(p, pairs.hist)
            if record:
                table[p, :] = 0.0
            continue
        (delta, f_n, f_t, k_n, k_t, nx, ny, r, l_i, l_j, lam_i, lam_j,
         sliding) = pair_contact(p, dx, dy, r2, rsum, radii, pairs, moved, law)
        if record:
            table[p, R_DELTA] = delta
            table[p, R_FN] = f_n
            table[p, R_FT] = f_t
            table[p, R_KN] = k_n
            table[p, R_KT] = k_t
            table[p, R_NX] = nx
            table[p, R_NY] = ny
            table[p, R_R] = r
            table[p, R_LI] = l_i
            table[p, R_LJ] = l_j
            table[p, R_LAM_I] = lam_i
            table[p, R_LAM_J] = lam_j
            table[p, R_SLIDE] = 1.0 if sliding else 0.0
        n_contacts += 1
        i = pairs.i[p]
        j = pairs.j[p]
        fx = f_n * nx - f_t * ny
        fy = f_n * ny + f_t * nx
        force[j, 0] += fx
        force[j, 1] += fy
        force[i, 0] -= fx
        force[i, 1] -= fy
        torque[i] -= l_i * f_t
        torque[j] -= l_j * f_t
        ks = k_n + k_t * inv_ci
        stiff[i] += ks
        stiff[j] += ks
        virial += f_n * r
    return virial, n_contacts


@njit
def incidence(n, pairs, n_pairs, gather):
    """Where each grain's pairs are, for the threaded gather (two CSR indices of a sorted list).

    Parameters
    ----------
    n : int
        Number of grains.
    pairs : PairList
        Pair list sorted by (i, j) (first ``n_pairs`` rows used).
    n_pairs : int
    gather : Gather
        Output ``first``, ``offsets`` and ``entries``: the pairs (g, j) are the rows
        ``first[g]:first[g + 1]``, the pairs (i, g) are ``entries[offsets[g]:offsets[g + 1]]``,
        ascending.
    """
    pi, pj = pairs.i, pairs.j
    first, offsets, entries = gather.first, gather.offsets, gather.entries
    first[:] = 0
    offsets[:] = 0
    for p in range(n_pairs):
        first[pi[p] + 1] += 1
        offsets[pj[p] + 1] += 1
    for g in range(n):
        first[g + 1] += first[g]
        offsets[g + 1] += offsets[g]
    fill = offsets[:n].copy()
    for p in range(n_pairs):
        entries[fill[pj[p]]] = p
        fill[pj[p]] += 1


@njit
def contact_forces_threaded(pos, radii, h, hinv, pairs, n_pairs, moved, law, inv_ci, loads, gather):
    """:func:`contact_forces` (without the record) on all threads, with bit-identical results.

    ``gather`` holds the incidence list of the current pairs (:func:`incidence`) and the scratch
    of the per-pair contributions.  Returns ``(virial, n_contacts)``.
    """
    # the parallel loops take their arrays one by one: numba 0.68's parallel code loses writes to
    # arrays unpacked from a tuple argument (here: every stiffness sum)
    pair_pass(pos, radii, h, hinv, pairs.i, pairs.j, pairs.hist, n_pairs, moved, law, inv_ci,
              gather.buf)
    _gather_loads(loads.force, loads.torque, loads.stiff, gather.first, gather.offsets,
                  gather.entries, gather.buf)
    return pair_totals(gather.buf, n_pairs)


@njit_parallel
def pair_pass(pos, radii, h, hinv, pi, pj, hist, n_pairs, moved, law, inv_ci, buf):
    """The threaded loop's first pass: each pair's contribution into ``buf`` (zeros if open),
    its history advanced."""
    pairs = PairList(pi, pj, hist)
    for p in prange(n_pairs):
        dx, dy, r2, rsum = separation(p, pos, radii, h, hinv, pairs)
        if r2 >= rsum * rsum:
            open_pair(p, pairs.hist)
            for c in range(N_BUFFER):
                buf[p, c] = 0.0
            continue
        (delta, f_n, f_t, k_n, k_t, nx, ny, r, l_i, l_j, lam_i, lam_j,
         sliding) = pair_contact(p, dx, dy, r2, rsum, radii, pairs, moved, law)
        buf[p, B_FX] = f_n * nx - f_t * ny
        buf[p, B_FY] = f_n * ny + f_t * nx
        buf[p, B_TI] = l_i * f_t
        buf[p, B_TJ] = l_j * f_t
        buf[p, B_KS] = k_n + k_t * inv_ci
        buf[p, B_VIR] = f_n * r
        buf[p, B_TOUCH] = 1.0


@njit(inline="always")
def gather_grain(g, force, torque, stiff, first, offsets, entries, buf):
    """The threaded loop's second pass for grain ``g``: its net force, torque and stiffness sum
    from ``buf``, added in pair order."""
    fx = 0.0
    fy = 0.0
    tq = 0.0
    ks = 0.0
    for e in range(offsets[g], offsets[g + 1]):  # pairs (i, g), i < g: first in pair order
        p = entries[e]
        fx += buf[p, B_FX]
        fy += buf[p, B_FY]
        tq -= buf[p, B_TJ]
        ks += buf[p, B_KS]
    for p in range(first[g], first[g + 1]):  # pairs (g, j), g < j: contiguous rows
        fx -= buf[p, B_FX]
        fy -= buf[p, B_FY]
        tq -= buf[p, B_TI]
        ks += buf[p, B_KS]
    force[g, 0] = fx
    force[g, 1] = fy
    torque[g] = tq
    stiff[g] = ks


@njit_parallel
def _gather_loads(force, torque, stiff, first, offsets, entries, buf):
    for g in prange(force.shape[0]):
        gather_grain(g, force, torque, stiff, first, offsets, entries, buf)


@njit
def pair_totals(buf, n_pairs):
    """Virial and number of contacts from ``buf``, summed serially in pair order (as the
    scatter loop sums them)."""
    virial = 0.0
    touching = 0.0
    for p in range(n_pairs):
        virial += buf[p, B_VIR]
        touching += buf[p, B_TOUCH]
    return virial, int(touching)


@njit
def elastic_energy(pos, radii, h, hinv, pairs, n_pairs, law):
    """Total Hertz energy sum (2/5) f_n delta over the listed pairs [force * length].

    The normal part only: the energy of a frictionless packing, used to check the virial pressure
    and energy conservation.
    """
    u = 0.0
    for p in range(n_pairs):
        dx, dy, r2, rsum = separation(p, pos, radii, h, hinv, pairs)
        if r2 < rsum * rsum:
            u += hertz_energy(rsum - math.sqrt(r2), radii[pairs.i[p]] * radii[pairs.j[p]] / rsum, law)
    return u
