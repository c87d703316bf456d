"""Validation helpers for the public boundary (shapes, finiteness, ranges).

Public: every package of the project (planner, control, benchmarks) validates its inputs with
these, so that an error names the argument the same way everywhere. ``torso_planner.validate`` is
a deprecated alias.
"""
from __future__ import annotations

import math
from dataclasses import fields

import numpy as np

from torso_planner.errors import InvalidInputError


def as_points(value, argument: str = "points", width: int = 2) -> tuple[np.ndarray, bool]:
    """Return ``(array of shape (N, width), was_single)`` for a (width,) or (N, width) input.

    Raises InvalidInputError on another shape, a non-numeric input, NaN or inf.
    """
    raw = np.asarray(value) if not isinstance(value, np.ndarray) else value
    if raw.dtype.kind in "bcSUV":      # bool, complex, strings, raw bytes: never coerced silently
        raise InvalidInputError(argument, f"expected numbers of shape (N, {width}), got dtype {raw.dtype} "
                                          f"(strings, booleans and complex numbers are not converted)")
    try:
        arr = np.asarray(raw, dtype=float)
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
    if isinstance(value, (bool, np.bool_, complex, np.complexfloating)):
        raise InvalidInputError(argument, f"expected a real number, got {value!r}")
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


def bounded_scalar(value, argument: str, hi: float, unit: str = "", *, positive: bool = False) -> float:
    """``value`` as a finite float in [0, hi] ((0, hi] if ``positive``; ``unit`` for the message), else
    ``InvalidInputError`` naming ``argument``."""
    v = finite_scalar(value, argument, positive=positive, nonnegative=not positive)
    if v > hi:
        raise InvalidInputError(argument, f"must be in {'(' if positive else '['}0, {hi:g}]{' ' + unit if unit else ''}, "
                                          f"got {v:g}")
    return v


def expect_type(value, cls: type, argument: str, name: str = ""):
    """``value`` if it is a ``cls``, else ``InvalidInputError``: "expected a <name>, got <its type>"."""
    if not isinstance(value, cls):
        raise InvalidInputError(argument, f"expected {name or 'a ' + cls.__name__}, got {type(value).__name__}")
    return value


def number(value, argument: str, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, unit: str = "") -> float:
    """A real number from typed data (task files, sidecars, the Python API): int or float only.

    Strings, booleans, None and containers are refused (no ``"5"`` -> 5, no ``true`` -> 1), as are
    NaN, inf and values outside [lo, hi] (``lo_open``: (lo, hi]). Raises InvalidInputError naming
    the argument, the bounds and the value.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidInputError(argument, f"expected a number{' [' + unit + ']' if unit else ''}, got {_show(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise InvalidInputError(argument, f"must be finite, got {v}")
    u = f" {unit}" if unit else ""
    if (lo is not None and (v < lo or (lo_open and v == lo))) or (hi is not None and v > hi):
        rng = f"{'(' if lo_open else '['}{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"
        raise InvalidInputError(argument, f"must be in {rng}{u}, got {v:g}")
    return v


def integer(value, argument: str, *, lo: int | None = None, hi: int | None = None) -> int:
    """An integer from typed data (an int, or a float with an integral value); no strings or booleans."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidInputError(argument, f"expected an integer, got {_show(value)}")
    if not (math.isfinite(float(value)) and float(value) == int(value)):
        raise InvalidInputError(argument, f"expected an integer, got {value!r}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise InvalidInputError(argument, f"must be an integer in [{lo}, {hi}], got {v}")
    return v


def boolean(value, argument: str) -> bool:
    """A boolean from typed data: true/false only (no ``"no"`` -> True)."""
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidInputError(argument, f"expected true or false, got {_show(value)}")
    return bool(value)


def text(value, argument: str) -> str:
    """A string from typed data."""
    if not isinstance(value, str):
        raise InvalidInputError(argument, f"expected a string, got {_show(value)}")
    return value


def _show(value) -> str:
    r = repr(value)
    return f"{r[:60]}..." if len(r) > 60 else r


def torque_limits(value, argument: str = "tau_limits_nm") -> tuple[tuple[float, float], tuple[float, float]]:
    """((tau2_lo, tau2_hi), (tau3_lo, tau3_hi)) [N m] as finite floats with lo <= hi, or InvalidInputError.

    The one validation of a pair of motor torque limits (Torso, Workspace, the retimer, verify).
    """
    if isinstance(value, (str, bytes, dict)):
        raise InvalidInputError(argument, f"expected ((tau2_lo, tau2_hi), (tau3_lo, tau3_hi)) [N m], got {value!r}")
    try:
        pairs = tuple(value)
    except TypeError:
        raise InvalidInputError(argument, f"expected ((tau2_lo, tau2_hi), (tau3_lo, tau3_hi)) [N m], "
                                          f"got {value!r}") from None
    if len(pairs) != 2:
        raise InvalidInputError(argument, f"expected two (lo, hi) pairs (tau2, tau3) [N m], got {value!r}")
    return tuple(interval(p, f"{argument}[{i}]") for i, p in enumerate(pairs))


def numbers_table(cls, d, argument: str, **number_kw) -> dict:
    """A table of a dataclass's number fields from typed data: a dict with known keys only, each value
    a ``number`` (``number_kw``: its bounds and unit). Returns {field: float}."""
    if not isinstance(d, dict):
        raise InvalidInputError(argument, f"expected a table of {cls.__name__} fields, got {_show(d)}")
    known = [f.name for f in fields(cls)]
    extra = sorted(set(d) - set(known), key=str)
    if extra:
        raise InvalidInputError(argument, f"unknown field(s) {', '.join(map(str, extra))}; known: {', '.join(known)}")
    return {k: number(v, f"{argument}.{k}", **number_kw) for k, v in d.items()}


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
