"""``fricjam modes``, ``dos``, ``moduli``, ``strain`` and ``omega-star``: the analyses of packings."""

import sys
import time

from .common import Progress, analysis_options, load_inputs, num, print_json


def compute_modes(inputs, args):
    """Modes of every input, with a log line per packing on stderr."""
    from ..analysis.modes import vibrational_modes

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
            pk, options=analysis_options(args), k=args.k, vectors=args.vectors,
            method=args.method, source=str(f),
            omega_max=None if args.omega_max is None else args.omega_max * scale,
            n_moments=args.moments, n_vectors=args.kpm_vectors,
            resolution=None if args.resolution is None else args.resolution * scale)
        if not args.quiet:
            print(f"[modes {done}/{todo}] {f}: {m.n_dof} dof, {m.method}, in "
                  f"{time.perf_counter() - t0:.1f} s", file=sys.stderr)
        out.append(m)
    return out


def cmd_modes(args):
    from ..core.store import check_output_dir
    from ..io.hdf5 import save_modes

    inputs = load_inputs(args.files, args)
    if args.out:
        check_output_dir(args.out)
    modes = compute_modes(inputs, args)
    if args.out:
        save_modes(modes, args.out)
    rows = [m.summary() for m in modes]
    if args.json:
        print_json({"modes": rows, "file": args.out})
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
              f"omega=[{num(s['omega_min'])}, {num(s['omega_max'])}] "
              f"exact below {num(s['omega_exact_max'])} max|Im|/|lam|={s['max_imag_ratio']:.1e}")
    if args.out:
        print(f"wrote {args.out}")
    return 0


def cmd_dos(args):
    import numpy as np

    from ..analysis.dos import density_of_states
    from ..core.store import check_output_dir
    from ..viz.plotting import plot_dos, save_figure

    args.accept_modes = True
    inputs = load_inputs(args.files, args)
    if args.plot:
        check_output_dir(args.plot)
    labels, groups = group_modes(compute_modes(inputs, args))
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
        print_json({"states": rows, "plot": args.plot})
        return 0
    for row in rows:
        d = np.asarray(row["density"])
        print(f"{row['label']}: {row['n_packings']} packings, {row['n_modes']} modes, "
              f"max D = {d.max():.3f}, omega range [{row['edges'][0]:.3g}, {row['edges'][-1]:.3g}]"
              f"{' (scaled by p^1/6)' if row['scaled'] else ''}")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def cmd_moduli(args):
    from ..analysis.elasticity import FloppyNetworkError, elastic_moduli

    inputs = load_inputs(args.files, args)
    rows = []
    for k, (f, pk, _) in enumerate(inputs, 1):
        t0 = time.perf_counter()
        try:
            row = elastic_moduli(pk, options=analysis_options(args)).summary()
        except FloppyNetworkError as e:
            row = {"mu": pk.mu, "pressure": pk.pressure, "error": str(e)}
        row["file"], row["wall"] = str(f), time.perf_counter() - t0
        rows.append(row)
        if not args.quiet:
            print(f"[moduli {k}/{len(inputs)}] {f}: {row['wall']:.2f} s", file=sys.stderr)
    if args.json:
        print_json({"moduli": rows})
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


def cmd_strain(args):
    from ..analysis.elasticity import FloppyNetworkError, elastic_moduli
    from ..analysis.strain import strain_experiment
    from ..core.packing import load_packing

    pk = load_packing(args.file)
    progress = None if args.quiet else Progress(label="strain ")
    exp = strain_experiment(pk, args.eps, mobilized=args.mobilized, allow_unconverged=args.allow_unconverged,
                            progress=progress)
    if progress is not None:
        progress.done()
    try:
        # the experiment's own flags (its --mobilized is stick / slide): no matrix flags here
        lr = elastic_moduli(pk, args.variant, mobilized="stick", allow_unconverged=args.allow_unconverged)
    except FloppyNetworkError as e:
        lr, floppy = None, str(e)
    row = exp.summary()
    row["linear_response"] = {"error": floppy} if lr is None else {
        "variant": args.variant, "K": lr.bulk, "G": lr.shear, "G1": lr.shear_1, "G2": lr.shear_2}
    row["file"] = str(args.file)
    valid = exp.contacts_changed == 0 and exp.would_slide == 0 and lr is not None
    if args.json:
        print_json(row)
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


def group_modes(modes):
    """Modes grouped into states by (mu, p target, analysis options), in first-seen order."""
    groups = {}
    for m in modes:
        key = (str(m.meta["mu"]), m.meta["pressure_target"], m.meta["variant"],
               m.meta["friction"], m.meta["mobilized"], m.method == "kpm")
        groups.setdefault(key, []).append(m)
    labels = [f"mu={k[0]}, p={k[1]:g}" + (f", {k[3]}" if k[3] != "packing" else "") +
              (", kpm" if k[5] else "") for k in groups]
    return labels, list(groups.values())


def cmd_omega_star(args):
    import numpy as np

    from ..analysis.collapse import omega_star, window_scan
    from ..analysis.dos import density_of_states
    from ..analysis.spectrum import Spectrum, UnresolvedStateError
    from ..core.store import check_output_dir
    from ..viz.plotting import plot_collapse, plot_window_scan, save_figure

    args.accept_modes = True
    inputs = load_inputs(args.files, args)
    for path in (args.plot, args.scan_plot):
        if path:
            check_output_dir(path)
    labels, groups = group_modes(compute_modes(inputs, args))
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
        out["window_scan"] = {"overlaps": overlaps, "omega_star": scan}  # print_json: NaN -> null
    if args.json:
        print_json(out)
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
