"""The compiled batch kernel (optional): the per-point test of ``point_test`` compiled with numba.

``point_test.static_valid`` and ``point_valid`` -- and the constraint tests they call -- are
compiled as they are (the same bytecode, re-bound to compiled copies of the same functions), so
the kernel performs the operations of the pure-Python path and of the numpy reference in the same
order, and decides the same way (IEEE arithmetic, no fast-math: tested on random and boundary
points). The batch kernel runs every test but the clearance margin branch-free over all points
(vectorized), then the clearance margin on the points that passed.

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
from torso_planner.workspace import point_test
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
KERNEL_SOURCES = ("compiled.py", "point_test.py", "constraints/elbow.py", "constraints/q3_range.py",
            "constraints/joint_sector.py", "constraints/tau2.py", "constraints/tau3.py", "constraints/clearance.py")
"""Every source file the kernels are compiled from (their cache key is a hash of these files)."""
_lock = threading.Lock()
_kernels: dict = {}


def _valid_flat(flat, out, p, rows):
    """out[i] = point_valid(flat[2 i], flat[2 i + 1]); flat: (2 n,) points [m], out: (n,) bool (compiled).

    Every test but the clearance margin runs branch-free over all points (vectorized); the points
    that pass are then packed into contiguous buffers and tested against the arcs one at a time,
    again branch-free.
    """
    n = out.shape[0]
    for i in range(n):
        out[i] = _static_valid(flat[2 * i], flat[2 * i + 1], p)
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
    g = globals()
    g["_static_valid"], g["_arc_too_close"] = env["static_valid"], env["arc_too_close"]
    g["_point_valid"] = rebind(point_test.point_valid)
    entry = numba.njit(nogil=True, cache=cache)
    return entry(_valid_flat), entry(_valid_point)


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
    try:
        yield
    finally:
        _kernels["forced"] = old


def valid_points(arr: np.ndarray, p: np.ndarray, rows: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """(n,) bool ``valid`` of C-contiguous (n, 2) float64 points [m] with packed parameters (``PointTest``)."""
    valid_flat, _ = _kernels["fns"]
    n = arr.shape[0]
    if out is None:
        out = np.empty(n, dtype=bool)
    valid_flat(arr.reshape(-1), out, p, rows)
    return out


def point_function(p: np.ndarray, rows: np.ndarray):
    """``f(x, z) -> bool`` on plain floats [m]: the compiled ``point_valid`` with these parameters."""
    _, valid_point = _kernels["fns"]

    def f(x: float, z: float) -> bool:
        return valid_point(x, z, p, rows)

    return f
