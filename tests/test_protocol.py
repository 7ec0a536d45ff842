"""The preparation protocol: convergence at every friction regime, reproducibility, storage."""

import math

import numpy as np
import pytest

import fricjam
from fricjam.protocol import Protocol, Tolerances, residuals


def check_criteria(pk):
    """Re-measure every stopping criterion on the stored packing itself."""
    tol = Tolerances()
    e = pk.to_engine()
    e.evaluate()
    res = residuals(e, pk.pressure_target, pk.law.frictional)
    assert res["pressure_error"] < tol.pressure
    assert res["force_residual"] < tol.force
    assert res["torque_residual"] < tol.torque
    assert res["kinetic"] < tol.kinetic
    assert pk.convergence.network_stable
    assert res["rattlers"] == pk.convergence.rattlers
    # the stored contact table is the engine's
    assert np.array_equal(e.contacts()["f_n"], pk.f_n)
    return res


@pytest.mark.parametrize("mu,n", [(0.0, 64), (0.1, 64), (1.0, 128), (math.inf, 64)])
def test_converges_with_every_criterion(mu, n):
    pk = fricjam.prepare(n, mu, 1e-3, seed=11)
    assert pk.converged, pk.convergence.reason
    check_criteria(pk)
    assert pk.n == n and pk.mu == mu
    assert 2 * pk.radii.mean() == pytest.approx(1.0, rel=1e-14)  # lengths in <D>
    assert pk.pressure == pytest.approx(1e-3, rel=1e-3)
    assert pk.radii.max() / pk.radii.min() <= 1.5 * (1 + 1e-12)  # D in [0.8, 1.2] before normalizing
    # the stress tensor: p is its mean trace, and it is symmetric in equilibrium
    assert 0.5 * np.trace(pk.stress) == pytest.approx(pk.pressure, rel=1e-9)
    assert abs(pk.stress[0, 1] - pk.stress[1, 0]) < 1e-6 * pk.pressure
    if 0 < mu < math.inf:
        assert np.all(np.abs(pk.f_t) <= mu * pk.f_n * (1 + 1e-12))
    if mu == 0:
        assert np.all(pk.f_t == 0) and np.all(pk.angles == 0)
    # Maxwell counting: a rigid periodic network of N' grains needs N_c >= d (N' - 1) + 1 contact
    # constraints for translations (2 per grain) and, with friction, rotations (3 per grain)
    from fricjam.network import rattlers
    rat = rattlers(pk.n, pk.contact_pairs, pk.f_n, pk.law.frictional)
    live = ~rat[pk.contact_pairs].any(axis=1)
    z = 2 * live.sum() / (~rat).sum()
    nlive = (~rat).sum()
    z_iso = 4 if mu == 0 else 3
    assert z_iso * (1 - 1 / nlive) <= z < 4.6


def test_same_seed_same_bits_and_exact_round_trip(tmp_path):
    a = fricjam.prepare(64, 0.5, 2e-3, seed=5)
    b = fricjam.prepare(64, 0.5, 2e-3, seed=5)
    assert a == b  # every array bit for bit (wall time aside)
    assert a.positions.tobytes() == b.positions.tobytes()
    c = fricjam.prepare(64, 0.5, 2e-3, seed=6)
    assert not np.array_equal(a.positions, c.positions)
    path = a.save(tmp_path / "a.h5")
    back = fricjam.Packing.load(path)
    assert back == a
    assert back.convergence == a.convergence  # wall time included
    for name in fricjam.Packing.ARRAYS:
        assert getattr(back, name).dtype == getattr(a, name).dtype
    assert back.law == a.law and back.protocol == a.protocol
    assert not any(p.name.endswith(".tmp") for p in tmp_path.iterdir())
    with pytest.raises(ValueError):
        back.positions[0, 0] = 1.0  # read-only


def test_budget_exhausted_is_reported_not_hidden():
    pk = fricjam.prepare(64, 0.5, 1e-3, seed=1, protocol=Protocol(max_steps=2000))
    assert not pk.converged
    assert "budget" in pk.convergence.reason
    assert pk.convergence.steps <= 2000


def test_pressure_ladder():
    pks = fricjam.prepare(64, 0.3, [1e-2, 1e-3], seed=2, ladder=True)
    assert [p.pressure_target for p in pks] == [1e-2, 1e-3]
    assert all(p.converged for p in pks)
    low, high = pks[1], pks[0]
    assert high.convergence.steps > low.convergence.steps  # one trajectory, ascending
    assert high.phi > low.phi
    assert high.protocol["ladder"] is True


def test_options_bidisperse_discs_and_damped_relaxation():
    pk = fricjam.prepare(64, 0.5, 5e-3, seed=3, protocol=Protocol(distribution="bidisperse", shape="disc",
                                                                  relax="damped"))
    assert pk.converged, pk.convergence.reason
    d = np.unique(np.round(2 * pk.radii, 12))
    assert len(d) == 2 and d[1] / d[0] == pytest.approx(1.4)
    assert pk.shape == "disc"
    check_criteria(pk)


def test_continuing_a_packing_keeps_it_static(frictional_packing):
    """A stored packing, reloaded with its history, is still in force balance."""
    pk = frictional_packing
    e = pk.to_engine()
    from helpers import control
    e.run(200, control(0.02, gamma=0.1))
    assert np.array_equal(e.contacts()["pairs"], pk.contact_pairs)
    res = residuals(e, pk.pressure_target, True)
    assert res["force_residual"] < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("mu", [0.0, 0.1, 1.0, math.inf])
def test_converges_at_low_pressure_n256(mu):
    """Slow validation: N = 256 at p = 1e-4, the regime of the paper's soft packings."""
    pk = fricjam.prepare(256, mu, 1e-4, seed=7)
    assert pk.converged, pk.convergence.reason
    check_criteria(pk)
