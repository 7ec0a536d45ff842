"""All eigenvalues of a dense real symmetric matrix, by LAPACK's two-stage tridiagonalization
where it is the faster.

``dsyevd`` reduces the matrix to tridiagonal form with half of its flops in matrix-vector products
that stream the whole trailing matrix from memory once per column: at the ~3000 degrees of freedom
of an N = 1000 packing it is memory-bound, and two study workers on two cores slow each other down.
``dsyevd_2stage`` (LAPACK >= 3.7) first reduces to a band by matrix-matrix products, then chases
the band down to tridiagonal in cache: the same eigenvalues (backward stable, to ~1e-14 of the
largest) 1.4-1.8x faster at that size on one core (``benchmarks/README.md``).  Below ~2000 it is the
slower of the two (0.6x at n = 300, 0.7-0.8x at 1000, even at 2000, on one core with either of
OpenBLAS's kernel sets): its band stage does not pay for itself on a matrix that fits in cache,
so by default it is used from :data:`TWO_STAGE_MIN_ORDER` up.  It has no eigenvector path in
LAPACK, and SciPy does not wrap it, so it is called through LAPACKE in a BLAS library the process
loaded, SciPy's own first (found by ``threadpoolctl``; SciPy's and NumPy's wheels bundle OpenBLAS,
which carries the whole of LAPACK).  Where no such library exports it,
``scipy.linalg.eigh(driver="evd")`` is used: the same numbers to rounding, slower.  Thread limits
set through ``threadpoolctl`` apply to both.
"""

import ctypes
import functools

import numpy as np
import scipy.linalg as la

#: the order from which ``symmetric_eigenvalues`` takes the two-stage driver by default
TWO_STAGE_MIN_ORDER = 2000
#: LAPACKE's matrix layout code for column-major storage
_COL_MAJOR = 102
#: symbol names of the two-stage driver, by integer width of the library's interface
_SYMBOLS = ((ctypes.c_int32, ("scipy_LAPACKE_dsyevd_2stage", "LAPACKE_dsyevd_2stage")),
            (ctypes.c_int64, ("scipy_LAPACKE_dsyevd_2stage64_", "LAPACKE_dsyevd_2stage64_")))


@functools.cache
def two_stage_driver():
    """The ctypes function ``LAPACKE_dsyevd_2stage`` of a loaded BLAS/LAPACK library and its
    integer type, or None where none exports it.  SciPy's own library is tried first."""
    from threadpoolctl import threadpool_info

    libraries = [info["filepath"] for info in threadpool_info() if info["user_api"] == "blas"]
    libraries.sort(key=lambda path: "scipy.libs" not in path)  # SciPy's wheel's own copy first
    for path in libraries:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for int_type, names in _SYMBOLS:
            for name in names:
                fn = getattr(lib, name, None)
                if fn is not None:
                    fn.restype = int_type
                    fn.argtypes = [ctypes.c_int, ctypes.c_char, ctypes.c_char, int_type,
                                   ctypes.c_void_p, int_type, ctypes.c_void_p]
                    return fn, int_type
    return None


def symmetric_eigenvalues(a, two_stage=None):
    """Every eigenvalue of a real symmetric matrix, ascending; ``a`` is overwritten.

    Parameters
    ----------
    a : ndarray, shape (n, n), float64
        The matrix (only its lower triangle is read); destroyed on return.
    two_stage : bool, optional
        True: ``dsyevd_2stage`` where available; False: ``dsyevd``; None (default): the faster of
        the two for the size, ``dsyevd_2stage`` from ``n >= TWO_STAGE_MIN_ORDER``.

    Returns
    -------
    ndarray, shape (n,)
        The eigenvalues, ascending.

    Raises
    ------
    numpy.linalg.LinAlgError
        If the tridiagonal eigensolver does not converge.
    """
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.dtype != np.float64:
        raise ValueError(f"a must be a square float64 matrix, got shape {a.shape} and {a.dtype}")
    n = a.shape[0]
    if two_stage is None:
        two_stage = n >= TWO_STAGE_MIN_ORDER
    driver = two_stage_driver() if two_stage else None
    if driver is None or n == 0:
        return la.eigh(a, eigvals_only=True, driver="evd", overwrite_a=True, check_finite=False)
    fn, int_type = driver
    # a C-ordered array read column-major is the transpose, whose upper triangle is the lower one
    # of a: either order is handed over without a copy
    if a.flags.f_contiguous:
        uplo = b"L"
    else:
        a, uplo = np.ascontiguousarray(a), b"U"
    w = np.empty(n)
    info = fn(_COL_MAJOR, b"N", uplo, n, a.ctypes.data, n, w.ctypes.data)
    if info > 0:
        raise np.linalg.LinAlgError(f"dsyevd_2stage: {info} off-diagonal elements did not converge")
    if info == -5:
        raise ValueError("a holds NaN")
    if info < 0:  # any other argument LAPACKE rejects is a bug here, not in the input
        raise RuntimeError(f"dsyevd_2stage rejected argument {-info}")
    return w
