"""The torso's collision solids placed in 3-D for a state (docs/scenes.md §2).

Base frame: origin on the floor on the q1 (vertical) axis, z up. The q2 (hip) axis is
``hip_height_m`` above the floor on the q1 axis (the reach model's ``hip_height_m``). q1 turns the
sagittal plane: its forward direction is e(q1) = (cos q1, sin q1, 0). In that plane the kinematics
of ``torso_planner.model.torso`` apply: the elbow (q3 axis) is l2 (sin q2, cos q2) from the hip, the TCP is
``Torso.fk``. The chest frame (``torso_planner.model.collision_geometry``) has its origin at the TCP, axes
(e, lateral, up) with lateral = (-sin q1, cos q1, 0).

States are batch-first: ``q`` of shape (3,) or (N, 3) holding (q1, q2, q3) [rad], or TCP states
(q1 [rad], x [m], z [m]) with ``x, z`` relative to the hip axis in the sagittal plane (the
planner's state).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from torso_planner.model.collision_geometry import SELF_MARGIN_M, CollisionGeometry
from torso_planner.errors import InvalidInputError
from torso_planner.model.torso import Torso
from torso_planner.validate import as_points, expect_type, finite_scalar
from torso_planner.model.reach import ReachModel
from torso_planner.world.payload import PayloadHold


@dataclass(frozen=True)
class RobotParts:
    """The robot's solids for N states (all positions in the base frame [m]).

    Attributes:
        hip, elbow, tcp: (N, 3) capsule end points (l2 = hip-elbow, l3 = elbow-tcp).
        link_radii_m: (2,) radii of the l2 and l3 capsules.
        yaw_rad: (N,) q1, the yaw of the chest and payload boxes.
        chest_centre: (N, 3); chest_half_m: (3,) half sizes (forward, lateral, up).
        payload_centre: (N, 3) or None when nothing is held; payload_half_m: (3,).
    """

    hip: np.ndarray
    elbow: np.ndarray
    tcp: np.ndarray
    link_radii_m: np.ndarray
    yaw_rad: np.ndarray
    chest_centre: np.ndarray
    chest_half_m: np.ndarray
    payload_centre: np.ndarray | None
    payload_half_m: np.ndarray

    @property
    def n(self) -> int:
        return self.hip.shape[0]

    PART_NAMES = ("link l2", "link l3", "chest", "payload")
    SELF_PAIRS = ("link l2", "link l3", "chest")
    """The robot solids the held payload is checked against (``torso_planner.world.distance.self_table``'s columns)."""


@dataclass(frozen=True)
class RobotCollisionModel:
    """Places the solids of a ``CollisionGeometry`` for torso states.

    Args:
        torso: the kinematic model (l2, l3).
        geometry: the collision solids' sizes.
        hip_height_m: height of the q2 axis above the floor [m] (``ReachModel.hip_height_m``).
        self_margin_m: extra clearance the held payload keeps from the robot's own solids [m]
            (``torso_planner.model.collision_geometry.SELF_MARGIN_M``): a payload-self pair counts its
            distance less this.
        reach: the arms' reach model (``torso_planner.model.reach.ReachModel``) the hold offsets must lie in,
            or None (the robot's, else the default one); ``default`` records the one it was given.
    """

    torso: Torso
    geometry: CollisionGeometry = CollisionGeometry()
    hip_height_m: float = ReachModel().hip_height_m
    self_margin_m: float = SELF_MARGIN_M
    reach: object = None

    def __post_init__(self):
        expect_type(self.torso, Torso, "torso")
        expect_type(self.geometry, CollisionGeometry, "geometry")
        object.__setattr__(self, "hip_height_m", finite_scalar(self.hip_height_m, "hip_height_m", positive=True))
        object.__setattr__(self, "self_margin_m", finite_scalar(self.self_margin_m, "self_margin_m", nonnegative=True))
        if self.reach is None:
            object.__setattr__(self, "reach", getattr(self.torso, "reach", None) or ReachModel())

    @classmethod
    def default(cls, torso: Torso | None = None, reach=None) -> "RobotCollisionModel":
        """The model of a robot: its description's collision geometry (``Torso.collision``, else the
        defaults) and hip height (``reach``, else the robot's reach model, else the default one)."""
        torso = Torso.justin() if torso is None else torso
        if reach is None:
            reach = getattr(torso, "reach", None) or ReachModel()
        geometry = getattr(torso, "collision", None) or CollisionGeometry()
        return cls(torso, geometry, reach.hip_height_m, reach=reach)

    def holding(self, size_m, yaw_rad: float = 0.0, q1_rad: float = 0.0) -> "RobotCollisionModel":
        """This model with the held payload box replaced by the object the hands hold.

        Args:
            size_m: (3,) full sizes [m] of the object's box along its own axes (x, y, z).
            yaw_rad: the box's yaw about the vertical in the base frame [rad] (0: world axes).
            q1_rad: the torso's q1 at the grasp [rad]; from then on the box turns with the chest.

        The held box is the object's box seen in the chest frame at the grasp, i.e. turned by
        ``yaw_rad - q1_rad`` about the vertical. The robot's solids are axis-aligned in the chest
        frame, so the held box is that turned box's bounding box in the chest frame: half sizes
        (|c| a + |s| b, |s| a + |c| b, h) for half sizes (a, b, h) of the object. This is exact when
        the relative yaw is a multiple of 90 deg (the sizes swap at 90 deg) and covers the object
        otherwise: every clearance computed with it is a lower bound of the object's true clearance.
        """
        arr, single = as_points(size_m, "size_m", width=3)
        if not single:
            raise InvalidInputError("size_m", f"expected one size (x, y, z) [m], got shape {arr.shape}")
        a, b, h = (0.5 * float(v) for v in arr[0])
        if min(a, b, h) <= 0.0:
            raise InvalidInputError("size_m", f"every size must be > 0 m, got {arr[0].tolist()}")
        rel = finite_scalar(yaw_rad, "yaw_rad") - finite_scalar(q1_rad, "q1_rad")
        c, s = abs(math.cos(rel)), abs(math.sin(rel))
        c, s = (0.0 if c < 1e-12 else c), (0.0 if s < 1e-12 else s)   # exact at multiples of 90 deg
        geometry = replace(self.geometry, payload_half_depth_m=c * a + s * b, payload_half_width_m=s * a + c * b,
                           payload_half_height_m=h)
        return replace(self, geometry=geometry)

    def holding_object(self, obj) -> "RobotCollisionModel":
        """This model holding a scene's object (``torso_planner.world.PickObject``: a box turned by
        its ``yaw_deg``, grasped with the torso facing it, q1 = its azimuth); None keeps the robot
        file's payload box."""
        if obj is None:
            return self
        return self.holding(obj.size_m, math.radians(obj.yaw_deg), obj.azimuth_rad)

    def held_box_dict(self) -> dict:
        """The held payload box as recorded in a sidecar: full sizes (forward, lateral, up) [m] in
        the chest frame and the default hold offset (forward, up) [m]."""
        g = self.geometry
        return {"size_chest_m": [2.0 * v for v in g.payload_half_extents_m],
                "offset_m": [g.payload_forward_m, g.payload_up_m]}

    def hold(self, payload_offset_m=None):
        """The payload hold: a ``torso_planner.world.payload.PayloadHold`` as given, a fixed one at (forward, up) [m],
        or (None) the geometry's default offset."""
        if isinstance(payload_offset_m, PayloadHold):
            return payload_offset_m
        if payload_offset_m is None:
            return PayloadHold((self.geometry.payload_forward_m, self.geometry.payload_up_m))
        arr, single = as_points(payload_offset_m, "payload_offset_m", width=2)
        if not single:
            raise InvalidInputError("payload_offset_m", f"expected (forward, up) [m], got shape {arr.shape}")
        return PayloadHold((float(arr[0, 0]), float(arr[0, 1])))

    def parts(self, q, *, held: bool = False, payload_offset_m=None) -> RobotParts:
        """The solids for joint states ``q`` (3,) or (N, 3) = (q1, q2, q3) [rad]."""
        arr, _ = as_points(q, "q", width=3)
        tcp_xz = self.torso.fk(arr[:, 1:3]).reshape(-1, 2)
        return self._place(arr[:, 0], arr[:, 1], tcp_xz, held, payload_offset_m)

    def parts_tcp(self, s, *, held: bool = False, payload_offset_m=None) -> RobotParts:
        """The solids for TCP states ``s`` (3,) or (N, 3) = (q1 [rad], x [m], z [m]); IK on q3 >= 0.

        Raises InvalidInputError when a TCP point is out of the links' reach.
        """
        arr, _ = as_points(s, "s", width=3)
        q, ok = self.torso.ik(arr[:, 1:3])
        q = q.reshape(-1, 2)
        ok = np.asarray(ok).reshape(-1)
        if not ok.all():
            i = int(np.flatnonzero(~ok)[0])
            raise InvalidInputError("s", f"TCP point {arr[i, 1:].tolist()} (row {i}) is out of the links' reach")
        return self._place(arr[:, 0], q[:, 0], arr[:, 1:3], held, payload_offset_m)

    def _place(self, q1, q2, tcp_xz, held, payload_offset_m) -> RobotParts:
        g = self.geometry
        n = q1.shape[0]
        e = np.stack([np.cos(q1), np.sin(q1), np.zeros(n)], axis=1)
        up = np.array([0.0, 0.0, 1.0])
        hip = np.tile([0.0, 0.0, self.hip_height_m], (n, 1))
        elbow = hip + self.torso.l2_m * (np.sin(q2)[:, None] * e + np.cos(q2)[:, None] * up)
        tcp = hip + tcp_xz[:, :1] * e + tcp_xz[:, 1:2] * up
        chest = tcp + g.chest_forward_m * e + g.chest_up_m * up
        payload = None
        if held:
            off = self.hold(payload_offset_m).offsets(np.column_stack([q1, tcp_xz]))
            payload = tcp + off[:, :1] * e + off[:, 1:2] * up
        return RobotParts(hip=hip, elbow=elbow, tcp=tcp, link_radii_m=np.array([g.link2_radius_m, g.link3_radius_m]),
                          yaw_rad=np.asarray(q1, float), chest_centre=chest,
                          chest_half_m=np.array(g.chest_half_extents_m), payload_centre=payload,
                          payload_half_m=np.array(g.payload_half_extents_m))

    @property
    def carry_offset_m(self) -> tuple[float, float]:
        """(forward, up) of the payload carried between the lift and the place [m] (the geometry's
        ``payload_forward_m``, ``payload_up_m``)."""
        return (self.geometry.payload_forward_m, self.geometry.payload_up_m)

    def reach_problem(self, offset_m) -> str | None:
        """None when the hands can hold the payload centre at ``offset_m`` (forward, up) [m] from the
        TCP: within the arms' reach disc, |offset - shoulder midpoint| <= sqrt(reach^2 - lateral^2)
        (``torso_planner.model.reach``: the grasp point seen from the shoulders); else how far outside."""
        r = self.reach
        f, u = (float(v) for v in offset_m)
        radius = math.sqrt(r.arm_reach_m ** 2 - r.hand_lateral_m ** 2)
        d = math.hypot(f - r.shoulder_forward_m, u - r.shoulder_up_m)
        if d <= radius + 1e-9:
            return None
        return (f"the payload centre at ({f:.3f}, {u:.3f}) m from the TCP is {d:.3f} m from the shoulder midpoint "
                f"({r.shoulder_forward_m:g}, {r.shoulder_up_m:g}) m, {(d - radius) * 1e3:.1f} mm beyond the arms' "
                f"reach {radius:.3f} m")

    def kernel_params(self, *, held: bool = False, payload_offset_m=None) -> np.ndarray:
        """The (26,) parameter vector of the compiled kernel (``torso_planner.world.kernel``), in its documented order."""
        g = self.geometry
        hold = self.hold(payload_offset_m)
        fwd, u = hold.offset_a
        return np.array([self.hip_height_m, self.torso.l2_m, self.torso.l3_m, g.link2_radius_m, g.link3_radius_m,
                         g.chest_forward_m, g.chest_up_m, *g.chest_half_extents_m,
                         fwd, u, *g.payload_half_extents_m, 1.0 if held else 0.0, *hold.kernel_params(), self.self_margin_m])
