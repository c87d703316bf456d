"""Validation helpers for the public boundary (shapes, finiteness, ranges)."""
from __future__ import annotations

import math

import numpy as np

from .errors import InvalidInputError


def as_points(value, argument: str = "points", width: int = 2) -> tuple[np.ndarray, bool]:
    """Return ``(array of shape (N, width), was_single)`` for a (width,) or (N, width) input.

    Raises InvalidInputError on another shape, a non-numeric input, NaN or inf.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(argument, f"expected numbers of shape (N, {width}), got {type(value).__name__}") from exc
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        shape = arr.shape[1:] if single else arr.shape
        raise InvalidInputError(argument, f"expected shape ({width},) or (N, {width}), got shape {tuple(shape)}")
    if not np.isfinite(arr).all():
        bad = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        raise InvalidInputError(argument, f"contains NaN or inf (first at row {bad}: {arr[bad].tolist()})")
    return arr, single


def finite_scalar(value, argument: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    """Return ``value`` as a finite float, or raise InvalidInputError naming the argument."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(argument, f"expected a number, got {value!r}") from exc
    if not math.isfinite(v):
        raise InvalidInputError(argument, f"must be finite, got {v}")
    if positive and v <= 0.0:
        raise InvalidInputError(argument, f"must be > 0, got {v:g}")
    if nonnegative and v < 0.0:
        raise InvalidInputError(argument, f"must be >= 0, got {v:g}")
    return v


def interval(value, argument: str) -> tuple[float, float]:
    """Return a finite (lo, hi) pair with lo <= hi, or raise InvalidInputError."""
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(argument, f"expected a (lo, hi) pair, got {value!r}") from exc
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InvalidInputError(argument, f"must be finite, got ({lo}, {hi})")
    if lo > hi:
        raise InvalidInputError(argument, f"lower bound {lo:g} above upper bound {hi:g}")
    return lo, hi
