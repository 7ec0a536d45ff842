"""The seed paper's scaling claims, fitted where the paper makes them, with verdicts.

Each :class:`Claim` names the quantities (columns of the per-state table of a collected study),
the family of states, the window where the paper makes the claim, and the exponent it claims:

======================================  ============================  =================  ========
key                                     y against x, family           default window     exponent
======================================  ============================  =================  ========
``omega_star_vs_delta_z``               omega* vs Delta z, frictional  Delta z <= 0.5    1
``omega_star_vs_delta_z_0+``            omega* vs Delta z, mu = 0+     full range        1
``G/K_vs_delta_z``                      G/K vs Delta z, frictional     Delta z <= 0.5    1
``G/K_energy_vs_delta_z``               the same, energy-convention G  Delta z <= 0.5    1
``frictionless_omega_star_vs_p``        omega* vs p, mu = 0            p <= 1e-4         1/3
``frictionless_omega_star_vs_z4``       omega* vs z - 4, mu = 0        p <= 1e-4         1
``K/p^(1/3)``                           K / p^(1/3) vs p, mu = 0       p <= 1e-4         0
``z`` (per mu)                          z = z_J + A p^(1/3)            p <= 1e-3         1/3 fixed
``z_beta_free`` (per mu)                z = z_J + A p^beta             p <= 1e-3         1/3
======================================  ============================  =================  ========

(omega* in units of p^(1/6): the frictionless omega*/p^(1/6) ~ Delta z ~ p^(1/3).  Frictional
means 0 < mu, mu = 0+ excluded: the paper's small-Delta-z line is made by the frictional states,
and 0+ has Delta z -> 1.)

**Weights** are the spread over realizations: per state, a bootstrap over its packings of the
mean (z, G/K, K/p^(1/3)), and for omega* the collapse's bootstrap over packings with its window
systematics (``fit_error``, without the scale noise common to all states).  Fits are weighted
least squares (:mod:`fricjam.analysis.fits`); ``chi2 / dof`` is reported with them.

**Verdicts**: ``not resolved`` with fewer than 3 usable states in the window or an exponent error
above 0.15; else ``consistent`` if the exponent is within 2 standard errors of the claim,
``inconsistent`` otherwise.  Every state of the family outside the window or not usable (not
converged, floppy, omega* not resolved or its systematic error not estimated) is listed with the
reason.  The full-range fit is reported beside each windowed one.
"""

import math
from dataclasses import dataclass, field, replace

import numpy as np

#: largest exponent error of a resolved verdict
MAX_EXPONENT_ERROR = 0.15
#: fewest states in a window for a verdict
MIN_STATES = 3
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
    """One scaling claim of the paper (module docstring)."""

    key: str
    paper: str
    y: str
    x: str
    family: str  # "frictional", "0+", "frictionless"
    expected: float
    window: Window = field(default_factory=Window)


CLAIMS = (
    Claim("omega_star_vs_delta_z", "omega*/p^(1/6) ~ Delta z, one line for all mu (Fig. 3c)",
          "omega_star", "delta_z", "frictional", 1.0, Window(delta_z_max=0.5)),
    Claim("omega_star_vs_delta_z_0+", "mu = 0+: omega* ~ Delta z with Delta z -> 1 (Fig. 3c)",
          "omega_star", "delta_z", "0+", 1.0),
    Claim("G/K_vs_delta_z", "G/K ~ Delta z for small Delta z (Fig. 4b)", "G/K", "delta_z",
          "frictional", 1.0, Window(delta_z_max=0.5)),
    Claim("G/K_energy_vs_delta_z", "the same, G in the energy convention", "G/K_energy",
          "delta_z", "frictional", 1.0, Window(delta_z_max=0.5)),
    Claim("frictionless_omega_star_vs_p", "frictionless omega*/p^(1/6) ~ Delta z ~ p^(1/3)",
          "omega_star", "pressure", "frictionless", 1 / 3, Window(p_max=1e-4)),
    Claim("frictionless_omega_star_vs_z4", "frictionless omega*/p^(1/6) ~ z - 4",
          "omega_star", "delta_z", "frictionless", 1.0, Window(p_max=1e-4)),
    Claim("K/p^(1/3)", "K/p^(1/3) roughly constant (Fig. 4a)", "K/p^(1/3)", "pressure",
          "frictionless", 0.0, Window(p_max=1e-4)),
)
#: the z claim's window (beta fixed at 1/3, and free)
Z_WINDOW = Window(p_max=1e-3)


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
        Keys: ``n, mu, family, pressure, delta_z, z, z_err, G/K, G/K_err, G/K_energy,
        G/K_energy_err, K/p^(1/3), K/p^(1/3)_err, omega_star, omega_star_err, realizations,
        excluded`` (per quantity, the reason it is not usable).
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
        st["delta_z"], st["delta_z_err"] = _boot_mean(conv["delta_z"], rng) if len(conv) \
            else (math.nan, math.nan)
        st["z"], st["z_err"] = _boot_mean(conv["z"], rng) if len(conv) else (math.nan, math.nan)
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


def _fit_power(x, y, e):
    from .fits import fit_power_law

    return fit_power_law(x, y, e)


def evaluate(claim, states, window=None, n=None):
    """Fit one claim on the states of its family (of system size ``n``, if given).

    Returns
    -------
    dict
        ``claim, paper, expected, window, exponent, exponent_error, prefactor, prefactor_error,
        chi2, dof, n, verdict, states`` (the fitted states), ``left_out`` (state, reason),
        ``full_range`` (the same fit on every usable state of the family), ``local_slopes`` and
        ``ratio`` (y / x^expected) per state.
    """
    window = claim.window if window is None else window
    fam = [s for s in states if s["family"] == claim.family and (n is None or s["n"] == n)]
    usable, left_out = [], []
    for s in sorted(fam, key=lambda s: s[claim.x] if math.isfinite(s[claim.x]) else math.inf):
        label = {"n": s["n"], "mu": s["mu"], "pressure": s["pressure"]}
        why = s["excluded"].get(claim.y)
        x, y, e = s[claim.x], s[claim.y], s.get(claim.y + "_err", math.nan)
        if why is None and not (math.isfinite(x) and x > 0 and math.isfinite(y) and y > 0):
            why = f"{claim.y} or {claim.x} not positive and finite"
        if why is None and not (math.isfinite(e) and e > 0):
            why = f"no error of {claim.y} (fewer than 2 realizations)"
        if why is not None:
            left_out.append({**label, "reason": why})
            continue
        ex = s.get(claim.x + "_err", 0.0)
        usable.append((s, x, y, e, ex if math.isfinite(ex) else 0.0))
    inside = [u for u in usable if window.contains(u[0]["delta_z"], u[0]["pressure"])]
    left_out += [{"n": u[0]["n"], "mu": u[0]["mu"], "pressure": u[0]["pressure"],
                  "reason": f"outside the window ({window.describe()})"}
                 for u in usable if u not in inside]
    res = {"claim": claim.key, "paper": claim.paper, "y": claim.y, "x": claim.x,
           "family": claim.family, "expected": claim.expected, "window": window.to_dict(),
           "window_text": window.describe(), "n_system": n, "left_out": left_out,
           "states": [{"n": u[0]["n"], "mu": u[0]["mu"], "pressure": u[0]["pressure"], "x": u[1],
                       "y": u[2], "error": u[3], "x_error": u[4]} for u in inside]}
    res.update(_power_summary(inside, claim.expected))
    res["full_range"] = _power_summary(usable, claim.expected)
    res["local_slopes"] = local_slopes([u[1] for u in inside], [u[2] for u in inside],
                                       [u[3] for u in inside], [u[4] for u in inside])
    res["ratio"] = [{"x": u[1], "ratio": u[2] / u[1] ** claim.expected,
                     "error": u[3] / u[1] ** claim.expected} for u in inside]
    return res


def _power_summary(points, expected):
    """The weighted power-law fit of (state, x, y, y error, x error) points.  The errors of x
    (Delta z is a mean over realizations too) enter by the effective-variance method: the
    relative error of y is widened by beta * (x error / x), beta from a first fit."""
    out = {"exponent": None, "exponent_error": None, "prefactor": None, "prefactor_error": None,
           "chi2": None, "dof": None, "n": len(points)}
    if len(points) >= 2:
        try:
            x, y = [p[1] for p in points], [p[2] for p in points]
            fit = _fit_power(x, y, [p[3] for p in points])
            for _ in range(2):
                eff = [q[2] * math.hypot(q[3] / q[2], fit.exponent * q[4] / q[1]) for q in points]
                fit = _fit_power(x, y, eff)
            out.update(exponent=fit.exponent, exponent_error=fit.exponent_error,
                       prefactor=fit.prefactor, prefactor_error=fit.prefactor_error,
                       chi2=fit.chi2, dof=fit.dof)
        except (ValueError, RuntimeError) as e:
            out["error"] = str(e)
    out["verdict"] = verdict(out, expected)
    return out


def verdict(fit, expected):
    """``consistent`` / ``inconsistent`` / ``not resolved`` (module docstring)."""
    if fit["n"] < MIN_STATES or fit.get("exponent") is None:
        return "not resolved"
    err = fit["exponent_error"]
    if not (err is not None and math.isfinite(err)) or err > MAX_EXPONENT_ERROR:
        return "not resolved"
    return "consistent" if abs(fit["exponent"] - expected) <= 2 * err else "inconsistent"


def local_slopes(x, y, e, ex=None):
    """d ln y / d ln x between neighbouring states (sorted by x), with errors (of y, and of x
    times the slope when ``ex`` is given)."""
    ex = [0.0] * len(x) if ex is None else ex
    out = []
    for k in range(len(x) - 1):
        dl = math.log(x[k + 1]) - math.log(x[k])
        if dl == 0:
            continue
        slope = (math.log(y[k + 1]) - math.log(y[k])) / dl
        err = math.hypot(math.hypot(e[k] / y[k], e[k + 1] / y[k + 1]),
                         slope * math.hypot(ex[k] / x[k], ex[k + 1] / x[k + 1])) / abs(dl)
        out.append({"x": math.sqrt(x[k] * x[k + 1]), "slope": slope, "error": err})
    return out


def z_fits(states, window=Z_WINDOW, n=None):
    """Per mu, z = z_J + A p^(1/3) (beta fixed) and z = z_J + A p^beta (beta free) on the
    window's pressures; returns ``(fixed, free)``, dicts keyed by mu label."""
    from .fits import fit_offset_power_law

    fixed, free = {}, {}
    by_mu = {}
    for s in states:
        if n is not None and s["n"] != n:
            continue
        by_mu.setdefault(s["mu"], []).append(s)
    for mu, rows in by_mu.items():
        pts = [(s["pressure"], s["z"], s["z_err"]) for s in rows
               if math.isfinite(s["z"]) and window.contains(0.0, s["pressure"])]
        pts = [(p, z, e if math.isfinite(e) and e > 0 else 1e-3) for p, z, e in pts]
        left = [{"pressure": s["pressure"], "reason": f"outside the window ({window.describe()})"}
                for s in rows if not window.contains(0.0, s["pressure"])]
        base = {"window": window.to_dict(), "window_text": window.describe(), "n": len(pts),
                "left_out": left, "n_system": n}
        for beta, target in ((1 / 3, fixed), (None, free)):
            row = dict(base, beta_fixed=beta is not None)
            try:
                if len(pts) < (2 if beta is not None else 3):
                    raise ValueError(f"{len(pts)} pressures in the window")
                fit = fit_offset_power_law(*zip(*pts), exponent=beta)
                row.update(z_J=fit.offset, z_J_error=fit.offset_error, beta=fit.exponent,
                           beta_error=fit.exponent_error, A=fit.prefactor, chi2=fit.chi2,
                           dof=fit.dof)
                if beta is None:
                    row["verdict"] = verdict({"n": len(pts), "exponent": fit.exponent,
                                              "exponent_error": fit.exponent_error}, 1 / 3)
            except (ValueError, RuntimeError) as e:
                row.update(z_J=None, z_J_error=None, beta=beta, beta_error=None, error=str(e),
                           verdict="not resolved")
            target[mu] = row
    return fixed, free


def fit_claims(table, omega_table, delta_z_max=None, p_min=None, p_max=None, seed=0):
    """Every claim of :data:`CLAIMS` and the z fits, on a collected study's tables.

    ``delta_z_max``, ``p_min``, ``p_max`` override the default windows (where a claim has that
    bound, or for the p bounds of every claim).  The claims are fitted on the largest system
    size; with several (``n`` a list), on each as well, under ``by_n``.

    Raises
    ------
    ValueError
        If an override leaves fewer than :data:`MIN_STATES` states in every claim's window.
    """
    states = state_table(table, omega_table, seed)
    sizes = sorted({s["n"] for s in states if s["n"] is not None})
    top = sizes[-1] if sizes else None  # the headline numbers are those of the largest N
    out = {"n_system": top}
    for claim in CLAIMS:
        out[claim.key] = evaluate(claim, states, _window(claim.window, delta_z_max, p_min, p_max),
                                  top)
    zw = _window(Z_WINDOW, None, p_min, p_max)
    out["z"], out["z_beta_free"] = z_fits(states, zw, top)
    if len(sizes) > 1:
        out["by_n"] = {}
        for n in sizes:
            per = {c.key: evaluate(c, states, _window(c.window, delta_z_max, p_min, p_max), n)
                   for c in CLAIMS}
            per["z"], per["z_beta_free"] = z_fits(states, zw, n)
            out["by_n"][str(n)] = per
    if any(v is not None for v in (delta_z_max, p_min, p_max)) and \
            all(out[c.key]["n"] < MIN_STATES for c in CLAIMS):
        raise ValueError(f"the window (delta_z_max={delta_z_max}, p_min={p_min}, p_max={p_max}) "
                         f"leaves fewer than {MIN_STATES} states in every claim")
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
