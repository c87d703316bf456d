"""Scene validation: degenerate and overlapping solids, objects inside obstacles, below the floor."""
import pytest

from torso_planner.errors import InvalidInputError
from torso_planner.world import Box, Cylinder, PickObject, PlaceTarget, Scene
from torso_planner.world.solids import overlap_depth


def box(name, c, s, yaw=0.0):
    return Box(name, c, s, yaw)


@pytest.mark.parametrize("make, match", [
    (lambda: box("a", (0, 0, 1), (0.0, 1, 1)), r"a.size_m: degenerate solid.*\[0.0, 1.0, 1.0\]"),
    (lambda: box("a", (0, 0, 1), (-1, 1, 1)), "degenerate solid"),
    (lambda: Cylinder("c", (0, 0, 1), 0.0, 1.0), "c.radius_m: degenerate solid"),
    (lambda: box("a", (0, 0, 1), (1, 1)), "a.size_m: expected 3 numbers"),
    (lambda: box("a", (0, 0, "1"), (1, 1, 1)), r"a.centre_m\[2\]: expected a number"),
    (lambda: box("a", (0, 0, float("nan")), (1, 1, 1)), "must be finite"),
])
def test_degenerate_or_malformed_solids(make, match):
    with pytest.raises(InvalidInputError, match=match):
        make()


def test_overlap_is_refused_touching_is_not():
    a = box("a", (0, 0, 0.5), (1, 1, 1))
    Scene("ok", (a, box("b", (1.0, 0, 0.5), (1, 1, 1))))                    # faces touch
    Scene("ok", (a, box("top", (0, 0, 1.1), (1, 1, 0.2))))                   # resting on top
    with pytest.raises(InvalidInputError, match=r"solids 'a' and 'b' overlap by 100.0 mm"):
        Scene("bad", (a, box("b", (0.9, 0, 0.5), (1, 1, 1))))
    with pytest.raises(InvalidInputError, match="solids 'a' and 'c' overlap"):
        Scene("bad", (a, Cylinder("c", (0.6, 0.0, 0.5), 0.2, 0.4)))


def test_rotated_boxes_overlap_exactly():
    a = box("a", (0, 0, 0.5), (1, 1, 1))
    b = box("b", (1.2, 0, 0.5), (1, 1, 1), yaw=45.0)   # corner reaches x = 1.2 - 0.7071 = 0.4929 < 0.5
    assert overlap_depth(a, b) == pytest.approx(0.5 - (1.2 - 0.5 ** 0.5), abs=1e-9)
    c = box("c", (1.22, 0, 0.5), (1, 1, 1), yaw=45.0)
    assert overlap_depth(a, c) < 0
    # a cross: no corner of either inside the other, but they overlap
    assert overlap_depth(box("h", (0, 0, 0.5), (2, 0.2, 1)), box("v", (0, 0, 0.5), (0.2, 2, 1))) > 0


def test_cylinder_pairs():
    a = Cylinder("a", (0, 0, 0.5), 0.5, 1.0)
    assert overlap_depth(a, Cylinder("b", (0.9, 0, 0.5), 0.5, 1.0)) == pytest.approx(0.1)
    assert overlap_depth(a, Cylinder("b", (0.9, 0, 1.5), 0.5, 1.0)) == pytest.approx(0.0)
    # disc near a box corner: the distance to the corner decides, not the axis-aligned overlap
    b = box("b", (0, 0, 0.5), (1, 1, 1))
    assert overlap_depth(b, Cylinder("c", (0.8, 0.8, 0.5), 0.4, 1.0)) == pytest.approx(0.4 - 0.3 * 2 ** 0.5)


def test_below_floor_and_object_inside_obstacle():
    with pytest.raises(InvalidInputError, match=r"solid 'a' reaches 100.0 mm below the floor"):
        Scene("bad", (box("a", (0, 0, 0.4), (1, 1, 1)),))
    wall = box("wall", (0.5, 0, 0.15), (0.1, 1, 0.3))
    with pytest.raises(InvalidInputError, match=r"the object is inside obstacle 'wall' \(by 50.0 mm\)"):
        Scene("bad", (wall,), PickObject((0.65, 0.0, 0.2), (0.3, 0.2, 0.4)))
    with pytest.raises(InvalidInputError, match="the object reaches"):
        Scene("bad", (), PickObject((0.65, 0.0, 0.1)))
    with pytest.raises(InvalidInputError, match="place target 'p' is inside obstacle 'wall'"):
        Scene("bad", (wall,), PickObject((1.0, 0.0, 0.2)), (PlaceTarget("p", (0.5, 0.0, 0.2)),))


def test_names_are_unique_and_places_need_an_object():
    a = box("a", (0, 0, 0.5), (1, 1, 1))
    with pytest.raises(InvalidInputError, match="name 'a' is used twice"):
        Scene("bad", (a, box("a", (3, 0, 0.5), (1, 1, 1))))
    with pytest.raises(InvalidInputError, match="place targets need an"):
        Scene("bad", (), None, (PlaceTarget("p", (0, 1, 0.5)),))


@pytest.mark.parametrize("table, match", [
    ({"name": "x", "obstacles": []}, r"scene: unknown key\(s\) obstacles"),
    ({"name": "x", "box": [{"name": "a", "centre_m": [0, 0, 1]}]}, r"box\[0\].size_m: missing"),
    ({"name": "x", "box": {"name": "a"}}, r"expected an array of tables \(\[\[box\]\]\)"),
    ({"box": []}, "scene.name: missing"),
    ({"name": "x", "object": {"centre_m": [0.5, 0, 0.2], "mass": 3}}, r"object: unknown key\(s\) mass"),
    ({"name": "x", "family": {"name": "f", "seed": 1.5}}, "family.seed: expected an integer"),
])
def test_from_dict_errors(table, match):
    with pytest.raises(InvalidInputError, match=match):
        Scene.from_dict(table)
