"""Collect a study into a results table, a DOS dataset, omega* and the scaling fits.

:func:`collect` reads the completed tasks of a study directory and writes, atomically:

* ``results.parquet``: one row per packing (mu, p target and achieved, phi, z, z with rattlers,
  rattler and mobilized fractions, Delta z, K, G and their affine values, convergence numbers,
  runtime, status);
* ``dos.nc`` (netCDF, xarray): per state (mu, p), the pooled DOS on bins of width 0.05 in
  omega / p^(1/6), the integrated DOS on a log grid, omega* with its errors and the window scan,
  and the force statistics of the network contacts: the PDF of f_n / <f_n> (<f_n> per packing)
  on :data:`FORCE_BINS` and of the mobilization |f_t| / (mu f_n) on :data:`MOBILIZATION_BINS`
  (NaN without friction and at mu = inf);
* ``omega_star.parquet``: omega* per state, from one collapse along the diagonal per family
  (frictionless mu = 0, two dof per grain; and all frictional states, mu = 0+ included), each
  family with its own absolute-scale convention (a free vertical offset is nearly degenerate with
  the shift, so it is not used); states that do not resolve their window are left out, with the
  reason, in ``fits.json``;
* ``fits.json``: the seed paper's claims fitted where it makes them (:mod:`fricjam.analysis.claims`:
  windows, exponents, chi^2/dof, verdicts, the states left out, the full-range fits, local slopes
  and ratios; per system size too when the study has several), and omega* = A p^beta per mu.

:func:`load_results` reads them back as a :class:`StudyResults`.
"""

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis.dos import BIN_WIDTH
from ..analysis.isostaticity import (STATIC, counts_ratio, line_distance, plateau_counts,
                                     spectrum_claims)

IDOS_GRID = np.geomspace(1e-3, 20.0, 400)
OVERLAPS = np.geomspace(1.5, 8.0, 10)
#: bin edges of the f_n / <f_n> PDF (larger forces are counted in the normalization only)
FORCE_BINS = np.linspace(0.0, 6.0, 61)
#: bin edges of the |f_t| / (mu f_n) PDF; the last bin, [0.98, 1.01], holds the contacts at the
#: Coulomb cap (which the preparation's final corrections move off it by up to ~1e-3)
MOBILIZATION_BINS = np.append(np.linspace(0.0, 0.98, 50), 1.01)
_OMEGA_COLUMNS = ["n", "mu", "pressure_target", "family", "omega_star", "error", "fit_error", "bootstrap",
                  "systematic", "systematic_estimated", "offset", "reference", "crossover",
                  "half_plateau", "z", "delta_z", "n_packings", "spectrum", "collapse",
                  "collapse_index", "log_covariance"]


@dataclass
class StudyResults:
    """The collected results of a study (all read from its directory)."""

    table: object  # pandas.DataFrame: the reference preparation's packings
    dos: object  # xarray.Dataset
    omega_star: object  # pandas.DataFrame
    fits: dict
    study: dict
    root: Path
    rows: object = None  # pandas.DataFrame: every preparation's packings (results.parquet)


#: the statuses of rows whose spectra enter the DOS and omega*: a floppy network (one that has
#: no moduli, e.g. under free slip below the generalized isostaticity line) has a defined
#: spectrum, its floppy modes at omega = 0
SPECTRAL = STATIC


def _states(study, table, n):
    """(mu label, p target) of the states of system size n, in study order, with the task ids of
    their rows with a spectrum (:data:`SPECTRAL`)."""
    out = []
    for mu in study["mu"]:
        for p in study["pressure"]:
            rows = table[(table["n"] == n) & (table["mu"] == mu) & (table["pressure_target"] == p)
                         & table["status"].isin(SPECTRAL)]
            out.append((mu, p, list(rows["task"])))
    return out


def collect(root):
    """Collect the study in ``root`` (see the module docstring); returns :class:`StudyResults`."""
    import pandas as pd
    import xarray as xr

    from ..core.store import atomic_write, jsonable

    root = Path(root)
    spec = root / "study.json"
    if not spec.exists():
        raise FileNotFoundError(f"{str(root)!r} is not a study directory (no study.json)")
    from .study import read_summary, validate_study

    study = json.loads(spec.read_text())
    rows = [r for r in (read_summary(root, t) for t in validate_study(study).tasks()) if r]
    if not rows:
        raise ValueError(f"{str(root)!r} has no completed tasks: run the study first")
    full = pd.DataFrame(rows)
    if "preparation" not in full:  # tasks of fricjam before the preparation axis
        full["preparation"] = "default"
    table = reference_rows(full, study)
    if table.empty:
        raise ValueError(f"{str(root)!r} has no completed task of its reference preparation "
                         f"{study['preparation'][0]!r} yet")
    sizes = sorted(int(v) for v in table["n"].unique())
    per_n = [_collect_size(root, study, table, n) for n in sizes]
    counts = {t: c for *_, counts_n in per_n for t, c in counts_n.items()}
    for rows in (table, full):  # of the reference rows, whose spectra are collected
        got = [counts.get(t, (np.nan, np.nan)) for t in rows["task"]]
        rows["plateau_low"] = [float(c[0]) for c in got]
        rows["plateau_band"] = [float(c[1]) for c in got]
        rows["plateau_ratio"] = [counts_ratio(*c) for c in got]  # NaN without counts
    top = max(max(t for t, *_ in per_n), BIN_WIDTH)
    edges = BIN_WIDTH * np.arange(int(math.ceil(top / BIN_WIDTH)) + 2)
    mus, ps = study["mu"], study["pressure"]
    dims = (len(sizes), len(mus), len(ps))
    arrays = {"dos": np.full(dims + (len(edges) - 1,), np.nan),
              "idos": np.full(dims + (len(IDOS_GRID),), np.nan),
              "n_packings": np.zeros(dims, dtype=int), "omega_star": np.full(dims, np.nan),
              "omega_star_error": np.full(dims, np.nan),
              "omega_star_scan": np.full(dims + (len(OVERLAPS),), np.nan)}
    left_out, om_rows, check = [], [], []
    for a, (n, (_, pooled, result, _)) in enumerate(zip(sizes, per_n)):
        for (mu, p), d in pooled.items():
            i, j = mus.index(mu), ps.index(p)
            arrays["dos"][a, i, j] = d.histogram(bins=edges)[1]
            arrays["idos"][a, i, j] = d.integrated(IDOS_GRID)
            arrays["n_packings"][a, i, j] = d.n_packings
        rows_n, left_n, values, check_n = result
        om_rows += rows_n
        left_out += left_n
        check += check_n
        for (mu, p), (w, e, sc) in values.items():
            i, j = mus.index(mu), ps.index(p)
            arrays["omega_star"][a, i, j], arrays["omega_star_error"][a, i, j] = w, e
            arrays["omega_star_scan"][a, i, j] = sc
    omega_table = pd.DataFrame(om_rows, columns=list(om_rows[0]) if om_rows else _OMEGA_COLUMNS)
    forces = force_statistics(root, table, sizes, mus, ps)
    axes = ("n", "mu", "pressure")
    ds = xr.Dataset(
        {"dos": (axes + ("omega",), arrays["dos"]), "idos": (axes + ("omega_grid",), arrays["idos"]),
         "n_packings": (axes, arrays["n_packings"]), "omega_star": (axes, arrays["omega_star"]),
         "omega_star_error": (axes, arrays["omega_star_error"]),
         "omega_star_scan": (axes + ("overlap",), arrays["omega_star_scan"]),
         "force_pdf": (axes + ("force",), forces[0]),
         "mobilization_pdf": (axes + ("mobilization",), forces[1])},
        coords={"n": sizes, "mu": list(mus), "pressure": list(ps),
                "omega": 0.5 * (edges[1:] + edges[:-1]), "omega_grid": IDOS_GRID,
                "overlap": OVERLAPS, "force": 0.5 * (FORCE_BINS[1:] + FORCE_BINS[:-1]),
                "mobilization": 0.5 * (MOBILIZATION_BINS[1:] + MOBILIZATION_BINS[:-1])},
        attrs={"study": json.dumps(study), "frequency_units": "omega / p^(1/6), t0 = <D> sqrt(rho/E_eff)",
               "normalization": "3N'-2 modes per packing (2N'-2 at mu = 0)",
               "omega_star_window": "1 < omega/omega* < 3",
               "left_out": json.dumps(left_out)})
    fits = _fits(table, omega_table, study)
    fits["left_out"] = left_out
    fits["kpm_check"] = check
    fits["isostaticity"] = _isostaticity(full, study)
    fits["spectrum_near_line"] = _spectrum_near_line(table, omega_table, study)
    with atomic_write(root / "results.parquet") as tmp:
        _ordered(full, study).to_parquet(tmp, index=False)
    with atomic_write(root / "omega_star.parquet") as tmp:
        omega_table.to_parquet(tmp, index=False)
    with atomic_write(root / "dos.nc") as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")
    with atomic_write(root / "fits.json") as tmp:  # strict JSON: what was not computed is null
        tmp.write_text(json.dumps(jsonable(fits, nonfinite="null"), indent=1, allow_nan=False))
    return load_results(root)


def _ordered(table, study):
    """The table with the columns every collection has, sorted by (preparation, n, mu, p,
    realization) in study order, with G/K."""
    for col in ("z", "z_all", "K", "G", "delta_z", "K_energy", "G_energy"):
        if col not in table:
            table[col] = np.nan
    order = {m: k for k, m in enumerate(study["mu"])}
    preps = {m: k for k, m in enumerate(study.get("preparation") or ["default"])}
    table = table.sort_values(
        ["preparation", "n", "mu", "pressure_target", "realization"],
        key=lambda c: c.map(order) if c.name == "mu" else
        c.map(preps) if c.name == "preparation" else c).reset_index(drop=True)
    table["G/K"] = table["G"] / table["K"]
    table["G/K_energy"] = table["G_energy"] / table["K_energy"]
    return table


def reference_rows(table, study):
    """The rows of the study's reference preparation (all rows of a study without the axis),
    sorted, with the columns of :func:`_ordered`: the seed paper's claims, the DOS and omega* are
    those of one protocol."""
    prep = (study.get("preparation") or ["default"])[0]
    if "preparation" in table:
        table = table[table["preparation"] == prep].copy()
    return _ordered(table, study)


def _isostaticity(table, study):
    """The generalized isostaticity claims (:mod:`fricjam.analysis.isostaticity`) of a study with
    a "gentle" preparation; None without one."""
    from ..analysis.isostaticity import isostaticity_claims

    if "gentle" not in (study.get("preparation") or []):
        return None
    return isostaticity_claims(table)


def _spectrum_near_line(table, omega_table, study):
    """The plateau and the mu -> 0 limit (:func:`fricjam.analysis.isostaticity.spectrum_claims`)
    of a study of the generalized isostaticity line: one with a "gentle" preparation or whose
    fully mobilized contacts slip or are held; None for the others."""
    if "gentle" not in (study.get("preparation") or []) and _mobilized(study) == "stick":
        return None
    return spectrum_claims(table, omega_table, _mobilized(study))


def force_statistics(root, table, sizes, mus, ps):
    """PDFs of f_n / <f_n> and of |f_t| / (mu f_n) over the network contacts of each state's
    packings (the network as the state's analysis sees it), shape (n, mu, p, bins) each."""
    from ..core.network import contact_network
    from ..core.packing import load_packing
    from .study import friction_mode

    dims = (len(sizes), len(mus), len(ps))
    force = np.full(dims + (len(FORCE_BINS) - 1,), np.nan)
    mob = np.full(dims + (len(MOBILIZATION_BINS) - 1,), np.nan)
    ok = table[table["status"].isin(SPECTRAL)]
    for (n, mu, p), rows in ok.groupby(["n", "mu", "pressure_target"]):
        a, i, j = sizes.index(int(n)), mus.index(mu), ps.index(p)
        ratios, slides = [], []
        for pid in rows["packing"]:
            pk = load_packing(root / "packings" / f"{pid}.h5")
            keep = contact_network(pk, friction_mode(mu)).contacts
            f_n = pk.f_n[keep]
            if len(f_n):
                ratios.append(f_n / f_n.mean())
                if 0 < pk.mu < math.inf:
                    slides.append(pk.mobilization[keep])
        if ratios:
            x = np.concatenate(ratios)
            force[a, i, j] = np.histogram(x, FORCE_BINS)[0] / (len(x) * np.diff(FORCE_BINS))
        if slides:
            x = np.concatenate(slides)
            mob[a, i, j] = np.histogram(x, MOBILIZATION_BINS)[0] / (len(x) * np.diff(MOBILIZATION_BINS))
    return force, mob


def _collect_size(root, study, table, n):
    """The pooled DOS and the omega* collapses of the states of system size n.

    Each task's modes file holds the spectrum the collapse fits first (dense, or KPM above the
    dense limit) and, beside a KPM one, the exact modes below its cut: those are collapsed too,
    as the check of the KPM omega* (``check`` rows).

    Returns ``(top, pooled, (omega rows, left out, {(mu, p): (omega*, error, scan)}, check
    rows), {task: plateau counts})`` (:func:`fricjam.analysis.isostaticity.plateau_counts`, of
    the dense spectra).
    """
    from ..analysis.dos import density_of_states
    from ..analysis.spectrum import Spectrum, UnresolvedStateError
    from ..io.hdf5 import load_modes

    from ..analysis.dos import KPMDensity
    from ..analysis.modes import Modes

    primary, exact, kinds, keys, pooled, early, top = [], [], [], [], {}, [], 0.0
    pressure, counts = table.set_index("task")["pressure"], {}
    for mu, p, tasks in _states(study, table, n):
        if not tasks:
            continue
        files = [load_modes(root / "tasks" / t / "modes.h5") for t in tasks]
        counts.update({t: plateau_counts(f[0], pressure[t]) for t, f in zip(tasks, files)
                       if isinstance(f[0], Modes) and f[0].complete})  # not of a KPM DOS
        d = density_of_states([f[0] for f in files])
        pooled[mu, p] = d
        top = max(top, float(d.range_top))
        label = f"N={n}, mu={mu}, p={p:g}"
        try:
            primary.append(Spectrum.from_dos(d, label))
            keys.append((mu, p))
            kinds.append("kpm" if isinstance(d, KPMDensity) else "exact")
        except UnresolvedStateError as e:
            early.append({"n": n, "mu": mu, "pressure_target": p, "reason": str(e)})
            continue
        checks = [m for f in files for m in f[1:] if m.method != "kpm"]
        try:
            exact.append(Spectrum.from_dos(density_of_states(checks), label)
                         if len(checks) == len(files) else None)
        except UnresolvedStateError:
            exact.append(None)
    rows, left_out, values = _collapse(table, n, primary, keys, kinds, early)
    check = []
    live = [k for k, sp in enumerate(exact) if sp is not None]
    if live:  # the same collapse on the exact spectra of the states that have them, against the
        # KPM collapse's reference state at its omega*: the slices stop at 5 omega*, below the
        # range of a crossover fit (I <= 0.5), so the check is of the ratios to the reference
        refs = {r["family"]: ((r["mu"], r["pressure_target"]), r["omega_star"])
                for r in rows if r["reference"]}
        sub_rows, _, _ = _collapse(table, n, [exact[k] for k in live], [keys[k] for k in live],
                                   ["exact"] * len(live), [], refs)
        ref = {(r["mu"], r["pressure_target"]): r for r in sub_rows if not r["reference"]}
        for r in rows:
            e = ref.get((r["mu"], r["pressure_target"]))
            if e is None:
                continue
            sig = math.hypot(r["fit_error"], e["fit_error"])  # ratio errors: the scale is shared
            check.append({"n": n, "mu": r["mu"], "pressure_target": r["pressure_target"],
                          "kpm": r["omega_star"], "kpm_error": r["fit_error"],
                          "exact": e["omega_star"], "exact_error": e["fit_error"],
                          "difference_sigmas": (r["omega_star"] - e["omega_star"]) / sig
                          if sig > 0 else None})
    return top, pooled, (rows, left_out, values, check), counts


def _collapse(table, n, spectra, keys, kinds, early, references=None):
    """omega*: one collapse per family (frictionless mu = 0 with 2 dof per grain; all frictional
    states, mu = 0+ included), dropping the states that do not resolve their window.

    ``references`` (family -> ((mu, p), omega*)), for the exact check: each family is collapsed
    against that reference state at that omega*, and skipped where the state is not among
    ``spectra``."""
    from ..analysis.collapse import omega_star, window_scan
    from ..analysis.spectrum import UnresolvedStateError

    left_out, om_rows, values = list(early), [], {}
    families = [[k for k, key in enumerate(keys) if key[0] == "0"],
                [k for k, key in enumerate(keys) if key[0] != "0"]]
    for family in families:
        live = list(family)
        name = "frictionless" if family and keys[family[0]][0] == "0" else "frictional"
        res = None
        while len(live) >= 2:
            ref, scale = None, "crossover"
            if references is not None:
                if name not in references:
                    break
                want, scale = references[name]
                ref = next((i for i, k in enumerate(live) if keys[k] == want), None)
                if ref is None:
                    break
            try:
                res = omega_star([spectra[k] for k in live], reference=ref, scale=scale)
                break
            except UnresolvedStateError as e:
                k = next(k for k in live if spectra[k].label == e.label)
                left_out.append({"n": n, "mu": keys[k][0], "pressure_target": keys[k][1],
                                 "reason": str(e)})
                live.remove(k)
        if res is None:
            left_out.extend({"n": n, "mu": keys[k][0], "pressure_target": keys[k][1],
                             "reason": "fewer than two resolved states to collapse"} for k in live)
            continue
        # (the window scan of Fig. 2a is the collapse's own, not the exact check's)
        sc = (None if references is not None else
              window_scan([spectra[k] for k in live], OVERLAPS, reference=res.reference)[1])
        for pos, k in enumerate(live):
            mu, p = keys[k]
            values[mu, p] = (res.omega_star[pos], res.error[pos],
                             None if sc is None else sc[pos])
            sub = table[(table["n"] == n) & (table["mu"] == mu) & (table["pressure_target"] == p)
                        & table["status"].isin(SPECTRAL)]
            om_rows.append({"n": n, "mu": mu, "pressure_target": p,
                            "family": "frictionless" if mu == "0" else "frictional",
                            "omega_star": res.omega_star[pos],
                            "error": res.error[pos], "fit_error": res.fit_error[pos],
                            "bootstrap": res.bootstrap[pos],
                            "systematic": res.systematic[pos],
                            "systematic_estimated": bool(np.isfinite(res.systematic[pos])),
                            "offset": res.offset[pos],
                            "reference": pos == res.reference, "crossover": res.alternatives["crossover"][pos],
                            "half_plateau": res.alternatives["half_plateau"][pos],
                            "z": sub["z"].mean(), "delta_z": sub["delta_z"].mean(),
                            "n_packings": len(sub), "spectrum": kinds[k],
                            # the correlations between the states of one collapse, for fits
                            # across them (fricjam.analysis.claims)
                            "collapse": f"{n}/{'frictionless' if mu == '0' else 'frictional'}",
                            "collapse_index": pos,
                            "log_covariance": [float(v) for v in res.log_covariance[pos]]})
    return om_rows, left_out, values


def _fit(fn, *args):
    try:
        return fn(*args).summary()
    except (ValueError, RuntimeError) as e:
        return {"error": str(e)}


def _fits(table, omega_table, study):
    """The claims of :mod:`fricjam.analysis.claims` with their default windows, and omega* vs p per mu
    (drawn in Fig. 3a)."""
    from ..analysis.claims import fit_claims
    from ..analysis.fits import fit_power_law

    out = fit_claims(table, omega_table)
    out["generalized_line"] = _generalized_line(table, omega_table, study)
    out["omega_star_vs_p"] = {}
    largest = int(table["n"].max())
    for mu in study["mu"]:
        if len(omega_table):
            w = omega_table[(omega_table["mu"] == mu) & (omega_table["n"] == largest)]
            out["omega_star_vs_p"][mu] = _fit(fit_power_law, w["pressure_target"].values,
                                              w["omega_star"].values, _errors(w))
    return out


def _generalized_line(table, omega_table, study):
    """The seed paper's claims with Delta z measured from the generalized isostaticity line,
    z - 3 - n_m (n_m on the cap to 1e-6), for a study whose fully mobilized contacts slip or are
    held (Henkes, van Hecke & van Saarloos, EPL 90, 14003 (2010): omega* ~ z - z_iso^m); None
    for the stick treatment, whose isostatic reference stays z = 3."""
    from ..analysis.claims import fit_claims

    if _mobilized(study) == "stick" or "n_m_cap" not in table:
        return None
    moved = table.copy()
    # z - 4 at mu = 0 as before; rows without the count (tasks of fricjam before it) have no
    # distance and are left out
    moved["delta_z"] = line_distance(moved, _mobilized(study))
    return fit_claims(moved, omega_table)


def _mobilized(study):
    """The study's treatment of fully mobilized contacts."""
    return study.get("analysis", {}).get("mobilized", "stick")


def _errors(w):
    """Errors of omega* for fits across states (:func:`fricjam.analysis.claims.omega_fit_errors`);
    5% where none could be estimated (one packing per state)."""
    from ..analysis.claims import omega_fit_errors

    e = omega_fit_errors(w)
    return np.where(np.isfinite(e) & (e > 0), e, 0.05 * w["omega_star"].values)


def load_results(root):
    """Read a collected study (after :func:`collect` or ``fricjam study collect``)."""
    import pandas as pd
    import xarray as xr

    root = Path(root)
    need = ["study.json", "results.parquet", "omega_star.parquet", "dos.nc", "fits.json"]
    missing = [n for n in need if not (root / n).exists()]
    if missing:
        raise FileNotFoundError(f"{str(root)!r} is missing {missing}: run 'fricjam study collect "
                                f"{root}' first")
    with xr.open_dataset(root / "dos.nc", engine="h5netcdf") as ds:
        dataset = ds.load()
    study = json.loads((root / "study.json").read_text())
    rows = pd.read_parquet(root / "results.parquet")
    if "preparation" not in rows:  # collected before the preparation axis
        rows["preparation"] = "default"
    return StudyResults(table=reference_rows(rows, study), dos=dataset,
                        omega_star=pd.read_parquet(root / "omega_star.parquet"),
                        fits=json.loads((root / "fits.json").read_text()),
                        study=study, root=root, rows=rows)
