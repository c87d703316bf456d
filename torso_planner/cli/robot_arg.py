"""``--torso FILE|NAME``: the one robot option of every sub-command.

A value is a shipped robot name (``justin``, ``justin-conservative``: ``feasibility/robots/*.toml``)
or the path of a robot file (TOML, docs/robot-file.md). ``resolve`` turns it into the ``Torso``;
a bad name or file is an ``InvalidInputError`` naming the value (exit code 2 in ``torso_planner.cli.main``).
"""
from __future__ import annotations

from torso_planner.model.shipped import shipped_names
from torso_planner.model.torso import Torso


def torso_help(default: str | None, what: str = "") -> str:
    names = ", ".join(shipped_names())
    tail = f" (default: {default})" if default else (f" (default: {what})" if what else "")
    return f"the robot: a shipped name ({names}) or a robot file (TOML, docs/robot-file.md){tail}"


def add_torso_argument(parser, *, default: str | None = "justin", default_text: str = "", aliases=()) -> None:
    """Add ``--torso FILE|NAME`` (dest ``torso``) to ``parser``; ``aliases``: further option strings
    (e.g. ``--preset``, kept for old scripts); ``default_text`` describes a ``None`` default."""
    parser.add_argument("--torso", *aliases, dest="torso", default=default, metavar="FILE|NAME",
                        help=torso_help(default, default_text))


def resolve(value, default: str = "justin"):
    """The ``Torso`` of a ``--torso`` value (None: ``default``)."""
    return Torso.load(default if value is None else value)
