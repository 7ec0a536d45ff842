"""``fricjam study run|status|collect``, ``fit``, ``figures`` and ``report``."""

import sys
import time
from pathlib import Path

from .common import print_json


def cmd_study_run(args):
    from ..studies.executors import DaskExecutor, LocalExecutor
    from ..studies.study import PRESETS, load_study, run_study, share_packings

    if (args.config is None) == (args.preset is None):
        raise ValueError(f"give a study file or --preset ({', '.join(PRESETS)}), not both or "
                         "neither")
    study = load_study(args.config or args.preset)
    root = Path(args.out or study.name)
    if args.packings:
        share_packings(root, args.packings)
    executor = DaskExecutor(args.scheduler) if args.scheduler else LocalExecutor(args.workers)
    total = len(study.tasks())
    print(f"study '{study.name}': {total} tasks in {root}/ on "
          f"{'Dask at ' + args.scheduler if args.scheduler else f'{executor.workers} local workers'}",
          file=sys.stderr)
    t0 = time.perf_counter()
    ran = run_study(study, root, executor, progress=not args.quiet)
    wall = time.perf_counter() - t0
    from ..studies.study import status

    failed = [f for f in status(root)["failures"] if f["status"] == "error"]
    out = {"study": study.name, "root": str(root), "tasks": total, "ran": ran, "wall": wall,
           "failed": len(failed)}
    if failed and len(failed) == total:
        print(f"all {total} tasks failed; see 'fricjam study status {root}'", file=sys.stderr)
        return 5
    if not args.no_report:
        from ..studies.results import collect
        from ..viz.report import write_report

        res = collect(root)
        out["report"] = str(write_report(res))  # it draws the figures
    if args.json:
        print_json(out)
    else:
        print(f"{ran} of {total} tasks run in {wall:.1f} s" +
              (f"; report: {out['report']}" if "report" in out else ""))
    if failed:
        print(f"{len(failed)} of {total} tasks failed (an error, not a packing that did not "
              f"converge); see why with 'fricjam study status {root}', and run the study again "
              "to retry them", file=sys.stderr)
        return 5
    return 0


def cmd_fit(args):
    from ..analysis.claims import fit_claims, summary, z_summary
    from ..studies.results import load_results

    res = load_results(args.root)
    fits = fit_claims(res.table, res.omega_star, args.delta_z_max, args.p_min, args.p_max)
    # what the collection found beside the fits: the states the omega* collapse could not
    # resolve, and the KPM omega* against the exact one where both were computed
    fits["left_out"] = res.fits.get("left_out", [])
    fits["kpm_check"] = res.fits.get("kpm_check", [])
    fits["isostaticity"] = res.fits.get("isostaticity")
    fits["generalized_line"] = res.fits.get("generalized_line")
    fits["spectrum_near_line"] = res.fits.get("spectrum_near_line")
    if args.json:
        print_json(fits, indent=1)
        return 0
    print(f"N = {fits['n_system']}: the asymptotic answer of each claim (the pure windowed fit "
          "beside it)")
    _columns(["claim", "window", "result", "claimed", "verdict", "pure fit", "prefers"],
             [[r["key"], r["window"], r["result"], r["claimed"], r["verdict"], r["pure"],
               r["prefers"]] for r in summary(fits)])
    print()
    _columns(["mu", "z_J (beta = 1/3)", "z_J and beta free", "z_iso fixed", "prefers"],
             [[r["mu"], r["z_J"], r["free"], r["iso"], r["prefers"]] for r in z_summary(fits)])
    for key, t in (fits.get("finite_size") or {}).items():
        sizes = ", ".join(f"N={r['n']}: {r['exponent']:.3f}" if r["exponent"] is not None
                          else f"N={r['n']}: -" for r in t["sizes"])
        trend = ("" if t["slope_ln_n"] is None else
                 f"; d s / d ln N = {t['slope_ln_n']:.3f} +- {t['slope_error']:.3f} ({t['trend']})")
        print(f"finite size, {key}: {sizes}{trend}")
    if fits["isostaticity"]:
        _print_isostaticity(fits["isostaticity"])
    if fits["generalized_line"]:
        print("\nthe claims with Delta z = z - 3 - n_m (the generalized isostaticity line)")
        _columns(["claim", "window", "result", "claimed", "verdict"],
                 [[r["key"], r["window"], r["result"], r["claimed"], r["verdict"]]
                  for r in summary(fits["generalized_line"])])
    if fits["spectrum_near_line"] and fits["spectrum_near_line"]["states"]:
        _print_spectrum_near_line(fits["spectrum_near_line"])
    return 0


def _print_spectrum_near_line(near):
    """The plateau and the mu -> 0 limit (Henkes et al. 2010) of ``fricjam fit``."""
    from ..analysis.claims import pm

    rules, pl, lim = near["rules"], near["plateau"], near["mu_zero_limit"]
    print(f"\nthe spectrum near the line (fully mobilized contacts: {near['mobilized']}); "
          f"R = DOS below {rules['omega_low']:g} over DOS from there to {rules['plateau_band']:g} "
          "(omega / p^(1/6))")
    _columns(["N", "mu", "p", "packings", "d", "R", "omega*"],
             [[s["n"], s["mu"], f"{s['pressure_target']:g}", s["packings"],
               pm(s["distance"], s["distance_error"], 4), pm(s["plateau"], s["plateau_error"], 3),
               pm(s["omega_star"], s["omega_star_error"], 3)] for s in near["states"]])
    if pl["R0"] is not None:
        print(f"plateau: R = R0 + b d over {pl['states']} states: R0 = {pm(pl['R0'], pl['R0_error'], 3)}"
              f" (a plateau: >= {pl['level']:g}), b = {pm(pl['b'], pl['b_error'], 3)} "
              f"(trend {pl['trend']}): {pl['verdict']}")
    if lim["comparisons"]:
        print(f"mu -> 0: mu = {lim['mu']} against mu = 0, claim {lim['claim']}: {lim['verdict']}")
        _columns(["p", "quantity", "mu = " + lim["mu"], "mu = 0", "difference", "outcome"],
                 [[f"{c['pressure_target']:g}", c["quantity"], pm(c["value"], None, 4),
                   pm(c["frictionless"], None, 4), pm(c["difference"], c["error"], 4), c["outcome"]]
                  for c in lim["comparisons"]])


def _print_isostaticity(iso):
    """The generalized isostaticity tables of ``fricjam fit``."""
    from ..analysis.claims import pm

    print("\ngeneralized isostaticity: d = z - 3 - n_m per state (n_m on the cap, tolerance 1e-6)")
    _columns(["preparation", "N", "mu", "p", "packings", "z", "n_m", "d", "spread"],
             [[s["preparation"], s["n"], s["mu"], f"{s['pressure_target']:g}", s["packings"],
               pm(s["z"], s["z_error"], 4), pm(s["n_m"], s["n_m_error"], 4),
               pm(s["distance"], s["distance_error"], 4), pm(s["spread"], None)]
              for s in iso["states"]])
    print(f"\n{iso['rules']['form']} for p <= {iso['rules']['p_max']:g}: d0 -> 0 for gentle "
          "packings (approach), d0 > 0 for the others (away)")
    _columns(["preparation", "N", "mu", "claim", "d0", "chi2/dof", "verdict"],
             [[f["preparation"], f["n"], f["mu"], f["claim"],
               "-" if f["fit"]["d0"] is None else pm(f["fit"]["d0"], f["fit"]["d0_error"], 4),
               "-" if f["fit"]["chi2_dof"] is None else f"{f['fit']['chi2_dof']:.2f}",
               f["verdict"]] for f in iso["fits"]])
    if iso["mobilized"]:
        print("\nmore mobilized contacts when gentle (n_m at the lowest common pressure)")
        _columns(["against", "N", "mu", "p", "gentle n_m", "n_m", "difference", "verdict"],
                 [[m["preparation"], m["n"], m["mu"], f"{m['pressure_target']:g}",
                   f"{m['gentle_n_m']:.4f}", f"{m['n_m']:.4f}", pm(m["difference"], m["error"], 4),
                   m["verdict"]] for m in iso["mobilized"]])


def _columns(head, rows):
    """Print a text table, each column as wide as its widest cell."""
    width = [max(len(str(c)) for c in col) for col in zip(head, *rows)]
    for row in [head] + rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(row, width)).rstrip())


def cmd_study_status(args):
    from ..studies.study import status

    s = status(args.root)
    if args.json:
        print_json(s)
        return 0
    print(f"study '{s['study']}': {s['tasks']} tasks")
    print(f"{'mu':>6} {'p':>9} {'done':>5} {'pending':>8} {'failed':>7}")
    for r in s["states"]:
        print(f"{r['mu']:>6} {r['pressure']:9.3g} {r['done']:5d} {r['pending']:8d} {r['failed']:7d}")
    for f in s["failures"]:
        print(f"FAILED mu={f['mu']} p={f['pressure']:g} realization {f['realization']}: "
              f"{f['status']}: {f['reason']}")
    return 0


def cmd_study_collect(args):
    from ..studies.results import collect

    res = collect(args.root)
    out = {"root": str(res.root), "packings": len(res.table), "states": len(res.omega_star),
           "files": ["results.parquet", "omega_star.parquet", "dos.nc", "fits.json"],
           "fits": res.fits}
    if args.json:
        print_json(out)
    else:
        print(f"collected {out['packings']} packings, omega* of {out['states']} states into "
              f"{res.root}/ ({', '.join(out['files'])})")
    return 0


def cmd_figures(args):
    from ..viz.figures import make_figures

    paths = make_figures(args.root, args.out)
    print(f"wrote {len(paths)} files to {paths[0].parent}/")
    return 0


def cmd_report(args):
    from ..viz.report import write_report

    print(f"wrote {write_report(args.root, args.out)}")
    return 0
