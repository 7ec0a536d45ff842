"""Studies: configuration, resumable execution on any executor, collection, figures, report (issue 6)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import fricjam
from fricjam import cli
from fricjam.studies.executors import LocalExecutor
from fricjam.studies.study import load_study, run_study, status
from fricjam.viz.figures import FIGURES

from conftest import TINY
VOLATILE = ("runtime", "runtime_packing", "runtime_spectra", "wall_packing")  # wall-clock columns: the only ones allowed to differ


def rows(root):
    out = {}
    for p in Path(root, "tasks").glob("*/summary.json"):
        assert (p.parent / "done").exists()
        r = json.loads(p.read_text())
        out[r["task"]] = {k: v for k, v in r.items() if k not in VOLATILE}
    return out


@pytest.fixture(scope="module")
def tiny(tiny_study):
    return tiny_study


def test_tiny_study_end_to_end(tiny, capsys):
    from fricjam.studies.results import collect

    res = collect(tiny)
    t = res.table
    assert len(t) == 12 and set(t["mu"]) == {"0", "0+", "1"}
    assert (t["status"] == "ok").all(), t[["status", "error"]]
    for col in ("pressure", "phi", "z", "z_all", "rattler_fraction", "mobilized_fraction", "K", "G",
                "runtime", "steps"):
        assert np.all(np.isfinite(t[col].astype(float))), col
    # 0 and 0+ share their packings, and 0+ counts Delta z from 3
    a, b = t[t["mu"] == "0"], t[t["mu"] == "0+"]
    assert list(a["packing"]) == list(b["packing"])
    np.testing.assert_allclose(b["delta_z"].values, a["delta_z"].values + 1)
    ds = res.dos.sel(n=64)  # one system size: the n dimension has one entry
    assert res.dos["dos"].shape[:3] == (1, 3, 2)
    assert ds["dos"].shape[:2] == (3, 2) and ds["idos"].shape == (3, 2, 400)
    widths = np.diff(ds["omega"].values)[0]
    np.testing.assert_allclose(ds["dos"].sum("omega").values * widths, 1.0, rtol=1e-12)
    assert np.all(np.diff(ds["idos"].values, axis=2) >= 0)
    assert (ds["n_packings"].values == 2).all()
    assert set(res.fits) >= {"z", "omega_star_vs_p", "G/K_vs_delta_z", "K/p^(1/3)", "left_out"}
    # force statistics: PDFs over the network contacts of each state's packings
    from fricjam.core.network import contact_network
    from fricjam.studies.results import FORCE_BINS, MOBILIZATION_BINS

    rows = t[(t["mu"] == "1") & (t["pressure_target"] == 1e-3)]
    pks = [fricjam.load_packing(tiny / "packings" / f"{pid}.h5") for pid in rows["packing"]]
    keeps = [contact_network(pk).contacts for pk in pks]
    x = np.concatenate([pk.f_n[k] / pk.f_n[k].mean() for pk, k in zip(pks, keeps)])
    m = np.concatenate([np.abs(pk.f_t[k]) / pk.f_n[k] for pk, k in zip(pks, keeps)])
    expect = np.histogram(x, FORCE_BINS)[0] / (len(x) * np.diff(FORCE_BINS))
    np.testing.assert_allclose(ds["force_pdf"].sel(mu="1", pressure=1e-3).values, expect)
    expect = np.histogram(m, MOBILIZATION_BINS)[0] / (len(m) * np.diff(MOBILIZATION_BINS))
    np.testing.assert_allclose(ds["mobilization_pdf"].sel(mu="1", pressure=1e-3).values, expect)
    assert np.isnan(ds["mobilization_pdf"].sel(mu="0").values).all()
    assert np.isnan(ds["mobilization_pdf"].sel(mu="0+").values).all()
    mean = (ds["force_pdf"].sel(mu="0") * np.diff(FORCE_BINS) * ds["force"]).sum("force").values
    np.testing.assert_allclose(mean, 1.0, atol=0.05)  # <f_n / <f_n>> = 1 (to the binning)
    # figures and report from the stored results
    assert cli.main(["figures", str(tiny)]) == 0
    # every figure with something to show: no intermediate mu (fig1d), one N (no finite size),
    # and the omega* figures only where a collapse resolved states
    families = set(res.omega_star["mu"].map(lambda m: "0" if m == "0" else "frictional"))
    drawn = set(FIGURES) - {"fig1d"}
    if not len(res.omega_star):
        drawn -= {"fig2a", "fig2b"}
    if "frictional" not in families:
        drawn -= {"fig3a", "fig3c"}
    if "0" not in families:
        drawn -= {"fig3d", "fig3e"}
    assert {p.stem for p in (tiny / "figures").glob("fig*.png")} == {n for n in drawn if n[:3] == "fig"}
    for name in drawn:
        for ext in ("png", "pdf"):
            assert (tiny / "figures" / f"{name}.{ext}").stat().st_size > 1000, name
    assert not (tiny / "figures" / "fig1d.png").exists()
    assert not (tiny / "figures" / "finite_size.png").exists()
    claims = sorted(p.stem for p in (tiny / "figures").glob("claim_*.png"))
    assert {"claim_z_J_frictionless", "claim_G_K_vs_delta_z", "claim_G_K_collapse"} <= set(claims)
    assert cli.main(["report", str(tiny)]) == 0
    page = (tiny / "report.html").read_text()
    pictures = ["packing_mu0", "packing_mu0+", "packing_mu1", "mode"]
    for name in pictures:
        assert (tiny / "figures" / f"{name}.png").stat().st_size > 1000, name
    from fricjam.analysis.claims import STATEMENTS

    assert page.count("<section class='claim'") == len(STATEMENTS)
    # two sections show the z figure of mu = 0
    assert page.count("<img") == len(drawn) + len(claims) + 1 + len(pictures)
    assert "z_J" in page and fricjam.__version__ in page
    import pandas as pd
    from matplotlib.image import imread

    assert pd.read_parquet(tiny / "results.parquet").equals(res.table)
    for name in ("fig1a", "fig3b", "fig4a"):  # drawn, not blank
        img = imread(tiny / "figures" / f"{name}.png")
        assert img[..., :3].std() > 0.05, name
    capsys.readouterr()
    assert cli.main(["study", "status", str(tiny), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["tasks"] == 12 and all(r["done"] == 2 and r["pending"] == 0 for r in s["states"])


def test_run_of_a_done_study_writes_its_report_drawing_each_figure_once(tiny, tmp_path, monkeypatch, capsys):
    import shutil

    import fricjam.viz.figures as figures

    root = tmp_path / "tiny"
    shutil.copytree(tiny, root, ignore=shutil.ignore_patterns("figures", "report.html"))
    config = tmp_path / "tiny.toml"
    config.write_text(_toml(TINY))
    drawn = []
    make = figures.make_figures
    monkeypatch.setattr(figures, "make_figures", lambda *a, **k: drawn.append(1) or make(*a, **k))
    assert cli.main(["study", "run", str(config), "--out", str(root), "--quiet"]) == 0
    assert "0 of 12 tasks run" in capsys.readouterr().out
    assert len(drawn) == 1 and (root / "report.html").stat().st_size > 1000
    assert all((root / "figures" / f"{name}.png").exists() for name in ("fig1a", "fig4b", "forces"))


def test_rerun_skips_and_failures_are_reported(tiny, tmp_path, monkeypatch):
    marker = next(tiny.glob("tasks/*/done"))
    before = marker.stat().st_mtime_ns
    assert run_study(load_study(TINY), tiny, progress=False) == 0  # all done: nothing runs
    assert marker.stat().st_mtime_ns == before
    # a task that raises is recorded (no marker) and retried by the next run
    import fricjam.studies.study as st

    small = {**TINY, "mu": [1], "pressure": [1e-2], "realizations": 1}
    monkeypatch.setattr(st, "_run_task", lambda *a: (_ for _ in ()).throw(RuntimeError("boom")))
    row = st.run_task(load_study(small).tasks()[0], tmp_path)
    assert row["status"] == "error"
    st.prepare_root(load_study(small), tmp_path)
    s = status(tmp_path)
    assert s["failures"][0]["status"] == "error" and "boom" in s["failures"][0]["reason"]
    assert s["states"][0]["pending"] == 1
    # the identity is of the resolved parameters: writing a default out changes nothing
    same = load_study({**TINY, "law": {"poisson": 0}, "protocol": {"phi0": 0.4}})
    assert [t.id for t in same.tasks()] == [t.id for t in load_study(TINY).tasks()]
    with pytest.raises(ValueError, match="holds a different study"):
        run_study(load_study({**TINY, "seed": 2}), tiny, progress=False)


def test_killed_study_resumes_to_the_same_results(tmp_path, tiny):
    config = tmp_path / "kill.toml"
    config.write_text('name = "kill"\nn = 96\nmu = [0, 1]\npressure = [1e-4, 1e-3]\n'
                      'realizations = 3\nseed = 5\n')
    root = tmp_path / "killed"
    cmd = [sys.executable, "-m", "fricjam", "study", "run", str(config), "--out", str(root),
           "--workers", "2", "--no-report", "--quiet"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(root.glob("tasks/*/done"))) < 1:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its worker pool
    proc.wait()
    done = len(list(root.glob("tasks/*/done")))
    pending = sum(r["pending"] for r in status(root)["states"])
    assert pending == 12 - done and pending > 0  # killed mid-run: some tasks are left
    # resume: exactly the pending tasks run, and the result equals an uninterrupted run
    resumed = subprocess.run(cmd + ["--json"], check=False, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads(resumed.stdout)["ran"] == pending
    clean = tmp_path / "clean"
    assert subprocess.run(cmd[:7] + [str(clean)] + cmd[8:], check=False).returncode == 0
    assert rows(root) == rows(clean) and len(rows(root)) == 12
    assert not list(root.rglob("*.tmp"))
    for p in root.glob("packings/*.h5"):
        assert fricjam.load_packing(p) == fricjam.load_packing(clean / "packings" / p.name)


def test_dask_local_cluster_gives_identical_tables(tiny, tmp_path):
    distributed = pytest.importorskip("distributed")
    from fricjam.studies.executors import DaskExecutor

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        ran = run_study(load_study(TINY), tmp_path, DaskExecutor(client), progress=False)
    assert ran == 12
    assert rows(tmp_path) == rows(tiny)


@pytest.mark.parametrize("change,needle", [
    ({"colour": "red"}, "unknown study key"),
    ({"pressure": [1e-3, -1e-2]}, "pressure must be a positive"),
    ({"mu": []}, "mu must be a non-empty list"),
    ({"n": 8}, "n=8 is too small"),
    ({"mu": [0, "lots"]}, "mu entries must be numbers"),
    ({"protocol": {"phi_0": 0.3}}, "unknown \\[protocol\\] key"),
    ({"analysis": {"variant": "nope"}}, "variant must be one of"),
    ({"analysis": {"method": "slice"}}, "method must be one of \\['auto', 'dense', 'kpm'\\]"),
    ({"realizations": 0}, "realizations must be a positive integer"),
])
def test_bad_study_files_are_rejected_before_work(tmp_path, capsys, change, needle):
    import tomllib  # noqa: F401  (the files below are TOML)

    raw = {**TINY, **change}
    path = tmp_path / "bad.toml"
    path.write_text(_toml(raw))
    out = tmp_path / "out"
    code = cli.main(["study", "run", str(path), "--out", str(out), "--quiet"])
    assert code == 2 and needle.replace("\\", "") in capsys.readouterr().err.replace("\\", "")
    assert not out.exists()


def test_presets_are_valid():
    quick, paper = load_study("quick"), load_study("paper")
    for name in ("scaling", "scaling-cluster"):
        assert load_study(name).sizes[-1] in (4096, 16384)
    assert len(quick.tasks()) == 104 and quick.n == 1024 and quick.count(1024, 1e-6) == 8
    assert paper.n == 1000 and paper.realizations == 20 and "0+" in paper.mu and "inf" in paper.mu
    assert len({t.id for t in paper.tasks()}) == len(paper.tasks())
    # the spectrum presets analyse the mobilization preset's gentle packings (and each other's)
    made = {t.packing_id for t in load_study("mobilization").tasks()}
    slip, limit = load_study("mobilization-slip"), load_study("mobilization-limit")
    assert load_study("mobilization").realizations == 8 and slip.analysis["mobilized"] == "slip"
    assert {t.packing_id for t in slip.tasks() if t.mu not in ("0", "0.001")} <= made
    assert {t.packing_id for t in limit.tasks()} <= {t.packing_id for t in slip.tasks()} | made
    low = load_study("mobilization-low")
    assert low.protocol_of("gentle")["descend_from"] == 1e-4 and min(low.pressure) == 1e-5
    # at (and above) descend_from the packing is the plain gentle one: the same id
    at = [t for t in low.tasks() if t.pressure == 1e-4]
    assert at and {t.packing_id for t in at} <= made
    assert {t.packing_id for t in low.tasks() if t.pressure < 1e-4}.isdisjoint(made)


def _toml(d):
    def value(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)
    lines = [f"{k} = {value(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for k, v in d.items():
        if isinstance(v, dict):
            lines.append(f"[{k}]")
            lines.extend(f"{kk} = {value(vv)}" for kk, vv in v.items())
    return "\n".join(lines) + "\n"


def test_a_changed_protocol_reruns_every_task(tmp_path, monkeypatch):
    """A resumed study never reuses packings of another recipe: the protocol version is part of
    every task's (and packing's) identity.  (In-process, so that the changed version is seen.)"""
    import fricjam.dem.protocol
    from fricjam.studies.study import pending, prepare_root, run_task

    study = load_study({**TINY, "mu": [1], "pressure": [1e-2], "realizations": 2})
    prepare_root(study, tmp_path)
    for t in study.tasks():
        assert run_task(t, tmp_path)["status"] == "ok"
    assert pending(study, tmp_path) == []
    old = {t.packing_id for t in study.tasks()}
    versions = fricjam.dem.settings.RECIPE_VERSIONS
    default = fricjam.dem.settings.RECIPES[0]
    monkeypatch.setitem(versions, default, versions[default] + 10)
    assert {t.packing_id for t in study.tasks()}.isdisjoint(old)
    assert len(pending(study, tmp_path)) == 2  # every task runs again ...
    for t in study.tasks():
        run_task(t, tmp_path)
    assert len(list((tmp_path / "packings").glob("*.h5"))) == 4  # ... on packings made anew


def test_fit_command(tiny, capsys):
    """``fricjam fit`` prints every claim with its window and verdict; an empty window is a clear
    error (exit 2) that names the window."""
    from fricjam.analysis.claims import CLAIMS

    assert cli.main(["study", "collect", str(tiny)]) == 0
    capsys.readouterr()
    assert cli.main(["fit", str(tiny), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for c in CLAIMS:
        assert {"exponent", "verdict", "window", "left_out", "expected"} <= set(out[c.key]), c.key
    assert set(out["z"]) == {"0", "0+", "1"} and out["n_system"] == 64
    assert all(f["beta_fixed"] for f in out["z"].values())
    assert cli.main(["fit", str(tiny)]) == 0
    lines = capsys.readouterr().out.splitlines()
    head = next(line for line in lines if line.startswith("claim "))
    column = head.index("verdict")  # each column as wide as its widest cell: verdicts align
    for c in CLAIMS:
        row = next(line for line in lines if line.startswith(c.key + " "))
        assert row[column:].split("  ")[0] == out[c.key]["verdict"], row
    assert cli.main(["fit", str(tiny), "--p-max", "1e-9"]) == 2
    assert "p_max=1e-09" in capsys.readouterr().err


def test_study_run_exits_5_when_a_task_fails(tmp_path, capsys):
    """A task that raises (here: its packing path is a directory) makes ``study run`` exit 5 and
    say where to look, after the other tasks have run."""
    small = {**TINY, "mu": [1], "pressure": [1e-2, 1e-3], "realizations": 1}
    config = tmp_path / "small.toml"
    config.write_text(_toml(small))
    root = tmp_path / "run"
    from fricjam.studies.study import prepare_root

    study = load_study(small)
    prepare_root(study, root)
    bad = study.tasks()[0]
    (root / "packings" / f"{bad.packing_id}.h5").mkdir(parents=True)
    code = cli.main(["study", "run", str(config), "--out", str(root), "--quiet", "--no-report",
                     "--workers", "1"])
    assert code == 5
    assert "1 of 2 tasks failed" in capsys.readouterr().err
    s = status(root)
    assert [f["status"] for f in s["failures"]] == ["error"]
    assert sum(r["done"] for r in s["states"]) == 1


def test_local_executor_leaves_the_callers_thread_settings(tmp_path):
    """Workers start single-threaded; the parent's environment is as before (numba refuses a
    thread count that changes after its threads started)."""
    import os

    before = {v: os.environ.get(v) for v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS")}
    got = list(LocalExecutor(2).map(_thread_env, [0, 1], tmp_path))
    assert got == [("1", "1")] * 2
    assert {v: os.environ.get(v) for v in before} == before


def _thread_env(task, root):
    import os

    return os.environ.get("NUMBA_NUM_THREADS"), os.environ.get("OMP_NUM_THREADS")


class _InProcess:
    """Tasks run one after another in this process (so that a monkeypatch reaches them)."""

    workers = 1

    def map(self, fn, tasks, root):
        for t in tasks:
            yield fn(t, str(root))


def test_above_the_dense_limit_omega_star_is_kpm_with_the_exact_check(tmp_path, monkeypatch):
    """With the dense limit lowered below the packings' size, a study's spectra are KPM with the
    sliced exact modes beside them; the omega* collapse is of the KPM spectra, and the same
    collapse of the exact ones, against the same reference state at its omega*, agrees with it
    (N = 512: four packings put enough exact modes below the window of the lower state)."""
    import fricjam.analysis.modes as modes
    from fricjam.io.hdf5 import load_modes
    from fricjam.studies.results import collect

    monkeypatch.setattr(modes, "AUTO_DENSE_MAX_DOF", 100)
    study = load_study({"name": "kpm", "n": 512, "mu": [1], "pressure": [1e-3, 3e-3],
                        "realizations": 4, "seed": 2})
    assert run_study(study, tmp_path, _InProcess(), progress=False) == 8
    res = collect(tmp_path)
    assert set(res.table["method"]) == {"kpm+slice"}
    spectra = load_modes(next(tmp_path.glob("tasks/*/modes.h5")))
    assert [m.method for m in spectra] == ["kpm", "slice"]
    assert spectra[0].meta["moment_choice"]["rounds"][0]["moments"] == 1024
    assert set(res.omega_star["spectrum"]) == {"kpm"} and len(res.omega_star) == 2
    check = res.fits["kpm_check"]
    assert len(check) == 1  # the state that is not the reference
    for r in check:
        assert abs(r["difference_sigmas"]) < 3, r
        assert abs(r["kpm"] / r["exact"] - 1) < 0.1, r


def test_a_second_study_of_the_same_packings_shares_them(tiny, tmp_path, capsys, monkeypatch):
    """``--packings``: a study of the tiny study's packings under another treatment links to
    its packings/ and prepares none of them again."""
    from fricjam.studies.study import share_packings

    before = sorted((tiny / "packings").glob("*.h5"))
    mtimes = [p.stat().st_mtime_ns for p in before]
    spec = tmp_path / "slip.toml"
    spec.write_text(_toml({**TINY, "mu": [0, 1], "name": "tiny-slip",
                           "analysis": {"mobilized": "slip"}}))
    out = tmp_path / "slip"
    monkeypatch.setattr("fricjam.dem.prepare.prepare", lambda *a, **k: pytest.fail("prepared again"))
    assert cli.main(["study", "run", str(spec), "--out", str(out), "--packings",
                     str(tiny / "packings"), "--quiet", "--no-report", "--workers", "1"]) == 0
    assert (out / "packings").is_symlink()
    assert sorted((tiny / "packings").glob("*.h5")) == before
    assert [p.stat().st_mtime_ns for p in before] == mtimes
    assert {r["packing"] for r in rows(out).values()} <= {p.stem for p in before}
    with pytest.raises(ValueError, match="already holds the packings"):
        share_packings(out, tmp_path / "elsewhere")
    share_packings(out, tiny / "packings")  # the same folder again: nothing to do
