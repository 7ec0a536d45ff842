"""Fingerprints of fricjam's outputs for one seed, to compare two versions bit for bit.

Run it with each version on the same machine (the bits depend on the CPU's vector width) and
diff the output: packings of both recipes, dense spectra of two matrix variants, KPM moments,
linear-response moduli and the strain experiment, frictional and frictionless.

    python benchmarks/check_bits.py > new.txt
    PYTHONPATH=/path/to/old/src python benchmarks/check_bits.py > old.txt && diff old.txt new.txt
"""

import hashlib

import numpy as np

import fricjam


def fingerprint(*arrays):
    return hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in arrays)).hexdigest()[:16]


def main():
    for recipe in ("fricjam-3", "fricjam-2", "fricjam-1"):
        pk = fricjam.prepare(64, 0.5, 1e-3, seed=3, protocol=fricjam.Protocol(recipe=recipe))
        print(f"packing {recipe}", fingerprint(*[getattr(pk, a) for a in fricjam.Packing.ARRAYS]))
    for mu in (0.5, 0.0):
        pk = fricjam.prepare(256, mu, 1e-4, seed=5)
        friction = "packing" if mu else "on"
        print(f"packing mu={mu}", fingerprint(*[getattr(pk, a) for a in fricjam.Packing.ARRAYS]))
        for variant in ("leiden", "full"):
            m = fricjam.vibrational_modes(pk, variant=variant, friction=friction)
            print(f"dense {variant} mu={mu}", fingerprint(m.eigenvalues, m.imag))
        k = fricjam.vibrational_modes(pk, method="kpm", n_moments=256, n_vectors=4, friction=friction)
        print(f"kpm mu={mu}", fingerprint(k.moments))
        mo = fricjam.elastic_moduli(pk)
        print(f"moduli mu={mu}", fingerprint(mo.tensor, np.array([mo.bulk, mo.shear])))
        x = fricjam.strain_experiment(pk)
        print(f"strain mu={mu}", fingerprint(np.array([x.bulk, x.shear])))


if __name__ == "__main__":
    main()
