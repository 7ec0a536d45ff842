"""GSD, extended XYZ and LAMMPS in and out (issue 7)."""

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fricjam
from fricjam import cli
from fricjam.core.network import contact_network
from fricjam.dem.engine import Engine
from fricjam.io.interchange import (
    read_lammps,
    read_xyz,
    write_gsd,
    write_lammps,
    write_xyz,
)


def test_xyz_round_trip_is_exact(tmp_path, frictional_packing):
    path = write_xyz(frictional_packing, tmp_path / "p.xyz")
    pos, radii, cell = read_xyz(path)
    assert pos.tobytes() == frictional_packing.positions.tobytes()
    assert radii.tobytes() == frictional_packing.radii.tobytes()
    assert cell.tobytes() == frictional_packing.cell.tobytes()
    lines = path.read_text().splitlines()
    rattler = contact_network(frictional_packing).rattler
    assert [ln.split()[-1] == "T" for ln in lines[2:]] == list(rattler)


def test_gsd_holds_positions_radii_and_the_contact_network(tmp_path, frictional_packing):
    import gsd.hoomd

    pk = frictional_packing
    path = write_gsd(pk, tmp_path / "p.gsd")
    with gsd.hoomd.open(str(path)) as f:
        frame = f[0]
    net = contact_network(pk)
    assert frame.configuration.dimensions == 2
    # double precision (gsd >= 4): positions are the stored ones shifted to the centred box
    pos = frame.particles.position[:, :2].astype(float)
    d = (pos - pk.positions) @ np.linalg.inv(pk.cell).T
    np.testing.assert_allclose(d - np.rint(d), 0.0, atol=1e-13)
    assert frame.particles.diameter.tobytes() == (2 * pk.radii).tobytes()
    np.testing.assert_array_equal(frame.bonds.group, pk.contact_pairs[net.contacts])
    np.testing.assert_array_equal(frame.log["bonds/f_n"], pk.f_n[net.contacts])
    np.testing.assert_array_equal(frame.log["bonds/f_t"], pk.f_t[net.contacts])
    np.testing.assert_array_equal(frame.log["bonds/mobilized"], net.mobilized[net.contacts])
    np.testing.assert_array_equal(frame.log["particles/rattler"], net.rattler)


def write_dumps(packing, prefix):
    """LAMMPS-format dumps of a packing, as LAMMPS writes them (ids from 1, the tangential force
    on the first atom of each pair, the pair order reversed for half of the pairs)."""
    n = packing.n
    box = packing.cell
    atoms = [f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp pp\n"
             f"0 {box[0, 0]:.17g}\n0 {box[1, 1]:.17g}\n-0.5 0.5\nITEM: ATOMS id radius x y"]
    atoms += [f"{i + 1} {r:.17g} {x:.17g} {y:.17g}" for i, (r, (x, y)) in
              enumerate(zip(packing.radii, packing.positions))]
    c = Engine.from_packing(packing).contacts()
    t = np.stack([-c.normal[:, 1], c.normal[:, 0]], axis=1)
    rows = []
    for k, ((i, j), fn, ft, tk) in enumerate(zip(c.pairs, c.f_n, c.f_t, t)):
        if k % 2:  # listed as (j, i): the tangential force on j is +f_t t
            rows.append(f"{j + 1} {i + 1} {fn:.17g} {ft * tk[0]:.17g} {ft * tk[1]:.17g}")
        else:  # on i: -f_t t
            rows.append(f"{i + 1} {j + 1} {fn:.17g} {-ft * tk[0]:.17g} {-ft * tk[1]:.17g}")
    rows.append(f"{1} {2} 0 0 0")  # a listed neighbour out of contact
    pairs = [f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n{len(rows)}\nITEM: BOX BOUNDS pp pp pp\n"
             f"0 {box[0, 0]:.17g}\n0 {box[1, 1]:.17g}\n-0.5 0.5\n"
             "ITEM: ENTRIES c_ids[1] c_ids[2] c_pf[1] c_pf[2] c_pf[3]"] + rows
    a, p = Path(f"{prefix}.atoms.dump"), Path(f"{prefix}.pairs.dump")
    a.write_text("\n".join(atoms) + "\n")
    p.write_text("\n".join(pairs) + "\n")
    return a, p


@pytest.mark.parametrize("name", ["frictionless_packing", "frictional_packing"])
def test_lammps_dumps_read_back_the_same_network_and_forces(tmp_path, request, name):
    pk = request.getfixturevalue(name)
    atoms, pairs = write_dumps(pk, tmp_path / "x")
    back = read_lammps(atoms, pairs, law=pk.law)
    np.testing.assert_array_equal(back.contact_pairs, pk.contact_pairs)
    np.testing.assert_allclose(back.f_n, pk.f_n, rtol=1e-12)
    np.testing.assert_allclose(back.f_t, pk.f_t, rtol=1e-10, atol=1e-14 * pk.f_n.mean())
    # the imported state is force- and torque-balanced in fricjam's engine, signs included
    assert back.converged, back.convergence
    assert back.protocol["normal_force_mismatch"] < 1e-10


def test_lammps_data_file_matches_masses(tmp_path, frictional_packing):
    data, inp = write_lammps(frictional_packing, tmp_path / "x")
    lines = data.read_text().splitlines()
    start = lines.index("Atoms # sphere") + 2
    rows = np.array([ln.split() for ln in lines[start:start + frictional_packing.n]], dtype=float)
    d, rho = rows[:, 2], rows[:, 3]
    m = rho * math.pi / 6 * d**3  # LAMMPS atom_style sphere
    np.testing.assert_allclose(m, fricjam.core.grains.masses(frictional_packing.radii)[0], rtol=1e-15)
    text = inp.read_text()
    assert "pair_coeff * * hertz/material 2.0 0 0.0 damping viscoelastic tangential mindlin_rescale/force NULL 0 0.3" in text
    with pytest.raises(ValueError, match="lever_arm 'overlap'"):
        from dataclasses import replace

        write_lammps(frictional_packing.replace(law=replace(frictional_packing.law, lever_arm="radius")),
                     tmp_path / "y")


def test_malformed_files_name_file_and_line(tmp_path, frictional_packing):
    path = write_xyz(frictional_packing, tmp_path / "p.xyz")
    lines = path.read_text().splitlines()
    lines[7] = "G 1.0 oops 0 0.5 F"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"p\.xyz' line 8: expected 6 columns"):
        read_xyz(path)
    path.write_text("\n".join(lines[:20]) + "\n")
    with pytest.raises(ValueError, match=r"line 21: truncated"):
        read_xyz(path)
    atoms, pairs = write_dumps(frictional_packing, tmp_path / "x")
    text = pairs.read_text().splitlines()
    pairs.write_text("\n".join(text[:15]) + "\n")
    with pytest.raises(ValueError, match=r"x\.pairs\.dump' line 16: truncated"):
        read_lammps(atoms, pairs)
    pairs.write_text("garbage\n")
    with pytest.raises(ValueError, match="not a LAMMPS pair/local dump"):
        read_lammps(atoms, pairs)
    bad = tmp_path / "bad.xyz"
    for header, needle in (('Lattice="1 2 x" Properties=pos:R:3', "Lattice must be 9 numbers"),
                           ('Lattice="1 0 0 0 1 0 0 0 1" Properties=pos:R:x', "width of 'pos'"),
                           ('Lattice="1 0 0 0 1 0 0 0 1 Properties=pos:R:3', "line 2: No closing quotation")):
        bad.write_text(f"1\n{header}\nG 0 0 0 0.5\n")
        with pytest.raises(ValueError, match=needle):
            read_xyz(bad)
    # dumped forces of another law are refused, naming the mismatch
    atoms, pairs = write_dumps(frictional_packing, tmp_path / "y")
    text = pairs.read_text().splitlines()
    cols = text[10].split()
    cols[2] = repr(2 * float(cols[2]))
    text[10] = " ".join(cols)
    pairs.write_text("\n".join(text) + "\n")
    with pytest.raises(ValueError, match="differ from fricjam's Hertz law"):
        read_lammps(atoms, pairs, law=frictional_packing.law)


def test_export_and_import_commands(tmp_path, capsys, frictionless_packing):
    src = frictionless_packing.save(tmp_path / "p.h5")
    for fmt in ("gsd", "xyz", "lammps"):
        assert cli.main(["export", str(src), "--to", fmt, "--out", str(tmp_path / f"out_{fmt}")]) == 0
    dotted = frictionless_packing.save(tmp_path / "n64_mu0.3_p0.01.h5")
    assert cli.main(["export", str(dotted), "--to", "lammps"]) == 0
    assert (tmp_path / "n64_mu0.3_p0.01.data").exists() and (tmp_path / "n64_mu0.3_p0.01.in").exists()
    out = tmp_path / "back.h5"
    assert cli.main(["import", "--xyz", str(tmp_path / "out_xyz"), "--out", str(out)]) == 0
    back = fricjam.load_packing(out)
    assert back.converged and np.array_equal(back.contact_pairs, frictionless_packing.contact_pairs)
    assert "wrote" in capsys.readouterr().out
    assert cli.main(["import", "--xyz", str(tmp_path / "out_xyz"), "--mu", "0.5", "--out", str(out)]) == 2
    assert "no tangential forces" in capsys.readouterr().err


def _lmp():
    """lmp of this environment (the ``lammps`` extra), on PATH, or in $LAMMPS_VENV."""
    venv = Path(os.environ.get("LAMMPS_VENV", Path.home() / ".cache/fricjam-bench/lammps-venv"))
    for exe in (Path(sys.prefix) / "bin" / "lmp", shutil.which("lmp"), venv / "bin" / "lmp"):
        if exe and Path(exe).exists():
            return Path(exe)
    if os.environ.get("FRICJAM_REQUIRE_LAMMPS"):
        raise RuntimeError("FRICJAM_REQUIRE_LAMMPS is set but no lmp was found: install the "
                           "'lammps' extra (pip install -e '.[dev,lammps]')")
    return None


@pytest.mark.skipif(_lmp() is None, reason="no LAMMPS executable (lmp on PATH or in $LAMMPS_VENV)")
def test_lammps_tangential_forces_import_with_the_right_signs(tmp_path, frictional_packing):
    """After 50 LAMMPS steps of a frictional packing, the imported springs give LAMMPS's own
    per-grain forces and torques."""
    pk = frictional_packing
    data, inp = write_lammps(pk, tmp_path / "x")
    script = inp.read_text().replace("run 0\nwrite_dump all custom x.atoms.dump id radius x y",
                                     "velocity all create 1e-6 1 dist gaussian\nrun 50\n"
                                     "write_dump all custom x.atoms.dump id radius x y fx fy tqz")
    inp.write_text(script)
    lmp = _lmp()
    env = {**os.environ, "LD_LIBRARY_PATH": str(lmp.parent.parent / "lib")}
    subprocess.run([str(lmp), "-in", inp.name, "-log", "none", "-screen", "none"], cwd=tmp_path,
                   env=env, check=True, timeout=120)
    back = read_lammps(tmp_path / "x.atoms.dump", tmp_path / "x.pairs.dump", law=pk.law)
    from fricjam.io.interchange import _read_dump

    _, names, rows = _read_dump(tmp_path / "x.atoms.dump", "atom")
    rows = rows[np.argsort(rows[:, 0])]
    e = Engine.from_packing(back)
    e.evaluate()
    assert np.abs(back.f_t).max() > 1e-3 * back.f_n.mean()  # springs were loaded
    scale = np.abs(rows[:, [names.index("fx"), names.index("fy")]]).max()
    np.testing.assert_allclose(e.force, rows[:, [names.index("fx"), names.index("fy")]], atol=1e-12 * scale)
    np.testing.assert_allclose(e.torque, rows[:, names.index("tqz")], atol=1e-12 * scale)


@pytest.mark.skipif(_lmp() is None, reason="no LAMMPS executable (lmp on PATH or in $LAMMPS_VENV)")
def test_lammps_evaluates_the_exported_packing_like_fricjam(tmp_path, frictionless_packing):
    pk = frictionless_packing
    data, inp = write_lammps(pk, tmp_path / "x")
    lmp = _lmp()
    env = {**os.environ, "LD_LIBRARY_PATH": str(lmp.parent.parent / "lib")}
    subprocess.run([str(lmp), "-in", inp.name, "-log", "none", "-screen", "none"], cwd=tmp_path,
                   env=env, check=True, timeout=120)
    back = read_lammps(tmp_path / "x.atoms.dump", tmp_path / "x.pairs.dump")
    np.testing.assert_array_equal(back.contact_pairs, pk.contact_pairs)
    np.testing.assert_allclose(back.f_n, pk.f_n, rtol=1e-10)
    assert back.pressure == pytest.approx(pk.pressure, rel=1e-12)
