"""The contacts of a configuration: one value between the force kernel and everything that reads it.

:func:`evaluate_contacts` runs the force kernel (:func:`fricjam.core.forces.contact_forces`) once,
without moving anything, over given pairs with their tangential history, and returns the
overlapping ones as a :class:`Contacts`.  The DEM engine (:meth:`fricjam.dem.engine.Engine.contacts`),
the packing (:attr:`fricjam.core.packing.Packing.contacts`), the dynamical matrix, elasticity,
the strain experiment and the file converters all read contacts from here, so the contact law
(overlap, force, stiffness, lever arms) lives in :mod:`fricjam.core.contact` alone and the
geometry that combines it (tangent, force vector, branch vector, stress) in this module alone.
"""

from dataclasses import dataclass, fields

import numpy as np

from .forces import (
    N_RECORD,
    NO_STRAIN,
    R_DELTA,
    R_FN,
    R_FT,
    R_KN,
    R_KT,
    R_LAM_I,
    R_LAM_J,
    R_LI,
    R_LJ,
    R_NX,
    R_NY,
    R_R,
    R_SLIDE,
    GrainLoads,
    Increments,
    PairList,
    contact_forces,
)
from .grains import INERTIA_FACTOR


@dataclass(frozen=True, eq=False)
class Contacts:
    """Per-contact data of the overlapping pairs of one configuration, C rows.

    Attributes
    ----------
    pairs : ndarray of int64, shape (C, 2)
        Grains (i, j); the normal points from i to j.
    overlap : ndarray, shape (C,)
        delta = R_i + R_j - r [length].
    normal : ndarray, shape (C, 2)
        Unit vector from i to j (minimum image).
    distance : ndarray, shape (C,)
        Centre distance r [length].
    f_n, f_t : ndarray, shape (C,)
        Normal (repulsive positive) and tangential force on j [force]; f_t along :meth:`tangent`.
    k_n, k_t : ndarray, shape (C,)
        Normal and tangential stiffness d f / d delta, d f_t / d xi [force / length].
    lever : ndarray, shape (C, 2)
        Lever arms (l_i, l_j) [length]; zero for a frictionless law.
    lever_rate : ndarray, shape (C, 2)
        d l_i / d r and d l_j / d r.
    sliding : ndarray of bool, shape (C,)
        The tangential force sits on the Coulomb cone.
    history : ndarray, shape (C, 3)
        Tangential history of each contact (:mod:`fricjam.core.contact`).
    """

    pairs: np.ndarray
    overlap: np.ndarray
    normal: np.ndarray
    distance: np.ndarray
    f_n: np.ndarray
    f_t: np.ndarray
    k_n: np.ndarray
    k_t: np.ndarray
    lever: np.ndarray
    lever_rate: np.ndarray
    sliding: np.ndarray
    history: np.ndarray

    def __len__(self):
        return len(self.overlap)

    def tangent(self):
        """Unit tangents t = (-n_y, n_x), shape (C, 2): f_t > 0 pushes j counter-clockwise about i."""
        n = self.normal
        return np.stack([-n[:, 1], n[:, 0]], axis=1)

    def force(self):
        """Contact force on j, F = f_n n + f_t t, shape (C, 2) [force]."""
        return self.f_n[:, None] * self.normal + self.f_t[:, None] * self.tangent()

    def branch(self):
        """Branch vectors i -> j, r n, shape (C, 2) [length]."""
        return self.distance[:, None] * self.normal

    def stress(self, area):
        """Contact stress sigma_ab = (1 / A) sum_c F_a r_b, compression positive, shape (2, 2)
        [force / length], for a cell of area ``area``."""
        return self.force().T @ self.branch() / area

    def select(self, keep):
        """The contacts ``keep`` (a boolean mask or indices) as a new value."""
        return Contacts(**{f.name: getattr(self, f.name)[keep] for f in fields(self)})


def evaluate_contacts(positions, radii, cell, law, pairs, history, shape="sphere"):
    """Evaluate the contact law on ``pairs`` at rest: the force kernel with zero increments.

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
        Grain centres [length].
    radii : ndarray, shape (N,)
        Radii [length].
    cell : ndarray, shape (2, 2)
        Periodic cell, lattice vectors as columns [length].
    law : ContactLaw
    pairs : ndarray of int, shape (P, 2)
        Candidate pairs (i, j); those that do not overlap are dropped from the result.
    history : ndarray, shape (P, 3)
        Their tangential history (not modified).
    shape : {"sphere", "disc"}
        Grain shape (the kernel's time-step stiffness needs the inertia factor; no contact
        number depends on it).

    Returns
    -------
    Contacts
        The overlapping pairs, in the order given.
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    cell = np.ascontiguousarray(cell, dtype=np.float64)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    k = len(pairs)
    hist = np.array(history, dtype=np.float64).reshape(k, 3)
    n = len(radii)
    rec = np.zeros((k, N_RECORD))
    pair_list = PairList(np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1]), hist)
    at_rest = Increments(np.zeros((n, 2)), np.zeros(n), NO_STRAIN)
    loads = GrainLoads(np.zeros((n, 2)), np.zeros(n), np.zeros(n))
    contact_forces(positions, radii, cell, np.linalg.inv(cell), pair_list, k, at_rest, law.params(),
                   1.0 / INERTIA_FACTOR[shape], loads, rec)
    sel = rec[:, R_DELTA] > 0
    return Contacts(
        pairs=pairs[sel], overlap=rec[sel, R_DELTA], normal=rec[sel][:, [R_NX, R_NY]],
        distance=rec[sel, R_R], f_n=rec[sel, R_FN], f_t=rec[sel, R_FT], k_n=rec[sel, R_KN],
        k_t=rec[sel, R_KT], lever=rec[sel][:, [R_LI, R_LJ]],
        lever_rate=rec[sel][:, [R_LAM_I, R_LAM_J]], sliding=rec[sel, R_SLIDE] > 0,
        history=hist[sel])
