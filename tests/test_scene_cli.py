"""``torso scene`` (torso_cli/scene.py) through its own parser: show, list, family, bad input."""
import argparse

import pytest

from torso_planner.errors import InvalidInputError, TorsoError, UnknownNameError
from torso_planner.world import load_scene
from torso_planner.world.families import replay
from torso_planner.cli import scene as scene_cli


def _run(argv):
    p = argparse.ArgumentParser(prog="torso")
    sub = p.add_subparsers(dest="command", required=True)
    scene_cli.register(sub)
    a = p.parse_args(argv)
    return a.func(a)


def test_show_writes_both_views_and_reports_the_clearance(tmp_path, capsys):
    assert _run(["scene", "show", "under-table", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "6 solids + floor" in out and "mm from" in out
    for view in ("side", "top"):
        f = tmp_path / f"under-table-{view}.png"
        assert f.is_file() and f.stat().st_size > 10_000


def test_show_a_file_with_a_state_in_collision(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text('name = "wall"\n[[box]]\nname = "wall"\ncentre_m = [0.3, 0, 1.2]\nsize_m = [0.1, 1, 0.5]\n')
    assert _run(["scene", "show", str(f), "--out", str(tmp_path), "--state-deg", "0", "30", "20", "--held",
                 "--format", "svg"]) == 0
    assert "collides with 'wall'" in capsys.readouterr().out
    assert (tmp_path / "wall-side.svg").is_file()


def test_list_and_family(tmp_path, capsys):
    assert _run(["scene", "list"]) == 0
    out = capsys.readouterr().out
    assert "in-bin" in out and "bin_size_m=0.45" in out
    assert _run(["scene", "family", "under-table", "--seeds", "0-2,7", "--param", "table_height_m=0.6",
                 "--param", "object_noise_m=0.02", "--out", str(tmp_path)]) == 0
    files = sorted(tmp_path.glob("under-table-s*.toml"))
    assert [f.name for f in files] == ["under-table-s0.toml", "under-table-s1.toml", "under-table-s2.toml",
                                       "under-table-s7.toml"]
    s = load_scene(files[-1])
    assert s.family["seed"] == 7 and replay(s) == s


@pytest.mark.parametrize("argv, exc, match", [
    (["scene", "show", "attic"], UnknownNameError, "unknown scene 'attic'"),
    (["scene", "family", "attic"], UnknownNameError, "unknown scene family"),
    (["scene", "family", "in-bin", "--seeds", "3-1"], InvalidInputError, "--seeds"),
    (["scene", "family", "in-bin", "--seeds", "x"], InvalidInputError, "--seeds"),
    (["scene", "family", "in-bin", "--param", "bin_size_m"], InvalidInputError, "KEY=VALUE"),
    (["scene", "family", "in-bin", "--param", "shelf_height_m=1"], InvalidInputError, "unknown parameter"),
    (["scene", "family", "in-bin", "--param", "bin_size_m=nan"], InvalidInputError, "must be finite"),
])
def test_bad_input_is_a_torso_error(tmp_path, argv, exc, match):
    with pytest.raises(exc, match=match) as e:
        _run(argv + ["--out", str(tmp_path)])
    assert isinstance(e.value, TorsoError)         # torso_planner.cli.main turns it into exit code 2


def test_plan_writes_phases_and_a_figure(tmp_path, capsys):
    import json
    assert _run(["scene", "plan", "under-table", "--planner", "KPIECE1", "--seed", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "lift-off" in out and "straight invalid" in out
    d = json.loads((tmp_path / "phases.json").read_text())
    assert d["status"] == "ok" and [p["name"] for p in d["phases"]] == ["approach", "lift-off", "lift"]
    assert len(d["phases"][2]["path"]) >= 3 and (tmp_path / "under-table-plan-side.png").is_file()


def test_plan_failure_is_exit_1_and_bad_flags_are_errors(tmp_path, capsys):
    f = tmp_path / "cage.toml"
    f.write_text('name = "cage"\n[[box]]\nname = "cage"\ncentre_m = [0, 0, 1.6]\nsize_m = [0.3, 0.3, 0.2]\n'
                 '[object]\ncentre_m = [0.55, 0, 0.2]\n')
    assert _run(["scene", "plan", str(f), "--out", str(tmp_path)]) == 1
    assert "start_invalid" in capsys.readouterr().out
    with pytest.raises(InvalidInputError, match="--margin-mm"):
        _run(["scene", "plan", "in-bin", "--margin-mm", "-1", "--out", str(tmp_path)])
    with pytest.raises(UnknownNameError, match="place target"):
        _run(["scene", "plan", "in-bin", "--place", "shelf", "--out", str(tmp_path)])
