"""The duration objective (torso_planner.plan.objectives) and optimizing planners with it in a scene (torso_planner.plan.scene_plan)."""
import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.plan.duration_kernel import edge_cost
from torso_planner.plan.objectives import DurationModel, path_cost
from torso_planner.plan.registry import ExcludedPlannerError, OPTIMIZING, check_planner_name
from torso_planner.plan.scene_check import SceneCheck
from torso_planner.plan.scene_plan import plan_in_scene
from torso_planner.world import Cylinder, Scene
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.robot_model import RobotCollisionModel

TORSO = Torso.justin()
MARGINS = Margins()


def _ws(payload_kg):
    return Workspace(TORSO, Load.carried(TORSO, payload_kg), TORSO.tau_limits_nm, MARGINS)


def _oracle_pace(ws, state, delta, ends=None, backoff=0.2, speed_backoff=0.995):
    """1 / udot_max from feasibility's own IK, Jacobian and static torques (independent of the kernel)."""
    q1, x, z = state
    q, ok = TORSO.ik(np.array([x, z]))
    assert ok
    j = TORSO.jacobian(q)                                   # rows x, z; columns q2, q3
    dq23 = np.linalg.solve(j, delta[1:])
    v = np.array(TORSO.speed_limits_rad_s) * speed_backoff
    pace = max(abs(delta[0]) / v[0], abs(dq23[0]) / v[1], abs(dq23[1]) / v[2])
    tau = ws.torques(np.array([[x, z]]))[0]                 # static torques (tau2, tau3)
    shift = backoff + MARGINS.tau_margin_nm + MARGINS.force_margin_n * np.linalg.norm(j, axis=0)
    (lo2, hi2), (lo3, hi3) = ws.tau_limits_nm
    hp = np.array([hi2, hi3]) - shift - tau
    hm = tau - np.array([lo2, lo3]) - shift
    m = ws.load.mass_kg
    dp = np.linalg.norm(delta[1:])
    if dp > 0:
        d = delta[1:] / dp
        c = np.abs(j.T @ d)
        a = min(min(hp[i], hm[i]) / (m * c[i]) for i in range(2) if c[i] > 0)
        ell = 0.05 if ends is None else min(math.dist((x, z), ends[0]), math.dist((x, z), ends[1]))
        pace = max(pace, dp / math.sqrt(2 * a * ell)) if ell > 0 else math.inf
    if delta[0] != 0:
        dtau = -m * x * delta[0] ** 2 * j[0, :]             # centripetal x q1dot^2 toward the axis
        pace = max(pace, max(math.sqrt(abs(dtau[i]) / (hp[i] if dtau[i] > 0 else hm[i])) for i in range(2)))
    return pace


def _oracle_cost(ws, a, b, ends=None):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return quad(lambda u: _oracle_pace(ws, a + u * (b - a), b - a, ends), 0.0, 1.0, limit=400, epsabs=1e-10)[0]


SEGMENTS = [
    ((0.0, 0.30, 0.16), (0.0, 0.05, 0.50)),             # rising in the sagittal plane
    ((0.2, 0.28, 0.20), (-0.3, 0.0, 0.45)),             # turning while moving
    ((0.0, 0.05, 0.35), (0.0, 0.30, 0.35)),             # forward, horizontal
]


@pytest.mark.parametrize("a, b", SEGMENTS)
@pytest.mark.parametrize("payload", [0.0, 13.0])
def test_motion_cost_equals_a_brute_force_integral(a, b, payload):
    ws = _ws(payload)
    u = np.linspace(0.0, 1.0, 101)[:, None]
    assert ws.valid(np.asarray(a)[1:] + u * (np.asarray(b) - np.asarray(a))[1:]).all()   # a feasible segment
    m = DurationModel.from_workspace(ws, vertex_cost_s=0.0)          # the integral alone
    assert m.motion_cost(a, b) == pytest.approx(_oracle_cost(ws, a, b), rel=1e-3)
    # with the phase's ends: the braking length is the distance to the nearer end (singular at both ends)
    ends = ((a[1], a[2]), (b[1], b[2]))
    assert m.between(a, b).motion_cost(a, b) == pytest.approx(_oracle_cost(ws, a, b, ends), rel=2e-3)
    # the numpy reference integrates the same integrand
    assert m.motion_cost_batch(a, b, samples=4001)[0] == pytest.approx(m.motion_cost(a, b), rel=1e-3)
    # ends away from the edge
    far = ((0.5, -0.2), (0.0, 0.6))
    assert m.between((0, *far[0]), (0, *far[1])).motion_cost(a, b) == \
        pytest.approx(_oracle_cost(ws, a, b, far), rel=1e-3)


def test_pure_rotation_has_the_closed_form_cost():
    ws = _ws(11.0)
    m = DurationModel.from_workspace(ws, vertex_cost_s=0.0)
    a, b = (-0.4, 0.28, 0.20), (0.5, 0.28, 0.20)          # q1 turns, the TCP stands still
    pace = _oracle_pace(ws, np.array(a), np.array(b) - np.array(a))
    assert pace >= 0.9 / m.speed_limits_rad_s[0]
    assert m.motion_cost(a, b) == pytest.approx(pace, rel=1e-6)   # the end nodes sit 1e-7 inside


def test_cost_grows_where_the_torque_headroom_shrinks():
    a, b = (0.0, 0.32, 0.16), (0.0, 0.20, 0.30)            # bent forward: tau2 near its limit
    light, heavy = (DurationModel.from_workspace(_ws(p)) for p in (0.0, 13.0))
    c_light, c_heavy = light.motion_cost(a, b), heavy.motion_cost(a, b)
    assert c_heavy > 1.1 * c_light
    # the speed-limit part (the heuristic) does not depend on the load
    assert light.heuristic(a, b) == pytest.approx(heavy.heuristic(a, b))
    # the same geometry and load with 20 N m less torque: less headroom everywhere, a larger pace at
    # every point where the torque term binds (speed limits lifted so that it does), a larger cost
    tight_ws = Workspace(TORSO, Load.carried(TORSO, 13.0), ((-210.0, 210.0), (-210.0, 210.0)), MARGINS)
    tight = DurationModel.from_workspace(tight_ws)
    assert tight.motion_cost(a, b) > c_heavy
    pts = np.array([[0.0, x, 0.25] for x in (0.0, 0.1, 0.2, 0.3)])
    assert tight_ws.valid(pts[:, 1:]).all()
    loose_t, tight_t = (dataclasses.replace(m, speed_limits_rad_s=(1e3, 1e3, 1e3)) for m in (heavy, tight))
    assert np.all(tight_t.pace(pts, (0.0, 0.0, 0.1)) > loose_t.pace(pts, (0.0, 0.0, 0.1)))
    # 1 / sqrt(headroom): 13 kg vs none, where the static torque uses more of the limit
    assert np.all(loose_t.pace(pts, (0.0, 0.0, 0.1)) >
                  dataclasses.replace(light, speed_limits_rad_s=(1e3, 1e3, 1e3)).pace(pts, (0.0, 0.0, 0.1)))


def test_heuristic_is_admissible_and_a_metric():
    m = DurationModel.from_workspace(_ws(11.0))
    rng = np.random.default_rng(3)
    for _ in range(200):
        a, b, c = (np.array([rng.uniform(-1, 1), rng.uniform(0.1, 0.45), rng.uniform(-0.3, 0.4)]) for _ in range(3))
        assert m.heuristic(a, b) <= m.motion_cost(a, b) + 1e-12
        assert m.heuristic(a, c) <= m.heuristic(a, b) + m.heuristic(b, c) + 1e-12
        assert m.heuristic(a, c) <= path_cost(m, np.stack([a, b, c]), ends=False) + 1e-12   # any path a -> c


def test_the_vertex_cost_is_added_once_per_edge_and_breaks_ties_toward_fewer_vertices():
    """Every edge of positive length costs ``vertex_cost_s`` more than its integral (kernel and numpy
    reference); a zero-length edge costs nothing; splitting a straight edge at a collinear vertex keeps
    the integral (it is additive along the edge) and so costs exactly one vertex cost more."""
    from torso_planner.plan.objectives import DEFAULT_VERTEX_COST_S
    assert DEFAULT_VERTEX_COST_S > 0.0
    ws = _ws(11.0)
    m0, m = DurationModel.from_workspace(ws, vertex_cost_s=0.0), DurationModel.from_workspace(ws)
    assert m.vertex_cost_s == DEFAULT_VERTEX_COST_S
    m3 = DurationModel.from_workspace(ws, vertex_cost_s=0.3)
    for a, b in SEGMENTS:
        assert m.motion_cost(a, b) == pytest.approx(m0.motion_cost(a, b) + DEFAULT_VERTEX_COST_S, rel=1e-12)
        assert m3.motion_cost(a, b) == pytest.approx(m0.motion_cost(a, b) + 0.3, rel=1e-12)
        assert m3.motion_cost_batch(a, b, samples=2001)[0] == pytest.approx(m3.motion_cost(a, b), rel=1e-3)
        assert m.heuristic(a, b) == m0.heuristic(a, b) <= m0.motion_cost(a, b)
        assert m.motion_cost(a, a) == 0.0 and m.motion_cost_batch(a, a)[0] == 0.0
    a, b = np.array(SEGMENTS[2][0]), np.array(SEGMENTS[2][1])
    split = np.stack([a, 0.5 * (a + b), b])
    far = ((0.5, -0.2), (0.0, 0.6))                       # ends away from the edge: a smooth integrand
    mf0, mf = (x.between((0, *far[0]), (0, *far[1])) for x in (m0, m))
    assert path_cost(mf0, split, ends=False) == pytest.approx(path_cost(mf0, split[[0, 2]], ends=False), rel=1e-4)
    assert path_cost(mf, split, ends=False) - path_cost(mf, split[[0, 2]], ends=False) == \
        pytest.approx(DEFAULT_VERTEX_COST_S, rel=1e-2)
    with pytest.raises(InvalidInputError, match="vertex_cost_s"):
        DurationModel.from_workspace(ws, vertex_cost_s=-0.1)


def test_path_cost_is_the_sum_of_edges_with_the_path_ends():
    m = DurationModel.from_workspace(_ws(5.0))
    path = np.array([[0.0, 0.35, -0.3], [0.1, 0.3, 0.0], [0.2, 0.1, 0.35]])
    mb = m.between(path[0], path[-1])
    assert path_cost(m, path) == pytest.approx(mb.motion_cost(path[0], path[1]) + mb.motion_cost(path[1], path[2]))
    assert edge_cost(*path[0], *path[1], mb.params) == pytest.approx(mb.motion_cost(path[0], path[1]))
    # a tiny first edge out of the start (as B-spline smoothing leaves): finite, close to the direct edge
    for e in (1e-5, 1e-9, 1e-13):
        tiny = np.array([path[0], path[0] + [0.0, e, e], path[-1]])
        assert math.isfinite(path_cost(m, tiny))
        assert path_cost(m, tiny) == pytest.approx(path_cost(m, tiny[[0, 2]]) + m.vertex_cost_s, rel=0.05)
    with pytest.raises(InvalidInputError, match="path"):
        path_cost(m, np.zeros((3, 2)))
    with pytest.raises(InvalidInputError, match="start_xz"):
        DurationModel(0.3, 0.3, 50.0, (0.0, -490.0), (-200.0, -200.0), (200.0, 200.0), 5.0, (1.0, 1.0, 1.0),
                      start_xz=(0.0, float("nan")), goal_xz=(0.1, 0.1))


# ------------------------------------------------------------------ planning in a scene
MODEL = RobotCollisionModel.default(TORSO)
APPROACH = Workspace(TORSO, Load.carried(TORSO), TORSO.tau_limits_nm, MARGINS)


def _post_check():
    post = Cylinder("post", (0.55, 0.0, 0.5), 0.05, 1.0)
    return SceneCheck(APPROACH, SceneClearance(MODEL, Scene("post", (post,))), margin_m=0.02)


START, GOAL = np.array([-0.8, 0.45, 0.05]), np.array([0.8, 0.45, 0.05])


def _dense(check, path, n=400):
    pts = [a + np.linspace(0, 1, n)[:, None] * (b - a) for a, b in zip(path[:-1], path[1:])]
    return check.clearance.clearance(np.vstack(pts), tcp=True, backend="numpy").min()


@pytest.mark.parametrize("planner", ["RRTstar", "BITstar"])
def test_an_optimizing_planner_with_the_duration_objective_returns_a_certified_path(planner):
    chk = _post_check()
    r = plan_in_scene(chk, START, GOAL, planner=planner, seed=2, time_limit_s=0.5, objective="duration")
    assert r.ok, r.reason
    assert r.objective == "duration" and not r.direct and not r.straight_valid
    assert r.check(chk)                                         # every edge re-certified
    assert _dense(chk, r.path) >= 0.02 - 1e-9                   # independent numpy distances, dense samples
    assert np.array_equal(r.path[0], START) and np.array_equal(r.path[-1], GOAL)
    model = DurationModel.from_workspace(chk.ws)
    assert r.cost == pytest.approx(path_cost(model, r.path))
    assert r.n_motion_costs > 0                                 # OMPL called the Python objective
    assert r.timings["solve_s"] >= 0.4                          # it used its time budget (optimizing)


def test_the_duration_objective_lowers_the_estimate_against_a_first_solution():
    chk = _post_check()
    model = DurationModel.from_workspace(chk.ws)
    kw = dict(seed=4, simplify=False, smooth=False)
    first = plan_in_scene(chk, START, GOAL, planner="RRTConnect", **kw)
    opt = plan_in_scene(chk, START, GOAL, planner="RRTstar", objective="duration", max_iterations=3000,
                        time_limit_s=30.0, **kw)
    assert first.ok and opt.ok
    assert opt.cost < path_cost(model, first.path)
    assert first.objective is None and math.isnan(first.cost)


def test_length_objective_reports_the_length_and_feasibility_planners_ignore_objectives():
    chk = _post_check()
    r = plan_in_scene(chk, START, GOAL, planner="RRTstar", seed=1, time_limit_s=0.3, objective="length")
    assert r.ok and r.cost == pytest.approx(np.linalg.norm(np.diff(r.path, axis=0), axis=1).sum())
    a = plan_in_scene(chk, START, GOAL, planner="RRTConnect", seed=1, simplify=False, smooth=False)
    b = plan_in_scene(chk, START, GOAL, planner="RRTConnect", seed=1, simplify=False, smooth=False,
                      objective="duration")
    np.testing.assert_array_equal(a.path, b.path)                # first solution, the same path
    assert a.timings["solve_s"] < 0.5


def test_bad_objective_and_planner_names():
    chk = _post_check()
    with pytest.raises(UnknownNameError, match="unknown objective 'time'; choose one of duration, length"):
        plan_in_scene(chk, START, GOAL, objective="time")
    with pytest.raises(ExcludedPlannerError, match="BiTRRT.*not in the ompl 2.0.1 Python bindings"):
        plan_in_scene(chk, START, GOAL, planner="BiTRRT")
    with pytest.raises(ExcludedPlannerError, match="AITstar"):
        check_planner_name("AITstar")
    with pytest.raises(InvalidInputError, match="'duration' cannot be used with AORRTC"):
        plan_in_scene(chk, START, GOAL, planner="AORRTC", objective="duration")
    with pytest.raises(UnknownNameError, match="unknown planner 'RRTfoo'"):
        plan_in_scene(chk, START, GOAL, planner="RRTfoo", objective="duration")
    assert {"RRTstar", "InformedRRTstar", "SORRTstar", "BITstar"} <= OPTIMIZING


def test_shortcuts_under_the_objective_keep_every_edge_certified_and_lower_the_cost():
    from torso_planner.plan.objective_simplify import _edge_cost_function, shortcut_under_objective
    chk = SceneCheck(APPROACH, SceneClearance(MODEL, Scene("floor")))
    zig = np.array([[0.0, 0.05, 0.50], [0.1, 0.25, 0.45], [0.0, 0.10, 0.40], [0.2, 0.28, 0.32], [0.1, 0.20, 0.25]])
    assert chk.valid_path(zig)
    cost = _edge_cost_function("duration", chk, zig[0], zig[-1])
    out = shortcut_under_objective(chk, zig, cost, np.random.default_rng(0), 100)
    assert out is not zig and chk.valid_path(out)
    assert np.array_equal(out[0], zig[0]) and np.array_equal(out[-1], zig[-1])
    total = lambda p: sum(cost(a, b) for a, b in zip(p[:-1], p[1:]))  # noqa: E731
    assert total(out) < total(zig)
    straight = zig[[0, -1]]
    assert shortcut_under_objective(chk, straight, cost, np.random.default_rng(0), 10) is straight


def test_vertex_reduction_under_the_objective_drops_only_certified_and_not_costlier_vertices():
    from torso_planner.plan.objective_simplify import _edge_cost_function, reduce_vertices_under_objective
    # free space: the kinks of a zig-zag all go (each merged edge certified and, with the vertex cost, cheaper)
    free = SceneCheck(APPROACH, SceneClearance(MODEL, Scene("floor")))
    zig = np.array([[0.0, 0.05, 0.50], [0.02, 0.12, 0.47], [0.0, 0.18, 0.45], [0.03, 0.24, 0.40], [0.0, 0.30, 0.36]])
    assert free.valid_path(zig)
    cost = _edge_cost_function("duration", free, zig[0], zig[-1])
    total = lambda p: sum(cost(a, b) for a, b in zip(p[:-1], p[1:]))  # noqa: E731
    out = reduce_vertices_under_objective(free, zig, cost)
    assert out.shape == (2, 3) and np.array_equal(out, zig[[0, -1]]) and total(out) < total(zig)
    assert reduce_vertices_under_objective(free, out, cost) is out           # nothing left to drop
    # a cost that makes every long edge dear: no vertex goes, although every merged edge is valid
    dear = lambda a, b: 10.0 if np.linalg.norm(b - a) > 0.1 else float(np.linalg.norm(b - a))  # noqa: E731
    assert reduce_vertices_under_objective(free, zig, dear) is zig
    # around the post: the vertices that keep the path off the post stay, every edge is certified
    chk = _post_check()
    raw = plan_in_scene(chk, START, GOAL, planner="RRTConnect", seed=1, simplify=False, smooth=False)
    assert raw.ok and not raw.straight_valid and raw.path.shape[0] > 3
    cost = _edge_cost_function("duration", chk, START, GOAL)
    out = reduce_vertices_under_objective(chk, raw.path, cost)
    assert 2 < out.shape[0] < raw.path.shape[0]
    assert chk.valid_path(out) and _dense(chk, out) >= chk.margin_m - 1e-9       # independent dense samples
    assert np.array_equal(out[0], START) and np.array_equal(out[-1], GOAL)
    assert total(out) <= total(raw.path) * (1 + 1e-9)
    # every kept interior vertex is needed: dropping it gives an invalid edge or a costlier one
    for i in range(1, out.shape[0] - 1):
        a, v, b = out[i - 1], out[i], out[i + 1]
        assert not chk.valid_edge(a, b) or cost(a, b) > cost(a, v) + cost(v, b)


@pytest.mark.parametrize("objective", ["duration", "length"])
def test_plan_with_an_objective_leaves_no_vertex_the_objective_could_drop(objective):
    from torso_planner.plan.objective_simplify import _edge_cost_function
    chk = _post_check()
    r = plan_in_scene(chk, START, GOAL, planner="RRTstar", seed=3, time_limit_s=0.3, objective=objective, smooth=False)
    assert r.ok and r.post == "simplified" and r.check(chk) and chk.valid_path(r.path), r.reason
    assert _dense(chk, r.path) >= chk.margin_m - 1e-9
    cost = _edge_cost_function(objective, chk, START, GOAL)
    for i in range(1, r.path.shape[0] - 1):
        a, v, b = r.path[i - 1], r.path[i], r.path[i + 1]
        assert not chk.valid_edge(a, b) or cost(a, b) > (cost(a, v) + cost(v, b)) * (1 + 1e-9)


def test_the_lift_task_prices_vertices_for_its_retiming():
    """The duration objective's constant per edge follows the task's retiming: 0.05 s with the torque-rate
    limit (default), 0 without it; the planned phase's recorded cost is the path's estimate with it."""
    from dataclasses import replace as dc_replace

    from torso_planner.tasks.lift import LiftTask, solve_lift, task_models
    from torso_planner.plan.objectives import DEFAULT_VERTEX_COST_S, TIME_OPTIMAL_VERTEX_COST_S, DurationModel, path_cost
    from torso_planner.tasks.scene_lift import vertex_cost_for
    limited = LiftTask(scene="in-bin", planner="BITstar", objective="duration", time_limit_s=0.2)
    optimal = dc_replace(limited, torque_rate_limit_nm_s=None)
    assert vertex_cost_for(limited) is None and vertex_cost_for(optimal) == TIME_OPTIMAL_VERTEX_COST_S == 0.0
    assert DEFAULT_VERTEX_COST_S > 0.0
    for task, vc in ((limited, DEFAULT_VERTEX_COST_S), (optimal, 0.0)):
        r = solve_lift(task)
        assert r.scene_plan.ok, r.scene_plan.reason      # (the retiming is not what is tested here)
        ph = next(p for p in r.scene_plan.phases if p.name == "lift")
        assert ph.plan is not None and not ph.plan.direct
        ws_l = task_models(task)[4][1]          # the lift workspace the phase was planned in
        cost = path_cost(DurationModel.from_workspace(ws_l, vertex_cost_s=vc), ph.path)
        other = path_cost(DurationModel.from_workspace(ws_l, vertex_cost_s=DEFAULT_VERTEX_COST_S - vc), ph.path)
        assert ph.plan.cost == pytest.approx(cost, rel=1e-9) and abs(cost - other) > 1e-3
