"""A phase retimed up to its dense verification (``torso_planner.tasks.phase.PendingPhase``): its lower bound, its
pause, and ``finish()`` giving exactly ``retime_phase``'s result."""
import math

import numpy as np
import pytest

from torso_planner.workspace import cache as models
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.tasks.phase import begin_retime_phase, retime_phase
from torso_planner.status import Status


@pytest.fixture(scope="module")
def in_bin_lift():
    """The in-bin lift's planned joint path: its spline needs a 0.81 s window (a slow phase)."""
    r = solve_lift(LiftTask(scene="in-bin", retime_method="smooth"))
    assert r.ok, r.reason
    sp = next(p for p in r.scene_plan.phases if p.name == "lift")
    task = r.task
    torso = task.torso_model()
    rob = task.robustness()
    ends = tuple(models.dynamics(torso, m) for m in rob.payload_ends_kg)
    ws = models.workspace(torso, task.load_cases()[1], torso.tau_limits_nm, task.margins_obj())
    args = ("lift", sp.joint_path, ends, torso, torso.tau_limits_nm, task, task.payload_kg, rob)
    return args, ws


def _same(a, b):
    assert a.status is b.status and a.duration_s == b.duration_s
    t = np.linspace(0.0, a.duration_s, 733)
    assert all(np.array_equal(x, y) for x, y in zip(a.trajectory.sample(t), b.trajectory.sample(t)))
    assert a.verify.ok == b.verify.ok and a.verify.n_samples == b.verify.n_samples
    assert a.verify.between is not None and b.verify.between is not None
    assert a.verify.between.peak_rate_bound_nm_s == b.verify.between.peak_rate_bound_nm_s


def test_finish_is_retime_phase(in_bin_lift):
    args, ws = in_bin_lift
    eager = retime_phase(*args, ws=ws)
    assert eager.status is Status.OK
    p = begin_retime_phase(*args, ws=ws)
    assert not p.done and p.result is None
    assert p.lower_bound_s <= eager.duration_s and p.window_s <= eager.retime_timings["window_s"]
    out = p.finish()
    assert p.done and p.result is out and p.finish() is out          # computed once
    _same(out, eager)
    assert p.lower_bound_s == out.duration_s
    # the retiming time counts the loop's active time only (not the time it waited), all its tries
    rt = out.retime_timings
    assert rt["tries"] == eager.retime_timings["tries"] and out.retime_s > 0.0
    assert abs(out.retime_s + out.verify.elapsed_s - rt["rate_limited_total_s"]) < 1e-9


def test_a_paused_phase_goes_on_to_the_same_result(in_bin_lift):
    args, ws = in_bin_lift
    eager = retime_phase(*args, ws=ws)
    p = begin_retime_phase(*args, ws=ws, pause_window_s=0.3)
    assert not p.done and 0.3 < p.window_s <= eager.retime_timings["window_s"]
    assert eager.duration_s - eager.retime_timings["window_s"] < p.lower_bound_s <= eager.duration_s
    _same(p.finish(), eager)
    # a pause above the window the phase needs changes nothing
    q = begin_retime_phase(*args, ws=ws, pause_window_s=10.0)
    assert q.window_s == eager.retime_timings["window_s"]
    _same(q.finish(), eager)


def test_a_capped_phase_is_done_and_says_its_bound(in_bin_lift):
    args, ws = in_bin_lift
    eager = retime_phase(*args, ws=ws)
    p = begin_retime_phase(*args, ws=ws, max_window_s=0.3)
    assert p.done and p.capped and p.result.status is Status.RETIME_INFEASIBLE and "window" in p.result.reason
    assert math.isinf(p.lower_bound_s) and math.isinf(p.window_s)
    assert 0.3 < p.capped_min_duration_s <= eager.duration_s
    free = begin_retime_phase(*args, ws=ws)
    assert not free.capped and math.isinf(free.capped_min_duration_s)
