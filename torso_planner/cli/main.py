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
