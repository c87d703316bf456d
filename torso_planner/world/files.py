"""Scene files (TOML, schema in docs/scenes.md §1): read, write, and the shipped scenes by name.

``load_scene("in-bin")`` reads the shipped ``world/scenes/in-bin.toml``; any other argument is a
path. ``write_scene`` writes the same schema back (a small writer for exactly this schema: the
standard library reads TOML but does not write it), so generated scenes can be replayed.
"""
from __future__ import annotations

import functools
import tomllib
from pathlib import Path

from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.files import write_text_atomic
from torso_planner.toml_text import toml_table, toml_value

from torso_planner.world.families import check_record, generate
from torso_planner.world.scene import Scene

SCENES_DIR = Path(__file__).resolve().parent / "scenes"


@functools.cache
def shipped_names() -> tuple[str, ...]:
    """Names of the shipped scenes (package data ``world/scenes/*.toml``; listed once per process)."""
    return tuple(sorted(p.stem for p in SCENES_DIR.glob("*.toml")))


def resolve(name_or_path) -> Path:
    """The file of a shipped scene name, or the given path; InvalidInputError when neither exists."""
    s = str(name_or_path)
    if s in shipped_names():
        return SCENES_DIR / f"{s}.toml"
    p = Path(s)
    if p.is_file():
        return p
    if p.suffix or "/" in s:
        raise InvalidInputError("scene", f"no scene file {s!r}")
    raise UnknownNameError("scene", s, shipped_names())


def load_scene(name_or_path) -> Scene:
    """A validated scene from a shipped name or a TOML file; errors name the file and the key.

    Read once per file version (path, inode, size, modification and status-change times; a rewrite
    that restores the old modification time, ``cp -p`` or ``rsync -t``, still changes the status-change
    time): a sweep or a task rebuilt with ``dataclasses.replace`` gets the same ``Scene`` object again
    (frozen; treat its ``family`` as read-only).
    """
    path = resolve(name_or_path)
    try:
        st = path.stat()
    except OSError as exc:
        raise InvalidInputError("scene", f"{path}: cannot read ({exc})") from None
    return _load_version(str(path.resolve()), (st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns))


@functools.lru_cache(maxsize=32)
def _load_version(name: str, version: tuple) -> Scene:
    path = Path(name)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError("scene", f"{path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise InvalidInputError("scene", f"{path}: not valid TOML (arrays or inline tables nested too deeply for "
                                "the TOML reader; a scene file nests a few levels)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError("scene", f"{path}: cannot read ({exc})") from None
    try:
        scene = Scene.from_dict(data)
        if scene.family:
            check_record(scene.family)
        return scene
    except InvalidInputError as exc:
        raise InvalidInputError(exc.argument, f"{exc.detail} (in {path})") from None


# --------------------------------------------------------------------------- writer
def scene_toml(scene: Scene) -> str:
    """The scene as TOML text (``Scene.from_dict(tomllib.loads(text)) == scene``)."""
    d = scene.as_dict()
    lines = [f"# scene {scene.name!r}: solids in the robot's base frame [m] (docs/scenes.md)"]
    for k in ("name", "description"):
        if k in d:
            lines.append(f"{k} = {toml_value(d[k], 'scene')}")
    for kind in ("box", "cylinder", "place"):
        for item in d.get(kind, []):
            toml_table(lines, kind, item, "scene", array=True)
    for key in ("object", "family"):
        if key in d:
            toml_table(lines, key, d[key], "scene")
    return "\n".join(lines) + "\n"


def write_scene(scene: Scene, path) -> Path:
    """Write ``scene`` as a scene file (atomically); returns the path."""
    return write_text_atomic(path, scene_toml(scene))


def write_family(name: str, seeds, out_dir, **params) -> list[Path]:
    """Generate ``name`` for every seed and write ``<out_dir>/<name>-s<seed>.toml``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [write_scene(generate(name, int(s), **params), out / f"{name}-s{int(s)}.toml") for s in seeds]
