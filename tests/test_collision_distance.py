"""Robot-scene distances: analytic numpy vs dense sampling, compiled kernel vs numpy, coal as oracle."""
import math

import numpy as np
import pytest

from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.world import Box, Cylinder, Scene, load_scene, shipped_names
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.distance import _point_cylinder, _to_box_frame, rect_rect_distance, segment_box_distance, segment_cylinder_distance
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.robot_model import RobotCollisionModel

T = np.linspace(0.0, 1.0, 20001)
MODEL = RobotCollisionModel.default()
STAND = np.array([0.0, math.radians(-10.0), math.radians(20.0)])


def _dense_box(a, b, box):
    p = _to_box_frame(a[None] + T[:, None] * (b - a)[None], box)
    return np.linalg.norm(p - np.clip(p, -box[3:6], box[3:6]), axis=1).min()


def test_segment_box_is_exact_against_dense_sampling():
    rng = np.random.default_rng(0)
    box = np.array([0.1, -0.2, 0.3, 0.5, 0.3, 0.4, math.cos(0.7), math.sin(0.7)])
    a, b = rng.uniform(-2, 2, (200, 3)), rng.uniform(-2, 2, (200, 3))
    d = segment_box_distance(a, b, box)
    dense = np.array([_dense_box(a[i], b[i], box) for i in range(200)])
    assert (d <= dense + 1e-12).all()                      # never above any sampled point
    assert np.abs(d - dense).max() < 1e-6                  # and the samples converge to it
    assert (d == 0).any() and (d > 0.5).any()              # both cases exercised


def test_segment_box_degenerate_segments_and_axis_parallel():
    box = np.array([0, 0, 0, 1, 1, 1, 1.0, 0.0])
    p = np.array([[2.0, 3.0, 0.0]])
    assert segment_box_distance(p, p, box)[0] == pytest.approx(math.hypot(1, 2))
    a, b = np.array([[-5.0, 2.0, 0.0]]), np.array([[5.0, 2.0, 0.0]])  # parallel to a face, passes over it
    assert segment_box_distance(a, b, box)[0] == pytest.approx(1.0)


def test_segment_cylinder_is_a_tight_lower_bound():
    rng = np.random.default_rng(1)
    cyl = np.array([0.1, -0.2, 0.3, 0.4, 0.5])
    a, b = rng.uniform(-2, 2, (200, 3)), rng.uniform(-2, 2, (200, 3))
    d = segment_cylinder_distance(a, b, cyl)
    dense = np.array([_point_cylinder(a[i] + T[:, None] * (b[i] - a[i]), cyl).min() for i in range(200)])
    assert (d <= dense + 1e-12).all()
    assert np.abs(d - dense).max() < 1e-6


def test_rect_rect_against_boundary_sampling():
    rng = np.random.default_rng(2)
    n = 300
    ca, cb = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (n, 2))
    ya, yb = rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)
    ha, hb = np.array([0.3, 0.1]), np.array([0.2, 0.25])
    d = rect_rect_distance(ca, ha, np.cos(ya), np.sin(ya), cb, hb, np.cos(yb), np.sin(yb))

    def boundary(c, h, y, k=400):
        s = np.linspace(-1, 1, k)
        local = np.concatenate([np.stack([s * h[0], np.full(k, h[1])], 1), np.stack([s * h[0], np.full(k, -h[1])], 1),
                                np.stack([np.full(k, h[0]), s * h[1]], 1), np.stack([np.full(k, -h[0]), s * h[1]], 1)])
        r = np.array([[math.cos(y), -math.sin(y)], [math.sin(y), math.cos(y)]])
        return local @ r.T + c

    for i in range(60):
        if d[i] > 0:
            pa, pb = boundary(ca[i], ha, ya[i]), boundary(cb[i], hb, yb[i])
            dense = np.sqrt(((pa[:, None] - pb[None]) ** 2).sum(-1)).min()
            assert d[i] <= dense + 1e-12 and dense - d[i] < 2e-3
    assert (d == 0).any() and (d > 0).any()
    # a cross: no corner of one inside the other, but they overlap
    cross = rect_rect_distance(np.zeros((1, 2)), np.array([1.0, 0.1]), np.ones(1), np.zeros(1),
                               np.zeros((1, 2)), np.array([0.1, 1.0]), np.ones(1), np.zeros(1))
    assert cross[0] == 0.0


def _mixed_scene():
    return Scene("mixed", (Box("turned", (0.7, 0.3, 0.4), (0.3, 0.5, 0.8), yaw_deg=35.0),
                           Box("shelf", (-0.2, 0.8, 1.1), (0.6, 0.3, 0.05), yaw_deg=-20.0),
                           Cylinder("post", (0.5, -0.6, 0.6), 0.08, 1.2),
                           Cylinder("drum", (-0.6, -0.4, 0.3), 0.25, 0.6),
                           Box("low", (1.2, -0.4, 0.05), (0.4, 0.4, 0.1))))


def _random_states(n, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-math.pi, math.pi, n), rng.uniform(-1.5, 1.5, n), rng.uniform(0, 2.3, n)])


@pytest.mark.parametrize("held", [False, True])
def test_every_pair_agrees_with_coal(held):
    c = SceneClearance(MODEL, Obstacles.from_scene(_mixed_scene()), held=held)
    q = _random_states(150, 3)
    ours, theirs = c.table(q), c.table(q, backend="coal")
    both = np.isfinite(ours) & (ours > 1e-6) & (theirs > 1e-6)
    assert both.sum() > 150 * 3 * 5
    # coal's GJK stops at its tolerance (about 1e-6) from above; ours is exact (a lower bound within
    # 1e-12 m for cylinders), so it is never above coal's
    assert np.abs(ours[both] - theirs[both]).max() < 1e-5 and (ours[both] <= theirs[both] + 1e-9).all()
    # where we say "touching or overlapping" coal finds no positive distance either
    contact = np.isfinite(ours) & (ours <= 0.0)
    assert contact.any() and (theirs[contact] < 1e-6).all()
    assert not held or np.isfinite(ours[:, 3]).all()
    assert held or np.isinf(ours[:, 3]).all()


@pytest.mark.parametrize("name", ["in-bin", "under-table", "place-shelf"])
def test_kernel_equals_numpy_reference(name):
    for held in (False, True):
        c = SceneClearance(MODEL, Obstacles.from_scene(load_scene(name)), held=held)
        q = _random_states(400, 4)
        assert np.abs(c.clearance(q) - c.clearance(q, backend="numpy")).max() < 1e-12
    c = SceneClearance(MODEL, Obstacles.from_scene(_mixed_scene()), held=True)
    assert np.abs(c.clearance(q) - c.clearance(q, backend="numpy")).max() < 1e-12


def test_tcp_states_equal_joint_states():
    c = SceneClearance(MODEL, load_scene("under-table"), held=True)
    q = _random_states(200, 5)
    q[:, 2] = np.clip(q[:, 2], 0.05, 2.3)
    tcp = np.column_stack([q[:, 0], MODEL.torso.fk(q[:, 1:])])
    assert np.abs(c.clearance(tcp, tcp=True) - c.clearance(q)).max() < 1e-9
    assert c.tcp_state(*tcp[0]) == pytest.approx(c.joint_state(*q[0]), abs=1e-9)


def test_standing_pose_is_free_in_every_shipped_scene():
    for name in shipped_names():
        for held in (False, True):
            c = SceneClearance(MODEL, load_scene(name), held=held)
            assert c.clearance(STAND) > 0.05, name


def test_known_contacts_are_named():
    table = load_scene("under-table")
    c = SceneClearance(MODEL, table)
    # facing the table, bent forward so the chest comes down onto the top at x ~ 0.5
    q = np.array([0.0, math.radians(85.0), math.radians(55.0)])
    hit = c.contact(q)
    assert hit.clearance_m <= 0.0 and hit.obstacle == "table-top" and "collides" in hit.describe()
    # turned away from the table the same pose is free of it
    assert c.contact(np.array([math.pi, q[1], q[2]])).obstacle != "table-top"
    # holding the payload low in front: it is the payload that meets the floor first
    held = SceneClearance(MODEL, Scene("floor"), held=True, payload_offset_m=(0.4, -0.6))
    low = np.array([0.0, math.radians(70.0), math.radians(60.0)])
    assert held.contact(low).part == "payload" and held.contact(low).obstacle == "floor"
    assert held.clearance(low) == 0.0


def test_the_floor_distance_of_a_capsule_is_its_lowest_point():
    c = SceneClearance(MODEL, Scene("floor"))
    q = np.array([0.3, math.radians(80.0), math.radians(55.0)])
    p = MODEL.parts(q)
    assert c.clearance(q) == pytest.approx(min(p.tcp[0, 2] - 0.08, p.chest_centre[0, 2] - 0.30))


def test_bad_input():
    c = SceneClearance(MODEL, Scene("floor"))
    with pytest.raises(InvalidInputError, match=r"q: expected shape \(3,\) or \(N, 3\), got shape \(2,\)"):
        c.clearance([0.0, 1.0])
    with pytest.raises(InvalidInputError, match=r"TCP point \[2.0, 0.0\] \(row 0\) is out of the links' reach"):
        c.clearance([0.0, 2.0, 0.0], tcp=True)
    with pytest.raises(UnknownNameError, match="unknown backend 'fcl'"):
        c.clearance(STAND, backend="fcl")
    with pytest.raises(InvalidInputError, match="payload_offset_m"):
        SceneClearance(MODEL, Scene("floor"), held=True, payload_offset_m=(1.0, 2.0, 3.0))


def test_blended_hold_moves_the_payload_and_the_kernel_follows():
    from torso_planner.world.payload import PayloadHold
    a, b = (0.0, 0.38, 0.09), (0.0, 0.21, 0.556)
    hold = PayloadHold((0.17, -0.64), (0.40, -0.25), a, b)
    c = SceneClearance(MODEL, load_scene("in-bin"), held=True, payload_offset_m=hold)
    s = np.array([a, b, [0.0, 0.3, 0.3], [0.4, 0.1, 0.5]])
    parts = MODEL.parts_tcp(s, held=True, payload_offset_m=hold)
    # at the ends the payload is at the two offsets; in between at the projection's blend
    assert np.allclose(parts.payload_centre[0], [0.38 + 0.17, 0.0, 0.79 + 0.09 - 0.64])
    assert np.allclose(parts.payload_centre[1], [0.21 + 0.40, 0.0, 0.79 + 0.556 - 0.25])
    lam = hold.progress(s)
    assert 0.0 < lam[2] < 1.0 and lam[0] == 0.0 and lam[1] == 1.0
    q = _random_states(300, 9)
    tcp = np.column_stack([q[:, 0], MODEL.torso.fk(q[:, 1:])])
    assert np.abs(c.clearance(tcp, tcp=True) - c.clearance(tcp, tcp=True, backend="numpy")).max() < 1e-12
    assert np.abs(c.clearance(q) - c.clearance(q, backend="numpy")).max() < 1e-12
    with pytest.raises(InvalidInputError, match="needs both states"):
        PayloadHold((0.1, 0.1), (0.2, 0.2), a)


def test_contact_of_the_kernel_is_the_argmin_of_the_numpy_table():
    c = SceneClearance(MODEL, Obstacles.from_scene(_mixed_scene()), held=True)
    names = c.obstacles.names + ("link l2", "link l3", "chest")        # the payload-self pairs last
    selfs = 0
    for q in _random_states(100, 21):
        t = np.full((4, c.obstacles.count + 3), np.inf)
        t[:, :c.obstacles.count] = c.table(q)[0]
        t[3, c.obstacles.count:] = c.self_table(q)[0] - c.self_margin_m
        p, o = np.unravel_index(int(np.argmin(t)), t.shape)
        hit = c.contact(q)
        assert hit.clearance_m == pytest.approx(t[p, o], abs=1e-12)
        if np.sort(t.ravel())[1] - t[p, o] > 1e-9:            # unique minimum
            assert (hit.part, hit.obstacle) == (("link l2", "link l3", "chest", "payload")[p], names[o])
            assert hit.self_pair == (o >= c.obstacles.count)
            selfs += hit.self_pair
    assert selfs > 0
