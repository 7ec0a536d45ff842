"""The spectrum near the generalized isostaticity line (Henkes, van Hecke & van Saarloos 2010):
the plateau ratio, the distance per treatment, and the rules of the plateau and the mu -> 0 limit
(fricjam.analysis.isostaticity), on constructed spectra and states with known answers."""

import math

import numpy as np
import pandas as pd
import pytest

from fricjam.analysis.isostaticity import (OMEGA_LOW, PLATEAU_BAND, line_distance, plateau_claim,
                                           plateau_ratio, zero_limit_claim)
from fricjam.analysis.modes import Modes


def _modes(scaled, pressure, zeros=2, complete=True):
    """A spectrum whose non-zero frequencies are ``scaled p^(1/6)``, beside ``zeros`` zero modes."""
    omega = np.asarray(scaled, dtype=float) * pressure ** (1 / 6)
    lam = np.concatenate([np.zeros(zeros), omega ** 2])
    return Modes(eigenvalues=lam, imag=np.zeros_like(lam), n_dof=len(lam), complete=complete,
                 norm=1.0, method="dense" if complete else "slice")


def test_plateau_ratio_counts_densities_of_the_two_bands():
    p = 1e-4
    low = np.linspace(0.01, 0.09, 6)            # 6 modes in (0, 0.1): density 60
    band = np.linspace(0.11, 0.39, 9)           # 9 in [0.1, 0.4): density 30
    high = np.linspace(0.5, 2.0, 40)
    r = plateau_ratio(_modes(np.concatenate([low, band, high]), p, zeros=7), p)
    assert r == pytest.approx((6 / OMEGA_LOW) / (9 / (PLATEAU_BAND - OMEGA_LOW)))
    assert r == pytest.approx(2.0)  # zero (floppy) modes do not count as low modes
    # the scale is p^(1/6): the same spectrum read at another pressure moves the bands
    assert plateau_ratio(_modes(np.concatenate([low, band, high]), p), 64 * p) != pytest.approx(r)
    assert math.isnan(plateau_ratio(_modes(high, p), p))  # an empty reference band
    with pytest.raises(ValueError, match="whole spectrum"):
        plateau_ratio(_modes(high, p, complete=False), p)


def test_line_distance_per_treatment():
    t = pd.DataFrame({"mu": ["0", "0.1", "1"], "z": [4.2, 3.9, 3.3], "n_m_cap": [0.0, 0.5, 0.1]})
    assert line_distance(t, "slip").tolist() == pytest.approx([0.2, 0.4, 0.2])
    assert line_distance(t, "held").tolist() == pytest.approx([0.2, 0.4, 0.2])
    assert line_distance(t, "stick").tolist() == pytest.approx([0.2, 0.9, 0.3])


def _states(r_of_d, distances=(0.2, 0.3, 0.4, 0.5, 0.6), error=0.01, mus=("0.1", "1")):
    return [{"mu": mu, "pressure_target": 1e-4, "distance": d, "distance_error": 0.01,
             "plateau": r_of_d(d), "plateau_error": error, "omega_star": 0.5 * d,
             "omega_star_error": 0.01} for mu in mus for d in distances]


def test_plateau_rule_on_constructed_states():
    grows = plateau_claim(_states(lambda d: 0.9 - 1.0 * d))
    assert grows["R0"] == pytest.approx(0.9) and grows["b"] == pytest.approx(-1.0)
    assert grows["verdict"] == "consistent" and grows["trend"] == "consistent"
    short = plateau_claim(_states(lambda d: 0.35 - 0.4 * d))  # grows, but no plateau at d = 0
    assert short["trend"] == "consistent" and short["verdict"] == "inconsistent"
    falls = plateau_claim(_states(lambda d: 0.2 + 1.0 * d))
    assert falls["trend"] == "inconsistent" and falls["verdict"] == "inconsistent"
    # frictionless and 0+ states are not part of the frictional line; too few states: no verdict
    assert plateau_claim(_states(lambda d: 0.9 - d, mus=("0", "0+")))["verdict"] == "not resolved"
    assert plateau_claim(_states(lambda d: 0.9 - d, distances=(0.2, 0.3), mus=("1",)))["R0"] is None


def _limit_states(d_small, w_small, mu="0.001"):
    rows = []
    for p in (1e-4, 3e-4, 1e-3, 3e-3):
        rows.append({"n": 1000, "mu": "0", "pressure_target": p, "distance": 0.1, "distance_error": 0.01,
                     "omega_star": 0.2, "omega_star_error": 0.01})
        rows.append({"n": 1000, "mu": mu, "pressure_target": p, "distance": d_small, "distance_error": 0.01,
                     "omega_star": w_small, "omega_star_error": 0.01})
        rows.append({"n": 1000, "mu": "1", "pressure_target": p, "distance": 0.5, "distance_error": 0.01,
                     "omega_star": 0.6, "omega_star_error": 0.01})
    return rows


def test_zero_limit_rule_on_constructed_states():
    same = _limit_states(0.11, 0.21)
    smooth = zero_limit_claim(same, "slip")
    assert smooth["claim"] == "smooth" and smooth["mu"] == "0.001"
    assert smooth["verdict"] == "consistent"
    # p <= P_MAX only (3 pressures), distance and omega* at each
    assert len(smooth["comparisons"]) == 6
    assert {c["outcome"] for c in smooth["comparisons"]} == {"same"}
    assert zero_limit_claim(same, "stick")["verdict"] == "inconsistent"
    jump = _limit_states(1.0, 0.6)
    assert zero_limit_claim(jump, "stick")["verdict"] == "consistent"
    assert zero_limit_claim(jump, "held")["verdict"] == "inconsistent"
    d = next(c for c in zero_limit_claim(jump, "slip")["comparisons"] if c["quantity"] == "distance")
    assert d["difference"] == pytest.approx(0.9)  # mu = 0.001 minus mu = 0, sign kept
    # no finite mu near 0: no verdict
    assert zero_limit_claim([s for s in same if s["mu"] != "0.001"], "slip")["mu"] is None
    # an error too large to call two values the same
    loose = [{**s, "distance_error": 0.2} for s in same]
    assert zero_limit_claim(loose, "slip")["verdict"] == "not resolved"


def test_a_state_without_low_modes_has_a_counting_error():
    """A state whose packings all have R = 0 is not exact: its error is one mode's ratio over
    its packings (it then weighs in the plateau fit instead of dropping out)."""
    from fricjam.analysis.isostaticity import counts_ratio, plateau_error, spectrum_states

    one = counts_ratio(1, 30)
    assert plateau_error([0.0, 0.0], [0, 0], [30, 30]) == pytest.approx(math.sqrt(2) * one / 2)
    # counted modes: the Poisson error of each packing's ratio, or the spread if larger
    r = counts_ratio(9, 30)
    assert plateau_error([r, r], [9, 9], [30, 30]) == pytest.approx(
        math.sqrt(2 * r**2 * (1 / 9 + 1 / 30)) / 2)
    assert plateau_error([0.1, 0.9], [1, 9], [30, 30]) == pytest.approx(0.4)  # the spread
    table = pd.DataFrame({"n": 1000, "mu": "1", "pressure_target": 1e-4, "pressure": 1e-4,
                          "status": "ok", "z": [3.3, 3.3], "n_m_cap": [0.1, 0.1],
                          "plateau_ratio": [0.0, 0.0], "plateau_low": [0.0, 0.0],
                          "plateau_band": [30.0, 30.0]})
    (s,) = spectrum_states(table, pd.DataFrame(), "slip")
    assert s["plateau"] == 0.0 and s["plateau_error"] > 0 and s["distance"] == pytest.approx(0.2)
