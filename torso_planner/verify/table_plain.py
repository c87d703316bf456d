"""The fast reader of a *plain* trajectory CSV, vectorised over the file's bytes.

Plain: what ``TrajectoryTable.write_csv`` writes. Lines end in LF or CR LF; no quotes, blanks,
underscores, blank lines or non-finite values; every row has the header's width; the numeric cells
hold only the characters of a decimal number (``0-9 + - . e E``); every cell is at most
``MAX_CELL_CHARS`` bytes and every value at most ``MAX_ABS_VALUE`` in magnitude. ``read_plain``
returns ``None`` for any other file, and the caller reads it with the ``csv`` module instead, which
gives the precise error of a bad file (or reads the unusual but valid one), so this reader decides
nothing on its own: its result equals the ``csv`` path's, value for value and bit for bit (tests).

Per block of lines (``BLOCK_BYTES``; besides the numbers, the memory is a few times one block: its
text, a byte mask, the cells' bounds as int64 and the decoded copy ``numpy.loadtxt`` reads):

* the cells' bounds from the positions of the commas and line feeds (each row must have
  ``width - 1`` commas before its line feed);
* the numbers by ``numpy.loadtxt``, which parses as ``float`` does (CPython's correctly rounded
  ``PyOS_string_to_double``); a cell it cannot read makes the block not plain;
* the rounding of each t, q, dq, ddq cell (``cell_rounding``: half a unit of the last written
  digit) from the positions of its decimal point and exponent;
* the phase names from their cells' bytes.
"""
from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

BLOCK_BYTES = 1 << 23
"""Bytes of text read and parsed at once (8 MiB, about 40,000 rows)."""
_PLAIN_BYTES = np.zeros(256, dtype=bool)
_PLAIN_BYTES[np.frombuffer(b"0123456789+-.eE,\n\r", np.uint8)] = True
"""The bytes a numeric cell of a plain file may hold, and the delimiters."""
_COMMA, _LF, _CR, _DOT = ord(","), ord("\n"), ord("\r"), ord(".")


@dataclass(frozen=True)
class PlainLayout:
    """Where a file's columns are, and the bounds of its cells.

    Attributes:
        numeric: the file's column of each numeric quantity (C of them, in the caller's order).
        phase: the phase column.
        rounded: the entries of ``numeric`` whose rounding is recorded (R of them).
        width: the header's number of columns.
        max_cell: longest cell [bytes]; max_abs: largest magnitude of a value; max_exponent: largest
            decimal exponent of a rounded cell (whose last digit must also stand for a finite unit).
    """

    numeric: tuple
    phase: int
    rounded: tuple
    width: int
    max_cell: int
    max_abs: float
    max_exponent: int


def read_plain(fh, layout: PlainLayout) -> tuple[np.ndarray, np.ndarray, list[str]] | None:
    """((K, C) values, (K, R) float32 rounding, K phase names) of the rows after the header line.

    ``fh``: the file in binary mode, positioned after the header line. None when the rows are not
    plain (module docstring).
    """
    blocks, rblocks, phases, names = [], [], [], {}
    rest = b""
    while True:
        chunk = fh.read(BLOCK_BYTES)
        if not chunk:
            break
        chunk = rest + chunk
        cut = chunk.rfind(b"\n") + 1
        rest = chunk[cut:]
        if cut:
            got = _block(chunk[:cut], layout, phases, names)
            if got is None:
                return None
            blocks.append(got[0])
            rblocks.append(got[1])
    if rest:                                          # the last row without its line feed
        got = _block(rest + b"\n", layout, phases, names)
        if got is None:
            return None
        blocks.append(got[0])
        rblocks.append(got[1])
    if not blocks:
        return None
    return np.concatenate(blocks), np.concatenate(rblocks), phases


def _block(text: bytes, layout: PlainLayout, phases: list, names: dict):
    """(values, rounding) of whole lines ``text`` (each ending in LF), their phase names appended to
    ``phases``; None when they are not plain."""
    numeric, phase, width = list(layout.numeric), layout.phase, layout.width
    if b'"' in text or b" " in text or b"\t" in text or b"_" in text:
        return None
    try:
        text.decode("utf-8")                          # the csv path decodes every byte: so must this one
    except UnicodeDecodeError:
        return None
    b = np.frombuffer(text, np.uint8)
    delims = np.flatnonzero((b == _COMMA) | (b == _LF))
    if delims.size % width:
        return None
    ends = delims.reshape(-1, width)                  # (rows, width): the byte after each cell
    if not (b[ends[:, -1]] == _LF).all() or (b[ends[:, :-1]] == _LF).any():
        return None                                   # a row with more or fewer cells than the header
    starts = np.empty_like(ends)
    starts[0, 0] = 0
    starts[1:, 0] = ends[:-1, -1] + 1
    starts[:, 1:] = ends[:, :-1] + 1
    if b"\r" in text:                                 # CR LF line ends: the CR ends the last cell
        cr = np.flatnonzero(b == _CR)
        if cr.size != ends.shape[0] or not (cr == ends[:, -1] - 1).all():
            return None
        ends = ends.copy()
        ends[:, -1] = cr
    lengths = ends - starts
    if int(lengths.max()) > layout.max_cell or int(lengths[:, numeric].min()) < 1:
        return None
    odd = np.flatnonzero(~_PLAIN_BYTES[b])           # letters, ... allowed only in the phase and unused columns
    if odd.size:
        column = _cell_of(starts.ravel(), odd) % width
        if np.isin(column, numeric).any():
            return None
    try:
        vals = np.loadtxt(io.StringIO(text.decode("latin-1")), delimiter=",", usecols=numeric,
                          comments=None, quotechar=None, dtype=float, ndmin=2)
    except ValueError:
        return None
    if (vals.shape != (ends.shape[0], len(numeric)) or not np.isfinite(vals).all()
            or (np.abs(vals) > layout.max_abs).any()):
        return None
    ps, pe = starts[:, phase], ends[:, phase]
    width_p = int((pe - ps).max())
    cells = np.zeros((ps.size, width_p + 1), dtype=np.uint8)      # each phase cell's bytes, zero-padded
    span = np.arange(width_p)
    inside = span < (pe - ps)[:, None]
    cells[:, :width_p][inside] = b[(ps[:, None] + span)[inside]]
    cells[:, width_p] = (pe - ps).astype(np.uint8)                # the length tells "a" from "a\0"
    runs = np.flatnonzero(np.r_[True, (cells[1:] != cells[:-1]).any(axis=1)])    # where the name changes
    try:
        found = []
        for k, count in zip(runs.tolist(), np.diff(np.r_[runs, ps.size]).tolist()):
            raw = text[int(ps[k]):int(pe[k])]
            name = names.get(raw)
            if name is None:
                name = raw.decode("utf-8")
                if name != name.strip():              # the csv path strips any whitespace at the ends
                    return None
                names[raw] = name
            found += [name] * count
    except UnicodeDecodeError:
        return None
    rounding = _rounding(text, b, starts, ends, [numeric[i] for i in layout.rounded], layout.max_exponent,
                         vals[:, list(layout.rounded)])
    if rounding is None:
        return None
    phases.extend(found)
    return vals, rounding.astype(np.float32)


def _rounding(text: bytes, b: np.ndarray, starts: np.ndarray, ends: np.ndarray, cols: list[int],
              max_exponent: int, values: np.ndarray) -> np.ndarray | None:
    """``cell_rounding`` of the cells of columns ``cols``, (rows, len(cols)), from the positions of their
    decimal points and exponent letters (every cell a valid number: at most one of each, the point first);
    None when an exponent exceeds ``max_exponent`` or a rounding is not finite (the csv path names the cell).
    ``values``: the cells' numbers (a zero without fraction digits is exact: rounding 0)."""
    first = starts.ravel()                              # every cell in the order of the bytes
    s, e = starts[:, cols], ends[:, cols]
    index = np.arange(first.size).reshape(starts.shape)[:, cols]
    mant_end = e.copy()                                 # where each cell's mantissa ends
    exp = np.zeros(s.shape, dtype=np.int64)
    at = np.flatnonzero((b == ord("e")) | (b == ord("E")))
    if at.size:
        pos = np.full(first.size, -1, dtype=np.int64)
        pos[_cell_of(first, at)] = at
        pos = pos[index]
        has = pos >= 0
        mant_end[has] = pos[has]
        for k in zip(*np.nonzero(has)):                 # the exponents, as ``int`` reads them
            v = int(text[int(pos[k]) + 1:int(e[k])])
            if abs(v) > max_exponent:
                return None
            exp[k] = v
    dot = np.full(first.size, -1, dtype=np.int64)
    at = np.flatnonzero(b == _DOT)
    dot[_cell_of(first, at)] = at
    dot = dot[index]
    out = half_units(exp, np.where(dot >= 0, mant_end - dot - 1, 0), values)
    return out if np.isfinite(out).all() else None


def _cell_of(first: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """The cell (index into ``first``, every cell's first byte in order) of each byte position."""
    return np.searchsorted(first, positions, side="right") - 1


def half_units(exp: np.ndarray, decimals: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``cell_rounding`` from each cell's exponent and count of fraction digits (int arrays) and its number:
    half a unit of the last written digit, 0 for a zero without fraction digits (exact); inf beyond a
    double. Shared by both readers."""
    with np.errstate(over="ignore"):
        out = 0.5 * 10.0 ** (exp - decimals).astype(float)
    out[(decimals == 0) & (values == 0.0)] = 0.0
    return out
