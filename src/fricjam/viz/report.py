"""One self-contained HTML report of a collected study, for a physicist who reads it without the
code: the status of every state, the answer to each of the seed paper's claims in a section of
its own (the figure that tests it beside its local slopes, a caption with the verdict and its
reason, the asymptotic and the pure fits, the states left out counted per reason), the contact
number per mu, the finite-size trends, the paper's figures with captions, and the provenance."""

import base64
import html
import json
import re
import time
from collections import Counter
from pathlib import Path

from .._version import __version__
from ..analysis.claims import CLAIMS, SIGMAS, STATEMENTS, pm, summary, z_summary

_POWER = {c.key: c for c in CLAIMS}
_NAMES = {"delta_z": "Delta z", "delta_z_iso": "z - z_iso(N')", "pressure": "p",
          "omega_star": "omega*/p^(1/6)", "G/K": "G/K", "G/K_energy": "G/K (energy G)",
          "K/p^(1/3)": "K/p^(1/3)"}
#: a caption for each of the paper's figures
FIGURE_CAPTIONS = {
    "line_z": "z (markers, rattlers removed) against p per mu and preparation (filled: gentle, open "
              "squares: fast, open triangles: the default recipe), with the generalized "
              "isostaticity line 3 + n_m of the same packings (dotted).",
    "line_distance": "The distance from the line, z - 3 - n_m, against p, with the fits d0 + a p^(1/3) "
                     "(solid: gentle, dashed: the others); gentle packings that reach the line go "
                     "to 0 as p -> 0.",
    "n_m_mu": "Fully mobilized contacts per grain n_m (on the cap to 1e-6) against mu at the "
              "lowest pressure of each preparation.",
    "omega_line": "omega* (the study's collapse) against the distance from the isostatic line "
                  "of the study's treatment of fully mobilized contacts, per mu (squares: the "
                  "frictionless packings, z - 4); Henkes et al. (2010) find one line through 0 "
                  "for all mu when mobilized contacts slip.",
    "plateau_line": "The plateau ratio R (the DOS below 0.1 p^(1/6) over the DOS from there to "
                    "0.4 p^(1/6), zero modes left out) against the distance from the line, with the "
                    "fit R0 + b d; a plateau at the line is R0 >= 0.5 (dotted).",
    "n_m_rate": "Fully mobilized contacts per grain n_m at the lowest pressure against the "
                "gentle recipe's rate kappa (target overlaps per relaxation time of a contact), "
                "per mu; dotted: the default recipe's.",
    "fig1a": "z (rattlers removed) against p^(1/3) per mu, with z_J + A p^(1/3) on p <= 1e-3 "
             "(paper Fig. 1a).",
    "fig1b": "The DOS at mu = 0 per pressure, omega scaled by p^(1/6) (paper Fig. 1b).",
    "fig1c": "The DOS at mu = 0+, the frictionless packings with tangential springs (paper "
             "Fig. 1c).",
    "fig1d": "The DOS at an intermediate mu (paper Fig. 1d).",
    "fig1e": "The DOS at the largest mu (paper Fig. 1e).",
    "fig2a": "omega* against the upper edge of the overlap window: flat where the collapse does "
             "not depend on the window (paper Fig. 2a).",
    "fig2b": "The integrated DOS collapsed along the diagonal, I(x omega*) / omega* against x; "
             "the window [1, 3] shaded (paper Fig. 2b).",
    "fig3a": "omega*/p^(1/6) against p per frictional mu (paper Fig. 3a).",
    "fig3b": "z - 3 against p per frictional mu (paper Fig. 3b).",
    "fig3c": "omega*/p^(1/6) against Delta z = z - 3, the pure windowed fit dashed (paper "
             "Fig. 3c).",
    "fig3d": "The frictionless omega*/p^(1/6) against p.",
    "fig3e": "The frictionless omega*/p^(1/6) against z - 4.",
    "fig4a": "K/p^(1/3) (filled) and G/p^(1/3) (open: stress-strain and energy G) against p "
             "(paper Fig. 4a).",
    "fig4b": "G/K against Delta z, both conventions of G (paper Fig. 4b).",
    "forces": "P(f_n / <f_n>) of the network contacts per mu, at the lowest (solid) and highest "
              "(dashed) pressure.",
    "mobilization": "P(|f_t| / (mu f_n)) per finite mu: the peak at 1 is the fully mobilized "
                    "contacts.",
    "finite_size": "The asymptotic exponent of each claim against N.",
    "n_delta_z": "Each Delta z claim's ratio y / x^claimed against N Delta z, one marker per N "
                 "(Goodrich, Liu & Nagel 2012).",
}


def _e(text):
    return html.escape(str(text))


def _verdict(v):
    colour = {"consistent": "#2a7d2a", "inconsistent": "#b22222"}.get(v, "#777")
    return f"<b class='verdict' style='color:{colour}'>{_e(v)}</b>"


def _anchor(key):
    return "claim-" + re.sub(r"[^A-Za-z0-9]+", "-", key).strip("-")


def _image(figs, name):
    path = figs / f"{name}.png"
    if not path.exists():
        return None
    return f"<img alt='{_e(name)}' src='data:image/png;base64,{base64.b64encode(path.read_bytes()).decode()}'>"


def _reason_counts(rows):
    """States left out: a count per reason (state labels and numbers folded) and the details."""
    if not rows:
        return "<p>States left out: none.</p>"
    def kind(r):  # a collapse's reason names its state and numbers: fold them
        if "state '" not in r["reason"]:
            return r["reason"]
        text = re.sub(r"state '[^']*': ", "", r["reason"])
        return re.sub(r"\d[\d.e+-]*", "#", text)

    counts = Counter(kind(r) for r in rows)
    items = "".join(f"<li>{n} &times; {_e(k)}</li>" for k, n in counts.most_common())
    details = "".join(f"<li>N={_e(r.get('n'))}, mu={_e(r.get('mu'))}, "
                      f"p={r.get('pressure', r.get('pressure_target', float('nan'))):g}: "
                      f"{_e(r['reason'])}</li>" for r in rows)
    return (f"<p>States left out ({len(rows)}):</p><ul>{items}</ul>"
            f"<details><summary>which states</summary><ul>{details}</ul></details>")


def _caption(key, a, figure):
    statement = STATEMENTS[key][0]
    if key in _POWER:
        c = _POWER[key]
        what = (f"Left: {_NAMES.get(c.y, c.y)} against {_NAMES.get(c.x, c.x)} per mu "
                f"({a.get('window_text')}), with the asymptotic fit {a.get('form')} (solid) and "
                "the pure power law (dashed); right: the local slopes between neighbouring "
                "pressures, the claimed exponent dotted, the asymptotic fit's slope solid, their "
                "trend dashed.")
    elif key == "K/p^(1/3)":
        what = ("Left: K/p^(1/3) against p at mu = 0 with K0 + c p^(1/3); right: its local "
                "slopes against p.")
    elif key == "omega_star_0+":
        what = ("Left: omega*/p^(1/6) against p at mu = 0+, dotted half its value at the highest "
                "pressure; right: its local slopes against p (critical scaling would give 1/3).")
    elif key == "G/K_collapse":
        what = ("Left: G/K against Delta z per frictional mu with one common curve; right: each "
                "state's ratio to it (one at every Delta z if G/K depends on Delta z alone).")
    else:
        what = ("Left: z minus its reference against p with the fitted forms of z(p); right: the "
                "local slopes of z minus the reference.")
    return (f"{_e(what)} Paper {_e(figure)}: {_e(statement)}. Verdict: {_verdict(a['verdict'])}, "
            f"because {_e(a.get('reason', ''))}.")


def _details(key, a):
    """A small table of the numbers behind a claim's verdict."""
    rows = []
    if key in _POWER:
        pure, mc, tr = a.get("pure") or {}, a.get("model_comparison") or {}, a.get("slope_trend") or {}
        chi = (f"{a['chi2'] / a['dof']:.2f}" if a.get("dof") else "-")
        rows.append(("asymptotic (a)", a.get("form"), pm(a.get("exponent"), a.get("exponent_error")),
                     f"b = {pm(a.get('correction'), a.get('correction_error'))}, chi2/dof {chi}",
                     a["verdict"]))
        pchi = (f"{pure['chi2'] / pure['dof']:.2f}" if pure.get("dof") else "-")
        rows.append(("pure windowed (c)", "y = a x^s", pm(pure.get("exponent"), pure.get("exponent_error")),
                     f"chi2/dof {pchi}", pure.get("verdict", "")))
        rows.append(("local slopes (b)", "slope = s0 + t x^q",
                     pm(tr.get("s0"), tr.get("s0_error")), f"{tr.get('n', 0)} slopes; the "
                     f"smallest x: {pm((tr.get('smallest') or {}).get('slope'), (tr.get('smallest') or {}).get('error'))}",
                     "approaches the claim" if tr.get("approaches") else "diagnostic"))
        rows.append(("model comparison", "AICc", f"delta = {pm(mc.get('delta_aicc'), None, 1)}",
                     f"delta chi2 = {pm(mc.get('delta_chi2'), None, 1)}",
                     f"prefers {mc.get('prefers')}"))
    elif key == "K/p^(1/3)":
        pure = a.get("pure") or {}
        rows.append(("levels off", a.get("form"), f"K0 = {pm(a.get('K0'), a.get('K0_error'), 4)}",
                     f"lowest p: {pm(a.get('lowest'), None, 4)}", a["verdict"]))
        rows.append(("pure windowed", "K/p^(1/3) = a p^s", pm(pure.get("exponent"), pure.get("exponent_error")),
                     "", pure.get("verdict", "")))
    elif key == "G/K_collapse":
        amp = a.get("amplitudes") or {}
        rows.append(("one curve", a.get("form"), f"p = {pm(a.get('p_value'), None, 4)}",
                     f"delta chi2 = {pm(a.get('delta_chi2'), None, 1)}; amplitudes " +
                     ", ".join(f"mu={m}: {pm(v['amplitude'], v['error'])}" for m, v in amp.items()),
                     a["verdict"]))
    else:
        rows.append((key, a.get("form"), pm(a.get("value"), a.get("value_error"), 4),
                     f"claimed {a.get('expected', 0):.4g}", a["verdict"]))
    body = "".join("<tr>" + "".join(f"<td>{_e(v)}</td>" for v in r) + "</tr>" for r in rows)
    return ("<table><tr><th>answer</th><th>form</th><th>value</th><th>also</th><th>verdict</th>"
            f"</tr>{body}</table>")


def _claim_sections(fits, figs):
    from .claim_figures import figure_name

    out = []
    for key, (statement, figure) in STATEMENTS.items():
        a = fits.get(key)
        if a is None:
            continue
        img = _image(figs, figure_name(key))
        body = (f"<figure>{img}<figcaption>{_caption(key, a, figure)}</figcaption></figure>" if img
                else f"<p class='nofigure'>No states to draw. Verdict: {_verdict(a['verdict'])}, "
                     f"because {_e(a.get('reason', ''))}.</p>")
        out.append(f"<section class='claim' id='{_anchor(key)}'><h3>{_e(statement)} "
                   f"<small>({_e(figure)}; <code>{_e(key)}</code>)</small></h3>{body}"
                   f"{_details(key, a)}{_reason_counts(a.get('left_out'))}</section>")
    return "".join(out)


def _answers_table(fits):
    rows = "".join(
        f"<tr><td><a href='#{_anchor(r['key'])}'>{_e(r['statement'])}</a></td>"
        f"<td>{_e(r['figure'])}</td><td>{_e(r['window'])}</td><td>{_e(r['result'])}</td>"
        f"<td>{_e(r['claimed'])}</td><td>{_verdict(r['verdict'])}</td><td>{_e(r['pure'])}</td>"
        f"</tr>" for r in summary(fits))
    return ("<table><tr><th>claim</th><th>paper</th><th>window</th><th>asymptotic answer</th>"
            f"<th>claimed</th><th>verdict</th><th>pure windowed fit</th></tr>{rows}</table>")


def _z_table(fits):
    rows = "".join(f"<tr><td>{_e(r['mu'])}</td><td>{_e(r['window'])}</td><td>{_e(r['z_J'])}</td>"
                   f"<td>{_e(r['free'])}</td><td>{_e(r['iso'])}</td><td>{_e(r['prefers'])}</td></tr>"
                   for r in z_summary(fits))
    return ("<table><tr><th>mu</th><th>window</th><th>z_J (beta = 1/3)</th>"
            "<th>z_J and beta free</th><th>z_iso(N') fixed</th><th>AICc prefers</th></tr>"
            f"{rows}</table>")


def _status_table(t, study):
    """Packings per state (mu x p, per N): ok, and each other status with its count."""
    out = []
    for n in sorted(int(v) for v in t["n"].unique()):
        head = "".join(f"<th>p = {p:g}</th>" for p in study["pressure"])
        rows = []
        for mu in study["mu"]:
            cells = []
            for p in study["pressure"]:
                sel = t[(t["n"] == n) & (t["mu"] == mu) & (t["pressure_target"] == p)]
                counts = sel["status"].value_counts().to_dict()
                text = ", ".join(f"{c} {s}" for s, c in sorted(counts.items(), key=lambda x: x[0] != "ok"))
                cells.append(f"<td>{_e(text or '-')}</td>")
            rows.append(f"<tr><td>mu = {_e(mu)}</td>{''.join(cells)}</tr>")
        out.append(f"<table><caption>N = {n}</caption><tr><th></th>{head}</tr>{''.join(rows)}</table>")
    return "".join(out)


def _captioned(figs, names):
    """The drawn figures among ``names``, each with its caption."""
    return "".join(f"<figure>{img}<figcaption>{_e(FIGURE_CAPTIONS[n])}</figcaption></figure>"
                   for n in names if (img := _image(figs, n)))


def _finite_size(fits, figs):
    from .tables import finite_size_rows

    sizes, rows = finite_size_rows(fits)
    if not rows:
        return ""
    head = "".join(f"<th>N = {n}</th>" for n in sizes)
    body = "".join(f"<tr><td>{_e(key)}</td>" + "".join(
        f"<td>{_e(a)}<br><small>{_e(v)}</small></td>" for a, v in answers) +
        f"<td>{_e(trend)}</td></tr>" for key, answers, trend in rows)
    imgs = _captioned(figs, ("finite_size", "n_delta_z"))
    return (f"<h2>Finite size</h2><p>The asymptotic answer of each claim at each N, and its "
            f"trend: a straight line in ln N, 'none' where its slope is within {SIGMAS:g} sigma "
            f"of 0.</p><table><tr><th>claim</th>{head}<th>d s / d ln N</th></tr>{body}"
            f"</table>{imgs}")


def _isostaticity(fits, figs):
    """The generalized isostaticity section: the state table, the verdicts, the figures."""
    iso = fits.get("isostaticity")
    if not iso or not iso["states"]:
        return ""
    states = "".join(
        f"<tr><td>{_e(s['preparation'])}</td><td>{_e(s['mu'])}</td><td>{s['pressure_target']:g}</td>"
        f"<td>{s['packings']}</td><td>{pm(s['z'], s['z_error'], 4)}</td>"
        f"<td>{pm(s['n_m'], s['n_m_error'], 4)}</td><td>{pm(s['distance'], s['distance_error'], 4)}</td>"
        f"<td>{pm(s['spread'], None)}</td></tr>" for s in iso["states"])
    fits_rows = "".join(
        f"<tr><td>{_e(f['preparation'])}</td><td>{_e(f['mu'])}</td><td>{_e(f['claim'])}</td>"
        f"<td>{pm(f['fit']['d0'], f['fit']['d0_error'], 4)}</td><td>{_verdict(f['verdict'])}</td></tr>"
        for f in iso["fits"])
    mob = "".join(
        f"<tr><td>{_e(m['preparation'])}</td><td>{_e(m['mu'])}</td><td>{m['pressure_target']:g}</td>"
        f"<td>{m['gentle_n_m']:.4f}</td><td>{m['n_m']:.4f}</td>"
        f"<td>{pm(m['difference'], m['error'], 4)}</td><td>{_verdict(m['verdict'])}</td></tr>"
        for m in iso["mobilized"])
    imgs = _captioned(figs, ("line_z", "line_distance", "n_m_mu", "n_m_rate"))
    r = iso["rules"]
    return (f"<h2>The generalized isostaticity line</h2><p>Fully mobilized contacts (on the Coulomb "
            f"cap to 1e-6) count one constraint each: the line is z = 3 + n_m (Shundyak, van Hecke "
            f"&amp; van Saarloos, PRE 75, 010301(R) (2007)).  Per mu, {_e(r['form'])} over p &lt;= "
            f"{r['p_max']:g}: gentle packings approach the line when d0 is within 3 sigma of 0 "
            f"(sigma &lt;= {r['resolution']:g}), the others stay away when d0 &gt; 3 sigma "
            f"(<code>fricjam.analysis.isostaticity</code>, fixed before the data).  Spread: the median "
            f"relative change of n_m between mobilization tolerances 1e-6 and 1e-2.</p>"
            f"<table><tr><th>preparation</th><th>mu</th><th>p</th><th>packings</th><th>z</th>"
            f"<th>n_m</th><th>z - 3 - n_m</th><th>spread</th></tr>{states}</table>"
            f"<table><tr><th>preparation</th><th>mu</th><th>claim</th><th>d0</th><th>verdict</th></tr>"
            f"{fits_rows}</table>"
            + (f"<table><caption>gentle packings have more mobilized contacts (lowest common "
               f"pressure)</caption><tr><th>against</th><th>mu</th><th>p</th><th>gentle n_m</th>"
               f"<th>n_m</th><th>difference</th><th>verdict</th></tr>{mob}</table>" if mob else "")
            + imgs)


def _generalized(fits):
    """The claims against the generalized isostaticity line (a slip or held analysis)."""
    g = fits.get("generalized_line")
    if not g:
        return ""
    return ("<h2>The claims against the generalized isostaticity line</h2><p>The same rules with "
            "Delta z = z - 3 - n_m (fully mobilized contacts slip or are held: Henkes, van Hecke "
            "&amp; van Saarloos, EPL 90, 14003 (2010), omega* linear in the distance from the "
            f"line).</p>{_answers_table(g)}")


def _spectrum_near_line(fits, figs):
    """The plateau and the mu -> 0 limit (:func:`fricjam.analysis.isostaticity.spectrum_claims`)."""
    near = fits.get("spectrum_near_line")
    if not near or not near["states"]:
        return ""
    pl, lim, r = near["plateau"], near["mu_zero_limit"], near["rules"]
    comparisons = "".join(
        f"<tr><td>{c['pressure_target']:g}</td><td>{_e(c['quantity'])}</td>"
        f"<td>{pm(c['value'], None, 4)}</td><td>{pm(c['frictionless'], None, 4)}</td>"
        f"<td>{pm(c['difference'], c['error'], 4)}</td><td>{_e(c['outcome'])}</td></tr>"
        for c in lim["comparisons"])
    imgs = _captioned(figs, ("omega_line", "plateau_line"))
    plateau = ("" if pl["R0"] is None else
               f"<p>Plateau (fully mobilized contacts: {_e(near['mobilized'])}): R = R0 + b d over "
               f"{pl['states']} states, R0 = {pm(pl['R0'], pl['R0_error'], 3)}, b = "
               f"{pm(pl['b'], pl['b_error'], 3)} (R grows toward the line: {_verdict(pl['trend'])}); "
               f"a plateau at the line needs R0 &gt;= {pl['level']:g} at 2 sigma: "
               f"{_verdict(pl['verdict'])}.</p>")
    limit = ("" if not comparisons else
             f"<table><caption>mu = {_e(lim['mu'])} against the frictionless packings: the limit "
             f"is {_e(lim['claim'])} under {_e(near['mobilized'])}: {_verdict(lim['verdict'])}"
             f"</caption><tr><th>p</th><th>quantity</th><th>mu = {_e(lim['mu'])}</th><th>mu = 0</th>"
             f"<th>difference</th><th>outcome</th></tr>{comparisons}</table>")
    return (f"<h2>The spectrum near the line</h2><p>Henkes, van Hecke &amp; van Saarloos, EPL 90, "
            f"14003 (2010): a plateau in the DOS as the line is approached, and a smooth mu -&gt; 0 "
            f"limit when fully mobilized contacts slip (singular when they stick).  R: the DOS "
            f"below {r['omega_low']:g} p^(1/6) over that from there to {r['plateau_band']:g} "
            f"p^(1/6); the rules are those of <code>fricjam.analysis.isostaticity</code>, fixed "
            f"before the spectra were looked at.</p>{plateau}{limit}{imgs}")


def _kpm_check(fits):
    rows = fits.get("kpm_check") or []
    if not rows:
        return ""
    body = "".join(f"<tr><td>{r['n']}</td><td>{_e(r['mu'])}</td><td>{r['pressure_target']:g}</td>"
                   f"<td>{pm(r['kpm'], r['kpm_error'], 4)}</td>"
                   f"<td>{pm(r['exact'], r['exact_error'], 4)}</td>"
                   f"<td>{pm(r['difference_sigmas'], None, 2)}</td></tr>" for r in rows)
    return ("<h3>omega* from the KPM integrated DOS against the exact modes</h3><p>The same "
            "packings, each collapse against the KPM collapse's reference state at its omega* "
            "(the exact modes stop at 5 omega*, below a crossover fit's range); errors of the "
            "ratios to it, the difference in units of the two combined.</p><table><tr><th>N</th>"
            "<th>mu</th><th>p</th><th>KPM</th><th>exact (sliced)</th><th>difference / sigma</th>"
            f"</tr>{body}</table>")


def write_report(results, path=None):
    """Write ``report.html`` (default in the study directory); returns its path."""
    from ..core.store import atomic_write
    from ..studies.results import StudyResults, load_results
    from .figures import FIGURES, make_figures

    res = results if isinstance(results, StudyResults) else load_results(results)
    path = Path(path) if path else res.root / "report.html"
    figs = res.root / "figures"
    written = make_figures(res, formats=("png",))  # always from the current collected results
    fits, t = res.fits, res.table
    drawn = {p.stem for p in written if p.suffix == ".png"}
    gallery = "".join(f"<figure>{_image(figs, n)}<figcaption>{_e(FIGURE_CAPTIONS[n])}</figcaption>"
                      f"</figure>" for n in FIGURES if n in drawn)
    pictures = "".join(f"<figure>{_image(figs, n)}<figcaption>"
                       f"{'the lowest non-zero mode' if n == 'mode' else n.replace('packing_', '')}"
                       f"</figcaption></figure>" for n in sorted(drawn)
                       if n.startswith("packing_") or n == "mode")
    sizes = sorted(int(n) for n in t["n"].unique())
    page = f"""<!doctype html><html lang="en"><head><meta charset="utf-8">
<title>fricjam study {_e(res.study['name'])}</title>
<style>body{{font-family:sans-serif;max-width:1250px;margin:2em auto;color:#222;line-height:1.35}}
table{{border-collapse:collapse;margin:0.8em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;font-size:88%;vertical-align:top}}
caption{{text-align:left;font-weight:bold}}section.claim{{border-top:1px solid #bbb;margin-top:1.5em}}
figure{{display:inline-block;margin:6px;max-width:100%}}section.claim figure{{display:block;margin:0}}
section.claim img{{width:860px;max-width:100%}}.gallery figure{{width:380px}}.gallery img{{width:100%}}
figcaption{{font-size:90%}}pre{{background:#f6f6f6;padding:8px;font-size:80%;overflow-x:auto}}</style></head><body>
<h1>fricjam study "{_e(res.study['name'])}"</h1>
<p>{len(t)} packings of N = {', '.join(map(str, sizes))}, mu in {_e(', '.join(res.study['mu']))},
p in {', '.join(f'{p:g}' for p in res.study['pressure'])}.  Claims of Somfai, van Hecke, Ellenbroek,
Shundyak &amp; van Saarloos, PRE 75, 020301(R) (2007), answered on N = {fits.get('n_system')}.</p>
<h2>Status</h2><p>Packings per state: ok, not converged (missed the criteria within the step
budget) and floppy (no moduli: their spectra enter the DOS and omega*, not the moduli); packings
that did not converge are left out of every fit.</p>{_status_table(t, res.study)}
<h2>The answers</h2>
<p>Each scaling claim is judged by the leading exponent of a fit with one analytic correction (the
asymptotic answer); the pure power law on the same window is shown beside it.  A statistic is
<i>consistent</i> within {SIGMAS:g} standard errors of the claim (errors scaled by sqrt(chi2/dof)
where it exceeds 1); the forms, windows and rules are those of <code>fricjam.analysis.claims</code>,
fixed before the data.</p>{_answers_table(fits)}
{_claim_sections(fits, figs)}
<h2>Contact number per mu</h2>{_z_table(fits)}
{_finite_size(fits, figs)}
{_isostaticity(fits, figs)}{_generalized(fits)}{_spectrum_near_line(fits, figs)}
<h2>The omega* collapse</h2>{_reason_counts(fits.get('left_out'))}{_kpm_check(fits)}
<h2>The paper's figures</h2><div class="gallery">{gallery}</div>
<h2>Packings at the lowest pressure</h2>
<p>Grains to scale, force-bearing contacts of width f_n / &lt;f_n&gt;, fully mobilized contacts in
red, rattlers open; and the lowest non-zero mode of one of them (arrows: translations, colour:
rotations).</p><div class="gallery">{pictures}</div>
<h2>Provenance</h2>
<p>report by fricjam {__version__}; packings analysed by fricjam
{_e(', '.join(sorted(set(map(str, t['version'])))))}; written {time.strftime('%Y-%m-%d %H:%M:%S %Z')};
total task runtime {t['runtime'].sum():.1f} s (sum over tasks).</p>
<pre>{_e(json.dumps(res.study, indent=1))}</pre>
</body></html>"""
    with atomic_write(path) as tmp:
        tmp.write_text(page)
    return path
