"""The compiled kernels (optional): the per-point test of ``point_test`` and the constraint table of
``point_columns``, compiled with numba.

``point_test.static_valid`` and ``point_valid`` -- and the constraint tests they call -- are
compiled as they are (the same bytecode, re-bound to compiled copies of the same functions), so
the kernel performs the operations of the pure-Python path and of the numpy reference in the same
order, and decides the same way (IEEE arithmetic, no fast-math: tested on random and boundary
points). The batch kernel runs every test but the clearance margin branch-free over all points
(vectorized), then the clearance margin on the points that passed; a few points take the per-point
test. ``point_columns.point_columns`` is compiled the same way into the table, clearance and
binding kernels (``Workspace.constraint_table`` / ``clearance`` / ``binding``: the numpy values bit
for bit), and ``_capacity_rows`` is the loop of ``capacity.payload_capacity_kg``. Every kernel checks
the values it reads: it returns False when a coordinate is not finite, and the caller then
validates the input (``validate.as_points``), which raises -- so the callers pass float64 arrays as
they are, without a validation pass of their own (``kernel``, ``active``).

numba is optional: without it (or with ``TORSO_FEASIBILITY_BACKEND=numpy``) ``available()`` is
False and the Workspace uses its numpy path. The first use in a process imports numba and
compiles the kernels (about 1-3 s), or loads them from numba's cache (about 0.4 s); the cache is
keyed by a fingerprint of every source file the kernels are made of, so an edit of a constraint
recompiles them.
"""
from __future__ import annotations

import contextlib
import logging
import math
import os
import threading
import types
from pathlib import Path

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.numba_cache import key_cache
from torso_planner.workspace import point_columns, point_test
from torso_planner.workspace.constraints.clearance import arc_too_close, too_close_xz
from torso_planner.workspace.constraints.elbow import elbow_xz
from torso_planner.workspace.constraints.joint_sector import sector_holds
from torso_planner.workspace.constraints.q3_range import r2_within
from torso_planner.workspace.constraints.tau2 import tau2_holds
from torso_planner.workspace.constraints.tau3 import tau3_holds

log = logging.getLogger(__name__)

BACKEND_ENV = "TORSO_FEASIBILITY_BACKEND"
"""``auto`` (default: compiled when numba is installed), ``numpy`` (never compile) or ``compiled``."""

_HERE = Path(__file__).resolve().parent
KERNEL_SOURCES = ("compiled.py", "point_test.py", "point_columns.py", "constraints/elbow.py", "constraints/q3_range.py",
                  "constraints/joint_sector.py", "constraints/tau2.py", "constraints/tau3.py",
                  "constraints/clearance.py")
"""Every source file the kernels are compiled from (their cache key is a hash of these files)."""
_lock = threading.Lock()
_kernels: dict = {}
_static_valid = _arc_too_close = _point_valid = _point_columns = _width = _np_min = _np_max = None
"""Compiled copies of the constraint functions the entry points call (set by ``_build``)."""


SMALL_N = 16
"""``_valid_flat`` runs the per-point test (``point_valid``) on batches of at most this many points."""


def _valid_flat(arr, out, p, rows):
    """out[i] = point_valid(x_i, z_i) of C-contiguous (n, 2) (or (2,): n = 1) points [m]; out: (n,) bool (compiled).

    Returns False if some coordinate is not finite (its point is invalid: the caller raises). Up to
    ``SMALL_N`` points, the per-point test; above, every test but the clearance margin runs
    branch-free over all points (vectorized), then the points that pass are packed into contiguous
    buffers and tested against the arcs one at a time, again branch-free (the same decisions: tested).
    """
    flat = arr.reshape(-1)
    n = out.shape[0]
    bad = False
    if n <= SMALL_N:                                # a few points: the per-point test, no buffers
        for i in range(n):
            x = flat[2 * i]
            z = flat[2 * i + 1]
            out[i] = _point_valid(x, z, p, rows)
            bad |= ((x - x) != 0.0) | ((z - z) != 0.0)
        return not bad
    for i in range(n):
        x = flat[2 * i]
        z = flat[2 * i + 1]
        out[i] = _static_valid(x, z, p)
        bad |= ((x - x) != 0.0) | ((z - z) != 0.0)      # inf - inf and NaN - NaN are NaN
    d2 = p[19]
    if d2 > 0.0 and rows.shape[0] > 0:
        idx = np.empty(n, dtype=np.int64)
        m = 0
        for i in range(n):                          # branch-free compaction of the passing points
            idx[m] = i
            m += out[i]
        xs = np.empty(m)
        zs = np.empty(m)
        close = np.zeros(m, dtype=np.bool_)
        for j in range(m):
            xs[j] = flat[2 * idx[j]]
            zs[j] = flat[2 * idx[j] + 1]
        for k in range(rows.shape[0]):
            r = rows[k]
            cx, cz, lo2, hi2, n0x, n0z, n1x, n1z = r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7]
            union, e0x, e0z, e1x, e1z = r[8], r[9], r[10], r[11], r[12]
            for j in range(m):
                close[j] = close[j] | _arc_too_close(xs[j], zs[j], cx, cz, lo2, hi2, n0x, n0z, n1x, n1z, union,
                                                     e0x, e0z, e1x, e1z, d2)
        for j in range(m):
            out[idx[j]] = not close[j]
    return not bad


def _table_flat(arr, tab, arcs, tp):
    """tab[i] = point_columns(x_i, z_i); tab: (n, width) (compiled). False: a coordinate is not finite."""
    col = np.empty(tab.shape[1])
    flat = arr.reshape(-1)
    bad = False
    for i in range(tab.shape[0]):
        x = flat[2 * i]
        z = flat[2 * i + 1]
        bad |= ((x - x) != 0.0) | ((z - z) != 0.0)
        _point_columns(x, z, arcs, tp, col)
        for k in range(col.shape[0]):
            tab[i, k] = col[k]
    return not bad


def columns_width(tp):
    """Columns of a ``point_columns`` row (``PointColumns.width``); compiled as ``_width``."""
    return int(tp[2]) + (1 if tp[14] > 0.0 else 0) + 4


def _clearance_flat(arr, out, arcs, tp):
    """out[i] = the minimum of point_columns (the clearance [m]) (compiled). False: a coordinate is not finite."""
    width = _width(tp)
    col = np.empty(width)
    flat = arr.reshape(-1)
    bad = False
    for i in range(out.shape[0]):
        x = flat[2 * i]
        z = flat[2 * i + 1]
        bad |= ((x - x) != 0.0) | ((z - z) != 0.0)
        _point_columns(x, z, arcs, tp, col)
        best = col[0]
        for k in range(1, width):
            best = _np_min(best, col[k])                  # base.min_rows
        out[i] = best
    return not bad


def _binding_flat(arr, out, arcs, tp):
    """out[i] = the first argmin of point_columns (the binding column, int8) (compiled). False: not finite."""
    width = _width(tp)
    col = np.empty(width)
    flat = arr.reshape(-1)
    bad = False
    for i in range(out.shape[0]):
        x = flat[2 * i]
        z = flat[2 * i + 1]
        bad |= ((x - x) != 0.0) | ((z - z) != 0.0)
        _point_columns(x, z, arcs, tp, col)
        best, arg = col[0], 0
        for k in range(1, width):
            if col[k] < best:                             # base.argmin_rows: the first index on ties
                arg = k
            best = _np_min(best, col[k])
        out[i] = arg
    return not bad


def _capacity_rows(j, reach, c, cap):
    """cap[n] = ``capacity.payload_capacity_kg`` from the Jacobian j[n] (2, 2) of a point (compiled): the
    same operations as its numpy loop, point by point (``point_columns.np_minimum``/``np_maximum``: numpy's
    NaN rules). ``c``: g, a_m, f_m, t_m, upper-body mass, then (lo, hi) of tau2 and tau3."""
    g, a, f, tm, ub = c[0], c[1], c[2], c[3], c[4]
    for n in range(cap.shape[0]):
        m_lo, m_hi, ok = -math.inf, math.inf, reach[n]
        for i in range(2):
            jz = j[n, 1, i]
            jn = math.sqrt(j[n, 0, i] * j[n, 0, i] + j[n, 1, i] * j[n, 1, i])
            coef, rhs = g * jz + a * jn, (c[6 + 2 * i] - tm) - f * jn           # coef M <= rhs
            if coef > 0.0:
                m_hi = _np_min(m_hi, rhs / coef)
            elif coef < 0.0:
                m_lo = _np_max(m_lo, rhs / coef)
            ok = ok and not (coef == 0.0 and rhs < 0.0)
            coef, rhs = g * jz - a * jn, (c[5 + 2 * i] + tm) + f * jn           # coef M >= rhs
            if coef > 0.0:
                m_lo = _np_max(m_lo, rhs / coef)
            elif coef < 0.0:
                m_hi = _np_min(m_hi, rhs / coef)
            ok = ok and not (coef == 0.0 and rhs > 0.0)
        ok = ok and (m_hi >= ub) and (m_lo <= m_hi) and (m_lo <= ub)
        cap[n] = m_hi - ub if ok else -math.inf


def _valid_point(x, z, p, rows):
    """point_valid(x, z) (compiled)."""
    return _point_valid(x, z, p, rows)


def _build():
    """Compile (or load from the cache) the kernels: module globals ``_static_valid`` ... are set to
    compiled copies of the constraint functions first, so the cached entry points see them."""
    import numba      # optional: the numpy path is used without it

    cache = key_cache(numba, __name__, [_HERE / rel for rel in KERNEL_SOURCES])
    jit = numba.njit(inline="always", nogil=True)
    env = {"math": math, "elbow_xz": jit(elbow_xz), "r2_within": jit(r2_within), "sector_holds": jit(sector_holds),
           "tau2_holds": jit(tau2_holds), "tau3_holds": jit(tau3_holds), "arc_too_close": jit(arc_too_close)}

    def rebind(fn):
        return jit(types.FunctionType(fn.__code__, env, fn.__name__, fn.__defaults__))

    env["too_close_xz"] = rebind(too_close_xz)
    env["static_valid"] = rebind(point_test.static_valid)
    env["np_minimum"], env["np_maximum"] = jit(point_columns.np_minimum), jit(point_columns.np_maximum)
    env["arc_distance_xz"] = rebind(point_columns.arc_distance_xz)
    g = globals()
    g["_static_valid"], g["_arc_too_close"] = env["static_valid"], env["arc_too_close"]
    g["_point_valid"] = rebind(point_test.point_valid)
    g["_point_columns"] = rebind(point_columns.point_columns)
    g["_width"], g["_np_min"], g["_np_max"] = jit(columns_width), env["np_minimum"], env["np_maximum"]
    entry = numba.njit(nogil=True, cache=cache)
    return {"valid": entry(_valid_flat), "point": entry(_valid_point),
            "table": entry(_table_flat), "clearance": entry(_clearance_flat), "binding": entry(_binding_flat),
            "capacity": entry(_capacity_rows)}


_ENV_MODE = os.environ.get(BACKEND_ENV, "auto").strip().lower() or "auto"
"""``BACKEND_ENV`` as read at import."""


def _mode() -> str:
    return _kernels.get("forced") or _ENV_MODE


def available() -> bool:
    """True when the compiled kernel is used: numba importable and not switched off (``BACKEND_ENV``, ``backend``)."""
    if "fns" in _kernels and not _kernels.get("forced"):
        return _ENV_MODE != "numpy"                # the fast answer of every call after the first
    mode = _mode()
    if mode == "numpy":
        return False
    if "fns" not in _kernels:
        with _lock:
            if "fns" not in _kernels and "missing" not in _kernels:
                try:
                    _kernels["fns"] = _build()
                except ImportError:
                    _kernels["missing"] = True
                    log.info("numba is not installed: Workspace.valid uses its numpy path")
    if "fns" not in _kernels and mode == "compiled" and not _kernels.get("warned"):
        _kernels["warned"] = True
        log.warning("%s=compiled but numba is not installed: using the numpy path", BACKEND_ENV)
    return "fns" in _kernels


def active() -> dict | None:
    """The compiled entry points (``kernel``'s names) when the compiled kernel is used now, else None.

    The cheap check of every call (the small-call paths of ``Workspace``): resolved once, again after
    ``backend`` changes the mode."""
    live = _live[0]
    if live is _UNRESOLVED:
        live = _live[0] = _kernels["fns"] if available() else None
    return live


_UNRESOLVED = object()
_live = [_UNRESOLVED]
"""``active()``'s answer, or ``_UNRESOLVED`` (until the first call and after every change of mode)."""


def loaded() -> bool:
    """True when the compiled kernel is in use and already built in this process (a cheap check)."""
    return "fns" in _kernels and _mode() != "numpy"


@contextlib.contextmanager
def backend(mode: str):
    """Within the block, use ``mode``: "numpy" (never compiled), "auto" or "compiled" (tests, benchmarks)."""
    if mode not in ("auto", "numpy", "compiled"):
        raise InvalidInputError("mode", f"expected auto, numpy or compiled, got {mode!r}")
    old = _kernels.get("forced")
    _kernels["forced"] = mode
    _live[0] = _UNRESOLVED
    try:
        yield
    finally:
        _kernels["forced"] = old
        _live[0] = _UNRESOLVED


def numpy_unless_loaded():
    """A context for a one-off batch (a figure's grid, an execution's metrics): the numpy path unless
    the compiled kernel is already loaded in this process. Tens of thousands of points take a few
    milliseconds in numpy, loading the kernel from numba's cache in a fresh process about 0.4 s; both
    give the same values bit for bit."""
    return contextlib.nullcontext() if loaded() else backend("numpy")


def kernel(name: str):
    """The compiled entry point ``name`` (``available()`` must be True): "valid", "point", "table", "clearance",
    "binding". Each takes C-contiguous float64 (n, 2) points (or one (2,) point) and returns False when a
    coordinate is not finite."""
    return _kernels["fns"][name]


def warm_up() -> bool:
    """Make the first compiled call of this process now (numba's run-time start, about 0.2 s): worker
    processes forked afterwards start with it done. False (nothing done) without the compiled kernel."""
    fns = active()
    if fns is not None:
        fns["valid"](np.zeros((1, 2)), np.empty(1, dtype=np.bool_), np.zeros(len(point_test.PARAMS)), np.zeros((0, 13)))
    return fns is not None


def valid_points(arr: np.ndarray, p: np.ndarray, rows: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """(n,) bool ``valid`` of C-contiguous (n, 2) float64 points [m] with packed parameters (``PointTest``).

    Raises ValueError if a coordinate is not finite (validate first: ``validate.as_points``)."""
    if out is None:
        out = np.empty(arr.shape[0], dtype=bool)
    if not _kernels["fns"]["valid"](arr, out, p, rows):
        raise ValueError("valid_points: a coordinate is not finite")
    return out


def point_function(p: np.ndarray, rows: np.ndarray):
    """``f(x, z) -> bool`` on plain floats [m]: the compiled ``point_valid`` with these parameters."""
    valid_point = _kernels["fns"]["point"]

    def f(x: float, z: float) -> bool:
        return valid_point(x, z, p, rows)

    return f
