"""The trajectory file format: a CSV with named columns and units, read back with full validation.

One row per sample, time strictly increasing. Columns (units in the names):

    t_s, phase, payload_kg, x_m, z_m, q1_rad .. q4_rad, dq1_rad_s .. dq4_rad_s,
    ddq1_rad_s2 .. ddq4_rad_s2, tau2_nm, tau3_nm

``tau2_nm`` / ``tau3_nm`` are the *predicted* motor torques; ``torso check`` recomputes them
from q, dq, ddq and the payload and compares.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import TrajectoryFileError

JOINTS = ("q1", "q2", "q3", "q4")
NUMERIC_COLUMNS = (("t_s", "payload_kg", "x_m", "z_m")
                   + tuple(f"{j}_rad" for j in JOINTS)
                   + tuple(f"d{j}_rad_s" for j in JOINTS)
                   + tuple(f"dd{j}_rad_s2" for j in JOINTS)
                   + ("tau2_nm", "tau3_nm"))
COLUMNS = ("t_s", "phase") + NUMERIC_COLUMNS[1:]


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
    """

    t_s: np.ndarray
    phase: np.ndarray
    payload_kg: np.ndarray
    tcp: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if len(self) else 0.0

    def write_csv(self, path) -> Path:
        path = Path(path)
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(COLUMNS)
            for k in range(len(self)):
                row = [f"{self.t_s[k]:.6f}", self.phase[k], f"{self.payload_kg[k]:g}",
                       *(f"{v:.9g}" for v in self.tcp[k]), *(f"{v:.12g}" for v in self.q[k]),
                       *(f"{v:.12g}" for v in self.dq[k]), *(f"{v:.12g}" for v in self.ddq[k]),
                       *(f"{v:.6f}" for v in self.tau[k])]
                w.writerow(row)
        return path

    @classmethod
    def read_csv(cls, path) -> "TrajectoryTable":
        """Read and validate a trajectory CSV; raises TrajectoryFileError with a precise message."""
        path = Path(path)
        try:
            with path.open(newline="") as fh:
                rows = list(csv.reader(fh))
        except (OSError, UnicodeDecodeError) as exc:
            raise TrajectoryFileError(path, f"cannot read: {exc}") from exc
        if not rows:
            raise TrajectoryFileError(path, "is empty (no header row)")
        header = [h.strip() for h in rows[0]]
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            raise TrajectoryFileError(path, f"missing column(s) {', '.join(missing)} (header has {', '.join(header)})")
        body = [r for r in rows[1:] if any(c.strip() for c in r)]
        if len(body) < 2:
            raise TrajectoryFileError(path, f"needs at least 2 samples, has {len(body)}")
        idx = {c: header.index(c) for c in COLUMNS}
        data = np.empty((len(body), len(NUMERIC_COLUMNS)))
        phase = []
        for k, r in enumerate(body):
            if len(r) != len(header):
                raise TrajectoryFileError(path, f"line {k + 2}: {len(r)} fields, header has {len(header)}")
            phase.append(r[idx["phase"]].strip())
            for j, c in enumerate(NUMERIC_COLUMNS):
                txt = r[idx[c]].strip()
                try:
                    v = float(txt)
                except ValueError:
                    raise TrajectoryFileError(path, f"line {k + 2}, column {c}: not a number: {txt!r}") from None
                if not math.isfinite(v):
                    raise TrajectoryFileError(path, f"line {k + 2}, column {c}: {txt} (NaN or inf)")
                data[k, j] = v
        col = {c: data[:, j] for j, c in enumerate(NUMERIC_COLUMNS)}
        t = col["t_s"]
        dt = np.diff(t)
        if (dt <= 0).any():
            k = int(np.flatnonzero(dt <= 0)[0])
            raise TrajectoryFileError(path, f"time is not strictly increasing at line {k + 3}: "
                                      f"t = {t[k + 1]:g} s after {t[k]:g} s")
        if (col["payload_kg"] < 0).any():
            k = int(np.flatnonzero(col["payload_kg"] < 0)[0])
            raise TrajectoryFileError(path, f"line {k + 2}: negative payload_kg {col['payload_kg'][k]:g}")
        stack = lambda names: np.column_stack([col[n] for n in names])  # noqa: E731
        return cls(t_s=t, phase=np.asarray(phase, dtype=object), payload_kg=col["payload_kg"],
                   tcp=stack(("x_m", "z_m")), q=stack([f"{j}_rad" for j in JOINTS]),
                   dq=stack([f"d{j}_rad_s" for j in JOINTS]), ddq=stack([f"dd{j}_rad_s2" for j in JOINTS]),
                   tau=stack(("tau2_nm", "tau3_nm")))
