"""Robot-scene contacts of an execution: MuJoCo's collision detection as an independent check.

``ContactMonitor`` runs with the simulation of a task planned in a scene (the geoms of
``torso_planner.execute.scene_geoms``): before each control tick it switches the geoms of the tick's phase
on and off (the object where it stands until the grasp, where it is placed from the return on; the
held payload from the grasp to the release; the payload's support exempt while it stands on it) and
puts the held payload's box at the hold's offset for the executed state; after each physics step
it reads MuJoCo's contacts (``data.contact``: ``dist`` < 0 is a penetration [m]). The
planner's analytic distance kernel is not used: MuJoCo's own box, capsule, cylinder and plane
collision routines decide.

``ContactReport`` is the result: physics steps with any penetration, the distinct (robot geom,
obstacle geom) pairs with their deepest penetration, the first time and phase, and the smallest
distance of any pair seen within ``CONTACT_BAND_M`` (MuJoCo reports closer pairs without a force).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.execute.plant import TorsoPlant
from torso_planner.execute.scene_geoms import (BODY_BIT, CONTACT_BAND_M, PAYLOAD_BIT, PAYLOAD_BOX_BODY, PAYLOAD_GEOM,
                                               ROBOT_GEOMS, ContactScene)


@dataclass(frozen=True)
class ContactPair:
    """One robot geom penetrating one obstacle geom during an execution.

    Attributes:
        robot, obstacle: geom names (``link_l2``, ``chest``, ...; ``solid:<name>``, ``floor``, ``object``, ...).
        steps: physics steps in which the pair penetrates.
        max_penetration_m: the deepest penetration [m] (> 0).
        first_t_s: time of the control tick of the first penetration [s]; phase: its phase.
    """

    robot: str
    obstacle: str
    steps: int
    max_penetration_m: float
    first_t_s: float
    phase: str

    def describe(self, timestep_s: float) -> str:
        """One line: the pair, how deep, how long, from when."""
        return (f"{self.robot} penetrates {self.obstacle} by up to {self.max_penetration_m * 1e3:.2f} mm for "
                f"{self.steps} steps ({self.steps * timestep_s * 1e3:.1f} ms) from t = {self.first_t_s:.3f} s "
                f"({self.phase})")

    def to_dict(self) -> dict:
        return {"robot": self.robot, "obstacle": self.obstacle, "steps": self.steps,
                "max_penetration_m": float(f"{self.max_penetration_m:.9g}"), "first_t_s": round(self.first_t_s, 6),
                "phase": self.phase}


@dataclass(frozen=True)
class ContactReport:
    """The contact check of one execution.

    Attributes:
        scene: the scene's name.
        checked_steps: physics steps checked.
        contact_steps: physics steps with any robot-scene penetration.
        pairs: the penetrating ``ContactPair`` s, deepest first.
        max_penetration_m: the deepest penetration [m] (0: none).
        min_distance_m: the smallest distance of any robot-scene pair seen [m] (negative: a
            penetration), None when no pair came within ``band_m``; closest: its (robot, obstacle).
        timestep_s: the physics step [s]; band_m: the reporting band [m].
    """

    scene: str
    checked_steps: int
    contact_steps: int
    pairs: tuple[ContactPair, ...]
    max_penetration_m: float
    min_distance_m: float | None
    closest: tuple[str, str] | None
    timestep_s: float
    band_m: float = CONTACT_BAND_M

    @property
    def ok(self) -> bool:
        """No penetration."""
        return self.contact_steps == 0

    def describe(self) -> str:
        """One line: no contact and the closest pair, or every penetrating pair."""
        if self.ok:
            near = ("no pair closer than " f"{self.band_m * 1e3:g} mm" if self.min_distance_m is None else
                    f"closest {self.closest[0]} {self.min_distance_m * 1e3:.1f} mm from {self.closest[1]}")
            return f"no robot-scene contact in {self.checked_steps} steps ({near})"
        return (f"robot-scene contact in {self.contact_steps} of {self.checked_steps} steps, {len(self.pairs)} "
                f"pair(s), deepest {self.max_penetration_m * 1e3:.2f} mm: "
                + "; ".join(p.describe(self.timestep_s) for p in self.pairs))

    def to_dict(self) -> dict:
        return {"scene": self.scene, "checked_steps": self.checked_steps, "contact_steps": self.contact_steps,
                "contact_pairs": len(self.pairs), "max_penetration_m": float(f"{self.max_penetration_m:.9g}"),
                "min_distance_m": None if self.min_distance_m is None else float(f"{self.min_distance_m:.9g}"),
                "closest": None if self.closest is None else list(self.closest), "band_m": self.band_m,
                "pairs": [p.to_dict() for p in self.pairs]}


class ContactMonitor:
    """The contact check running with one simulation (mutable: it switches the plant's geoms).

    Args:
        plant: the ``TorsoPlant`` compiled from an MJCF with ``scene``'s geoms.
        scene: the ``ContactScene``.
        phase: (K,) phase name of each control tick; t_s: (K,) their times [s].
    """

    def __init__(self, plant: TorsoPlant, scene: ContactScene, phase: np.ndarray, t_s: np.ndarray):
        self.plant, self.scene, self.phase, self.t_s = plant, scene, phase, t_s
        self.rules = {str(p): scene.phase(str(p)) for p in dict.fromkeys(phase.tolist())}
        self.names = {plant.geom_id(n): n for n in ROBOT_GEOMS + scene.obstacle_geoms()}
        self.robot_ids = {plant.geom_id(n) for n in ROBOT_GEOMS}
        self.scene_ids = {n: plant.geom_id(n) for n in scene.obstacle_geoms()}
        self.payload_geom = plant.geom_id(PAYLOAD_GEOM)
        self.payload_body = plant.body_id(PAYLOAD_BOX_BODY)
        t = scene.model.torso
        self.l2, self.l3 = t.l2_m, t.l3_m
        self.current = None
        self.blended = None
        self.steps = self.contact_steps = 0
        self.min_dist, self.closest = math.inf, None
        self.pairs: dict = {}

    def enter(self, k: int, q: np.ndarray) -> None:
        """Before tick ``k``'s physics steps at the true state ``q`` (4,) [rad]: the phase's geoms and
        the held payload's box at the hold's offset for that state."""
        name = str(self.phase[k])
        if name != self.current:
            self._switch(name)
        if self.blended is not None:
            q1, q2, q3 = float(q[0]), float(q[1]), float(q[2])
            x = self.l2 * math.sin(q2) + self.l3 * math.sin(q2 + q3)
            z = self.l2 * math.cos(q2) + self.l3 * math.cos(q2 + q3)
            self._place_payload(self.blended.offsets(np.array([[q1, x, z]]))[0])

    def _switch(self, name: str) -> None:
        """The geoms of phase ``name``: obstacles on (its support without the payload's bit), the rest
        off; the payload on at its hold (a fixed hold placed once, a blended one every tick)."""
        rule = self.rules[name]
        model = self.plant.model
        for geom, gid in self.scene_ids.items():
            bits = 0 if geom not in rule.obstacles else BODY_BIT if geom == rule.support else BODY_BIT | PAYLOAD_BIT
            model.geom_conaffinity[gid] = bits
        model.geom_contype[self.payload_geom] = 0 if rule.hold is None else PAYLOAD_BIT
        self.current = name
        self.blended = rule.hold if rule.hold is not None and rule.hold.blended else None
        if rule.hold is not None and self.blended is None:
            self._place_payload(rule.hold.offset_a)

    def _place_payload(self, offset) -> None:
        """The held box's centre at (forward, up) [m] from the TCP in the chest frame."""
        self.plant.model.body_pos[self.payload_body] = (float(offset[0]), 0.0, float(offset[1]))

    def after_step(self, k: int) -> None:
        """After a physics step of tick ``k``: tally MuJoCo's contacts of that step."""
        self.steps += 1
        data = self.plant.data
        if data.ncon == 0:
            return
        dist = np.array(data.contact.dist)
        i = int(np.argmin(dist))
        if dist[i] < self.min_dist:
            self.min_dist, self.closest = float(dist[i]), self._pair(data.contact.geom[i])
        if dist[i] >= 0.0:
            return
        self.contact_steps += 1
        seen = {}
        for d, g in zip(dist, data.contact.geom):
            if d < 0.0:
                key = self._pair(g)
                seen[key] = min(seen.get(key, 0.0), float(d))
        for key, d in seen.items():
            rec = self.pairs.get(key)
            if rec is None:
                self.pairs[key] = [1, -d, float(self.t_s[k]), str(self.phase[k])]
            else:
                rec[0] += 1
                rec[1] = max(rec[1], -d)

    def _pair(self, geoms) -> tuple[str, str]:
        a, b = int(geoms[0]), int(geoms[1])
        if a not in self.robot_ids:
            a, b = b, a
        return self.names.get(a, f"geom {a}"), self.names.get(b, f"geom {b}")

    def report(self) -> ContactReport:
        pairs = sorted((ContactPair(r, o, v[0], v[1], v[2], v[3]) for (r, o), v in self.pairs.items()),
                       key=lambda p: (-p.max_penetration_m, p.robot, p.obstacle))
        return ContactReport(scene=self.scene.scene.name, checked_steps=self.steps, contact_steps=self.contact_steps,
                             pairs=tuple(pairs), max_penetration_m=max((p.max_penetration_m for p in pairs), default=0.0),
                             min_distance_m=None if self.closest is None else self.min_dist, closest=self.closest,
                             timestep_s=self.plant.timestep_s)


__all__ = ["ContactMonitor", "ContactReport", "ContactPair"]
