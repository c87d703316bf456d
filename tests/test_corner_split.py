"""Slow scene phases retimed again (``torso_planner.tasks.corner_split``): a sparser spline along the same edges, or
a split at the sharp corners, each piece rest to rest with its own torque-rate window
(``torso_planner.retime.trajectory.PiecewiseTrajectory``)."""
import itertools
import dataclasses
import math

import numpy as np
import pytest

from torso_planner.model.torso import Torso
from torso_planner.errors import InvalidInputError
from torso_planner.workspace import cache as models
from torso_planner.tasks.corner_split import MIN_PIECE_WAYPOINTS, MIN_TURN_DEG, SPARSE_GATE_WINDOW_S, SPARSE_SPACINGS_M, piece_spacing_m, retime_split_phase, split_candidates
from torso_planner.tasks.lift import LiftTask, solve_lift, task_models
from torso_planner.tasks.phase import retime_phase
from torso_planner.retime import retime
from torso_planner.retime.smooth import SmoothedTrajectory
from torso_planner.retime.trajectory import PiecewiseTrajectory
from torso_planner.plan.scene_joint_path import SPACING_M, certify_phase_spline, corner_turns_rad, scene_joint_path
from torso_planner.plan.scene_check import DEFAULT_MARGIN_M
from torso_planner.tasks.scene_task import plan_scene_task
from torso_planner.status import Status
from torso_planner.verify.verify import verify
from torso_planner.world.families import generate


@pytest.fixture(scope="module")
def under_table():
    return solve_lift(LiftTask(scene="under-table", retime_method="smooth"))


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
        r = solve_lift(LiftTask(scene=scene, place=place, retime_method="smooth"))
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
    r = solve_lift(LiftTask(scene="in-bin", retime_method="smooth"))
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
    assert all(a.shape == (0, 3) for a in traj.sample(np.zeros(0)))              # no times: empty samples
    assert all(a.shape == (0, 3) for a in traj.sample_derivatives(np.zeros(0)))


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


# An in-bin lift (family member in-bin seed 2, object noise 2 cm, 5 kg) as RRTstar planned it with the
# duration objective (the scenes-objectives sweep, OMPL seed 1709609553): a 70.6 deg corner 1.8 cm
# after the lift-off pose, a 33.7 deg one 0.5 cm before the standing pose. OMPL's time limit makes
# the plan differ from run to run, hence the path itself.
OUTLIER_LIFT_PATH = np.array([
    [-0.01491200628096301, 0.4012023363172375, 0.08192382812500058],
    [0.015587234909476626, 0.39473166403998455, 0.08224478856475645],
    [0.018134984755695575, 0.38860408646907313, 0.09115558814299973],
    [0.03808964272687826, 0.33319427362832377, 0.17266266873500263],
    [0.03936600376915471, 0.3296422121796653, 0.17788855807962903],
    [0.045993005094889045, 0.31050392385869513, 0.20612066102934393],
    [0.04566503210018905, 0.28060674512880895, 0.25324496597678353],
    [0.04362534983375973, 0.2194468373428425, 0.349981352899932],
    [0.043584083960599804, 0.21873661391588747, 0.3510618519045832],
    [0.04346868897945849, 0.21819774242243747, 0.35168416882522163],
    [0.03743216627285016, 0.1927071840364098, 0.38033121043369256],
    [0.014593445221436633, 0.09954449358174979, 0.48396771162287633],
    [0.005893933686162748, 0.06411682007470729, 0.523358553429386],
    [0.005341729207437627, 0.061871091310128704, 0.5258544774459435],
    [0.0011722363518681875, 0.045293477387906574, 0.5441514564620976],
    [-0.008766480931416786, 0.006942083065509759, 0.5860798282813255],
    [-0.00938931670814172, 0.00456139999333604, 0.5886745020544895],
    [-0.01491200628096301, 0.0, 0.5908846518073247],
])


@pytest.fixture(scope="module")
def outlier_lift():
    """The lift phase's clearance (its payload hold blending by height) from a plan of the same task:
    it depends on the grasp and the lift's end poses, not on how OMPL joins them."""
    scene = generate("in-bin", 2, object_noise_m=0.02)
    # the object turned to face the robot: held, its box lies along the chest's axes (the payload box
    # this path was planned with; the family's world-axis object at -0.85 deg is held as its covering box)
    obj = scene.object
    scene = dataclasses.replace(scene, object=dataclasses.replace(obj, yaw_deg=math.degrees(obj.azimuth_rad)))
    task = LiftTask(scene=scene, payload_kg=5.0, tau_limit_nm=230.0,
                    gridpoints=200, planner="RRTConnect", seed=0, time_limit_s=0.5, retime_method="smooth")
    torso, margins, tau_limits, (_, rob_l), (_, ws_l) = task_models(task)
    plan = plan_scene_task(task.scene_obj(), rob_l.payload_hi_kg, torso=torso, margins=margins,
                           reach=task.reach_model, planner=task.planner, seed=task.seed,
                           time_limit_s=task.time_limit_s, allow_direct=task.allow_direct)
    assert plan.ok, plan.reason
    sp = next(p for p in plan.phases if p.name == "lift")
    assert np.array_equal(sp.path[[0, -1]], OUTLIER_LIFT_PATH[[0, -1]])       # the same lift
    ends = tuple(models.dynamics(torso, m) for m in rob_l.payload_ends_kg)
    jp = scene_joint_path(torso, OUTLIER_LIFT_PATH)
    assert certify_phase_spline(sp.clearance, jp, 0.5 * DEFAULT_MARGIN_M).valid     # as the planner certified it
    args = (ends, torso, tau_limits, task, task.payload_kg, rob_l)
    ph = retime_split_phase("lift", OUTLIER_LIFT_PATH, jp, sp.clearance, DEFAULT_MARGIN_M, *args, ws=ws_l)
    return ph, sp.clearance, jp, args, ws_l


def test_short_pieces_get_closer_waypoints():
    """A piece shorter than 3 spacings (one edge or several) still gets a cubic spline's 4 waypoints;
    longer pieces keep the planner's spacing."""
    torso = Torso.justin()
    rng = np.random.default_rng(7)
    for _ in range(200):
        k = int(rng.integers(2, 6))
        sub = np.cumsum(rng.normal(scale=rng.uniform(1e-3, 2e-2), size=(k, 3)) * [0.3, 1.0, 1.0], axis=0) \
            + [0.0, 0.4, 0.3]
        sp_m = piece_spacing_m(torso, sub)
        jp = scene_joint_path(torso, sub, spacing_m=sp_m)
        assert jp.q.shape[0] >= MIN_PIECE_WAYPOINTS, (sub, sp_m)
        assert sp_m == SPACING_M or jp.length_m < (MIN_PIECE_WAYPOINTS - 1) * SPACING_M
    first = OUTLIER_LIFT_PATH[:2]                                    # 1.8 cm: 3 waypoints at 1 cm
    assert scene_joint_path(torso, first).q.shape[0] < MIN_PIECE_WAYPOINTS
    assert scene_joint_path(torso, first, spacing_m=piece_spacing_m(torso, first)).q.shape[0] == MIN_PIECE_WAYPOINTS
    assert piece_spacing_m(torso, OUTLIER_LIFT_PATH) == SPACING_M


def test_a_sharp_corner_next_to_the_phase_end_is_split(outlier_lift):
    """Before, the piece from the lift-off pose to the 70 deg corner (1.8 cm, 3 waypoints at 1 cm) was
    dropped; every piece from the start across that corner fails or crawls, so no split was left and
    the 5 cm spline won with one 112 s window: 114.2 s. Split at the corner: 2.6 s (measured 2.575 s),
    verified, at rest at the junctions and clear of the bin by the full margin.

    The oracle: every option retimed and verified on its own (the planned phase, the sparse
    variants, every piece between candidates) and every partition enumerated. An option giving up at
    a 10 s window lasts longer than 10 s (its law plus the window), longer than the result."""
    ph, clearance, jp, args, ws = outlier_lift
    ends, torso, tau_limits, task, payload_kg, rob = args
    assert ph.status is Status.OK, ph.reason
    rt = ph.retime_timings
    assert ph.duration_s < 5.0, (ph.duration_s, rt)                   # before: 114.2 s
    assert rt["split_at"][0] == 1 and isinstance(ph.trajectory, PiecewiseTrajectory)
    assert ph.verify.ok and ph.verify.between is not None and ph.verify.between.ok
    t, q, qd, _ = ph.trajectory.sample_uniform(2000.0)
    assert clearance.clearance(q, backend="numpy").min() >= DEFAULT_MARGIN_M - 1e-9
    junctions = np.array(ph.trajectory.start_times_s[1:])
    assert np.abs(ph.trajectory.sample(junctions)[1]).max() < 1e-9
    assert np.allclose(ph.joint_path.q[[0, -1]], jp.q[[0, -1]])

    def cost(j):
        r = retime_phase("lift", j, *args, ws=ws, max_window_s=10.0)
        return r.duration_s if r.status is Status.OK else math.inf

    options = [cost(jp)]
    for sp_m in SPARSE_SPACINGS_M:
        j = scene_joint_path(torso, OUTLIER_LIFT_PATH, spacing_m=sp_m)
        options.append(cost(j) if certify_phase_spline(clearance, j, DEFAULT_MARGIN_M).valid else math.inf)
    nodes = [0] + split_candidates(torso, OUTLIER_LIFT_PATH) + [OUTLIER_LIFT_PATH.shape[0] - 1]
    assert nodes[1] == 1
    pieces = {}
    for a in range(len(nodes)):
        for b in range(a + 1, len(nodes)):
            if (a, b) != (0, len(nodes) - 1):
                sub = OUTLIER_LIFT_PATH[nodes[a]:nodes[b] + 1]
                j = scene_joint_path(torso, sub, spacing_m=piece_spacing_m(torso, sub))
                pieces[a, b] = cost(j) if certify_phase_spline(clearance, j, DEFAULT_MARGIN_M).valid else math.inf
    inner = range(1, len(nodes) - 1)
    for n in range(1, len(nodes) - 1):
        for cut in itertools.combinations(inner, n):
            chain = (0,) + cut + (len(nodes) - 1,)
            options.append(sum(pieces[a, b] for a, b in zip(chain[:-1], chain[1:])))
    assert min(options[:1 + len(SPARSE_SPACINGS_M)]) > 100.0             # no unsplit option comes close
    assert ph.duration_s == pytest.approx(min(options), rel=1e-12)


def test_the_phase_wall_time_counts_the_search_and_the_optimal_retime():
    """The in-bin lift (default method): the smoothed search chooses the sparse spline, then the
    near-optimal law is retimed along it. ``rate_limited_total_s`` counts both (at least the search's
    ``split_search_s``, plus the optimal retime's own programs), and no CPU time is reported for the
    search, which does not measure one: a wall time below its CPU time would mean a part is missing."""
    r = solve_lift(LiftTask(scene="in-bin"))
    assert r.ok, r.reason
    ph = next(p for p in r.phases if p.name == "lift")
    rt = ph.retime_timings
    assert "sparse_spacing_m" in rt and rt["method"] == "optimal"
    assert rt["rate_limited_total_s"] > rt["split_search_s"] + rt["lp_s"] > 0.0
    assert "rate_limited_cpu_s" not in rt
    assert abs(ph.retime_s + ph.verify.elapsed_s - rt["rate_limited_total_s"]) < 1e-9
    for other in r.phases:
        t = other.retime_timings
        if "rate_limited_cpu_s" in t:
            assert t["rate_limited_cpu_s"] <= 1.05 * t["rate_limited_total_s"] + 1e-3
