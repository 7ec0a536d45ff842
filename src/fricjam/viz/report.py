"""One self-contained HTML report of a collected study: the seed paper's claims tested where the
paper makes them (window, exponent, chi^2/dof, verdict, the full-range number beside it and the
states left out), every figure, and the provenance."""

import base64
import html
import json
import time
from pathlib import Path

from .._version import __version__
from ..analysis.claims import CLAIMS, MAX_EXPONENT_ERROR, MIN_STATES


def _pm(value, error, digits=3):
    if value is None:
        return "&ndash;"
    if error is None:
        return f"{value:.{digits}f}"
    return f"{value:.{digits}f} &plusmn; {error:.{digits}f}"


def _chi2(fit):
    if fit.get("chi2") is None or not fit.get("dof"):
        return "&ndash;"
    return f"{fit['chi2'] / fit['dof']:.2f}"


def _verdict(v):
    colour = {"consistent": "#2a7d2a", "inconsistent": "#b22222"}.get(v, "#777")
    return f"<b style='color:{colour}'>{html.escape(v)}</b>"


def _left(fit):
    rows = fit.get("left_out") or []
    if not rows:
        return "none"
    return "<br>".join(html.escape(f"mu={r.get('mu')}, p={r.get('pressure', float('nan')):g}: "
                                   f"{r['reason']}") for r in rows)


def _claim_rows(fits):
    out = []
    for c in CLAIMS:
        f = fits.get(c.key) or {}
        full = f.get("full_range") or {}
        out.append(
            f"<tr><td>{html.escape(c.paper)}<br><small>{html.escape(c.key)}</small></td>"
            f"<td>{c.expected:g}</td><td>{html.escape(f.get('window_text', ''))}</td>"
            f"<td>{_pm(f.get('exponent'), f.get('exponent_error'))}</td><td>{_chi2(f)}</td>"
            f"<td>{f.get('n', 0)}</td><td>{_verdict(f.get('verdict', 'not resolved'))}</td>"
            f"<td>{_pm(full.get('exponent'), full.get('exponent_error'))} "
            f"({full.get('n', 0)} states, {html.escape(full.get('verdict', ''))})</td>"
            f"<td><small>{_left(f)}</small></td></tr>")
    return "".join(out)


def _z_rows(fits, mus):
    out = []
    for mu in mus:
        a, b = (fits.get("z") or {}).get(mu, {}), (fits.get("z_beta_free") or {}).get(mu, {})
        out.append(
            f"<tr><td>{html.escape(mu)}</td><td>{html.escape(a.get('window_text', ''))}</td>"
            f"<td>{_pm(a.get('z_J'), a.get('z_J_error'))}</td><td>{_chi2(a)}</td>"
            f"<td>{_pm(b.get('z_J'), b.get('z_J_error'))}</td>"
            f"<td>{_pm(b.get('beta'), b.get('beta_error'))}</td><td>{_chi2(b)}</td>"
            f"<td>{_verdict(b.get('verdict', 'not resolved'))}</td></tr>")
    return "".join(out)


def _finite_size(fits):
    by_n = fits.get("by_n") or {}
    if not by_n:
        return ""
    sizes = sorted(by_n, key=int)
    head = "".join(f"<th>N = {n}</th>" for n in sizes)
    rows = "".join(
        f"<tr><td>{html.escape(c.key)}</td>" + "".join(
            f"<td>{_pm(by_n[n][c.key].get('exponent'), by_n[n][c.key].get('exponent_error'))}"
            f"<br><small>{html.escape(by_n[n][c.key].get('verdict', ''))}</small></td>"
            for n in sizes) + "</tr>" for c in CLAIMS)
    return (f"<h3>Windowed exponents against the system size</h3><table><tr><th>claim</th>{head}"
            f"</tr>{rows}</table>")


def write_report(results, path=None):
    """Write ``report.html`` (default in the study directory); returns its path."""
    from ..core.store import atomic_write
    from ..studies.results import StudyResults, load_results
    from .figures import FIGURES, make_figures

    res = results if isinstance(results, StudyResults) else load_results(results)
    path = Path(path) if path else res.root / "report.html"
    figs = res.root / "figures"
    written = make_figures(res)  # always from the current collected results
    fits, t = res.fits, res.table

    def figure(name, caption=None):
        data = base64.b64encode((figs / f"{name}.png").read_bytes()).decode()
        return (f"<figure><img src='data:image/png;base64,{data}'><figcaption>"
                f"{html.escape(caption or name)}</figcaption></figure>")

    images = "".join(figure(n) for n in FIGURES)
    drawn = [p.stem for p in written if p.stem.startswith("packing_") or p.stem == "mode"]
    pictures = "".join(figure(n, "lowest mode" if n == "mode" else n.replace("packing_", ""))
                       for n in drawn)
    status = t["status"].value_counts().to_dict()
    left = fits.get("left_out", [])
    left_html = "".join(f"<li>N={x.get('n')}, mu={html.escape(str(x['mu']))}, "
                        f"p={x['pressure_target']:g}: {html.escape(x['reason'])}</li>"
                        for x in left) or "<li>none</li>"
    sizes = sorted(int(n) for n in t["n"].unique())
    page = f"""<!doctype html><html><head><meta charset="utf-8">
<title>fricjam study {html.escape(res.study['name'])}</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:2em auto;color:#222}}
table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;font-size:88%;vertical-align:top}}
figure{{display:inline-block;margin:6px;width:340px}}img{{width:100%}}figcaption{{text-align:center}}
pre{{background:#f6f6f6;padding:8px;font-size:80%;overflow-x:auto}}</style></head><body>
<h1>fricjam study "{html.escape(res.study['name'])}"</h1>
<p>{len(t)} packings of N = {', '.join(map(str, sizes))}, mu in {html.escape(', '.join(res.study['mu']))},
p in {', '.join(f'{p:g}' for p in res.study['pressure'])}.  Status: {html.escape(json.dumps(status))}
(not converged and floppy packings are left out of the fits, not counted as failures).</p>
<h2>The paper's claims, tested where the paper makes them</h2>
<p>Somfai, van Hecke, Ellenbroek, Shundyak &amp; van Saarloos, PRE 75, 020301(R) (2007).
Fits on N = {fits.get('n_system')}, weighted by the spread over realizations (bootstrap over packings
per state).  Verdict: <i>consistent</i> if the exponent is within 2 standard errors of the claim,
<i>not resolved</i> with fewer than {MIN_STATES} states in the window or an exponent error above
{MAX_EXPONENT_ERROR}.</p>
<table><tr><th>claim (paper)</th><th>exponent claimed</th><th>window</th><th>exponent</th>
<th>chi&sup2;/dof</th><th>states</th><th>verdict</th><th>full range</th><th>states left out</th></tr>
{_claim_rows(fits)}</table>
<h3>z = z_J + A p^beta per mu</h3>
<table><tr><th>mu</th><th>window</th><th>z_J (beta = 1/3)</th><th>chi&sup2;/dof</th>
<th>z_J (beta free)</th><th>beta</th><th>chi&sup2;/dof</th><th>verdict (beta = 1/3)</th></tr>
{_z_rows(fits, res.study['mu'])}</table>
{_finite_size(fits)}
<h3>omega* states left out of the collapse</h3><ul>{left_html}</ul>
<h2>Packings at the lowest pressure</h2>
<p>Grains to scale, force-bearing contacts of width f_n / &lt;f_n&gt;, fully mobilized contacts in
red, rattlers open; and the lowest non-zero mode of one of them (arrows: translations, colour:
rotations).</p>{pictures}
<h2>Figures</h2>{images}
<h2>Provenance</h2>
<p>report by fricjam {__version__}; packings analysed by fricjam
{html.escape(', '.join(sorted(set(map(str, t['version'])))))}; written {time.strftime('%Y-%m-%d %H:%M:%S %Z')};
total task runtime {t['runtime'].sum():.1f} s (sum over tasks).</p>
<pre>{html.escape(json.dumps(res.study, indent=1))}</pre>
</body></html>"""
    with atomic_write(path) as tmp:
        tmp.write_text(page)
    return path
