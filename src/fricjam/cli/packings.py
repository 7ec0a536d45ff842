"""``fricjam pack``, ``info``, ``export``, ``import`` and ``draw``: making, inspecting, converting and drawing packings."""

import sys
import time
from pathlib import Path

from .common import Progress, analysis_options, packing_filename, print_json


def cmd_pack(args):
    from ..core.contact import ContactLaw
    from ..dem import checkpoint
    from ..dem.engine import NonFiniteError
    from ..dem.prepare import prepare
    from ..dem.settings import Protocol, Tolerances, validate
    from ..dem.threads import check_threads

    law = ContactLaw(mu=args.mu, tangential=args.tangential, lever_arm=args.lever_arm)
    protocol = Protocol(distribution=args.distribution, shape=args.shape, relax=args.relax,
                        max_steps=args.max_steps, recipe=args.protocol, kappa=args.kappa,
                        descend_from=args.descend_from)
    tol = Tolerances()
    validate(args.n, args.mu, args.pressure, args.seed, protocol, tol, law)
    if args.protocol == "fricjam-1" or args.trajectory:
        args.no_checkpoint = True  # fricjam-1 has none, and they would lose a trajectory's frames
    traj = [None] * len(args.pressure)
    if args.trajectory:
        from ..dem.trajectory import check_trajectory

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
        print_json({"packings": rows, "wall": time.perf_counter() - t0})
    return 0 if all(pk.converged for pk in packings) else 3


def stage_table(stages):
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


def cmd_info(args):
    from ..core.network import sensitivity
    from ..core.packing import load_packing

    rows = []
    for f in args.files:
        pk = load_packing(f)
        s = pk.summary()
        s["file"] = str(f)
        s["sensitivity"] = sensitivity(pk)
        rows.append(s)
    if args.json:
        print_json(rows if len(rows) > 1 else rows[0])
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
            print("\n".join(stage_table(c["stages"])))
        sens = s["sensitivity"]
        print("  z(f_tol): " + "  ".join(f"{t:g}:{z:.4f}" for t, z in sens["z"]) +
              "   n_m(mobilized_tol): " + "  ".join(f"{t:g}:{v:.4f}" for t, v in sens["n_m"]))
    return 0


def cmd_export(args):
    from ..core.packing import load_packing
    from ..core.store import check_output_dir
    from ..io.interchange import EXPORTERS

    pk = load_packing(args.file)
    write, suffix = EXPORTERS[args.to]
    stem = str(Path(args.file).with_suffix(""))  # names may contain dots (n64_mu0.3_...)
    out = Path(args.out) if args.out else Path(stem + suffix)
    check_output_dir(out)
    written = write(pk, out)
    for p in written if isinstance(written, tuple) else [written]:
        print(f"wrote {p}")
    return 0


def cmd_draw(args):
    from ..core.packing import load_packing
    from ..core.store import check_output_dir
    from ..viz.draw import (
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
            fig = draw_mode(pk, args.mode, args.lowest, options=analysis_options(args))
        else:
            fig = draw_packing(pk, args.color, not args.no_forces)
    save_picture(fig, out)
    print(f"wrote {out}")
    return 0


def cmd_import(args):
    from ..core.contact import ContactLaw
    from ..core.store import check_output_dir
    from ..io.interchange import packing_from_geometry, read_lammps, read_xyz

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
