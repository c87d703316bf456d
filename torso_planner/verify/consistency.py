"""Kinematic consistency of a trajectory table: q, dq, ddq must fit together (trapezoidal steps).

Part of ``torso check`` (``torso_planner.verify.check``): scaling the ddq columns down, which would
hide torque, is caught here.
"""
from __future__ import annotations

import numpy as np

from torso_planner.verify.report import Violation
from torso_planner.verify.table import TrajectoryTable

DENSE_STEP_S = 2e-3
"""Steps up to this are dense enough (>= 500 Hz) for a tight q/dq/ddq consistency check [s]."""
CHUNK_ROWS = 1 << 17
"""Rows per block of the per-sample checks (bounds their memory on long files)."""
MAX_ROUNDING = {"t_s": (5e-7, "s"), "q": (5e-5, "rad"), "dq": (5e-4, "rad/s"), "ddq": (5e-4, "rad/s^2")}
"""The coarsest rounding (half a unit of a cell's last digit) a file may claim per column group, with its
unit: times to 1 us, angles to 1e-4 rad, speeds and accelerations to 1e-3. A cell's rounding widens
the consistency tolerance, so a coarser cell could hide torque: within these, an acceleration may be
off by 5e-4 rad/s^2 (about 0.01 N m on Justin's hip) and an angle by 5e-5 rad (about 0.02 N m of
gravity torque). ``write_csv`` writes times to 1 ns and the joints to 12 significant digits."""
_SLACK = 1.0 + 1e-6
"""The rounding is stored as float32: a cell exactly at its bound passes."""


def _rounding_bounds(table: TrajectoryTable):
    """Per-cell bounds on how far t, q, dq, ddq may be from the values they were written from.

    The file's own rounding (``TrajectoryTable.rounding``: half a unit of each cell's last digit)
    plus float64 representation (4 ulp); an in-memory table has only the latter.
    """
    eps = 4.0 * np.finfo(float).eps
    r = table.rounding
    out = []
    for name in ("t_s", "q", "dq", "ddq"):
        v = getattr(table, name)
        b = eps * np.abs(v)
        if r is not None:
            b = b + getattr(r, name)
        out.append(b)
    return out


def precision_violations(table: TrajectoryTable) -> list[Violation]:
    """Cells written more coarsely than ``MAX_ROUNDING`` allows: the first of each column (a file read
    from disk; an in-memory table has no rounding)."""
    r = table.rounding
    if r is None:
        return []
    out = []
    for name, (bound, unit) in MAX_ROUNDING.items():
        cells = np.asarray(getattr(r, name), dtype=float).reshape(len(table), -1)
        for j in range(cells.shape[1]):
            bad = np.flatnonzero(cells[:, j] > bound * _SLACK)
            if bad.size:
                k = int(bad[0])
                what = name if name == "t_s" else f"{name}{j + 1}"
                t = float(table.t_s[k])
                out.append(Violation(t, f"precision {what}", float(cells[k, j]),
                                     f"t = {t:.3f} s: {what} is written to +-{cells[k, j]:.3g} {unit} (half its last "
                                     f"digit) in {bad.size} sample(s); it must be given to +-{bound:g} {unit} or "
                                     "finer to be checked: write more digits", family="kinematic_consistency"))
    return out


def consistency_violations(table: TrajectoryTable) -> list[Violation]:
    """q, dq, ddq must fit together: trapezoidal integration between neighbouring samples.

    Every cell must also be written finely enough (``precision_violations``): a coarse cell widens
    the tolerance below.

    Tolerance model, per step k -> k+1 of length h and joint j (all terms are bounds):

    * trajectory model: the trapezoidal rule is exact for constant or linear acceleration, so
      only acceleration *jumps* inside a step (TOPP-RA's piecewise-constant path acceleration)
      make an error: at most 0.5 h^2 J for q and h J for dq, J the largest ddq jump of the step and
      its two neighbours, doubled for steps that hold several jumps; plus floors of 1e-5 rad,
      1e-5 rad/s for smooth curvature;
    * the file's rounding (``_rounding_bounds``: e_t, e_q, e_dq, e_ddq per cell): the step error
      of q can move by e_q[k] + e_q[k+1] + (e_t[k] + e_t[k+1]) |dq[k] + dq[k+1]| / 2
      + h (e_dq[k] + e_dq[k+1]) / 2, and likewise one derivative down for dq.

    It does not grow with |ddq| itself (only with the file's own time rounding times |ddq|), so
    scaling the ddq columns down, which would hide torque, is caught: at 1 kHz with times written
    to 1 ns, a 1 % scaling is far above the tolerance.
    """
    out: dict = {"q vs dq": [], "dq vs ddq": []}
    n = len(table)
    for a in range(0, n - 1, CHUNK_ROWS):           # chunks of steps a..b-1 with one row of context each side
        b = min(a + CHUNK_ROWS, n - 1)
        lo, hi = max(a - 1, 0), min(b + 2, n)
        sub = table.take(slice(lo, hi))
        for what, err, tol in _step_errors(sub):
            err, tol = err[a - lo:b - lo], tol[a - lo:b - lo]
            for k, j in np.argwhere(~(err <= tol))[:5 - len(out[what])]:
                t = float(table.t_s[a + k + 1])
                out[what].append(Violation(t, f"consistency {what} q{j + 1}", float(err[k, j]),
                                           f"t = {t:.3f} s: q{j + 1} samples are inconsistent ({what}: "
                                           f"step error {err[k, j]:.2e} above tolerance {tol[k, j]:.2e})", family="kinematic_consistency"))
    return precision_violations(table) + out["q vs dq"] + out["dq vs ddq"]


def _step_errors(table: TrajectoryTable):
    """(what, error (K-1, 4), tolerance (K-1, 4)) of the trapezoidal steps of ``table``."""
    h = np.diff(table.t_s)[:, None]
    q, dq, ddq = table.q, table.dq, table.ddq
    e_t, e_q, e_dq, e_ddq = _rounding_bounds(table)
    e_h = (e_t[1:] + e_t[:-1])[:, None]
    jump = np.abs(np.diff(ddq, axis=0))
    # a step can hold several acceleration jumps: take the largest jump of the step and its two
    # neighbours, and allow twice the single-jump error
    jn = jump.copy()
    jn[1:] = np.maximum(jn[1:], jump[:-1])
    jn[:-1] = np.maximum(jn[:-1], jump[1:])
    err_q = np.abs(np.diff(q, axis=0) - h * 0.5 * (dq[1:] + dq[:-1]))
    err_v = np.abs(np.diff(dq, axis=0) - h * 0.5 * (ddq[1:] + ddq[:-1]))
    tol_q = (1e-5 + 0.5 * h ** 2 * jn + (e_q[1:] + e_q[:-1]) + e_h * 0.5 * np.abs(dq[1:] + dq[:-1])
             + 0.5 * h * (e_dq[1:] + e_dq[:-1]))
    tol_v = (1e-5 + h * jn + (e_dq[1:] + e_dq[:-1]) + e_h * 0.5 * np.abs(ddq[1:] + ddq[:-1])
             + 0.5 * h * (e_ddq[1:] + e_ddq[:-1]))
    # Coarser than DENSE_STEP_S, a step can hide whole TOPP-RA grid intervals (short bursts of
    # acceleration that no sample sees), so there the tolerance also admits accelerations of twice
    # the size seen within three steps. Such a file cannot prove its ddq columns (see ``CheckResult.notes``).
    coarse = h > DENSE_STEP_S
    if coarse.any():
        from scipy.ndimage import maximum_filter1d   # heavy import, needed only for coarse files
        a = np.abs(ddq)
        an = np.maximum(a[1:], a[:-1])
        an = maximum_filter1d(an, size=7, axis=0, mode="nearest")    # the largest |ddq| within 3 steps
        tol_q = np.where(coarse, tol_q + h ** 2 * an, tol_q)
        tol_v = np.where(coarse, tol_v + 3e-3 + 2.0 * h * an, tol_v)
    return (("q vs dq", err_q, tol_q), ("dq vs ddq", err_v, tol_v))
