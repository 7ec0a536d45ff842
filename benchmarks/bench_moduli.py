"""Time of one linear-response K and G computation (elastic tensor, relaxed and affine).

Uses the packings cached by ``bench_modes.py`` (prepared on first use).  Reports the whole call
``fricjam.elastic_moduli(pk)`` (assembly, floppy-mode check by shift-invert, sparse LU solve of
K dq = Xi for three strains, stress changes) and the same without the floppy-mode check.

Example::

    python benchmarks/bench_moduli.py --n 1000 10000 --repeat 3
    python benchmarks/bench_moduli.py --n 1000 --mu 0 --friction off   # the jax-md anchor's job
"""

import argparse
import sys

from bench_modes import best, emit, packing

import fricjam


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[1000])
    ap.add_argument("--mu", type=float, default=0.5)
    ap.add_argument("--p", type=float, default=1e-4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--friction", default="packing")
    ap.add_argument("--variant", default="leiden")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None, help="append JSON lines here")
    args = ap.parse_args()
    small = packing(64, args.mu, args.p, args.seed)
    fricjam.elastic_moduli(small, args.variant, args.friction)  # warm caches
    for n in args.n:
        pk = packing(n, args.mu, args.p, args.seed)
        wall, m = best(lambda: fricjam.elastic_moduli(pk, args.variant, args.friction), args.repeat)
        bare, _ = best(lambda: fricjam.elastic_moduli(pk, args.variant, args.friction,
                                                      check_floppy=False), args.repeat)
        row = {"engine": "fricjam", "benchmark": "moduli", "N": n, "mu": args.mu, "p": args.p,
               "friction": args.friction, "variant": args.variant,
               "n_dof": int(m.displacements.shape[0]), "wall": wall, "wall_no_floppy_check": bare,
               "K": m.bulk, "G": m.shear, "K/p^(1/3)": m.bulk_scaled, "G/K": m.ratio,
               "K_affine": m.affine_bulk, "G_affine": m.affine_shear, "residual": m.residual}
        emit(row, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
