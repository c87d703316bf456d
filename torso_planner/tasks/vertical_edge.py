"""The certified vertical TCP edges of a scene task: the payload leaves its support, or reaches it.

The payload's distance to its support starts (or ends) at 0, so these edges are certified apart
from the planned phases (``torso_planner.tasks.scene_task``): the links and chest by conservative
advancement, the payload against the robot itself by sampled distances and their rate bounds, its
swept box against every obstacle but the support.
"""
from __future__ import annotations

import numpy as np

from torso_planner.plan.tcp_plan import segment_checker
from torso_planner.workspace.workspace import Workspace
from torso_planner.world import kernel
from torso_planner.world.clearance import SceneClearance
from torso_planner.world.distance import prism_box_distance, prism_cylinder_distance
from torso_planner.world.edge_check import CertifiedEdgeChecker
from torso_planner.world.obstacles import Obstacles
from torso_planner.world.robot_model import RobotCollisionModel, RobotParts


def vertical_support_edge(model: RobotCollisionModel, ws: Workspace, obstacles: Obstacles, support: str,
                          q1: float, tcp_low, rise_m: float, payload_offset_m, margin_m: float) -> tuple[bool, str]:
    """Certify the straight vertical TCP edge from ``tcp_low`` (x, z) up by ``rise_m`` with the payload held.

    Checks: the TCP segment is exact in ``ws``; links and chest (not the payload) keep ``margin_m``
    along the edge (conservative advancement); the payload keeps ``margin_m`` plus the self margin
    from the robot's own l2, l3 and chest (``_vertical_self_clearance``); the payload's swept box
    keeps ``margin_m`` from every obstacle except ``support`` (which it only leaves or approaches
    vertically). Returns (ok, reason).
    """
    x, z = float(tcp_low[0]), float(tcp_low[1])
    if not segment_checker(ws).valid_xz_segment(x, z, x, z + rise_m):
        return False, "the vertical edge leaves the load case's workspace"
    body = SceneClearance(model, obstacles, held=False)
    v = CertifiedEdgeChecker(body, margin_m).check((q1, x, z), (q1, x, z + rise_m))
    if not v.valid:
        return False, f"links or chest: {v.reason}"
    ok, why = _vertical_self_clearance(model, obstacles, q1, x, z, rise_m, payload_offset_m, margin_m)
    if not ok:
        return False, why
    parts = model.parts_tcp((q1, x, z), held=True, payload_offset_m=payload_offset_m)
    centre = parts.payload_centre.copy()
    centre[0, 2] += 0.5 * rise_m
    half = parts.payload_half_m + np.array([0.0, 0.0, 0.5 * rise_m])
    yaw = parts.yaw_rad
    names = obstacles.names
    m = obstacles.boxes.shape[0]
    for j, b in enumerate(obstacles.boxes):
        if names[j] != support and prism_box_distance(centre, half, yaw, b)[0] < margin_m:
            return False, f"the payload passes within {margin_m * 1e3:.0f} mm of {names[j]!r}"
    for k, c in enumerate(obstacles.cylinders):
        if names[m + k] != support and prism_cylinder_distance(centre, half, yaw, c)[0] < margin_m:
            return False, f"the payload passes within {margin_m * 1e3:.0f} mm of {names[m + k]!r}"
    if support != "floor" and centre[0, 2] - half[2] < margin_m:
        return False, "the payload passes within the margin of the floor"
    return True, ""


SELF_SAMPLES = 33
"""Samples of the payload-self distances along a vertical edge (their Lipschitz bound covers between)."""


def _vertical_self_clearance(model: RobotCollisionModel, obstacles: Obstacles, q1: float, x: float, z: float,
                             rise_m: float, payload_offset_m, margin_m: float) -> tuple[bool, str]:
    """Certify that the held payload keeps ``margin_m`` plus the self margin from the robot's own l2,
    l3 and chest along the vertical TCP edge (x, z) -> (x, z + rise_m) at fixed hold (ok, reason).

    The payload-self distances are sampled at ``SELF_SAMPLES`` points; between two samples each can
    fall by at most its rate bound (``torso_planner.world.kernel.self_speed_bounds``: per unit of the edge
    parameter) times half the spacing, so the sampled minimum less that amount is a proven lower bound."""
    held = SceneClearance(model, obstacles, held=True, payload_offset_m=payload_offset_m)
    t = np.linspace(0.0, 1.0, SELF_SAMPLES)
    states = np.column_stack([np.full_like(t, q1), np.full_like(t, x), z + rise_m * t])
    table = held.self_table(states, tcp=True)                      # (N, 3): l2, l3, chest
    v_links, v_chest = kernel.self_speed_bounds(q1, x, z, q1, x, z + rise_m, held.params)
    slack = 0.5 / (SELF_SAMPLES - 1) * np.array([v_links, v_links, v_chest])
    need = margin_m + held.self_margin_m
    low = table.min(axis=0) - slack
    if (low >= need).all():
        return True, ""
    k = int(np.argmin(low - need))
    return False, (f"the payload passes within {max(low[k], 0.0) * 1e3:.1f} mm of the robot's "
                   f"{RobotParts.SELF_PAIRS[k]} (needs {need * 1e3:.0f} mm: {margin_m * 1e3:.0f} mm + the "
                   f"{held.self_margin_m * 1e3:.0f} mm self margin)")
