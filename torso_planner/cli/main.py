"""The ``torso`` entry point: the parser of every sub-command and the one error policy (see ``torso_cli``)."""
from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
import warnings

from torso_planner.errors import TorsoError

SUBCOMMANDS = (
    "torso_planner.cli.workspace",
    "torso_planner.cli.lift",
    "torso_planner.cli.check",
    "torso_planner.cli.capability",
    "torso_planner.cli.execute",
    "torso_planner.cli.control",
    "torso_planner.cli.bench",
    "torso_planner.cli.robot",
    "torso_planner.cli.scene",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="torso", description="Feasibility-aware motion planning for the tendon-coupled torso of DLR's "
        "Rollin' Justin: workspace analysis, lift planning with OMPL + TOPP-RA, trajectory checks.")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="log more (-v info, -vv debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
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
