"""The modes file: vibrational spectra of packings in HDF5 (the packing file is described in
:mod:`fricjam.core.packing`).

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
from pathlib import Path

import h5py
import numpy as np

from .._version import __version__
from ..analysis.kpm import KPMSpectrum
from ..analysis.modes import Modes
from ..core.store import atomic_write, open_checked

MODES_FORMAT = "fricjam-modes"
MODES_SCHEMA = 2
#: modes schemas this version reads (1: eigenvalues only, fricjam 0.1)
MODES_SCHEMAS = (1, 2)


def save_modes(modes, path):
    """Write a non-empty list of :class:`fricjam.analysis.modes.Modes` and
    :class:`fricjam.analysis.kpm.KPMSpectrum` to one HDF5 file (atomically)."""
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
    path = Path(path)
    with open_checked(path, MODES_FORMAT, MODES_SCHEMAS, "modes") as f:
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
