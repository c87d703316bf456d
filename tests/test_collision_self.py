"""The held payload against the robot's own solids (payload-self pairs, docs/scenes.md §2, §4).

Oracles: coal (an independent GJK) for every pair, closed forms for boxes stacked in the chest
frame, finite differences for the speed bounds, dense sampling for the certified edges, the numpy
reference for the kernel."""
import math

import numpy as np
import pytest

from torso_planner.model.collision_geometry import SELF_MARGIN_M
from torso_planner.world import Scene, kernel, load_scene
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.edge_check import CertifiedEdgeChecker
from torso_planner.world.payload import PayloadHold
from torso_planner.world.robot_model import RobotCollisionModel

MODEL = RobotCollisionModel.default()
HOLD = PayloadHold((0.17, -0.64), (0.40, -0.25), (0.0, 0.0, 0.09), (0.0, 0.0, 0.59))


def _states(n, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-math.pi, math.pi, n), rng.uniform(-1.5, 1.5, n), rng.uniform(0.05, 2.3, n)])


def _tcp(q):
    return np.column_stack([q[:, 0], MODEL.torso.fk(q[:, 1:3])])


@pytest.mark.parametrize("hold", [None, (0.30, -0.20), HOLD])
def test_self_distances_agree_with_coal(hold):
    c = SceneClearance(MODEL, Scene("floor"), held=True, payload_offset_m=hold)
    q = _states(300, 1)
    ours, theirs = c.self_table(q), c.self_table(q, backend="coal")
    both = (ours > 1e-6) & (theirs > 1e-6)
    assert both.sum() > 300
    assert np.abs(ours[both] - theirs[both]).max() < 1e-6 and (ours[both] <= theirs[both] + 1e-9).all()
    touching = ours <= 0.0                     # capsules penetrate (axis inside the radius) or boxes touch
    assert touching.any() and (theirs[touching] < 1e-6).all()


def test_the_chest_pair_is_the_gap_of_two_stacked_boxes():
    g = MODEL.geometry
    # the payload right under the chest block, 50 mm below its bottom (0.10 m under the TCP)
    up = -0.10 - g.payload_half_height_m - 0.05
    c = SceneClearance(MODEL, Scene("floor"), held=True, payload_offset_m=(g.chest_forward_m, up))
    q = np.array([0.7, math.radians(20.0), math.radians(60.0)])
    assert c.self_table(q)[0, 2] == pytest.approx(0.05, abs=1e-12)
    # in front of it: 0.09 m from the chest's front face at the default carry offset
    c = SceneClearance(MODEL, Scene("floor"), held=True)
    front = g.payload_forward_m - g.payload_half_depth_m - (g.chest_forward_m + g.chest_half_depth_m)
    assert c.self_table(q)[0, 2] == pytest.approx(front, abs=1e-12) and front == pytest.approx(0.09)
    # the self distances do not depend on q1 (every solid turns with it)
    q2 = q.copy()
    q2[0] = -2.0
    assert np.abs(c.self_table(q) - c.self_table(q2)).max() < 1e-12
    # nothing held: no pairs
    assert np.isinf(SceneClearance(MODEL, Scene("floor")).self_table(q)).all()


@pytest.mark.parametrize("name", ["in-bin", "place-shelf"])
def test_kernel_includes_the_self_pairs_less_the_margin(name):
    for hold in (None, HOLD):
        c = SceneClearance(MODEL, load_scene(name), held=True, payload_offset_m=hold)
        q = _states(500, 2)
        k = c.clearance(q)
        assert np.abs(k - c.clearance(q, backend="numpy")).max() < 1e-12
        assert np.abs(c.clearance(_tcp(q), tcp=True) - k).max() < 1e-9
        obstacles_only = c.table(q).min(axis=(1, 2))
        selfs = c.self_table(q).min(axis=1) - SELF_MARGIN_M
        assert np.abs(k - np.minimum(obstacles_only, selfs)).max() < 1e-12
        assert (selfs < obstacles_only).sum() > 20                 # the pairs do bind somewhere
        co = c.clearance(q[:100], backend="coal")
        assert np.abs(co - k[:100])[k[:100] > 1e-6].max() < 1e-5


def test_a_self_contact_is_named_with_its_distance_and_margin():
    g = MODEL.geometry
    # 20 mm in front of the chest block, at its height (above the TCP, away from the links)
    off = (g.chest_forward_m + g.chest_half_depth_m + g.payload_half_depth_m + 0.02, g.chest_up_m)
    c = SceneClearance(MODEL, Scene("floor"), held=True, payload_offset_m=off)
    q = np.array([0.0, math.radians(-10.0), math.radians(20.0)])       # standing: far above the floor
    hit = c.contact(q)
    assert hit.self_pair and hit.part == "payload" and hit.obstacle == "chest"
    assert hit.distance_m == pytest.approx(0.02, abs=1e-12)
    assert hit.clearance_m == pytest.approx(0.02 - SELF_MARGIN_M, abs=1e-12)
    assert "20.0 mm from the robot's chest" in hit.describe() and "10 mm self margin" in hit.describe()
    assert c.clearance(q) == pytest.approx(0.01, abs=1e-12)
    # the margin is the model's
    from dataclasses import replace
    wide = SceneClearance(replace(MODEL, self_margin_m=0.05), Scene("floor"), held=True, payload_offset_m=off)
    assert wide.clearance(q) == pytest.approx(-0.03, abs=1e-12)


def _edges(n, seed, scale=0.25):
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(-1.0, 1.0, n), rng.uniform(-1.2, 1.4, n), rng.uniform(0.3, 2.0, n)])
    a = _tcp(q)
    b = a + scale * rng.normal(size=a.shape)
    keep = np.hypot(b[:, 1], b[:, 2]) < MODEL.torso.l2_m + MODEL.torso.l3_m - 0.02
    return a[keep], b[keep]


@pytest.mark.parametrize("hold", [(0.30, -0.20), HOLD])
def test_self_speed_bounds_dominate_finite_differences(hold):
    c = SceneClearance(MODEL, Scene("floor"), held=True, payload_offset_m=hold)
    a, b = _edges(200, 3)
    t = np.linspace(0.0, 1.0, 801)
    checked = 0
    for ai, bi in zip(a, b):
        pts = ai + t[:, None] * (bi - ai)
        if np.hypot(pts[:, 1], pts[:, 2]).min() < 0.05:
            continue
        v_links, v_chest = kernel.self_speed_bounds(*ai, *bi, c.params)
        st = c.self_table(pts, tcp=True)
        rate = np.abs(np.diff(st, axis=0)).max(axis=0) / np.diff(t)[0]
        assert rate[0] <= v_links * (1 + 1e-9) + 1e-12 and rate[1] <= v_links * (1 + 1e-9) + 1e-12
        assert rate[2] <= v_chest * (1 + 1e-9) + 1e-12
        checked += 1
    assert checked > 100
    # a fixed hold keeps the chest pair constant; a pure q1 turn changes no self distance
    fixed = SceneClearance(MODEL, Scene("floor"), held=True, payload_offset_m=(0.3, -0.2))
    assert kernel.self_speed_bounds(*a[0], *b[0], fixed.params)[1] == 0.0
    assert kernel.self_speed_bounds(0.0, 0.3, 0.2, 2.0, 0.3, 0.2, c.params) == (0.0, 0.0)


def test_certified_edges_keep_the_self_clearance():
    """Only the floor and the robot itself: every verdict is decided by the payload-self pairs or
    the floor; accepted edges never dip below the required clearance under dense sampling."""
    req = 0.02
    c = SceneClearance(MODEL, Scene("floor"), held=True, payload_offset_m=HOLD)
    chk = CertifiedEdgeChecker(c, req)
    a, b = _edges(400, 4, scale=0.15)
    t = np.linspace(0.0, 1.0, 4001)[:, None]
    accepted = rejected = self_bound = 0
    for ai, bi in zip(a, b):
        if abs(bi[0] - ai[0]) > 0.5:
            continue
        pts = ai + t * (bi - ai)
        if np.hypot(pts[:, 1], pts[:, 2]).min() < 0.05:
            continue
        v = chk.check(ai, bi)
        dense = c.clearance(pts, tcp=True)
        selfs = c.self_table(pts, tcp=True).min(axis=1) - SELF_MARGIN_M
        self_bound += bool(selfs.min() <= dense.min() + 1e-12)
        if v.valid:
            accepted += 1
            assert dense.min() >= req - 1e-9
        elif v.certified:
            rejected += 1
            assert dense.min() < req
        if dense.min() > req + 0.005:
            assert v.valid, (ai, bi, dense.min(), v)
    assert accepted > 20 and rejected > 5 and self_bound > 20


def test_the_payload_over_the_hip_is_refused_by_the_planner():
    """A carry state planned before the pairs were modelled (place-shelf 0.80, seed 2, at b6a2562): the
    TCP 0.24 m behind the hip axis, the payload 0.45 m in front of it, right over the hip joint: the
    l2 capsule's axis is 62 mm from the box, 18 mm inside its 80 mm radius."""
    from torso_planner.model.load import Load
    from torso_planner.model.torso import Torso
    from torso_planner.workspace.workspace import Workspace
    from torso_planner.plan.scene_check import SceneCheck
    torso = Torso.justin()
    q = np.radians([86.86, -81.19, 91.75])
    hold = (0.4531, -0.1799)
    c = SceneClearance(MODEL, load_scene("place-shelf"), held=True, payload_offset_m=hold)
    assert c.self_table(q)[0, 0] == pytest.approx(-0.018, abs=1e-3)
    hit = c.contact(q)
    assert (hit.part, hit.obstacle, hit.self_pair) == ("payload", "link l2", True) and "touches" in hit.describe()
    tcp = _tcp(q[None, :])[0]
    ws = Workspace(torso, Load.carried(torso, 10.0), torso.tau_limits_nm)
    check = SceneCheck(ws, c)
    assert not check.valid_state(*tcp)
    why = check.state_problem(tcp)
    assert why is not None and "link l2" in why, why


def test_planned_lifts_keep_the_self_clearance():
    """The same family lift, planned and retimed now: every held sample keeps 20 mm + the self margin
    from the robot's own solids (exact numpy distances)."""
    from torso_planner.tasks.lift import LiftTask, solve_lift
    from torso_planner.tasks.scene_lift import collision_model
    from torso_planner.world import families
    from torso_planner.world.distance import self_table
    s = families.generate("place-shelf", 2, object_noise_m=0.02, shelf_height_m=0.8)
    task = LiftTask(scene=s.as_dict(), place=s.places[0].name)
    r = solve_lift(task)
    assert r.ok, r.reason
    model = collision_model(task)
    tab = r.table
    worst = math.inf
    for phase, hold in (("grasp", "lift-off"), ("lift-off", "lift-off"), ("lift", "lift"), ("carry", "carry"),
                        ("set-down", "set-down"), ("release", "set-down")):
        parts = model.parts(tab.q[tab.phase == phase, :3], held=True, payload_offset_m=r.holds[hold])
        worst = min(worst, float(self_table(parts).min()))
    assert worst >= 0.02 + SELF_MARGIN_M
