"""Interchange with OVITO, LAMMPS and ASE: GSD, extended XYZ, LAMMPS data, input and dumps.

fricjam's HDF5 packing file stays the lossless store; these formats connect it to other tools.

* :func:`write_gsd` (viewing in OVITO, analysis with freud): one frame, 2D box, diameters,
  orientations from the grain angles, written in double precision (``gsd`` >= 4); the contact
  network as bonds (type "contact") with per-bond ``log/bonds/{f_n, f_t, overlap, mobilized}``
  and per-grain ``log/particles/rattler``, so OVITO draws and colours the force network.  OVITO
  draws a bond across the periodic boundary from the stored positions (GSD keeps no bond image).
* :func:`write_xyz` / :func:`read_xyz`: extended XYZ (``Lattice``, ``pbc="T T F"``, columns
  species, pos, radius, rattler), every number printed with ``%.17g``, so positions and radii
  round-trip exactly.
* :func:`write_lammps`: a LAMMPS data file (``atom_style sphere``: diameter and a per-grain
  density that reproduces fricjam's masses, 3D spheres by default) and an input file with the
  equivalent ``pair_style granular`` law (``hertz/material`` with E = 2 E_eff (1 - nu^2),
  ``tangential <fricjam rule> NULL 0 mu``, no damping), which also dumps the atoms and the
  contact forces in the form :func:`read_lammps` reads.  LAMMPS data files carry no tangential
  history: the continued run starts with relaxed springs (only a binary restart keeps them).
  For discs LAMMPS's moment of inertia (2/5 m R^2) differs from fricjam's (1/2 m R^2).
* :func:`read_lammps`: a LAMMPS atom dump (id, radius, x, y) and a local dump of the contacts
  (atom ids, normal force, tangential force components on the first atom) into a Packing whose
  contacts are evaluated from the geometry with fricjam's own law and whose forces are the
  dumped ones.

Malformed files raise ValueError naming the file and the line.
"""

import math
from pathlib import Path

import numpy as np

from ..core import box as _box
from ..core.store import atomic_write
from ..dem.trajectory import gsd_frame

#: the column names of the contact dump that write_lammps asks LAMMPS for
PAIR_COLUMNS = ("c_ids[1]", "c_ids[2]", "c_pf[1]", "c_pf[2]", "c_pf[3]")


def _network(packing):
    from ..core.network import contact_network

    return contact_network(packing)


# -- GSD --------------------------------------------------------------------------------------
def write_gsd(packing, path):
    """Write one GSD frame for OVITO (see the module docstring); returns the path."""
    import gsd.hoomd

    from ..core.grains import masses

    net = _network(packing)
    keep = net.contacts
    m, inertia = masses(packing.radii, packing.shape, packing.density)
    frame = gsd_frame(
        packing.positions, packing.radii, packing.cell, packing.angles,
        packing.contact_pairs[keep], velocities=packing.velocities, masses=m, inertia=inertia,
        log={"bonds/f_n": packing.f_n[keep], "bonds/f_t": packing.f_t[keep],
             "bonds/overlap": packing.overlap[keep],
             "bonds/mobilized": net.mobilized[keep].astype(np.uint8),
             "particles/rattler": net.rattler.astype(np.uint8),
             "fricjam/pressure": np.array([packing.pressure]),
             "fricjam/mu": np.array([packing.mu])})
    with atomic_write(path) as tmp:
        with gsd.hoomd.open(str(tmp), mode="w", precision="double") as f:
            f.append(frame)
    return Path(path)


# -- extended XYZ -----------------------------------------------------------------------------
def write_xyz(packing, path):
    """Write extended XYZ with exact float64 (``%.17g``) positions and radii; returns the path."""
    net = _network(packing)
    h = packing.cell
    lattice = [h[0, 0], h[1, 0], 0.0, h[0, 1], h[1, 1], 0.0, 0.0, 0.0, 1.0]
    header = (f'Lattice="{" ".join(f"{v:.17g}" for v in lattice)}" '
              'Properties=species:S:1:pos:R:3:radius:R:1:rattler:L:1 pbc="T T F" '
              f'mu={packing.mu:.17g} pressure={packing.pressure:.17g} source=fricjam')
    lines = [str(packing.n), header]
    for (x, y), r, rat in zip(packing.positions, packing.radii, net.rattler):
        lines.append(f"G {x:.17g} {y:.17g} 0 {r:.17g} {'T' if rat else 'F'}")
    with atomic_write(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return Path(path)


def read_xyz(path):
    """Positions (N, 2), radii (N,) and cell (2, 2) of an extended XYZ file with a ``radius``
    column (as :func:`write_xyz` writes, or OVITO and ASE with full precision)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"XYZ file {str(path)!r} does not exist")
    lines = path.read_text().splitlines()
    try:
        n = int(lines[0].split()[0])
    except (IndexError, ValueError):
        raise ValueError(f"{str(path)!r} line 1: expected the number of particles") from None
    if n < 1:
        raise ValueError(f"{str(path)!r} line 1: the number of particles must be positive, got {n}")
    if len(lines) < 2:
        raise ValueError(f"{str(path)!r} line 2: missing the comment line")
    where = f"{str(path)!r} line 2"
    try:
        info = _keyvalues(lines[1])
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None
    if "Lattice" not in info or "Properties" not in info:
        raise ValueError(f"{where}: needs Lattice= and Properties= (extended XYZ)")
    try:
        lat = np.array(info["Lattice"].split(), dtype=float)
    except ValueError:
        raise ValueError(f"{where}: Lattice must be 9 numbers, got {info['Lattice']!r}") from None
    if lat.size != 9:
        raise ValueError(f"{where}: Lattice must have 9 numbers")
    cell = np.array([[lat[0], lat[3]], [lat[1], lat[4]]])
    cols, k = {}, 0
    props = info["Properties"].split(":")
    if len(props) % 3:
        raise ValueError(f"{where}: Properties must be name:type:width triples, got {info['Properties']!r}")
    for name, kind, width in zip(props[0::3], props[1::3], props[2::3]):
        if not width.isdigit():
            raise ValueError(f"{where}: Properties width of {name!r} must be an integer, got {width!r}")
        cols[name] = (k, kind, int(width))
        k += int(width)
    if "pos" not in cols or "radius" not in cols:
        raise ValueError(f"{str(path)!r} line 2: Properties must include pos and radius")
    if len(lines) < 2 + n:
        raise ValueError(f"{str(path)!r} line {len(lines) + 1}: truncated, expected {n} particle lines")
    pos, radii = np.empty((n, 2)), np.empty(n)
    for i in range(n):
        fields = lines[2 + i].split()
        try:
            if len(fields) < k:
                raise ValueError
            p = cols["pos"][0]
            pos[i] = float(fields[p]), float(fields[p + 1])
            radii[i] = float(fields[cols["radius"][0]])
            if not (np.all(np.isfinite(pos[i])) and math.isfinite(radii[i]) and radii[i] > 0):
                raise ValueError
        except ValueError:
            raise ValueError(f"{str(path)!r} line {3 + i}: expected {k} columns "
                             f"({info['Properties']}) with finite positions and a positive "
                             f"radius, got {lines[2 + i]!r}") from None
    return pos, radii, cell


def _keyvalues(line):
    """The key=value pairs of an extended-XYZ comment line (values may be quoted)."""
    import shlex

    return dict(token.partition("=")[::2] for token in shlex.split(line) if "=" in token)


def packing_from_geometry(positions, radii, cell, law=None, f_n=None, f_t=None, pairs=None,
                          shape="sphere", density=1.0, source=""):
    """A Packing of given positions and radii, contacts evaluated with fricjam's law; the
    convergence record holds the measured force balance (converged if the residuals meet the
    default tolerances).  ``pairs`` with ``f_n`` (and ``f_t``, continued as the springs' stored
    force) are the contact forces of another code: the pairs must be the overlapping ones, the
    stored f_n are the dumped ones, and ``protocol["normal_force_mismatch"]`` is their largest
    relative difference from fricjam's Hertz force."""
    from dataclasses import asdict, replace

    from .._version import __version__
    from ..core.contact import H_A, H_FT, N_HISTORY, ContactLaw, contact_radius
    from ..core.packing import Convergence, Packing
    from ..dem.criteria import residuals
    from ..dem.engine import Engine
    from ..dem.settings import Tolerances

    law = law or ContactLaw(mu=0.0)
    e = Engine(positions, radii, cell, law, shape=shape, density=density)
    e.evaluate()
    c = e.contacts()
    mismatch = 0.0
    if pairs is not None:
        key = c.pairs[:, 0] * len(radii) + c.pairs[:, 1]
        given = pairs[:, 0] * len(radii) + pairs[:, 1]
        where = {k: i for i, k in enumerate(given)}
        missing = [k for k in key if k not in where]
        extra = set(given) - set(key.tolist())
        if missing or extra:
            raise ValueError(f"{source}: the dumped contacts ({len(given)}) are not the overlapping "
                             f"pairs of the positions ({len(key)}; {len(missing)} missing, "
                             f"{len(extra)} not overlapping)")
        idx = np.array([where[k] for k in key], dtype=int)
        mismatch = float(np.max(np.abs(f_n[idx] - c.f_n) / c.f_n)) if len(idx) else 0.0
        if law.frictional and f_t is not None:  # continue the dumped springs in fricjam's engine
            hist = np.zeros((len(idx), N_HISTORY))
            hist[:, H_FT] = f_t[idx]
            hist[:, H_A] = contact_radius(c.overlap, radii[c.pairs[:, 0]], radii[c.pairs[:, 1]])
            e = Engine(positions, radii, cell, law, shape=shape, density=density,
                       pairs=c.pairs, history=hist)
            e.evaluate()
            c = e.contacts()
        c = replace(c, f_n=f_n[idx])  # the dumped forces, beside fricjam's own mismatch
    tol = Tolerances()
    res = residuals(e, 1.0, law.frictional, c)
    ok = res["force_residual"] < tol.force and res["torque_residual"] < tol.torque
    conv = Convergence(converged=bool(ok), pressure_error=0.0, force_residual=res["force_residual"],
                       torque_residual=res["torque_residual"], kinetic=0.0, network_stable=True,
                       steps=0, time=0.0, wall=0.0, corrections=0, rattlers=res["rattlers"],
                       reason=f"imported from {source}" + ("" if ok else " (not force balanced)"),
                       tolerances=asdict(tol))
    n = len(radii)
    return Packing(positions=e.pos, radii=e.radii, cell=e.cell, angles=np.zeros(n),
                   velocities=np.zeros((n, 2)), angular_velocities=np.zeros(n),
                   contact_pairs=c.pairs, overlap=c.overlap, f_n=c.f_n, f_t=c.f_t,
                   k_n=c.k_n, k_t=c.k_t, contact_history=c.history, law=law,
                   shape=shape, density=float(density), pressure_target=e.pressure, pressure=e.pressure,
                   phi=e.packing_fraction(), stress=e.stress(c), seed=0,
                   protocol={"imported": source, "normal_force_mismatch": mismatch},
                   convergence=conv, version=__version__)


# -- LAMMPS -----------------------------------------------------------------------------------
def _lammps_tangential(law):
    if not law.frictional:
        return "tangential linear_nohistory 0 0"
    mu = law.mu if math.isfinite(law.mu) else 1e30
    name = {"mindlin_rescale/force": "mindlin_rescale/force", "mindlin/force": "mindlin/force",
            "mindlin": "mindlin"}[law.tangential]
    return f"tangential {name} NULL 0 {mu!r}"


def write_lammps(packing, prefix):
    """Write ``prefix.data`` and ``prefix.in`` (see the module docstring); returns both paths."""
    from ..core.grains import masses

    law = packing.law
    if law.hertz_prefactor != 4.0 / 3.0:
        raise ValueError("LAMMPS hertz/material has the 4/3 prefactor; this packing's law uses "
                         f"{law.hertz_prefactor}")
    if law.lever_arm != "overlap":
        raise ValueError("LAMMPS pair granular puts the contact point at R - delta/2 (lever_arm "
                         f"'overlap'); this packing's law uses {law.lever_arm!r}")
    lx, ly, xy = _box.lammps_box(packing.cell, "a LAMMPS box")
    prefix = Path(prefix)
    data, inp = Path(f"{prefix}.data"), Path(f"{prefix}.in")  # prefixes may contain dots
    m, _ = masses(packing.radii, packing.shape, packing.density)
    density = m / ((4.0 / 3.0) * math.pi * packing.radii**3)  # LAMMPS: mass = density 4/3 pi r^3
    pos = _box.wrap(packing.positions, packing.cell)  # LAMMPS wants atoms inside the box
    lines = [f"fricjam {packing.version} packing: N={packing.n} mu={packing.mu} p={packing.pressure:.17g}", "",
             f"{packing.n} atoms", "1 atom types", "",
             f"0 {lx:.17g} xlo xhi", f"0 {ly:.17g} ylo yhi", "-0.5 0.5 zlo zhi"]
    if xy:
        lines.append(f"{xy:.17g} 0 0 xy xz yz")
    lines += ["", "Atoms # sphere", ""]
    lines += [f"{i + 1} 1 {2 * r:.17g} {d:.17g} {x:.17g} {y:.17g} 0"
              for i, (r, d, (x, y)) in enumerate(zip(packing.radii, density, pos))]
    lines += ["", "Velocities", ""]
    lines += [f"{i + 1} {vx:.17g} {vy:.17g} 0 0 0 {w:.17g}"
              for i, ((vx, vy), w) in enumerate(zip(packing.velocities, packing.angular_velocities))]
    e_young = 2.0 * law.e_eff * (1.0 - law.poisson**2)
    script = f"""# continue a fricjam packing in LAMMPS (pair_style granular, the same contact law)
# note: data files carry no tangential history; springs start relaxed
units lj
dimension 2
boundary p p p
atom_style sphere
atom_modify map array
comm_modify vel yes
newton off
read_data {data.name}
pair_style granular
pair_coeff * * hertz/material {e_young!r} 0 {law.poisson!r} damping viscoelastic {_lammps_tangential(law)}
neighbor 0.3 bin
neigh_modify delay 0 every 1 check yes
fix integ all nve/sphere
fix plane all enforce2d
timestep 0.01
compute ids all property/local patom1 patom2
compute pf all pair/local force p1 p2
compute pvir all pressure NULL virial
thermo_style custom step ke c_pvir
run 0
write_dump all custom {prefix.name}.atoms.dump id radius x y modify sort id format float %.17g
dump pairs all local 1 {prefix.name}.pairs.dump c_ids[1] c_ids[2] c_pf[1] c_pf[2] c_pf[3]
dump_modify pairs format float %.17g
run 0
undump pairs
"""
    with atomic_write(data) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    with atomic_write(inp) as tmp:
        tmp.write_text(script)
    return data, inp


def _read_dump(path, kind):
    """(box bounds (3, 2 or 3), column names, rows as float array) of a LAMMPS text dump."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"LAMMPS {kind} dump {str(path)!r} does not exist")
    lines = path.read_text().splitlines()
    box, names, start, count = [], None, None, None
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        if line.startswith("ITEM: NUMBER OF"):
            try:
                count = int(lines[i + 1])
            except (IndexError, ValueError):
                raise ValueError(f"{str(path)!r} line {i + 2}: expected a count") from None
            i += 2
            continue
        if line.startswith("ITEM: BOX BOUNDS"):
            try:
                box = [list(map(float, lines[i + k].split())) for k in (1, 2, 3)]
            except (IndexError, ValueError):
                raise ValueError(f"{str(path)!r} line {i + 2}: expected three box lines") from None
            i += 4
            continue
        if line.startswith("ITEM: ATOMS") or line.startswith("ITEM: ENTRIES"):
            names = line.split()[2:]
            start = i + 1
            break
        i += 1
    if names is None or count is None:
        raise ValueError(f"{str(path)!r}: no 'ITEM: NUMBER OF ...' and 'ITEM: ATOMS/ENTRIES' header "
                         f"(not a LAMMPS {kind} dump)")
    rows = np.empty((count, len(names)))
    for k in range(count):
        j = start + k
        if j >= len(lines):
            raise ValueError(f"{str(path)!r} line {j + 1}: truncated, expected {count} rows")
        try:
            vals = [float(v) for v in lines[j].split()]
        except ValueError:
            vals = []
        if len(vals) != len(names):
            raise ValueError(f"{str(path)!r} line {j + 1}: expected {len(names)} numbers "
                             f"({' '.join(names)}), got {lines[j]!r}")
        rows[k] = vals
    if any(line.startswith("ITEM: TIMESTEP") for line in lines[start + count:]):
        raise ValueError(f"{str(path)!r} line {start + count + 1}: a second frame; pass a dump "
                         "with a single frame")
    return box, names, rows


def read_lammps(atoms, pairs, law=None, shape="sphere", density=1.0, max_mismatch=1e-6):
    """A Packing from a LAMMPS atom dump (id radius x y) and the local contact dump that
    :func:`write_lammps`'s input writes (ids, normal force, tangential force on the first atom).

    Parameters
    ----------
    atoms, pairs : path
    law : ContactLaw, optional
        The law of the LAMMPS run (default frictionless); sets how fricjam analyses the contacts.
    shape, density : str, float
        Grain masses of the packing (as for :func:`fricjam.prepare`).
    max_mismatch : float
        Largest accepted relative difference between the dumped normal forces and fricjam's
        Hertz forces at the dumped positions (a different law or a lossy dump otherwise).
    """
    box, names, rows = _read_dump(atoms, "atom")
    need = ("id", "radius", "x", "y")
    missing = [c for c in need if c not in names]
    if missing:
        raise ValueError(f"{str(atoms)!r}: the ATOMS header lacks {missing} (needs {need})")
    col = {c: names.index(c) for c in need}
    order = np.argsort(rows[:, col["id"]])
    rows = rows[order]
    ids = rows[:, col["id"]].astype(int)
    if len(box) != 3 or len(box[0]) < 2:
        raise ValueError(f"{str(atoms)!r}: missing BOX BOUNDS")
    xy = box[0][2] if len(box[0]) > 2 else 0.0
    lx = (box[0][1] - box[0][0]) - (max(0.0, xy) - min(0.0, xy))
    ly = box[1][1] - box[1][0]
    cell = np.array([[lx, xy], [0.0, ly]])
    origin = np.array([box[0][0] - min(0.0, xy), box[1][0]])
    pos = np.column_stack([rows[:, col["x"]], rows[:, col["y"]]]) - origin
    radii = rows[:, col["radius"]]
    _, pnames, prow = _read_dump(pairs, "pair/local")
    missing = [c for c in PAIR_COLUMNS if c not in pnames]
    if missing:
        raise ValueError(f"{str(pairs)!r}: the ENTRIES header lacks {missing} (needs {PAIR_COLUMNS}, "
                         "as the input of write_lammps dumps them)")
    pc = [pnames.index(c) for c in PAIR_COLUMNS]
    index = {v: k for k, v in enumerate(ids)}
    try:
        a = np.array([index[int(v)] for v in prow[:, pc[0]]])
        b = np.array([index[int(v)] for v in prow[:, pc[1]]])
    except KeyError as e:
        raise ValueError(f"{str(pairs)!r}: atom id {e} is not in {str(atoms)!r}") from None
    fn = prow[:, pc[2]]
    fs = prow[:, [pc[3], pc[4]]]
    keep = fn > 0  # pair/local lists neighbours within the cutoff, contacts have f_n > 0
    a, b, fn, fs = a[keep], b[keep], fn[keep], fs[keep]
    swap = a > b
    i, j = np.where(swap, b, a), np.where(swap, a, b)
    pos = _box.wrap(pos, cell)
    d = _box.branch_vectors(pos, np.column_stack([i, j]), cell)
    n = d / np.linalg.norm(d, axis=1)[:, None]
    t = np.column_stack([-n[:, 1], n[:, 0]])
    # fs is the tangential force on the first listed atom; fricjam's f_t is on j along t
    f_t = np.where(swap, 1.0, -1.0) * np.einsum("ca,ca->c", fs, t)
    pk = packing_from_geometry(pos, radii, cell, law=law, f_n=fn, f_t=f_t,
                               pairs=np.column_stack([i, j]), shape=shape, density=density,
                               source=f"LAMMPS dumps {Path(atoms).name} + {Path(pairs).name}")
    mismatch = pk.protocol["normal_force_mismatch"]
    if mismatch > max_mismatch:
        raise ValueError(f"{str(pairs)!r}: the dumped normal forces differ from fricjam's Hertz law "
                         f"by up to {mismatch:.2e} (relative): the LAMMPS law is not this one "
                         "(E, nu, hertz/material) or the dump lost precision (format float %.17g)")
    return pk


#: ``fricjam export --to``: format -> (writer, suffix of the default output path)
EXPORTERS = {"gsd": (write_gsd, ".gsd"), "xyz": (write_xyz, ".xyz"), "lammps": (write_lammps, "")}
