"""The reach model of the arms: where the TCP can be to grasp an object on the floor (docs/model.md §3).

The hands reach the object when the shoulder midpoint (a fixed offset from the TCP in the upright
chest frame) is within the usable arm reach of the grasp point, with the hands +-lateral from the
object centre. In TCP space that is a disc:

    |(x, z) - (d - shoulder_forward, grasp_height - hip_height - shoulder_up)| <= sqrt(reach^2 - lateral^2)

It is part of the robot description (the ``[reach]`` table of a robot file, docs/robot-file.md);
the defaults of ``ReachModel()`` are read from the shipped ``justin.toml`` (the one source of its
numbers). ``torso_planner.tasks.grasp`` re-exports it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.model.shipped import justin_value
from torso_planner.validate import finite_scalar, numbers_table


def _justin(key: str):
    return field(default_factory=lambda: float(justin_value("reach", key)))


@dataclass(frozen=True)
class ReachModel:
    """Reach geometry of the lift task (all lengths in metres; defaults: Justin's, from justin.toml).

    Attributes:
        hip_height_m: height of the q2 axis above the floor.
        shoulder_forward_m, shoulder_up_m: shoulder midpoint relative to the TCP (chest frame).
        arm_reach_m: usable reach from the shoulder midpoint to a grasp point.
        hand_lateral_m: lateral offset of each hand from the object centre.
        grasp_height_m: height of the grasp points above the floor.
    """

    hip_height_m: float = _justin("hip_height_m")
    shoulder_forward_m: float = _justin("shoulder_forward_m")
    shoulder_up_m: float = _justin("shoulder_up_m")
    arm_reach_m: float = _justin("arm_reach_m")
    hand_lateral_m: float = _justin("hand_lateral_m")
    grasp_height_m: float = _justin("grasp_height_m")

    def __post_init__(self):
        for name in ("hip_height_m", "shoulder_forward_m", "shoulder_up_m", "grasp_height_m"):
            object.__setattr__(self, name, finite_scalar(getattr(self, name), name))
        object.__setattr__(self, "arm_reach_m", finite_scalar(self.arm_reach_m, "arm_reach_m", positive=True))
        object.__setattr__(self, "hand_lateral_m", finite_scalar(self.hand_lateral_m, "hand_lateral_m",
                                                                 nonnegative=True))
        if self.hand_lateral_m >= self.arm_reach_m:
            raise InvalidInputError("hand_lateral_m", f"{self.hand_lateral_m:g} m must be below the arm reach "
                                    f"{self.arm_reach_m:g} m")

    def disc(self, object_distance_m: float) -> tuple[np.ndarray, float]:
        """Centre (2,) [m] and radius [m] of the TCP grasp disc for an object at distance d from the hip axis."""
        d = finite_scalar(object_distance_m, "object_distance_m")
        centre = np.array([d - self.shoulder_forward_m,
                           self.grasp_height_m - self.hip_height_m - self.shoulder_up_m])
        return centre, math.sqrt(self.arm_reach_m ** 2 - self.hand_lateral_m ** 2)

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, d, argument: str = "reach") -> "ReachModel":
        """A reach model from a table of its fields (task and robot files); unknown keys are refused by name,
        and every error names ``argument`` (e.g. ``"robot.toml: reach"``) and the key."""
        values = numbers_table(cls, d, argument, lo=-10.0, hi=10.0, unit="m")
        try:
            return cls(**values)
        except InvalidInputError as exc:
            raise InvalidInputError(f"{argument}.{exc.argument}", exc.detail) from None


__all__ = ["ReachModel"]
