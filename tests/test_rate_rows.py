"""The compiled rows of the near-optimal law's programs (``torso_planner.retime.rate_rows``) equal the
numpy assembly (``_Problem.reference_rows``) bit for bit, in the same order, on the programs of real
lifts, with one binding model and with two; the compiled slack, HiGHS rows and times equal numpy's."""
import numpy as np
import pytest

from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.retime import rate_lp, rate_rows, retime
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


def _two_model_problem():
    """A problem whose tau3 limits do not straddle 0, so that the rows of both payload ends are kept
    (with limits on both sides of 0 the heaviest model binds every row), and TOPP-RA's x."""
    r = solve_lift(LiftTask(object_distance_m=0.4, payload_kg=15.0))
    task = r.task
    torso = task.torso_model()
    ph = next(p for p in r.phases if p.name == "lift")
    rob = task.robustness(ph.payload_kg)
    models = [TorsoDynamics(torso, payload_kg=m) for m in rob.payload_ends_kg]
    rt = retime(ph.joint_path.q, models, torso.tau_limits_nm, torso.speed_limits_rad_s, s=ph.joint_path.s,
                tau_shift_nm=rob.shift_fn(torso), tau_backoff_nm=0.22)
    lim = np.array([[-230.0, 230.0], [0.0, 230.0]])
    prob = rate_lp._Problem.of(rt.trajectory, models, lim, rob.shift_fn(torso),
                               np.asarray(torso.speed_limits_rad_s, dtype=float))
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
        _same(prob.reference_rows(tg, dt, rate, w), prob.rows(tg, dt, rate, w))


def test_two_binding_models_give_the_same_rows():
    prob, x = _two_model_problem()
    assert prob.lin.shape[0] == 2                  # both payload ends bind
    tg, dt = rate_lp._times(x, prob.ds)
    ref, rows = prob.reference_rows(tg, dt, RATE, 0.01), prob.rows(tg, dt, RATE, 0.01)
    _same(ref, rows)
    assert rows.ub.size == 2 * (28 * prob.ds.size + 16)


def test_slack_and_highs_rows_equal_numpy(programs):
    for prob, x, rate, w in programs[::3]:
        tg, dt = rate_lp._times(x, prob.ds)
        A = prob.rows(tg, dt, rate, w)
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
    A = prob.rows(tg, dt, rate, w)
    slack = A.slack(x[1:-1])
    n_bounds = 2 * 4 * prob.ds.size
    assert slack[:n_bounds].min() > -1e-6
    assert slack[n_bounds:].min() < -100.0
