"""plan_tcp_path: every planner around the 20 kg workspace's inner arc, statuses, reproducibility."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.plan.registry import EXCLUDED, ExcludedPlannerError, make_planner, planner_names
from torso_planner.status import Status
from torso_planner.plan.tcp_plan import TIMING_KEYS, TcpPlanResult, plan_tcp_path

# 20 kg lift, default margins: from the low tongue next to the tau2 belt (x <= 0.342 m) to the
# upper left; the straight segment cuts through the q3 = 135 deg arc (|p| < 0.23 m is invalid).
START, GOAL = (0.32, 0.10), (-0.22, 0.30)
N_DENSE = 10_000


@pytest.fixture(scope="module")
def ws20():
    return Workspace(Torso.justin(), Load.lift(20.0))


def dense_edges_valid(ws, path_xz) -> bool:
    s = np.linspace(0.0, 1.0, N_DENSE)[None, :, None]
    a, b = path_xz[:-1, None, :], path_xz[1:, None, :]
    return bool(ws.valid((a + s * (b - a)).reshape(-1, 2)).all())


def test_problem_needs_a_detour(ws20):
    assert ws20.valid(np.array([START, GOAL])).all()
    assert not dense_edges_valid(ws20, np.array([START, GOAL]))
    assert ws20.tau2_bounds_nm[0] / -ws20.load.force_n - 0.32 < 0.03    # start is near the tau2 belt


@pytest.mark.parametrize("name", planner_names())
def test_every_planner_finds_a_dense_valid_path(name, ws20):
    r = plan_tcp_path(ws20, START, GOAL, planner=name, seed=1, time_limit_s=0.5)   # generous for slow CI machines
    assert r.status is Status.OK, r.reason
    assert not r.direct and r.planner == name
    assert r.path.shape[1] == 2 and r.path.shape[0] >= 3
    np.testing.assert_array_equal(r.path[0], START)
    np.testing.assert_array_equal(r.path[-1], GOAL)
    assert dense_edges_valid(ws20, r.path)
    assert r.check(ws20)
    assert r.length_m >= math.dist(START, GOAL)
    assert r.length_m == pytest.approx(np.hypot(*np.diff(r.path, axis=0).T).sum())
    assert r.min_clearance_m >= -1e-12                  # valid set: clearance never negative
    assert r.n_validity_checks + r.n_motion_checks > 0
    assert set(TIMING_KEYS) <= set(r.timings) and r.timings["total_s"] >= r.timings["solve_s"] > 0.0


def test_simplify_and_smooth_keep_validity_and_shorten(ws20):
    raw = plan_tcp_path(ws20, START, GOAL, seed=4, simplify=False, smooth=False)
    simp = plan_tcp_path(ws20, START, GOAL, seed=4, simplify=True, smooth=False)
    both = plan_tcp_path(ws20, START, GOAL, seed=4)
    assert (raw.post, simp.post, both.post) == ("raw", "simplified", "smoothed")
    for r in (raw, simp, both):
        assert r.ok and dense_edges_valid(ws20, r.path)
    assert simp.length_m <= raw.length_m + 1e-12
    assert both.path.shape[0] > simp.path.shape[0]      # the B-spline adds vertices


def test_seeded_runs_are_identical(ws20):
    r1 = plan_tcp_path(ws20, START, GOAL, seed=3)
    r2 = plan_tcp_path(ws20, START, GOAL, seed=3)
    r3 = plan_tcp_path(ws20, START, GOAL, seed=4, smooth=False, simplify=False)
    r4 = plan_tcp_path(ws20, START, GOAL, seed=3, smooth=False, simplify=False)
    np.testing.assert_array_equal(r1.path, r2.path)
    assert r1.n_validity_checks == r2.n_validity_checks
    assert r3.path.shape != r4.path.shape or not np.array_equal(r3.path, r4.path)
    # an optimizing planner repeats exactly with an iteration limit instead of the clock
    o1 = plan_tcp_path(ws20, START, GOAL, planner="RRTstar", seed=2, time_limit_s=5.0, max_iterations=300)
    o2 = plan_tcp_path(ws20, START, GOAL, planner="RRTstar", seed=2, time_limit_s=5.0, max_iterations=300)
    assert o1.ok and o1.timings["solve_s"] < 5.0
    np.testing.assert_array_equal(o1.path, o2.path)


def test_infeasible_start_names_the_constraint(ws20):
    r = plan_tcp_path(ws20, (0.45, 0.1), GOAL)
    assert r.status is Status.START_INVALID and r.path is None
    assert r.reason.startswith("start is infeasible: tau2_min")
    assert "N m" in r.reason and "limit -230 N m" in r.reason
    g = plan_tcp_path(ws20, START, (0.0, 0.1))
    assert g.status is Status.GOAL_INVALID
    assert g.reason.startswith("goal is infeasible: arc2")           # inside the q3 = 135 deg arc
    q = plan_tcp_path(ws20, (math.radians(250.0),) + START, (0.0,) + GOAL, with_q1=True)
    assert q.status is Status.START_INVALID and "q1 = 250.00 deg" in q.reason


def test_direct_segment_skips_ompl_unless_disabled(ws20):
    stand, grasp = (0.0, 0.59), (0.30, 0.15)
    r = plan_tcp_path(ws20, stand, grasp, planner="BITstar")
    assert r.ok and r.direct and r.planner == "BITstar" and "direct" in r.reason
    np.testing.assert_array_equal(r.path, [stand, grasp])
    assert r.n_validity_checks == 0 and r.timings["solve_s"] == 0.0
    assert r.min_clearance_m > 0.0
    fast = plan_tcp_path(ws20, stand, grasp, measure_clearance=False)
    assert fast.ok and math.isnan(fast.min_clearance_m) and fast.length_m == pytest.approx(r.length_m)
    p = plan_tcp_path(ws20, stand, grasp, allow_direct=False, seed=1)
    assert p.ok and not p.direct and p.n_motion_checks > 0 and dense_edges_valid(ws20, p.path)
    a = plan_tcp_path(ws20, stand, grasp, planner="AORRTC", allow_direct=False, time_limit_s=0.05)
    assert a.ok and a.direct and "AORRTC" in a.reason                 # its zero-length-path quirk


def test_unreachable_goal_times_out():
    # upper body at +-140 N m: the tau3 wedge cuts off an island at the lower right
    ws = Workspace(Torso.justin(), Load.upper_body(), tau_limits_nm=((-140, 140), (-140, 140)))
    start, goal = (0.0, 0.5), (0.27, 0.16)
    assert ws.valid(np.array([start, goal])).all()
    r = plan_tcp_path(ws, start, goal, time_limit_s=0.05)
    assert r.status is Status.TIMEOUT and r.path is None
    assert "no exact solution within 0.05 s" in r.reason
    assert math.isnan(r.length_m)


def test_q1_planning(ws20):
    start, goal = (0.0,) + START, (1.2,) + GOAL
    r = plan_tcp_path(ws20, start, goal, with_q1=True, seed=2)
    assert r.ok and r.with_q1 and r.path.shape[1] == 3
    np.testing.assert_array_equal(r.path[0], start)
    np.testing.assert_array_equal(r.path[-1], goal)
    lo, hi = ws20.torso.q1_range_rad
    assert np.all((r.path[:, 0] >= lo) & (r.path[:, 0] <= hi))
    assert dense_edges_valid(ws20, r.tcp_path) and r.check(ws20)


def test_result_is_frozen_and_read_only(ws20):
    r = plan_tcp_path(ws20, START, GOAL, seed=1)
    assert isinstance(r, TcpPlanResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.status = Status.TIMEOUT
    with pytest.raises(ValueError):
        r.path[0, 0] = 1.0


def test_margins_none_and_light_load(justin=Torso.justin()):
    ws = Workspace(justin, Load.lift(0.0), margins=Margins.none())
    r = plan_tcp_path(ws, (0.45, 0.05), (-0.25, 0.35), seed=5)
    assert r.ok and dense_edges_valid(ws, r.path)


def test_names_and_inputs(ws20):
    with pytest.raises(UnknownNameError, match="unknown planner 'RRTfoo'; choose one of .*RRTConnect"):
        plan_tcp_path(ws20, START, GOAL, planner="RRTfoo")
    for name in EXCLUDED:
        with pytest.raises(ExcludedPlannerError, match="deadlock"):
            plan_tcp_path(ws20, START, GOAL, planner=name)
    with pytest.raises(UnknownNameError, match="choose one of"):
        make_planner("PRM", None)
    with pytest.raises(InvalidInputError, match=r"start: expected shape \(2,\)"):
        plan_tcp_path(ws20, (0.0, 0.1, 0.2), GOAL)
    with pytest.raises(InvalidInputError, match=r"goal: expected shape \(3,\)"):
        plan_tcp_path(ws20, (0.0, 0.1, 0.2), GOAL, with_q1=True)
    with pytest.raises(InvalidInputError, match="NaN"):
        plan_tcp_path(ws20, (np.nan, 0.1), GOAL)
    with pytest.raises(InvalidInputError, match="seed"):
        plan_tcp_path(ws20, START, GOAL, seed=-1)
    with pytest.raises(InvalidInputError, match="time_limit_s"):
        plan_tcp_path(ws20, START, GOAL, time_limit_s=0.0)
    assert planner_names()[0] == "RRTConnect" and "PRM" not in planner_names()
