"""The scenes of a sweep: spec keys ``scenes``, ``families`` and ``place`` -> the scene cases of its runs.

A sweep with scenes plans the task of ``torso_planner.tasks.lift.LiftTask(scene=..., place=...)`` in every
scene case instead of drawing object positions in the empty world (the object is the scene's).
Spec keys (inside ``[sweep]``; ``[[families]]`` may also stand at the top level of the file)::

    scenes = ["in-bin", "path/to/scene.toml"]   # shipped scene names or scene files
    place = "all"          # "all": one case per place target of the scene (none: a lift);
                           # "none": lift only; or a list of target names
    [[families]]           # a scene family (torso_planner.world.families) x seeds x a parameter grid
    name = "in-bin"
    seeds = 4              # N: seeds 0..N-1; or a list of seeds >= 0
    params = {bin_size_m = [0.45, 0.55], object_noise_m = 0.02}   # a number, a list, or "start:stop:step"
    place = "all"          # as above, for this family (default: the sweep's ``place``)

Every combination of a family's parameter values (the grid, in the order of the table) and
seeds is one scene: ``torso_planner.world.families.generate(name, seed, **params)``. A ``SceneCase`` is one
scene and one place target (or none). Its scene file (``torso_planner.world.files.scene_toml``, which
``torso_planner.world.files.load_scene`` reads back to an equal scene) is written into the sweep's output
directory as ``scenes/<label>-<sha8>.toml`` (``write_scene_files``), where sha is the scene's
content hash (``scene_sha``: SHA-1 of its table's canonical JSON), which goes into the run id. The record of a run stores that file,
the family, the seed and each parameter, so a run can be replayed from its directory alone
(``torso_planner.world.families.replay`` regenerates a family scene from the file's ``[family]`` table).

CLI: ``--scenes a,b``, ``--place all|none|a,b`` and ``--family 'NAME seeds=N PARAM=V1,V2 place=...'``
(repeatable; ``PARAM=lo:hi:step`` for a range), see ``parse_family_option``.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import numbers
from dataclasses import dataclass
from pathlib import Path

from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.world.families import FAMILIES, family_params
from torso_planner.world.files import resolve
from torso_planner.world.files import scene_toml
from torso_planner.world.families import generate
from torso_planner.world.files import load_scene
from torso_planner.files import write_text_atomic
from torso_planner.world.scene import Scene

MAX_SCENES = 10_000
"""A sweep with more scene cases than this is refused (a typo such as seeds = 1e9 would hang)."""
SCENES_DIR = "scenes"
"""Where the scene files go inside the sweep's output directory."""
FAMILY_KEYS = ("name", "seeds", "params", "place")
"""The keys of one ``[[families]]`` entry."""


def _family_params_all() -> tuple[str, ...]:
    names: list[str] = []
    for fam in FAMILIES:
        for p in family_params(fam):
            if p not in names:
                names.append(p)
    return tuple(names)


FAMILY_PARAMETERS = _family_params_all()
"""Every parameter of every shipped family, in first-seen order (one record column each: ``scene_<param>``)."""


def _shown(value) -> str:
    text = repr(value)
    return (text[:57] + "...") if len(text) > 60 else text


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


# ---------------------------------------------------------------------------------------------- parsing
def parse_seeds(value, where: str) -> tuple[int, ...]:
    """``N`` (seeds 0..N-1, N in 1..MAX_SCENES) or a list of distinct integers >= 0."""
    arg = f"{where}.seeds"
    if _is_number(value) and not isinstance(value, bool):
        if not (float(value).is_integer() and 1 <= value <= MAX_SCENES):
            raise InvalidInputError(arg, f"expected a number of seeds in 1..{MAX_SCENES} or a list of seeds >= 0, "
                                    f"got {_shown(value)}")
        return tuple(range(int(value)))
    if isinstance(value, str):
        try:
            value = [int(v) for v in value.split(",") if v.strip()]
        except ValueError:
            raise InvalidInputError(arg, f"expected a number of seeds or a list of integers >= 0, got {value!r}") \
                from None
    if not isinstance(value, (list, tuple)) or not value:
        raise InvalidInputError(arg, f"expected a number of seeds in 1..{MAX_SCENES} or a non-empty list of seeds "
                                f">= 0, got {_shown(value)}")
    out = []
    for v in value:
        if not (_is_number(v) and float(v).is_integer() and 0 <= v < 2 ** 31):
            raise InvalidInputError(arg, f"a seed must be an integer in [0, 2^31), got {_shown(v)}")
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
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            if n > MAX_SCENES:
                raise InvalidInputError(arg, f"{value!r} gives {n} values; at most {MAX_SCENES}")
            return tuple(round(start + i * step, 9) for i in range(n))
        value = nums
    if _is_number(value):
        value = [value]
    if not isinstance(value, (list, tuple)) or not value or not all(_is_number(v) for v in value):
        raise InvalidInputError(arg, f"expected a number, a non-empty list of numbers or 'start:stop:step', "
                                f"got {_shown(value)}")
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
                                f"{_shown(value)}")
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
            raise InvalidInputError(where, f"expected a table (name, seeds, params, place), got {_shown(value)}")
        extra = sorted(set(value) - set(FAMILY_KEYS))
        if extra:
            raise InvalidInputError(where, f"unknown key(s) {', '.join(extra)}; known: {', '.join(FAMILY_KEYS)}")
        name = value.get("name")
        if not isinstance(name, str):
            raise InvalidInputError(f"{where}.name", f"expected a family name; choose one of "
                                    f"{', '.join(sorted(FAMILIES))}, got {_shown(name)}")
        if name not in FAMILIES:
            raise InvalidInputError(f"{where}.name", f"unknown scene family {name!r}; choose one of "
                                    f"{', '.join(sorted(FAMILIES))}")
        seeds = parse_seeds(value.get("seeds", 1), where)
        params = value.get("params", {})
        if not isinstance(params, dict):
            raise InvalidInputError(f"{where}.params", f"expected a table {{parameter = values}}, got {_shown(params)}")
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
        raise InvalidInputError("families", f"expected a list of tables ([[families]]), got {_shown(value)}")
    return tuple(FamilySpec.from_value(v, i) for i, v in enumerate(value))


def parse_scene_names(value) -> tuple[str, ...]:
    """The ``scenes`` key: shipped scene names or scene file paths (checked to exist)."""
    if isinstance(value, str):
        value = [v.strip() for v in value.split(",") if v.strip()]
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) and v for v in value):
        raise InvalidInputError("scenes", f"expected a list of scene names or files, got {_shown(value)}")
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


# ---------------------------------------------------------------------------------------------- cases
def scene_sha(table: dict) -> str:
    """The content hash of a scene: SHA-1 (hex) of the canonical JSON of its table (``Scene.as_dict()``).

    It does not depend on how the file is formatted: ``scene_sha(load_scene(file).as_dict())`` of a
    written scene file is the hash its runs record."""
    blob = json.dumps(table, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha1(blob.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class SceneCase:
    """One scene (and place target) of a sweep.

    Attributes:
        label: what the figures and experiments group by: the family name, or the listed scene's name.
        scene_name: the scene's own name.
        source: the listed name or path, or "" for a family scene.
        family, seed, params: the generator and its arguments ("" / -1 / {} for a listed scene
            without a ``[family]`` record; a listed scene with one reports that record).
        place: the place target, or "" for a lift.
        text: the scene file's text; sha: the content hash (``scene_sha``); file: its path inside the
            output directory.
        table: the scene as a plain table (``Scene.as_dict()``), what the run's task carries.
    """

    label: str
    scene_name: str
    source: str
    family: str
    seed: int
    params: dict
    place: str
    text: str
    sha: str
    file: str
    table: dict

    def meta(self) -> dict:
        """What a run records about its scene (``Run.scene``; JSON types)."""
        return {"label": self.label, "name": self.scene_name, "source": self.source, "family": self.family,
                "seed": self.seed, "params": dict(self.params), "place": self.place, "sha": self.sha,
                "file": self.file}


def _place_targets(scene, place, where: str) -> list[str]:
    names = [p.name for p in scene.places]
    if place == "none":
        return [""]
    if place == "all":
        return names or [""]
    missing = [p for p in place if p not in names]
    if missing:
        raise InvalidInputError(where, f"place target(s) {', '.join(missing)} not in scene {scene.name!r} "
                                f"(its targets: {', '.join(names) or 'none'})")
    return list(place)


def _case(scene, label: str, source: str, place: str) -> SceneCase:
    text = scene_toml(scene)
    sha = scene_sha(scene.as_dict())
    fam = scene.family or {}
    file_label = label if not fam or label != fam.get("name") else f"{label}-s{fam.get('seed', 0)}"
    safe = "".join(c if c.isalnum() or c in "._-" else "_" for c in file_label)[:80]
    return SceneCase(label=label, scene_name=scene.name, source=source, family=str(fam.get("name", "")),
                     seed=int(fam.get("seed", -1)), params=dict(fam.get("params", {})), place=place, text=text,
                     sha=sha, file=f"{SCENES_DIR}/{safe}-{sha[:8]}.toml", table=scene.as_dict())


def scene_cases(scenes, families, place) -> list[SceneCase]:
    """The scene cases of a spec, in order: the listed scenes, then every family's grid x seeds.

    Args:
        scenes: listed scene names or paths (``parse_scene_names``).
        families: ``FamilySpec`` entries.
        place: the sweep's place setting (``parse_place``), each family may override it.
    """
    out: list[SceneCase] = []
    for s in scenes:
        sc = load_scene(s)
        if sc.object is None:
            raise InvalidInputError("scenes", f"scene {s!r} has no [object] to pick (a sweep plans pick tasks)")
        for target in _place_targets(sc, place, "place"):
            out.append(_case(sc, sc.name, s, target))
    for i, fam in enumerate(families):
        fplace = place if fam.place is None else fam.place
        where = f"families[{i}]"
        n = len(fam.seeds) * math.prod(len(v) for _, v in fam.params)
        if len(out) + n > MAX_SCENES:
            raise InvalidInputError(where, f"{len(out) + n} scenes; at most {MAX_SCENES} (fewer seeds or values)")
        for params in fam.grid():
            for seed in fam.seeds:
                try:
                    sc = generate(fam.name, seed, **params)
                except InvalidInputError as exc:
                    raise InvalidInputError(f"{where}.params", f"family {fam.name!r} with {params}: "
                                            f"{exc}") from None
                for target in _place_targets(sc, fplace, f"{where}.place"):
                    out.append(_case(sc, fam.name, "", target))
    return out


def write_scene_files(runs, out_dir) -> list[Path]:
    """Write the scene file of every scene run into ``out_dir`` (skipping files already there and
    equal); return the paths. A file that exists with other content is an error (the directory
    belongs to another sweep or was edited)."""
    out_dir = Path(out_dir)
    written: dict[str, Path] = {}
    for r in runs:
        meta = getattr(r, "scene", None)
        if not meta or meta["file"] in written:
            continue
        path = out_dir / meta["file"]
        scene = Scene.from_dict(r.task["scene"])
        text = scene_toml(scene)
        if scene_sha(scene.as_dict()) != meta["sha"]:
            raise InvalidInputError("scene", f"run {r.run_id}: its scene table does not hash to {meta['sha'][:8]}")
        if path.is_file():
            if path.read_text(encoding="utf-8") != text:
                raise InvalidInputError("scene", f"{path} exists with other content (edited, or from another "
                                        "sweep); remove it or use another --out")
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            write_text_atomic(path, text)
        written[meta["file"]] = path
    return list(written.values())


def scene_fields(meta: dict | None) -> dict:
    """The record fields of a run's scene (``sweep_records.SCENE_FIELDS``), or {} for a run without one."""
    if not meta:
        return {}
    out = {"scene": meta["label"], "scene_name": meta["name"], "scene_file": meta["file"], "scene_sha": meta["sha"],
           "scene_family": meta["family"], "scene_seed": meta["seed"], "place": meta["place"],
           "scene_params": json.dumps(meta["params"], sort_keys=True)}
    for p in FAMILY_PARAMETERS:
        out[f"scene_{p}"] = float(meta["params"][p]) if p in meta["params"] else math.nan
    return out


__all__ = ["FamilySpec", "SceneCase", "parse_families", "parse_scene_names", "parse_place", "parse_seeds",
           "parse_values", "parse_family_option", "scene_cases", "write_scene_files", "scene_fields", "scene_sha",
           "FAMILY_PARAMETERS", "SCENES_DIR", "MAX_SCENES"]
