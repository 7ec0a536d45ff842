"""Cell list and Verlet (half) neighbour list with skin, and the carry-over of contact history.

A pair (i, j), i < j, is listed when its minimum-image distance is below ``R_i + R_j + skin``.  The
list is sorted by ``(i, j)``, which makes it deterministic and lets :func:`remap_history` carry the
tangential history of every surviving pair over a rebuild by one merge of two sorted lists.

The build bins particles into a cell grid in fractional coordinates (cells at least as wide as the
largest cutoff), so it is O(N); grids with fewer than 3 cells along an axis fall back to the
all-pairs search, which is exact for any cell.  The grains are counting-sorted by cell, so that the
search over the 3 x 3 neighbouring cells reads their positions contiguously; each grain's partners
j > i are inserted in order into its rows of the list as they are found.  The search is serial in every engine: a
threaded one gave the same list 1.6x faster (3.0 -> 1.9 ms at N = 1e4), but lists are built
every ~500 steps, so it saved ~0.2 % of a run and cost ~5 s of compilation on a first run.
"""

import numpy as np

from .._jit import njit
from ..core.box import min_image

#: build status codes
OK, OVERFLOW = 0, 1


@njit
def _cell_grid(h, hinv, pos, cutoff):
    """Cell index (flattened) of every particle and the grid shape, for bins >= cutoff wide."""
    area = abs(h[0, 0] * h[1, 1] - h[0, 1] * h[1, 0])
    w0 = area / np.sqrt(h[0, 1] ** 2 + h[1, 1] ** 2)
    w1 = area / np.sqrt(h[0, 0] ** 2 + h[1, 0] ** 2)
    n0 = int(w0 // cutoff)
    n1 = int(w1 // cutoff)
    n = pos.shape[0]
    cell = np.empty(n, dtype=np.int64)
    if n0 < 3 or n1 < 3:
        return cell, n0, n1
    for i in range(n):
        s0 = hinv[0, 0] * pos[i, 0] + hinv[0, 1] * pos[i, 1]
        s1 = hinv[1, 0] * pos[i, 0] + hinv[1, 1] * pos[i, 1]
        c0 = int(np.floor((s0 - np.floor(s0)) * n0))
        c1 = int(np.floor((s1 - np.floor(s1)) * n1))
        c0 = min(max(c0, 0), n0 - 1)  # round-off at s = 1 - 1e-17
        c1 = min(max(c1, 0), n1 - 1)
        cell[i] = c0 * n1 + c1
    return cell, n0, n1


@njit
def _try_pair(pos, radii, h, hinv, skin, i, j, pi, pj, count):
    """Append (i, j) if closer than R_i + R_j + skin (while capacity lasts); the new count."""
    dx, dy = min_image(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1], h, hinv)
    rc = radii[i] + radii[j] + skin
    if dx * dx + dy * dy < rc * rc:
        if count < pi.shape[0]:
            pi[count] = i
            pj[count] = j
        count += 1
    return count


@njit
def _cell_search(pos, radii, h, hinv, skin, cell, n0, n1, start, members, near, pi, pj):
    """Append every grain's partners j > i closer than R_i + R_j + skin to ``pi, pj`` (while
    capacity lasts), grain by grain and ascending within each grain; the number of pairs.

    The grains of cell k are ``members[start[k]:start[k + 1]]`` and ``near`` holds their
    positions in that order, so the search reads them contiguously.  The 3 x 3 cells do not give
    the partners in order, so each is inserted into its grain's rows (a handful per grain).
    """
    cap = pi.shape[0]
    count = 0
    for i in range(pos.shape[0]):
        c0 = cell[i] // n1
        c1 = cell[i] % n1
        xi = pos[i, 0]
        yi = pos[i, 1]
        row0 = count
        for d0 in range(-1, 2):
            for d1 in range(-1, 2):
                k = ((c0 + d0) % n0) * n1 + (c1 + d1) % n1
                for m in range(start[k], start[k + 1]):
                    j = members[m]
                    if j <= i:
                        continue
                    dx, dy = min_image(near[m, 0] - xi, near[m, 1] - yi, h, hinv)
                    rc = radii[i] + radii[j] + skin
                    if dx * dx + dy * dy < rc * rc:
                        if count < cap:
                            b = count - 1
                            while b >= row0 and pj[b] > j:
                                pj[b + 1] = pj[b]
                                b -= 1
                            pi[count] = i
                            pj[b + 1] = j
                        count += 1
    return count


@njit
def build_pairs(pos, radii, h, hinv, skin, pi, pj):
    """Fill ``pi, pj`` with the sorted half list of pairs closer than R_i + R_j + skin.

    Parameters
    ----------
    pos : ndarray, shape (N, 2)
        Positions (need not be wrapped) [length].
    radii : ndarray, shape (N,)
        Current radii [length].
    h, hinv : ndarray, shape (2, 2)
        Cell matrix and its inverse.
    skin : float
        Verlet skin [length].
    pi, pj : ndarray of int64, shape (capacity,)
        Output pair indices, i < j, sorted by (i, j).

    Returns
    -------
    n_pairs : int
        Number of pairs found (may exceed the capacity).
    status : int
        :data:`OK`, or :data:`OVERFLOW` if the arrays were too short (call again with
        ``capacity >= n_pairs``).
    """
    n = pos.shape[0]
    rmax = radii.max()
    cutoff = 2.0 * rmax + skin
    cell, n0, n1 = _cell_grid(h, hinv, pos, cutoff)
    cap = pi.shape[0]
    count = 0
    if n0 < 3 or n1 < 3:
        for i in range(n):
            for j in range(i + 1, n):
                count = _try_pair(pos, radii, h, hinv, skin, i, j, pi, pj, count)
        return count, OK if count <= cap else OVERFLOW
    # the grains sorted by cell (a stable counting sort: ascending within each cell)
    ncell = n0 * n1
    start = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        start[cell[i] + 1] += 1
    for k in range(ncell):
        start[k + 1] += start[k]
    fill = start[:ncell].copy()
    members = np.empty(n, dtype=np.int64)
    near = np.empty((n, 2))
    for i in range(n):
        m = fill[cell[i]]
        members[m] = i
        near[m, 0] = pos[i, 0]
        near[m, 1] = pos[i, 1]
        fill[cell[i]] += 1
    count = _cell_search(pos, radii, h, hinv, skin, cell, n0, n1, start, members, near, pi, pj)
    return count, OK if count <= cap else OVERFLOW


@njit
def remap_history(old, n_old, new, n_new):
    """Copy the history rows of pairs present in both sorted lists; zero the rest.

    ``old`` and ``new`` are :class:`~fricjam.core.forces.PairList` s sorted by (i, j), their
    first ``n_old`` and ``n_new`` rows used; ``new.hist`` is written.  One merge pass,
    O(n_old + n_new).
    """
    old_i, old_j, old_hist = old
    new_i, new_j, new_hist = new
    a = 0
    for b in range(n_new):
        while a < n_old and (old_i[a] < new_i[b] or (old_i[a] == new_i[b] and old_j[a] < new_j[b])):
            a += 1
        if a < n_old and old_i[a] == new_i[b] and old_j[a] == new_j[b]:
            for c in range(new_hist.shape[1]):
                new_hist[b, c] = old_hist[a, c]
        else:
            for c in range(new_hist.shape[1]):
                new_hist[b, c] = 0.0


def neighbor_pairs(positions, radii, cell, skin=0.0):
    """All pairs closer than R_i + R_j + skin (the Verlet list, as a public function).

    Parameters
    ----------
    positions : array_like, shape (N, 2)
    radii : array_like, shape (N,)
    cell : array_like, shape (2, 2)
        Cell matrix (columns = lattice vectors).
    skin : float, optional
        Extra distance [length].

    Returns
    -------
    ndarray of int64, shape (P, 2)
        Pairs (i, j), i < j, sorted lexicographically.
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    rad = np.ascontiguousarray(radii, dtype=np.float64)
    h = np.ascontiguousarray(cell, dtype=np.float64)
    hinv = np.linalg.inv(h)
    cap = 8 * len(rad) + 16
    while True:
        pi = np.empty(cap, dtype=np.int64)
        pj = np.empty(cap, dtype=np.int64)
        count, status = build_pairs(pos, rad, h, hinv, float(skin), pi, pj)
        if status == OK:
            return np.stack([pi[:count], pj[:count]], axis=1)
        cap = count + 16
