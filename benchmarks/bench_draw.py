#!/usr/bin/env python3
"""Time to draw a packing picture (fricjam.viz.draw.draw_packing) and write it as PNG, SVG and PDF.

    python benchmarks/bench_draw.py --file n10000.h5 n100000.h5 [--repeat 3] [--json FILE]
    python benchmarks/bench_draw.py --n 2000        # prepares the packing first

Prints, per packing and format, the best of ``--repeat`` wall times of building the figure
(network, images, collections) and of rendering and writing the file.
"""

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import fricjam  # noqa: E402
from fricjam.viz.draw import draw_packing, save_picture  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--file", nargs="*", default=[], help="packing files")
    ap.add_argument("--n", nargs="*", type=int, default=[], help="prepare packings of these N")
    ap.add_argument("--formats", nargs="+", default=["png", "svg", "pdf"])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None, help="append JSON lines to this file")
    args = ap.parse_args(argv)
    packings = [(f, fricjam.load_packing(f)) for f in args.file]
    packings += [(f"prepared N={n}", fricjam.prepare(n, 0.5, 1e-4, seed=1)) for n in args.n]
    draw_packing(packings[0][1] if packings else fricjam.prepare(64, 0.5, 1e-3))  # warm imports
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, pk in packings:
            for fmt in args.formats:
                build, write = [], []
                for _ in range(args.repeat):
                    t0 = time.perf_counter()
                    fig = draw_packing(pk)
                    t1 = time.perf_counter()
                    path = save_picture(fig, Path(tmp) / f"p.{fmt}")
                    t2 = time.perf_counter()
                    build.append(t1 - t0)
                    write.append(t2 - t1)
                row = {"packing": str(name), "n": pk.n, "format": fmt, "build_s": min(build),
                       "write_s": min(write), "total_s": min(b + w for b, w in zip(build, write)),
                       "bytes": os.path.getsize(path), "cpu": os.cpu_count()}
                rows.append(row)
                print(f"N={pk.n:>7} {fmt}: figure {row['build_s']:.2f} s + write "
                      f"{row['write_s']:.2f} s = {row['total_s']:.2f} s, {row['bytes'] / 1e6:.1f} MB",
                      flush=True)
    if args.json:
        with open(args.json, "a") as f:
            for r in rows:
                f.write(json.dumps(r) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
