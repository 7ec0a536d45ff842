"""Small builders shared by the tests."""

import numpy as np

import fricjam
from fricjam import box
from fricjam.integrate import MODE_MD, Control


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
