#!/usr/bin/env python3
"""The DOS of gentle packings under the three treatments of a fully mobilized contact, and the
seed paper's expectation for contacts held at the Coulomb threshold: an enhanced DOS at low
frequency (issue 28).  For the gentle packings of a study at one pressure, the fraction of modes
below ``OMEGA_LOW p^(1/6)`` under ``mobilized="held"`` against ``"stick"`` (``variant="full"``
for all three, the same packings), with the verdict of
:func:`fricjam.analysis.isostaticity.enhanced_dos` per mu; the floppy, negative and complex modes
and the plateau ratio of each treatment; with ``--figure``, the DOS of the three, one panel per mu.

    python benchmarks/held_dos.py /work/runs/mobilization --pressure 1e-4 --per-mu 2 \
        --figure docs/results/mobilization_dos.png
"""

import argparse
import json
import time
from pathlib import Path

import fricjam
from fricjam.core.store import jsonable
from fricjam.analysis.isostaticity import (OMEGA_LOW, enhanced_dos, low_frequency_fraction,
                                           plateau_ratio)

TREATMENTS = ("stick", "slip", "held")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root")
    ap.add_argument("--pressure", type=float, default=1e-4)
    ap.add_argument("--per-mu", type=int, default=2)
    ap.add_argument("--preparation", default="gentle")
    ap.add_argument("--figure", help="write the DOS of the three treatments here (PNG)")
    ap.add_argument("--save", help="also write the JSON of --json to this file")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    root = Path(a.root)
    rows = [json.loads(p.read_text()) for p in sorted(root.glob("tasks/*/summary.json"))]
    rows = [r for r in rows if r.get("preparation") == a.preparation and r["status"] in ("ok", "floppy")
            and r["pressure_target"] == a.pressure and r["mu"] not in ("0", "0+", "inf")]
    out = {"pressure": a.pressure, "omega_low": OMEGA_LOW, "mu": {}}
    for mu in sorted({r["mu"] for r in rows}, key=float):
        mine = sorted((r for r in rows if r["mu"] == mu), key=lambda r: r["realization"])[:a.per_mu]
        fracs, counts, ratios, scaled = ({t: [] for t in TREATMENTS} for _ in range(4))
        t = time.perf_counter()
        for r in mine:
            pk = fricjam.load_packing(root / "packings" / f"{r['packing']}.h5")
            for treatment in TREATMENTS:
                m = fricjam.vibrational_modes(pk, "full", mobilized=treatment, mobilized_tol=1e-6)
                fracs[treatment].append(low_frequency_fraction(m, pk.pressure))
                ratios[treatment].append(plateau_ratio(m, pk.pressure))
                scaled[treatment] += (m.vibrational() / pk.pressure ** (1 / 6)).tolist()
                s = m.summary()
                counts[treatment].append({k: s[k] for k in ("floppy_modes", "negative_modes",
                                                           "complex_modes")})
        out["mu"][mu] = {"fractions": fracs, "plateau_ratios": ratios, "modes": counts,
                         "scaled_omega": scaled, **enhanced_dos(fracs["stick"], fracs["held"]),
                         "wall": time.perf_counter() - t}
    if a.figure:
        draw(out, a.figure)
    text = json.dumps(jsonable({**out, "mu": {mu: {k: v for k, v in r.items() if k != "scaled_omega"}
                                              for mu, r in out["mu"].items()}}, nonfinite="null"),
                      indent=1, allow_nan=False)
    if a.save:
        Path(a.save).write_text(text + "\n")
    if a.json:
        print(text)
        return
    print(f"p = {a.pressure:g}: fraction of modes below {OMEGA_LOW} p^(1/6), held against stick")
    for mu, r in out["mu"].items():
        err = "-" if r["error"] is None else f"{r['error']:.4f}"
        print(f"  mu = {mu:5s} stick {r['fractions']['stick']}  held {r['fractions']['held']}  "
              f"difference {r['difference']:.4f} +- {err}  {r['verdict']}  "
              f"held modes {r['modes']['held']}  ({r['wall']:.0f} s)")
        print(f"           plateau ratio " + "  ".join(
            f"{t} {sum(r['plateau_ratios'][t]) / len(r['plateau_ratios'][t]):.3f}" for t in TREATMENTS))


def draw(out, path):
    """The DOS (omega / p^(1/6), bins of 0.05, modes per packing per unit scaled frequency) under
    each treatment, one panel per mu; floppy modes (omega = 0) counted in the legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    mus = list(out["mu"])
    cols = min(2, len(mus))
    rows = -(-len(mus) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.8 * cols, 3.0 * rows), sharex=True,
                             sharey=True, layout="constrained", squeeze=False)
    top = max(max(w) for r in out["mu"].values() for w in r["scaled_omega"].values())
    bins = np.arange(0.0, top + 0.05, 0.05)
    for ax, mu in zip(axes.flat, mus):
        r = out["mu"][mu]
        k = len(r["fractions"]["stick"])
        for treatment, style in zip(TREATMENTS, ("-", "--", ":")):
            w = np.asarray(r["scaled_omega"][treatment])
            floppy = sum(c["floppy_modes"] for c in r["modes"][treatment]) / k
            hist, _ = np.histogram(w[w > 1e-6], bins=bins)
            ax.stairs(hist / (k * 0.05), bins, ls=style, label=f"{treatment} ({floppy:.1f} floppy)")
        ax.set_title(f"mu = {mu}", fontsize="medium")
        ax.legend(fontsize="x-small", frameon=False)
    for ax in axes[-1]:
        ax.set_xlabel("omega / p^(1/6)")
    for ax in axes[:, 0]:
        ax.set_ylabel("D(omega), modes per packing")
    fig.suptitle(f"gentle packings, N = 1000, p = {out['pressure']:g}", fontsize="medium")
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
