"""A small TOML writer for the project's own files (robot descriptions, scenes).

Python 3.11 reads TOML (``tomllib``) but does not write it; these files hold only numbers, strings,
booleans, arrays and (arrays of) tables, so the writer is this page rather than a dependency.
``tomllib.loads(text)`` of what it writes gives back the same table (floats by ``repr``, which
round-trips exactly).
"""
from __future__ import annotations

import math

from torso_planner.errors import InvalidInputError


def toml_value(v, what: str) -> str:
    """One TOML value; ``what`` names the file kind in the error for a value TOML cannot hold."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise InvalidInputError(what, f"cannot write the non-finite number {v!r}")
        return repr(v)
    if isinstance(v, str):
        return toml_string(v, what)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x, what) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{toml_key(k, what)} = {toml_value(x, what)}" for k, x in v.items()) + "}"
    raise InvalidInputError(what, f"cannot write a {type(v).__name__} to TOML")


_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}
_BARE_KEY = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


def toml_string(s: str, what: str) -> str:
    """A TOML basic string of ``s`` that ``tomllib`` reads back exactly: quote, backslash and every control
    character (U+0000..U+001F, U+007F, which TOML does not allow raw) escaped. A lone surrogate (not
    encodable in UTF-8) is refused."""
    out = []
    for i, ch in enumerate(s):
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ch < " " or ch == "\x7f":
            out.append(f"\\u{ord(ch):04X}")
        elif "\ud800" <= ch <= "\udfff":
            raise InvalidInputError(what, f"cannot write the lone surrogate U+{ord(ch):04X} (position {i}) of "
                                    f"the string {s[:40]!r} to TOML (not UTF-8)")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def toml_key(k, what: str = "toml") -> str:
    """A bare key when it can be one (ASCII letters, digits, ``_``, ``-``), else a quoted one."""
    k = str(k)
    return k if k and all(ch in _BARE_KEY for ch in k) else toml_string(k, what)


def toml_table(lines: list, name: str, table: dict, what: str, *, array: bool = False) -> None:
    """Append ``table`` to ``lines``: its header (``[name]``, ``[[name]]`` with ``array``; none for the
    top level, ``name == ""``), its plain keys, then its sub-tables as ``[name.key]``. A header is
    preceded by a blank line unless it opens the text; a table holding only sub-tables gets no header
    of its own."""
    plain = {k: v for k, v in table.items() if not isinstance(v, dict)}
    subs = {k: v for k, v in table.items() if isinstance(v, dict)}
    if name and (array or plain or not subs):
        if lines:
            lines.append("")
        lines.append(f"[[{name}]]" if array else f"[{name}]")
    lines.extend(f"{toml_key(k, what)} = {toml_value(v, what)}" for k, v in plain.items())
    for k, v in subs.items():
        toml_table(lines, f"{name}.{toml_key(k, what)}" if name else toml_key(k, what), v, what)
