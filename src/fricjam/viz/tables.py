"""Markdown tables of a study's answers, from the output of ``fricjam fit --json``.

The README's results table and those of ``docs/results.md`` are made by these functions from
the committed fit outputs (``docs/results/*.json``, ``python docs/results.py``), never typed by
hand; a test checks that the documents hold what the functions make.
"""

from ..analysis.claims import pm, summary, z_summary


def _row(cells):
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


def claims_table(fits):
    """One row per claim: the paper's statement and figure, the window, the asymptotic answer,
    what is claimed, the verdict and the pure windowed fit beside it."""
    head = ["claim", "paper", "window", "asymptotic answer", "claimed", "verdict",
            "pure windowed fit"]
    lines = [_row(head), _row(["---"] * len(head))]
    for r in summary(fits):
        lines.append(_row([r["statement"], r["figure"], r["window"], r["result"], r["claimed"],
                           f"**{r['verdict']}**", r["pure"] or "-"]))
    return "\n".join(lines)


def z_table(fits):
    """One row per mu: z_J with beta = 1/3, z_J and beta free, beta with z_iso(N') fixed, and the
    form AICc prefers."""
    head = ["mu", "z_J (beta = 1/3)", "z_J and beta free", "z_iso(N') fixed", "AICc prefers"]
    lines = [_row(head), _row(["---"] * len(head))]
    for r in z_summary(fits):
        lines.append(_row([r["mu"], r["z_J"], r["free"], r["iso"] or "-", r["prefers"]]))
    return "\n".join(lines)


def finite_size_rows(fits):
    """Per power-law claim: its key, the asymptotic answer at each N as text, and its trend in
    ln N; ``(sizes, rows)``, empty for a study of one N."""
    trends = fits.get("finite_size")
    if not trends:
        return [], []
    sizes = sorted({r["n"] for t in trends.values() for r in t["sizes"]})
    rows = []
    for key, t in trends.items():
        cells = {r["n"]: r for r in t["sizes"]}
        answers = [(pm(cells[n]["exponent"], cells[n]["exponent_error"]), cells[n]["verdict"])
                   if n in cells else ("-", "not resolved") for n in sizes]
        trend = "-" if t["slope_ln_n"] is None else \
            f"{pm(t['slope_ln_n'], t['slope_error'])} ({t['trend']})"
        rows.append((key, answers, trend))
    return sizes, rows


def finite_size_table(fits):
    """The asymptotic answer of each power-law claim per N and its trend in ln N (empty for a
    study of one N)."""
    sizes, rows = finite_size_rows(fits)
    if not rows:
        return ""
    head = ["claim"] + [f"N = {n}" for n in sizes] + ["d s / d ln N"]
    lines = [_row(head), _row(["---"] * len(head))]
    for key, answers, trend in rows:
        lines.append(_row([key] + [f"{a} ({v})" for a, v in answers] + [trend]))
    return "\n".join(lines)


def kpm_table(fits):
    """omega* from KPM against the exact modes on the same packings (empty without the check)."""
    rows = fits.get("kpm_check") or []
    if not rows:
        return ""
    head = ["N", "mu", "p", "omega* (KPM)", "omega* (exact)", "difference / sigma"]
    lines = [_row(head), _row(["---"] * len(head))]
    for r in rows:
        d = r.get("difference_sigmas")
        lines.append(_row([r["n"], r["mu"], f"{r['pressure_target']:g}",
                           pm(r["kpm"], r["kpm_error"], 4), pm(r["exact"], r["exact_error"], 4),
                           "-" if d is None else f"{d:+.2f}"]))
    return "\n".join(lines)


#: the tables a document can ask for: ``<!-- table PRESET KIND -->`` ... ``<!-- /table -->``
KINDS = {"claims": claims_table, "z": z_table, "finite_size": finite_size_table,
         "kpm": kpm_table}
_BLOCK = r"(<!-- table (\S+) (\S+) -->\n)(.*?)(<!-- /table -->)"


def fill(text, results):
    """``text`` with every table block made anew from ``results/<preset>.json`` (the output of
    ``fricjam fit --json``); returns the new text."""
    import json
    import re
    from pathlib import Path

    cache = {}

    def table(m):
        preset, kind = m.group(2), m.group(3)
        if kind not in KINDS:
            raise ValueError(f"unknown table kind {kind!r} (known: {sorted(KINDS)})")
        if preset not in cache:
            cache[preset] = json.loads((Path(results) / f"{preset}.json").read_text())
        return m.group(1) + KINDS[kind](cache[preset]) + "\n" + m.group(5)

    return re.sub(_BLOCK, table, text, flags=re.S)
