"""Kernel-level correctness: mass scaling under inflation, non-finite stops, the disk cache, threads."""

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from helpers import control

import fricjam
from fricjam.core import box
from fricjam.dem.engine import Engine, NonFiniteError
from fricjam.dem.threads import thread_count

SRC = Path(fricjam.__file__).resolve().parent


@pytest.mark.parametrize("shape", ["sphere", "disc"])
def test_masses_follow_the_radius_scale(shape):
    """An engine at radius scale s is the system with radii s R0: same masses, same inertia, same
    collision (fricjam 0.1 scaled disc masses as s^3 and inertia as s^5, the sphere laws)."""
    r0 = np.array([0.5, 0.4])
    s = 1.7
    pos = np.array([[8.0, 10.0], [8.0 + 0.88 * s, 10.0]])
    vel = np.array([[0.01, 0.0], [-0.01, 0.002]])
    law = fricjam.ContactLaw(mu=0.5)
    scaled = Engine(pos, r0, box.square(20.0), law, scale=s, shape=shape, velocities=vel)
    plain = Engine(pos, s * r0, box.square(20.0), law, shape=shape, velocities=vel)
    m, inertia = fricjam.core.grains.masses(s * r0, shape)
    for e in (scaled, plain):
        assert e.masses == pytest.approx(m, rel=1e-14)
        assert e.inertia == pytest.approx(inertia, rel=1e-14)
    for e in (scaled, plain):
        e.run(400, control(0.01))  # through the collision, which spins the grains
    assert np.abs(plain.omega).max() > 1e-4
    for name in ("pos", "vel", "omega", "theta"):
        assert getattr(scaled, name) == pytest.approx(getattr(plain, name), rel=1e-9, abs=1e-12)
    assert scaled.kinetic_energy() == pytest.approx(plain.kinetic_energy(), rel=1e-9)


def coincident_pair():
    """Two grains at the same point: their contact normal is 0/0."""
    pos = np.array([[5.0, 5.0], [5.0, 5.0], [1.0, 1.0]])
    return Engine(pos, np.full(3, 0.5), box.square(10.0), fricjam.ContactLaw(mu=0.5))


def test_a_non_finite_force_stops_the_run_at_its_step():
    e = coincident_pair()
    with pytest.raises(NonFiniteError) as info:
        e.run(1000, control(0.01))
    assert info.value.step == 1
    assert e.steps == 1  # stopped there, not at the end of the budget
    assert "step 1" in str(info.value)


def test_prepare_reports_the_stage_of_a_non_finite_state(monkeypatch):
    import fricjam.dem.prepare as prepare_module

    monkeypatch.setattr(prepare_module, "random_start", lambda n, law, *args: coincident_pair_at(n, law))
    with pytest.raises(NonFiniteError) as info:
        fricjam.prepare(30, 0.5, 1e-3, seed=0)
    assert info.value.stage == "inflate" and info.value.step >= 1
    assert "inflate" in str(info.value)


def coincident_pair_at(n, law):
    rng = np.random.default_rng(0)
    side = 12.0
    pos = rng.uniform(0, side, (n, 2))
    pos[1] = pos[0]
    return Engine(pos, np.full(n, 0.3), box.square(side), law)


CACHE_PROBE = textwrap.dedent("""
    import numpy as np
    from fricjam.core.contact import ContactLaw
    from fricjam.core.forces import NO_STRAIN, GrainLoads, Increments, PairList, contact_forces
    pos = np.array([[0.0, 0.0], [0.9, 0.0]])
    loads = GrainLoads(np.zeros((2, 2)), np.zeros(2), np.zeros(2))
    virial, _ = contact_forces(pos, np.array([0.5, 0.5]), np.eye(2) * 10, np.eye(2) / 10,
                               PairList(np.array([0]), np.array([1]), np.zeros((1, 3))), 1,
                               Increments(np.zeros((2, 2)), np.zeros(2), NO_STRAIN),
                               ContactLaw(mu=0.0).params(), 2.5, loads, np.zeros((0, 13)))
    print(repr(virial))
""")


def test_kernel_cache_sees_edits_of_the_contact_law(tmp_path):
    """The cached force loop (forces.py) must not outlive an edit of the law it inlines
    (contact.py): numba stamps a cache with the function's own file only."""
    pkg = tmp_path / "src" / "fricjam"
    shutil.copytree(SRC, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "src"), "NUMBA_CACHE_DIR": "",
           "FRICJAM_NUMBA_CACHE_DIR": str(tmp_path / "cache"), "FRICJAM_NUMBA_CACHE": "1"}

    def virial():
        run = subprocess.run([sys.executable, "-c", CACHE_PROBE], env=env, capture_output=True,
                             text=True, cwd=tmp_path, timeout=300)
        assert run.returncode == 0, run.stderr
        return float(run.stdout)

    before = virial()
    assert virial() == before  # served from the cache
    law = pkg / "core" / "contact.py"
    text = law.read_text()
    assert text.count("return law.fn_coef * a * delta, law.kn_coef * a") == 1
    law.write_text(text.replace("return law.fn_coef * a * delta, law.kn_coef * a",
                                "return 2.0 * law.fn_coef * a * delta, law.kn_coef * a"))
    assert virial() == pytest.approx(2 * before, rel=1e-14)


THREADED_START = textwrap.dedent("""
    import sys
    import numpy as np
    import fricjam
    from fricjam.dem.engine import Engine
    from fricjam.dem.protocol import _control
    from fricjam.dem.settings import Protocol
    from fricjam.dem.integrate import MODE_MD
    rng = np.random.default_rng(1)
    n, side = 600, 22.0
    pos, radii, cell = rng.uniform(0, side, (n, 2)), rng.uniform(0.4, 0.6, n), np.eye(2) * side
    e = Engine(pos, radii, cell, fricjam.ContactLaw(mu=0.5), threads=2)
    ctl = _control(e, Protocol(), 1e-2, e.law, MODE_MD, True)
    if sys.argv[1] == "float":  # another type of one field: the stepper compiles anew
        ctl = ctl._replace(fire_nmin=float(ctl.fire_nmin))
    e.run(20, ctl)
    print(e.steps)
""")


@pytest.mark.slow  # three processes that compile (~50 s)
def test_threaded_kernels_compiled_over_several_processes_run_from_the_cache(tmp_path):
    """A threaded stepper compiled in a process that loaded all its parallel callees from the disk
    cache is cached without numba's thread-pool start-up (numba issues #8578, #9938); the next
    process must still run it.  (Before the engine started the pool itself, a new threaded
    engine's first neighbour search crashed this way, when that search was threaded.)"""
    env = {**os.environ, "NUMBA_CACHE_DIR": "", "NUMBA_NUM_THREADS": "2",
           "FRICJAM_NUMBA_CACHE_DIR": str(tmp_path / "cache"), "FRICJAM_NUMBA_CACHE": "1"}
    for stage in ("int", "float", "float"):  # compiled, compiled on cached callees, loaded
        run = subprocess.run([sys.executable, "-c", THREADED_START, stage], env=env,
                             capture_output=True, text=True, cwd=tmp_path, timeout=300)
        assert run.returncode == 0, f"{stage}: return code {run.returncode}\n{run.stderr[-2000:]}"
        assert run.stdout.strip() == "20"


needs_two_threads = pytest.mark.skipif(
    __import__("numba").config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")


@needs_two_threads
@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_threaded_force_loop_gives_the_serial_bits(frictional_packing, mu):
    """One evaluation with random increments: the threaded loop writes every output of the serial
    one (forces, torques, stiffness sums, the advanced history, virial, count) bit for bit.  (numba
    0.68 dropped the stiffness writes when the parallel loop took its arrays in a tuple.)"""
    from fricjam.core.forces import (
        N_BUFFER,
        NO_STRAIN,
        Gather,
        GrainLoads,
        Increments,
        PairList,
        contact_forces,
        contact_forces_threaded,
        incidence,
    )

    pk = frictional_packing if mu else frictional_packing.replace(law=fricjam.ContactLaw(mu=0.0))
    e = Engine.from_packing(pk, threads=1)
    k, n = e.n_pairs, e.n
    rng = np.random.default_rng(4)
    moved = Increments(rng.normal(0, 1e-3, (n, 2)), rng.normal(0, 1e-3, n), NO_STRAIN)
    runs = []
    for kernel in ("serial", "threaded"):
        pairs = PairList(e.pi[:k].copy(), e.pj[:k].copy(), e.hist[:k].copy())
        loads = GrainLoads(np.full((n, 2), np.nan), np.full(n, np.nan), np.full(n, np.nan))
        law = pk.law.params()
        if kernel == "serial":
            out = contact_forces(e.pos, e.radii, e.cell, e.cell_inv, pairs, k, moved, law,
                                 e.inv_ci, loads, np.zeros((0, 13)))
        else:
            gather = Gather(np.zeros(n + 1, dtype=np.int64), np.zeros(n + 1, dtype=np.int64),
                            np.zeros(k, dtype=np.int64), np.zeros((k, N_BUFFER)))
            incidence(n, pairs, k, gather)
            with thread_count(2):
                out = contact_forces_threaded(e.pos, e.radii, e.cell, e.cell_inv, pairs, k, moved,
                                              law, e.inv_ci, loads, gather)
        runs.append((out, loads, pairs.hist))
    (v1, c1), loads1, hist1 = runs[0]
    (v2, c2), loads2, hist2 = runs[1]
    assert (v1, c1) == (v2, c2) and c1 > 0
    for a, b in zip((*loads1, hist1), (*loads2, hist2)):
        np.testing.assert_array_equal(a, b)


@needs_two_threads
def test_threaded_steps_give_the_serial_bits():
    """Inflation by damped dynamics, then FIRE (its sums fused into the threaded kick), N = 700
    (three blocks of grains): the threaded engine's whole state equals the serial one's."""
    from fricjam.dem.integrate import MODE_FIRE, MODE_MD
    from fricjam.dem.prepare import random_start
    from fricjam.dem.protocol import _control
    from fricjam.dem.settings import Protocol

    pr, law = Protocol(), fricjam.ContactLaw(mu=0.5)
    snap = random_start(700, law, pr, 3).snapshot()
    engines = [Engine.from_snapshot(snap, law, threads=t) for t in (1, 2)]
    for mode, inflate, steps in ((MODE_MD, True, 6000), (MODE_FIRE, False, 500)):
        for e in engines:
            e.run(steps, _control(e, pr, 1e-2, law, mode, inflate))
        one, two = (e.snapshot() for e in engines)
        assert engines[0].pressure > 1e-3  # jammed: forces, torques and FIRE at work
        for name in one:
            assert np.array_equal(one[name], two[name]), name


@needs_two_threads
@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_packings_do_not_depend_on_the_thread_count(mu):
    """The threaded stepper (pair pass + gather in pair order, blocked sums) gives the serial
    stepper's bits; N = 700 spans three blocks of grains."""
    one = fricjam.prepare(700, mu, 1e-3, seed=2, threads=1)
    two = fricjam.prepare(700, mu, 1e-3, seed=2, threads=2)
    assert one.converged
    assert one == two


@needs_two_threads
@pytest.mark.slow
def test_large_packing_uses_threads_and_matches_serial():
    """N = 6000 uses the threads by default; the packing equals the serial one bit for bit."""
    from fricjam.dem.engine import THREADED_MIN_N, default_threads

    n = 6000
    assert n >= THREADED_MIN_N and default_threads(n) >= 2
    assert fricjam.prepare(n, 0.5, 1e-2, seed=1) == fricjam.prepare(n, 0.5, 1e-2, seed=1, threads=1)


def test_thread_counts_are_checked():
    with pytest.raises(ValueError, match="threads must be a positive integer"):
        fricjam.prepare(64, 0.5, 1e-3, threads=0)
    with pytest.raises(ValueError, match="exceeds numba"):
        fricjam.prepare(64, 0.5, 1e-3, threads=10_000)
