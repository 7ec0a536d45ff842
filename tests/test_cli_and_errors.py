"""Command line, bad input and crash safety of the output."""

import json
import math

import h5py
import numpy as np
import pytest
from helpers import slipping

import fricjam
from fricjam import cli


def run(capsys, *argv):
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_pack_and_info_json(tmp_path, capsys):
    code, out, err = run(capsys, "pack", "--n", "64", "--mu", "inf", "--pressure", "1e-3",
                         "--pressure", "5e-3", "--seed", "1", "--out", str(tmp_path), "--json", "--quiet")
    assert code == 0, err
    rows = json.loads(out)["packings"]
    assert [r["pressure_target"] for r in rows] == [1e-3, 5e-3]
    assert all(r["converged"] and r["mu"] == "inf" for r in rows)
    files = sorted(tmp_path.glob("*.h5"))
    assert [f.name for f in files] == ["n64_muinf_p0.001_s1.h5", "n64_muinf_p0.005_s1.h5"]
    code, out, _ = run(capsys, "info", str(files[0]), "--json")
    assert code == 0
    info = json.loads(out)
    assert info["n"] == 64 and info["pressure"] == pytest.approx(1e-3, rel=1e-3)
    code, out, _ = run(capsys, "info", str(files[0]))
    assert "converged=True" in out
    # where the steps went: one line per kind of stage, then every stage in order
    stages = info["convergence"]["stages"]
    assert "stages: inflate" in out and "confirm" in out
    assert sum(st["steps"] for st in stages) == info["convergence"]["steps"]
    assert out.count(" steps ") >= len(stages)
    assert not list(tmp_path.glob("*.checkpoint"))  # removed once each packing finished
    with pytest.raises(SystemExit) as e:
        cli.main(["pack", "--n", "64", "--out", str(tmp_path / "t"), "--threads", "0"])
    assert e.value.code == 2 and "threads must be a positive" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()


def test_help_for_every_command(capsys):
    for argv in (["--help"], ["pack", "--help"], ["info", "--help"], ["modes", "--help"],
                 ["dos", "--help"], ["moduli", "--help"], ["strain", "--help"]):
        with pytest.raises(SystemExit) as e:
            cli.main(argv)
        assert e.value.code == 0
        assert "usage" in capsys.readouterr().out


@pytest.mark.parametrize("argv,needle", [
    (["--n", "1"], "n must be >= 2"),
    (["--n", "8"], "n=8 is too small"),
    (["--pressure", "0"], "pressure must be a positive"),
    (["--pressure=-1e-3"], "pressure must be a positive"),
    (["--pressure", "nan"], "pressure must be a positive"),
    (["--mu=-0.5"], "mu must be a number >= 0"),
    (["--mu", "nan"], "mu must be a number >= 0"),
    (["--distribution", "gauss"], "invalid choice"),
    (["--bogus"], "unrecognized arguments"),
])
def test_bad_pack_input_is_named_and_writes_nothing(tmp_path, capsys, argv, needle):
    out = tmp_path / "out"
    try:
        code = cli.main(["pack", "--out", str(out), "--quiet"] + argv)
    except SystemExit as e:  # argparse rejects before any work
        code = e.code
    err = capsys.readouterr().err
    assert code == 2
    assert needle in err
    assert not out.exists()


def test_bad_api_input():
    with pytest.raises(ValueError, match="n must be"):
        fricjam.prepare(1, 0.5, 1e-3)
    with pytest.raises(ValueError, match="pressure"):
        fricjam.prepare(64, 0.5, 0.0)
    with pytest.raises(ValueError, match="pressure"):
        fricjam.prepare(64, 0.5, [1e-3, math.nan])
    # the value as given, not its numpy form (np.int64(-1)), from a list, a tuple or an array
    for given, shown in (([1e-3, -1], "got -1$"), ((-2,), "got -2$"), (np.array([-1.5]), "got -1.5$")):
        with pytest.raises(ValueError, match=shown):
            fricjam.prepare(64, 0.5, given)
    with pytest.raises(ValueError, match="mu"):
        fricjam.prepare(64, -1.0, 1e-3)
    with pytest.raises(ValueError, match="seed"):
        fricjam.prepare(64, 0.5, 1e-3, seed=-3)
    with pytest.raises(ValueError, match="relax"):
        fricjam.Protocol(relax="newton")
    with pytest.raises(ValueError, match="distribution"):
        fricjam.Protocol(distribution="lognormal")
    with pytest.raises(ValueError, match="shape"):
        fricjam.Protocol(shape="cube")
    with pytest.raises(ValueError, match="gamma"):
        fricjam.Protocol(gamma=-1.0)
    with pytest.raises(ValueError, match="quench_window must be True or False"):
        fricjam.Protocol(quench_window="yes")
    for bad in (-1, 2.5, True):
        with pytest.raises(ValueError, match="order_min_n must be an integer >= 0"):
            fricjam.Protocol(order_min_n=bad)
    with pytest.raises(ValueError, match="force"):
        fricjam.Tolerances(force=0)
    with pytest.raises(TypeError):
        fricjam.Protocol(phi0=0.4, unknown=1)


def test_unreadable_files(tmp_path, capsys):
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    code, _, err = run(capsys, "info", str(junk))
    assert code == 2 and "not a readable HDF5 file" in err
    code, _, err = run(capsys, "info", str(tmp_path / "missing.h5"))
    assert code == 2 and "does not exist" in err
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = np.zeros(3)
    with pytest.raises(ValueError, match="not a fricjam packing"):
        fricjam.load_packing(other)


def test_a_closed_pipe_ends_a_command_quietly(tmp_path, frictional_packing):
    """`fricjam info FILE --json | head -1`: the reader leaves early; no traceback, exit 0."""
    import subprocess
    import sys

    path = frictional_packing.save(tmp_path / "p.h5")
    proc = subprocess.Popen([sys.executable, "-m", "fricjam.cli", "info", str(path), "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # before the first write: every write meets a closed pipe
    err = proc.stderr.read().decode()
    assert proc.wait() == 0 and "Traceback" not in err, err


def test_truncated_file_is_reported(tmp_path, frictional_packing):
    path = frictional_packing.save(tmp_path / "p.h5")
    with h5py.File(path, "a") as f:
        del f["f_n"]
    with pytest.raises(ValueError, match="missing 'f_n'"):
        fricjam.load_packing(path)


def test_killed_writer_leaves_no_file(tmp_path, frictional_packing, monkeypatch):
    """A failure in the middle of writing leaves neither the final file nor the temporary one."""
    calls = {"n": 0}
    real = h5py.Group.create_dataset

    def failing(self, name, **kw):
        calls["n"] += 1
        if calls["n"] == 5:
            raise KeyboardInterrupt("killed")
        return real(self, name, **kw)

    monkeypatch.setattr(h5py.Group, "create_dataset", failing)
    with pytest.raises(KeyboardInterrupt):
        frictional_packing.save(tmp_path / "p.h5")
    assert list(tmp_path.iterdir()) == []


def test_modes_and_dos_commands(tmp_path, capsys, frictional_packing, frictionless_packing):
    a = frictional_packing.save(tmp_path / "a.h5")
    b = frictionless_packing.save(tmp_path / "b.h5")
    out = tmp_path / "modes.h5"
    code, stdout, err = run(capsys, "modes", str(a), str(b), "--out", str(out), "--json")
    assert code == 0, err
    rows = json.loads(stdout)["modes"]
    assert [r["zero_modes"] for r in rows] == [2, 2]
    assert [r["source"] for r in rows] == [str(a), str(b)]
    assert [r["network"]["rotations"] for r in rows] == [True, False]
    loaded = fricjam.load_modes(out)
    direct = fricjam.vibrational_modes(frictional_packing)
    np.testing.assert_array_equal(loaded[0].eigenvalues, direct.eigenvalues)
    assert loaded[0].meta["variant"] == "leiden" and loaded[1].n_dof == rows[1]["n_dof"]
    # dos from a modes file and a packing file; one state per (mu, p target)
    png = tmp_path / "dos.png"
    code, stdout, err = run(capsys, "dos", str(out), str(a), "--plot", str(png), "--json")
    assert code == 0, err
    states = json.loads(stdout)["states"]
    assert [s["n_packings"] for s in states] == [2, 1]
    for s in states:
        widths = np.diff(s["edges"])
        assert np.sum(np.asarray(s["density"]) * widths) == pytest.approx(1.0)
    assert png.stat().st_size > 1000
    code, stdout, _ = run(capsys, "modes", str(b), "--friction", "on", "--variant", "full")
    assert code == 0 and "zero=2" in stdout


def test_modes_bad_input(tmp_path, capsys, frictional_packing):
    from dataclasses import replace

    conv = replace(frictional_packing.convergence, converged=False, reason="step budget exhausted")
    bad = frictional_packing.replace(convergence=conv).save(tmp_path / "bad.h5")
    for command in ("modes", "dos"):
        code, _, err = run(capsys, command, str(bad))
        assert code == 2 and "not converged (step budget exhausted)" in err and "--force" in err
    code, stdout, err = run(capsys, "modes", str(bad), "--force")
    assert code == 0, err
    for argv, needle in ((["modes"], "required: files"),
                         (["modes", str(bad), "--variant", "symmetric"], "invalid choice"),
                         (["dos", str(bad), "--friction", "half"], "invalid choice"),
                         (["modes", str(bad), "--k", "0"], "k must be a positive")):
        with pytest.raises(SystemExit) as e:
            cli.main(argv)
        assert e.value.code == 2 and needle in capsys.readouterr().err
    code, _, err = run(capsys, "modes", str(tmp_path / "nope.h5"))
    assert code == 2 and "does not exist" in err
    code, _, err = run(capsys, "modes", str(bad), "--force", "--out", str(tmp_path / "no" / "m.h5"))
    assert code == 2 and "does not exist" in err
    modes = tmp_path / "m.h5"
    assert run(capsys, "modes", str(bad), "--force", "--out", str(modes))[0] == 0
    code, _, err = run(capsys, "modes", str(modes))
    assert code == 2 and "not a fricjam packing file" in err


def test_moduli_and_strain_commands(tmp_path, capsys, frictional_packing, frictionless_packing):
    a = frictional_packing.save(tmp_path / "a.h5")
    b = frictionless_packing.save(tmp_path / "b.h5")
    code, out, err = run(capsys, "moduli", str(a), str(b), "--json", "--quiet")
    assert code == 0, err
    rows = json.loads(out)["moduli"]
    direct = fricjam.elastic_moduli(frictional_packing)
    assert rows[0]["K"] == direct.bulk and rows[0]["G/K"] == pytest.approx(direct.ratio)
    assert rows[1]["network"]["rotations"] is False
    code, out, _ = run(capsys, "moduli", str(a), "--quiet")
    assert code == 0 and "K/p^1/3" in out and str(a) in out
    code, out, err = run(capsys, "strain", str(a), "--eps", "1e-8", "--json", "--quiet")
    assert code == 0, err
    row = json.loads(out)
    assert row["contacts_changed"] == 0 and row["eps"] == 1e-8
    assert row["K"] == pytest.approx(row["linear_response"]["K"], rel=0.02)
    code, out, _ = run(capsys, "strain", str(b), "--eps", "1e-8", "--quiet")
    assert code == 0 and "ratio" in out


def test_moduli_reports_floppy_networks(tmp_path, capsys, frictional_packing):
    path = slipping(frictional_packing).save(tmp_path / "slip.h5")
    code, out, _ = run(capsys, "moduli", str(path), "--mobilized", "slip", "--variant",
                       "unstressed", "--quiet")
    assert code == 4 and "FLOPPY" in out and "floppy mode" in out
    with pytest.raises(SystemExit) as e:
        cli.main(["strain", str(path), "--eps", "0"])
    assert e.value.code == 2 and "eps must be a positive" in capsys.readouterr().err
    code, _, err = run(capsys, "strain", str(path), "--eps", "0.5")
    assert code == 2 and "(a tenth of the mean overlap), got 0.5" in err
