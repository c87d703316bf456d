"""The torso's collision geometry: sizes of the solids that stand for the robot (docs/scenes.md §2).

The robot is represented by four convex solids, all sized here and placed by the kinematics
(``torso_planner.world.robot_model``):

- a capsule around link l2 (q2 axis to q3 axis) and one around link l3 (q3 axis to the TCP);
- one box for chest, shoulders and head, fixed in the *chest frame*;
- the payload box held in the hands (during lift and place only), fixed in the chest frame.

The held payload is checked against the scene's obstacles and against the robot's own l2 and l3
capsules and chest block (with the extra ``SELF_MARGIN_M``); it touches the hands, which are not
modelled. The links and the chest are not checked against each other (the joint limits keep them
apart).

Chest frame: origin at the TCP (the q4 axis), ``forward`` along the sagittal direction the torso
faces (q1), ``lateral`` to the robot's left, ``up`` vertical. The chest never rotates in the
sagittal plane (q2 + q3 + q4 = 0), so the chest frame only translates with the TCP and turns with
q1. Every length is in metres.

Sources. The public ``rokin`` kinematic model of Justin puts the shoulder bases 0.19 m above,
0.088 m in front of and +-0.256 m beside the TCP; that fixes where the chest block must reach. The
link radii, the chest's depth and height, the head and the payload box are not published: they are
assumptions of this project, chosen to cover the housings with some room, and every one of them can
be changed in the robot description's ``[collision]`` table.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from torso_planner.errors import InvalidInputError
from torso_planner.model.shipped import justin_value
from torso_planner.validate import finite_scalar, numbers_table

SHOULDER_UP_M = 0.19
"""Shoulder bases above the TCP (public ``rokin`` model) [m]."""
SHOULDER_FORWARD_M = 0.088
"""Shoulder bases in front of the TCP (public ``rokin`` model) [m]."""
SHOULDER_LATERAL_M = 0.256
"""Shoulder bases beside the TCP, each side (public ``rokin`` model) [m]."""
SELF_MARGIN_M = 0.01
"""Self-clearance margin [m] (an assumption, docs/scenes.md §2): the held payload box keeps this much
*more* from the robot's own solids (the l2 and l3 capsules, the chest block) than the clearance the
caller asks of every pair (20 mm in the planner's edges and in ``torso check``: 30 mm then). A
payload-self pair counts its distance less this margin. The arms, which hold the payload and are not
modelled, are compliant: where the hands really hold the box may differ from the hold offset by
about a centimetre under load, an error the scene's obstacles share with the torso's tracking but
the robot's own body does not. Not a robot-file key (the robot files list every ``[collision]``
key); ``torso_planner.world.robot_model.RobotCollisionModel(self_margin_m=...)`` changes it."""


def _justin(key: str):
    return field(default_factory=lambda: float(justin_value("collision", key)))


@dataclass(frozen=True)
class CollisionGeometry:
    """Sizes [m] of the torso's collision solids (chest-frame offsets are relative to the TCP).

    Defaults: Justin's, the ``[collision]`` table of the shipped ``justin.toml`` (the one source of
    the numbers; the file's comments give the source of each: ``rokin`` facts, derived sizes and
    assumptions).

    Attributes:
        link2_radius_m, link3_radius_m: capsule radii of links l2 and l3 (the link housings).
        chest_forward_m, chest_up_m: centre of the chest/shoulders/head block (sized to reach past
            the shoulder bases of the ``rokin`` model, ``covers_shoulders``).
        chest_half_depth_m, chest_half_width_m, chest_half_height_m: half sizes of that block along
            ``forward``, ``lateral`` and ``up``.
        payload_forward_m, payload_up_m: centre of the held payload box when the caller does not
            give the grasp's own offset (the planner passes the offset the grasp actually produced).
        payload_half_depth_m, payload_half_width_m, payload_half_height_m: half sizes of the payload
            box along ``forward``, ``lateral`` (the reach model's hands hold it at its sides) and ``up``.
    """

    link2_radius_m: float = _justin("link2_radius_m")
    link3_radius_m: float = _justin("link3_radius_m")
    chest_forward_m: float = _justin("chest_forward_m")
    chest_up_m: float = _justin("chest_up_m")
    chest_half_depth_m: float = _justin("chest_half_depth_m")
    chest_half_width_m: float = _justin("chest_half_width_m")
    chest_half_height_m: float = _justin("chest_half_height_m")
    payload_forward_m: float = _justin("payload_forward_m")
    payload_up_m: float = _justin("payload_up_m")
    payload_half_depth_m: float = _justin("payload_half_depth_m")
    payload_half_width_m: float = _justin("payload_half_width_m")
    payload_half_height_m: float = _justin("payload_half_height_m")

    _POSITIVE = ("link2_radius_m", "link3_radius_m", "chest_half_depth_m", "chest_half_width_m",
                 "chest_half_height_m", "payload_half_depth_m", "payload_half_width_m", "payload_half_height_m")

    def __post_init__(self):
        for f in fields(self):
            v = finite_scalar(getattr(self, f.name), f.name, positive=f.name in self._POSITIVE)
            if abs(v) > 10.0:
                raise InvalidInputError(f.name, f"must be within +-10 m, got {v:g} m")
            object.__setattr__(self, f.name, v)

    @property
    def chest_half_extents_m(self) -> tuple[float, float, float]:
        """(forward, lateral, up) half sizes of the chest block [m]."""
        return (self.chest_half_depth_m, self.chest_half_width_m, self.chest_half_height_m)

    @property
    def payload_half_extents_m(self) -> tuple[float, float, float]:
        """(forward, lateral, up) half sizes of the payload box [m]."""
        return (self.payload_half_depth_m, self.payload_half_width_m, self.payload_half_height_m)

    def covers_shoulders(self) -> bool:
        """True when the chest block contains both shoulder bases of the ``rokin`` model."""
        return (abs(SHOULDER_FORWARD_M - self.chest_forward_m) <= self.chest_half_depth_m
                and SHOULDER_LATERAL_M <= self.chest_half_width_m
                and abs(SHOULDER_UP_M - self.chest_up_m) <= self.chest_half_height_m)

    def payload_chest_gap_m(self) -> float:
        """How far the payload box (at ``payload_forward_m``, ``payload_up_m``) is from the chest block
        along the axis that separates them best [m]; <= 0: they touch or overlap (both are centred
        laterally, so only forward and up can separate them)."""
        forward = (abs(self.payload_forward_m - self.chest_forward_m)
                   - self.payload_half_depth_m - self.chest_half_depth_m)
        up = abs(self.payload_up_m - self.chest_up_m) - self.payload_half_height_m - self.chest_half_height_m
        return max(forward, up)

    def payload_segment_distance_m(self, a, b) -> float:
        """Distance [m] from the payload box to the segment ``a``-``b`` of (forward, up) points in the chest
        frame (a link's axis; it lies in the sagittal plane, which the box spans); 0 when they meet."""
        return segment_box_distance((float(a[0]), float(a[1])), (float(b[0]), float(b[1])),
                                    (self.payload_forward_m, self.payload_up_m),
                                    (self.payload_half_depth_m, self.payload_half_height_m))

    def as_dict(self) -> dict:
        """{field: value} (the robot description's ``[collision]`` table)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, d) -> "CollisionGeometry":
        """Collision geometry from a table of its fields; unknown keys are refused by name, every
        value must be a number in metres (missing keys keep their defaults)."""
        return cls(**numbers_table(cls, d, "collision", lo=-10.0, hi=10.0, unit="m"))


def _point_box_distance(p, centre, half) -> float:
    return math.hypot(*(max(abs(p[i] - centre[i]) - half[i], 0.0) for i in range(2)))


def segment_box_distance(a, b, centre, half, iterations: int = 100) -> float:
    """Distance [m] between the segment ``a``-``b`` and the axis-aligned rectangle (``centre``, half sizes
    ``half``) in a plane; 0 when they meet. The distance to a convex set along a segment is convex in
    the segment parameter, so a ternary search finds its minimum (to ~1e-17 of the segment length)."""
    def at(t):
        return _point_box_distance((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])), centre, half)
    lo, hi = 0.0, 1.0
    for _ in range(iterations):
        m1, m2 = lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0
        if at(m1) <= at(m2):
            hi = m2
        else:
            lo = m1
    return min(at(0.0), at(1.0), at(0.5 * (lo + hi)))
