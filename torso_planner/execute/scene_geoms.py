"""The scene and the robot's collision solids as MuJoCo geoms, for the execution's contact check.

A task planned in a scene is executed among the scene's solids: ``ContactScene`` holds the scene,
the robot's collision model (``torso_planner.world.robot_model.RobotCollisionModel``: the planner's
own solids) and what every phase is checked against (``torso_planner.verify.phase_context``, the
contexts ``torso check`` uses: obstacles, payload hold, the support the payload may touch), and
writes them as MJCF geoms:

* robot (on the bodies they move with): ``link_l2``, ``link_l3`` capsules of the links' radii on
  ``link2``/``link3``, the ``chest`` box on the chest body (at the chest block's offset from the
  TCP; the chest frame only turns with q1), and the held ``payload`` box on the massless body
  ``payload_box`` fixed to the chest, which the execution moves to the hold's offset every tick
  (a blended hold moves with the state) and switches on only while the payload is held;
* scene (on the world body): every solid as ``solid:<name>`` (boxes with their yaw, vertical
  cylinders), the ``floor`` plane, the object to pick where it stands (``object``, until the
  grasp) and, with a place target, where it is placed (``object@<target>``, from the return on).
  MuJoCo's origin is the hip (q1 and q2 axes), the scene's is the floor: the scene is shifted down
  by the robot model's ``hip_height_m``.

Contacts, with ``contype``/``conaffinity`` (a pair collides when one's contype meets the other's
conaffinity): links and chest have contype ``BODY_BIT``, the payload ``PAYLOAD_BIT``, both
conaffinity 0 (the robot's own solids never collide with each other: the joint limits keep links
and chest apart, and ``torso check`` holds the payload-self pairs); scene geoms have contype 0 and
conaffinity ``BODY_BIT | PAYLOAD_BIT`` (scene geoms never collide with each other). The execution
narrows these per phase (``torso_planner.execute.contacts``): the object geoms are obstacles only in the
phases that have them, and the payload's support (the floor or the solid under it) loses
``PAYLOAD_BIT`` during grasp, lift-off, set-down and release, when the payload stands on it.
MuJoCo's body-level collision filter is the OR over a body's geoms at compile time, so the MJCF
has every bit on and the execution only switches bits off.

The geoms are massless (``inertiafromgeom="false"``; ``payload_box`` has no inertial, mass 0): the
dynamics are those of the model without them. Contact forces act only at a penetration; MuJoCo
also reports (as inactive contacts, no force) every pair closer than ``CONTACT_BAND_M``, which
gives the smallest distance seen. A run without penetration is therefore the run without the
geoms, bit for bit. MuJoCo 3.9 redefined the contact parameters (``gap`` became a detection band
beyond ``margin``, where it used to be subtracted from it): the scene geoms get ``margin`` 0 and
``gap`` = the band from 3.9 on, ``margin`` = ``gap`` = the band before (``band_attributes``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import metadata
from xml.sax.saxutils import quoteattr

from torso_planner.model.torso import Torso
from torso_planner.errors import InvalidInputError
from torso_planner.verify.phase_context import PhaseContext, move_contexts, phase_contexts
from torso_planner.verify.sidecar import Sidecar
from torso_planner.world.robot_model import RobotCollisionModel
from torso_planner.world.scene import Scene
from torso_planner.world.solids import Box

from torso_planner.validate import expect_type

LINK_L2_GEOM, LINK_L3_GEOM, CHEST_GEOM, PAYLOAD_GEOM = "link_l2", "link_l3", "chest", "payload"
ROBOT_GEOMS = (LINK_L2_GEOM, LINK_L3_GEOM, CHEST_GEOM, PAYLOAD_GEOM)
"""Names of the robot's collision geoms (MuJoCo geom names)."""
PAYLOAD_BOX_BODY = "payload_box"
"""The massless body fixed to the chest that carries the held payload's geom."""
FLOOR_GEOM = "floor"
OBJECT_GEOM = "object"
SOLID_PREFIX = "solid:"
BODY_BIT, PAYLOAD_BIT = 1, 2
"""Contact bits: links and chest, the held payload."""
CONTACT_BAND_M = 0.05
"""Scene geoms' ``gap`` [m]: pairs closer than this are reported without a force (the smallest distance)."""


def solid_geom(name: str) -> str:
    """The geom name of a scene solid."""
    return SOLID_PREFIX + name


def placed_geom(place: str) -> str:
    """The geom name of the object at place target ``place``."""
    return f"{OBJECT_GEOM}@{place}"


def _f(v: float) -> str:
    return repr(float(v))


def band_attributes(band_m: float = CONTACT_BAND_M, mujoco_version: str | None = None) -> str:
    """The MJCF ``margin`` and ``gap`` of a scene geom: forces only at a penetration, inactive contacts
    closer than ``band_m`` [m], for the installed MuJoCo (or ``mujoco_version``, e.g. "3.8.0")."""
    version = metadata.version("mujoco") if mujoco_version is None else mujoco_version
    major_minor = tuple(int(p) for p in (version.split(".") + ["0"])[:2] if p.isdigit())
    if major_minor >= (3, 9):
        return f'margin="0" gap="{_f(band_m)}"'
    return f'margin="{_f(band_m)}" gap="{_f(band_m)}"'


@dataclass(frozen=True)
class PhaseGeoms:
    """What one phase checks: the payload hold (None: not held), the obstacle geoms active for the
    links and chest, and the support geom the payload may touch (None: none)."""

    hold: object
    obstacles: frozenset
    support: str | None


@dataclass(frozen=True)
class ContactScene:
    """A task's scene for the execution's contact check.

    Attributes:
        scene: the scene the task was planned in.
        model: the robot's collision model (holding the scene's object for a pick).
        contexts: {phase: ``PhaseContext``} of every phase of the task.
        place: the place target's name or None.
    """

    scene: Scene
    model: RobotCollisionModel
    contexts: dict
    place: str | None = None

    def __post_init__(self):
        expect_type(self.scene, Scene, "scene", "a torso_planner.world.Scene")
        expect_type(self.model, RobotCollisionModel, "model", "a torso_planner.world.RobotCollisionModel")
        for name, ctx in self.contexts.items():
            expect_type(ctx, PhaseContext, f"contexts[{name!r}]", "a torso_planner.verify.phase_context.PhaseContext")

    @classmethod
    def of_task(cls, scene: Scene, torso: Torso, phases, holds: dict, *, place: str | None = None,
                reach=None) -> "ContactScene":
        """The check of a pick (and place) in ``scene`` with phases ``phases`` (names) and the
        payload holds ``holds`` ({phase: ``PayloadHold`` or its record}) of its held motion phases;
        ``reach``: the task's reach model (None: the robot's)."""
        model = RobotCollisionModel.default(torso, reach).holding_object(scene.object)
        return cls(scene, model, phase_contexts(scene, model, tuple(phases), holds, place), place)

    @classmethod
    def of_moves(cls, scene: Scene, torso: Torso, phase_loads, *, reach=None) -> "ContactScene":
        """The check of a general task of moves (``PhaseLoad`` s): a phase carrying a payload holds the
        robot file's payload box at its carry offset."""
        model = RobotCollisionModel.default(torso, reach)
        return cls(scene, model, move_contexts(scene, model, phase_loads))

    @classmethod
    def of_sidecar(cls, side: Sidecar, torso: Torso) -> "ContactScene | None":
        """The check of the task a sidecar records on ``torso`` (None when it records no scene)."""
        if side is None or side.scene is None:
            return None
        if side.moves:
            return cls.of_moves(side.scene, torso, side.phase_loads, reach=side.reach)
        return cls.of_task(side.scene, torso, side.phases, side.holds or {}, place=side.place, reach=side.reach)

    @classmethod
    def of_lift(cls, result) -> "ContactScene | None":
        """The check of a solved lift (a ``torso_planner.tasks.lift_result.LiftResult`` with its table) in
        its task's scene, with the holds the planner chose; None in the empty world."""
        task = result.task
        scene = task.scene_obj()
        if scene is None:
            return None
        phases = tuple(dict.fromkeys(str(p) for p in result.table.phase))
        return cls.of_task(scene, task.torso_model(), phases, result.holds or {}, place=task.place,
                           reach=task.reach_model)

    # ------------------------------------------------------------------ per phase
    def phase(self, name: str) -> PhaseGeoms:
        """The geoms phase ``name`` is checked with; InvalidInputError for a phase the task does not have."""
        ctx = self.contexts.get(name)
        if ctx is None:
            raise InvalidInputError("phase", f"{name!r} is not a phase of the task in scene {self.scene.name!r} "
                                             f"(its phases: {', '.join(self.contexts)})")
        names = set(ctx.clearance.obstacles.names)
        obstacles = {solid_geom(s.name) for s in self.scene.solids if s.name in names} | {FLOOR_GEOM}
        if OBJECT_GEOM in names:
            obstacles.add(placed_geom(self.place) if name == "return" and self.place else OBJECT_GEOM)
        support = None
        if ctx.exempt:
            support = FLOOR_GEOM if ctx.exempt == "floor" else solid_geom(ctx.exempt)
        return PhaseGeoms(ctx.hold, frozenset(obstacles), support)

    def obstacle_geoms(self) -> tuple[str, ...]:
        """Every scene geom's name, in the MJCF's order."""
        out = [solid_geom(s.name) for s in self.scene.solids] + [FLOOR_GEOM]
        if self.scene.object is not None:
            out.append(OBJECT_GEOM)
            if self.place is not None:
                out.append(placed_geom(self.place))
        return tuple(out)

    # ------------------------------------------------------------------ MJCF
    def robot_geoms_xml(self) -> dict:
        """{"link2", "link3", "chest": MJCF lines} of the robot's collision geoms on those bodies."""
        g, t = self.model.geometry, self.model.torso
        hit = f'contype="{BODY_BIT}" conaffinity="0" group="3"'
        pay = " ".join(_f(v) for v in g.payload_half_extents_m)
        chest_size = " ".join(_f(v) for v in g.chest_half_extents_m)
        fwd, up = self.model.carry_offset_m
        return {
            "link2": f'<geom name="{LINK_L2_GEOM}" type="capsule" fromto="0 0 0 0 0 {_f(t.l2_m)}" '
                     f'size="{_f(g.link2_radius_m)}" {hit}/>',
            "link3": f'<geom name="{LINK_L3_GEOM}" type="capsule" fromto="0 0 0 0 0 {_f(t.l3_m)}" '
                     f'size="{_f(g.link3_radius_m)}" {hit}/>',
            "chest": (f'<geom name="{CHEST_GEOM}" type="box" size="{chest_size}" pos="{_f(g.chest_forward_m)} 0 '
                      f'{_f(g.chest_up_m)}" {hit}/>\n            <body name="{PAYLOAD_BOX_BODY}" pos="{_f(fwd)} 0 '
                      f'{_f(up)}">\n              <geom name="{PAYLOAD_GEOM}" type="box" size="{pay}" '
                      f'contype="{PAYLOAD_BIT}" conaffinity="0" group="3"/>\n            </body>'),
        }

    def scene_geoms_xml(self) -> str:
        """The MJCF lines of the scene's geoms on the world body (base frame shifted to the hip)."""
        dz = -self.model.hip_height_m
        attrs = f'contype="0" conaffinity="{BODY_BIT | PAYLOAD_BIT}" {band_attributes()}'
        lines = [f'<geom name="{FLOOR_GEOM}" type="plane" size="0 0 1" pos="0 0 {_f(dz)}" {attrs} group="2"/>']
        solids = list(self.scene.solids)
        names = [solid_geom(s.name) for s in solids]
        obj = self.scene.object
        if obj is not None:
            solids.append(obj.as_box())
            names.append(OBJECT_GEOM)
            if self.place is not None:
                solids.append(obj.as_box(self.scene.place(self.place).centre_m))
                names.append(placed_geom(self.place))
        for name, s in zip(names, solids):
            x, y, z = s.centre_m
            pos = f'pos="{_f(x)} {_f(y)} {_f(z + dz)}"'
            if isinstance(s, Box):
                size = " ".join(_f(0.5 * v) for v in s.size_m)
                shape = f'type="box" size="{size}" {pos} axisangle="0 0 1 {_f(math.radians(s.yaw_deg))}"'
            else:
                shape = f'type="cylinder" size="{_f(s.radius_m)} {_f(0.5 * s.height_m)}" {pos}'
            lines.append(f'<geom name={quoteattr(name)} {shape} {attrs} group="2"/>')
        return "\n    ".join(lines)


__all__ = ["ContactScene", "PhaseGeoms", "ROBOT_GEOMS", "LINK_L2_GEOM", "LINK_L3_GEOM", "CHEST_GEOM", "PAYLOAD_GEOM",
           "PAYLOAD_BOX_BODY", "FLOOR_GEOM", "OBJECT_GEOM", "BODY_BIT", "PAYLOAD_BIT", "CONTACT_BAND_M",
           "solid_geom", "placed_geom", "band_attributes"]
