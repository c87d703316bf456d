"""TOPP-RA retiming: the notes' worked example, dense torque/speed checks, infeasibility reasons,
grid convergence, the fast pass loop against toppra's own, and input validation."""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import toppra as ta
import toppra.algorithm as ta_algo
import toppra.constraint as ta_constraint

from torso_planner.errors import InvalidInputError
from torso_planner.model.torso import Torso
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.status import Status
from torso_planner.retime import RetimeResult, Trajectory, retime

D = math.radians
STAND = np.array([0.0, D(-10.0), D(20.0)])
GRASP = np.array([0.0, D(40.0), D(95.0)])


class NotesModel:
    """A test model (massive links, chest COM offset, 10 kg in the
    hand) with a q1 axis, S-projected with a plain per-sample rnea loop: an independent dynamics."""

    S = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 1], [0, -1, -1]])

    def __init__(self):
        m = pin.Model()
        rod = lambda mass, l: np.diag([mass * l * l / 12, mass * l * l / 12, 0.0])
        j1 = m.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "q1")
        j2 = m.addJoint(j1, pin.JointModelRY(), pin.SE3.Identity(), "q2")
        m.appendBodyToJoint(j2, pin.Inertia(6.0, np.array([0, 0, 0.15]), rod(6.0, 0.3)), pin.SE3.Identity())
        j3 = m.addJoint(j2, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0, 0, 0.3])), "q3")
        m.appendBodyToJoint(j3, pin.Inertia(4.0, np.array([0, 0, 0.15]), rod(4.0, 0.3)), pin.SE3.Identity())
        j4 = m.addJoint(j3, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0, 0, 0.3])), "q4")
        m.appendBodyToJoint(j4, pin.Inertia(48.0, np.array([0.06, 0, 0.25]), np.diag([1.2, 1.0, 0.6])), pin.SE3.Identity())
        m.appendBodyToJoint(j4, pin.Inertia(10.0, np.array([0.45, 0, 0.15]), np.zeros((3, 3))), pin.SE3.Identity())
        self.model, self.data = m, m.createData()

    def inverse_dynamics(self, q, qd, qdd):
        S = self.S
        return np.array([S.T @ pin.rnea(self.model, self.data, S @ a, S @ b, S @ c)
                         for a, b, c in zip(np.atleast_2d(q), np.atleast_2d(qd), np.atleast_2d(qdd))])

    def gravity(self, q):
        q = np.atleast_2d(q)
        return self.inverse_dynamics(q, np.zeros_like(q), np.zeros_like(q))


NOTES_WP = np.array([[0, 0, 0], [0, 0.25, -0.175], [0, 0.5, -0.35], [0, 0.25, -0.175], [0, 0, 0]], dtype=float)
NOTES_S = np.linspace(0.0, 1.0, 5)
NOTES_LIM = ((-140.0, 140.0), (-140.0, 140.0))


def lift_path(a, b, m=30):
    """(m, 3) waypoints from a to b with a smooth (cosine) progression."""
    w = 0.5 - 0.5 * np.cos(np.pi * np.linspace(0.0, 1.0, m))
    return a[None] + (b - a)[None] * w[:, None]


@pytest.fixture(scope="module")
def justin():
    return Torso.justin()


@pytest.fixture(scope="module")
def lifted(justin):
    """Approach (no payload) and lift back (5 kg) on the typical two-phase path, retimed at N = 200."""
    out = {}
    for name, payload, (a, b) in (("approach", 0.0, (STAND, GRASP)), ("lift", 5.0, (GRASP, STAND))):
        dyn = TorsoDynamics(justin, payload)
        wp = lift_path(a, b)
        res = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s)
        out[name] = (dyn, wp, res)
    return out


def test_notes_worked_example_durations_reproduce():
    model = NotesModel()
    kw = dict(s=NOTES_S, tau_backoff_nm=0.0, speed_backoff=1.0, gridpoints=200, grid_spacing="uniform")
    res = retime(NOTES_WP, model, NOTES_LIM, (1.0, 1.0, 1.0), **kw)
    assert res.status is Status.OK and res.reason == ""
    assert res.duration_s == pytest.approx(1.6189, abs=5e-4)
    res_a = retime(NOTES_WP, model, NOTES_LIM, (1.0, 1.0, 1.0), accel_limits_rad_s2=(2.0, 2.0, 2.0), **kw)
    assert res_a.duration_s == pytest.approx(2.096, abs=1e-3)
    # the q2 torque limit is active; without backoff the excess between gridpoints is the notes'
    # 0.010 N m at N = 200
    t, q, qd, qdd = res.trajectory.sample_uniform(5000.0)
    tau = model.inverse_dynamics(q, qd, qdd)
    assert 139.9 < np.abs(tau[:, 1]).max() <= 140.02
    _, _, qdd_a = res_a.trajectory.sample(np.linspace(0, res_a.duration_s, 4000))
    assert np.abs(qdd_a).max() <= 2.0 * 1.001


@pytest.mark.parametrize("phase", ["approach", "lift"])
def test_retimed_trajectory_respects_torque_and_speed_limits_densely(lifted, justin, phase):
    dyn, wp, res = lifted[phase]
    assert res.ok, res.reason
    traj = res.trajectory
    t, q, qd, qdd = traj.sample_uniform(20000.0)
    assert t[0] == 0.0 and t[-1] == traj.duration_s and np.diff(t).max() <= 1.0 / 20000.0 + 1e-12
    tau = dyn.inverse_dynamics(q, qd, qdd)
    (lo2, hi2), (lo3, hi3) = justin.tau_limits_nm
    assert tau[:, 1].min() >= lo2 - 0.01 and tau[:, 1].max() <= hi2 + 0.01
    assert tau[:, 2].min() >= lo3 - 0.01 and tau[:, 2].max() <= hi3 + 0.01
    assert (np.abs(qd) <= np.asarray(justin.speed_limits_rad_s) + 1e-3).all()
    # a torque or a speed limit is active somewhere (time optimal), i.e. the test is not vacuous
    peak_tau = max(np.abs(tau[:, 1]).max() / hi2, np.abs(tau[:, 2]).max() / hi3)
    peak_v = (np.abs(qd) / np.asarray(justin.speed_limits_rad_s)).max()
    assert max(peak_tau, peak_v) > 0.98
    # rest at both ends, on the waypoints
    q0, qd0, _ = traj.sample(0.0)
    q1, qd1, _ = traj.sample(traj.duration_s)
    assert np.allclose(q0, wp[0], atol=1e-12) and np.allclose(q1, wp[-1], atol=1e-12)
    assert np.abs(qd0).max() == 0.0 and np.abs(qd1).max() < 1e-12
    assert traj.sd[0] == 0.0 and traj.sd[-1] == 0.0


def test_sampling_clamps_time_and_preserves_shapes(lifted):
    traj = lifted["approach"][2].trajectory
    q, qd, qdd = traj.sample([-1.0, traj.duration_s + 1.0])
    qa, _, _ = traj.sample(0.0)
    qb, qdb, _ = traj.sample(traj.duration_s)
    assert q.shape == qd.shape == qdd.shape == (2, 3)
    assert np.array_equal(q[0], qa) and np.array_equal(q[1], qb) and np.array_equal(qd[1], qdb)
    assert traj.sample(0.3)[0].shape == (3,)
    with pytest.raises(InvalidInputError, match="t_s: contains NaN"):
        traj.sample([0.1, np.nan])
    with pytest.raises(InvalidInputError, match="rate_hz"):
        traj.sample_uniform(0.0)


def test_trajectory_equals_toppra_const_accel_parametrizer(lifted):
    traj = lifted["lift"][2].trajectory
    ref = ta.parametrizer.ParametrizeConstAccel(traj.path, traj.grid_s, traj.sd)
    assert ref.duration == pytest.approx(traj.duration_s, rel=1e-14)
    ts = np.linspace(0.0, traj.duration_s, 777)
    q, qd, qdd = traj.sample(ts)
    assert np.abs(q - ref(ts)).max() < 1e-12
    assert np.abs(qd - ref(ts, 1)).max() < 1e-9
    assert np.abs(qdd - ref(ts, 2)).max() < 1e-7


def test_fast_pass_loop_equals_toppra_and_its_torque_constraint(lifted, justin):
    dyn, wp, res = lifted["lift"]
    ref = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s, backend="toppra")
    fast = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s, backend="fast")
    assert np.array_equal(ref.trajectory.sd, fast.trajectory.sd)
    # the default compiled passes (our own stage solver) give the same law to rounding
    assert np.allclose(res.trajectory.sd, ref.trajectory.sd, rtol=0.0, atol=1e-9)
    assert res.duration_s == pytest.approx(ref.duration_s, rel=1e-11)
    # toppra's stock JointVelocityConstraint + JointTorqueConstraint (per-sample inv_dyn) agree
    path, grid = res.trajectory.path, res.trajectory.grid_s
    lim = np.array([[-1e9, 1e9], [-229.8, 229.8], [-229.8, 229.8]])
    cons = [ta_constraint.JointVelocityConstraint(np.asarray(justin.speed_limits_rad_s) * 0.995),
            ta_constraint.JointTorqueConstraint(lambda q, v, a: dyn.inverse_dynamics(q, v, a), lim, np.zeros(3),
                                                discretization_scheme=ta_constraint.DiscretizationType.Interpolation)]
    inst = ta_algo.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel", parametrizer="ParametrizeConstAccel")
    stock = inst.compute_trajectory(0.0, 0.0)
    assert stock.duration == pytest.approx(res.duration_s, rel=1e-6)


def test_duration_converges_with_the_grid(lifted, justin):
    for name in ("approach", "lift"):
        dyn, wp, res = lifted[name]
        fine = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s, gridpoints=800)
        assert fine.ok
        assert res.duration_s >= fine.duration_s * (1 - 1e-9)          # converges from above
        assert res.duration_s <= fine.duration_s * 1.02


def test_statically_infeasible_path_names_joint_torque_and_s_range():
    model = NotesModel()
    wp = NOTES_WP.copy()
    wp[2] = [0.0, 0.6, -0.4]                       # static tau2 = -143.1 N m at the turnaround
    res = retime(wp, model, NOTES_LIM, (1.0, 1.0, 1.0), s=NOTES_S)
    assert isinstance(res, RetimeResult) and res.status is Status.RETIME_INFEASIBLE
    assert res.trajectory is None and res.return_code == "static_precheck"
    assert "static tau2 = -143.1 N m below -139.8 N m" in res.reason
    lo, hi = (float(x) for x in res.reason.split("s in [")[1].rstrip("]").split(", "))
    assert 0.40 < lo < 0.5 < hi < 0.60 and lo <= res.failing_s <= hi


def test_lift_with_too_heavy_payload_is_infeasible_at_the_grasp_end(justin):
    dyn = TorsoDynamics(justin, 10.0)              # static tau2 at the grasp pose is about -245 N m
    res = retime(lift_path(GRASP, STAND), dyn, justin.tau_limits_nm, justin.speed_limits_rad_s)
    assert res.status is Status.RETIME_INFEASIBLE
    assert res.reason.startswith("static tau2 = -245.") and "at s in [0, " in res.reason


def test_toppra_failure_reports_return_code_and_grid_position():
    model = NotesModel()
    grid = np.linspace(0.0, 1.0, 201)
    peak = float(np.abs(model.gravity(ta.SplineInterpolator(NOTES_S, NOTES_WP)(grid))[:, 1]).max())
    lim = ((-peak, peak), (-140.0, 140.0))        # exactly at the static peak: passes the pre-check
    for backend in ("compiled", "fast", "toppra"):
        res = retime(NOTES_WP, model, lim, (1.0, 1.0, 1.0), s=NOTES_S, tau_backoff_nm=0.0, backend=backend,
                     grid_spacing="uniform")
        assert res.status is Status.RETIME_INFEASIBLE
        assert res.reason.startswith("TOPP-RA ErrUnknown") and "grid index 100 / 200 (s = 0.5)" in res.reason
        assert res.failing_s == 0.5


def test_bad_inputs_raise_clear_errors(justin):
    dyn = TorsoDynamics(justin)
    lim, v = justin.tau_limits_nm, justin.speed_limits_rad_s
    wp = lift_path(STAND, GRASP, 5)
    with pytest.raises(InvalidInputError, match=r"waypoints: expected shape \(M, 3\)"):
        retime(wp[:, :2], dyn, lim, v)
    with pytest.raises(InvalidInputError, match="rows 1 and 2 are identical"):
        retime(np.vstack([wp[:2], wp[1:]]), dyn, lim, v)
    with pytest.raises(InvalidInputError, match=r"s: must increase strictly, got s\[1\] = 0.1, s\[2\] = 0.1"):
        retime(wp, dyn, lim, v, s=[0, 0.1, 0.1, 0.5, 1.0])
    with pytest.raises(InvalidInputError, match="gridpoints"):
        retime(wp, dyn, lim, v, gridpoints=1)
    with pytest.raises(InvalidInputError, match="tau2 limits .* leave no room"):
        retime(wp, dyn, ((-0.1, 0.1), (-230, 230)), v)
    with pytest.raises(InvalidInputError, match="speed_limits_rad_s"):
        retime(wp, dyn, lim, (1.0, -1.0, 1.0))
    with pytest.raises(InvalidInputError, match="backend"):
        retime(wp, dyn, lim, v, backend="qpoases")
    res = retime(wp, dyn, lim, v)
    import dataclasses
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.status = Status.OK                     # frozen
    assert isinstance(res.trajectory, Trajectory)
    assert set(res.timings) == {"setup_s", "solve_s", "total_s"}


def test_cosine_grid_is_closer_to_time_optimal_than_uniform(lifted, justin):
    """Same gridpoint count: the cosine grid (dense at the rest-to-rest ends) loses less time."""
    dyn, wp, _ = lifted["lift"]
    ref = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s, gridpoints=3200,
                 grid_spacing="uniform").duration_s
    uni = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s, gridpoints=200,
                 grid_spacing="uniform").duration_s
    cos = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s, gridpoints=200).duration_s
    assert ref < cos < uni                           # discretization is conservative: both above the reference
    assert cos / ref - 1.0 < 0.8 * (uni / ref - 1.0)
    with pytest.raises(InvalidInputError, match="grid_spacing"):
        retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s, grid_spacing="chebyshev")


def test_max_slope_over_intervals_is_the_dense_maximum(lifted):
    """``SpeedConstraint(over_intervals=True)``'s |q'| bound: the exact maximum over each interval of a
    cubic spline (ends and the zeros of q''), checked against dense sampling of each interval."""
    from torso_planner.retime.constraints import max_abs_slope_over_intervals
    wp = np.array([[0.0, 0.0, 0.0], [0.3, 0.5, -0.2], [0.1, 0.2, 0.4], [0.5, -0.3, 0.1], [0.2, 0.1, 0.6]])
    path = ta.SplineInterpolator(np.array([0.0, 0.2, 0.45, 0.8, 1.0]), wp)
    grid = np.linspace(0.0, 1.0, 8)            # intervals that straddle knots and turning points of q'
    got = max_abs_slope_over_intervals(path, grid)
    for i in range(grid.size - 1):
        dense = np.abs(path(np.linspace(grid[i], grid[i + 1], 20001), 1)).max(axis=0)
        assert np.all(got[i] >= dense - 1e-12) and np.allclose(got[i], dense, rtol=0, atol=1e-6)
    # and somewhere the maximum is strictly inside an interval (the ends alone would miss it)
    ends = np.maximum(np.abs(path(grid[:-1], 1)), np.abs(path(grid[1:], 1)))
    assert (got - ends).max() > 1e-3


def test_refined_grid_keeps_limits_between_gridpoints_and_contains_the_knots(justin):
    """``refine_grid``: the knots of the path spline are gridpoints, the speed holds at every sample
    (not only at gridpoints) and the torque at 20 kHz stays inside the limits shrunk by half the backoff."""
    dyn = TorsoDynamics(justin, 5.0)
    rng = np.random.default_rng(3)
    wp = lift_path(GRASP, STAND, 25) + np.column_stack([np.zeros(25), 0.01 * rng.standard_normal((25, 2))])
    wp[0], wp[-1] = GRASP, STAND
    res = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s, refine_grid=True)
    assert res.ok, res.reason
    traj = res.trajectory
    assert np.isin(np.asarray(traj.path.cspl.x), traj.grid_s).all()
    assert res.gridpoints > 200 and "refine_passes" in res.timings
    t, q, qd, qdd = traj.sample_uniform(20000.0)
    tau = dyn.inverse_dynamics(q, qd, qdd)
    (lo2, hi2), (lo3, hi3) = justin.tau_limits_nm
    assert tau[:, 1].min() >= lo2 + 0.1 - 1e-6 and tau[:, 1].max() <= hi2 - 0.1 + 1e-6
    assert tau[:, 2].min() >= lo3 + 0.1 - 1e-6 and tau[:, 2].max() <= hi3 - 0.1 + 1e-6
    assert (np.abs(qd) <= np.asarray(justin.speed_limits_rad_s) * 0.995 + 1e-9).all()
    plain = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s)
    assert plain.ok and res.duration_s <= 1.03 * plain.duration_s


def test_kinked_knots_are_the_knots_where_the_third_derivative_jumps(justin):
    """``kink_knots``: a smooth cosine path gains no knot; a path with one corner gains the knots around
    the corner and only knots of the spline; each chosen knot's jump of q''' (measured here by finite
    differences of q'' on both sides, independent of the spline's coefficients) times the local
    spacing exceeds the ratio times max |q''|, and the plain grid is kept otherwise."""
    from torso_planner.retime.solve import kinked_knots

    dyn = TorsoDynamics(justin, 5.0)
    smooth = lift_path(GRASP, STAND, 30)
    res = retime(smooth, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s, kink_knots=0.1)
    plain = retime(smooth, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s)
    assert np.array_equal(res.trajectory.grid_s, plain.trajectory.grid_s) and res.duration_s == plain.duration_s
    corner = 0.5 * (GRASP + STAND) + np.array([0.0, D(-8.0), D(8.0)])
    wp = np.vstack([lift_path(GRASP, corner, 15), lift_path(corner, STAND, 15)[1:]])
    res = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s, kink_knots=0.1)
    assert res.ok, res.reason
    path, grid = res.trajectory.path, np.asarray(res.trajectory.grid_s)
    base = np.asarray(retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s).trajectory.grid_s)
    knots = np.asarray(path.cspl.x)[1:-1]
    added = np.setdiff1d(grid, base)
    assert added.size > 0 and np.isin(added, knots).all()
    chosen = kinked_knots(path, base, 0.1)
    assert np.isin(chosen, grid).all() and 0 < chosen.size < knots.size
    k_corner = knots[np.argmin(np.abs(knots - path.cspl.x[14]))]
    assert np.isin(k_corner, chosen)
    eps = 1e-6
    scale = max(np.abs(path(base, 2)).max(), (path(base, 1) ** 2).max())
    for k in chosen:
        jump = np.abs((path(k + eps, 2) - path(k, 2)) / eps - (path(k, 2) - path(k - eps, 2)) / eps).max()
        i = np.clip(np.searchsorted(base, k) - 1, 0, base.size - 2)
        assert jump * (base[i + 1] - base[i]) > 0.1 * scale * 0.99


def test_compiled_passes_give_the_seidel_loops_laws_on_real_phases():
    """The default backend (compiled passes, our own stage solver) against toppra's seidel solver
    (``backend="fast"``) on every TOPP-RA call of an empty-world lift, an in-bin lift and a 15 kg lift,
    and on refined grids: the same statuses, durations within 1e-10 relative, path speeds
    within 1e-8, and the same grids."""
    import torso_planner.tasks.phase as phase_module
    from torso_planner.tasks.lift import LiftTask, solve_lift

    calls = []
    orig = phase_module.retime

    def spy(*a, **k):
        calls.append((a, k))
        return orig(*a, **k)

    mp = pytest.MonkeyPatch()
    mp.setattr(phase_module, "retime", spy)
    try:
        for kw in ({}, {"scene": "in-bin"}, {"payload_kg": 15.0, "object_distance_m": 0.4}):
            assert solve_lift(LiftTask(**kw)).ok
    finally:
        mp.undo()
    assert len(calls) >= 10
    calls += [(a, dict(k, refine_grid=True)) for a, k in calls[:3]]          # refined grids too
    for a, k in calls:
        ref = retime(*a, **dict(k, backend="fast"))
        got = retime(*a, **dict(k, backend="compiled"))
        assert got.status is ref.status
        if ref.ok:
            assert np.array_equal(got.trajectory.grid_s, ref.trajectory.grid_s)
            assert got.duration_s == pytest.approx(ref.duration_s, rel=1e-10)
            assert np.abs(np.asarray(got.trajectory.sd) - np.asarray(ref.trajectory.sd)).max() < 1e-8


def test_refined_grid_without_a_backoff_splits_cleanly(justin):
    """``refine_grid`` with ``tau_backoff_nm=0``: intervals whose inside torque comes within the
    refinement's target of the limits are split in two (the rise estimate is clipped at 0), with no
    invalid-value warning (a NaN split count, cast to an integer, used to drop the split); the law
    keeps the limits at 20 kHz."""
    import warnings

    rng = np.random.default_rng(3)
    wp = lift_path(GRASP, STAND, 25) + np.column_stack([np.zeros(25), 0.01 * rng.standard_normal((25, 2))])
    wp[0], wp[-1] = GRASP, STAND
    dyn = TorsoDynamics(justin, 5.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        res = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s, refine_grid=True, tau_backoff_nm=0.0)
    assert res.ok, res.reason
    t, q, qd, qdd = res.trajectory.sample_uniform(20000.0)
    tau = dyn.inverse_dynamics(q, qd, qdd)
    (lo2, hi2), (lo3, hi3) = justin.tau_limits_nm
    assert tau[:, 1].min() >= lo2 - 0.02 and tau[:, 1].max() <= hi2 + 0.02
    assert tau[:, 2].min() >= lo3 - 0.02 and tau[:, 2].max() <= hi3 + 0.02


def test_compiled_passes_equal_the_seidel_loop_on_random_paths(justin):
    """The compiled passes against toppra's seidel loop on 60 random paths: random ends, noise on q2, q3
    (smooth to kinked), one model or a payload interval, asymmetric limits, backoffs 0-1 N m, 50-400
    intervals, refined grids and acceleration limits among them: the same statuses and reasons, and
    durations within 1e-10 relative."""
    rng = np.random.default_rng(11)
    seen = {"ok": 0, "failed": 0}
    for _ in range(60):
        m = int(rng.integers(2, 40))
        a, b = (np.array([rng.uniform(-1, 1), D(rng.uniform(-20, 60)), D(rng.uniform(10, 120))]) for _ in range(2))
        wp = lift_path(a, b, m)
        noise = D(float(rng.choice([0.0, 0.5, 3.0])))
        wp[1:-1, 1:] += rng.normal(0.0, noise, (m - 2, 2)) if m > 2 else 0.0
        pay = float(rng.choice([0.0, 10.0, 30.0]))
        dyn = [TorsoDynamics(justin, pay), TorsoDynamics(justin, pay + 2.0)] if rng.random() < 0.5 else \
            TorsoDynamics(justin, pay)
        lim = ((-230.0, 230.0), (-230.0, 230.0)) if rng.random() < 0.7 else \
            ((-float(rng.uniform(80, 230)), 230.0), (-230.0, float(rng.uniform(80, 230))))
        kw = dict(tau_backoff_nm=float(rng.choice([0.0, 0.2, 1.0])), refine_grid=bool(rng.random() < 0.2),
                  gridpoints=int(rng.choice([50, 200, 400])))
        if rng.random() < 0.2:
            kw["accel_limits_rad_s2"] = (5.0, 5.0, 5.0)
        ref = retime(wp, dyn, lim, justin.speed_limits_rad_s, backend="fast", **kw)
        got = retime(wp, dyn, lim, justin.speed_limits_rad_s, backend="compiled", **kw)
        assert got.status is ref.status and got.reason == ref.reason
        if ref.ok:
            assert got.duration_s == pytest.approx(ref.duration_s, rel=1e-10)
        seen["ok" if ref.ok else "failed"] += 1
    assert seen["ok"] >= 15 and seen["failed"] >= 5


def test_compiled_passes_on_a_nearly_flat_stage_and_on_broken_rows(justin):
    """Edge cases of the compiled stage solver: (1) waypoints 1e-9 rad apart make a stage whose rows are
    almost parallel; it stays feasible, as in toppra's solver (a fixed cut-off on the rows' angle made it
    infeasible); (2) a NaN in one stage's rows, or (3) a row without variables that cannot hold
    (0 <= -1), makes that stage's controllable set NaN, as the seidel loop fails there, instead of
    dropping the row."""
    from torso_planner.retime import compiled_passes
    from torso_planner.retime.constraints import BatchedTorqueConstraint, SpeedConstraint
    from torso_planner.retime.passes import stage_rows

    dyn = TorsoDynamics(justin, 5.0)
    mid = 0.5 * (GRASP + STAND)
    wp = np.vstack([lift_path(GRASP, mid, 10), mid[None] + 1e-9 * np.arange(1, 6)[:, None], lift_path(mid, STAND, 10)])
    ref = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s, backend="fast")
    got = retime(wp, dyn, justin.tau_limits_nm, justin.speed_limits_rad_s)
    assert ref.ok and got.ok and got.duration_s == pytest.approx(ref.duration_s, rel=1e-9)

    res = retime(lift_path(GRASP, STAND, 30), dyn, justin.tau_limits_nm, justin.speed_limits_rad_s)
    path, grid = res.trajectory.path, np.asarray(res.trajectory.grid_s)
    lim = np.asarray(justin.tau_limits_nm, dtype=float) + np.array([[0.2, -0.2]])
    cons = [SpeedConstraint(np.asarray(justin.speed_limits_rad_s) * 0.995), BatchedTorqueConstraint(dyn, lim)]
    au, ax, rhs, xlo, xhi, ulo, uhi = stage_rows(cons, path, grid)
    ds = np.diff(grid)
    clean = compiled_passes.controllable_sets(au, ax, rhs, xlo, xhi, ulo, uhi, ds, 0.0)
    assert np.isfinite(clean).all()
    for which in ("nan", "impossible"):
        a2, b2, r2 = au.copy(), ax.copy(), rhs.copy()
        if which == "nan":
            r2[100, 0] = np.nan
        else:
            a2[100, 0], b2[100, 0], r2[100, 0] = 0.0, 0.0, -1.0
        K = compiled_passes.controllable_sets(a2, b2, r2, xlo, xhi, ulo, uhi, ds, 0.0)
        assert np.isnan(K[100]).all() and np.array_equal(K[101:], clean[101:]), which
