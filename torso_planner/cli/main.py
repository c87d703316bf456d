"""The ``torso`` entry point: the parser of every sub-command and the one error policy (see ``torso_cli``)."""
from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
import warnings

from torso_planner.cli.commands import COMMANDS
from torso_planner.errors import TorsoError
from torso_planner.cli.deferred import defer_pyplot

BLAS_THREADS_ENV = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
"""The variables that set OpenBLAS's number of threads (numpy's BLAS), in the order it reads them."""


def single_threaded_blas() -> None:
    """One OpenBLAS thread for this process (and the workers it starts) unless one of
    ``BLAS_THREADS_ENV`` says otherwise; called before numpy is imported. The project's matrices are
    3 x 3 to N x 3 (BLAS threads never pay), the workspace batches have their own thread pool, and
    OpenBLAS's pool costs about 0.05 s to start and spins on the second core after each call
    (``torso lift``: 0.2 s). Results are the same either way (the golden runs pin it to 1)."""
    if not any(os.environ.get(k) for k in BLAS_THREADS_ENV):
        os.environ["OPENBLAS_NUM_THREADS"] = "1"


def _chosen(argv) -> str | None:
    """The sub-command named in ``argv`` (the first word that is not an option), if it is one."""
    for a in argv:
        if not a.startswith("-"):
            return a if a in COMMANDS else None
    return None


def build_parser(argv=()) -> argparse.ArgumentParser:
    """The parser, with the full parser of the command named in ``argv`` (all of them for None)."""
    parser = argparse.ArgumentParser(
        prog="torso", description="Feasibility-aware motion planning for the tendon-coupled torso of DLR's "
        "Rollin' Justin: workspace analysis, lift planning with OMPL + TOPP-RA, trajectory checks.")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="log more (-v info, -vv debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    chosen = _chosen(argv) if argv is not None else None
    loaded = set()
    for name, (module, help_) in COMMANDS.items():
        if argv is None or name == chosen or COMMANDS.get(chosen, (None,))[0] == module:
            if module not in loaded:
                importlib.import_module(module).register(sub)
                loaded.add(module)
        else:
            sub.add_parser(name, help=help_, add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    single_threaded_blas()  # before numpy is imported (by the command's module)
    defer_pyplot()          # TOPP-RA imports pyplot; a command that draws nothing does not load it
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("toppra").setLevel(logging.ERROR)
    if args.verbose == 0:               # numeric warnings are handled as violations or errors, not shown raw
        warnings.simplefilter("ignore", RuntimeWarning)
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:            # e.g. `torso lift ... | head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except TorsoError as exc:
        print(f"torso {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:             # cannot write an output file or directory: bad input, not a crash
        print(f"torso {args.command}: error: {exc.strerror or exc}: {exc.filename or ''}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"torso {args.command}: error: out of memory (reduce the rate, duration or size of the request)",
              file=sys.stderr)
        return 2
    except Exception as exc:           # a bug of ours: one line for the user, the traceback with -vv
        logging.getLogger("torso").debug("internal error", exc_info=True)
        print(f"torso {args.command}: internal error: {type(exc).__name__}: {str(exc)[:300]} "
              f"(please report it; -vv shows the traceback)", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
