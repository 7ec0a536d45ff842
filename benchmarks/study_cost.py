#!/usr/bin/env python3
"""Which part of a study costs what: core-seconds per system size and pressure, split into the
preparation (and, within it, the steps by stage kind of ``bench_corrections.py``) and the
analysis (spectra, moduli), from the task summaries and packing files of a finished study.

    python benchmarks/study_cost.py scaling

Each task's ``runtime_packing`` is the preparation where the task made its packing, or the load
where it reused one (mu = 0+ analyses the packings of mu = 0); ``runtime`` is the whole task.
"""

import argparse
import json
from collections import defaultdict
from pathlib import Path

from bench_corrections import split

from fricjam.io import load_packing


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("study", type=Path)
    a = ap.parse_args()
    cost = defaultdict(lambda: defaultdict(float))
    steps = defaultdict(lambda: defaultdict(int))
    seen = set()
    for f in sorted(a.study.glob("tasks/*/summary.json")):
        t = json.loads(f.read_text())
        key = (t["n"], t["pressure_target"])
        c = cost[key]
        c["tasks"] += 1
        c["prepare"] += t["runtime_packing"]
        c["analyse"] += t["runtime"] - t["runtime_packing"]
        if t["packing"] not in seen:
            seen.add(t["packing"])
            c["packings"] += 1
            path = a.study / "packings" / f"{t['packing']}.h5"
            if path.exists():
                for kind, k in split(load_packing(path).convergence.stages).items():
                    steps[key][kind] += k
    total = {k: sum(c[k] for c in cost.values()) for k in ("prepare", "analyse")}
    print(f"{a.study}: {sum(c['tasks'] for c in cost.values()):.0f} tasks, "
          f"{len(seen)} packings; preparation {total['prepare']:.0f} core-s, analysis "
          f"{total['analyse']:.0f} core-s")
    print("N      p        tasks  prepare [core-s]  analyse [core-s]  "
          "% of the preparation's steps: inflate / unjammed / far / near / confirm")
    for (n, p), c in sorted(cost.items()):
        s = steps[n, p]
        tot = sum(s.values()) or 1
        share = " / ".join(f"{100 * s[k] / tot:.0f}" for k in
                           ("inflate", "unjammed", "far", "near", "confirm"))
        print(f"{n:<6} {p:<8g} {c['tasks']:<6.0f} {c['prepare']:<17.0f} {c['analyse']:<17.0f} "
              f"{share}")


if __name__ == "__main__":
    main()
