"""omega* from the integrated-DOS collapse, and power-law fits (issue 5)."""

import json

import numpy as np
import pytest

from fricjam import cli
from fricjam.analysis.collapse import omega_star, window_scan
from fricjam.analysis.fits import fit_offset_power_law, fit_power_law
from fricjam.analysis.spectrum import (
    Spectrum,
    UnresolvedStateError,
    _crossover,
    crossover_fit,
)

# synthetic spectra: I(w) = D w* (x - 1 + e^-x), x = w / w*, up to W_C (a plateau of the same
# height D for every state, so the collapse is exact), the rest spread uniformly over [W_C, W_C + 2]
D_PL, W_C = 0.1, 7.0
_GRID = np.linspace(0.0, W_C, 400001)


def sample(w_star, n, rng):
    """n i.i.d. frequencies from the synthetic spectrum, by inverse-CDF sampling."""
    cdf = D_PL * w_star * _crossover(_GRID / w_star)
    u = rng.random(n)
    w = np.interp(u, cdf, _GRID)
    high = u > cdf[-1]
    w[high] = W_C + 2.0 * (u[high] - cdf[-1]) / (1.0 - cdf[-1])
    return w


def states(truth, modes, realizations=20, seed=0):
    rng = np.random.default_rng(seed)
    return [Spectrum.from_frequencies([sample(w, int(m), rng) for _ in range(realizations)], label=f"{w:g}")
            for w, m in zip(truth, np.broadcast_to(modes, len(truth)))]


def exact(w_star):
    w = np.geomspace(1e-4, W_C, 6000)
    return Spectrum.from_curve(w, D_PL * w_star * _crossover(w / w_star), label=f"{w_star:g}")


TWO_DECADES = np.geomspace(0.02, 2.0, 5)


def test_collapse_is_exact_on_noise_free_curves():
    res = omega_star([exact(w) for w in TWO_DECADES], n_bootstrap=0)
    np.testing.assert_allclose(res.ratio, TWO_DECADES / TWO_DECADES[res.reference], rtol=1e-5)
    # the absolute scale convention: the reference's crossover-form fit
    np.testing.assert_allclose(res.omega_star, TWO_DECADES, rtol=1e-5)
    np.testing.assert_allclose(res.alternatives["crossover"], TWO_DECADES, rtol=1e-5)
    np.testing.assert_allclose(res.alternatives["plateau"], D_PL, rtol=1e-5)
    # D = D_pl (1 - e^-x) reaches half the plateau at x = ln 2 (to within the smoothing of D, a
    # centred difference of I over +-0.1 in ln omega)
    np.testing.assert_allclose(res.alternatives["half_plateau"], np.log(2) * TWO_DECADES, rtol=1e-2)
    half = omega_star([exact(w) for w in TWO_DECADES], scale="half-plateau", n_bootstrap=0)
    np.testing.assert_allclose(half.ratio, res.ratio, rtol=1e-5)
    fixed = omega_star([exact(w) for w in TWO_DECADES], scale=0.22, reference=2, n_bootstrap=0)
    np.testing.assert_allclose(fixed.omega_star, 1.1 * TWO_DECADES, rtol=1e-5)


def test_offset_absorbs_different_plateau_heights():
    w = np.geomspace(1e-4, W_C, 6000)
    curves = [Spectrum.from_curve(w, h * D_PL * s * _crossover(w / s), label=str(s))
              for s, h in zip((0.1, 0.3, 1.0), (0.7, 1.0, 1.4))]
    shifted = omega_star(curves, n_bootstrap=0, offset=True)
    truth = np.array([0.1, 0.3, 1.0]) / [0.1, 0.3, 1.0][shifted.reference]
    np.testing.assert_allclose(shifted.ratio, truth, rtol=1e-4)
    try:  # without the offset the collapse is biased, or fails outright
        plain = omega_star(curves, n_bootstrap=0)
        assert np.max(np.abs(plain.ratio / truth - 1)) > 0.05
    except UnresolvedStateError:
        pass
    np.testing.assert_allclose(np.exp(shifted.offset), np.array([0.7, 1.0, 1.4]) / [0.7, 1.0, 1.4][shifted.reference], rtol=1e-3)


def test_ratios_recovered_with_finite_sample_noise():
    """Two decades of omega* at a realistic size (20 packings of 6000 modes, ~90 modes below the
    smallest omega*): every ratio within 3 of its bootstrap errors.  The statistical error is ~1.2 / sqrt(N(omega < omega*)) (the
    pooled count below the window enters I directly), so 2% needs many modes: with >= 3.5e4
    pooled modes below omega* (error ~0.6%), the ratios are recovered within 2%."""
    truth = TWO_DECADES
    sts = states(truth, 6000, seed=3)
    res = omega_star(sts, n_bootstrap=100, seed=1)
    ratio = res.ratio / (truth / truth[res.reference]) - 1
    sigma = res.ratio_error / res.ratio
    other = np.arange(len(truth)) != res.reference
    assert np.all(np.abs(ratio[other]) < 3 * sigma[other]), (ratio, sigma)
    assert np.all(sigma[other] > 0.005)  # finite-sample noise is really there
    # many modes: 2%
    big = np.array([0.2, 0.6, 2.0])
    modes = np.ceil(3.5e4 / (D_PL * big * _crossover(np.ones(1))) / 20).astype(int)
    res = omega_star(states(big, modes, seed=4), n_bootstrap=0, systematic=False)
    assert np.all(res.modes_below >= 3.4e4)
    np.testing.assert_allclose(res.ratio, big / big[res.reference], rtol=0.02)


def test_error_bars_cover_the_truth():
    """Over independent synthetic data sets the bootstrap ratio errors cover the truth at about
    their stated confidence (1 sigma ~ 68%, 2 sigma ~ 95%)."""
    truth = np.array([0.1, 0.3, 1.0])
    z = []
    for seed in range(12):
        res = omega_star(states(truth, 4000, seed=100 + seed), n_bootstrap=60, seed=seed,
                         systematic=False, reference=2)
        r, e = res.ratio[:2], res.ratio_error[:2]  # the reference (index 2) has ratio 1 exactly
        z.extend((r / (truth[:2] / truth[2]) - 1) / (e / r))
    z = np.abs(np.array(z))
    assert 0.4 <= np.mean(z < 1) <= 0.95, z
    assert np.mean(z < 2) >= 0.8, z


def test_frequency_window_partial_spectra_and_half_plateau():
    curves = [exact(w) for w in (0.1, 0.3, 1.0)]
    # a fixed frequency window that holds every state's crossover (where the shape is)
    fixed = omega_star(curves, window=(0.15, 0.6), window_units="frequency", n_bootstrap=0)
    np.testing.assert_allclose(fixed.ratio, np.array([0.1, 0.3, 1.0]) / [0.1, 0.3, 1.0][fixed.reference],
                               rtol=1e-5)
    # a partial spectrum (the lowest modes only) gives the same omega* as the whole one
    rng = np.random.default_rng(8)
    parts = [sample(0.3, 5000, rng) for _ in range(10)]
    whole = Spectrum.from_frequencies(parts, label="whole")
    top = 2.0
    cut = Spectrum.from_frequencies([p[p <= top] for p in parts], n_modes=[5000] * 10, top=top,
                                    label="cut")
    ref = exact(1.0)
    grid = np.geomspace(0.01, 1.9, 50)
    # equal to the tabulation: between grid points (steps of ~0.002 in ln omega, where
    # d ln I / d ln omega <= 2) linear interpolation differs by < 1%
    np.testing.assert_allclose(np.interp(np.log(grid), cut.ln_grid, cut.idos()),
                               np.interp(np.log(grid), whole.ln_grid, whole.idos()), rtol=1e-2)
    a = omega_star([whole, ref], reference=1, n_bootstrap=0, systematic=False)
    b = omega_star([cut, ref], reference=1, n_bootstrap=0, systematic=False)
    # same data below the top; the two tables differ only in their grids (statistical error ~5%)
    assert b.omega_star[0] == pytest.approx(a.omega_star[0], rel=0.01)
    # the half-plateau frequency of noisy data (smoothed over >= 400 modes, ~5% noise)
    noisy = states([0.2, 1.0], 3000, seed=9)
    res = omega_star(noisy, n_bootstrap=0, systematic=False)
    np.testing.assert_allclose(res.alternatives["half_plateau"], np.log(2) * np.array([0.2, 1.0]),
                               rtol=0.15)


def test_window_scan_and_degenerate_input():
    sts = [exact(w) for w in (0.1, 0.3, 1.0)]
    overlaps, scan = window_scan(sts, overlaps=[2.0, 3.0, 5.0, 20.0])
    np.testing.assert_allclose(scan[:, :3], np.array([[0.1], [0.3], [1.0]]) * np.ones(3), rtol=1e-4)
    assert np.all(np.isnan(scan[:, 3]))  # [1, 20] omega* leaves the data of every state
    with pytest.raises(ValueError, match="at least two states"):
        omega_star(sts[:1])
    with pytest.raises(ValueError, match="0 < x1 < x2"):
        omega_star(sts, window=(3, 1))
    few = Spectrum.from_frequencies([np.sort(sample(0.05, 300, np.random.default_rng(0)))], label="few")
    with pytest.raises(ValueError, match="'few': at its crossover estimate .* fewer than 50 modes"):
        omega_star([few, states([1.0], 3000)[0]], n_bootstrap=0)
    with pytest.raises(ValueError, match="at least 50 are needed"):
        Spectrum.from_frequencies([np.ones(5)], label="tiny")
    with pytest.raises(ValueError, match="above its exact range"):
        omega_star([exact(w) for w in (0.1, 3.0)], n_bootstrap=0)
    with pytest.raises(TypeError, match="Spectrum.from_frequencies"):
        omega_star([np.ones(10), np.ones(10)])
    with pytest.raises(ValueError, match="too few modes"):
        crossover_fit(Spectrum.from_frequencies([np.linspace(1, 2, 60)], n_modes=[6000]))


# -- power laws -------------------------------------------------------------------------------
def test_power_law_recovers_exponent_with_noise():
    rng = np.random.default_rng(4)
    x = np.geomspace(5e-6, 3e-2, 8)
    truth = 0.8 * x ** (1 / 3)
    rel = 0.02
    betas, z = [], []
    for _ in range(200):
        y = truth * (1 + rel * rng.standard_normal(len(x)))
        fit = fit_power_law(x, y, yerr=rel * truth)
        betas.append(fit.exponent)
        z.append((fit.exponent - 1 / 3) / fit.exponent_error)
    assert np.mean(betas) == pytest.approx(1 / 3, abs=2e-3)
    assert 0.6 < np.mean(np.abs(z) < 1) < 0.76  # errors are honest
    free = fit_power_law(x, truth * (1 + rel * rng.standard_normal(len(x))))  # errors from scatter
    assert abs(free.exponent - 1 / 3) < 4 * free.exponent_error
    assert fit_power_law([1, 2, 4], [3, 6, 12]).exponent == pytest.approx(1.0)
    assert fit_power_law([1, 2, 4], [3, 6, 12]).prefactor == pytest.approx(3.0)


def test_offset_power_law_recovers_z_j_and_exponent():
    rng = np.random.default_rng(5)
    p = np.geomspace(5e-6, 3e-2, 8)
    z_true = 3.3 + 2.0 * p ** (1 / 3)
    hits = 0
    for _ in range(50):
        z = z_true + 0.005 * rng.standard_normal(len(p))
        fit = fit_offset_power_law(p, z, yerr=0.005)
        hits += abs(fit.offset - 3.3) < 2 * fit.offset_error
        assert fit.offset == pytest.approx(3.3, abs=0.05)
        assert fit.exponent == pytest.approx(1 / 3, abs=0.06)
    assert hits >= 40  # ~95% within 2 sigma
    fit = fit_offset_power_law(p, z_true)
    assert fit.offset == pytest.approx(3.3, abs=1e-6) and fit.exponent == pytest.approx(1 / 3, abs=1e-6)
    assert fit(p) == pytest.approx(z_true)


def test_power_law_bad_input():
    with pytest.raises(ValueError, match="at least 3 points"):
        fit_power_law([1, 2], [1, 2])
    with pytest.raises(ValueError, match="x > 0 and y > 0"):
        fit_power_law([1, 2, 3], [1, -2, 3])
    with pytest.raises(ValueError, match="at least 4 points"):
        fit_offset_power_law([1, 2, 3], [1, 2, 3])
    with pytest.raises(ValueError, match="finite"):
        fit_power_law([1, 2, np.nan], [1, 2, 3])
    with pytest.raises(ValueError, match="distinct x"):
        fit_power_law([1, 1, 1], [1, 2, 3])
    with pytest.raises(ValueError, match="yerr must be positive"):
        fit_power_law([1, 2, 3], [1, 2, 3], yerr=[1, 0, 1])
    with pytest.raises(ValueError, match="degenerate|not positive"):
        fit_offset_power_law([1, 2, 3, 4, 5], [2.0] * 5)  # y0 and A are not separable
    with pytest.raises(ValueError, match="n_bootstrap must be 0 or an integer >= 2"):
        omega_star([exact(0.1), exact(1.0)], n_bootstrap=1)
    with pytest.raises(ValueError, match="scale must be"):
        omega_star([exact(0.1), exact(1.0)], scale=float("inf"))
    with pytest.raises(ValueError, match="finite"):
        Spectrum.from_frequencies([np.array([1.0, np.nan] * 10)])
    with pytest.raises(ValueError, match="n_modes must be at least"):
        Spectrum.from_frequencies([np.linspace(0.1, 1, 20)], n_modes=[10])


def test_omega_star_command(tmp_path, capsys, frictional_packing):
    from fricjam.analysis.modes import Modes
    from fricjam.io import save_modes

    rng = np.random.default_rng(12)
    files = []
    for w_star, p in ((0.2, 1e-3), (0.6, 1e-2)):
        modes = []
        for r in range(4):
            w = np.sort(sample(w_star, 4000, rng)) * p ** (1 / 6)  # stored unscaled
            lam = np.concatenate([[0.0, 0.0], w**2])
            modes.append(Modes(eigenvalues=lam, imag=np.zeros_like(lam), n_dof=len(lam), complete=True,
                               norm=1.0, meta={"mu": 0.5, "pressure": p, "pressure_target": p,
                                               "variant": "leiden", "friction": "packing",
                                               "mobilized": "stick", "network": {"z": 3.5, "delta_z": 0.5}}))
        files.append(save_modes(modes, tmp_path / f"m{p}.h5"))
    png = tmp_path / "collapse.png"
    code = cli.main(["omega-star", *map(str, files), "--json", "--plot", str(png), "--scan-plot",
                     str(tmp_path / "scan.png"), "--bootstrap", "50"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert [s["n_packings"] for s in out["states"]] == [4, 4]
    ratio = out["states"][0]["omega_star"] / out["states"][1]["omega_star"]
    assert ratio == pytest.approx(1 / 3, rel=0.1)
    assert all(s["bootstrap"] > 0 for s in out["states"])
    assert png.stat().st_size > 1000 and len(out["window_scan"]["overlaps"]) == 12
    code = cli.main(["omega-star", *map(str, files), "--window", "3", "1"])
    assert code == 2 and "0 < x1 < x2" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["omega-star", *map(str, files), "--scale", "wide"])
    assert "scale must be" in capsys.readouterr().err
    assert cli.main(["omega-star", str(files[0])]) == 2
    assert "at least two states" in capsys.readouterr().err
    # one 64-grain packing per state does not resolve the window: exit 4, naming the state
    single = tmp_path / "one.h5"
    assert cli.main(["modes", str(frictional_packing.save(tmp_path / "a.h5")), "--out", str(single),
                     "--quiet"]) == 0
    capsys.readouterr()
    assert cli.main(["omega-star", str(single), str(files[0])]) == 4
    assert "modes" in capsys.readouterr().err
