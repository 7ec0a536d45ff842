"""Contact network: force-bearing contacts and iterative rattler removal (``physics.md`` 7).

A contact is force-bearing when its normal force exceeds ``f_tol`` times the mean normal force
(default 1e-8; Hertz stiffness vanishes with the overlap, so a force threshold, not an overlap
threshold, decides).  Rattlers are removed iteratively until every remaining grain has at least
``min_contacts`` force-bearing contacts with other remaining grains: 3 (= d + 1) for frictionless
packings, 2 for frictional ones (a two-contact frictional disc can balance forces and torques).
"""

import numpy as np

#: default relative force threshold of a force-bearing contact
F_TOL = 1e-8


def min_contacts(frictional):
    """Fewest contacts of a non-rattler: 2 with friction, 3 without."""
    return 2 if frictional else 3


def force_bearing(f_n, f_tol=F_TOL):
    """Boolean mask of contacts with ``f_n > f_tol * mean(f_n)``."""
    f_n = np.asarray(f_n, dtype=np.float64)
    if f_n.size == 0:
        return np.zeros(0, dtype=bool)
    return f_n > f_tol * f_n.mean()


def rattlers(n, pairs, f_n, frictional, f_tol=F_TOL):
    """Iteratively identify rattlers.

    Parameters
    ----------
    n : int
        Number of grains.
    pairs : ndarray of int, shape (C, 2)
        Contact pairs.
    f_n : ndarray, shape (C,)
        Normal forces [force].
    frictional : bool
        Selects the rattler rule (fewer than 2 contacts with friction, fewer than 3 without).
    f_tol : float
        Relative force threshold of a force-bearing contact.

    Returns
    -------
    ndarray of bool, shape (n,)
        True for rattlers.
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    keep = force_bearing(f_n, f_tol)
    i, j = pairs[keep, 0], pairs[keep, 1]
    need = min_contacts(frictional)
    rattler = np.zeros(n, dtype=bool)
    while True:
        live = ~(rattler[i] | rattler[j])
        z = np.bincount(i[live], minlength=n) + np.bincount(j[live], minlength=n)
        new = (z < need) & ~rattler
        if not new.any():
            return rattler
        rattler |= new
