"""Draw the README's picture from a collected study (the quick preset's by default): one
frictional packing at p = 1e-4 with its force network, beside the collapse of the integrated
DOS of every state (the seed paper's Fig. 2b).

    python docs/picture.py quick     # -> docs/images/fricjam.png
"""

import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from fricjam import load_packing
from fricjam.studies.results import load_results
from fricjam.viz.draw import draw_packing
from fricjam.viz.figures import _by_pressure, _style

res = load_results(sys.argv[1] if len(sys.argv) > 1 else "quick")
t = res.table
row = t[(t["mu"] == "1") & (t["pressure_target"] == 1e-4) & (t["status"] == "ok")].iloc[0]
with _style():
    fig = Figure(figsize=(9.6, 4.2), layout="constrained")
    left, right = fig.subplots(1, 2, width_ratios=[1, 1.25])
    draw_packing(load_packing(res.root / "packings" / f"{row['packing']}.h5"), ax=left)
    left.set_title(f"mu = 1, p = 1e-4, N = {int(row['n'])}: force chains, sliding in red",
                   fontsize=8)
    colour, style = _by_pressure(res, right)
    x = res.dos["omega_grid"].values
    for _, r in res.omega_star.iterrows():
        i = res.dos["idos"].sel(n=r["n"], mu=r["mu"], pressure=r["pressure_target"]).values
        keep = i > 0
        right.loglog(x[keep] / r["omega_star"], i[keep] / r["omega_star"], lw=1,
                     ls=style(r["mu"]), color=colour(r["pressure_target"]))
    right.axvspan(1, 3, color="0.92", zorder=0)
    right.set_xlim(0.05, 60)
    right.set_xlabel(r"$\omega / \omega^*$")
    right.set_ylabel(r"$I(\omega) / \omega^*$")
    right.set_title("the integrated DOS of every state, collapsed", fontsize=8)
out = Path(__file__).resolve().parent / "images" / "fricjam.png"
fig.savefig(out, dpi=110)
print(f"wrote {out} ({out.stat().st_size // 1024} kB)")
