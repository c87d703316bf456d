"""The load transfer at the grasp and the release: the payload ramps over the dwell, every torque keeps
the torque-rate limit there, and a file with a load step is invalid."""
import numpy as np
import pytest

from torso_planner.cli.main import main
from torso_planner.model.torso import Torso
from torso_planner.status import Status
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.tasks.load_transfer import carried_mass, ramp, transfer_problem, transfer_rate_nm_s, transfer_torques
from torso_planner.verify.table import TrajectoryTable
from torso_planner.workspace import cache as models


def test_the_ramp_is_smooth_monotone_and_its_peak_slope_is_1_5():
    u = np.linspace(-0.5, 1.5, 20001)
    lam = ramp(u)
    assert lam[0] == 0.0 and lam[-1] == 1.0 and np.all(np.diff(lam) >= 0)
    slope = np.diff(lam) / np.diff(u)
    assert slope.max() == pytest.approx(1.5, rel=1e-6)
    assert carried_mass([0.0, 0.25, 0.5], 0.5, 0.0, 10.0).tolist() == pytest.approx([0.0, 5.0, 10.0])


def test_the_blended_static_torques_are_pinocchio_s_with_the_carried_mass():
    """RNEA is linear in the inertial parameters: the blend of the two load cases is the model of the
    intermediate mass (an independent Pinocchio model per mass is the oracle)."""
    torso = Torso.justin()
    q = np.array([0.1, -0.4, 1.2])
    lam = np.linspace(0.0, 1.0, 7)
    tau = transfer_torques(models.dynamics(torso, 0.0), models.dynamics(torso, 12.0), q, lam)
    z = np.zeros((1, 3))
    for k, s in enumerate(lam):
        oracle = models.dynamics(torso, 12.0 * s).inverse_dynamics(q[None], z, z)[0]
        assert np.allclose(tau[k], oracle, atol=1e-9)


def test_a_dwell_too_short_for_the_transfer_is_a_status_with_the_dwell_it_needs():
    torso = Torso.justin()
    q = np.array([0.0, 1.0, 0.5])              # the TCP 0.55 m in front of the hip: tau2 grows 108 N m
    d0, d20 = models.dynamics(torso, 0.0), models.dynamics(torso, 20.0)
    rate = transfer_rate_nm_s(d0, d20, q, 0.05).max()
    assert rate > 2000.0                        # 20 kg in 50 ms is too fast for 2000 N m/s
    why = transfer_problem("grasp", d0, d20, q, 0.05, 2000.0)
    need = 0.05 * rate / 2000.0
    assert f"at least {need:.3f} s" in why and "grasp_dwell_s" in why
    assert transfer_problem("grasp", d0, d20, q, need * 1.01, 2000.0) is None
    assert transfer_problem("grasp", d0, d20, q, 0.05, None) is None
    # the task: 10 kg in 50 ms at 1000 N m/s is refused with the dwell it needs, 60 ms are enough
    r = solve_lift(LiftTask(object_distance_m=0.5, payload_kg=10.0, torque_rate_limit_nm_s=1000.0, grasp_dwell_s=0.05))
    assert r.status is Status.RETIME_INFEASIBLE and "load transfer" in r.reason and "at least 0.060 s" in r.reason
    r = solve_lift(LiftTask(object_distance_m=0.5, payload_kg=10.0, torque_rate_limit_nm_s=1000.0, grasp_dwell_s=0.061))
    assert r.ok, r.reason


@pytest.fixture(scope="module")
def lift_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("lift") / "l"
    assert main(["lift", "--object-distance-m", "0.5", "--payload-kg", "10", "--no-figures", "--out", str(out)]) == 0
    return out / "trajectory.csv"


def test_our_lift_ramps_the_payload_and_keeps_the_rate_everywhere(lift_file):
    table = TrajectoryTable.read_csv(lift_file)
    grasp = table.payload_kg[table.phase == "grasp"]
    assert np.all(np.diff(grasp) >= 0) and grasp[0] < 0.01 and grasp[-1] > 9.99
    rate = np.abs(np.diff(table.tau, axis=0)) / np.diff(table.t_s)[:, None]
    assert rate.max() <= 2000.0 * (1 + 1e-3)
    assert main(["check", str(lift_file)]) == 0


def test_a_file_with_a_load_step_at_the_grasp_is_invalid(lift_file, tmp_path, capsys):
    """The forgery of the old files: the payload (and the torques recomputed with it) steps in one
    sample; the file's own torque columns are made consistent with the step, and it still fails."""
    table = TrajectoryTable.read_csv(lift_file)
    torso = Torso.justin()
    g = np.flatnonzero(table.phase == "grasp")
    payload = table.payload_kg.copy()
    payload[g] = 10.0
    dyn = models.dynamics(torso, 10.0)
    tau = table.tau.copy()
    tau[g] = dyn.inverse_dynamics(table.q[g, :3], table.dq[g, :3], table.ddq[g, :3])[:, 1:]
    forged = TrajectoryTable(t_s=table.t_s, phase=table.phase, payload_kg=payload, tcp=table.tcp, q=table.q,
                             dq=table.dq, ddq=table.ddq, tau=tau)
    path = forged.write_csv(tmp_path / "trajectory.csv")
    (tmp_path / "trajectory.json").write_text((lift_file.parent / "trajectory.json").read_text())
    capsys.readouterr()
    assert main(["check", str(path)]) == 1
    out = capsys.readouterr().out
    assert "torque-rate limit 2000 N m/s" in out and f"t = {table.t_s[g[0]]:.3f} s" in out, out
    # a ramp that goes back down in the grasp is refused too
    payload = table.payload_kg.copy()
    payload[g[len(g) // 2]] = payload[g[len(g) // 2] - 1] - 0.5
    bad = TrajectoryTable(t_s=table.t_s, phase=table.phase, payload_kg=payload, tcp=table.tcp, q=table.q,
                          dq=table.dq, ddq=table.ddq, tau=table.tau)
    path = bad.write_csv(tmp_path / "trajectory.csv")
    capsys.readouterr()
    assert main(["check", str(path)]) == 1
    assert "must be monotone" in capsys.readouterr().out


def test_a_robot_whose_phases_would_last_hours_gets_a_status_at_once(tmp_path, capsys):
    """Speed limits of 0.001 deg/s: the time-optimal law would last about 1e5 s (1e8 rows at 1 kHz);
    the retimer refuses it by its duration bound instead of sampling it."""
    from torso_planner.retime.solve import MAX_DURATION_S
    robot = tmp_path / "slow.toml"
    assert main(["robot", "export", "justin", "--toml", str(robot)]) == 0
    text = robot.read_text()
    lines = [("speed_limits_deg_s = [0.001, 0.001, 0.001]" if ln.startswith("speed_limits_deg_s") else ln)
             for ln in text.splitlines()]
    robot.write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    assert main(["lift", "--torso", str(robot), "--payload-kg", "5", "--no-figures", "--out", str(tmp_path / "o")]) == 1
    out = capsys.readouterr().out
    assert "retime_infeasible" in out and f"more than the {MAX_DURATION_S:g} s a phase may last" in out, out


def test_the_check_recomputes_ramp_rows_with_the_torques_of_their_own_mass(lift_file):
    """``torso check`` blends two models for the many payloads of a ramp; the oracle is a Pinocchio model
    per row's mass, also with motion (the blend is exact for any q, qd, qdd)."""
    from torso_planner.verify.check import _verify_rows
    table = TrajectoryTable.read_csv(lift_file)
    torso = Torso.justin()
    rng = np.random.default_rng(3)
    moving = TrajectoryTable(t_s=table.t_s, phase=table.phase, payload_kg=table.payload_kg, tcp=table.tcp,
                             q=table.q, dq=table.dq + 0.01 * rng.standard_normal(table.dq.shape),
                             ddq=table.ddq + 0.5 * rng.standard_normal(table.ddq.shape), tau=table.tau)
    _, tau_re = _verify_rows(moving, torso, moving.payload_kg, None, (1.0, 5.0, 5.0))
    rows = np.flatnonzero(moving.phase == "grasp")[::37]
    for k in rows:
        dyn = models.dynamics(torso, float(moving.payload_kg[k]))
        oracle = dyn.inverse_dynamics(moving.q[k:k + 1, :3], moving.dq[k:k + 1, :3], moving.ddq[k:k + 1, :3])[0, 1:]
        assert np.allclose(tau_re[k], oracle, atol=1e-9)
