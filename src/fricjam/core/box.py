"""Periodic simulation cell in two dimensions.

A cell is a 2x2 matrix ``H`` whose *columns* are the lattice vectors, so a point with fractional
coordinates ``s`` in [0, 1)^2 sits at ``x = H @ s``.  A square box of side L is ``H = L * I``.  An
affine strain ``eps`` (symmetric, small) maps the cell to ``(I + eps) @ H`` and every position with
it; the minimum-image convention below works in fractional coordinates, so it stays correct for the
deformed (sheared) cells the moduli need, as long as the cell is not sheared beyond ~45 degrees.

The njit functions are the kernels' geometry; the Python functions build and check cells.
"""

import numpy as np

from .._jit import njit


def square(side):
    """Cell matrix of a square box.

    Parameters
    ----------
    side : float
        Box side L [length].

    Returns
    -------
    ndarray, shape (2, 2)
        ``side * I``.
    """
    side = float(side)
    if not np.isfinite(side) or side <= 0:
        raise ValueError(f"box side must be a positive finite number, got {side!r}")
    return side * np.eye(2)


def area(cell):
    """Area |det H| of a cell [length^2]."""
    return float(abs(np.linalg.det(cell)))


def strained(cell, eps):
    """The cell after an affine strain: ``(I + eps) @ H``.

    Parameters
    ----------
    cell : ndarray, shape (2, 2)
        Cell matrix, columns are lattice vectors [length].
    eps : ndarray, shape (2, 2)
        Displacement-gradient (strain) tensor [dimensionless].
    """
    return (np.eye(2) + np.asarray(eps, dtype=np.float64)) @ cell


def wrap(positions, cell):
    """Positions mapped into the primary cell, shape (N, 2).

    Grains already inside keep their coordinates bit for bit; the others are shifted by whole
    lattice vectors.
    """
    pos = np.array(positions, dtype=np.float64)
    wrap_inplace(pos, np.asarray(cell, dtype=np.float64), np.linalg.inv(cell))
    return pos


@njit
def min_image(dx, dy, h, hinv):
    """Minimum-image separation vector (dx, dy) in the cell ``h`` (inverse ``hinv``)."""
    sx = hinv[0, 0] * dx + hinv[0, 1] * dy
    sy = hinv[1, 0] * dx + hinv[1, 1] * dy
    sx -= np.rint(sx)
    sy -= np.rint(sy)
    return h[0, 0] * sx + h[0, 1] * sy, h[1, 0] * sx + h[1, 1] * sy


@njit
def wrap_inplace(pos, h, hinv):
    """Map positions (N, 2) into the primary cell, in place, by whole lattice vectors."""
    for i in range(pos.shape[0]):
        for _ in range(4):  # a shift can land on s = 1 by round-off; repeat until inside
            sx = hinv[0, 0] * pos[i, 0] + hinv[0, 1] * pos[i, 1]
            sy = hinv[1, 0] * pos[i, 0] + hinv[1, 1] * pos[i, 1]
            kx = np.floor(sx)
            ky = np.floor(sy)
            if kx == 0.0 and ky == 0.0:
                break
            pos[i, 0] -= h[0, 0] * kx + h[0, 1] * ky
            pos[i, 1] -= h[1, 0] * kx + h[1, 1] * ky


def branch_vectors(positions, pairs, cell):
    """Minimum-image vectors x_j - x_i of the pairs (i, j), shape (C, 2) (numpy form of
    :func:`min_image`)."""
    cell = np.asarray(cell, dtype=np.float64)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    d = positions[pairs[:, 1]] - positions[pairs[:, 0]]
    frac = d @ np.linalg.inv(cell).T
    return (frac - np.rint(frac)) @ cell.T


def lammps_box(cell, what="this format"):
    """``(Lx, Ly, xy)`` of a cell whose first lattice vector lies along x (a2 = (xy, Ly)): the
    box of LAMMPS and HOOMD/GSD; ValueError naming ``what`` needs it otherwise."""
    h = np.asarray(cell, dtype=float)
    if abs(h[1, 0]) > 0:
        raise ValueError(f"{what} needs the first lattice vector along x (cell[1, 0] = 0), got {h.tolist()}")
    return h[0, 0], h[1, 1], h[0, 1]
