"""The entry point of preparation: :func:`prepare` makes jammed packings at target pressures
by the recipe of :mod:`fricjam.dem.protocol` (or fricjam 0.1's, :mod:`fricjam.dem.protocol1`),
from a random dilute start, with checkpoints and trajectories on request."""

import math
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .._jit import njit
from ..core import box as _box
from ..core.grains import diameters
from . import checkpoint as _checkpoint
from .engine import Engine
from .protocol import Preparation
from .protocol1 import Fricjam1
from .settings import RECIPE_VERSIONS, Protocol, Tolerances, protocol_record, validate
from .threads import check_threads
from .trajectory import check_trajectory, recording


def prepare(n, mu=None, pressure=None, seed=0, *, law=None, protocol=None, tolerances=None,
            ladder=False, progress=None, checkpoint=None, checkpoint_every=300.0, threads=None,
            trajectory=None, frame_every=1000):
    """Make jammed packings of frictional grains at target pressures.

    The documented form is ``prepare(n, pressure=p, seed=s, law=ContactLaw(mu=...))``; ``mu``
    (second positional argument) is a shorthand for ``law=ContactLaw(mu=mu)``, kept so that
    calls such as ``prepare(1000, 0.5, 1e-4)`` keep working.

    Parameters
    ----------
    n : int
        Number of grains (>= 22 with the default sizes and skin, so that the periodic box is
        wider than three times the largest diameter plus the skin).
    mu : float
        Coulomb friction coefficient (0 <= mu <= inf); ignored if ``law`` is given.
    pressure : float or sequence of float
        Target pressure(s) p / (E_eff <D>), each in (0, 0.1].
    seed : int
        Seed of the random start; the same seed gives bit-identical packings.
    law : ContactLaw, optional
        Full contact law (default ``ContactLaw(mu=mu)``: Hertz-Mindlin, nu = 0, E_eff = 1).
    protocol : Protocol, optional
    tolerances : Tolerances, optional
    ladder : bool
        If True, one trajectory visits the targets in ascending order (pressure ladder);
        otherwise each target is prepared independently from the same random start.
    progress : callable, optional
        Called after every chunk of steps as ``progress(stage=..., steps=..., pressure=...,
        p_target=..., residual=...)``.
    checkpoint : str or path-like, optional
        A checkpoint file (one target pressure, no ladder): if it exists, the preparation resumes
        from it (it must be of the same preparation); while running, it is rewritten atomically
        every ``checkpoint_every`` seconds, and deleted at the end.  Same bits as a run without
        interruption.
    checkpoint_every : float
        Seconds of wall time between checkpoints.
    threads : int, optional
        Threads of the time stepper (default: :func:`fricjam.dem.threads.default_threads`); the
        result does not depend on it.
    trajectory : str or path-like, or a sequence of them, optional
        GSD file(s), one per target pressure in the order given, that receive a frame of the
        preparation every ``frame_every`` steps (:mod:`fricjam.dem.trajectory`); the packings are
        bit for bit those of a run without.  Not with ``checkpoint``.
    frame_every : int
        Steps between trajectory frames.

    Returns
    -------
    Packing or list of Packing
        One packing per target pressure (a list if ``pressure`` is a sequence), in the order given.

    Raises
    ------
    NonFiniteError
        If a position, force or torque stops being finite (with the step and stage).
    """
    if pressure is None:
        raise ValueError("pressure is required (a target p / (E_eff <D>), or a list of them)")
    if threads is not None:
        check_threads(threads)
    protocol = Protocol() if protocol is None else protocol
    tolerances = Tolerances() if tolerances is None else tolerances
    law, targets = validate(n, mu, pressure, seed, protocol, tolerances, law)
    single = np.ndim(pressure) == 0
    if ladder and protocol.descend_from is not None:
        raise ValueError("ladder and descend_from do not go together (each rung below "
                         "descend_from would climb back to it); prepare the targets one by one")
    if checkpoint is not None and (ladder or not single):
        raise ValueError("checkpoint needs one target pressure and no ladder (prepare the "
                         "targets one by one, each with its own checkpoint file)")
    if not (isinstance(checkpoint_every, (int, float)) and checkpoint_every >= 0):
        raise ValueError(f"checkpoint_every must be a number of seconds >= 0, got {checkpoint_every!r}")

    if checkpoint is not None and protocol.recipe == "fricjam-1":
        raise ValueError("checkpoints need a recipe from fricjam-2 on, not 'fricjam-1'")
    paths = [None] * len(targets)
    if trajectory is not None:
        many = [trajectory] if isinstance(trajectory, (str, Path)) else list(trajectory)
        if len(many) != len(targets):
            raise ValueError(f"trajectory needs one file per target pressure ({len(targets)}), "
                             f"got {len(many)}")
        paths = [check_trajectory(p, frame_every)[0] for p in many]
        if checkpoint is not None:
            raise ValueError("a trajectory and a checkpoint do not go together (a resumed run "
                             "would lose the frames before the interruption)")
        if protocol.recipe == "fricjam-1":
            raise ValueError("trajectories need a recipe from fricjam-2 on, not 'fricjam-1'")
    meta = {"protocol": protocol_record(protocol), "tolerances": asdict(tolerances),
            "ladder": bool(ladder), "version": RECIPE_VERSIONS[protocol.recipe]}
    Recipe = Fricjam1 if protocol.recipe == "fricjam-1" else Preparation
    start = lambda: random_start(n, law, protocol, seed, threads)  # noqa: E731
    if checkpoint is not None:
        ident = {"n": n, "law": law.to_dict(), "p_target": targets[0], "seed": int(seed), **meta}
        stored = _checkpoint.read(checkpoint, ident)
        if stored is None:
            prep = Preparation(start(), law, protocol, tolerances, targets[0], progress)
        else:
            snap, record = stored
            prep = Preparation(Engine.from_snapshot(snap, law, threads), law, protocol,
                               tolerances, record["p_target"], progress, record)
        prep.run(checkpoint_every, lambda p: _checkpoint.save(checkpoint, p, ident))
        pk = prep.packing(seed, meta)
        _checkpoint.remove(checkpoint)
        return pk
    def run(engine, k):
        if paths[k] is None:
            return Recipe(engine, law, protocol, tolerances, targets[k], progress).run() \
                .packing(seed, meta)
        with recording(paths[k]) as write:
            return Preparation(engine, law, protocol, tolerances, targets[k], progress,
                               frames=(int(frame_every), write)).run().packing(seed, meta)

    if ladder:
        engine = start()
        out = [None] * len(targets)
        for k in np.argsort(targets, kind="stable"):
            out[k] = run(engine, k)
    else:
        out = [run(start(), k) for k in range(len(targets))]
    return out[0] if single else out


def random_start(n, law, protocol, seed, threads=None):
    """The random dilute start: diameters, random sequential addition at phi0, and from
    ``protocol.order_min_n`` grains on (unless it is 0) the grains numbered in
    :func:`spatial_order`."""
    rng = np.random.default_rng(seed)
    d = diameters(n, rng, protocol.distribution, protocol.dmin, protocol.dmax, protocol.size_ratio)
    r0 = 0.5 * d
    side = math.sqrt(math.pi * np.sum(r0**2) / protocol.phi0)
    pos = np.zeros((n, 2))
    placed = random_sequential_addition(r0, side, rng.uniform(0.0, side, size=(200 * n, 2)), pos)
    if placed < n:
        raise RuntimeError(f"random sequential addition placed only {placed} of {n} grains at "
                           f"phi0={protocol.phi0}; lower phi0")
    if 0 < protocol.order_min_n <= n:
        order = spatial_order(pos, 1.0)  # strips one mean diameter high (<D> = 1 here)
        pos, r0 = pos[order], r0[order]
    return Engine(pos, r0, _box.square(side), law, shape=protocol.shape, skin=protocol.skin,
                  threads=threads)


def spatial_order(positions, strip):
    """An order of the grains in which neighbours in space are close: by horizontal strip of
    height ``strip``, then by x within a strip.

    The stepper's loops run over grains and over the pair list (sorted by the first grain), and
    each pair reads both grains' arrays: in this order a grain's neighbours lie within about two
    strips' worth of grains of it in memory, rather than anywhere, so the arrays of a large
    packing are read from cache instead of memory.

    Parameters
    ----------
    positions : ndarray, shape (N, 2)
        Positions in the square cell [length].
    strip : float
        Height of a strip [length] (one mean diameter: two or three strips hold a grain's
        neighbours).

    Returns
    -------
    ndarray of int, shape (N,)
        Grain indices in the new order (a permutation).
    """
    return np.lexsort((positions[:, 0], np.floor(positions[:, 1] / strip)))


@njit
def random_sequential_addition(radii, side, candidates, pos):
    """Place discs one by one at the first non-overlapping candidate position.

    Parameters
    ----------
    radii : ndarray, shape (N,)
        Disc radii, placed in this order.
    side : float
        Side of the square periodic box.
    candidates : ndarray, shape (K, 2)
        Candidate positions, consumed in order.
    pos : ndarray, shape (N, 2)
        Output positions.

    Returns
    -------
    int
        Number of discs placed (N unless the candidates ran out).
    """
    n = radii.shape[0]
    rmax = radii.max()
    nc = max(int(side // (2.0 * rmax)), 1)
    width = side / nc
    cap = 64
    grid = np.full((nc, nc, cap), -1, dtype=np.int64)
    fill = np.zeros((nc, nc), dtype=np.int64)
    k = 0
    for i in range(n):
        placed = False
        while k < candidates.shape[0] and not placed:
            x = candidates[k, 0]
            y = candidates[k, 1]
            k += 1
            cx = min(int(x / width), nc - 1)
            cy = min(int(y / width), nc - 1)
            ok = True
            for ax in range(-1, 2):
                for ay in range(-1, 2):
                    gx = (cx + ax) % nc
                    gy = (cy + ay) % nc
                    for q in range(fill[gx, gy]):
                        j = grid[gx, gy, q]
                        dx = x - pos[j, 0]
                        dy = y - pos[j, 1]
                        dx -= side * np.rint(dx / side)
                        dy -= side * np.rint(dy / side)
                        if dx * dx + dy * dy < (radii[i] + radii[j]) ** 2:
                            ok = False
            if ok:
                pos[i, 0] = x
                pos[i, 1] = y
                if fill[cx, cy] < cap:
                    grid[cx, cy, fill[cx, cy]] = i
                    fill[cx, cy] += 1
                placed = True
        if not placed:
            return i
    return n
