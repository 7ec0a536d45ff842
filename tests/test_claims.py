"""The scaling claims: windows, weights, verdicts, fixed-exponent fits (issue 13)."""


import numpy as np
import pandas as pd
import pytest

from fricjam.analysis.claims import (
    CLAIMS,
    Window,
    evaluate,
    fit_claims,
    state_table,
    verdict,
    z_fits,
)
from fricjam.analysis.fits import fit_offset_power_law


def synthetic_table(rng, delta_z, gk, z, pressures, mu="1", n=1000, reals=12, noise=0.03):
    """A results table of ``reals`` realizations per state with multiplicative noise; ``gk`` is
    G/K as a function of Delta z."""
    rows = []
    g = gk
    for dz, zz, p in zip(delta_z, z, pressures):
        for r in range(reals):
            eta = noise * rng.standard_normal()  # a realization's Delta z and G/K move together
            rows.append({"n": n, "mu": mu, "pressure_target": p, "pressure": p, "realization": r,
                         "status": "ok", "converged": True, "delta_z": dz * (1 + eta),
                         "z": zz + noise * 0.3 * rng.standard_normal(),
                         "K": p ** (1 / 3) * (1 + noise * rng.standard_normal()),
                         "G/K": g(dz * (1 + eta)) * (1 + 0.5 * noise * rng.standard_normal()),
                         "G/K_energy": g(dz * (1 + eta))})
    return pd.DataFrame(rows)


def test_windowed_exponent_finds_the_small_delta_z_law():
    """G/K = a Delta z / (1 + Delta z / c): exponent 1 where Delta z << c, lower over the whole
    range; the window's fit is consistent with 1 and the full-range one is not."""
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
    full = res["full_range"]
    assert full["exponent"] < 0.8 and full["verdict"] == "inconsistent"
    assert all(s["x"] <= 0.5 * 1.1 for s in res["states"])  # the window Delta z <= 0.5
    assert any("outside the window" in s["reason"] for s in res["left_out"])
    assert res["dof"] == res["n"] - 2 and res["chi2"] / res["dof"] < 2.5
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
    fixed, free = z_fits(state_table(table, None), Window(p_max=1e-3))
    f = fixed["0"]
    assert f["beta_fixed"] and f["beta"] == pytest.approx(1 / 3)
    assert abs(f["z_J"] - zj) < 2 * f["z_J_error"]
    assert f["n"] == 6 and all(r["pressure"] > 1e-3 for r in f["left_out"])
    # over the full range the correction pulls the fixed-exponent z_J below the truth
    wide, _ = z_fits(state_table(table, None), Window())
    w = wide["0"]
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
