"""CollisionGeometry: defaults, round trip, refusal of bad tables."""
import pytest

from torso_planner.model.collision_geometry import CollisionGeometry
from torso_planner.errors import InvalidInputError


def test_defaults_cover_the_rokin_shoulders_and_round_trip():
    g = CollisionGeometry()
    assert g.covers_shoulders()
    assert CollisionGeometry.from_dict(g.as_dict()) == g
    assert CollisionGeometry.from_dict({}) == g
    assert CollisionGeometry.from_dict({"link2_radius_m": 0.1}).link2_radius_m == 0.1


def test_a_narrow_chest_does_not_cover_the_shoulders():
    assert not CollisionGeometry(chest_half_width_m=0.2).covers_shoulders()


@pytest.mark.parametrize("table, match", [
    ({"link4_radius_m": 0.1}, "unknown field.*link4_radius_m"),
    ({"link2_radius_m": "0.1"}, "collision.link2_radius_m: expected a number"),
    ({"link2_radius_m": True}, "collision.link2_radius_m"),
    ({"payload_half_width_m": 0.0}, "payload_half_width_m: must be > 0"),
    ({"chest_half_depth_m": -0.1}, "chest_half_depth_m: must be > 0"),
    ({"chest_up_m": 50.0}, r"collision.chest_up_m: must be in \[-10, 10\] m, got 50"),
    ({"chest_up_m": float("nan")}, "chest_up_m: must be finite"),
])
def test_bad_tables_are_refused_by_name(table, match):
    with pytest.raises(InvalidInputError, match=match):
        CollisionGeometry.from_dict(table)


def test_not_a_table():
    with pytest.raises(InvalidInputError, match="collision: expected a table"):
        CollisionGeometry.from_dict([0.1])
