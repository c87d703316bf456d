"""The near time-optimal torque-rate limited retiming (``torso_planner.retime.rate_lp``, the default method):
shorter than the smoothed law, and every limit re-checked here with fresh Pinocchio models at 1 kHz."""
import numpy as np
import pytest

from torso_planner.errors import InvalidInputError
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.retime import retime
from torso_planner.retime.rate_lp import LP_WINDOW_S, rate_limited_law
from torso_planner.retime.smooth import SmoothedTrajectory
from torso_planner.tasks.lift import LiftTask, solve_lift

RATE = 2000.0


@pytest.fixture(scope="module")
def lifts():
    return {m: solve_lift(LiftTask(object_distance_m=0.4, payload_kg=15.0, retime_method=m))
            for m in ("optimal", "smooth")}


def _check_phase(ph, task, torso):
    """Brute force: torques of fresh models across the payload interval, shrunk limits, the rate, speeds."""
    rob = task.robustness(ph.payload_kg)
    t, q, qd, qdd = ph.trajectory.sample_uniform(1000.0)
    shift = rob.headroom_nm + rob.force_margin_n * np.column_stack(
        [np.linalg.norm(torso.fk(q[:, 1:3]), axis=1), np.full(len(t), torso.l3_m)])
    (lo2, hi2), (lo3, hi3) = torso.tau_limits_nm
    lo, hi = np.array([lo2, lo3]), np.array([hi2, hi3])
    for m in np.linspace(rob.payload_lo_kg, rob.payload_hi_kg, 5):
        tau = TorsoDynamics(torso, payload_kg=float(m)).inverse_dynamics(q, qd, qdd)[:, 1:3]
        assert (tau + shift <= hi + 0.01).all() and (tau - shift >= lo - 0.01).all()
        rate = np.abs(np.diff(tau, axis=0)) / np.diff(t)[:, None]
        assert rate.max() <= RATE * 1.001
    assert (np.abs(qd) <= np.asarray(torso.speed_limits_rad_s) + 1e-3).all()
    assert np.allclose(qd[[0, -1]], 0.0) and np.allclose(qdd[[0, -1]], 0.0, atol=1e-9)   # rest, zero acceleration


def test_default_lift_is_near_optimal_and_keeps_every_limit(lifts):
    opt, smooth = lifts["optimal"], lifts["smooth"]
    assert opt.ok and smooth.ok
    torso = opt.task.torso_model()
    for name in ("approach", "lift"):
        po = next(p for p in opt.phases if p.name == name)
        ps = next(p for p in smooth.phases if p.name == name)
        assert po.retime_timings["method"] == "optimal" and ps.retime_timings["method"] == "smooth"
        assert isinstance(po.trajectory, SmoothedTrajectory) and po.trajectory.window_s == LP_WINDOW_S
        assert po.verify.ok and po.verify.between is not None
        # the smoothed law pays its window (~0.12 s) per phase; the near-optimal one 10 ms plus the LP's ramps
        assert po.duration_s < ps.duration_s - 0.08
        _check_phase(po, opt.task, torso)


def test_law_is_the_short_average_of_a_base_law_on_toppra_grid(lifts):
    task = lifts["optimal"].task
    torso = task.torso_model()
    ph = next(p for p in lifts["optimal"].phases if p.name == "lift")
    rob = task.robustness(ph.payload_kg)
    models = [TorsoDynamics(torso, payload_kg=m) for m in rob.payload_ends_kg]
    rt = retime(ph.joint_path.q, models, torso.tau_limits_nm, torso.speed_limits_rad_s, s=ph.joint_path.s,
                tau_shift_nm=rob.shift_fn(torso), tau_backoff_nm=0.22)
    lim = np.asarray(torso.tau_limits_nm, dtype=float) + np.array([0.22, -0.22])
    law = rate_limited_law(rt.trajectory, models, lim, RATE, np.asarray(torso.speed_limits_rad_s) * 0.995,
                           shift_fn=rob.shift_fn(torso))
    assert law.ok and 1 <= law.programs <= 6
    assert np.array_equal(law.base.grid_s, rt.trajectory.grid_s)
    assert law.trajectory.duration_s == pytest.approx(law.base.duration_s + LP_WINDOW_S)
    # slower than TOPP-RA's unlimited law (it is its restriction), faster than it plus the smoothing window
    assert rt.trajectory.duration_s < law.base.duration_s < rt.trajectory.duration_s + 0.1
    # a lower rate bound gives a longer law
    slow = rate_limited_law(rt.trajectory, models, lim, RATE / 4, np.asarray(torso.speed_limits_rad_s) * 0.995,
                            shift_fn=rob.shift_fn(torso))
    assert slow.ok and slow.trajectory.duration_s > law.trajectory.duration_s + 0.05


def test_scene_phase_is_retimed_near_optimally_along_the_chosen_path():
    """Among a scene's solids the corner search (gated by the smoothing window) picks the path with the
    smoothed method; that path is then retimed near-optimally and the shorter law kept, verified."""
    smooth = solve_lift(LiftTask(scene="in-bin", retime_method="smooth"))
    r = solve_lift(LiftTask(scene="in-bin"))
    assert r.ok and smooth.ok
    lift, lift_s = (next(p for p in x.phases if p.name == "lift") for x in (r, smooth))
    assert lift.retime_timings["method"] == "optimal" and lift.verify.ok and lift.verify.between is not None
    assert lift.retime_timings["smooth_duration_s"] == pytest.approx(lift_s.duration_s)
    assert lift.duration_s < lift_s.duration_s
    assert np.array_equal(lift.joint_path.q, lift_s.joint_path.q)      # the same chosen path
    _check_phase(lift, r.task, r.task.torso_model())
    assert r.collision is None or r.collision.ok


def test_acceleration_limit_takes_the_smoothed_method():
    r = solve_lift(LiftTask(accel_limit_rad_s2=20.0))
    assert r.ok
    assert {p.retime_timings.get("method") for p in r.phases if p.name != "grasp"} == {"smooth"}


@pytest.mark.parametrize("bad", ["fast", "", 3, None])
def test_unknown_method_is_refused_by_name(bad):
    with pytest.raises(InvalidInputError, match="retime_method"):
        LiftTask(retime_method=bad)


def test_split_pieces_are_retimed_near_optimally():
    """A phase split at its corners (the place-table carry) keeps the split the smoothed search chose,
    each piece then retimed near-optimally when shorter; the joined phase keeps every limit."""
    from torso_planner.retime.trajectory import PiecewiseTrajectory
    r = solve_lift(LiftTask(scene="place-table", place="on-table"))
    smooth = solve_lift(LiftTask(scene="place-table", place="on-table", retime_method="smooth"))
    assert r.ok and smooth.ok
    carry, carry_s = (next(p for p in x.phases if p.name == "carry") for x in (r, smooth))
    assert isinstance(carry.trajectory, PiecewiseTrajectory) and isinstance(carry_s.trajectory, PiecewiseTrajectory)
    windows = [p.window_s for p in carry.trajectory.pieces]
    assert LP_WINDOW_S in windows and len(windows) == len(carry_s.trajectory.pieces)
    assert carry.duration_s < carry_s.duration_s and carry.verify.ok
    _check_phase(carry, r.task, r.task.torso_model())
    assert r.collision.ok
