"""Certified collision check of the cubic joint spline against dense sampling."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from torso_planner.model.collision_geometry import CollisionGeometry
from torso_planner.errors import InvalidInputError
from torso_planner.model.torso import Torso
from torso_planner.plan.joint_path import tcp_to_joint_path
from torso_planner.tasks.scene_task import plan_scene_task
from torso_planner.world import Box, Scene, load_scene
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.payload import PayloadHold
from torso_planner.world.robot_model import RobotCollisionModel
from torso_planner.world.spline_check import certify_joint_spline, speed_bounds

MODEL = RobotCollisionModel.default()


def _dense_min(clr, s, q, n=20001):
    ss = np.linspace(s[0], s[-1], n)
    return clr.clearance(CubicSpline(s, q, bc_type="not-a-knot")(ss)).min()


def test_speed_bounds_dominate_finite_differences():
    rng = np.random.default_rng(0)
    hold = PayloadHold((0.17, -0.64), (0.40, -0.25), (0.0, 0.0, 0.09), (0.0, 0.0, 0.55))
    clr = SceneClearance(MODEL, Scene("floor"), held=True, payload_offset_m=hold)
    for _ in range(10):
        s = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 4)]))
        q = np.column_stack([rng.uniform(-1, 1, 6), rng.uniform(-0.5, 1.2, 6), rng.uniform(0.3, 2.0, 6)])
        spline = CubicSpline(s, q, bc_type="not-a-knot")
        v = speed_bounds(clr, spline)
        for i in range(len(s) - 1):
            ss = np.linspace(s[i], s[i + 1], 2001)
            parts = clr.parts(spline(ss))
            ds = ss[1] - ss[0]
            for k, pts in ((1, parts.tcp), (0, parts.elbow), (2, parts.chest_centre), (3, parts.payload_centre)):
                speed = np.linalg.norm(np.diff(pts, axis=0), axis=1) / ds
                assert speed.max() <= v[i, k] * (1 + 1e-6) + 1e-9


def test_a_lift_path_as_retimed_is_certified_and_dense_sampling_agrees():
    scene = load_scene("in-bin")
    r = plan_scene_task(scene, 10.0, seed=0)
    assert r.ok
    lift = r.phases[2].path
    jp = tcp_to_joint_path(MODEL.torso, lift[:, 1:], q1_start_rad=lift[0, 0], q1_end_rad=lift[-1, 0])
    hold = PayloadHold(r.payload_offset_m, (0.40, -0.25), (0.0, 0.0, lift[0, 2]), (0.0, 0.0, lift[-1, 2]))
    clr = SceneClearance(MODEL, Obstacles.from_scene(scene), held=True, payload_offset_m=hold)
    v = certify_joint_spline(clr, jp.s, jp.q, 0.015)
    dense = _dense_min(clr, jp.s, jp.q)
    assert v.valid == (dense >= 0.015) or not v.certified
    assert v.valid and dense >= 0.015


def test_a_spline_bulging_into_a_plate_between_knots_is_rejected():
    geom = CollisionGeometry(link2_radius_m=0.01, link3_radius_m=0.01, chest_half_depth_m=0.005,
                             chest_half_width_m=0.005, chest_half_height_m=0.005)
    model = RobotCollisionModel(Torso.justin(), geom, 0.79)
    # three knots: q2 swings forward and back; the spline bulges beyond the middle knot
    s = np.array([0.0, 0.5, 1.0, 1.5])
    q = np.array([[0.0, -0.2, 0.6], [0.0, 0.25, 0.6], [0.0, 0.3, 0.6], [0.0, -0.2, 0.6]])
    spline = CubicSpline(s, q, bc_type="not-a-knot")
    ss = np.linspace(0, 1.5, 3001)
    free = SceneClearance(model, Scene("none"))
    chest = free.parts(spline(ss)).chest_centre
    i = int(np.argmax(chest[:, 0]))
    # a thin plate just inside the spline's furthest chest position, beyond every knot's
    x_knots = free.parts(q).chest_centre[:, 0].max()
    assert chest[i, 0] > x_knots + 0.01
    plate = Box("plate", (0.5 * (chest[i, 0] + x_knots) + 0.0025, 0.0, chest[i, 2]), (0.005, 0.5, 0.05))
    clr = SceneClearance(model, Scene("plate", (plate,)))
    assert (clr.clearance(q) > 0.0).all()
    assert _dense_min(clr, s, q) <= 0.0
    v = certify_joint_spline(clr, s, q, 0.0)
    assert not v.valid and 0.5 < v.t_fail < 1.5              # rejected at the bulge (contact: clearance 0)
    assert not certify_joint_spline(clr, s, q, 0.002).valid
    with pytest.raises(InvalidInputError, match="strictly increasing"):
        certify_joint_spline(clr, s[::-1], q)
