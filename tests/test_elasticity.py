"""Affine strain, linear-response moduli and the strain experiment (issue 4)."""

import math
from dataclasses import replace

import numpy as np
import pytest
from helpers import slipping, triangular_crystal

import fricjam
from fricjam.analysis.elasticity import FloppyNetworkError, elastic_moduli
from fricjam.analysis.strain import strain_experiment
from fricjam.core import box
from fricjam.dem.settings import Tolerances


@pytest.fixture(scope="module")
def packings():
    """Converged N = 64 packings at mu = 0, 0.1, 1 and p = 1e-3, 1e-2."""
    out = {}
    for mu in (0.0, 0.1, 1.0):
        for p in (1e-3, 1e-2):
            pk = fricjam.prepare(64, mu, p, seed=11)
            assert pk.converged
            out[mu, p] = pk
    return out


def test_strain_moves_images_and_boundary_pairs_get_the_affine_slip():
    """Two pairs with the same geometry, one inside the cell and one across its boundary, get
    the same tangential increment -k_t t . (eps r) from a shear of the cell."""
    side, r = 10.0, 0.99
    pos = np.array([[2.0, 5.0], [2.0 + r, 5.0], [side - r / 2, 8.0], [r / 2, 8.0]])
    e = fricjam.Engine(pos, np.full(4, 0.5), box.square(side), fricjam.ContactLaw(mu=math.inf))
    e.evaluate()
    eps = np.array([[0.0, 1e-6], [1e-6, 0.0]])
    cell0 = e.cell.copy()
    e.strain(eps)
    np.testing.assert_allclose(e.cell, (np.eye(2) + eps) @ cell0, rtol=1e-15)
    c = e.contacts()
    assert len(c.f_t) == 2
    n = c.normal
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    rvec = c.distance[:, None] * n
    expected = -c.k_t * np.einsum("ca,ab,cb->c", t, eps, rvec)
    np.testing.assert_allclose(c.f_t, expected, rtol=1e-6)
    assert abs(c.f_t[0]) > 1e-8 and c.f_t[0] == pytest.approx(c.f_t[1], rel=1e-6)


def test_triangular_crystal_has_the_analytic_moduli():
    """Equal frictionless discs, spacing a < D: per grain 3 bonds of stiffness k and force f,
    p = sqrt(3) f / a, and (no non-affine relaxation by inversion symmetry)
    K = (sqrt 3 / 2) k + p / 2, G_1 = G_2 = (sqrt 3 / 4) k - (3/4) p."""
    a = 0.99
    pk = triangular_crystal(6, 6, a)
    delta = 1.0 - a
    k = 2.0 * math.sqrt(0.25 * delta)  # k_n = 2 E_eff sqrt(R* delta), R* = 1/4
    f = (4.0 / 3.0) * math.sqrt(0.25) * delta**1.5
    p = math.sqrt(3) * f / a
    assert pk.pressure == pytest.approx(p, rel=1e-12)
    m = elastic_moduli(pk, allow_unconverged=True)
    assert m.bulk == pytest.approx(math.sqrt(3) / 2 * k + p / 2, rel=1e-10)
    for g in (m.shear_1, m.shear_2, m.shear):
        assert g == pytest.approx(math.sqrt(3) / 4 * k - 0.75 * p, rel=1e-10)
    assert np.abs(m.displacements).max() < 1e-10 * k  # no non-affine motion
    # the energy convention, (1/A) d^2 U / d eta^2 of the central-force lattice: the Born sums
    # give K^U = 2 b and G^U = b with b = (1/8A) sum (k r^2 + f r), i.e. G^U = K^U / 2
    assert m.energy_bulk == pytest.approx(math.sqrt(3) / 2 * k + p / 2, rel=1e-10)
    assert m.energy_shear == pytest.approx(math.sqrt(3) / 4 * k + p / 4, rel=1e-10)
    assert m.energy_shear - m.shear == pytest.approx(p, rel=1e-9)
    s = strain_experiment(pk, 1e-8, allow_unconverged=True)
    assert s.bulk == pytest.approx(m.bulk, rel=1e-5) and s.shear == pytest.approx(m.shear, rel=1e-5)


@pytest.mark.parametrize("mu", [0.0, 0.1, 1.0])
@pytest.mark.parametrize("p", [1e-3, 1e-2])
def test_linear_response_agrees_with_the_strain_experiment(packings, mu, p):
    pk = packings[mu, p]
    # eps far below the smallest gap of near-contacts (~1e-7 here) and the
    # distance of stuck contacts from their cap; both are checked
    exp = strain_experiment(pk, 1e-8)
    assert exp.contacts_changed == 0 and exp.would_slide == 0
    scale = max(abs(exp.shear), 0.1 * exp.bulk)  # G of a 64-grain cell can be near zero
    # frictionless: the response is linear and the matrix exact (agreement ~1e-6, while dropping
    # the area term would cost p / K ~ 2%); frictional: the default rescale rule makes + and -
    # follow different branches (up to ~1.3% in K at mu = 1), hence the 2%
    rel = 1e-4 if mu == 0 else 0.02
    for variant in ("leiden", "full"):
        lr = elastic_moduli(pk, variant)
        assert lr.residual < 1e-10
        assert lr.bulk == pytest.approx(exp.bulk, rel=rel)
        assert abs(lr.shear - exp.shear) < rel * scale
    if mu > 0:
        # with the linear force-increment rule the experiment is the full Jacobian exactly
        # (the default rule rescales f_t on unloading, a piecewise-linear law)
        tight = Tolerances(force=1e-12, torque=1e-12)
        exact = strain_experiment(pk, 1e-9, law=replace(pk.law, tangential="mindlin/force"),
                                  tolerances=tight)
        assert exact.contacts_changed == 0 and exact.would_slide == 0
        full = elastic_moduli(pk, "full")
        np.testing.assert_allclose(exact.tensor, full.tensor, atol=1e-5 * np.abs(full.tensor).max())


def smallest_gap(pk):
    """The smallest surface gap between two grains that do not touch [<D>]."""
    from fricjam.dem.neighbors import neighbor_pairs

    pairs = neighbor_pairs(pk.positions, pk.radii, pk.cell, skin=0.05)
    s = (pk.positions[pairs[:, 1]] - pk.positions[pairs[:, 0]]) @ np.linalg.inv(pk.cell).T
    d = (s - np.rint(s)) @ pk.cell.T
    gap = np.sqrt((d**2).sum(axis=1)) - pk.radii[pairs].sum(axis=1)
    return gap[gap > 0].min()


@pytest.mark.parametrize("tangential,lever_arm", [("mindlin", "overlap"), ("mindlin/force", "radius"),
                                                   ("mindlin/force", "proportional")])
def test_full_response_is_exact_for_other_laws(tangential, lever_arm):
    """The f_t / 2 delta term of the displacement rule and the lever-rate terms, against DEM."""
    law = fricjam.ContactLaw(mu=0.5, tangential=tangential, lever_arm=lever_arm)
    pk = fricjam.prepare(64, None, 1e-3, seed=6, law=law)
    assert pk.converged
    # no pair may be within reach of touching: a gap that closes under one sign of the strain
    # makes the response non-analytic (seed 5 of the mindlin/force packing has a gap of 8e-9)
    assert smallest_gap(pk) > 1e3 * 1e-9
    exp = strain_experiment(pk, 1e-9, tolerances=Tolerances(force=1e-12, torque=1e-12))
    assert exp.contacts_changed == 0 and exp.would_slide == 0
    full = elastic_moduli(pk, "full")
    np.testing.assert_allclose(exp.tensor, full.tensor, atol=1e-5 * np.abs(full.tensor).max())


def test_energy_convention_tensor_is_a_hessian(frictionless_packing, frictional_packing):
    """C^U of a frictionless packing is symmetric (a second derivative of the energy) while C
    carries the pre-stress asymmetry; the bulk moduli agree and G^U - G is the pressure."""
    for pk in (frictionless_packing, frictional_packing):
        m = elastic_moduli(pk)
        c, u = m.tensor, m.energy_tensor
        if pk.mu == 0:
            assert np.abs(u - u.T).max() < 1e-12 * np.abs(u).max()
            assert np.abs(c - c.T).max() > 1e3 * np.abs(u - u.T).max()
        s = -pk.stress
        assert u[0, 1] - c[0, 1] == pytest.approx(s[0, 0], rel=1e-9)  # C^U_12 = C_12 + S_xx
        assert u[1, 0] - c[1, 0] == pytest.approx(s[1, 1], rel=1e-9)
        assert m.energy_bulk == pytest.approx(m.bulk, rel=1e-12)
        assert m.energy_shear - m.shear == pytest.approx(pk.pressure, rel=1e-3)


def test_tensor_symmetries_and_relaxation_lowers_moduli(frictional_packing, frictionless_packing):
    for pk in (frictional_packing, frictionless_packing):
        s = -pk.stress  # tensile stress
        for variant in ("leiden", "unstressed"):
            m = elastic_moduli(pk, variant)
            c, scale = m.tensor, np.abs(m.tensor).max()
            expected = np.array([[0, s[1, 1] - s[0, 0], s[0, 1]],
                                 [s[0, 0] - s[1, 1], 0, s[0, 1]],
                                 [-s[0, 1], -s[0, 1], 0]])
            np.testing.assert_allclose(c - c.T, expected, atol=1e-12 * scale)
            soft = m.affine_tensor - m.tensor
            np.testing.assert_allclose(soft, soft.T, atol=1e-12 * scale)
            assert np.linalg.eigvalsh(soft).min() > -1e-12 * scale  # so K <= K_aff, G <= G_aff
        full = elastic_moduli(pk, "full")
        assert full.stress_asymmetry < 1e-10  # the exact response keeps torque balance


def test_floppy_networks_are_reported(frictional_packing):
    with pytest.raises(FloppyNetworkError, match="floppy mode"):
        elastic_moduli(frictional_packing, remove_rattlers=False)
    with pytest.raises(FloppyNetworkError, match=r"at least \d+ floppy mode.*z_iso = 3 \+ n_m = 4\.\d+"):
        elastic_moduli(slipping(frictional_packing), "unstressed", mobilized="slip")
    with pytest.raises(FloppyNetworkError, match="singular|residual"):  # no check: the solve fails
        elastic_moduli(slipping(frictional_packing), "unstressed", mobilized="slip", check_floppy=False)


def test_bad_elasticity_input(frictional_packing):
    for eps in (-1e-7, 1e-2):  # the mean overlap here is ~1.3e-2
        with pytest.raises(ValueError, match=r"eps must be in \(0, 0\.00\d+\] \(a tenth of the mean overlap\)"):
            strain_experiment(frictional_packing, eps)
    with pytest.raises(ValueError, match="reads a different spring history"):
        strain_experiment(frictional_packing, 1e-8, law=replace(frictional_packing.law, tangential="mindlin"))
    with pytest.raises(ValueError, match="missed the tolerances within 10 steps"):
        strain_experiment(frictional_packing, 1e-8, max_steps=10)
    with pytest.raises(ValueError, match="mobilized must be one of"):
        strain_experiment(frictional_packing, 1e-7, mobilized="slip")
    with pytest.raises(ValueError, match="variant must be one of"):
        elastic_moduli(frictional_packing, "symmetric")
    bad = frictional_packing.replace(convergence=replace(frictional_packing.convergence, converged=False))
    for fn in (elastic_moduli, strain_experiment):
        with pytest.raises(ValueError, match="not converged"):
            fn(bad)
    e = fricjam.Engine(np.zeros((1, 2)) + 1.0, [0.5], box.square(5.0), fricjam.ContactLaw(mu=0.0))
    with pytest.raises(ValueError, match="eps must be a finite 2 x 2"):
        e.strain(np.eye(3))
    with pytest.raises(ValueError, match=r"\|eps_ab\| <= 0\.1"):
        e.strain(0.2 * np.eye(2))


def test_g_is_the_average_over_shear_orientations_of_an_anisotropic_packing(frictional_packing):
    """G is the pure-shear modulus averaged over the orientation theta of the shear axes,
    G(theta) = v(theta) . C v(theta) with v = (cos 2theta, -cos 2theta, 2 sin 2theta) / 2 the
    Voigt strain of unit pure shear, computed here from the tensor alone; the packing is
    anisotropic (G_1 and G_2 differ by more than the tolerance), so G_xy alone would fail."""
    from fricjam.analysis.elasticity import elastic_moduli

    m = elastic_moduli(frictional_packing)
    theta = np.linspace(0, np.pi / 2, 400, endpoint=False)
    v = 0.5 * np.stack([np.cos(2 * theta), -np.cos(2 * theta), 2 * np.sin(2 * theta)])
    g_theta = np.einsum("it,ij,jt->t", v, m.tensor, v)
    assert g_theta[0] == pytest.approx(m.shear_2, rel=1e-12)  # shear along the axes
    assert g_theta[200] == pytest.approx(m.shear_1, rel=1e-12)  # at 45 degrees: eps_xy
    assert abs(m.shear_1 - m.shear_2) > 0.05 * abs(m.shear)
    assert m.shear == pytest.approx(g_theta.mean(), rel=1e-12)
    assert m.energy_shear == pytest.approx(np.einsum("it,ij,jt->t", v, m.energy_tensor, v).mean(),
                                           rel=1e-12)
