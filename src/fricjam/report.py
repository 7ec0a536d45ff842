"""One self-contained HTML report of a collected study: every figure, the fitted numbers beside
the seed paper's claims, and the provenance."""

import base64
import html
import json
import time
from pathlib import Path

from . import __version__

CLAIMS = [
    ("z_J(mu)", "from ~4 (mu -> 0) to ~3 (large mu)"),
    ("exponent of z - z_J vs p", "1/3"),
    ("omega* vs Delta z", "omega* ~ Delta z (exponent 1)"),
    ("G/K vs Delta z", "G/K ~ Delta z (exponent 1)"),
    ("K / p^(1/3)", "roughly constant, ~0.3 - 0.5"),
]


def _num(fit, key="exponent"):
    if not fit or "error" in fit:
        return f"<i>not fitted: {html.escape((fit or {}).get('error', 'no data'))}</i>"
    return f"{fit[key]:.3f} &plusmn; {fit[key + '_error']:.3f}"


def write_report(results, path=None):
    """Write ``report.html`` (default in the study directory); returns its path."""
    from .figures import FIGURES, make_figures
    from .io import atomic_write
    from .results import StudyResults, load_results

    res = results if isinstance(results, StudyResults) else load_results(results)
    path = Path(path) if path else res.root / "report.html"
    figs = res.root / "figures"
    make_figures(res)  # always from the current collected results
    fits, t = res.fits, res.table
    zrows = "".join(
        f"<tr><td>{html.escape(mu)}</td><td>{_num(fits['z'].get(mu), 'offset')}</td>"
        f"<td>{_num(fits['z'].get(mu))}</td></tr>" for mu in res.study["mu"])
    kp = fits.get("K/p^(1/3)", {})
    summary = [
        ("z_J(mu)", "see the table of z_J per mu"),
        ("exponent of z - z_J vs p", ", ".join(f"mu={mu}: {_num(fits['z'].get(mu))}"
                                                for mu in res.study["mu"])),
        ("omega* vs Delta z", _num(fits.get("omega_star_vs_delta_z"))),
        ("G/K vs Delta z", _num(fits.get("G/K_vs_delta_z"))),
        ("K / p^(1/3)", f"{kp.get('mean', float('nan')):.3f} &plusmn; {kp.get('std', float('nan')):.3f} "
                        f"(spread over {kp.get('n', 0)} packings)"),
    ]
    claims = "".join(f"<tr><td>{c}</td><td>{html.escape(v)}</td><td>{m}</td></tr>"
                     for (c, v), (_, m) in zip(CLAIMS, summary))
    images = "".join(
        f"<figure><img src='data:image/png;base64,{base64.b64encode((figs / f'{n}.png').read_bytes()).decode()}'>"
        f"<figcaption>{n}</figcaption></figure>" for n in FIGURES)
    status = t["status"].value_counts().to_dict()
    left = fits.get("left_out", [])
    left_html = "".join(f"<li>mu={html.escape(str(x['mu']))}, p={x['pressure_target']:g}: "
                        f"{html.escape(x['reason'])}</li>" for x in left) or "<li>none</li>"
    page = f"""<!doctype html><html><head><meta charset="utf-8">
<title>fricjam study {html.escape(res.study['name'])}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}}
table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;font-size:90%}}
figure{{display:inline-block;margin:6px;width:340px}}img{{width:100%}}figcaption{{text-align:center}}
pre{{background:#f6f6f6;padding:8px;font-size:80%;overflow-x:auto}}</style></head><body>
<h1>fricjam study "{html.escape(res.study['name'])}"</h1>
<p>{len(t)} packings of N = {res.study['n']}, mu in {html.escape(', '.join(res.study['mu']))},
p in {', '.join(f'{p:g}' for p in res.study['pressure'])}, {res.study['realizations']} realizations.
Status: {html.escape(json.dumps(status))}.</p>
<h2>The paper's claims and this study's numbers</h2>
<p>Somfai, van Hecke, Ellenbroek, Shundyak &amp; van Saarloos, PRE 75, 020301(R) (2007).</p>
<table><tr><th>quantity</th><th>paper</th><th>this study (fit &plusmn; standard error)</th></tr>{claims}</table>
<h3>z = z_J + A p^beta per mu</h3>
<table><tr><th>mu</th><th>z_J</th><th>beta</th></tr>{zrows}</table>
<h3>omega* states left out of the collapse</h3><ul>{left_html}</ul>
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
