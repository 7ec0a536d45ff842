"""Grain sizes, masses and moments of inertia.

Grains are 3D spheres of unit density moving in a plane (the seed paper's choice, project
default): ``m = (pi/6) rho D^3`` and ``I = (2/5) m R^2``.  Discs (``m = pi rho R^2``,
``I = m R^2 / 2``) are the alternative.  We write ``I = c_I m R^2``.
"""

import math

import numpy as np

#: c_I = I / (m R^2) per grain shape
INERTIA_FACTOR = {"sphere": 0.4, "disc": 0.5}
#: masses scale as R^MASS_EXPONENT at fixed density (moments of inertia as R^(MASS_EXPONENT + 2))
MASS_EXPONENT = {"sphere": 3, "disc": 2}
#: size distributions understood by :func:`diameters`
DISTRIBUTIONS = ("uniform", "bidisperse")


def masses(radii, shape="sphere", density=1.0):
    """Masses and moments of inertia of grains.

    Parameters
    ----------
    radii : ndarray, shape (N,)
        Radii [length].
    shape : {"sphere", "disc"}
    density : float
        Mass density rho [mass / length^3 for spheres, mass / length^2 for discs].

    Returns
    -------
    m : ndarray, shape (N,)
        Masses [mass].
    inertia : ndarray, shape (N,)
        Moments of inertia about the axis normal to the plane [mass * length^2].
    """
    check_shape(shape)
    r = np.asarray(radii, dtype=np.float64)
    prefactor = (4.0 / 3.0) * math.pi if shape == "sphere" else math.pi
    m = prefactor * density * r ** MASS_EXPONENT[shape]
    return m, INERTIA_FACTOR[shape] * m * r**2


def check_shape(shape):
    """Raise ValueError unless ``shape`` names a grain shape."""
    if shape not in INERTIA_FACTOR:
        raise ValueError(f"shape must be one of {sorted(INERTIA_FACTOR)}, got {shape!r}")


def diameters(n, rng, distribution="uniform", dmin=0.8, dmax=1.2, size_ratio=1.4):
    """Draw grain diameters, normalized to a number-mean diameter of exactly 1.

    Parameters
    ----------
    n : int
        Number of grains.
    rng : numpy.random.Generator
    distribution : {"uniform", "bidisperse"}
        ``"uniform"``: D uniform in [dmin, dmax] (default [0.8, 1.2]); ``"bidisperse"``: a 50:50 mix
        (``n // 2`` small grains) with diameter ratio ``size_ratio`` (1.4), in random order.
    dmin, dmax : float
        Bounds of the uniform law, before normalization.
    size_ratio : float
        Large / small diameter of the bidisperse mix.

    Returns
    -------
    ndarray, shape (n,)
        Diameters with mean 1 [length = <D>].
    """
    if distribution == "uniform":
        if not (0 < dmin <= dmax):
            raise ValueError(f"need 0 < dmin <= dmax, got dmin={dmin!r}, dmax={dmax!r}")
        d = rng.uniform(dmin, dmax, size=n)
    elif distribution == "bidisperse":
        if not size_ratio >= 1:
            raise ValueError(f"size_ratio must be >= 1, got {size_ratio!r}")
        d = np.where(np.arange(n) < n // 2, 1.0, size_ratio)
        rng.shuffle(d)
    else:
        raise ValueError(f"distribution must be one of {DISTRIBUTIONS}, got {distribution!r}")
    return d / d.mean()
