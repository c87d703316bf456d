"""The scene keys of a sweep spec (``scenes``, ``families``, ``place``) and ``--family``, parsed and checked.

The format is described in ``torso_planner.sweep.scenes``, which turns the parsed keys into scene cases.
Every error is an ``InvalidInputError`` naming the key (``families[i].params.<name>``, ...).
"""
from __future__ import annotations

import itertools
import math
import numbers
from dataclasses import dataclass

from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.world.families import FAMILIES, family_params
from torso_planner.world.files import resolve

MAX_SCENES = 10_000
"""A sweep with more scene cases than this is refused (a typo such as seeds = 1e9 would hang)."""
FAMILY_KEYS = ("name", "seeds", "params", "place")
"""The keys of one ``[[families]]`` entry."""


def shown(value) -> str:
    """``value``'s repr for a message, shortened to 60 characters."""
    text = repr(value)
    return (text[:57] + "...") if len(text) > 60 else text


def is_number(v) -> bool:
    """A real number, not a bool (TOML's true would otherwise pass as 1)."""
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def inclusive_range(text: str, start: float, stop: float, step: float, arg: str, noun: str) -> tuple[float, ...]:
    """The values of ``text`` = ``"start:stop:step"`` (stop included; at most ``MAX_SCENES``), rounded to 1e-9."""
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > MAX_SCENES:
        raise InvalidInputError(arg, f"{text!r} gives {n} {noun}; at most {MAX_SCENES}")
    return tuple(round(start + i * step, 9) for i in range(n))


# ---------------------------------------------------------------------------------------------- parsing
def parse_seeds(value, where: str) -> tuple[int, ...]:
    """``N`` (seeds 0..N-1, N in 1..MAX_SCENES) or a list of distinct integers >= 0."""
    arg = f"{where}.seeds"
    if is_number(value) and not isinstance(value, bool):
        if not (float(value).is_integer() and 1 <= value <= MAX_SCENES):
            raise InvalidInputError(arg, f"expected a number of seeds in 1..{MAX_SCENES} or a list of seeds >= 0, "
                                    f"got {shown(value)}")
        return tuple(range(int(value)))
    if isinstance(value, str):
        try:
            value = [int(v) for v in value.split(",") if v.strip()]
        except ValueError:
            raise InvalidInputError(arg, f"expected a number of seeds or a list of integers >= 0, got {value!r}") \
                from None
    if not isinstance(value, (list, tuple)) or not value:
        raise InvalidInputError(arg, f"expected a number of seeds in 1..{MAX_SCENES} or a non-empty list of seeds "
                                f">= 0, got {shown(value)}")
    out = []
    for v in value:
        if not (is_number(v) and float(v).is_integer() and 0 <= v < 2 ** 31):
            raise InvalidInputError(arg, f"a seed must be an integer in [0, 2^31), got {shown(v)}")
        out.append(int(v))
    if len(set(out)) != len(out):
        raise InvalidInputError(arg, f"has duplicate seeds: {out}")
    return tuple(out)


def parse_values(value, arg: str) -> tuple[float, ...]:
    """A parameter's values: a number, a list of numbers, or ``"start:stop:step"`` (stop included)."""
    if isinstance(value, str):
        text = value.strip()
        parts = text.split(":")
        try:
            nums = [float(p) for p in parts] if len(parts) == 3 else [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise InvalidInputError(arg, f"expected a number, a list of numbers or 'start:stop:step', got {value!r}") \
                from None
        if len(parts) == 3:
            start, stop, step = nums
            if not all(math.isfinite(v) for v in nums) or step <= 0 or stop < start:
                raise InvalidInputError(arg, f"need finite start <= stop and step > 0, got {value!r}")
            return inclusive_range(value, start, stop, step, arg, "values")
        value = nums
    if is_number(value):
        value = [value]
    if not isinstance(value, (list, tuple)) or not value or not all(is_number(v) for v in value):
        raise InvalidInputError(arg, f"expected a number, a non-empty list of numbers or 'start:stop:step', "
                                f"got {shown(value)}")
    out = tuple(float(v) for v in value)
    bad = [v for v in out if not math.isfinite(v)]
    if bad:
        raise InvalidInputError(arg, f"must be finite, got {bad[0]}")
    return tuple(dict.fromkeys(out))              # distinct, in order


def parse_place(value, where: str):
    """``"all"``, ``"none"`` or a tuple of target names."""
    if value in ("all", "none"):
        return value
    if isinstance(value, str):
        value = [v.strip() for v in value.split(",") if v.strip()]
    if not isinstance(value, (list, tuple)) or not value or not all(isinstance(v, str) and v for v in value):
        raise InvalidInputError(where, f"expected \"all\", \"none\" or a list of place target names, got "
                                f"{shown(value)}")
    if len(set(value)) != len(value):
        raise InvalidInputError(where, f"has duplicates: {list(value)}")
    return tuple(value)


@dataclass(frozen=True)
class FamilySpec:
    """One ``[[families]]`` entry, validated: family name, seeds, {parameter: values} grid, place."""

    name: str
    seeds: tuple[int, ...]
    params: tuple[tuple[str, tuple[float, ...]], ...]
    place: object = None              # None: the sweep's; "all", "none" or a tuple of names

    @classmethod
    def from_value(cls, value, index: int) -> "FamilySpec":
        """From a TOML table (or a ``FamilySpec``); every error names ``families[index]`` and the key."""
        if isinstance(value, FamilySpec):
            return value
        where = f"families[{index}]"
        if not isinstance(value, dict):
            raise InvalidInputError(where, f"expected a table (name, seeds, params, place), got {shown(value)}")
        extra = sorted(set(value) - set(FAMILY_KEYS))
        if extra:
            raise InvalidInputError(where, f"unknown key(s) {', '.join(extra)}; known: {', '.join(FAMILY_KEYS)}")
        name = value.get("name")
        if not isinstance(name, str):
            raise InvalidInputError(f"{where}.name", f"expected a family name; choose one of "
                                    f"{', '.join(sorted(FAMILIES))}, got {shown(name)}")
        if name not in FAMILIES:
            raise InvalidInputError(f"{where}.name", f"unknown scene family {name!r}; choose one of "
                                    f"{', '.join(sorted(FAMILIES))}")
        seeds = parse_seeds(value.get("seeds", 1), where)
        params = value.get("params", {})
        if not isinstance(params, dict):
            raise InvalidInputError(f"{where}.params", f"expected a table {{parameter = values}}, got {shown(params)}")
        known = family_params(name)
        unknown = sorted(set(params) - set(known))
        if unknown:
            raise InvalidInputError(f"{where}.params", f"unknown parameter(s) {', '.join(unknown)} of family {name!r}; "
                                    f"known: {', '.join(known)}")
        grid = tuple((k, parse_values(v, f"{where}.params.{k}")) for k, v in params.items())
        place = value.get("place")
        place = None if place is None else parse_place(place, f"{where}.place")
        return cls(name, seeds, grid, place)

    def to_dict(self) -> dict:
        d = {"name": self.name, "seeds": list(self.seeds), "params": {k: list(v) for k, v in self.params}}
        if self.place is not None:
            d["place"] = self.place if isinstance(self.place, str) else list(self.place)
        return d

    def grid(self) -> list[dict]:
        """Every combination of the parameter values ({parameter: value}), the first parameter slowest."""
        keys = [k for k, _ in self.params]
        return [dict(zip(keys, combo)) for combo in itertools.product(*(v for _, v in self.params))]


def parse_families(value) -> tuple[FamilySpec, ...]:
    """The ``families`` key: a list of tables (or of ``FamilySpec``)."""
    if isinstance(value, dict):
        value = [value]
    if not isinstance(value, (list, tuple)):
        raise InvalidInputError("families", f"expected a list of tables ([[families]]), got {shown(value)}")
    return tuple(FamilySpec.from_value(v, i) for i, v in enumerate(value))


def parse_scene_names(value) -> tuple[str, ...]:
    """The ``scenes`` key: shipped scene names or scene file paths (checked to exist)."""
    if isinstance(value, str):
        value = [v.strip() for v in value.split(",") if v.strip()]
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) and v for v in value):
        raise InvalidInputError("scenes", f"expected a list of scene names or files, got {shown(value)}")
    if len(set(value)) != len(value):
        raise InvalidInputError("scenes", f"has duplicates: {list(value)}")
    for v in value:
        try:
            resolve(v)
        except UnknownNameError as exc:
            raise InvalidInputError("scenes", f"unknown scene {v!r} (neither a shipped scene nor a file); shipped: "
                                    f"{', '.join(exc.choices)}") from None
        except InvalidInputError as exc:
            raise InvalidInputError("scenes", exc.detail) from None
    return tuple(value)


def parse_family_option(text: str) -> dict:
    """One ``--family`` value -> a ``[[families]]`` table.

    ``'in-bin seeds=4 bin_size_m=0.45,0.55 object_noise_m=0:0.04:0.02 place=all'``: the family name,
    then ``key=value`` words (``seeds``, ``place`` or a parameter; a list is comma-separated, a
    range ``start:stop:step``).

    >>> parse_family_option("in-bin seeds=2 bin_size_m=0.45,0.5")
    {'name': 'in-bin', 'seeds': 2, 'params': {'bin_size_m': '0.45,0.5'}}
    """
    words = str(text).split()
    if not words or "=" in words[0]:
        raise InvalidInputError("--family", f"expected 'NAME [seeds=N] [PARAM=V1,V2|start:stop:step] [place=...]', "
                                f"got {text!r}")
    out: dict = {"name": words[0]}
    params: dict = {}
    for w in words[1:]:
        key, sep, val = w.partition("=")
        if not sep or not key or not val:
            raise InvalidInputError("--family", f"expected key=value after the family name, got {w!r} in {text!r}")
        if key == "seeds":
            try:
                out["seeds"] = int(val) if "," not in val else val
            except ValueError:
                raise InvalidInputError("--family", f"seeds: expected an integer or a comma-separated list, got "
                                        f"{val!r}") from None
        elif key == "place":
            out["place"] = val
        else:
            params[key] = val
    if params:
        out["params"] = params
    return out


__all__ = ["FamilySpec", "parse_families", "parse_scene_names", "parse_place", "parse_seeds", "parse_values",
           "parse_family_option", "MAX_SCENES", "FAMILY_KEYS"]
