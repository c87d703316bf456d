"""Clearance of the torso to a scene: one object, three backends (docs/scenes.md §2).

``SceneClearance(model, obstacles)`` answers, for joint states (q1, q2, q3) or TCP states
(q1, x, z), the minimum clearance [m] between the robot's solids (l2, l3 capsules, chest block, and
the payload box when ``held``) and the obstacles (scene solids and the floor), and which pair binds.
With the payload held, the payload-self pairs (payload box to the l2 and l3 capsules and to the chest
block, ``self_table``) count too, each as its distance less ``model.self_margin_m`` (they keep that
much more than the clearance asked of every pair; docs/scenes.md §2).

Backends: ``"kernel"`` (compiled per state, the default and the one the planner calls),
``"numpy"`` (batch reference, ``torso_planner.world.distance``), ``"coal"`` (``torso_planner.world.coal_backend``). A clearance
> 0 is the exact distance (a certified lower bound within 1e-12 m for cylinders); <= 0 means contact
or penetration.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.validate import as_points, expect_type

from torso_planner.world import kernel
from torso_planner.world.distance import distance_table, self_table
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.robot_model import RobotCollisionModel, RobotParts
from torso_planner.world.scene import Scene
from torso_planner.world.coal_backend import CoalDistances

log = logging.getLogger(__name__)

BACKENDS = ("kernel", "numpy", "coal")
DEFAULT_MARGIN_M = 0.02
"""Clearance every point of a planned path keeps from the obstacles [m] (an assumption of this project;
the planner's ``torso_planner.plan.scene_check`` and the re-check of ``torso check`` both use it)."""


@dataclass(frozen=True)
class Contact:
    """The binding pair at one state: ``clearance_m`` between robot ``part`` and ``obstacle``.

    For a payload-self pair (``self_margin_m`` not None) ``obstacle`` is the robot's own solid
    (``RobotParts.SELF_PAIRS``) and ``clearance_m`` is the counted clearance: the distance
    (``distance_m``) less the self margin [m]."""

    clearance_m: float
    part: str
    obstacle: str
    self_margin_m: float | None = None

    @property
    def self_pair(self) -> bool:
        return self.self_margin_m is not None

    @property
    def distance_m(self) -> float:
        """The distance of the pair [m] (for a self pair: the counted clearance plus the self margin)."""
        return self.clearance_m + (self.self_margin_m or 0.0)

    def describe(self) -> str:
        if self.self_pair:
            d = self.distance_m
            what = "touches" if d <= 0.0 else f"is {d * 1e3:.1f} mm from"
            return (f"{self.part} {what} the robot's {self.obstacle} (a self pair: counted "
                    f"{self.clearance_m * 1e3:.1f} mm, its distance less the {self.self_margin_m * 1e3:g} mm self margin)")
        if self.clearance_m <= 0.0:
            return f"{self.part} collides with {self.obstacle!r}"
        return f"{self.part} is {self.clearance_m * 1e3:.1f} mm from {self.obstacle!r}"


class SceneClearance:
    """Robot-scene clearance for one robot model, obstacle set and grasp state.

    Args:
        model: the robot's collision model.
        obstacles: packed obstacles (``Obstacles.from_scene``) or a ``Scene`` (its solids only).
        held: whether the payload box is held.
        payload_offset_m: (forward, up) of the held payload from the TCP [m], a ``torso_planner.world.payload.PayloadHold``
            (fixed or blended along a phase), or None: the geometry's default.
    """

    def __init__(self, model: RobotCollisionModel, obstacles, *, held: bool = False, payload_offset_m=None):
        expect_type(model, RobotCollisionModel, "model")
        if isinstance(obstacles, Scene):
            obstacles = Obstacles.from_scene(obstacles)
        expect_type(obstacles, Obstacles, "obstacles", "Obstacles or a Scene")
        self.model = model
        self.obstacles = obstacles
        self.held = bool(held)
        self.payload_offset_m = payload_offset_m
        self.params = model.kernel_params(held=self.held, payload_offset_m=payload_offset_m)
        self._boxes = np.ascontiguousarray(obstacles.boxes)
        self._cyls = np.ascontiguousarray(obstacles.cylinders)
        self._coal = None

    @property
    def kernel_args(self) -> tuple:
        """(params, boxes, cylinders): the trailing arguments of every ``torso_planner.world.kernel`` entry point."""
        return (self.params, self._boxes, self._cyls)

    # ----------------------------------------------------------------- fast scalar path
    def tcp_state(self, q1: float, x: float, z: float) -> float:
        """Clearance at one TCP state [m] (compiled; -inf when out of the links' reach)."""
        return kernel.clearance_tcp(q1, x, z, self.params, self._boxes, self._cyls)[0]

    def joint_state(self, q1: float, q2: float, q3: float) -> float:
        """Clearance at one joint state [m] (compiled)."""
        return kernel.clearance_joint(q1, q2, q3, self.params, self._boxes, self._cyls)[0]

    # ---------------------------------------------------------------------- batch API
    def parts(self, q, *, tcp: bool = False) -> RobotParts:
        kw = dict(held=self.held, payload_offset_m=self.payload_offset_m)
        return self.model.parts_tcp(q, **kw) if tcp else self.model.parts(q, **kw)

    def clearance(self, q, *, tcp: bool = False, backend: str = "kernel") -> np.ndarray:
        """Minimum clearance [m] at (3,) or (N, 3) states -> () or (N,).

        ``tcp``: states are (q1, x, z) instead of (q1, q2, q3). ``backend``: one of ``BACKENDS``.
        """
        arr, single = as_points(q, "q", width=3)
        if backend == "kernel":
            if tcp:
                out = kernel.clearance_tcp_batch(arr, self.params, self._boxes, self._cyls)
                if np.isneginf(out).any():
                    self.model.parts_tcp(arr)                            # raises naming the row
            else:
                out = kernel.clearance_joint_batch(arr, self.params, self._boxes, self._cyls)
        elif backend == "numpy":
            parts = self.parts(arr, tcp=tcp)
            out = np.minimum(distance_table(parts, self.obstacles).min(axis=(1, 2)),
                             self_table(parts).min(axis=1) - self.self_margin_m)
        elif backend == "coal":
            parts = self.parts(arr, tcp=tcp)
            co = self._coal_backend()
            out = np.minimum(co.clearance(parts), co.self_table(parts).min(axis=1) - self.self_margin_m)
        else:
            raise UnknownNameError("backend", backend, BACKENDS)
        return out[0] if single else out

    @property
    def self_margin_m(self) -> float:
        """The extra clearance of the payload-self pairs [m] (``model.self_margin_m``)."""
        return self.model.self_margin_m

    def table(self, q, *, tcp: bool = False, backend: str = "numpy") -> np.ndarray:
        """(N, 4, n_obstacles) clearance of every part to every obstacle [m] (numpy or coal)."""
        return self._table(q, tcp, backend, lambda parts: distance_table(parts, self.obstacles), "distance_table")

    def self_table(self, q, *, tcp: bool = False, backend: str = "numpy") -> np.ndarray:
        """(N, 3) distances [m] of the held payload to the robot's l2 capsule, l3 capsule and chest
        block (``RobotParts.SELF_PAIRS``; not less the self margin); +inf when nothing is held."""
        return self._table(q, tcp, backend, self_table, "self_table")

    def _table(self, q, tcp: bool, backend: str, numpy_table, coal_method: str) -> np.ndarray:
        parts = self.parts(q, tcp=tcp)
        if backend == "numpy":
            return numpy_table(parts)
        if backend == "coal":
            return getattr(self._coal_backend(), coal_method)(parts)
        raise UnknownNameError("backend", backend, ("numpy", "coal"))

    def contact(self, q, *, tcp: bool = False) -> Contact:
        """The binding (part, obstacle) pair at one state (3,) (compiled kernel)."""
        arr, single = as_points(q, "q", width=3)
        if not single:
            raise InvalidInputError("q", f"expected one state (3,), got shape {arr.shape}")
        s = arr[0]
        fn = kernel.clearance_tcp if tcp else kernel.clearance_joint
        c, p, o = fn(s[0], s[1], s[2], self.params, self._boxes, self._cyls)
        if p < 0:
            self.model.parts_tcp(arr)            # out of reach: raises naming the point
        if o >= self.obstacles.count:            # a payload-self pair
            return Contact(float(c), RobotParts.PART_NAMES[p], RobotParts.SELF_PAIRS[o - self.obstacles.count],
                           self.self_margin_m)
        return Contact(float(c), RobotParts.PART_NAMES[p], self.obstacles.names[o])

    def _coal_backend(self):
        if self._coal is None:
            self._coal = CoalDistances.for_model(self.model, self.obstacles)
        return self._coal
