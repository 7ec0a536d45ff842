"""Spectra at scale: KPM density of states, inertia counts, spectrum slicing, methods (issue 12)."""

import math

import numpy as np
import pytest
import scipy.sparse as sp

import fricjam
from fricjam.analysis.dynamical import dynamical_matrix
from fricjam.analysis.kpm import KPMSpectrum, kpm_moments
from fricjam.analysis.slicing import count_below, eigenvalues_below


@pytest.fixture(scope="module", params=[0.5, 0.0], ids=["frictional", "frictionless"])
def matrix(request):
    """A packing's dynamical matrix and its dense spectrum (N = 600)."""
    pk = fricjam.prepare(600, request.param, 1e-4, seed=2)
    assert pk.converged
    dm = dynamical_matrix(pk)
    d = dm.matrix()
    return pk, dm, d, np.linalg.eigvalsh(d.toarray())


def exact_idos(lam, omega):
    """Dense I(omega) without the two translations."""
    w = np.sqrt(np.clip(np.sort(lam)[2:], 0, None))
    return np.searchsorted(w, omega, side="right") / len(w), w


def test_kpm_integrated_dos_against_dense(matrix):
    """|I_KPM - I| is within 3 stochastic errors plus the change of I within two kernel widths,
    at every frequency; more vectors shrink the stochastic error as 1/sqrt(R), more moments the
    kernel width as 1/(M + 1)."""
    _, dm, d, lam = matrix
    top = math.sqrt(lam.max())
    omega = np.linspace(0.02, 0.98, 200) * top
    dev = {}
    for m, r in ((256, 8), (1024, 8), (1024, 64)):
        mu, bounds = kpm_moments(d, m, r, seed=3)
        ks = KPMSpectrum(mu, bounds, dm.n_dof)
        i, err = ks.integrated(omega)
        exact, w = exact_idos(lam, omega)
        res = ks.resolution(omega)
        span = (np.searchsorted(w, omega + 2 * res) - np.searchsorted(w, omega - 2 * res)) / len(w)
        assert np.all(np.abs(i - exact) <= 3 * err + span + 1e-12), (m, r)
        dev[m, r] = (np.abs(i - exact).max(), err.mean(), ks.resolution(0.0))
    assert dev[1024, 8][2] == pytest.approx(dev[256, 8][2] * 257 / 1025)
    assert dev[1024, 64][1] == pytest.approx(dev[1024, 8][1] / math.sqrt(8), rel=0.35)
    assert dev[1024, 64][0] < dev[256, 8][0]


def test_kpm_resolution_is_uniform_in_omega_at_low_frequency(matrix):
    _, dm, d, lam = matrix
    mu, bounds = kpm_moments(d, 512, 4, seed=0)
    ks = KPMSpectrum(mu, bounds, dm.n_dof)
    top = ks.omega_top
    low = ks.resolution(np.array([1e-3, 0.02, 0.05]) * top)
    assert low == pytest.approx(math.pi * top / (2 * 513), rel=2e-3)  # the documented limit
    assert ks.resolution(0.9 * top) < 0.5 * low[0]  # narrower near the top edge


def test_inertia_counts_equal_dense_counts(matrix):
    _, _, d, lam = matrix
    top = lam.max()
    for frac in (1e-3, 1e-2, 0.05, 0.3, 0.7):
        assert count_below(d, frac * top) == np.count_nonzero(lam < frac * top)
    # a shift between two modes closer than 1e-8 relative: two copies of the matrix, one scaled
    double = sp.block_diag([d, d * (1 + 3e-9)], format="csr")
    pair = np.sort(lam)[40]
    assert count_below(double, pair * (1 + 1.5e-9)) == 2 * np.count_nonzero(lam < pair) + 1
    # a shift on an eigenvalue, to 1e-13 relative, is refused
    with pytest.raises(ValueError, match="eigenvalue"):
        count_below(d, pair * (1 + 1e-13))


def test_slices_glued_give_every_low_mode_once(matrix):
    _, _, d, lam = matrix
    cut = 0.04 * lam.max()
    got = eigenvalues_below(d, cut, k=60)  # several slices
    want = lam[lam < cut]
    assert len(got) == len(want) == count_below(d, cut)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * lam.max())


def test_methods_and_their_errors(matrix):
    pk, dm, d, lam = matrix
    top = math.sqrt(lam.max())
    dense = fricjam.vibrational_modes(pk, method="dense")
    sliced = fricjam.vibrational_modes(pk, method="slice", omega_max=0.2 * top)
    assert sliced.method == "slice" and not sliced.complete
    assert sliced.exact_top == pytest.approx(0.2 * top)
    np.testing.assert_allclose(sliced.eigenvalues, dense.eigenvalues[:len(sliced.eigenvalues)],
                               atol=1e-10 * lam.max())
    dos = fricjam.density_of_states([sliced])
    assert dos.omega_max == pytest.approx(0.2 * top / pk.pressure ** (1 / 6))
    kpm = fricjam.vibrational_modes(pk, method="kpm", n_moments=256, n_vectors=4)
    assert kpm.method == "kpm" and kpm.n_moments == 256
    assert fricjam.vibrational_modes(pk).method == "dense"  # auto: dense at this size
    with pytest.raises(ValueError, match="needs omega_max"):
        fricjam.vibrational_modes(pk, method="slice")
    with pytest.raises(ValueError, match="n_moments >= "):
        fricjam.vibrational_modes(pk, method="kpm", n_moments=64, resolution=1e-3 * top)
    with pytest.raises(ValueError, match="method must be one of"):
        fricjam.vibrational_modes(pk, method="lanczos")
    with pytest.raises(ValueError, match="cannot pool KPM spectra with eigenvalue"):
        fricjam.density_of_states([kpm, dense])
    if pk.mu > 0:
        with pytest.raises(ValueError, match="needs a symmetric matrix"):
            fricjam.vibrational_modes(pk, "full", method="kpm")


def test_collapse_modes_slice_below_a_kpm_estimate_of_omega_star(matrix):
    """Above the dense limit a collapse spectrum holds exactly the modes below 5 omega*, omega*
    estimated from KPM within 30 % of the dense crossover fit; where the cut would hold more than
    half the modes, the spectrum is dense."""
    from fricjam.analysis.collapse import CUT_FACTOR, collapse_modes
    from fricjam.analysis.spectrum import Spectrum, crossover_fit

    pk, _, _, _ = matrix
    friction = "on" if pk.mu > 0 else "off"  # mu = 0 as a study computes it
    dense = fricjam.vibrational_modes(pk, friction=friction, method="dense")
    lam = dense.eigenvalues
    exact = crossover_fit(Spectrum.from_dos(fricjam.density_of_states([dense], scale=False)))[0]
    m = collapse_modes(pk, friction=friction, dense_max_dof=100)
    choice = m.meta["cut_choice"]
    assert m.method == choice["method"] == "slice" and CUT_FACTOR == 5
    assert abs(math.log(choice["omega_star"] / exact)) < math.log(1.3)
    assert math.sqrt(m.cut) == pytest.approx(5 * choice["omega_star"], rel=1e-12)
    np.testing.assert_allclose(m.eigenvalues, dense.eigenvalues[:len(m.eigenvalues)],
                               atol=1e-10 * lam.max())
    assert np.sum(dense.eigenvalues < m.cut) == len(m.eigenvalues)
    assert choice["fraction"] == pytest.approx(len(m.eigenvalues) / dense.n_dof, abs=0.03)
    wide = collapse_modes(pk, friction=friction, dense_max_dof=100, cut_factor=1e3)
    assert wide.method == "dense" and wide.meta["cut_choice"]["fraction"] > 0.5
    if pk.mu == 0:  # mu = 0+: Delta z ~ 1 puts 5 omega* above the whole spectrum
        assert collapse_modes(pk, friction="on", dense_max_dof=100).method == "dense"
    small = collapse_modes(pk)
    assert small.method == "dense" and "cut_choice" not in small.meta
    with pytest.raises(ValueError, match="cut_factor must be a number above"):
        collapse_modes(pk, cut_factor=2)


def test_collapse_spectra_above_the_dense_limit_are_kpm_with_the_exact_check(matrix):
    """Above the dense limit a study's spectra are the KPM spectrum, with moments enough for a
    kernel width of 3 % of its own omega* estimate (or the cap), and beside it the exact modes
    below 5 omega* by slicing; at or below the limit, the dense spectrum alone; 'kpm' skips the
    check."""
    from fricjam.analysis.collapse import KPM_MAX_MOMENTS, KPM_RESOLUTION, collapse_spectra

    pk, _, _, _ = matrix
    friction = "on" if pk.mu > 0 else "off"
    kpm, exact = collapse_spectra(pk, friction=friction, dense_max_dof=100)
    assert isinstance(kpm, KPMSpectrum) and exact.method == "slice"
    rounds = kpm.meta["moment_choice"]["rounds"]
    assert rounds[0]["moments"] == 1024 and rounds[-1]["moments"] == kpm.n_moments
    estimate = rounds[-1]["omega_star"]
    assert kpm.resolution(0.0) <= KPM_RESOLUTION * estimate * 1.05 or kpm.n_moments == KPM_MAX_MOMENTS
    assert exact.meta["cut_choice"]["omega_star"] == pytest.approx(estimate, rel=1e-12)
    assert math.sqrt(exact.cut) == pytest.approx(5 * estimate, rel=1e-12)
    assert [m.method for m in collapse_spectra(pk, friction=friction)] == ["dense"]
    only = collapse_spectra(pk, friction=friction, method="kpm")
    assert len(only) == 1 and only[0].n_moments == kpm.n_moments
    with pytest.raises(ValueError, match="method must be"):
        collapse_spectra(pk, method="slice")


def test_spectra_of_every_method_round_trip(matrix, tmp_path):
    pk, _, _, lam = matrix
    top = math.sqrt(lam.max())
    spectra = [fricjam.vibrational_modes(pk, method="dense"),
               fricjam.vibrational_modes(pk, method="slice", omega_max=0.1 * top),
               fricjam.vibrational_modes(pk, method="kpm", n_moments=64, n_vectors=2)]
    back = fricjam.load_modes(fricjam.save_modes(spectra, tmp_path / "m.h5"))
    assert [s.method for s in back] == ["dense", "slice", "kpm"]
    assert back[1].cut == spectra[1].cut and back[1].eigenvalues.tobytes() == spectra[1].eigenvalues.tobytes()
    assert back[2].moments.tobytes() == spectra[2].moments.tobytes() and back[2].bounds == spectra[2].bounds


def test_schema_1_modes_files_load(tmp_path):
    """A modes file of fricjam 0.1 (schema 1, no method) reads as a dense spectrum."""
    import h5py

    pk = fricjam.prepare(64, 0.5, 1e-3, seed=1)
    m = fricjam.vibrational_modes(pk)
    path = fricjam.save_modes([m], tmp_path / "m.h5")
    with h5py.File(path, "r+") as f:  # what fricjam 0.1 wrote
        f.attrs["schema"] = 1
        del f["modes_0000"].attrs["method"]
    (old,) = fricjam.load_modes(path)
    assert old.method == "dense" and old.complete
    assert old.eigenvalues.tobytes() == m.eigenvalues.tobytes()


@pytest.fixture(scope="module")
def two_states():  # (about 20 s: the omega* comparison is a slow validation)
    """Two frictional states, three N = 500 packings each, with dense spectra."""
    states = []
    for p in (1e-4, 2e-3):
        pks = [fricjam.prepare(500, 0.5, p, seed=s) for s in range(3)]
        assert all(pk.converged for pk in pks)
        states.append((pks, [fricjam.vibrational_modes(pk, method="dense") for pk in pks]))
    return states


@pytest.mark.slow
def test_omega_star_of_every_method_agrees_with_dense(two_states):
    """omega* from sliced spectra (every mode below 4 omega*) and from KPM spectra equals the
    dense omega* within the errors."""
    dense = fricjam.omega_star([m for _, m in two_states], n_bootstrap=50)
    sliced, kpm = [], []
    for (pks, _), w in zip(two_states, dense.omega_star):
        sliced.append([fricjam.vibrational_modes(pk, method="slice",
                                                 omega_max=4 * w * pk.pressure ** (1 / 6))
                       for pk in pks])
        kpm.append([fricjam.vibrational_modes(pk, method="kpm", n_moments=2048, n_vectors=24,
                                              seed=k) for k, pk in enumerate(pks)])
    for states in (sliced, kpm):
        res = fricjam.omega_star(states, n_bootstrap=50)
        err = np.hypot(res.error, dense.error)
        assert np.all(np.abs(np.log(res.omega_star / dense.omega_star)) <= 2 * err + 0.02), \
            (res.omega_star, dense.omega_star, err)
    # a window beyond a slice's exact range is not fitted, but reported
    short = [[fricjam.vibrational_modes(pk, method="slice", omega_max=1.5 * w * pk.pressure ** (1 / 6))
              for pk in pks] for (pks, _), w in zip(two_states, dense.omega_star)]
    with pytest.raises(fricjam.analysis.spectrum.UnresolvedStateError, match="window"):
        fricjam.omega_star(short, n_bootstrap=0)


def test_same_matrix_same_bits(matrix):
    """Every Lanczos run starts from fricjam's fixed vector (ARPACK's default start is random),
    so KPM moments and bounds, slices and the lowest k repeat to the bit."""
    pk = matrix[0]
    runs = [(fricjam.vibrational_modes(pk, method="kpm", n_moments=128, n_vectors=2),
             fricjam.vibrational_modes(pk, method="slice", omega_max=0.3),
             fricjam.vibrational_modes(pk, k=20)) for _ in range(2)]
    (k1, s1, l1), (k2, s2, l2) = runs
    assert k1.moments.tobytes() == k2.moments.tobytes() and k1.bounds == k2.bounds
    assert s1.eigenvalues.tobytes() == s2.eigenvalues.tobytes()
    assert l1.eigenvalues.tobytes() == l2.eigenvalues.tobytes()


def test_the_jackson_kernel_gives_a_positive_line_of_the_predicted_width():
    """The Jackson kernel itself, on the moments of a single eigenvalue (mu_n = T_n(x0)): the
    density it gives is non-negative everywhere (the kernel's defining property: Weisse et al.,
    RMP 78, 275 (2006), sec. II.C.3), integrates to one, and the line is centred on the
    eigenvalue with a width in the Chebyshev angle of pi / (M + 1) (the kernel's resolution, to
    10 %); g_0 = 1 and the g_n fall from 1 to 0."""
    from fricjam.analysis.dynamical import N_TRANSLATIONS

    m, n_dof = 512, 1000
    theta0 = 1.1  # the eigenvalue's Chebyshev angle: lambda0 = b + a cos(theta0)
    moments = np.repeat(np.cos(np.arange(m) * theta0)[None, :], 2, axis=0)
    ks = KPMSpectrum(moments, (0.0, 4.0), n_dof)
    g = ks.kernel()
    assert g[0] == pytest.approx(1.0, abs=1e-12) and np.all(np.diff(g) < 0) and 0 <= g[-1] < 1e-4
    theta = np.linspace(1e-4, math.pi - 1e-4, 20001)
    omega = np.sqrt(2.0 + 2.0 * np.cos(theta))  # lambda = b + a cos theta, a = b = 2
    d = ks.density(omega) * (n_dof - N_TRANSLATIONS) / n_dof  # per eigenvalue
    assert d.min() >= -1e-9 * d.max()
    # the line in theta: rho(theta) = D(omega) |d omega / d theta|
    rho = d * np.abs(np.gradient(omega, theta))
    weight = np.trapezoid(rho, theta)
    assert weight == pytest.approx(1.0, abs=1e-3)
    centre = np.trapezoid(rho * theta, theta) / weight
    width = math.sqrt(np.trapezoid(rho * (theta - centre) ** 2, theta) / weight)
    assert centre == pytest.approx(theta0, abs=1e-3)
    assert width == pytest.approx(math.pi / (m + 1), rel=0.1)
