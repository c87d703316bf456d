"""The sweep spec files: the shipped specs (package data) and the ``[sweep]`` table of a TOML file.

``torso_planner.sweep.engine.load_spec`` reads a spec with these (``SweepSpec.from_toml``).
"""
from __future__ import annotations

import importlib.resources
import tomllib
from pathlib import Path

from torso_planner.errors import InvalidInputError

SPEC_DIR = Path(__file__).with_name("sweeps")
"""Where the shipped specs live in a source checkout (``shipped_specs`` also finds them when installed)."""
MAX_SPEC_BYTES = 1 << 20
"""A spec file larger than this (1 MiB) is refused (it is not a sweep spec)."""


def shipped_specs() -> dict:
    """{name: importlib.resources file} of the specs shipped in ``torso_planner/sweep/sweeps`` (package data)."""
    try:
        root = importlib.resources.files("torso_planner.sweep").joinpath("sweeps")
        return {e.name[:-5]: e for e in root.iterdir() if e.name.endswith(".toml") and e.is_file()}
    except (FileNotFoundError, NotADirectoryError, ModuleNotFoundError):
        return {}


def read_spec_table(path) -> dict:
    """The ``[sweep]`` table (or the top-level keys) of a spec file; InvalidInputError for anything else."""
    if isinstance(path, (str, Path)):
        p = Path(path)
        if not p.exists():
            raise InvalidInputError("spec", f"no such file: {p}")
        if not p.is_file():
            raise InvalidInputError("spec", f"{p} is not a regular file (a directory or a device?)")
        if p.stat().st_size > MAX_SPEC_BYTES:
            raise InvalidInputError("spec", f"{p} has {p.stat().st_size} bytes; a sweep spec has at most "
                                    f"{MAX_SPEC_BYTES} (is it the right file?)")
    else:
        p = path                                    # an importlib.resources Traversable
    data = p.read_bytes()[:MAX_SPEC_BYTES + 1]
    if len(data) > MAX_SPEC_BYTES:
        raise InvalidInputError("spec", f"{p} has more than {MAX_SPEC_BYTES} bytes; is it the right file?")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidInputError("spec", f"{p} is not a TOML text file (not UTF-8 at byte {exc.start})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError("spec", f"{p}: not valid TOML: {exc}") from None
    table = doc.get("sweep", doc)
    if not isinstance(table, dict):
        raise InvalidInputError("spec", f"{p}: [sweep] must be a table of keys, got {type(table).__name__}")
    if "sweep" in doc and "families" in doc:       # [[families]] at the top level, beside [sweep]
        if "families" in table:
            raise InvalidInputError("spec", f"{p}: families are given twice ([[families]] and [[sweep.families]]); "
                                    "keep one")
        table = dict(table, families=doc["families"])
    if "sweep" in doc and len(set(doc) - {"families"}) > 1:
        extra = sorted(set(doc) - {"sweep", "families"})
        raise InvalidInputError("spec", f"{p}: unknown top-level key(s) {', '.join(extra)} next to [sweep] "
                                "(put every key in the [sweep] table)")
    return dict(table)
