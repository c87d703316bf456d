"""Payload holds of a task in a scene: their sidecar records, and the checks that they follow from the task.

The holds are not trusted as recorded; what follows from the task is derived and compared: the lift
ends and the carry starts at the robot's carry offset (``CollisionGeometry.payload_forward_m``,
``payload_up_m``), every offset lies in the arms' reach disc, the holds continue each other, the
vertical phases hold the payload still (``check_holds``, ``check_place_holds``), and a blended hold
runs over its phase (``hold_problems``): the lift's by height from the lift's first state to its
last, the carry's along the straight line from the carry's first state to its last.
"""
from __future__ import annotations

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.world.payload import PayloadHold
from torso_planner.world.robot_model import RobotCollisionModel

HOLD_TOL_M = 1e-6
"""Allowed mismatch of hold offsets that must agree (continuity, object centre) [m]."""
BLEND_TOL = 1e-3
"""Allowed mismatch [m or rad] between a blended hold's recorded states and its phase's first and last
samples. The phases start and end at rest between two samples of the table, so its first and last
samples lie up to a_max dt^2 / 2 from the planned states (measured: 1.4e-6 m at 1 kHz; up to about
2.5e-4 m at the 100 Hz the check accepts); 1 mm, as for the anchors, moves the payload by less than
that along its blend, far inside the clearance."""
HELD_MOTION_PHASES = ("lift-off", "lift", "carry", "set-down")
"""The motion phases that hold the payload (each with its own recorded hold)."""


def hold_of(value) -> PayloadHold:
    """A ``PayloadHold`` from one (``hold_to_dict``'s) record: {"offset_a": [f, u], ...}."""
    if isinstance(value, PayloadHold):
        return value
    if not isinstance(value, dict):
        raise InvalidInputError("hold", f"expected a table with offset_a (and offset_b, state_a, state_b), got {value!r}")
    extra = set(value) - {"offset_a", "offset_b", "state_a", "state_b"}
    if extra:
        raise InvalidInputError("hold", f"unknown key(s) {', '.join(sorted(extra))}")
    return PayloadHold(value.get("offset_a"), value.get("offset_b"), value.get("state_a"), value.get("state_b"))


def hold_to_dict(hold: PayloadHold) -> dict:
    """The sidecar record of a hold (``hold_of`` reads it back)."""
    d = {"offset_a": list(hold.offset_a)}
    if hold.blended:
        d.update(offset_b=list(hold.offset_b), state_a=list(hold.state_a), state_b=list(hold.state_b))
    return d


def recorded_holds(phases, holds: dict) -> dict:
    """{phase: PayloadHold} of the held motion phases among ``phases`` (InvalidInputError if one is missing)."""
    h = {}
    for k in HELD_MOTION_PHASES:
        if k in phases:
            if k not in holds:
                raise InvalidInputError("holds", f"no payload hold recorded for phase {k!r}")
            h[k] = hold_of(holds[k])
    return h


def check_holds(h: dict, model: RobotCollisionModel) -> None:
    """The holds ``h`` (``recorded_holds``) must be in the arms' reach, the lift must end and the
    carry start at the robot's carry offset, and the lift-off hold must be fixed and the lift's start."""
    for k, hold in h.items():
        for which, off in (("starts", hold.offset_a), ("ends", _end(hold))):
            why = model.reach_problem(off)
            if why:
                raise InvalidInputError("holds", f"the {k} hold {which} out of the arms' reach: {why}")
    carry = model.carry_offset_m
    for k, which, off in (("lift", "ends", _end(h["lift"]) if "lift" in h else None),
                          ("carry", "starts", h["carry"].offset_a if "carry" in h else None)):
        if off is not None and not _same(off, carry):
            raise InvalidInputError("holds", f"the {k} hold {which} at the payload offset {_fmt(off)} m, not at the "
                                             f"robot's carry offset {_fmt(carry)} m (payload_forward_m, payload_up_m "
                                             f"of its collision geometry)")
    if "lift-off" in h:
        _fixed(h["lift-off"], "lift-off")
        if "lift" in h and not _same(h["lift"].offset_a, h["lift-off"].offset_a):
            raise InvalidInputError("holds", "the lift's hold does not start at the grasp offset "
                                             f"{list(h['lift-off'].offset_a)} m")


def check_place_holds(h: dict) -> None:
    """With a place target: the set-down hold must be fixed and the carry's must end at it."""
    if "set-down" in h:
        _fixed(h["set-down"], "set-down")
        if "carry" in h:
            end = h["carry"].offset_b if h["carry"].blended else h["carry"].offset_a
            if not _same(end, h["set-down"].offset_a):
                raise InvalidInputError("holds", "the carry's hold does not end at the place offset "
                                                 f"{list(h['set-down'].offset_a)} m")


def _same(a, b) -> bool:
    return max(abs(float(x) - float(y)) for x, y in zip(a, b)) <= HOLD_TOL_M


def _end(hold: PayloadHold) -> tuple[float, float]:
    return hold.offset_b if hold.blended else hold.offset_a


def _fmt(v) -> str:
    return "[" + ", ".join(f"{float(x):.4g}" for x in v) + "]"


def tcp_states(model: RobotCollisionModel, q: np.ndarray) -> np.ndarray:
    """(N, 3) TCP states (q1, x, z) of joint states (N, 3)."""
    return np.column_stack([q[:, 0], model.torso.fk(q[:, 1:3]).reshape(-1, 2)])


def hold_problems(name: str, hold: PayloadHold | None, model: RobotCollisionModel, q: np.ndarray):
    """None when the blended hold of motion phase ``name`` runs over that phase's samples ``q``
    (N, 3) joints [rad] as the task defines it; else (amount [m or rad], what differs).

    The lift blends by height (the arms bring the payload in as the torso rises): its states differ
    in z only and are the heights of the lift's first and last samples. The carry blends along the
    straight line between its first and last states (q1, x, z). A fixed hold (or another phase)
    needs nothing here."""
    if hold is None or not hold.blended or name not in ("lift", "carry") or len(q) == 0:
        return None
    s = tcp_states(model, q[[0, -1]])
    a, b = np.asarray(hold.state_a), np.asarray(hold.state_b)
    if name == "lift":
        if max(abs(a[0] - b[0]), abs(a[1] - b[1])) > HOLD_TOL_M:
            return (max(abs(a[0] - b[0]), abs(a[1] - b[1])),
                    f"the lift's payload hold must blend by height alone (states differing in z only), got "
                    f"states {_fmt(a)} and {_fmt(b)}")
        want = np.array([s[0, 2], s[1, 2]])
        got = np.array([a[2], b[2]])
        what = "heights"
    else:
        want, got, what = s.ravel(), np.concatenate([a, b]), "states (q1, x, z)"
    err = float(np.abs(want - got).max())
    if err > BLEND_TOL:
        return (err, f"the {name}'s payload hold must blend from the {name}'s first to its last sample, at the {what} "
                     f"{_fmt(want)}; the recorded hold blends between {_fmt(got)} ({err * 1e3:.1f} mm or mrad off)")
    return None


def _fixed(hold: PayloadHold, phase: str) -> None:
    """The vertical phases hold the payload still in the hands (where it sits is checked on the
    samples: ``verify_collisions``' ``anchors``)."""
    if hold.blended:
        raise InvalidInputError("holds", f"the {phase} hold must be fixed (the arms still), got a blended one")
