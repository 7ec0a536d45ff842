"""Prepare every packing of a study, and nothing else: the preparation half of a study's cost.

A study task prepares its packing (or reuses it: packings are keyed by their preparation
parameters only, ``Task.packing_id``) and then analyses it.  This script runs the first half on
the study's own directory, so that a later ``fricjam study run`` on the same directory only
analyses, and the two halves are timed apart.  The costliest packings (largest N, lowest p)
start first, so the pool does not wait on one long task at the end.

Each packing's record goes to ``--json`` as one line: N, mu, p, seed, wall, steps, corrections,
recoveries, and the steps and wall time per kind of stage (inflate, relax, correct, confirm).

    python benchmarks/prepare_packings.py scaling --out scaling --workers 2 --json prep.jsonl
"""

import argparse
import json
import time
from pathlib import Path


def prepare_one(task, root):
    from fricjam.studies.study import _shared_packing

    t0 = time.perf_counter()
    pk = _shared_packing(task, Path(root))
    c = pk.convergence
    kinds = {}
    for st in c.stages:
        k = kinds.setdefault(st["stage"], {"count": 0, "steps": 0, "wall": 0.0})
        k["count"] += 1
        k["steps"] += st["steps"]
        k["wall"] += st["wall"]
    return {"n": task.n, "mu": task.mu, "pressure": task.pressure, "seed": task.seed,
            "packing": task.packing_id, "converged": bool(pk.converged), "reason": c.reason,
            "wall": c.wall, "process_wall": time.perf_counter() - t0, "steps": c.steps,
            "corrections": c.corrections, "recoveries": c.recoveries, "stages": kinds}


def main(argv=None):
    from fricjam.studies.executors import LocalExecutor
    from fricjam.studies.study import load_study, prepare_root

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("study", help="a preset name or a study TOML file")
    ap.add_argument("--out", required=True, help="the study directory")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--json", default=None, help="append one line per packing to this file")
    args = ap.parse_args(argv)
    study = load_study(args.study)
    root = prepare_root(study, args.out)
    unique = {}
    for t in study.tasks():
        unique.setdefault(t.packing_id, t)
    todo = sorted(unique.values(), key=lambda t: (-t.n, t.pressure, t.mu, t.realization))
    todo = [t for t in todo if not (root / "packings" / f"{t.packing_id}.h5").exists()]
    print(f"{len(unique)} packings, {len(todo)} to prepare", flush=True)
    t0 = time.perf_counter()
    for k, row in enumerate(LocalExecutor(args.workers).map(prepare_one, todo, root), 1):
        print(f"[{k}/{len(todo)} {time.perf_counter() - t0:7.0f} s] N={row['n']} mu={row['mu']} "
              f"p={row['pressure']:g} seed={row['seed']}: {row['wall']:.1f} s, {row['steps']} "
              f"steps, {row['corrections']} corrections, {row['recoveries']} recoveries, "
              f"{row['reason']}", flush=True)
        if args.json:
            with open(args.json, "a") as f:
                f.write(json.dumps(row) + "\n")
    print(f"done in {time.perf_counter() - t0:.0f} s", flush=True)


if __name__ == "__main__":
    main()
