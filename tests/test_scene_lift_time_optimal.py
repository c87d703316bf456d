"""Scene lifts retimed time-optimally (no torque-rate limit): the law must keep the limits ``verify`` checks.

Scene joint paths (waypoints every 1 cm, q1 moving, |q''| up to ~200) make the torque vary so fast along
s that TOPP-RA's Interpolation scheme, which bounds it at the two ends of each grid interval only, let it
leave the limits between gridpoints by 5-30 N m at N = 200 (a kink at every spline knot, and a large
curvature inside the pieces). ``retime(refine_grid=True)`` puts the knots on the grid, bounds the speed
over whole intervals and splits the intervals where the torque inside comes near the limits; the phase
uses it when the plain law fails its verification. Oracles: Pinocchio torques at 20 kHz (independent of
the closed form the retimer and the between-samples bound use) and ``torso check`` on the exported file.
"""
import numpy as np
import pytest

from torso_planner.workspace import cache as models
from torso_planner.tasks.lift import LiftTask, solve_lift, task_models
from torso_planner.retime import retime
from torso_planner.tasks.scene_lift import HELD_MOTIONS

SCENES = [("in-bin", None), ("under-table", None), ("place-table", "on-table")]


def _dense_excess(traj, torso, dyn, tau_limits, rob, rate_hz=20000.0):
    """Largest amount [N m] by which a Pinocchio torque at ``rate_hz`` leaves the robust limits (<= 0 inside),
    and the largest speed ratio."""
    t, q, qd, qdd = traj.sample_uniform(rate_hz)
    lim = np.asarray(tau_limits, dtype=float)
    shift = rob.shift_nm(torso, q[:, 1:3])
    worst = -np.inf
    for d in (dyn if isinstance(dyn, tuple) else (dyn,)):
        tau = d.inverse_dynamics(q, qd, qdd)[:, 1:3]
        worst = max(worst, float(np.max(np.maximum(lim[:, 0] + shift - tau, tau - lim[:, 1] + shift))))
    return worst, float((np.abs(qd) / np.asarray(torso.speed_limits_rad_s)).max())


@pytest.fixture(scope="module", params=SCENES, ids=lambda p: p[0] if p[1] is None else f"{p[0]}-{p[1]}")
def solved(request):
    scene, place = request.param
    task = LiftTask(scene=scene, place=place, torque_rate_limit_nm_s=None)
    return task, solve_lift(task)


def test_shipped_scenes_solve_time_optimally_and_pass_verification(solved):
    task, r = solved
    assert r.ok, r.reason
    assert r.check().ok and r.collision.ok
    torso, _, tau_limits, (rob_a, rob_l), _ = task_models(task)
    refined = 0
    for ph in r.phases:
        assert ph.verify.ok, (ph.name, ph.reason)
        if ph.trajectory is None:          # the dwells
            continue
        assert ph.verify.between is not None and ph.verify.between.ok
        assert "window_s" not in ph.retime_timings          # the TOPP-RA law itself, not averaged
        held = ph.name in HELD_MOTIONS
        dyn = tuple(models.dynamics(torso, m) for m in rob_l.payload_ends_kg) if held else models.dynamics(torso, 0.0)
        over, speed = _dense_excess(ph.trajectory, torso, dyn, tau_limits, rob_l if held else rob_a)
        assert over <= 0.01, (ph.name, over)
        assert speed <= 1.0 + 1e-3, (ph.name, speed)
        refined += bool(ph.retime_timings.get("refine_grid", False))
    # the plain grid fails on these scenes (the lift at least): the refined one was needed and used
    assert refined >= 1


def test_refined_grid_keeps_the_torque_between_gridpoints_on_a_scene_path():
    """The cause, on the in-bin lift's joint path: the plain grid leaves the limits between its points
    (by more than a newton metre), the refined grid does not, and it stays nearly as fast."""
    task = LiftTask(scene="in-bin", torque_rate_limit_nm_s=None)
    r = solve_lift(task)
    assert r.ok, r.reason
    ph = next(p for p in r.phases if p.name == "lift")
    jp = ph.joint_path
    torso, _, tau_limits, (_, rob), _ = task_models(task)
    dyn = tuple(models.dynamics(torso, m) for m in rob.payload_ends_kg)
    kw = dict(s=jp.s, gridpoints=200, tau_shift_nm=rob.shift_fn(torso), tau_backoff_nm=0.2)
    plain = retime(jp.q, dyn, tau_limits, torso.speed_limits_rad_s, **kw)
    fine = retime(jp.q, dyn, tau_limits, torso.speed_limits_rad_s, refine_grid=True, **kw)
    assert plain.ok and fine.ok
    over_plain, _ = _dense_excess(plain.trajectory, torso, dyn, tau_limits, rob)
    over_fine, speed_fine = _dense_excess(fine.trajectory, torso, dyn, tau_limits, rob)
    assert over_plain > 1.0
    assert over_fine <= 0.0 and speed_fine <= 1.0
    # every knot of the path spline is a gridpoint
    knots = np.asarray(fine.trajectory.path.cspl.x)
    assert np.isin(knots, fine.trajectory.grid_s).all()
    assert fine.gridpoints > 200 and fine.duration_s < 1.03 * plain.duration_s
