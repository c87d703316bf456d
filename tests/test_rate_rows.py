"""The compiled rows of the near-optimal law's programs (``torso_planner.retime.rate_rows``) equal the
numpy assembly (``_Problem.reference_rows``) bit for bit, in the same order, on the programs of real
lifts, with one binding model and with two; the compiled slack, HiGHS rows and times equal numpy's."""
import numpy as np
import pytest

from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.retime import rate_lp, rate_program, rate_rows, retime
from torso_planner.tasks.lift import LiftTask, solve_lift

RATE = 2000.0


@pytest.fixture(scope="module")
def programs():
    """(problem, x, rate, w) of every program of an empty-world lift and an in-bin lift."""
    seen = []
    orig = rate_lp._Problem.solve

    def spy(self, x, rate, w, trust):
        seen.append((self, np.array(x), rate, w))
        return orig(self, x, rate, w, trust)

    mp = pytest.MonkeyPatch()
    mp.setattr(rate_lp._Problem, "solve", spy)
    try:
        for kw in ({"object_distance_m": 0.5, "payload_kg": 10.0}, {"scene": "in-bin"}):
            assert solve_lift(LiftTask(**kw)).ok
    finally:
        mp.undo()
    return seen


def _lift_phase():
    """(torso, robustness, the payload ends' models, TOPP-RA's robust law) of the lift phase of a
    15 kg lift at 0.4 m."""
    r = solve_lift(LiftTask(object_distance_m=0.4, payload_kg=15.0))
    task = r.task
    torso = task.torso_model()
    ph = next(p for p in r.phases if p.name == "lift")
    rob = task.robustness(ph.payload_kg)
    models = [TorsoDynamics(torso, payload_kg=m) for m in rob.payload_ends_kg]
    rt = retime(ph.joint_path.q, models, torso.tau_limits_nm, torso.speed_limits_rad_s, s=ph.joint_path.s,
                tau_shift_nm=rob.shift_fn(torso), tau_backoff_nm=0.22)
    return torso, rob, models, rt


def _two_model_problem():
    """A problem whose tau3 limits do not straddle 0, so that the rows of both payload ends are kept
    (with limits on both sides of 0 the heaviest model binds every row), with the middle rows of every
    interval, and TOPP-RA's x."""
    torso, rob, models, rt = _lift_phase()
    lim = np.array([[-230.0, 230.0], [0.0, 230.0]])
    prob = rate_lp._Problem.of(rt.trajectory, models, lim, rob.shift_fn(torso),
                               np.asarray(torso.speed_limits_rad_s, dtype=float), mid_bulge_nm=-1.0)
    return prob, np.asarray(rt.trajectory.sd, dtype=float) ** 2


def _same(a, b):
    """Two row matrices equal bit for bit: the same entries (columns where a value is set), values, bounds."""
    assert a.ub.shape == b.ub.shape
    assert np.array_equal(a.vals, b.vals) and np.array_equal(a.ub, b.ub)
    set_ = a.vals != 0.0
    assert np.array_equal(set_, b.vals != 0.0) and np.array_equal(a.cols[set_], b.cols[set_])


def test_compiled_rows_equal_numpy_rows(programs):
    assert len(programs) >= 6
    for prob, x, rate, w in programs:
        tg, dt = rate_lp._times(x, prob.ds)
        tg2, dt2 = rate_rows.times(x, prob.ds)
        assert np.array_equal(tg, tg2) and np.array_equal(dt, dt2)
        _same(prob.reference_rows(tg, dt, rate, w, prob.half_times(x)),
              prob.rows(tg, dt, rate, w, prob.half_times(x)))


def test_two_binding_models_give_the_same_rows():
    prob, x = _two_model_problem()
    assert prob.lin.shape[0] == 2                  # both payload ends bind
    tg, dt = rate_lp._times(x, prob.ds)
    half = prob.half_times(x)
    ref, rows = prob.reference_rows(tg, dt, RATE, 0.01, half), prob.rows(tg, dt, RATE, 0.01, half)
    _same(ref, rows)
    assert prob.mid_at.size == prob.ds.size and rows.ub.size == 2 * (40 * prob.ds.size + 16)


def test_slack_and_highs_rows_equal_numpy(programs):
    for prob, x, rate, w in programs[::3]:
        tg, dt = rate_lp._times(x, prob.ds)
        A = prob.rows(tg, dt, rate, w, prob.half_times(x))
        xi = x[1:-1]
        full = np.concatenate([[0.0], xi, [0.0]])
        slack = A.ub - (A.vals * full[A.cols]).sum(axis=1)
        assert np.array_equal(A.slack(xi), slack)
        rows = np.flatnonzero(slack < 15.0)
        v = A.vals[rows]
        keep = v != 0.0
        starts, index, value = A.csr_rows(rows)
        assert np.array_equal(starts, np.concatenate([[0], np.cumsum(keep.sum(axis=1))[:-1]]))
        assert np.array_equal(index, A.cols[rows][keep] - 1) and np.array_equal(value, v[keep])
        assert starts.dtype == np.int32 and index.dtype == np.int32


def test_rows_are_violated_where_the_law_breaks_the_rate(programs):
    """Rows that mean something: TOPP-RA's bang-bang law (the first program's start) keeps the torque
    limit rows and breaks the rate rows by far (its torque jumps at the gridpoints)."""
    prob, x, rate, w = programs[0]
    tg, dt = rate_lp._times(x, prob.ds)
    A = prob.rows(tg, dt, rate, w, prob.half_times(x))
    slack = A.slack(x[1:-1])
    n_bounds = 2 * 4 * prob.ds.size
    assert slack[:n_bounds].min() > -1e-6
    assert slack[n_bounds:].min() < -100.0


def _program_bounds(prob, x):
    """The (lo, hi) bounds of a trust-region program around ``x`` (``_Problem.solve``)."""
    hi = np.minimum(prob.xmax[1:-1], 1e12)
    lo = np.minimum(rate_lp.LP_TRUST[0] * x[1:-1], hi)
    return lo, np.minimum(hi, rate_lp.LP_TRUST[1] * x[1:-1] + 1e-4)


def test_box_slack_is_the_least_slack_over_the_bounds(programs):
    """``box_slack`` is ub - max A x over the bounds (numpy's corner sum), a row with box slack >= 0
    holds at every point of the box (random points and the worst corner), and a row below 0 is
    broken at its worst corner: leaving those rows out changes no feasible set."""
    rng = np.random.default_rng(0)
    dropped = 0
    for prob, x, rate, w in programs[::3]:
        tg, dt = rate_lp._times(x, prob.ds)
        A = prob.rows(tg, dt, rate, w, prob.half_times(x))
        lo, hi = _program_bounds(prob, x)
        lo_f, hi_f = (np.concatenate([[0.0], v, [0.0]]) for v in (lo, hi))
        ref = A.ub - np.where(A.vals > 0.0, A.vals * hi_f[A.cols], A.vals * lo_f[A.cols]).sum(axis=1)
        box = A.box_slack(lo, hi)
        assert np.allclose(box, ref, rtol=0.0, atol=1e-9 * (1.0 + np.abs(A.ub).max()))
        for _ in range(20):
            assert (A.slack(rng.uniform(lo, hi))[box >= 0.0] >= -1e-9).all()
        worst = [np.where(A.vals[r] > 0.0, hi_f[A.cols[r]], lo_f[A.cols[r]]) for r in np.flatnonzero(box < -1e-6)[:50]]
        for r, corner in zip(np.flatnonzero(box < -1e-6)[:50], worst):
            assert A.ub[r] - float(A.vals[r] @ corner) < 0.0
        dropped += int((box >= 0.0).sum())
    assert dropped > 0                               # some rows can never bind: the filter does something


def test_programs_without_the_rows_that_cannot_bind_reach_the_full_optimum(programs):
    """The constraint generation (which leaves out the rows that cannot bind) ends at the optimum of
    the program with every row, solved by HiGHS at once."""
    import highspy

    for prob, x, rate, w in programs[1::4]:
        tg, dt = rate_lp._times(x, prob.ds)
        A = prob.rows(tg, dt, rate, w, prob.half_times(x))
        lo, hi = _program_bounds(prob, x)
        sx = np.sqrt(np.maximum(x, rate_lp.MIN_SPEED2))
        den = sx[:-1] + sx[1:]
        g = np.zeros(x.size)
        np.add.at(g, np.arange(prob.ds.size), -prob.ds / den ** 2 / sx[:-1])
        np.add.at(g, np.arange(1, prob.ds.size + 1), -prob.ds / den ** 2 / sx[1:])
        cost = g[1:-1]
        got = rate_program.solve_active(cost, A, lo, hi, x[1:-1])
        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        lp = highspy.HighsLp()
        lp.num_col_, lp.col_cost_, lp.col_lower_, lp.col_upper_ = cost.size, cost, lo, hi
        h.passModel(lp)
        rows = np.arange(A.ub.size)
        starts, index, value = A.csr_rows(rows)
        h.addRows(rows.size, np.full(rows.size, -highspy.kHighsInf), A.ub, value.size, starts, index, value)
        h.run()
        assert h.getModelStatus() == highspy.HighsModelStatus.kOptimal and got is not None
        full = h.getInfo().objective_function_value
        assert abs(float(cost @ got[1:-1]) - full) <= 1e-7 * abs(full)
        assert A.slack(got[1:-1]).min() > -1e-6


def test_middle_rows_hold_the_torque_at_the_middle_of_each_interval():
    """The rows at the intervals' middles (``_Problem.mid``, ``half_times``) are the law's torque there:
    the base law (``Trajectory.from_grid``) sampled at the time it reaches s_i + ds_i / 2 (the interval's
    start time plus the first half-interval time), its torques from Pinocchio, equal lo x_i + hi x_{i+1}
    + const of the heaviest model to 1e-6 N m, and that time places the law at the middle s."""
    torso, rob, models, rt = _lift_phase()
    prob = rate_lp._Problem.of(rt.trajectory, models, np.asarray(torso.tau_limits_nm, dtype=float),
                               rob.shift_fn(torso), np.asarray(torso.speed_limits_rad_s, dtype=float),
                               mid_bulge_nm=-1.0)
    assert prob.mid.shape[0] == 1                                  # limits straddle 0: the heaviest binds
    gated = rate_lp._Problem.of(rt.trajectory, models, np.asarray(torso.tau_limits_nm, dtype=float),
                                rob.shift_fn(torso), np.asarray(torso.speed_limits_rad_s, dtype=float))
    assert gated.mid_at.size == 0                       # a smooth lift path: no middle bulges above 0.2 N m
    x = np.asarray(rt.trajectory.sd, dtype=float) ** 2
    grid = np.asarray(rt.trajectory.grid_s, dtype=float)
    base = rate_lp.Trajectory.from_grid(rt.trajectory.path, grid, np.sqrt(x))
    tg, _ = rate_lp._times(x, prob.ds)
    half = prob.half_times(x)
    inner = slice(5, -5)                                           # away from rest (x = 0 at the ends)
    t_mid = (tg[:-1] + half[:, 0])[inner]
    q, qd, qdd = base.sample(t_mid)
    s_mid = (grid[:-1] + 0.5 * prob.ds)[inner]
    assert np.allclose(q, rt.trajectory.path(s_mid), atol=1e-9)
    heaviest = models[int(np.argmax([m.total_mass_kg for m in models]))]
    tau = heaviest.inverse_dynamics(q, qd, qdd)[:, 1:]
    lo, hi, const = prob.mid[0, :, 0], prob.mid[0, :, 1], prob.mid[0, :, 2]      # (2, N) each
    rows = (lo * x[:-1] + hi * x[1:] + const).T[inner]
    assert np.allclose(rows, tau, rtol=0.0, atol=1e-6)
    assert np.allclose(half.sum(axis=1), np.diff(tg), rtol=1e-12)


def test_a_violated_row_brings_in_the_rows_near_it_along_the_grid():
    """``_near``: exactly the rows whose gridpoint lies within NEAR_GRIDPOINTS of a violated row's."""
    k = rate_program.NEAR_GRIDPOINTS
    where = np.array([0, 3, 3, 10, 10 + k, 10 + k + 1, 40, 40 - k, 40 - k - 1, 57])
    violated = np.zeros(where.size, dtype=bool)
    violated[[3, 6]] = True                                   # rows at gridpoints 10 and 40
    got = rate_program._near(where, violated)
    want = (np.abs(where - 10) <= k) | (np.abs(where - 40) <= k)
    assert np.array_equal(got, want)
    assert not rate_program._near(where, np.zeros(where.size, dtype=bool)).any()
