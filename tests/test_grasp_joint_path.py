"""Grasp-pose search (reach disc x both load cases) and the TCP -> joint path mapping."""
import numpy as np
import pytest

from torso_planner.errors import InvalidInputError
from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace.joint_truth import joint_space_valid
from torso_planner.tasks.grasp import ReachModel, choose_grasp
from torso_planner.plan.joint_path import recheck, resample_polyline, tcp_to_joint_path

T = Torso.justin()


def _ws(payload, margins=None):
    m = Margins() if margins is None else margins
    return Workspace(T, Load.upper_body(), margins=m), Workspace(T, Load.lift(payload), margins=m)


def test_reach_disc_matches_design_formula():
    c, r = ReachModel().disc(0.5)
    assert np.allclose(c, (0.5 - 0.09, 0.20 - 0.79 - 0.19))
    assert r == pytest.approx(np.sqrt(0.85 ** 2 - 0.10 ** 2))


@pytest.mark.parametrize("payload,d", [(0.0, 0.5), (10.0, 0.5), (10.0, 0.3)])
def test_grasp_pose_is_valid_for_both_load_cases_and_in_reach(payload, d):
    ws_a, ws_l = _ws(payload)
    g = choose_grasp(ReachModel(), d, ws_a, ws_l)
    assert g.feasible and g.reason == ""
    c, r = ReachModel().disc(d)
    assert np.hypot(*(g.tcp - c)) <= r
    assert ws_a.valid(g.tcp) and ws_l.valid(g.tcp)
    # independent oracle: joint-space truth for both load cases (it ignores the clearance margin only)
    for load in (Load.upper_body(), Load.lift(payload)):
        assert joint_space_valid(T, load, T.tau_limits_nm, Margins(), g.tcp)
    assert g.clearance_m > 0


def test_grasp_pose_maximises_worst_clearance_on_the_grid():
    ws_a, ws_l = _ws(10.0)
    g = choose_grasp(ReachModel(), 0.5, ws_a, ws_l)
    c, r = ReachModel().disc(0.5)
    rng = np.random.default_rng(3)
    pts = g.tcp + rng.uniform(-0.05, 0.05, (20000, 2))
    slack = r - np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1])
    ok = (slack >= 0) & ws_a.valid(pts) & ws_l.valid(pts)
    score = np.minimum(np.minimum(ws_a.clearance(pts[ok]), ws_l.clearance(pts[ok])), slack[ok])
    assert score.max() <= g.clearance_m + 2e-3      # the grid search is within its resolution of the best


def test_heavy_payload_reports_binding_torque_and_amount():
    ws_a, ws_l = _ws(40.0)
    g = choose_grasp(ReachModel(), 0.5, ws_a, ws_l)
    assert not g.feasible
    assert "tau2" in g.reason and "N m" in g.reason and "40 kg" in g.reason
    # the reported pose really violates the lift case
    assert not ws_l.valid(g.tcp)


def test_paper_claim_10kg_and_20kg_can_be_lifted_from_the_floor_without_margins():
    """Sec. II-C: 10 kg 'easily', 20 kg 'still' from the floor at +-230 N m (docs/model.md §3 reach model)."""
    found = {}
    for payload in (10.0, 20.0, 30.0):
        ws_a, ws_l = _ws(payload, Margins(0, 0, 0, 0, 5.0))
        found[payload] = [d for d in np.arange(0.2, 0.85, 0.05) if choose_grasp(ReachModel(), d, ws_a, ws_l).feasible]
    assert min(found[10.0]) <= 0.3 and max(found[10.0]) >= 0.7
    assert found[20.0] and 0.35 <= min(found[20.0]) + 1e-9 and max(found[20.0]) <= 0.55
    assert not found[30.0]


def test_resample_polyline_keeps_vertices_and_spacing():
    pts = np.array([[0, 0], [0.1, 0], [0.1, 0.05]])
    out = resample_polyline(pts, 0.01)
    assert np.hypot(*np.diff(out, axis=0).T).max() <= 0.01 + 1e-12
    for v in pts:
        assert np.min(np.hypot(*(out - v).T)) < 1e-12


def test_joint_path_round_trips_through_fk_and_keeps_coupling():
    stand = T.fk(np.radians([-10.0, 20.0]))
    goal = np.array([0.38, 0.05])
    jp = tcp_to_joint_path(T, np.vstack([stand, goal]), q1_start_rad=0.0, q1_end_rad=0.5)
    assert np.allclose(T.fk(jp.q[:, 1:]), jp.tcp, atol=1e-12)
    assert np.allclose(jp.q_full[:, 3], -(jp.q[:, 1] + jp.q[:, 2]))
    assert jp.q[0, 0] == 0.0 and jp.q[-1, 0] == pytest.approx(0.5)
    assert np.all(np.diff(jp.s) > 0) and jp.s[0] == 0 and jp.s[-1] == 1
    ok, s_bad = recheck(Workspace(T, Load.upper_body()), jp)
    assert ok and s_bad is None


def test_recheck_catches_a_spline_that_leaves_the_workspace():
    ws = Workspace(T, Load.lift(10.0))
    # a path to a point far forward: the end violates the tau2 belt at 10 kg
    jp = tcp_to_joint_path(T, np.array([[0.0, 0.59], [0.5, 0.2]]))
    ok, s_bad = recheck(ws, jp)
    assert not ok and 0.0 < s_bad <= 1.0


def test_joint_path_rejects_unreachable_and_zero_length():
    with pytest.raises(InvalidInputError, match="out of reach"):
        tcp_to_joint_path(T, np.array([[0.0, 0.5], [0.0, 0.9]]))
    with pytest.raises(InvalidInputError, match="zero length"):
        tcp_to_joint_path(T, np.array([[0.0, 0.5], [0.0, 0.5]]))


def test_conservative_limits_report_the_torque_not_a_kinematic_arc():
    """At +-140 N m (Sec. III-A) even the upper body alone cannot reach the floor at 0.5 m: the report
    must name tau2 and its amount at a kinematically valid pose."""
    t140 = T.with_tau_limits(((-140, 140), (-140, 140)))
    ws_a = Workspace(t140, Load.upper_body())
    ws_l = Workspace(t140, Load.lift(0.0))
    g = choose_grasp(ReachModel(), 0.5, ws_a, ws_l)
    assert not g.feasible and "approach (no payload)" in g.reason
    assert "tau2 = -" in g.reason and "limit -140 N m" in g.reason
    q, reach = T.ik(g.tcp)
    assert reach and T.within_joint_limits(q)
