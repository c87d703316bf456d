"""Slow scene phases retimed again (``planner.corner_split``): a sparser spline along the same edges, or
a split at the sharp corners, each piece rest to rest with its own torque-rate window
(``planner.retime.trajectory.PiecewiseTrajectory``)."""
import math

import numpy as np
import pytest

from feasibility import Torso
from feasibility.errors import InvalidInputError
from planner import models
from planner.corner_split import (MIN_TURN_DEG, SPARSE_GATE_WINDOW_S, SPARSE_SPACINGS_M, retime_split_phase,
                                  split_candidates)
from planner.lift import LiftTask, solve_lift
from planner.phase import retime_phase
from planner.retime import retime
from planner.retime.smooth import SmoothedTrajectory
from planner.retime.trajectory import PiecewiseTrajectory
from planner.scene_joint_path import certify_phase_spline, corner_turns_rad, scene_joint_path
from planner.scene_plan import DEFAULT_MARGIN_M
from planner.status import Status
from planner.verify import verify


@pytest.fixture(scope="module")
def under_table():
    return solve_lift(LiftTask(scene="under-table"))


def _phase(result, name):
    return next(p for p in result.phases if p.name == name), next(p for p in result.scene_plan.phases if p.name == name)


def _ends(task):
    torso = task.torso_model()
    rob = task.robustness()
    return torso, rob, tuple(models.dynamics(torso, m) for m in rob.payload_ends_kg)


def _lift_ws(task):
    torso = task.torso_model()
    return models.workspace(torso, task.load_cases()[1], torso.tau_limits_nm, task.margins_obj())


def test_under_table_lift_is_not_slowed_by_its_corners(under_table):
    """Before, the lift's one smoothing window grew to 7.9 s (9.86 s for a path whose unlimited robust
    TOPP-RA law takes 1.89 s). Any law meeting the same limits along the unsplit path takes at least
    that TOPP-RA time (up to the grid's ~1 %); a split stops at corners, a sparser spline rounds
    them (measured 1.98 s; the split alone 2.62 s = 1.39 x): the bound 1.5 x leaves that room and
    fails for one window (5.2 x)."""
    r = under_table
    assert r.ok, r.reason
    ph, sp = _phase(r, "lift")
    torso, rob, ends = _ends(r.task)
    unlimited = retime(sp.joint_path.q, ends, torso.tau_limits_nm, torso.speed_limits_rad_s, s=sp.joint_path.s,
                       gridpoints=r.task.gridpoints, tau_shift_nm=rob.shift_fn(torso))
    assert unlimited.ok
    assert ph.duration_s <= 1.5 * unlimited.duration_s, (ph.duration_s, unlimited.duration_s)
    rt = ph.retime_timings
    assert max(rt.get("piece_windows_s", [rt["window_s"]])) < 0.5          # before: one window of 7.9 s
    # the unsplit phase could not win: left unverified, its lower bound (TOPP-RA law + window so far)
    # already longer than the chosen
    assert rt["unsplit_duration_s"] is None and "not verified" in rt["unsplit_reason"]
    assert rt["unsplit_min_duration_s"] > ph.duration_s


@pytest.fixture(scope="module")
def forced_split(under_table):
    """The under-table lift split at its corners (the sparse variants disabled)."""
    r = under_table
    ph, sp = _phase(r, "lift")
    torso, rob, ends = _ends(r.task)
    out = retime_split_phase("lift", sp.path, sp.joint_path, sp.clearance, DEFAULT_MARGIN_M, ends, torso,
                             torso.tau_limits_nm, r.task, r.task.payload_kg, rob, ws=_lift_ws(r.task),
                             sparse_spacings_m=())
    return r, out, sp


def test_split_phase_keeps_every_guarantee(forced_split):
    r, ph, sp = forced_split
    assert ph.status is Status.OK, ph.reason
    traj = ph.trajectory
    assert isinstance(traj, PiecewiseTrajectory) and len(traj.pieces) == ph.retime_timings["pieces"] >= 2
    assert max(ph.retime_timings["piece_windows_s"]) < 0.5 and ph.duration_s < 3.0     # measured 2.62 s
    torso, rob, ends = _ends(r.task)
    # junctions: at a vertex of the certified path (through the unique IK), at rest, zero acceleration,
    # the same pose from both sides
    for t0, k in zip(traj.start_times_s[1:], ph.retime_timings["split_at"]):
        left = [p for p, s in zip(traj.pieces, traj.start_times_s) if s < t0][-1]
        ql, qdl, qddl = left.sample(left.duration_s)
        qr, qdr, qddr = traj.sample(t0)
        assert np.allclose(ql, qr, atol=1e-9)
        assert np.abs(np.r_[qdl, qddl, qdr, qddr]).max() < 1e-9
        vx = sp.path[k]
        q23, ok = torso.ik(vx[None, 1:])
        assert ok[0] and np.allclose(qr, [vx[0], *q23[0]], atol=1e-9)
    # independent dense Pinocchio check of the whole phase (every payload end, robust shift), 5 kHz
    t = np.linspace(0.0, traj.duration_s, int(traj.duration_s * 5000) + 1)
    q, qd, qdd = traj.sample(t)
    rep = verify(t, q, qd, qdd, torso, ends, torso.tau_limits_nm, tau_shift_nm=rob.shift_nm(torso, q[:, 1:3]))
    assert rep.ok, rep.summary()
    # torque rate across the whole phase, junctions included (finite differences at 5 kHz)
    limit = r.task.torque_rate_nm_s
    for d in ends:
        tau = d.inverse_dynamics(q, qd, qdd)[:, 1:3]
        rate = np.abs(np.diff(tau, axis=0)) / np.diff(t)[:, None]
        assert rate.max() <= limit * 1.001, rate.max()
    # the pieces' splines keep the edges' full margin (numpy reference backend, dense)
    clr = sp.clearance.clearance(q, backend="numpy")
    assert clr.min() >= DEFAULT_MARGIN_M - 1e-9, clr.min()
    # the reported verification is the pieces' joined: every piece passed, between samples too
    assert ph.verify.ok and ph.verify.between is not None
    assert max(ph.verify.between.peak_rate_bound_nm_s) <= limit * 1.001


def test_a_split_phase_in_a_shipped_task_exports_and_checks():
    """Some shipped task splits a phase (the lifts beside the mobile base: the unsplit spline fails the
    static torque pre-check near the grasp); its file passes ``torso check`` and the collision re-check."""
    split = []
    for scene, place in (("mobile-base", None), ("place-shelf", "on-shelf"), ("place-table", "on-table")):
        r = solve_lift(LiftTask(scene=scene, place=place))
        split = [p for p in r.phases if isinstance(p.trajectory, PiecewiseTrajectory)]
        if split:
            break
    assert split, "no shipped task split a phase"
    assert r.ok, r.reason
    assert r.check().ok and r.collision.ok and r.collision.min_clearance_m >= DEFAULT_MARGIN_M


def test_smooth_phases_are_returned_as_they_are(under_table):
    r = under_table
    ph, sp = _phase(r, "approach")               # straight: window 0.12 s < SPARSE_GATE_WINDOW_S
    assert "split_search_s" not in ph.retime_timings and ph.retime_timings["window_s"] < SPARSE_GATE_WINDOW_S
    torso = r.task.torso_model()
    ws_a = models.workspace(torso, r.task.load_cases()[0], torso.tau_limits_nm, r.task.margins_obj())
    again = retime_phase("approach", sp.joint_path, models.dynamics(torso, 0.0), torso, torso.tau_limits_nm, r.task,
                         0.0, r.task.robustness(0.0), ws=ws_a)
    assert again.duration_s == ph.duration_s
    assert isinstance(ph.trajectory, SmoothedTrajectory)


def test_the_in_bin_lift_takes_the_sparse_spline():
    """OMPL's smoothed in-bin path (15 kinks of 0.2-2 deg): the spline through 1 cm waypoints needs a
    0.81 s window (2.50 s); through waypoints every 5 cm it keeps a straight phase's 0.12 s."""
    r = solve_lift(LiftTask(scene="in-bin"))
    assert r.ok, r.reason
    ph, sp = _phase(r, "lift")
    rt = ph.retime_timings
    assert rt["sparse_spacing_m"] in SPARSE_SPACINGS_M and rt["window_s"] < 0.3
    # the planned spline needs no dense verification: its lower bound already loses
    assert rt["unsplit_duration_s"] is None and "not verified" in rt["unsplit_reason"]
    assert ph.duration_s < rt["unsplit_min_duration_s"]
    # the oracle: every option retimed and verified in full (what the search did before it was lazy)
    torso, rob, ends = _ends(r.task)
    ws = _lift_ws(r.task)
    whole = retime_phase("lift", sp.joint_path, ends, torso, torso.tau_limits_nm, r.task, r.task.payload_kg, rob, ws=ws)
    assert whole.status is Status.OK and rt["unsplit_min_duration_s"] <= whole.duration_s
    assert ph.duration_s < 0.8 * whole.duration_s                    # measured 1.80 s against 2.50 s
    options = [whole.duration_s]
    for sp_m in SPARSE_SPACINGS_M:
        jp = scene_joint_path(torso, sp.path, spacing_m=sp_m)
        assert certify_phase_spline(sp.clearance, jp, DEFAULT_MARGIN_M).valid
        alt = retime_phase("lift", jp, ends, torso, torso.tau_limits_nm, r.task, r.task.payload_kg, rob, ws=ws)
        options.append(alt.duration_s if alt.status is Status.OK else math.inf)
        if sp_m == rt["sparse_spacing_m"]:
            assert alt.duration_s == ph.duration_s and alt.verify.ok and alt.verify.between is not None
            tt = np.linspace(0.0, ph.duration_s, 501)
            assert all(np.array_equal(a, b) for a, b in zip(alt.trajectory.sample(tt), ph.trajectory.sample(tt)))
    assert ph.duration_s == min(options)
    assert ph.verify.ok and ph.verify.between is not None and ph.verify.between.ok
    t, q, _, _ = ph.trajectory.sample_uniform(2000.0)
    assert sp.clearance.clearance(q, backend="numpy").min() >= DEFAULT_MARGIN_M - 1e-9
    assert r.check().ok and r.collision.ok


def test_corner_turns():
    torso = Torso.justin()
    R = torso.l2_m + torso.l3_m
    path = np.array([[0.0, 0.5, 0.2], [0.0, 0.6, 0.2], [0.0, 0.6, 0.3], [0.0, 0.6, 0.4], [0.1 / R, 0.6, 0.4]])
    turns = corner_turns_rad(torso, path)
    # right angle, straight on, right angle in the (R q1, x, z) metric (a q1 move of 0.1/R rad = 0.1 m)
    assert np.allclose(turns, [math.pi / 2, 0.0, math.pi / 2])
    assert split_candidates(torso, path) == [1, 3]
    assert split_candidates(torso, path, max_candidates=1) in ([1], [3])
    assert corner_turns_rad(torso, path[:2]).shape == (0,)
    bent = np.array([[0.0, 0.5, 0.2], [0.0, 0.6, 0.2], [0.0, 0.7, 0.2 + 0.1 * math.tan(math.radians(MIN_TURN_DEG / 2))]])
    assert split_candidates(torso, bent) == []


def test_piecewise_trajectory_samples_its_pieces(forced_split):
    traj = forced_split[1].trajectory
    t = np.linspace(0.0, traj.duration_s, 777)
    q, qd, qdd = traj.sample(t)
    starts = traj.start_times_s
    for k, p in enumerate(traj.pieces):
        hi = starts[k + 1] if k + 1 < len(starts) else np.inf
        sel = (t >= starts[k]) & (t < hi)
        qq, vv, aa = p.sample(t[sel] - starts[k])
        assert np.array_equal(q[sel], qq) and np.array_equal(qd[sel], vv) and np.array_equal(qdd[sel], aa)
    assert math.isclose(traj.duration_s, sum(p.duration_s for p in traj.pieces))
    tu, qu, _, _ = traj.sample_uniform(1000.0)
    assert tu[0] == 0.0 and tu[-1] == traj.duration_s and np.diff(tu).max() <= 1e-3 + 1e-12
    d = traj.sample_derivatives(t)
    assert len(d) == 5 and np.allclose(d[0], q)
    with pytest.raises(InvalidInputError, match="pieces"):
        PiecewiseTrajectory(())
    with pytest.raises(InvalidInputError, match="NaN"):
        traj.sample([0.0, math.nan])


def test_window_cap_gives_up_with_a_reason(under_table):
    r = under_table
    _, sp = _phase(r, "lift")
    torso, rob, ends = _ends(r.task)
    capped = retime_phase("lift", sp.joint_path, ends, torso, torso.tau_limits_nm, r.task, r.task.payload_kg, rob,
                          max_window_s=1.0)
    assert capped.status is Status.RETIME_INFEASIBLE and "window" in capped.reason and "1.000 s" in capped.reason
    # no clearance: the whole phase as planned (one window: slow)
    whole = retime_split_phase("lift", sp.path, sp.joint_path, None, DEFAULT_MARGIN_M, ends, torso, torso.tau_limits_nm,
                               r.task, r.task.payload_kg, rob)
    assert whole.status is Status.OK and whole.duration_s > 5.0 and isinstance(whole.trajectory, SmoothedTrajectory)
