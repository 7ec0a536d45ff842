"""The generalized isostaticity line: how close packings come to z = z_iso^m = 3 + n_m (issue 28).

A fully mobilized contact (``|f_t| = mu f_n``) fixes its tangential force by the normal one, so it
adds one equation to the count of force balance: a frictional packing in 2D is isostatic, in the
generalized sense, at ``z = 3 + n_m`` (n_m fully mobilized contacts per non-rattler; Shundyak, van
Hecke & van Saarloos, PRE 75, 010301(R) (2007), cond-mat/0610205).  The seed paper's footnote:
gently prepared packings approach this line at small pressure for every mu, less gently prepared
ones keep fewer mobilized contacts and stay away from it.

The distance from the line is ``d = z - 3 - n_m``, with n_m counted on the cap to rounding
(mobilization tolerance 1e-6, the ``n_m_cap`` column of a study's table; the gentle recipe's
count is a property of the packing there, :func:`fricjam.core.network.mobilized_sensitivity`).

**Claims and their rules, fixed before any measurement** (per mu, over the states of one
preparation with ``p <= P_MAX``, at least :data:`MIN_STATES` of them):

``approach`` (gentle packings)
    ``d(p) = d0 + a p^(1/3)``, the leading form of ``z - z_J ~ p^(1/3)`` with the line in place of
    z_J (weighted least squares over the state means, their standard errors; reduced chi^2 scales
    the error when above 1).  *consistent* when ``|d0| <= 3 sigma`` and ``sigma <=``
    :data:`RESOLUTION` (the line is reached as p -> 0); *inconsistent* when ``|d0| > 3 sigma``;
    *not resolved* otherwise.
``away`` (fast packings, and the default recipe's)
    the same fit; *consistent* with "stays away" when ``d0 > 3 sigma``, *inconsistent* when
    ``|d0| <= 3 sigma`` and ``sigma <= RESOLUTION``, *not resolved* otherwise.
``more_mobilized`` (gentle against each other preparation)
    n_m at the lowest common pressure: gentle's exceeds the other's by more than 3 sigma of the
    difference (*consistent*), falls below it by more than 3 sigma (*inconsistent*), or neither
    (*not resolved*).

``enhanced_dos`` (the seed paper on contacts "constrained at the Coulomb threshold in the
vibrational dynamics")
    the fraction of a packing's modes below ``OMEGA_LOW p^(1/6)`` (:data:`OMEGA_LOW` = 0.1,
    below every omega* of the default packings' collapse) under ``mobilized="held"`` against
    ``"stick"`` (both ``variant="full"``), paired over the same packings: *consistent* when held's
    exceeds stick's by more than 3 standard errors (:func:`enhanced_dos`).

**The spectrum near the line** (Henkes, van Hecke & van Saarloos, EPL 90, 14003 (2010), with
fully mobilized contacts free to slip; :func:`spectrum_claims`, on one study's reference
preparation, the distance ``d`` being ``z - 3 - n_m`` under slip or held, ``z - 3`` under stick
and ``z - 4`` for frictionless packings; rules fixed before the spectra were looked at):

``plateau`` ("the density of states develops a plateau as the line is approached")
    per packing, the plateau ratio ``R``: the density of its non-zero modes below
    ``OMEGA_LOW p^(1/6)`` over their density from there to ``PLATEAU_BAND p^(1/6)``
    (:func:`plateau_ratio`; a flat DOS gives 1, one that vanishes below omega* much less).  Over
    the frictional states, ``R = R0 + b d`` (weighted least squares over the state means, each
    with the larger of its standard error and its modes' counting error, :func:`plateau_error`;
    the counting error was added after the first evaluation, on review: a state whose packings
    all had R = 0 had no error and dropped out).
    *consistent* when ``b < -3 sigma_b`` (R grows toward the line) and ``R0 - 2 sigma >=``
    :data:`PLATEAU_LEVEL` (flat within a factor 2 at the line); *inconsistent* when
    ``b > 3 sigma_b`` or ``R0 + 2 sigma < PLATEAU_LEVEL``; *not resolved* otherwise.
``mu_zero_limit`` ("the frictionless limit, singular when fully mobilized contacts are treated
elastically, becomes smooth when they slip")
    the smallest finite mu of the study (at most :data:`LIMIT_MU`) against the frictionless
    packings at each common pressure ``p <= P_MAX``: the distance d and omega* (the study's
    collapse, its whole error).  A comparison is *same* when the difference is within 3 sigma
    and sigma is at most :data:`RESOLUTION` (d) or :data:`OMEGA_RESOLUTION` omega*(0) (omega*),
    *different* beyond 3 sigma.  Under slip or held the claim is "smooth": *consistent* when
    every comparison is same, *inconsistent* when one is different.  Under stick it is
    "singular": *consistent* when every comparison is different, *inconsistent* when one is
    same.  *Not resolved* otherwise.

The literature gives these claims as statements, not numbers: the methods and figures of
Shundyak et al. (2007) and Henkes et al. (2010) could not be read here (docs/physics.md 4.5), so no
value of theirs is compared with.
"""

import math

import numpy as np

#: the statuses of study rows whose packing is static and whose network is counted: "floppy"
#: rows (no moduli, e.g. at or below the line under slip) included
STATIC = ("ok", "floppy")
#: largest pressure of the fits (the leading form holds near the line)
P_MAX = 1e-3
#: fewest states per fit
MIN_STATES = 3
#: largest error of d0 for a verdict either way [contacts per grain]
RESOLUTION = 0.05
#: the Hertz exponent of the approach, z - z_J ~ p^(1/3)
EXPONENT = 1.0 / 3.0


def state_means(table):
    """Per (preparation, n, mu, p target): means and standard errors over the ok packings of z,
    n_m (on the cap), the distance d = z - 3 - n_m and the count's spread.

    Parameters
    ----------
    table : pandas.DataFrame
        A study's results table (columns ``preparation``, ``n``, ``mu``, ``pressure_target``,
        ``pressure``, ``z``, ``n_m_cap``, ``mobilized_spread``, ``status``); rows of
        :data:`STATIC` status enter.

    Returns
    -------
    list of dict
    """
    ok = table[table["status"].isin(STATIC) & table["n_m_cap"].notna()]
    ok = ok[ok["mu"].map(lambda m: m not in ("0", "0+", "inf"))]
    rows = []
    for (prep, n, mu, p), g in ok.groupby(["preparation", "n", "mu", "pressure_target"], sort=False):
        d = line_distance(g, "slip")  # z - 3 - n_m: fully mobilized contacts as constraints
        k = len(g)
        # inf (none on the cap at 1e-6, some at 1e-2) is stored as null: counted as not sharp
        spread = g["mobilized_spread"].astype(float).fillna(math.inf)
        rows.append({"preparation": prep, "n": int(n), "mu": mu, "pressure_target": float(p),
                     "pressure": float(g["pressure"].mean()), "packings": k,
                     "z": float(g["z"].mean()), "z_error": _sem(g["z"]),
                     "n_m": float(g["n_m_cap"].mean()), "n_m_error": _sem(g["n_m_cap"]),
                     "distance": float(d.mean()), "distance_error": _sem(d),
                     "spread": float(np.median(spread)),
                     "sharp_fraction": float(np.mean(spread <= _spread_max()))})
    return rows


def _sem(x):
    """Standard error of the mean of a sample (NaN below 2 values)."""
    x = np.asarray(x, dtype=float)
    return float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else math.nan


def _spread_max():
    from ..core.network import MOBILIZED_SPREAD_MAX

    return MOBILIZED_SPREAD_MAX


def _line_fit(x, y, e):
    """Weighted least squares of ``y = c0 + c1 x``: ``(c0, c1, c0_error, c1_error, chi2 / dof)``,
    errors scaled by sqrt(chi2 / dof) where it exceeds 1 (None for chi2 / dof without dof)."""
    basis = np.column_stack([np.ones_like(x), x])
    coef, *_ = np.linalg.lstsq(basis / e[:, None], y / e, rcond=None)
    cov = np.linalg.inv((basis / e[:, None]).T @ (basis / e[:, None]))
    dof = len(y) - 2
    chi2 = float(np.sum(((y - basis @ coef) / e) ** 2))
    scale = max(1.0, chi2 / dof) if dof > 0 else 1.0
    err = np.sqrt(np.diag(cov) * scale)
    return float(coef[0]), float(coef[1]), float(err[0]), float(err[1]), \
        (chi2 / dof if dof > 0 else None)


def fit_distance(states):
    """``d = d0 + a p^(1/3)`` over states (achieved mean pressures), weighted by their errors.

    Returns
    -------
    dict
        ``d0``, ``d0_error``, ``a``, ``a_error``, ``chi2_dof``, ``states``; ``d0`` None with fewer
        than :data:`MIN_STATES` states or missing errors.
    """
    states = [s for s in states if s["pressure_target"] <= P_MAX and np.isfinite(s["distance_error"])
              and s["distance_error"] > 0]
    out = {"states": len(states), "d0": None, "d0_error": None, "a": None, "a_error": None,
           "chi2_dof": None}
    if len(states) < MIN_STATES:
        return out
    d0, a, d0_err, a_err, chi2_dof = _line_fit(
        np.array([s["pressure"] for s in states]) ** EXPONENT,
        np.array([s["distance"] for s in states]),
        np.array([s["distance_error"] for s in states]))
    out.update({"d0": d0, "d0_error": d0_err, "a": a, "a_error": a_err, "chi2_dof": chi2_dof})
    return out


def verdict(fit, claim):
    """The verdict of ``claim`` ("approach" or "away") on a :func:`fit_distance` result."""
    if fit["d0"] is None:
        return "not resolved"
    d0, e = fit["d0"], fit["d0_error"]
    near = abs(d0) <= 3 * e
    if claim == "approach":
        return "consistent" if near and e <= RESOLUTION else \
            "inconsistent" if not near else "not resolved"
    return "consistent" if d0 > 3 * e else \
        "inconsistent" if near and e <= RESOLUTION else "not resolved"


def _compare(a, b):
    """Verdict of "a has more mobilized contacts than b" at one state."""
    diff = a["n_m"] - b["n_m"]
    err = math.hypot(a["n_m_error"], b["n_m_error"])
    if not np.isfinite(err) or err == 0:
        return diff, err, "not resolved"
    return diff, err, ("consistent" if diff > 3 * err else
                       "inconsistent" if diff < -3 * err else "not resolved")


def isostaticity_claims(table, gentle="gentle"):
    """The claims of the module docstring on a study's table.

    Parameters
    ----------
    table : pandas.DataFrame
        The results table of a study with a preparation axis.
    gentle : str
        The label of the gentle preparation.

    Returns
    -------
    dict
        ``{"states": [...], "fits": [{preparation, n, mu, claim, fit, verdict}],
        "mobilized": [{preparation, n, mu, pressure_target, gentle_n_m, n_m, difference,
        error, verdict}], "rules": {...}}``; empty lists without the needed columns.
    """
    out = {"states": [], "fits": [], "mobilized": [],
           "rules": {"p_max": P_MAX, "min_states": MIN_STATES, "resolution": RESOLUTION,
                     "form": "d = z - 3 - n_m = d0 + a p^(1/3)"}}
    if "n_m_cap" not in table or "preparation" not in table:
        return out
    states = state_means(table)
    out["states"] = states
    groups = {}
    for s in states:
        groups.setdefault((s["preparation"], s["n"], s["mu"]), []).append(s)
    for (prep, n, mu), rows in groups.items():
        claim = "approach" if prep == gentle else "away"
        fit = fit_distance(rows)
        out["fits"].append({"preparation": prep, "n": n, "mu": mu, "claim": claim, "fit": fit,
                            "verdict": verdict(fit, claim)})
        if prep == gentle:
            continue
        mine = groups.get((gentle, n, mu))
        if not mine:
            continue
        common = sorted({r["pressure_target"] for r in rows} & {r["pressure_target"] for r in mine})
        if not common:
            continue
        p = common[0]
        a = next(r for r in mine if r["pressure_target"] == p)
        b = next(r for r in rows if r["pressure_target"] == p)
        diff, err, v = _compare(a, b)
        out["mobilized"].append({"preparation": prep, "n": n, "mu": mu, "pressure_target": p,
                                 "gentle_n_m": a["n_m"], "n_m": b["n_m"], "difference": diff,
                                 "error": err, "verdict": v})
    return out


#: the low-frequency cut of the "enhanced DOS" claim, in omega / p^(1/6)
OMEGA_LOW = 0.1


def low_frequency_fraction(modes, pressure, omega_low=OMEGA_LOW):
    """Fraction of a packing's vibrational modes (translations removed) below
    ``omega_low p^(1/6)``: the low end of its integrated DOS.  Modes of the non-symmetric held
    matrix enter by the real part of their eigenvalue (a complex pair counts twice, as two modes;
    an unstable one, below zero, counts as low).

    Parameters
    ----------
    modes : fricjam.analysis.modes.Modes
        A complete (dense) spectrum.
    pressure : float
        The packing's pressure (its frequency scale p^(1/6)).
    omega_low : float

    Returns
    -------
    float
    """
    if not modes.complete:
        raise ValueError(f"the low-frequency fraction needs the whole spectrum (a dense solve), "
                         f"got method {modes.method!r}")
    omega = modes.vibrational()
    return float(np.mean(omega < omega_low * pressure ** (1.0 / 6.0)))


def enhanced_dos(stick, held):
    """The seed paper's expectation that contacts held at the Coulomb threshold enhance the DOS at
    low frequency: paired over packings, ``F_held - F_stick`` (:func:`low_frequency_fraction`)
    above 3 standard errors (*consistent*), below -3 (*inconsistent*), or neither (*not
    resolved*; also with fewer than 2 packings).

    Parameters
    ----------
    stick, held : sequence of float
        The fractions of the same packings under each treatment.

    Returns
    -------
    dict
        ``difference``, ``error``, ``packings``, ``verdict``.
    """
    if len(stick) != len(held):
        raise ValueError(f"stick and held must hold the same packings, got {len(stick)} and "
                         f"{len(held)} fractions")
    d = np.asarray(held, dtype=float) - np.asarray(stick, dtype=float)
    k = len(d)
    if k < 2:
        return {"difference": float(d.mean()) if k else None, "error": None, "packings": k,
                "verdict": "not resolved"}
    mean, err = float(d.mean()), float(d.std(ddof=1) / math.sqrt(k))
    verdict = ("consistent" if mean > 3 * err else "inconsistent" if mean < -3 * err
               else "not resolved")
    return {"difference": mean, "error": err, "packings": k, "verdict": verdict}


#: the upper edge of the plateau ratio's reference band, in omega / p^(1/6)
PLATEAU_BAND = 4 * OMEGA_LOW
#: the plateau ratio at the line that counts as a plateau: flat within a factor 2
PLATEAU_LEVEL = 0.5
#: the largest mu taken as approaching the frictionless limit
LIMIT_MU = 0.01
#: largest relative error of an omega* comparison for "same"
OMEGA_RESOLUTION = 0.15
#: the treatments whose fully mobilized contacts leave the tangential spring
_FREE = ("slip", "held")


def plateau_counts(modes, pressure):
    """The non-zero vibrational modes of a packing below ``OMEGA_LOW p^(1/6)`` and from there to
    ``PLATEAU_BAND p^(1/6)``: the two counts of :func:`plateau_ratio`.  Zero modes (the
    translations, floppy modes under slip) are left out, being counted apart; of a
    non-symmetric matrix, modes enter by the real part of their eigenvalue and unstable ones
    (below zero) are left out.

    Parameters
    ----------
    modes : fricjam.analysis.modes.Modes
        A complete (dense) spectrum.
    pressure : float

    Returns
    -------
    (int, int)
    """
    if not modes.complete:
        raise ValueError(f"the plateau ratio needs the whole spectrum (a dense solve), got "
                         f"method {modes.method!r}")
    omega = modes.frequencies[~modes.zero] / pressure ** (1.0 / 6.0)
    return (int(np.count_nonzero((omega > 0) & (omega < OMEGA_LOW))),
            int(np.count_nonzero((omega >= OMEGA_LOW) & (omega < PLATEAU_BAND))))


def counts_ratio(low, band):
    """The plateau ratio of the two bands' counts of :func:`plateau_counts` (NaN for an empty
    reference band)."""
    return (low / OMEGA_LOW) / (band / (PLATEAU_BAND - OMEGA_LOW)) if band else math.nan


def plateau_ratio(modes, pressure):
    """The density of a packing's non-zero vibrational modes below ``OMEGA_LOW p^(1/6)`` over
    their density from there to ``PLATEAU_BAND p^(1/6)`` (:func:`plateau_counts`): 1 for a flat
    DOS, small where the DOS vanishes below omega*.

    Returns
    -------
    float
        NaN when the reference band holds no mode.
    """
    return counts_ratio(*plateau_counts(modes, pressure))


def plateau_error(ratios, low, band):
    """The error of the mean plateau ratio of a state: the larger of the standard error over its
    packings and their counting error (Poisson, of each packing's two counts; a packing without
    a low mode counts as one mode's ratio, so that a state with none is not exact).

    Parameters
    ----------
    ratios, low, band : sequence
        Per packing: the ratio and its two counts.

    Returns
    -------
    float
    """
    r, low, band = (np.asarray(x, dtype=float) for x in (ratios, low, band))
    one = np.array([counts_ratio(max(a, 1.0), b) for a, b in zip(low, band)])
    var = one**2 / np.maximum(low, 1.0) + np.where(band > 0, r**2 / np.maximum(band, 1.0), np.nan)
    counting = float(np.sqrt(np.sum(var)) / len(r))
    sem = _sem(r)
    return max(counting, sem) if np.isfinite(sem) else counting


def line_distance(table, mobilized):
    """The distance of each row from its isostatic line: ``z - 3 - n_m`` (n_m on the cap) under
    slip or held, ``z - 3`` under stick, ``z - 4`` for frictionless packings (mu = 0).

    Parameters
    ----------
    table : pandas.DataFrame
        Rows with ``mu``, ``z`` and ``n_m_cap``.
    mobilized : str
        The study's treatment of fully mobilized contacts.

    Returns
    -------
    pandas.Series
    """
    frictional = table["z"] - 3.0
    if mobilized in _FREE:
        frictional = frictional - table["n_m_cap"]
    return frictional.where(table["mu"] != "0", table["z"] - 4.0)


def spectrum_states(table, omega_table, mobilized):
    """Per (n, mu, p target) of a study's reference rows: the distance from the line, the plateau
    ratio and omega* (the study's collapse, its whole error), means and standard errors.

    Parameters
    ----------
    table : pandas.DataFrame
        The reference rows, with the ``plateau_ratio`` column of the collection.
    omega_table : pandas.DataFrame
        The study's omega* table.
    mobilized : str

    Returns
    -------
    list of dict
    """
    ok = table[table["status"].isin(STATIC) & (table["mu"] != "inf")].copy()
    if "n_m_cap" not in ok or "plateau_ratio" not in ok:
        return []
    ok["distance"] = line_distance(ok, mobilized)
    omega = {(int(r.n), r.mu, float(r.pressure_target)): (r.omega_star, r.error)
             for r in omega_table.itertuples()} if len(omega_table) else {}
    rows = []
    for (n, mu, p), g in ok.groupby(["n", "mu", "pressure_target"], sort=False):
        d, r = g["distance"].dropna(), g["plateau_ratio"].dropna()
        w, w_err = omega.get((int(n), mu, float(p)), (math.nan, math.nan))
        if len(r) and "plateau_low" in g:
            counted = g.dropna(subset=["plateau_ratio"])
            r_err = plateau_error(r, counted["plateau_low"], counted["plateau_band"])
        else:
            r_err = _sem(r)
        rows.append({"n": int(n), "mu": mu, "pressure_target": float(p),
                     "pressure": float(g["pressure"].mean()), "packings": len(g),
                     "distance": float(d.mean()) if len(d) else math.nan,
                     "distance_error": _sem(d), "plateau": float(r.mean()) if len(r) else math.nan,
                     "plateau_error": r_err, "omega_star": float(w), "omega_star_error": float(w_err)})
    return rows


def plateau_claim(states):
    """The ``plateau`` rule of the module docstring on :func:`spectrum_states` rows.

    Returns
    -------
    dict
        ``R0``, ``R0_error``, ``b``, ``b_error``, ``chi2_dof``, ``states``, ``verdict``, and
        ``trend``: the sign of b alone (R grows toward the line), beside the verdict.
    """
    use = [s for s in states if s["mu"] not in ("0", "0+") and np.isfinite(s["plateau"])
           and np.isfinite(s["distance"]) and np.isfinite(s["plateau_error"])
           and s["plateau_error"] > 0]
    out = {"states": len(use), "R0": None, "R0_error": None, "b": None, "b_error": None,
           "chi2_dof": None, "verdict": "not resolved", "trend": "not resolved",
           "level": PLATEAU_LEVEL}
    if len(use) < MIN_STATES:
        return out
    r0, b, r0_err, b_err, chi2_dof = _line_fit(np.array([s["distance"] for s in use]),
                                               np.array([s["plateau"] for s in use]),
                                               np.array([s["plateau_error"] for s in use]))
    out.update({"R0": r0, "R0_error": r0_err, "b": b, "b_error": b_err, "chi2_dof": chi2_dof,
                "trend": "consistent" if b < -3 * b_err else
                "inconsistent" if b > 3 * b_err else "not resolved"})
    if b < -3 * b_err and r0 - 2 * r0_err >= PLATEAU_LEVEL:
        out["verdict"] = "consistent"
    elif b > 3 * b_err or r0 + 2 * r0_err < PLATEAU_LEVEL:
        out["verdict"] = "inconsistent"
    return out


def _comparison(a, a_err, b, b_err, resolution):
    """``same``, ``different`` or ``unresolved`` for two values with their errors."""
    diff, err = a - b, math.hypot(a_err, b_err)
    if not (np.isfinite(diff) and np.isfinite(err)):
        return diff, err, "unresolved"
    if abs(diff) > 3 * err:
        return diff, err, "different"
    return diff, err, ("same" if err <= resolution else "unresolved")


def zero_limit_claim(states, mobilized):
    """The ``mu_zero_limit`` rule of the module docstring on :func:`spectrum_states` rows.

    Returns
    -------
    dict
        ``claim`` ("smooth" or "singular"), ``mu`` (the smallest finite mu compared),
        ``comparisons`` (per pressure and quantity: difference, error, outcome), ``verdict``.
    """
    claim = "smooth" if mobilized in _FREE else "singular"
    finite = sorted({s["mu"] for s in states if s["mu"] not in ("0", "0+")}, key=float)
    out = {"claim": claim, "mu": None, "comparisons": [], "verdict": "not resolved"}
    if not finite or float(finite[0]) > LIMIT_MU:
        return out
    mu = out["mu"] = finite[0]
    at = {(s["n"], s["mu"], s["pressure_target"]): s for s in states}
    for n, p in sorted({(s["n"], s["pressure_target"]) for s in states if s["mu"] == "0"}):
        a, b = at.get((n, mu, p)), at.get((n, "0", p))
        if a is None or p > P_MAX:
            continue
        for key, resolution in (("distance", RESOLUTION),
                                ("omega_star", OMEGA_RESOLUTION * b["omega_star"])):
            diff, err, outcome = _comparison(a[key], a[key + "_error"], b[key], b[key + "_error"],
                                             resolution)
            out["comparisons"].append({"n": n, "pressure_target": p, "quantity": key, "value": a[key],
                                       "frictionless": b[key], "difference": diff, "error": err,
                                       "outcome": outcome})
    outcomes = [c["outcome"] for c in out["comparisons"]]
    expected, contrary = ("same", "different") if claim == "smooth" else ("different", "same")
    if outcomes and all(o == expected for o in outcomes):
        out["verdict"] = "consistent"
    elif contrary in outcomes:
        out["verdict"] = "inconsistent"
    return out


def spectrum_claims(table, omega_table, mobilized):
    """The claims on the spectrum near the line (module docstring) of one study.

    Parameters
    ----------
    table : pandas.DataFrame
        The reference rows, with ``plateau_ratio``.
    omega_table : pandas.DataFrame
    mobilized : str
        The study's treatment of fully mobilized contacts.

    Returns
    -------
    dict
        ``{"mobilized", "states", "plateau", "mu_zero_limit", "rules"}``.
    """
    states = spectrum_states(table, omega_table, mobilized)
    return {"mobilized": mobilized, "states": states, "plateau": plateau_claim(states),
            "mu_zero_limit": zero_limit_claim(states, mobilized),
            "rules": {"omega_low": OMEGA_LOW, "plateau_band": PLATEAU_BAND,
                      "plateau_level": PLATEAU_LEVEL, "limit_mu": LIMIT_MU, "p_max": P_MAX,
                      "resolution": RESOLUTION, "omega_resolution": OMEGA_RESOLUTION}}
