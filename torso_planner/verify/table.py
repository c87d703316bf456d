"""The trajectory file format: a CSV with named columns and units, read back with full validation.

One row per sample, time strictly increasing. Columns (units in the names):

    t_s, phase, payload_kg, x_m, z_m, q1_rad .. q4_rad, dq1_rad_s .. dq4_rad_s,
    ddq1_rad_s2 .. ddq4_rad_s2, tau2_nm, tau3_nm

``tau2_nm`` / ``tau3_nm`` are the *predicted* motor torques; ``torso check`` recomputes them
from q, dq, ddq and the payload and compares.

Rounding: a number written as text stands for every value that rounds to it. The reader records,
for each cell of t, q, dq and ddq, half a unit of its last written digit (``Rounding``), so that the
consistency check can allow for exactly the rounding of *this* file, not a guessed precision.
``write_csv`` writes t with 9 decimals (1 ns) and the joint columns with 12 significant digits.

Files are written atomically (a temporary file in the same directory, then renamed), so a reader
sees either the old file or the complete new one, never a truncated one.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from torso_planner.files import atomic_output

from torso_planner.errors import InvalidInputError, TrajectoryFileError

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
_BLOCK_ROWS = 16384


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

        Streams the file (memory about twice the numeric data, not the text). Accepts a UTF-8 BOM.
        """
        path = Path(path)
        try:
            with path.open(newline="", encoding="utf-8-sig") as fh:
                return _read(path, csv.reader(fh, strict=True))
        except (OSError, UnicodeDecodeError) as exc:
            raise TrajectoryFileError(path, f"cannot read: {exc}") from exc


def cell_rounding(txt: str) -> float:
    """Half a unit of the last written digit of a decimal number ("1.250" -> 5e-4, "3e-2" -> 5e-3)."""
    e = txt.find("e")
    if e < 0:
        e = txt.find("E")
    mant, exp = (txt, 0) if e < 0 else (txt[:e], int(txt[e + 1:]))
    d = mant.find(".")
    decimals = 0 if d < 0 else len(mant) - d - 1
    return 0.5 * 10.0 ** (exp - decimals)


def _read(path: Path, reader) -> TrajectoryTable:
    try:
        header = next(reader, None)
        if header is None:
            raise TrajectoryFileError(path, "is empty (no header row)")
        header = [h.strip() for h in header]
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            shown = ", ".join(h[:MAX_CELL_CHARS] for h in header[:40])
            raise TrajectoryFileError(path, f"missing column(s) {', '.join(missing)} (header has {shown})")
        idx = [header.index(c) for c in NUMERIC_COLUMNS]
        ridx = [NUMERIC_COLUMNS.index(c) for c in _ROUNDED]
        i_phase = header.index("phase")
        width = len(header)
        blocks, rblocks, buf, rbuf, phases, names = [], [], [], [], [], {}
        for r in reader:
            line = reader.line_num
            if len(r) != width:
                if not any(c.strip() for c in r):
                    continue
                raise TrajectoryFileError(path, f"line {line}: {len(r)} fields, header has {width}")
            cells = [r[i].strip() for i in idx]
            vals = []
            for c, txt in zip(NUMERIC_COLUMNS, cells):
                if len(txt) > MAX_CELL_CHARS:
                    raise TrajectoryFileError(path, f"line {line}, column {c}: a {len(txt)}-character cell "
                                                    f"(at most {MAX_CELL_CHARS})")
                try:
                    v = float(txt)
                except ValueError:
                    raise TrajectoryFileError(path, f"line {line}, column {c}: not a number: {txt!r}") from None
                if not math.isfinite(v):
                    raise TrajectoryFileError(path, f"line {line}, column {c}: {txt} (NaN or inf)")
                if abs(v) > MAX_ABS_VALUE:
                    raise TrajectoryFileError(path, f"line {line}, column {c}: {txt} is beyond the accepted "
                                                    f"magnitude {MAX_ABS_VALUE:g}")
                vals.append(v)
            name = r[i_phase].strip()
            if len(name) > MAX_CELL_CHARS:
                raise TrajectoryFileError(path, f"line {line}, column phase: a {len(name)}-character phase name "
                                                f"(at most {MAX_CELL_CHARS})")
            phases.append(names.setdefault(name, name))     # one string object per phase name
            buf.append(vals)
            rbuf.append([cell_rounding(cells[j]) for j in ridx])
            if len(buf) == _BLOCK_ROWS:
                blocks.append(np.array(buf))
                rblocks.append(np.array(rbuf, dtype=np.float32))
                buf, rbuf = [], []
    except csv.Error as exc:
        raise TrajectoryFileError(path, f"line {reader.line_num}: not a valid CSV: {exc}") from None
    if buf:
        blocks.append(np.array(buf))
        rblocks.append(np.array(rbuf, dtype=np.float32))
    n = sum(len(b) for b in blocks)
    if n < 2:
        raise TrajectoryFileError(path, f"needs at least 2 samples, has {n}")
    data = np.concatenate(blocks)
    del blocks
    rdata = np.concatenate(rblocks)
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
