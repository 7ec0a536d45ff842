"""A state's integrated DOS as a curve with the range where it is exact (dense, slices) or
resolved (KPM), and its absolute frequency scales: the crossover fit, the half-plateau frequency
and the frequency of a small I (the inputs of :mod:`fricjam.analysis.collapse`)."""

import math

import numpy as np
from scipy.optimize import minimize_scalar

from .dos import DensityOfStates, KPMDensity, density_of_states
from .kpm import KPMSpectrum
from .modes import Modes

#: crossover fits use the modes with I <= this (the plateau of frictional spectra reaches I ~ 0.5)
CROSSOVER_MAX = 0.5
#: fewest pooled modes a state must have below the lower window edge (~17% statistical error)
MIN_MODES = 50
#: points of the exact pooled ECDF's log grid
GRID = 4000


class UnresolvedStateError(ValueError):
    """A state's spectrum does not resolve its window (too few modes, or outside its data)."""

    def __init__(self, label, message):
        super().__init__(message)
        self.label = label

class Spectrum:
    """The integrated DOS of one state, tabulated for fitting, with its realizations.

    Build it with :meth:`from_dos`, :meth:`from_frequencies` or :meth:`from_curve`.

    Attributes
    ----------
    ln_grid : ndarray, shape (G,)
        ln omega of the table.
    counts : ndarray, shape (P, G)
        Per realization, the number of modes at or below each grid frequency (a curve: I, P = 1).
    n_modes : ndarray, shape (P,)
        Normalization of each realization.
    top : float
        I is exact up to this frequency.
    label : str
    resamplable : bool
        True if there are realizations to bootstrap (a frequency list of more than one packing).
    """

    def __init__(self, ln_grid, counts, n_modes, top, label="", curve=False, bottom=0.0):
        self.ln_grid, self.counts = ln_grid, counts
        self.n_modes = np.asarray(n_modes, dtype=float)
        self.top, self.label, self.curve = float(top), str(label), curve
        self.bottom = float(bottom)

    @property
    def n_realizations(self):
        return len(self.n_modes)

    @property
    def resamplable(self):
        return not self.curve and self.n_realizations > 1

    @classmethod
    def from_frequencies(cls, realizations, n_modes=None, label="", top=math.inf):
        """From per-packing frequency arrays (translations removed; unstable modes as negative
        frequencies count as below every frequency); ``n_modes`` per packing defaults to the
        number of frequencies (complete spectra)."""
        parts = [np.sort(np.asarray(w, dtype=np.float64)) for w in realizations]
        if not parts or any(p.ndim != 1 or len(p) == 0 for p in parts):
            raise ValueError(f"state {label!r}: needs at least one non-empty array of frequencies")
        if not all(np.all(np.isfinite(p)) for p in parts):
            raise ValueError(f"state {label!r}: frequencies must be finite")
        n = [len(p) for p in parts] if n_modes is None else [float(v) for v in n_modes]
        if len(n) != len(parts):
            raise ValueError(f"state {label!r}: n_modes has {len(n)} entries for {len(parts)} realizations")
        if any(v < len(p) for v, p in zip(n, parts)):
            raise ValueError(f"state {label!r}: n_modes must be at least the number of frequencies")
        positive = np.concatenate([p[p > 0] for p in parts])
        if len(positive) < MIN_MODES:
            raise UnresolvedStateError(label, f"state {label!r} has {len(positive)} positive "
                                       f"frequencies; at least {MIN_MODES} are needed")
        hi = positive.max() if math.isinf(top) else top
        lo = max(positive.min(), 1e-8 * hi)
        ln_grid = np.linspace(math.log(lo) - 0.05, math.log(hi), GRID)
        counts = np.stack([np.searchsorted(p, np.exp(ln_grid), side="right") for p in parts])
        return cls(ln_grid, counts.astype(float), n, hi, label)

    @classmethod
    def from_dos(cls, dos, label=None):
        """From a :class:`fricjam.analysis.dos.DensityOfStates` or a :class:`fricjam.analysis.dos.KPMDensity`,
        keeping its packings for the bootstrap."""
        if label is None:
            label = f"mu={dos.meta.get('mu')}, p={np.mean(dos.meta.get('pressure', [np.nan])):.3g}"
        if getattr(dos, "method", None) == "kpm":
            return cls.from_kpm(dos, label)
        parts = dos.realizations or ((dos.omega, dos.n_modes, dos.omega_max),)
        return cls.from_frequencies([p[0] for p in parts], [p[1] for p in parts], label,
                                    top=min(p[2] for p in parts))

    @classmethod
    def from_kpm(cls, kdos, label=""):
        """From a :class:`fricjam.analysis.dos.KPMDensity`: each packing's smooth I(omega) as fractional
        mode counts on the grid (so the bootstrap resamples packings), resolved from
        :attr:`~fricjam.analysis.dos.KPMDensity.bottom` (a window below it is not fitted) to the top of its
        range."""
        lo, hi = kdos.bottom, kdos.omega_max
        if not 0 < lo < hi:
            raise UnresolvedStateError(label, f"state {label!r}: the KPM spectrum resolves no "
                                       f"frequency (kernel width {kdos.resolution(0.0):.4g} at "
                                       "low frequency); use more moments")
        ln_grid = np.linspace(math.log(lo) - 0.05, math.log(hi), GRID)
        counts, _ = kdos.per_packing(np.exp(ln_grid))
        n = [s.n_dof - 2 for s in kdos.spectra]
        counts = np.maximum.accumulate(np.clip(counts, 0.0, None), axis=1)
        if float(np.interp(math.log(hi), ln_grid, counts.sum(axis=0))) < MIN_MODES:
            raise UnresolvedStateError(label, f"state {label!r} has fewer than {MIN_MODES} modes "
                                       "in its resolved range")
        return cls(ln_grid, counts, n, hi, label, bottom=lo)

    @classmethod
    def from_curve(cls, omega, idos, label=""):
        """From samples of an integrated DOS I(omega): ascending omega > 0, I non-decreasing in
        (0, 1], tabulated log-log."""
        omega, idos = np.asarray(omega, dtype=float), np.asarray(idos, dtype=float)
        if omega.ndim != 1 or omega.shape != idos.shape or len(omega) < 4:
            raise ValueError(f"state {label!r}: omega and I must be 1-D of equal length >= 4")
        if not (np.all(np.isfinite(omega)) and np.all(np.isfinite(idos))):
            raise ValueError(f"state {label!r}: omega and I must be finite")
        if np.any(omega <= 0) or np.any(np.diff(omega) <= 0) or np.any(np.diff(idos) < 0) \
                or idos[0] <= 0 or idos[-1] > 1:
            raise ValueError(f"state {label!r}: omega must be positive and increasing and I "
                             "non-decreasing in (0, 1]")
        ln_grid = np.linspace(math.log(omega[0]), math.log(omega[-1]), GRID)
        table = np.exp(np.interp(ln_grid, np.log(omega), np.log(idos)))
        return cls(ln_grid, table[None], [1.0], omega[-1], label, curve=True)

    def _weights(self, weights):
        return np.ones(self.n_realizations) if weights is None else weights

    def idos(self, weights=None):
        """I on the grid, for realization weights (multiplicities) or all realizations once."""
        w = self._weights(weights)
        return (w @ self.counts) / (w @ self.n_modes)

    def log_idos(self, weights=None):
        """ln I on the grid, floored at half a mode (half the smallest I of a curve)."""
        i = self.idos(weights)
        floor = 0.5 * i[i > 0].min() if self.curve else 0.5 / (self._weights(weights) @ self.n_modes)
        return np.log(np.maximum(i, floor))

    def modes_below(self, omega, weights=None):
        """Pooled number of modes at or below ``omega`` (a curve: inf inside its range)."""
        if self.curve:
            return math.inf if math.log(omega) >= self.ln_grid[0] else 0.0
        return float(np.interp(math.log(omega), self.ln_grid, self._weights(weights) @ self.counts))

def _crossover(x):
    """x - 1 + exp(-x), by its series below 1e-3 where the difference cancels."""
    x = np.asarray(x, dtype=float)
    out = np.empty_like(x)
    small = x < 1e-3
    xs, xl = x[small], x[~small]
    out[small] = xs * xs * (0.5 - xs * (1.0 / 6.0 - xs / 24.0))
    out[~small] = xl + np.expm1(-xl)
    return out

def minimise(error, lo, hi, points, edge=None):
    """Global minimum of a 1-D function on [lo, hi]: a coarse scan, then bounded Brent around
    the best point.  ``error`` takes a number, and an array of points for the scan (one call,
    returning their errors).  With ``edge`` (a list), appends whether the minimum sits on a bound."""
    trial = np.linspace(lo, hi, points)
    best = trial[int(np.argmin(error(trial)))]
    step = trial[1] - trial[0]
    a = float(minimize_scalar(error, bounds=(max(best - step, lo), min(best + step, hi)),
                              method="bounded", options={"xatol": 1e-8}).x)
    if edge is not None:
        edge.append(min(a - lo, hi - a) < 1e-3 * step)
    return a

def crossover_fit(spectrum, weights=None, max_idos=CROSSOVER_MAX):
    """Fit I = D_pl omega* [x - 1 + exp(-x)], x = omega / omega*, to the modes with I <= max_idos
    (least squares in ln I, weighted by I N / (1 - I); for each trial omega* the best ln D_pl is
    the weighted mean residual).

    Returns
    -------
    omega_star, plateau : float
    """
    ln_i = spectrum.log_idos(weights)
    i = np.exp(ln_i)
    low = 1e-12 if spectrum.curve else MIN_MODES / (spectrum._weights(weights) @ spectrum.n_modes)
    use = (i >= low) & (i <= max_idos) & (spectrum.ln_grid <= math.log(spectrum.top))
    n = math.inf if spectrum.curve else spectrum._weights(weights) @ spectrum.n_modes
    if use.sum() < 10 or (np.ptp(i[use]) * n < MIN_MODES if use.any() else True):
        raise UnresolvedStateError(spectrum.label, f"state {spectrum.label!r}: too few modes with "
                                   f"I <= {max_idos} for a crossover fit")
    lw, li = spectrum.ln_grid[use], ln_i[use]
    # weights 1 / var(ln I) of an ECDF: the few-mode tail must not dominate
    wt = np.ones(len(lw)) if spectrum.curve else i[use] / (1.0 - i[use])
    wt = wt / wt.sum()

    def residual(ln_w):  # ln_w a number, or an array (T,) of trials -> r (T, L), mean (T,)
        ln_w = np.asarray(ln_w, dtype=float)[..., None]
        r = li - ln_w - np.log(_crossover(np.exp(lw - ln_w)))
        return r, r @ wt

    def error(ln_w):
        r, mean = residual(ln_w)
        e = ((r - mean[..., None]) ** 2) @ wt
        return float(e) if e.ndim == 0 else e

    ln_w = minimise(error, lw[0] - 2.0, lw[-1] + 2.0, 41)
    return math.exp(ln_w), math.exp(float(residual(ln_w)[1]))

def crossover_interior(spectrum, omega_star, max_idos=CROSSOVER_MAX):
    """True if a crossover fit's omega* lies inside the frequencies it was fitted on."""
    i = spectrum.idos()
    inside = spectrum.ln_grid[(i > 0) & (i <= max_idos)]
    return len(inside) > 0 and inside[0] < math.log(omega_star) < inside[-1]

def half_plateau(spectrum, plateau, omega_star=None, weights=None, width=0.1, min_modes=400):
    """The frequency below which D stays under half the plateau: the last upward crossing of
    D_pl / 2 below ``3 omega*`` (the crossover fit's by default), so that noise among the lowest
    modes does not decide it.  D is a centred difference of I over at least +-``width`` in
    ln omega, widened until the difference spans ``min_modes`` pooled modes (~5% noise)."""
    i = spectrum.idos(weights)
    lg = spectrum.ln_grid
    step = lg[1] - lg[0]
    n = math.inf if spectrum.curve else spectrum._weights(weights) @ spectrum.n_modes
    if omega_star is None:
        omega_star = crossover_fit(spectrum, weights)[0]
    k0 = max(int(round(width / step)), 1)
    centres, values = [], []
    for c in range(k0, len(lg) - k0):
        if lg[c] > math.log(3 * omega_star):
            break
        k = k0
        while (i[min(c + k, len(lg) - 1)] - i[max(c - k, 0)]) * n < min_modes and k < c and c + k < len(lg) - 1:
            k = int(k * 1.25) + 1
        lo, hi = max(c - k, 0), min(c + k, len(lg) - 1)
        centres.append(lg[c])
        values.append((i[hi] - i[lo]) / (math.exp(lg[hi]) - math.exp(lg[lo])))
    values = np.array(values)
    below = np.nonzero(values < 0.5 * plateau)[0]
    if not len(below) or below[-1] + 1 >= len(values):
        raise ValueError(f"state {spectrum.label!r}: D does not cross half its plateau inside the data")
    return float(math.exp(centres[below[-1] + 1]))

def idos_level(spectrum, level=0.01, weights=None):
    """Frequency where I first reaches ``level``."""
    i = spectrum.idos(weights)
    j = np.searchsorted(i, level)
    if j == 0 or j >= len(i):
        raise ValueError(f"state {spectrum.label!r}: I does not cross {level} inside the data")
    return float(math.exp(np.interp(level, i[j - 1:j + 1], spectrum.ln_grid[j - 1:j + 1])))

def as_spectrum(state, label=""):
    """A :class:`Spectrum` from a Spectrum, a DensityOfStates, or a sequence of Modes."""
    if isinstance(state, Spectrum):
        return state
    if isinstance(state, (DensityOfStates, KPMDensity)):
        return Spectrum.from_dos(state, label or None)

    state = list(state)
    if state and (all(isinstance(m, Modes) for m in state)
                  or all(isinstance(m, KPMSpectrum) for m in state)):
        return Spectrum.from_dos(density_of_states(state), label or None)
    raise TypeError("a state must be a Spectrum, a DensityOfStates or a list of Modes; for raw "
                    "frequencies or an I(omega) curve use Spectrum.from_frequencies / from_curve")
