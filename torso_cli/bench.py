"""``torso bench``: run a lift-from-floor benchmark sweep (the options of ``python -m benchmarks sweep``)."""
from __future__ import annotations


def register(sub) -> None:
    """Add the ``bench`` sub-command to the ``torso`` CLI's subparsers."""
    from benchmarks.sweep_cli import add_arguments

    p = sub.add_parser("bench", help="run a benchmark sweep: plan success vs payload, OMPL logs, SQLite, figures",
                       description="Run a lift-from-floor sweep (TOML spec or 'default' / 'small'); "
                                   "resumable; local cores or Dask.")
    add_arguments(p)
    p.set_defaults(func=_run)


def _run(args) -> int:
    from benchmarks.sweep_cli import run
    return run(args)
