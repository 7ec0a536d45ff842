"""Contact network, dynamical matrix, modes and DOS (issue 3)."""

import json
import math

import numpy as np
import pytest
import scipy.linalg as la
from helpers import control, packing_from_engine, slipping

import fricjam
from fricjam.analysis import lapack
from fricjam.analysis.dos import density_of_states
from fricjam.analysis.dynamical import VARIANTS, dynamical_matrix
from fricjam.analysis.lapack import symmetric_eigenvalues, two_stage_driver
from fricjam.analysis.modes import mode_shape, vibrational_modes
from fricjam.core import box
from fricjam.core.contact import H_A, H_XI, ContactLaw
from fricjam.core.network import contact_network, sensitivity
from fricjam.dem.engine import Engine


# -- helpers ----------------------------------------------------------------------------------
def generalized_force(engine, q, dof):
    """(F_x, F_y[, tau / R]) per grain after a quasi-static increment q = (x, y[, s]) per grain.

    The contact history is advanced by the increment with the engine's own rule, then restored.
    """
    q = q.reshape(engine.n, dof)
    du = q[:, :2]
    dth = q[:, 2] / engine.radii if dof == 3 else np.zeros(engine.n)
    pos, hist = engine.pos.copy(), engine.hist.copy()
    engine.pos += du
    engine.evaluate(du, dth)
    cols = [engine.force] + ([engine.torque[:, None] / engine.radii[:, None]] if dof == 3 else [])
    engine.pos[:], engine.hist[:] = pos, hist
    return np.hstack(cols).ravel()


def finite_difference_stiffness(engine, dof, h):
    """K = -dF/dq by central differences of the force kernel, one column per dof."""
    size = engine.n * dof
    k = np.empty((size, size))
    for a in range(size):
        e = np.zeros(size)
        e[a] = h
        k[:, a] = -(generalized_force(engine, e, dof) - generalized_force(engine, -e, dof)) / (2 * h)
    return k


def gaps(engine):
    """Surface gaps of all listed pairs (negative = overlap)."""
    k = engine.n_pairs
    pi, pj = engine.pi[:k], engine.pj[:k]
    frac = (engine.pos[pj] - engine.pos[pi]) @ np.linalg.inv(engine.cell).T
    d = (frac - np.rint(frac)) @ engine.cell.T
    return np.hypot(d[:, 0], d[:, 1]) - engine.radii[pi] - engine.radii[pj]


def fd_step(engine):
    """Half the smallest overlap or open gap (at most 1e-6), rounded down to a power of two.

    Moving one coordinate by h changes a distance by at most h, so no contact opens or closes
    (jammed packings have near-contacts and rattler contacts with gaps down to ~1e-11).
    Truncation error (h / delta)^2 <~ 1e-9 for overlaps >~ 1e-3.  A power of two at least the
    spacing of the positions' floats makes x +- h exact, so the step the kernel sees is h itself
    even when h is ~1e-11 (a step of 3e-11 added to positions ~10 was off by ~1e-5)."""
    h = 2.0 ** math.floor(math.log2(0.5 * min(np.abs(gaps(engine)).min(), 1e-6)))
    assert h >= np.spacing(np.abs(engine.pos).max())
    return h


def stick(packing, rule):
    """The packing under tangential rule ``rule`` with the Coulomb cap lifted (mu = inf), which is
    what the "stick" matrix linearizes; the history is rewritten to the same forces:
    xi = -f_t / k_t for the displacement rule, and a_prev = 0 (the loading branch) for the
    rescale rule, whose unloading branch makes the law piecewise linear."""
    from dataclasses import replace

    hist = packing.contact_history.copy()
    if rule == "mindlin":
        hist[:, H_XI] = -packing.f_t / packing.k_t
    hist[:, H_A] = 0.0
    return packing.replace(law=replace(packing.law, mu=math.inf, tangential=rule), contact_history=hist)


def rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


# -- network ----------------------------------------------------------------------------------
def test_network_counts(frictional_packing, frictionless_packing):
    for pk, frictional in ((frictional_packing, True), (frictionless_packing, False)):
        net = contact_network(pk)
        pairs = pk.contact_pairs[net.contacts]
        live = ~net.rattler
        assert not net.rattler[pairs].any()
        z_i = np.bincount(pairs.ravel(), minlength=pk.n)
        assert z_i[live].min() >= (2 if frictional else 3)
        assert net.z == pytest.approx(z_i[live].sum() / live.sum(), rel=1e-15)
        assert net.z_all == pytest.approx(2 * np.count_nonzero(pk.f_n > 1e-8 * pk.f_n.mean()) / pk.n)
        assert net.rattler_fraction == net.rattler.sum() / pk.n
        assert net.delta_z == pytest.approx(net.z - (3 if frictional else 4))
        assert net.n_m == pytest.approx(net.mobilized_fraction * net.z / 2, rel=1e-12)
    # mu = 0+: rotations on, frictionless rattler rule, Delta z = z - 3
    plus = contact_network(frictionless_packing, "on")
    base = contact_network(frictionless_packing)
    assert plus.rotations and not base.rotations
    assert np.array_equal(plus.rattler, base.rattler)
    assert plus.delta_z == pytest.approx(base.z - 3)
    # a frictional packing analysed without friction uses the frictionless rule
    off = contact_network(frictional_packing, "off")
    z_off = np.bincount(frictional_packing.contact_pairs[off.contacts].ravel(), minlength=frictional_packing.n)
    assert np.all(z_off[~off.rattler] >= 3)
    assert off.rattler.sum() > contact_network(frictional_packing).rattler.sum()


def test_empty_network_is_refused():
    pk = two_grain_packing()  # one contact: both grains are rattlers under either rule
    assert contact_network(pk).n_grains == 0
    with pytest.raises(ValueError, match="every grain is a rattler.*fewer than 2"):
        dynamical_matrix(pk, allow_unconverged=True)
    with pytest.raises(ValueError, match="fewer than 3"):
        dynamical_matrix(pk, friction="off", allow_unconverged=True)


def test_mobilized_contacts_and_generalized_isostaticity(frictional_packing):
    pk = frictional_packing
    f_t = pk.f_t.copy()
    mob = np.zeros(len(f_t), dtype=bool)
    mob[::5] = True
    f_t[mob] = -pk.mu * pk.f_n[mob] * (1 - 1e-9)
    f_t[~mob] = np.clip(f_t[~mob], -0.9 * pk.mu * pk.f_n[~mob], 0.9 * pk.mu * pk.f_n[~mob])
    marked = pk.replace(f_t=f_t)
    net = contact_network(marked)
    assert np.array_equal(net.mobilized, mob & net.contacts)
    n_m = np.count_nonzero(mob & net.contacts) / np.count_nonzero(~net.rattler)
    assert net.z_iso == 3 and net.z_iso_m == pytest.approx(3 + n_m)
    assert net.delta_z == pytest.approx(net.z - 3)
    s = sensitivity(marked, mobilized_tols=(1e-12, 1e-6, 0.2))
    assert s["n_m"][0] == (1e-12, 0.0) and s["n_m"][1][1] == pytest.approx(n_m)
    assert s["n_m"][2][1] > n_m  # the clipped contacts at 0.9 mu f_n count at tolerance 0.2
    counts = [c for _, c in s["contacts"]]
    assert counts == sorted(counts, reverse=True)  # fewer force-bearing contacts as f_tol rises


# -- stiffness = Jacobian of the force kernel -------------------------------------------------
@pytest.fixture(scope="module")
def fd_packing():
    """A converged frictional packing (N = 64, mu = 0.3, p = 1e-3) whose smallest overlap or gap
    is far above the float spacing of the positions.  A contact or gap of ~1e-11 (a rattler just
    touching, as in some realizations) forces a finite-difference step so small that round-off of
    the force, ~1e-16 / h, reaches the 1e-6 tolerance."""
    pk = fricjam.prepare(64, 0.3, 1e-3, seed=6)
    assert pk.converged
    assert fd_step(Engine.from_packing(pk)) > 1e-8
    return pk


@pytest.mark.parametrize("rule", ["mindlin_rescale/force", "mindlin/force", "mindlin"])
def test_full_matrix_is_the_jacobian_of_the_force_kernel(fd_packing, rule):
    pk = stick(fd_packing, rule)
    engine = Engine.from_packing(pk)
    k_fd = finite_difference_stiffness(engine, 3, fd_step(engine))
    full = dynamical_matrix(pk, "full", f_tol=0, remove_rattlers=False).stiffness.toarray()
    assert rel(full, k_fd) < 1e-6
    # the symmetric variant drops the f_t terms: not the Jacobian of a frictional packing
    leiden = dynamical_matrix(pk, "leiden", f_tol=0, remove_rattlers=False).stiffness.toarray()
    assert rel(leiden, k_fd) > 1e-4


@pytest.mark.parametrize("lever_arm,poisson", [("radius", 0.0), ("proportional", 0.3), ("overlap", 0.25)])
def test_jacobian_for_other_lever_arms_and_poisson_ratios(fd_packing, lever_arm, poisson):
    """The h (lever-rate) term depends on the lever-arm rule and k_t / k_n on nu."""
    from dataclasses import replace

    pk = stick(fd_packing, "mindlin/force")
    pk = pk.replace(law=replace(pk.law, lever_arm=lever_arm, poisson=poisson))
    engine = Engine.from_packing(pk)
    k_fd = finite_difference_stiffness(engine, 3, fd_step(engine))
    full = dynamical_matrix(pk, "full", f_tol=0, remove_rattlers=False).stiffness.toarray()
    assert rel(full, k_fd) < 1e-6


@pytest.mark.parametrize("friction,dof", [("off", 2), ("on", 3)])
def test_frictionless_matrix_is_the_jacobian_of_the_force_kernel(frictionless_packing, friction, dof):
    from dataclasses import replace

    pk = frictionless_packing
    law = pk.law if friction == "off" else replace(pk.law, mu=math.inf)
    engine = Engine.from_packing(pk.replace(law=law))
    k_fd = finite_difference_stiffness(engine, dof, fd_step(engine))
    for variant in ("leiden", "full"):  # identical without tangential forces
        dm = dynamical_matrix(pk, variant, friction, f_tol=0, remove_rattlers=False)
        assert dm.symmetric  # so the symmetric solver is used even for "full"
        assert dm.stiffness.shape == (dof * pk.n, dof * pk.n)
        assert rel(dm.stiffness.toarray(), k_fd) < 1e-6


def test_translational_block_is_the_hessian_of_the_hertz_energy(frictionless_packing):
    pk = frictionless_packing
    engine = Engine.from_packing(pk)
    x0 = engine.pos.copy()

    def energy(q):
        engine.pos[:] = x0 + q.reshape(-1, 2)
        return engine.elastic_energy()

    size = 2 * pk.n
    # overlaps here are >= 3e-3 and gaps >= 1e-4: h = 1e-6 gives (h/delta)^2 ~ 1e-7 truncation
    # and eps U / h^2 ~ 1e-16 * 0.1 / 1e-12 = 1e-5 of a typical k_n ~ 1: well inside 1e-3
    h = 1e-6
    assert np.abs(gaps(engine)).min() > 2 * h  # no contact opens or closes
    hess = np.empty((size, size))
    eye = np.eye(size) * h
    for a in range(size):
        for b in range(a, size):
            hess[a, b] = hess[b, a] = (energy(eye[a] + eye[b]) - energy(eye[a] - eye[b])
                                       - energy(eye[b] - eye[a]) + energy(-eye[a] - eye[b])) / (4 * h * h)
    engine.pos[:] = x0
    k = dynamical_matrix(pk, "leiden", "off", f_tol=0, remove_rattlers=False).stiffness.toarray()
    assert rel(k, hess) < 1e-3
    unstressed = dynamical_matrix(pk, "unstressed", "off", f_tol=0, remove_rattlers=False).stiffness
    assert rel(unstressed.toarray(), hess) > 1e-2  # the pre-stress term matters at p = 1e-2


@pytest.mark.parametrize("variant", VARIANTS)
def test_symmetry_and_translations(frictional_packing, variant):
    dm = dynamical_matrix(frictional_packing, variant)
    k = dm.stiffness.toarray()
    scale = np.abs(k).max()
    assert np.abs(k @ dm.translations()).max() < 1e-13 * scale
    asym = np.abs(k - k.T).max() / scale
    if variant == "full":
        assert asym > 1e-6
    else:
        assert asym < 1e-14


def test_slip_removes_the_springs_of_mobilized_contacts(frictional_packing):
    pk = frictional_packing
    f_t = np.where(np.arange(len(pk.f_t)) % 4 == 0, pk.mu * pk.f_n, 0.5 * pk.f_t)
    pk = pk.replace(f_t=f_t, contact_history=np.column_stack([f_t, pk.contact_history[:, 1:]]))
    stick_k = dynamical_matrix(pk, "leiden", mobilized="stick")
    slip_k = dynamical_matrix(pk, "leiden", mobilized="slip")
    n_mob = int(stick_k.network.mobilized.sum())
    assert n_mob > 5
    diff = (stick_k.stiffness - slip_k.stiffness).toarray()
    ev = np.linalg.eigvalsh(diff)
    # one positive semidefinite rank-one spring k_t g_xi g_xi^T per mobilized contact
    assert ev.min() > -1e-12 * ev.max()
    assert np.count_nonzero(ev > 1e-10 * ev.max()) == n_mob


# -- mass weighting ---------------------------------------------------------------------------
def two_grain_packing(mu=math.inf, delta=0.01, radii=(0.5, 0.6)):
    r = sum(radii) - delta
    engine = fricjam.Engine(np.array([[5.0, 5.0], [5.0 + r, 5.0]]), np.array(radii), box.square(20.0),
                            ContactLaw(mu=mu))
    engine.evaluate()
    return packing_from_engine(engine)


def test_disc_on_one_tangential_spring_has_frequency_sqrt_kt_l2_over_i():
    delta, radii = 0.01, (0.5, 0.6)
    pk = two_grain_packing(delta=delta, radii=radii)
    d = dynamical_matrix(pk, allow_unconverged=True, remove_rattlers=False).matrix().toarray()
    # clamp both translations and grain 0: the rotation of grain 1 alone
    r1 = radii[1]
    rstar = radii[0] * radii[1] / sum(radii)
    k_t = 2.0 * math.sqrt(rstar * delta)  # = k_n = 2 E_eff a at nu = 0
    lever = r1 - delta / 2
    inertia = 0.4 * (4 / 3) * math.pi * r1**3 * r1**2
    assert math.sqrt(d[5, 5]) == pytest.approx(math.sqrt(k_t * lever**2 / inertia), rel=1e-12)


def test_modes_oscillate_in_the_engine_at_their_frequency(frictional_packing):
    """Mass weighting against real dynamics: start the engine along a mode of D (the most
    rotational of the spectrum) with tiny amplitude; its projection oscillates at omega_k."""
    pk = stick(frictional_packing, "mindlin/force")
    modes = vibrational_modes(pk, "full", vectors=True, f_tol=0, remove_rattlers=False)
    k = int(np.argmax(np.where(modes.zero, 0.0, modes.rotational_weight)))
    assert modes.rotational_weight[k] > 0.5
    assert abs(modes.imag[k]) <= 1e-12 * modes.norm  # a real mode
    omega, e = modes.frequencies[k], modes.vectors[:, k].real
    dm = dynamical_matrix(pk, "full", f_tol=0, remove_rattlers=False)
    v = (e / np.sqrt(dm.mass)).reshape(-1, 3) * 1e-9 * omega  # q(t) = 1e-9 sin(omega t) M^-1/2 e
    engine = Engine.from_packing(pk)
    engine.vel[:] = v[:, :2]
    engine.omega[:] = v[:, 2] / engine.radii
    dt = 2 * math.pi / omega / 200
    x0, th0 = engine.pos.copy(), engine.theta.copy()
    weight = e * np.sqrt(dm.mass)  # projection of q onto the mode: e . M^1/2 q
    signal = []
    for _ in range(600):
        engine.run(1, control(dt))
        q = np.column_stack([engine.pos - x0, (engine.theta - th0) * engine.radii]).ravel()
        signal.append(weight @ q)
    signal = np.array(signal)
    t = dt * np.arange(1, len(signal) + 1)
    up = np.nonzero((signal[:-1] < 0) & (signal[1:] >= 0))[0]
    crossings = t[up] + dt * (-signal[up] / (signal[up + 1] - signal[up]))
    period = np.diff(crossings).mean()
    assert len(crossings) >= 2
    assert 2 * math.pi / period == pytest.approx(omega, rel=1e-3)


# -- modes ------------------------------------------------------------------------------------
def test_exactly_two_zero_modes(frictional_packing, frictionless_packing):
    m = vibrational_modes(frictional_packing)
    assert m.n_dof == 3 * contact_network(frictional_packing).n_grains
    assert m.n_zero == 2 and m.n_negative == 0
    m0 = vibrational_modes(frictionless_packing, friction="off")
    assert m0.n_dof == 2 * contact_network(frictionless_packing).n_grains
    assert m0.n_zero == 2
    plus = vibrational_modes(frictionless_packing, friction="on")
    assert plus.n_zero == 2
    # rattlers left in: 3 free coordinates per contactless grain (the fixture's rattlers have none)
    net = contact_network(frictional_packing)
    bearing = frictional_packing.contact_pairs[frictional_packing.f_n > net.f_tol * frictional_packing.f_n.mean()]
    assert net.rattler.sum() > 0 and not net.rattler[bearing].any()
    kept = vibrational_modes(frictional_packing, remove_rattlers=False)
    assert kept.n_zero == 2 + 3 * net.rattler.sum()


def test_sparse_lowest_modes_match_dense(frictional_packing):
    dense = vibrational_modes(frictional_packing, vectors=True)
    sparse = vibrational_modes(frictional_packing, k=12, vectors=True)
    assert not sparse.complete and dense.complete
    assert sparse.n_zero == dense.n_zero == 2  # the threshold does not depend on k
    np.testing.assert_allclose(sparse.eigenvalues[2:], dense.eigenvalues[2:12], rtol=1e-9)
    np.testing.assert_allclose(sparse.participation[2:], dense.participation[2:12], rtol=1e-6)
    full = vibrational_modes(frictional_packing, "full", k=12)
    # non-symmetric terms are O(mu delta / r) ~ 1e-3 of k_n; complex pairs need near-degenerate
    # modes, and the low modes of this packing are real (imaginary parts at round-off)
    assert full.max_imag_ratio < 1e-9
    np.testing.assert_allclose(full.eigenvalues[2:],
                               vibrational_modes(frictional_packing, "full").eigenvalues[2:12], rtol=1e-9)


def test_two_stage_eigenvalues_equal_the_one_stage_solver(frictional_packing, monkeypatch):
    """dsyevd_2stage (the dense eigenvalue path) against dsyevd: both backward stable, so on a
    dynamical matrix they agree to a few ulp of the largest eigenvalue (tolerance 1e-13), and on a
    matrix built with a known spectrum over eight decades they both recover it to 1e-13 of its
    norm.  Only the lower triangle may be read, in either memory order."""
    assert two_stage_driver() is not None  # SciPy's bundled OpenBLAS exports it: the fast path is the one tested
    a = dynamical_matrix(frictional_packing).matrix().toarray()
    ref = la.eigh(a, eigvals_only=True, driver="evd")
    fast = symmetric_eigenvalues(a.copy(), two_stage=True)
    assert np.max(np.abs(fast - ref)) <= 1e-13 * ref[-1]
    assert not np.array_equal(fast, ref)  # other roundings: the two drivers can be told apart
    np.testing.assert_array_equal(symmetric_eigenvalues(a.copy(), two_stage=False), ref)
    # by default the driver follows the order: one-stage below TWO_STAGE_MIN_ORDER, two-stage from it
    assert len(a) < lapack.TWO_STAGE_MIN_ORDER
    np.testing.assert_array_equal(symmetric_eigenvalues(a.copy()), ref)
    monkeypatch.setattr(lapack, "TWO_STAGE_MIN_ORDER", len(a))
    np.testing.assert_array_equal(symmetric_eigenvalues(a.copy()), fast)
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.standard_normal((300, 300)))
    w = np.concatenate([[0.0, 0.0], np.geomspace(1e-8, 1.0, 298)])
    b = (q * w) @ q.T
    lower = np.tril(b) + np.triu(rng.standard_normal(b.shape), 1)  # garbage above the diagonal
    for order in "CF":
        lam = symmetric_eigenvalues(np.array(lower, order=order), two_stage=True)
        assert np.max(np.abs(lam - w)) <= 1e-13
    with pytest.raises(ValueError, match="square float64"):
        symmetric_eigenvalues(np.ones((3, 4)))


def test_mode_shape_limits():
    n = 50
    plane = np.zeros((3 * n, 2))
    plane[0::3, 0] = 1.0  # uniform x translation
    plane[2::3, 1] = 1.0  # uniform rotation
    local = np.zeros((3 * n, 1))
    local[5, 0] = 1.0  # one grain's rotation
    p, r = mode_shape(np.hstack([plane, local]), 3)
    np.testing.assert_allclose(p, [1.0, 1.0, 1.0 / n])
    np.testing.assert_allclose(r, [0.0, 1.0, 1.0])


# -- DOS --------------------------------------------------------------------------------------
def test_dos_normalization_and_integrated_dos(frictional_packing):
    m = vibrational_modes(frictional_packing)
    d = density_of_states([m, m])
    assert d.n_modes == 2 * (3 * contact_network(frictional_packing).n_grains - 2) == len(d.omega)
    edges, density = d.histogram()
    assert np.sum(density * np.diff(edges)) == pytest.approx(1.0, rel=1e-12)
    assert np.allclose(np.diff(edges), 0.05)
    b = len(edges) // 2  # one bin by brute force: modes in [e_b, e_b+1) / (N_dof width)
    inside = [w for w in m.vibrational() / m.meta["pressure"] ** (1 / 6) if edges[b] <= w < edges[b + 1]]
    assert density[b] == pytest.approx(2 * len(inside) / (d.n_modes * 0.05))
    omega, value = d.curve()
    assert np.all(np.diff(value) > 0) and value[-1] == pytest.approx(1.0)
    grid = np.linspace(0, 1.1 * omega[-1], 400)
    i = d.integrated(grid)
    assert i[0] == 0.0 and i[-1] == 1.0 and np.all(np.diff(i) >= 0)
    # frequencies scaled by p^(1/6)
    raw = density_of_states([m], scale=False)
    np.testing.assert_allclose(raw.omega, d.omega[::2] * m.meta["pressure"] ** (1 / 6), rtol=1e-13)


def test_partial_spectrum_gives_exact_low_frequency_idos(frictional_packing):
    full = density_of_states([vibrational_modes(frictional_packing)])
    part = density_of_states([vibrational_modes(frictional_packing, k=30)])
    assert part.n_modes == full.n_modes and not part.complete
    grid = np.linspace(0, 0.999 * part.omega_max, 50)  # (sparse and dense agree to ~1e-12)
    np.testing.assert_allclose(part.integrated(grid), full.integrated(grid))
    assert np.isnan(part.integrated(part.omega_max * 1.01))


def test_pooling_different_analyses_is_refused(frictional_packing, frictionless_packing):
    a = vibrational_modes(frictional_packing)
    b = vibrational_modes(frictional_packing, "unstressed")
    with pytest.raises(ValueError, match="different options"):
        density_of_states([a, b])
    with pytest.raises(ValueError, match="at least one"):
        density_of_states([])
    with pytest.raises(ValueError, match="different options"):
        density_of_states([a, vibrational_modes(frictionless_packing, friction="on")])  # mu differs
    with pytest.raises(ValueError, match="bin_width must be positive"):
        density_of_states([a]).histogram(bin_width=0.0)
    with pytest.raises(ValueError, match="at least one"):
        fricjam.save_modes([], "unused.h5")


def test_plot_dos_draws_each_state(frictional_packing, tmp_path):
    from fricjam.viz.plotting import plot_dos, save_figure

    d = density_of_states([vibrational_modes(frictional_packing)])
    ax = plot_dos([d, d], labels=["a", "b"])
    assert len(ax.patches) == 2
    ax2 = plot_dos(d, integrated=True)
    assert len(ax2.lines) == 1 and ax2.get_xscale() == "log"
    path = save_figure(ax, tmp_path / "dos.png")
    assert path.stat().st_size > 1000


# -- bad input --------------------------------------------------------------------------------
def test_bad_analysis_options_are_named(frictional_packing):
    for kwargs, needle in (({"variant": "leyden"}, "variant must be one of"),
                           ({"friction": "maybe"}, "friction must be one of"),
                           ({"mobilized": "glide"}, "mobilized must be one of"),
                           ({"k": 2}, "k must be an integer >= 3"),
                           ({"f_tol": -1.0}, "f_tol must be")):
        with pytest.raises(ValueError, match=needle):
            vibrational_modes(frictional_packing, **kwargs)
    conv = frictional_packing.convergence
    from dataclasses import replace

    bad = frictional_packing.replace(convergence=replace(conv, converged=False, reason="step budget exhausted"))
    with pytest.raises(ValueError, match="not converged .*step budget exhausted.*force=True"):
        vibrational_modes(bad)
    assert vibrational_modes(bad, allow_unconverged=True).n_zero == 2
    with pytest.warns(DeprecationWarning, match="allow_unconverged"):  # fricjam 0.1's name
        assert vibrational_modes(bad, force=True).n_zero == 2
    with pytest.raises(TypeError, match="not both"):
        vibrational_modes(bad, force=True, allow_unconverged=True)


def test_analysis_options_value_is_the_keyword_form(frictional_packing, frictionless_packing):
    """One AnalysisOptions value means exactly the keywords it holds, in every analysis; the
    positional form (variant, friction, mobilized) keeps working; a field given over the value
    replaces it; errors name the option."""
    from fricjam.analysis.collapse import collapse_modes
    from fricjam.analysis.options import AnalysisOptions

    pk = frictional_packing
    opts = AnalysisOptions(variant="full", mobilized="slip", f_tol=0.0, remove_rattlers=False)
    by_value = dynamical_matrix(pk, options=opts)
    by_keywords = dynamical_matrix(pk, "full", mobilized="slip", f_tol=0.0, remove_rattlers=False)
    assert by_value.options == opts == by_keywords.options
    assert (by_value.variant, by_value.friction, by_value.mobilized) == ("full", "packing", "slip")
    assert (by_value.stiffness != by_keywords.stiffness).nnz == 0
    # a field over the value replaces it; the value itself is unchanged (frozen)
    leiden = dynamical_matrix(pk, options=opts, variant="leiden")
    assert leiden.variant == "leiden" and opts.variant == "full" and leiden.symmetric
    assert (leiden.stiffness != dynamical_matrix(pk, "leiden", mobilized="slip", f_tol=0.0,
                                                 remove_rattlers=False).stiffness).nnz == 0
    m_value = fricjam.elastic_moduli(pk, options=AnalysisOptions(variant="full"))
    m_kw = fricjam.elastic_moduli(pk, "full")
    np.testing.assert_array_equal(m_value.tensor, m_kw.tensor)
    assert m_value.meta["variant"] == "full"
    modes = vibrational_modes(pk, options=AnalysisOptions(mobilized="slip"))
    np.testing.assert_array_equal(modes.eigenvalues, vibrational_modes(pk, mobilized="slip").eigenvalues)
    assert modes.meta["mobilized"] == "slip"
    # the collapse analyses a frictionless packing at mu = 0+ unless told otherwise
    assert collapse_modes(frictionless_packing).meta["friction"] == "on"
    assert collapse_modes(frictionless_packing, options=AnalysisOptions()).meta["friction"] == "packing"
    with pytest.warns(DeprecationWarning, match="allow_unconverged"):  # 0.1's name, here too
        collapse_modes(frictionless_packing, force=True)
    with pytest.raises(TypeError, match="unknown keyword argument.*f_toll.*the options are variant"):
        dynamical_matrix(pk, f_toll=0.0)
    with pytest.raises(TypeError, match="variant given both positionally and as a keyword"):
        dynamical_matrix(pk, "full", variant="leiden")
    with pytest.raises(TypeError, match="at most 3 positional options"):
        dynamical_matrix(pk, "full", "on", "stick", "extra")
    with pytest.raises(TypeError, match="options must be an AnalysisOptions"):
        dynamical_matrix(pk, options={"variant": "full"})
    with pytest.raises(TypeError, match="passed as options="):
        dynamical_matrix(pk, opts)
    # numpy scalars are accepted and stored as plain, JSON-able numbers
    numpy_made = AnalysisOptions(f_tol=np.float32(0.5), remove_rattlers=np.True_).as_dict()
    assert json.loads(json.dumps(numpy_made)) == {**AnalysisOptions().as_dict(), "f_tol": 0.5,
                                                   "remove_rattlers": True}
    for kwargs, needle in (({"mobilized_tol": 1.0}, "mobilized_tol must be in"),
                           ({"f_tol": math.inf}, "f_tol must be a finite"),
                           ({"remove_rattlers": "yes"}, "remove_rattlers must be True or False")):
        with pytest.raises(ValueError, match=needle):
            AnalysisOptions(**kwargs)


def test_slip_counting_of_generalized_isostaticity(frictional_packing):
    """Maxwell counting with free slip: 3 N' coordinates, 2 constraints per sticking contact and 1
    per slipping one, so at least N' (3 + n_m - z) zero modes (physics.md 7)."""
    pk = slipping(frictional_packing)
    net = contact_network(pk)
    floppy = net.n_grains * (3 + net.n_m - net.z)
    assert floppy > 10
    # without the pre-stress term (negative semidefinite, it would push floppy modes below zero)
    slip = vibrational_modes(pk, "unstressed", mobilized="slip")
    assert slip.n_zero >= round(floppy)
    assert vibrational_modes(pk, "unstressed", mobilized="stick").n_zero == 2
    leiden = vibrational_modes(pk, mobilized="slip")
    assert leiden.n_zero + leiden.n_negative >= round(floppy)


@pytest.mark.slow
@pytest.mark.parametrize("mu,friction", [(0.1, "packing"), (1.0, "packing"), (math.inf, "packing"),
                                         (0.0, "off"), (0.0, "on")])
def test_two_zero_modes_at_low_pressure_n256(mu, friction):
    """Slow validation: N = 256, p = 1e-4, every variant: exactly the 2 translations, no
    unstable mode, and the sparse lowest modes agree with the dense spectrum."""
    pk = fricjam.prepare(256, mu, 1e-4, seed=7)
    assert pk.converged
    for variant in VARIANTS:
        m = vibrational_modes(pk, variant, friction)
        assert m.n_zero == 2 and m.n_negative == 0, (variant, m.summary())
        if variant == "full":
            assert m.max_imag_ratio < 1e-3
    low = vibrational_modes(pk, friction=friction, k=20)
    np.testing.assert_allclose(low.eigenvalues[2:], vibrational_modes(pk, friction=friction).eigenvalues[2:20],
                               rtol=1e-8)


def test_a_packing_moved_after_preparation_is_refused(frictional_packing):
    """Its contacts are evaluated from the stored state; a grain moved since then changes the
    stored overlaps, and the analysis refuses the packing instead of linearizing something else."""
    pk = frictional_packing
    i = int(pk.contact_pairs[0, 0])
    moved = pk.positions.copy()
    moved[i] += 1e-3
    with pytest.raises(ValueError, match="modified after preparation"):
        dynamical_matrix(pk.replace(positions=moved))
    assert len(pk.contacts) == len(pk.contact_pairs)
    np.testing.assert_array_equal(pk.contacts.f_n, pk.f_n)  # the stored forces, bit for bit
