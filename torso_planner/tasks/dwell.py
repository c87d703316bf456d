"""A dwell at rest: the grasp, the release, the load transfer between two moves (one ``PhaseResult``).

The torso holds a joint pose while the payload moves between the hands and the world (or between
two loads): its static torques must stay inside the limits, shifted by the robust bound, for every
load model of the dwell (``ends``: the ends of the payload intervals before and after; at rest the
torques are affine in the carried mass, so the ends bound every mass between), and the load
transfer's smoothstep ramp (``torso_planner.tasks.load_transfer``) must keep the torque-rate limit.
"""
from __future__ import annotations

import numpy as np

from torso_planner.status import Status
from torso_planner.tasks.load_transfer import transfer_problem
from torso_planner.tasks.phase import PhaseResult
from torso_planner.verify.verify import verify


def dwell_phase(name: str, q, torso, ends, tau_limits, robust, dwell_s: float, transfer, payload_kg: float, *,
                setting: str = "grasp_dwell_s", context: str = "") -> PhaseResult:
    """The dwell ``name`` of ``dwell_s`` [s] at the joint pose ``q`` (3,) [rad].

    Args:
        torso, tau_limits: the robot and its torque limits ((lo2, hi2), (lo3, hi3)) [N m].
        ends: the load models (``TorsoDynamics``) whose static torques must be inside the limits.
        robust: the ``Robustness`` whose torque shift applies (the heavier side's).
        transfer: (dyn_from, dyn_to, torque-rate limit [N m/s] or None) of the load transfer.
        payload_kg: the payload the phase reports [kg]; setting: the task field of the dwell (named
            in the reason of a dwell too short for the ramp); context: text put before a torque
            violation's message.

    Status ``VERIFY_FAILED`` for a static torque outside the limits, ``RETIME_INFEASIBLE`` for a
    transfer above the rate limit (the reason gives the dwell it needs), else ``OK``.
    """
    qq = np.vstack([q, q])
    rep = verify(np.array([0.0, dwell_s]), qq, np.zeros((2, 3)), np.zeros((2, 3)), torso, ends, tau_limits,
                 tau_shift_nm=robust.shift_nm(torso, qq[:, 1:3]))
    why = transfer_problem(name, transfer[0], transfer[1], q, dwell_s, transfer[2], setting=setting)
    if not rep.ok:
        status, reason = Status.VERIFY_FAILED, f"{name}: {context}{rep.violations[0].message}"
    elif why is not None:
        status, reason = Status.RETIME_INFEASIBLE, why
    else:
        status, reason = Status.OK, ""
    return PhaseResult(name=name, payload_kg=payload_kg, status=status, reason=reason, duration_s=dwell_s, verify=rep)
