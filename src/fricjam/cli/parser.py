"""The argument parser of every command (choices from the library's registries)."""

import argparse

from .._version import __version__
from .common import mu_type, positive_type, scale_type
from .packings import cmd_draw, cmd_export, cmd_import, cmd_info, cmd_pack
from .spectra import cmd_dos, cmd_modes, cmd_moduli, cmd_omega_star, cmd_strain
from .studies import (
    cmd_figures,
    cmd_fit,
    cmd_report,
    cmd_study_collect,
    cmd_study_run,
    cmd_study_status,
)


def add_matrix_flags(parser, unconverged="analyse packings that did not converge"):
    """The flags of an :class:`~fricjam.analysis.options.AnalysisOptions` (``analysis_options``)."""
    from ..analysis.options import MOBILIZED, VARIANTS
    from ..core.network import FRICTION_MODES

    parser.add_argument("--variant", choices=VARIANTS, default="leiden",
                        help="matrix terms: leiden (k_n, k_t, -f_n/r; default), full (adds the "
                        "non-symmetric f_t terms), unstressed (k_n, k_t)")
    parser.add_argument("--friction", choices=FRICTION_MODES, default="packing",
                        help="tangential springs as in the packing (default), on for every contact "
                        "(mu=0+ of a frictionless packing), or off (translations only)")
    parser.add_argument("--mobilized", choices=MOBILIZED, default="stick",
                        help="fully mobilized contacts keep their springs (stick, default), "
                        "lose them (slip: k_t = 0), or slide with f_t held at mu f_n (held: "
                        "delta f_t = mu delta f_n, non-symmetric; needs --variant full)")
    parser.add_argument("--allow-unconverged", "--force", action="store_true",
                        help=f"{unconverged} (--force: the old name)")


def add_analysis_options(parser, modes=True):
    from ..analysis.modes import AUTO_DENSE_MAX_DOF, DEFAULT_K, DENSE_MAX_DOF, METHODS

    add_matrix_flags(parser)
    if modes:
        parser.add_argument("--method", choices=METHODS, default="auto",
                            help=f"dense (all modes), slice (every mode below --omega-max), kpm "
                            f"(the DOS by the kernel polynomial method) or auto (dense up to "
                            f"{AUTO_DENSE_MAX_DOF} dof, then slice with --omega-max, else kpm)")
        parser.add_argument("--omega-max", type=positive_type(float, "omega-max"), default=None,
                            help="slice: every mode with omega / p^(1/6) below this")
        parser.add_argument("--moments", type=positive_type(int, "moments"), default=None,
                            help="kpm: Chebyshev moments (default: from --resolution, else 1024)")
        parser.add_argument("--vectors-kpm", dest="kpm_vectors", type=positive_type(int, "vectors-kpm"),
                            default=None, help="kpm: random vectors of the stochastic trace "
                            "(default 16)")
        parser.add_argument("--resolution", type=positive_type(float, "resolution"), default=None,
                            help="kpm: largest kernel width at low frequency, in omega / p^(1/6)")
        parser.add_argument("--k", type=positive_type(int, "k"), default=None,
                            help="only the lowest K modes (sparse shift-invert); default: all "
                            f"modes (dense) up to {DENSE_MAX_DOF} dof, else the lowest {DEFAULT_K}")
        parser.add_argument("--vectors", action="store_true",
                            help="also compute eigenvectors: participation ratio and rotational weight")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument("--json", action="store_true", help="print JSON on stdout")


def _pack(sub, help):
    from ..core.contact import LEVER_ARMS, TANGENTIAL
    from ..core.grains import DISTRIBUTIONS, INERTIA_FACTOR
    from ..dem.settings import RECIPES, RELAX_METHODS

    pk = sub.add_parser("pack", help=help,
                        description="Make jammed packings of frictional Hertz-Mindlin grains by "
                        "radius inflation under damping, one HDF5 file per target pressure.")
    pk.add_argument("--n", type=int, default=1000, help="number of grains (default 1000)")
    pk.add_argument("--mu", type=mu_type, default=0.5, help="friction coefficient, 0 ... inf (default 0.5)")
    pk.add_argument("--pressure", type=positive_type(float, "pressure"), action="append",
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
    pk.add_argument("--protocol", choices=RECIPES, default=RECIPES[0],
                    help=f"preparation recipe (default {RECIPES[0]}; fricjam-1 is fricjam 0.1's; "
                    "gentle: critically damped inflation at the rate --kappa, no corrections)")
    pk.add_argument("--kappa", type=positive_type(float, "kappa"), default=None,
                    help="the gentle recipe's inflation rate, target overlaps per relaxation time "
                    "of a contact (default 0.01; 3 is 'fast'); needs --protocol gentle")
    pk.add_argument("--descend-from", type=positive_type(float, "descend-from"), default=None,
                    help="with --protocol gentle: reach targets below this pressure by gentle "
                         "decompression from a gentle packing at it")
    pk.add_argument("--max-steps", type=positive_type(int, "max-steps"), default=3_000_000,
                    help="step budget per packing (default 3e6)")
    pk.add_argument("--threads", type=positive_type(int, "threads"), default=None,
                    help="threads of the time stepper (default: all cores from N = 5000 on, else "
                    "1); the packing does not depend on it")
    pk.add_argument("--checkpoint-every", type=positive_type(float, "checkpoint-every"), default=300.0,
                    help="seconds between checkpoints (default 300): a killed run started again "
                    "resumes from FILE.h5.checkpoint to the same result")
    pk.add_argument("--no-checkpoint", action="store_true", help="write no checkpoints")
    pk.add_argument("--trajectory", metavar="FILE.gsd", default=None,
                    help="write the preparation frame by frame to this GSD file (for OVITO); "
                    "with several pressures, one file per pressure, FILE_<packing name>.gsd; "
                    "no checkpoints then")
    pk.add_argument("--every", type=positive_type(int, "every"), default=1000,
                    help="steps between trajectory frames (default 1000)")
    pk.add_argument("--quiet", action="store_true", help="no progress display")
    pk.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    pk.set_defaults(func=cmd_pack)
    return pk


def _info(sub, help):
    info = sub.add_parser("info", help=help, description="Summarize packing files.")
    info.add_argument("files", nargs="+", help="packing HDF5 files")
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(func=cmd_info)
    return info


def _modes(sub, help):
    md = sub.add_parser("modes", help=help,
                        description="Eigenfrequencies of the dynamical matrix (translations and "
                        "rotations, rattlers removed) of each packing.")
    md.add_argument("files", nargs="+", help="packing HDF5 files")
    md.add_argument("--out", default=None, help="write all modes to this HDF5 file")
    add_analysis_options(md)
    md.set_defaults(func=cmd_modes)
    return md


def _dos(sub, help):
    ds = sub.add_parser("dos", help=help,
                        description="Pooled density of states per (mu, p target, analysis), from "
                        "packing files (modes computed here) or modes files (fricjam modes --out).")
    ds.add_argument("files", nargs="+", help="packing or modes HDF5 files (the analysis options "
                    "below apply to packing files; modes files keep the options they were made with)")
    ds.add_argument("--plot", default=None, help="write a figure of D(omega) and I(omega) (png, pdf, svg)")
    ds.add_argument("--bin-width", type=positive_type(float, "bin-width"), default=None,
                    help="histogram bin width (default 0.05 in omega/p^(1/6))")
    ds.add_argument("--unscaled", action="store_true", help="do not scale frequencies by p^(1/6)")
    add_analysis_options(ds)
    ds.set_defaults(func=cmd_dos)
    return ds


def _moduli(sub, help):
    mo = sub.add_parser("moduli", help=help,
                        description="Elastic tensor, K and G (relaxed and affine) of each packing by "
                        "linear response of the dynamical matrix, as a table.  Exit status 4 if a "
                        "network has floppy modes (reported in the table).")
    mo.add_argument("files", nargs="+", help="packing HDF5 files")
    add_analysis_options(mo, modes=False)
    mo.set_defaults(func=cmd_moduli)
    return mo


def _strain(sub, help):
    from ..analysis.options import VARIANTS
    from ..analysis.strain import EXPERIMENT_MOBILIZED

    st = sub.add_parser("strain", help=help,
                        description="Apply +-eps of each unit strain, relax with the engine, and "
                        "print d sigma / d eps beside the linear-response moduli.")
    st.add_argument("file", help="packing HDF5 file")
    st.add_argument("--eps", type=positive_type(float, "eps"), default=None,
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
    st.set_defaults(func=cmd_strain)
    return st


def _omega_star(sub, help):
    om = sub.add_parser("omega-star", help=help,
                        description="omega* per state (files grouped by mu and p target) by "
                        "collapsing the integrated DOS (frequencies / p^(1/6)), with bootstrap "
                        "and window errors and the alternative definitions.")
    om.add_argument("files", nargs="+", help="modes files (fricjam modes --out) or packing files")
    om.add_argument("--window", type=positive_type(float, "window"), nargs=2, default=[1.0, 3.0],
                    metavar=("X1", "X2"), help="overlap window in omega/omega* (default 1 3)")
    om.add_argument("--reference", type=int, default=None,
                    help="index of the reference state (default: the best-resolved one)")
    om.add_argument("--scale", type=scale_type, default="crossover",
                    help="absolute scale: crossover (default), half-plateau, or a number (omega* "
                    "of the reference)")
    om.add_argument("--offset", action="store_true", help="fit a free vertical offset per state")
    om.add_argument("--bootstrap", type=int, default=200, help="bootstrap resamples (default 200)")
    om.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    om.add_argument("--plot", default=None, help="write the collapse figure (Fig. 2b style)")
    om.add_argument("--scan-plot", default=None,
                    help="write omega* against the window's upper edge (Fig. 2a style)")
    add_analysis_options(om)
    om.set_defaults(func=cmd_omega_star)
    return om


def _study(sub, help):
    from ..studies.study import PRESETS

    sd = sub.add_parser("study", help=help,
                        description="Run, inspect and collect studies (see fricjam.studies.study).")
    ssub = sd.add_subparsers(dest="study_command", required=True)
    sr = ssub.add_parser("run", help="run (or resume) a study",
                         description="Prepare and analyse every packing of a study (skipping "
                         "completed tasks), then collect it and write its figures and report.")
    sr.add_argument("config", nargs="?", default=None, help="study TOML file")
    sr.add_argument("--preset", choices=tuple(PRESETS), default=None,
                    help="a built-in study: " + ", ".join(PRESETS))
    sr.add_argument("--out", default=None, help="study directory (default: the study's name)")
    sr.add_argument("--packings", default=None,
                    help="keep the packings in this folder, e.g. another study's packings/ "
                         "(the same packings analysed again are then not prepared again; run "
                         "studies sharing a folder one after the other)")
    sr.add_argument("--workers", type=positive_type(int, "workers"), default=None,
                    help="local worker processes (default: all cores)")
    sr.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:8786)")
    sr.add_argument("--no-report", action="store_true", help="skip collect, figures and report")
    sr.add_argument("--quiet", action="store_true", help="no progress bar")
    sr.add_argument("--json", action="store_true", help="print JSON on stdout")
    sr.set_defaults(func=cmd_study_run)
    ss = ssub.add_parser("status", help="task counts per (mu, p) and failures")
    ss.add_argument("root", help="study directory")
    ss.add_argument("--json", action="store_true", help="print JSON")
    ss.set_defaults(func=cmd_study_status)
    sc = ssub.add_parser("collect", help="results table, DOS dataset, omega* and fits")
    sc.add_argument("root", help="study directory")
    sc.add_argument("--json", action="store_true", help="print JSON")
    sc.set_defaults(func=cmd_study_collect)
    return sd


def _fit(sub, help):
    ft = sub.add_parser("fit", help=help,
                        description="Fit the seed paper's scaling claims on a collected study "
                        "(fricjam study collect) with its default windows or others, without "
                        "recomputing anything: exponent, error, chi^2/dof, verdict, the states "
                        "left out.  Exit status 2 if the window leaves fewer than 3 states in "
                        "every claim.")
    ft.add_argument("root", help="study directory")
    ft.add_argument("--delta-z-max", type=positive_type(float, "delta-z-max"), default=None,
                    help="Delta z window of the small-Delta-z claims (default 0.5)")
    ft.add_argument("--p-min", type=positive_type(float, "p-min"), default=None, help="lowest pressure")
    ft.add_argument("--p-max", type=positive_type(float, "p-max"), default=None, help="highest pressure")
    ft.add_argument("--json", action="store_true", help="print JSON")
    ft.set_defaults(func=cmd_fit)
    return ft


def _figures(sub, help):
    fg = sub.add_parser("figures", help=help,
                        description="Write fig1a ... fig4b (PNG and PDF) from a collected study.")
    fg.add_argument("root", help="study directory")
    fg.add_argument("--out", default=None, help="output directory (default STUDY/figures)")
    fg.set_defaults(func=cmd_figures)
    return fg


def _report(sub, help):
    rp = sub.add_parser("report", help=help)
    rp.add_argument("root", help="study directory")
    rp.add_argument("--out", default=None, help="output file (default STUDY/report.html)")
    rp.set_defaults(func=cmd_report)
    return rp


def _draw(sub, help):
    from ..viz.draw import COLORS

    dr = sub.add_parser("draw", help=help,
                        description="Draw a packing (or a frame of a .gsd trajectory): grains to "
                        "scale in the periodic cell, force-bearing contacts as segments of width "
                        "f_n / <f_n>, fully mobilized contacts in red, rattlers open; or one "
                        "eigenmode of its dynamical matrix (--mode K, --lowest).")
    dr.add_argument("file", help="packing HDF5 file, or a GSD trajectory (.gsd)")
    dr.add_argument("--out", default=None, help="FILE.png, .svg or .pdf (default: the input "
                    "name with .png)")
    dr.add_argument("--color", choices=COLORS, default="rattler",
                    help="grain colour: rattler (plain, rattlers open; default), z (contacts per "
                    "grain) or mobilized (fully mobilized contacts per grain)")
    dr.add_argument("--no-forces", action="store_true", help="no contact segments")
    dr.add_argument("--frame", type=int, default=None,
                    help="frame of a .gsd trajectory (default: the last)")
    dr.add_argument("--mode", type=int, default=None, metavar="K",
                    help="draw eigenmode K (ascending frequency from 0, zero modes included)")
    dr.add_argument("--lowest", action="store_true", help="draw the lowest non-zero mode")
    add_matrix_flags(dr, unconverged="draw modes of an unconverged packing")
    dr.set_defaults(func=cmd_draw)
    return dr


def _export(sub, help):
    from ..io.interchange import EXPORTERS

    ex = sub.add_parser("export", help=help,
                        description="GSD (OVITO: diameters, contact network as bonds with f_n, f_t, "
                        "overlap, mobilized), extended XYZ (exact float64), or a LAMMPS data file "
                        "and input with the equivalent pair_style granular law.")
    ex.add_argument("file", help="packing HDF5 file")
    ex.add_argument("--to", choices=tuple(EXPORTERS), required=True, help="target format")
    ex.add_argument("--out", default=None, help="output path (LAMMPS: prefix of .data and .in)")
    ex.set_defaults(func=cmd_export)
    return ex


def _import(sub, help):
    im = sub.add_parser("import", help=help,
                        description="Build a packing file from extended XYZ positions and radii "
                        "(frictionless) or from a LAMMPS atom dump plus the contact-force dump of "
                        "the input that 'fricjam export --to lammps' writes.")
    im.add_argument("--xyz", default=None, help="extended XYZ file")
    im.add_argument("--lammps", nargs=2, default=None, metavar=("ATOMS", "PAIRS"),
                    help="LAMMPS atom dump (id radius x y) and contact dump")
    im.add_argument("--mu", type=mu_type, default=0.0, help="friction coefficient of the law (default 0)")
    im.add_argument("--out", required=True, help="packing HDF5 file to write")
    im.set_defaults(func=cmd_import)
    return im


#: every command: its one-line help and the function that adds its parser (built only
#: for the command that runs, so that ``fricjam --help`` imports none of the library)
COMMANDS = {
    "pack": ("make jammed packings at target pressures", _pack),
    "info": ("summarize packing files", _info),
    "modes": ("vibrational modes of packings", _modes),
    "dos": ("density of vibrational states", _dos),
    "moduli": ("bulk and shear moduli by linear response", _moduli),
    "strain": ("small-strain DEM experiment", _strain),
    "omega-star": ("crossover frequency from the integrated-DOS collapse", _omega_star),
    "study": ("sweeps over mu, p and realizations", _study),
    "fit": ("refit the claims of a collected study with other windows", _fit),
    "figures": ("the paper's figures of a collected study", _figures),
    "report": ("one HTML page with figures, fits and provenance", _report),
    "draw": ("picture of a packing, a trajectory frame, or a mode", _draw),
    "export": ("write a packing as GSD, extended XYZ or LAMMPS files", _export),
    "import": ("read extended XYZ or LAMMPS dumps into a packing file", _import),
}


def build_parser(command=None):
    """The parser of every command (``command=None``), or of ``command`` alone with the others
    listed by name and help (``""``: none, for ``fricjam --help``)."""
    p = argparse.ArgumentParser(prog="fricjam", description="fricjam: jammed packings of "
                                "frictional grains, and what makes them solid")
    p.add_argument("--version", action="version", version=f"fricjam {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for name, (help, add) in COMMANDS.items():
        if command is None or name == command:
            add(sub, help)
        else:
            sub.add_parser(name, help=help)
    return p


def command_of(argv):
    """The command named in ``argv`` (its first argument that is one), or ``""``."""
    return next((a for a in argv if a in COMMANDS), "")
