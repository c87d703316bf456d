"""Robust retiming: the torques stay inside the limits shrunk by the headroom for every payload in
the interval and every disturbance in the bound, proven against brute force (many masses, many
force directions) on the dense samples of the returned lift."""
import numpy as np
import pytest

from torso_planner.model.torso import Torso
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.retime.robust import Robustness

TORSO = Torso.justin()


@pytest.fixture(scope="module")
def lift():
    res = solve_lift(LiftTask(payload_kg=10.0, object_distance_m=0.5, payload_tolerance_kg=1.5,
                              torque_rate_limit_nm_s=None))      # the TOPP-RA law itself, not averaged
    assert res.ok, res.reason
    return res


def test_every_payload_and_disturbance_direction_stays_inside(lift):
    rob = lift.task.robustness()
    assert (rob.payload_lo_kg, rob.payload_hi_kg) == (8.5, 11.5) and rob.force_margin_n > 0 and rob.headroom_nm > 0
    (lo2, hi2), (lo3, hi3) = TORSO.tau_limits_nm
    lo = np.array([lo2, lo3]) + rob.headroom_nm
    hi = np.array([hi2, hi3]) - rob.headroom_nm
    angles = np.linspace(0.0, 2 * np.pi, 72, endpoint=False)
    dirs = np.column_stack([np.cos(angles), np.sin(angles)])                # (D, 2)
    for ph in lift.phases:
        if ph.trajectory is None:
            continue
        t, q, qd, qdd = ph.trajectory.sample_uniform(1000.0)
        jac = TORSO.jacobian(q[:, 1:3])                                      # (K, 2, 2)
        dist = rob.force_margin_n * np.einsum("kxi,dx->kdi", jac, dirs)     # (K, D, 2): J_i . f
        masses = np.linspace(rob.payload_lo_kg, rob.payload_hi_kg, 9) if ph.payload_kg > 0 else [0.0]
        for m in masses:
            tau = TorsoDynamics(TORSO, payload_kg=float(m)).inverse_dynamics(q, qd, qdd)[:, 1:]
            total = tau[:, None, :] + dist
            assert (total.max(axis=1) <= hi + 0.01).all(), (ph.name, m, (total.max(axis=1) - hi).max())
            assert (total.min(axis=1) >= lo - 0.01).all(), (ph.name, m, (lo - total.min(axis=1)).max())


def test_the_bound_is_tight_somewhere(lift):
    """Not vacuous: at the interval's end with the worst disturbance, some sample rides the bound."""
    rob = lift.task.robustness()
    ph = next(p for p in lift.phases if p.name == "lift")
    t, q, qd, qdd = ph.trajectory.sample_uniform(1000.0)
    tau = TorsoDynamics(TORSO, payload_kg=rob.payload_hi_kg).inverse_dynamics(q, qd, qdd)[:, 1:]
    shift = rob.shift_nm(TORSO, q[:, 1:3])
    (lo2, hi2), _ = TORSO.tau_limits_nm
    slack = np.minimum(hi2 - shift[:, 0] - tau[:, 0], tau[:, 0] - (lo2 + shift[:, 0]))
    assert slack.min() < 1.0                                                # within 1 N m of the robust bound


def test_a_nominal_lift_is_not_robust_and_the_robust_check_says_so(lift):
    """The nominal time-optimal lift breaks the robust bound (it rides the true limits at 10 kg)."""
    from torso_planner.verify.check import check_table
    nominal = solve_lift(LiftTask(payload_kg=10.0, object_distance_m=0.5, robust=False))
    assert nominal.ok
    rob = lift.task.robustness()
    r = check_table(nominal.table, TORSO, task_payload_kg=10.0, **rob.check_kwargs(10.0))
    assert not r.ok and r.checks["torque_recomputed"] > 0
    r = check_table(lift.table, TORSO, task_payload_kg=10.0, **rob.check_kwargs(10.0))
    assert r.ok
    assert lift.duration_s >= nominal.duration_s            # robustness costs time, never gains it


def test_robustness_rejects_bad_values():
    from torso_planner.errors import InvalidInputError
    with pytest.raises(InvalidInputError, match="payload_lo_kg"):
        Robustness(5.0, 4.0)
    with pytest.raises(InvalidInputError, match="headroom_nm"):
        Robustness(1.0, 2.0, headroom_nm=float("nan"))
    with pytest.raises(InvalidInputError, match="payload_tolerance_kg"):
        LiftTask(payload_tolerance_kg=-1.0)


def test_check_refuses_a_headroom_larger_than_the_limits(tmp_path, capsys):
    from torso_planner.cli.main import main
    out = tmp_path / "l"
    assert main(["lift", "--no-figures", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["check", str(out / "trajectory.csv"), "--headroom-nm", "500"]) == 2
    assert "--headroom-nm: 500 N m leaves no torque band" in capsys.readouterr().err
