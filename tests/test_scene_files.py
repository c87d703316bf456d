"""Scene files: schema round trip, shipped scenes, families (seeded, replayable), clear errors."""
import tomllib

import numpy as np
import pytest

from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.world import Box, Cylinder, PickObject, PlaceTarget, Scene, load_scene, shipped_names, write_scene
from torso_planner.world.families import family_params, generate, replay, shipped_scenes
from torso_planner.world.files import write_family
from torso_planner.world.files import scene_toml


def test_shipped_scenes_are_the_families_at_defaults():
    assert set(shipped_names()) == {"open-floor", "mobile-base", "under-table", "in-bin", "place-table",
                                    "place-shelf"}
    for name, s in shipped_scenes().items():
        assert load_scene(name) == s, name


def test_every_shipped_scene_has_the_floor_object_in_reach_and_no_overlap():
    for name in shipped_names():
        s = load_scene(name)
        assert s.object is not None
        assert 0.25 <= s.object.distance_m <= 0.75
        assert s.object.as_box().z_range_m[0] == pytest.approx(0.0)   # stands on the floor


def test_toml_round_trip_with_cylinder_yaw_and_places(tmp_path):
    s = Scene("mine", (Box("a", (1.0, 0.0, 0.5), (0.2, 0.3, 1.0), yaw_deg=30.0),
                       Cylinder("c", (0.0, 1.0, 0.25), 0.1, 0.5)),
              PickObject((0.5, -0.3, 0.2)), (PlaceTarget("p", (0.0, 1.0, 0.7)),), description='quote " here')
    p = write_scene(s, tmp_path / "mine.toml")
    assert load_scene(p) == s
    assert Scene.from_dict(tomllib.loads(scene_toml(s))) == s


def test_families_are_seeded_recorded_and_replayable(tmp_path):
    a = generate("in-bin", 3, object_noise_m=0.03)
    b = generate("in-bin", 3, object_noise_m=0.03)
    c = generate("in-bin", 4, object_noise_m=0.03)
    assert a == b and a.object != c.object
    assert a.family == {"name": "in-bin", "seed": 3, "params": {"bin_size_m": 0.45, "bin_wall_height_m": 0.45, "object_noise_m": 0.03}}
    assert replay(a) == a
    paths = write_family("under-table", [0, 1, 2], tmp_path, table_height_m=0.6, object_noise_m=0.02)
    scenes = [load_scene(p) for p in paths]
    assert [replay(s) for s in scenes] == scenes
    assert all(s.solid("table-top").z_range_m[1] == pytest.approx(0.6) for s in scenes)
    assert len({s.object.centre_m for s in scenes}) == 3


def test_noise_moves_the_object_within_its_bound():
    pts = np.array([generate("open-floor", k, object_noise_m=0.05).object.centre_m for k in range(50)])
    assert np.abs(pts[:, 0] - 0.55).max() <= 0.05 and np.abs(pts[:, 1]).max() <= 0.05
    assert np.abs(pts[:, :2] - [0.55, 0.0]).max() > 0.02         # noise really applied


def test_bin_noise_keeps_the_object_inside_the_bin():
    for k in range(30):
        generate("in-bin", k, object_noise_m=0.5)       # would raise if the object hit a wall


def test_family_parameters_are_used():
    assert generate("place-shelf", 0, shelf_height_m=1.2).place("on-shelf").centre_m[2] == pytest.approx(1.4)
    wall = generate("in-bin", 0, bin_size_m=0.6, bin_wall_height_m=0.2).solid("bin-left")
    assert wall.size_m[0] == pytest.approx(0.6) and wall.z_range_m[1] == pytest.approx(0.2)
    assert set(family_params("under-table")) == {"table_height_m", "object_noise_m"}
    assert generate("mobile-base", 0, object_distance_m=0.6).object.centre_m == pytest.approx((0.0, 0.6, 0.2))
    assert generate("place-table", 0, object_distance_m=0.6).object.centre_m == pytest.approx((0.0, -0.6, 0.2))


@pytest.mark.parametrize("call, exc, match", [
    (lambda: generate("attic"), UnknownNameError, "unknown scene family 'attic'; choose one of"),
    (lambda: generate("in-bin", 0, table_height_m=0.5), InvalidInputError, "unknown parameter.*table_height_m"),
    (lambda: generate("in-bin", 0, bin_size_m=0.25), InvalidInputError, "bin_size_m.*does not fit"),
    (lambda: generate("under-table", 0, table_height_m=0.3), InvalidInputError, "no room"),
    (lambda: generate("under-table", 0, table_height_m=0.51), InvalidInputError, r"at least 80 mm .*>= 0.52 m"),
    (lambda: generate("in-bin", -1), InvalidInputError, "seed"),
    (lambda: load_scene("attic"), UnknownNameError, "unknown scene 'attic'; choose one of.*in-bin"),
    (lambda: load_scene("/nonexistent/x.toml"), InvalidInputError, "no scene file"),
])
def test_bad_family_and_name_input(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


def test_bad_toml_names_the_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("name = \n")
    with pytest.raises(InvalidInputError, match="bad.toml: not valid TOML"):
        load_scene(p)
    p.write_text('name = "x"\n[[box]]\nname = "a"\ncentre_m = [0, 0, 0.5]\nsize_m = [1, 1, 1]\ncolour = 3\n')
    with pytest.raises(InvalidInputError, match=r"box\[0\]: unknown key\(s\) colour.*bad.toml"):
        load_scene(p)


def test_a_scene_file_is_read_once_per_version(tmp_path):
    """load_scene returns the same object for an unchanged file, and the new contents once the file changes."""
    path = tmp_path / "s.toml"
    write_scene(Scene("one", solids=(Box("b", (0.5, 0.0, 0.2), (0.1, 0.1, 0.1)),)), path)
    first = load_scene(path)
    assert load_scene(str(path)) is first and load_scene(path.resolve()) is first
    write_scene(Scene("two", solids=(Box("b", (0.6, 0.0, 0.2), (0.1, 0.1, 0.1)), Box("c", (0.8, 0.0, 0.2),
                                                                                  (0.1, 0.1, 0.1)))), path)
    second = load_scene(path)
    assert second.name == "two" and len(second.solids) == 2
    import os
    st = os.stat(path)                                  # a rewrite that restores the old size and mtime
    text = path.read_text().replace('"two"', '"owt"')
    with open(path, "w") as fh:                         # in place: the same inode
        fh.write(text)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert os.stat(path).st_size == st.st_size and load_scene(path).name == "owt"
    path.unlink()
    with pytest.raises(InvalidInputError, match="no scene file"):
        load_scene(path)
