"""MuJoCo as an independent collision check of executed scene tasks: the scene's solids and the
robot's collision solids as geoms, contacts reported (steps, pairs, depth) and part of the verdict."""
import json

import mujoco
import numpy as np
import pytest

from torso_planner.cli.main import main
from torso_planner.errors import InvalidInputError
from torso_planner.execute import execute
from torso_planner.execute.contacts import ContactReport
from torso_planner.execute.files import recorded_contact_scene, recorded_robot
from torso_planner.execute.mjcf import build_mjcf
from torso_planner.execute.plant import TorsoPlant
from torso_planner.execute.scene_geoms import (FLOOR_GEOM, OBJECT_GEOM, PAYLOAD_BOX_BODY, ROBOT_GEOMS, ContactScene,
                                               band_attributes, placed_geom, solid_geom)
from torso_planner.model.torso import Torso
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.verify.table import TrajectoryTable
from torso_planner.world import Scene
from torso_planner.world.distance import distance_table
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.robot_model import RobotCollisionModel
from torso_planner.world.solids import Box, Cylinder


@pytest.fixture(scope="module")
def bin_lift(tmp_path_factory):
    """``torso lift --scene in-bin --payload-kg 10``: the trajectory file and its sidecar."""
    out = tmp_path_factory.mktemp("bin") / "lift"
    assert main(["lift", "--scene", "in-bin", "--payload-kg", "10", "--no-figures", "--out", str(out)]) == 0
    return out / "trajectory.csv"


def _forged(bin_lift, tmp_path, phase="lift"):
    """A copy of the in-bin lift whose sidecar's scene has a 10 cm box where the chest is halfway
    through ``phase`` (the scene stays valid: it floats above the bin, touching nothing)."""
    table = TrajectoryTable.read_csv(bin_lift)
    rows = np.flatnonzero(table.phase == phase)
    k = int(rows[len(rows) // 2])
    chest = RobotCollisionModel.default(Torso.justin()).parts(table.q[k, :3]).chest_centre[0]
    doc = json.loads(bin_lift.with_suffix(".json").read_text())
    doc["scene"]["box"].append({"name": "intruder", "centre_m": [float(chest[0]) + 0.1, float(chest[1]),
                                                                 float(chest[2])], "size_m": [0.1, 0.1, 0.1]})
    csv = tmp_path / "trajectory.csv"
    csv.write_bytes(bin_lift.read_bytes())
    csv.with_suffix(".json").write_text(json.dumps(doc))
    return csv


# ------------------------------------------------------------------ (a) a planned scene task: no contact
def test_a_shipped_scene_lift_executes_without_contact(bin_lift, tmp_path, capsys):
    out = tmp_path / "ex"
    assert main(["execute", str(bin_lift), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "contacts in scene 'in-bin' (MuJoCo): 0 of " in text and "CONTACT:" not in text
    assert "WITHIN TOLERANCE" in text and "no robot-scene contact" in text
    doc = json.loads((out / "execution.json").read_text())
    c = doc["contacts"]
    assert doc["status"] == "ok" and c["scene"] == "in-bin"
    assert c["contact_steps"] == 0 and c["contact_pairs"] == 0 and c["pairs"] == [] and c["max_penetration_m"] == 0.0
    assert c["checked_steps"] == 2 * doc["metrics"]["ticks"]
    assert 0.02 < c["min_distance_m"] < c["band_m"]          # the planner's 20 mm, seen by MuJoCo
    xml = (out / "model.xml").read_text()
    for name in ROBOT_GEOMS + ("solid:bin-front", "solid:mobile-base", FLOOR_GEOM, OBJECT_GEOM):
        assert f'name="{name}"' in xml
    assert 'contact="disable"' not in xml


# ------------------------------------------------------------------ (b) a box on the path: contact, exit 1
def test_a_box_on_the_path_is_a_contact_naming_the_part_and_the_obstacle(bin_lift, tmp_path, capsys):
    csv = _forged(bin_lift, tmp_path)
    out = tmp_path / "ex"
    assert main(["execute", str(csv), "--out", str(out)]) == 1
    text = capsys.readouterr().out
    assert "NOT WITHIN TOLERANCE (collision)" in text
    assert "CONTACT: chest - solid:intruder: penetrates by up to" in text
    doc = json.loads((out / "execution.json").read_text())
    c = doc["contacts"]
    assert doc["status"] == "collision" and c["contact_steps"] > 0 and c["contact_pairs"] >= 1
    assert c["max_penetration_m"] > 0.0 and c["min_distance_m"] < 0.0
    pair = next(p for p in c["pairs"] if p["obstacle"] == "solid:intruder")
    assert pair["robot"] == "chest" and pair["steps"] > 0 and pair["max_penetration_m"] > 0.0
    assert "chest penetrates solid:intruder" in doc["reason"]
    # without the scene the same file is not checked for contacts (and the box is not there)
    assert main(["execute", str(csv), "--out", str(tmp_path / "plain"), "--no-contacts"]) == 0
    assert "contacts in scene" not in capsys.readouterr().out
    assert json.loads((tmp_path / "plain" / "execution.json").read_text())["contacts"] is None


def test_a_sidecar_whose_holds_do_not_fit_is_refused(bin_lift, tmp_path, capsys):
    doc = json.loads(bin_lift.with_suffix(".json").read_text())
    del doc["holds"]["lift-off"]
    csv = tmp_path / "trajectory.csv"
    csv.write_bytes(bin_lift.read_bytes())
    csv.with_suffix(".json").write_text(json.dumps(doc))
    assert main(["execute", str(csv), "--out", str(tmp_path / "ex")]) == 2
    err = capsys.readouterr().err
    assert "trajectory.json" in err and "lift-off" in err


# ------------------------------------------------------------------ (c) the dynamics are unchanged
def test_the_collision_geoms_change_nothing_without_contact(bin_lift):
    torso, _ = recorded_robot(bin_lift)
    scene = recorded_contact_scene(bin_lift, torso)
    table = TrajectoryTable.read_csv(bin_lift)
    plain, checked = execute(table, torso), execute(table, torso, scene=scene)
    assert plain.contacts is None and isinstance(checked.contacts, ContactReport) and checked.contacts.ok
    assert plain.ok and checked.ok
    for name in ("q", "dq", "ddq", "tcp", "tau_cmd", "tau_applied"):
        assert np.array_equal(getattr(plain, name), getattr(checked, name)), name
    plant = TorsoPlant(checked.mjcf)
    assert np.array_equal(plant.model.body_mass[:len(TorsoPlant(plain.mjcf).model.body_mass)],
                          TorsoPlant(plain.mjcf).model.body_mass)
    assert plant.model.body_mass[plant.body_id(PAYLOAD_BOX_BODY)] == 0.0


def test_without_a_scene_the_model_is_todays(bin_lift):
    xml = build_mjcf(Torso.justin())
    assert '<flag contact="disable"/>' in xml and "link_l2" not in xml and "solid:" not in xml
    assert recorded_contact_scene(bin_lift.parent / "missing.csv", Torso.justin()) is None


# ------------------------------------------------------------------ the geoms are the planner's solids
def test_mujoco_distances_equal_the_planners_solid_for_solid():
    torso = Torso.justin()
    scene = Scene("probe", solids=(Box("wall", (0.7, 0.1, 0.6), (0.1, 0.6, 1.2), 30.0),
                                   Cylinder("post", (0.3, -0.5, 0.9), 0.08, 1.8),
                                   Box("shelf", (0.35, 0.05, 1.45), (0.2, 0.2, 0.04), -20.0)))
    model = RobotCollisionModel.default(torso).holding((0.3, 0.2, 0.25), 0.3, 0.0)   # a turned box: its bounding box
    plant = TorsoPlant(build_mjcf(torso, contacts=ContactScene(scene, model, {})))
    obstacles = Obstacles.from_scene(scene)
    geoms = [FLOOR_GEOM if n == "floor" else solid_geom(n) for n in obstacles.names]
    rng = np.random.default_rng(0)
    compared = 0
    for _ in range(60):
        q = np.array([rng.uniform(-1.0, 1.0), rng.uniform(-0.2, 1.2), rng.uniform(0.0, 2.0)])
        off = (rng.uniform(0.1, 0.4), rng.uniform(-0.5, 0.0))
        plant.reset(q)
        plant.model.body_pos[plant.body_id(PAYLOAD_BOX_BODY)] = (off[0], 0.0, off[1])
        mujoco.mj_forward(plant.model, plant.data)
        want = distance_table(model.parts(q, held=True, payload_offset_m=off), obstacles)[0]
        for i, part in enumerate(ROBOT_GEOMS):
            for j, obstacle in enumerate(geoms):
                if 1e-3 < want[i, j] < 0.5:
                    got = mujoco.mj_geomDistance(plant.model, plant.data, plant.geom_id(part), plant.geom_id(obstacle),
                                                 1.0, None)
                    assert abs(got - want[i, j]) < 1e-7, (part, obstacle, q, off)
                    compared += 1
    assert compared > 300


# ------------------------------------------------------------------ a pick and place
def test_a_pick_and_place_switches_the_object_and_executes_without_contact():
    res = solve_lift(LiftTask(scene="place-table", place="on-table", payload_kg=10.0))
    assert res.ok
    cs = ContactScene.of_lift(res)
    placed = placed_geom("on-table")
    assert OBJECT_GEOM in cs.phase("approach").obstacles and placed not in cs.phase("approach").obstacles
    assert placed in cs.phase("return").obstacles and OBJECT_GEOM not in cs.phase("return").obstacles
    assert cs.phase("approach").hold is None and cs.phase("return").hold is None
    assert cs.phase("grasp").support == FLOOR_GEOM or cs.phase("grasp").support.startswith("solid:")
    assert cs.phase("release").support is not None and cs.phase("carry").support is None
    ex = execute(res.table, res.task.torso_model(), scene=cs)
    assert ex.ok, ex.reason
    assert ex.contacts.ok and ex.contacts.min_distance_m is not None and ex.contacts.min_distance_m > 0.0
    with pytest.raises(InvalidInputError, match="not a phase"):
        cs.phase("dance")


def test_the_contact_band_follows_the_mujoco_version():
    # MuJoCo 3.9 made gap a detection band beyond margin; before, margin was the detection threshold
    # and forces began at margin - gap: both give forces at a penetration, inactive contacts within 5 cm
    assert band_attributes(0.05, "3.9.0") == band_attributes(0.05, "4.2.0") == 'margin="0" gap="0.05"'
    assert band_attributes(0.05, "3.1.6") == 'margin="0.05" gap="0.05"'
