"""Executing planned lifts in MuJoCo: the coupling, tracking, saturation, mismatch, input errors."""
import numpy as np
import pytest

from torso_planner.execute import ExecStatus, Friction, SensorNoise, execute
from torso_planner.execute.mismatch import Mismatch
from torso_planner.execute.reference import build_reference
from torso_planner.model.torso import Torso
from torso_planner.errors import InvalidInputError
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.verify.table import TrajectoryTable


@pytest.fixture(scope="module")
def lift():
    """The nominal demo lift: 10 kg at 0.5 m, time-optimal at +-230 N m (peaks at 99.9 % of both limits)."""
    res = solve_lift(LiftTask(payload_kg=10.0, object_distance_m=0.5, robust=False))
    assert res.ok
    return res


@pytest.fixture(scope="module")
def lift_robust():
    """The same lift retimed robustly (the default: payload +-10 %, 5 N external force, 2 N m headroom)."""
    res = solve_lift(LiftTask(payload_kg=10.0, object_distance_m=0.5))
    assert res.ok
    return res


@pytest.fixture(scope="module")
def nominal(lift):
    return execute(lift.table, Torso.justin())


# ------------------------------------------------------------- executions
def test_the_coupling_holds_during_a_run(nominal, lift):
    assert nominal.metrics.coupling_max_rad < 1e-9
    # a payload 0.3 m in front of the TCP loads the tendon constraint; it still holds to < 1e-6 rad
    off = execute(lift.table, Torso.justin(), payload_offset_m=(0.3, 0.0))
    assert 1e-10 < off.metrics.coupling_max_rad < 1e-6


def test_exact_payload_tracks_within_5_mm_inside_table_1(nominal, lift):
    m = nominal.metrics
    assert m.max_tcp_error_m < 5e-3 and m.max_tcp_error_m < 1e-3
    assert m.table1_excursion_rad == 0.0 and m.table1_time_s == 0.0
    assert m.workspace_time_outside_s == 0.0 and m.workspace_min_clearance_m > 0
    assert m.payload_actual_kg == m.payload_planned_kg == 10.0
    assert len(nominal) == len(build_reference(lift.table, Torso.justin()))
    # the plan peaks at 99.9 % of the limits: any feedback saturates, but only briefly and by ~1 %
    assert m.planned_peak_ratio[1] > 0.998 and m.saturation_time_any_s < 0.02 and max(m.peak_commanded_ratio) < 1.03
    assert max(m.peak_applied_ratio) <= 1.0 + 1e-12
    # the payload is taken over during the grasp (the file's ramp), not before
    grasp = nominal.payload_kg[nominal.phase == "grasp"]
    assert (nominal.payload_kg[nominal.phase == "approach"] == 0).all()
    assert np.all(np.diff(grasp) >= 0) and grasp[0] < 0.01 and grasp[-1] > 9.99
    assert (nominal.payload_kg[nominal.phase == "lift"] == 10.0).all()


def test_the_robust_retiming_absorbs_a_heavier_payload(lift_robust):
    """Robust to +-10 %: 11 kg executes without saturation; the nominal lift saturates for ~1 s at 11 kg."""
    res = execute(lift_robust.table, Torso.justin(), payload_actual_kg=11.0)
    assert res.ok, res.reason
    assert res.metrics.saturation_time_any_s == 0.0 and res.metrics.max_tcp_error_m < 1e-3


@pytest.mark.parametrize("actual_kg", [11.0, 12.0])
def test_a_heavier_payload_saturates_the_nominal_lift(lift, actual_kg):
    res = execute(lift.table, Torso.justin(), payload_actual_kg=actual_kg)
    assert res.status is ExecStatus.SATURATED
    assert res.metrics.saturation_time_s[1] > 0.1 and "saturated" in res.reason
    assert res.metrics.max_tcp_error_m > 0.02           # it falls behind by centimetres
    assert res.metrics.payload_actual_kg == actual_kg


def test_runs_are_seeded_and_mismatch_changes_them(lift):
    t = lift.table.take(slice(0, 1500))              # the approach: quick
    torso = Torso.justin()
    kw = dict(noise=SensorNoise(1e-4, 1e-2), delay_s=0.002, friction=Friction(2.0, 1.0))
    a, b, c = execute(t, torso, seed=1, **kw), execute(t, torso, seed=1, **kw), execute(t, torso, seed=2, **kw)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau_cmd, b.tau_cmd)
    assert not np.array_equal(a.q, c.q)
    assert a.delay_steps == 4 and Mismatch(delay_s=0.0013).delay_steps(5e-4) == 3
    plain = execute(t, torso)
    assert a.metrics.max_tcp_error_m > plain.metrics.max_tcp_error_m


@pytest.mark.parametrize("kw, arg", [
    (dict(payload_actual_kg=float("nan")), "payload_actual_kg"),
    (dict(payload_actual_kg=-1.0), "payload_actual_kg"),
    (dict(delay_s=-0.001), "delay_s"),
    (dict(delay_s=0.5), "delay_s"),
    (dict(seed=-3), "seed"),
    (dict(control_rate_hz=3000.0), "control_rate_hz"),
])
def test_bad_mismatch_values_are_input_errors(lift, kw, arg):
    with pytest.raises(InvalidInputError) as ei:
        execute(lift.table, Torso.justin(), **kw)
    assert ei.value.argument == arg


@pytest.mark.parametrize("make", [lambda: Friction(-1.0), lambda: Friction(0.0, float("inf")), lambda: Friction((1.0, 2.0)),
                                  lambda: SensorNoise(float("nan")), lambda: SensorNoise(0.0, -1.0)])
def test_bad_friction_and_noise_are_input_errors(make):
    with pytest.raises(InvalidInputError):
        make()


def test_a_table_with_nan_torques_is_refused(lift):
    t = lift.table
    bad = TrajectoryTable(t.t_s, t.phase, t.payload_kg, t.tcp, t.q, t.dq, t.ddq, np.full_like(t.tau, np.nan))
    with pytest.raises(InvalidInputError, match="tau"):
        execute(bad, Torso.justin())


def test_a_turning_lift_gets_the_models_tau1_and_tracks_q1():
    """Azimuth 40 deg: q1 turns during the approach; its feedforward comes from Pinocchio (tau1 is not in the file)."""
    res = solve_lift(LiftTask(payload_kg=5.0, object_distance_m=0.5, object_azimuth_deg=40.0))
    assert res.ok and np.abs(res.table.dq[:, 0]).max() > 0.5
    ex = execute(res.table, Torso.justin())
    assert ex.ok, ex.reason
    assert np.abs(ex.tau_ff[:, 0]).max() > 10.0 and ex.metrics.max_joint_error_rad[0] < 1e-3
    assert abs(ex.q[-1, 0] - np.radians(40.0)) < 1e-3 and ex.metrics.max_tcp_error_m < 1e-3


def test_friction_costs_tracking_accuracy(lift_robust):
    t = lift_robust.table
    plain = execute(t, Torso.justin())
    rough = execute(t, Torso.justin(), friction=Friction((0.0, 5.0, 5.0), (0.0, 2.0, 2.0)))
    assert rough.metrics.max_tcp_error_m > 10 * plain.metrics.max_tcp_error_m
    assert rough.metrics.coupling_max_rad < 1e-9
