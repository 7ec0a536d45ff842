"""Power-law fits with uncertainties for the scaling laws of jamming (``physics.md`` 8).

* :func:`fit_power_law`: ``y = A x^beta``, e.g. omega* vs p, omega* vs Delta z, G/K vs Delta z,
  K vs p.  A straight line in (ln x, ln y), weighted by the relative errors ``yerr / y`` when
  given; without errors the scatter sets them (the covariance is scaled by the reduced chi^2).
* :func:`fit_offset_power_law`: ``y = y0 + A x^beta``, e.g. ``z = z_J + A p^beta`` with z_J and
  the exponent both free, or the exponent fixed, or the offset fixed (``z = z_iso + A p^beta``
  with the isostatic value known).  Nonlinear least squares in y (Levenberg-Marquardt via
  :func:`scipy.optimize.curve_fit`), started from the best power law of ``y - y0`` over a scan of
  ``y0`` below min(y); linear least squares where only y0 and A are free.
* :func:`fit_corrected_power_law`: the leading power with one analytic correction,
  ``y = A x^s (1 + b c)``, ``c`` the correction variable (``x`` itself, or e.g. p^(1/3) where
  the expansion is in Delta z ~ p^(1/3)).  Least squares in ln y; the model is linear in
  (ln A, s) at fixed b, so b is found on a profile of chi^2 (scan, then bounded Brent) and the
  covariance of (ln A, s, b) from the Jacobian at the minimum.

They return a :class:`PowerLaw` (a :class:`CorrectedPowerLaw`) with the exponent, prefactor (and
offset, or correction), their standard errors and covariance, chi^2 and the number of degrees of
freedom.  Too few points, non-positive data where logarithms are taken, or non-finite input raise
ValueError.  :func:`aicc` is the small-sample Akaike criterion that compares such fits.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import curve_fit


@dataclass(frozen=True)
class PowerLaw:
    """A fitted ``y = offset + prefactor * x^exponent``.

    Attributes
    ----------
    exponent, exponent_error : float
    prefactor, prefactor_error : float
    offset, offset_error : float
        0 and 0 for a pure power law.
    covariance : ndarray, shape (P, P)
        Of (ln A, beta) for a pure power law, of (y0, A, beta) with an offset.
    chi2 : float
        Weighted sum of squared residuals.
    dof : int
        Points minus parameters.
    n : int
        Number of points.
    """

    exponent: float
    exponent_error: float
    prefactor: float
    prefactor_error: float
    offset: float
    offset_error: float
    covariance: np.ndarray
    chi2: float
    dof: int
    n: int

    def __call__(self, x):
        return self.offset + self.prefactor * np.asarray(x, dtype=float) ** self.exponent

    def summary(self):
        return {k: float(getattr(self, k)) for k in (
            "exponent", "exponent_error", "prefactor", "prefactor_error", "offset",
            "offset_error", "chi2")} | {"dof": self.dof, "n": self.n}


def _arrays(x, y, yerr, what, params):
    """Validated float arrays for a fit with ``params`` parameters: at least params + 1 points,
    finite, x > 0 with two distinct values, positive errors."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.ndim != 1 or x.shape != y.shape:
        raise ValueError(f"x and y must be 1-D of equal length, got {x.shape} and {y.shape}")
    if len(x) < params + 1:
        raise ValueError(f"{what} needs at least {params + 1} points ({params} parameters and 1 "
                         f"degree of freedom), got {len(x)}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x and y must be finite")
    if np.any(x <= 0):
        raise ValueError(f"{what} needs x > 0" + (" and y > 0 (logarithms are taken)" if params == 2 else ""))
    if np.ptp(np.log(x)) == 0:
        raise ValueError(f"{what} needs at least two distinct x values")
    if yerr is not None:
        yerr = np.broadcast_to(np.asarray(yerr, dtype=float), y.shape)
        if not (np.all(np.isfinite(yerr)) and np.all(yerr > 0)):
            raise ValueError("yerr must be positive and finite")
    return x, y, yerr


def _whiten(sigma):
    """The map M -> W M that makes residuals of unit variance: division by the errors
    (``sigma`` of shape (n,)), or by the Cholesky factor of a covariance (shape (n, n): a
    generalized least-squares fit of correlated data)."""
    sigma = np.asarray(sigma, dtype=float)
    if sigma.ndim == 1:
        return lambda m: m / (sigma[:, None] if np.ndim(m) == 2 else sigma)
    from scipy.linalg import cholesky, solve_triangular

    scale = np.sqrt(np.diag(sigma))
    if not (np.all(np.isfinite(sigma)) and np.all(scale > 0)):
        raise ValueError("the covariance must be finite with a positive diagonal")
    corr = sigma / np.outer(scale, scale)
    if np.linalg.eigvalsh(corr)[0] < 1e-10:
        raise ValueError("the covariance is singular: its data do not determine every residual "
                         "(a covariance of a few systematic shifts alone has a low rank)")
    low = cholesky(corr, lower=True)
    return lambda m: solve_triangular(low, m / (scale[:, None] if np.ndim(m) == 2 else scale),
                                      lower=True)


def least_squares(design, v, sigma, from_scatter=False):
    """v = design @ coef by weighted (``sigma`` the errors of v, shape (n,)) or generalized
    (``sigma`` their covariance, shape (n, n)) linear least squares: ``(coef, cov, chi2, dof)``;
    with ``from_scatter`` (no errors given) the covariance is scaled by chi2 / dof."""
    white = _whiten(sigma)
    a = white(design)
    coef, *_ = np.linalg.lstsq(a, white(v), rcond=None)
    resid = white(v - design @ coef)
    chi2 = float(resid @ resid)
    dof = len(v) - design.shape[1]
    cov = np.linalg.inv(a.T @ a)
    if from_scatter:
        cov = cov * chi2 / dof
    return coef, cov, chi2, dof


def _straight_line(u, v, sigma, from_scatter):
    """v = c0 + c1 u by :func:`least_squares`."""
    return least_squares(np.column_stack([np.ones_like(u), u]), v, sigma, from_scatter)


def _log_sigma(y, yerr, cov):
    """The errors of ln y (``yerr / y``), or the covariance of ln y as given; ones without
    either."""
    if cov is not None and yerr is not None:
        raise ValueError("give the errors of y (yerr) or the covariance of ln y (cov), not both")
    if cov is not None:
        cov = np.asarray(cov, dtype=float)
        if cov.shape != (len(y), len(y)) or not np.allclose(cov, cov.T, rtol=1e-10, atol=0):
            raise ValueError(f"cov must be a symmetric ({len(y)}, {len(y)}) covariance of ln y")
        return cov
    return np.ones_like(y) if yerr is None else yerr / y


def fit_power_law(x, y, yerr=None, cov=None):
    """Fit ``y = A x^beta`` (x, y > 0) by weighted least squares in (ln x, ln y).

    Parameters
    ----------
    x, y : array_like, shape (n,)
        n >= 3 points.
    yerr : array_like, optional
        Standard errors of y.
    cov : array_like, shape (n, n), optional
        Instead of ``yerr``, the covariance of ln y (generalized least squares, for data whose
        errors are correlated, such as the omega* of one collapse).

    Returns
    -------
    PowerLaw
    """
    x, y, yerr = _arrays(x, y, yerr, "a power-law fit", 2)
    if np.any(y <= 0):
        raise ValueError("a power-law fit needs x > 0 and y > 0 (logarithms are taken)")
    lx, ly = np.log(x), np.log(y)
    sigma = _log_sigma(y, yerr, cov)
    coef, cov, chi2, dof = _straight_line(lx, ly, sigma, yerr is None and cov is None)
    prefactor = math.exp(coef[0])
    return PowerLaw(exponent=float(coef[1]), exponent_error=float(math.sqrt(cov[1, 1])),
                    prefactor=prefactor, prefactor_error=prefactor * float(math.sqrt(cov[0, 0])),
                    offset=0.0, offset_error=0.0, covariance=cov, chi2=chi2, dof=dof, n=len(x))


def fit_offset_power_law(x, y, yerr=None, offset=None, exponent=None, fix_offset=False):
    """Fit ``y = y0 + A x^beta`` (x > 0, A > 0), e.g. z = z_J + A p^beta: y0, A and beta free, or
    with ``exponent`` given, y0 and A free and beta fixed (linear least squares), or with
    ``fix_offset``, y0 = ``offset`` fixed and A, beta free (``z - z_iso = A p^beta``).

    Parameters
    ----------
    x, y : array_like, shape (n,)
        n >= 4 points (3 with a fixed exponent).
    yerr : array_like, optional
        Standard errors of y.
    offset : float, optional
        Initial guess of y0 (default: from a scan below min(y)); the fixed y0 with
        ``fix_offset``.
    exponent : float, optional
        Fix beta.
    fix_offset : bool
        Fix y0 at ``offset``.

    Returns
    -------
    PowerLaw
        With a fixed exponent, ``exponent_error`` is 0 and ``covariance`` is that of (y0, A);
        with a fixed offset, ``offset_error`` is 0 and ``covariance`` is that of (A, beta).
    """
    if exponent is not None and fix_offset:
        raise ValueError("fix either the exponent or the offset, not both")
    if exponent is not None:
        return _fixed_exponent(x, y, yerr, float(exponent))
    if fix_offset:
        if offset is None or not math.isfinite(offset):
            raise ValueError(f"fix_offset needs a finite offset, got {offset!r}")
        return _fixed_offset(x, y, yerr, float(offset))
    x, y, yerr = _arrays(x, y, yerr, "an offset power-law fit", 3)
    span = float(np.ptp(y)) or abs(float(y.mean())) or 1.0
    if offset is None:
        best = None
        for y0 in y.min() - span * np.geomspace(1e-3, 10.0, 60):
            try:
                trial = fit_power_law(x, y - y0)
            except ValueError:
                continue
            if best is None or trial.chi2 < best[0]:
                best = (trial.chi2, y0, trial)
        if best is None:
            raise ValueError("no offset below min(y) gives a power law")
        _, y0, start = best
        p0 = [y0, start.prefactor, start.exponent]
    else:
        start = fit_power_law(x, np.maximum(y - offset, 1e-300))
        p0 = [float(offset), start.prefactor, start.exponent]

    def model(xx, y0, a, beta):
        return y0 + a * xx**beta

    import warnings

    from scipy.optimize import OptimizeWarning

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", OptimizeWarning)  # inf covariance: reported below
            params, cov = curve_fit(model, x, y, p0=p0, sigma=yerr, absolute_sigma=yerr is not None,
                                    maxfev=20000)
    except RuntimeError as e:
        raise ValueError(f"the offset power-law fit did not converge: {e}") from None
    err = np.sqrt(np.diag(cov))
    if not np.all(np.isfinite(err)):
        raise ValueError("the offset power-law fit is degenerate (singular covariance): the data do "
                         "not determine y0, A and beta")
    if params[1] <= 0:
        raise ValueError(f"the fitted prefactor A = {params[1]:.3g} is not positive: the data do not "
                         "follow y0 + A x^beta with A > 0")
    resid = (y - model(x, *params)) / (1.0 if yerr is None else yerr)
    return PowerLaw(exponent=float(params[2]), exponent_error=float(err[2]),
                    prefactor=float(params[1]), prefactor_error=float(err[1]),
                    offset=float(params[0]), offset_error=float(err[0]), covariance=cov,
                    chi2=float(resid @ resid), dof=len(x) - 3, n=len(x))


def _fixed_exponent(x, y, yerr, beta):
    """y = y0 + A x^beta with beta fixed: weighted linear least squares in (y0, A)."""
    x, y, yerr = _arrays(x, y, yerr, "an offset power-law fit with a fixed exponent", 2)
    sigma = np.ones_like(y) if yerr is None else yerr
    u = x**beta
    coef, cov, chi2, dof = _straight_line(u, y, sigma, yerr is None)
    if coef[1] <= 0:
        raise ValueError(f"the fitted prefactor A = {coef[1]:.3g} is not positive: the data do not "
                         f"follow y0 + A x^{beta:g} with A > 0")
    return PowerLaw(exponent=beta, exponent_error=0.0, prefactor=float(coef[1]),
                    prefactor_error=float(math.sqrt(cov[1, 1])), offset=float(coef[0]),
                    offset_error=float(math.sqrt(cov[0, 0])), covariance=cov, chi2=chi2, dof=dof,
                    n=len(x))


def _fixed_offset(x, y, yerr, y0):
    """y = y0 + A x^beta with y0 fixed: nonlinear least squares in y (the data y - y0 may scatter
    through zero, so no logarithm is taken), started from the power law of |y - y0|."""
    import warnings

    from scipy.optimize import OptimizeWarning

    x, y, yerr = _arrays(x, y, yerr, "a power-law fit with a fixed offset", 2)
    d = y - y0
    start = fit_power_law(x, np.maximum(np.abs(d), 1e-12 * (np.abs(d).max() or 1.0)))

    def model(xx, a, beta):
        return a * xx**beta

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", OptimizeWarning)
            params, cov = curve_fit(model, x, d, p0=[start.prefactor, start.exponent], sigma=yerr,
                                    absolute_sigma=yerr is not None, maxfev=20000)
    except RuntimeError as e:
        raise ValueError(f"the power-law fit with a fixed offset did not converge: {e}") from None
    err = np.sqrt(np.diag(cov))
    if not np.all(np.isfinite(err)):
        raise ValueError("the power-law fit with a fixed offset is degenerate (singular covariance)")
    if params[0] <= 0:
        raise ValueError(f"the fitted prefactor A = {params[0]:.3g} is not positive: the data do not "
                         f"follow {y0:g} + A x^beta with A > 0")
    resid = (d - model(x, *params)) / (1.0 if yerr is None else yerr)
    return PowerLaw(exponent=float(params[1]), exponent_error=float(err[1]),
                    prefactor=float(params[0]), prefactor_error=float(err[0]), offset=y0,
                    offset_error=0.0, covariance=cov, chi2=float(resid @ resid), dof=len(x) - 2,
                    n=len(x))


#: the largest correction ``|b| max(c)`` of :func:`fit_corrected_power_law`
MAX_CORRECTION = 1.0


def corrected_power(x, prefactor, exponent, correction, power=1.0):
    """``a x^s (1 + b x^q)``: the corrected power law with the correction variable c = x^q."""
    x = np.asarray(x, dtype=float)
    return prefactor * x**exponent * (1.0 + correction * x**power)


def corrected_slope(x, exponent, correction, power=1.0):
    """d ln y / d ln x of :func:`corrected_power`: ``s + q b c / (1 + b c)``, c = x^q, which tends
    to s as x -> 0."""
    c = np.asarray(x, dtype=float) ** power
    return exponent + power * correction * c / (1.0 + correction * c)


@dataclass(frozen=True)
class CorrectedPowerLaw:
    """A fitted ``y = prefactor * x^exponent * (1 + correction * c)``.

    Attributes
    ----------
    exponent, exponent_error : float
        The leading exponent s.
    prefactor, prefactor_error : float
    correction, correction_error : float
        b, the coefficient of the correction variable c.
    covariance : ndarray, shape (3, 3)
        Of (ln A, s, b).
    chi2 : float
    dof : int
        Points minus 3.
    n : int
    """

    exponent: float
    exponent_error: float
    prefactor: float
    prefactor_error: float
    correction: float
    correction_error: float
    covariance: np.ndarray
    chi2: float
    dof: int
    n: int

    def __call__(self, x, power=1.0):
        """The model at x, the correction variable being c = x^power."""
        return corrected_power(x, self.prefactor, self.exponent, self.correction, power)

    def local_slope(self, x, power=1.0):
        """d ln y / d ln x of the model at x (:func:`corrected_slope`)."""
        return corrected_slope(x, self.exponent, self.correction, power)

    def summary(self):
        return {k: float(getattr(self, k)) for k in (
            "exponent", "exponent_error", "prefactor", "prefactor_error", "correction",
            "correction_error", "chi2")} | {"dof": self.dof, "n": self.n}


def fit_corrected_power_law(x, y, yerr=None, c=None, cov=None):
    """Fit the leading power with one analytic correction, ``y = A x^s (1 + b c)``.

    Least squares in ln y, weighted by ``yerr / y`` (by the scatter without errors).  A
    correction is smaller than the leading term where it is fitted: ``|b| max(c) <=``
    :data:`MAX_CORRECTION` (1).  Without that bound the fit is degenerate, since for
    ``b c >> 1`` the model is ``A b x^s c``, another pure power, and its chi^2 valley reaches
    there.  A minimum at the edge of the range means the data do not separate the leading
    exponent from its correction, and is a ValueError.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        n >= 4 points, x, y > 0.
    yerr : array_like, optional
        Standard errors of y.
    c : array_like, shape (n,), optional
        The correction variable at each point, >= 0 (default x).
    cov : array_like, shape (n, n), optional
        Instead of ``yerr``, the covariance of ln y.

    Returns
    -------
    CorrectedPowerLaw
    """
    from scipy.optimize import minimize_scalar

    x, y, yerr = _arrays(x, y, yerr, "a corrected power-law fit", 3)
    if np.any(y <= 0):
        raise ValueError("a corrected power-law fit needs x > 0 and y > 0 (logarithms are taken)")
    c = x.copy() if c is None else np.asarray(c, dtype=float)
    if c.shape != x.shape or not np.all(np.isfinite(c)) or np.any(c < 0) or c.max() == 0:
        raise ValueError("the correction variable c must be finite, >= 0 and not all 0, one per "
                         "point")
    lx, ly = np.log(x), np.log(y)
    sigma = _log_sigma(y, yerr, cov)
    white = _whiten(sigma)
    cmax = float(c.max())

    def profile(g):  # g = b max(c), in [-MAX_CORRECTION, MAX_CORRECTION]
        b = g / cmax
        coef, _, chi2, _ = _straight_line(lx, ly - np.log1p(b * c), sigma, False)
        return chi2, coef

    half = MAX_CORRECTION * np.geomspace(1e-4, 1.0, 60)
    # (1 + b c > 0 at every point: the negative edge stops short of -1)
    grid = np.unique(np.concatenate([-np.minimum(half, 1.0 - 1e-9), [0.0], half]))
    with np.errstate(all="ignore"):
        chis = np.array([profile(g)[0] for g in grid])
    k = int(np.nanargmin(np.where(np.isfinite(chis), chis, np.nan)))
    if k == 0 or k == len(grid) - 1:
        raise ValueError(f"the correction runs to the edge of its range (|b| max(c) = "
                         f"{MAX_CORRECTION:g}): the data do not separate the leading exponent "
                         "from its correction")
    best = minimize_scalar(lambda g: profile(g)[0], bounds=(grid[k - 1], grid[k + 1]),
                           method="bounded", options={"xatol": 1e-10})
    g = float(best.x)
    chi2, coef = profile(g)
    b = g / cmax
    jac = white(np.column_stack([np.ones_like(lx), lx, c / (1.0 + b * c)]))
    from_scatter = yerr is None and cov is None
    cov = np.linalg.inv(jac.T @ jac)
    dof = len(x) - 3
    if from_scatter:
        cov = cov * chi2 / dof
    err = np.sqrt(np.diag(cov))
    prefactor = math.exp(coef[0])
    return CorrectedPowerLaw(exponent=float(coef[1]), exponent_error=float(err[1]),
                             prefactor=prefactor, prefactor_error=prefactor * float(err[0]),
                             correction=b, correction_error=float(err[2]), covariance=cov,
                             chi2=float(chi2), dof=dof, n=len(x))


def aicc(chi2, parameters, n):
    """The small-sample Akaike information criterion of a least-squares fit,
    ``chi2 + 2k + 2k(k + 1) / (n - k - 1)`` (Hurvich & Tsai 1989; Burnham & Anderson, *Model
    Selection and Multimodel Inference*, 2002): lower is better, and a difference above 2
    prefers the lower.  Infinite where n <= k + 1."""
    k, n = int(parameters), int(n)
    if n - k - 1 <= 0:
        return math.inf
    return float(chi2) + 2 * k + 2 * k * (k + 1) / (n - k - 1)
