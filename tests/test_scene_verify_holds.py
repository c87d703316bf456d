"""`torso check` derives the payload holds instead of trusting the sidecar (docs/scenes.md §7): the
carry offset is the robot's, every offset is within the arms' reach, blends run over their phases,
and the payload keeps clear of the robot's own body. Forgeries go through the CLI."""
import itertools
import json
import math
import shutil
from dataclasses import replace

import numpy as np
import pytest

from torso_planner.cli.main import main
from torso_planner.plan.scene_check import DEFAULT_MARGIN_M
from torso_planner.verify.holds import hold_of
from torso_planner.verify.phase_context import phase_contexts
from torso_planner.verify.scene_verify import verify_collisions
from torso_planner.verify.table import TrajectoryTable
from torso_planner.world import Box, Scene, load_scene, write_scene
from torso_planner.world.robot_model import RobotCollisionModel

MODEL = RobotCollisionModel.default()


@pytest.fixture(scope="module")
def bin_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("bin")
    assert main(["lift", "--scene", "in-bin", "--out", str(out), "--no-figures"]) == 0
    return out


@pytest.fixture(scope="module")
def place_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("place")
    assert main(["lift", "--scene", "place-table", "--place", "on-table", "--out", str(out), "--no-figures"]) == 0
    return out


def _forge(src, tmp_path, name, edit):
    d = tmp_path / name
    shutil.copytree(src, d)
    side = json.loads((d / "trajectory.json").read_text())
    edit(side["holds"])
    (d / "trajectory.json").write_text(json.dumps(side))
    return d / "trajectory.csv"


def test_our_outputs_pass_and_their_holds_follow_from_the_task(bin_dir, place_dir, capsys):
    for d in (bin_dir, place_dir):
        assert main(["check", str(d / "trajectory.csv")]) == 0
    capsys.readouterr()
    holds = json.loads((place_dir / "trajectory.json").read_text())["holds"]
    carry = [MODEL.geometry.payload_forward_m, MODEL.geometry.payload_up_m]
    assert holds["lift"]["offset_b"] == carry and holds["carry"]["offset_a"] == carry


def _post_scene(tab, holds, moved):
    """place-table without the box on the table, with a small post inside the carried payload box at
    some sample of the carry: the first (scanning 10 % to 70 % of the carry's blend, the box's centre
    and rear, bottom to top) where the real trajectory hits it with the payload alone and the payload
    at the moved offset keeps 20 mm from everything (so the forgery would pass a trusting re-check)."""
    sel = tab.phase == "carry"
    q = tab.q[sel, :3]
    hold = hold_of(holds["carry"])
    lam = hold.progress(np.column_stack([q[:, 0], MODEL.torso.fk(q[:, 1:3])]))
    base = load_scene("place-table")
    phases = tuple(dict.fromkeys(tab.phase.tolist()))
    forged = {k: dict(v) for k, v in holds.items()}
    forged["lift"]["offset_b"] = forged["carry"]["offset_a"] = moved
    # the same robot with the moved carry offset: the re-check as it would be if the sidecar were trusted
    trusting = replace(MODEL, geometry=replace(MODEL.geometry, payload_forward_m=moved[0], payload_up_m=moved[1]))
    for target, back, up in itertools.product(np.linspace(0.1, 0.7, 13), (0.12, 0.0), (-0.15, 0.0, 0.15)):
        k = int(np.argmin(np.abs(lam - target)))
        c = MODEL.parts(q[k:k + 1], held=True, payload_offset_m=hold).payload_centre[0]
        c = c - back * np.array([math.cos(q[k, 0]), math.sin(q[k, 0]), 0.0]) + [0.0, 0.0, up]     # inside the box
        post = Box(name="post", centre_m=tuple(float(v) for v in c), size_m=(0.04, 0.04, 0.06),
                   yaw_deg=math.degrees(q[k, 0]))
        sc = Scene(name="place-table-post", solids=tuple(s for s in base.solids if s.name != "box-on-table") + (post,),
                   object=base.object, places=base.places)
        real = verify_collisions(tab.t_s, tab.phase, tab.q, phase_contexts(sc, MODEL, phases, holds, "on-table"),
                                 DEFAULT_MARGIN_M)
        seen = verify_collisions(tab.t_s, tab.phase, tab.q, phase_contexts(sc, trusting, phases, forged, "on-table"),
                                 DEFAULT_MARGIN_M)
        if (real.part, real.obstacle, real.min_clearance_m) == ("payload", "post", 0.0) and seen.ok:
            return sc
    raise AssertionError("no post position where the real payload hits and the moved one clears")


def test_a_carry_hold_moved_forward_past_a_post_it_hits_is_refused(place_dir, tmp_path, capsys):
    """A post where the carried payload really passes; the sidecar's carry offset moved 0.3 m forward
    keeps the recorded payload more than the required 20 mm from it."""
    tab = TrajectoryTable.read_csv(place_dir / "trajectory.csv")
    holds = json.loads((place_dir / "trajectory.json").read_text())["holds"]
    moved = [MODEL.geometry.payload_forward_m + 0.3, MODEL.geometry.payload_up_m]
    path = write_scene(_post_scene(tab, holds, moved), tmp_path / "post.toml")

    def forward(h):
        h["lift"]["offset_b"] = moved
        h["carry"]["offset_a"] = moved
    assert main(["check", str(place_dir / "trajectory.csv"), "--scene", str(path)]) == 1
    out = capsys.readouterr().out
    assert "payload collides with obstacle 'post'" in out, out
    forged = _forge(place_dir, tmp_path, "forward", forward)
    assert main(["check", str(forged), "--scene", str(path)]) == 2
    err = capsys.readouterr().err
    assert "not at the robot's carry offset [0.4, -0.25] m" in err and "[0.7, -0.25]" in err, err


def test_a_grasp_hold_inside_the_chest_is_a_self_collision(bin_dir, tmp_path, capsys):
    """The grasp offset (lift-off and the lift's start, consistently) moved under the chest: the payload
    overlaps the robot's chest block, and it is no longer at the object."""
    inside = [0.25, -0.05]

    def under_chest(h):
        h["lift-off"]["offset_a"] = inside
        h["lift"]["offset_a"] = inside
    forged = _forge(bin_dir, tmp_path, "chest", under_chest)
    assert main(["check", str(forged)]) == 1
    out = capsys.readouterr().out
    assert "payload vs chest: 0.0 mm < 30.0 mm" in out and "self margin" in out, out
    assert "from the object" in out


@pytest.mark.parametrize("edit, words", [
    (lambda h: h["lift"]["state_a"].__setitem__(2, h["lift"]["state_a"][2] + 0.2),
     "the lift's payload hold must blend from the lift's first to its last sample"),
    (lambda h: h["lift"]["state_b"].__setitem__(1, 0.3),
     "the lift's payload hold must blend by height alone"),
])
def test_a_lift_blend_off_the_trajectory_is_refused(bin_dir, tmp_path, capsys, edit, words):
    forged = _forge(bin_dir, tmp_path, "blend", edit)
    assert main(["check", str(forged)]) == 1
    out = capsys.readouterr().out
    assert "payload placement" in out and words in out, out


def test_a_carry_blend_that_ends_elsewhere_is_refused(place_dir, tmp_path, capsys):
    def elsewhere(h):
        h["carry"]["state_b"][0] -= 0.5            # the blend ends half a radian before the carry does
    forged = _forge(place_dir, tmp_path, "carry-blend", elsewhere)
    assert main(["check", str(forged)]) == 1
    out = capsys.readouterr().out
    assert "the carry's payload hold must blend from the carry's first to its last sample" in out, out


def test_an_offset_out_of_the_arms_reach_is_refused(place_dir, tmp_path, capsys):
    far = [1.0, -0.2]

    def reach(h):
        h["carry"]["offset_b"] = far
        h["set-down"]["offset_a"] = far
    forged = _forge(place_dir, tmp_path, "reach", reach)
    assert main(["check", str(forged)]) == 2
    err = capsys.readouterr().err
    assert "out of the arms' reach" in err and "beyond the arms' reach 0.844 m" in err, err


@pytest.mark.parametrize("payload_kg", [0.0, 10.0])
def test_family_place_lifts_with_noise_pass_their_own_check(tmp_path, payload_kg):
    """A place-table scene with object noise (seed 0), always planned with OMPL: our own output passes
    the check through the CLI (exit 0)."""
    from torso_planner.world.families import generate
    scene_file = tmp_path / "place-table-s0.toml"
    write_scene(generate("place-table", 0, object_noise_m=0.02), scene_file)
    out = tmp_path / "out"
    assert main(["lift", "--scene", str(scene_file), "--place", "on-table", "--payload-kg", str(payload_kg),
                 "--no-direct", "--out", str(out), "--no-figures"]) == 0
    assert main(["check", str(out / "trajectory.csv")]) == 0


def test_blend_states_may_differ_from_the_phase_ends_by_the_sampling_offset_only():
    """A phase starts at rest between two table samples, so its first sample lies up to a dt^2 / 2 from
    the blend's recorded state (1.4e-6 m seen at 1 kHz): that passes, a blend moved by 5 mm does not."""
    from torso_planner.verify.holds import BLEND_TOL, hold_problems
    from torso_planner.world.payload import PayloadHold
    q = np.array([[0.3, -0.4, 1.2], [0.1, -0.2, 0.9], [-0.2, 0.1, 0.5]])
    s = np.column_stack([q[:, 0], MODEL.torso.fk(q[:, 1:3]).reshape(-1, 2)])
    g = MODEL.geometry
    carry, place = (g.payload_forward_m, g.payload_up_m), (0.35, -0.2)
    for shift, ok in ((1e-5, True), (0.5 * BLEND_TOL, True), (5e-3, False)):
        hold = PayloadHold(carry, place, tuple(s[0] + [0.0, shift, 0.0]), tuple(s[-1]))
        assert (hold_problems("carry", hold, MODEL, q) is None) is ok
