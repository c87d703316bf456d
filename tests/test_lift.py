"""End-to-end lift-from-floor tasks: real OMPL, real TOPP-RA, real Pinocchio, dense re-verification."""
import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.workspace.workspace import Workspace
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.status import Status
from torso_planner.verify.verify import verify


def _independent_check(res):
    """Oracle: recompute torques with a fresh dynamics model per payload, TCP through FK, Table I."""
    tab = res.table
    torso = res.task.torso_model()
    for m in np.unique(tab.payload_kg):
        sel = tab.payload_kg == m
        dyn = TorsoDynamics(torso, payload_kg=float(m))
        tau = dyn.inverse_dynamics(tab.q[sel, :3], tab.dq[sel, :3], tab.ddq[sel, :3])[:, 1:]
        for i in range(2):
            lo, hi = torso.tau_limits_nm[i]
            assert tau[:, i].min() >= lo - 0.01 and tau[:, i].max() <= hi + 0.01
        assert np.allclose(tau, tab.tau[sel], atol=1e-6)
    assert torso.within_joint_limits(tab.q[:, 1:3]).all()
    assert np.allclose(tab.q[:, 3], -(tab.q[:, 1] + tab.q[:, 2]))
    assert np.allclose(torso.fk(tab.q[:, 1:3]), tab.tcp, atol=1e-12)
    assert (np.abs(tab.dq[:, :3]) <= np.array(torso.speed_limits_rad_s) + 1e-3).all()


@pytest.mark.parametrize("payload,d,margins", [(0.0, 0.5, "default"), (10.0, 0.5, "default"), (20.0, 0.4, "none")])
def test_lifts_succeed_and_verify(payload, d, margins):
    res = solve_lift(LiftTask(object_distance_m=d, payload_kg=payload, margins=margins))
    assert res.status is Status.OK, res.reason
    assert [p.name for p in res.phases] == ["approach", "grasp", "lift"]
    tab = res.table
    assert set(np.unique(tab.phase)) == {"approach", "grasp", "lift"}
    assert np.all(np.diff(tab.t_s) > 0) and (1.0 / np.diff(tab.t_s).max()) >= 100.0 - 1e-6
    # payload switches at the grasp and never before
    assert (tab.payload_kg[tab.phase == "approach"] == 0).all() and (tab.payload_kg[tab.phase == "lift"] == payload).all()
    # starts and ends standing, at rest
    stand = res.task.torso_model().fk(np.radians(res.task.stand_pose_deg))
    assert np.allclose(tab.tcp[0], stand, atol=1e-9) and np.allclose(tab.tcp[-1], stand, atol=1e-9)
    assert np.abs(tab.dq[[0, -1]]).max() < 1e-9
    # the grasp pose is inside the arm reach disc and valid in both load cases
    c, r = res.task.reach_model.disc(d)
    g = tab.tcp[tab.phase == "grasp"][0]
    assert np.hypot(*(g - c)) <= r + 1e-9
    m = res.task.margins_obj()
    torso = res.task.torso_model()
    assert Workspace(torso, Load.upper_body(), margins=m).valid(g) and Workspace(torso, Load.lift(payload), margins=m).valid(g)
    # every phase's TCP samples stay in their load case's paper region (margins none: truth of the paper)
    for name, load in (("approach", Load.upper_body()), ("lift", Load.lift(payload))):
        ws = Workspace(torso, load, margins=Margins.none())
        assert ws.valid(tab.tcp[tab.phase == name]).all()
    _independent_check(res)
    assert res.check().ok
    # the torque belt is actually used: time-optimal retiming runs at the limit
    assert max(res.peak_tau_ratio) > 0.95


def test_heavy_payload_reports_infeasible_grasp_with_reason():
    res = solve_lift(LiftTask(object_distance_m=0.5, payload_kg=40.0))
    assert res.status is Status.GOAL_UNREACHABLE
    assert "tau2" in res.reason and "N m" in res.reason and "40 kg" in res.reason
    assert res.table is None


def test_infeasible_start_is_reported_with_constraint():
    # standing far forward-bent with 20 kg violates the tau2 belt
    res = solve_lift(LiftTask(payload_kg=20.0, stand_q_deg=(60.0, 30.0)))
    assert res.status is Status.START_INVALID
    assert "start is infeasible" in res.reason and "tau2" in res.reason


def test_seeded_runs_are_identical():
    a = solve_lift(LiftTask(payload_kg=10.0, seed=7))
    b = solve_lift(LiftTask(payload_kg=10.0, seed=7))
    assert a.ok and b.ok
    assert np.array_equal(a.table.q, b.table.q) and np.array_equal(a.table.t_s, b.table.t_s)


def test_azimuth_turns_q1_during_the_approach_and_stays():
    res = solve_lift(LiftTask(payload_kg=5.0, object_azimuth_deg=45.0))
    assert res.ok, res.reason
    q1 = res.table.q[:, 0]
    assert q1[0] == 0.0 and q1[-1] == pytest.approx(np.radians(45.0))
    assert np.allclose(q1[res.table.phase == "lift"], np.radians(45.0))
    _independent_check(res)


def test_out_of_range_azimuth_and_bad_task_fields():
    # q1 covers [-140, 200] deg: 210 deg (= -150 deg) is out of range, 250 deg (= -110 deg) is not
    assert solve_lift(LiftTask(object_azimuth_deg=210.0)).status is Status.GOAL_UNREACHABLE
    res = solve_lift(LiftTask(object_azimuth_deg=250.0, payload_kg=5.0))
    assert res.ok and res.table.q[-1, 0] == pytest.approx(np.radians(-110.0))
    from torso_planner.errors import InvalidInputError
    with pytest.raises(InvalidInputError, match="payload_kg"):
        LiftTask(payload_kg=float("nan"))
    with pytest.raises(InvalidInputError, match="choose one of"):
        LiftTask(planner="PRM")
    with pytest.raises(InvalidInputError, match="unknown field"):
        LiftTask.from_dict({"payload": 3})


def test_task_round_trips_through_dict():
    t = LiftTask(payload_kg=12.5, margins=Margins(0.1, 1, 1, 0.001, 4), seed=3)
    assert LiftTask.from_dict(t.to_dict()) == t


def test_verification_is_not_a_formality():
    """The same trajectory checked against a tighter limit must fail (the verifier can fail)."""
    res = solve_lift(LiftTask(payload_kg=10.0))
    tab = res.table
    torso = res.task.torso_model()
    sel = tab.phase == "lift"
    dyn = TorsoDynamics(torso, payload_kg=10.0)
    rep = verify(tab.t_s[sel], tab.q[sel, :3], tab.dq[sel, :3], tab.ddq[sel, :3], torso, dyn, ((-200, 200), (-200, 200)))
    assert not rep.ok and rep.violations[0].constraint in ("tau2", "tau3")


def test_acceleration_limit_is_respected_and_verified():
    fast = solve_lift(LiftTask(payload_kg=5.0))
    slow = solve_lift(LiftTask(payload_kg=5.0, accel_limit_rad_s2=2.0))
    assert fast.ok and slow.ok, slow.reason
    assert np.abs(slow.table.ddq[:, :3]).max() <= 2.0 * (1 + 1e-3)
    assert np.abs(fast.table.ddq[:, :3]).max() > 2.0          # the limit really binds
    assert slow.duration_s > fast.duration_s
    tab = slow.table
    sel = tab.phase == "lift"
    rep = verify(tab.t_s[sel], tab.q[sel, :3], tab.dq[sel, :3], tab.ddq[sel, :3], slow.task.torso_model(),
                 TorsoDynamics(slow.task.torso_model(), 5.0), slow.task.torso_model().tau_limits_nm,
                 accel_limits_rad_s2=(1.0, 1.0, 1.0))
    assert not rep.ok and rep.violations[0].constraint.startswith("qdd")
