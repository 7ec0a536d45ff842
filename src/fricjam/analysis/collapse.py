"""The crossover frequency omega* from the collapse of the integrated DOS (``physics.md`` 5).

Near isostaticity the integrated DOS of a state is ``I(omega) = D_pl omega* Phi(omega / omega*)``
(Debye-like ``I ~ omega^2`` below omega*, the plateau ``I ~ D_pl omega`` above), so on log-log
axes the curves of different states differ by a shift along the diagonal by ``ln omega*``.  For
each state k, ``a_k = ln omega*_k`` minimises

    E_k(a) = mean over 50 points ln x in [ln x1, ln x2] of
             [ ln(I_k(x e^a) / e^a) - ln(I_r(x omega*_r) / omega*_r) - b ]^2

against a reference state r, with the overlap window ``[x1, x2] = [1, 3]`` in ``x = omega / omega*``
(the window moves with the trial ``a`` inside the objective, so one minimisation per state is
self-consistent).  ``b = 0`` unless ``offset=True`` (a free vertical shift when plateau heights
differ, e.g. between friction coefficients).  With ``window_units="frequency"`` the window is
fixed in the (scaled) frequency instead, ``omega in [x1, x2]`` for every state (the other reading
of the seed paper's recipe).  The minimum is found on a coarse scan of ``a`` refined by bounded
Brent.  ``I`` is the exact step ECDF of the pooled modes tabulated on a fine log grid (4000 points)
and interpolated linearly in (ln omega, ln I), monotone and, at these mode densities,
indistinguishable from PCHIP; a user-given curve is tabulated the same way (log-log).

Absolute scale (``scale``): omega* is defined up to one overall constant.  By default omega*_r of
the reference is the ``omega*`` of a fit of its I to ``D_pl omega* [x - 1 + exp(-x)]``
(:func:`crossover_fit`: least squares in ln I weighted by the ECDF's inverse variance
I N / (1 - I), on the modes with I <= 0.5); ``"half-plateau"`` takes the frequency below which D
stays under half the fitted plateau (ln 2 omega* for the crossover form); a number fixes
omega*_r.  The reference is by default the state with the best-resolved shoulder: among the
states whose crossover fit lies inside their data and whose window ends in the lower half of
their modes (I(x2 omega*) <= 1/2, below the non-universal band at high frequency), the one with
the most modes below omega*.  Each state's ``a`` is searched over every value that keeps its
window inside its data (coarse scan, then bounded Brent), so a poor initial estimate cannot
trap it.

Errors, for each state:

* ``bootstrap``: the packings of every state are resampled with replacement (200 times by
  default; states given as a curve or by one packing stay fixed) and everything is refitted,
  reference scale included; ``ratio_error`` is the bootstrap error of omega*_k / omega*_r;
* ``systematic``: the largest change of omega*_k / omega*_r (times omega*_k) when the window is
  scaled to [0.7 x1, 2/3 x2] or [1.5 x1, 4/3 x2] ([0.7, 2] and [1.5, 4] for the default) or the
  reference is the second-best state; per state, over the variants that resolve it;
* ``error`` combines ``bootstrap`` and ``systematic`` in quadrature; ``fit_error`` combines
  ``ratio_error`` and ``systematic``, without the scale noise common to all states (what power-law
  fits across states should use);
* ``curvature``: the change of ln omega* that doubles E_k at its minimum, as a check.

The statistical error is about 1.2 / sqrt(N(omega < omega*)) in ln omega* (the pooled count
below the window enters I directly): a 2% error needs ~4000 pooled modes below omega*, 1%
~15000.  A state needs at least :data:`MIN_MODES` = 50 (~17%) to be fitted at all.
Alternative definitions are reported beside: the crossover fit, the half-plateau frequency and
the frequency where I reaches a small level (default 0.01).
"""

import math
from dataclasses import dataclass

import numpy as np

from ..core.store import jsonable
from .dynamical import unconverged_alias
from .kpm import RESOLUTION_FRACTION, KPMSpectrum
from .options import AnalysisOptions
from .spectrum import (
    MIN_MODES,
    Spectrum,
    UnresolvedStateError,
    as_spectrum,
    crossover_fit,
    crossover_interior,
    half_plateau,
    idos_level,
    minimise,
)

WINDOW = (1.0, 3.0)
#: the systematic windows, as factors of the window's edges
SYSTEMATIC_SCALES = ((0.7, 2.0 / 3.0), (1.5, 4.0 / 3.0))
WINDOW_UNITS = ("x", "frequency")
_POINTS = 50
_SPAN = 3.0  # search range of a around its initial estimate


class _Setup:
    """What every refit of one collapse shares: window, units, offset, initial estimates."""

    def __init__(self, spectra, window, units, offset, guesses, interior):
        self.spectra, self.window, self.units, self.offset = spectra, window, units, offset
        self.guesses, self.interior = guesses, interior
        self.u = np.linspace(math.log(window[0]), math.log(window[1]), _POINTS)

    def error_function(self, k, table, ref_table, ref, a_ref):
        """E_k(a) for state k against the reference's table; ``a`` a number or an array of
        trial shifts (shape (T,) -> errors (T,), so that a scan is one call)."""
        sp, grid_r = self.spectra[k], self.spectra[ref].ln_grid
        u, offset = self.u, self.offset
        if self.units == "x":
            target = np.interp(u + a_ref, grid_r, ref_table) - a_ref

            def diff(a):
                a = np.asarray(a, dtype=float)[..., None]
                return np.interp(u + a, sp.ln_grid, table) - a - target
        else:  # the window fixed in frequency: u = ln omega

            def diff(a):
                a = np.asarray(a, dtype=float)[..., None]
                return (np.interp(u, sp.ln_grid, table) - a
                        - np.interp(u - a + a_ref, grid_r, ref_table) + a_ref)

        def error(a):
            dd = diff(a)
            if offset:
                dd = dd - dd.mean(axis=-1, keepdims=True)
            e = np.mean(dd * dd, axis=-1)
            return float(e) if e.ndim == 0 else e

        return error, diff

    def fit(self, weights, reference, scale):
        """omega* (S,), offsets (S,) and curvature widths (S,) of one collapse."""
        s = len(self.spectra)
        w = [None] * s if weights is None else weights
        tables = [sp.log_idos(w[k]) for k, sp in enumerate(self.spectra)]
        ref = self.spectra[reference]
        if scale == "crossover":
            a_ref = math.log(crossover_fit(ref, w[reference])[0])
        elif scale == "half-plateau":
            c, d = crossover_fit(ref, w[reference])
            a_ref = math.log(half_plateau(ref, d, c, w[reference]))
        else:
            a_ref = math.log(float(scale))
        a, b, width = np.full(s, a_ref), np.zeros(s), np.zeros(s)
        for k in range(s):
            if k == reference:
                continue
            error, diff = self.error_function(k, tables[k], tables[reference], reference, a_ref)
            lo, hi = self.search_range(k, a_ref, reference)
            edge = []
            a[k] = minimise(error, lo, hi, 161, edge)
            if self.units == "x" and edge[0]:
                sp = self.spectra[k]
                raise UnresolvedStateError(sp.label, f"state {sp.label!r}: the collapse runs to the "
                                           f"edge of its data (omega* = {math.exp(a[k]):.4g} would "
                                           f"put fewer than {MIN_MODES} modes below the window "
                                           "or the window past its top mode): pool more packings "
                                           "or use another window")
            b[k] = float(np.mean(diff(a[k]))) if self.offset else 0.0
            h = 1e-3
            e0 = error(a[k])
            curv = (error(a[k] + h) - 2 * e0 + error(a[k] - h)) / h**2
            width[k] = math.sqrt(2 * e0 / curv) if curv > 0 and e0 > 0 else 0.0
        return np.exp(a), b, width

    def search_range(self, k, a_ref, reference):
        """The a to search for state k: +-3 around its initial estimate if its crossover fit is
        inside its data (else everywhere), and (window in x) only where the window keeps at
        least MIN_MODES modes below it and stays below the top mode."""
        sp = self.spectra[k]
        guess = self.guesses[k] + a_ref - self.guesses[reference]
        if self.units == "frequency":
            return guess - _SPAN, guess + _SPAN
        counts = sp.idos() * (1e12 if sp.curve else sp.n_modes.sum())
        first = sp.ln_grid[np.searchsorted(counts, MIN_MODES)] if counts[-1] >= MIN_MODES else sp.ln_grid[-1]
        lo, hi = first - math.log(self.window[0]), math.log(sp.top / self.window[1])
        if self.interior[k] and self.interior[reference]:
            if not lo - 1.0 <= guess <= hi + 1.0:  # (crossover estimates are biased by ~e)
                raise UnresolvedStateError(sp.label, f"state {sp.label!r}: at its crossover "
                                           f"estimate omega* ~ {math.exp(guess):.4g} the window "
                                           f"has fewer than {MIN_MODES} modes below it or passes "
                                           "its top mode: pool more packings or use another window")
            # a free offset is nearly degenerate with the shift: stay close to the estimate
            span = 1.0 if self.offset else _SPAN
            lo, hi = max(lo, guess - span), min(hi, guess + span)
        if not lo < hi:
            raise UnresolvedStateError(sp.label, f"state {sp.label!r}: no omega* keeps the window "
                                       f"[{self.window[0]:g}, {self.window[1]:g}] omega* inside its data")
        return lo, hi

    def resolved(self, omega):
        """Per state, None if its window is inside its data, else the reason."""
        out = []
        for sp, w in zip(self.spectra, omega):
            lo, hi = (self.window[0] * w, self.window[1] * w) if self.units == "x" else self.window
            below = sp.modes_below(lo)
            if lo < sp.bottom:
                out.append(f"state {sp.label!r}: the window starts at omega = {lo:.4g}, below the "
                           f"range its KPM spectrum resolves (kernel width > "
                           f"{100 * RESOLUTION_FRACTION:g} % of omega under {sp.bottom:.4g}); use "
                           "more moments")
            elif below < MIN_MODES:
                out.append(f"state {sp.label!r}: only {below:.0f} modes below the window (omega < "
                           f"{lo:.4g}); at least {MIN_MODES} are needed: pool more packings or "
                           "use a larger window")
            elif hi > sp.top:
                out.append(f"state {sp.label!r}: the window reaches omega = {hi:.4g}, above its "
                           f"exact range (top mode {sp.top:.4g})")
            else:
                out.append(None)
        return out

    def checked(self, reference, scale):
        """omega* of a collapse with NaN for the states it does not resolve."""
        w = self.fit(None, reference, scale)[0]
        bad = self.resolved(w)
        if bad[reference]:
            return np.full(len(w), np.nan)
        return np.where([r is None for r in bad], w, np.nan)


@dataclass(frozen=True)
class OmegaStar:
    """omega* of several states from the collapse (module docstring).

    Attributes
    ----------
    labels : list of str
    omega_star : ndarray, shape (S,)
        In the frequency units of the input (scaled by p^(-1/6) for a scaled DOS).
    error, bootstrap, systematic, fit_error, curvature : ndarray, shape (S,)
        See the module docstring (NaN where unavailable).
    ratio, ratio_error : ndarray, shape (S,)
        omega*_k / omega*_r and its bootstrap error.
    offset : ndarray, shape (S,)
        Fitted vertical offsets b (0 unless ``offset=True``).
    modes_below : ndarray, shape (S,)
        Pooled modes below each state's window (a curve: inf).
    alternatives : dict of ndarray
        "crossover" (fit omega*), "plateau" (fit D_pl), "half_plateau", "idos_level".
    reference : int
    window : tuple
    window_units : str
    scale : str or float
    n_bootstrap : int
        Resamples drawn (0 if no state could be resampled).
    log_covariance : ndarray, shape (S, S)
        Covariance of ln omega* between the states: the bootstrap's (the overall scale's noise
        included), plus the systematic part, ``systematic / omega*`` on the diagonal, correlated
        between states as the variants' shifts of ln omega* are.  Shifts common to all states
        (the scale, a window that moves every state alike) cancel in an exponent or a ratio,
        which is why fits across states use this rather than per-state errors.  NaN without a
        bootstrap (one packing per state).
    """

    labels: list
    omega_star: np.ndarray
    error: np.ndarray
    bootstrap: np.ndarray
    systematic: np.ndarray
    fit_error: np.ndarray
    curvature: np.ndarray
    ratio: np.ndarray
    ratio_error: np.ndarray
    offset: np.ndarray
    modes_below: np.ndarray
    alternatives: dict
    reference: int
    window: tuple
    window_units: str
    scale: object
    n_bootstrap: int
    log_covariance: np.ndarray = None

    def summary(self):
        rows = []
        for k, label in enumerate(self.labels):
            row = {"label": label, "reference": k == self.reference}
            for name in ("omega_star", "error", "bootstrap", "systematic", "fit_error", "curvature",
                         "ratio", "ratio_error", "offset", "modes_below"):
                row[name] = float(getattr(self, name)[k])
            row.update({name: float(v[k]) for name, v in self.alternatives.items()})
            rows.append(jsonable(row, nonfinite="null"))
        return {"window": list(self.window), "window_units": self.window_units,
                "scale": self.scale, "n_bootstrap": self.n_bootstrap, "states": rows}


def _check_options(window, units, scale, n_bootstrap):
    x1, x2 = (float(v) for v in window)
    if not (0 < x1 < x2 and math.isfinite(x2)):
        raise ValueError(f"window must satisfy 0 < x1 < x2 < inf, got {window!r}")
    if units not in WINDOW_UNITS:
        raise ValueError(f"window_units must be one of {list(WINDOW_UNITS)}, got {units!r}")
    if isinstance(scale, str):
        if scale not in ("crossover", "half-plateau"):
            raise ValueError(f"scale must be 'crossover', 'half-plateau' or a positive number, got {scale!r}")
    elif isinstance(scale, bool) or not (isinstance(scale, (int, float, np.number))
                                          and math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be 'crossover', 'half-plateau' or a positive number, got {scale!r}")
    if isinstance(n_bootstrap, bool) or not isinstance(n_bootstrap, (int, np.integer)) \
            or n_bootstrap < 0 or n_bootstrap == 1:
        raise ValueError(f"n_bootstrap must be 0 or an integer >= 2, got {n_bootstrap!r}")
    return (x1, x2)


def _prepare(spectra, window, units, offset, reference):
    """Initial estimates, the best-resolved order of the states, and the reference."""
    s = len(spectra)
    cross, plateau = np.array([crossover_fit(sp) for sp in spectra]).T
    # the best-resolved shoulder (module docstring); a curve counts as infinitely many modes
    below = np.array([np.interp(math.log(c), sp.ln_grid, sp.idos()) for sp, c in zip(spectra, cross)])
    top = np.array([np.interp(math.log(window[1] * c), sp.ln_grid, sp.idos()) if units == "x"
                    else 0.0 for sp, c in zip(spectra, cross)])
    interior = np.array([crossover_interior(sp, c) for sp, c in zip(spectra, cross)])
    usable = interior & (top <= 0.5)
    count = np.array([np.inf if sp.curve else below[k] * sp.n_modes.sum()
                      for k, sp in enumerate(spectra)])
    order = np.lexsort((-below, -count, ~usable))
    ref = int(order[0]) if reference is None else int(reference)
    if not 0 <= ref < s:
        raise ValueError(f"reference must be an index in [0, {s}), got {reference!r}")
    setup = _Setup(spectra, window, units, offset, np.log(cross), interior)
    return setup, cross, plateau, order, ref


def omega_star(states, *, window=WINDOW, window_units="x", reference=None, scale="crossover",
               offset=False, n_bootstrap=200, seed=0, systematic=True, level=0.01):
    """omega* of each state by collapsing the integrated DOS.

    Parameters
    ----------
    states : sequence
        At least two states, each a :class:`Spectrum`, a DensityOfStates or a list of Modes.
    window : (float, float)
        Overlap window, 0 < x1 < x2: in omega / omega* (``window_units="x"``, default) or in the
        frequency units of the input (``"frequency"``).
    reference : int, optional
        Index of the reference state (default: most modes in its window).
    scale : {"crossover", "half-plateau"} or float
        Absolute-scale convention (module docstring).
    offset : bool
        Fit a free vertical offset per state.
    n_bootstrap : int
        Bootstrap resamples over realizations (0 to skip, else >= 2).
    seed : int
        Seed of the bootstrap.
    systematic : bool
        Refit with the other windows and reference.
    level : float
        I level of the ``idos_level`` alternative.

    Returns
    -------
    OmegaStar

    Raises
    ------
    UnresolvedStateError
        If a state does not resolve its window (naming it; ``.label`` says which).
    """
    spectra = [as_spectrum(s) for s in states]
    if len(spectra) < 2:
        raise ValueError(f"omega_star needs at least two states to collapse, got {len(spectra)}")
    window = _check_options(window, window_units, scale, n_bootstrap)
    s = len(spectra)
    setup, cross, plateau, order, ref = _prepare(spectra, window, window_units, offset, reference)
    w_star, b, width = setup.fit(None, ref, scale)
    for k, reason in enumerate(setup.resolved(w_star)):
        if reason:
            raise UnresolvedStateError(spectra[k].label, reason)
    below = np.array([sp.modes_below(window[0] * w if window_units == "x" else window[0])
                      for sp, w in zip(spectra, w_star)])
    alternatives = {
        "crossover": cross, "plateau": plateau,
        "half_plateau": np.array([_maybe(half_plateau, sp, d, c)
                                  for sp, d, c in zip(spectra, plateau, cross)]),
        "idos_level": np.array([_maybe(idos_level, sp, level) for sp in spectra]),
    }
    boot = np.full(s, np.nan)
    ratio_err = np.full(s, np.nan)
    ratio = w_star / w_star[ref]
    drawn = 0
    cov = np.zeros((s, s))
    if n_bootstrap and any(sp.resamplable for sp in spectra):
        rng = np.random.default_rng(seed)
        samples = np.empty((n_bootstrap, s))
        for t in range(n_bootstrap):
            weights = [np.bincount(rng.integers(0, sp.n_realizations, sp.n_realizations),
                                   minlength=sp.n_realizations).astype(float)
                       if sp.resamplable else None for sp in spectra]
            samples[t] = setup.fit(weights, ref, scale)[0]
        boot = samples.std(axis=0, ddof=1)
        ratio_err = (samples / samples[:, [ref]]).std(axis=0, ddof=1)
        cov += np.atleast_2d(np.cov(np.log(samples), rowvar=False))
        drawn = n_bootstrap
    sys_err = np.full(s, np.nan)
    if systematic:
        variants = []
        for f1, f2 in SYSTEMATIC_SCALES:
            alt = _Setup(spectra, (window[0] * f1, window[1] * f2), window_units, offset,
                         setup.guesses, setup.interior)
            variants.append(_maybe(alt.checked, ref, scale, size=s))
        other = int(order[1]) if order[0] == ref else int(order[0])
        variants.append(_maybe(setup.checked, other, scale, size=s))
        # compare ratios to the main reference, so that a change of the overall scale is not
        # counted as an error of every state
        shifts = [np.abs(v / v[ref] - ratio) * w_star[ref] for v in variants if np.isfinite(v[ref])]
        if shifts:
            with np.errstate(all="ignore"):
                sys_err = np.nanmax(np.array(shifts), axis=0) if np.any(np.isfinite(shifts)) else sys_err
        # the systematic part of the covariance of ln omega*: the per-state errors above on the
        # diagonal, correlated as the variants' shifts are (states a variant does not resolve
        # unshifted by it), so that a window that moves every state alike moves no exponent
        d = np.array([np.nan_to_num(np.log(v / v[ref]) - np.log(ratio)) for v in variants
                      if np.isfinite(v[ref])]).reshape(-1, s)
        norm = np.sqrt(np.sum(d * d, axis=0))
        u = np.divide(d, norm, out=np.zeros_like(d), where=norm > 0)
        rel = np.nan_to_num(sys_err / w_star)
        cov += np.outer(rel, rel) * (u.T @ u) + np.diag(np.where(norm > 0, 0.0, rel**2))
    error = np.sqrt(np.nan_to_num(boot) ** 2 + np.nan_to_num(sys_err) ** 2)
    fit_error = np.sqrt(np.nan_to_num(ratio_err * w_star[ref]) ** 2 + np.nan_to_num(sys_err) ** 2)
    none = np.isnan(boot) & np.isnan(sys_err)
    error[none] = fit_error[none] = np.nan
    if not drawn:  # a few systematic shifts alone: not a covariance a fit could use
        cov[:] = np.nan
    return OmegaStar(labels=[sp.label for sp in spectra], omega_star=w_star, error=error,
                     bootstrap=boot, systematic=sys_err, fit_error=fit_error,
                     curvature=width * w_star, ratio=ratio, ratio_error=ratio_err, offset=b,
                     modes_below=below, alternatives=alternatives, reference=ref,
                     window=window, window_units=window_units, scale=scale, n_bootstrap=drawn,
                     log_covariance=cov)


def window_scan(states, overlaps=None, *, lower=WINDOW[0], reference=None, scale="crossover",
                offset=False):
    """omega* of every state for windows [lower, overlap] in omega / omega* (the seed paper's
    Fig. 2a); NaN where a state does not resolve the window.

    Returns
    -------
    overlaps : ndarray, shape (W,)
    omega_star : ndarray, shape (S, W)
    """
    spectra = [as_spectrum(s) for s in states]
    overlaps = np.geomspace(1.5, 10.0, 12) if overlaps is None else np.asarray(overlaps, dtype=float)
    if np.any(overlaps <= lower):
        raise ValueError(f"every overlap must exceed the lower edge {lower}")
    setup, _, _, _, ref = _prepare(spectra, (lower, float(overlaps[0])), "x", offset, reference)
    out = np.full((len(spectra), len(overlaps)), np.nan)
    for j, x2 in enumerate(overlaps):
        scan = _Setup(spectra, (lower, float(x2)), "x", offset, setup.guesses, setup.interior)
        out[:, j] = _maybe(scan.checked, ref, scale, size=len(spectra))
    return overlaps, out


def _maybe(fn, *args, size=None):
    """fn(*args), or NaN (an array of ``size`` NaN) where the data do not allow it."""
    try:
        return fn(*args)
    except (ValueError, RuntimeError, FloatingPointError):
        return math.nan if size is None else np.full(size, np.nan)


#: a collapse spectrum reaches this multiple of a KPM estimate of omega* (the widest systematic
#: window ends at 4 omega*; the rest is margin for a state whose omega* the estimate undershoots)
CUT_FACTOR = 5.0
#: above this fraction of the modes below the cut, the dense solve is cheaper than slicing
#: (N = 4096, mu = 1: slicing 10 % of the modes takes 0.16 of the dense time, 20 % 0.30)
SLICE_MAX_FRACTION = 0.5
#: a collapse's KPM spectrum resolves its omega* estimate to this fraction (kernel width / omega*;
#: the collapse itself needs the window above ten kernel widths)
KPM_RESOLUTION = 0.03
#: and uses at most this many Chebyshev moments
KPM_MAX_MOMENTS = 16384


def _setup(packing, matrix, options, keywords, dense_max_dof, cut_factor, source):
    from .modes import AUTO_DENSE_MAX_DOF

    if not (isinstance(cut_factor, (int, float)) and cut_factor > WINDOW[1]):
        raise ValueError(f"cut_factor must be a number above the window's top {WINDOW[1]}, got "
                         f"{cut_factor!r}")
    limit = AUTO_DENSE_MAX_DOF if dense_max_dof is None else dense_max_dof
    if not (isinstance(limit, int) and limit >= 1):
        raise ValueError(f"dense_max_dof must be a positive integer, got {dense_max_dof!r}")
    # the collapse is of the frictional spectrum: a frictionless packing is taken at mu = 0+
    default = AnalysisOptions(friction="on") if options is None else options
    return limit, dict(options=AnalysisOptions.of(default, *matrix, **keywords), source=source)


def _estimate(kpm):
    """The crossover fit's omega* of one packing's KPM spectrum [1 / t0, unscaled]."""
    from .dos import density_of_states

    kd = density_of_states([kpm], scale=False)
    spectrum = Spectrum.from_kpm(kd)
    return crossover_fit(spectrum)[0], spectrum, kd


def _below_cut(packing, common, kpm, cut_factor, dense_fallback):
    """The exact modes below ``cut_factor`` times the KPM estimate of omega* by slicing, where
    the cut holds at most :data:`SLICE_MAX_FRACTION` of the modes; else the dense spectrum
    (``dense_fallback``) or None.  Returns ``(modes or None, choice)``."""
    from .modes import DENSE_MAX_DOF, vibrational_modes

    choice = {"estimate": "kpm crossover fit", "cut_factor": float(cut_factor)}
    try:
        estimate, spectrum, kd = _estimate(kpm)
        cut = cut_factor * estimate
        fraction = spectrum.modes_below(min(cut, kd.omega_max)) / kd.n_modes
        choice.update(omega_star=estimate, omega_max=cut, fraction=fraction)
        method = "slice" if fraction <= SLICE_MAX_FRACTION or kpm.n_dof > DENSE_MAX_DOF else "dense"
    except UnresolvedStateError as e:
        if kpm.n_dof > DENSE_MAX_DOF:
            raise
        choice["unresolved"] = str(e)
        method, cut = "dense", None
    choice["method"] = method
    if method == "dense" and not dense_fallback:
        return None, choice
    modes = vibrational_modes(packing, method=method, omega_max=cut, **common)
    modes.meta["cut_choice"] = choice
    return modes, choice


@unconverged_alias
def collapse_modes(packing, *matrix, method="auto", dense_max_dof=None, cut_factor=CUT_FACTOR,
                   source=None, options=None, **keywords):
    """The exact spectrum of one packing as the omega* collapse needs it.

    ``method="auto"``: the whole spectrum densely up to
    :data:`fricjam.analysis.modes.AUTO_DENSE_MAX_DOF` degrees of freedom; above, every mode below
    ``cut_factor`` times an estimate of omega* by slicing (exact eigenvalues), the estimate being
    the crossover fit (:func:`crossover_fit`) of the packing's KPM density of states, which costs
    a few percent of the slices.  Where the cut holds more than :data:`SLICE_MAX_FRACTION` of the
    modes, or the KPM spectrum resolves no crossover, the spectrum is dense after all.  The choice
    is recorded in ``meta["cut_choice"]``.  Any other ``method`` is passed to
    :func:`fricjam.analysis.modes.vibrational_modes` unchanged.  :func:`collapse_spectra` is what
    a study computes: the KPM spectrum above the dense limit, with these exact modes beside it.

    Parameters
    ----------
    packing : Packing
    *matrix, options, **keywords
        The matrix and its network, as for :func:`fricjam.analysis.dynamical.dynamical_matrix`,
        except that the default is ``AnalysisOptions(friction="on")``: a frictionless packing
        is analysed at mu = 0+.
    method : {"auto", "dense", "slice", "kpm"}
    dense_max_dof : int, optional
        Largest matrix solved densely (default :data:`fricjam.analysis.modes.AUTO_DENSE_MAX_DOF`).
    cut_factor : float
        Slicing reaches ``cut_factor`` times the KPM estimate of omega*, above the window's top.
    source : str, optional
        Where the packing came from (recorded in ``meta``).

    Returns
    -------
    fricjam.analysis.modes.Modes or fricjam.analysis.kpm.KPMSpectrum
    """
    from .modes import vibrational_modes

    limit, common = _setup(packing, matrix, options, keywords, dense_max_dof, cut_factor, source)
    if method != "auto":
        return vibrational_modes(packing, method=method, **common)
    # "auto" below the limit is dense, above it KPM
    kpm = vibrational_modes(packing, method="auto", dense_max=limit, **common)
    if not isinstance(kpm, KPMSpectrum):
        return kpm
    return _below_cut(packing, common, kpm, cut_factor, dense_fallback=True)[0]


def collapse_kpm(packing, *matrix, resolution=KPM_RESOLUTION, max_moments=KPM_MAX_MOMENTS,
                 source=None, options=None, **keywords):
    """One packing's KPM spectrum with moments enough to resolve its own omega*.

    The first spectrum has :data:`fricjam.analysis.kpm.MOMENTS` moments; its crossover fit
    estimates omega*, and the spectrum is computed again with the moments for a kernel width of
    ``resolution`` omega* at low frequency (``M + 1 >= pi omega_top / (2 resolution omega*)``,
    :mod:`fricjam.analysis.kpm`), at most ``max_moments``, until the estimate asks for no more
    (three rounds at most: an unresolved shoulder overestimates omega*).  Where no estimate can
    be made, the moments are doubled instead.  The rounds are recorded in
    ``meta["moment_choice"]``.

    Returns
    -------
    fricjam.analysis.kpm.KPMSpectrum
    """
    from .kpm import MOMENTS
    from .modes import vibrational_modes

    _, common = _setup(packing, matrix, options, keywords, None, CUT_FACTOR, source)
    moments, rounds = MOMENTS, []
    while True:
        kpm = vibrational_modes(packing, method="kpm", n_moments=moments, **common)
        try:
            estimate = _estimate(kpm)[0]
            need = math.pi * kpm.omega_top / (2 * resolution * estimate) - 1
        except UnresolvedStateError:
            estimate, need = None, 2 * moments
        rounds.append({"moments": moments, "omega_star": estimate})
        more = min(max_moments, 256 * math.ceil(need / 256))
        if more <= moments or len(rounds) == 3:
            break
        moments = more
    kpm.meta["moment_choice"] = {"rounds": rounds, "resolution": float(resolution),
                                 "max_moments": int(max_moments)}
    return kpm


@unconverged_alias
def collapse_spectra(packing, *matrix, method="auto", dense_max_dof=None, cut_factor=CUT_FACTOR,
                     source=None, options=None, **keywords):
    """The spectra of one packing that a study's omega* collapse uses, first the one it fits.

    ``method="auto"``: up to :data:`fricjam.analysis.modes.AUTO_DENSE_MAX_DOF` degrees of freedom
    the dense spectrum alone.  Above, where dense spectra stop paying, the KPM spectrum
    (:func:`collapse_kpm`), and beside it, as the check of the KPM omega*, the exact modes below
    ``cut_factor`` times its estimate by slicing where that pays: up to
    :data:`fricjam.analysis.modes.DENSE_MAX_DOF` degrees of freedom and
    :data:`SLICE_MAX_FRACTION` of the modes.  ``"kpm"``: the KPM spectrum alone at every size;
    ``"dense"``: the dense spectrum.

    Parameters
    ----------
    packing : Packing
    *matrix, options, **keywords
        The matrix and its network, as for :func:`collapse_modes`.
    method : {"auto", "kpm", "dense"}
    dense_max_dof : int, optional
        Largest matrix solved densely (default :data:`fricjam.analysis.modes.AUTO_DENSE_MAX_DOF`).
    cut_factor : float
        The exact check reaches ``cut_factor`` times the KPM estimate of omega*.
    source : str, optional
        Where the packing came from (recorded in ``meta``).

    Returns
    -------
    list of fricjam.analysis.modes.Modes or fricjam.analysis.kpm.KPMSpectrum
        One or two spectra; the first is the collapse's.
    """
    from .dynamical import dynamical_matrix
    from .modes import DENSE_MAX_DOF, vibrational_modes

    if method not in ("auto", "kpm", "dense"):
        raise ValueError(f"method must be 'auto', 'kpm' or 'dense', got {method!r}")
    limit, common = _setup(packing, matrix, options, keywords, dense_max_dof, cut_factor, source)
    if method == "dense":
        return [vibrational_modes(packing, method="dense", **common)]
    if method == "auto" and dynamical_matrix(packing, options=common["options"]).n_dof <= limit:
        return [vibrational_modes(packing, method="dense", **common)]
    kpm = collapse_kpm(packing, **common)
    if method == "kpm" or kpm.n_dof > DENSE_MAX_DOF:
        return [kpm]
    exact, _ = _below_cut(packing, common, kpm, cut_factor, dense_fallback=False)
    return [kpm] if exact is None else [kpm, exact]
