"""The compiled kernels of the dense verification, loaded on first use: ``between()`` is
``torso_planner.verify.between_jit`` (the bounds between samples), ``sampling()`` the sampling kernels
of ``torso_planner.retime.sampling_jit``; both None when the numpy reference is to be used (numba not
installed, ``TORSO_VERIFY_BACKEND=numpy``, inside ``backend("numpy")``: the switch of
``torso_planner.retime.kernels``, which this module shares). The kernels give the reference's values
bit for bit (tests/test_verify_speed.py), so the choice changes the time taken, never a result.
"""
from __future__ import annotations

from torso_planner.retime.kernels import BACKEND_ENV, backend, load, sampling

BETWEEN = "torso_planner.verify.between_jit"
"""The between-samples kernels' module."""


def between():
    """``torso_planner.verify.between_jit``, or None (the numpy path)."""
    return load(BETWEEN)


__all__ = ["sampling", "between", "backend", "BACKEND_ENV", "BETWEEN"]
