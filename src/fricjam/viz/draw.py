"""Pictures of packings: grains, force chains, rattlers, sliding contacts, and eigenmodes.

:func:`draw_packing` draws one packing (or one frame of a preparation trajectory,
:func:`scene_from_gsd`) in its periodic cell:

* grains as circles to scale, with every periodic image that reaches into the cell, clipped at
  its edges; rattlers as open grey circles; the other grains coloured by ``color``:
  ``"rattler"`` (one colour), ``"z"`` (the grain's force-bearing contacts) or ``"mobilized"``
  (its fully mobilized contacts);
* force-bearing contacts (the network of :func:`fricjam.core.network.contact_network`) as segments
  between the centres, of width proportional to f_n / <f_n> (the mean over the network, drawn
  0.12 <D> wide); a pair across the boundary is drawn from both of its grains, each piece clipped
  at the cell edge; fully mobilized contacts (|f_t| at the Coulomb cap within the network's
  tolerance) in red, with a red dot at the contact point.

:func:`draw_mode` draws the displacement field of one eigenmode of the dynamical matrix: arrows
for the translational part of the mass-weighted eigenvector (on the non-rattlers), the rotational
part as the grains' colour (signed, diverging), with the frequency, participation ratio and
rotational weight in the title.

Everything is drawn with matplotlib collections (one artist per kind, not per grain), so
N = 10^4 takes about a second (``benchmarks/bench_draw.py``).
"""

import math
from dataclasses import dataclass

import numpy as np

from ..analysis.dynamical import unconverged_alias
from ..core import box

#: the grain colour keys of :func:`draw_packing`
COLORS = ("rattler", "z", "mobilized")
#: drawn width of a contact carrying the mean normal force [<D>]
FORCE_WIDTH = 0.12
_GRAIN, _RATTLER_EDGE, _FORCE, _SLIDING = "#d9c7a3", "0.55", "0.1", "#d62728"


@dataclass(frozen=True)
class Scene:
    """What a picture shows: grains, force-bearing contacts, and a title.

    Attributes
    ----------
    positions : ndarray, shape (N, 2)
        Grain centres, wrapped into the cell [<D>].
    radii : ndarray, shape (N,)
    cell : ndarray, shape (2, 2)
        Lattice vectors as columns.
    pairs : ndarray of int, shape (C, 2)
        The force-bearing contacts drawn.
    f_n : ndarray, shape (C,)
        Their normal forces.
    mobilized : ndarray of bool, shape (C,)
        Fully mobilized contacts among them.
    rattler : ndarray of bool, shape (N,)
    title : str
    """

    positions: np.ndarray
    radii: np.ndarray
    cell: np.ndarray
    pairs: np.ndarray
    f_n: np.ndarray
    mobilized: np.ndarray
    rattler: np.ndarray
    title: str = ""

    @property
    def n(self):
        return len(self.radii)


def scene_of(packing, friction="packing", **network):
    """The :class:`Scene` of a packing: its force-bearing network as
    :func:`fricjam.core.network.contact_network` sees it (``friction``, ``f_tol``, ``mobilized_tol``,
    ``remove_rattlers``)."""
    from ..core.network import contact_network

    net = contact_network(packing, friction, **network)
    keep = net.contacts
    mu = packing.mu
    title = (f"N = {packing.n}, $\\mu$ = {'inf' if math.isinf(mu) else f'{mu:g}'}, "
             f"p = {packing.pressure:.3g}, z = {net.z:.3f}, $\\phi$ = {packing.phi:.4f}")
    return Scene(box.wrap(packing.positions, packing.cell), packing.radii, packing.cell,
                 packing.contact_pairs[keep], packing.f_n[keep], net.mobilized[keep],
                 net.rattler, title)


def scene_from_gsd(path, frame=-1):
    """The :class:`Scene` of one frame of a GSD file written by fricjam (a preparation
    trajectory, or :func:`fricjam.write_gsd`): its bonds with their ``f_n`` and, where logged,
    the mobilized (a trajectory: sliding) flags and rattlers (else none)."""
    import gsd.hoomd

    with gsd.hoomd.open(str(path), mode="r") as f:
        count = len(f)
        if not -count <= frame < count:
            raise ValueError(f"frame must be in [{-count}, {count - 1}] (the file has {count} "
                             f"frames), got {frame!r}")
        fr = f[frame]
        log = dict(fr.log)
    lx, ly, _, xy = (float(v) for v in fr.configuration.box[:4])
    cell = np.array([[lx, xy * ly], [0.0, ly]])
    n = int(fr.particles.N)
    pos = box.wrap(np.asarray(fr.particles.position, dtype=np.float64)[:, :2], cell)
    pairs = np.asarray(fr.bonds.group, dtype=np.int64).reshape(-1, 2)
    f_n = np.asarray(log.get("bonds/f_n", np.ones(len(pairs))), dtype=np.float64)
    # a packing's fully mobilized contacts, or a trajectory frame's sliding ones
    mob = np.asarray(log.get("bonds/mobilized", log.get("bonds/sliding", np.zeros(len(pairs)))),
                     dtype=bool)
    rattler = np.asarray(log.get("particles/rattler", np.zeros(n)), dtype=bool)
    radii = np.asarray(log.get("particles/radius", 0.5 * np.asarray(fr.particles.diameter)),
                       dtype=np.float64)
    step = int(fr.configuration.step)
    title = f"N = {n}, step {step}"
    for key, fmt in (("pressure", "p = {:.3g}"), ("phi", "$\\phi$ = {:.4f}")):
        if f"fricjam/{key}" in log:
            title += ", " + fmt.format(float(np.ravel(log[f"fricjam/{key}"])[0]))
    return Scene(pos, radii, cell, pairs, f_n, mob, rattler, title)


def grain_images(positions, radii, cell):
    """Every periodic image of every grain whose circle reaches into the cell.

    Returns
    -------
    centres : ndarray, shape (M, 2)
    grain : ndarray of int, shape (M,)
        The grain each image belongs to (the primary images first, in grain order).
    """
    inv = np.linalg.inv(cell)
    frac = positions @ inv.T
    # the circle's extent along fractional axis a is r |row a of H^-1|
    reach = radii[:, None] * np.linalg.norm(inv, axis=1)[None, :]
    centres, grain = [positions], [np.arange(len(radii))]
    for sx in (-1, 0, 1):
        for sy in (-1, 0, 1):
            if sx == sy == 0:
                continue
            f = frac + (sx, sy)
            inside = np.all((f - reach < 1.0) & (f + reach > 0.0), axis=1)
            centres.append(f[inside] @ cell.T)
            grain.append(np.flatnonzero(inside))
    return np.concatenate(centres), np.concatenate(grain)


def contact_segments(positions, pairs, cell):
    """Segments between the centres of contacting grains, to be clipped at the cell edges.

    A pair inside the cell gives one segment x_i -> x_j; a pair across the boundary gives two,
    x_i -> x_i + d and x_j -> x_j - d (d the minimum-image branch vector), each showing its part
    inside the cell.

    Returns
    -------
    segments : ndarray, shape (S, 2, 2)
    contact : ndarray of int, shape (S,)
        The contact (row of ``pairs``) each segment draws.
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    d = box.branch_vectors(positions, pairs, cell)
    start = positions[pairs[:, 0]]
    end_frac = (start + d) @ np.linalg.inv(cell).T
    across = np.any((end_frac < 0.0) | (end_frac >= 1.0), axis=1)
    a = np.stack([start, start + d], axis=1)
    other = positions[pairs[across, 1]]
    b = np.stack([other, other - d[across]], axis=1)
    return np.concatenate([a, b]), np.concatenate([np.arange(len(pairs)), np.flatnonzero(across)])


def _check_color(color):
    if color not in COLORS:
        raise ValueError(f"color must be one of {list(COLORS)}, got {color!r}")


def _figure(scene, ax, size):
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon

    if ax is None:  # a Figure without pyplot: no global state, nothing left open
        ax = Figure(figsize=(size, size), layout="constrained").add_subplot()
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]]) @ scene.cell.T
    outline = Polygon(corners, closed=True, fill=False, lw=0.8, ec="0.3")
    ax.add_patch(outline)
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    pad = 0.01 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_axis_off()
    return ax, outline


def _points_per_unit(ax):
    """Drawing scale of ``ax`` [points per length unit] (for widths given in <D>)."""
    fig = ax.figure
    width_in = ax.get_position().width * fig.get_figwidth()
    x0, x1 = ax.get_xlim()
    return 72.0 * width_in / (x1 - x0)


def _grains(ax, scene, outline, face, values=None, cmap=None, norm=None):
    """The grains' images as one EllipseCollection (rattlers open, grey)."""
    from matplotlib.collections import EllipseCollection

    centres, grain = grain_images(scene.positions, scene.radii, scene.cell)
    d = 2.0 * scene.radii[grain]
    rat = scene.rattler[grain]
    col = EllipseCollection(d, d, np.zeros(len(d)), units="xy", offsets=centres,
                            offset_transform=ax.transData, linewidths=0.3)
    if values is not None:
        col.set_array(values[grain])
        col.set_cmap(cmap)
        col.set_norm(norm)
        faces = col.to_rgba(values[grain])
    else:
        from matplotlib.colors import to_rgba_array

        faces = np.broadcast_to(to_rgba_array(face), (len(d), 4)).copy() if np.ndim(face) < 2 \
            else face[grain]
        col.set_array(None)
    faces = np.asarray(faces, dtype=float).copy()
    faces[rat] = (1.0, 1.0, 1.0, 1.0)
    col.set_facecolor(faces)
    edges = np.tile(np.array([[0.35, 0.3, 0.25, 1.0]]), (len(d), 1))
    edges[rat] = (0.55, 0.55, 0.55, 1.0)
    col.set_edgecolor(edges)
    col.set_clip_path(outline)
    ax.add_collection(col)
    return col


def _forces(ax, scene, outline):
    from matplotlib.collections import LineCollection

    if not len(scene.pairs):
        return None
    seg, contact = contact_segments(scene.positions, scene.pairs, scene.cell)
    scale = FORCE_WIDTH * 2.0 * scene.radii.mean() * _points_per_unit(ax)
    widths = scale * scene.f_n[contact] / scene.f_n.mean()
    colors = np.where(scene.mobilized[contact], _SLIDING, _FORCE)
    lines = LineCollection(seg, linewidths=widths, colors=colors, capstyle="round")
    lines.set_clip_path(outline)
    ax.add_collection(lines)
    mob = np.flatnonzero(scene.mobilized)
    if len(mob):
        i, j = scene.pairs[mob, 0], scene.pairs[mob, 1]
        d = box.branch_vectors(scene.positions, scene.pairs[mob], scene.cell)
        at = scene.positions[i] + d * (scene.radii[i] / (scene.radii[i] + scene.radii[j]))[:, None]
        dot = 0.3 * 2.0 * scene.radii.mean() * _points_per_unit(ax)  # 0.3 <D> across
        ax.scatter(*box.wrap(at, scene.cell).T, s=dot ** 2, c=_SLIDING, lw=0, zorder=3)
    return lines


def draw_scene(scene, color="rattler", forces=True, ax=None, size=7.0):
    """Draw a :class:`Scene` (see the module docstring); returns the matplotlib Figure."""
    _check_color(color)
    import matplotlib as mpl

    ax, outline = _figure(scene, ax, size)
    keep = ~scene.rattler
    if color == "rattler":
        col = _grains(ax, scene, outline, _GRAIN)
        label = None
    else:
        counts = np.zeros(scene.n)
        pairs = scene.pairs if color == "z" else scene.pairs[scene.mobilized]
        np.add.at(counts, pairs.ravel(), 1.0)
        top = max(int(counts[keep].max()) if keep.any() else 1, 1)
        cmap = mpl.colormaps["viridis" if color == "z" else "Oranges"].resampled(top + 1)
        norm = mpl.colors.BoundaryNorm(np.arange(-0.5, top + 1.0), top + 1)
        col = _grains(ax, scene, outline, None, counts, cmap, norm)
        label = "force-bearing contacts" if color == "z" else "fully mobilized contacts"
    if label is not None:
        cb = ax.figure.colorbar(col, ax=ax, shrink=0.7, ticks=np.arange(0, top + 1))
        cb.set_label(label)
    if forces:
        _forces(ax, scene, outline)
    sub = f"{int(scene.rattler.sum())} rattlers (open)"
    if forces and scene.mobilized.any():
        sub += f", {int(scene.mobilized.sum())} fully mobilized contacts (red)"
    ax.set_title(scene.title + "\n" + sub, fontsize="medium")
    return ax.figure


def draw_packing(packing, color="rattler", forces=True, ax=None, size=7.0, friction="packing",
                 **network):
    """Picture of a packing: grains, force chains, rattlers and sliding contacts.

    Parameters
    ----------
    packing : Packing
    color : {"rattler", "z", "mobilized"}
        What the grains' colour shows (:data:`COLORS`).
    forces : bool
        Draw the force-bearing contacts.
    ax : matplotlib Axes, optional
        Draw into these axes (else a new square figure of ``size`` inches).
    friction, **network
        Options of :func:`fricjam.core.network.contact_network` (``f_tol``, ``mobilized_tol``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    _check_color(color)
    return draw_scene(scene_of(packing, friction, **network), color, forces, ax, size)


def mode_index(modes, k=None, lowest=False):
    """The column of ``modes`` to draw: ``k`` counts from 0 in ascending frequency, zero modes
    included; ``lowest`` is the first mode that is not a zero mode."""
    count = len(modes.eigenvalues)
    if (k is None) == (not lowest):
        raise ValueError("give a mode index k or lowest=True, not both or neither")
    if lowest:
        nonzero = np.flatnonzero(~modes.zero)
        if not len(nonzero):
            raise ValueError("every computed mode is a zero mode")
        return int(nonzero[0])
    if not (isinstance(k, (int, np.integer)) and 0 <= k < modes.n_dof):
        raise ValueError(f"mode index k must be an integer in [0, {modes.n_dof - 1}] (the "
                         f"matrix has {modes.n_dof} modes, zero modes included), got {k!r}")
    if k >= count:
        raise ValueError(f"mode {k} was not computed (only the lowest {count})")
    return int(k)


def mode_modes(packing, k=None, lowest=False, *matrix, options=None, dense_max=6000, **keywords):
    """Eigenvectors of ``packing`` enough to draw mode ``k`` (or the lowest non-zero one): dense
    up to ``dense_max`` degrees of freedom, else the lowest modes by shift-invert Lanczos, for
    the matrix of ``*matrix, options, **keywords`` (as in :func:`fricjam.vibrational_modes`)."""
    from ..analysis.dynamical import N_TRANSLATIONS
    from ..analysis.modes import vibrational_modes
    from ..analysis.options import AnalysisOptions
    from ..core.network import contact_network

    if k is not None and not (isinstance(k, (int, np.integer)) and k >= 0):
        raise ValueError(f"mode index k must be a non-negative integer, got {k!r}")
    options = AnalysisOptions.of(options, *matrix, **keywords)
    net = contact_network(packing, **options.network())
    n_dof = (3 if net.rotations else 2) * int(np.count_nonzero(~net.rattler))
    if k is not None and k >= n_dof:
        raise ValueError(f"mode index k must be an integer in [0, {n_dof - 1}] (the matrix has "
                         f"{n_dof} modes, zero modes included), got {k!r}")
    want = (N_TRANSLATIONS + 8) if k is None else k + 1
    lowest_k = None if n_dof <= dense_max or want >= n_dof - 1 else max(want, N_TRANSLATIONS + 1)
    return vibrational_modes(packing, k=lowest_k, vectors=True, options=options)


@unconverged_alias
def draw_mode(packing, k=None, lowest=False, *matrix, modes=None, ax=None, size=7.0,
              options=None, **keywords):
    """Picture of one eigenmode: arrows for its translations, grain colours for its rotations.

    Parameters
    ----------
    packing : Packing
    k : int, optional
        The mode, counted from 0 in ascending frequency with the zero modes included.
    lowest : bool
        Draw the first mode that is not a zero mode.
    *matrix, options, **keywords
        The dynamical matrix and its network, as in :func:`fricjam.vibrational_modes`.
    modes : fricjam.analysis.modes.Modes, optional
        Modes with vectors computed already (with the same options).
    ax : matplotlib Axes, optional
        Draw into these axes (else a new square figure of ``size`` inches).

    Returns
    -------
    matplotlib.figure.Figure
        The arrows are the ``(x, y)`` components of the mass-weighted eigenvector on each
        non-rattler, times one drawing scale (the largest arrow is 1.5 <D> long); a complex
        eigenvector (the non-symmetric ``"full"`` matrix) is drawn from its real part, with its
        imaginary weight ||Im v|| / ||v|| in the title.
    """
    import matplotlib as mpl

    from ..analysis.options import AnalysisOptions
    from ..core.network import contact_network

    options = AnalysisOptions.of(options, *matrix, **keywords)
    if modes is None:
        modes = mode_modes(packing, k, lowest, options=options)
    if modes.vectors is None:
        raise ValueError("modes has no eigenvectors (compute them with vectors=True)")
    col = mode_index(modes, k, lowest)
    v = modes.vectors[:, col]
    imag_weight = float(np.linalg.norm(v.imag) / np.linalg.norm(v)) if np.iscomplexobj(v) else 0.0
    v = np.real(v)
    net = contact_network(packing, **options.network())
    grains = np.flatnonzero(~net.rattler)
    grains = grains[np.argsort(net.index[grains])]
    per = len(v) // len(grains)
    u = v.reshape(len(grains), per)
    scene = scene_of(packing, **options.network())
    rot = np.zeros(packing.n)
    if per == 3:
        rot[grains] = u[:, 2]
    lim = max(float(np.abs(rot).max()), 1e-300)
    ax, outline = _figure(scene, ax, size)
    cmap = mpl.colormaps["RdBu_r"]
    norm = mpl.colors.Normalize(-lim, lim)
    cols = _grains(ax, scene, outline, None, rot, cmap, norm)
    if per == 3:
        cb = ax.figure.colorbar(cols, ax=ax, shrink=0.7)
        cb.set_label("rotational part of the mode")
    trans = u[:, :2]
    length = np.linalg.norm(trans, axis=1).max()
    scale = 1.5 * 2.0 * packing.radii.mean() / max(length, 1e-300)
    ax.quiver(scene.positions[grains, 0], scene.positions[grains, 1], scale * trans[:, 0],
              scale * trans[:, 1], angles="xy", scale_units="xy", scale=1.0, width=0.002,
              color="k", label="translations")
    lam = modes.eigenvalues[col]
    omega = math.copysign(math.sqrt(abs(lam)), lam)
    parts = [f"mode {col}: $\\omega$ = {omega:.4g}"]
    if modes.participation is not None:
        parts.append(f"participation {modes.participation[col]:.3f}")
    if modes.rotational_weight is not None:
        parts.append(f"rotational weight {modes.rotational_weight[col]:.3f}")
    if imag_weight:
        parts.append(f"imaginary weight {imag_weight:.2g} (real part drawn)")
    ax.set_title(scene.title + "\n" + ", ".join(parts), fontsize="medium")
    return ax.figure


def save_picture(fig, path):
    """Write ``fig`` to ``path`` atomically, the format from the suffix (png, svg or pdf)."""
    from pathlib import Path

    from ..core.store import atomic_write

    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in ("png", "svg", "pdf"):
        raise ValueError(f"the picture's file name must end in .png, .svg or .pdf, got {str(path)!r}")
    with atomic_write(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=200)
    return path
