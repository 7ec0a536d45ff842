"""The DEM engine: the mutable state of one simulation and the Python side of the time stepper.

:class:`Engine` owns the arrays that :func:`fricjam.dem.integrate.advance` works on.  It is used by the
preparation protocol and by the tests; analyses take immutable :class:`fricjam.Packing` objects.
Radii are ``scale * radii0``: the radius-inflation protocol changes the scale only.
"""

import math

import numpy as np

from ..core import box as _box
from ..core.contact import N_HISTORY, ContactLaw
from ..core.contacts import evaluate_contacts
from ..core.forces import (
    N_BUFFER,
    N_RECORD,
    NO_STRAIN,
    Gather,
    GrainLoads,
    Increments,
    PairList,
    contact_forces,
    elastic_energy,
    incidence,
)
from ..core.grains import INERTIA_FACTOR, MASS_EXPONENT, check_shape, masses
from .integrate import (
    MODE_MD,
    N_SCALARS,
    NONFINITE,
    S_BUILDS,
    S_CONTACTS,
    S_DT,
    S_FIRE_AGE,
    S_FIRE_ALPHA,
    S_FIRE_DT,
    S_FIRE_NPOS,
    S_NEEDED,
    S_NPAIRS,
    S_PRESSURE,
    S_RATE,
    S_SCALE,
    S_SCALE_BUILD,
    S_STEPS,
    S_TIME,
    S_VIRIAL,
    State,
    advance,
    advance_threaded,
    rebuild,
    rebuild_threaded,
)
from .neighbors import OVERFLOW, remap_history
from .threads import (  # noqa: F401 (THREADED_MIN_N re-exported)
    THREADED_MIN_N,
    check_threads,
    default_threads,
    thread_count,
)


class NonFiniteError(FloatingPointError):
    """A position, force or torque stopped being finite.

    Attributes
    ----------
    step : int
        The step in which it happened (counted from the engine's start).
    stage : str or None
        The preparation stage, where known.
    """

    def __init__(self, step, stage=None):
        super().__init__(step, stage)
        self.step, self.stage = int(step), stage

    def __str__(self):
        where = f" during stage {self.stage!r}" if self.stage else ""
        return f"a position, force or torque became non-finite at step {self.step}{where}"


class Engine:
    """State of a 2D periodic DEM simulation of frictional grains.

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        Grain centres [length].
    radii : array_like, shape (N,)
        Reference radii ``R0`` [length]; the current radii are ``scale * R0``.
    cell : array_like, shape (2, 2)
        Periodic cell, columns are lattice vectors [length] (see :mod:`fricjam.core.box`).
    law : ContactLaw
    scale : float, optional
        Initial radius scale factor.
    shape : {"sphere", "disc"}, optional
        Grain shape for masses and inertia.
    density : float, optional
        Mass density.
    skin : float, optional
        Verlet skin in units of the mean reference diameter.
    angles, velocities, angular_velocities : array_like, optional
        Initial rotations [rad], velocities [length/time], angular velocities [rad/time].
    pairs, history : ndarray, optional
        Contact pairs (P, 2) and their history rows (P, 3), e.g. from a stored packing.
    threads : int, optional
        Threads of the time stepper (default :func:`fricjam.dem.threads.default_threads`).  The
        results are bit-identical for every thread count.
    """

    def __init__(self, positions, radii, cell, law, *, scale=1.0, shape="sphere", density=1.0,
                 skin=0.3, angles=None, velocities=None, angular_velocities=None, pairs=None,
                 history=None, threads=None):
        if not isinstance(law, ContactLaw):
            raise TypeError(f"law must be a ContactLaw, got {type(law).__name__}")
        check_shape(shape)
        pos = np.array(positions, dtype=np.float64, order="C")
        r0 = np.array(radii, dtype=np.float64)
        n = len(r0)
        if pos.shape != (n, 2):
            raise ValueError(f"positions must have shape (N, 2) = ({n}, 2), got {pos.shape}")
        if not np.all(np.isfinite(pos)) or not np.all(np.isfinite(r0)) or np.any(r0 <= 0):
            raise ValueError("positions must be finite and radii positive and finite")
        self.law = law
        self.shape = shape
        self.mass_exp = float(MASS_EXPONENT[shape])
        self._threads = default_threads(n) if threads is None else check_threads(threads)
        self.density = float(density)
        self.cell = np.array(cell, dtype=np.float64)
        self.cell_inv = np.linalg.inv(self.cell)
        self.skin = float(skin) * 2.0 * r0.mean()
        m0, i0 = masses(r0, shape, density)
        self.inv_ci = 1.0 / INERTIA_FACTOR[shape]

        def zeros(*s):
            return np.zeros(s)

        self.pos = pos
        self.vel = zeros(n, 2) if velocities is None else np.array(velocities, dtype=np.float64)
        self.theta = zeros(n) if angles is None else np.array(angles, dtype=np.float64)
        self.omega = zeros(n) if angular_velocities is None else np.array(angular_velocities, dtype=np.float64)
        self.force, self.torque, self.stiff = zeros(n, 2), zeros(n), zeros(n)
        self.du, self.dth = zeros(n, 2), zeros(n)
        self.r0 = r0
        self.radii = float(scale) * r0
        self.inv_m0, self.inv_i0 = 1.0 / m0, 1.0 / i0
        self.xb = pos.copy()
        self.sc = np.zeros(N_SCALARS)
        self.sc[S_SCALE] = self.sc[S_SCALE_BUILD] = float(scale)
        self._allocate(16 * n + 64)
        self._build()
        if pairs is not None and len(pairs):
            self._insert_history(np.asarray(pairs, dtype=np.int64), np.asarray(history, dtype=np.float64))
        self.sc[S_DT] = 0.0

    # -- arrays -------------------------------------------------------------------------------
    def _allocate(self, capacity):
        """(Re)allocate the pair arrays, keeping the current list and its history."""
        k = int(self.sc[S_NPAIRS])
        old = (self.pi[:k], self.pj[:k], self.hist[:k]) if hasattr(self, "pi") else None
        self.pi = np.zeros(capacity, dtype=np.int64)
        self.pj = np.zeros(capacity, dtype=np.int64)
        self.hist = np.zeros((capacity, N_HISTORY))
        if old is not None:
            self.pi[:k], self.pj[:k], self.hist[:k] = old
        self.spi = np.zeros(capacity, dtype=np.int64)
        self.spj = np.zeros(capacity, dtype=np.int64)
        self.shist = np.zeros((capacity, N_HISTORY))
        self.table = np.zeros((0, N_RECORD))  # the stepper never records (contacts() does)
        threaded = self.threads > 1
        self.first = np.zeros(len(self.r0) + 1 if threaded else 1, dtype=np.int64)
        self.offsets = np.zeros(len(self.r0) + 1 if threaded else 1, dtype=np.int64)
        self.entries = np.zeros(capacity if threaded else 1, dtype=np.int64)
        self.buf = np.zeros((capacity if threaded else 1, N_BUFFER))

    def _build(self):
        """Wrap the positions and rebuild the Verlet list with the stepper's own rebuild, growing
        the pair arrays until it fits."""
        build = rebuild_threaded if self.threads > 1 else rebuild
        while True:
            count, status = build(self.state, self.cell, self.cell_inv, self.skin, self.n_pairs)
            if status != OVERFLOW:
                break
            self._allocate(int(count * 1.25) + 64)
        self.sc[S_NPAIRS] = count
        self.sc[S_SCALE_BUILD] = self.sc[S_SCALE]
        self.sc[S_BUILDS] += 1

    def _insert_history(self, pairs, history):
        k = int(self.sc[S_NPAIRS])
        order = np.lexsort((pairs[:, 1], pairs[:, 0]))
        p, h = pairs[order], history[order]
        remap_history(PairList(p[:, 0].copy(), p[:, 1].copy(), h), len(p),
                      PairList(self.pi[:k], self.pj[:k], self.hist[:k]), k)

    @property
    def pairs(self):
        """The Verlet list and its contact history (:class:`fricjam.core.forces.PairList`; the
        first ``sc[S_NPAIRS]`` rows in use)."""
        return PairList(self.pi, self.pj, self.hist)

    @property
    def gather(self):
        """The threaded force loop's incidence list (:class:`fricjam.core.forces.Gather`)."""
        return Gather(self.first, self.offsets, self.entries, self.buf)

    @property
    def loads(self):
        """Forces, torques and stiffness sums per grain (:class:`fricjam.core.forces.GrainLoads`)."""
        return GrainLoads(self.force, self.torque, self.stiff)

    @property
    def state(self):
        """The arrays the stepper takes (:class:`fricjam.dem.integrate.State`)."""
        return State(pos=self.pos, vel=self.vel, theta=self.theta, omega=self.omega, r0=self.r0,
                     radii=self.radii, inv_m0=self.inv_m0, inv_i0=self.inv_i0, xb=self.xb,
                     loads=self.loads, moved=Increments(self.du, self.dth, NO_STRAIN),
                     pairs=self.pairs, scratch=PairList(self.spi, self.spj, self.shist),
                     gather=self.gather, table=self.table)

    # -- stepping -----------------------------------------------------------------------------
    def evaluate(self, du=None, dtheta=None, affine=NO_STRAIN):
        """Recompute forces at the current positions, advancing the contact history by the given
        increments (zero by default, which leaves a consistent history unchanged); ``affine`` is
        the affine part of the relative displacements (see :func:`fricjam.core.forces.contact_forces`).

        Returns the contact virial sum f_n r.
        """
        n = len(self.r0)
        self.du[:] = 0.0 if du is None else du
        self.dth[:] = 0.0 if dtheta is None else dtheta
        virial, ncont = contact_forces(self.pos, self.radii, self.cell, self.cell_inv, self.pairs,
                                       int(self.sc[S_NPAIRS]), Increments(self.du, self.dth, affine),
                                       self.law.params(), self.inv_ci, self.loads, self.table)
        self.sc[S_VIRIAL] = virial
        self.sc[S_CONTACTS] = ncont
        self.sc[S_PRESSURE] = self.pressure_from_virial(virial)
        self.sc[S_RATE] = float(np.max(self.stiff * self.inv_m0)) / self.scale**self.mass_exp if n else 0.0
        return virial

    def displace(self, du, dtheta=None):
        """Move grains by ``du`` (N, 2) and rotate them by ``dtheta`` (N,), then update the
        contacts with these increments (a quasi-static step, no dynamics)."""
        du = np.asarray(du, dtype=np.float64)
        dth = np.zeros(len(self.r0)) if dtheta is None else np.asarray(dtheta, dtype=np.float64)
        self.pos += du
        self.theta += dth
        self._maybe_rebuild()
        return self.evaluate(du, dth)

    def strain(self, eps):
        """Apply a homogeneous strain: cell ``H -> (I + eps) H`` and positions ``x -> (I + eps) x``
        (periodic images follow), then update the contacts with the affine relative
        displacements ``eps r`` of every pair, boundary-crossing ones included.

        Parameters
        ----------
        eps : array_like, shape (2, 2)
            Displacement gradient [dimensionless], |eps_ab| <= 0.1 (one affine step must not
            bring unlisted pairs into contact).  Symmetric for a pure strain; an antisymmetric
            part rotates the pairs but not the grains, which loads the tangential springs.
        """
        eps = np.asarray(eps, dtype=np.float64)
        if eps.shape != (2, 2) or not np.all(np.isfinite(eps)):
            raise ValueError(f"eps must be a finite 2 x 2 matrix, got {eps!r}")
        if np.abs(eps).max() > 0.1:
            raise ValueError(f"eps must have |eps_ab| <= 0.1 for one affine step, got {eps.tolist()}; "
                             "apply a larger strain in steps")
        a = np.eye(2) + eps
        self.pos[:] = self.pos @ a.T
        self.cell = _box.strained(self.cell, eps)
        self.cell_inv = np.linalg.inv(self.cell)
        self.evaluate(affine=np.eye(2) - np.linalg.inv(a))
        # the list stays valid for strains << skin / cutoff; rebuild so the skin is whole again
        self._build()

    def set_scale(self, scale):
        """Change the radius scale factor (an affine radius rescale, no grain motion)."""
        self.sc[S_SCALE] = float(scale)
        self.radii[:] = float(scale) * self.r0
        self._maybe_rebuild()
        self.evaluate()

    def _maybe_rebuild(self):
        d = np.sqrt(np.max(np.sum((self.pos - self.xb) ** 2, axis=1)))
        growth = 2.0 * max(self.scale - self.sc[S_SCALE_BUILD], 0.0) * self.r0.max()
        if 2 * d + growth > self.skin:
            self._build()

    def run(self, n_steps, control):
        """Advance ``n_steps`` time steps under ``control`` (:class:`fricjam.dem.integrate.Control`).

        Raises
        ------
        NonFiniteError
            At the first step in which a position, force or torque is not finite (the state is
            left as that step made it).
        """
        if self.sc[S_DT] == 0.0:
            self.evaluate()
            self._init_dt(control)
        law = self.law.params()
        remaining = int(n_steps)
        kernel = advance if self.threads == 1 else advance_threaded
        with thread_count(self.threads):
            while remaining > 0:
                start = self.sc[S_STEPS]
                p_norm = 1.0 / (2.0 * self.area * self.law.e_eff * 2.0 * self.r0.mean())
                status = kernel(self.state, control, law, self.inv_ci, self.mass_exp, self.cell,
                                self.cell_inv, p_norm, self.sc, remaining)
                remaining -= int(self.sc[S_STEPS] - start)
                if status == OVERFLOW:
                    self._allocate(int(self.sc[S_NEEDED] * 1.25) + 64)
                elif status == NONFINITE:
                    raise NonFiniteError(self.steps)

    def _init_dt(self, control):
        rate = max(self.sc[S_RATE], control.rate_floor)
        if control.dt_fixed > 0:
            self.sc[S_DT] = control.dt_fixed
        else:
            self.sc[S_DT] = control.c_dt / math.sqrt(rate)
        self.reset_fire(control, stop=False)

    def reset_dt(self, control):
        """Restart the time step of damped dynamics from the current stiffness (e.g. after FIRE,
        whose steps are longer); a no-op before the first run, which starts it anyway."""
        if self.sc[S_DT] == 0.0:
            return
        rate = max(self.sc[S_RATE], control.rate_floor)
        self.sc[S_DT] = control.dt_fixed if control.dt_fixed > 0 else control.c_dt / math.sqrt(rate)

    def reset_fire(self, control, stop=True):
        """Start FIRE afresh: initial time step and mixing, and (``stop``) zero velocities."""
        if stop:
            self.vel[:] = 0.0
            self.omega[:] = 0.0
        rate = max(self.sc[S_RATE], control.rate_floor)
        self.sc[S_FIRE_DT] = control.c_dt / math.sqrt(rate)
        self.sc[S_FIRE_ALPHA] = control.fire_alpha0
        self.sc[S_FIRE_NPOS] = 0.0
        self.sc[S_FIRE_AGE] = 0.0
        if control.mode != MODE_MD and control.dt_fixed <= 0:
            self.sc[S_DT] = self.sc[S_FIRE_DT]

    #: the arrays of :meth:`snapshot`, beside the pair arrays
    SNAPSHOT = ("pos", "vel", "theta", "omega", "force", "torque", "stiff", "du", "dth", "r0",
                "radii", "xb", "cell", "sc")

    def snapshot(self):
        """Everything the next steps depend on, as a dict of arrays (copies) and scalars.

        :meth:`from_snapshot` rebuilds an engine that continues bit for bit.
        """
        k = self.n_pairs
        snap = {name: np.array(getattr(self, name)) for name in self.SNAPSHOT}
        snap.update(pi=self.pi[:k].copy(), pj=self.pj[:k].copy(), hist=self.hist[:k].copy(),
                    skin=np.float64(self.skin), shape=self.shape, density=np.float64(self.density))
        return snap

    @classmethod
    def from_packing(cls, packing, skin=0.3, threads=None):
        """An engine continuing ``packing`` (a :class:`fricjam.core.packing.Packing`) with its
        contact history: the same positions, rotations, velocities and contact pairs."""
        return cls(packing.positions, packing.radii, packing.cell, packing.law,
                   shape=packing.shape, density=packing.density, skin=skin,
                   angles=packing.angles, velocities=packing.velocities,
                   angular_velocities=packing.angular_velocities, pairs=packing.contact_pairs,
                   history=packing.contact_history, threads=threads)

    @classmethod
    def from_snapshot(cls, snap, law, threads=None):
        """The engine of a :meth:`snapshot`, with the contact law ``law`` (not part of it)."""
        r0 = np.asarray(snap["r0"], dtype=np.float64)
        e = cls(snap["pos"], r0, snap["cell"], law, shape=str(snap["shape"]),
                density=float(snap["density"]), skin=float(snap["skin"]) / (2.0 * r0.mean()),
                threads=threads)
        k = len(snap["pi"])
        if k > len(e.pi):
            e.sc[S_NPAIRS] = 0  # nothing of the fresh list to keep
            e._allocate(int(k * 1.25) + 64)
        for name in cls.SNAPSHOT:
            getattr(e, name)[...] = snap[name]
        e.skin = float(snap["skin"])
        e.cell_inv = np.linalg.inv(e.cell)
        e.pi[:k], e.pj[:k], e.hist[:k] = snap["pi"], snap["pj"], snap["hist"]
        if e.threads > 1:
            incidence(e.n, e.pairs, k, e.gather)
        return e

    def rescaled(self):
        """A new engine with every length divided by the radius scale (mean diameter <D0>).

        Positions, cell and radii scale by 1/s, forces (and the stored tangential force) by 1/s^2,
        time by 1/s: velocities are unchanged and angular velocities scale by s.  The
        dimensionless pressure p / (E_eff <D>) and the ratios f_t / f_n are invariant.
        """
        s = self.scale
        k = self.n_pairs
        hist = self.hist[:k].copy()
        hist[:, 0] /= s * s
        hist[:, 1:] /= s
        pairs = np.stack([self.pi[:k], self.pj[:k]], axis=1)
        e = Engine(_box.wrap(self.pos / s, self.cell / s), self.r0, self.cell / s, self.law,
                   shape=self.shape, density=self.density, skin=self.skin / (2.0 * self.r0.mean()),
                   angles=self.theta, velocities=self.vel, angular_velocities=self.omega * s,
                   pairs=pairs, history=hist, threads=self.threads)
        e.evaluate()
        return e

    # -- observables --------------------------------------------------------------------------
    @property
    def threads(self):
        """Threads of the time stepper (fixed at construction: the threaded loops' buffers are
        sized for it)."""
        return self._threads

    @property
    def n(self):
        return len(self.r0)

    @property
    def scale(self):
        return float(self.sc[S_SCALE])

    @property
    def steps(self):
        return int(self.sc[S_STEPS])

    @property
    def time(self):
        return float(self.sc[S_TIME])

    @property
    def dt(self):
        return float(self.sc[S_DT])

    @property
    def n_pairs(self):
        return int(self.sc[S_NPAIRS])

    @property
    def n_builds(self):
        return int(self.sc[S_BUILDS])

    @property
    def area(self):
        return _box.area(self.cell)

    @property
    def mean_diameter(self):
        return 2.0 * float(self.radii.mean())

    def pressure_from_virial(self, virial):
        """p / (E_eff <D>) from the contact virial sum f_n r."""
        return virial / (2.0 * self.area * self.law.e_eff * self.mean_diameter)

    @property
    def pressure(self):
        """Dimensionless contact pressure p / (E_eff <D>) of the last force evaluation."""
        return float(self.sc[S_PRESSURE])

    @property
    def masses(self):
        """Masses at the current radius scale, shape (N,) [mass]."""
        return 1.0 / (self.inv_m0 * self.scale**-self.mass_exp)

    @property
    def inertia(self):
        """Moments of inertia at the current radius scale, shape (N,) [mass * length^2]."""
        return 1.0 / (self.inv_i0 * self.scale ** -(self.mass_exp + 2))

    def kinetic_energy(self):
        """Translational plus rotational kinetic energy [force * length]."""
        return 0.5 * float(np.sum(self.masses[:, None] * self.vel**2) + np.sum(self.inertia * self.omega**2))

    def elastic_energy(self):
        """Hertz (normal) elastic energy of all contacts [force * length]."""
        return elastic_energy(self.pos, self.radii, self.cell, self.cell_inv, self.pairs,
                              int(self.sc[S_NPAIRS]), self.law.params())

    def packing_fraction(self):
        """Area fraction of the discs of radius R: sum pi R^2 / A."""
        return float(np.pi * np.sum(self.radii**2) / self.area)

    def contacts(self):
        """The current contacts (overlapping pairs of the neighbour list), evaluated without
        changing state (:func:`fricjam.core.contacts.evaluate_contacts`).

        Returns
        -------
        Contacts
        """
        k = int(self.sc[S_NPAIRS])
        pairs = np.stack([self.pi[:k], self.pj[:k]], axis=1)
        return evaluate_contacts(self.pos, self.radii, self.cell, self.law, pairs, self.hist[:k],
                                 self.shape)

    def stress(self, contacts=None):
        """Contact stress tensor (:meth:`fricjam.core.contacts.Contacts.stress`), (2, 2)."""
        return (self.contacts() if contacts is None else contacts).stress(self.area)
