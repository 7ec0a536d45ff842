"""Studies: sweeps over friction, pressure and realizations, resumable, on any executor.

A study is a TOML file (or a built-in preset) with these keys (unknown keys are rejected)::

    name = "quick"
    n = 256                                 # grains per packing
    mu = [0, "0+", 0.1, 1, "inf"]           # "0+": frictionless packing, springs switched on
    pressure = [1e-4, 1e-3, 1e-2, 3e-2]     # targets p / (E_eff <D>)
    realizations = 4                        # seeds seed, seed + 1, ...
    seed = 0
    [law]          # ContactLaw fields except mu (tangential, lever_arm, poisson, ...)
    [protocol]     # Protocol fields (phi0, gamma_factor, relax, max_steps, ...)
    [tolerances]   # Tolerances fields
    [analysis]     # variant, mobilized, method (friction follows mu: "0" -> off, "0+" -> on)
    preparation = ["gentle", "fast", "default"]   # optional axis: how the packings are made

``preparation`` (optional) makes the preparation a study axis: each entry is ``"default"`` (the
``[protocol]`` as given), ``"gentle"`` or ``"fast"`` (the gentle recipe at the rates of
:data:`fricjam.dem.settings.GENTLENESS`) or ``"kappa=<x>"`` (the gentle recipe at rate x), each
over the ``[protocol]`` table.  The first entry is the reference: the seed paper's claims
(:mod:`fricjam.analysis.claims`) are fitted on its packings, the generalized isostaticity line
(:mod:`fricjam.analysis.isostaticity`) on all.  A study without the key has the tasks, ids and
``study.json`` it had before the key existed.

Every (mu, p, realization) is a **task** whose identity is a hash of its resolved parameters.
A task prepares (or reuses) its packing, stored under ``packings/<packing hash>.h5`` (the mu = 0
and 0+ tasks of one seed share it), computes the modes and the moduli, and writes, each
atomically, ``tasks/<id>/modes.h5``, ``tasks/<id>/summary.json`` (one row of the results table)
and last the completion marker ``tasks/<id>/done``.  Re-running a study skips the tasks with a
marker, so a killed run loses at most the tasks in flight; leftover temporary files of killed
writers are removed at the start.  A packing that does not converge completes its task with
``status = "not converged"`` and the reason (``fricjam study status`` lists them).
"""

import hashlib
import json
import math
import os
import time
import tomllib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from .._progress import progress_bar
from .._version import __version__
from ..core.store import atomic_write, jsonable

#: the built-in presets (``quick``: the README's main job; ``paper``: the seed paper's scale)
PRESETS = {
    # the README's main job, sized to answer in ~5 minutes on 2 cores: the frictional omega* and
    # G/K claims (mu = 1 and inf reach Delta z ~ 0.05 at p = 1e-6), z_J at mu = 0 and inf, and
    # the finite omega* of mu = 0+ over 3.5 decades; more realizations where the limit is taken.
    # N = 1024: at N = 512 the lowest states of mu = inf have too few modes below omega* to be
    # collapsed.  (An intermediate mu such as 0.1, whose spectra are far from the critical
    # shape, widens the collapse's window systematics of every frictional state: the
    # non-critical range is the paper preset's.)  Designs tried: benchmarks/README.md, "The quick
    # preset".
    "quick": {"name": "quick", "n": 1024, "mu": [0, "0+", 1, "inf"],
              "pressure": [1e-6, 1e-5, 1e-4, 1e-3, 3e-3],
              "realizations": {"1024": {"1e-06": 8, "1e-05": 6, "0.0001": 4, "0.001": 4,
                                        "0.003": 4}},
              "seed": 0},
    "paper": {"name": "paper", "n": 1000, "mu": [0, "0+", 0.01, 0.1, 0.3, 1, 10, "inf"],
              "pressure": [5e-6, 2e-5, 1e-4, 5e-4, 2e-3, 1e-2, 3e-2], "realizations": 20,
              "seed": 0},
    # finite size down to where the limit is taken: p = 1e-7 (Delta z ~ 0.03 at mu = inf), a
    # decade apart; at least 8 realizations per state at N <= 1024 and 4 at N = 4096.  Spectra by
    # "auto" (fricjam.analysis.collapse.collapse_modes): dense up to N ~ 2000; above it omega*
    # from the KPM integrated DOS, with the exact modes below 5 omega* by slicing beside it (the
    # check of the KPM omega*).  Measured whole on 2 cores: benchmarks/README.md, "The scaling
    # preset"; the larger run (8 at N = 4096, and 16384) is the "scaling-cluster" preset.
    "scaling": {"name": "scaling", "n": [256, 1024, 4096], "mu": [0, "0+", 1, "inf"],
                "pressure": [1e-7, 1e-6, 1e-5, 1e-4, 1e-3],
                "realizations": {"256": 16, "1024": 8, "4096": 4}, "seed": 0},
    # the larger run of the scaling study, for a cluster (--scheduler): 8 realizations at
    # N = 4096 and 4 at N = 16384, whose spectra are KPM alone (above the exact check's 15 000
    # dof); some 40 core-hours, estimated from the scaling preset (benchmarks/README.md), most
    # of them the N = 16384 preparations at p <= 1e-6
    "scaling-cluster": {"name": "scaling-cluster", "n": [256, 1024, 4096, 16384],
                        "mu": [0, "0+", 1, "inf"], "pressure": [1e-7, 1e-6, 1e-5, 1e-4, 1e-3],
                        "realizations": {"256": 16, "1024": 8, "4096": 8, "16384": 4},
                        "seed": 0},
    # the generalized isostaticity line (issue 28): gently and fast prepared packings beside the
    # default recipe's, at the seed paper's N; the gentle ones are the reference (the seed
    # paper's claims and the DOS are theirs).  p >= 1e-4: below, a gentle packing near the line
    # creeps (compacts at constant pressure) past the 3e6-step budget, at mu = 0.01 already at
    # p = 1e-5 (benchmarks/README.md, "Gentle packings"); the full grid is "mobilization-cluster"
    "mobilization": {"name": "mobilization", "n": 1000, "mu": [0.01, 0.1, 0.3, 1],
                     "pressure": [1e-4, 3e-4, 1e-3, 3e-3], "realizations": 8, "seed": 0,
                     "preparation": ["gentle", "fast", "default"]},
    # the spectrum near the line (Henkes et al. 2010): the gentle packings with their fully
    # mobilized contacts slipping, mu = 0.001 beside the frictionless packings (0) for the
    # mu -> 0 limit; and its elastic counterpart (stick, with 0+), where the limit is singular.
    # Run both with --packings MOBILIZATION/packings to reuse the packings of the mobilization
    # preset (its realizations 0-3) and of each other
    "mobilization-slip": {"name": "mobilization-slip", "n": 1000,
                          "mu": [0, 0.001, 0.01, 0.1, 0.3, 1],
                          "pressure": [1e-4, 3e-4, 1e-3, 3e-3], "realizations": 4, "seed": 0,
                          "preparation": ["gentle"], "analysis": {"mobilized": "slip"}},
    # the line below p = 1e-4, where a gently compressed packing creeps past its step budget:
    # the gentle packing at 1e-4, then gently decompressed (Protocol.descend_from); 1e-4 itself
    # is the mobilization preset's gentle packing (Task.protocol_fields), shared by --packings
    "mobilization-low": {"name": "mobilization-low", "n": 1000, "mu": [0.01, 0.1, 0.3, 1],
                         "pressure": [1e-5, 3e-5, 1e-4], "realizations": 4, "seed": 0,
                         "preparation": ["gentle"], "protocol": {"descend_from": 1e-4}},
    "mobilization-limit": {"name": "mobilization-limit", "n": 1000, "mu": [0, "0+", 0.001, 0.01],
                           "pressure": [1e-4, 3e-4, 1e-3, 3e-3], "realizations": 4, "seed": 0,
                           "preparation": ["gentle"]},
    # the grid, for a cluster (--scheduler): 8 realizations, p down to 1e-6 (with a
    # larger step budget), mu = 0.001 and 0 beside
    "mobilization-cluster": {"name": "mobilization-cluster", "n": 1000,
                             "mu": [0, 0.001, 0.01, 0.1, 0.3, 1],
                             "pressure": [1e-6, 1e-5, 1e-4, 1e-3], "realizations": 8, "seed": 0,
                             "protocol": {"max_steps": 30_000_000},
                             "preparation": ["gentle", "fast", "default"]},
}
#: the claims the quick preset is sized to resolve (tests/test_quick.py checks it does)
QUICK_ANSWERS = ("omega_star_vs_delta_z", "G/K_vs_delta_z", "z_J_frictionless", "z_J_largest_mu",
                 "omega_star_0+")
_TOP = {"name", "n", "mu", "pressure", "realizations", "seed", "law", "protocol", "tolerances",
        "analysis", "preparation"}
_ANALYSIS = {"variant": "leiden", "mobilized": "stick", "method": "auto"}
#: version of the task definition, part of every task's identity
TASK_SCHEMA = 1


@dataclass(frozen=True)
class Study:
    """A validated study (see the module docstring).

    ``n`` is one system size or a tuple of them; ``realizations`` a count, or a table per system
    size (str(N) -> count, or str(N) -> {str(p) -> count}).
    """

    name: str
    n: object
    mu: tuple
    pressure: tuple
    realizations: object
    seed: int = 0
    law: dict = field(default_factory=dict)
    protocol: dict = field(default_factory=dict)
    tolerances: dict = field(default_factory=dict)
    analysis: dict = field(default_factory=lambda: dict(_ANALYSIS))
    preparation: tuple = ()

    def to_dict(self):
        d = asdict(self)
        if not self.preparation:  # the study.json of a study without the axis, as before it
            del d["preparation"]
        return d

    @property
    def preparations(self):
        """The preparation labels of the axis, (None,) without one (the ``[protocol]`` alone)."""
        return self.preparation or (None,)

    @property
    def reference(self):
        """The reference preparation (the first of the axis; None without one)."""
        return self.preparations[0]

    def protocol_of(self, preparation):
        """The Protocol fields of a preparation label over the study's ``[protocol]``."""
        return {**self.protocol, **preparation_fields(preparation)}

    @property
    def sizes(self):
        """The system sizes, ascending."""
        return tuple(sorted(self.n)) if isinstance(self.n, (tuple, list)) else (self.n,)

    def count(self, n, p):
        """Realizations of the state (N, p)."""
        r = self.realizations
        if isinstance(r, dict):
            r = r[str(n)]
            if isinstance(r, dict):
                r = next(v for k, v in r.items() if float(k) == p)
        return int(r)

    def tasks(self):
        """All tasks, in (preparation, N, mu, p, realization) order."""
        return [Task(self, mu, p, r, n, prep) for prep in self.preparations for n in self.sizes
                for mu in self.mu for p in self.pressure for r in range(self.count(n, p))]


def preparation_fields(label):
    """Protocol fields of a preparation label (module docstring); {} for None and "default";
    None for a label that is not one."""
    from ..dem.settings import GENTLENESS

    if label is None or label == "default":
        return {}
    if not isinstance(label, str):
        return None
    if label in GENTLENESS:
        return {"recipe": "gentle", "kappa": GENTLENESS[label]}
    if label.startswith("kappa="):
        try:
            x = float(label.split("=", 1)[1])
        except ValueError:
            return None
        return {"recipe": "gentle", "kappa": x} if math.isfinite(x) and x > 0 else None
    return None


def _check_preparations(raw, protocol):
    """The preparation axis as ``{label: Protocol}``, each label resolving (over the
    ``[protocol]`` table) to a Protocol of its own ({None: the table's} without the axis);
    ValueError naming what is allowed."""
    from ..dem.settings import GENTLENESS, Protocol

    if raw is None:
        return {None: Protocol(**protocol)}
    labels = raw if isinstance(raw, list) else [raw]
    allowed = f"'default', {', '.join(repr(k) for k in GENTLENESS)} or 'kappa=<rate>'"
    resolved = {}
    for v in labels:
        fields_ = preparation_fields(v)
        if fields_ is None:
            raise ValueError(f"preparation entries must be {allowed}, got {v!r}")
        p = Protocol(**{**protocol, **fields_})
        same = next((k for k, q in resolved.items() if q == p), None)
        if same is not None:
            raise ValueError(f"preparations {same!r} and {v!r} are the same protocol (listed twice)")
        resolved[v] = p
    if not resolved:
        raise ValueError(f"preparation must be a non-empty list of {allowed}")
    return resolved


def mu_value(label):
    """The friction coefficient of a packing for a mu label ("0+" -> 0, "inf" -> inf)."""
    return 0.0 if label == "0+" else float(label)


def friction_mode(label):
    """The analysis friction mode of a mu label."""
    return "on" if label == "0+" else "packing"


def _mu_label(v):
    if isinstance(v, str):
        v = v.strip().lower()
        if v in ("0+", "inf"):
            return v
        try:
            x = float(v)
        except ValueError:
            raise ValueError(f"mu entries must be numbers >= 0, '0+' or 'inf', got {v!r}") from None
    elif isinstance(v, (int, float)) and not isinstance(v, bool):
        x = float(v)
    else:
        raise ValueError(f"mu entries must be numbers >= 0, '0+' or 'inf', got {v!r}")
    if math.isnan(x) or x < 0:
        raise ValueError(f"mu entries must be >= 0, got {v!r}")
    return "inf" if math.isinf(x) else format(x, "g")


def load_study(source):
    """A :class:`Study` from a preset name, a TOML path or a dict, validated before any work."""
    if isinstance(source, Study):
        return source
    if isinstance(source, dict):
        raw = source
    elif str(source) in PRESETS:
        raw = PRESETS[str(source)]
    else:
        path = Path(source)
        if not path.is_file():
            raise FileNotFoundError(f"study file {str(path)!r} does not exist (presets: {sorted(PRESETS)})")
        try:
            raw = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"{str(path)!r} is not valid TOML: {e}") from None
    return validate_study(raw)


def validate_study(raw):
    """Check a study dict; raise ValueError naming the key and what is allowed."""
    from ..core.contact import ContactLaw
    from ..dem.settings import Protocol, Tolerances, validate

    unknown = set(raw) - _TOP
    if unknown:
        raise ValueError(f"unknown study key(s) {sorted(unknown)}; allowed: {sorted(_TOP)}")
    for key in ("n", "mu", "pressure", "realizations"):
        if key not in raw:
            raise ValueError(f"the study needs '{key}'")
    n, reals, seed = raw["n"], raw["realizations"], raw.get("seed", 0)
    sizes = n if isinstance(n, list) else [n]
    if not sizes:
        raise ValueError("n must be a positive integer or a non-empty list of them")
    for key, v in [("n", v) for v in sizes] + [("seed", seed)]:
        if isinstance(v, bool) or not isinstance(v, int) or v < (0 if key == "seed" else 1):
            raise ValueError(f"{key} must be a {'non-negative' if key == 'seed' else 'positive'} "
                             f"integer, got {v!r}")
    n = sizes[0] if len(sizes) == 1 else tuple(sorted(set(sizes)))
    mus = raw["mu"] if isinstance(raw["mu"], list) else [raw["mu"]]
    if not mus:
        raise ValueError("mu must be a non-empty list")
    mus = tuple(dict.fromkeys(_mu_label(v) for v in mus))
    ps = raw["pressure"] if isinstance(raw["pressure"], list) else [raw["pressure"]]
    if not ps:
        raise ValueError("pressure must be a non-empty list")
    for section, cls in (("law", ContactLaw), ("protocol", Protocol), ("tolerances", Tolerances)):
        sec = raw.get(section, {})
        if not isinstance(sec, dict):
            raise ValueError(f"[{section}] must be a table")
        allowed = {f.name for f in fields(cls)} - {"mu"}
        bad = set(sec) - allowed
        if bad:
            raise ValueError(f"unknown [{section}] key(s) {sorted(bad)}; allowed: {sorted(allowed)}")
    analysis = dict(_ANALYSIS)
    sec = raw.get("analysis", {})
    bad = set(sec) - set(_ANALYSIS)
    if bad:
        raise ValueError(f"unknown [analysis] key(s) {sorted(bad)}; allowed: {sorted(_ANALYSIS)}")
    analysis.update(sec)
    from ..analysis.options import check_options

    check_options(analysis["variant"], "packing", analysis["mobilized"])
    from ..analysis.modes import METHODS

    # "slice" needs a frequency cut, which a study has no key for: the whole spectrum of a study
    # packing is dense (N <~ 3000) or KPM
    allowed = [m for m in METHODS if m != "slice"]
    if analysis["method"] not in allowed:
        raise ValueError(f"[analysis] method must be one of {allowed}, got "
                         f"{analysis['method']!r}")
    protocols = _check_preparations(raw.get("preparation"), raw.get("protocol", {}))
    preparation = tuple(label for label in protocols if label is not None)
    tolerances = Tolerances(**raw.get("tolerances", {}))
    law = ContactLaw(mu=0.5, **raw.get("law", {}))  # validates the fields
    for size in sizes:
        for protocol in protocols.values():
            _, pressures = validate(size, 0.5, ps, seed, protocol, tolerances, law)
    pressures = tuple(sorted(set(pressures)))
    reals = _check_realizations(reals, sizes, pressures)
    return Study(name=str(raw.get("name", "custom")), n=n, mu=mus,
                 pressure=pressures, realizations=reals, seed=seed,
                 law=dict(raw.get("law", {})), protocol=dict(raw.get("protocol", {})),
                 tolerances=dict(raw.get("tolerances", {})), analysis=analysis,
                 preparation=preparation)


def _check_realizations(reals, sizes, pressures):
    """Realizations as a count or a per-N (per-p) table covering every state; ValueError else."""
    def count(v, where):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"realizations{where} must be a positive integer, got {v!r}")
        return v

    if not isinstance(reals, dict):
        return count(reals, "")
    table = {}
    for size in sizes:
        if str(size) not in reals:
            raise ValueError(f"realizations has no entry for n = {size} (keys {sorted(reals)})")
        v = reals[str(size)]
        if isinstance(v, dict):
            row = {}
            for p in pressures:
                key = next((k for k in v if _float(k) == p), None)
                if key is None:
                    raise ValueError(f"realizations[{size}] has no entry for p = {p:g}")
                row[key] = count(v[key], f"[{size}][{key}]")
            table[str(size)] = row
        else:
            table[str(size)] = count(v, f"[{size}]")
    extra = set(reals) - {str(s) for s in sizes}
    if extra:
        raise ValueError(f"realizations has entries {sorted(extra)} for sizes not in n")
    return table


def _float(text):
    try:
        return float(text)
    except ValueError:
        return None


def _digest(obj):
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Task:
    """One (mu, p, realization) of a study."""

    study: Study
    mu: str
    pressure: float
    realization: int
    n: int = None  # the system size (the study's, if it has one)
    preparation: str = None  # a label of the study's preparation axis (None: no axis)

    def __post_init__(self):
        if self.n is None:
            object.__setattr__(self, "n", self.study.sizes[0])

    @property
    def seed(self):
        return self.study.seed + self.realization

    def packing_params(self):
        """The resolved preparation parameters: every field of the law, protocol and tolerances
        (defaults included, numbers as floats), the task schema and the version of the
        preparation recipe (:data:`fricjam.dem.settings.RECIPE_VERSIONS`), so that a changed recipe
        never reuses the packings of the old one."""
        from ..core.contact import ContactLaw
        from ..dem.settings import RECIPE_VERSIONS, Protocol, Tolerances, protocol_record

        s = self.study
        law = asdict(ContactLaw(mu=mu_value(self.mu), **s.law))
        protocol = Protocol(**self.protocol_fields())
        return {"schema": TASK_SCHEMA, "protocol_version": RECIPE_VERSIONS[protocol.recipe],
                "n": self.n,
                "pressure": float(self.pressure), "seed": self.seed,
                "law": {k: float(v) if isinstance(v, (int, float)) else v for k, v in law.items()},
                # fields added later enter only when set: old study folders keep their ids
                "protocol": protocol_record(protocol),
                "tolerances": {k: float(v) for k, v in asdict(Tolerances(**s.tolerances)).items()}}

    def protocol_fields(self):
        """The Protocol fields of the task's packing: its preparation's, without a
        ``descend_from`` at or below the target pressure (the same trajectory, bit for bit, so
        the same packing as the plain gentle one)."""
        fields_ = self.study.protocol_of(self.preparation)
        if fields_.get("descend_from") is not None and fields_["descend_from"] <= self.pressure:
            fields_ = {k: v for k, v in fields_.items() if k != "descend_from"}
        return fields_

    def params(self):
        return {**self.packing_params(), "mu_label": self.mu, "friction": friction_mode(self.mu),
                "analysis": self.study.analysis}

    @property
    def id(self):
        return _digest(self.params())

    @property
    def packing_id(self):
        return _digest(self.packing_params())


def run_task(task, root):
    """Run one task into the study directory ``root`` (idempotent); returns its summary row."""
    import traceback

    root = Path(root)
    out = root / "tasks" / task.id
    if (out / "done").exists():
        return json.loads((out / "summary.json").read_text())
    out.mkdir(parents=True, exist_ok=True)
    try:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(1):  # one BLAS thread per task, whatever the executor
            return _run_task(task, root, out)
    except Exception as e:  # recorded for `study status`; no marker, so a re-run retries it
        _write_text(out / "error.json", json.dumps({"task": task.id, "error": repr(e),
                                                   "traceback": traceback.format_exc()}, indent=1))
        return {"task": task.id, "status": "error", "error": repr(e)}


def _shared_packing(task, root):
    """Load the task's packing, or prepare it; one task prepares a packing shared by several
    (mu = 0 and 0+), the others wait for its file (a lock file taken with O_EXCL)."""
    from ..core.contact import ContactLaw
    from ..core.packing import load_packing
    from ..dem.prepare import prepare
    from ..dem.settings import Protocol, Tolerances

    path = root / "packings" / f"{task.packing_id}.h5"
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = path.with_suffix(".lock")
    while not path.exists():
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            time.sleep(0.2)
            continue
        os.close(fd)
        try:
            s = task.study
            pk = prepare(task.n, None, task.pressure, task.seed,
                         law=ContactLaw(mu=mu_value(task.mu), **s.law),
                         protocol=Protocol(**task.protocol_fields()),
                         tolerances=Tolerances(**s.tolerances))
            pk.save(path)
            return pk
        finally:
            lock.unlink(missing_ok=True)
    return load_packing(path)


def _run_task(task, root, out):
    from ..analysis.collapse import collapse_spectra
    from ..analysis.elasticity import FloppyNetworkError, elastic_moduli
    from ..analysis.options import AnalysisOptions
    from ..io.hdf5 import save_modes

    t0 = time.perf_counter()
    pk_path = root / "packings" / f"{task.packing_id}.h5"
    pk = _shared_packing(task, root)
    t_pack = time.perf_counter() - t0
    row = {"task": task.id, "packing": task.packing_id, "mu": task.mu, "mu_value": mu_value(task.mu),
           "friction": friction_mode(task.mu), "pressure_target": task.pressure,
           "realization": task.realization, "seed": task.seed, "n": pk.n,
           "preparation": task.preparation or "default",
           "pressure": pk.pressure, "phi": pk.phi, "converged": pk.converged,
           "reason": pk.convergence.reason, "steps": pk.convergence.steps,
           "force_residual": pk.convergence.force_residual,
           "torque_residual": pk.convergence.torque_residual, "wall_packing": pk.convergence.wall,
           "pressure_error": pk.convergence.pressure_error, "status": "ok", "error": ""}
    if not pk.converged:
        row["status"] = "not converged"
    else:
        from ..core.network import mobilized_sensitivity

        # the mobilized count at tolerances 1e-6 (on the cap to rounding) and 1e-2, beside the
        # analysis network's (its mobilized_tol): the generalized isostaticity line's inputs
        sens = mobilized_sensitivity(pk, friction_mode(task.mu))
        row.update({"n_m_cap": sens["n_m"][1e-6], "n_m_wide": sens["n_m"][1e-2],
                    "mobilized_spread": sens["spread"]})
        a = task.study.analysis
        options = AnalysisOptions(variant=a["variant"], friction=friction_mode(task.mu),
                                  mobilized=a["mobilized"])
        # the collapse's spectrum first; above the dense limit the exact check beside the KPM one
        spectra = collapse_spectra(pk, options=options, method=a.get("method", "auto"),
                                   source=str(pk_path.relative_to(root)))
        save_modes(spectra, out / "modes.h5")
        modes = spectra[0]
        exact = next((m for m in spectra if m.method != "kpm"), None)
        net = modes.meta["network"]
        row.update({"z": net["z"], "z_all": net["z_all"], "rattler_fraction": net["rattler_fraction"],
                    "mobilized_fraction": net["mobilized_fraction"], "n_m": net["n_m"],
                    "delta_z": net["delta_z"], "method": "+".join(m.method for m in spectra),
                    "moments": modes.n_moments if modes.method == "kpm" else None,
                    "omega_max": math.sqrt(exact.cut) if getattr(exact, "cut", None) else None,
                    "zero_modes": None if exact is None else exact.n_zero,
                    "negative_modes": None if exact is None else exact.n_negative,
                    "runtime_spectra": time.perf_counter() - t0 - t_pack})
        try:
            m = elastic_moduli(pk, options=options)
            row.update({"K": m.bulk, "G": m.shear, "G1": m.shear_1, "G2": m.shear_2,
                        "K_affine": m.affine_bulk, "G_affine": m.affine_shear,
                        "K_energy": m.energy_bulk, "G_energy": m.energy_shear})
        except FloppyNetworkError as e:
            row.update({"status": "floppy", "error": str(e)})
    row["runtime_packing"] = t_pack
    row["runtime"] = time.perf_counter() - t0
    row["version"] = __version__
    _write_text(out / "summary.json", json.dumps(jsonable(row, nonfinite="null"), indent=1))
    (out / "error.json").unlink(missing_ok=True)  # a retried task that now ran
    _write_text(out / "done", "")
    return jsonable(row, nonfinite="null")


def _write_text(path, text):
    with atomic_write(path) as tmp:
        tmp.write_text(text)


def prepare_root(study, root):
    """Create or check the study directory: ``study.json`` must match, leftovers are removed."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    spec = root / "study.json"
    config = study.to_dict()
    if spec.exists():
        old = json.loads(spec.read_text())
        if old != json.loads(json.dumps(config)):
            raise ValueError(f"{str(root)!r} holds a different study ({old.get('name')!r}); use "
                             "another directory")
    else:
        _write_text(spec, json.dumps(config, indent=1))
    # partial files and packing locks of killed runs (one run per study directory at a time)
    for tmp in list(root.rglob(".*.tmp")) + list(root.glob("packings/*.lock")):
        tmp.unlink(missing_ok=True)
    return root


def share_packings(root, folder):
    """Keep the packings of the study in ``root`` in ``folder`` (``root/packings`` links to it):
    two studies of the same packings, e.g. one per treatment of fully mobilized contacts, then
    prepare each packing once (a packing's file is named by its hash, which does not depend on
    the analysis).  Run such studies one after the other, not at once: a study's start clears
    the lock files its killed workers may have left in the folder, which would be another
    running study's live locks (it would then prepare some of the same packings again; the
    files are written atomically, so none is corrupted).

    Parameters
    ----------
    root, folder : path-like
        The study directory, and the folder of packings (created if missing; typically another
        study's ``packings/``).
    """
    root, folder = Path(root), Path(folder).resolve()
    link = root / "packings"
    if link.exists() or link.is_symlink():
        if link.resolve() != folder:
            raise ValueError(f"packings: {str(link)!r} already holds the packings of this study "
                             f"folder ({str(link.resolve())!r}), not {str(folder)!r}; use "
                             "another study directory")
        return
    folder.mkdir(parents=True, exist_ok=True)
    root.mkdir(parents=True, exist_ok=True)
    link.symlink_to(folder, target_is_directory=True)


def read_summary(root, task):
    """The summary row of a completed task, or None (no marker, or an unreadable summary)."""
    out = Path(root) / "tasks" / task.id
    if not (out / "done").exists():
        return None
    try:
        return json.loads((out / "summary.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None


def pending(study, root):
    """Tasks without a readable completed summary."""
    return [t for t in study.tasks() if read_summary(root, t) is None]


def run_study(study, root, executor=None, progress=True):
    """Run every pending task of ``study`` in ``root`` on ``executor`` (local processes by
    default); returns the number of tasks run now."""
    from .executors import LocalExecutor

    study = load_study(study)
    root = prepare_root(study, root)
    todo = pending(study, root)
    executor = executor or LocalExecutor()
    total = len(study.tasks())
    # a live bar on a terminal, a line every 10 s in a log
    with progress_bar(total=total, initial=total - len(todo), unit="task", desc=study.name,
                      disable=not progress) as bar:
        for _ in executor.map(run_task, todo, root):
            bar.update(1)
    return len(todo)


def status(root):
    """Counts of done / pending / failed tasks per (mu, p), and the failures with reasons."""
    root = Path(root)
    spec = root / "study.json"
    if not spec.exists():
        raise FileNotFoundError(f"{str(root)!r} is not a study directory (no study.json)")
    study = validate_study(json.loads(spec.read_text()))
    rows, failures = {}, []
    for t in study.tasks():
        prep = t.preparation or "default"
        key = (prep, t.n, t.mu, t.pressure)
        entry = rows.setdefault(key, {"preparation": prep, "n": t.n, "mu": t.mu,
                                      "pressure": t.pressure, "done": 0, "pending": 0, "failed": 0})
        s = read_summary(root, t)
        if s is None:
            entry["pending"] += 1
            err = root / "tasks" / t.id / "error.json"
            if err.exists():
                entry["failed"] += 1
                failures.append({"task": t.id, "preparation": prep, "mu": t.mu, "pressure": t.pressure,
                                 "realization": t.realization, "status": "error",
                                 "reason": json.loads(err.read_text())["error"]})
            continue
        entry["done"] += 1
        if s["status"] != "ok":
            entry["failed"] += 1
            failures.append({"task": t.id, "preparation": prep, "mu": t.mu, "pressure": t.pressure,
                             "realization": t.realization, "status": s["status"],
                             "reason": s["error"] or s["reason"]})
    return {"study": study.name, "tasks": len(study.tasks()), "states": list(rows.values()),
            "failures": failures}
