"""The density of states without diagonalizing: the kernel polynomial method (KPM).

Weisse, Wellein, Alvermann & Fehske, Rev. Mod. Phys. 78, 275 (2006).  The mass-weighted dynamical
matrix D (sparse, symmetric) is mapped onto ``H = (D - b) / a`` with its spectrum inside (-1, 1)
(bounds from a few Lanczos steps and a safety margin), and the Chebyshev moments
``mu_n = Tr T_n(H) / n_dof`` are estimated with ``R`` random +-1 vectors (stochastic trace:
``E <v|A|v> = Tr A``), two moments per product ``H @ V`` (``mu_2n = 2 <r_n|r_n> - mu_0``,
``mu_2n+1 = 2 <r_n+1|r_n> - mu_1``).  The Jackson kernel ``g_n`` damps the Gibbs oscillations;
the integrated density is then a closed form,

    I(lambda) = 1 - theta / pi - (2 / pi) sum_{n >= 1} g_n mu_n sin(n theta) / n,
    cos theta = (lambda - b) / a,

the fraction of all ``n_dof`` eigenvalues at or below lambda, without binning.

**Resolution in omega.**  The Jackson kernel is, in the Chebyshev angle theta, close to a Gaussian
of width ``pi / (M + 1)`` (M moments) everywhere in the band.  With the lower bound at lambda = 0
(a stable packing's spectrum starts at its two translational zero modes), ``lambda = a (1 + cos
theta)`` is ``omega = omega_top cos(theta / 2)``: theta is linear in omega at low frequency.  So
the resolution is uniform in omega there, ``delta omega = (omega_top / 2) sin(theta / 2)
pi / (M + 1)`` -> ``pi omega_top / (2 (M + 1))`` as omega -> 0, and a state's omega* is resolved
to ``delta omega / omega*`` (:meth:`KPMSpectrum.resolution`).  Moments in lambda give the
resolution that the collapse of the integrated DOS needs at omega*, with no change of variable.

**Errors.**  The stochastic error of I is the standard deviation over the R vectors divided by
sqrt(R) (:meth:`KPMSpectrum.integrated`); the kernel's smoothing is the resolution.  Against the
exact spectrum, ``|I_KPM(omega) - I(omega)|`` is at most the stochastic error plus the change of
I within about two resolutions of omega (tests).  An eigenvalue outside the bounds (an unstable
packing, lambda < 0) makes the Chebyshev recursion grow: it is detected and refused.
"""

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import prange

from .._jit import njit_parallel
from .dynamical import N_TRANSLATIONS
from .slicing import lanczos_start

#: default number of Chebyshev moments and of random vectors
MOMENTS = 1024
VECTORS = 16
#: relative margin of the spectral bounds
MARGIN = 0.01


@dataclass(frozen=True)
class KPMSpectrum:
    """Chebyshev moments of one packing's spectral density.

    Attributes
    ----------
    moments : ndarray, shape (R, M)
        ``<v_r|T_n(H)|v_r> / n_dof`` per random vector r and moment n.
    bounds : tuple of float
        ``(lambda_lo, lambda_hi)`` the map to (-1, 1) was made for [1 / t0^2].
    n_dof : int
    meta : dict
        As :attr:`fricjam.analysis.modes.Modes.meta`, with the method.
    norm : float
        ||D||_inf [1 / t0^2].
    """

    moments: np.ndarray
    bounds: tuple
    n_dof: int
    meta: dict = field(default_factory=dict)
    norm: float = 0.0

    method = "kpm"

    @property
    def n_moments(self):
        return self.moments.shape[1]

    @property
    def n_vectors(self):
        return self.moments.shape[0]

    @property
    def omega_top(self):
        """sqrt(lambda_hi - lambda_lo): the top of the frequency range [1 / t0]."""
        lo, hi = self.bounds
        return math.sqrt(hi - lo)

    def _theta(self, omega):
        lo, hi = self.bounds
        a, b = 0.5 * (hi - lo), 0.5 * (hi + lo)
        lam = np.sign(omega) * np.asarray(omega, dtype=float) ** 2
        return np.arccos(np.clip((lam - b) / a, -1.0, 1.0))

    def kernel(self):
        """Jackson kernel g_n, n = 0 .. M - 1."""
        m = self.n_moments
        n = np.arange(m)
        q = math.pi / (m + 1)
        return ((m - n + 1) * np.cos(q * n) + np.sin(q * n) / math.tan(q)) / (m + 1)

    def integrated_all(self, omega):
        """Fraction of all n_dof eigenvalues at or below omega^2, per random vector.

        Returns
        -------
        ndarray, shape (R, len(omega))
        """
        theta = np.atleast_1d(self._theta(omega))
        n = np.arange(1, self.n_moments)
        c = (self.kernel()[1:] / n)[:, None] * np.sin(np.outer(n, theta))
        mu = self.moments / self.moments[:, :1]  # each vector's estimate normalized to mu_0 = 1
        return 1.0 - theta / math.pi - (2.0 / math.pi) * (mu[:, 1:] @ c)

    def integrated(self, omega):
        """I(omega) without the two translations, as the dense path counts it: the fraction of
        the ``n_dof - 2`` vibrational modes at or below omega, with its stochastic error.

        Parameters
        ----------
        omega : array_like
            Frequencies [1 / t0] above the resolution (the zero modes are smeared over about
            :meth:`resolution` (0)).

        Returns
        -------
        idos, error : ndarray
            Mean over the random vectors, and its standard error (std / sqrt(R)).
        """
        f = self.integrated_all(omega) * self.n_dof
        per = (f - N_TRANSLATIONS) / (self.n_dof - N_TRANSLATIONS)
        r = self.n_vectors
        err = per.std(axis=0, ddof=1) / math.sqrt(r) if r > 1 else np.full(per.shape[1], np.nan)
        return per.mean(axis=0), err

    def resolution(self, omega):
        """Width of the kernel in omega at omega: ``(omega_top / 2) sin(theta / 2) pi / (M + 1)``
        [1 / t0] (the module docstring)."""
        theta = self._theta(omega)
        return 0.5 * self.omega_top * np.sin(0.5 * theta) * math.pi / (self.n_moments + 1)

    def density(self, omega):
        """D(omega) = dI/domega per vibrational mode (mean over vectors) [t0]."""
        omega = np.asarray(omega, dtype=float)
        theta = self._theta(omega)
        n = np.arange(1, self.n_moments)
        mu = (self.moments / self.moments[:, :1]).mean(axis=0)
        rho_theta = (1.0 + 2.0 * np.cos(np.outer(theta, n)) @ (self.kernel()[1:] * mu[1:])) / math.pi
        # I = 1 - theta/pi - ..., so dI/dtheta = -rho_theta; omega^2 = b + a cos theta
        a = 0.5 * (self.bounds[1] - self.bounds[0])
        dtheta = 2.0 * omega / (a * np.maximum(np.sin(theta), 1e-300))
        return rho_theta * dtheta * self.n_dof / (self.n_dof - N_TRANSLATIONS)

    def summary(self):
        return {**self.meta, "n_dof": self.n_dof, "method": "kpm", "moments": self.n_moments,
                "vectors": self.n_vectors, "bounds": list(self.bounds)}


def spectral_bounds(d, margin=MARGIN, tol=1e-6):
    """Bounds ``(lambda_lo, lambda_hi)`` of a symmetric sparse D for the Chebyshev map.

    ``lambda_hi`` is the largest eigenvalue from Lanczos (which converges from below) raised by
    ``margin``; ``lambda_lo`` is ``-margin * 1e-2`` of it: a stable packing's lowest eigenvalues
    are its two translational zero modes, and any eigenvalue below the bound makes
    :func:`kpm_moments` refuse the packing.
    """
    top = float(spla.eigsh(d, k=1, which="LA", tol=tol, ncv=min(d.shape[0] - 1, 24),
                           v0=lanczos_start(d.shape[0]), return_eigenvectors=False)[0])
    return -1e-2 * margin * top, top * (1.0 + margin)


#: rows per block of the Chebyshev kernel's sums (fixed: the same bits for any thread count)
ROW_BLOCK = 4096


@njit_parallel
def _chebyshev(indptr, indices, data, a, b, v, n_moments, block):
    """Moments <v_r|T_n(H)|v_r>, H = (D - b) / a, for the columns v_r of ``v`` (n, R), by the
    recursion r_{k+1} = 2 H r_k - r_{k-1}, two moments per product; per-row-block sums added in
    block order."""
    n, nv = v.shape
    nb = (n + block - 1) // block
    mu = np.zeros((nv, n_moments))
    part = np.zeros((nb, 2, nv))
    r0 = v.copy()
    r1 = np.empty_like(v)
    r2 = np.empty_like(v)
    for blk in prange(nb):  # r1 = H v, and the first two moments
        for i in range(blk * block, min(n, (blk + 1) * block)):
            for c in range(nv):
                acc = -b * v[i, c]
                for q in range(indptr[i], indptr[i + 1]):
                    acc += data[q] * v[indices[q], c]
                r1[i, c] = acc / a
        for c in range(nv):
            s0 = 0.0
            s1 = 0.0
            for i in range(blk * block, min(n, (blk + 1) * block)):
                s0 += v[i, c] * v[i, c]
                s1 += v[i, c] * r1[i, c]
            part[blk, 0, c] = s0
            part[blk, 1, c] = s1
    for blk in range(nb):
        for c in range(nv):
            mu[c, 0] += part[blk, 0, c]
            mu[c, 1] += part[blk, 1, c]
    for k in range(1, n_moments // 2):
        for blk in prange(nb):
            for i in range(blk * block, min(n, (blk + 1) * block)):
                for c in range(nv):
                    acc = -b * r1[i, c]
                    for q in range(indptr[i], indptr[i + 1]):
                        acc += data[q] * r1[indices[q], c]
                    r2[i, c] = 2.0 * acc / a - r0[i, c]
            for c in range(nv):
                s0 = 0.0
                s1 = 0.0
                for i in range(blk * block, min(n, (blk + 1) * block)):
                    s0 += r1[i, c] * r1[i, c]
                    s1 += r2[i, c] * r1[i, c]
                part[blk, 0, c] = s0
                part[blk, 1, c] = s1
        for c in range(nv):
            s0 = 0.0
            s1 = 0.0
            for blk in range(nb):
                s0 += part[blk, 0, c]
                s1 += part[blk, 1, c]
            mu[c, 2 * k] = 2.0 * s0 - mu[c, 0]
            mu[c, 2 * k + 1] = 2.0 * s1 - mu[c, 1]
        r0, r1, r2 = r1, r2, r0
    return mu


def kpm_moments(d, n_moments=MOMENTS, n_vectors=VECTORS, seed=0, bounds=None):
    """Stochastic Chebyshev moments of a symmetric sparse matrix.

    Parameters
    ----------
    d : scipy sparse array, shape (n, n)
        Symmetric.
    n_moments : int
        M, even, >= 16.
    n_vectors : int
        R random +-1 vectors, >= 2 (for the error bars).
    seed : int
        Seed of the random vectors (same seed, same moments, for any number of threads).
    bounds : (float, float), optional
        Spectral bounds (default :func:`spectral_bounds`).

    Returns
    -------
    moments : ndarray, shape (R, M)
        ``<v_r|T_n(H)|v_r> / n``.
    bounds : tuple

    Raises
    ------
    ValueError
        For bad options, or an eigenvalue outside the bounds (the recursion grows).
    """
    if isinstance(n_moments, bool) or int(n_moments) != n_moments or n_moments < 16 or n_moments % 2:
        raise ValueError(f"n_moments must be an even integer >= 16, got {n_moments!r}")
    if isinstance(n_vectors, bool) or int(n_vectors) != n_vectors or n_vectors < 2:
        raise ValueError(f"n_vectors must be an integer >= 2 (for the error bars), got {n_vectors!r}")
    n = d.shape[0]
    lo, hi = spectral_bounds(d) if bounds is None else (float(bounds[0]), float(bounds[1]))
    a, b = 0.5 * (hi - lo), 0.5 * (hi + lo)
    csr = sp.csr_array(d)
    csr.sort_indices()
    rng = np.random.default_rng(seed)
    v = rng.choice(np.array([-1.0, 1.0]), size=(n, int(n_vectors)))
    mu = _chebyshev(csr.indptr.astype(np.int64), csr.indices.astype(np.int64),
                    csr.data.astype(np.float64), a, b, v, int(n_moments), ROW_BLOCK)
    if not (np.all(np.isfinite(mu)) and np.all(np.abs(mu) <= 1.5 * mu[:, :1])):
        raise ValueError("the Chebyshev recursion grows: the matrix has an eigenvalue outside "
                         f"the bounds [{lo:.4g}, {hi:.4g}] (an unstable packing has negative "
                         "eigenvalues; KPM needs a stable one)")
    return mu / n, (lo, hi)


#: the collapse uses a KPM spectrum only where its kernel width is at most this fraction of the
#: frequency (:attr:`fricjam.analysis.dos.KPMDensity.bottom`)
RESOLUTION_FRACTION = 0.1


def kpm_spectrum(d, n_moments=None, n_vectors=None, resolution=None, seed=0, meta=None, norm=None):
    """The :class:`KPMSpectrum` of a dynamical matrix (see :func:`fricjam.vibrational_modes`).

    ``resolution`` (1 / t0) asks for a kernel width at most that at low frequency: it sets the
    number of moments, ``M + 1 >= pi omega_top / (2 resolution)``, and too few ``n_moments`` for
    it is a ValueError naming the number needed.
    """
    bounds = spectral_bounds(d)
    top = math.sqrt(bounds[1] - bounds[0])
    if resolution is not None:
        if not (isinstance(resolution, (int, float)) and math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be a positive frequency, got {resolution!r}")
        need = max(16, 2 * math.ceil((math.pi * top / (2 * resolution) - 1) / 2))
        if n_moments is None:
            n_moments = need
        elif n_moments < need:
            raise ValueError(f"n_moments={n_moments} gives a resolution of "
                             f"{math.pi * top / (2 * (n_moments + 1)):.4g} at low frequency, coarser "
                             f"than the {resolution:.4g} asked for; use n_moments >= {need}")
    n_moments = MOMENTS if n_moments is None else n_moments
    n_vectors = VECTORS if n_vectors is None else n_vectors
    mu, bounds = kpm_moments(d, n_moments, n_vectors, seed, bounds)
    meta = dict(meta or {})
    meta.update(method="kpm", moments=int(n_moments), vectors=int(n_vectors), seed=int(seed))
    return KPMSpectrum(moments=mu, bounds=tuple(bounds), n_dof=d.shape[0], meta=meta,
                       norm=float(abs(d).sum(axis=1).max()) if norm is None else norm)
