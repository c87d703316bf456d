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
(repeatable; ``PARAM=lo:hi:step`` for a range), see ``parse_family_option``. The keys and the option
are parsed and checked in ``torso_planner.sweep.scene_keys``.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from torso_planner.world.families import FAMILIES, family_params, generate
from torso_planner.world.files import load_scene, scene_toml
from torso_planner.errors import InvalidInputError
from torso_planner.files import write_text_atomic
from torso_planner.world.scene import Scene

from torso_planner.sweep.run_spec import canonical_sha1
from torso_planner.sweep.scene_keys import MAX_SCENES

SCENES_DIR = "scenes"
"""Where the scene files go inside the sweep's output directory."""


FAMILY_PARAMETERS = tuple(dict.fromkeys(p for fam in FAMILIES for p in family_params(fam)))
"""Every parameter of every shipped family, in first-seen order (one record column each: ``scene_<param>``)."""


# ---------------------------------------------------------------------------------------------- cases
def scene_sha(table: dict) -> str:
    """The content hash of a scene: SHA-1 (hex) of the canonical JSON of its table (``Scene.as_dict()``).

    It does not depend on how the file is formatted: ``scene_sha(load_scene(file).as_dict())`` of a
    written scene file is the hash its runs record."""
    return canonical_sha1(table)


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


__all__ = ["SceneCase", "scene_cases", "write_scene_files", "scene_fields", "scene_sha", "FAMILY_PARAMETERS",
           "SCENES_DIR"]
