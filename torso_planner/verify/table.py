"""The trajectory file format: a CSV with named columns and units, read back with full validation.

One row per sample, time strictly increasing. Columns (units in the names):

    t_s, phase, payload_kg, x_m, z_m, q1_rad .. q4_rad, dq1_rad_s .. dq4_rad_s,
    ddq1_rad_s2 .. ddq4_rad_s2, tau2_nm, tau3_nm

``tau2_nm`` / ``tau3_nm`` are the *predicted* motor torques; ``torso check`` recomputes them
from q, dq, ddq and the payload and compares.

Rounding: a number written as text stands for every value that rounds to it. The reader records,
for each cell of t, q, dq and ddq, half a unit of its last written digit (``Rounding``), so that the
consistency check can allow for exactly the rounding of *this* file, not a guessed precision. A zero
written without fraction digits ("0", "-0", "0e3") is exact: it is how ``%g`` writes an exact zero, and
read as a whole unit (or as 1e3) it would let a cell claim any tolerance it likes (``torso check``
also holds every cell to a finest precision, ``verify.consistency.MAX_ROUNDING``).
``write_csv`` writes t with 9 decimals (1 ns) and the joint columns with 12 significant digits.

Files are written atomically (a temporary file in the same directory, then renamed), so a reader
sees either the old file or the complete new one, never a truncated one.
"""
from __future__ import annotations

import codecs
import csv
import math
from operator import itemgetter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from torso_planner.files import atomic_output

from torso_planner.errors import InvalidInputError, TrajectoryFileError
from torso_planner.verify.table_plain import PlainLayout, half_units, read_plain

JOINTS = ("q1", "q2", "q3", "q4")
NUMERIC_COLUMNS = (("t_s", "payload_kg", "x_m", "z_m")
                   + tuple(f"{j}_rad" for j in JOINTS)
                   + tuple(f"d{j}_rad_s" for j in JOINTS)
                   + tuple(f"dd{j}_rad_s2" for j in JOINTS)
                   + ("tau2_nm", "tau3_nm"))
COLUMNS = ("t_s", "phase") + NUMERIC_COLUMNS[1:]
_ROUNDED = ("t_s",) + NUMERIC_COLUMNS[4:16]
"""Columns whose per-cell rounding is recorded (t, q, dq, ddq)."""
MAX_CELL_CHARS = 64
"""Longest numeric cell or phase name accepted (a number needs at most ~25 characters)."""
MAX_ABS_VALUE = 1e12
"""Largest magnitude accepted in a numeric cell; beyond it physics overflows (e.g. ddq^2 terms)."""
MAX_EXPONENT = 400
"""Largest decimal exponent accepted in a rounded cell ("1e-320" is a double; "0e99999" says nothing of
the value's precision), whose last digit must also stand for a unit within a double's range."""
_BLOCK_ROWS = 4096


@dataclass(frozen=True)
class Rounding:
    """How much each cell of a file may differ from the value it was rounded from.

    Each entry is half a unit of the cell's last written digit ("0.001000" -> 5e-7), in the
    column's unit (float32: an order of magnitude is all that matters); an exact in-memory table
    has no Rounding.

    Attributes:
        t_s: (K,) [s].
        q, dq, ddq: (K, 4) [rad, rad/s, rad/s^2].
    """

    t_s: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray

    def take(self, index) -> "Rounding":
        return Rounding(self.t_s[index], self.q[index], self.dq[index], self.ddq[index])


@dataclass(frozen=True)
class TrajectoryTable:
    """A sampled trajectory (K samples).

    Attributes:
        t_s: (K,) time [s], strictly increasing.
        phase: (K,) phase names (str).
        payload_kg: (K,) payload carried [kg].
        tcp: (K, 2) TCP (x, z) [m].
        q, dq, ddq: (K, 4) joints (q1, q2, q3, q4) [rad, rad/s, rad/s^2].
        tau: (K, 2) predicted motor torques (tau2, tau3) [N m].
        rounding: the per-cell rounding of t, q, dq, ddq when read from a file (None: exact, in memory).
    """

    t_s: np.ndarray
    phase: np.ndarray
    payload_kg: np.ndarray
    tcp: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    rounding: Rounding | None = None

    def __post_init__(self):
        k = len(self.t_s)
        shapes = {"phase": (k,), "payload_kg": (k,), "tcp": (k, 2), "q": (k, 4), "dq": (k, 4), "ddq": (k, 4),
                  "tau": (k, 2)}
        if self.rounding is not None:
            shapes.update({"rounding.t_s": (k,), "rounding.q": (k, 4), "rounding.dq": (k, 4), "rounding.ddq": (k, 4)})
        for name, shape in shapes.items():
            obj = self
            for part in name.split("."):
                obj = getattr(obj, part)
            if np.shape(obj) != shape:
                raise InvalidInputError(name, f"expected shape {shape} for {k} samples, got {np.shape(obj)}")

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if len(self) else 0.0

    def take(self, index) -> "TrajectoryTable":
        """The rows selected by ``index`` (a slice, boolean mask or integer array)."""
        return TrajectoryTable(self.t_s[index], self.phase[index], self.payload_kg[index], self.tcp[index],
                               self.q[index], self.dq[index], self.ddq[index], self.tau[index],
                               None if self.rounding is None else self.rounding.take(index))

    def write_csv(self, path) -> Path:
        """Write the table to ``path`` atomically (temporary file + rename); returns the path."""
        path = Path(path)
        with atomic_output(path) as tmp, open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(COLUMNS)
            for k in range(len(self)):
                w.writerow([f"{self.t_s[k]:.9f}", self.phase[k], f"{self.payload_kg[k]:.12g}",
                            *(f"{v:.9g}" for v in self.tcp[k]), *(f"{v:.12g}" for v in self.q[k]),
                            *(f"{v:.12g}" for v in self.dq[k]), *(f"{v:.12g}" for v in self.ddq[k]),
                            *(f"{v:.6f}" for v in self.tau[k])])
        return path

    @classmethod
    def read_csv(cls, path) -> "TrajectoryTable":
        """Read and validate a trajectory CSV; raises TrajectoryFileError with a precise message.

        A plain file (what ``write_csv`` writes) is read by ``verify.table_plain`` (about 1.4x faster);
        any other is streamed through the ``csv`` module in blocks of ``_BLOCK_ROWS`` rows, each parsed
        column-wise by numpy, which reads unusual but valid files and names the line and column of a
        bad cell. Either keeps the memory at about twice the numeric data plus a few times one block
        of text (``verify.table_plain``), and both give the same table. Accepts a UTF-8 BOM.
        """
        path = Path(path)
        try:
            table = _read_plain(path)
            if table is not None:
                return table
            with path.open(newline="", encoding="utf-8-sig") as fh:
                return _read(path, csv.reader(fh, strict=True))
        except (OSError, UnicodeDecodeError) as exc:
            raise TrajectoryFileError(path, f"cannot read: {exc}") from exc


def cell_rounding(txt: str) -> float:
    """Half a unit of the last written digit of a decimal number ("1.250" -> 5e-4, "3e-2" -> 5e-3);
    0 for a zero without fraction digits ("0", "-0", "0e3": exact)."""
    e = txt.find("e")
    if e < 0:
        e = txt.find("E")
    mant, exp = (txt, 0) if e < 0 else (txt[:e], int(txt[e + 1:]))
    d = mant.find(".")
    decimals = 0 if d < 0 else len(mant) - d - 1
    if decimals == 0 and float(mant) == 0.0:
        return 0.0
    return 0.5 * 10.0 ** (exp - decimals)


def rounding_problem(txt: str) -> str | None:
    """Why the rounding of a rounded cell's text cannot be used, or None: an exponent beyond
    +-``MAX_EXPONENT``, or a last digit standing for a unit beyond a double's range (which a cell
    within ``MAX_ABS_VALUE`` and ``MAX_CELL_CHARS`` cannot reach: a safety net)."""
    e = txt.find("e")
    if e < 0:
        e = txt.find("E")
    if e >= 0 and abs(int(txt[e + 1:])) > MAX_EXPONENT:
        return f"exponent beyond +-{MAX_EXPONENT}"
    try:
        ok = math.isfinite(cell_rounding(txt))
    except OverflowError:
        ok = False
    return None if ok else "its last digit stands for a unit beyond the range of a double"


def _read(path: Path, reader) -> TrajectoryTable:
    header = None
    try:
        header = next(reader, None)
    except csv.Error as exc:
        raise TrajectoryFileError(path, f"line {reader.line_num}: not a valid CSV: {exc}") from None
    if header is None:
        raise TrajectoryFileError(path, "is empty (no header row)")
    header = [h.strip() for h in header]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        shown = ", ".join(h[:MAX_CELL_CHARS] for h in header[:40])
        raise TrajectoryFileError(path, f"missing column(s) {', '.join(missing)} (header has {shown})")
    layout = _Layout(path, [header.index(c) for c in NUMERIC_COLUMNS], header.index("phase"), len(header))
    blocks, rblocks, phases, names = [], [], [], {}
    rows, lines = [], []

    def flush():
        vals, rounding = _block(layout, rows, lines, phases, names)
        blocks.append(vals)
        rblocks.append(rounding)
        rows.clear()
        lines.clear()

    try:
        for r in reader:
            if len(r) != layout.width:
                if not any(c.strip() for c in r):
                    continue
                line = reader.line_num
                if rows:               # an error in an earlier row is reported first
                    flush()
                raise TrajectoryFileError(path, f"line {line}: {len(r)} fields, header has {layout.width}")
            rows.append(r)
            lines.append(reader.line_num)
            if len(rows) == _BLOCK_ROWS:
                flush()
    except csv.Error as exc:
        line = reader.line_num
        if rows:
            flush()
        raise TrajectoryFileError(path, f"line {line}: not a valid CSV: {exc}") from None
    if rows:
        flush()
    n = sum(len(b) for b in blocks)
    if n < 2:
        raise TrajectoryFileError(path, f"needs at least 2 samples, has {n}")
    data = np.concatenate(blocks)
    blocks.clear()                    # the blocks are in ``data`` now
    return _table(path, data, np.concatenate(rblocks), phases)


def _read_plain(path: Path) -> TrajectoryTable | None:
    """The table of a plain file (``verify.table_plain``), None for any other (read with ``csv`` then).
    A plain file whose rows are read but fail the checks across rows raises the error the ``csv`` path
    would (``_table``)."""
    with path.open("rb") as fh:
        line = fh.readline()
        if line.startswith(codecs.BOM_UTF8):
            line = line[len(codecs.BOM_UTF8):]
        if b'"' in line:
            return None
        try:
            header = [h.strip() for h in next(csv.reader([line.decode("utf-8")]), [])]
        except (UnicodeDecodeError, csv.Error):
            return None
        if any(c not in header for c in COLUMNS):
            return None
        got = read_plain(fh, PlainLayout(tuple(header.index(c) for c in NUMERIC_COLUMNS), header.index("phase"),
                                         tuple(_RIDX), len(header), MAX_CELL_CHARS, MAX_ABS_VALUE, MAX_EXPONENT))
    if got is None or len(got[0]) < 2:
        return None
    return _table(path, *got)


def _table(path: Path, data: np.ndarray, rdata: np.ndarray, phases: list) -> TrajectoryTable:
    """The table of (K, C) values in ``NUMERIC_COLUMNS`` order, their (K, R) rounding and K phase names,
    after the checks across rows (time strictly increasing, no negative payload)."""
    col = {c: data[:, j] for j, c in enumerate(NUMERIC_COLUMNS)}
    t = col["t_s"]
    dt = np.diff(t)
    if (dt <= 0).any():
        k = int(np.flatnonzero(dt <= 0)[0])
        raise TrajectoryFileError(path, f"time is not strictly increasing at sample {k + 2}: "
                                        f"t = {t[k + 1]:.9g} s after {t[k]:.9g} s")
    if (col["payload_kg"] < 0).any():
        k = int(np.flatnonzero(col["payload_kg"] < 0)[0])
        raise TrajectoryFileError(path, f"sample {k + 1}: negative payload_kg {col['payload_kg'][k]:g}")
    stack = lambda names: np.column_stack([col[n] for n in names])  # noqa: E731
    rounding = Rounding(t_s=rdata[:, 0], q=rdata[:, 1:5], dq=rdata[:, 5:9], ddq=rdata[:, 9:13])
    return TrajectoryTable(t_s=t, phase=np.asarray(phases, dtype=object), payload_kg=col["payload_kg"],
                           tcp=stack(("x_m", "z_m")), q=stack([f"{j}_rad" for j in JOINTS]),
                           dq=stack([f"d{j}_rad_s" for j in JOINTS]), ddq=stack([f"dd{j}_rad_s2" for j in JOINTS]),
                           tau=stack(("tau2_nm", "tau3_nm")), rounding=rounding)


@dataclass(frozen=True)
class _Layout:
    """Where a file's columns are: the numeric ones in ``NUMERIC_COLUMNS`` order, the phase name, the width."""

    path: Path
    numeric: list
    phase: int
    width: int


_RIDX = [NUMERIC_COLUMNS.index(c) for c in _ROUNDED]


def _block(layout: _Layout, rows: list, lines: list, phases: list, names: dict):
    """((K, C) values, (K, R) float32 rounding) of a block of rows, their phase names appended to ``phases``.

    Vectorised: numpy parses the cells as ``float`` does and the rounding is computed column-wise with
    numpy's string functions (exactly ``cell_rounding``); when any cell is out of bounds the rows are
    read one by one (``_row_values``), which raises the precise error of the first bad one."""
    raw = list(map(itemgetter(*layout.numeric), rows))
    names_in = [r[layout.phase].strip() for r in rows]
    vals = None
    if max(map(len, names_in)) <= MAX_CELL_CHARS:
        try:
            vals = np.array(raw, dtype=float)            # each cell as ``float(cell)`` reads it
        except ValueError:
            vals = None
    cells = None if vals is None else np.strings.strip(np.array(raw))     # ``str.strip`` of every cell
    rounding = None if vals is None else _rounding(cells[:, _RIDX], vals[:, _RIDX])
    if (vals is None or not np.isfinite(vals).all() or (np.abs(vals) > MAX_ABS_VALUE).any()
            or int(np.strings.str_len(cells).max()) > MAX_CELL_CHARS or not np.isfinite(rounding).all()):
        for r, line in zip(rows, lines):      # raises at the first bad cell
            _row_values(layout, r, line)
        raise TrajectoryFileError(layout.path, "a cell could not be read")     # pragma: no cover
    phases.extend(names.setdefault(n, n) for n in names_in)     # one string object per phase name
    return vals, rounding.astype(np.float32)


def _rounding(txt: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``cell_rounding`` of every cell of the string array ``txt`` (same shape; ``values`` their numbers);
    NaN or inf where ``rounding_problem`` finds one."""
    e = np.strings.find(txt, "e")
    e = np.where(e >= 0, e, np.strings.find(txt, "E"))
    length = np.strings.str_len(txt)
    mant_len = np.where(e >= 0, e, length)
    d = np.strings.find(txt, ".")
    d = np.where((d >= 0) & (d < mant_len), d, -1)
    decimals = np.where(d >= 0, mant_len - d - 1, 0)
    exp = np.zeros(txt.shape, dtype=np.int64)
    bad = np.zeros(txt.shape, dtype=bool)
    for k in zip(*np.nonzero(e >= 0)):           # the exponents, as ``int`` reads them
        v = int(str(txt[k])[int(e[k]) + 1:])
        if abs(v) > MAX_EXPONENT:
            bad[k] = True
        else:
            exp[k] = v
    out = half_units(exp, decimals, values)
    out[bad] = np.nan
    return out


def _row_values(layout: _Layout, r: list, line: int) -> list:
    """The numeric values of one row, each checked; TrajectoryFileError naming the line and column."""
    vals = []
    for c, i in zip(NUMERIC_COLUMNS, layout.numeric):
        txt = r[i].strip()
        if len(txt) > MAX_CELL_CHARS:
            raise TrajectoryFileError(layout.path, f"line {line}, column {c}: a {len(txt)}-character cell "
                                                   f"(at most {MAX_CELL_CHARS})")
        try:
            v = float(txt)
        except ValueError:
            raise TrajectoryFileError(layout.path, f"line {line}, column {c}: not a number: {txt!r}") from None
        if not math.isfinite(v):
            raise TrajectoryFileError(layout.path, f"line {line}, column {c}: {txt} (NaN or inf)")
        if abs(v) > MAX_ABS_VALUE:
            raise TrajectoryFileError(layout.path, f"line {line}, column {c}: {txt} is beyond the accepted "
                                                   f"magnitude {MAX_ABS_VALUE:g}")
        problem = rounding_problem(txt) if c in _ROUNDED else None
        if problem:
            raise TrajectoryFileError(layout.path, f"line {line}, column {c}: {txt}: {problem}")
        vals.append(v)
    name = r[layout.phase].strip()
    if len(name) > MAX_CELL_CHARS:
        raise TrajectoryFileError(layout.path, f"line {line}, column phase: a {len(name)}-character phase name "
                                               f"(at most {MAX_CELL_CHARS})")
    return vals
