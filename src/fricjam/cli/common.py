"""Argument types, the progress display and helpers shared by the commands."""

import argparse
import json
import math
import sys


def print_json(obj, indent=2):
    """Print ``obj`` on stdout as strict JSON (RFC 8259: no NaN or Infinity), the output of every
    ``--json``: a number that is not finite (not computed, not defined, or infinite) is null; labels
    such as mu = "inf" are strings already; paths are strings."""
    from ..core.store import jsonable

    json.dump(jsonable(obj, nonfinite="null"), sys.stdout, indent=indent, allow_nan=False,
              default=str)
    print()


def mu_type(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"mu must be a number >= 0 or 'inf', got {text!r}") from None
    if math.isnan(v) or v < 0:
        raise argparse.ArgumentTypeError(f"mu must be a number >= 0 or 'inf', got {text!r}")
    return v


def positive_type(kind, name):
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a positive {kind.__name__}, got {text!r}") from None
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"{name} must be a positive {kind.__name__}, got {text!r}")
        return v
    return parse


def scale_type(text):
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
        from .._progress import progress_bar  # tqdm, imported where a bar is shown

        self.bar = progress_bar(stream, every, unit="step", unit_scale=True,
                                desc=label.strip() or None)

    def __call__(self, stage, steps, pressure, p_target, residual):
        self.bar.set_postfix_str(f"{stage} p/p_target {pressure / p_target:.4f} "
                                 f"max|F|/(p<D>) {residual:.2e}", refresh=False)
        self.bar.update(steps - self.bar.n)

    def done(self):
        self.bar.close()


def num(value):
    return "-" if value is None else f"{value:.4g}"


def analysis_options(args):
    """The :class:`~fricjam.analysis.options.AnalysisOptions` of a command's matrix flags."""
    from ..analysis.options import AnalysisOptions

    return AnalysisOptions(variant=args.variant, friction=args.friction, mobilized=args.mobilized,
                           allow_unconverged=args.allow_unconverged)


def load_inputs(files, args):
    """Read packing and modes files, checking everything before any computation.

    Returns a list of (path, Packing or None, list of Modes or None).
    """
    from ..analysis.dynamical import check_converged
    from ..core.packing import FORMAT, load_packing
    from ..core.store import file_format
    from ..io.hdf5 import MODES_FORMAT, load_modes

    analysis_options(args)  # checks the flags before any file is read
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
