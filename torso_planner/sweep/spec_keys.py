"""The checks of a sweep spec's keys: the type, the range and the normal form of every value.

``normalize_fields`` is ``torso_planner.sweep.engine.SweepSpec.__post_init__``: every key is type-checked
(``_KEY_KINDS``), then checked and normalized in a fixed order; a wrong type, an out-of-range value
or an unknown name raises ``InvalidInputError`` naming the key (the format: the engine's docstring).
"""
from __future__ import annotations

import math
import numbers
import re
from dataclasses import fields

import numpy as np

from torso_planner.execute.mismatch import MAX_NOISE_RAD, MAX_NOISE_RAD_S
from torso_planner.validate import finite_scalar, interval
from torso_planner.errors import InvalidInputError
from torso_planner.plan.registry import check_planner_name

from torso_planner.sweep.limits import MAX_NAME_LEN, MAX_RUN_TIMEOUT_S, MAX_TIME_LIMIT_S
from torso_planner.plan.objectives import OBJECTIVES
from torso_planner.plan.registry import OPTIMIZING, PYTHON_OBJECTIVE_UNSUPPORTED
from torso_planner.sweep.scene_keys import parse_families, parse_place, parse_scene_names
from torso_planner.sweep.scenes import scene_cases

POSITION_MODES = ("random", "grid")


def _is_number(v) -> bool:
    """A real number, not a bool (TOML's true would otherwise pass as 1)."""
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def _shown(value) -> str:
    """``value`` for a message: its repr (shortened) and its type."""
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({type(value).__name__})"


def parse_payloads(value) -> tuple[float, ...]:
    """Payloads [kg] from a list, a number, or a ``"start:stop:step"`` string (stop included).

    >>> parse_payloads("0:10:2.5")
    (0.0, 2.5, 5.0, 7.5, 10.0)
    """
    if isinstance(value, str):
        text = value.strip()
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise InvalidInputError("payloads_kg", f"expected 'start:stop:step', got {value!r}")
            start, stop, step = (finite_scalar(p, "payloads_kg") for p in parts)
            if step <= 0 or stop < start:
                raise InvalidInputError("payloads_kg", f"need step > 0 and stop >= start, got {value!r}")
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            if n > 10_000:
                raise InvalidInputError("payloads_kg", f"{value!r} gives {n} payloads; at most 10000")
            return tuple(round(start + i * step, 9) for i in range(n))
        value = [v for v in text.split(",") if v.strip()]
    if _is_number(value):
        value = [value]
    if not isinstance(value, (list, tuple)) or not all(_is_number(v) or isinstance(v, str) for v in value):
        raise InvalidInputError("payloads_kg", f"expected 'start:stop:step', a number or a list of numbers [kg], "
                                f"got {_shown(value)}")
    try:
        out = tuple(finite_scalar(v, "payloads_kg", nonnegative=True) for v in value)
    except TypeError as exc:
        raise InvalidInputError("payloads_kg", f"expected a list of kg, got {value!r}") from exc
    if not out:
        raise InvalidInputError("payloads_kg", "is empty")
    return out


def _names(value, argument: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [v.strip() for v in value.split(",") if v.strip()]
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
        raise InvalidInputError(argument, f"expected a list of names (strings), got {_shown(value)}")
    out = tuple(value)
    if not out:
        raise InvalidInputError(argument, "is empty")
    if len(set(out)) != len(out):
        raise InvalidInputError(argument, f"has duplicates: {list(out)}")
    return out


def _floats(value, argument: str, **kw) -> tuple[float, ...]:
    if isinstance(value, str):
        value = [v for v in value.split(",") if v.strip()]
    if _is_number(value):
        value = [value]
    if not isinstance(value, (list, tuple)) or not all(_is_number(v) or isinstance(v, str) for v in value):
        raise InvalidInputError(argument, f"expected a number or a list of numbers, got {_shown(value)}")
    out = tuple(finite_scalar(v, argument, **kw) for v in value)
    if not out:
        raise InvalidInputError(argument, "is empty")
    return out


MAX_RUNS = 1_000_000
"""A sweep larger than this is refused (a typo such as draws = 1e12 would otherwise hang)."""


def _positive_int(value, argument: str) -> int:
    try:
        ok = not isinstance(value, bool) and int(value) == value and 1 <= int(value) <= MAX_RUNS
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise InvalidInputError(argument, f"expected a positive integer (at most {MAX_RUNS}), got {value!r}")
    return int(value)


NAME_PATTERN = re.compile(r"[A-Za-z0-9._-]{1,%d}" % MAX_NAME_LEN)
"""What a sweep name may be (it becomes a directory name): no '/', no spaces; '.' and '..' are refused too."""


def check_duration(value, argument: str, upper: float) -> float:
    """A duration in (0, upper] seconds: a real number (not a bool or a string), else InvalidInputError naming ``argument``."""
    if not _is_number(value):
        raise InvalidInputError(argument, f"expected a number of seconds in (0, {upper:g}], got {_shown(value)}")
    v = float(value)
    if not (math.isfinite(v) and 0.0 < v <= upper):
        raise InvalidInputError(argument, f"must be in (0, {upper:g}] s, got {value!r}")
    return v


def check_name(name) -> str:
    """A safe sweep name (``NAME_PATTERN``), or raise InvalidInputError naming ``name``."""
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name) or name in (".", ".."):
        raise InvalidInputError("name", f"expected 1-{MAX_NAME_LEN} letters, digits, '.', '_' or '-' (not '.' or '..'; "
                                f"it becomes a directory name), got {_shown(name)}")
    return name


def _check_type(key: str, value) -> None:
    """Reject a value of the wrong type (TOML gives bools, dates and tables where numbers are expected)."""
    kind = _KEY_KINDS[key]
    is_list = isinstance(value, (list, tuple))
    if kind == "bool":
        ok, what = isinstance(value, bool), "true or false"
    elif kind == "number":
        ok, what = _is_number(value), "a number"
    elif kind == "int":
        ok, what = _is_number(value), "an integer"
    elif kind == "str":
        ok, what = isinstance(value, str), "a string"
    elif kind == "names":
        ok = isinstance(value, str) or (is_list and all(isinstance(v, str) for v in value))
        what = "a list of strings (or one comma-separated string)"
    elif kind == "numbers":
        ok = _is_number(value) or isinstance(value, str) or (is_list and all(_is_number(v) for v in value))
        what = "'start:stop:step', a number or a list of numbers" if key == "payloads_kg" else \
            "a number or a list of numbers"
    elif kind == "objectives":
        ok = isinstance(value, str) or (is_list and all(isinstance(v, str) for v in value))
        what = 'a list of objective names ("length", "duration")'
    elif kind in ("scenes", "families", "place"):
        return                      # checked by torso_planner.sweep.scene_keys, whose errors name the entry and key
    else:  # "pair"
        ok = is_list and len(value) == 2 and all(_is_number(v) for v in value)
        what = "a [lo, hi] pair of numbers"
    if not ok:
        raise InvalidInputError(key, f"expected {what}, got {_shown(value)}")


_KEY_KINDS = {"name": "str", "payloads_kg": "numbers", "planners": "names", "margins": "names",
              "tau_limits_nm": "numbers", "positions": "str", "draws": "int", "distance_range_m": "pair",
              "azimuth_range_deg": "pair", "distances_m": "numbers", "azimuths_deg": "numbers", "paired": "bool",
              "repetitions": "int", "seed": "int", "time_limit_s": "number", "gridpoints": "int",
              "allow_direct": "bool", "run_timeout_s": "number", "robust": "bool", "payload_tolerance": "number",
              "execute": "bool", "execute_payload_error": "pair", "execute_delay_ms": "number",
              "execute_noise_q_rad": "number", "execute_noise_dq_rad_s": "number", "scenes": "scenes",
              "families": "families", "place": "place", "objectives": "objectives"}
"""The type of every spec key (checked before its value)."""



def _objectives(value, planners, has_scenes: bool) -> tuple[str, ...]:
    """The ``objectives`` key, checked against the planners (module docstring, "Objectives")."""
    if value in ((), [], ""):
        return ()
    names = _names(value, "objectives")
    bad = [o for o in names if o not in OBJECTIVES]
    if bad:
        raise InvalidInputError("objectives", f"unknown objective {bad[0]!r}; choose from {', '.join(OBJECTIVES)}")
    if not has_scenes:
        raise InvalidInputError("objectives", "an optimization objective is used when planning in a scene; give "
                                "scenes or [[families]] (the empty world's phases are straight segments or "
                                "feasibility plans)")
    opt = [p for p in planners if p in OPTIMIZING]
    if not opt:
        raise InvalidInputError("objectives", f"planners {', '.join(planners)} are feasibility planners, which "
                                f"ignore an objective (first solution); add an optimizing planner: "
                                f"{', '.join(sorted(OPTIMIZING))}")
    if "duration" in names:
        for p in opt:
            if p in PYTHON_OBJECTIVE_UNSUPPORTED:
                raise InvalidInputError("objectives", f"\"duration\" with planner {p}: "
                                        f"{PYTHON_OBJECTIVE_UNSUPPORTED[p]}; drop {p} or the objective")
    return names


def normalize_fields(spec) -> None:
    """Check every key of a new ``SweepSpec`` and store its normal form, in place (its ``__post_init__``).

    The keys are checked in a fixed order (so the first bad one is reported); the scene cases are
    built, and so fully validated, here, once: ``SweepSpec._scene_cases``, which ``runs`` uses."""
    set_ = lambda k, v: object.__setattr__(spec, k, v)  # noqa: E731
    for f in fields(spec):
        _check_type(f.name, getattr(spec, f.name))
    check_name(spec.name)
    set_("payloads_kg", parse_payloads(spec.payloads_kg))
    set_("planners", _names(spec.planners, "planners"))
    for p in spec.planners:
        check_planner_name(p)
    set_("margins", _names(spec.margins, "margins"))
    for m in spec.margins:
        if m not in ("default", "none"):
            raise InvalidInputError("margins", f"expected 'default' or 'none', got {m!r}")
    set_("tau_limits_nm", _floats(spec.tau_limits_nm, "tau_limits_nm", positive=True))
    if spec.positions not in POSITION_MODES:
        raise InvalidInputError("positions", f"expected one of {', '.join(POSITION_MODES)}, got {spec.positions!r}")
    set_("draws", _positive_int(spec.draws, "draws"))
    set_("distance_range_m", interval(spec.distance_range_m, "distance_range_m"))
    set_("azimuth_range_deg", interval(spec.azimuth_range_deg, "azimuth_range_deg"))
    set_("distances_m", _floats(spec.distances_m, "distances_m"))
    set_("azimuths_deg", _floats(spec.azimuths_deg, "azimuths_deg"))
    if not isinstance(spec.paired, bool):
        raise InvalidInputError("paired", f"expected true or false, got {spec.paired!r}")
    set_("repetitions", _positive_int(spec.repetitions, "repetitions"))
    try:
        seed_ok = not isinstance(spec.seed, bool) and int(spec.seed) == spec.seed and spec.seed >= 0
    except (TypeError, ValueError, OverflowError):
        seed_ok = False
    if not seed_ok:
        raise InvalidInputError("seed", f"expected an integer >= 0, got {spec.seed!r}")
    set_("seed", int(spec.seed))
    set_("time_limit_s", check_duration(spec.time_limit_s, "time_limit_s", MAX_TIME_LIMIT_S))
    set_("gridpoints", _positive_int(spec.gridpoints, "gridpoints"))
    if not isinstance(spec.allow_direct, bool):
        raise InvalidInputError("allow_direct", f"expected true or false, got {spec.allow_direct!r}")
    set_("run_timeout_s", check_duration(spec.run_timeout_s, "run_timeout_s", MAX_RUN_TIMEOUT_S))
    if not isinstance(spec.robust, bool):
        raise InvalidInputError("robust", f"expected true or false, got {spec.robust!r}")
    tol = float(spec.payload_tolerance)
    if not (0.0 <= tol <= 1.0):
        raise InvalidInputError("payload_tolerance", f"must be a fraction in [0, 1], got {spec.payload_tolerance!r}")
    set_("payload_tolerance", tol)
    if not isinstance(spec.execute, bool):
        raise InvalidInputError("execute", f"expected true or false, got {spec.execute!r}")
    lo, hi = interval(spec.execute_payload_error, "execute_payload_error")
    if lo < -1.0 or hi > 10.0:
        raise InvalidInputError("execute_payload_error", f"must lie in [-1, 10] (a relative payload error; -1 "
                                f"is no payload), got [{lo:g}, {hi:g}]")
    set_("execute_payload_error", (lo, hi))
    delay = finite_scalar(spec.execute_delay_ms, "execute_delay_ms", nonnegative=True)
    if delay > 100.0:
        raise InvalidInputError("execute_delay_ms", f"must be in [0, 100] ms, got {delay:g}")
    set_("execute_delay_ms", delay)
    for key, top, unit in (("execute_noise_q_rad", MAX_NOISE_RAD, "rad"),
                           ("execute_noise_dq_rad_s", MAX_NOISE_RAD_S, "rad/s")):
        v = finite_scalar(getattr(spec, key), key, nonnegative=True)
        if v > top:
            raise InvalidInputError(key, f"must be in [0, {top:g}] {unit}, got {v:g}")
        set_(key, v)
    set_("scenes", parse_scene_names(spec.scenes) if spec.scenes not in ((), []) else ())
    set_("families", parse_families(spec.families) if spec.families not in ((), []) else ())
    set_("place", parse_place(spec.place, "place"))
    # the scene cases are built (and so fully validated) once, here; ``runs`` uses them
    set_("_scene_cases", tuple(scene_cases(spec.scenes, spec.families, spec.place)))
    set_("objectives", _objectives(spec.objectives, spec.planners, bool(spec._scene_cases)))
