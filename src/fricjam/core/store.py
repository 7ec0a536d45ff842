"""Files: atomic writes, checked opening of fricjam HDF5 files, JSON-safe values.

Every fricjam file is written to a temporary name in the target directory and renamed, so a
killed writer never leaves a partial file under the final name; every HDF5 file carries a
``format`` and a ``schema`` attribute, checked on reading.
"""

import math
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np

_UMASK = os.umask(0)
os.umask(_UMASK)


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


def file_format(path):
    """The ``format`` attribute of a fricjam HDF5 file ("fricjam-packing" or "fricjam-modes").

    Raises FileNotFoundError or ValueError (naming the file) if it is missing or not HDF5.
    """
    path = Path(path)
    with open_checked(path, None, None, "fricjam") as f:
        return str(f.attrs.get("format", ""))


def open_checked(path, fmt, schema, kind):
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


def jsonable(obj, nonfinite="string"):
    """``obj`` for JSON, recursively through dicts, lists and tuples: numpy scalars made Python
    ones, non-finite floats the strings "inf", "-inf" and "nan" (``nonfinite="string"``, for
    metadata that is read back) or None (``nonfinite="null"``, for tables of numbers)."""
    if isinstance(obj, dict):
        return {k: jsonable(v, nonfinite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v, nonfinite) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist(), nonfinite)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        if math.isfinite(v):
            return v
        if nonfinite == "null":
            return None
        return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
