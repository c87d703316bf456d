"""Scene families in which planning matters (docs/scenes.md §3): the straight TCP segment of the named
phases is blocked, the task is still solvable, the geometry is what the docstrings say, bad parameters
are refused by name."""
import math

import numpy as np
import pytest

from torso_planner.errors import InvalidInputError
from torso_planner.tasks.scene_task import plan_scene_task
from torso_planner.world.scene import support_of
from torso_planner.world import PickObject, Scene, load_scene
from torso_planner.world.families import BASE, BASE_HALF_WIDTH_M, SIDE_GAP_MIN_M, UNDER_TABLE_MIN_GAP_M, _table, generate, replay
from torso_planner.world.solids import overlap_depth

PLACE = {"place-table": "on-table", "place-shelf": "on-shelf"}
BLOCKED = {"mobile-base": {"lift"}, "place-table": {"lift", "carry"}, "place-shelf": {"lift", "carry"}}
"""The planned phases whose straight segment each family blocks (by design, docs/scenes.md §3)."""
NOISE = {"mobile-base": 0.02, "place-table": 0.02, "place-shelf": 0.02}   # the scenes sweep's noise


def _straight(scene, payload_kg=10.0):
    r = plan_scene_task(scene, payload_kg, place=PLACE.get(scene.name), time_limit_s=2.0)
    return r, {p.name: p.straight_valid for p in r.phases if p.plan is not None}


@pytest.mark.parametrize("name", sorted(BLOCKED))
def test_shipped_family_blocks_the_straight_segment_of_its_phases_and_is_solved(name):
    r, straight = _straight(load_scene(name))
    assert r.ok, r.reason
    assert {k for k, v in straight.items() if not v} == BLOCKED[name]
    assert r.straight_invalid_fraction >= 0.5


@pytest.mark.parametrize("name", sorted(BLOCKED))
@pytest.mark.parametrize("seed", [1, 2])
def test_noisy_family_members_keep_the_blocked_phases(name, seed):
    r, straight = _straight(generate(name, seed, object_noise_m=NOISE[name]), payload_kg=5.0)
    assert r.ok, r.reason
    assert not any(straight[p] for p in BLOCKED[name]), straight


def test_open_floor_is_the_control_with_every_straight_segment_free():
    r, straight = _straight(load_scene("open-floor"))
    assert r.ok and all(straight.values()) and r.straight_invalid_fraction == 0.0


@pytest.mark.parametrize("name, side", [("mobile-base", 1.0), ("place-table", -1.0), ("place-shelf", -1.0)])
def test_object_beside_the_base_faces_the_robot_and_keeps_its_gap(name, side):
    for seed in range(30):
        s = generate(name, seed, object_noise_m=NOISE[name])
        box = s.object.as_box()
        assert box.size_m == (0.2, 0.3, 0.4)                      # 0.30 m deep towards the robot, like the held box
        assert math.degrees(s.object.azimuth_rad) == pytest.approx(90.0 * side, abs=6.0)
        near = abs(box.centre_m[1]) - 0.5 * box.size_m[1]           # the face towards the base
        assert near - BASE_HALF_WIDTH_M >= SIDE_GAP_MIN_M - 1e-9
        assert support_of(s, box) == "floor"
    assert BASE.centre_m[1] + 0.5 * BASE.size_m[1] == pytest.approx(BASE_HALF_WIDTH_M)


def test_place_table_neighbour_box_stands_on_the_table_between_target_and_front():
    for h in (0.6, 0.7, 0.8):
        s = generate("place-table", 0, table_height_m=h)
        nb, target = s.solid("box-on-table"), s.place("on-table")
        assert support_of(s, nb) == "table-top"
        placed = s.object.as_box(target.centre_m)
        assert support_of(s, placed) == "table-top"
        gap = nb.centre_m[0] - 0.5 * nb.size_m[0] - (placed.centre_m[0] + 0.5 * placed.size_m[0])
        assert 0.025 <= gap <= 0.10                                # next to the target, on the side the carry comes from
        y_lo, y_hi = nb.centre_m[1] - 0.5 * nb.size_m[1], nb.centre_m[1] + 0.5 * nb.size_m[1]
        assert y_lo < placed.centre_m[1] < y_hi                   # level with the target along y
    assert generate("place-table", 0, neighbour_height_m=0.45).solid("box-on-table").z_range_m[1] == \
        pytest.approx(1.15)


def test_place_shelf_compartment_sizes_are_the_parameters():
    s = generate("place-shelf", 0, shelf_height_m=0.9, compartment_width_m=0.5, compartment_height_m=0.6)
    left, right, board, top = (s.solid(n) for n in ("shelf-left", "shelf-right", "shelf-board", "shelf-top-board"))
    assert (right.centre_m[0] - 0.5 * right.size_m[0]) - (left.centre_m[0] + 0.5 * left.size_m[0]) == \
        pytest.approx(0.5)
    assert top.z_range_m[0] - board.z_range_m[1] == pytest.approx(0.6)
    placed = s.object.as_box(s.place("on-shelf").centre_m)
    assert support_of(s, placed) == "shelf-board"
    assert top.z_range_m[0] - placed.z_range_m[1] == pytest.approx(0.2)


def test_under_table_minimum_height_is_where_the_lift_stops_starting_in_collision():
    lowest = 0.4 + 0.04 + UNDER_TABLE_MIN_GAP_M
    r = plan_scene_task(generate("under-table", 0, table_height_m=lowest), 10.0, time_limit_s=3.0)
    assert r.status.value != "start_invalid", r.reason
    # the same table 20 mm lower (the old default range's 0.50 m), built by hand past the family's check
    low = Scene("low-table", tuple([BASE] + _table("table", 0.60, 1.30, -0.50, 0.50, 0.50)),
                PickObject((0.56, 0.0, 0.2)))
    r = plan_scene_task(low, 10.0, time_limit_s=0.5)
    assert r.status.value == "start_invalid" and "table-top" in r.reason
    with pytest.raises(InvalidInputError, match=r"table_height_m: 0.5 m leaves no room: 60 mm .*\(table_height_m >= 0.52 m\)"):
        generate("under-table", 0, table_height_m=0.5)


def test_new_parameters_are_recorded_and_replayable():
    s = generate("place-shelf", 3, shelf_height_m=0.8, compartment_width_m=0.7, object_noise_m=0.02)
    assert s.family["params"] == {"shelf_height_m": 0.8, "compartment_width_m": 0.7, "compartment_height_m": 0.5,
                                  "object_distance_m": 0.55, "object_noise_m": 0.02}
    assert replay(s) == s and replay(generate("mobile-base", 5, object_noise_m=0.02)).object.centre_m != \
        generate("mobile-base", 6, object_noise_m=0.02).object.centre_m
    placed = [s.object.as_box(p.centre_m) for p in s.places]
    assert all(overlap_depth(b, o) <= 0.0 for b in placed for o in s.solids)


@pytest.mark.parametrize("name, params, match", [
    ("mobile-base", {"object_distance_m": 0.5}, r"object_distance_m: 0.5 m .* leaves 0 mm between the object and "
                                                r"the base's side .* at least 30 mm"),
    ("mobile-base", {"object_noise_m": 0.1}, r"object_distance_m: 0.55 m with object_noise_m 0.1 m leaves -50 mm"),
    ("place-shelf", {"object_distance_m": 0.74, "object_noise_m": 0.02}, r"beyond the 0.75 m reach band"),
    ("place-shelf", {"compartment_width_m": 0.25}, r"compartment_width_m: 0.25 m: the 0.2 m wide object needs at "
                                                   r"least 0.3 m"),
    ("place-shelf", {"compartment_height_m": 0.45}, r"compartment_height_m: 0.45 m: the 0.4 m tall object needs"),
    ("place-table", {"neighbour_height_m": 0.0}, r"neighbour_height_m: must be > 0 m, got 0"),
    ("place-table", {"table_height_m": 0.3}, r"table_height_m: must be >= 0.45 m"),
    ("place-table", {"shelf_height_m": 1.0}, r"unknown parameter\(s\) shelf_height_m of family 'place-table'"),
])
def test_bad_family_parameters_name_the_value(name, params, match):
    with pytest.raises(InvalidInputError, match=match):
        generate(name, 0, **params)


def test_every_family_member_of_the_sweep_grid_is_a_valid_scene():
    """The scenes sweep's grid (torso_planner/sweep/sweeps/scenes.toml) builds without error at 10 seeds."""
    grid = [("in-bin", {"bin_size_m": b, "bin_wall_height_m": w, "object_noise_m": 0.02})
            for b in (0.40, 0.45) for w in (0.45, 0.55)]
    grid += [("under-table", {"table_height_m": h, "object_noise_m": 0.02}) for h in (0.55, 0.65)]
    grid += [("place-table", {"table_height_m": h, "object_noise_m": 0.02}) for h in (0.60, 0.80)]
    grid += [("place-shelf", {"shelf_height_m": h, "object_noise_m": 0.02}) for h in (0.80, 1.10)]
    grid += [("mobile-base", {"object_noise_m": 0.02})]
    for name, params in grid:
        for seed in range(10):
            s = generate(name, seed, **params)
            assert s.object is not None and np.isfinite(s.object.centre_m).all()
