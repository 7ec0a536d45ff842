"""The scaling claims: windows, weights, verdicts, the asymptotic fits and the claims that are
not power laws (issues 13 and 27)."""


import math

import numpy as np
import pandas as pd
import pytest

from fricjam.analysis.claims import (
    CLAIMS,
    P_TWO_SIGMA,
    Window,
    collapse_test,
    evaluate,
    finite_limit,
    fit_claims,
    level_off,
    scaled_error,
    state_table,
    verdict,
    z_claims,
    z_fits,
)
from fricjam.analysis.fits import fit_offset_power_law


def synthetic_table(rng, delta_z, gk, z, pressures, mu="1", n=1000, reals=12, noise=0.03,
                    dz_noise=True):
    """A results table of ``reals`` realizations per state with multiplicative noise; ``gk`` is
    G/K as a function of Delta z.  With ``dz_noise`` a realization's Delta z scatters too, and
    its G/K with it."""
    rows = []
    g = gk
    for dz, zz, p in zip(delta_z, z, pressures):
        for r in range(reals):
            eta = noise * rng.standard_normal() * dz_noise  # Delta z and G/K move together
            rows.append({"n": n, "mu": mu, "pressure_target": p, "pressure": p, "realization": r,
                         "status": "ok", "converged": True, "delta_z": dz * (1 + eta),
                         "z": zz + noise * 0.3 * rng.standard_normal(),
                         "K": p ** (1 / 3) * (1 + noise * rng.standard_normal()),
                         "G/K": g(dz * (1 + eta)) * (1 + 0.5 * noise * rng.standard_normal()),
                         "G/K_energy": g(dz * (1 + eta))})
    return pd.DataFrame(rows)


def test_windowed_exponent_finds_the_small_delta_z_law():
    """G/K = a Delta z / (1 + Delta z / c): exponent 1 where Delta z << c, lower over the whole
    range; the window's fits (asymptotic and pure) are consistent with 1 and the full-range one
    is not."""
    rng = np.random.default_rng(0)
    dz = np.geomspace(0.02, 200.0, 16)
    p = np.geomspace(1e-6, 1e-2, 16)
    # local slope 1 - dz / (dz + 20): above 0.97 in the window Delta z <= 0.5
    table = synthetic_table(rng, dz, lambda x: 0.8 * x / (1 + x / 20.0), 3 + dz, p, reals=8,
                            noise=0.1)
    claim = next(c for c in CLAIMS if c.key == "G/K_vs_delta_z")
    res = evaluate(claim, state_table(table, None))
    assert res["verdict"] == "consistent", res
    assert abs(res["exponent"] - 1) < 2 * res["exponent_error"]
    pure = res["pure"]
    assert pure["verdict"] == "consistent" and abs(pure["exponent"] - 1) < 2 * pure["exponent_error"]
    full = res["full_range"]
    assert full["exponent"] < 0.8 and full["verdict"] == "inconsistent"
    assert all(s["x"] <= 0.5 * 1.1 for s in res["states"])  # the window Delta z <= 0.5
    assert any("outside the window" in s["reason"] for s in res["left_out"])
    assert res["dof"] == res["n"] - 3 and pure["dof"] == res["n"] - 2
    assert pure["chi2"] / pure["dof"] < 2.5
    # local slopes approach 1 at small Delta z, and the ratio G/K / Delta z is flat there
    slopes = [q["slope"] for q in res["local_slopes"]]
    assert abs(np.mean(slopes) - 1) < 0.2
    r = [q["ratio"] for q in res["ratio"]]
    assert np.ptp(np.log(r)) < 0.4


def test_fixed_exponent_recovers_z_j():
    """z = z_J + A p^(1/3) + B p^(2/3): beta fixed at 1/3 on p <= 1e-3 recovers z_J within its
    error; the same fixed-exponent fit over the full range is pulled below z_J by the correction
    and fits worse."""
    rng = np.random.default_rng(1)
    p = np.geomspace(1e-6, 3e-2, 9)
    zj, a, b = 3.95, 4.0, 1.0
    z = zj + a * p ** (1 / 3) + b * p ** (2 / 3)
    # z scatters by 0.03 between realizations (N ~ 1000), 12 realizations per state
    table = synthetic_table(rng, z - 3, lambda x: 0.2 * x, z, p, mu="0", noise=0.1)
    entry = z_fits(state_table(table, None), Window(p_max=1e-3))["0"]
    f = entry["beta_fixed"]
    assert f["beta_fixed"] and f["beta"] == pytest.approx(1 / 3)
    assert abs(f["z_J"] - zj) < 2 * f["z_J_error"]
    assert f["n"] == 6 and all(r["pressure"] > 1e-3 for r in entry["left_out"])
    # over the full range the correction pulls the fixed-exponent z_J below the truth
    w = z_fits(state_table(table, None), Window())["0"]["beta_fixed"]
    assert w["z_J"] < zj - 2 * w["z_J_error"]
    assert w["chi2"] / w["dof"] > 2 * f["chi2"] / f["dof"]


def test_fixed_exponent_error_bars_cover_the_truth():
    """Over repeated draws, z_J falls within its 1-sigma error about 68 % of the time."""
    rng = np.random.default_rng(2)
    p = np.geomspace(1e-6, 1e-3, 6)
    zj, a, sigma = 3.97, 3.0, 0.01
    hits = []
    for _ in range(300):
        z = zj + a * p ** (1 / 3) + sigma * rng.standard_normal(len(p))
        fit = fit_offset_power_law(p, z, np.full(len(p), sigma), exponent=1 / 3)
        hits.append(abs(fit.offset - zj) <= fit.offset_error)
    assert 0.6 < np.mean(hits) < 0.76


def test_verdicts():
    assert verdict({"n": 2, "exponent": 1.0, "exponent_error": 0.01}, 1.0) == "not resolved"
    assert verdict({"n": 5, "exponent": 1.0, "exponent_error": 0.2}, 1.0) == "not resolved"
    assert verdict({"n": 5, "exponent": 1.1, "exponent_error": 0.06}, 1.0) == "consistent"
    assert verdict({"n": 5, "exponent": 1.2, "exponent_error": 0.06}, 1.0) == "inconsistent"


def test_excluded_states_are_listed_with_reasons():
    rng = np.random.default_rng(3)
    dz = np.geomspace(0.05, 0.4, 5)
    table = synthetic_table(rng, dz, lambda x: x, 3 + dz, np.geomspace(1e-5, 1e-3, 5))
    table.loc[table["pressure_target"] == table["pressure_target"].max(), "status"] = "floppy"
    table.loc[table["pressure_target"] == table["pressure_target"].max(), "G/K"] = np.nan
    claim = next(c for c in CLAIMS if c.key == "G/K_vs_delta_z")
    res = evaluate(claim, state_table(table, None))
    assert res["n"] == 4
    assert [s["pressure"] for s in res["left_out"]] == [1e-3]
    omega = next(c for c in CLAIMS if c.key == "omega_star_vs_delta_z")
    res = evaluate(omega, state_table(table, None))
    assert res["n"] == 0 and res["verdict"] == "not resolved"
    assert all("no omega*" in s["reason"] for s in res["left_out"])


def test_the_collapse_reference_state_enters_the_omega_star_fit():
    """The reference state of the collapse has a zero ratio error (fit_error) by construction;
    it must be fitted with its whole error, not left out as a state without an error."""
    rng = np.random.default_rng(5)
    dz = np.geomspace(0.05, 0.4, 5)
    ps = np.geomspace(1e-5, 1e-3, 5)
    table = synthetic_table(rng, dz, lambda x: x, 3 + dz, ps)
    omega = pd.DataFrame({"n": 1000, "mu": "1", "pressure_target": ps, "omega_star": 0.9 * dz,
                          "fit_error": 0.03 * 0.9 * dz, "error": 0.05 * 0.9 * dz,
                          "systematic_estimated": True, "reference": ps == ps.max()})
    omega.loc[omega["reference"], "fit_error"] = 0.0
    states = state_table(table, omega)
    ref = next(s for s in states if s["pressure"] == ps.max())
    assert ref["omega_star_err"] == pytest.approx(0.05 * 0.9 * dz[-1])
    claim = next(c for c in CLAIMS if c.key == "omega_star_vs_delta_z")
    res = evaluate(claim, states)
    assert res["n"] == 5 and not res["left_out"]
    assert res["exponent"] == pytest.approx(1.0, abs=3 * res["exponent_error"])


def test_a_window_that_leaves_too_few_states_is_an_error():
    rng = np.random.default_rng(4)
    dz = np.geomspace(0.05, 0.4, 5)
    table = synthetic_table(rng, dz, lambda x: x, 3 + dz, np.geomspace(1e-5, 1e-3, 5))
    with pytest.raises(ValueError, match="fewer than 3 states"):
        fit_claims(table, pd.DataFrame(), p_max=1e-9)
    with pytest.raises(ValueError, match="p_min"):
        Window(p_min=1e-3, p_max=1e-4)


# --- issue 27: the asymptotic answers ---------------------------------------------------------

GK = next(c for c in CLAIMS if c.key == "G/K_vs_delta_z")
DZ = np.geomspace(0.03, 0.45, 10)
PS = np.geomspace(1e-7, 1e-3, 10)


def gk_claim(law, seed, noise=0.1, mu="1", dz_noise=True):
    """The G/K claim on 10 states, 12 realizations each: ``noise`` per realization gives about
    noise / sqrt(12) ~ 3 % on each state's mean, the errors of the paper preset."""
    rng = np.random.default_rng(seed)
    table = synthetic_table(rng, DZ, law, 3 + DZ, PS, mu=mu, noise=noise, dz_noise=dz_noise)
    return evaluate(GK, state_table(table, None, seed))


def test_the_corrected_fit_recovers_the_leading_exponent():
    """y = x (1 + 0.5 x): the asymptotic exponent is 1 within its errors, where the pure fit on
    x <= 0.5 is pulled to ~1.1 and called inconsistent.  Over 20 samples the asymptotic verdict
    is consistent in at least 16 (2 sigma: 19 of 20 expected) and the pure one inconsistent in
    at least 18.  Where the errors of the states are their scatter about the law (Delta z
    known), AICc prefers the corrected form; where Delta z and G/K scatter together, the
    effective variance overstates the errors (chi2 / dof ~ 0.3) and it may prefer neither."""
    answers = [gk_claim(lambda x: x * (1 + 0.5 * x), seed) for seed in range(20)]
    assert sum(a["verdict"] == "consistent" for a in answers) >= 16
    assert sum(a["pure"]["verdict"] == "inconsistent" for a in answers) >= 18
    a = answers[0]
    assert a["n"] == 10 and a["dof"] == 7
    assert 0.2 < a["correction"] < 1.0  # b = 0.5, recovered to its error
    assert a["exponent_error"] < 0.1 and a["pure"]["exponent"] > 1.05
    assert a["model_comparison"]["delta_chi2"] > 0
    exact_x = [gk_claim(lambda x: x * (1 + 0.5 * x), seed, dz_noise=False) for seed in range(5)]
    assert all(e["model_comparison"]["prefers"] == "corrected" for e in exact_x)
    assert all(e["verdict"] == "consistent" for e in exact_x)
    # the local slopes tend to 1 as x -> 0: their intercept is consistent with the claim
    trend = a["slope_trend"]
    assert trend["approaches"] and abs(trend["s0"] - 1) < 0.15 and trend["t"] > 0


def test_a_pure_power_other_than_the_claim_is_inconsistent():
    """y = x^0.8 is inconsistent with s = 1 in the asymptotic fit too (the correction cannot
    absorb a wrong leading power), and AICc finds no need for the correction."""
    answers = [gk_claim(lambda x: x**0.8, seed) for seed in range(10)]
    assert all(a["verdict"] == "inconsistent" for a in answers), [a["reason"] for a in answers]
    assert np.mean([a["exponent"] for a in answers]) == pytest.approx(0.8, abs=0.03)
    assert all(a["model_comparison"]["prefers"] != "corrected" for a in answers)
    assert not answers[0]["slope_trend"]["approaches"]


def test_the_corrected_fit_refuses_a_correction_that_swamps_the_leading_power():
    """Without a bound on b the fit is degenerate (b c >> 1 is another pure power); a minimum at
    the bound is an error, not an exponent."""
    from fricjam.analysis.fits import fit_corrected_power_law

    x = np.geomspace(0.01, 0.5, 8)
    with pytest.raises(ValueError, match="edge of its range"):
        fit_corrected_power_law(x, x**2 * (1 + 50 * x), 0.01 * x**2 * (1 + 50 * x))
    fit = fit_corrected_power_law(x, 2 * x * (1 - 0.8 * x), 1e-6 * x)
    assert fit.exponent == pytest.approx(1, abs=1e-5) and fit.correction == pytest.approx(-0.8, abs=1e-4)
    assert fit.prefactor == pytest.approx(2, rel=1e-5) and fit.dof == 5
    assert fit.local_slope(0.0) == pytest.approx(1, abs=1e-5)


def test_verdicts_at_two_sigma_and_the_pdg_scale():
    """2 sigma, not 3: an exponent 2.5 sigma away is inconsistent; a chi2 / dof of 4 doubles an
    error, one below 1 leaves it."""
    assert verdict({"n": 5, "exponent": 1.25, "exponent_error": 0.1}, 1.0) == "inconsistent"
    assert verdict({"n": 5, "exponent": 1.19, "exponent_error": 0.1}, 1.0) == "consistent"
    assert verdict({"n": 3, "exponent": 1.0, "exponent_error": 0.01}, 1.0, need=4) == "not resolved"
    assert scaled_error(0.1, 12.0, 3) == pytest.approx(0.2)
    assert scaled_error(0.1, 1.0, 3) == pytest.approx(0.1)


def test_a_state_on_the_window_edge_is_inside():
    """The bounds are inclusive: a state at p = p_max, or at Delta z = delta_z_max, is fitted."""
    w = Window(delta_z_max=0.5, p_min=1e-6, p_max=1e-4)
    assert w.contains(0.5, 1e-4) and w.contains(0.1, 1e-6)
    assert not w.contains(0.50001, 1e-4) and not w.contains(0.1, 1.0001e-4)
    rng = np.random.default_rng(7)
    p = np.array([1e-6, 1e-5, 1e-4, 1e-3])
    table = synthetic_table(rng, 0.5 * p ** (1 / 3), lambda x: x, 4 + 0.5 * p ** (1 / 3), p, mu="0")
    res = level_off(state_table(table, None))  # window p <= 1e-4
    assert [s["pressure"] for s in res["states"]] == [1e-6, 1e-5, 1e-4]


def test_the_collapse_test_tells_families_apart():
    """Two families with prefactors 20 % apart are different; one family split in two is the
    same curve."""
    rng = np.random.default_rng(11)
    dz = np.geomspace(0.05, 0.5, 6)
    p = np.geomspace(1e-6, 1e-3, 6)
    a = synthetic_table(rng, dz, lambda x: 0.30 * x * (1 - 0.3 * x), 3 + dz, p, mu="1")
    b = synthetic_table(rng, dz * 1.1, lambda x: 0.36 * x * (1 - 0.3 * x), 3 + dz, p, mu="inf")
    res = collapse_test(state_table(pd.concat([a, b]), None))
    assert res["families"] == ["1", "inf"] and res["verdict"] == "inconsistent", res["reason"]
    assert res["amplitudes"]["inf"]["amplitude"] == pytest.approx(1.2, abs=0.06)
    split = synthetic_table(rng, np.geomspace(0.04, 0.5, 12), lambda x: 0.3 * x * (1 - 0.3 * x),
                            3 + np.geomspace(0.04, 0.5, 12), np.geomspace(1e-7, 1e-3, 12))
    split.loc[split["pressure_target"].isin(np.geomspace(1e-7, 1e-3, 12)[::2]), "mu"] = "inf"
    res = collapse_test(state_table(split, None))
    assert sorted(res["families"]) == ["1", "inf"]
    assert res["verdict"] == "consistent" and res["p_value"] > P_TWO_SIGMA, res["reason"]
    one = collapse_test(state_table(a, None))
    assert one["verdict"] == "not resolved" and "1 frictional families" in one["reason"]


def z_table(rng, z_of_p, p, n=1000, rattlers=0.04, reals=12, sigma=0.01):
    """mu = 0 packings with a rattler fraction, so that N' = n (1 - rattlers)."""
    rows = []
    for pp in p:
        for r in range(reals):
            rows.append({"n": n, "mu": "0", "pressure_target": pp, "pressure": pp, "realization": r,
                         "status": "ok", "converged": True, "rattler_fraction": rattlers,
                         "z": z_of_p(pp) + sigma * rng.standard_normal(), "delta_z": 0.0,
                         "K": pp ** (1 / 3), "G/K": 0.1, "G/K_energy": 0.1})
    t = pd.DataFrame(rows)
    t["delta_z"] = t["z"] - 4
    return t


def test_the_z_fits_recover_the_isostatic_value_and_beta():
    """z = z_iso(N') + 2.5 p^(1/3) at N' = 960: z_J with beta = 1/3 is z_iso = 4 - 2/960 and is
    called consistent; beta with z_iso fixed is 1/3.  An offset 0.01 below z_iso is called
    inconsistent."""
    from fricjam.core.network import finite_size_isostatic

    p = np.geomspace(1e-7, 1e-3, 5)
    z_iso = float(finite_size_isostatic(960))
    assert z_iso == pytest.approx(4 - 2 / 960)
    rng = np.random.default_rng(3)
    states = state_table(z_table(rng, lambda x: z_iso + 2.5 * x ** (1 / 3), p), None)
    assert states[0]["z_iso"] == pytest.approx(z_iso)
    out = z_claims(z_fits(states), ["0"])
    zj, beta = out["z_J_frictionless"], out["z_beta_frictionless"]
    assert zj["verdict"] == "consistent" and zj["expected"] == pytest.approx(z_iso)
    assert abs(zj["value"] - z_iso) < 2 * zj["value_error"] < 0.01
    assert beta["verdict"] == "consistent" and beta["value"] == pytest.approx(1 / 3, abs=0.03)
    assert out["z_J_largest_mu"]["verdict"] == "not resolved"  # no frictional mu here
    low = state_table(z_table(rng, lambda x: z_iso - 0.01 + 2.5 * x ** (1 / 3), p), None)
    assert z_claims(z_fits(low), ["0"])["z_J_frictionless"]["verdict"] == "inconsistent"


def test_the_z_model_comparison_picks_the_true_form():
    """z = z_iso + A p^0.45 (the isostatic offset, another exponent): AICc prefers z_iso fixed
    with beta free over z_J free with beta = 1/3.  z = 3.97 + A p^(1/3) (a lower z_J): it
    prefers beta = 1/3 with z_J free over z_iso fixed."""
    from fricjam.core.network import finite_size_isostatic

    p = np.geomspace(1e-7, 1e-3, 5)
    z_iso = float(finite_size_isostatic(960))
    rng = np.random.default_rng(5)
    a = z_fits(state_table(z_table(rng, lambda x: z_iso + 4.0 * x**0.45, p), None))["0"]
    assert a["aicc"]["iso_fixed"] < a["aicc"]["beta_fixed"] - 2
    assert a["prefers"] in ("iso_fixed", "beta_free")
    assert abs(a["iso_fixed"]["beta"] - 0.45) < 3 * a["iso_fixed"]["beta_error"] < 0.1
    b = z_fits(state_table(z_table(rng, lambda x: 3.97 + 2.5 * x ** (1 / 3), p), None))["0"]
    assert b["aicc"]["beta_fixed"] < b["aicc"]["iso_fixed"] - 2 and b["prefers"] == "beta_fixed"


def frictionless_states(rng, k_of_p, omega_of_p, p, mu="0"):
    t = z_table(rng, lambda x: 4 + 2 * x ** (1 / 3), p)
    t["mu"] = mu
    t["K"] = [k_of_p(x) * x ** (1 / 3) * (1 + 0.01 * rng.standard_normal())
              for x in t["pressure"]]
    omega = pd.DataFrame({"n": 1000, "mu": mu, "pressure_target": p,
                          "omega_star": [omega_of_p(x) for x in p],
                          "fit_error": [0.03 * omega_of_p(x) for x in p],
                          "error": [0.04 * omega_of_p(x) for x in p],
                          "systematic_estimated": True, "reference": False})
    return state_table(t, omega)


def test_k_levels_off_or_does_not():
    """K/p^(1/3) = 0.4 (1 + 2 p^(1/3)) levels off; K/p^(1/3) ~ p^0.1 does not (its lowest state is
    far from any K0 a correction in p^(1/3) extrapolates to)."""
    rng = np.random.default_rng(8)
    p = np.geomspace(1e-7, 1e-4, 4)
    good = level_off(frictionless_states(rng, lambda x: 0.4 * (1 + 2 * x ** (1 / 3)), lambda x: 1, p))
    assert good["verdict"] == "consistent", good["reason"]
    assert good["K0"] == pytest.approx(0.4, rel=0.02) and good["lowest_deviation"] < 0.05
    bad = level_off(frictionless_states(rng, lambda x: x**0.1, lambda x: 1, p))
    assert bad["verdict"] == "inconsistent", bad["reason"]
    assert bad["pure"]["exponent"] == pytest.approx(0.1, abs=0.01)


def test_omega_star_at_mu_0_plus_stays_finite_or_does_not():
    """A flat omega* is finite, omega* ~ p^(1/3) over four decades is not; one decade resolves
    neither."""
    rng = np.random.default_rng(9)
    p = np.geomspace(1e-6, 1e-2, 5)
    flat = finite_limit(frictionless_states(rng, lambda x: 0.4, lambda x: 0.6, p, mu="0+"))
    assert flat["verdict"] == "consistent" and flat["ratio"] == pytest.approx(1)
    assert flat["decades"] == pytest.approx(4)
    critical = finite_limit(frictionless_states(rng, lambda x: 0.4, lambda x: x ** (1 / 3), p,
                                                mu="0+"))
    assert critical["verdict"] == "inconsistent"
    assert critical["ratio"] == pytest.approx(1e-4 ** (1 / 3), rel=0.01)
    narrow = finite_limit(frictionless_states(rng, lambda x: 0.4, lambda x: 0.6,
                                              np.geomspace(1e-4, 1e-3, 3), mu="0+"))
    assert narrow["verdict"] == "not resolved" and "decades" in narrow["reason"]


def test_omega_star_fits_use_the_collapse_covariance():
    """A shift common to every state of a collapse (the reference's scale, a window that moves
    all alike) cancels in an exponent and in a ratio: the generalized least-squares exponent and
    its error equal those of the fit without the common part, and the mu = 0+ ratio's error is
    that of the uncorrelated part alone."""
    from fricjam.analysis.fits import fit_power_law

    rng = np.random.default_rng(12)
    x = np.geomspace(0.05, 0.5, 6)
    y = x * np.exp(0.01 * rng.standard_normal(6))
    own = np.diag(np.full(6, 1e-4))
    common = np.full((6, 6), 0.04)  # a 20 % scale noise shared by all states
    a, b = fit_power_law(x, y, cov=own), fit_power_law(x, y, cov=own + common)
    assert b.exponent == pytest.approx(a.exponent, rel=1e-9)
    assert b.exponent_error == pytest.approx(a.exponent_error, rel=1e-6)
    assert b.prefactor_error > 10 * a.prefactor_error
    # the finite-limit ratio of mu = 0+: r = 0.55 with 20 % errors per state, but 19.9 % of
    # them common to both: resolved as consistent; without the covariance, not resolved
    p = np.geomspace(1e-6, 1e-3, 4)
    states = frictionless_states(rng, lambda x: 0.4, lambda x: 0.55 if x < 1e-5 else 1.0, p, mu="0+")
    cov = np.full((4, 4), 0.199 ** 2) + np.diag(np.full(4, 0.2**2 - 0.199**2))
    for k, s in enumerate(states):
        s["omega_star_err"] = 0.2 * s["omega_star"]
        loose = finite_limit(states)
        s["omega_star_cov"] = ("1024/frictional", k, cov[k])
    assert loose["verdict"] == "not resolved" and loose["ratio_error"] > 0.1
    tight = finite_limit(states)
    assert tight["ratio"] == pytest.approx(0.55)
    assert tight["ratio_error"] == pytest.approx(0.55 * math.sqrt(2 * (0.2**2 - 0.199**2)), rel=1e-9)
    assert tight["verdict"] == "consistent"


def test_a_finite_limit_within_two_sigma_of_the_threshold_is_not_resolved():
    rng = np.random.default_rng(13)
    p = np.geomspace(1e-6, 1e-3, 4)
    states = frictionless_states(rng, lambda x: 0.4, lambda x: 0.53 if x < 1e-5 else 1.0, p, mu="0+")
    res = finite_limit(states)  # 3 % errors: r = 0.53 +- 0.022, 1.3 sigma above 1/2
    assert res["ratio"] == pytest.approx(0.53) and res["verdict"] == "not resolved", res["reason"]


def test_the_collapse_test_is_an_f_test_where_the_curve_misfits():
    """Errors claimed three times smaller than the scatter: the chi^2 test would call one family
    split in two different; the F test, which measures the families' difference against the
    curve's own misfit, calls it the same."""
    rng = np.random.default_rng(14)
    dz = np.geomspace(0.04, 0.5, 16)
    p = np.geomspace(1e-7, 1e-3, 16)
    t = synthetic_table(rng, dz, lambda x: 0.3 * x, 3 + dz, p, noise=0.05, dz_noise=False, reals=4)
    states = state_table(t, None)
    for s in states:  # scatter the means by 6 %, claim 2 %
        s["G/K"] *= 1 + 0.06 * rng.standard_normal()
        s["G/K_err"] = 0.02 * s["G/K"]
    for s in states[::2]:
        s["mu"] = "inf"
    res = collapse_test(states)
    assert res["chi2_per_family"] / res["dof"] > 3
    assert res["verdict"] == "consistent", res["reason"]


def test_every_claim_per_system_size_with_its_trend_in_n():
    """Two sizes whose G/K exponents differ (0.8 at N = 256, 1 at N = 1024): each is answered on
    its own states, the headline on the largest, and the trend in ln N is called rising; the
    finite-size figures are drawn from the answers alone."""
    from types import SimpleNamespace

    from fricjam.viz.claim_figures import finite_size, n_delta_z

    rng = np.random.default_rng(15)
    small = synthetic_table(rng, DZ, lambda x: x**0.8, 3 + DZ, PS, n=256, noise=0.05)
    large = synthetic_table(rng, DZ, lambda x: x, 3 + DZ, PS, n=1024, noise=0.05)
    fits = fit_claims(pd.concat([small, large]), pd.DataFrame())
    assert fits["n_system"] == 1024 and set(fits["by_n"]) == {"256", "1024"}
    assert fits["G/K_vs_delta_z"]["exponent"] == fits["by_n"]["1024"]["G/K_vs_delta_z"]["exponent"]
    s256 = fits["by_n"]["256"]["G/K_vs_delta_z"]
    assert abs(s256["exponent"] - 0.8) < 2.5 * s256["exponent_error"]
    trend = fits["finite_size"]["G/K_vs_delta_z"]
    assert [r["n"] for r in trend["sizes"]] == [256, 1024]
    assert trend["trend"] == "rising" and trend["slope_ln_n"] > 0
    assert trend["slope_ln_n"] == pytest.approx(
        (trend["sizes"][1]["exponent"] - trend["sizes"][0]["exponent"]) / np.log(4))
    res = SimpleNamespace(fits=fits, study={"mu": ["1"]})
    assert finite_size(res) is not None and n_delta_z(res) is not None
    one = SimpleNamespace(fits=fit_claims(large, pd.DataFrame()), study={"mu": ["1"]})
    assert "by_n" not in one.fits and finite_size(one) is None and n_delta_z(one) is None
