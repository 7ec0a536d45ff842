"""The seed paper's claims, answered as the theory states them.

Near jamming the scaling laws are asymptotic: they hold as Delta z -> 0 (or p -> 0), and the
theory behind them predicts corrections of relative order Delta z.  A pure power law fitted on a
fixed window tests something the paper does not claim.  So every scaling claim is judged by its
leading exponent in a fit that carries one analytic correction, with the local slope as its
diagnostic and the pure windowed fit kept beside it for comparison.  The forms, windows and rules
below were fixed before the presets that test them were run (issue 27), and are applied to every
claim and every study alike.

**The claims table**

=====================================  ===============================  ==================  ======
key                                    y against x, family              window              claim
=====================================  ===============================  ==================  ======
``omega_star_vs_delta_z``              omega* vs Delta z, frictional    Delta z <= 0.5      s = 1
``G/K_vs_delta_z``                     G/K vs Delta z, frictional       Delta z <= 0.5      s = 1
``G/K_energy_vs_delta_z``              the same, energy-convention G    Delta z <= 0.5      s = 1
``frictionless_omega_star_vs_p``       omega* vs p, mu = 0              p <= 1e-4           s = 1/3
``frictionless_omega_star_vs_delta_z`` omega* vs z - z_iso(N'), mu = 0  p <= 1e-4           s = 1
``K/p^(1/3)``                          K / p^(1/3) vs p, mu = 0         p <= 1e-4           levels off
``omega_star_0+``                      omega* vs p, mu = 0+             all pressures       finite
``G/K_collapse``                       G/K vs Delta z, per mu           Delta z <= 0.5      one curve
``z_J_frictionless``                   z vs p, mu = 0                   p <= 1e-3           z_J = z_iso(N')
``z_beta_frictionless``                z - z_iso(N') vs p, mu = 0       p <= 1e-3           beta = 1/3
``z_J_largest_mu``                     z vs p, the largest mu           p <= 1e-3           z_J = 3
``z`` (per mu)                         z = z_J + A p^beta, three forms  p <= 1e-3           (table)
=====================================  ===============================  ==================  ======

(omega* in units of p^(1/6).  Frictional means 0 < mu, mu = 0+ excluded: the paper's
small-Delta-z line is made by the frictional states, and 0+ has Delta z -> 1.  At mu = 0 the
isostatic value is that of the finite packing, z_iso(N') = 4 - 2/N'
(:func:`fricjam.core.network.finite_size_isostatic`; Goodrich, Liu & Nagel, PRL 109, 095704
(2012)), from each packing's own N'.)

**Power-law claims: three answers each.**

(a) *The asymptotic fit* (the verdict): ``y = a x^s (1 + b c)`` with ``c = x^q`` the variable
    the corrections are analytic in, by :func:`fricjam.analysis.fits.fit_corrected_power_law`.
    Against Delta z, ``c = Delta z`` (q = 1): omega* ~ Delta z and G/K ~ Delta z hold at leading
    order, with corrections of relative order Delta z (omega*: Wyart, Silbert, Nagel & Witten,
    PRE 72, 051306 (2005); G/K: Wyart, Ann. Phys. Fr. 30, 1 (2005), Ellenbroek, Somfai, van Hecke
    & van Saarloos, PRL 97, 258001 (2006) and Ellenbroek, van Hecke & van Saarloos, PRE 80,
    061307 (2009): K itself depends on z, and G crosses over to its affine value at Delta z of
    order 1).  Against p, ``c = p^(1/3)`` (q = 1/3): in Hertzian packings Delta z ~ p^(1/3)
    (O'Hern, Silbert, Liu & Nagel, PRE 68, 011306 (2003)), so the expansion runs in p^(1/3).
(b) *The local slope* d ln y / d ln x between neighbouring pressures of one mu, with its error,
    and its trend as x -> 0: a weighted straight line in ``c`` through the slopes, whose
    intercept is the slope at x -> 0 (``s + q b c / (1 + b c) -> s``).  Neighbouring slopes
    share a state, so the trend's error is indicative: a diagnostic beside (a), not a verdict.
(c) *The pure windowed fit* ``y = a x^s``, one row for comparison, with the same rule.

The model comparison between (a) and (c) is the small-sample Akaike criterion
(:func:`fricjam.analysis.fits.aicc`): the form with the lower AICc is preferred when the two
differ by more than :data:`AICC_MARGIN` (2), else neither is.

**Verdict rule (every claim alike).**  Errors are the spread over realizations (below), scaled by
``sqrt(chi2 / dof)`` where that exceeds 1 (the Particle Data Group's scale factor: a form that
does not describe the data widens its own errors instead of hiding behind them).  A statistic is
``not resolved`` with fewer states than its form needs plus one (3 for a pure power, 4 for the
corrected one), when its fit fails, or when its error exceeds the limit of its kind (an exponent
:data:`MAX_EXPONENT_ERROR` = 0.15, a z_J :data:`MAX_OFFSET_ERROR` = 0.05, a tenth of the distance
from 3 to 4 that separates critical from non-critical jamming); else ``consistent`` if it lies
within :data:`SIGMAS` = 2 standard errors of the claim, ``inconsistent`` otherwise.

**The claims that are not power laws.**

* ``K/p^(1/3)`` levels off: ``K / p^(1/3) = K0 + c p^(1/3)`` (the leading Hertz scaling with its
  first correction in Delta z ~ p^(1/3)), linear least squares.  ``consistent`` if K0 > 0 at
  :data:`LEVEL_SIGMAS` = 5 sigma and K / p^(1/3) at the lowest pressure is within
  :data:`LEVEL_TOLERANCE` = 5 % of K0; ``inconsistent`` if K0 <= 0 at 2 sigma or the lowest
  pressure is further from a resolved K0; ``not resolved`` in between.  The pure power of p is
  the comparison row.
* ``omega_star_0+`` stays finite as p -> 0 (paper Figs. 1c, 3c: Delta z -> 1 at mu = 0+): the
  ratio r = omega*(lowest p) / omega*(highest p) over at least :data:`FINITE_DECADES` = 2 decades
  of p.  Critical scaling (omega* ~ Delta z ~ p^(1/3)) gives r = 100^(-1/3) = 0.22 over two
  decades, a finite limit r = 1; the threshold :data:`FINITE_FRACTION` = 1/2 lies between them.
  ``consistent`` if r - 2 sigma >= 1/2, ``inconsistent`` if r + 2 sigma < 1/2, ``not resolved``
  in between.
* ``G/K_collapse``: G/K depends on Delta z alone, not on mu.  One smooth curve for all
  frictional families (ln G/K quadratic in ln Delta z) against the same curve with a free
  amplitude per family; the chi^2 difference has F - 1 degrees of freedom for F families (an F
  test against the per-family fit's chi^2 / dof where that exceeds 1).  ``consistent`` (one curve) if its p-value
  is at least 0.0455 (2 sigma), ``inconsistent`` below; ``not resolved`` with fewer than two
  families that overlap in Delta z, or too few states for both fits.
* ``z`` per mu, three forms on p <= 1e-3: z_J free with beta = 1/3; z_J and beta free; and, at
  mu = 0 (0+ shares its packings), z_iso(N') fixed with beta free.  ``prefers`` names the form of
  lowest AICc.  The verdicts: ``z_J_frictionless`` (z_J with beta = 1/3 against z_iso(N')),
  ``z_beta_frictionless`` (beta with z_iso(N') fixed against 1/3), and ``z_J_largest_mu``
  (z_J with beta = 1/3 at the largest mu against 3); per frictional mu, beta free against 1/3.

**Weights** are the spread over realizations: per state, a bootstrap over its packings of the
mean (z, Delta z, G/K, K/p^(1/3)).  omega* is fitted by generalized least squares with the
collapse's covariance of ln omega* between its states (its bootstrap over packings and its window
systematics, :attr:`fricjam.analysis.collapse.OmegaStar.log_covariance`), in which the scale
noise common to all states cancels; without it (one packing per state) each state is weighted by
its ``fit_error``.  The errors of x (Delta z is a mean over realizations too) enter by the
effective-variance method, at the local slope of the form being fitted.  Every state
of a family outside the window or not usable (not converged, floppy, omega* not resolved or its
systematic error not estimated) is listed with the reason.

**Finite size.**  With several system sizes every claim is answered per N (``by_n``), and each
asymptotic exponent's trend in N is a weighted straight line in ln N (``finite_size``).
"""

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..core.network import finite_size_isostatic
from . import fits

#: standard errors within which a statistic is consistent with its claim
SIGMAS = 2.0
#: largest exponent error of a resolved verdict
MAX_EXPONENT_ERROR = 0.15
#: largest z_J error of a resolved verdict
MAX_OFFSET_ERROR = 0.05
#: fewest states in a window for a pure power-law verdict (2 parameters + 1 degree of freedom)
MIN_STATES = 3
#: fewest states for the corrected power law (3 parameters + 1)
MIN_STATES_CORRECTED = 4
#: AICc difference above which one form is preferred
AICC_MARGIN = 2.0
#: the levelling-off claim: K0 > 0 at this many sigma, and the lowest state within this of K0
LEVEL_SIGMAS = 5.0
LEVEL_TOLERANCE = 0.05
#: the finite-limit claim: omega*(lowest p) / omega*(highest p) above this, over these decades
FINITE_FRACTION = 0.5
FINITE_DECADES = 2.0
#: two-sided p-value of 2 sigma, the collapse test's threshold
P_TWO_SIGMA = 0.0455
#: bootstrap resamples of the per-state means
N_BOOTSTRAP = 400


@dataclass(frozen=True)
class Window:
    """Where a claim is fitted: ``delta_z_max`` (Delta z <= it) and ``p_min <= p <= p_max``."""

    delta_z_max: float = math.inf
    p_min: float = 0.0
    p_max: float = math.inf

    def __post_init__(self):
        for name in ("delta_z_max", "p_min", "p_max"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not math.isnan(v) and v >= 0):
                raise ValueError(f"window {name} must be a number >= 0, got {v!r}")
        if self.p_min > self.p_max:
            raise ValueError(f"window p_min={self.p_min!r} is above p_max={self.p_max!r}")

    def contains(self, delta_z, p):
        return delta_z <= self.delta_z_max and self.p_min <= p <= self.p_max

    def describe(self):
        parts = []
        if math.isfinite(self.delta_z_max):
            parts.append(f"Delta z <= {self.delta_z_max:g}")
        if self.p_min > 0:
            parts.append(f"p >= {self.p_min:g}")
        if math.isfinite(self.p_max):
            parts.append(f"p <= {self.p_max:g}")
        return ", ".join(parts) or "full range"

    def to_dict(self):
        return {k: (None if math.isinf(v) else v) for k, v in
                (("delta_z_max", self.delta_z_max), ("p_min", self.p_min), ("p_max", self.p_max))}


@dataclass(frozen=True)
class Claim:
    """One power-law claim of the paper (module docstring): ``y ~ x^expected`` as x -> 0, its
    corrections analytic in ``c = x^correction``."""

    key: str
    paper: str
    y: str
    x: str
    family: str  # "frictional", "0+", "frictionless"
    expected: float
    window: Window = field(default_factory=Window)
    correction: float = 1.0
    source: str = ""


_WYART = "Wyart, Silbert, Nagel & Witten, PRE 72, 051306 (2005)"
_MODULI = ("Wyart, Ann. Phys. Fr. 30, 1 (2005); Ellenbroek et al., PRL 97, 258001 (2006) and "
           "PRE 80, 061307 (2009)")
_HERTZ = "O'Hern, Silbert, Liu & Nagel, PRE 68, 011306 (2003): Delta z ~ p^(1/3)"
CLAIMS = (
    Claim("omega_star_vs_delta_z", "omega*/p^(1/6) ~ Delta z, one line for all mu (Fig. 3c)",
          "omega_star", "delta_z", "frictional", 1.0, Window(delta_z_max=0.5), 1.0, _WYART),
    Claim("G/K_vs_delta_z", "G/K ~ Delta z for small Delta z (Fig. 4b)", "G/K", "delta_z",
          "frictional", 1.0, Window(delta_z_max=0.5), 1.0, _MODULI),
    Claim("G/K_energy_vs_delta_z", "the same, G in the energy convention", "G/K_energy",
          "delta_z", "frictional", 1.0, Window(delta_z_max=0.5), 1.0, _MODULI),
    Claim("frictionless_omega_star_vs_p", "frictionless omega*/p^(1/6) ~ Delta z ~ p^(1/3)",
          "omega_star", "pressure", "frictionless", 1 / 3, Window(p_max=1e-4), 1 / 3, _HERTZ),
    Claim("frictionless_omega_star_vs_delta_z",
          "frictionless omega*/p^(1/6) ~ z - z_iso(N'), z_iso = 4 - 2/N'", "omega_star",
          "delta_z_iso", "frictionless", 1.0, Window(p_max=1e-4), 1.0, _WYART),
)
#: the levelling-off claim's window (mu = 0)
K_WINDOW = Window(p_max=1e-4)
#: the collapse test's window
COLLAPSE_WINDOW = Window(delta_z_max=0.5)
#: the z claims' window
Z_WINDOW = Window(p_max=1e-3)
#: every answered claim, in the report's order: key -> (paper's statement, figure of the paper)
STATEMENTS = {
    "omega_star_vs_delta_z": ("omega*/p^(1/6) ~ Delta z, one line for all frictional mu", "Fig. 3c"),
    "G/K_vs_delta_z": ("G/K ~ Delta z for small Delta z", "Fig. 4b"),
    "G/K_energy_vs_delta_z": ("G/K ~ Delta z, G in the energy convention", "Fig. 4b"),
    "G/K_collapse": ("G/K depends on Delta z alone, not on mu", "Fig. 4b"),
    "omega_star_0+": ("at mu = 0+, omega*/p^(1/6) stays finite as p -> 0 (Delta z -> 1)",
                      "Figs. 1c, 3c"),
    "frictionless_omega_star_vs_p": ("at mu = 0, omega*/p^(1/6) ~ p^(1/3)", "Fig. 3c"),
    "frictionless_omega_star_vs_delta_z": ("at mu = 0, omega*/p^(1/6) ~ z - z_iso", "Fig. 3c"),
    "K/p^(1/3)": ("K/p^(1/3) levels off as p -> 0", "Fig. 4a"),
    "z_J_frictionless": ("z_J(mu = 0) is the isostatic value", "Fig. 1a"),
    "z_beta_frictionless": ("z - z_iso ~ p^(1/3) at mu = 0", "Fig. 1a"),
    "z_J_largest_mu": ("z_J -> 3 at large mu", "Fig. 1a"),
}


def _family(mu):
    return "frictionless" if mu == "0" else "0+" if mu == "0+" else "frictional"


def _boot_mean(values, rng):
    """Mean and bootstrap standard error of the mean over realizations."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return math.nan, math.nan
    if len(values) == 1:
        return float(values[0]), math.nan
    draws = rng.integers(0, len(values), size=(N_BOOTSTRAP, len(values)))
    return float(values.mean()), float(values[draws].mean(axis=1).std(ddof=1))


def state_table(table, omega_table, seed=0):
    """Per state (N, mu, p target): the claim quantities with their errors and usability.

    Parameters
    ----------
    table : pandas.DataFrame
        The results table (one row per packing).
    omega_table : pandas.DataFrame
        omega* per state.

    Returns
    -------
    list of dict
        Keys: ``n, mu, family, pressure, delta_z, delta_z_err, delta_z_iso, delta_z_iso_err,
        z_iso, z, z_err, G/K, G/K_err, G/K_energy, G/K_energy_err, K/p^(1/3), K/p^(1/3)_err,
        omega_star, omega_star_err, realizations, usable, excluded`` (per quantity, the reason it
        is not usable).  ``delta_z_iso`` is z - z_iso(N') at mu = 0 (the finite-size isostatic
        value of each packing), Delta z elsewhere.
    """
    rng = np.random.default_rng(seed)
    n_col = "n" if "n" in table else None
    keys = ["mu", "pressure_target"] + ([n_col] if n_col else [])
    out = []
    for key, rows in table.groupby(keys, sort=False):
        mu, p = key[0], key[1]
        n = int(key[2]) if n_col else None
        ok = rows[rows["status"] == "ok"]
        st = {"n": n, "mu": mu, "family": _family(mu), "pressure": float(p),
              "realizations": int(len(rows)), "usable": int(len(ok)), "excluded": {}}
        bad = rows[rows["status"] != "ok"]
        if len(bad):
            st["failed"] = {s: int(c) for s, c in bad["status"].value_counts().items()}
        conv = rows[rows["converged"].astype(bool)] if "converged" in rows else rows
        nan2 = (math.nan, math.nan)
        st["delta_z"], st["delta_z_err"] = _boot_mean(conv["delta_z"], rng) if len(conv) else nan2
        st["z"], st["z_err"] = _boot_mean(conv["z"], rng) if len(conv) else nan2
        if st["family"] == "frictionless" and len(conv):
            size = n if n is not None else np.nan
            grains = size * (1 - conv["rattler_fraction"]) if "rattler_fraction" in conv \
                else np.full(len(conv), size)
            z_iso = finite_size_isostatic(np.asarray(grains, dtype=float))
            st["z_iso"] = float(np.mean(z_iso))
            st["delta_z_iso"], st["delta_z_iso_err"] = _boot_mean(conv["z"] - z_iso, rng)
        else:
            st["z_iso"] = 3.0 if st["family"] != "frictionless" else 4.0
            st["delta_z_iso"], st["delta_z_iso_err"] = st["delta_z"], st["delta_z_err"]
        for q, col in (("G/K", "G/K"), ("G/K_energy", "G/K_energy"), ("K/p^(1/3)", None)):
            vals = ok["K"] / ok["pressure"] ** (1 / 3) if col is None else ok.get(col)
            if vals is None or len(ok) == 0:
                st[q], st[q + "_err"] = math.nan, math.nan
                st["excluded"][q] = "no packing with moduli (not converged or floppy)"
                continue
            st[q], st[q + "_err"] = _boot_mean(vals, rng)
        st["omega_star"], st["omega_star_err"] = math.nan, math.nan
        if omega_table is not None and len(omega_table):
            sel = (omega_table["mu"] == mu) & (omega_table["pressure_target"] == p)
            if n_col and "n" in omega_table:
                sel &= omega_table["n"] == n
            w = omega_table[sel]
            if len(w):
                st["omega_star_err"] = float(omega_fit_errors(w)[0])
                w = w.iloc[0]
                st["omega_star"] = float(w["omega_star"])
                if "log_covariance" in w and w["log_covariance"] is not None:
                    st["omega_star_cov"] = (str(w["collapse"]), int(w["collapse_index"]),
                                            np.asarray(w["log_covariance"], dtype=float))
                if "systematic_estimated" in w and not bool(w["systematic_estimated"]):
                    st["excluded"]["omega_star"] = "the systematic error of omega* could not be estimated"
            else:
                st["excluded"]["omega_star"] = "omega* not resolved (window not covered)"
        else:
            st["excluded"]["omega_star"] = "no omega* collapse"
        out.append(st)
    return out


def omega_fit_errors(rows):
    """Errors of omega* for power-law fits across states, one per row of an omega* table.

    The ratio errors (``fit_error``: the error of omega*_k / omega*_ref, without the noise of the
    scale common to all states, which cancels in an exponent); the collapse's reference state,
    whose ratio error is zero by construction, enters with its whole error (bootstrap and
    systematic), the conservative weight.
    """
    e = rows["fit_error"].to_numpy(dtype=float)
    if "reference" in rows:
        e = np.where(rows["reference"].to_numpy(dtype=bool), rows["error"].to_numpy(dtype=float), e)
    return e


# ---------------------------------------------------------------------------------------------
# the verdict rule


def scaled_error(error, chi2, dof):
    """``error * sqrt(chi2 / dof)`` where chi2 / dof > 1 (the PDG scale factor), else error."""
    if error is None or not dof or chi2 is None:
        return error
    return error * math.sqrt(max(1.0, chi2 / dof))


def judge(value, error, expected, n, need, limit, what="exponent"):
    """The verdict rule (module docstring): ``(verdict, reason)``."""
    if n < need:
        return "not resolved", f"{n} states where {need} are needed"
    if value is None or error is None or not math.isfinite(error):
        return "not resolved", f"the fit of the {what} failed"
    if error > limit:
        return "not resolved", f"its error {error:.3g} exceeds {limit:g}"
    away = abs(value - expected) / error if error > 0 else math.inf
    text = f"{what} {value:.3f} +- {error:.3f}"
    if away <= SIGMAS:
        return "consistent", f"{text} lies within {SIGMAS:g} sigma of {expected:.4g}"
    return "inconsistent", f"{text} lies {away:.1f} sigma from {expected:.4g}"


def verdict(fit, expected, need=MIN_STATES, limit=MAX_EXPONENT_ERROR):
    """``consistent`` / ``inconsistent`` / ``not resolved`` of a fit summary with ``n``,
    ``exponent`` and ``exponent_error`` (the rule of the module docstring)."""
    return judge(fit.get("exponent"), fit.get("exponent_error"), expected, fit["n"], need,
                 limit)[0]


# ---------------------------------------------------------------------------------------------
# power-law claims


def _points(claim, states, n):
    """The usable (state, x, y, y error, x error) of the claim's family, sorted by x, and the
    states left out with the reason."""
    fam = [s for s in states if s["family"] == claim.family and (n is None or s["n"] == n)]
    usable, left_out = [], []
    for s in sorted(fam, key=lambda s: s[claim.x] if math.isfinite(s[claim.x]) else math.inf):
        why = s["excluded"].get(claim.y)
        x, y, e = s[claim.x], s[claim.y], s.get(claim.y + "_err", math.nan)
        if why is None and not (math.isfinite(x) and x > 0 and math.isfinite(y) and y > 0):
            why = f"{claim.y} or {claim.x} not positive and finite"
        if why is None and not (math.isfinite(e) and e > 0):
            why = f"no error of {claim.y} (fewer than 2 realizations)"
        if why is not None:
            left_out.append({**_label(s), "reason": why})
            continue
        ex = s.get(claim.x + "_err", 0.0)
        usable.append((s, x, y, e, ex if math.isfinite(ex) else 0.0))
    return usable, left_out


def _label(s):
    return {"n": s["n"], "mu": s["mu"], "pressure": s["pressure"]}


def log_covariance(points):
    """The covariance of ln omega* between the points' states where all are omega* of one
    collapse (:attr:`fricjam.analysis.collapse.OmegaStar.log_covariance`), else None."""
    cs = [p[0].get("omega_star_cov") for p in points]
    if not cs or any(c is None for c in cs) or len({c[0] for c in cs}) != 1:
        return None
    idx = [c[1] for c in cs]
    cov = np.array([[c[2][j] for j in idx] for c in cs])
    if not np.all(np.isfinite(cov)):
        return None
    return 0.5 * (cov + cov.T)


def _log_difference_error(cov, i, j):
    """The error of ln y_j - ln y_i from the covariance of ln y (correlations cancel)."""
    return math.sqrt(max(cov[i, i] + cov[j, j] - 2 * cov[i, j], 0.0))


def _fit_cov(points, y, slope):
    """The covariance of ln y for a fit of ``points`` of the quantity ``y``: omega* of one collapse
    carries its correlations, anything else its per-state errors; the x errors are added on the
    diagonal (effective variance, ``slope(x)`` the local slope).  None where there is no
    covariance to use (the per-state errors are then widened instead)."""
    if y != "omega_star":
        return None
    cov = log_covariance(points)
    if cov is None:
        return None
    return cov + np.diag([(slope(q[1]) * q[4] / q[1]) ** 2 for q in points])


def evaluate(claim, states, window=None, n=None):
    """Answer one power-law claim on the states of its family (of system size ``n``, if given).

    Returns
    -------
    dict
        The asymptotic answer (a) at the top: ``exponent, exponent_error, prefactor,
        correction, correction_error, chi2, dof, n, verdict, reason``; ``pure`` (c) and
        ``full_range`` (the pure fit on every usable state of the family); ``model_comparison``;
        ``local_slopes`` and ``slope_trend`` (b); ``ratio`` (y / x^expected per state);
        ``states`` (the fitted states), ``left_out`` (state, reason), the window, the claim.
    """
    window = claim.window if window is None else window
    usable, left_out = _points(claim, states, n)
    inside = [u for u in usable if window.contains(u[0]["delta_z"], u[0]["pressure"])]
    left_out += [{**_label(u[0]), "reason": f"outside the window ({window.describe()})"}
                 for u in usable if u not in inside]
    res = {"claim": claim.key, "paper": claim.paper, "source": claim.source, "y": claim.y,
           "x": claim.x, "family": claim.family, "expected": claim.expected,
           "correction_power": claim.correction, "window": window.to_dict(),
           "window_text": window.describe(), "n_system": n, "left_out": left_out,
           "form": f"y = a x^s (1 + b x^{claim.correction:.3g})",
           "states": [{**_label(u[0]), "x": u[1], "y": u[2], "error": u[3], "x_error": u[4]}
                      for u in inside]}
    corrected, weights = _corrected_summary(inside, claim)
    res.update(corrected)
    res["pure"] = _power_summary(inside, claim.expected, claim.y)
    res["full_range"] = _power_summary(usable, claim.expected, claim.y)
    res["model_comparison"] = model_comparison(inside, res["pure"], corrected, weights)
    res["local_slopes"] = family_slopes(inside, claim.y)
    res["slope_trend"] = slope_trend(res["local_slopes"], claim.correction, claim.expected)
    res["ratio"] = [{**_label(u[0]), "x": u[1], "ratio": u[2] / u[1] ** claim.expected,
                     "error": u[3] / u[1] ** claim.expected} for u in inside]
    return res


def _widened(points, slope):
    """y errors widened by the x errors (effective variance), ``slope(x)`` the local slope."""
    return [q[2] * math.hypot(q[3] / q[2], slope(q[1]) * q[4] / q[1]) for q in points]


def _refit(fit, slope, points, quantity):
    """A fit refitted twice with the x errors added at its own local slope (effective
    variance): ``fit(yerr, cov)`` makes a fit, ``slope(fit)`` its local slope as a function of x.
    omega* of one collapse keeps its covariance.  Returns the fit and its last weights
    ``(yerr, cov)``."""
    f = fit([p[3] for p in points], None)
    for _ in range(2):
        cov = _fit_cov(points, quantity, slope(f))
        weights = (None, cov) if cov is not None else (_widened(points, slope(f)), None)
        f = fit(*weights)
    return f, weights


def _power_summary(points, expected, quantity=None):
    """The pure power law ``y = a x^s`` of (state, x, y, y error, x error) points, with the
    verdict (its exponent error scaled by the PDG factor); omega* of one collapse (``quantity``
    "omega_star") by generalized least squares with its covariance."""
    out = {"exponent": None, "exponent_error": None, "prefactor": None, "prefactor_error": None,
           "chi2": None, "dof": None, "n": len(points), "form": "y = a x^s"}
    if len(points) >= 2:
        try:
            x, y = [p[1] for p in points], [p[2] for p in points]
            fit, _ = _refit(lambda e, cov: fits.fit_power_law(x, y, e, cov=cov),
                            lambda f: (lambda _: f.exponent), points, quantity)
            out.update(exponent=fit.exponent,
                       exponent_error=scaled_error(fit.exponent_error, fit.chi2, fit.dof),
                       prefactor=fit.prefactor, prefactor_error=fit.prefactor_error,
                       chi2=fit.chi2, dof=fit.dof)
        except (ValueError, RuntimeError, np.linalg.LinAlgError) as e:
            out["error"] = str(e)
    out["verdict"], out["reason"] = judge(out["exponent"], out["exponent_error"], expected,
                                          out["n"], MIN_STATES, MAX_EXPONENT_ERROR)
    return out


def _corrected_summary(points, claim):
    """The asymptotic fit ``y = a x^s (1 + b x^q)`` with its verdict (module docstring), and the
    weights it was fitted with (None where it was not)."""
    out = {"exponent": None, "exponent_error": None, "prefactor": None, "correction": None,
           "correction_error": None, "chi2": None, "dof": None, "n": len(points)}
    q, weights = claim.correction, None
    if len(points) >= MIN_STATES_CORRECTED:
        try:
            x, y = [p[1] for p in points], [p[2] for p in points]
            c = np.asarray(x, dtype=float) ** q
            fit, weights = _refit(
                lambda e, cov: fits.fit_corrected_power_law(x, y, e, c, cov=cov),
                lambda f: (lambda xx: float(f.local_slope(xx, q))), points, claim.y)
            out.update(exponent=fit.exponent,
                       exponent_error=scaled_error(fit.exponent_error, fit.chi2, fit.dof),
                       prefactor=fit.prefactor, correction=fit.correction,
                       correction_error=fit.correction_error, chi2=fit.chi2, dof=fit.dof)
        except (ValueError, RuntimeError, np.linalg.LinAlgError) as e:
            out["error"] = str(e)
            weights = None
    out["verdict"], out["reason"] = judge(out["exponent"], out["exponent_error"], claim.expected,
                                          out["n"], MIN_STATES_CORRECTED, MAX_EXPONENT_ERROR)
    if "error" in out and out["n"] >= MIN_STATES_CORRECTED:
        out["reason"] = f"the corrected fit failed: {out['error']}"
    return out, weights


def model_comparison(points, pure, corrected, weights):
    """AICc of the pure and the corrected power law on the same states, under one error model
    (the corrected fit's last weights, which carry the x errors at its own slope), and which
    form is preferred."""
    n = pure["n"]
    chi_pure = pure.get("chi2")
    if weights is not None and chi_pure is not None:
        try:  # the pure law's chi^2 under the corrected fit's weights
            chi_pure = fits.fit_power_law([p[1] for p in points], [p[2] for p in points],
                                          weights[0], cov=weights[1]).chi2
        except (ValueError, np.linalg.LinAlgError):
            chi_pure = None
    a = fits.aicc(chi_pure, 2, n) if chi_pure is not None else math.inf
    b = fits.aicc(corrected["chi2"], 3, n) if corrected.get("chi2") is not None else math.inf
    out = {"aicc_pure": _finite(a), "aicc_corrected": _finite(b), "delta_aicc": None,
           "delta_chi2": None, "prefers": "not comparable"}
    if math.isfinite(a) and math.isfinite(b):
        out["delta_aicc"] = a - b  # > 0: the corrected form is preferred
        out["delta_chi2"] = chi_pure - corrected["chi2"]
        out["prefers"] = ("corrected" if a - b > AICC_MARGIN else "pure" if b - a > AICC_MARGIN
                          else "neither")
    return out


def _finite(v):
    return v if v is not None and math.isfinite(v) else None


def local_slopes(x, y, e, ex=None, cov=None):
    """d ln y / d ln x between neighbouring points (in the order given), with errors (of y, and
    of x times the slope when ``ex`` is given).  With ``cov``, the covariance of ln y, the error
    of ln y_{k+1} - ln y_k is taken from it (correlated errors partly cancel)."""
    ex = [0.0] * len(x) if ex is None else ex
    out = []
    for k in range(len(x) - 1):
        dl = math.log(x[k + 1]) - math.log(x[k])
        if dl == 0:
            continue
        slope = (math.log(y[k + 1]) - math.log(y[k])) / dl
        dy = (math.hypot(e[k] / y[k], e[k + 1] / y[k + 1]) if cov is None
              else _log_difference_error(cov, k, k + 1))
        err = math.hypot(dy, slope * math.hypot(ex[k] / x[k], ex[k + 1] / x[k + 1])) / abs(dl)
        out.append({"x": math.sqrt(x[k] * x[k + 1]), "slope": slope, "error": err})
    return out


def family_slopes(points, quantity=None):
    """Local slopes between neighbouring pressures of each mu (the sequences the physics
    orders), labelled by mu and the two pressures, sorted by x; omega* with the covariance of
    its collapse."""
    out = []
    for mu in dict.fromkeys(p[0]["mu"] for p in points):
        seq = sorted((p for p in points if p[0]["mu"] == mu), key=lambda p: p[0]["pressure"])
        cov = log_covariance(seq) if quantity == "omega_star" else None
        for k, row in enumerate(local_slopes(*zip(*[(p[1], p[2], p[3], p[4]) for p in seq]),
                                             cov=cov) if len(seq) > 1 else []):
            out.append({**row, "mu": mu, "pressures": [seq[k][0]["pressure"],
                                                       seq[k + 1][0]["pressure"]]})
    return sorted(out, key=lambda r: r["x"])


def slope_trend(slopes, power, expected):
    """The local slopes' trend as x -> 0: a weighted straight line ``slope = s0 + t x^power``;
    ``s0`` is the slope extrapolated to x -> 0 (a diagnostic, module docstring)."""
    out = {"s0": None, "s0_error": None, "t": None, "smallest": slopes[0] if slopes else None,
           "n": len(slopes), "expected": expected}
    pts = [r for r in slopes if math.isfinite(r["error"]) and r["error"] > 0]
    if len(pts) < 3:
        out["reason"] = f"{len(pts)} local slopes where 3 are needed"
        return out
    c = np.array([r["x"] ** power for r in pts])
    if np.ptp(c) == 0:
        out["reason"] = "the slopes sit at one x"
        return out
    coef, cov, chi2, dof = fits._straight_line(c, np.array([r["slope"] for r in pts]),
                                               np.array([r["error"] for r in pts]), False)
    out.update(s0=float(coef[0]), s0_error=scaled_error(float(math.sqrt(cov[0, 0])), chi2, dof),
               t=float(coef[1]), chi2=float(chi2), dof=int(dof))
    out["approaches"] = abs(out["s0"] - expected) <= SIGMAS * out["s0_error"]
    return out


# ---------------------------------------------------------------------------------------------
# the claims that are not power laws


def level_off(states, window=K_WINDOW, n=None):
    """``K/p^(1/3)`` levels off as p -> 0 at mu = 0: ``K/p^(1/3) = K0 + c p^(1/3)`` (module
    docstring)."""
    claim = Claim("K/p^(1/3)", "K/p^(1/3) levels off (Fig. 4a)", "K/p^(1/3)", "pressure",
                  "frictionless", 0.0, window, 1 / 3, _HERTZ)
    usable, left_out = _points(claim, states, n)
    inside = [u for u in usable if window.contains(0.0, u[0]["pressure"])]
    left_out += [{**_label(u[0]), "reason": f"outside the window ({window.describe()})"}
                 for u in usable if u not in inside]
    inside.sort(key=lambda u: u[1])
    res = {"claim": claim.key, "paper": claim.paper, "source": claim.source, "y": claim.y,
           "x": claim.x, "family": claim.family, "form": "K/p^(1/3) = K0 + c p^(1/3)",
           "window": window.to_dict(), "window_text": window.describe(), "n_system": n,
           "n": len(inside), "left_out": left_out, "K0": None, "K0_error": None, "c": None,
           "lowest": None, "lowest_deviation": None,
           "states": [{**_label(u[0]), "x": u[1], "y": u[2], "error": u[3]} for u in inside]}
    res["pure"] = _power_summary(inside, 0.0)
    res["local_slopes"] = family_slopes(inside)
    if len(inside) < MIN_STATES:
        res["verdict"], res["reason"] = "not resolved", f"{len(inside)} states where {MIN_STATES} are needed"
        return res
    u = np.array([q[1] for q in inside]) ** (1 / 3)
    coef, cov, chi2, dof = fits._straight_line(u, np.array([q[2] for q in inside]),
                                               np.array([q[3] for q in inside]), False)
    k0, err = float(coef[0]), scaled_error(float(math.sqrt(cov[0, 0])), chi2, dof)
    low = inside[0][2]
    dev = abs(low / k0 - 1) if k0 > 0 else math.inf
    res.update(K0=k0, K0_error=err, c=float(coef[1]), chi2=float(chi2), dof=int(dof), lowest=low,
               lowest_deviation=dev, value=k0, value_error=err)
    if k0 + SIGMAS * err <= 0:
        res["verdict"] = "inconsistent"
        res["reason"] = f"K0 = {k0:.4g} +- {err:.2g} is not above zero at {SIGMAS:g} sigma"
    elif k0 <= LEVEL_SIGMAS * err:
        res["verdict"] = "not resolved"
        res["reason"] = f"K0 = {k0:.4g} +- {err:.2g} is not above zero at {LEVEL_SIGMAS:g} sigma"
    elif dev > LEVEL_TOLERANCE:
        res["verdict"] = "inconsistent"
        res["reason"] = (f"K/p^(1/3) at the lowest pressure is {100 * dev:.1f} % from K0 = "
                         f"{k0:.4g}, more than {100 * LEVEL_TOLERANCE:g} %")
    else:
        res["verdict"] = "consistent"
        res["reason"] = (f"K0 = {k0:.4g} +- {err:.2g} > 0 at {k0 / err:.0f} sigma, and the lowest "
                         f"pressure is {100 * dev:.1f} % from it")
    return res


def finite_limit(states, n=None):
    """``omega_star_0+``: omega* at mu = 0+ stays finite as p -> 0 (module docstring)."""
    claim = Claim("omega_star_0+", "mu = 0+: omega* stays finite (Figs. 1c, 3c)", "omega_star",
                  "pressure", "0+", 0.0, Window(), 1 / 3, "Somfai et al., PRE 75, 020301(R) (2007)")
    usable, left_out = _points(claim, states, n)
    usable.sort(key=lambda u: u[1])
    res = {"claim": claim.key, "paper": claim.paper, "source": claim.source, "y": claim.y,
           "x": claim.x, "family": "0+", "form": "r = omega*(lowest p) / omega*(highest p)",
           "window": Window().to_dict(), "window_text": "all pressures", "n_system": n,
           "n": len(usable), "left_out": left_out, "ratio": None, "ratio_error": None,
           "decades": None, "expected": FINITE_FRACTION,
           "states": [{**_label(u[0]), "x": u[1], "y": u[2], "error": u[3]} for u in usable]}
    res["pure"] = _power_summary(usable, 0.0, "omega_star")
    res["local_slopes"] = family_slopes(usable, "omega_star")
    if len(usable) < 2:
        res["verdict"], res["reason"] = "not resolved", f"{len(usable)} resolved states where 2 are needed"
        return res
    lo, hi = usable[0], usable[-1]
    decades = math.log10(hi[1] / lo[1])
    r = lo[2] / hi[2]
    cov = log_covariance([lo, hi])  # one collapse: the shifts common to both cancel in r
    err = r * (_log_difference_error(cov, 0, 1) if cov is not None
               else math.hypot(lo[3] / lo[2], hi[3] / hi[2]))
    res.update(ratio=r, ratio_error=err, decades=decades, value=r, value_error=err)
    text = f"omega*(p = {lo[1]:g}) / omega*(p = {hi[1]:g}) = {r:.3f} +- {err:.3f}"
    if decades < FINITE_DECADES:
        res["verdict"] = "not resolved"
        res["reason"] = f"the pressures span {decades:.1f} decades, {FINITE_DECADES:g} are needed"
    elif r - SIGMAS * err >= FINITE_FRACTION:
        res["verdict"], res["reason"] = "consistent", f"{text} is above {FINITE_FRACTION:g}"
    elif r + SIGMAS * err < FINITE_FRACTION:
        res["verdict"], res["reason"] = "inconsistent", f"{text} is below {FINITE_FRACTION:g}"
    else:
        res["verdict"] = "not resolved"
        res["reason"] = f"{text} is within {SIGMAS:g} sigma of {FINITE_FRACTION:g}"
    return res


def collapse_test(states, y="G/K", window=COLLAPSE_WINDOW, n=None):
    """``G/K_collapse``: one smooth curve in Delta z for every frictional family, against the
    same curve with a free amplitude per family (module docstring)."""
    from scipy import stats

    claim = Claim("G/K_collapse", "G/K depends on Delta z alone (Fig. 4b)", y, "delta_z",
                  "frictional", 0.0, window)
    usable, left_out = _points(claim, states, n)
    inside = [u for u in usable if window.contains(u[1], u[0]["pressure"])]
    left_out += [{**_label(u[0]), "reason": f"outside the window ({window.describe()})"}
                 for u in usable if u not in inside]
    families = list(dict.fromkeys(u[0]["mu"] for u in inside))
    res = {"claim": "G/K_collapse", "paper": claim.paper, "y": y, "x": "delta_z",
           "family": "frictional", "form": "ln y = c0 + c1 ln x + c2 ln^2 x (+ ln A_mu)",
           "window": window.to_dict(), "window_text": window.describe(), "n_system": n,
           "n": len(inside), "families": families, "left_out": left_out, "p_value": None,
           "expected": P_TWO_SIGMA,
           "states": [{**_label(u[0]), "x": u[1], "y": u[2], "error": u[3]} for u in inside]}
    spans = [(min(u[1] for u in inside if u[0]["mu"] == m),
              max(u[1] for u in inside if u[0]["mu"] == m)) for m in families]
    overlap = any(max(a[0], b[0]) < min(a[1], b[1]) for i, a in enumerate(spans)
                  for b in spans[i + 1:])
    extra = len(families) - 1
    if len(families) < 2 or not overlap:
        res["verdict"] = "not resolved"
        res["reason"] = (f"{len(families)} frictional families in the window" if len(families) < 2
                         else "no two families overlap in Delta z")
        return res
    if len(inside) < 3 + extra + 1:
        res["verdict"] = "not resolved"
        res["reason"] = f"{len(inside)} states where {3 + extra + 1} are needed"
        return res
    u = np.log([q[1] for q in inside])
    v = np.log([q[2] for q in inside])
    member = np.array([[q[0]["mu"] == m for m in families[1:]] for q in inside], dtype=float)
    base = np.column_stack([np.ones_like(u), u, u * u])

    sigma = np.array([q[3] / q[2] for q in inside])
    for _ in range(2):  # effective variance with the common curve's local slope
        coef = fits.least_squares(base, v, sigma)[0]
        slope = coef[1] + 2 * coef[2] * u
        sigma = np.array([math.hypot(q[3] / q[2], s * q[4] / q[1]) for q, s in zip(inside, slope)])
    coef, _, chi_common, _ = fits.least_squares(base, v, sigma)
    coef_alt, cov_alt, chi_alt, dof_alt = fits.least_squares(np.column_stack([base, member]), v,
                                                             sigma)
    delta = chi_common - chi_alt
    scale = chi_alt / dof_alt
    if scale > 1:
        p_value = float(stats.f.sf(delta / extra / scale, extra, dof_alt))
    else:
        p_value = float(stats.chi2.sf(delta, extra))
    amp = {families[0]: {"amplitude": 1.0, "error": 0.0}}
    for k, m in enumerate(families[1:]):
        e = math.sqrt(cov_alt[3 + k, 3 + k] * max(1.0, scale))
        amp[m] = {"amplitude": math.exp(coef_alt[3 + k]), "error": math.exp(coef_alt[3 + k]) * e}
    res.update(p_value=p_value, value=p_value, delta_chi2=delta, chi2_common=chi_common,
               chi2_per_family=chi_alt, dof=dof_alt, amplitudes=amp,
               curve=[float(v) for v in coef])  # ln y = c0 + c1 ln x + c2 ln^2 x, the common one
    worst = max(families[1:], key=lambda m: abs(math.log(amp[m]["amplitude"])))
    text = (f"the {len(families)} families' amplitudes differ by up to "
            f"{100 * abs(amp[worst]['amplitude'] - 1):.1f} % (mu = {worst}); p = {p_value:.3g}")
    res["verdict"] = "consistent" if p_value >= P_TWO_SIGMA else "inconsistent"
    res["reason"] = text + (" is above" if p_value >= P_TWO_SIGMA else " is below") + \
        f" {P_TWO_SIGMA:g} (2 sigma)"
    return res


# ---------------------------------------------------------------------------------------------
# the contact number


def z_fits(states, window=Z_WINDOW, n=None):
    """Per mu label, the forms of z(p) on the window's pressures (module docstring).

    Returns
    -------
    dict
        mu label -> ``{"beta_fixed": ..., "beta_free": ..., "iso_fixed": ... (mu = 0),
        "prefers", "aicc", "window", "window_text", "left_out"}``; each form a dict with
        ``z_J, z_J_error, beta, beta_error, A, chi2, dof, n`` (and ``verdict``, ``reason`` of
        beta against 1/3 where beta is free), or ``error``.
    """
    by_mu = {}
    for s in states:
        if n is None or s["n"] == n:
            by_mu.setdefault(s["mu"], []).append(s)
    out = {}
    for mu, rows in by_mu.items():
        rows = sorted(rows, key=lambda s: s["pressure"])
        live = [s for s in rows if math.isfinite(s["z"]) and window.contains(0.0, s["pressure"])]
        err = [s["z_err"] if math.isfinite(s["z_err"]) and s["z_err"] > 0 else 1e-3 for s in live]
        p = [s["pressure"] for s in live]
        entry = {"window": window.to_dict(), "window_text": window.describe(), "n": len(live),
                 "n_system": n,
                 "left_out": [{"pressure": s["pressure"],
                               "reason": f"outside the window ({window.describe()})"
                               if not window.contains(0.0, s["pressure"])
                               else "no converged packing (z not finite)"}
                              for s in rows if s not in live]}
        entry["beta_fixed"] = _z_form(p, [s["z"] for s in live], err, exponent=1 / 3)
        entry["beta_free"] = _z_form(p, [s["z"] for s in live], err)
        if mu == "0" and live:
            # z_iso(N') is each packing's own: fit z - z_iso(N') = A p^beta (0+ shares these
            # packings, and counts Delta z from 3), on the same data and errors as the other
            # forms, each state's z_iso a known offset, so that their AICc compare
            z_iso = float(np.mean([s["z_iso"] for s in live]))
            entry["iso_fixed"] = _z_form(p, [s["delta_z_iso"] + z_iso for s in live], err,
                                         offset=z_iso)
            entry["z_iso"] = z_iso
        forms = {k: v for k, v in entry.items() if k in ("beta_fixed", "beta_free", "iso_fixed")}
        entry["aicc"] = {k: _finite(fits.aicc(v["chi2"], v["parameters"], v["n"]))
                         if v.get("chi2") is not None else None for k, v in forms.items()}
        ranked = sorted((v, k) for k, v in entry["aicc"].items() if v is not None)
        if ranked:
            entry["prefers"] = ranked[0][1]
            entry["aicc_margin"] = ranked[1][0] - ranked[0][0] if len(ranked) > 1 else None
            entry["decisive"] = entry["aicc_margin"] is not None and entry["aicc_margin"] > AICC_MARGIN
        else:
            entry["prefers"], entry["aicc_margin"], entry["decisive"] = None, None, False
        out[mu] = entry
    return out


def _z_form(p, z, err, exponent=None, offset=None):
    """One form of z = z_J + A p^beta (beta fixed, both free, or z_J = offset fixed)."""
    params = 2 if (exponent is not None or offset is not None) else 3
    row = {"n": len(p), "parameters": params, "beta_fixed": exponent is not None,
           "z_J_fixed": offset is not None}
    try:
        if len(p) < params + 1:
            raise ValueError(f"{len(p)} pressures in the window, {params + 1} needed")
        fit = fits.fit_offset_power_law(p, z, err, exponent=exponent, offset=offset,
                                        fix_offset=offset is not None)
        row.update(z_J=fit.offset, z_J_error=scaled_error(fit.offset_error, fit.chi2, fit.dof),
                   beta=fit.exponent, beta_error=scaled_error(fit.exponent_error, fit.chi2, fit.dof),
                   A=fit.prefactor, chi2=fit.chi2, dof=fit.dof)
    except (ValueError, RuntimeError) as e:
        row.update(z_J=None, z_J_error=None, beta=exponent, beta_error=None, A=None, chi2=None,
                   dof=None, error=str(e))
    if exponent is None:
        row["verdict"], row["reason"] = judge(row["beta"], row["beta_error"], 1 / 3, len(p),
                                              params + 1, MAX_EXPONENT_ERROR, "beta")
        if "error" in row and len(p) >= params + 1:
            row["reason"] = f"the fit failed: {row['error']}"
    return row


def z_claims(zfits, mus):
    """The three z verdicts (module docstring) from :func:`z_fits`; ``mus`` the study's labels."""
    def claim(key, mu, form, field_, expected, limit, what):
        entry = zfits.get(mu) if mu is not None else None
        base = {"claim": key, "paper": STATEMENTS[key][0], "mu": mu, "form": form,
                "expected": expected, "value": None, "value_error": None}
        if entry is None:
            return {**base, "n": 0, "verdict": "not resolved",
                    "reason": "the study has no such mu" if mu is None else f"no states at mu = {mu}"}
        f = entry[form] if form in entry else {"n": 0}
        v, e = f.get(field_), f.get(field_ + "_error")
        verdict_, reason = judge(v, e, expected, f.get("n", 0), f.get("parameters", 2) + 1,
                                 limit, what)
        if "error" in f and f.get("n", 0) >= f.get("parameters", 2) + 1:
            reason = f"the fit failed: {f['error']}"
        return {**base, "value": v, "value_error": e, "n": f.get("n", 0),
                "window_text": entry["window_text"], "verdict": verdict_, "reason": reason,
                "prefers": entry.get("prefers")}

    frictional = sorted((m for m in mus if _family(m) == "frictional"), key=float)
    zero = "0" if "0" in mus else None
    z_iso = (zfits.get(zero) or {}).get("z_iso", 4.0) if zero else 4.0
    return {
        "z_J_frictionless": claim("z_J_frictionless", zero, "beta_fixed", "z_J", z_iso,
                                  MAX_OFFSET_ERROR, "z_J"),
        "z_beta_frictionless": claim("z_beta_frictionless", zero, "iso_fixed", "beta", 1 / 3,
                                     MAX_EXPONENT_ERROR, "beta"),
        "z_J_largest_mu": claim("z_J_largest_mu", frictional[-1] if frictional else None,
                                "beta_fixed", "z_J", 3.0, MAX_OFFSET_ERROR, "z_J"),
    }


# ---------------------------------------------------------------------------------------------
# a study's answers


def answer(states, n=None, delta_z_max=None, p_min=None, p_max=None, mus=None):
    """Every claim on the states of system size ``n`` (windows overridden where given)."""
    out = {c.key: evaluate(c, states, _window(c.window, delta_z_max, p_min, p_max), n)
           for c in CLAIMS}
    out["K/p^(1/3)"] = level_off(states, _window(K_WINDOW, None, p_min, p_max), n)
    out["omega_star_0+"] = finite_limit(states, n)
    out["G/K_collapse"] = collapse_test(states, "G/K", _window(COLLAPSE_WINDOW, delta_z_max,
                                                               p_min, p_max), n)
    out["z"] = z_fits(states, _window(Z_WINDOW, None, p_min, p_max), n)
    mus = mus if mus is not None else list(dict.fromkeys(s["mu"] for s in states))
    out.update(z_claims(out["z"], mus))
    return out


def fit_claims(table, omega_table, delta_z_max=None, p_min=None, p_max=None, seed=0):
    """Every claim on a collected study's tables (module docstring).

    ``delta_z_max``, ``p_min``, ``p_max`` override the default windows (where a claim has that
    bound, or for the p bounds of every claim).  The claims are answered on the largest system
    size; with several (``n`` a list), on each as well, under ``by_n``, with the trend of each
    asymptotic exponent in N under ``finite_size``.

    Raises
    ------
    ValueError
        If an override leaves fewer than :data:`MIN_STATES` states in every power-law claim's
        window.
    """
    states = state_table(table, omega_table, seed)
    sizes = sorted({s["n"] for s in states if s["n"] is not None})
    top = sizes[-1] if sizes else None  # the headline numbers are those of the largest N
    mus = list(dict.fromkeys(s["mu"] for s in states))
    out = {"n_system": top, **answer(states, top, delta_z_max, p_min, p_max, mus)}
    if len(sizes) > 1:
        out["by_n"] = {str(n): answer(states, n, delta_z_max, p_min, p_max, mus) for n in sizes}
        out["finite_size"] = finite_size_trends(out["by_n"])
    if any(v is not None for v in (delta_z_max, p_min, p_max)) and \
            all(out[c.key]["n"] < MIN_STATES for c in CLAIMS):
        raise ValueError(f"the window (delta_z_max={delta_z_max}, p_min={p_min}, p_max={p_max}) "
                         f"leaves fewer than {MIN_STATES} states in every claim")
    return out


def finite_size_trends(by_n):
    """Per power-law claim (and beta at mu = 0), the asymptotic exponent against N: a weighted
    straight line in ln N, ``trend`` "none" where its slope is within 2 sigma of 0."""
    sizes = sorted(by_n, key=int)
    out = {}
    keys = [c.key for c in CLAIMS] + ["z_beta_frictionless"]
    for key in keys:
        rows = []
        for n in sizes:
            f = by_n[n][key]
            v = f.get("exponent", f.get("value"))
            e = f.get("exponent_error", f.get("value_error"))
            rows.append({"n": int(n), "exponent": v, "exponent_error": e,
                         "verdict": f.get("verdict")})
        pts = [r for r in rows if r["exponent"] is not None and r["exponent_error"]
               and math.isfinite(r["exponent_error"])]
        entry = {"sizes": rows, "slope_ln_n": None, "slope_error": None, "trend": "not resolved"}
        if len(pts) >= 2:
            u = np.log([r["n"] for r in pts])
            s = np.array([r["exponent"] for r in pts])
            e = np.array([r["exponent_error"] for r in pts])
            if len(pts) == 2:
                slope = (s[1] - s[0]) / (u[1] - u[0])
                err = math.hypot(e[0], e[1]) / (u[1] - u[0])
            else:
                coef, cov, chi2, dof = fits._straight_line(u, s, e, False)
                slope, err = float(coef[1]), scaled_error(float(math.sqrt(cov[1, 1])), chi2, dof)
            entry.update(slope_ln_n=float(slope), slope_error=float(err),
                         trend="none" if abs(slope) <= SIGMAS * err else
                         ("rising" if slope > 0 else "falling"))
        out[key] = entry
    return out


def _window(default, delta_z_max, p_min, p_max):
    changes = {}
    if delta_z_max is not None and math.isfinite(default.delta_z_max):
        changes["delta_z_max"] = float(delta_z_max)
    if p_min is not None:
        changes["p_min"] = float(p_min)
    if p_max is not None:
        changes["p_max"] = float(p_max)
    return replace(default, **changes)


# ---------------------------------------------------------------------------------------------
# one line per claim, for tables (the CLI, the report, the README's results)


def pm(value, error, digits=3):
    """``value +- error`` to ``digits`` decimals; "-" without a value."""
    if value is None:
        return "-"
    if error is None or not math.isfinite(error):
        return f"{value:.{digits}f}"
    return f"{value:.{digits}f} +- {error:.{digits}f}"


def summary(answers):
    """One row per claim of :data:`STATEMENTS` from the answers of :func:`fit_claims` (or one
    entry of its ``by_n``): ``key, statement, figure, window, form, result, claimed, verdict,
    reason, pure, prefers``, as plain text."""
    rows = []
    for key, (statement, figure) in STATEMENTS.items():
        a = answers.get(key)
        if a is None:
            continue
        pure = a.get("pure") or {}
        row = {"key": key, "statement": statement, "figure": figure,
               "window": a.get("window_text", ""), "form": a.get("form", ""),
               "verdict": a.get("verdict", "not resolved"), "reason": a.get("reason", ""),
               "states": a.get("n", 0), "pure": "", "prefers": ""}
        if "exponent" in a:  # a power law: the asymptotic exponent
            row.update(result=f"s = {pm(a['exponent'], a['exponent_error'])}",
                       claimed=f"{a['expected']:.3g}",
                       pure=f"{pm(pure.get('exponent'), pure.get('exponent_error'))} "
                            f"({pure.get('verdict', 'not resolved')})",
                       prefers=(a.get("model_comparison") or {}).get("prefers", ""))
        elif key == "K/p^(1/3)":
            row.update(result=f"K0 = {pm(a['K0'], a['K0_error'], 4)}"
                              + (f", lowest {100 * a['lowest_deviation']:.1f} % from it"
                                 if a.get("lowest_deviation") is not None else ""),
                       claimed=f"K0 > 0 at {LEVEL_SIGMAS:g} sigma, lowest within "
                               f"{100 * LEVEL_TOLERANCE:g} %",
                       pure=f"p^{pm(pure.get('exponent'), pure.get('exponent_error'))} "
                            f"({pure.get('verdict', 'not resolved')})")
        elif key == "omega_star_0+":
            row.update(result=f"r = {pm(a['ratio'], a['ratio_error'])}"
                              + (f" over {a['decades']:.1f} decades" if a.get("decades") else ""),
                       claimed=f"r >= {FINITE_FRACTION:g}",
                       pure=f"p^{pm(pure.get('exponent'), pure.get('exponent_error'))}")
        elif key == "G/K_collapse":
            fam = ", ".join(a.get("families") or [])
            row.update(result=(f"p = {a['p_value']:.3g}" if a.get("p_value") is not None else "-")
                       + (f" ({fam})" if fam else ""), claimed=f"p >= {P_TWO_SIGMA:g}")
        else:  # the z verdicts
            row.update(result=f"{'beta' if 'beta' in key else 'z_J'} = "
                              f"{pm(a.get('value'), a.get('value_error'), 3 if 'beta' in key else 4)}"
                              + (f" (mu = {a['mu']})" if a.get("mu") is not None else ""),
                       claimed=f"{a['expected']:.4g}", prefers=a.get("prefers") or "")
        rows.append(row)
    return rows


def z_summary(answers):
    """One row per mu of the z fits: ``mu, z_J (beta = 1/3), z_J and beta (both free), beta
    (z_iso fixed), prefers``, as plain text."""
    rows = []
    for mu, e in (answers.get("z") or {}).items():
        fixed, free, iso = e["beta_fixed"], e["beta_free"], e.get("iso_fixed")
        rows.append({
            "mu": mu, "window": e["window_text"], "states": e["n"],
            "z_J": pm(fixed.get("z_J"), fixed.get("z_J_error"), 4),
            "free": (f"z_J {pm(free.get('z_J'), free.get('z_J_error'), 4)}, beta "
                     f"{pm(free.get('beta'), free.get('beta_error'))} ({free['verdict']})"),
            "iso": (f"beta {pm(iso.get('beta'), iso.get('beta_error'))} ({iso['verdict']})"
                    if iso else ""),
            "prefers": (e.get("prefers") or "") + ("" if e.get("decisive") else " (not decisive)"
                                                   if e.get("prefers") else "")})
    return rows
