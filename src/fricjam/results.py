"""Collect a study into a results table, a DOS dataset, omega* and the scaling fits.

:func:`collect` reads the completed tasks of a study directory and writes, atomically:

* ``results.parquet``: one row per packing (mu, p target and achieved, phi, z, z with rattlers,
  rattler and mobilized fractions, Delta z, K, G and their affine values, convergence numbers,
  runtime, status);
* ``dos.nc`` (netCDF, xarray): per state (mu, p), the pooled DOS on bins of width 0.05 in
  omega / p^(1/6), the integrated DOS on a log grid, omega* with its errors and the window scan;
* ``omega_star.parquet``: omega* per state, from one collapse along the diagonal per family
  (frictionless mu = 0, two dof per grain; and all frictional states, mu = 0+ included), each
  family with its own absolute-scale convention (a free vertical offset is nearly degenerate with
  the shift, so it is not used); states that do not resolve their window are left out, with the
  reason, in ``fits.json``;
* ``fits.json``: per mu, z = z_J + A p^beta and omega* = A p^beta; across states omega* vs Delta z
  and G/K vs Delta z (frictional, mu = 0+ included, with Delta z = z - 3) and the frictionless
  omega* vs p and vs z - 4; K / p^(1/3).

:func:`load_results` reads them back as a :class:`StudyResults`.
"""

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

BIN_WIDTH = 0.05
IDOS_GRID = np.geomspace(1e-3, 20.0, 400)
OVERLAPS = np.geomspace(1.5, 8.0, 10)
_OMEGA_COLUMNS = ["mu", "pressure_target", "family", "omega_star", "error", "fit_error", "bootstrap",
                  "systematic", "offset", "reference", "crossover", "half_plateau", "z", "delta_z",
                  "n_packings"]


@dataclass
class StudyResults:
    """The collected results of a study (all read from its directory)."""

    table: object  # pandas.DataFrame
    dos: object  # xarray.Dataset
    omega_star: object  # pandas.DataFrame
    fits: dict
    study: dict
    root: Path


def _states(study, table):
    """(mu label, p target) of the states, in study order, with their ok task ids."""
    out = []
    for mu in study["mu"]:
        for p in study["pressure"]:
            rows = table[(table["mu"] == mu) & (table["pressure_target"] == p) & (table["status"] == "ok")]
            out.append((mu, p, list(rows["task"])))
    return out


def collect(root):
    """Collect the study in ``root`` (see the module docstring); returns :class:`StudyResults`."""
    import pandas as pd
    import xarray as xr

    from .dos import density_of_states
    from .io import atomic_write, load_modes
    from .collapse import Spectrum, UnresolvedStateError, omega_star, window_scan

    root = Path(root)
    spec = root / "study.json"
    if not spec.exists():
        raise FileNotFoundError(f"{str(root)!r} is not a study directory (no study.json)")
    from .study import read_summary, validate_study

    study = json.loads(spec.read_text())
    rows = [r for r in (read_summary(root, t) for t in validate_study(study).tasks()) if r]
    if not rows:
        raise ValueError(f"{str(root)!r} has no completed tasks: run the study first")
    table = pd.DataFrame(rows)
    for col in ("z", "z_all", "K", "G", "delta_z"):
        if col not in table:
            table[col] = np.nan
    order = {m: k for k, m in enumerate(study["mu"])}
    table = table.sort_values(["mu", "pressure_target", "realization"],
                              key=lambda c: c.map(order) if c.name == "mu" else c).reset_index(drop=True)
    table["G/K"] = table["G"] / table["K"]

    states = _states(study, table)
    mus, ps = study["mu"], study["pressure"]
    spectra, keys = [], []
    dos_dims = (len(mus), len(ps))
    top = 0.0
    pooled, early = {}, []
    for mu, p, tasks in states:
        if not tasks:
            continue
        modes = [m for t in tasks for m in load_modes(root / "tasks" / t / "modes.h5")]
        d = density_of_states(modes)
        pooled[mu, p] = d
        top = max(top, float(d.range_top))
        try:
            spectra.append(Spectrum.from_dos(d, f"mu={mu}, p={p:g}"))
            keys.append((mu, p))
        except UnresolvedStateError as e:
            early.append({"mu": mu, "pressure_target": p, "reason": str(e)})
    edges = BIN_WIDTH * np.arange(int(math.ceil(top / BIN_WIDTH)) + 2)
    dos = np.full(dos_dims + (len(edges) - 1,), np.nan)
    idos = np.full(dos_dims + (len(IDOS_GRID),), np.nan)
    n_pk = np.zeros(dos_dims, dtype=int)
    for (mu, p), d in pooled.items():
        i, j = mus.index(mu), ps.index(p)
        dos[i, j] = d.histogram(bins=edges)[1]
        idos[i, j] = d.integrated(IDOS_GRID)
        n_pk[i, j] = d.n_packings
    # omega*: one collapse per family (frictionless mu = 0 with 2 dof per grain; all frictional
    # states, mu = 0+ included), dropping the states that do not resolve their window
    w_star = np.full(dos_dims, np.nan)
    w_err = np.full(dos_dims, np.nan)
    scan = np.full(dos_dims + (len(OVERLAPS),), np.nan)
    left_out, om_rows = list(early), []
    families = [[k for k, key in enumerate(keys) if key[0] == "0"],
                [k for k, key in enumerate(keys) if key[0] != "0"]]
    for family in families:
        live = list(family)
        res = None
        while len(live) >= 2:
            try:
                res = omega_star([spectra[k] for k in live])
                break
            except UnresolvedStateError as e:
                k = next(k for k in live if spectra[k].label == e.label)
                left_out.append({"mu": keys[k][0], "pressure_target": keys[k][1], "reason": str(e)})
                live.remove(k)
        if res is None:
            left_out.extend({"mu": keys[k][0], "pressure_target": keys[k][1],
                             "reason": "fewer than two resolved states to collapse"} for k in live)
            continue
        _, sc = window_scan([spectra[k] for k in live], OVERLAPS, reference=res.reference)
        for pos, k in enumerate(live):
            mu, p = keys[k]
            i, j = mus.index(mu), ps.index(p)
            w_star[i, j], w_err[i, j] = res.omega_star[pos], res.error[pos]
            scan[i, j] = sc[pos]
            sub = table[(table["mu"] == mu) & (table["pressure_target"] == p) & (table["status"] == "ok")]
            om_rows.append({"mu": mu, "pressure_target": p, "family": "frictionless" if mu == "0"
                            else "frictional", "omega_star": res.omega_star[pos],
                            "error": res.error[pos], "fit_error": res.fit_error[pos],
                            "bootstrap": res.bootstrap[pos],
                            "systematic": res.systematic[pos], "offset": res.offset[pos],
                            "reference": pos == res.reference, "crossover": res.alternatives["crossover"][pos],
                            "half_plateau": res.alternatives["half_plateau"][pos],
                            "z": sub["z"].mean(), "delta_z": sub["delta_z"].mean(),
                            "n_packings": len(sub)})
    omega_table = pd.DataFrame(om_rows, columns=list(om_rows[0]) if om_rows else _OMEGA_COLUMNS)
    coords = {"mu": list(mus), "pressure": list(ps)}
    ds = xr.Dataset(
        {"dos": (("mu", "pressure", "omega"), dos), "idos": (("mu", "pressure", "omega_grid"), idos),
         "n_packings": (("mu", "pressure"), n_pk), "omega_star": (("mu", "pressure"), w_star),
         "omega_star_error": (("mu", "pressure"), w_err),
         "omega_star_scan": (("mu", "pressure", "overlap"), scan)},
        coords={**coords, "omega": 0.5 * (edges[1:] + edges[:-1]), "omega_grid": IDOS_GRID,
                "overlap": OVERLAPS},
        attrs={"study": json.dumps(study), "frequency_units": "omega / p^(1/6), t0 = <D> sqrt(rho/E_eff)",
               "normalization": "3N'-2 modes per packing (2N'-2 at mu = 0)",
               "omega_star_window": "1 < omega/omega* < 3",
               "left_out": json.dumps(left_out)})
    fits = _fits(table, omega_table, study)
    fits["left_out"] = left_out
    with atomic_write(root / "results.parquet") as tmp:
        table.to_parquet(tmp, index=False)
    with atomic_write(root / "omega_star.parquet") as tmp:
        omega_table.to_parquet(tmp, index=False)
    with atomic_write(root / "dos.nc") as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")
    with atomic_write(root / "fits.json") as tmp:
        tmp.write_text(json.dumps(fits, indent=1))
    return load_results(root)


def _fit(fn, *args):
    try:
        return fn(*args).summary()
    except (ValueError, RuntimeError) as e:
        return {"error": str(e)}


def _fits(table, omega_table, study):
    from .fits import fit_offset_power_law, fit_power_law

    ok = table[table["status"] == "ok"]
    out = {"z": {}, "omega_star_vs_p": {}}
    for mu in study["mu"]:
        sub = ok[ok["mu"] == mu].groupby("pressure_target")["z"]
        mean, err = sub.mean(), sub.sem()
        err = err.fillna(0.0).clip(lower=1e-3)  # one realization: a floor of 1e-3 in z
        out["z"][mu] = _fit(fit_offset_power_law, mean.index.values, mean.values, err.values)
        if len(omega_table):
            w = omega_table[omega_table["mu"] == mu]
            out["omega_star_vs_p"][mu] = _fit(fit_power_law, w["pressure_target"].values,
                                              w["omega_star"].values, _errors(w))
    if len(omega_table):
        fr = omega_table[omega_table["mu"] != "0"]
        out["omega_star_vs_delta_z"] = _fit(fit_power_law, fr["delta_z"].values,
                                            fr["omega_star"].values, _errors(fr))
        f0 = omega_table[omega_table["mu"] == "0"]
        out["frictionless_omega_star_vs_p"] = out["omega_star_vs_p"].get("0", {"error": "no mu = 0"})
        out["frictionless_omega_star_vs_z4"] = _fit(fit_power_law, f0["delta_z"].values,
                                                    f0["omega_star"].values, _errors(f0))
    g = ok.groupby(["mu", "pressure_target"])[["G/K", "delta_z", "K", "pressure"]].mean().reset_index()
    fr = g[(g["mu"] != "0") & (g["G/K"] > 0)]
    out["G/K_vs_delta_z"] = _fit(fit_power_law, fr["delta_z"].values, fr["G/K"].values)
    kp = ok["K"] / ok["pressure"] ** (1 / 3)
    out["K/p^(1/3)"] = {"mean": float(kp.mean()), "std": float(kp.std()), "n": int(kp.count())}
    return out


def _errors(w):
    """Errors of omega* for fits across states: the ratio errors (without the scale noise common
    to all states); 5% where none could be estimated (one packing per state)."""
    e = w["fit_error"].values.astype(float)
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
    return StudyResults(table=pd.read_parquet(root / "results.parquet"), dos=dataset,
                        omega_star=pd.read_parquet(root / "omega_star.parquet"),
                        fits=json.loads((root / "fits.json").read_text()),
                        study=json.loads((root / "study.json").read_text()), root=root)
