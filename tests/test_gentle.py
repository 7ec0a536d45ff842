"""The gentle recipe: saturated contacts stay on the Coulomb cap, the mobilized count is a property
of the packing, new protocol fields keep old task identities (issue 28)."""

import math

import numpy as np
import pytest
from helpers import packing_from_engine

import fricjam
from fricjam.core.network import MOBILIZED_SPREAD_MAX, contact_network, mobilized_sensitivity
from fricjam.dem.engine import Engine
from fricjam.dem.protocol import gentle_rate, relax, relaxation_time
from fricjam.dem.settings import GENTLENESS, Protocol, Tolerances


@pytest.fixture(scope="module")
def gentle_packing():
    """A gentle packing, N = 256, mu = 0.3, p = 1e-3 (4 s; some 40 mobilized contacts, so that
    one contact is 2.5 % of the count)."""
    pk = fricjam.prepare(256, 0.3, 1e-3, seed=2, protocol=Protocol(recipe="gentle"))
    assert pk.converged
    return pk


def test_the_gentle_recipe_stops_where_its_inflation_balanced_the_packing(gentle_packing):
    stages = [s["stage"] for s in gentle_packing.convergence.stages]
    # no relaxation at fixed radii, no affine correction, no recovery
    assert set(stages) == {"inflate", "confirm"}
    assert gentle_packing.convergence.corrections == 0 == gentle_packing.convergence.recoveries
    assert gentle_packing.protocol["protocol"]["recipe"] == "gentle"


def test_a_gentle_packing_keeps_its_saturated_contacts_on_the_cap(gentle_packing):
    """The stored gentle packing has a sharp mobilized count: contacts on the cap to rounding and a
    count that moves by at most MOBILIZED_SPREAD_MAX of itself between tolerances 1e-6 and 1e-2.
    The same packing compressed by the default recipe's last affine correction (the pressure
    tolerance, 1e-3 in the radii) and relaxed by FIRE at fixed radii fails both: the correction
    loads every sliding contact off its cap and the relaxation does not put them all back."""
    s = mobilized_sensitivity(gentle_packing)
    assert s["n_m"][1e-9] > 0.2
    assert s["spread"] <= MOBILIZED_SPREAD_MAX
    assert s["n_m"][1e-9] >= 0.9 * s["n_m"][1e-6]

    engine = Engine.from_packing(gentle_packing)
    engine.set_scale(1.0 + 1e-3)
    law = gentle_packing.law
    assert relax(engine, law, Protocol(), Tolerances(), 1e-3, 200_000) is not None
    moved = packing_from_engine(engine)
    t = mobilized_sensitivity(moved)
    assert t["spread"] > MOBILIZED_SPREAD_MAX
    assert t["n_m"][1e-9] < 0.5 * s["n_m"][1e-9]


def test_the_default_recipe_smears_the_count(frictional_packing):
    """The contrast the gentle recipe removes: the default recipe's count depends on the
    tolerance (its corrections and FIRE relaxation move sliding contacts off the cap)."""
    s = mobilized_sensitivity(frictional_packing)
    assert s["spread"] > MOBILIZED_SPREAD_MAX


def test_the_rate_is_per_relaxation_time_of_a_contact():
    p = 1e-4
    w0 = 1.5 * p ** (1 / 6)
    assert relaxation_time(0.3 * w0, p) == pytest.approx(2 / (0.3 * w0))  # underdamped: 2 / gamma
    assert relaxation_time(2 * w0, p) == pytest.approx(1 / w0)  # critical
    assert relaxation_time(20 * w0, p) == pytest.approx(20 / w0, rel=0.01)  # overdamped: gamma / w0^2
    delta = (1.4 * p) ** (2 / 3)
    assert gentle_rate(0.01, 2 * w0, p) == pytest.approx(0.01 * delta * w0)
    assert GENTLENESS["gentle"] < GENTLENESS["fast"]


def test_gentle_protocol_fields_are_checked():
    assert Protocol(recipe="gentle").kappa == GENTLENESS["gentle"]
    assert Protocol(recipe="gentle").gamma_factor == 2.0
    assert Protocol().kappa is None and Protocol().gamma_factor == 0.3
    with pytest.raises(ValueError, match="kappa .* needs recipe='gentle'"):
        Protocol(kappa=0.1)
    with pytest.raises(ValueError, match="kappa must be a positive number"):
        Protocol(recipe="gentle", kappa=-1.0)
    with pytest.raises(ValueError, match="kappa must be a positive number"):
        Protocol(recipe="gentle", kappa=math.nan)


def test_old_studies_keep_their_task_ids():
    """Task and packing ids of a default study, as fricjam computed them before the gentle recipe
    (commit 563244b): an old study folder resumes."""
    from fricjam.studies.study import Task, load_study

    study = load_study({"name": "t", "n": 64, "mu": [0.1], "pressure": [1e-3], "realizations": 1})
    task = Task(study, "0.1", 1e-3, 0)
    assert (task.id, task.packing_id) == OLD_IDS


OLD_IDS = ("e0ece640888ec7f2", "654aa3004a85f5a4")


def test_network_mobilized_sensitivity_counts_contacts_near_the_cap():
    """mobilized_sensitivity on a constructed network: known mobilizations per contact."""
    from helpers import triangular_crystal

    pk = triangular_crystal(6, 6, spacing=0.99, mu=0.5)
    c = len(pk.f_n)
    m = np.full(c, 0.5)
    m[:10] = 1.0  # on the cap
    m[10:14] = 1 - 5e-4  # just below it
    m[14:16] = 1 - 0.05
    marked = pk.replace(f_t=m * pk.mu * pk.f_n)
    s = mobilized_sensitivity(marked)
    n = pk.n
    assert s["n_m"][1e-9] == pytest.approx(10 / n) and s["n_m"][1e-2] == pytest.approx(14 / n)
    assert s["spread"] == pytest.approx(4 / 10)
    assert s["below_cap"] == {"1e-06..1e-04": 0, "1e-04..1e-02": 4, "1e-02..1e-01": 2}
    assert contact_network(marked).n_m == pytest.approx(14 / n)


def test_the_preparation_axis_of_a_study(tmp_path, capsys):
    """A study over three preparations: distinct packings per preparation, one row each, the seed
    paper's claims on the reference preparation, the generalized isostaticity line on all."""
    import json

    from fricjam.studies.executors import LocalExecutor
    from fricjam.studies.results import collect, load_results
    from fricjam.studies.study import load_study, run_study

    spec = {"name": "axis", "n": 64, "mu": [0.3], "pressure": [1e-3, 1e-2], "realizations": 2,
            "seed": 1, "preparation": ["gentle", "fast", "default"]}
    study = load_study(spec)
    tasks = study.tasks()
    assert len(tasks) == 12 and len({t.packing_id for t in tasks}) == 12
    assert {t.preparation for t in tasks} == {"gentle", "fast", "default"}
    plain = load_study({k: v for k, v in spec.items() if k != "preparation"})
    same = [t for t in tasks if t.preparation == "default"]
    assert [t.id for t in same] == [t.id for t in plain.tasks()]  # the default's tasks are the plain study's
    assert "preparation" not in plain.to_dict()
    run_study(study, tmp_path, LocalExecutor(2), progress=False)
    collect(tmp_path)
    res = load_results(tmp_path)
    assert set(res.rows["preparation"]) == {"gentle", "fast", "default"}
    assert set(res.table["preparation"]) == {"gentle"} and len(res.table) == 4
    fits = json.loads((tmp_path / "fits.json").read_text())
    iso = fits["isostaticity"]
    assert {s["preparation"] for s in iso["states"]} == {"gentle", "fast", "default"}
    assert all(s["packings"] == 2 for s in iso["states"])
    assert {f["preparation"] for f in iso["fits"]} == {"gentle", "fast", "default"}
    assert {m["preparation"] for m in iso["mobilized"]} == {"fast", "default"}
    from fricjam import cli

    assert cli.main(["fit", str(tmp_path)]) == 0
    assert "generalized isostaticity" in capsys.readouterr().out
    assert cli.main(["fit", str(tmp_path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["isostaticity"]["rules"]["p_max"] == 1e-3
    from fricjam.viz.report import write_report

    page = write_report(res).read_text()
    assert "The generalized isostaticity line" in page
    for name in ("line_z", "line_distance", "n_m_mu", "n_m_rate"):
        assert (tmp_path / "figures" / f"{name}.png").exists()
    # the spectrum near the line: the plateau ratio of each dense spectrum, its states
    near = fits["spectrum_near_line"]
    assert near["mobilized"] == "stick" and len(near["states"]) == 2
    assert res.table["plateau_ratio"].notna().any()
    assert "The spectrum near the line" in page
    assert (tmp_path / "figures" / "omega_line.png").exists()


@pytest.mark.parametrize("bad,needle", [(["slow"], "preparation entries must be"),
                                        (["gentle", "gentle"], "listed twice"),
                                        (["gentle", "kappa=0.01"], "same protocol"),
                                        (["kappa=-1"], "preparation entries must be"),
                                        ([], "non-empty list")])
def test_bad_preparations_are_refused(bad, needle):
    from fricjam.studies.study import load_study

    with pytest.raises(ValueError, match=needle):
        load_study({"n": 64, "mu": [0.3], "pressure": [1e-3], "realizations": 1,
                    "preparation": bad})


def _line_table(d0, a=1.5, noise=0.01, preparation="gentle", mus=("0.1", "1"), seed=0):
    """A synthetic results table whose distance from the line is d0 + a p^(1/3) per packing."""
    import pandas as pd

    rng = np.random.default_rng(seed)
    rows = []
    for mu in mus:
        for p in (1e-6, 1e-5, 1e-4, 1e-3):
            for r in range(8):
                n_m = 0.3 + 0.01 * rng.standard_normal()
                d = d0 + a * p ** (1 / 3) + noise * rng.standard_normal()
                rows.append({"preparation": preparation, "n": 1000, "mu": mu,
                             "pressure_target": p, "pressure": p, "z": 3 + n_m + d,
                             "n_m_cap": n_m, "mobilized_spread": 0.05, "status": "ok"})
    return pd.DataFrame(rows)


def test_isostaticity_verdicts_on_synthetic_lines():
    """A line reached (d0 = 0) is 'approach: consistent'; one missed by 0.2 is 'inconsistent' for
    gentle packings and 'away: consistent' for fast ones; gentle's larger n_m is detected."""
    import pandas as pd

    from fricjam.analysis.isostaticity import fit_distance, isostaticity_claims, state_means

    reached = isostaticity_claims(_line_table(0.0))
    assert {f["verdict"] for f in reached["fits"]} == {"consistent"}
    for f in reached["fits"]:
        assert abs(f["fit"]["d0"]) < 3 * f["fit"]["d0_error"] and f["fit"]["a"] == pytest.approx(1.5, rel=0.1)
    missed = isostaticity_claims(_line_table(0.2))
    assert {f["verdict"] for f in missed["fits"]} == {"inconsistent"}
    fast = _line_table(0.2, preparation="fast", seed=1)
    fast["n_m_cap"] -= 0.1  # fewer mobilized contacts
    both = isostaticity_claims(pd.concat([_line_table(0.0), fast]))
    verdicts = {(f["preparation"], f["claim"]): f["verdict"] for f in both["fits"]}
    assert verdicts == {("gentle", "approach"): "consistent", ("fast", "away"): "consistent"}
    assert {m["verdict"] for m in both["mobilized"]} == {"consistent"}
    assert all(m["pressure_target"] == 1e-6 for m in both["mobilized"])
    # the distance is z - 3 - n_m (a sign or a factor off moves d0)
    s = state_means(_line_table(0.0, noise=0.0))
    assert s[0]["distance"] == pytest.approx(1.5e-2, rel=1e-9)
    # too few states: no verdict
    few = [x for x in s if x["mu"] == "0.1"][:2]
    assert fit_distance(few)["d0"] is None


def test_pack_takes_the_gentle_recipe_and_its_rate(tmp_path, capsys):
    from fricjam import cli

    out = tmp_path / "g"
    assert cli.main(["pack", "--n", "64", "--mu", "0.3", "--pressure", "1e-3", "--protocol",
                     "gentle", "--kappa", "3", "--out", str(out), "--quiet", "--json"]) == 0
    pk = fricjam.load_packing(next(out.glob("*.h5")))
    assert pk.protocol["protocol"]["recipe"] == "gentle" and pk.protocol["protocol"]["kappa"] == 3.0
    capsys.readouterr()
    assert cli.main(["pack", "--n", "64", "--kappa", "3", "--out", str(out), "--quiet"]) == 2
    assert "kappa (the gentle recipe's inflation rate) needs recipe='gentle'" in capsys.readouterr().err
    assert cli.main(["pack", "--n", "64", "--mu", "0.3", "--pressure", "1e-3", "--protocol",
                     "gentle", "--kappa", "3", "--descend-from", "1e-2", "--out", str(out),
                     "--quiet", "--json"]) == 0
    low = [fricjam.load_packing(p) for p in out.glob("*.h5")]
    assert any(p.protocol["protocol"].get("descend_from") == 1e-2 for p in low)
    capsys.readouterr()
    assert cli.main(["pack", "--n", "64", "--descend-from", "1e-3", "--out", str(out), "--quiet"]) == 2
    assert "descend_from (the gentle recipe's decompression) needs" in capsys.readouterr().err


def test_the_generalized_line_claims_measure_delta_z_from_3_plus_n_m(monkeypatch):
    """Under slip (or held) the seed paper's claims are fitted again with Delta z = z - 3 - n_m
    (Henkes et al. 2010); under stick there is no such fit."""
    import pandas as pd

    import fricjam.analysis.claims as claims
    from fricjam.studies.results import _generalized_line

    table = pd.DataFrame({"mu": ["0", "0.3", "1"], "z": [4.1, 3.9, 3.2], "n_m_cap": [0.0, 0.4, 0.1],
                          "delta_z": [0.1, 0.9, 0.2]})
    seen = {}
    monkeypatch.setattr(claims, "fit_claims", lambda t, om: seen.setdefault("t", t))
    assert _generalized_line(table, None, {"analysis": {"mobilized": "stick"}}) is None
    moved = _generalized_line(table, None, {"analysis": {"mobilized": "slip"}})
    assert moved["delta_z"].tolist() == pytest.approx([0.1, 0.5, 0.1])  # mu = 0 keeps z - 4


def test_enhanced_dos_rule_and_the_low_fraction(gentle_packing):
    from fricjam.analysis.isostaticity import enhanced_dos, low_frequency_fraction

    assert enhanced_dos([0.01, 0.02, 0.015], [0.05, 0.06, 0.055])["verdict"] == "consistent"
    assert enhanced_dos([0.05, 0.06, 0.055], [0.01, 0.02, 0.015])["verdict"] == "inconsistent"
    assert enhanced_dos([0.01, 0.02], [0.02, 0.01])["verdict"] == "not resolved"
    assert enhanced_dos([0.01], [0.02])["verdict"] == "not resolved"
    modes = fricjam.vibrational_modes(gentle_packing)
    omega = np.sort(modes.vibrational())
    cut = 0.5 * (omega[9] + omega[10])  # the 10 lowest modes lie below
    p = gentle_packing.pressure
    assert low_frequency_fraction(modes, p, cut / p ** (1 / 6)) == pytest.approx(10 / len(omega))
    with pytest.raises(ValueError, match="same packings"):
        enhanced_dos([0.1, 0.2], [0.1])
    lowest = fricjam.vibrational_modes(gentle_packing, k=20)
    with pytest.raises(ValueError, match="whole spectrum"):
        low_frequency_fraction(lowest, p)



@pytest.mark.parametrize("descend_from,leg", [(None, None), (1e-2, "first"), (1e-2, "descent")])
def test_a_gentle_preparation_resumes_from_its_checkpoint_to_the_same_bits(tmp_path, monkeypatch,
                                                                           descend_from, leg):
    """Everything the gentle trajectory depends on is in the engine and the record: a run stopped
    after its first checkpoint (with a decompression: during its first leg, or during the
    descent) and started again ends with the bits of an uninterrupted one."""
    from fricjam.dem import protocol as _protocol

    law = fricjam.ContactLaw(mu=0.3)
    kw = dict(law=law, protocol=Protocol(recipe="gentle", kappa=0.1, descend_from=descend_from))
    whole = fricjam.prepare(64, None, 1e-3, seed=4, **kw)
    path = tmp_path / "g.checkpoint"
    calls = {"n": 0}
    real = _protocol.Preparation.advance

    def stop_after_a_few(self):
        real(self)
        descending = "decompression" in self.record["stages"][-1]["note"]
        if leg is None or (leg == "descent") == descending:
            calls["n"] += 1
        if calls["n"] == (20 if leg is None else 3):
            assert leg != "first" or self.record["p_target"] == descend_from
            raise KeyboardInterrupt

    monkeypatch.setattr(_protocol.Preparation, "advance", stop_after_a_few)
    with pytest.raises(KeyboardInterrupt):
        fricjam.prepare(64, None, 1e-3, seed=4, checkpoint=path, checkpoint_every=0.0, **kw)
    monkeypatch.setattr(_protocol.Preparation, "advance", real)
    assert path.exists()
    resumed = fricjam.prepare(64, None, 1e-3, seed=4, checkpoint=path, **kw)
    for name in fricjam.Packing.ARRAYS:
        assert np.array_equal(getattr(whole, name), getattr(resumed, name)), name


def test_a_low_target_is_reached_by_gentle_decompression(gentle_packing):
    """descend_from: the gentle packing at descend_from (the same trajectory as without it),
    then decompressed under the same dynamics to the target, with no relaxation, correction or
    recovery, its mobilized contacts still on the cap."""
    pk = fricjam.prepare(256, 0.3, 1e-4, seed=2,
                         protocol=Protocol(recipe="gentle", descend_from=1e-3))
    assert pk.converged and pk.pressure_target == 1e-4
    assert pk.pressure == pytest.approx(1e-4, rel=Tolerances().pressure)
    stages = pk.convergence.stages
    notes = [s["note"] for s in stages]
    k = notes.index("gentle decompression from 0.001")
    # the first leg is the gentle preparation at 1e-3, step for step
    first = [(s["stage"], s["steps"]) for s in gentle_packing.convergence.stages]
    assert [(s["stage"], s["steps"]) for s in stages[:k]] == first
    assert {s["stage"] for s in stages} == {"inflate", "confirm"}
    assert pk.convergence.corrections == 0 == pk.convergence.recoveries
    s = mobilized_sensitivity(pk)
    assert s["n_m"][1e-9] > 0.2 and s["spread"] <= MOBILIZED_SPREAD_MAX
    # unloading lowers z toward the line 3 + n_m
    before, after = contact_network(gentle_packing, mobilized_tol=1e-6), \
        contact_network(pk, mobilized_tol=1e-6)
    assert after.z - 3 - after.n_m < before.z - 3 - before.n_m


def test_targets_above_descend_from_are_prepared_as_without_it():
    kw = dict(law=fricjam.ContactLaw(mu=0.3))
    plain = fricjam.prepare(64, None, 1e-3, seed=4, protocol=Protocol(recipe="gentle", kappa=0.1),
                            **kw)
    above = fricjam.prepare(64, None, 1e-3, seed=4, **kw,
                            protocol=Protocol(recipe="gentle", kappa=0.1, descend_from=1e-4))
    for name in fricjam.Packing.ARRAYS:
        assert np.array_equal(getattr(plain, name), getattr(above, name)), name
    with pytest.raises(ValueError, match="descend_from .* needs recipe='gentle'"):
        Protocol(descend_from=1e-4)
    with pytest.raises(ValueError, match="descend_from must be a positive number"):
        Protocol(recipe="gentle", descend_from=0.0)


def test_a_preparation_stopped_before_its_descent_is_labelled_with_its_target():
    """Out of steps before the decompression began: an unconverged packing for the target asked
    for (its pressure error against it), not one for descend_from."""
    pk = fricjam.prepare(64, None, 1e-3, seed=4, law=fricjam.ContactLaw(mu=0.3),
                         protocol=Protocol(recipe="gentle", kappa=0.1, descend_from=1e-2,
                                           max_steps=20_000))
    assert not pk.converged and "budget" in pk.convergence.reason
    assert not any("decompression" in s["note"] for s in pk.convergence.stages)
    assert pk.pressure_target == 1e-3
    assert pk.convergence.pressure_error == pytest.approx(abs(pk.pressure / 1e-3 - 1), rel=1e-6)
    with pytest.raises(ValueError, match="ladder and descend_from"):
        fricjam.prepare(64, None, [1e-3, 1e-2], law=fricjam.ContactLaw(mu=0.3), ladder=True,
                        protocol=Protocol(recipe="gentle", descend_from=1e-2))
