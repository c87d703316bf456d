"""Dense collision verification of a lift trajectory against its scene (docs/scenes.md §7).

Every sample of a trajectory table is checked against the collision context of its phase
(``torso_planner.verify.phase_context``: which obstacles, whether and how the payload is held).
Wherever the payload is held it is also checked against the robot's own l2 and l3 capsules and
chest block (payload-self pairs, with the extra ``RobotCollisionModel.self_margin_m``).
Joint states (q1, q2, q3) [rad]; clearances [m]. The compiled kernel (``torso_planner.world.kernel``) is used
for whole-robot clearances, the exact numpy prism distances (``torso_planner.world.distance``) for the payload
with its support exempt. The payload holds are checked to follow from the task
(``torso_planner.verify.holds``); where the payload sits at the grasp and the release is checked on
the samples (``anchors``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.world import kernel
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.distance import prism_box_distance, prism_cylinder_distance, self_table
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.payload import PayloadHold
from torso_planner.world.robot_model import RobotCollisionModel, RobotParts

from torso_planner.verify.holds import hold_problems, tcp_states

ANCHOR_TOL_M = 1e-3
"""How far the held payload's centre may be from the object (grasp) or the target (release) [m]."""


@dataclass(frozen=True)
class CollisionCheck:
    """Outcome of ``verify_collisions``.

    Attributes:
        ok: every sample keeps ``required_m``.
        min_clearance_m: a certified lower bound of the smallest clearance over all samples [m]
            (exact where it falls below ``required_m``; ``certified_clearance``).
        time_s, phase, part, obstacle: where it binds.
        required_m: the clearance asked for [m].
        per_phase: {phase: smallest clearance [m]}.
        n_samples: samples checked.
        min_evaluated_m: the smallest clearance at the samples evaluated exactly [m] (an upper bound
            of the smallest clearance; ``min_clearance_m`` is the certified lower bound).
        anchor: (time [s], distance [m], message) of the first dwell sample whose held payload is not
            where it must be (the object at the grasp, the target at the release), or of the first
            payload hold that does not run over its phase (``hold_problems``), or None.
        self_margin_m: the self margin when the binding pair is a payload-self pair (``obstacle`` is
            then the robot's own solid and ``min_clearance_m`` its distance less the margin), else None.
    """

    ok: bool
    min_clearance_m: float
    time_s: float
    phase: str
    part: str
    obstacle: str
    required_m: float
    per_phase: dict
    n_samples: int
    anchor: tuple | None = None
    min_evaluated_m: float = math.inf
    self_margin_m: float | None = None

    @property
    def clearance_ok(self) -> bool:
        return self.min_clearance_m >= self.required_m

    @property
    def message(self) -> str:
        if self.clearance_ok and self.anchor is not None:
            return self.anchor[2]
        if self.self_margin_m is not None:
            m = self.self_margin_m
            return (f"t = {self.time_s:.3f} s ({self.phase}): {self.part} vs {self.obstacle}: "
                    f"{(self.min_clearance_m + m) * 1e3:.1f} mm < {(self.required_m + m) * 1e3:.1f} mm (the required "
                    f"clearance {self.required_m * 1e3:.1f} mm + the {m * 1e3:g} mm self margin of the payload to the "
                    f"robot's own solids)")
        what = "collides with" if self.min_clearance_m <= 0.0 else f"is {self.min_clearance_m * 1e3:.1f} mm from"
        return (f"t = {self.time_s:.3f} s ({self.phase}): {self.part} {what} obstacle {self.obstacle!r}, "
                f"{(self.required_m - self.min_clearance_m) * 1e3:.1f} mm inside the required clearance "
                f"{self.required_m * 1e3:.1f} mm")



def _payload_clearance(model: RobotCollisionModel, obstacles: Obstacles, q: np.ndarray, hold: PayloadHold,
                       exempt: str | None, required_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Payload-to-obstacle clearance (N,) [m] and the index of the binding obstacle, ``exempt`` skipped.

    When every state has the same q1 (the vertical phases, the dwells) the payload boxes are first
    covered by one box (their bounding box in the common yawed frame): its clearance is a lower
    bound for every sample, returned for all of them when it keeps ``required_m``; otherwise, or
    with several q1, each sample's exact clearance."""
    parts = model.parts(q, held=True, payload_offset_m=hold)
    c, half, yaw = parts.payload_centre, parts.payload_half_m, parts.yaw_rad
    if len(q) > 1 and np.ptp(yaw) == 0.0:
        cy, sy = math.cos(yaw[0]), math.sin(yaw[0])
        local = np.column_stack([cy * c[:, 0] + sy * c[:, 1], -sy * c[:, 0] + cy * c[:, 1], c[:, 2]])
        lo, hi = local.min(axis=0), local.max(axis=0)
        mid = 0.5 * (lo + hi)
        centre = np.array([[cy * mid[0] - sy * mid[1], sy * mid[0] + cy * mid[1], mid[2]]])
        bound, j = _payload_table(centre, half + 0.5 * (hi - lo), yaw[:1], obstacles, exempt)
        if bound[0] >= required_m:
            return np.full(len(q), bound[0]), np.full(len(q), j[0])
    return _payload_table(c, half, yaw, obstacles, exempt)


def _payload_table(c, half, yaw, obstacles: Obstacles, exempt: str | None):
    names = obstacles.names
    m = obstacles.boxes.shape[0]
    n = c.shape[0]
    cols = []
    for j, b in enumerate(obstacles.boxes):
        cols.append(np.full(n, np.inf) if names[j] == exempt else prism_box_distance(c, half, yaw, b))
    for k, cy in enumerate(obstacles.cylinders):
        cols.append(np.full(n, np.inf) if names[m + k] == exempt else prism_cylinder_distance(c, half, yaw, cy))
    cols.append(np.full(n, np.inf) if exempt == "floor" else c[:, 2] - half[2])
    table = np.column_stack(cols)
    return table.min(axis=1), table.argmin(axis=1)


def step_bounds(clearance: SceneClearance, q: np.ndarray) -> np.ndarray:
    """(N - 1,) bound on how far any point of the robot's solids moves from state k to k + 1 [m].

    Change (x, z) and the payload offset at fixed q1, then turn about the vertical axis: the first
    moves every point by at most l2 |dq2| + l3 |d(q2 + q3)| (the elbow's and the TCP's arcs; chest
    and payload translate with the TCP) plus |offset_b - offset_a| |d lambda| for a blended hold, the
    second by rho_max |dq1| (rho_max: the largest horizontal distance of a point of a part from the
    axis, ``torso_planner.world.spline_check.speed_bounds``' constants)."""
    m = clearance.model
    g = m.geometry
    l2, l3 = m.torso.l2_m, m.torso.l3_m
    dq = np.abs(np.diff(q, axis=0))
    planar = l2 * dq[:, 1] + l3 * np.abs(np.diff(q[:, 1] + q[:, 2]))
    reach = l2 + l3
    rho = max(reach, math.hypot(reach + abs(g.chest_forward_m) + g.chest_half_depth_m, g.chest_half_width_m))
    blend = np.zeros_like(planar)
    if clearance.held:
        hold = m.hold(clearance.payload_offset_m)
        rho = max(rho, math.hypot(reach + hold.max_forward_m() + g.payload_half_depth_m, g.payload_half_width_m))
        if hold.blended:
            lam = hold.progress(np.column_stack([q[:, 0], m.torso.fk(q[:, 1:3]).reshape(-1, 2)]))
            blend = math.dist(hold.offset_a, hold.offset_b) * np.abs(np.diff(lam))
    return planar + rho * dq[:, 0] + blend


def self_step_bounds(clearance: SceneClearance, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N - 1,) bounds on how much the payload-self distances change from state k to k + 1 [m]:
    (payload to the links, payload to the chest); zeros when nothing is held.

    The self distances do not depend on q1 (every solid turns with it). A link point moves at most
    l2 |dq2| + l3 |d(q2 + q3)| in the sagittal plane, the payload at most that (the TCP) plus the blended
    hold's offset change |offset_b - offset_a| |d lambda|; the chest translates with the TCP, so relative
    to it the payload moves by the offset change alone."""
    n = len(q) - 1
    if not clearance.held:
        return np.zeros(n), np.zeros(n)
    m = clearance.model
    l2, l3 = m.torso.l2_m, m.torso.l3_m
    planar = l2 * np.abs(np.diff(q[:, 1])) + l3 * np.abs(np.diff(q[:, 1] + q[:, 2]))
    hold = m.hold(clearance.payload_offset_m)
    blend = np.zeros(n)
    if hold.blended:
        blend = math.dist(hold.offset_a, hold.offset_b) * np.abs(np.diff(hold.progress(tcp_states(m, q))))
    return 2.0 * planar + blend, blend


def certified_clearance(clearance: SceneClearance, q: np.ndarray, required_m: float,
                        evaluated: list | None = None) -> np.ndarray:
    """(N,) lower bounds of the clearance at joint states ``q`` (N, 3) [m], exact at the evaluated ones.

    Conservative advancement over the samples: from an evaluated state with clearance c, the next
    states whose summed ``step_bounds`` stay within c - ``required_m`` keep the required clearance
    and get the bound c - (summed motion); the first one beyond is evaluated (compiled kernel).
    A state below ``required_m`` is always evaluated, so a violation carries its exact value.
    With the payload held, the payload-self pairs advance with their own bounds (``self_step_bounds``).
    ``evaluated``: a list the exact values are appended to."""
    n = len(q)
    if n == 1:
        out = np.atleast_1d(np.asarray(clearance.clearance(q), float))
        if evaluated is not None:
            evaluated.extend(out.tolist())
        return out
    bounds = [step_bounds(clearance, q)]
    if clearance.held:
        bounds += list(self_step_bounds(clearance, q))
    cums = [np.concatenate([[0.0], np.cumsum(b)]) for b in bounds]
    args = clearance.kernel_args
    out = np.empty(n)
    i = 0
    while i < n:
        q1, q2, q3 = float(q[i, 0]), float(q[i, 1]), float(q[i, 2])
        if clearance.held:                   # (obstacles, payload-links, payload-chest)
            d = kernel.part_clearances_joint(q1, q2, q3, *args)
            cs = (min(d[0], d[1], d[2], d[3]), d[4], d[5])
        else:
            cs = (clearance.joint_state(q1, q2, q3),)
        c = min(cs)
        out[i] = c
        if evaluated is not None:
            evaluated.append(c)
        if not c > required_m:
            i += 1
            continue
        j = min(int(np.searchsorted(cum, cum[i] + (ck - required_m), side="right")) for ck, cum in zip(cs, cums))
        if j > i + 1:                        # i+1 .. j-1 certified
            out[i + 1:j] = np.min([ck - (cum[i + 1:j] - cum[i]) for ck, cum in zip(cs, cums)], axis=0)
        i = max(j, i + 1)
    return out


def verify_collisions(t_s, phase, q, contexts: dict, required_m: float, *, anchors: dict | None = None) -> CollisionCheck:
    """Clearance of every sample to the scene.

    Args:
        t_s: (N,) times [s]; phase: (N,) phase names; q: (N, >= 3) joints (q1, q2, q3, ...) [rad].
        contexts: ``phase_contexts``' result (every phase of ``phase`` must be in it).
        required_m: the clearance every sample must keep [m].
        anchors: optional {phase: (3,) point [m]} where the held payload's centre must be at every
            sample of that (dwell) phase (the object at the grasp, the target at the release); a
            sample more than ``ANCHOR_TOL_M`` off is reported (``CollisionCheck.anchor``).
    Returns a ``CollisionCheck`` (ok, where the smallest clearance binds).
    """
    t_s = np.asarray(t_s, float)
    q = np.asarray(q, float)[:, :3]
    phase = np.asarray(phase, dtype=object)
    best = (math.inf, 0.0, "", "", "", None)
    per = {}
    anchor = None
    min_ev = math.inf
    for name in dict.fromkeys(phase.tolist()):
        if name not in contexts:
            raise InvalidInputError("phase", f"no collision context for phase {name!r}")
        ctx = contexts[name]
        rows = np.flatnonzero(phase == name)
        qu = q[rows]
        inv = np.arange(len(rows))
        if len(rows) > 1 and (qu == qu[0]).all():                      # a dwell: one state
            qu, inv = qu[:1], np.zeros(len(rows), dtype=int)
        cl = ctx.clearance
        ev: list = []
        c_all = certified_clearance(cl, qu, required_m, ev)
        min_ev = min([min_ev] + ev)
        kinds = np.zeros(len(qu), dtype=int)
        if ctx.self_pairs:
            pc, pj = _payload_clearance(cl.model, cl.obstacles, qu, ctx.hold, ctx.exempt, required_m)
            st = self_table(cl.model.parts(qu, held=True, payload_offset_m=ctx.hold)) - cl.self_margin_m
            sc, sj = st.min(axis=1), st.argmin(axis=1)
            min_ev = min(min_ev, float(pc.min()), float(sc.min()))
            kinds = np.where(pc < c_all, 1, 0)
            c_all = np.minimum(c_all, pc)
            kinds = np.where(sc < c_all, 2, kinds)
            c_all = np.minimum(c_all, sc)
        k = int(np.argmin(c_all))
        per[name] = float(c_all[k])
        if c_all[k] < best[0]:
            i = rows[int(np.flatnonzero(inv == k)[0])]
            margin = None
            if kinds[k] == 1:
                part, obstacle = "payload", cl.obstacles.names[int(pj[k])]
            elif kinds[k] == 2:
                part, obstacle, margin = "payload", RobotParts.SELF_PAIRS[int(sj[k])], cl.self_margin_m
            else:
                con = cl.contact(qu[k])
                part, obstacle, margin = con.part, con.obstacle, con.self_margin_m
            best = (float(c_all[k]), float(t_s[i]), name, part, obstacle, margin)
        if anchor is None:
            prob = hold_problems(name, ctx.hold, cl.model, q[rows])
            if prob is not None:
                anchor = (float(t_s[rows[0]]), float(prob[0]), f"t = {t_s[rows[0]]:.3f} s ({name}): {prob[1]}")
        if anchors and name in anchors and ctx.hold is not None and anchor is None:
            centre = cl.model.parts(qu, held=True, payload_offset_m=ctx.hold).payload_centre
            off = np.linalg.norm(centre - np.asarray(anchors[name], float), axis=1)
            if off.max() > ANCHOR_TOL_M:
                i = rows[int(np.flatnonzero(inv == int(np.argmax(off)))[0])]
                anchor = (float(t_s[i]), float(off.max()),
                          f"t = {t_s[i]:.3f} s ({name}): the held payload's centre is {off.max() * 1e3:.1f} mm from "
                          f"{'the object' if name == 'grasp' else 'the place target'} at {list(anchors[name])} m")
    ok = best[0] >= required_m and anchor is None
    return CollisionCheck(ok, best[0], best[1], best[2], best[3], best[4], float(required_m), per, len(t_s), anchor, min_ev,
                          best[5])
