"""Pictures of packings and modes, and preparation trajectories (issue 14)."""

import math
import xml.etree.ElementTree as ET

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import fricjam  # noqa: E402
from fricjam import cli  # noqa: E402
from fricjam.core.network import contact_network  # noqa: E402
from fricjam.viz.draw import (  # noqa: E402
    FORCE_WIDTH,
    contact_segments,
    draw_mode,
    draw_packing,
    grain_images,
    mode_index,
    save_picture,
    scene_from_gsd,
    scene_of,
)


@pytest.fixture(scope="module")
def packing():
    pk = fricjam.prepare(200, 0.5, 1e-3, seed=1)
    assert pk.converged
    return pk


def _lines(fig):
    from matplotlib.collections import LineCollection

    (lines,) = [c for c in fig.axes[0].collections if isinstance(c, LineCollection)]
    return lines


def test_drawn_segments_are_the_force_bearing_network(packing):
    """One segment per network contact inside the cell, two (one from each grain) across the
    boundary; endpoints are the centres (or the minimum image); widths go as f_n / <f_n>."""
    net = contact_network(packing)
    pairs = packing.contact_pairs[net.contacts]
    scene = scene_of(packing)
    assert np.array_equal(scene.pairs, pairs) and np.array_equal(scene.rattler, net.rattler)
    seg, contact = contact_segments(scene.positions, scene.pairs, scene.cell)
    counts = np.bincount(contact, minlength=len(pairs))
    assert set(counts) <= {1, 2} and counts.min() == 1 and (counts == 2).sum() > 0
    x = scene.positions
    i, j = pairs[:, 0], pairs[:, 1]
    first = seg[:len(pairs)]
    np.testing.assert_array_equal(first[:, 0], x[i])
    inside = counts == 1
    np.testing.assert_allclose(first[inside, 1], x[j[inside]], atol=1e-12)  # ends on grain j
    across = np.flatnonzero(~inside)
    second = seg[len(pairs):]
    np.testing.assert_array_equal(second[:, 0], x[j[across]])
    # the two pieces of a pair across the boundary are the same branch vector, opposite ends
    np.testing.assert_allclose(second[:, 1] - second[:, 0], -(first[across, 1] - first[across, 0]),
                               atol=1e-12)
    lengths = np.linalg.norm(first[:, 1] - first[:, 0], axis=1)
    assert np.all(lengths <= packing.radii[i] + packing.radii[j])  # touching grains
    fig = draw_packing(packing)
    lines = _lines(fig)
    drawn = np.array(lines.get_segments())
    np.testing.assert_allclose(drawn, seg)
    widths = np.asarray(lines.get_linewidths())
    f = packing.f_n[net.contacts]
    ax = fig.axes[0]
    points = 72.0 * ax.get_position().width * fig.get_figwidth() / np.ptp(ax.get_xlim())
    unit = FORCE_WIDTH * 2.0 * packing.radii.mean() * points  # the width of <f_n>, in points
    np.testing.assert_allclose(widths, unit * f[contact] / f.mean(), rtol=1e-12)
    assert "N = 200" in fig.axes[0].get_title() and f"z = {net.z:.3f}" in fig.axes[0].get_title()


def test_a_grain_near_a_corner_gets_all_its_images():
    cell = 10.0 * np.eye(2)
    pos = np.array([[0.2, 0.3], [5.0, 5.0], [5.0, 9.8], [9.9, 0.1]])
    radii = np.array([0.5, 0.5, 0.5, 0.05])
    centres, grain = grain_images(pos, radii, cell)
    assert np.bincount(grain).tolist() == [4, 1, 2, 1]  # corner, centre, edge, small near corner
    corner = {tuple(np.round(c, 12)) for c in centres[grain == 0]}
    assert corner == {(0.2, 0.3), (10.2, 0.3), (0.2, 10.3), (10.2, 10.3)}
    # a sheared cell: images along its own lattice vectors
    sheared = np.array([[10.0, 2.0], [0.0, 10.0]])
    c2, g2 = grain_images(np.array([[0.2, 0.3]]), np.array([0.5]), sheared)
    assert len(c2) == 4 and {tuple(np.round(c - c2[0], 12)) for c in c2} == {
        (0.0, 0.0), (10.0, 0.0), (2.0, 10.0), (12.0, 10.0)}
    # strongly sheared: the distance to the edge s_0 = 0 is s_0 / |row 0 of H^-1| (0.943 here),
    # so a grain of radius 1 at s = (0.11, 0.5) crosses it and needs its image at s_0 + 1
    strong = np.array([[10.0, 6.0], [0.0, 10.0]])
    x = strong @ np.array([0.11, 0.5])
    assert 0.11 / np.linalg.norm(np.linalg.inv(strong)[0]) < 1.0
    c3, _ = grain_images(x[None, :], np.array([1.0]), strong)
    assert len(c3) == 2 and np.allclose(c3[1] - c3[0], strong[:, 0])


def test_mode_arrows_are_the_eigenvector_translations(packing):
    from matplotlib.quiver import Quiver

    modes = fricjam.vibrational_modes(packing, vectors=True)
    k = mode_index(modes, lowest=True)
    assert k == modes.n_zero and modes.n_zero >= 2
    fig = draw_mode(packing, lowest=True, modes=modes)
    (q,) = [c for c in fig.axes[0].collections if isinstance(c, Quiver)]
    net = contact_network(packing)
    grains = np.flatnonzero(~net.rattler)
    v = modes.vectors[:, k].reshape(len(grains), 3)
    drawn = np.column_stack([q.U, q.V])
    scale = np.linalg.norm(drawn) / np.linalg.norm(v[:, :2])
    np.testing.assert_allclose(drawn, scale * v[:, :2], atol=1e-12 * scale)
    np.testing.assert_allclose(q.X, packing.positions[grains, 0] % packing.cell[0, 0])
    title = fig.axes[0].get_title()
    omega = math.sqrt(modes.eigenvalues[k])
    assert f"mode {k}" in title and f"{omega:.4g}" in title
    assert f"participation {modes.participation[k]:.3f}" in title
    assert f"rotational weight {modes.rotational_weight[k]:.3f}" in title
    # the rotational part is the grains' colour
    from matplotlib.collections import EllipseCollection

    (grains_drawn,) = [c for c in fig.axes[0].collections if isinstance(c, EllipseCollection)]
    values = np.asarray(grains_drawn.get_array())[:packing.n]
    np.testing.assert_array_equal(values[grains], v[:, 2])
    # the non-symmetric matrix: real part drawn, imaginary weight stated
    full = draw_mode(packing, k=k + 3, variant="full")
    assert "mode" in full.axes[0].get_title()
    # the options positionally (the form before AnalysisOptions) or as one value: the same matrix
    from fricjam.analysis.options import AnalysisOptions
    from fricjam.viz.draw import mode_modes

    positional = mode_modes(packing, None, True, "full")
    by_value = mode_modes(packing, None, True, options=AnalysisOptions(variant="full"))
    assert positional.meta["variant"] == by_value.meta["variant"] == "full"
    np.testing.assert_array_equal(positional.eigenvalues, by_value.eigenvalues)
    with pytest.raises(ValueError, match="mode index k must be an integer in"):
        draw_mode(packing, k=10 ** 6)
    with pytest.raises(ValueError, match="not both or neither"):
        mode_index(modes)


def test_pictures_are_written_atomically_and_decode(packing, tmp_path, monkeypatch):
    from matplotlib.image import imread

    fig = draw_packing(packing, color="z")
    for ext in ("png", "svg", "pdf"):
        save_picture(fig, tmp_path / f"p.{ext}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.pdf", "p.png", "p.svg"]
    assert imread(tmp_path / "p.png")[..., :3].std() > 0.05
    assert ET.parse(tmp_path / "p.svg").getroot().tag.endswith("svg")
    pdf = (tmp_path / "p.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and b"%%EOF" in pdf[-64:]
    # a failed write leaves neither the file nor its temporary
    monkeypatch.setattr(fig, "savefig", lambda *a, **k: (_ for _ in ()).throw(OSError("disk full")))
    with pytest.raises(OSError):
        save_picture(fig, tmp_path / "q.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.pdf", "p.png", "p.svg"]
    assert draw_packing(packing, color="mobilized", forces=False) is not None


def test_trajectory_frames_and_unchanged_bits(tmp_path):
    import gsd.hoomd

    every = 700
    plain = fricjam.prepare(128, 0.5, 1e-3, seed=4)
    path = tmp_path / "t.gsd"
    pk = fricjam.prepare(128, 0.5, 1e-3, seed=4, trajectory=path, frame_every=every)
    assert pk == plain and pk.positions.tobytes() == plain.positions.tobytes()
    steps = pk.convergence.steps
    with gsd.hoomd.open(str(path)) as f:
        assert len(f) == 1 + steps // every + (steps % every != 0)
        assert [int(fr.configuration.step) for fr in f][:3] == [0, every, 2 * every]
        last = f[-1]
        assert int(last.configuration.step) == steps and last.particles.N == 128
        assert np.array_equal(np.asarray(last.bonds.group), pk.contact_pairs)  # same contacts
        assert len(last.log["bonds/f_n"]) == last.bonds.N
        assert f[0].particles.diameter.mean() < last.particles.diameter.mean()  # inflation
    assert [p.name for p in tmp_path.iterdir()] == ["t.gsd"]
    scene = scene_from_gsd(path, 0)
    assert scene.n == 128 and "step 0" in scene.title
    with pytest.raises(ValueError, match="frame must be in"):
        scene_from_gsd(path, 10 ** 6)
    with pytest.raises(ValueError, match="frame_every must be a positive integer"):
        fricjam.prepare(64, 0.5, 1e-3, trajectory=tmp_path / "x.gsd", frame_every=0)
    with pytest.raises(ValueError, match="one file per target pressure"):
        fricjam.prepare(64, 0.5, [1e-3, 1e-2], trajectory=tmp_path / "x.gsd")


def test_draw_command_and_its_errors(packing, tmp_path, capsys):
    src = packing.save(tmp_path / "pk.h5")
    modes = fricjam.save_modes([fricjam.vibrational_modes(packing)], tmp_path / "modes.h5")
    assert cli.main(["draw", str(src), "--out", str(tmp_path / "a.svg"), "--color", "mobilized"]) == 0
    assert cli.main(["draw", str(src), "--lowest", "--out", str(tmp_path / "m.png")]) == 0
    traj = tmp_path / "run.gsd"
    assert cli.main(["pack", "--n", "64", "--pressure", "1e-2", "--seed", "1", "--out",
                     str(tmp_path), "--trajectory", str(traj), "--every", "500", "--quiet"]) == 0
    assert cli.main(["draw", str(traj), "--frame", "1", "--out", str(tmp_path / "f.pdf")]) == 0
    before = sorted(p.name for p in tmp_path.iterdir())
    capsys.readouterr()
    for argv, needle in (
            ([str(modes)], "not a fricjam packing file"),
            ([str(src), "--mode", "100000"], "mode index k must be an integer in"),
            ([str(src), "--out", str(tmp_path / "x.jpg")], "must end in .png, .svg or .pdf"),
            ([str(src), "--mode", "3", "--lowest"], "not both"),
            ([str(traj), "--lowest"], "modes are drawn from a packing file")):
        assert cli.main(["draw", *argv]) == 2, argv
        assert needle in capsys.readouterr().err, argv
    with pytest.raises(SystemExit):
        cli.main(["draw", str(src), "--color", "red"])
    assert "invalid choice: 'red'" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written
