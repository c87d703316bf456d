"""The compiled kernels of the dense verification (``torso_planner.retime.sampling_jit``, ``between_jit``)
against their numpy reference on the trajectories of a lift: the same values bit for bit (np.array_equal,
no tolerance), the same reports, and a broken trajectory rejected the same way."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from torso_planner.model.torso import Torso
from torso_planner.retime import Trajectory
from torso_planner.retime.smooth import SmoothedTrajectory
from torso_planner.verify import between, kernels
from torso_planner.verify.between import verify_between_samples

TORSO = Torso.justin()
RATE = 2000.0


@pytest.fixture(scope="module")
def jit():
    """The compiled modules (the tests need numba: it is a dependency)."""
    assert kernels.sampling() is not None and kernels.between() is not None
    return kernels.sampling(), kernels.between()


def _laws(rate_limited_lift, phase_models):
    """(name, trajectory, robustness, models) of every retimed phase, its smoothed law and the TOPP-RA law under it."""
    out = []
    for ph in rate_limited_lift.phases:
        traj = ph.trajectory
        if traj is None:
            continue
        models = phase_models(rate_limited_lift, ph)
        rob = rate_limited_lift.task.robustness(ph.payload_kg)
        out.append((ph.name, traj, rob, models))
        if isinstance(traj, SmoothedTrajectory):
            out.append((ph.name + " base", traj.base, rob, models))
    assert {type(t) for _, t, _, _ in out} == {Trajectory, SmoothedTrajectory}
    return out


def _times(traj):
    """Times [s] that hit every branch: 1 kHz samples, both sides of the law's breakpoints, the path
    knots' crossings, and times outside [0, duration] (clamped, or the averaged law's rest)."""
    d = traj.duration_s
    bp = traj.breakpoints_s()
    s = traj._position(np.linspace(0.0, d, 4001))
    knots = traj.path_knots_s()
    t_knots = np.interp(knots, s, np.linspace(0.0, d, 4001))
    return np.unique(np.concatenate([np.linspace(0.0, d, int(d * 1000) + 1), bp, bp - 1e-9, bp + 1e-9, t_knots,
                                     [0.0, 1e-12, d - 1e-12, d]]))


def test_the_compiled_law_and_path_give_the_numpy_values(rate_limited_lift, phase_models, jit):
    sampling, _ = jit
    for name, traj, _, _ in _laws(rate_limited_lift, phase_models):
        args = traj.kernel_args()
        assert args is not None, name
        law, spline = args
        t = _times(traj)
        for tt in (t, np.concatenate([t - 0.05, t + 0.05])):       # unclamped: before the start, after the end
            ref = traj._params_jerk(tt)
            out = tuple(np.empty(tt.size) for _ in range(4))
            sampling.law_params(*law, tt, *out)
            for a, b in zip(ref, out):
                assert np.array_equal(a, b), name
            s = np.empty(tt.size)
            sampling.law_positions(*law, tt, s)
            assert np.array_equal(s, traj._position(tt)), name
        ref = traj.sample_derivatives(t)
        out = tuple(np.empty((t.size, 3)) for _ in range(5))
        sampling.sample_derivatives(*law, *spline, t, *out)
        for k, (a, b) in enumerate(zip(ref, out)):
            assert np.array_equal(a, b), (name, k)
        assert np.abs(ref[3]).max() > 0.0 and np.abs(ref[4]).max() > 0.0


def test_sampling_a_trajectory_compiled_gives_the_numpy_values(rate_limited_lift, phase_models, jit):
    """``sample`` (and so ``sample_uniform``) takes the compiled kernel once numba is loaded: the values
    of its numpy operations bit for bit, at the branches of ``_times`` and outside [0, duration] (clamped)."""
    from torso_planner.retime import kernels as retime_kernels
    assert retime_kernels.sampling_if_numba_loaded() is not None         # numba is loaded here
    for name, traj, _, _ in _laws(rate_limited_lift, phase_models):
        t = _times(traj)
        t = np.concatenate([t, [-0.3, traj.duration_s + 0.3]])
        got = traj.sample(t)
        with kernels.backend("numpy"):
            want = traj.sample(t)
        assert retime_kernels.sampling_if_numba_loaded() is not None
        for k, (a, b) in enumerate(zip(got, want)):
            assert a.shape == (t.size, 3) and np.array_equal(a, b), (name, k)
        one = traj.sample(0.4 * traj.duration_s)
        assert all(v.shape == (3,) for v in one)


def test_a_subclass_of_a_law_is_never_handed_to_the_kernels(rate_limited_lift, phase_models):
    """The kernels model ``Trajectory`` and ``SmoothedTrajectory`` exactly; a subclass may evaluate its
    law otherwise, so it gets no ``kernel_args`` (numpy only) instead of another class's values."""
    for _, traj, _, _ in _laws(rate_limited_lift, phase_models):
        sub_cls = type("Sub" + type(traj).__name__, (type(traj),), {})
        fields = {f.name: getattr(traj, f.name) for f in dataclasses.fields(traj) if f.init}
        sub = sub_cls(**fields)
        assert traj.kernel_args() is not None and sub.kernel_args() is None
        assert all(np.array_equal(a, b) for a, b in zip(sub.sample(np.linspace(0.0, traj.duration_s, 50)),
                                                        traj.sample(np.linspace(0.0, traj.duration_s, 50))))


def test_the_compiled_points_and_bounds_give_the_numpy_values(rate_limited_lift, phase_models, jit):
    _, bk = jit
    for name, traj, rob, models in _laws(rate_limited_lift, phase_models):
        args = traj.kernel_args()
        d = traj.duration_s
        samples = np.linspace(0.0, d, int(np.ceil(d * 1000.0 - 1e-9)) + 1)
        pts, centers, halves = between._evaluation_points(traj, samples, d)
        gap = between._gap_mask(pts, centers, halves)
        ok, pts_c, gap_c = bk.evaluation_points(*args[0], args[1][0], samples, d, between.BREAKPOINT_EPS_S,
                                                between.KNOT_GAP_S)
        assert ok and np.array_equal(pts, pts_c) and np.array_equal(gap, gap_c), name
        assert gap.any() and (~gap).any()
        derivs = traj.sample_derivatives(pts)
        masses = (min(m.total_mass_kg for m in models), max(m.total_mass_kg for m in models))
        lim = np.asarray(TORSO.tau_limits_nm, dtype=float)
        bound_args = (pts, derivs, gap, TORSO, lim, masses, rob.force_margin_n, rob.headroom_nm)
        ref = between._bounds_numpy(*bound_args)
        out = between._bounds_compiled(*bound_args)
        assert np.array_equal(ref[0], out[0]) and np.array_equal(ref[1], out[1]) and ref[2] == out[2], name


def _reports(traj, rob, models, rate=RATE):
    """(numpy report, compiled report) of ``verify_between_samples``, wall times zeroed."""
    reps = []
    for mode in ("numpy", "auto"):
        with kernels.backend(mode):
            rep = verify_between_samples(traj, TORSO, models, TORSO.tau_limits_nm, torque_rate_limit_nm_s=rate,
                                         force_margin_n=rob.force_margin_n, headroom_nm=rob.headroom_nm)
        reps.append(dataclasses.replace(rep, elapsed_s=0.0))
    return reps


def test_the_between_report_is_the_same_on_both_paths(rate_limited_lift, phase_models, jit):
    for name, traj, rob, models in _laws(rate_limited_lift, phase_models):
        ref, out = _reports(traj, rob, models)
        assert ref == out, name
        if isinstance(traj, SmoothedTrajectory):
            assert ref.ok, (name, ref.violations[:2])
        else:               # the unsmoothed law steps its torques at its breakpoints: an unbounded rate
            assert not ref.ok and {v.constraint[:4] for v in ref.violations} == {"rate"}


def test_a_tampered_trajectory_is_rejected_the_same_way(rate_limited_lift, phase_models, jit):
    name, traj, rob, models = next(x for x in _laws(rate_limited_lift, phase_models) if isinstance(x[1], SmoothedTrajectory))
    b = traj.base
    for factor in (1.3, 3.0):
        bad = SmoothedTrajectory(Trajectory(path=b.path, grid_s=b.grid_s, sd=b.sd * np.sqrt(factor),
                                            sdd=b.sdd * factor, t_grid_s=b.t_grid_s / np.sqrt(factor)), traj.window_s)
        assert bad.kernel_args() is not None
        ref, out = _reports(bad, rob, models)
        assert ref == out
        assert not ref.ok and any(v.constraint.startswith("tau") for v in ref.violations), ref.violations[:3]
        assert max(ref.tau_over_nm) > 0.5


def test_the_numpy_path_is_taken_for_a_trajectory_the_kernels_do_not_know(rate_limited_lift, phase_models, jit):
    _, traj, rob, models = _laws(rate_limited_lift, phase_models)[0]

    class Unknown:                  # the same law, but no kernel_args: sampled by its own methods
        def __init__(self, t):
            self._t = t

        def __getattr__(self, name):
            if name == "kernel_args":
                raise AttributeError(name)
            return getattr(self._t, name)

    with kernels.backend("numpy"):
        ref = verify_between_samples(traj, TORSO, models, TORSO.tau_limits_nm, torque_rate_limit_nm_s=RATE,
                                     force_margin_n=rob.force_margin_n, headroom_nm=rob.headroom_nm)
    out = verify_between_samples(Unknown(traj), TORSO, models, TORSO.tau_limits_nm, torque_rate_limit_nm_s=RATE,
                                 force_margin_n=rob.force_margin_n, headroom_nm=rob.headroom_nm)
    assert dataclasses.replace(ref, elapsed_s=0.0) == dataclasses.replace(out, elapsed_s=0.0)
