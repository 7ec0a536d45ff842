"""``fricjam study run|status|collect``, ``fit``, ``figures`` and ``report``."""

import json
import sys
import time
from pathlib import Path


def cmd_study_run(args):
    from ..studies.executors import DaskExecutor, LocalExecutor
    from ..studies.study import load_study, run_study

    if (args.config is None) == (args.preset is None):
        raise ValueError("give a study file or --preset (quick, paper), not both or neither")
    study = load_study(args.config or args.preset)
    root = Path(args.out or study.name)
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
        json.dump(out, sys.stdout, indent=2)
        print()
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
    from ..analysis.claims import CLAIMS, fit_claims
    from ..studies.results import load_results

    res = load_results(args.root)
    fits = fit_claims(res.table, res.omega_star, args.delta_z_max, args.p_min, args.p_max)
    keys = ["exponent", "exponent_error", "prefactor", "prefactor_error", "chi2", "dof", "n",
            "window", "verdict", "left_out", "full_range", "expected"]
    zkeys = ["z_J", "z_J_error", "beta", "beta_error", "beta_fixed", "chi2", "dof", "n", "window",
             "left_out"]
    out = {c.key: {k: fits[c.key].get(k) for k in keys} for c in CLAIMS}
    out["z"] = {mu: {k: v.get(k) for k in zkeys} for mu, v in fits["z"].items()}
    out["z_beta_free"] = {mu: {k: v.get(k) for k in zkeys + ["verdict"]}
                          for mu, v in fits["z_beta_free"].items()}
    out["n_system"] = fits.get("n_system")
    if "by_n" in fits:
        out["by_n"] = {n: {c.key: {k: f[c.key].get(k) for k in keys[:9]} for c in CLAIMS}
                       for n, f in fits["by_n"].items()}
    if args.json:
        json.dump(out, sys.stdout, indent=2)
        print()
        return 0
    print(f"{'claim':<32} {'window':<22} {'exponent':>17} {'claimed':>8} {'chi2/dof':>9} "
          f"{'states':>6}  verdict")
    for c in CLAIMS:
        f = out[c.key]
        e = "-" if f["exponent"] is None else f"{f['exponent']:.3f} +- {f['exponent_error']:.3f}"
        chi = f"{f['chi2'] / f['dof']:.2f}" if f.get("dof") else "-"
        print(f"{c.key:<32} {fits[c.key]['window_text']:<22} {e:>17} {c.expected:>8.3g} "
              f"{chi:>9} {f['n']:>6}  {f['verdict']}")
    for mu, f in out["z"].items():
        g = out["z_beta_free"][mu]
        zj = "-" if f["z_J"] is None else f"{f['z_J']:.4f} +- {f['z_J_error']:.4f}"
        beta = "-" if g["beta"] is None else f"{g['beta']:.3f} +- {g['beta_error']:.3f}"
        print(f"z, mu={mu:<6} z_J (beta=1/3) {zj:<20} beta free: {beta:<16} {g['verdict']}")
    return 0


def cmd_study_status(args):
    from ..studies.study import status

    s = status(args.root)
    if args.json:
        json.dump(s, sys.stdout, indent=2)
        print()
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
        json.dump(out, sys.stdout, indent=2, default=str)
        print()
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
