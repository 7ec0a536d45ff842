"""Invariants of the DEM engine: per-step force laws, objectivity, energy, virial, neighbour lists."""

import math

import numpy as np
import pytest
from helpers import control, pair

import fricjam
from fricjam.core import box
from fricjam.dem.engine import Engine
from fricjam.dem.integrate import MODE_MD
from fricjam.dem.neighbors import neighbor_pairs
from fricjam.dem.prepare import random_start
from fricjam.dem.protocol import _control
from fricjam.dem.settings import Protocol


def brute_pairs(pos, radii, cell, skin):
    """All pairs closer than R_i + R_j + skin by an O(N^2) minimum-image search."""
    hinv = np.linalg.inv(cell)
    d = pos[None, :, :] - pos[:, None, :]
    s = d @ hinv.T
    s -= np.rint(s)
    d = s @ cell.T
    r = np.sqrt((d**2).sum(-1))
    i, j = np.nonzero(np.triu(r < radii[:, None] + radii[None, :] + skin, k=1))
    return np.stack([i, j], axis=1)


@pytest.mark.parametrize("seed", range(6))
def test_cell_list_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = 400
    side = 20.0
    radii = rng.uniform(0.4, 0.6, n)
    pos = rng.uniform(0, side, (n, 2))
    # particles on cell and box boundaries (cells are >= 2 R_max + skin = 1.5 wide here)
    width = side / int(side // 1.5)
    pos[:8] = [[0, 0], [side - 1e-13, 0.3], [width, width], [2 * width, 5.0], [side - 1e-13, side - 1e-13],
               [0.0, 2 * width - 1e-15], [3 * width, 0.0], [side / 2, side - 1e-12]]
    cell = box.square(side)
    if seed % 2:  # a sheared and stretched cell
        cell = box.strained(cell, np.array([[0.05, 0.08], [0.08, -0.03]]))
        pos = pos @ cell.T / side
    got = neighbor_pairs(pos, radii, cell, skin=0.3)
    want = brute_pairs(pos, radii, cell, 0.3)
    assert len(want) > n  # a dense enough test
    assert np.array_equal(got, want)


def test_crowded_cells_equal_brute_force():
    """A skin of 1.5 <D> gives the first grains more than 16 partners j > i, each inserted in
    order into its grain's rows."""
    rng = np.random.default_rng(7)
    n, side, skin = 900, 30.0, 1.5
    radii = rng.uniform(0.4, 0.6, n)
    pos = rng.uniform(0, side, (n, 2))
    cell = box.square(side)
    want = brute_pairs(pos, radii, cell, skin)
    assert np.bincount(want[:, 0]).max() > 16  # long rows
    assert np.array_equal(neighbor_pairs(pos, radii, cell, skin), want)


def test_small_box_uses_all_pairs():
    rng = np.random.default_rng(1)
    pos = rng.uniform(0, 3.0, (12, 2))
    radii = np.full(12, 0.5)
    cell = box.square(3.0)
    assert np.array_equal(neighbor_pairs(pos, radii, cell, 0.2), brute_pairs(pos, radii, cell, 0.2))


def frictional_compression(mu, steps=300, n=64, seed=2):
    """A frictional engine mid-inflation, advanced one step at a time (yields after each)."""
    pr = Protocol()
    e = random_start(n, fricjam.ContactLaw(mu=mu), pr, seed)
    ctl = _control(e, pr, 1e-2, e.law, MODE_MD, True)
    e.run(12000, ctl)  # into the jammed, compressing regime
    for _ in range(steps):
        e.run(1, _control(e, pr, 1e-2, e.law, MODE_MD, True))
        yield e


@pytest.mark.parametrize("mu", [0.1, 1.0])
def test_every_step_of_a_compressed_frictional_run(mu):
    slid = 0
    for e in frictional_compression(mu):
        c = e.contacts()
        assert len(c.f_n) > 40 and e.pressure > 1e-4
        i, j = c.pairs.T
        assert np.all(np.abs(c.f_t) <= mu * c.f_n * (1 + 1e-12))  # Coulomb
        slid += int(np.sum(np.abs(c.f_t) >= mu * c.f_n * (1 - 1e-12)))
        # action = reaction: per-grain sums rebuilt from the contact table
        n_ = c.normal
        t_ = np.stack([-n_[:, 1], n_[:, 0]], axis=1)
        fc = c.f_n[:, None] * n_ + c.f_t[:, None] * t_  # force on j
        f = np.zeros((e.n, 2))
        np.add.at(f, j, fc)
        np.add.at(f, i, -fc)
        scale = np.abs(fc).max()
        assert np.allclose(e.force, f, atol=1e-12 * scale, rtol=0)
        assert np.abs(e.force.sum(axis=0)).max() < 1e-12 * scale * e.n  # total force zero
        # torques from the lever arms: tau_i = -l_i f_t, tau_j = -l_j f_t
        tau = np.zeros(e.n)
        np.add.at(tau, i, -c.lever[:, 0] * c.f_t)
        np.add.at(tau, j, -c.lever[:, 1] * c.f_t)
        assert np.allclose(e.torque, tau, atol=1e-12 * scale, rtol=0)
        # l = R - delta/2, so l_i + l_j = r: the stress tensor is symmetric up to sum(torques)
        assert np.allclose(c.lever.sum(axis=1), c.distance, rtol=1e-14)
        sig = e.stress(c)
        # the pressure the stepper feeds back on is the virial one: tr(sigma) / (2 E_eff <D>)
        assert e.pressure == pytest.approx(0.5 * np.trace(sig) / e.mean_diameter, rel=1e-12)
        # sigma_xy - sigma_yx = -(1/A) sum_c r f_t = (1/A) sum_i tau_i
        assert sig[0, 1] - sig[1, 0] == pytest.approx(e.torque.sum() / e.area, abs=1e-12 * abs(sig[0, 0]))
    if mu == 0.1:
        assert slid > 0  # the cap was exercised during compression


def test_rigid_rotation_leaves_spring_unchanged():
    def rotate(n_steps, total=math.pi / 2):
        e = pair(1.0, 0.98)  # overlapping pair
        e.evaluate()
        e.displace(np.array([[0, -1e-3], [0, 1e-3]]))  # load the tangential spring
        f_t0 = e.contacts().f_t[0]
        assert abs(f_t0) > 1e-5
        centre = e.pos.mean(axis=0)
        dphi = total / n_steps
        rot = np.array([[math.cos(dphi), -math.sin(dphi)], [math.sin(dphi), math.cos(dphi)]])
        for _ in range(n_steps):
            new = (e.pos - centre) @ rot.T + centre
            e.displace(new - e.pos, np.full(2, dphi))
        c = e.contacts()
        n_now = c.normal[0]
        return f_t0, c.f_t[0], n_now

    f0, f1, n1 = rotate(400)
    assert abs(n1[1]) > 0.99  # the pair did turn by 90 degrees
    _, f2, _ = rotate(800)
    c = pair(1.0, 0.98).contacts()
    # the only error is the chord-vs-arc mismatch of the incremental slip, r (sin dphi - dphi)
    # per step: in total k_t r (pi/2) dphi^2 / 6, i.e. 2e-9 of f_t per degree of step squared
    bound = c.k_t[0] * c.distance[0] * (math.pi / 2) * (math.pi / 2 / 400) ** 2 / 6
    assert abs(f1 - f0) < 1.05 * bound
    assert abs(f1 - f0) / abs(f0) < 3e-3
    assert 3.5 < abs(f1 - f0) / abs(f2 - f0) < 4.5  # vanishes as dphi^2


def test_radius_lever_arm_is_not_objective():
    """With l = R a rigid rotation stretches the spring (physics.md pitfall 13): the test above
    would fail for it, which shows the test can fail."""
    e = pair(1.0, 0.98, lever_arm="radius")
    e.evaluate()
    centre = e.pos.mean(axis=0)
    dphi = 1e-3
    rot = np.array([[math.cos(dphi), -math.sin(dphi)], [math.sin(dphi), math.cos(dphi)]])
    for _ in range(100):
        new = (e.pos - centre) @ rot.T + centre
        e.displace(new - e.pos, np.full(2, dphi))
    c = e.contacts()
    # spurious slip per step = -delta dphi  => f_t = k_t * delta * total angle
    assert c.f_t[0] == pytest.approx(c.k_t[0] * c.overlap[0] * 0.1, rel=1e-3)


def test_nve_energy_error_scales_as_dt_squared(frictionless_packing):
    pk = frictionless_packing
    rng = np.random.default_rng(0)
    v0 = rng.normal(size=(pk.n, 2)) * 1e-4

    def max_energy_error(dt, t_total=40.0):
        e = fricjam.Engine(pk.positions, pk.radii, pk.cell, pk.law, velocities=v0)
        e.evaluate()
        e0 = e.kinetic_energy() + e.elastic_energy()
        ctl = control(dt)
        worst = 0.0
        for _ in range(int(round(t_total / dt / 10))):
            e.run(10, ctl)
            worst = max(worst, abs(e.kinetic_energy() + e.elastic_energy() - e0))
        return worst / e.kinetic_energy()

    e1 = max_energy_error(0.02)
    e2 = max_energy_error(0.01)
    assert e1 < 1e-2
    assert 3.0 < e1 / e2 < 5.5  # second order: a factor 4 per halving


def test_virial_pressure_is_minus_dU_dA(frictionless_packing):
    pk = frictionless_packing

    def energy(lam):
        e = fricjam.Engine(pk.positions * lam, pk.radii, pk.cell * lam, pk.law)
        return e.elastic_energy(), e

    h = 1e-6
    (u_plus, _ep), (u_minus, _em) = energy(1 + h), energy(1 - h)
    a0 = box.area(pk.cell)
    dudA = (u_plus - u_minus) / (a0 * ((1 + h) ** 2 - (1 - h) ** 2))
    _, e = energy(1.0)
    virial = e.evaluate()
    p2d = virial / (2 * e.area)  # force per length
    assert p2d == pytest.approx(-dudA, rel=1e-7)
    assert e.pressure == pytest.approx(pk.pressure, rel=1e-12)


def test_history_survives_rebuilds(frictional_packing):
    """Rebuilding the Verlet list carries the tangential history of every contact."""
    pk = frictional_packing
    e = Engine.from_packing(pk)
    c = e.contacts()
    assert np.array_equal(c.pairs, pk.contact_pairs)
    assert np.array_equal(c.f_t, pk.f_t) and np.any(pk.f_t != 0)
    e._build()  # a forced rebuild
    assert np.array_equal(e.contacts().f_t, pk.f_t)


def test_pair_list_overflow_is_recovered_bit_for_bit():
    """A pair list that outgrows its arrays mid-run is reallocated; the trajectory is unchanged."""
    pr = Protocol()

    def trajectory(capacity):
        e = random_start(64, fricjam.ContactLaw(mu=0.5), pr, 3)
        if capacity:
            e._allocate(e.n_pairs + capacity)  # almost no headroom
        start = e.pi.shape[0]
        for _ in range(30):
            e.run(400, _control(e, pr, 1e-2, e.law, MODE_MD, True))
        return e, start

    (tight, start), (roomy, _) = trajectory(2), trajectory(0)
    assert tight.pi.shape[0] > start  # the tight run overflowed and grew
    assert tight.n_builds == roomy.n_builds and tight.n_pairs > 64
    assert np.array_equal(tight.pos, roomy.pos) and np.array_equal(tight.omega, roomy.omega)
    assert np.array_equal(tight.hist[:tight.n_pairs], roomy.hist[:roomy.n_pairs])
