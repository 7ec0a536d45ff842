"""Density of vibrational states, pooled over packings (``physics.md`` 5).

The DOS of one state is ``D(omega) = (1 / N_dof) sum_k delta(omega - omega_k)`` over the modes
without the two global translations, ``N_dof = 3 N' - 2`` with rotations (``2 N' - 2`` without), so
that it integrates to 1; realizations are pooled by adding their modes and their ``N_dof``.
Frequencies are scaled by ``p^(1/6)`` (p the achieved pressure of each packing) unless ``scale`` is
False: Hertz stiffness grows as ``p^(1/3)``, so this brings the spectra of different pressures onto
one axis.  The integrated DOS ``I(omega)``, the fraction of modes at or below omega, needs no
binning.

A partial spectrum gives the exact ``I(omega)`` up to :attr:`DensityOfStates.omega_max`: the cut
of a sliced spectrum (every mode below it), or the highest computed frequency of the lowest k;
above it nothing is claimed.  KPM spectra pool into a :class:`KPMDensity`.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from .dynamical import N_TRANSLATIONS
from .kpm import RESOLUTION_FRACTION, KPMSpectrum

#: default histogram bin width in scaled frequency omega / p^(1/6) (physics.md 5: 0.05 - 0.1)
BIN_WIDTH = 0.05
_OPTIONS = ("variant", "friction", "mobilized", "mu")


def bin_edges(lo, hi, width):
    """Edges ``lo, lo + width, ...`` of bins of ``width`` that cover [lo, hi]."""
    edges = lo + width * np.arange(int(math.ceil((hi - lo) / width)) + 1)
    return edges if edges[-1] >= hi else np.append(edges, edges[-1] + width)


@dataclass(frozen=True)
class DensityOfStates:
    """Pooled vibrational spectrum of one state.

    Attributes
    ----------
    omega : ndarray, shape (M,)
        Pooled frequencies without translations, ascending [1 / t0, or scaled by p^(-1/6)].
    n_modes : int
        Normalization, sum over packings of N_dof = n_dof - 2.
    omega_max : float
        I(omega) is exact up to here (inf when every spectrum is complete).
    scaled : bool
        Whether frequencies are divided by p^(1/6).
    n_packings : int
    meta : dict
        Common analysis options, and the mu and pressures of the pooled packings.
    realizations : tuple of (ndarray, int, float)
        Per packing: its frequencies (ascending, same scaling), its N_dof and the top of its
        exact range (inf if complete); what a bootstrap over packings resamples.
    """

    omega: np.ndarray
    n_modes: int
    omega_max: float
    scaled: bool
    n_packings: int
    meta: dict = field(default_factory=dict)
    realizations: tuple = field(default=(), repr=False)

    method = "modes"

    @property
    def complete(self):
        return math.isinf(self.omega_max)

    @property
    def range_top(self):
        """The top of the frequencies to show: the highest mode, or :attr:`omega_max`."""
        return float(self.omega[-1]) if self.complete else self.omega_max

    def integrated(self, omega):
        """I(omega): fraction of modes with frequency <= omega (NaN above :attr:`omega_max`)."""
        omega = np.asarray(omega, dtype=np.float64)
        out = np.searchsorted(self.omega, omega, side="right") / self.n_modes
        return np.where(omega <= self.omega_max, out, np.nan)

    def curve(self):
        """The integrated DOS as its steps: (omega_k, I(omega_k) = k / n_modes), k = 1..M."""
        return self.omega, np.arange(1, len(self.omega) + 1) / self.n_modes

    def histogram(self, bin_width=None, bins=None):
        """Histogram DOS.

        Parameters
        ----------
        bin_width : float, optional
            Bin width; :data:`BIN_WIDTH` for scaled frequencies, (range / 50) otherwise.
        bins : int or ndarray, optional
            Number of bins or edges (overrides ``bin_width``).

        Returns
        -------
        edges : ndarray, shape (B + 1,)
        density : ndarray, shape (B,)
            D(omega) per bin; sums times widths to the fraction of modes inside the edges (1 for
            complete spectra with the default range); NaN in a bin reaching above
            :attr:`omega_max` (its count is not known).
        """
        if bin_width is not None and not bin_width > 0:
            raise ValueError(f"bin_width must be positive, got {bin_width!r}")
        hi = self.omega[-1] if self.complete else self.omega_max
        lo = min(0.0, float(self.omega[0]))
        if bins is None:
            bins = bin_edges(lo, hi, bin_width or (BIN_WIDTH if self.scaled else max(hi - lo, 1e-300) / 50))
        counts, edges = np.histogram(self.omega, bins=bins)
        density = counts / (self.n_modes * np.diff(edges))
        return edges, np.where(edges[1:] <= self.omega_max * (1 + 1e-12), density, np.nan)

    def summary(self):
        return {**self.meta, "n_packings": self.n_packings, "n_modes": self.n_modes,
                "pooled": len(self.omega), "scaled": self.scaled,
                "omega_max": None if self.complete else self.omega_max}



@dataclass(frozen=True)
class KPMDensity:
    """KPM spectra of the packings of one state, pooled: the counterpart of
    :class:`DensityOfStates` for ``method="kpm"``.

    ``I(omega) = sum_k n_k I_k(omega f_k) / sum_k n_k`` over packings k with ``n_k = n_dof - 2``
    modes and frequency factor ``f_k = p_k^(1/6)`` (1 unscaled); its stochastic error adds the
    packings' in quadrature.

    Attributes
    ----------
    spectra : tuple of KPMSpectrum
    factors : tuple of float
    scaled : bool
    meta : dict
    """

    spectra: tuple
    factors: tuple
    scaled: bool
    meta: dict = field(default_factory=dict)

    method = "kpm"
    complete = False

    @property
    def n_packings(self):
        return len(self.spectra)

    @property
    def n_modes(self):
        return sum(s.n_dof - N_TRANSLATIONS for s in self.spectra)

    @property
    def omega_max(self):
        """Top of the common frequency range (same scaling as the curves)."""
        return min(s.omega_top / f for s, f in zip(self.spectra, self.factors))

    @property
    def bottom(self):
        """The lowest frequency at which every packing's kernel width is at most
        :data:`RESOLUTION_FRACTION` of the frequency (the collapse window must lie above it)."""
        return max(float(s.resolution(0.0)) / f for s, f in zip(self.spectra, self.factors)) \
            / RESOLUTION_FRACTION

    def resolution(self, omega):
        """The widest kernel among the packings at ``omega`` (same scaling)."""
        omega = np.asarray(omega, dtype=float)
        return np.max([s.resolution(omega * f) / f for s, f in zip(self.spectra, self.factors)],
                      axis=0)

    def per_packing(self, omega):
        """Per packing, n_k I_k(omega) (fractional mode counts) and their errors, shape (P, G)."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        counts, errors = [], []
        for s, f in zip(self.spectra, self.factors):
            i, e = s.integrated(omega * f)
            n = s.n_dof - N_TRANSLATIONS
            counts.append(n * i)
            errors.append(n * e)
        return np.array(counts), np.array(errors)

    def integrated(self, omega, error=False):
        """Pooled I(omega) (NaN above :attr:`omega_max`), and with ``error=True`` its stochastic
        error."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        counts, errors = self.per_packing(omega)
        i = counts.sum(axis=0) / self.n_modes
        e = np.sqrt((errors**2).sum(axis=0)) / self.n_modes
        i = np.where(omega <= self.omega_max, i, np.nan)
        return (i, e) if error else i

    def curve(self, points=2000):
        """I(omega) sampled on ``points`` frequencies up to :attr:`omega_max`."""
        omega = np.linspace(0, self.omega_max, points + 1)[1:]
        return omega, self.integrated(omega)

    def density(self, omega):
        """Pooled D(omega) per mode."""
        omega = np.asarray(omega, dtype=float)
        return sum((s.n_dof - N_TRANSLATIONS) * s.density(omega * f) * f
                   for s, f in zip(self.spectra, self.factors)) / self.n_modes

    def histogram(self, bin_width=None, bins=None):
        """D(omega) averaged over bins (from I at the edges), like
        :meth:`DensityOfStates.histogram`."""
        hi = self.omega_max
        if bins is None:
            bins = bin_edges(0.0, hi, bin_width or (BIN_WIDTH if self.scaled else hi / 50))
        edges = np.asarray(bins, dtype=float) if not np.isscalar(bins) else np.linspace(0, hi, int(bins) + 1)
        i = self.integrated(np.maximum(edges, 0.0))
        i[edges <= 0] = 0.0
        return edges, np.diff(i) / np.diff(edges)

    @property
    def range_top(self):
        return self.omega_max

    def summary(self):
        return {**self.meta, "method": "kpm", "n_packings": self.n_packings,
                "n_modes": self.n_modes, "scaled": self.scaled, "omega_max": self.omega_max,
                "resolved_from": self.bottom,
                "moments": [s.n_moments for s in self.spectra],
                "vectors": [s.n_vectors for s in self.spectra]}


def density_of_states(modes, scale=True):
    """Pool the spectra of several packings of one state.

    Parameters
    ----------
    modes : sequence of fricjam.analysis.modes.Modes, or of fricjam.analysis.kpm.KPMSpectrum
        One per packing, all of the same mu, computed with the same variant, friction and
        mobilized options and network thresholds; eigenvalue spectra (dense, slices, lowest k)
        or KPM spectra, not both.
    scale : bool
        Divide frequencies by p^(1/6).

    Returns
    -------
    DensityOfStates, or KPMDensity for KPM spectra
    """
    modes = list(modes)
    if not modes:
        raise ValueError("density_of_states needs at least one set of modes, got none")
    kinds = {isinstance(m, KPMSpectrum) for m in modes}
    if len(kinds) > 1:
        raise ValueError("cannot pool KPM spectra with eigenvalue spectra (dense, slices); use one "
                         "method for the packings of a state")
    def key(m):
        net = m.meta.get("network", {})
        return tuple(str(m.meta.get(k)) for k in _OPTIONS) + (net.get("f_tol"), net.get("mobilized_tol"))

    options = {key(m) for m in modes}
    if len(options) > 1:
        raise ValueError(f"cannot pool spectra with different options {sorted(options)} "
                         f"({', '.join(_OPTIONS)}, f_tol, mobilized_tol)")
    meta = {k: modes[0].meta.get(k) for k in _OPTIONS}
    meta["pressure"] = [m.meta["pressure"] for m in modes]
    factors = [m.meta["pressure"] ** (1 / 6) if scale else 1.0 for m in modes]
    if kinds == {True}:
        return KPMDensity(spectra=tuple(modes), factors=tuple(factors), scaled=scale, meta=meta)
    parts = []
    for m, factor in zip(modes, factors):
        parts.append((np.sort(m.vibrational() / factor), m.n_dof - N_TRANSLATIONS,
                      m.exact_top / factor))
    omegas = [p[0] for p in parts]
    n_modes = sum(p[1] for p in parts)
    top = min(p[2] for p in parts)
    return DensityOfStates(omega=np.sort(np.concatenate(omegas)), n_modes=n_modes,
                           omega_max=top, scaled=scale, n_packings=len(modes), meta=meta,
                           realizations=tuple(parts))
