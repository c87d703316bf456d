"""Pick (and place) in a scene: every phase valid, edges certified, checked again by dense sampling."""
import math

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.errors import UnknownNameError
from torso_planner.tasks.scene_task import plan_scene_task
from torso_planner.tasks.vertical_edge import vertical_support_edge
from torso_planner.world.scene import support_of
from torso_planner.status import Status
from torso_planner.world import Box, PickObject, PlaceTarget, Scene, load_scene
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.payload import PayloadHold
from torso_planner.world.robot_model import RobotCollisionModel

TORSO = Torso.justin()
MODEL = RobotCollisionModel.default(TORSO)
WS = {False: Workspace(TORSO, Load.carried(TORSO), TORSO.tau_limits_nm, Margins()),
      True: Workspace(TORSO, Load.carried(TORSO, 10.0), TORSO.tau_limits_nm, Margins())}


def _dense(path, n=300):
    return np.vstack([a + np.linspace(0, 1, n)[:, None] * (b - a) for a, b in zip(path[:-1], path[1:])])


def _holds(r, scene, place=None):
    """The clearance model of every phase, rebuilt from the result (independent of the planner's objects)."""
    g = MODEL.geometry
    carry = (g.payload_forward_m, g.payload_up_m)
    ph = {p.name: p for p in r.phases}
    obst = Obstacles.from_scene(scene)
    out = {"approach": SceneClearance(MODEL, Obstacles.from_scene(scene, include_object=True))}
    lift = ph["lift"].path
    out["lift"] = SceneClearance(MODEL, obst, held=True, payload_offset_m=PayloadHold(
        r.payload_offset_m, carry, (0.0, 0.0, lift[0, 2]), (0.0, 0.0, lift[-1, 2])))
    return out


@pytest.mark.parametrize("name, planner", [("open-floor", "RRTConnect"), ("in-bin", "RRTConnect"),
                                           ("under-table", "KPIECE1")])
def test_pick_phases_keep_workspace_and_clearance_under_dense_sampling(name, planner):
    scene = load_scene(name)
    r = plan_scene_task(scene, 10.0, planner=planner, seed=1, time_limit_s=3.0)
    assert r.ok, r.reason
    assert [p.name for p in r.phases] == ["approach", "lift-off", "lift"]
    holds = _holds(r, scene)
    for p in r.phases:
        pts = _dense(p.path)
        assert WS[p.held].valid(pts[:, 1:]).all(), p.name
        if p.name in holds:
            assert holds[p.name].clearance(pts, tcp=True, backend="numpy").min() >= 0.02 - 1e-9, p.name
    # the lift-off rises straight up from the grasp by the default 35 mm
    lo = r.phases[1].path
    assert np.allclose(lo[1] - lo[0], [0.0, 0.0, 0.035])
    if name == "under-table":
        assert not r.phases[2].straight_valid          # the straight lift would hit the table's edge


def test_pick_and_place_on_the_shelf():
    scene = load_scene("place-shelf")
    r = plan_scene_task(scene, 10.0, place="on-shelf", seed=1, time_limit_s=3.0)
    assert r.ok, r.reason
    names = [p.name for p in r.phases]
    assert names == ["approach", "lift-off", "lift", "carry", "set-down", "return"]
    carry, down, ret = r.phases[3], r.phases[4], r.phases[5]
    assert not carry.straight_valid                    # the boards are in the way of the straight swing
    assert carry.path[-1, 0] == pytest.approx(math.pi / 2) and ret.path[-1, 0] == pytest.approx(math.pi / 2)
    assert np.allclose(down.path[0] - down.path[1], [0.0, 0.0, 0.035])
    assert r.support == "floor" and "shelf-board" in r.reason
    assert 0.0 < r.straight_invalid_fraction < 1.0


def test_support_of():
    s = load_scene("place-table")
    assert support_of(s, s.object.as_box()) == "floor"
    assert support_of(s, s.object.as_box(s.place("on-table").centre_m)) == "table-top"
    assert support_of(s, s.object.as_box((0.5, 0.0, 0.5))) == ""


def test_lift_off_is_refused_under_a_low_shelf():
    # a board 15 mm above the object's top: the payload cannot rise 35 mm
    board = Box("board", (0.55, 0.0, 0.425), (0.5, 0.5, 0.02))
    scene = Scene("low", (board,), PickObject((0.55, 0.0, 0.2)))
    r = plan_scene_task(scene, 10.0, time_limit_s=0.5)
    assert r.status is Status.PATH_INVALID and "'board'" in r.reason and r.phases[-1].name == "lift-off"
    ok, why = vertical_support_edge(MODEL, WS[True], Obstacles.from_scene(scene), "floor", 0.0,
                                    r.grasp_tcp, 0.035, r.payload_offset_m, 0.02)
    assert not ok and "'board'" in why


def test_expected_failures_are_statuses_naming_the_cause():
    # the robot stands in a box: the start of the approach is in collision
    cage = Box("cage", (0.0, 0.0, 1.6), (0.3, 0.3, 0.2))
    r = plan_scene_task(Scene("cage", (cage,), PickObject((0.55, 0.0, 0.2))), 10.0)
    assert r.status is Status.START_INVALID and "'cage'" in r.reason and "approach" in r.reason
    # a place target beyond the arms' reach
    far = Scene("far", (), PickObject((0.55, 0.0, 0.2)), (PlaceTarget("far", (0.0, 2.5, 0.2)),))
    r = plan_scene_task(far, 10.0, place="far")
    assert r.status is Status.GOAL_UNREACHABLE and "place target 'far' out of reach" in r.reason
    # a place target in mid-air
    air = Scene("air", (), PickObject((0.55, 0.0, 0.2)), (PlaceTarget("air", (0.0, 0.6, 0.9)),))
    r = plan_scene_task(air, 10.0, place="air")
    assert r.status is Status.GOAL_UNREACHABLE and "stand on nothing" in r.reason
    with pytest.raises(UnknownNameError, match="unknown place target 'shelf'"):
        plan_scene_task(load_scene("place-table"), 10.0, place="shelf")


def test_every_phase_spline_is_certified_and_dense_sampling_agrees():
    from scipy.interpolate import CubicSpline
    scene = load_scene("under-table")
    r = plan_scene_task(scene, 10.0, planner="KPIECE1", seed=1, time_limit_s=3.0)
    assert r.ok and all(p.spline_certified for p in r.phases)
    lift = r.phases[2]
    holds = _holds(r, scene)
    q = CubicSpline(lift.joint_path.s, lift.joint_path.q, bc_type="not-a-knot")(np.linspace(0, 1, 20001))
    assert holds["lift"].clearance(q, backend="numpy").min() >= 0.01 - 1e-9


def test_scene_joint_path_follows_q1_per_vertex():
    from torso_planner.errors import InvalidInputError
    from torso_planner.plan.scene_joint_path import scene_joint_path
    path = np.array([[0.0, 0.0, 0.59], [0.0, 0.3, 0.4], [1.0, 0.3, 0.4]])   # move, then turn in place
    jp = scene_joint_path(TORSO, path, spacing_m=0.01)
    assert np.all(np.diff(jp.s) > 0) and jp.s[0] == 0.0 and jp.s[-1] == pytest.approx(1.0)
    k = int(np.argmin(np.abs(jp.tcp - [0.3, 0.4]).sum(axis=1)))
    assert jp.q[k, 0] == pytest.approx(0.0)                                  # q1 still 0 at the corner
    assert np.allclose(jp.q[-1], [1.0, *TORSO.ik(np.array([0.3, 0.4]))[0]])
    assert np.allclose(TORSO.fk(jp.q[:, 1:]), jp.tcp, atol=1e-12)
    step = np.maximum(np.hypot(*np.diff(jp.tcp, axis=0).T), 0.6 * np.abs(np.diff(jp.q[:, 0])))
    assert step.max() <= 0.01 + 1e-12
    with pytest.raises(InvalidInputError, match="does not move"):
        scene_joint_path(TORSO, np.array([[0.0, 0.3, 0.4], [0.0, 0.3, 0.4]]))
    with pytest.raises(InvalidInputError, match="out of reach"):
        scene_joint_path(TORSO, np.array([[0.0, 0.3, 0.4], [0.0, 0.7, 0.4]]))


def test_blend_corners_rounds_only_the_corners():
    """The arc replaces each interior vertex: ends kept, the arc starts and ends on the edges at the
    blend distance, never reaches the vertex, and a straight path is unchanged."""
    import numpy as np
    from torso_planner.model.torso import Torso
    from torso_planner.plan.scene_joint_path import blend_corners
    torso = Torso.justin()
    path = np.array([[0.0, 0.30, 0.10], [0.0, 0.30, 0.40], [0.0, 0.10, 0.40]])
    out = blend_corners(torso, path, radius_m=0.05)
    assert np.array_equal(out[0], path[0]) and np.array_equal(out[-1], path[-1])
    assert np.allclose(out[1], [0.0, 0.30, 0.35]) and np.allclose(out[-2], [0.0, 0.25, 0.40])
    # the corner is cut: a right angle blended over r passes r sqrt(2) / 4 from the vertex
    assert np.linalg.norm(out[1:-1] - path[1], axis=1).min() == pytest.approx(0.05 * 2 ** 0.5 / 4, rel=1e-9)
    # inside the corner's triangle: x <= 0.30, z <= 0.40
    assert (out[:, 1] <= 0.30 + 1e-12).all() and (out[:, 2] <= 0.40 + 1e-12).all()
    straight = np.array([[0.0, 0.30, 0.10], [0.0, 0.30, 0.40]])
    assert np.array_equal(blend_corners(torso, straight), straight)


def test_vertical_edge_checks_the_payload_against_the_robot_itself():
    # the open floor: nothing but the floor (the support) near the payload
    scene = load_scene("open-floor")
    r = plan_scene_task(scene, 10.0, time_limit_s=0.5)
    assert r.ok
    obst = Obstacles.from_scene(scene)
    args = (MODEL, WS[True], obst, "floor", 0.0, r.grasp_tcp, 0.035)
    ok, why = vertical_support_edge(*args, r.payload_offset_m, 0.02)
    assert ok, why
    # the certificate is a lower bound: dense sampling of the real offset's self distances stays above it
    held = SceneClearance(MODEL, obst, held=True, payload_offset_m=r.payload_offset_m)
    t = np.linspace(0.0, 1.0, 2001)
    x, z = r.grasp_tcp
    dense = held.self_table(np.column_stack([np.zeros_like(t), np.full_like(t, x), z + 0.035 * t]), tcp=True)
    assert dense.min() >= 0.02 + held.self_margin_m
    # a hold that puts the box into the robot (5 cm in front of the TCP, level with it: the chest
    # block and the l3 capsule) is refused, naming the part
    ok, why = vertical_support_edge(*args, (0.05, 0.0), 0.02)
    assert not ok and "within 0.0 mm of the robot's link l3" in why and "self margin" in why


def test_grasp_keep_clear_is_the_exact_payload_chest_distance():
    from torso_planner.tasks.scene_task import payload_chest_keep_clear
    rng = np.random.default_rng(3)
    d, h = 0.55, 0.2
    slack, describe = payload_chest_keep_clear(MODEL, d, h, 0.035)
    tcp = np.column_stack([rng.uniform(0.0, 0.7, 1000), rng.uniform(-0.7, 0.3, 1000)])
    tcp = tcp[np.hypot(*tcp.T) < 0.95 * (TORSO.l2_m + TORSO.l3_m)][:300]      # within the links' reach
    # the payload where it stands, held from each TCP pose: the exact numpy distance to the chest block
    off = np.column_stack([d - tcp[:, 0], h - MODEL.hip_height_m - tcp[:, 1]])
    exact = np.array([SceneClearance(MODEL, Obstacles.from_scene(load_scene("open-floor")), held=True,
                                     payload_offset_m=tuple(o)).self_table(np.array([0.0, *t]), tcp=True)[0, 2]
                      for o, t in zip(off, tcp)])
    assert np.allclose(slack(tcp) + 0.035, exact, atol=1e-9)
    assert (exact == 0.0).any() and (exact > 0.1).any()       # both sides of the requirement are probed
    assert "chest" in describe(-0.01)


def test_the_place_pose_keeps_the_payload_off_the_chest():
    # the empty-handed approach workspace puts the 0 kg place pose closest to the target: without the
    # chest term its payload was 34.4 mm from the chest (35 mm needed) and the carry's goal was invalid
    for name, place in (("place-table", "on-table"), ("place-shelf", "on-shelf")):
        r = plan_scene_task(load_scene(name), 0.0, place=place, time_limit_s=0.5)
        assert r.ok, r.reason


def test_grasp_ruled_out_by_the_chest_alone_says_so():
    from torso_planner.tasks.grasp import ReachModel, choose_grasp
    from torso_planner.tasks.scene_task import payload_chest_keep_clear
    reach = ReachModel()
    ok = choose_grasp(reach, 0.55, WS[False], WS[True])
    assert ok.feasible
    # a requirement no pose can meet (2 m from the chest): the pose exists for the load cases, not for it
    g = choose_grasp(reach, 0.55, WS[False], WS[True], keep_clear=payload_chest_keep_clear(MODEL, 0.55, 0.2, 2.0))
    assert not g.feasible and "2000 mm from the robot's chest" in g.reason and "at the best pose" in g.reason
