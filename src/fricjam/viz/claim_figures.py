"""One figure per claim of :mod:`fricjam.analysis.claims`: the data that test it beside their
local slopes, from a collected study's stored answers.

Each figure has two panels.  Left, the data of the claim's states (one colour per mu, errors from
the bootstrap over packings), the asymptotic fit (solid) and the pure windowed fit (dashed) over
the states they were fitted on.  Right, the diagnostic: the local slopes d ln y / d ln x between
neighbouring pressures of each mu with their errors, the claimed exponent (dotted), the
asymptotic fit's own local slope (solid) and the slopes' straight-line trend (dashed).  For the
collapse test the right panel holds each state's ratio to the common curve instead, and for the
finite-limit claim the local slopes of omega* against p.  Legends sit outside the axes.

``finite_size`` (the asymptotic exponents against N) and ``n_delta_z`` (each claim's ratio
y / x^claimed against N Delta z, the variable of Goodrich, Liu & Nagel, PRL 109, 095704 (2012))
are drawn only for studies with more than one N.
"""

import re

import numpy as np

from ..analysis.claims import CLAIMS, STATEMENTS
from ..analysis.fits import corrected_power, corrected_slope

_COLORS = ["#1b5e9e", "#d9541e", "#2a9d55", "#8e44ad", "#c0392b", "#7f8c8d", "#b8860b",
           "#16a085", "#34495e", "#e67e22"]
_POWER = {c.key: c for c in CLAIMS}
_LABELS = {"delta_z": r"$\Delta z$", "delta_z_iso": r"$z - z_{\rm iso}(N')$", "pressure": "$p$",
           "omega_star": r"$\omega^* / p^{1/6}$", "G/K": "$G/K$", "G/K_energy": "$G/K$ (energy G)",
           "K/p^(1/3)": r"$K / p^{1/3}$"}


#: claims drawn in another claim's figure (both z verdicts at mu = 0 test one z(p))
SHARED = {"z_beta_frictionless": "z_J_frictionless"}


def figure_name(key):
    """The file stem of a claim's figure: ``claim_`` and the key of the figure it is drawn in,
    every run of other characters than letters and digits made one underscore."""
    return "claim_" + re.sub(r"[^A-Za-z0-9]+", "_", SHARED.get(key, key)).strip("_")


def _colour(study, mu):
    mus = list(study["mu"])
    return _COLORS[mus.index(mu) % len(_COLORS)] if mu in mus else "0.3"


def _panels():
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.6, 3.3), layout="constrained")
    return fig, fig.subplots(1, 2)


def _legend(ax):
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    log_ticks(ax)


def log_ticks(ax):
    """Readable log axes over a decade or two: ticks at 1, 2 and 5 times the powers of ten,
    labelled as plain numbers, no labels on the minor ticks (which would overlap)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
        if scale != "log":
            continue
        lo, hi = sorted(abs(v) for v in (ax.get_xlim() if axis is ax.xaxis else ax.get_ylim()))
        if lo > 0 and hi / lo < 300:
            axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            axis.set_minor_formatter(NullFormatter())


def _states_by_mu(answer):
    out = {}
    for s in answer.get("states") or []:
        out.setdefault(s["mu"], []).append(s)
    return out


def _data(ax, study, answer, ylabel=None):
    for mu, rows in _states_by_mu(answer).items():
        rows = sorted(rows, key=lambda r: r["x"])
        ax.errorbar([r["x"] for r in rows], [r["y"] for r in rows],
                    yerr=[r["error"] for r in rows],
                    xerr=[r.get("x_error", 0.0) for r in rows], fmt="o", ms=4,
                    color=_colour(study, mu), label=f"mu = {mu}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(_LABELS.get(answer["x"], answer["x"]))
    ax.set_ylabel(ylabel or _LABELS.get(answer["y"], answer["y"]))


def _span(answer):
    xs = [s["x"] for s in answer.get("states") or []]
    return np.geomspace(min(xs), max(xs), 60) if xs else None


def _slopes(ax, study, answer, expected, xlabel):
    for mu in dict.fromkeys(r["mu"] for r in answer.get("local_slopes") or []):
        rows = [r for r in answer["local_slopes"] if r["mu"] == mu]
        ax.errorbar([r["x"] for r in rows], [r["slope"] for r in rows],
                    yerr=[r["error"] for r in rows], fmt="s", ms=3.5, mfc="none",
                    color=_colour(study, mu), label=f"mu = {mu}")
    if expected is not None:
        ax.axhline(expected, color="0.2", lw=0.8, ls=":", label=f"claimed {expected:.3g}")
    ax.set_xscale("log")
    ax.set_xlabel(xlabel + " (mid-point of neighbouring pressures)")
    ax.set_ylabel(r"local slope $d\ln y / d\ln x$")


def power_claim(res, answer, fig=None):
    """A power-law claim: its states with the asymptotic and pure fits, and the local slopes."""
    claim = _POWER[answer["claim"]]
    fig, (left, right) = _panels() if fig is None else fig
    _data(left, res.study, answer)
    x = _span(answer)
    if x is not None and answer.get("exponent") is not None:
        y = corrected_power(x, answer["prefactor"], answer["exponent"], answer["correction"],
                            claim.correction)
        left.plot(x, y, "-", color="k", lw=1.2,
                  label=f"asymptotic: s = {answer['exponent']:.3f}")
    pure = answer.get("pure") or {}
    if x is not None and pure.get("exponent") is not None:
        left.plot(x, pure["prefactor"] * x ** pure["exponent"], "--", color="0.5", lw=1,
                  label=f"pure: s = {pure['exponent']:.3f}")
    _legend(left)
    _slopes(right, res.study, answer, claim.expected, _LABELS.get(answer["x"], answer["x"]))
    if x is not None and answer.get("exponent") is not None:
        right.plot(x, corrected_slope(x, answer["exponent"], answer["correction"],
                                      claim.correction), "-", color="k", lw=1.2,
                   label="asymptotic fit's slope")
    trend = answer.get("slope_trend") or {}
    if x is not None and trend.get("s0") is not None:
        right.plot(x, trend["s0"] + trend["t"] * x**claim.correction, "--", color="0.5", lw=1,
                   label=f"trend, {trend['s0']:.2f} at x -> 0")
    _legend(right)
    return fig


def level_claim(res, answer):
    """K/p^(1/3) against p with K0 + c p^(1/3), and its local slopes."""
    fig, (left, right) = _panels()
    _data(left, res.study, answer, r"$K / p^{1/3}$")
    left.set_yscale("linear")
    x = _span(answer)
    if x is not None and answer.get("K0") is not None:
        left.plot(x, answer["K0"] + answer["c"] * x ** (1 / 3), "-", color="k", lw=1.2,
                  label=r"$K_0 + c\,p^{1/3}$")
        left.axhline(answer["K0"], color="k", lw=0.8, ls=":", label=f"K0 = {answer['K0']:.4f}")
    _legend(left)
    _slopes(right, res.study, answer, 0.0, "$p$")
    _legend(right)
    return fig


def finite_claim(res, answer):
    """omega* at mu = 0+ against p, with half its value at the highest pressure, and its local
    slopes against p."""
    fig, (left, right) = _panels()
    _data(left, res.study, answer)
    states = answer.get("states") or []
    if states:
        top = max(states, key=lambda s: s["x"])
        left.axhline(0.5 * top["y"], color="k", lw=0.8, ls=":",
                     label="half of omega* at the highest p")
    _legend(left)
    _slopes(right, res.study, answer, None, "$p$")
    right.axhline(1 / 3, color="0.5", lw=0.8, ls="--", label="critical: 1/3")
    right.axhline(0.0, color="0.2", lw=0.8, ls=":", label="finite: 0")
    _legend(right)
    return fig


def collapse_claim(res, answer):
    """G/K against Delta z per mu with the common curve, and each state's ratio to it."""
    fig, (left, right) = _panels()
    _data(left, res.study, answer)
    if answer.get("curve"):  # the common curve the test fitted, ln y quadratic in ln x

        def curve(x):
            u = np.log(x)
            return np.exp(answer["curve"][0] + answer["curve"][1] * u + answer["curve"][2] * u * u)

        x = _span(answer)
        left.plot(x, curve(x), "-", color="k", lw=1.2, label="one curve for all mu")
        for mu, rows in _states_by_mu(answer).items():
            r = [s["y"] / float(curve(s["x"])) for s in rows]
            right.errorbar([s["x"] for s in rows], r,
                           yerr=[s["error"] / s["y"] * q for s, q in zip(rows, r)], fmt="o",
                           ms=4, color=_colour(res.study, mu), label=f"mu = {mu}")
        right.axhline(1.0, color="0.2", lw=0.8, ls=":")
    right.set_xscale("log")
    right.set_xlabel(r"$\Delta z$")
    right.set_ylabel("G/K / common curve")
    _legend(left)
    _legend(right)
    return fig


def _z_states(res, mu):
    t = res.table
    n = res.fits.get("n_system")
    t = t[(t["mu"] == mu) & t["converged"].astype(bool)]
    if n is not None and "n" in t:
        t = t[t["n"] == n]
    g = t.groupby("pressure_target")["z"]
    return g.mean(), g.sem()


def z_claim(res, answer):
    """z - z_ref against p (z_ref = z_iso(N') at mu = 0, 3 at the largest mu) with the fits of
    its z forms, and the local slopes of z - z_ref."""
    fig, (left, right) = _panels()
    mu = answer.get("mu")
    entry = (res.fits.get("z") or {}).get(mu) if mu is not None else None
    if entry is None:
        return None
    ref = entry.get("z_iso", 4.0) if mu == "0" else 3.0
    mean, sem = _z_states(res, mu)
    p = mean.index.values
    y = mean.values - ref
    keep = y > 0
    c = _colour(res.study, mu)
    left.errorbar(p[keep], y[keep], yerr=sem.values[keep], fmt="o", ms=4, color=c,
                  label=f"mu = {mu}")
    pp = np.geomspace(p.min(), min(p.max(), entry["window"]["p_max"] or np.inf), 60)
    for form, style, label in (("beta_fixed", "-", "z_J + A p^(1/3)"),
                               ("beta_free", "--", "z_J + A p^beta"),
                               ("iso_fixed", "-.", "z_iso + A p^beta")):
        f = entry.get(form)
        if f and f.get("z_J") is not None:
            left.plot(pp, f["z_J"] + f["A"] * pp ** f["beta"] - ref, style, color="k", lw=1,
                      label=f"{label}: z_J = {f['z_J']:.4f}, beta = {f['beta']:.3f}")
    left.set_xscale("log")
    left.set_yscale("log")
    left.set_xlabel("$p$")
    left.set_ylabel(f"$z - {ref:.4g}$")
    _legend(left)
    from ..analysis.claims import local_slopes

    if keep.sum() > 1:
        rows = local_slopes(p[keep], y[keep], np.nan_to_num(sem.values[keep], nan=1e-3))
        right.errorbar([r["x"] for r in rows], [r["slope"] for r in rows],
                       yerr=[r["error"] for r in rows], fmt="s", ms=3.5, mfc="none", color=c,
                       label=f"mu = {mu}")
    right.axhline(1 / 3, color="0.2", lw=0.8, ls=":", label="claimed 1/3")
    right.set_xscale("log")
    right.set_xlabel("$p$ (mid-point of neighbouring pressures)")
    right.set_ylabel(rf"local slope of $z - {ref:.4g}$")
    _legend(right)
    return fig


def claim_figure(res, key):
    """The figure of one claim (module docstring), or None where the study has nothing to show
    for it."""
    answer = res.fits.get(key)
    if answer is None:
        return None
    if key in _POWER:
        return power_claim(res, answer) if answer.get("states") else None
    if not answer.get("states") and key in ("K/p^(1/3)", "omega_star_0+", "G/K_collapse"):
        return None
    return {"K/p^(1/3)": level_claim, "omega_star_0+": finite_claim,
            "G/K_collapse": collapse_claim}.get(key, z_claim)(res, answer)


def finite_size(res):
    """The asymptotic exponent of each power-law claim against N (None with one N)."""
    trends = res.fits.get("finite_size")
    if not trends or not any(r["exponent"] is not None for t in trends.values()
                             for r in t["sizes"]):
        return None
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    fig = Figure(figsize=(6.4, 3.3), layout="constrained")
    ax = fig.add_subplot()
    sizes = sorted({r["n"] for t in trends.values() for r in t["sizes"]})
    for k, key in enumerate(STATEMENTS):
        t = trends.get(key)
        if not t:
            continue
        rows = [r for r in t["sizes"] if r["exponent"] is not None]
        if rows:
            ax.errorbar([r["n"] for r in rows], [r["exponent"] for r in rows],
                        yerr=[r["exponent_error"] or 0 for r in rows], fmt="o-",
                        color=_COLORS[k % len(_COLORS)], label=key)
    ax.set_xscale("log")
    ax.set_xticks(sizes, [str(n) for n in sizes])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("$N$")
    ax.set_ylabel("asymptotic exponent")
    _legend(ax)
    return fig


def n_delta_z(res):
    """y / x^claimed of the Delta z claims against N Delta z, one marker per N (None with one
    N)."""
    by_n = res.fits.get("by_n")
    keys = [c.key for c in CLAIMS if c.x.startswith("delta_z")]
    if not by_n or not any(f[k].get("ratio") for f in by_n.values() for k in keys):
        return None
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.3 * len(keys) + 1.5, 3.3), layout="constrained")
    axes = fig.subplots(1, len(keys))
    markers = "os^Dv<>"
    for ax, key in zip(axes, keys):
        for j, n in enumerate(sorted(by_n, key=int)):
            for mu, rows in _states_by_mu({"states": by_n[n][key].get("ratio") or []}).items():
                ax.errorbar([int(n) * r["x"] for r in rows], [r["ratio"] for r in rows],
                            yerr=[r["error"] for r in rows], fmt=markers[j % len(markers)],
                            ms=4, mfc="none", color=_colour(res.study, mu),
                            label=f"N = {n}, mu = {mu}")
        claim = _POWER[key]
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"$N\,\Delta z$")
        power = "" if claim.expected == 1 else f"^{{{claim.expected:g}}}"
        x = _LABELS.get(claim.x, claim.x).strip("$")
        ax.set_ylabel(f"{_LABELS.get(claim.y, claim.y)} / ${x}{power}$")
        ax.set_title(key, fontsize=8)
        log_ticks(ax)
    # one legend for every panel (each N and mu once), outside the axes
    handles = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="outside right upper", fontsize=8)
    return fig
