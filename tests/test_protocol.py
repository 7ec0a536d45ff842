"""The preparation protocol: convergence at every friction regime, reproducibility, storage."""

import math

import numpy as np
import pytest

import fricjam
from fricjam.core.contact import overlap_at_pressure
from fricjam.dem.engine import Engine
from fricjam.dem.protocol import residuals
from fricjam.dem.settings import Protocol, Tolerances


def differing_arrays(a, b):
    """The names of the arrays in which two packings are not the same bits."""
    return [name for name in fricjam.Packing.ARRAYS
            if getattr(a, name).tobytes() != getattr(b, name).tobytes()]


def check_criteria(pk):
    """Re-measure every stopping criterion on the stored packing itself."""
    tol = Tolerances()
    e = Engine.from_packing(pk)
    e.evaluate()
    res = residuals(e, pk.pressure_target, pk.law.frictional)
    assert res["pressure_error"] < tol.pressure
    assert res["force_residual"] < tol.force
    assert res["torque_residual"] < tol.torque
    assert res["kinetic"] < tol.kinetic
    assert pk.convergence.network_stable
    assert res["rattlers"] == pk.convergence.rattlers
    # the stored contact table is the engine's
    assert np.array_equal(e.contacts().f_n, pk.f_n)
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
    from fricjam.core.network import rattlers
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
    e = Engine.from_packing(pk)
    from helpers import control
    e.run(200, control(0.02, gamma=0.1))
    assert np.array_equal(e.contacts().pairs, pk.contact_pairs)
    res = residuals(e, pk.pressure_target, True)
    assert res["force_residual"] < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("mu", [0.0, 0.1, 1.0, math.inf])
def test_converges_at_low_pressure_n256(mu):
    """Slow validation: N = 256 at p = 1e-4, the regime of the paper's soft packings."""
    pk = fricjam.prepare(256, mu, 1e-4, seed=7)
    assert pk.converged, pk.convergence.reason
    check_criteria(pk)


# -- protocol 2: stage records, recoveries, checkpoints -----------------------------------------
STAGES = {"inflate", "relax", "correct", "confirm"}


def test_stage_records_add_up_to_the_steps():
    pk = fricjam.prepare(128, 0.5, 1e-3, seed=2)
    c = pk.convergence
    assert c.converged
    assert sum(st["steps"] for st in c.stages) == c.steps
    assert {st["stage"] for st in c.stages} <= STAGES
    assert c.stages[0]["stage"] == "inflate" and c.stages[-1]["stage"] == "confirm"
    assert c.stages[-1]["steps"] == Tolerances().window  # one window at the end
    assert sum(st["wall"] for st in c.stages) == pytest.approx(c.wall, rel=1e-9)
    assert abs(c.stages[-1]["p_ratio"] - 1) < Tolerances().pressure
    assert sum(st["stage"] == "correct" for st in c.stages) == c.corrections


def overshooting_first_correction(monkeypatch):
    """Make the first pressure correction of a jammed packing deflate by five target overlaps
    (which unjams it); returns the list of ``jammed`` flags the corrections were called with."""
    import fricjam.dem.protocol as protocol

    original = protocol.Preparation._next_log_scale
    calls, forced = [], []

    def overshoot(self, jammed):
        new = original(self, jammed)
        calls.append(jammed)
        if jammed and calls.count(True) == 1:  # the first correction of a jammed packing
            forced.append(self.record["corrections"] + 1)  # the number it will get
            return math.log(self.engine.scale) - 5 * overlap_at_pressure(self.p_target)
        return new

    monkeypatch.setattr(protocol.Preparation, "_next_log_scale", overshoot)
    return calls, forced


def test_a_correction_that_unjams_the_packing_is_recovered_from(monkeypatch):
    """The packing unjams, is reported as such, and is re-inflated and relaxed to convergence."""
    calls, forced = overshooting_first_correction(monkeypatch)
    pk = fricjam.prepare(128, 0.5, 1e-4, seed=3)
    c = pk.convergence
    first = calls.index(True)
    assert False in calls[first + 1:]  # the forced step unjammed the packing
    assert c.converged, c.reason
    assert c.recoveries >= 1
    lost = [st for st in c.stages if f"contact network lost during correction {forced[0]}" in st["note"]]
    assert lost and lost[0]["stage"] == "correct"
    assert sum(st["steps"] for st in c.stages) == c.steps
    check_criteria(pk)


def test_a_lost_network_is_reported_with_its_stage(monkeypatch):
    """With no recoveries allowed, the packing that unjams (on its first relaxation or after the
    forced correction) is not converged and says where."""
    calls, forced = overshooting_first_correction(monkeypatch)
    pk = fricjam.prepare(128, 0.5, 1e-4, seed=3, protocol=Protocol(max_recoveries=0))
    assert not pk.converged
    assert "contact network lost during" in pk.convergence.reason
    assert "recoveries exhausted" in pk.convergence.reason


def test_an_interrupted_preparation_resumes_from_its_checkpoint(tmp_path, monkeypatch):
    import fricjam.dem.protocol as protocol

    want = fricjam.prepare(128, 0.5, 1e-4, seed=4)
    path = tmp_path / "p.checkpoint"
    original = protocol.Preparation.advance
    chunks = []

    def interrupted(self):
        if len(chunks) == 25:
            raise KeyboardInterrupt
        chunks.append(self.stage)
        original(self)

    monkeypatch.setattr(protocol.Preparation, "advance", interrupted)
    with pytest.raises(KeyboardInterrupt):
        fricjam.prepare(128, 0.5, 1e-4, seed=4, checkpoint=path, checkpoint_every=0)
    assert path.exists()
    monkeypatch.setattr(protocol.Preparation, "advance", original)
    # another preparation refuses the checkpoint, naming what differs
    with pytest.raises(ValueError, match="another preparation.*seed"):
        fricjam.prepare(128, 0.5, 1e-4, seed=5, checkpoint=path)
    got = fricjam.prepare(128, 0.5, 1e-4, seed=4, checkpoint=path, checkpoint_every=0)
    assert got == want  # every array bit for bit, and the same stage record (wall times aside)
    assert not path.exists()  # removed once finished
    with pytest.raises(ValueError, match="one target pressure"):
        fricjam.prepare(128, 0.5, [1e-4, 1e-3], seed=4, checkpoint=path)


def test_a_killed_pack_command_resumes_to_the_same_packing(tmp_path):
    """SIGKILL `fricjam pack` after it wrote a checkpoint; the same command started again
    resumes from it and writes the packing an uninterrupted run writes, bit for bit."""
    import signal
    import subprocess
    import sys
    import time

    # ~4 s of stepping (176 000 steps) on this project's VM: the kill, 0.5 s after the first
    # checkpoint, lands well before the end (at p = 1e-5 the whole run took 0.4 s and could finish)
    args = ["--n", "400", "--mu", "0.5", "--pressure", "1e-7", "--seed", "3", "--quiet"]
    name = "n400_mu0.5_p1e-07_s3.h5"
    cmd = [sys.executable, "-m", "fricjam", "pack", *args]
    subprocess.run(cmd + ["--out", str(tmp_path / "whole"), "--no-checkpoint"], check=True,
                   capture_output=True, timeout=600)
    out = tmp_path / "killed"
    ckpt = out / (name + ".checkpoint")
    proc = subprocess.Popen(cmd + ["--out", str(out), "--checkpoint-every", "0.05"])
    deadline = time.monotonic() + 300
    while not ckpt.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)  # a few more checkpoints
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert ckpt.exists() and not (out / name).exists(), "the run finished before it was killed"
    resumed = subprocess.run(cmd[:-1] + ["--out", str(out)], capture_output=True, text=True,
                             timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming" in resumed.stderr and "checkpoint at step" in resumed.stderr
    assert not ckpt.exists()
    a = fricjam.Packing.load(tmp_path / "whole" / name)
    b = fricjam.Packing.load(out / name)
    assert a == b


@pytest.mark.slow
@pytest.mark.parametrize("mu", [0.0, math.inf])
@pytest.mark.parametrize("p", [1e-7, 1e-6])
def test_every_seed_converges_at_the_lowest_pressures_n256(mu, p):
    """Slow validation: the paper's lowest pressures and below, four seeds each, every criterion
    re-measured on the stored packing."""
    for seed in range(4):
        pk = fricjam.prepare(256, mu, p, seed=seed)
        assert pk.converged, (seed, pk.convergence.reason)
        check_criteria(pk)
        assert sum(st["steps"] for st in pk.convergence.stages) == pk.convergence.steps


def test_recipe_fricjam_1_is_fricjam_0_1s_protocol():
    """Protocol 1 stays selectable by name and gives fricjam 0.1's packing (bit for bit on the
    CPU that wrote it: the file was written by fricjam 0.1, schema 1, so it also checks that old
    files load)."""
    from pathlib import Path

    old = fricjam.Packing.load(Path(__file__).parent / "data" / "fricjam0.1_n64_mu0.5_p0.001_s3.h5")
    assert old.version == "0.1.0" and old.convergence.stages == []
    new = fricjam.prepare(64, 0.5, 1e-3, seed=3, protocol=Protocol(recipe="fricjam-1"))
    assert new.convergence.steps == old.convergence.steps
    assert new.convergence.corrections == old.convergence.corrections
    if new != old:
        # Bit for bit on a CPU like the one that wrote the file; on another one (AVX2 against
        # AVX-512: NumPy's SIMD reductions and libm round their last bits differently) the same
        # 27 500 steps end ~1e-9 <D> apart in positions (~1e-8 in angles), and a near-contact
        # at that gap may open or close.
        for name, tol in (("positions", 1e-8), ("cell", 1e-8), ("angles", 1e-7), ("stress", 1e-11)):
            np.testing.assert_allclose(getattr(new, name), getattr(old, name), rtol=0, atol=tol)
        a = {tuple(q): d for q, d in zip(new.contact_pairs.tolist(), new.overlap)}
        b = {tuple(q): d for q, d in zip(old.contact_pairs.tolist(), old.overlap)}
        assert all(a[q] < 1e-8 for q in set(a) - set(b)) and all(b[q] < 1e-8 for q in set(b) - set(a))
    assert sum(st["steps"] for st in new.convergence.stages) == new.convergence.steps
    assert new.protocol["version"] == 1 and new.protocol["protocol"]["c_dt"] == 0.15
    # and protocol 2 is another trajectory
    assert fricjam.prepare(64, 0.5, 1e-3, seed=3).convergence.steps != old.convergence.steps
    with pytest.raises(ValueError, match="recipe must be one of"):
        Protocol(recipe="fricjam-9")


def test_recipe_fricjam_3_stops_inflating_a_low_target_at_half_of_it():
    """fricjam-3 is fricjam-2's trajectory, bit for bit, at and above p_liquid; below it, its
    inflation at the target's rates ends within 50 % of the target where fricjam-2's goes on to
    2 %, and both converge.  Each packing stores its recipe's version."""
    two, three = Protocol(recipe="fricjam-2"), Protocol(recipe="fricjam-3")
    assert two.inflate_tol_liquid == two.inflate_tol == 0.02 and three.inflate_tol_liquid == 0.5
    a = fricjam.prepare(64, 0.5, 1e-3, seed=3, protocol=three)
    b = fricjam.prepare(64, 0.5, 1e-3, seed=3, protocol=two)
    assert not differing_arrays(a, b)
    ratios = {}
    for recipe, tol, version in (("fricjam-3", 0.5, 3), ("fricjam-2", 0.02, 2)):
        pk = fricjam.prepare(128, 0.5, 1e-5, seed=3, protocol=Protocol(recipe=recipe))
        assert pk.converged, pk.convergence.reason
        assert pk.protocol["version"] == version
        inflation = [st for st in pk.convergence.stages if st["note"] == "at the target's rates"]
        assert len(inflation) == 1
        ratios[recipe] = inflation[0]["p_ratio"]
        assert abs(ratios[recipe] - 1) < tol
        check_criteria(pk)
    assert abs(ratios["fricjam-3"] - 1) > 0.02  # it stopped early (or this test checks nothing)


#: the quench case: N = 64, mu = inf, p = 1e-6, seed 9 (its first window ends balanced and at the
#: target pressure, with FIRE's kinetic energy above the tolerance, on the Zen 5 CPU; another CPU
#: rounds the trajectory's last bits differently, so the tests construct the case, below)
QUENCH_CASE = (64, math.inf, 1e-6, 9)


@pytest.fixture
def kinetic_fails_until_quenched(monkeypatch):
    """Construct the quench case on any CPU: until a preparation's first quenched window, every
    confirmation window is judged with a kinetic tolerance that no kinetic energy meets, so the
    first window that ends balanced, at the target pressure and on the same network fails on the
    kinetic criterion alone.  Quenched windows, and every window after one, are judged by the
    true tolerances.  (The rule reads only the record, so a resumed preparation follows it too.)"""
    from dataclasses import replace

    from fricjam.dem.protocol import Preparation

    original = Preparation._after_confirm

    def after_confirm(self):
        if any(st["note"].startswith("quenched") for st in self.record["stages"]):
            return original(self)
        tol = self.tol
        self.tol = replace(tol, kinetic=1e-300)
        try:
            return original(self)
        finally:
            self.tol = tol

    monkeypatch.setattr(Preparation, "_after_confirm", after_confirm)


def case_preparation(protocol):
    """The preparation of :data:`QUENCH_CASE` under ``protocol``, at its start."""
    from fricjam.dem.prepare import random_start
    from fricjam.dem.protocol import Preparation

    n, mu, p, seed = QUENCH_CASE
    law = fricjam.ContactLaw(mu=mu)
    return Preparation(random_start(n, law, protocol, seed), law, protocol, Tolerances(), p)


def quenched_preparation():
    """The default recipe's preparation of :data:`QUENCH_CASE`, advanced until its first quenched
    window opens."""
    prep = case_preparation(Protocol())
    while not prep.record["quenched"]:
        assert not prep.finished, prep.record["reason"]  # the case did not arise
        prep.advance()
    return prep


def test_a_window_failed_on_the_kinetic_criterion_alone_is_followed_by_a_quenched_one(
        kinetic_fails_until_quenched):
    """fricjam-4 (and so the default below 10 000 grains) is fricjam-3's trajectory until a
    confirmation window fails on the kinetic criterion alone.  Then, instead of relaxing again
    under FIRE, it stops every grain and runs the next window under the damped dynamics, and that
    window converges, by the true tolerances.  (The failure is constructed: see
    :func:`kinetic_fails_until_quenched`.)"""
    from fricjam.dem.integrate import MODE_MD

    n, mu, p, seed = QUENCH_CASE
    assert Protocol(recipe="fricjam-4").quench_window and Protocol().quench_window
    three = Protocol(recipe="fricjam-3")
    assert not three.quench_window
    four = fricjam.prepare(n, mu, p, seed=seed, protocol=Protocol(recipe="fricjam-4"))
    s4 = four.convergence.stages
    k = next(i for i, st in enumerate(s4) if st["note"].startswith("quenched"))
    # fricjam-3 up to the same window (it would go on failing every window, with no quench)
    prep3 = case_preparation(three)
    while len(prep3.record["stages"]) <= k:
        prep3.advance()
    s3 = prep3.record["stages"]
    assert four.protocol["version"] == 4
    drop_wall = lambda stages: [{**st, "wall": 0.0} for st in stages]  # noqa: E731
    assert drop_wall(s3[:k]) == drop_wall(s4[:k]) and s4[k - 1]["stage"] == "confirm"
    assert s3[k]["stage"] == "relax" and s3[k]["note"] == "the confirmation window failed"
    assert s4[k]["stage"] == "confirm" and s4[k]["steps"] == Tolerances().window
    assert four.converged and len(s4) == k + 1  # the quenched window converged
    check_criteria(four)
    assert sum(st["steps"] for st in s4) == four.convergence.steps

    # the quench itself: the grains are at rest when the window opens, and it runs damped
    prep = quenched_preparation()
    e = prep.engine
    assert prep.stage == "confirm" and not e.vel.any() and not e.omega.any()
    modes = []
    run = e.run
    e.run = lambda steps, ctl: (modes.append(ctl.mode), run(steps, ctl))
    prep.run()
    assert set(modes) == {MODE_MD}
    assert prep.record["reason"] == "converged" and e.steps == four.convergence.steps


def test_a_preparation_interrupted_in_a_quenched_window_resumes_to_the_same_bits(
        tmp_path, monkeypatch, kinetic_fails_until_quenched):
    """The quench is part of the checkpointed record: killed halfway through its quenched window
    (the case of the test above), the preparation resumes under the damped dynamics, not FIRE,
    and ends on the same bits."""
    import fricjam.dem.protocol as protocol

    n, mu, p, seed = QUENCH_CASE
    want = fricjam.prepare(n, mu, p, seed=seed)
    path = tmp_path / "q.checkpoint"
    original = protocol.Preparation.advance

    def interrupted(self):
        if self.record["quenched"] and self.record["stages"][-1]["steps"] > 0:
            raise KeyboardInterrupt  # the checkpoint holds the first chunk of the window
        original(self)

    monkeypatch.setattr(protocol.Preparation, "advance", interrupted)
    with pytest.raises(KeyboardInterrupt):
        fricjam.prepare(n, mu, p, seed=seed, checkpoint=path, checkpoint_every=0)
    monkeypatch.setattr(protocol.Preparation, "advance", original)
    got = fricjam.prepare(n, mu, p, seed=seed, checkpoint=path, checkpoint_every=0)
    assert got == want
    assert any(st["note"].startswith("quenched") for st in got.convergence.stages)


def test_a_quenched_window_that_fails_again(kinetic_fails_until_quenched):
    """A quenched window that fails on the kinetic criterion again is followed by another, the
    grains stopped once more; one whose network changed goes back to the relaxation of stage 3,
    under FIRE and no longer quenched.  (The case of the tests above, with the kinetic tolerance
    and the network record tampered with to make the windows fail.)"""
    from fricjam.dem.integrate import MODE_FIRE

    prep = quenched_preparation()

    def next_stage():
        stages = len(prep.record["stages"])
        while len(prep.record["stages"]) == stages:
            prep.advance()
        return prep.record["stages"][-1]

    prep.tol = Tolerances(kinetic=1e-300)  # no kinetic energy is small enough
    again = next_stage()
    assert again["stage"] == "confirm" and again["note"].startswith("quenched")
    assert prep.record["quenched"] and not prep.engine.vel.any() and not prep.engine.omega.any()

    prep.tol = Tolerances()
    prep.record["network"] = prep.record["network"][1:]  # a contact "appeared" over the window
    back = next_stage()
    assert back == {**back, "stage": "relax", "note": "the confirmation window failed"}
    assert not prep.record["quenched"]
    modes = []
    run = prep.engine.run
    prep.engine.run = lambda steps, ctl: (modes.append(ctl.mode), run(steps, ctl))
    prep.advance()
    assert modes == [MODE_FIRE]


def test_spatial_order_sorts_by_strip_then_x():
    """The order of :func:`spatial_order`, pinned directly: a permutation, strips of the given
    height from the bottom up, x ascending within a strip."""
    from fricjam.dem.prepare import spatial_order

    pos = np.random.default_rng(0).uniform(0.0, 10.0, size=(500, 2))
    order = spatial_order(pos, 1.0)
    assert sorted(order.tolist()) == list(range(500))
    strip, x = np.floor(pos[order, 1]), pos[order, 0]
    assert np.all(np.diff(strip) >= 0)
    same = np.diff(strip) == 0
    assert np.all(np.diff(x)[same] > 0) and same.sum() > 400
    assert spatial_order(np.array([[0.5, 1.2], [0.2, 0.3], [0.1, 1.9], [0.9, 0.1]]), 1.0) \
        .tolist() == [1, 3, 2, 0]


def _rows(engine):
    """Each grain's position and reference radius, a row per grain."""
    return np.column_stack([engine.pos, engine.r0])


def _pair_gap(engine):
    """The median distance in numbers between the two grains of a listed pair."""
    return np.median(np.abs(engine.pi[:engine.n_pairs] - engine.pj[:engine.n_pairs]))


def test_recipe_fricjam_5_numbers_a_large_start_in_spatial_order():
    """fricjam-5 (the default) numbers the grains of a start of 10 000 or more in spatial order:
    the same grains at the same places as fricjam-4's start, relabeled, so that the two grains of
    a listed pair lie close together in memory, with the same forces and the same motion (up to
    rounding).  Below 10 000 grains its start is fricjam-4's bit for bit, and so (the start being
    all that differs) its packing.  A packing stores the version 5 and the threshold."""
    from fricjam.dem.integrate import MODE_MD
    from fricjam.dem.prepare import random_start, spatial_order
    from fricjam.dem.protocol import _control

    law = fricjam.ContactLaw(mu=0.5)
    five, four = Protocol(), Protocol(recipe="fricjam-4")
    assert five.recipe == "fricjam-5" and five.order_min_n == 10_000 and four.order_min_n == 0
    n = 10_000
    a, b = random_start(n, law, five, 4, threads=1), random_start(n, law, four, 4, threads=1)
    order = spatial_order(b.pos, 1.0)  # strips one mean diameter high
    start = _rows(b)
    assert np.array_equal(_rows(a), start[order])  # the same grains, bit for bit, relabeled
    # the point of it: a listed pair's grains are a strip or two apart in the numbering, where in
    # the order of random sequential addition they are anywhere (median |i - j| ~ n / 3)
    per_strip = n / a.cell[1, 1]
    assert _pair_gap(a) < 2 * per_strip < 0.05 * n < _pair_gap(b)
    # the same forces and motion: compressed to overlaps and run 200 steps of damped dynamics
    for e in (a, b):
        e.set_scale(1.5)  # (evaluates the forces)
    ctl = _control(a, five, 1e-3, law, MODE_MD, False)  # the damped dynamics of the recipe
    scale = np.abs(b.force).max()
    assert scale > 0 and np.abs(a.force - b.force[order]).max() < 1e-12 * scale
    for e in (a, b):
        e.run(200, ctl)
    assert a.steps == b.steps == 200 and abs(a.pressure / b.pressure - 1) < 1e-9
    assert np.abs(a.pos - b.pos[order]).max() < 1e-9  # [<D>]: rounding, not another motion

    small = Protocol(order_min_n=n + 1)
    assert np.array_equal(_rows(random_start(n, law, small, 4, threads=1)), start)
    pk5 = fricjam.prepare(64, 0.5, 1e-3, seed=3)
    pk4 = fricjam.prepare(64, 0.5, 1e-3, seed=3, protocol=four)
    assert not differing_arrays(pk5, pk4)
    assert pk5.protocol["version"] == 5 and pk5.protocol["protocol"]["order_min_n"] == 10_000
    # a start ordered at N = 64 (order_min_n = N, the edge of the range) prepares like any
    # other, to another packing of the same grains
    pk = fricjam.prepare(64, 0.5, 1e-3, seed=3, protocol=Protocol(order_min_n=64))
    assert pk.converged and pk.n == 64 and not np.array_equal(pk.radii, pk4.radii)
    assert np.allclose(np.sort(pk.radii), np.sort(pk4.radii), rtol=1e-14, atol=0)
    check_criteria(pk)


def test_residuals_of_a_hand_built_state():
    """The convergence measures computed by hand on a state built for them: four grains all in
    contact with each other (K4: three contacts each, so no rattler by either rule), normal
    forces 1 ... 6.  The force residual is the largest net force over the *mean* force-bearing
    f_n (3.5), not over the largest (6); the torque residual is over <f_n> <R>; the kinetic
    measure is the kinetic energy per grain over <f_n> <delta>."""
    from types import SimpleNamespace

    pairs = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])
    contacts = SimpleNamespace(pairs=pairs, f_n=np.arange(1.0, 7.0),
                               overlap=np.array([0.01, 0.02, 0.03, 0.01, 0.02, 0.03]))
    engine = SimpleNamespace(
        n=4, radii=np.array([0.4, 0.5, 0.6, 0.5]), pressure=1.01e-3,
        force=np.array([[3.0, 4.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]]),
        torque=np.array([0.0, -2.0, 0.5, 0.0]), masses=np.array([1.0, 2.0, 1.0, 1.0]),
        vel=np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0]]),
        inertia=np.array([0.1, 0.1, 0.1, 0.1]), omega=np.array([0.0, 0.0, 2.0, 0.0]),
        contacts=lambda: contacts)
    res = residuals(engine, 1e-3, frictional=True)
    assert res["rattlers"] == 0
    assert res["force_residual"] == pytest.approx(5.0 / 3.5, rel=1e-14)
    assert res["torque_residual"] == pytest.approx(2.0 / (3.5 * 0.5), rel=1e-14)
    kinetic = 0.5 * (1.0 + 2.0 + 0.1 * 4.0)  # sum m v^2 / 2 + I w^2 / 2
    assert res["kinetic"] == pytest.approx(kinetic / 4 / (3.5 * 0.02), rel=1e-14)
    assert res["pressure_error"] == pytest.approx(0.01, rel=1e-10)
    assert res["network"] == frozenset(int(i * 4 + j) for i, j in pairs)
    assert residuals(engine, 1e-3, frictional=False)["torque_residual"] == 0.0
