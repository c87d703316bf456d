"""The robot description files shipped inside the package (``torso_planner/model/robots/*.toml``).

Only file access lives here (no model classes), so that ``torso.py`` and ``reach.py`` can take the
defaults of their dataclasses from the shipped ``justin.toml``: the file is the one source of the
Justin numbers, the code holds none of them.
"""
from __future__ import annotations

import functools
import tomllib
from importlib import resources
from pathlib import Path

ROBOTS_PACKAGE_DIR = "robots"
"""Folder of the shipped descriptions inside the ``torso_planner.model`` package."""


def shipped_dir() -> Path:
    """The folder of the shipped robot files (package data; a wheel install has it)."""
    return Path(str(resources.files("torso_planner.model") / ROBOTS_PACKAGE_DIR))


def shipped_names() -> tuple[str, ...]:
    """Names of the shipped robots (file stems), sorted."""
    return tuple(sorted(p.stem for p in shipped_dir().glob("*.toml")))


def shipped_path(name: str) -> Path | None:
    """The file of a shipped robot by name, or None if there is none of that name."""
    if not isinstance(name, str) or "/" in name or "\\" in name or name.startswith("."):
        return None
    p = shipped_dir() / f"{name}.toml"
    return p if p.is_file() else None


@functools.lru_cache(maxsize=8)
def raw_shipped(name: str) -> dict:
    """The parsed TOML of a shipped robot file, as written (no ``extends`` resolution). Treat as read-only."""
    p = shipped_path(name)
    if p is None:
        raise FileNotFoundError(f"no shipped robot file {name!r} in {shipped_dir()}")
    return tomllib.loads(p.read_text(encoding="utf-8"))


def justin_value(table: str, key: str):
    """One number of the shipped ``justin.toml`` (the defaults of ``Torso`` and ``ReachModel``)."""
    return raw_shipped("justin")[table][key]
