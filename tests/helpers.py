"""Small builders shared by the tests."""

import numpy as np

import fricjam
from fricjam.core import box
from fricjam.dem.integrate import MODE_MD, Control


def control(dt, gamma=0.0, mode=MODE_MD, skin=0.3):
    """Plain dynamics at a fixed time step, no inflation, no drag by default."""
    return Control(mode=mode, gamma=gamma, gamma_r=gamma, dt_fixed=dt, c_dt=0.15, c_fire=0.5,
                   rate_floor=1e-30, skin=skin, inflate=False, p_target=1.0, p_switch=0.01,
                   rate_fast=0.0, rate_slow=0.0, fire_nmin=5, fire_finc=1.1,
                   fire_fdec=0.5, fire_alpha0=0.1, fire_falpha=0.99)


def pair(mu, separation, radii=(0.5, 0.5), side=20.0, **law):
    """Two grains on the x axis in the middle of a large periodic box."""
    c = side / 2
    pos = np.array([[c - separation / 2, c], [c + separation / 2, c]])
    return fricjam.Engine(pos, np.array(radii), box.square(side), fricjam.ContactLaw(mu=mu, **law))


def momentum_and_spin(e, origin):
    """Total linear momentum (2,) and angular momentum about ``origin``."""
    m = e.masses
    p = (m[:, None] * e.vel).sum(axis=0)
    r = e.pos - origin
    lz = np.sum(m * (r[:, 0] * e.vel[:, 1] - r[:, 1] * e.vel[:, 0])) + np.sum(e.inertia * e.omega)
    return p, lz


def packing_from_engine(engine, pressure_target=1e-3):
    """A hand-made Packing (flagged not converged) of an engine's current state."""
    c = engine.contacts()
    n = engine.n
    conv = fricjam.Convergence(False, 0, 0, 0, 0, True, 0, 0, 0, 0, 0, "hand-made")
    return fricjam.Packing(
        positions=engine.pos, radii=engine.radii, cell=engine.cell, angles=np.zeros(n),
        velocities=np.zeros((n, 2)), angular_velocities=np.zeros(n), contact_pairs=c.pairs,
        overlap=c.overlap, f_n=c.f_n, f_t=c.f_t, k_n=c.k_n, k_t=c.k_t,
        contact_history=c.history, law=engine.law, shape=engine.shape, density=engine.density,
        pressure_target=pressure_target, pressure=engine.pressure,
        phi=engine.packing_fraction(), stress=engine.stress(c), seed=0, protocol={},
        convergence=conv, version=fricjam.__version__)


def triangular_crystal(nx=6, ny=6, spacing=0.99, mu=0.0):
    """Equal discs (D = 1) on a triangular lattice of the given spacing in a periodic cell."""
    rows = []
    for j in range(ny):
        for i in range(nx):
            rows.append(((i + 0.5 * (j % 2)) * spacing, j * spacing * np.sqrt(3) / 2))
    cell = np.diag([nx * spacing, ny * spacing * np.sqrt(3) / 2])
    e = fricjam.Engine(np.array(rows) + 0.1, np.full(nx * ny, 0.5), cell, fricjam.ContactLaw(mu=mu))
    e.evaluate()
    return packing_from_engine(e)


def slipping(packing, every=3):
    """The packing with all but every ``every``-th contact set fully mobilized (f_t = mu f_n):
    an over-mobilized, sub-isostatic network under free slip."""
    f_t = np.where(np.arange(len(packing.f_t)) % every != 0, packing.mu * packing.f_n, 0.0)
    return packing.replace(f_t=f_t, contact_history=np.column_stack([f_t, packing.contact_history[:, 1:]]))
