"""Command-line interface: ``fricjam pack``, ``info``, ``modes``, ``dos``, ``moduli``, ``strain``,
``omega-star``, ``study run|status|collect``, ``fit``, ``figures``, ``report``, ``draw``, ``export``,
``import``.

Exit codes: 0 success; 2 bad input (nothing written); 3 a packing did not converge (it is still
written, flagged ``converged = False``); 4 the result is not defined or not valid (``moduli``: a
network with floppy modes; ``strain``: contacts changed or slid during the experiment;
``omega-star``: a state does not resolve its window); 5 some study tasks failed (an error; see
``study status``).  A command whose reader closes the pipe (``fricjam fit DIR | head``) stops
quietly with 0.
"""

import os
import sys

from .parser import build_parser, command_of


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(command_of(argv))
    args = parser.parse_args(argv)
    if getattr(args, "pressure", "absent") is None:
        args.pressure = [1e-4]
    try:
        code = args.func(args)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
        return code
    except (ValueError, FileNotFoundError, TypeError, ImportError) as e:
        print(f"fricjam {args.command}: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader went away (`fricjam fit DIR | head`): stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
