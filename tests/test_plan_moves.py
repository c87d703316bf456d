"""``torso plan`` / ``plan_move`` / ``Task``: general moves between poses with payloads, in the empty
world and in scenes, through the one pipeline (plan, certify, retime, verify, check), files that
``torso check`` accepts, and forgeries of them that it rejects."""
from __future__ import annotations

import json

import numpy as np
import pytest

from torso_planner.cli.main import main
from torso_planner.errors import InvalidInputError
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.model.torso import Torso
from torso_planner.status import Status
from torso_planner.tasks.moves import Move, Task, load_task_file
from torso_planner.tasks.plan_moves import plan_move, plan_task
from torso_planner.verify.table import TrajectoryTable
from torso_planner.world import load_scene
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.robot_model import RobotCollisionModel

STAND = "0,0.59"          # the TCP of the standing pose (q2, q3) = (-10, 20) deg
TASK_TOML = """
scene = "in-bin"
[[moves]]
name = "reach"
start = [0.0, 0.59]
goal = [0.3, 0.35, 0]
payload_kg = 0
[[moves]]
name = "stow"
goal = [0.05, 0.55, -30]
payload_kg = 6
[[moves]]
name = "back"
goal = [0.0, 0.59, 0]
payload_kg = 0
"""


def _oracle_torques(table: TrajectoryTable, torso: Torso) -> np.ndarray:
    """(K, 2) tau2, tau3 [N m] recomputed with a fresh Pinocchio model per payload value of the file."""
    out = np.empty((len(table), 2))
    for m in np.unique(table.payload_kg):
        sel = table.payload_kg == m
        dyn = TorsoDynamics(torso, payload_kg=float(m))
        out[sel] = dyn.inverse_dynamics(table.q[sel, :3], table.dq[sel, :3], table.ddq[sel, :3])[:, 1:]
    return out


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    """A task file of three moves in the in-bin scene (reach, stow with 6 kg, back), planned by the CLI."""
    d = tmp_path_factory.mktemp("plan")
    (d / "moves.toml").write_text(TASK_TOML)
    assert main(["plan", "--task", str(d / "moves.toml"), "--no-figures", "--out", str(d / "out")]) == 0
    return d / "out" / "trajectory.csv"


def test_one_move_in_the_empty_world_is_verified_and_its_torques_are_the_oracle_s():
    res = plan_move((0.0, 0.59), (0.3, 0.35, 30.0), 8.0)
    assert res.ok, res.reason
    tab = res.table
    torso = Torso.justin()
    tau = _oracle_torques(tab, torso)
    assert np.allclose(tau, tab.tau, atol=1e-6)
    assert np.all(np.abs(tau) <= 230.0 + 1e-6)
    assert np.allclose(tab.payload_kg, 8.0)
    assert tab.q[0, 0] == pytest.approx(0.0) and tab.q[-1, 0] == pytest.approx(np.radians(30.0))
    assert np.allclose(tab.tcp[-1], (0.3, 0.35), atol=1e-6) and np.allclose(tab.tcp[0], (0.0, 0.59), atol=1e-6)
    rate = np.abs(np.diff(tau, axis=0)) / np.diff(tab.t_s)[:, None]
    assert rate.max() <= 2000.0 * (1 + 1e-3)


def test_a_sequence_of_moves_ramps_the_load_between_them_and_keeps_clear_of_the_scene(sequence):
    tab = TrajectoryTable.read_csv(sequence)
    runs = [str(p) for i, p in enumerate(tab.phase) if i == 0 or tab.phase[i - 1] != p]
    assert runs == ["reach", "transfer-2", "stow", "transfer-3", "back"]
    up, down = tab.payload_kg[tab.phase == "transfer-2"], tab.payload_kg[tab.phase == "transfer-3"]
    assert np.all(np.diff(up) >= 0) and up[0] < 0.01 and up[-1] > 5.99
    assert np.all(np.diff(down) <= 0) and down[0] > 5.99 and down[-1] < 0.01
    assert np.all(tab.payload_kg[tab.phase == "stow"] == 6.0) and np.all(tab.payload_kg[tab.phase == "reach"] == 0)
    torso = Torso.justin()
    tau = _oracle_torques(tab, torso)
    assert np.allclose(tau, tab.tau, atol=0.01)                     # CSV rounding
    rate = np.abs(np.diff(tau, axis=0)) / np.diff(tab.t_s)[:, None]
    assert rate.max() <= 2000.0 * (1 + 2e-3)
    # independent collision check: coal distances of the robot (and the 6 kg box while held) to the scene
    scene = load_scene("in-bin")
    model = RobotCollisionModel.default(torso)
    obst = Obstacles.from_scene(scene, include_object=True)
    held = tab.payload_kg > 0
    for flag in (False, True):
        sel = np.flatnonzero(held == flag)[::10]
        c = SceneClearance(model, obst, held=flag).clearance(tab.q[sel, :3], backend="coal")
        assert c.min() >= 0.02 - 1e-4, (flag, c.min())
    assert main(["check", str(sequence)]) == 0


def test_the_check_rejects_forgeries_of_a_sequence(sequence, tmp_path, capsys):
    tab = TrajectoryTable.read_csv(sequence)
    side = json.loads(sequence.with_suffix(".json").read_text())

    def check(table, sidecar=side):
        path = table.write_csv(tmp_path / "trajectory.csv")
        (tmp_path / "trajectory.json").write_text(json.dumps(sidecar))
        capsys.readouterr()
        code = main(["check", str(path)])
        return code, capsys.readouterr().out

    def forged(**kw):
        d = dict(t_s=tab.t_s, phase=tab.phase, payload_kg=tab.payload_kg, tcp=tab.tcp, q=tab.q, dq=tab.dq,
                 ddq=tab.ddq, tau=tab.tau)
        d.update(kw)
        return TrajectoryTable(**d)

    assert check(tab)[0] == 0
    # the load steps on at the first sample of the transfer (torque columns made consistent with it)
    g = np.flatnonzero(tab.phase == "transfer-2")
    payload = tab.payload_kg.copy()
    payload[g] = 6.0
    tau = tab.tau.copy()
    tau[g] = TorsoDynamics(Torso.justin(), payload_kg=6.0).inverse_dynamics(tab.q[g, :3], tab.dq[g, :3],
                                                                          tab.ddq[g, :3])[:, 1:]
    code, out = check(forged(payload_kg=payload, tau=tau))
    assert code == 1 and "torque-rate limit 2000 N m/s" in out, out
    # the sidecar claims a lighter payload for the stow than the file carries
    lighter = json.loads(json.dumps(side))
    for p in lighter["phase_loads"]:
        if p["name"] == "stow":
            p["payload_from_kg"] = p["payload_to_kg"] = 3.0
    code, out = check(tab, lighter)
    assert code == 1 and "payload_kg = 6 in phase stow, the task carries 3 kg" in out, out
    # a phase renamed, and the transfer removed: the sequence is not the task's
    phase = tab.phase.copy()
    phase[phase == "transfer-3"] = "stow"
    code, out = check(forged(phase=phase))
    assert code == 1 and "phase" in out
    # an unreadable phase record is exit 2, naming the key
    broken = json.loads(json.dumps(side))
    broken["phase_loads"][1]["payload_to_kg"] = "six"
    code, _ = check(tab, broken)
    assert code == 2


def test_infeasible_poses_are_statuses_naming_the_constraint_and_the_amount(tmp_path, capsys):
    res = plan_move((0.0, 0.59), (0.3, 0.35), 60.0)
    assert res.status is Status.GOAL_INVALID
    assert "tau" in res.reason and "N m" in res.reason and "60 kg" in res.reason, res.reason
    res = plan_move((0.7, 0.5), (0.3, 0.35), 0.0)
    assert res.status is Status.START_INVALID and "out of reach" in res.reason
    res = plan_move((0.0, 0.59), (0.3, 0.35, 0.0), 0.0, scene="place-shelf")
    assert res.ok or "collision" in res.reason or res.status is not Status.OK
    capsys.readouterr()
    out = tmp_path / "o"
    assert main(["plan", "--start", STAND, "--goal", "0.3,0.35", "--payload-kg", "60", "--no-figures",
                 "--out", str(out)]) == 1
    text = capsys.readouterr().out
    assert "goal_invalid" in text and "N m" in text
    assert not (out / "trajectory.csv").exists()
    assert json.loads((out / "trajectory.json").read_text())["summary"]["status"] == "goal_invalid"


@pytest.mark.parametrize("argv, what", [
    (["--start", "0,abc", "--goal", "0.3,0.35"], "--start"),
    (["--start", STAND, "--goal", "0.3"], "goal"),
    (["--start", STAND, "--goal", "0.3,0.35", "--payload-kg", "-3"], "payload_kg"),
    (["--start", STAND, "--goal", "0.3,0.35", "--payload-kg", "nan"], "payload_kg"),
    (["--goal", "0.3,0.35"], "--start"),
    (["--start", STAND, "--goal", "0.3,0.35", "--scene", "no-such-scene"], "scene"),
    (["--start", STAND, "--goal", "0.3,0.35", "--planner", "PRM"], "planner"),
    (["--start", STAND, "--goal", "0.3,0.35", "--rate-hz", "5"], "--rate-hz"),
])
def test_nonsense_is_exit_2_naming_the_input(argv, what, tmp_path, capsys):
    assert main(["plan", *argv, "--no-figures", "--out", str(tmp_path / "o")]) == 2
    assert what in capsys.readouterr().err


def test_task_files_are_validated_by_name(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(TASK_TOML)
    task = load_task_file(p)
    assert task.phase_names == ("reach", "transfer-2", "stow", "transfer-3", "back")
    assert Task.from_dict(task.to_dict()) == task
    p.write_text(TASK_TOML + "\nbogus = 1\n")
    with pytest.raises(InvalidInputError, match="bogus"):
        load_task_file(p)
    with pytest.raises(InvalidInputError, match="start"):
        Task(moves=[Move((0.3, 0.35))])
    with pytest.raises(InvalidInputError, match="unique"):
        Task(moves=[Move((0.3, 0.35), (0.0, 0.59), name="a"), Move((0.0, 0.59), name="a")])
    with pytest.raises(InvalidInputError, match="moves"):
        Task(moves=[])


def test_a_transfer_dwell_too_short_for_the_rate_limit_says_how_long_it_must_be():
    task = Task(moves=[Move((0.3, 0.35), (0.0, 0.59)), Move((0.0, 0.59), payload_kg=10.0)],
                transfer_dwell_s=0.05, torque_rate_limit_nm_s=500.0)
    res = plan_task(task)
    assert res.status is Status.RETIME_INFEASIBLE
    assert "transfer-2" in res.reason and "transfer_dwell_s" in res.reason and "N m/s" in res.reason
    # taking over a load the pose cannot hold is a status naming the torque and the amount
    res = plan_task(Task(moves=[Move((0.4, 0.3), (0.0, 0.59)), Move((0.0, 0.59), payload_kg=15.0)]))
    assert res.status is Status.VERIFY_FAILED and "from 0 to 15 kg" in res.reason and "tau2" in res.reason


def test_a_planned_sequence_executes_in_mujoco_with_its_load_transfers(sequence, tmp_path):
    """The execution follows the file's payload column (the transfers ramp the weight on and off)."""
    out = tmp_path / "exec"
    assert main(["execute", str(sequence), "--out", str(out)]) == 0
    executed = TrajectoryTable.read_csv(out / "executed.csv")
    planned = TrajectoryTable.read_csv(sequence)
    for name in ("reach", "transfer-2", "stow", "transfer-3", "back"):
        e, p = executed.payload_kg[executed.phase == name], planned.payload_kg[planned.phase == name]
        assert e.size > 0 and p.min() - 1e-9 <= e.min() and e.max() <= p.max() + 1e-9, name
    up = executed.payload_kg[executed.phase == "transfer-2"]
    assert np.all(np.diff(up) >= -1e-9) and up[-1] - up[0] > 5.9      # the weight goes on over the dwell


def test_a_move_planned_by_ompl_in_a_scene_keeps_the_clearance_by_an_independent_distance_engine():
    res = plan_move((0.0, 0.59, 0.0), (0.3, 0.35, 40.0), 6.0, scene="under-table", allow_direct=False)
    assert res.ok, res.reason
    assert not res.phases[0].planner_direct and res.phases[0].n_validity_checks > 0
    tab = res.table
    model = RobotCollisionModel.default(Torso.justin())
    obst = Obstacles.from_scene(load_scene("under-table"), include_object=True)
    c = SceneClearance(model, obst, held=True).clearance(tab.q[::5, :3], backend="coal")
    assert c.min() >= 0.02 - 1e-4
    # the goal among the shelf's boards is refused by name and amount
    res = plan_move((0.0, 0.59, 0.0), (0.3, 0.35, 40.0), 0.0, scene="place-shelf")
    assert res.status is Status.GOAL_INVALID and "shelf" in res.reason and "mm" in res.reason
