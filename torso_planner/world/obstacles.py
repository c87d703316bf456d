"""A scene's obstacles packed as arrays for the distance backends (docs/scenes.md §2).

``Obstacles.boxes``: (M, 8) rows (cx, cy, cz, hx, hy, hz, cos yaw, sin yaw) [m];
``Obstacles.cylinders``: (K, 5) rows (cx, cy, cz, radius, half height) [m]; the floor z = 0 is
always an obstacle (index M + K in the distance tables, named ``floor``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.validate import expect_type

from torso_planner.world.scene import Scene
from torso_planner.world.solids import Box, Cylinder


@dataclass(frozen=True)
class Obstacles:
    """Packed obstacles; ``names`` has M + K + 1 entries (boxes, cylinders, then ``floor``)."""

    boxes: np.ndarray
    cylinders: np.ndarray
    names: tuple[str, ...]

    @classmethod
    def from_scene(cls, scene: Scene, *, object_centre_m=None, include_object: bool = False) -> "Obstacles":
        """The scene's solids; with ``include_object`` also the object to pick (at ``object_centre_m``,
        default its own centre) -- an obstacle for the torso until it is held."""
        expect_type(scene, Scene, "scene")
        solids = list(scene.solids)
        if include_object:
            if scene.object is None:
                raise InvalidInputError("include_object", f"scene {scene.name!r} has no object")
            solids.append(scene.object.as_box(object_centre_m))
        return cls.from_solids(solids)

    @classmethod
    def from_solids(cls, solids) -> "Obstacles":
        boxes = [s for s in solids if isinstance(s, Box)]
        cyls = [s for s in solids if isinstance(s, Cylinder)]
        b = np.array([[*s.centre_m, *(0.5 * np.asarray(s.size_m)), math.cos(math.radians(s.yaw_deg)),
                       math.sin(math.radians(s.yaw_deg))] for s in boxes], dtype=float).reshape(-1, 8)
        c = np.array([[*s.centre_m, s.radius_m, 0.5 * s.height_m] for s in cyls], dtype=float).reshape(-1, 5)
        return cls(b, c, tuple(s.name for s in boxes) + tuple(s.name for s in cyls) + ("floor",))

    @property
    def count(self) -> int:
        """Number of obstacles including the floor."""
        return len(self.names)
