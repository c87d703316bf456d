"""Hostile input to scenes and their commands (D4, D5, D7, D12, D13 of the hostile-input review):
every refusal is one ``InvalidInputError`` naming the flag, file or key and the amount, made before
any large work; the overlap search of a scene gives exactly the results of testing every pair."""
from __future__ import annotations

import resource
import subprocess
import sys
import time

import numpy as np
import pytest
from robot_fixtures import MADE_UP_TOML

from torso_planner.cli.capability import _settings
from torso_planner.cli.main import main
from torso_planner.cli.scene import MAX_SEEDS, _params, _seeds
from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.model.reach import ReachModel
from torso_planner.model.robot_file import load_robot
from torso_planner.world import load_scene
from torso_planner.world.families import check_params
from torso_planner.world.scene import (
    MAX_PLACES,
    MAX_SOLIDS,
    PickObject,
    PlaceTarget,
    Scene,
)
from torso_planner.world.solids import (
    OVERLAP_TOL_M,
    Box,
    Cylinder,
    SolidIndex,
    overlap_depth,
)


def _cli(argv, capsys) -> tuple[int, str]:
    rc = main(argv)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err and "internal error" not in cap.err, cap.err
    return rc, cap.err


def _limit_memory():                  # the child may not take the machine down if a refusal comes too late
    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))


# ------------------------------------------------------------------------------ D4: --seeds
def test_a_huge_seed_range_is_refused_by_its_count_before_it_is_built(tmp_path):
    out = tmp_path / "fam"
    t0 = time.perf_counter()
    code = "import sys; from torso_planner.cli.main import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.run([sys.executable, "-c", code, "scene", "family", "in-bin", "--seeds", "0-10000000000",
                           "--out", str(out)], capture_output=True, text=True, timeout=120, check=False,
                          preexec_fn=_limit_memory)
    assert proc.returncode == 2 and time.perf_counter() - t0 < 60
    assert f"--seeds: '0-10000000000' is 10000000001 seeds; at most {MAX_SEEDS} are allowed" in proc.stderr
    assert not out.exists()


@pytest.mark.parametrize("text,match", [
    ("0-100000000", r"--seeds: '0-100000000' is 100000001 seeds; at most 100000 are allowed"),
    ("0-99999,100000", r"is 100001 seeds; at most 100000"),
    ("0,0", r"--seeds: seed 0 is given twice"),
    ("0-3,2", r"seed 2 is given twice"),
    ("99999999999999999999", r"--seeds: seeds must be in \[0, 9223372036854775807\]"),
    (",", r"--seeds: names no seed"),
    ("3-1", r"--seeds: expected N, A-B"),
])
def test_bad_seed_lists_are_refused_quickly(text, match):
    t0 = time.perf_counter()
    with pytest.raises(InvalidInputError, match=match):
        _seeds(text)
    assert time.perf_counter() - t0 < 1.0


def test_good_seed_lists_are_unchanged():
    assert _seeds("0") == [0] and _seeds("2-4,9") == [2, 3, 4, 9] and len(_seeds("0-99999")) == MAX_SEEDS


# ------------------------------------------------------------------------------ D12: family parameters
def test_a_parameter_given_twice_is_refused_by_name(tmp_path, capsys):
    with pytest.raises(InvalidInputError, match=r"--param: bin_size_m is given twice \(bin_size_m=0.5 and "
                                                r"'bin_size_m=0.6'\); give each parameter once"):
        _params(["bin_size_m=0.5", "bin_size_m=0.6"])
    rc, err = _cli(["scene", "family", "in-bin", "--param", "bin_size_m=0.5", "--param", "bin_size_m=0.6",
                    "--out", str(tmp_path / "f")], capsys)
    assert rc == 2 and "bin_size_m is given twice" in err and not (tmp_path / "f").exists()


@pytest.mark.parametrize("value,match", [
    (-5, r"family.params.bin_size_m: must be in \[0, 5\] m, got -5 \(in .*fam.toml\)"),
    (0, r"family.params.bin_size_m: 0 m: the 0.3 x 0.2 m object does not fit"),
])
def test_a_scene_files_family_record_goes_through_the_familys_checks(tmp_path, value, match):
    f = tmp_path / "fam.toml"
    f.write_text(f'name = "x"\n[family]\nname = "in-bin"\nseed = 0\nparams = {{bin_size_m = {value}}}\n')
    with pytest.raises(InvalidInputError, match=match):
        load_scene(f)
    with pytest.raises(InvalidInputError, match=match.replace("family.params.", "--param ").split(r" \(in")[0]):
        check_params("in-bin", {"bin_size_m": float(value)}, where="--param")


def test_a_family_record_names_an_unknown_family_or_parameter(tmp_path):
    f = tmp_path / "fam.toml"
    f.write_text('name = "x"\n[family]\nname = "attic"\nseed = 0\nparams = {}\n')
    with pytest.raises(InvalidInputError, match=r"family.name: unknown scene family 'attic'; choose one of .*in-bin"):
        load_scene(f)
    f.write_text('name = "x"\n[family]\nname = "in-bin"\nseed = 0\nparams = {colour = 1}\n')
    with pytest.raises(InvalidInputError, match=r"family.params: unknown parameter\(s\) colour of family 'in-bin'"):
        load_scene(f)


def test_negative_cli_parameters_name_the_flag(tmp_path, capsys):
    rc, err = _cli(["scene", "family", "in-bin", "--param", "bin_wall_height_m=0", "--out", str(tmp_path)], capsys)
    assert rc == 2 and "--param bin_wall_height_m: must be > 0 m, got 0" in err


# ------------------------------------------------------------------------------ D5: many solids
def _old_pairs(solids):
    """The validation before: every pair (i < j), in loop order."""
    return [(i, j, overlap_depth(a, b)) for i, a in enumerate(solids) for j, b in enumerate(solids)
            if j > i and overlap_depth(a, b) > OVERLAP_TOL_M]


def _old_first_error(solids, obj, places) -> str | None:
    """The message the old all-pairs ``Scene._validate`` raised first (names and the floor are fine here)."""
    for i, j, d in _old_pairs(solids)[:1]:
        return (f"scene: solids {solids[i].name!r} and {solids[j].name!r} overlap by {d * 1e3:.1f} mm "
                f"(solids may touch, not interpenetrate)")
    for box, what in [(obj.as_box(), "the object")] + [(obj.as_box(p.centre_m, p.name),
                                                        f"the object at place target {p.name!r}") for p in places]:
        for s in solids:
            d = overlap_depth(box, s)
            if d > OVERLAP_TOL_M:
                return f"scene: {what} is inside obstacle {s.name!r} (by {d * 1e3:.1f} mm)"
    return None


def _random_solids(rng, n):
    """Solids on a 5 cm grid (many exact contacts: stacked, side by side), turned by 0, 90, 45 deg or
    anything, with cylinders among them."""
    out = []
    for k in range(n):
        x, y = rng.integers(-12, 13, size=2) * 0.05
        z0 = rng.integers(0, 6) * 0.05
        h = rng.integers(1, 6) * 0.05
        if rng.random() < 0.25:
            out.append(Cylinder(f"c{k}", (x, y, z0 + h / 2), float(rng.integers(1, 5) * 0.025), h))
        else:
            yaw = float(rng.choice([0.0, 90.0, 45.0, rng.uniform(-180, 180)]))
            out.append(Box(f"b{k}", (x, y, z0 + h / 2), tuple(rng.integers(1, 6, size=2) * 0.05) + (h,), yaw))
    return out


def test_the_overlap_search_finds_exactly_the_pairs_of_the_all_pairs_loop():
    rng = np.random.default_rng(7)
    some, none = 0, 0
    for _ in range(120):
        solids = _random_solids(rng, int(rng.integers(2, 35)))
        new = list(SolidIndex(solids).pairs())
        assert new == _old_pairs(solids)                      # same pairs, same depths, same order
        some, none = some + bool(new), none + (not new)
        index, probe = SolidIndex(solids), _random_solids(rng, 1)[0]
        assert list(index.hits(probe)) == [(k, overlap_depth(probe, s)) for k, s in enumerate(solids)
                                           if overlap_depth(probe, s) > OVERLAP_TOL_M]
    assert some > 20 and none > 20                            # both outcomes were exercised


def test_a_scene_reports_the_same_first_error_as_the_all_pairs_loop():
    rng = np.random.default_rng(11)
    outcomes = set()
    for _ in range(150):
        solids = _random_solids(rng, int(rng.integers(1, 12)))
        obj = PickObject((float(rng.uniform(-0.6, 0.6)), float(rng.uniform(-0.6, 0.6)), 0.2), (0.1, 0.1, 0.4))
        places = tuple(PlaceTarget(f"p{k}", (float(rng.uniform(-0.6, 0.6)), 0.0, 0.5)) for k in range(2))
        expected = _old_first_error(solids, obj, places)
        try:
            Scene("x", tuple(solids), obj, places)
            got = None
        except InvalidInputError as exc:
            got = str(exc)
        assert got == expected
        outcomes.add(None if got is None else got.split(" ")[1])
    assert outcomes >= {None, "solids", "the"}


def _grid_scene(n: int) -> dict:
    return {"name": "many", "box": [{"name": f"b{k}", "centre_m": [2.0 + 0.3 * (k // 40), -6.0 + 0.3 * (k % 40), 0.1],
                                     "size_m": [0.1, 0.1, 0.2]} for k in range(n)]}


def test_a_scene_at_the_solid_limit_loads_in_well_under_a_second():
    t0 = time.perf_counter()
    sc = Scene.from_dict(_grid_scene(MAX_SOLIDS))
    assert len(sc.solids) == MAX_SOLIDS and time.perf_counter() - t0 < 1.0
    column = [Box(f"b{k}", (1.0, 0.0, 0.05 + 0.1 * k), (0.2, 0.2, 0.1)) for k in range(MAX_SOLIDS)]     # touching
    sticks = [Box(f"s{k}", (1 + 0.012 * k, -0.012 * k, 0.5), (3.0, 0.01, 1.0), 45.0) for k in range(MAX_SOLIDS)]
    for solids in (column, sticks):                # every bounding box meets many others: the all-pairs loop took 17-20 s
        t0 = time.perf_counter()
        Scene("x", tuple(solids))
        assert time.perf_counter() - t0 < 2.0


def test_more_solids_than_the_limit_are_refused_before_they_are_built(tmp_path, capsys):
    d = _grid_scene(MAX_SOLIDS + 1)
    d["box"][-1]["size_m"] = [0.0, 0.1, 0.2]        # degenerate: would be refused if it were built
    with pytest.raises(InvalidInputError, match=rf"scene: 501 solids \(boxes and cylinders\); at most {MAX_SOLIDS} "
                                                r"are allowed \(MAX_SOLIDS"):
        Scene.from_dict(d)
    with pytest.raises(InvalidInputError, match=r"scene: 501 solids"):
        Scene("x", tuple(Box(f"b{k}", (0.15 * k, 0.0, 0.1), (0.1, 0.1, 0.2)) for k in range(MAX_SOLIDS + 1)))
    lines = ['name = "many"'] + [f'[[box]]\nname = "b{k}"\ncentre_m = [{k * 0.03 - 50:.2f}, 0, 0.1]\nsize_m = [0.02, 0.1, 0.2]'
                                 for k in range(3000)]
    f = tmp_path / "many.toml"
    f.write_text("\n".join(lines) + "\n")
    t0 = time.perf_counter()
    rc, err = _cli(["scene", "show", str(f), "--out", str(tmp_path / "o")], capsys)
    assert rc == 2 and "scene: 3000 solids (boxes and cylinders); at most 500 are allowed" in err and "many.toml" in err
    assert time.perf_counter() - t0 < 10.0


def test_more_place_targets_than_the_limit_are_refused():
    d = {"name": "x", "object": {"centre_m": [0.5, 0, 0.2]},
         "place": [{"name": f"p{k}", "centre_m": [0.5, 0.0, 1.0 + k]} for k in range(MAX_PLACES + 1)]}
    with pytest.raises(InvalidInputError, match=rf"scene: 101 place targets; at most {MAX_PLACES} are allowed"):
        Scene.from_dict(d)


# ------------------------------------------------------------------------------ D7: --settings
def test_a_setting_with_too_many_fields_is_refused(tmp_path, capsys):
    with pytest.raises(InvalidInputError, match=r"--settings: '200:none:nominal:garbage' has 4 fields; expected "
                                                r"LIMIT\[:MARGINS\[:ROBUST\]\] \(at most 3, e.g. 200:none:nominal\)"):
        _settings("200:none:nominal:garbage")
    rc, err = _cli(["capability", "--settings", "200:none:nominal:garbage", "--out", str(tmp_path / "c")], capsys)
    assert rc == 2 and "has 4 fields" in err and not (tmp_path / "c").exists()
    assert [s.robust for s in _settings("200:none:nominal,200:none,200")] == [False, True, True]


# ------------------------------------------------------------------------------ D13: messages
def test_a_scene_without_place_targets_says_so(tmp_path, capsys):
    sc = Scene("bare", (), PickObject((0.55, 0.0, 0.2)))
    with pytest.raises(UnknownNameError, match=r"unknown place target 'on-table': scene 'bare' has no place targets"):
        sc.place("on-table")
    with pytest.raises(UnknownNameError, match=r"unknown solid 'table': scene 'bare' has no solids"):
        sc.solid("table")
    f = tmp_path / "bare.toml"
    f.write_text('name = "bare"\n[object]\ncentre_m = [0.55, 0, 0.2]\n')
    rc, err = _cli(["scene", "plan", str(f), "--place", "on-table", "--out", str(tmp_path / "p")], capsys)
    assert rc == 2 and "has no place targets" in err and "choose one of" not in err


def test_reach_errors_name_the_table_they_came_from(tmp_path):
    with pytest.raises(InvalidInputError, match=r"^robot.toml: reach.arm_reach_m: must be > 0, got 0$"):
        ReachModel.from_dict({"arm_reach_m": 0.0}, "robot.toml: reach")
    with pytest.raises(InvalidInputError, match=r"^reach.hand_lateral_m: 0.9 m must be below the arm reach"):
        ReachModel.from_dict({"hand_lateral_m": 0.9})
    f = tmp_path / "r0.toml"
    f.write_text(MADE_UP_TOML.replace("arm_reach_m = 0.8", "arm_reach_m = 0"))
    with pytest.raises(InvalidInputError, match=r"r0.toml: reach.arm_reach_m: must be > 0, got 0"):
        load_robot(f)


@pytest.mark.parametrize("state,match", [
    (["1e300", "0", "0"], "--state-deg: Q1 = 1e+300 deg: must be finite and in [-360, 360] deg"),
    (["0", "400", "0"], "--state-deg: Q2 = 400 deg"),
    (["0", "0", "nan"], "--state-deg: Q3 = nan deg"),
])
def test_a_bad_state_names_the_flag_and_the_value(tmp_path, capsys, state, match):
    rc, err = _cli(["scene", "show", "in-bin", "--state-deg", *state, "--out", str(tmp_path / "s")], capsys)
    assert rc == 2 and match in err and "robot.yaw_deg" not in err and not (tmp_path / "s").exists()
