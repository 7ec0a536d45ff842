"""Elastic moduli of a packing by linear response (``physics.md`` 6).

A homogeneous strain ``eps`` of the periodic cell moves every pair apart by the affine relative
displacement ``eps r_c`` (images follow).  In the engine's force kernel that is exactly a relative
displacement of the pair, so the affine load on the grains is read off the same per-contact
stiffness blocks ``K_c`` that make the dynamical matrix (:mod:`fricjam.analysis.dynamical`):

    Xi = dF/d eps at fixed q = - sum_c K_c[:, u_j] E(r_c)           (E(r) eps = eps r)

The grains then relax non-affinely, ``K dq = Xi eps`` (one grain's translation pinned to remove
the two global translations; sparse LU, which also serves the non-symmetric ``"full"`` matrix).
The stress ``sigma = (1/A) sum_c F_c (x) r_c`` (compression positive; F_c the force on j) changes by

    d sigma = (1/A) sum_c [dF_c (x) r_c + F_c (x) dr_c] - sigma tr(eps),
    dF_c = Xi_c[u_j] eps - K_c[u_j, :] dq_c,   dr_c = eps r_c + dq_j - dq_i

(the last term is the area change).  The elastic tensor ``C`` is the derivative of the mechanical
(tensile positive) stress ``-sigma`` in Voigt form, rows and columns (xx, yy, xy) with engineering
shear ``gamma = 2 eps_xy``.  The moduli (2D):

* bulk ``K = -(1/2) dp / d(eps_xx = eps_yy) = (C_11 + C_22 + C_12 + C_21) / 4``;
* shear ``G_1 = C_33`` (pure shear at 45 degrees, eps_xy), ``G_2 = (C_11 - C_12 - C_21 + C_22)
  / 4`` (pure shear along the axes), and ``G = (G_1 + G_2) / 2``, which averages the finite-N
  anisotropy.

``C`` is the derivative of the Cauchy stress (the Birch coefficients of a pre-stressed solid):
for the symmetric variants its lack of major symmetry is exactly the pre-stress,
``C_12 - C_21 = S_yy - S_xx`` and ``C_13 - C_31 = C_23 - C_32 = S_xy`` (S = -sigma), and (for a
symmetric K) the relaxation ``C_affine - C`` is symmetric positive semidefinite, so no modulus
rises above its affine value.  At low pressure ``G`` of a small packing can be negative: fixed-cell packings can be
unstable to shear of the cell (Dagois-Bohy et al., PRL 109, 095703, 2012).

**Two conventions for the moduli.**  ``C`` above (:attr:`Moduli.tensor`, and ``bulk``,
``shear``) is the stress-strain convention: the derivative of the Cauchy stress, which carries
pre-stress terms of order p.  The energy convention (:attr:`Moduli.energy_tensor`,
``energy_bulk``, ``energy_shear``) is the second derivative of the elastic energy per area with
respect to the Lagrangian strain, ``C^U_ijkl = (1/A) d^2 U / d eta_ij d eta_kl`` (relaxed).  The
two differ by the stress alone (Wallace, *Thermodynamics of Crystals*, 1972, eq. 2.38):
``C_ijkl = C^U_ijkl + (1/2)(S_ik d_jl + S_jk d_il + S_il d_jk + S_jl d_ik - 2 S_ij d_kl)``, S the
tension-positive stress; for a unit strain E the stress-strain response exceeds the energy one by
``S E + E S - S tr E``.  Under a pressure p (S = -p I) the bulk moduli agree and ``G^U = G + p``;
for the symmetric variants of a frictionless packing C^U is symmetric, a Hessian.

The affine (Born) values are the same expressions with ``dq = 0``.  Matrix options
(``variant``, ``friction``, ``mobilized``) are those of the dynamical matrix; for the exact
incremental response use ``variant="full"``.  A network with floppy modes beyond the two
translations (rattlers kept, or a sub-isostatic network, e.g. with ``mobilized="slip"``) or with
an unstable mode has no meaningful moduli: :class:`FloppyNetworkError` says how many.
"""

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla

from ..core.store import jsonable
from .dynamical import N_TRANSLATIONS, dynamical_matrix, unconverged_alias
from .modes import ZERO_TOL, spectrum_edge

#: unit strains of the Voigt basis (xx, yy, xy with engineering shear gamma = 1)
STRAINS = np.array([[[1.0, 0.0], [0.0, 0.0]],
                    [[0.0, 0.0], [0.0, 1.0]],
                    [[0.0, 0.5], [0.5, 0.0]]])


#: largest acceptable relative residual of the non-affine solve
RESIDUAL_MAX = 1e-6


class FloppyNetworkError(ValueError):
    """The network has zero or unstable modes besides the translations: no moduli."""


@dataclass(frozen=True)
class Moduli:
    """Elastic response of one packing.

    Attributes
    ----------
    tensor, affine_tensor : ndarray, shape (3, 3)
        Relaxed and affine elastic tensors C = -d sigma / d eps in Voigt form (xx, yy, xy;
        engineering shear) [E_eff]: the stress-strain convention.
    energy_tensor : ndarray, shape (3, 3)
        The relaxed tensor in the energy convention, C^U (module docstring).
    bulk, shear, shear_1, shear_2 : float
        K, G = (G_1 + G_2) / 2, G_1 (xy) and G_2 (xx - yy) of the relaxed tensor [E_eff].
    energy_bulk, energy_shear : float
        K and G of the energy-convention tensor (K^U = K under isotropic stress, G^U = G + p).
    affine_bulk, affine_shear : float
        The same from the affine tensor.
    pressure : float
        p / (E_eff <D>) of the packing.
    residual : float
        ||K dq - Xi|| of the non-affine solve, relative to the norm of the per-contact loads.
    stress_asymmetry : float
        max |d sigma_xy - d sigma_yx| / max |d sigma| over the three strains (torque balance).
    displacements : ndarray, shape (n_dof, 3)
        Non-affine response dq per unit strain (x, y[, s] per non-rattler).
    meta : dict
        Analysis options and network summary.
    """

    tensor: np.ndarray
    affine_tensor: np.ndarray
    bulk: float
    shear: float
    shear_1: float
    shear_2: float
    affine_bulk: float
    affine_shear: float
    pressure: float
    residual: float
    stress_asymmetry: float
    displacements: np.ndarray = field(repr=False)
    meta: dict = field(default_factory=dict)
    energy_tensor: np.ndarray = None
    energy_bulk: float = float("nan")
    energy_shear: float = float("nan")

    @property
    def bulk_scaled(self):
        """K / p^(1/3)."""
        return self.bulk / self.pressure ** (1 / 3)

    @property
    def shear_scaled(self):
        """G / p^(1/3)."""
        return self.shear / self.pressure ** (1 / 3)

    @property
    def ratio(self):
        """G / K."""
        return self.shear / self.bulk

    def summary(self):
        return jsonable({
            **self.meta, "pressure": self.pressure, "K": self.bulk, "G": self.shear,
            "G1": self.shear_1, "G2": self.shear_2, "K_affine": self.affine_bulk,
            "G_affine": self.affine_shear, "K/p^(1/3)": self.bulk_scaled,
            "G/p^(1/3)": self.shear_scaled, "G/K": self.ratio, "K_energy": self.energy_bulk,
            "G_energy": self.energy_shear, "G/K_energy": self.energy_shear / self.energy_bulk,
            "residual": self.residual,
            "stress_asymmetry": self.stress_asymmetry, "tensor": self.tensor.tolist(),
            "affine_tensor": self.affine_tensor.tolist(),
            "energy_tensor": self.energy_tensor.tolist(),
        })


def energy_convention(tensor, sigma):
    """The energy-convention tensor C^U of a stress-strain tensor C (module docstring).

    Parameters
    ----------
    tensor : ndarray, shape (3, 3)
        C = -d sigma / d eps, Voigt (xx, yy, xy; engineering shear).
    sigma : ndarray, shape (2, 2)
        The stress, compression positive (as :attr:`fricjam.Packing.stress`).

    Returns
    -------
    ndarray, shape (3, 3)
    """
    s = -np.asarray(sigma, dtype=float)  # tension positive
    s = 0.5 * (s + s.T)
    extra = np.stack([s @ e + e @ s - s * np.trace(e) for e in STRAINS])
    return np.asarray(tensor, dtype=float) - _voigt(-extra)


def moduli_from_tensor(c):
    """(K, G, G_1, G_2) of a Voigt tensor C (xx, yy, xy; engineering shear)."""
    bulk = (c[0, 0] + c[1, 1] + c[0, 1] + c[1, 0]) / 4
    g1 = c[2, 2]
    g2 = (c[0, 0] - c[0, 1] - c[1, 0] + c[1, 1]) / 4
    return float(bulk), float((g1 + g2) / 2), float(g1), float(g2)


@unconverged_alias
def elastic_moduli(packing, *matrix, check_floppy=True, options=None, **keywords):
    """Bulk and shear moduli and the elastic tensor of a packing by linear response.

    Parameters
    ----------
    packing : Packing
    *matrix, options, **keywords
        The matrix and its network: an :class:`~fricjam.analysis.options.AnalysisOptions` and
        fields of it over it, as for :func:`fricjam.analysis.dynamical.dynamical_matrix`.
    check_floppy : bool
        Count the zero and unstable modes of the dynamical matrix first (a sparse shift-invert
        solve for a few modes) and raise :class:`FloppyNetworkError` if there are more than the
        two translations.

    Returns
    -------
    Moduli
    """
    dm = dynamical_matrix(packing, *matrix, options=options, **keywords)
    net = dm.network
    if check_floppy:
        zero, negative, bound = spectrum_edge(dm, ZERO_TOL)
        if zero > N_TRANSLATIONS or negative:
            least = "at least " if bound else ""
            raise FloppyNetworkError(
                f"the network has {least}{zero - N_TRANSLATIONS} floppy mode(s) besides the 2 "
                f"translations and {negative} unstable mode(s) (N' = {net.n_grains}, "
                f"z = {net.z:.4f}, generalized z_iso = 3 + n_m = {net.z_iso_m:.4f}, rattlers "
                f"{'removed' if dm.options.remove_rattlers else 'kept'}): its moduli are not defined")
    c = dm.contacts
    d = c.d
    blocks, dof, r, f = c.blocks, c.dof, c.branch, c.force
    uj = [d, d + 1]
    # E(r): (C, 2, 3), affine relative displacement of each pair per unit Voigt strain
    e_r = np.einsum("kab,cb->cak", STRAINS, r)
    xi_c = -np.einsum("cmu,cuk->cmk", blocks[:, :, uj], e_r)  # (C, m, 3)
    n_dof = dm.n_dof
    xi = np.zeros((n_dof, 3))
    np.add.at(xi, dof, xi_c)
    # residual scale: the load before the cancellations of the sum over contacts
    dq, residual = _relax(dm.stiffness, xi, scale=float(np.linalg.norm(xi_c)))
    dq_c = dq[dof]  # (C, m, 3)
    area = abs(np.linalg.det(packing.cell))
    sigma = f.T @ r / area
    tr = np.trace(STRAINS, axis1=1, axis2=2)

    def stress_change(q_c):
        df = xi_c[:, uj] - np.einsum("cum,cmk->cuk", blocks[:, uj, :], q_c)
        dr = e_r + q_c[:, uj] - q_c[:, [0, 1]]
        ds = (np.einsum("cak,cb->kab", df, r) + np.einsum("ca,cbk->kab", f, dr)) / area
        return ds - sigma[None] * tr[:, None, None]

    ds = stress_change(dq_c)
    ds_aff = stress_change(np.zeros_like(dq_c))
    asym = float(np.max(np.abs(ds[:, 0, 1] - ds[:, 1, 0])) / np.max(np.abs(ds)))
    tensor, affine = _voigt(ds), _voigt(ds_aff)
    k, g, g1, g2 = moduli_from_tensor(tensor)
    k_aff, g_aff, _, _ = moduli_from_tensor(affine)
    energy = energy_convention(tensor, sigma)
    k_u, g_u, _, _ = moduli_from_tensor(energy)
    meta = {"n": packing.n, "mu": packing.mu, "pressure_target": packing.pressure_target,
            "seed": packing.seed, "variant": dm.variant, "friction": dm.friction,
            "mobilized": dm.mobilized,
            "tangential": packing.law.tangential, "network": net.summary()}
    return Moduli(tensor=tensor, affine_tensor=affine, bulk=k, shear=g, shear_1=g1,
                  shear_2=g2, affine_bulk=k_aff, affine_shear=g_aff, pressure=packing.pressure,
                  residual=residual, stress_asymmetry=asym, displacements=dq, meta=jsonable(meta),
                  energy_tensor=energy, energy_bulk=k_u, energy_shear=g_u)


def _voigt(ds):
    """-d sigma per unit strain (3, 2, 2) -> C (3, 3), the symmetric part of the stress."""
    return -np.stack([ds[:, 0, 0], ds[:, 1, 1], 0.5 * (ds[:, 0, 1] + ds[:, 1, 0])], axis=0)


def _relax(stiffness, load, scale):
    """Solve K dq = Xi with the first grain's translation pinned (dq = 0 there).

    The load sums to zero over grains (every contact's force change is an action-reaction pair),
    so it is orthogonal to the translational zero modes and the pinned system is regular for a
    rigid network.  Returns dq (n_dof, 3) and the residual ||K dq - Xi|| / scale of the full
    system.
    """
    n = stiffness.shape[0]
    free = np.arange(2, n)
    k_free = stiffness[free][:, free].tocsc()
    dq = np.zeros_like(load)
    try:
        dq[free] = spla.splu(k_free).solve(load[free])
    except RuntimeError as e:  # exactly singular: floppy
        raise FloppyNetworkError(f"the pinned stiffness matrix is singular ({e}): floppy network") from None
    residual = float(np.linalg.norm(stiffness @ dq - load) / scale)
    if not residual < RESIDUAL_MAX:
        raise FloppyNetworkError(f"the non-affine solve has residual {residual:.1e} (> "
                                 f"{RESIDUAL_MAX:g}): the network is (nearly) floppy")
    return dq, residual
