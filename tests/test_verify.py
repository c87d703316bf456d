"""Dense verification: a retimed trajectory passes; tampered copies fail, naming the constraint and the amount."""
from __future__ import annotations

import math

import numpy as np
import pytest

from torso_planner.errors import InvalidInputError
from torso_planner.model.torso import Torso
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.retime import retime
from torso_planner.verify.report import VerifyReport, Violation
from torso_planner.verify.verify import verify, verify_trajectory

D = math.radians
STAND = np.array([0.0, D(-10.0), D(20.0)])
GRASP = np.array([0.0, D(40.0), D(95.0)])


@pytest.fixture(scope="module")
def case():
    torso = Torso.justin()
    dyn = TorsoDynamics(torso, 5.0)
    w = 0.5 - 0.5 * np.cos(np.pi * np.linspace(0.0, 1.0, 30))
    wp = GRASP[None] + (STAND - GRASP)[None] * w[:, None]
    wp[:, 0] = D(30.0) * w                       # q1 turns too
    res = retime(wp, dyn, torso.tau_limits_nm, torso.speed_limits_rad_s)
    assert res.ok, res.reason
    t, q, qd, qdd = res.trajectory.sample_uniform(1000.0)
    return torso, dyn, res.trajectory, t, q, qd, qdd


def test_retimed_trajectory_passes(case):
    torso, dyn, traj, *_ = case
    rep = verify_trajectory(traj, torso, dyn, torso.tau_limits_nm, rate_hz=1000.0)
    assert isinstance(rep, VerifyReport) and rep.ok, rep.summary()
    assert rep.violations == () and rep.total_violations == 0 and rep.by_constraint == {}
    assert rep.n_samples >= traj.duration_s * 1000.0 + 1
    # never past a limit (beyond the tolerances), and time-optimal: some limit is active
    assert rep.max_tau_ratio <= 1.0 + 0.01 / 230.0 and rep.max_speed_ratio <= 1.0 + 1e-3
    assert rep.max_tau_ratio > 0.9 or rep.max_speed_ratio > 0.98
    assert rep.elapsed_s >= 0.0 and rep.summary().startswith("OK")


@pytest.mark.parametrize("joint", [2, 3])
def test_lowered_torque_limit_fails_with_the_right_amount(case, joint):
    torso, dyn, _, t, q, qd, qdd = case
    tau = dyn.inverse_dynamics(q, qd, qdd)[:, joint - 1]        # independent recomputation
    k = int(np.argmax(np.abs(tau)))
    peak = float(tau[k])
    lim = [list(p) for p in torso.tau_limits_nm]
    side = 0 if peak < 0 else 1
    lim[joint - 2][side] = peak - 3.0 * np.sign(peak)         # 3 N m inside the peak
    rep = verify(t, q, qd, qdd, torso, dyn, lim)
    assert not rep.ok
    name = f"tau{joint}"
    assert name in rep.by_constraint and set(rep.by_constraint) == {name}
    count, worst = rep.by_constraint[name]
    assert worst == pytest.approx(3.0, abs=1e-9)
    lo, hi = lim[joint - 2]
    assert count == int(((lo - tau > 0.01) | (tau - hi > 0.01)).sum()) == rep.total_violations
    v = rep.violations[0]
    assert isinstance(v, Violation) and v.constraint == name and v.amount > 0.01
    assert "below" in v.message if peak < 0 else "above" in v.message
    assert len(rep.violations) == min(5, count)
    assert [x.time_s for x in rep.violations] == sorted(x.time_s for x in rep.violations)
    assert rep.max_tau_ratio == pytest.approx(abs(peak) / (abs(peak) - 3.0), rel=1e-12)


def test_q2_past_90_deg_is_reported(case):
    torso, dyn, _, t, q, qd, qdd = case
    bad = q.copy()
    i = len(t) // 2
    bad[i, 1] = D(91.0)
    bad[i, 2] = D(20.0)                         # q2 + q3 = 111 deg: only q2 breaks Table I
    rep = verify(t, bad, qd, qdd, torso, dyn, ((-1e4, 1e4), (-1e4, 1e4)))
    assert not rep.ok
    assert set(rep.by_constraint) == {"q2"}
    v = rep.violations[0]
    assert v.time_s == t[i] and v.amount == pytest.approx(D(1.0), abs=1e-12)
    assert "q2 = 1.58825 rad above the limit 1.5708 rad" in v.message


def test_q4_coupling_mismatch_is_reported(case):
    torso, dyn, _, t, q, qd, qdd = case
    q4 = -(q[:, 1] + q[:, 2])
    assert verify(t, q, qd, qdd, torso, dyn, torso.tau_limits_nm, coupling_q4=q4).ok
    q4b = q4.copy()
    q4b[7] += 1e-6
    rep = verify(t, q, qd, qdd, torso, dyn, torso.tau_limits_nm, coupling_q4=q4b)
    assert set(rep.by_constraint) == {"q4_coupling"} and rep.total_violations == 1
    assert rep.violations[0].time_s == t[7] and rep.violations[0].amount == pytest.approx(1e-6, rel=1e-6)


def test_speed_violation_is_reported(case):
    torso, dyn, _, t, q, qd, qdd = case
    rep = verify(t, q, 1.2 * qd, qdd, torso, dyn, ((-1e4, 1e4), (-1e4, 1e4)))
    peak = (1.2 * np.abs(qd) - np.asarray(torso.speed_limits_rad_s)).max(axis=0)
    assert not rep.ok and rep.max_speed_ratio > 1.1
    for j in range(3):
        if peak[j] > 1e-3:
            assert rep.by_constraint[f"qd{j + 1}"][1] == pytest.approx(peak[j], rel=1e-12)


def test_joint_range_checks_agree_with_within_joint_limits():
    torso = Torso.justin()
    dyn = TorsoDynamics(torso)
    rng = np.random.default_rng(11)
    n = 4000
    q = np.column_stack([np.zeros(n), rng.uniform(D(-110), D(110), n), rng.uniform(D(-20), D(160), n)])
    z = np.zeros_like(q)
    t = np.arange(n) * 1e-3
    rep = verify(t, q, z, z, torso, dyn, ((-1e5, 1e5), (-1e5, 1e5)), max_per_constraint=n)
    flagged = np.zeros(n, bool)
    for v in rep.violations:
        flagged[int(round(v.time_s * 1e3))] = True
    assert np.array_equal(flagged, ~torso.within_joint_limits(q[:, 1:]))
    assert flagged.any() and (~flagged).any()


def test_tau_ratio_uses_the_limit_on_the_side_of_the_sign():
    torso = Torso.justin()
    dyn = TorsoDynamics(torso)
    q = np.array([[0.0, D(30), D(60)], [0.0, D(-30), D(100)]])
    z = np.zeros_like(q)
    tau = dyn.gravity(q)[:, 1:]
    lim = ((-300.0, 100.0), (-250.0, 50.0))
    rep = verify([0.0, 1.0], q, z, z, torso, dyn, lim)
    exp = []
    for j in range(2):
        r = [x / lim[j][1] if x > 0 else x / lim[j][0] for x in tau[:, j]]
        exp.append(max(r))
    assert rep.tau_ratios == pytest.approx(tuple(exp), rel=1e-12)
    assert rep.max_tau_ratio == pytest.approx(max(exp), rel=1e-12)


def test_bad_inputs_raise_clear_errors(case):
    torso, dyn, _, t, q, qd, qdd = case
    lim = torso.tau_limits_nm
    t2 = t.copy()
    t2[5] = t2[4]
    with pytest.raises(InvalidInputError, match=r"t_s: must increase strictly, got t\[4\]"):
        verify(t2, q, qd, qdd, torso, dyn, lim)
    with pytest.raises(InvalidInputError, match=r"qd: expected shape \(\d+, 3\)"):
        verify(t, q, qd[:-1], qdd, torso, dyn, lim)
    bad = qdd.copy()
    bad[3, 2] = np.nan
    with pytest.raises(InvalidInputError, match="qdd: contains NaN or inf .first at sample 3"):
        verify(t, q, qd, bad, torso, dyn, lim)
    with pytest.raises(InvalidInputError, match="tau_limits_nm"):
        verify(t, q, qd, qdd, torso, dyn, ((230, -230), (-230, 230)))
    with pytest.raises(InvalidInputError, match="coupling_q4"):
        verify(t, q, qd, qdd, torso, dyn, lim, coupling_q4=np.zeros(3))
