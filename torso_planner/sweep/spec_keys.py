"""The checks of a sweep spec's keys: the type, the range and the normal form of every value.

``normalize_fields`` is ``torso_planner.sweep.engine.SweepSpec.__post_init__``: every key is type-checked
(``_KEY_KINDS``), then checked and normalized in a fixed order; a wrong type, an out-of-range value
or an unknown name raises ``InvalidInputError`` naming the key (the format: the engine's docstring).
"""
from __future__ import annotations

import math
import re
from dataclasses import fields

from torso_planner.execute.mismatch import MAX_NOISE_RAD, MAX_NOISE_RAD_S
from torso_planner.validate import bounded_scalar
from torso_planner.validate import finite_scalar, interval
from torso_planner.errors import InvalidInputError
from torso_planner.plan.registry import check_planner_name

from torso_planner.sweep.limits import MAX_NAME_LEN, MAX_RUN_TIMEOUT_S, MAX_TIME_LIMIT_S
from torso_planner.plan.objectives import OBJECTIVES
from torso_planner.plan.registry import OPTIMIZING, PYTHON_OBJECTIVE_UNSUPPORTED
from torso_planner.sweep.scene_keys import inclusive_range, is_number, parse_families, parse_place, parse_scene_names, shown
from torso_planner.sweep.scenes import scene_cases

POSITION_MODES = ("random", "grid")


def _shown(value) -> str:
    """``value`` for a message: its repr (shortened) and its type."""
    return f"{shown(value)} ({type(value).__name__})"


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
            return inclusive_range(value, start, stop, step, "payloads_kg", "payloads")
        value = text
    return _floats(value, "payloads_kg", "'start:stop:step', a number or a list of numbers [kg]", nonnegative=True)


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


def _floats(value, argument: str, what: str = "a number or a list of numbers", **kw) -> tuple[float, ...]:
    if isinstance(value, str):
        value = [v for v in value.split(",") if v.strip()]
    if is_number(value):
        value = [value]
    if not isinstance(value, (list, tuple)) or not all(is_number(v) or isinstance(v, str) for v in value):
        raise InvalidInputError(argument, f"expected {what}, got {_shown(value)}")
    out = tuple(finite_scalar(v, argument, **kw) for v in value)
    if not out:
        raise InvalidInputError(argument, "is empty")
    return out


MAX_RUNS = 1_000_000
"""A sweep larger than this is refused (a typo such as draws = 1e12 would otherwise hang)."""


def check_int(value, argument: str, hi: float = MAX_RUNS, lo: int = 1) -> int:
    """An integral number in [lo, hi] (not a bool), else InvalidInputError naming ``argument``."""
    try:
        ok = not isinstance(value, bool) and int(value) == value and lo <= int(value) <= hi
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        what = f"a positive integer (at most {hi})" if lo == 1 else f"an integer >= {lo}"
        raise InvalidInputError(argument, f"expected {what}, got {value!r}")
    return int(value)


NAME_PATTERN = re.compile(r"[A-Za-z0-9._-]{1,%d}" % MAX_NAME_LEN)
"""What a sweep name may be (it becomes a directory name): no '/', no spaces; '.' and '..' are refused too."""


def check_duration(value, argument: str, upper: float) -> float:
    """A duration in (0, upper] seconds: a real number (not a bool or a string), else InvalidInputError naming ``argument``."""
    if not is_number(value):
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


def _strings(v) -> bool:
    return isinstance(v, str) or (isinstance(v, (list, tuple)) and all(isinstance(x, str) for x in v))


_KINDS = {"bool": (lambda v: isinstance(v, bool), "true or false"), "number": (is_number, "a number"),
          "int": (is_number, "an integer"), "str": (lambda v: isinstance(v, str), "a string"),
          "names": (_strings, "a list of strings (or one comma-separated string)"),
          "numbers": (lambda v: is_number(v) or isinstance(v, str)
                      or (isinstance(v, (list, tuple)) and all(map(is_number, v))), "a number or a list of numbers"),
          "objectives": (_strings, 'a list of objective names ("length", "duration")'),
          "pair": (lambda v: isinstance(v, (list, tuple)) and len(v) == 2 and all(map(is_number, v)),
                   "a [lo, hi] pair of numbers")}
"""(test, what is expected) of each kind of ``_KEY_KINDS``."""


def _check_type(key: str, value) -> None:
    """Reject a value of the wrong type (TOML gives bools, dates and tables where numbers are expected)."""
    if _KEY_KINDS[key] in ("scenes", "families", "place"):
        return                      # checked by torso_planner.sweep.scene_keys, whose errors name the entry and key
    ok, what = _KINDS[_KEY_KINDS[key]]
    if not ok(value):
        prefix = "'start:stop:step', " if key == "payloads_kg" else ""
        raise InvalidInputError(key, f"expected {prefix}{what}, got {_shown(value)}")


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
    set_("draws", check_int(spec.draws, "draws"))
    set_("distance_range_m", interval(spec.distance_range_m, "distance_range_m"))
    set_("azimuth_range_deg", interval(spec.azimuth_range_deg, "azimuth_range_deg"))
    set_("distances_m", _floats(spec.distances_m, "distances_m"))
    set_("azimuths_deg", _floats(spec.azimuths_deg, "azimuths_deg"))
    set_("repetitions", check_int(spec.repetitions, "repetitions"))       # (bool keys: _check_type)
    set_("seed", check_int(spec.seed, "seed", math.inf, lo=0))
    set_("time_limit_s", check_duration(spec.time_limit_s, "time_limit_s", MAX_TIME_LIMIT_S))
    set_("gridpoints", check_int(spec.gridpoints, "gridpoints"))
    set_("run_timeout_s", check_duration(spec.run_timeout_s, "run_timeout_s", MAX_RUN_TIMEOUT_S))
    tol = float(spec.payload_tolerance)
    if not (0.0 <= tol <= 1.0):
        raise InvalidInputError("payload_tolerance", f"must be a fraction in [0, 1], got {spec.payload_tolerance!r}")
    set_("payload_tolerance", tol)
    lo, hi = interval(spec.execute_payload_error, "execute_payload_error")
    if lo < -1.0 or hi > 10.0:
        raise InvalidInputError("execute_payload_error", f"must lie in [-1, 10] (a relative payload error; -1 "
                                f"is no payload), got [{lo:g}, {hi:g}]")
    set_("execute_payload_error", (lo, hi))
    for key, top, unit in (("execute_delay_ms", 100.0, "ms"), ("execute_noise_q_rad", MAX_NOISE_RAD, "rad"),
                           ("execute_noise_dq_rad_s", MAX_NOISE_RAD_S, "rad/s")):
        set_(key, bounded_scalar(getattr(spec, key), key, top, unit))
    set_("scenes", parse_scene_names(spec.scenes) if spec.scenes not in ((), []) else ())
    set_("families", parse_families(spec.families) if spec.families not in ((), []) else ())
    set_("place", parse_place(spec.place, "place"))
    # the scene cases are built (and so fully validated) once, here; ``runs`` uses them
    set_("_scene_cases", tuple(scene_cases(spec.scenes, spec.families, spec.place)))
    set_("objectives", _objectives(spec.objectives, spec.planners, bool(spec._scene_cases)))
