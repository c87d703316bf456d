"""The compiled kernels of trajectory sampling and of the dense verification, loaded on first use.

``sampling()`` is ``torso_planner.retime.sampling_jit`` (the time law and the path at given times:
``TimeLawSampling.sample`` and ``sample_derivatives``); ``load(module)`` imports another kernel module
under the same switch (``torso_planner.verify.kernels.between()``, the bounds between samples). A
module is imported (with numba, then its machine code from numba's cache, or compiled in a few
seconds the first time) by the first call that needs it; None when the numpy reference is to be
used: numba not installed, ``TORSO_VERIFY_BACKEND=numpy``, or inside ``backend("numpy")``. The
kernels give the reference's values bit for bit (tests/test_verify_speed.py), so the choice changes
the time taken, never a result.
"""
from __future__ import annotations

import contextlib
import importlib
import logging
import os
import sys

from torso_planner.errors import InvalidInputError

log = logging.getLogger(__name__)

BACKEND_ENV = "TORSO_VERIFY_BACKEND"
"""``auto`` (default: compiled when numba is installed) or ``numpy`` (the reference, never compiled)."""

SAMPLING = "torso_planner.retime.sampling_jit"
"""The sampling kernels' module."""

_loaded: dict = {}
_mode = [os.environ.get(BACKEND_ENV, "auto").strip().lower() or "auto"]


def load(module: str):
    """The kernel module ``module`` (imported once), or None when the numpy path is to be used."""
    if _mode[0] == "numpy":
        return None
    try:
        return _loaded[module]
    except KeyError:
        pass
    try:
        mod = importlib.import_module(module)
    except ImportError:          # pragma: no cover - numba is a dependency
        log.info("numba is not installed: %s uses its numpy path", module)
        mod = None
    _loaded[module] = mod
    return mod


def sampling():
    """``torso_planner.retime.sampling_jit``, or None (the numpy path)."""
    return load(SAMPLING)


def sampling_if_numba_loaded():
    """``sampling()`` when numba is already imported in this process (the retiming loop and the
    verification load it anyway), else None: sampling a trajectory alone (e.g. for a figure or the
    MuJoCo reference) does not pull in numba for it."""
    return sampling() if "numba" in sys.modules else None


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


__all__ = ["sampling", "sampling_if_numba_loaded", "load", "backend", "BACKEND_ENV", "SAMPLING"]
