"""Certified edge check (conservative advancement) against dense sampling."""
import math

import numpy as np
import pytest

from torso_planner.model.collision_geometry import CollisionGeometry
from torso_planner.errors import InvalidInputError
from torso_planner.model.torso import Torso
from torso_planner.world import Box, Scene, load_scene
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.edge_check import CertifiedEdgeChecker
from torso_planner.world.robot_model import RobotCollisionModel

MODEL = RobotCollisionModel.default()


def _dense_min(clr, a, b, n=4001):
    t = np.linspace(0.0, 1.0, n)[:, None]
    return clr.clearance(a + t * (b - a), tcp=True).min()


def _reachable_states(n, seed):
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(-0.8, 0.8, n), rng.uniform(-0.6, 1.4, n), rng.uniform(0.3, 2.0, n)])
    return np.column_stack([q[:, 0], MODEL.torso.fk(q[:, 1:])])


@pytest.mark.parametrize("name, held", [("in-bin", False), ("under-table", True), ("place-shelf", True)])
def test_accepted_edges_keep_the_clearance_and_clear_edges_are_accepted(name, held):
    clr = SceneClearance(MODEL, load_scene(name), held=held)
    req = 0.02
    chk = CertifiedEdgeChecker(clr, req)
    s = _reachable_states(400, 7)
    accepted = rejected_true = 0
    for i in range(0, 400, 2):
        a, b = s[i], s[i + 1]
        if np.hypot(*(a[1:] - b[1:])) > 0.35 or abs(a[0] - b[0]) > 0.5:
            b = a + 0.35 * (b - a)
        # the chord must not pass the links' reach limit (the planner's workspace excludes it)
        if np.hypot(*(0.5 * (a[1:] + b[1:]))) < 0.05:
            continue
        v = chk.check(a, b)
        dense = _dense_min(clr, a, b)
        if v.valid:
            accepted += 1
            assert dense >= req - 1e-9, (a, b, dense)       # soundness: no accepted edge dips below
        elif v.certified:
            rejected_true += 1
            assert dense < req                              # a found violation is real
        if dense > req + 0.005:
            assert v.valid, (a, b, dense, v)                # completeness with 5 mm of slack
    assert accepted > 20 and rejected_true > 5


def _thin_plate_case():
    """A tiny chest passing a 1 cm plate between two samples of a 10-sample check."""
    geom = CollisionGeometry(link2_radius_m=0.01, link3_radius_m=0.01, chest_half_depth_m=0.005,
                             chest_half_width_m=0.005, chest_half_height_m=0.005)
    model = RobotCollisionModel(Torso.justin(), geom, 0.79)
    # chest centre = TCP + (0.02 forward, 0.20 up): at z_tcp = 0.30 the chest is at 0.79 + 0.50 = 1.29 m
    plate = Box("plate", (0.14, 0.0, 1.29), (0.01, 1.0, 0.10))
    clr = SceneClearance(model, Scene("plate", (plate,)))
    a, b = np.array([0.0, 0.10, 0.30]), np.array([0.0, 0.50, 0.30])
    return clr, a, b


def test_an_edge_grazing_an_obstacle_between_samples_is_rejected():
    clr, a, b = _thin_plate_case()
    samples = np.linspace(0.0, 1.0, 11)[:, None]
    assert (clr.clearance(a + samples * (b - a), tcp=True) > 0.004).all()   # every sample is clear
    assert _dense_min(clr, a, b) <= 0.0                                    # the edge is not
    v = CertifiedEdgeChecker(clr, 0.0).check(a, b)
    assert not v.valid and v.t_fail is not None and 0.0 < v.t_fail < 0.2
    # moved down out of the chest's way, the same edge is certified
    up_a, up_b = a - [0.0, 0.0, 0.10], b - [0.0, 0.0, 0.10]
    assert _dense_min(clr, up_a, up_b) > 0.02
    assert CertifiedEdgeChecker(clr, 0.0).check(up_a, up_b).valid


def test_rotation_only_edge_uses_the_q1_term():
    clr = SceneClearance(MODEL, load_scene("place-table"))
    chk = CertifiedEdgeChecker(clr, 0.0)
    a = np.array([0.0, 0.35, -0.1])
    b = np.array([math.pi / 2, 0.35, -0.1])       # swing left over the table at low height
    v = chk.check(a, b)
    dense = _dense_min(clr, a, b)
    assert v.valid == (dense > 0.0)
    sp = chk.speed_bounds(a, b)
    assert sp[0] == pytest.approx(max(0.3, 0.35) * math.pi / 2)         # no planar motion: rotation only
    assert sp[2] == pytest.approx(math.hypot(0.35 + 0.02 + 0.14, 0.30) * math.pi / 2)


def test_speed_bound_dominates_finite_differences():
    clr = SceneClearance(MODEL, Scene("floor"), held=True)
    chk = CertifiedEdgeChecker(clr, 0.0)
    s = _reachable_states(60, 3)
    for i in range(0, 60, 2):
        a, b = s[i], s[i] + 0.2 * (s[i + 1] - s[i])
        bound = chk.speed_bounds(a, b)
        t = np.linspace(0, 1, 2001)
        parts = clr.parts(a + t[:, None] * (b - a), tcp=True)
        dt = t[1] - t[0]
        # the fastest point of each link is one of its ends; of each box, one of its corners
        for k, pts in ((0, parts.elbow), (1, parts.tcp)):
            speed = np.linalg.norm(np.diff(pts, axis=0), axis=1) / dt
            assert speed.max() <= bound[k] * (1 + 1e-6) + 1e-9
        for k, centre, half in ((2, parts.chest_centre, parts.chest_half_m),
                                (3, parts.payload_centre, parts.payload_half_m)):
            for sx in (-1, 1):
                for sy in (-1, 1):
                    c, sn = np.cos(parts.yaw_rad), np.sin(parts.yaw_rad)
                    corner = centre + np.stack([sx * half[0] * c - sy * half[1] * sn,
                                                sx * half[0] * sn + sy * half[1] * c, np.zeros_like(c)], 1)
                    speed = np.linalg.norm(np.diff(corner, axis=0), axis=1) / dt
                    assert speed.max() <= bound[k] * (1 + 1e-6) + 1e-9


def test_violation_at_an_end_and_bad_arguments():
    clr = SceneClearance(MODEL, load_scene("under-table"))
    chk = CertifiedEdgeChecker(clr, 0.01)
    inside = np.array([0.0, 0.492, -0.204])           # chest in the table top
    v = chk.check(np.array([0.0, 0.0, 0.59]), inside)
    assert not v.valid and v.certified and "required 10.0 mm" in v.reason
    with pytest.raises(InvalidInputError, match="required_m: must be >= 0"):
        CertifiedEdgeChecker(clr, -0.01)
    with pytest.raises(InvalidInputError, match="clearance: expected a SceneClearance"):
        CertifiedEdgeChecker("scene", 0.0)


def test_an_edge_through_the_singularity_is_not_certified():
    clr = SceneClearance(MODEL, Scene("floor"))
    v = CertifiedEdgeChecker(clr, 0.0).check(np.array([0.0, -0.3, 0.52]), np.array([0.0, 0.3, 0.52]))
    # |p| = 0.6 = l2 + l3 at x = 0: the stretched pose, where the elbow speed has no bound
    assert not v.valid and not v.certified and "singularity" in v.reason


def test_speed_bound_of_a_blended_payload_dominates_finite_differences():
    from torso_planner.world.payload import PayloadHold
    hold = PayloadHold((0.17, -0.64), (0.40, -0.25), (0.0, 0.38, 0.09), (0.3, 0.21, 0.556))
    clr = SceneClearance(MODEL, Scene("floor"), held=True, payload_offset_m=hold)
    chk = CertifiedEdgeChecker(clr, 0.0)
    s = _reachable_states(40, 11)
    for i in range(0, 40, 2):
        a, b = s[i], s[i] + 0.3 * (s[i + 1] - s[i])
        bound = chk.speed_bounds(a, b)[3]
        t = np.linspace(0, 1, 2001)
        parts = clr.parts(a + t[:, None] * (b - a), tcp=True)
        c, sn = np.cos(parts.yaw_rad), np.sin(parts.yaw_rad)
        h = parts.payload_half_m
        for sx in (-1, 1):
            for sy in (-1, 1):
                corner = parts.payload_centre + np.stack([sx * h[0] * c - sy * h[1] * sn,
                                                          sx * h[0] * sn + sy * h[1] * c, np.zeros_like(c)], 1)
                speed = np.linalg.norm(np.diff(corner, axis=0), axis=1) / (t[1] - t[0])
                assert speed.max() <= bound * (1 + 1e-6) + 1e-9


def test_blended_hold_edges_are_sound_against_dense_sampling():
    from torso_planner.world.payload import PayloadHold
    hold = PayloadHold((0.17, -0.64), (0.40, -0.25), (0.0, 0.38, 0.09), (0.0, 0.21, 0.556))
    clr = SceneClearance(MODEL, load_scene("in-bin"), held=True, payload_offset_m=hold)
    chk = CertifiedEdgeChecker(clr, 0.02)
    s = _reachable_states(300, 13)
    n_valid = 0
    for i in range(0, 300, 2):
        a, b = s[i], s[i] + 0.3 * (s[i + 1] - s[i])
        v = chk.check(a, b)
        dense = _dense_min(clr, a, b)
        if v.valid:
            n_valid += 1
            assert dense >= 0.02 - 1e-9
        if dense > 0.025:
            assert v.valid
    assert n_valid > 10


def test_malformed_states_are_refused_by_name():
    chk = CertifiedEdgeChecker(SceneClearance(MODEL, Scene("floor")), 0.0)
    with pytest.raises(InvalidInputError, match=r"b: expected shape \(3,\)"):
        chk.check([0.0, 0.3, 0.3], [0.0, 0.3])
    with pytest.raises(InvalidInputError, match="a: contains NaN"):
        chk.check([float("nan"), 0.3, 0.3], [0.0, 0.3, 0.3])
    assert chk.check((0.0, 0.3, 0.3), (0.0, 0.3, 0.35)).valid == chk.check([0.0, 0.3, 0.35], [0.0, 0.3, 0.3]).valid


@pytest.mark.parametrize("held", [False, True])
def test_the_grazing_tolerance_only_rejects_and_ends_the_slow_approach(held):
    # a post in front of the robot: many edges between valid states swing through it
    post = Box("post", (0.45, 0.0, 1.0), (0.08, 0.08, 2.0))
    clr = SceneClearance(MODEL, Scene("post", (post,)), held=held)
    req, graze = 0.02, 1e-3
    exact, fast = CertifiedEdgeChecker(clr, req), CertifiedEdgeChecker(clr, req, grazing_m=graze)
    s = _reachable_states(6000, 11)
    s = s[clr.clearance(s, tcp=True) > req + 0.005]                # valid ends (as a planner's states)
    n_ok = n_stalled = saved = 0
    for i in range(len(s)):
        for j in (i + 1, i + 2, i + 3):
            a, b = s[i], s[j % len(s)]
            b = a + min(1.0, 0.6 / np.linalg.norm(b - a)) * (b - a)
            if np.hypot(*(0.5 * (a[1:] + b[1:]))) < 0.05 or clr.clearance(b[None], tcp=True)[0] <= req + 0.005:
                continue
            ve, vf = exact.check(a, b), fast.check(a, b)
            assert fast.valid(a, b) == vf.valid and fast.valid(b, a) == vf.valid
            assert fast.valid_ordered(*sorted((tuple(map(float, a)), tuple(map(float, b))))) == vf.valid
            if vf.valid:                               # accepted with the tolerance: accepted without it,
                n_ok += 1                              # by the same certificate
                assert ve.valid and ve.evaluations == vf.evaluations
            elif ve.valid:                             # given up although valid: it comes within the tolerance
                assert _dense_min(clr, a, b, 20001) < req + graze + 1e-4
            elif not ve.certified:                     # an edge into an obstacle: both give up, the fast one early
                n_stalled += 1
                saved += ve.evaluations - vf.evaluations
                assert not vf.certified and vf.evaluations <= ve.evaluations
                assert "grazing tolerance" in vf.reason and "1 mm" in vf.reason
                assert _dense_min(clr, a, b) < req + graze
        if n_stalled >= 20 and n_ok >= 20:
            break
    assert n_ok >= 20 and n_stalled >= 20
    assert saved > 5 * n_stalled                   # the converging front stops early (25-40 -> a few)
    with pytest.raises(InvalidInputError, match="grazing_m"):
        CertifiedEdgeChecker(clr, req, grazing_m=-1e-3)
