"""A preparation frame by frame: GSD trajectories for OVITO.

:func:`recording` opens a GSD file and returns the function that appends one frame of an engine:
positions, radii (growing during the inflation), orientations, velocities, masses, and the
current contacts (overlapping pairs) as bonds with ``log/bonds/{f_n, f_t, overlap, sliding}``,
plus ``log/fricjam/{pressure, phi}`` and the stage.  Frames are in the engine's length units
(the box fixed, the grains inflating); the packing written at the end is rescaled to <D> = 1.

:func:`fricjam.prepare` with ``trajectory=`` writes a frame at the start, every ``frame_every``
steps of the preparation and at its end.  The engine runs the same steps in shorter calls, which
leaves every bit of the trajectory, and of the packing, unchanged (tested).  The file is written
under a temporary name and renamed when the preparation ends, so a killed run leaves no partial
trajectory.
"""

from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..core import box as _box

#: stage numbers logged per frame (``log/fricjam/stage``)
STAGES = ("inflate", "relax", "correct", "confirm")


def check_trajectory(path, every):
    """Validate a trajectory path (``.gsd``) and frame interval; returns ``(Path, int)``."""
    path = Path(path)
    if path.suffix != ".gsd":
        raise ValueError(f"trajectory must be a .gsd file name, got {str(path)!r}")
    if not (isinstance(every, (int, np.integer)) and not isinstance(every, bool) and every >= 1):
        raise ValueError(f"frame_every must be a positive integer number of steps, got {every!r}")
    return path, int(every)


def gsd_frame(positions, radii, cell, angles, pairs, *, velocities=None, masses=None,
              inertia=None, step=0, log=None):
    """One 2D GSD frame (``gsd.hoomd.Frame``): the grains and the given pairs as bonds of type
    "contact"; ``log`` entries are stored as ``frame.log`` (per-bond arrays under ``bonds/``)."""
    import gsd.hoomd

    lx, ly, xy = _box.lammps_box(cell, "GSD")
    frame = gsd.hoomd.Frame()
    frame.configuration.box = [lx, ly, 0.0, xy / ly, 0.0, 0.0]
    frame.configuration.dimensions = 2
    frame.configuration.step = int(step)
    n = len(radii)
    # HOOMD positions lie in [-L/2, L/2): shift by the cell centre
    frac = positions @ np.linalg.inv(cell).T
    frac -= np.floor(frac + 0.5)
    zero = np.zeros(n)
    frame.particles.N = n
    frame.particles.types = ["grain"]
    frame.particles.typeid = np.zeros(n, dtype=np.uint32)
    frame.particles.position = np.column_stack([frac @ cell.T, zero])
    frame.particles.diameter = 2.0 * radii
    half = 0.5 * angles
    frame.particles.orientation = np.column_stack([np.cos(half), zero, zero, np.sin(half)])
    if velocities is not None:
        frame.particles.velocity = np.column_stack([velocities, zero])
    if masses is not None:
        frame.particles.mass = masses
    if inertia is not None:
        frame.particles.moment_inertia = np.column_stack([zero, zero, inertia])
    pairs = np.asarray(pairs).reshape(-1, 2)
    frame.bonds.N = len(pairs)
    frame.bonds.types = ["contact"]
    frame.bonds.typeid = np.zeros(len(pairs), dtype=np.uint32)
    frame.bonds.group = pairs.astype(np.uint32)
    frame.log = {"particles/radius": np.asarray(radii, dtype=np.float64), **(log or {})}
    return frame


def engine_frame(engine, stage=None):
    """One GSD frame of an engine's current state (see the module docstring)."""
    c = engine.contacts()
    log = {"bonds/f_n": c.f_n, "bonds/f_t": c.f_t, "bonds/overlap": c.overlap,
           "bonds/sliding": c.sliding.astype(np.uint8),
           "fricjam/pressure": np.array([engine.pressure]),
           "fricjam/phi": np.array([engine.packing_fraction()]),
           "fricjam/stage": np.array([STAGES.index(stage) if stage in STAGES else -1])}
    return gsd_frame(engine.pos, engine.radii, engine.cell, engine.theta, c.pairs,
                     velocities=engine.vel, masses=engine.masses, inertia=engine.inertia,
                     step=engine.steps, log=log)


@contextmanager
def recording(path):
    """Open the GSD file ``path`` (atomically: renamed on success) and yield
    ``write(engine, stage)``, which appends one frame."""
    import gsd.hoomd

    from ..core.store import atomic_write

    with atomic_write(path) as tmp, gsd.hoomd.open(str(tmp), mode="w", precision="double") as f:
        yield lambda engine, stage=None: f.append(engine_frame(engine, stage))
