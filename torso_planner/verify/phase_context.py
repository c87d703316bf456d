"""The collision context of each phase of a task in a scene: what its samples are checked against.

Every sample of a trajectory table is checked (``torso_planner.verify.scene_verify``) against the
collision context of its phase: which obstacles the robot must keep clear of, whether the payload
is held and where the hands hold it. The context follows from the phase name and the scene alone,
except the payload hold, which the planner chose (``holds``: recorded in the sidecar, checked here
by ``torso_planner.verify.holds``):

| phase | obstacles | payload |
| --- | --- | --- |
| approach | scene + the object where it stands | not held |
| grasp, lift-off | scene | held at the grasp offset; it may touch its support (the floor or the solid under it) |
| lift, carry | scene | held, blended hold (the arms bring it in / out) |
| set-down, release | scene | held at the place offset; it may touch the target's support |
| return | scene + the object at the place target | not held |

In the grasp/release dwell and the vertical phases the payload is checked against every obstacle
but its support (the floor included unless it is the support); links and chest against all.
"""
from __future__ import annotations

from dataclasses import dataclass

from torso_planner.errors import InvalidInputError
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.payload import PayloadHold
from torso_planner.world.robot_model import RobotCollisionModel
from torso_planner.world.scene import Scene, support_of

from torso_planner.verify.holds import check_holds, check_place_holds, recorded_holds
from torso_planner.verify.sidecar import PLACE_PHASES


@dataclass(frozen=True)
class PhaseContext:
    """What one phase's samples are checked against.

    Attributes:
        name: the phase.
        clearance: robot model + obstacles (+ payload hold when held and nothing is exempt).
        exempt: the payload's support (payload-support pairs not checked), or None.
        hold: the payload hold (None: not held).
    """

    name: str
    clearance: SceneClearance
    exempt: str | None = None
    hold: PayloadHold | None = None

    @property
    def self_pairs(self) -> bool:
        """The payload-self pairs are checked apart (numpy): held, but not in the kernel's clearance."""
        return self.hold is not None and not self.clearance.held


def phase_contexts(scene: Scene, model: RobotCollisionModel, phases, holds: dict, place: str | None) -> dict:
    """{phase: PhaseContext} for the phase names ``phases`` of a task in ``scene``.

    ``holds``: {phase: PayloadHold or its record} for every held motion phase (lift-off, lift, and
    with a place target carry, set-down); the dwells take the hold of the phase next to them.
    Raises InvalidInputError for a missing or inconsistent hold (the grasp offset must put the
    payload on the object, the place offset on the target, blends must continue each other)."""
    if scene.object is None:
        raise InvalidInputError("scene", f"scene {scene.name!r} has no [object]")
    obst = Obstacles.from_scene(scene)
    h = recorded_holds(phases, holds)
    check_holds(h, model)
    target = None
    if place is not None:
        target = scene.place(place)
        check_place_holds(h)
    return {name: _context(name, scene, model, obst, h, target) for name in phases}


def _context(name: str, scene: Scene, model: RobotCollisionModel, obst: Obstacles, h: dict, target) -> PhaseContext:
    """The context of phase ``name`` (``h``: the checked holds; ``target``: the place target or None)."""
    obj = scene.object
    if name == "approach":
        return PhaseContext(name, SceneClearance(model, Obstacles.from_scene(scene, include_object=True)))
    if name in ("grasp", "lift-off"):
        hold = h.get("lift-off")
        if hold is None:
            raise InvalidInputError("holds", "no payload hold recorded for phase 'lift-off'")
        return PhaseContext(name, SceneClearance(model, obst), support_of(scene, obj.as_box()), hold)
    if name in ("lift", "carry"):
        return PhaseContext(name, SceneClearance(model, obst, held=True, payload_offset_m=h[name]), None, h[name])
    if name in ("set-down", "release"):
        if target is None or "set-down" not in h:
            raise InvalidInputError("place", f"phase {name!r} needs a place target and the set-down hold")
        return PhaseContext(name, SceneClearance(model, obst),
                            support_of(scene, obj.as_box(target.centre_m, "object")), h["set-down"])
    if name == "return":
        if target is None:
            raise InvalidInputError("place", "phase 'return' needs a place target")
        placed = Obstacles.from_solids(list(scene.solids) + [obj.as_box(target.centre_m, "object")])
        return PhaseContext(name, SceneClearance(model, placed))
    raise InvalidInputError("phase", f"{name!r} is not a phase of a task in a scene ({', '.join(PLACE_PHASES)})")


def move_contexts(scene: Scene, model: RobotCollisionModel, phase_loads) -> dict:
    """{phase: PhaseContext} of a general task's phases (``PhaseLoad`` s) in ``scene``: every phase keeps
    clear of the scene's solids, its object where it stands and the floor; a phase that carries a
    payload (at either end) holds it at the robot's carry offset (``RobotCollisionModel.hold()``), checked
    against the scene and the robot's own body."""
    obst = Obstacles.from_scene(scene, include_object=scene.object is not None)
    hold = model.hold()
    out = {}
    for p in phase_loads:
        if p.hi_kg > 0.0:
            out[p.name] = PhaseContext(p.name, SceneClearance(model, obst, held=True, payload_offset_m=hold), None, hold)
        else:
            out[p.name] = PhaseContext(p.name, SceneClearance(model, obst))
    return out
