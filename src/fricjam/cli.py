"""Command-line interface: ``fricjam pack``, ``info``, ``modes``, ``dos``, ``moduli``, ``strain``,
``omega-star``, ``study run|status|collect``, ``figures``, ``report``, ``export``, ``import``.

Exit codes: 0 success; 2 bad input (nothing written); 3 a packing did not converge (it is still
written, flagged ``converged = False``); 4 the result is not defined or not valid (``moduli``: a
network with floppy modes; ``strain``: contacts changed or slid during the experiment;
``omega-star``: a state does not resolve its window); 5 some study tasks failed (an error; see
``study status``).
"""

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from ._version import __version__


def _mu(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"mu must be a number >= 0 or 'inf', got {text!r}") from None
    if math.isnan(v) or v < 0:
        raise argparse.ArgumentTypeError(f"mu must be a number >= 0 or 'inf', got {text!r}")
    return v


def _positive(kind, name):
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a positive {kind.__name__}, got {text!r}") from None
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"{name} must be a positive {kind.__name__}, got {text!r}")
        return v
    return parse


def _scale(text):
    if text in ("crossover", "half-plateau"):
        return text
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"scale must be crossover, half-plateau or a positive "
                                         f"number, got {text!r}")
    return v


def packing_filename(n, mu, pressure, seed):
    """Canonical file name of a packing, e.g. ``n1000_mu0.5_p0.0001_s0.h5``."""
    return f"n{n}_mu{'inf' if math.isinf(mu) else format(mu, 'g')}_p{pressure:g}_s{seed}.h5"


class Progress:
    """The preparation's progress (stage, steps, p / p_target, force residual) as a tqdm status:
    live on a terminal, a line every few seconds in a log."""

    def __init__(self, stream=sys.stderr, every=5.0, label=""):
        from tqdm import tqdm

        tty = hasattr(stream, "isatty") and stream.isatty()
        self.bar = tqdm(file=stream, unit="step", unit_scale=True, desc=label.strip() or None,
                        mininterval=0.2 if tty else every, dynamic_ncols=True)

    def __call__(self, stage, steps, pressure, p_target, residual):
        self.bar.set_postfix_str(f"{stage} p/p_target {pressure / p_target:.4f} "
                                 f"max|F|/(p<D>) {residual:.2e}", refresh=False)
        self.bar.update(steps - self.bar.n)

    def done(self):
        self.bar.close()


def _cmd_pack(args):
    from .core.contact import ContactLaw
    from .dem import checkpoint
    from .dem.engine import NonFiniteError, check_threads
    from .dem.prepare import prepare
    from .dem.settings import Protocol, Tolerances, validate

    law = ContactLaw(mu=args.mu, tangential=args.tangential, lever_arm=args.lever_arm)
    protocol = Protocol(distribution=args.distribution, shape=args.shape, relax=args.relax,
                        max_steps=args.max_steps, recipe=args.protocol)
    tol = Tolerances()
    validate(args.n, args.mu, args.pressure, args.seed, protocol, tol, law)
    if args.protocol != "fricjam-2" or args.trajectory:
        args.no_checkpoint = True  # checkpoints are protocol 2's, and lose a trajectory's frames
    traj = [None] * len(args.pressure)
    if args.trajectory:
        from .dem.trajectory import check_trajectory

        base = check_trajectory(args.trajectory, args.every)[0]
        traj = [base] if len(args.pressure) == 1 else [
            base.with_name(f"{base.stem}_{Path(packing_filename(args.n, args.mu, p, args.seed)).stem}.gsd")
            for p in args.pressure]
    if args.threads is not None:
        check_threads(args.threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    progress = None if args.quiet else Progress(label=f"n={args.n} mu={args.mu:g} ")
    t0 = time.perf_counter()
    common = dict(law=law, protocol=protocol, tolerances=tol, progress=progress,
                  threads=args.threads)
    try:
        if args.ladder:  # one trajectory: no checkpoints
            packings = prepare(args.n, args.mu, list(args.pressure), args.seed, ladder=True,
                               trajectory=traj if args.trajectory else None,
                               frame_every=args.every, **common)
        else:
            packings = []
            for p, tr in zip(args.pressure, traj):
                path = out / packing_filename(args.n, args.mu, p, args.seed)
                ckpt = None if args.no_checkpoint else path.with_name(path.name + ".checkpoint")
                if ckpt is not None and ckpt.exists() and not args.quiet:
                    print(f"resuming {path.name} from its checkpoint at step "
                          f"{checkpoint.steps_done(ckpt):,d}", file=sys.stderr)
                packings.append(prepare(args.n, args.mu, p, args.seed, checkpoint=ckpt,
                                        checkpoint_every=args.checkpoint_every, trajectory=tr,
                                        frame_every=args.every, **common))
    except NonFiniteError as e:
        if progress is not None:
            progress.done()
        print(f"fricjam pack: {e}; nothing written", file=sys.stderr)
        return 3
    if progress is not None:
        progress.done()
    rows = []
    for pk in packings:
        path = pk.save(out / packing_filename(args.n, args.mu, pk.pressure_target, args.seed))
        s = pk.summary()
        s["file"] = str(path)
        if args.trajectory:
            s["trajectory"] = str(traj[list(args.pressure).index(pk.pressure_target)])
        rows.append(s)
        if not args.json:
            c = pk.convergence
            print(f"{path}: p={pk.pressure:.6g} (target {pk.pressure_target:g}) phi={pk.phi:.4f} "
                  f"z_all={pk.z_all:.3f} rattlers={c.rattlers} "
                  f"{'converged' if c.converged else 'NOT CONVERGED: ' + c.reason} "
                  f"[|F|res={c.force_residual:.1e} |tau|res={c.torque_residual:.1e} "
                  f"steps={c.steps} wall={c.wall:.1f}s]")
    if args.json:
        json.dump({"packings": rows, "wall": time.perf_counter() - t0}, sys.stdout, indent=2)
        print()
    return 0 if all(pk.converged for pk in packings) else 3


def _stage_table(stages):
    """Lines summarizing a preparation's stage records: steps and wall time per kind of stage,
    then every stage in order."""
    kinds = {}
    for st in stages:
        k = kinds.setdefault(st["stage"], [0, 0, 0.0])
        k[0] += 1
        k[1] += st["steps"]
        k[2] += st["wall"]
    total = sum(v[1] for v in kinds.values()) or 1
    lines = ["  stages: " + "  ".join(f"{name} x{n} {steps:,d} steps ({100 * steps / total:.0f}%, "
                                      f"{wall:.2f} s)" for name, (n, steps, wall) in kinds.items())]
    for k, st in enumerate(stages):
        p = "-" if st["p_ratio"] is None else f"{st['p_ratio']:.4g}"
        note = f"  {st['note']}" if st["note"] else ""
        lines.append(f"    {k:>3} {st['stage']:<8} {st['steps']:>9,d} steps {st['wall']:8.2f} s  "
                     f"p/p_t {p}{note}")
    return lines


def _cmd_info(args):
    from .core.network import sensitivity
    from .core.packing import load_packing

    rows = []
    for f in args.files:
        pk = load_packing(f)
        s = pk.summary()
        s["file"] = str(f)
        s["sensitivity"] = sensitivity(pk)
        rows.append(s)
    if args.json:
        json.dump(rows if len(rows) > 1 else rows[0], sys.stdout, indent=2)
        print()
        return 0
    for s in rows:
        c = s["convergence"]
        print(f"{s['file']}")
        print(f"  N={s['n']}  mu={s['mu']}  shape={s['shape']}  seed={s['seed']}  fricjam {s['version']}")
        print(f"  p={s['pressure']:.6g} (target {s['pressure_target']:g})  phi={s['phi']:.5f}  "
              f"contacts={s['contacts']}  z={s['z']:.4f}  z_all={s['z_all']:.4f}  "
              f"rattlers={s['rattlers']}  mobilized={s['mobilized_fraction']:.3f}  "
              f"dz={s['delta_z']:.4f}")
        print(f"  converged={s['converged']} ({c['reason']}): |p/p_t-1|={c['pressure_error']:.1e}  "
              f"force={c['force_residual']:.1e}  torque={c['torque_residual']:.1e}  "
              f"kinetic={c['kinetic']:.1e}  steps={c['steps']}  wall={c['wall']:.2f}s  "
              f"corrections={c['corrections']}  recoveries={c.get('recoveries', 0)}")
        if c.get("stages"):
            print("\n".join(_stage_table(c["stages"])))
        sens = s["sensitivity"]
        print("  z(f_tol): " + "  ".join(f"{t:g}:{z:.4f}" for t, z in sens["z"]) +
              "   n_m(mobilized_tol): " + "  ".join(f"{t:g}:{v:.4f}" for t, v in sens["n_m"]))
    return 0


def _load_inputs(files, args):
    """Read packing and modes files, checking everything before any computation.

    Returns a list of (path, Packing or None, list of Modes or None).
    """
    from .analysis.dynamical import check_converged, check_options
    from .core.packing import FORMAT, load_packing
    from .core.store import file_format
    from .io.hdf5 import MODES_FORMAT, load_modes

    check_options(args.variant, args.friction, args.mobilized)
    inputs = []
    for f in files:
        kind = file_format(f)
        if kind == FORMAT:
            pk = load_packing(f)
            check_converged(pk, args.allow_unconverged)
            inputs.append((f, pk, None))
        elif kind == MODES_FORMAT and getattr(args, "accept_modes", False):
            inputs.append((f, None, load_modes(f)))
        else:
            raise ValueError(f"{f!r} is not a fricjam packing{' or modes' if getattr(args, 'accept_modes', False) else ''} file")
    return inputs


def _compute_modes(inputs, args):
    """Modes of every input, with a log line per packing on stderr."""
    from .analysis.modes import vibrational_modes

    todo = sum(pk is not None for _, pk, _ in inputs)
    out, done = [], 0
    for f, pk, modes in inputs:
        if pk is None:
            out.extend(modes)
            continue
        done += 1
        t0 = time.perf_counter()
        scale = pk.pressure ** (1 / 6)  # the options are in omega / p^(1/6)
        m = vibrational_modes(
            pk, args.variant, args.friction, args.mobilized, k=args.k, vectors=args.vectors,
            method=args.method, allow_unconverged=args.allow_unconverged, source=str(f),
            omega_max=None if args.omega_max is None else args.omega_max * scale,
            n_moments=args.moments, n_vectors=args.kpm_vectors,
            resolution=None if args.resolution is None else args.resolution * scale)
        if not args.quiet:
            print(f"[modes {done}/{todo}] {f}: {m.n_dof} dof, {m.method}, in "
                  f"{time.perf_counter() - t0:.1f} s", file=sys.stderr)
        out.append(m)
    return out


def _num(value):
    return "-" if value is None else f"{value:.4g}"


def _cmd_modes(args):
    from .core.store import check_output_dir
    from .io.hdf5 import save_modes

    inputs = _load_inputs(args.files, args)
    if args.out:
        check_output_dir(args.out)
    modes = _compute_modes(inputs, args)
    if args.out:
        save_modes(modes, args.out)
    rows = [m.summary() for m in modes]
    if args.json:
        json.dump({"modes": rows, "file": args.out}, sys.stdout, indent=2)
        print()
        return 0
    for s in rows:
        net = s["network"]
        head = (f"{s['source']}: mu={s['mu']} p={s['pressure']:.4g} N'={net['grains']} "
                f"z={net['z']:.4f} dz={net['delta_z']:.4f} n_dof={s['n_dof']} {s['method']}")
        if s["method"] == "kpm":
            print(f"{head} moments={s['moments']} vectors={s['vectors']} "
                  f"lambda in [{s['bounds'][0]:.3g}, {s['bounds'][1]:.4g}]")
            continue
        print(f"{head} modes={s['modes']} zero={s['zero_modes']} negative={s['negative_modes']} "
              f"omega=[{_num(s['omega_min'])}, {_num(s['omega_max'])}] "
              f"exact below {_num(s['omega_exact_max'])} max|Im|/|lam|={s['max_imag_ratio']:.1e}")
    if args.out:
        print(f"wrote {args.out}")
    return 0


def _cmd_dos(args):
    from .analysis.dos import density_of_states
    from .core.store import check_output_dir
    from .viz.plotting import plot_dos, save_figure

    args.accept_modes = True
    inputs = _load_inputs(args.files, args)
    if args.plot:
        check_output_dir(args.plot)
    labels, groups = _group_modes(_compute_modes(inputs, args))
    states = [density_of_states(g, scale=not args.unscaled) for g in groups]
    rows = []
    for state, label in zip(states, labels):
        edges, density = state.histogram(bin_width=args.bin_width)
        rows.append({**state.summary(), "label": label, "edges": edges.tolist(),
                     "density": density.tolist()})
    if args.plot:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(9.0, 3.6), layout="constrained")
        left, right = fig.subplots(1, 2)
        plot_dos(states, ax=left, labels=labels, bin_width=args.bin_width)
        plot_dos(states, ax=right, labels=labels, integrated=True)
        save_figure(left, args.plot)
    if args.json:
        json.dump({"states": rows, "plot": args.plot}, sys.stdout, indent=2)
        print()
        return 0
    for row in rows:
        d = np.asarray(row["density"])
        print(f"{row['label']}: {row['n_packings']} packings, {row['n_modes']} modes, "
              f"max D = {d.max():.3f}, omega range [{row['edges'][0]:.3g}, {row['edges'][-1]:.3g}]"
              f"{' (scaled by p^1/6)' if row['scaled'] else ''}")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def _cmd_moduli(args):
    from .analysis.elasticity import FloppyNetworkError, elastic_moduli

    inputs = _load_inputs(args.files, args)
    rows = []
    for k, (f, pk, _) in enumerate(inputs, 1):
        t0 = time.perf_counter()
        try:
            row = elastic_moduli(pk, args.variant, args.friction, args.mobilized,
                                 allow_unconverged=args.allow_unconverged).summary()
        except FloppyNetworkError as e:
            row = {"mu": pk.mu, "pressure": pk.pressure, "error": str(e)}
        row["file"], row["wall"] = str(f), time.perf_counter() - t0
        rows.append(row)
        if not args.quiet:
            print(f"[moduli {k}/{len(inputs)}] {f}: {row['wall']:.2f} s", file=sys.stderr)
    if args.json:
        json.dump({"moduli": rows}, sys.stdout, indent=2)
        print()
    else:
        print(f"{'file':<40} {'mu':>6} {'p':>9} {'z':>7} {'K':>10} {'G':>10} {'K/p^1/3':>8} "
              f"{'G/p^1/3':>8} {'G/K':>7} {'K_aff':>10} {'G_aff':>10}")
        for r in rows:
            if "error" in r:
                print(f"{r['file']:<40} {r['mu']!s:>6} {r['pressure']:9.3g}  FLOPPY: {r['error']}")
                continue
            print(f"{r['file']:<40} {r['mu']!s:>6} {r['pressure']:9.3g} {r['network']['z']:7.4f} "
                  f"{r['K']:10.4g} {r['G']:10.4g} {r['K/p^(1/3)']:8.4f} {r['G/p^(1/3)']:8.4f} "
                  f"{r['G/K']:7.4f} {r['K_affine']:10.4g} {r['G_affine']:10.4g}")
    return 0 if all("error" not in r for r in rows) else 4


def _cmd_strain(args):
    from .analysis.elasticity import FloppyNetworkError, elastic_moduli
    from .analysis.strain import strain_experiment
    from .core.packing import load_packing

    pk = load_packing(args.file)
    progress = None if args.quiet else Progress(label="strain ")
    exp = strain_experiment(pk, args.eps, mobilized=args.mobilized, allow_unconverged=args.allow_unconverged,
                            progress=progress)
    if progress is not None:
        progress.done()
    try:
        lr = elastic_moduli(pk, args.variant, mobilized="stick", allow_unconverged=args.allow_unconverged)
    except FloppyNetworkError as e:
        lr, floppy = None, str(e)
    row = exp.summary()
    row["linear_response"] = {"error": floppy} if lr is None else {
        "variant": args.variant, "K": lr.bulk, "G": lr.shear, "G1": lr.shear_1, "G2": lr.shear_2}
    row["file"] = str(args.file)
    valid = exp.contacts_changed == 0 and exp.would_slide == 0 and lr is not None
    if args.json:
        json.dump(row, sys.stdout, indent=2)
        print()
        return 0 if valid else 4
    print(f"{args.file}: mu={pk.mu} p={pk.pressure:.4g} eps={exp.eps:.3g} ({exp.steps} steps, "
          f"{exp.wall:.1f} s)")
    for name, dem, mat in (("K", exp.bulk, "K"), ("G", exp.shear, "G"),
                           ("G1", exp.shear_1, "G1"), ("G2", exp.shear_2, "G2")):
        if lr is None:
            print(f"  {name:<3} strain {dem:12.6g}")
        else:
            m = row["linear_response"][mat]
            print(f"  {name:<3} strain {dem:12.6g}   linear response ({args.variant}) {m:12.6g}   "
                  f"ratio {dem / m:9.6f}")
    if lr is None:
        print(f"  linear response: {floppy}")
    print(f"  contacts changed {exp.contacts_changed}, past the cap {exp.would_slide}, held "
          f"{exp.held}, +/- asymmetry {exp.nonlinearity.max():.1e}, force residual "
          f"{exp.force_residual:.1e}")
    if not valid:
        print("  NOT a linear measurement (contacts changed or slid, or no linear response): "
              "try a smaller --eps", file=sys.stderr)
    return 0 if valid else 4


def _group_modes(modes):
    """Modes grouped into states by (mu, p target, analysis options), in first-seen order."""
    groups = {}
    for m in modes:
        key = (str(m.meta["mu"]), m.meta["pressure_target"], m.meta["variant"],
               m.meta["friction"], m.meta["mobilized"], m.method == "kpm")
        groups.setdefault(key, []).append(m)
    labels = [f"mu={k[0]}, p={k[1]:g}" + (f", {k[3]}" if k[3] != "packing" else "") +
              (", kpm" if k[5] else "") for k in groups]
    return labels, list(groups.values())


def _cmd_omega_star(args):
    from .analysis.collapse import (
        Spectrum,
        UnresolvedStateError,
        omega_star,
        window_scan,
    )
    from .analysis.dos import density_of_states
    from .core.store import check_output_dir
    from .viz.plotting import plot_collapse, plot_window_scan, save_figure

    args.accept_modes = True
    inputs = _load_inputs(args.files, args)
    for path in (args.plot, args.scan_plot):
        if path:
            check_output_dir(path)
    labels, groups = _group_modes(_compute_modes(inputs, args))
    if len(groups) < 2:
        raise ValueError(f"omega-star needs at least two states (groups of files by mu and p), "
                         f"got {len(groups)}")
    states = [Spectrum.from_dos(density_of_states(g), label) for g, label in zip(groups, labels)]
    scale = args.scale
    try:
        res = omega_star(states, window=tuple(args.window), reference=args.reference, scale=scale,
                         offset=args.offset, n_bootstrap=args.bootstrap, seed=args.seed)
    except UnresolvedStateError as e:
        print(f"fricjam omega-star: {e}", file=sys.stderr)
        return 4
    out = res.summary()
    for row, g in zip(out["states"], groups):
        row.update({"mu": g[0].meta["mu"], "pressure_target": g[0].meta["pressure_target"],
                    "n_packings": len(g), "z": float(np.mean([m.meta["network"]["z"] for m in g])),
                    "delta_z": float(np.mean([m.meta["network"]["delta_z"] for m in g]))})
    if args.plot:
        save_figure(plot_collapse(res, states), args.plot)
    if args.scan_plot:
        overlaps, scan = window_scan(states, reference=res.reference, scale=scale, offset=args.offset)
        save_figure(plot_window_scan(overlaps, scan, labels), args.scan_plot)
        out["window_scan"] = {"overlaps": overlaps.tolist(),
                              "omega_star": [[None if not np.isfinite(v) else float(v) for v in r]
                                             for r in scan]}
    if args.json:
        json.dump(out, sys.stdout, indent=2)
        print()
        return 0
    print(f"window {res.window[0]:g} < omega/omega* < {res.window[1]:g}, scale '{res.scale}', "
          f"{res.n_bootstrap} bootstrap resamples")
    print(f"{'state':<28} {'packings':>8} {'dz':>7} {'omega*':>10} {'error':>9} {'bootstrap':>9} "
          f"{'window':>9} {'crossover':>10} {'half-plat':>10}")
    for r in out["states"]:
        def f(v, w=9):
            return f"{'-':>{w}}" if v is None else f"{v:{w}.4g}"
        print(f"{r['label'] + (' (ref)' if r['reference'] else ''):<28} {r['n_packings']:>8} "
              f"{r['delta_z']:7.4f} {f(r['omega_star'], 10)} {f(r['error'])} {f(r['bootstrap'])} "
              f"{f(r['systematic'])} {f(r['crossover'], 10)} {f(r['half_plateau'], 10)}")
    for path in (args.plot, args.scan_plot):
        if path:
            print(f"wrote {path}")
    return 0


def _cmd_study_run(args):
    from .studies.executors import DaskExecutor, LocalExecutor
    from .studies.study import load_study, run_study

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
    from .studies.study import status

    failed = [f for f in status(root)["failures"] if f["status"] == "error"]
    out = {"study": study.name, "root": str(root), "tasks": total, "ran": ran, "wall": wall,
           "failed": len(failed)}
    if failed and len(failed) == total:
        print(f"all {total} tasks failed; see 'fricjam study status {root}'", file=sys.stderr)
        return 5
    if not args.no_report:
        from .studies.results import collect
        from .viz.figures import make_figures
        from .viz.report import write_report

        res = collect(root)
        make_figures(res)
        out["report"] = str(write_report(res))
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


def _cmd_fit(args):
    from .analysis.claims import CLAIMS, fit_claims
    from .studies.results import load_results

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


def _cmd_study_status(args):
    from .studies.study import status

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


def _cmd_study_collect(args):
    from .studies.results import collect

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


def _cmd_figures(args):
    from .viz.figures import make_figures

    paths = make_figures(args.root, args.out)
    print(f"wrote {len(paths)} files to {paths[0].parent}/")
    return 0


def _cmd_report(args):
    from .viz.report import write_report

    print(f"wrote {write_report(args.root, args.out)}")
    return 0


def _cmd_export(args):
    from .core.packing import load_packing
    from .core.store import check_output_dir
    from .io.interchange import EXPORTERS

    pk = load_packing(args.file)
    write, suffix = EXPORTERS[args.to]
    stem = str(Path(args.file).with_suffix(""))  # names may contain dots (n64_mu0.3_...)
    out = Path(args.out) if args.out else Path(stem + suffix)
    check_output_dir(out)
    written = write(pk, out)
    for p in written if isinstance(written, tuple) else [written]:
        print(f"wrote {p}")
    return 0


def _cmd_draw(args):
    from .core.packing import load_packing
    from .core.store import check_output_dir
    from .viz.draw import (
        draw_mode,
        draw_packing,
        draw_scene,
        save_picture,
        scene_from_gsd,
    )

    src = Path(args.file)
    out = Path(args.out) if args.out else src.with_suffix(".png")
    if out.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise ValueError(f"--out must end in .png, .svg or .pdf, got {str(out)!r}")
    check_output_dir(out)
    drawing_mode = args.mode is not None or args.lowest
    if src.suffix == ".gsd":
        if drawing_mode:
            raise ValueError("modes are drawn from a packing file, not a trajectory frame")
        frame = -1 if args.frame is None else args.frame
        fig = draw_scene(scene_from_gsd(src, frame), args.color, not args.no_forces)
    else:
        if args.frame is not None:
            raise ValueError("--frame picks a frame of a .gsd trajectory, not of a packing file")
        pk = load_packing(src)
        if drawing_mode:
            if args.mode is not None and args.lowest:
                raise ValueError("give --mode K or --lowest, not both")
            if not (pk.converged or args.allow_unconverged):
                raise ValueError(f"{str(src)!r} did not converge; --allow-unconverged draws its modes anyway")
            fig = draw_mode(pk, args.mode, args.lowest, args.variant, args.friction,
                            args.mobilized)
        else:
            fig = draw_packing(pk, args.color, not args.no_forces)
    save_picture(fig, out)
    print(f"wrote {out}")
    return 0


def _cmd_import(args):
    from .core.contact import ContactLaw
    from .core.store import check_output_dir
    from .io.interchange import packing_from_geometry, read_lammps, read_xyz

    if (args.xyz is None) == (args.lammps is None):
        raise ValueError("give --xyz FILE or --lammps ATOMS PAIRS")
    check_output_dir(args.out)
    law = ContactLaw(mu=args.mu)
    if args.xyz:
        if law.frictional:
            raise ValueError("an XYZ file carries no tangential forces: import it with --mu 0")
        pk = packing_from_geometry(*read_xyz(args.xyz), law=law, source=f"XYZ {Path(args.xyz).name}")
    else:
        pk = read_lammps(*args.lammps, law=law)
    pk.save(args.out)
    c = pk.convergence
    print(f"wrote {args.out}: N={pk.n} contacts={len(pk.f_n)} p={pk.pressure:.6g} "
          f"force residual {c.force_residual:.1e} ({c.reason})")
    return 0


def _add_analysis_options(parser, modes=True):
    from .analysis.dynamical import MOBILIZED, VARIANTS
    from .analysis.modes import AUTO_DENSE_MAX_DOF, DEFAULT_K, DENSE_MAX_DOF, METHODS
    from .core.network import FRICTION_MODES

    parser.add_argument("--variant", choices=VARIANTS, default="leiden",
                        help="matrix terms: leiden (k_n, k_t, -f_n/r; default), full (adds the "
                        "non-symmetric f_t terms), unstressed (k_n, k_t)")
    parser.add_argument("--friction", choices=FRICTION_MODES, default="packing",
                        help="tangential springs as in the packing (default), on for every contact "
                        "(mu=0+ of a frictionless packing), or off (translations only)")
    parser.add_argument("--mobilized", choices=MOBILIZED, default="stick",
                        help="fully mobilized contacts keep their springs (stick, default) or "
                        "lose them (slip)")
    if modes:
        parser.add_argument("--method", choices=METHODS, default="auto",
                            help=f"dense (all modes), slice (every mode below --omega-max), kpm "
                            f"(the DOS by the kernel polynomial method) or auto (dense up to "
                            f"{AUTO_DENSE_MAX_DOF} dof, then slice with --omega-max, else kpm)")
        parser.add_argument("--omega-max", type=_positive(float, "omega-max"), default=None,
                            help="slice: every mode with omega / p^(1/6) below this")
        parser.add_argument("--moments", type=_positive(int, "moments"), default=None,
                            help="kpm: Chebyshev moments (default: from --resolution, else 1024)")
        parser.add_argument("--vectors-kpm", dest="kpm_vectors", type=_positive(int, "vectors-kpm"),
                            default=None, help="kpm: random vectors of the stochastic trace "
                            "(default 16)")
        parser.add_argument("--resolution", type=_positive(float, "resolution"), default=None,
                            help="kpm: largest kernel width at low frequency, in omega / p^(1/6)")
        parser.add_argument("--k", type=_positive(int, "k"), default=None,
                            help="only the lowest K modes (sparse shift-invert); default: all "
                            f"modes (dense) up to {DENSE_MAX_DOF} dof, else the lowest {DEFAULT_K}")
        parser.add_argument("--vectors", action="store_true",
                            help="also compute eigenvectors: participation ratio and rotational weight")
    parser.add_argument("--allow-unconverged", "--force", action="store_true",
                        help="analyse packings that did not converge (--force: the old name)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument("--json", action="store_true", help="print JSON on stdout")


def build_parser():
    from .analysis.dynamical import VARIANTS
    from .analysis.strain import EXPERIMENT_MOBILIZED
    from .core.contact import LEVER_ARMS, TANGENTIAL
    from .core.grains import DISTRIBUTIONS, INERTIA_FACTOR
    from .dem.settings import RECIPES, RELAX_METHODS
    from .io.interchange import EXPORTERS
    from .studies.study import PRESETS

    p = argparse.ArgumentParser(prog="fricjam", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"fricjam {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    pk = sub.add_parser("pack", help="make jammed packings at target pressures",
                        description="Make jammed packings of frictional Hertz-Mindlin grains by "
                        "radius inflation under damping, one HDF5 file per target pressure.")
    pk.add_argument("--n", type=int, default=1000, help="number of grains (default 1000)")
    pk.add_argument("--mu", type=_mu, default=0.5, help="friction coefficient, 0 ... inf (default 0.5)")
    pk.add_argument("--pressure", type=_positive(float, "pressure"), action="append",
                    help="target p/(E_eff <D>); repeat for several (default 1e-4)")
    pk.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    pk.add_argument("--out", default="packings", help="output directory (default ./packings)")
    pk.add_argument("--ladder", action="store_true",
                    help="one trajectory through the ascending pressures instead of independent preparations")
    pk.add_argument("--distribution", choices=DISTRIBUTIONS, default="uniform",
                    help="diameters uniform in [0.8, 1.2] (default) or a 50:50 1:1.4 mix")
    pk.add_argument("--shape", choices=list(INERTIA_FACTOR), default="sphere", help="mass model (default sphere)")
    pk.add_argument("--tangential", choices=list(TANGENTIAL),
                    default="mindlin_rescale/force", help="tangential spring rule")
    pk.add_argument("--lever-arm", choices=list(LEVER_ARMS), default="overlap",
                    help="lever arm convention (default overlap: R - delta/2)")
    pk.add_argument("--relax", choices=RELAX_METHODS, default="fire", help="relaxation at fixed radii")
    pk.add_argument("--protocol", choices=RECIPES, default="fricjam-2",
                    help="preparation recipe: protocol 2 (default) or fricjam 0.1's protocol 1")
    pk.add_argument("--max-steps", type=_positive(int, "max-steps"), default=3_000_000,
                    help="step budget per packing (default 3e6)")
    pk.add_argument("--threads", type=_positive(int, "threads"), default=None,
                    help="threads of the time stepper (default: all cores from N = 5000 on, else "
                    "1); the packing does not depend on it")
    pk.add_argument("--checkpoint-every", type=_positive(float, "checkpoint-every"), default=300.0,
                    help="seconds between checkpoints (default 300): a killed run started again "
                    "resumes from FILE.h5.checkpoint to the same result")
    pk.add_argument("--no-checkpoint", action="store_true", help="write no checkpoints")
    pk.add_argument("--trajectory", metavar="FILE.gsd", default=None,
                    help="write the preparation frame by frame to this GSD file (for OVITO); "
                    "with several pressures, one file per pressure, FILE_<packing name>.gsd; "
                    "no checkpoints then")
    pk.add_argument("--every", type=_positive(int, "every"), default=1000,
                    help="steps between trajectory frames (default 1000)")
    pk.add_argument("--quiet", action="store_true", help="no progress display")
    pk.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    pk.set_defaults(func=_cmd_pack)

    info = sub.add_parser("info", help="summarize packing files", description="Summarize packing files.")
    info.add_argument("files", nargs="+", help="packing HDF5 files")
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(func=_cmd_info)

    md = sub.add_parser("modes", help="vibrational modes of packings",
                        description="Eigenfrequencies of the dynamical matrix (translations and "
                        "rotations, rattlers removed) of each packing.")
    md.add_argument("files", nargs="+", help="packing HDF5 files")
    md.add_argument("--out", default=None, help="write all modes to this HDF5 file")
    _add_analysis_options(md)
    md.set_defaults(func=_cmd_modes)

    ds = sub.add_parser("dos", help="density of vibrational states",
                        description="Pooled density of states per (mu, p target, analysis), from "
                        "packing files (modes computed here) or modes files (fricjam modes --out).")
    ds.add_argument("files", nargs="+", help="packing or modes HDF5 files (the analysis options "
                    "below apply to packing files; modes files keep the options they were made with)")
    ds.add_argument("--plot", default=None, help="write a figure of D(omega) and I(omega) (png, pdf, svg)")
    ds.add_argument("--bin-width", type=_positive(float, "bin-width"), default=None,
                    help="histogram bin width (default 0.05 in omega/p^(1/6))")
    ds.add_argument("--unscaled", action="store_true", help="do not scale frequencies by p^(1/6)")
    _add_analysis_options(ds)
    ds.set_defaults(func=_cmd_dos)

    mo = sub.add_parser("moduli", help="bulk and shear moduli by linear response",
                        description="Elastic tensor, K and G (relaxed and affine) of each packing by "
                        "linear response of the dynamical matrix, as a table.  Exit status 4 if a "
                        "network has floppy modes (reported in the table).")
    mo.add_argument("files", nargs="+", help="packing HDF5 files")
    _add_analysis_options(mo, modes=False)
    mo.set_defaults(func=_cmd_moduli)

    st = sub.add_parser("strain", help="small-strain DEM experiment",
                        description="Apply +-eps of each unit strain, relax with the engine, and "
                        "print d sigma / d eps beside the linear-response moduli.")
    st.add_argument("file", help="packing HDF5 file")
    st.add_argument("--eps", type=_positive(float, "eps"), default=None,
                    help="strain amplitude (default 1e-3 (1.4 p)^(2/3))")
    st.add_argument("--mobilized", choices=EXPERIMENT_MOBILIZED, default="stick",
                    help="hold fully mobilized contacts elastically (default) or let them slide")
    st.add_argument("--variant", choices=VARIANTS, default="full",
                    help="matrix variant of the linear response printed beside (default full, "
                    "the exact linearization)")
    st.add_argument("--allow-unconverged", "--force", action="store_true",
                    help="run on a packing that did not converge (--force: the old name)")
    st.add_argument("--quiet", action="store_true", help="no progress display")
    st.add_argument("--json", action="store_true", help="print JSON on stdout")
    st.set_defaults(func=_cmd_strain)

    om = sub.add_parser("omega-star", help="crossover frequency from the integrated-DOS collapse",
                        description="omega* per state (files grouped by mu and p target) by "
                        "collapsing the integrated DOS (frequencies / p^(1/6)), with bootstrap "
                        "and window errors and the alternative definitions.")
    om.add_argument("files", nargs="+", help="modes files (fricjam modes --out) or packing files")
    om.add_argument("--window", type=_positive(float, "window"), nargs=2, default=[1.0, 3.0],
                    metavar=("X1", "X2"), help="overlap window in omega/omega* (default 1 3)")
    om.add_argument("--reference", type=int, default=None,
                    help="index of the reference state (default: the best-resolved one)")
    om.add_argument("--scale", type=_scale, default="crossover",
                    help="absolute scale: crossover (default), half-plateau, or a number (omega* "
                    "of the reference)")
    om.add_argument("--offset", action="store_true", help="fit a free vertical offset per state")
    om.add_argument("--bootstrap", type=int, default=200, help="bootstrap resamples (default 200)")
    om.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    om.add_argument("--plot", default=None, help="write the collapse figure (Fig. 2b style)")
    om.add_argument("--scan-plot", default=None,
                    help="write omega* against the window's upper edge (Fig. 2a style)")
    _add_analysis_options(om)
    om.set_defaults(func=_cmd_omega_star)

    sd = sub.add_parser("study", help="sweeps over mu, p and realizations",
                        description="Run, inspect and collect studies (see fricjam.studies.study).")
    ssub = sd.add_subparsers(dest="study_command", required=True)
    sr = ssub.add_parser("run", help="run (or resume) a study",
                         description="Prepare and analyse every packing of a study (skipping "
                         "completed tasks), then collect it and write its figures and report.")
    sr.add_argument("config", nargs="?", default=None, help="study TOML file")
    sr.add_argument("--preset", choices=tuple(PRESETS), default=None,
                    help="a built-in study: " + ", ".join(PRESETS))
    sr.add_argument("--out", default=None, help="study directory (default: the study's name)")
    sr.add_argument("--workers", type=_positive(int, "workers"), default=None,
                    help="local worker processes (default: all cores)")
    sr.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:8786)")
    sr.add_argument("--no-report", action="store_true", help="skip collect, figures and report")
    sr.add_argument("--quiet", action="store_true", help="no progress bar")
    sr.add_argument("--json", action="store_true", help="print JSON on stdout")
    sr.set_defaults(func=_cmd_study_run)
    ss = ssub.add_parser("status", help="task counts per (mu, p) and failures")
    ss.add_argument("root", help="study directory")
    ss.add_argument("--json", action="store_true", help="print JSON")
    ss.set_defaults(func=_cmd_study_status)
    ft = sub.add_parser("fit", help="refit the claims of a collected study with other windows",
                        description="Fit the seed paper's scaling claims on a collected study "
                        "(fricjam study collect) with its default windows or others, without "
                        "recomputing anything: exponent, error, chi^2/dof, verdict, the states "
                        "left out.  Exit status 2 if the window leaves fewer than 3 states in "
                        "every claim.")
    ft.add_argument("root", help="study directory")
    ft.add_argument("--delta-z-max", type=_positive(float, "delta-z-max"), default=None,
                    help="Delta z window of the small-Delta-z claims (default 0.5)")
    ft.add_argument("--p-min", type=_positive(float, "p-min"), default=None, help="lowest pressure")
    ft.add_argument("--p-max", type=_positive(float, "p-max"), default=None, help="highest pressure")
    ft.add_argument("--json", action="store_true", help="print JSON")
    ft.set_defaults(func=_cmd_fit)
    sc = ssub.add_parser("collect", help="results table, DOS dataset, omega* and fits")
    sc.add_argument("root", help="study directory")
    sc.add_argument("--json", action="store_true", help="print JSON")
    sc.set_defaults(func=_cmd_study_collect)

    fg = sub.add_parser("figures", help="the paper's figures of a collected study",
                        description="Write fig1a ... fig4b (PNG and PDF) from a collected study.")
    fg.add_argument("root", help="study directory")
    fg.add_argument("--out", default=None, help="output directory (default STUDY/figures)")
    fg.set_defaults(func=_cmd_figures)
    rp = sub.add_parser("report", help="one HTML page with figures, fits and provenance")
    rp.add_argument("root", help="study directory")
    rp.add_argument("--out", default=None, help="output file (default STUDY/report.html)")
    rp.set_defaults(func=_cmd_report)

    dr = sub.add_parser("draw", help="picture of a packing, a trajectory frame, or a mode",
                        description="Draw a packing (or a frame of a .gsd trajectory): grains to "
                        "scale in the periodic cell, force-bearing contacts as segments of width "
                        "f_n / <f_n>, fully mobilized contacts in red, rattlers open; or one "
                        "eigenmode of its dynamical matrix (--mode K, --lowest).")
    dr.add_argument("file", help="packing HDF5 file, or a GSD trajectory (.gsd)")
    dr.add_argument("--out", default=None, help="FILE.png, .svg or .pdf (default: the input "
                    "name with .png)")
    from .viz.draw import COLORS

    dr.add_argument("--color", choices=COLORS, default="rattler",
                    help="grain colour: rattler (plain, rattlers open; default), z (contacts per "
                    "grain) or mobilized (fully mobilized contacts per grain)")
    dr.add_argument("--no-forces", action="store_true", help="no contact segments")
    dr.add_argument("--frame", type=int, default=None,
                    help="frame of a .gsd trajectory (default: the last)")
    dr.add_argument("--mode", type=int, default=None, metavar="K",
                    help="draw eigenmode K (ascending frequency from 0, zero modes included)")
    dr.add_argument("--lowest", action="store_true", help="draw the lowest non-zero mode")
    from .analysis.dynamical import MOBILIZED, VARIANTS
    from .core.network import FRICTION_MODES

    dr.add_argument("--variant", choices=VARIANTS, default="leiden", help="matrix terms (modes)")
    dr.add_argument("--friction", choices=FRICTION_MODES, default="packing",
                    help="tangential springs (modes; as in `fricjam modes`)")
    dr.add_argument("--mobilized", choices=MOBILIZED, default="stick",
                    help="fully mobilized contacts in the matrix (modes)")
    dr.add_argument("--allow-unconverged", "--force", action="store_true",
                    help="draw modes of an unconverged packing (--force: the old name)")
    dr.set_defaults(func=_cmd_draw)

    ex = sub.add_parser("export", help="write a packing as GSD, extended XYZ or LAMMPS files",
                        description="GSD (OVITO: diameters, contact network as bonds with f_n, f_t, "
                        "overlap, mobilized), extended XYZ (exact float64), or a LAMMPS data file "
                        "and input with the equivalent pair_style granular law.")
    ex.add_argument("file", help="packing HDF5 file")
    ex.add_argument("--to", choices=tuple(EXPORTERS), required=True, help="target format")
    ex.add_argument("--out", default=None, help="output path (LAMMPS: prefix of .data and .in)")
    ex.set_defaults(func=_cmd_export)
    im = sub.add_parser("import", help="read extended XYZ or LAMMPS dumps into a packing file",
                        description="Build a packing file from extended XYZ positions and radii "
                        "(frictionless) or from a LAMMPS atom dump plus the contact-force dump of "
                        "the input that 'fricjam export --to lammps' writes.")
    im.add_argument("--xyz", default=None, help="extended XYZ file")
    im.add_argument("--lammps", nargs=2, default=None, metavar=("ATOMS", "PAIRS"),
                    help="LAMMPS atom dump (id radius x y) and contact dump")
    im.add_argument("--mu", type=_mu, default=0.0, help="friction coefficient of the law (default 0)")
    im.add_argument("--out", required=True, help="packing HDF5 file to write")
    im.set_defaults(func=_cmd_import)
    return p


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "pressure", "absent") is None:
        args.pressure = [1e-4]
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError, TypeError, ImportError) as e:
        print(f"fricjam {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
