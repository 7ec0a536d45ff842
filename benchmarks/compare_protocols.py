#!/usr/bin/env python3
"""Is a new preparation protocol a speed-up or a new protocol?  z, phi and the mobilized fraction
against the stored packings of an earlier recipe.

The grid is the one the performance issue names: N = 512; mu = 0.1, 1, inf; p = 1e-6, 1e-5,
1e-3; seeds 0 ... S-1 (12 or more stored per state in ``data/protocol1_n512.jsonl``, made by
fricjam 0.1, and ``data/protocol2_n512.jsonl`` and ``data/protocol3_n512.jsonl``, made by the
fricjam-2 and fricjam-3 recipes on this project's VM before 2026-12-21, on another CPU type than
``data/protocol3_n512_zen5.jsonl``, ``data/protocol4_n512.jsonl`` and
``data/protocol5_order_n512.jsonl``, the last with fricjam-5's numbering forced on).  Each row
records its recipe and the ``--set`` fields; a file is resumed only with the same ones.
Trajectories are the same bits only on one CPU type, so a recipe that changes few of them is best
compared with the old recipe rerun on the same machine (``--recipe``, then ``--reference-file``).
Per state and quantity, the difference of the means is compared with its standard error
sqrt(s_a^2 / n_a + s_b^2 / n_b): a difference within 2 standard errors is consistent with no
change (about one comparison in twenty misses by chance; rerun it with more seeds before
concluding).  ``identical`` counts the seeds whose packing has the same steps, phi and z in both
files (the same packing, but for a coincidence): a recipe that changes only some trajectories
leaves the others bit for bit.  ``--set`` runs the grid with Protocol fields changed: fricjam-5
differs from fricjam-4 only from 10 000 grains on (the start's numbering, ``order_min_n``), so
``--set order_min_n=1`` applies that change at N = 512, to compare with ``--reference 4``.

    python benchmarks/compare_protocols.py --seeds 12 --out p4.jsonl --recipe fricjam-4 --reference 3
    python benchmarks/compare_protocols.py --seeds 12 --out protocol3.jsonl --recipe fricjam-3
    python benchmarks/compare_protocols.py --new p4.jsonl --reference-file protocol3.jsonl
    python benchmarks/compare_protocols.py --new protocol3_n512.jsonl --reference 2   # compare only
    python benchmarks/compare_protocols.py --out part.jsonl --first 6 --seeds 12      # seeds 6-11
    python benchmarks/compare_protocols.py --out o.jsonl --set order_min_n=1 --reference 4
"""

import argparse
import json
import math
import sys
import time
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
REFERENCES = {v: HERE / "data" / f"protocol{v}_n512.jsonl" for v in (1, 2, 3, 4)}
GRID = [(p, mu) for p in (1e-3, 1e-5, 1e-6) for mu in (0.1, 1.0, math.inf)]
QUANTITIES = ("z", "phi", "mobilized_fraction")


def label(mu):
    return "inf" if mu == "inf" or (isinstance(mu, float) and math.isinf(mu)) else float(mu)


def run(out, seeds, n=512, first=0, recipe=None, grid=GRID, fields=None):
    """Prepare the states of ``grid`` for seeds ``first ... seeds - 1`` with a recipe (default:
    the installed fricjam's default) and the Protocol ``fields`` set, one JSON line per packing
    in ``out``."""
    import fricjam

    fields = fields or {}
    protocol = fricjam.Protocol(**({} if recipe is None else {"recipe": recipe}), **fields)
    rows = read(out) if Path(out).exists() else []
    other = [r for r in rows if r.get("set", {}) != fields or r.get("recipe", protocol.recipe)
             != protocol.recipe]
    if other:
        sys.exit(f"{out} holds packings of another protocol (recipe {other[0].get('recipe')}, "
                 f"--set {other[0].get('set', {})}); run into another file")
    done = {(r["mu"], r["p"], r["seed"]) for r in rows}
    for seed in range(first, seeds):
        for p, mu in grid:
            if (label(mu), p, seed) in done:
                continue
            t = time.perf_counter()
            pk = fricjam.prepare(n, mu, p, seed=seed, protocol=protocol)
            s, c = pk.summary(), pk.convergence
            row = {"n": n, "mu": label(mu), "p": p, "seed": seed, "z": s["z"], "z_all": s["z_all"],
                   "phi": pk.phi, "mobilized_fraction": s["mobilized_fraction"],
                   "converged": pk.converged, "reason": c.reason, "steps": c.steps,
                   "corrections": c.corrections, "recoveries": c.recoveries,
                   "wall": time.perf_counter() - t, "version": fricjam.__version__,
                   "protocol_version": pk.protocol.get("version"), "recipe": protocol.recipe,
                   "set": fields}
            with open(out, "a") as f:
                f.write(json.dumps(row) + "\n")
            print(f"mu={row['mu']} p={p:g} seed={seed} z={row['z']:.4f} phi={row['phi']:.5f} "
                  f"steps={c.steps} wall={row['wall']:.1f}s {c.reason}", file=sys.stderr, flush=True)


def protocol_field(ap, text):
    """``(name, value)`` of a ``--set NAME=VALUE``: the value read as JSON, else as a string."""
    name, eq, value = text.partition("=")
    if not eq or not name or name == "recipe":
        ap.error(f"--set takes Protocol fields as NAME=VALUE (the recipe by --recipe), got {text!r}")
    try:
        return name, json.loads(value)
    except json.JSONDecodeError:
        return name, value


def read(path):
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def stats(values):
    n = len(values)
    mean = sum(values) / n
    var = sum((v - mean) ** 2 for v in values) / (n - 1) if n > 1 else math.nan
    return mean, var, n


def compare(reference, new, seeds=None):
    """Per (mu, p, quantity): means, difference, its standard error, and the verdict."""
    groups = defaultdict(lambda: ([], []))
    packings = defaultdict(lambda: ({}, {}))
    for side, rows in ((0, reference), (1, new)):
        for r in rows:
            if not r["converged"] or (seeds is not None and r["seed"] >= seeds):
                continue
            for q in QUANTITIES:
                groups[r["mu"], r["p"], q][side].append(r[q])
            packings[r["mu"], r["p"]][side][r["seed"]] = (r["steps"], r["phi"], r["z"])
    out = []
    for (mu, p, q), (a, b) in sorted(groups.items(), key=lambda kv: (str(kv[0][0]), kv[0][1], kv[0][2])):
        if len(a) < 2 or len(b) < 2:
            continue
        ma, va, na = stats(a)
        mb, vb, nb = stats(b)
        se = math.sqrt(va / na + vb / nb)
        diff = mb - ma
        ref, now = packings[mu, p]
        out.append({"mu": mu, "p": p, "quantity": q, "reference": ma, "new": mb, "n_reference": na,
                    "n_new": nb, "identical": sum(ref.get(s) == v for s, v in now.items()),
                    "difference": diff, "se": se,
                    "sigmas": abs(diff) / se if se > 0 else (0.0 if diff == 0 else math.inf),
                    "consistent": abs(diff) <= 2 * se})
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--new", help="JSON lines of the new protocol (default: run it into --out)")
    ap.add_argument("--out", default="protocol_new_n512.jsonl", help="where to run the new protocol")
    ap.add_argument("--seeds", type=int, default=12, help="seeds per state (default 12)")
    ap.add_argument("--first", type=int, default=0, help="first seed to run (default 0)")
    ap.add_argument("--reference", type=int, choices=sorted(REFERENCES), default=4,
                    help="the recipe compared against (default 4; its stored packings)")
    ap.add_argument("--recipe", help="the recipe to run (default: fricjam's default)")
    ap.add_argument("--set", nargs="+", default=[], metavar="FIELD=VALUE",
                    help="Protocol fields of the run, e.g. order_min_n=1 (values read as JSON)")
    ap.add_argument("--mu", nargs="+", type=float, help="run only these mu of the grid")
    ap.add_argument("--p", nargs="+", type=float, help="run only these p of the grid")
    ap.add_argument("--reference-file", help="JSON lines to compare against instead of --reference")
    ap.add_argument("--json", action="store_true", help="print the comparison as JSON")
    a = ap.parse_args()
    if a.new is None:
        grid = [(p, mu) for p, mu in GRID if (a.mu is None or mu in a.mu) and (a.p is None or p in a.p)]
        run(a.out, a.seeds, first=a.first, recipe=a.recipe, grid=grid,
            fields=dict(protocol_field(ap, kv) for kv in a.set))
        a.new = a.out
    reference = read(a.reference_file or REFERENCES[a.reference])
    table = compare(reference, read(a.new), a.seeds)
    if a.json:
        json.dump(table, sys.stdout, indent=1)
        print()
        return
    name = "reference" if a.reference_file else f"protocol {a.reference}"
    print(f"{'mu':>5} {'p':>7} {'quantity':>19} {name:>11} {'new':>11} {'diff':>10} "
          f"{'SE':>9} {'|d|/SE':>7} {'identical':>9}  verdict")
    for r in table:
        print(f"{r['mu']!s:>5} {r['p']:>7g} {r['quantity']:>19} {r['reference']:>11.5f} "
              f"{r['new']:>11.5f} {r['difference']:>+10.5f} {r['se']:>9.5f} {r['sigmas']:>7.2f} "
              f"{r['identical']:>4}/{r['n_new']:<4}  {'consistent' if r['consistent'] else 'DIFFERENT'}")
    bad = [r for r in table if not r["consistent"]]
    print(f"{len(table) - len(bad)} of {len(table)} comparisons within 2 standard errors")


if __name__ == "__main__":
    main()
