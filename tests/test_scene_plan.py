"""Planning in a scene: (q1, x, z) states valid in the workspace and collision-free with a margin,
edges exact in the workspace and certified against the obstacles."""
import math

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.errors import InvalidInputError
from torso_planner.plan.scene_check import SceneCheck
from torso_planner.plan.scene_ompl import SCENE_RANGE_M, make_scene_planner
from torso_planner.plan.scene_plan import plan_in_scene
from torso_planner.status import Status
from torso_planner.world import Box, Cylinder, Scene
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.robot_model import RobotCollisionModel

TORSO = Torso.justin()
MODEL = RobotCollisionModel.default(TORSO)
APPROACH = Workspace(TORSO, Load.carried(TORSO), TORSO.tau_limits_nm, Margins())
STAND = np.array([0.0, *TORSO.fk(np.radians([-10.0, 20.0]))])


def _wall_check(margin=0.02):
    # a wall at chest height between the standing pose and a pose far forward
    wall = Box("wall", (0.25, 0.0, 1.50), (0.04, 1.2, 0.5))
    return SceneCheck(APPROACH, SceneClearance(MODEL, Scene("wall", (wall,))), margin_m=margin)


def _dense(check, path, n=400):
    pts = [a + np.linspace(0, 1, n)[:, None] * (b - a) for a, b in zip(path[:-1], path[1:])]
    return check.clearance.clearance(np.vstack(pts), tcp=True, backend="numpy").min()


def test_states_name_the_constraint_or_obstacle():
    chk = _wall_check()
    assert chk.state_problem(STAND) is None and chk.valid_state(*STAND)
    inside = np.array([0.0, 0.15, 0.45])                  # chest in the wall
    assert "collision: chest" in chk.state_problem(inside) and "'wall'" in chk.state_problem(inside)
    assert "out of reach" in chk.state_problem(np.array([0.0, 0.7, 0.0]))       # a workspace constraint first
    assert chk.state_problem(np.array([math.radians(250.0), *STAND[1:]])).startswith("q1_range")


def test_a_post_forces_the_planner_and_the_path_keeps_the_margin():
    # bent forward, turning from one side to the other: a post in front blocks the straight swing
    post = Cylinder("post", (0.55, 0.0, 0.5), 0.05, 1.0)
    chk = SceneCheck(APPROACH, SceneClearance(MODEL, Scene("post", (post,))), margin_m=0.02)
    start, goal = np.array([-0.8, 0.45, 0.05]), np.array([0.8, 0.45, 0.05])
    assert chk.state_problem(start) is None and chk.state_problem(goal) is None
    for planner in ("RRTConnect", "KPIECE1"):
        r = plan_in_scene(chk, start, goal, planner=planner, seed=2, time_limit_s=5.0)
        assert r.ok, r.reason
        assert not r.straight_valid and not r.direct
        assert r.check(chk)
        assert _dense(chk, r.path) >= 0.02 - 1e-9           # independent numpy backend, dense samples
        assert r.n_edge_evaluations > 0 and r.n_motion_checks > 0
        assert np.array_equal(r.path[0], start) and np.array_equal(r.path[-1], goal)


def test_direct_edge_when_free_and_statuses():
    chk = SceneCheck(APPROACH, SceneClearance(MODEL, Scene("floor")))
    goal = np.array([0.3, 0.45, 0.05])
    r = plan_in_scene(chk, STAND, goal)
    assert r.ok and r.direct and r.straight_valid and r.path.shape == (2, 3)
    wall = _wall_check()
    r = plan_in_scene(wall, np.array([0.0, 0.15, 0.45]), goal)
    assert r.status is Status.START_INVALID and "'wall'" in r.reason
    r = plan_in_scene(wall, STAND, np.array([0.0, 0.15, 0.45]))
    assert r.status is Status.GOAL_INVALID and "collision: chest" in r.reason


def test_held_payload_in_the_bin_needs_a_plan():
    from torso_planner.world.families import generate
    scene = generate("in-bin", 0, bin_wall_height_m=0.30)   # with the default 0.45 m walls the hanging box cannot leave
    lift = Workspace(TORSO, Load.carried(TORSO, 10.0), TORSO.tau_limits_nm, Margins())
    # the payload hangs from the grasp: centre 0.17 m in front of and 0.64 m below the TCP
    offset = (0.17, -0.64)
    chk = SceneCheck(lift, SceneClearance(MODEL, Obstacles.from_scene(scene), held=True, payload_offset_m=offset))
    low = np.array([0.0, 0.38, 0.05 + 0.035])             # just lifted off the bin floor
    high = np.array([0.0, 0.21, 0.556])                  # upright, the payload in front of the base
    assert chk.state_problem(low) is None and chk.state_problem(high) is None
    r = plan_in_scene(chk, low, high, seed=0, time_limit_s=5.0)
    assert r.ok and not r.straight_valid, r.reason
    assert _dense(chk, r.path) >= chk.margin_m - 1e-9


def test_bad_arguments():
    chk = _wall_check()
    with pytest.raises(InvalidInputError, match="start: expected 3 finite numbers"):
        plan_in_scene(chk, [0.0, 0.1], STAND)
    with pytest.raises(InvalidInputError, match="check: expected a SceneCheck"):
        plan_in_scene("x", STAND, STAND)
    with pytest.raises(InvalidInputError, match="vertex_extra_m: must be > 0"):
        SceneCheck(APPROACH, chk.clearance, vertex_extra_m=0.0)


def test_remembered_end_states_do_not_change_a_verdict():
    chk = _wall_check()
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-0.5, 0.5, 60), rng.uniform(0.0, 0.8, 60), rng.uniform(-0.2, 0.8, 60)])
    pts = np.vstack([pts, STAND])
    verdicts = set()
    for i in range(len(pts)):
        for j in (0, len(pts) - 1, (i * 7) % len(pts)):       # many edges out of the same vertices
            fresh = _wall_check()                               # nothing remembered
            v = chk.valid_edge(pts[i], pts[j])
            assert v == fresh.valid_edge(pts[i], pts[j]) == chk.valid_edge(pts[j], pts[i])
            assert v == (fresh.valid_state(*pts[i]) and fresh.valid_state(*pts[j]) and fresh.valid_motion(pts[i], pts[j]))
            verdicts.add(v)
    assert verdicts == {True, False}
    assert all(chk.valid_state(*s) for s in chk._known)        # only valid states are remembered


def test_scene_planners_get_the_scene_range_unless_one_is_given():
    from ompl import base as ob
    space = ob.RealVectorStateSpace(3)
    space.setBounds(-1.0, 1.0)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: True)
    si.setup()
    assert make_scene_planner("RRTConnect", si).getRange() == SCENE_RANGE_M["RRTConnect"]
    assert make_scene_planner("RRTConnect", si, 0.3).getRange() == 0.3
    default = make_scene_planner("KPIECE1", si)
    default.setup()
    assert default.getRange() == pytest.approx(0.2 * si.getMaximumExtent())   # OMPL's default kept
    b = make_scene_planner("BKPIECE1", si)
    b.setup()
    assert b.getRange() == pytest.approx(0.2 * si.getMaximumExtent())


def test_kpiece_is_rooted_at_the_narrow_end_and_returns_start_to_goal():
    # swinging past a post: the bent-forward pose is nearer to the obstacles (the floor) than the other
    post = Cylinder("post", (0.55, 0.0, 0.5), 0.05, 1.0)
    chk = SceneCheck(APPROACH, SceneClearance(MODEL, Scene("post", (post,))), margin_m=0.02)
    open_, narrow = np.array([-0.8, 0.3, 0.4]), np.array([0.8, 0.45, 0.05])
    assert chk.collision_clearance(narrow) < chk.collision_clearance(open_)
    assert not chk.valid_edge(open_, narrow)
    for a, b, rooted in ((open_, narrow, True), (narrow, open_, False)):
        r = plan_in_scene(chk, a, b, planner="KPIECE1", seed=1, time_limit_s=5.0, allow_direct=False)
        assert r.ok, r.reason
        assert r.rooted_at_goal is rooted and ("planned from the goal" in r.reason) is rooted
        assert np.array_equal(r.path[0], a) and np.array_equal(r.path[-1], b) and r.check(chk)
        assert _dense(chk, r.path) >= 0.02 - 1e-9
    # the bidirectional planners and a planner with an objective keep OMPL's own start
    assert not plan_in_scene(chk, open_, narrow, planner="RRTConnect", seed=1, allow_direct=False).rooted_at_goal
    assert not plan_in_scene(chk, open_, narrow, planner="KPIECE1", seed=1, allow_direct=False,
                             objective="length").rooted_at_goal
