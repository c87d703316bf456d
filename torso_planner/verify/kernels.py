"""The compiled kernels of trajectory sampling and of the between-samples bound, loaded on first use.

``sampling()`` is ``torso_planner.verify.sampling_jit`` and ``between()`` is
``torso_planner.verify.between_jit``, imported (with numba, then their machine code from numba's
cache, or compiled in a few seconds the first time) by the first call that needs them; None when the
numpy reference is to be used: numba not installed, ``TORSO_VERIFY_BACKEND=numpy``, or inside
``backend("numpy")``. The kernels give the reference's values bit for bit (tests/test_verify_speed.py),
so the choice changes the time taken, never a result.
"""
from __future__ import annotations

import contextlib
import importlib
import logging
import os

from torso_planner.errors import InvalidInputError

log = logging.getLogger(__name__)

BACKEND_ENV = "TORSO_VERIFY_BACKEND"
"""``auto`` (default: compiled when numba is installed) or ``numpy`` (the reference, never compiled)."""

_MODULES = {"sampling": "torso_planner.verify.sampling_jit", "between": "torso_planner.verify.between_jit"}
_loaded: dict = {}
_mode = [os.environ.get(BACKEND_ENV, "auto").strip().lower() or "auto"]


def _get(name: str):
    if _mode[0] == "numpy":
        return None
    try:
        return _loaded[name]
    except KeyError:
        pass
    try:
        mod = importlib.import_module(_MODULES[name])
    except ImportError:          # pragma: no cover - numba is a dependency
        log.info("numba is not installed: %s uses its numpy path", name)
        mod = None
    _loaded[name] = mod
    return mod


def sampling():
    """``torso_planner.verify.sampling_jit``, or None (the numpy path)."""
    return _get("sampling")


def between():
    """``torso_planner.verify.between_jit``, or None (the numpy path)."""
    return _get("between")


@contextlib.contextmanager
def backend(mode: str):
    """Within the block, use ``mode``: "numpy" (the reference) or "auto" (compiled when available): tests, benchmarks."""
    if mode not in ("auto", "numpy"):
        raise InvalidInputError("mode", f"expected auto or numpy, got {mode!r}")
    old = _mode[0]
    _mode[0] = mode
    try:
        yield
    finally:
        _mode[0] = old


__all__ = ["sampling", "between", "backend", "BACKEND_ENV"]
