"""Checkpoints of a running preparation: the engine's arrays and the stage record, in one file.

A long preparation (N = 1e5 takes minutes) writes a checkpoint every few minutes; a killed run
started again with the same checkpoint path continues from the last one and ends with the same
bits as an uninterrupted run (:func:`fricjam.prepare` with ``checkpoint=``, ``fricjam pack``).

Layout (HDF5, ``format = "fricjam-checkpoint"``, ``schema = 1``): one dataset per array of
:meth:`fricjam.dem.engine.Engine.snapshot`, and JSON attributes ``record`` (the
:class:`fricjam.dem.protocol.Preparation` record) and ``identity`` (what was being prepared: N, law,
target, seed, protocol, tolerances).  Written to a temporary name and renamed, like every file.
"""

import json
from pathlib import Path

import h5py
import numpy as np

from ..core.store import atomic_write
from .integrate import S_STEPS

FORMAT = "fricjam-checkpoint"
SCHEMA = 1


def save(path, prep, identity):
    """Write the state of the preparation ``prep`` (between chunks) to ``path``, atomically."""
    snap = prep.engine.snapshot()
    with atomic_write(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["schema"] = SCHEMA
        f.attrs["identity"] = json.dumps(identity, sort_keys=True)
        f.attrs["record"] = json.dumps(prep.record)
        for name, value in snap.items():
            if isinstance(value, str):
                f.attrs[name] = value
            else:
                f.create_dataset(name, data=value)
    return Path(path)


def read(path, identity):
    """The engine snapshot and stage record stored in ``path``, as ``(snapshot, record)``
    (:meth:`fricjam.dem.engine.Engine.from_snapshot` and :class:`fricjam.dem.protocol.Preparation`
    continue from them); None if there is no such file.

    Raises
    ------
    ValueError
        If the file is not a fricjam checkpoint, or one of another preparation.
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != FORMAT or int(f.attrs.get("schema", -1)) != SCHEMA:
                raise ValueError(f"{str(path)!r} is not a fricjam checkpoint (schema {SCHEMA})")
            stored = json.loads(f.attrs["identity"])
            record = json.loads(f.attrs["record"])
            snap = {name: f[name][()] for name in f}
            snap["shape"] = f.attrs["shape"]
    except OSError as e:
        raise ValueError(f"{str(path)!r} is not a readable checkpoint: {e}") from None
    if stored != json.loads(json.dumps(identity, sort_keys=True)):
        diff = sorted(k for k in set(stored) | set(identity) if stored.get(k) != identity.get(k))
        raise ValueError(f"the checkpoint {str(path)!r} is of another preparation (differs in "
                         f"{', '.join(diff)}); delete it or choose another path")
    return snap, record


def remove(path):
    """Delete a checkpoint once its preparation has finished."""
    Path(path).unlink(missing_ok=True)


def steps_done(path):
    """Steps already taken by the preparation in checkpoint ``path`` (for messages)."""
    with h5py.File(path, "r") as f:
        return int(np.asarray(f["sc"])[S_STEPS])
