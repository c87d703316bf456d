"""What the hands hold is the scene's object: its size, turned with the chest from the grasp on, is the
payload box of the planner, the verification, ``torso check`` and the sidecar (not the robot file's box)."""
import itertools
import json
import math

import numpy as np
import pytest

from torso_planner.cli.main import main
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.tasks.scene_lift import collision_model
from torso_planner.plan.scene_check import DEFAULT_MARGIN_M
from torso_planner.world import load_scene
from torso_planner.world.robot_model import RobotCollisionModel

ROTATED = """name = "rotated-crate"
description = "a crate at 35 deg azimuth, unlike the robot's payload box in every axis, beside a wall"

[[box]]
name = "wall"
centre_m = [0.62, 0.56, 0.15]
size_m = [0.5, 0.04, 0.3]

[object]
centre_m = [0.4096, 0.2868, 0.17]
size_m = [0.26, 0.16, 0.34]
"""


def _corners(centre, half, yaw):
    """(8, 3) corners of a box with half sizes (3,) turned by yaw about the vertical."""
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for sx, sy, sz in itertools.product((-1, 1), repeat=3):
        lx, ly, lz = sx * half[0], sy * half[1], sz * half[2]
        out.append([centre[0] + c * lx - s * ly, centre[1] + s * lx + c * ly, centre[2] + lz])
    return np.array(out)


@pytest.mark.parametrize("yaw_deg", [0.0, 17.0, 35.0, 90.0, 135.0, -60.0])
def test_held_box_covers_the_turned_object_and_is_exact_at_right_angles(yaw_deg):
    base = RobotCollisionModel.default()
    size = (0.26, 0.16, 0.34)
    m = base.holding(size, 0.0, math.radians(yaw_deg))
    half = np.array(m.geometry.payload_half_extents_m)
    # the object's corners seen in the chest frame (turned by -q1) lie inside the held box
    pts = _corners((0, 0, 0), 0.5 * np.array(size), -math.radians(yaw_deg))
    assert np.all(np.abs(pts) <= half + 1e-12)
    # ... and the held box is the smallest axis-aligned one: some corner touches each face
    assert np.allclose(np.abs(pts).max(axis=0), half)
    if yaw_deg % 90 == 0:
        expect = (0.13, 0.08, 0.17) if (yaw_deg // 90) % 2 == 0 else (0.08, 0.13, 0.17)
        assert half.tolist() == pytest.approx(expect, abs=1e-15)
    # nothing else of the robot changes
    assert m.geometry.payload_forward_m == base.geometry.payload_forward_m
    assert m.geometry.chest_half_extents_m == base.geometry.chest_half_extents_m


def test_held_box_refuses_bad_sizes():
    from torso_planner.errors import InvalidInputError
    with pytest.raises(InvalidInputError, match="size_m"):
        RobotCollisionModel.default().holding((0.3, 0.0, 0.4))
    with pytest.raises(InvalidInputError, match="size_m"):
        RobotCollisionModel.default().holding((0.3, 0.2))


@pytest.fixture(scope="module")
def rotated(tmp_path_factory):
    d = tmp_path_factory.mktemp("rotated")
    path = d / "rot.toml"
    path.write_text(ROTATED)
    out = d / "out"
    rc = main(["lift", "--scene", str(path), "--payload-kg", "8", "--out", str(out), "--no-figures"])
    return path, out, rc


def test_rotated_object_lift_keeps_clearance_with_the_true_object(rotated):
    """An independent distance (coal, the object's own box turned with the chest) over every held sample."""
    coal = pytest.importorskip("coal")
    path, out, rc = rotated
    assert rc == 0
    r = solve_lift(LiftTask(scene=str(path), payload_kg=8.0))
    assert r.ok, r.reason
    scene = load_scene(str(path))
    obj = scene.object
    q1_grasp = obj.azimuth_rad
    model = collision_model(r.task)
    wall = scene.solids[0]
    wall_geom = coal.Box(*wall.size_m)
    wall_tf = coal.Transform3s(np.eye(3), np.array(wall.centre_m, float))
    obj_geom = coal.Box(*obj.size_m)
    worst, n = math.inf, 0
    for phase, hold in r.holds.items():
        rows = np.flatnonzero(r.table.phase == phase)
        q = r.table.q[rows, :3]
        centres = model.parts(q, held=True, payload_offset_m=hold).payload_centre
        for k in range(0, len(rows), 5):
            yaw = q[k, 0] - q1_grasp                     # world axes at the grasp, then turned with q1
            c, s = math.cos(yaw), math.sin(yaw)
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            req, res = coal.DistanceRequest(), coal.DistanceResult()
            d = coal.distance(obj_geom, coal.Transform3s(rot, centres[k]), wall_geom, wall_tf, req, res)
            floor = centres[k, 2] - 0.5 * obj.size_m[2] if phase != "grasp" else math.inf
            worst = min(worst, d, floor if phase not in ("grasp", "lift-off") else math.inf)
            n += 1
    assert n > 100
    assert worst >= DEFAULT_MARGIN_M - 1e-9, worst
    side = json.loads((out / "trajectory.json").read_text())
    half = np.array(model.geometry.payload_half_extents_m)
    assert side["held_box"]["size_chest_m"] == pytest.approx((2 * half).tolist())
    assert side["held_box"]["size_chest_m"] != pytest.approx([0.30, 0.20, 0.40])
    assert main(["check", str(out / "trajectory.csv")]) == 0


def test_object_wider_than_the_robot_box_is_not_lifted_through_the_bin_walls(tmp_path):
    from dataclasses import replace

    from torso_planner.world.files import write_scene
    from torso_planner.world.scene import PickObject
    base = load_scene("in-bin")
    wide = write_scene(replace(base, object=PickObject(base.object.centre_m, (0.3, 0.33, 0.4))), tmp_path / "wide.toml")
    # planned with the true object: the 10 mm gaps to the bin walls cannot keep the 20 mm clearance
    r = solve_lift(LiftTask(scene=str(wide)))
    assert not r.ok and "payload" in r.reason and "bin-" in r.reason, r.reason
    # a file planned with the robot's box is invalid against the scene with the wide object
    out = tmp_path / "narrow"
    assert main(["lift", "--scene", "in-bin", "--out", str(out), "--no-figures"]) == 0
    assert main(["check", str(out / "trajectory.csv"), "--scene", str(wide)]) == 1
    assert main(["check", str(out / "trajectory.csv")]) == 0


def test_an_object_turned_to_face_the_robot_is_held_along_the_chest_axes():
    """``[object] yaw_deg`` equal to the azimuth: the held box is the object's own size, no cover."""
    from torso_planner.world.files import scene_toml
    from torso_planner.world.scene import Scene
    import tomllib
    yaw = math.degrees(math.atan2(0.2868, 0.4096))
    text = ROTATED.replace('size_m = [0.26, 0.16, 0.34]\n', f'size_m = [0.26, 0.16, 0.34]\nyaw_deg = {yaw!r}\n')
    scene = Scene.from_dict(tomllib.loads(text))
    assert scene.object.yaw_deg == yaw
    assert Scene.from_dict(tomllib.loads(scene_toml(scene))) == scene      # the file round trip keeps it
    half = RobotCollisionModel.default().holding_object(scene.object).geometry.payload_half_extents_m
    assert half == pytest.approx((0.13, 0.08, 0.17), abs=1e-12)
