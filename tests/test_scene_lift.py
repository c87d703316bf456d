"""Lifts and pick-and-place in a scene, end to end: plan (OMPL, certified edges), retime (TOPP-RA, robust,
torque-rate limited), verify (Pinocchio, dense collision re-check), export, `torso check` (docs/scenes.md §7)."""
import csv
import json
import math
import shutil

import numpy as np
import pytest

from torso_planner.errors import InvalidInputError
from torso_planner.cli.main import main
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.tasks.scene_lift import collision_model
from torso_planner.plan.scene_check import DEFAULT_MARGIN_M
from torso_planner.verify.phase_context import phase_contexts
from torso_planner.verify.scene_verify import verify_collisions
from torso_planner.status import Status
from torso_planner.world import load_scene


def _payload_runs(table):
    """[(phase, payload)] per contiguous run of the table: its payload, rounded to 0.1 kg, at the run's
    middle (a dwell's load transfer is half done there) and whether it ramps (min != max)."""
    starts = np.flatnonzero(np.r_[True, table.phase[1:] != table.phase[:-1]])
    ends = np.r_[starts[1:], len(table)]
    out = []
    for a, b in zip(starts, ends):
        p = table.payload_kg[a:b]
        out.append((str(table.phase[a]), round(float(p[len(p) // 2]), 1), bool(p.max() - p.min() > 1.0)))
    return out


def _max_torque_rate(table):
    """Largest |d tau / dt| [N m/s] of the file's torque columns over all steps."""
    return float((np.abs(np.diff(table.tau, axis=0)) / np.diff(table.t_s)[:, None]).max())


@pytest.fixture(scope="module")
def bin_result():
    return solve_lift(LiftTask(scene="in-bin"))


@pytest.fixture(scope="module")
def place_result():
    return solve_lift(LiftTask(scene="place-table", place="on-table"))


def _exact_clearance(result):
    """The smallest clearance over the table's samples, recomputed with the numpy reference backend
    (independent of the compiled kernel the verification uses) for the whole-robot phases."""
    task, table = result.task, result.table
    ctx = phase_contexts(task.scene_obj(), collision_model(task), tuple(dict.fromkeys(table.phase.tolist())),
                         result.holds, task.place)
    worst = math.inf
    for name, c in ctx.items():
        if c.exempt is None:
            q = table.q[table.phase == name, :3]
            worst = min(worst, float(c.clearance.clearance(q, backend="numpy").min()))
    return worst


def test_lift_from_the_bin_verifies(bin_result):
    r = bin_result
    assert r.ok, r.reason
    assert [p.name for p in r.phases] == ["approach", "grasp", "lift-off", "lift"]
    # the load moves over during the grasp (a ramp, half done mid-dwell), at the torque-rate limit or below
    assert _payload_runs(r.table) == [("approach", 0.0, False), ("grasp", 5.0, True), ("lift-off", 10.0, False),
                                      ("lift", 10.0, False)]
    assert _max_torque_rate(r.table) <= r.task.torque_rate_nm_s * (1 + 1e-3)
    assert r.collision.ok and r.collision.min_clearance_m >= DEFAULT_MARGIN_M
    assert r.check().ok
    # the trajectory starts at the standing pose and passes through the grasp pose
    assert np.allclose(r.table.tcp[0], r.task.torso_model().fk(np.radians(r.task.stand_pose_deg)), atol=1e-9)
    grasp_rows = r.table.tcp[r.table.phase == "grasp"]
    assert np.allclose(grasp_rows, r.scene_plan.grasp_tcp, atol=1e-9)
    # the whole-robot phases keep the margin by the numpy reference distances too
    assert _exact_clearance(r) >= DEFAULT_MARGIN_M


def test_collision_check_sees_a_trajectory_turned_into_the_bin_wall(bin_result):
    """The dense re-check is not vacuous: the same samples turned by 8 deg about q1 put the payload
    into a bin wall and away from the object."""
    r = bin_result
    task, table = r.task, r.table
    ctx = phase_contexts(task.scene_obj(), collision_model(task), ("approach", "grasp", "lift-off", "lift"),
                         r.holds, None)
    q = table.q.copy()
    q[:, 0] += math.radians(8.0)
    bad = verify_collisions(table.t_s, table.phase, q, ctx, DEFAULT_MARGIN_M, anchors={"grasp": (0.55, 0.0, 0.2)})
    assert not bad.ok and bad.obstacle.startswith("bin-") and bad.min_clearance_m < DEFAULT_MARGIN_M
    assert bad.anchor is not None and bad.anchor[1] > 0.05


@pytest.mark.parametrize("phase", ["approach", "lift"])
def test_certified_clearance_is_a_lower_bound_at_every_sample(bin_result, phase):
    """Conservative advancement over the samples: every returned value is <= the exact clearance
    (numpy reference) of its sample, and the required margin holds."""
    from torso_planner.verify.scene_verify import certified_clearance
    r = bin_result
    ctx = phase_contexts(r.task.scene_obj(), collision_model(r.task), (phase,), r.holds, None)[phase]
    q = r.table.q[r.table.phase == phase, :3]
    ev = []
    bound = certified_clearance(ctx.clearance, q, DEFAULT_MARGIN_M, ev)
    exact = ctx.clearance.clearance(q, backend="numpy")
    assert (bound <= exact + 1e-9).all() and bound.min() >= DEFAULT_MARGIN_M
    assert len(ev) < len(q) / 3            # it skips: a real saving, not a per-sample loop
    # a required clearance above the exact one anywhere forces that sample to be evaluated
    strict = certified_clearance(ctx.clearance, q, float(exact.min()) + 1e-3)
    k = int(np.argmin(exact))
    assert strict[k] == pytest.approx(exact[k], abs=1e-9)


def test_swept_payload_bound_is_below_every_sample(bin_result):
    """The vertical phases' payload is first checked as one swept box: a lower bound of every
    sample's exact clearance (and the exact per-sample values when it falls below the margin)."""
    from torso_planner.verify.scene_verify import _payload_clearance, _payload_table
    r = bin_result
    ctx = phase_contexts(r.task.scene_obj(), collision_model(r.task), ("lift-off",), r.holds, None)["lift-off"]
    q = r.table.q[r.table.phase == "lift-off", :3]
    cl = ctx.clearance
    bound, _ = _payload_clearance(cl.model, cl.obstacles, q, ctx.hold, ctx.exempt, DEFAULT_MARGIN_M)
    parts = cl.model.parts(q, held=True, payload_offset_m=ctx.hold)
    exact, _ = _payload_table(parts.payload_centre, parts.payload_half_m, parts.yaw_rad, cl.obstacles, ctx.exempt)
    assert (bound <= exact + 1e-12).all() and bound.min() >= DEFAULT_MARGIN_M
    strict, _ = _payload_clearance(cl.model, cl.obstacles, q, ctx.hold, ctx.exempt, 10.0)   # cannot hold: exact
    assert np.array_equal(strict, exact)


def test_lift_from_under_the_table_verifies():
    r = solve_lift(LiftTask(scene="under-table"))
    assert r.ok, r.reason
    assert r.collision.min_clearance_m >= DEFAULT_MARGIN_M
    assert r.check().ok
    # the planned lift is not the straight segment: it draws the box out before it rises
    lift = next(p for p in r.scene_plan.phases if p.name == "lift")
    assert not lift.straight_valid and lift.path.shape[0] > 2


def test_place_on_the_table_switches_the_load_twice(place_result):
    r = place_result
    assert r.ok, r.reason
    names = [p.name for p in r.phases]
    assert names == ["approach", "grasp", "lift-off", "lift", "carry", "set-down", "release", "return"]
    runs = _payload_runs(r.table)
    assert [p for p, _, _ in runs] == names
    # the load goes on over the grasp and off over the release, ramps, not steps
    assert [(m, ramps) for _, m, ramps in runs] == [(0.0, False), (5.0, True), (10.0, False), (10.0, False),
                                                    (10.0, False), (10.0, False), (5.0, True), (0.0, False)]
    release = r.table.payload_kg[r.table.phase == "release"]
    assert np.all(np.diff(release) <= 0) and release[0] > 9.99 and release[-1] < 0.01
    assert _max_torque_rate(r.table) <= r.task.torque_rate_nm_s * (1 + 1e-3)
    assert r.collision.ok and r.check().ok
    # the release holds the payload at the place target: q1 faces it
    target = load_scene("place-table").place("on-table")
    q_rel = r.table.q[r.table.phase == "release"]
    assert np.allclose(q_rel[:, 0], math.atan2(target.centre_m[1], target.centre_m[0]), atol=1e-9)
    assert np.abs(r.table.dq[r.table.phase == "release"]).max() == 0.0


def test_empty_world_unchanged():
    """Without a scene the lift is today's: same phases, same samples as before scenes existed
    (duration and row count measured on the commit before LiftTask.scene, with the torque-rate
    limited retiming of that time, ``retime_method="smooth"``)."""
    r = solve_lift(LiftTask(retime_method="smooth"))
    assert r.ok
    assert [p.name for p in r.phases] == ["approach", "grasp", "lift"]
    assert len(r.table) == 3992
    assert r.table.t_s[-1] == pytest.approx(3.990169181141752, abs=1e-12)
    assert r.scene_plan is None and r.collision is None
    assert LiftTask().to_dict()["scene"] is None


def test_task_round_trips_with_a_scene_table(tmp_path):
    sc = load_scene("in-bin")
    t = LiftTask(scene=sc.as_dict())
    assert t.scene_obj() == sc
    again = LiftTask.from_dict(json.loads(json.dumps(t.to_dict())))
    assert again.scene_obj() == sc and again.place is None


@pytest.mark.parametrize("kw, words", [
    ({"scene": "no-such-scene"}, ["no-such-scene", "in-bin"]),
    ({"scene": "place-table", "place": "on-the-moon"}, ["on-the-moon", "on-table"]),
    ({"place": "on-table"}, ["place", "scene"]),
    ({"scene": "in-bin", "place": "on-table"}, ["on-table"]),
    ({"scene": 3}, ["scene"]),
])
def test_bad_scene_input_is_named(kw, words):
    with pytest.raises(InvalidInputError) as exc:
        LiftTask(**kw)
    assert all(w in str(exc.value) for w in words), str(exc.value)


def test_start_in_collision_is_a_status_naming_the_obstacle(tmp_path):
    """A box around the chest at the standing pose: START_INVALID naming it, no trajectory."""
    from torso_planner.world import Box, Scene, write_scene
    base = load_scene("in-bin")
    task = LiftTask(scene="in-bin")
    model = collision_model(task)
    q2, q3 = np.radians(task.stand_pose_deg)
    chest = model.parts(np.array([0.0, q2, q3])).chest_centre[0]
    cage = Box(name="cage", centre_m=tuple(float(v) for v in chest), size_m=(0.05, 0.05, 0.05))
    sc = Scene(name="caged", solids=base.solids + (cage,), object=base.object)
    path = write_scene(sc, tmp_path / "caged.toml")
    r = solve_lift(LiftTask(scene=str(path)))
    assert r.status is Status.START_INVALID and "cage" in r.reason and r.table is None
    out = tmp_path / "out"
    assert main(["lift", "--scene", str(path), "--out", str(out), "--no-figures"]) == 1
    assert not (out / "trajectory.csv").exists()


def test_cli_bad_scene_exits_2(tmp_path, capsys):
    assert main(["lift", "--scene", "no-such-scene", "--out", str(tmp_path / "a")]) == 2
    assert "no-such-scene" in capsys.readouterr().err
    assert main(["lift", "--scene", "place-table", "--place", "shelf-x", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "shelf-x" in err and "on-table" in err


# ------------------------------------------------------------------ CLI round trips and forgeries
@pytest.fixture(scope="module")
def bin_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("bin")
    assert main(["lift", "--scene", "in-bin", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def place_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("place")
    assert main(["lift", "--scene", "place-table", "--place", "on-table", "--out", str(out), "--no-figures"]) == 0
    return out


def test_cli_writes_the_scene_and_its_figure(bin_dir):
    side = json.loads((bin_dir / "trajectory.json").read_text())
    assert side["scene"] == load_scene("in-bin").as_dict()
    assert side["phases"] == ["approach", "grasp", "lift-off", "lift"]
    assert set(side["holds"]) == {"lift-off", "lift"}
    assert side["collision"]["ok"] and side["collision"]["min_clearance_m"] >= DEFAULT_MARGIN_M
    assert (bin_dir / "scene_side.png").stat().st_size > 10_000
    assert (bin_dir / "workspace.png").is_file()


def test_check_accepts_our_scene_outputs(bin_dir, place_dir, capsys):
    for d in (bin_dir, place_dir):
        assert main(["check", str(d / "trajectory.csv")]) == 0
        out = capsys.readouterr().out
        assert "collision clearance to the scene" in out and "scene: " in out
    assert main(["check", str(bin_dir / "trajectory.csv"), "--scene", "in-bin"]) == 0


def _copy(src, tmp_path, name):
    d = tmp_path / name
    shutil.copytree(src, d)
    return d


def _edit_csv(path, fn):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    hdr = rows[0]
    for r in rows[1:]:
        fn(hdr, r)
    with open(path, "w", newline="") as f:
        csv.writer(f).writerows(rows)


def test_check_rejects_a_trajectory_moved_into_an_obstacle(bin_dir, tmp_path, capsys):
    """q1 turned by 8 deg: torques, speeds and consistency are unchanged (q1 does not enter them),
    only the scene sees it."""
    d = _copy(bin_dir, tmp_path, "moved")

    def turn(hdr, r):
        j = hdr.index("q1_rad")
        r[j] = "%.12g" % (float(r[j]) + math.radians(8.0))
    _edit_csv(d / "trajectory.csv", turn)
    assert main(["check", str(d / "trajectory.csv")]) == 1
    out = capsys.readouterr().out
    assert "collision=" in out and ("'bin-left'" in out or "'bin-right'" in out), out
    assert "from the object" in out


def test_check_rejects_a_sidecar_scene_without_the_obstacle(bin_dir, tmp_path, capsys):
    d = _copy(bin_dir, tmp_path, "no-wall")
    side = json.loads((d / "trajectory.json").read_text())
    side["scene"]["box"] = [b for b in side["scene"]["box"] if b["name"] != "bin-back"]
    (d / "trajectory.json").write_text(json.dumps(side))
    assert main(["check", str(d / "trajectory.csv")]) == 2
    err = capsys.readouterr().err
    assert "'bin-back'" in err and "missing" in err


def test_check_against_another_scene_finds_its_obstacle(bin_dir, tmp_path, capsys):
    """--scene chooses the scene explicitly: a scene with a post in the lift's way is reported by name."""
    from torso_planner.world import Cylinder, Scene, write_scene
    base = load_scene("in-bin")
    r = json.loads((bin_dir / "trajectory.json").read_text())
    assert r["summary"]["status"] == "ok"
    post = Cylinder(name="post", centre_m=(0.42, 0.0, 1.45), radius_m=0.03, height_m=0.1)
    sc = Scene(name="in-bin-post", solids=base.solids + (post,), object=base.object)
    path = write_scene(sc, tmp_path / "post.toml")
    rc = main(["check", str(bin_dir / "trajectory.csv"), "--scene", str(path)])
    out = capsys.readouterr().out
    assert rc == 1 and "'post'" in out, out


def test_check_rejects_phases_relabelled_to_drop_the_payload_early(place_dir, tmp_path, capsys):
    """The carry relabelled as the return with no payload (torques recomputed to match): the
    phase sequence no longer is the task's, and the payload is missing where the task carries it."""
    d = _copy(place_dir, tmp_path, "early-drop")
    from torso_planner.workspace.cache import dynamics
    from torso_planner.verify.table import TrajectoryTable
    tab = TrajectoryTable.read_csv(d / "trajectory.csv")
    torso = LiftTask().torso_model()
    dyn0 = dynamics(torso, 0.0)
    sel = np.flatnonzero(tab.phase == "carry")
    tau = dyn0.inverse_dynamics(tab.q[sel, :3], tab.dq[sel, :3], tab.ddq[sel, :3])[:, 1:]
    rows = {int(k): tau[i] for i, k in enumerate(sel)}
    count = iter(range(len(tab)))

    def relabel(hdr, r):
        i = next(count)
        if i in rows:
            r[hdr.index("phase")] = "return"
            r[hdr.index("payload_kg")] = "0"
            r[hdr.index("tau2_nm")] = "%.6f" % rows[i][0]
            r[hdr.index("tau3_nm")] = "%.6f" % rows[i][1]
    _edit_csv(d / "trajectory.csv", relabel)
    assert main(["check", str(d / "trajectory.csv")]) == 1
    out = capsys.readouterr().out
    assert "task_match=" in out and "phase" in out


@pytest.mark.parametrize("objective", ["duration", "length"])
def test_the_tasks_objective_reaches_every_planned_phase(objective):
    """LiftTask(objective=...) is what OMPL optimizes in every planned phase of a scene lift."""
    from torso_planner.tasks.lift import LiftTask, solve_lift
    task = LiftTask(scene="in-bin", payload_kg=10.0, planner="BITstar", objective=objective, allow_direct=False,
                    time_limit_s=0.2)
    res = solve_lift(task)
    assert res.ok, res.reason
    planned = [p.plan for p in res.scene_plan.phases if p.plan is not None]
    assert planned and all(p.objective == objective for p in planned)
    assert all(math.isfinite(p.cost) for p in planned)
    assert LiftTask.from_dict(task.to_dict()) == task


def test_an_objective_needs_a_scene_and_a_known_name():
    from torso_planner.errors import InvalidInputError
    from torso_planner.tasks.lift import LiftTask
    with pytest.raises(InvalidInputError, match="objective.*planning in a scene"):
        LiftTask(objective="duration")
    with pytest.raises(InvalidInputError, match="objective"):
        LiftTask(scene="in-bin", objective="fastest")
    assert "objective" not in LiftTask().to_dict()            # tasks without one keep their ids


def test_a_place_target_in_a_scene_without_targets_says_so():
    from torso_planner.errors import InvalidInputError
    from torso_planner.tasks.lift import LiftTask
    with pytest.raises(InvalidInputError, match="scene 'in-bin' has no place targets"):
        LiftTask(scene="in-bin", place="on-table")


def test_a_lift_in_a_relative_scene_file_is_checked_from_another_directory(tmp_path, monkeypatch, capsys):
    """The sidecar records the scene file as given (relative); from elsewhere the file is not found, and the
    check is made against the scene table the sidecar records, saying so (D10)."""
    from torso_planner.world import load_scene
    from torso_planner.world.files import write_scene
    work = tmp_path / "work"
    work.mkdir()
    write_scene(load_scene("in-bin"), work / "bin.toml")
    monkeypatch.chdir(work)
    assert main(["lift", "--scene", "bin.toml", "--no-figures", "--out", "out"]) == 0
    capsys.readouterr()
    monkeypatch.chdir(tmp_path)
    rc = main(["check", "work/out/trajectory.csv"])
    out = capsys.readouterr().out
    assert rc == 0 and "'bin.toml' is not found" in out and "recorded in the sidecar" in out and "VALID" in out
    rc = main(["check", "work/out/trajectory.csv", "--scene", "work/bin.toml"])
    out = capsys.readouterr().out
    assert rc == 0 and "VALID" in out
