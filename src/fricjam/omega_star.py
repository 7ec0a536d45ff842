"""The crossover frequency omega* from the collapse of the integrated DOS (``physics.md`` 5).

Near isostaticity the integrated DOS of a state is ``I(omega) = D_pl omega* Phi(omega / omega*)``
(Debye-like ``I ~ omega^2`` below omega*, the plateau ``I ~ D_pl omega`` above), so on log-log
axes the curves of different states differ by a shift along the diagonal by ``ln omega*``.  For
each state k, ``a_k = ln omega*_k`` minimises

    E_k(a) = mean over 50 points ln x in [ln x1, ln x2] of
             [ ln(I_k(x e^a) / e^a) - ln(I_r(x omega*_r) / omega*_r) - b ]^2

against a reference state r, with the overlap window ``[x1, x2] = [1, 3]`` in ``x = omega / omega*``
(the window moves with the trial ``a`` inside the objective, so one minimisation per state is
self-consistent); ``b = 0`` unless ``offset=True`` (a free vertical shift when plateau heights
differ, e.g. between friction coefficients).  The minimum is found on a coarse scan of ``a``
(+-3 around an initial estimate) refined by bounded Brent.  ``I`` is the exact step ECDF of the
pooled modes, tabulated on a fine log grid (4000 points per state) and interpolated linearly in
(ln omega, ln I), which is monotone and, at these mode densities, indistinguishable from PCHIP.

Absolute scale (``scale``): omega* is defined up to one overall constant.  By default the
reference's omega*_r is the ``omega*`` of a fit of its I to the crossover form
``D_pl omega* [x - 1 + exp(-x)]`` (:func:`crossover_fit`: least squares in ln I weighted by the
ECDF's inverse variance I N / (1 - I), on the modes with I <= 0.2);
``"half-plateau"`` takes the frequency where its D falls to half the fitted plateau (ln 2 omega*
for the crossover form), and a number fixes omega*_r directly.  The reference is by default the
state with the most modes inside its window (the best-resolved shoulder).

Errors: ``bootstrap`` resamples the packings of every state with replacement (200 times by
default) and refits everything, reference scale included; ``systematic`` is the largest change
when the window is [0.7, 2] or [1.5, 4] or the reference is the second-best state; ``error``
combines the two in quadrature.  ``ratio_error`` is the bootstrap error of omega*_k / omega*_r.
Alternative definitions are reported beside: the crossover fit, the half-plateau frequency and
the frequency where I reaches a small level (default 0.01).
"""

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from .dos import DensityOfStates

WINDOW = (1.0, 3.0)
SYSTEMATIC_WINDOWS = ((0.7, 2.0), (1.5, 4.0))
#: fewest pooled modes a state must have below the lower window edge
MIN_MODES = 10
#: crossover fits use the modes with I <= this
CROSSOVER_MAX = 0.2
_GRID = 4000
_POINTS = 50
_SPAN = 3.0  # search range of a around its initial estimate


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
        Per realization, the number of modes at or below each grid frequency (or, for a curve,
        I itself with P = 1).
    n_modes : ndarray, shape (P,)
        Normalization of each realization.
    top : float
        I is exact up to this frequency.
    label : str
    resamplable : bool
        False for a curve, which has no realizations to bootstrap.
    """

    def __init__(self, ln_grid, counts, n_modes, top, label="", resamplable=True):
        self.ln_grid, self.counts, self.n_modes = ln_grid, counts, np.asarray(n_modes, dtype=float)
        self.top, self.label, self.resamplable = float(top), str(label), resamplable

    @property
    def n_realizations(self):
        return len(self.n_modes)

    @classmethod
    def from_frequencies(cls, realizations, n_modes=None, label="", top=math.inf):
        """From per-packing frequency arrays (translations removed); ``n_modes`` per packing
        defaults to the number of frequencies (complete spectra)."""
        parts = [np.sort(np.asarray(w, dtype=np.float64)) for w in realizations]
        if not parts or any(p.ndim != 1 or len(p) == 0 for p in parts):
            raise ValueError(f"state {label!r}: needs at least one non-empty array of frequencies")
        n = [len(p) for p in parts] if n_modes is None else list(n_modes)
        positive = np.concatenate([p[p > 0] for p in parts])
        if len(positive) < MIN_MODES:
            raise ValueError(f"state {label!r} has {len(positive)} positive frequencies; at least "
                             f"{MIN_MODES} are needed")
        hi = positive.max() if math.isinf(top) else top
        ln_grid = np.linspace(math.log(positive.min()) - 0.05, math.log(hi), _GRID)
        counts = np.stack([np.searchsorted(p, np.exp(ln_grid), side="right") for p in parts])
        return cls(ln_grid, counts.astype(float), n, hi, label)

    @classmethod
    def from_dos(cls, dos, label=None):
        """From a :class:`fricjam.dos.DensityOfStates`, keeping its packings for the bootstrap."""
        if label is None:
            label = f"mu={dos.meta.get('mu')}, p={np.mean(dos.meta.get('pressure', [np.nan])):.3g}"
        parts = dos.realizations or ((dos.omega, dos.n_modes, dos.omega_max),)
        return cls.from_frequencies([p[0] for p in parts], [p[1] for p in parts], label,
                                    top=min(p[2] for p in parts))

    @classmethod
    def from_curve(cls, omega, idos, label=""):
        """From samples of an integrated DOS I(omega) (ascending omega > 0, I non-decreasing)."""
        omega, idos = np.asarray(omega, dtype=float), np.asarray(idos, dtype=float)
        if omega.ndim != 1 or omega.shape != idos.shape or len(omega) < 4:
            raise ValueError(f"state {label!r}: omega and I must be 1-D of equal length >= 4")
        if np.any(omega <= 0) or np.any(np.diff(omega) <= 0) or np.any(np.diff(idos) < 0):
            raise ValueError(f"state {label!r}: omega must be positive and increasing and I "
                             "non-decreasing")
        ln_grid = np.linspace(math.log(omega[0]), math.log(omega[-1]), _GRID)
        table = np.interp(ln_grid, np.log(omega), idos)
        return cls(ln_grid, table[None], [1.0], omega[-1], label, resamplable=False)

    def idos(self, weights=None):
        """I on the grid, for realization weights (multiplicities) or all realizations once."""
        w = np.ones(self.n_realizations) if weights is None else weights
        return (w @ self.counts) / (w @ self.n_modes)

    def modes_below(self, omega, weights=None):
        """Pooled number of modes at or below ``omega`` (for a curve: inf inside its range, 0
        below it)."""
        if not self.resamplable:
            return math.inf if math.log(omega) >= self.ln_grid[0] else 0.0
        w = np.ones(self.n_realizations) if weights is None else weights
        return float(np.interp(math.log(omega), self.ln_grid, w @ self.counts))


def _log_table(spectrum, weights=None):
    """ln I on the grid, floored at half a mode (at half the smallest positive I for a curve)."""
    i = spectrum.idos(weights)
    if spectrum.resamplable:
        w = np.ones(spectrum.n_realizations) if weights is None else weights
        floor = 0.5 / (w @ spectrum.n_modes)
    else:
        floor = 0.5 * i[i > 0].min()
    return np.log(np.maximum(i, floor))


def _crossover(x):
    """x - 1 + exp(-x), by its series below 1e-3 where the difference cancels."""
    x = np.asarray(x, dtype=float)
    out = np.empty_like(x)
    small = x < 1e-3
    xs, xl = x[small], x[~small]
    out[small] = xs * xs * (0.5 - xs * (1.0 / 6.0 - xs / 24.0))
    out[~small] = xl + np.expm1(-xl)
    return out


def crossover_fit(spectrum, weights=None, max_idos=CROSSOVER_MAX):
    """Fit I = D_pl omega* [x - 1 + exp(-x)], x = omega / omega*, to the modes with I <= max_idos
    (least squares in ln I; for each trial omega* the best ln D_pl is the mean residual, and
    ln omega* is found by a coarse scan refined by bounded Brent).

    Returns
    -------
    omega_star, plateau : float
    """
    ln_i = _log_table(spectrum, weights)
    i = np.exp(ln_i)
    if spectrum.resamplable:
        n = spectrum.n_modes.sum() if weights is None else weights @ spectrum.n_modes
        low = MIN_MODES / n
    else:
        low = 1e-12
    use = (i >= low) & (i <= max_idos) & (spectrum.ln_grid <= math.log(spectrum.top))
    if use.sum() < 10:
        raise UnresolvedStateError(spectrum.label, f"state {spectrum.label!r}: too few modes with "
                                   f"I <= {max_idos} for a crossover fit")
    lw, li = spectrum.ln_grid[use], ln_i[use]
    # weights 1 / var(ln I) of an ECDF, I N / (1 - I): the few-mode tail must not dominate
    wt = i[use] / (1.0 - i[use]) if spectrum.resamplable else np.ones(len(lw))
    wt = wt / wt.sum()

    def misfit(ln_w):
        r = li - ln_w - np.log(_crossover(np.exp(lw - ln_w)))
        return r - wt @ r

    def error(ln_w):
        r = misfit(ln_w)
        return float(wt @ (r * r))

    trial = np.linspace(lw[0] - 2.0, lw[-1] + 2.0, 41)
    best = trial[int(np.argmin([error(a) for a in trial]))]
    step = trial[1] - trial[0]
    ln_w = float(minimize_scalar(error, bounds=(best - step, best + step), method="bounded",
                                 options={"xatol": 1e-8}).x)
    r = li - ln_w - np.log(_crossover(np.exp(lw - ln_w)))
    return math.exp(ln_w), math.exp(float(wt @ r))


def half_plateau(spectrum, plateau, weights=None, width=0.1):
    """Lowest frequency where D (a centred difference of I over +-``width`` in ln omega) reaches
    half the plateau value."""
    i = spectrum.idos(weights)
    lg = spectrum.ln_grid
    step = lg[1] - lg[0]
    k = max(int(round(width / step)), 1)
    d = (i[2 * k:] - i[:-2 * k]) / (np.exp(lg[2 * k:]) - np.exp(lg[:-2 * k]))
    hit = np.nonzero(d >= 0.5 * plateau)[0]
    if not len(hit):
        raise ValueError(f"state {spectrum.label!r}: D never reaches half its plateau")
    return float(math.exp(lg[k + hit[0]]))


def idos_level(spectrum, level=0.01, weights=None):
    """Frequency where I first reaches ``level``."""
    i = spectrum.idos(weights)
    j = np.searchsorted(i, level)
    if j == 0 or j >= len(i):
        raise ValueError(f"state {spectrum.label!r}: I does not cross {level} inside the data")
    return float(math.exp(np.interp(level, i[j - 1:j + 1], spectrum.ln_grid[j - 1:j + 1])))


def _collapse(ln_table_k, grid_k, target, u, guess, offset):
    """ln omega*_k (and the offset b) minimising E_k; the target is the reference curve on u."""

    def error(a):
        diff = np.interp(u + a, grid_k, ln_table_k) - a - target
        if offset:
            diff = diff - diff.mean()
        return float(np.mean(diff * diff))

    trial = guess + np.linspace(-_SPAN, _SPAN, 121)
    best = trial[int(np.argmin([error(a) for a in trial]))]
    step = trial[1] - trial[0]
    res = minimize_scalar(error, bounds=(best - step, best + step), method="bounded",
                          options={"xatol": 1e-7})
    a = float(res.x)
    b = float(np.mean(np.interp(u + a, grid_k, ln_table_k) - a - target)) if offset else 0.0
    return a, b


def _fit_all(spectra, weights, reference, window, scale, offset, guesses):
    """One collapse of all states: omega* (S,) and offsets (S,).

    ``guesses`` are initial estimates of ln omega* (the crossover fits of the full data); only the
    reference is refitted here, for the absolute scale.
    """
    s = len(spectra)
    tables = [_log_table(sp, None if weights is None else weights[k]) for k, sp in enumerate(spectra)]
    ref = spectra[reference]
    w_ref = None if weights is None else weights[reference]
    if scale == "crossover":
        a_ref = math.log(crossover_fit(ref, w_ref)[0])
    elif scale == "half-plateau":
        a_ref = math.log(half_plateau(ref, crossover_fit(ref, w_ref)[1], w_ref))
    else:
        a_ref = math.log(float(scale))
    u = np.linspace(math.log(window[0]), math.log(window[1]), _POINTS)
    target = np.interp(u + a_ref, ref.ln_grid, tables[reference]) - a_ref
    a = np.full(s, a_ref)
    b = np.zeros(s)
    for k in range(s):
        if k != reference:
            guess = guesses[k] + a_ref - guesses[reference]
            a[k], b[k] = _collapse(tables[k], spectra[k].ln_grid, target, u, guess, offset)
    return np.exp(a), b


def _fit_checked(spectra, reference, window, scale, offset, guesses):
    """omega* of all states for one window and reference, with the windows checked."""
    w_star = _fit_all(spectra, None, reference, window, scale, offset, guesses)[0]
    _check_windows(spectra, w_star, window)
    return w_star


def _check_windows(spectra, omega, window):
    for sp, w in zip(spectra, omega):
        below = sp.modes_below(window[0] * w)
        if below < MIN_MODES:
            raise UnresolvedStateError(
                sp.label, f"state {sp.label!r}: only {below:.0f} modes below the window (omega < "
                f"{window[0]} omega* = {window[0] * w:.4g}); at least {MIN_MODES} are needed: "
                "pool more packings or use a larger window")
        if window[1] * w > sp.top:
            raise UnresolvedStateError(
                sp.label, f"state {sp.label!r}: the window reaches omega = {window[1] * w:.4g}, "
                f"above its exact range (top mode {sp.top:.4g})")


@dataclass(frozen=True)
class OmegaStar:
    """omega* of several states from the collapse (module docstring).

    Attributes
    ----------
    labels : list of str
    omega_star : ndarray, shape (S,)
        In the frequency units of the input (scaled by p^(-1/6) for a scaled DOS).
    error, bootstrap, systematic : ndarray, shape (S,)
        Total (quadrature), bootstrap and window/reference errors (NaN where unavailable).
    ratio, ratio_error : ndarray, shape (S,)
        omega*_k / omega*_r and its bootstrap error.
    offset : ndarray, shape (S,)
        Fitted vertical offsets b (0 unless ``offset=True``).
    alternatives : dict of ndarray
        "crossover" (fit omega*), "plateau" (fit D_pl), "half_plateau", "idos_level".
    reference : int
    window : tuple
    scale : str or float
    n_bootstrap : int
    """

    labels: list
    omega_star: np.ndarray
    error: np.ndarray
    bootstrap: np.ndarray
    systematic: np.ndarray
    ratio: np.ndarray
    ratio_error: np.ndarray
    offset: np.ndarray
    alternatives: dict
    reference: int
    window: tuple
    scale: object
    n_bootstrap: int
    meta: list = field(default_factory=list)

    def summary(self):
        rows = []
        for k, label in enumerate(self.labels):
            row = {"label": label, "omega_star": self.omega_star[k], "error": self.error[k],
                   "bootstrap": self.bootstrap[k], "systematic": self.systematic[k],
                   "ratio": self.ratio[k], "ratio_error": self.ratio_error[k],
                   "offset": self.offset[k], "reference": k == self.reference,
                   **{name: v[k] for name, v in self.alternatives.items()}}
            if self.meta:
                row.update(self.meta[k])
            rows.append({k2: (None if isinstance(v, float) and math.isnan(v) else v)
                         for k2, v in row.items()})
        return {"window": list(self.window), "scale": self.scale, "n_bootstrap": self.n_bootstrap,
                "states": rows}


def as_spectrum(state, label=""):
    """A :class:`Spectrum` from a Spectrum, a DensityOfStates, or a sequence of Modes."""
    if isinstance(state, Spectrum):
        return state
    if isinstance(state, DensityOfStates):
        return Spectrum.from_dos(state, label or None)
    from .dos import density_of_states
    from .modes import Modes

    state = list(state)
    if state and all(isinstance(m, Modes) for m in state):
        return Spectrum.from_dos(density_of_states(state), label or None)
    raise TypeError("a state must be a Spectrum, a DensityOfStates or a list of Modes; for raw "
                    "frequencies or an I(omega) curve use Spectrum.from_frequencies / from_curve")


def omega_star(states, *, window=WINDOW, reference=None, scale="crossover", offset=False,
               n_bootstrap=200, seed=0, systematic=True, level=0.01):
    """omega* of each state by collapsing the integrated DOS.

    Parameters
    ----------
    states : sequence
        At least two states, each a :class:`Spectrum`, a DensityOfStates or a list of Modes.
    window : (float, float)
        Overlap window in omega / omega*, 0 < x1 < x2.
    reference : int, optional
        Index of the reference state (default: most modes in its window).
    scale : {"crossover", "half-plateau"} or float
        Absolute-scale convention (module docstring).
    offset : bool
        Fit a free vertical offset per state.
    n_bootstrap : int
        Bootstrap resamples over realizations (0 to skip).
    seed : int
        Seed of the bootstrap.
    systematic : bool
        Refit with the other windows and reference.
    level : float
        I level of the ``idos_level`` alternative.

    Returns
    -------
    OmegaStar
    """
    spectra = [as_spectrum(s) for s in states]
    if len(spectra) < 2:
        raise ValueError(f"omega_star needs at least two states to collapse, got {len(spectra)}")
    x1, x2 = (float(v) for v in window)
    if not (0 < x1 < x2):
        raise ValueError(f"window must satisfy 0 < x1 < x2, got {window!r}")
    if not (isinstance(scale, (int, float)) and scale > 0) and scale not in ("crossover", "half-plateau"):
        raise ValueError(f"scale must be 'crossover', 'half-plateau' or a positive number, got {scale!r}")
    if not (isinstance(n_bootstrap, int) and n_bootstrap >= 0):
        raise ValueError(f"n_bootstrap must be an integer >= 0, got {n_bootstrap!r}")
    s = len(spectra)
    cross, plateau = np.array([crossover_fit(sp) for sp in spectra]).T
    guesses = np.log(cross)
    # best resolved: most pooled modes inside the window (a curve counts as infinitely many,
    # curves among themselves by the fraction of modes inside)
    share = np.array([np.interp(np.log([x2 * c, x1 * c]), sp.ln_grid, sp.idos()) @ [1, -1]
                      for sp, c in zip(spectra, cross)])
    count = np.array([share[k] * sp.n_modes.sum() if sp.resamplable else np.inf
                      for k, sp in enumerate(spectra)])
    order = np.lexsort((-share, -count))
    ref = int(order[0]) if reference is None else int(reference)
    if not 0 <= ref < s:
        raise ValueError(f"reference must be an index in [0, {s}), got {reference!r}")
    w_star, b = _fit_all(spectra, None, ref, (x1, x2), scale, offset, guesses)
    _check_windows(spectra, w_star, (x1, x2))
    alternatives = {
        "crossover": cross, "plateau": plateau,
        "half_plateau": np.array([_maybe(half_plateau, sp, d) for sp, d in zip(spectra, plateau)]),
        "idos_level": np.array([_maybe(idos_level, sp, level) for sp in spectra]),
    }
    boot = np.full(s, np.nan)
    ratio_err = np.full(s, np.nan)
    if n_bootstrap and all(sp.resamplable and sp.n_realizations > 1 for sp in spectra):
        rng = np.random.default_rng(seed)
        samples = np.empty((n_bootstrap, s))
        for t in range(n_bootstrap):
            weights = [np.bincount(rng.integers(0, sp.n_realizations, sp.n_realizations),
                                   minlength=sp.n_realizations).astype(float) for sp in spectra]
            samples[t] = _fit_all(spectra, weights, ref, (x1, x2), scale, offset, guesses)[0]
        boot = samples.std(axis=0, ddof=1)
        ratio_err = (samples / samples[:, [ref]]).std(axis=0, ddof=1)
    sys_err = np.full(s, np.nan)
    if systematic:
        alt = []
        for win in SYSTEMATIC_WINDOWS:
            alt.append(_maybe(lambda w: _fit_checked(spectra, ref, w, scale, offset, guesses), win))
        other = int(order[1]) if order[0] == ref else int(order[0])
        alt.append(_maybe(lambda r: _fit_checked(spectra, r, (x1, x2), scale, offset, guesses), other))
        alt = [a for a in alt if np.all(np.isfinite(a))]
        if alt:
            sys_err = np.max(np.abs(np.array(alt) - w_star), axis=0)
    error = np.sqrt(np.nan_to_num(boot) ** 2 + np.nan_to_num(sys_err) ** 2)
    error[np.isnan(boot) & np.isnan(sys_err)] = np.nan
    return OmegaStar(labels=[sp.label for sp in spectra], omega_star=w_star, error=error,
                     bootstrap=boot, systematic=sys_err, ratio=w_star / w_star[ref],
                     ratio_error=ratio_err, offset=b, alternatives=alternatives, reference=ref,
                     window=(x1, x2), scale=scale, n_bootstrap=n_bootstrap if np.any(np.isfinite(boot)) else 0)


def window_scan(states, overlaps=None, *, lower=WINDOW[0], reference=None, scale="crossover",
                offset=False):
    """omega* of every state for windows [lower, overlap] (the seed paper's Fig. 2a).

    Returns
    -------
    overlaps : ndarray, shape (W,)
    omega_star : ndarray, shape (S, W)
        NaN where the window leaves a state's data.
    """
    spectra = [as_spectrum(s) for s in states]
    overlaps = np.geomspace(1.5, 10.0, 12) if overlaps is None else np.asarray(overlaps, dtype=float)
    if np.any(overlaps <= lower):
        raise ValueError(f"every overlap must exceed the lower edge {lower}")
    base = omega_star(spectra, window=(lower, float(overlaps[0])), reference=reference,
                      scale=scale, offset=offset, n_bootstrap=0, systematic=False)
    guesses = np.log(base.alternatives["crossover"])
    out = np.full((len(spectra), len(overlaps)), np.nan)
    for j, x2 in enumerate(overlaps):
        out[:, j] = _maybe(lambda w: _fit_checked(spectra, base.reference, w, scale, offset, guesses),
                           (lower, float(x2)), size=len(spectra))
    return overlaps, out


def _maybe(fn, arg, *rest, size=None):
    """fn(arg, ...) or NaN (an array of NaN of ``size``) where the data do not allow it."""
    try:
        return fn(arg, *rest)
    except (ValueError, RuntimeError):
        return math.nan if size is None else np.full(size, np.nan)
