"""The low end of a spectrum exactly: eigenvalue counts by inertia, and spectrum slicing.

**Counts.**  By Sylvester's law of inertia, the number of eigenvalues of a symmetric D below a
shift sigma is the number of negative pivots of ``D - sigma I = L Dg L^T``.  :func:`count_below`
factorizes with SuperLU (through scipy, already a dependency) in its symmetric mode: the same
minimum-degree ordering for rows and columns and the diagonal taken as pivot, so that the LU
factors are ``L`` and ``Dg L^T`` of a symmetric factorization and the signs of the diagonal of U
are those of Dg.  It checks that no off-diagonal pivot was taken, and refuses a shift closer to an
eigenvalue than 1e-12 ||D||_inf (two steps of inverse iteration estimate the distance), where the
pivots' signs are no longer reliable.  Alternatives evaluated on this
project's machine (benchmarks/README.md): MUMPS through python-mumps (its only binary wheel,
0.0.2, is built against NumPy 1 and does not import with NumPy 2; newer versions need MUMPS
compiled), QDLDL (a small wheel, same unpivoted LDL^T, similar speed), SLEPc and PRIMME (no
wheels for this platform: PETSc or a compiler toolchain to build).

**Slices.**  :func:`eigenvalues_below` returns every eigenvalue below ``lambda_cut``, each once:
it walks up from below the spectrum in slices ``[a, b)``; in each, shift-invert Lanczos (ARPACK
through scipy's ``eigsh``, the factorization of ``D - sigma I`` by SuperLU) gives the k eigenvalues
nearest a shift sigma, which cover an interval around sigma completely; the slice ends at a gap
inside that interval, and the number found in ``[a, b)`` must equal ``count_below(b) -
count_below(a)`` exactly, else the slice is redone with more eigenvalues.  So the glued spectrum
has exactly ``count_below(lambda_cut)`` eigenvalues, none missing and none twice, and the
integrated DOS is exact up to ``omega_cut = sqrt(lambda_cut)``.
"""


import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: relative (to ||D||_inf) distance of a shift from an eigenvalue below which it is refused
SINGULAR_TOL = 1e-12
#: eigenvalues computed per slice
SLICE_K = 160


def lanczos_start(n):
    """The start vector of every Lanczos/Arnoldi run of fricjam, shape (n,): fixed pseudo-random
    entries, so that the same matrix gives the same bits (ARPACK's own start is random)."""
    return np.random.default_rng(20070202).uniform(-1.0, 1.0, n)


def _norm(d):
    return float(abs(d).sum(axis=1).max())


def count_below(d, sigma, norm=None):
    """Number of eigenvalues of the symmetric sparse matrix ``d`` below ``sigma`` (exact).

    Parameters
    ----------
    d : scipy sparse array, shape (n, n)
        Symmetric.
    sigma : float
        The shift.
    norm : float, optional
        ||d||_inf, if known.

    Raises
    ------
    ValueError
        If ``sigma`` lies within ``SINGULAR_TOL * ||d||_inf`` of an eigenvalue (a pivot of the
        factorization vanishes), or if the factorization needed off-diagonal pivots (the
        inertia is then not read off the pivots).
    """
    n = d.shape[0]
    norm = _norm(d) if norm is None else norm
    a = (d - float(sigma) * sp.identity(n, format="csc", dtype=np.float64)).tocsc()
    try:
        lu = spla.splu(a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True))
    except RuntimeError as e:  # an exactly singular pivot
        raise ValueError(f"shift {sigma!r} is an eigenvalue (singular factorization: {e}); "
                         "choose another shift") from None
    if not np.array_equal(lu.perm_r, lu.perm_c):
        raise ValueError(f"the factorization at shift {sigma!r} needed off-diagonal pivots, so "
                         "its inertia is not that of the pivots; choose another shift")
    # the distance from sigma to the nearest eigenvalue, by two steps of inverse iteration
    # (|(D - sigma)^-1 y| -> 1 / distance as y turns into the nearest eigenvector)
    y = np.random.default_rng(0).standard_normal(n)
    for _ in range(2):
        y /= np.linalg.norm(y)
        y = lu.solve(y)
    if not np.all(np.isfinite(y)) or 1.0 / np.linalg.norm(y) <= SINGULAR_TOL * norm:
        raise ValueError(f"shift {sigma!r} lies within {SINGULAR_TOL:g} ||D|| of an eigenvalue "
                         "(a nearly singular factorization); choose another shift")
    return int(np.count_nonzero(lu.U.diagonal() < 0))


def eigenvalues_below(d, lam_cut, k=SLICE_K, progress=None):
    """Every eigenvalue of the symmetric sparse ``d`` below ``lam_cut``, ascending, exactly once.

    Parameters
    ----------
    d : scipy sparse array, shape (n, n)
    lam_cut : float
        The cut (not itself an eigenvalue to within :data:`SINGULAR_TOL`).
    k : int
        Eigenvalues computed per slice.
    progress : callable, optional
        ``progress(found, total)`` after each slice.

    Returns
    -------
    ndarray, shape (count_below(lam_cut),)

    Raises
    ------
    RuntimeError
        If a slice cannot be closed (ARPACK keeps missing eigenvalues).
    """
    n = d.shape[0]
    norm = _norm(d)
    total = count_below(d, lam_cut, norm)
    lo = -1e-9 * norm
    while count_below(d, lo, norm) > 0:  # unstable modes: start below them
        lo = 2 * lo - 1e-3 * norm
    dc = d.tocsc()
    a, below_a, found, width = lo, 0, [], None
    while below_a < total:
        kk = int(min(k, total - below_a + 8, n - 2))
        # the kk eigenvalues nearest a shift cover an interval around it; the shift sits above a
        # by 0.4 of the expected width of kk eigenvalues, so that the interval reaches down to a
        offset = 0.0 if width is None else 0.4 * width
        for _ in range(12):
            sigma = a + offset
            vals = np.sort(spla.eigsh(dc, k=kk, sigma=sigma, which="LM", v0=lanczos_start(n),
                                      return_eigenvectors=False))
            r = float(np.max(np.abs(vals - sigma)))
            if sigma - r > a:  # a gap below: move the shift down
                offset *= 0.5
                continue
            covered = sigma + r
            inside = vals[(vals >= a) & (vals < covered)]
            b = lam_cut if covered > lam_cut else _slice_end(inside, a)
            take = inside[inside < b]
            below_b = total if b == lam_cut else count_below(d, b, norm)
            if below_b - below_a == len(take):
                break
            kk = int(min(2 * kk, n - 2))  # ARPACK missed some: compute more
        else:
            raise RuntimeError(f"spectrum slicing found {below_a} of {total} eigenvalues below "
                               f"{lam_cut:.6g} and could not close the slice at {a:.6g}")
        found.append(take)
        if len(take) > 1:
            width = (take[-1] - take[0]) / (len(take) - 1) * kk
        a, below_a = b, below_b
        if progress is not None:
            progress(below_a, total)
    out = np.sort(np.concatenate(found)) if found else np.zeros(0)
    assert len(out) == total
    return out


def _slice_end(vals, a):
    """The end of a slice: the middle of the widest gap among the upper half of the eigenvalues
    found in it, so that no eigenvalue sits near the boundary (where its count could go either
    way)."""
    upper = vals[len(vals) // 2:]
    if len(upper) < 2:
        return 0.5 * (a + vals[-1]) if len(vals) else a
    g = int(np.argmax(np.diff(upper)))
    return 0.5 * (upper[g] + upper[g + 1])
