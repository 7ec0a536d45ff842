"""HDF5 storage: packings (one file per packing, float64, bit-exact) and vibrational modes.

Packing layout (schema version :data:`SCHEMA`):

* root attributes: ``format = "fricjam-packing"``, ``schema``, ``fricjam_version``, scalars
  (``shape``, ``density``, ``pressure_target``, ``pressure``, ``phi``, ``seed``), and JSON strings
  ``law``, ``protocol``, ``convergence``;
* one dataset per array of :class:`fricjam.Packing` (``positions``, ``radii``, ``cell``, ...,
  ``contact_history``, ``stress``), float64 except ``contact_pairs`` (int64), each with a
  ``units`` attribute.

Modes layout (format ``"fricjam-modes"``, schema :data:`MODES_SCHEMA`): one group ``modes_0000``,
``modes_0001``, ... per packing, with attributes ``method`` (``"dense"``, ``"slice"``,
``"lowest"`` or ``"kpm"``), ``n_dof``, ``norm`` and ``meta`` (JSON: packing, analysis options,
network summary, source file, method), and

* for eigenvalue spectra: datasets ``eigenvalues``, ``imag`` and, if computed, ``participation``
  and ``rotational_weight``; attributes ``complete``, ``zero_tol`` and, for a slice, ``cut`` (every
  eigenvalue below it is present);
* for ``"kpm"``: dataset ``moments`` (vectors x moments) and attribute ``bounds``.

Schema 1 files (fricjam 0.1: eigenvalue spectra, no ``method``) are read as ``"dense"`` or
``"lowest"``.

Files are written to a temporary name in the target directory and renamed, so a killed writer
never leaves a partial file under the final name.
"""

import json
import os
import tempfile
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path

import h5py
import numpy as np

from .contact import ContactLaw
from .packing import Convergence, Packing

_UMASK = os.umask(0)
os.umask(_UMASK)

FORMAT = "fricjam-packing"
SCHEMA = 1
MODES_FORMAT = "fricjam-modes"
MODES_SCHEMA = 2
#: modes schemas this version reads (1: eigenvalues only, fricjam 0.1)
MODES_SCHEMAS = (1, 2)

_UNITS = {
    "positions": "<D>", "radii": "<D>", "cell": "<D>", "angles": "rad",
    "velocities": "<D>/t0", "angular_velocities": "rad/t0", "contact_pairs": "index",
    "overlap": "<D>", "f_n": "E_eff <D>^2", "f_t": "E_eff <D>^2", "k_n": "E_eff <D>",
    "k_t": "E_eff <D>", "contact_history": "[E_eff <D>^2, <D>, <D>]", "stress": "E_eff <D>",
}


def check_output_dir(path):
    """``path`` as a Path, after checking that its directory exists (FileNotFoundError if not)."""
    path = Path(path)
    if not path.parent.is_dir():
        raise FileNotFoundError(f"output directory {str(path.parent)!r} does not exist")
    return path


@contextmanager
def atomic_write(path):
    """Yield a temporary sibling of ``path`` to write; rename it to ``path`` on success and
    delete it on any failure, so that a killed writer never leaves a partial file."""
    path = check_output_dir(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; the final file gets the usual mode
    try:
        yield tmp
        with open(tmp, "rb+") as f:  # on disk before the rename, so a crash cannot expose it empty
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def save_packing(packing, path):
    """Write ``packing`` to the HDF5 file ``path`` (atomically).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    with atomic_write(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["schema"] = SCHEMA
        f.attrs["fricjam_version"] = packing.version
        for key in ("shape", "density", "pressure_target", "pressure", "phi", "seed"):
            f.attrs[key] = getattr(packing, key)
        f.attrs["law"] = json.dumps(packing.law.to_dict())
        f.attrs["protocol"] = json.dumps(packing.protocol)
        f.attrs["convergence"] = json.dumps(asdict(packing.convergence))
        for name in Packing.ARRAYS:
            d = f.create_dataset(name, data=getattr(packing, name))
            d.attrs["units"] = _UNITS[name]
    return Path(path)


def load_packing(path):
    """Read a packing written by :func:`save_packing`.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If it is not a fricjam packing file of a known schema.
    """
    path = Path(path)
    with _open(path, FORMAT, SCHEMA, "packing") as f:
        missing = [k for k in Packing.ARRAYS if k not in f] + \
            [k for k in ("law", "protocol", "convergence", "shape", "seed") if k not in f.attrs]
        if missing:
            raise ValueError(f"{str(path)!r} is missing {', '.join(map(repr, missing))}: "
                             "truncated or corrupt packing file")
        try:
            arrays = {name: f[name][()] for name in Packing.ARRAYS}
            scalars = {k: f.attrs[k] for k in ("density", "pressure_target", "pressure", "phi")}
            return Packing(
                **arrays,
                law=ContactLaw(**json.loads(f.attrs["law"])),
                shape=str(f.attrs["shape"]),
                seed=int(f.attrs["seed"]),
                protocol=json.loads(f.attrs["protocol"]),
                convergence=Convergence(**json.loads(f.attrs["convergence"])),
                version=str(f.attrs["fricjam_version"]),
                **{k: float(v) for k, v in scalars.items()},
            )
        except (KeyError, TypeError, json.JSONDecodeError) as e:
            raise ValueError(f"{str(path)!r} is a corrupt packing file: {e}") from None


def file_format(path):
    """The ``format`` attribute of a fricjam HDF5 file ("fricjam-packing" or "fricjam-modes").

    Raises FileNotFoundError or ValueError (naming the file) if it is missing or not HDF5.
    """
    path = Path(path)
    with _open(path, None, None, "fricjam") as f:
        return str(f.attrs.get("format", ""))


def _open(path, fmt, schema, kind):
    """Open an HDF5 file for reading, checking its format and schema attributes."""
    if not path.is_file():
        raise FileNotFoundError(f"{kind} file {str(path)!r} does not exist")
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise ValueError(f"{str(path)!r} is not a readable HDF5 file: {e}") from None
    if fmt is not None:
        if f.attrs.get("format") != fmt:
            f.close()
            raise ValueError(f"{str(path)!r} is not a fricjam {kind} file (format attribute "
                             f"{fmt!r} missing)")
        found = int(f.attrs.get("schema", -1))
        schemas = schema if isinstance(schema, tuple) else (schema,)
        if found not in schemas:
            f.close()
            raise ValueError(f"{str(path)!r} has {kind} schema {found}; this fricjam reads "
                             f"schema {', '.join(map(str, schemas))}")
    return f


def save_modes(modes, path):
    """Write a non-empty list of :class:`fricjam.modes.Modes` and
    :class:`fricjam.kpm.KPMSpectrum` to one HDF5 file (atomically)."""
    from . import __version__

    modes = list(modes)
    if not modes:
        raise ValueError("save_modes needs at least one set of modes, got none")
    with atomic_write(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = MODES_FORMAT
        f.attrs["schema"] = MODES_SCHEMA
        f.attrs["fricjam_version"] = __version__
        for k, m in enumerate(modes):
            g = f.create_group(f"modes_{k:04d}")
            g.attrs["method"] = m.method
            g.attrs["n_dof"] = m.n_dof
            g.attrs["norm"] = m.norm
            g.attrs["meta"] = json.dumps(m.meta)
            if m.method == "kpm":
                g.create_dataset("moments", data=m.moments)
                g.attrs["bounds"] = np.asarray(m.bounds, dtype=np.float64)
                continue
            g.create_dataset("eigenvalues", data=m.eigenvalues).attrs["units"] = "1/t0^2"
            g.create_dataset("imag", data=m.imag).attrs["units"] = "1/t0^2"
            for name in ("participation", "rotational_weight"):
                if getattr(m, name) is not None:
                    g.create_dataset(name, data=getattr(m, name))
            g.attrs["complete"] = m.complete
            g.attrs["zero_tol"] = m.zero_tol
            if m.cut is not None:
                g.attrs["cut"] = m.cut
    return Path(path)


def load_modes(path):
    """Read the list of spectra written by :func:`save_modes` (schema 1 or 2)."""
    from .kpm import KPMSpectrum
    from .modes import Modes

    path = Path(path)
    with _open(path, MODES_FORMAT, MODES_SCHEMAS, "modes") as f:
        out = []
        try:
            for name in sorted(f):
                g = f[name]
                meta = json.loads(g.attrs["meta"])
                common = dict(n_dof=int(g.attrs["n_dof"]), norm=float(g.attrs["norm"]), meta=meta)
                method = str(g.attrs.get("method", ""))
                if method == "kpm":
                    out.append(KPMSpectrum(moments=g["moments"][()],
                                           bounds=tuple(float(b) for b in g.attrs["bounds"]),
                                           **common))
                    continue
                complete = bool(g.attrs["complete"])
                out.append(Modes(
                    eigenvalues=g["eigenvalues"][()], imag=g["imag"][()], complete=complete,
                    participation=g["participation"][()] if "participation" in g else None,
                    rotational_weight=g["rotational_weight"][()] if "rotational_weight" in g else None,
                    zero_tol=float(g.attrs["zero_tol"]),
                    method=method or ("dense" if complete else "lowest"),
                    cut=float(g.attrs["cut"]) if "cut" in g.attrs else None, **common))
        except (KeyError, TypeError, json.JSONDecodeError) as e:
            raise ValueError(f"{str(path)!r} is a corrupt modes file: {e}") from None
        if not out:
            raise ValueError(f"{str(path)!r} holds no modes")
        return out
