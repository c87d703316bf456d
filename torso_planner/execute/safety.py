"""The optional safety layer of an execution: the paper's repulsion field (``control/``) on top of the tracking controller.

With ``--repulsion`` (``execute(..., repulsion=Repulsion())``) every control tick adds

    tau_safe = J^T F_rep(q) - D_rep(q) dq         (eq. 16's repulsion and eq. 17's damping terms)

to the tracking command (feedforward + PD), where ``F_rep`` is ``torso_planner.control.repulsion.RepulsionField``
(eq. 18-23: every Table II arc, the tau2 lines and the tau3 semicircles of the paper's workspace,
``Margins.none()``) for the load case the *plan* carries at that tick (``Load.carried(torso, m)``:
the upper body before the grasp, plus the planned payload after it; the controller does not know
the actual payload), with the cubic potential of eq. (24) (``f_max_n``, ``d_start_m``), and
``D_rep = c J^T n n^T J``, c = 2 xi sqrt(k Lambda_n) (``torso_planner.control.law.damping_matrix``, with the
planned inertia of the reference) damps the motion along the repulsion direction n. J is the TCP
Jacobian in (q2, q3); q1 gets nothing (the field is planar).

*Only near the boundary*: F_rep and D_rep are exactly zero while every boundary is farther than
``d_start_m`` from the measured TCP. The default ``d_start_m`` = 5 mm is below the smallest
clearance of the planned lifts themselves (the standing pose is 9.1 mm from the q3 = 0 arc, the
15 kg lift at 0.45 m comes within 6.7 mm of q2 + q3 = 135 deg; measured on the lifts of
``benchmarks.bench_execution``), so a lift that is tracked within a few mm is not touched; the
paper's 0.1 m would act on every lift all the time (a 41 N push at the standing pose). The force
at the boundary is the paper's f_max = 50 N.

*Never outside the torque limits*: per motor, the layer may move the command anywhere inside the
actuator range [lo, hi], but never beyond a limit -- and where the tracking command is already
beyond one, never further out:

    tau_out = clip(tau_track + tau_safe, min(lo, tau_track), max(hi, tau_track)).

So it cannot cause or deepen saturation; it can only take torque back from a saturated motor.
``SafetyLayer.torque`` returns tau_out - tau_track, the torque the layer really added.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.torso import Torso
from torso_planner.control.potential import CubicPotential
from torso_planner.control.repulsion import RepulsionField
from torso_planner.control.law import damping_matrix

from torso_planner.validate import bounded_scalar, expect_type

MAX_FORCE_N = 1000.0
"""Largest f_max accepted [N]."""
MAX_START_M = 0.2
"""Largest d_start accepted [m]."""


@dataclass(frozen=True)
class Repulsion:
    """Parameters of the safety layer.

    Attributes:
        f_max_n: repulsive force at the boundary (d = 0) [N], in (0, 1000] (paper: 50 N).
        d_start_m: distance at which the field starts [m], in (0, 0.2] (default 5 mm; paper: 0.1 m).
        damping_ratio: xi of the damping along the repulsion direction (eq. 17), in [0, 10] (0.3, as ``control``).
    """

    f_max_n: float = 50.0
    d_start_m: float = 0.005
    damping_ratio: float = 0.3

    def __post_init__(self):
        for name, argument, hi, unit, positive in (("f_max_n", "repulsion_force_n", MAX_FORCE_N, "N", True),
                                                   ("d_start_m", "repulsion_start_m", MAX_START_M, "m", True),
                                                   ("damping_ratio", "repulsion_damping_ratio", 10.0, "", False)):
            object.__setattr__(self, name, bounded_scalar(getattr(self, name), argument, hi, unit, positive=positive))

    def to_dict(self) -> dict:
        return {"f_max_n": self.f_max_n, "d_start_m": self.d_start_m, "damping_ratio": self.damping_ratio,
                "law": "tau_out = clip(tau_track + J^T F_rep - D_rep dq, min(lo, tau_track), max(hi, tau_track))"}


def bounded(tau_track: np.ndarray, tau_safe: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The torque the layer may add: (3,) each -> (3,) tau_out - tau_track (see the module docstring)."""
    out = np.minimum(np.maximum(tau_track + tau_safe, np.minimum(lo, tau_track)), np.maximum(hi, tau_track))
    return out - tau_track


class SafetyLayer:
    """The repulsion field of each planned load case and the bounded torque it adds at a tick.

    Args:
        torso: the robot. payloads_kg: the planned payloads that occur (one field each) [kg].
        repulsion: the parameters. ctrl_range: (3, 2) actuator ranges [N m].
    """

    __slots__ = ("repulsion", "_fields", "_lo", "_hi")

    def __init__(self, torso: Torso, payloads_kg, repulsion: Repulsion, ctrl_range: np.ndarray):
        self.repulsion = expect_type(repulsion, Repulsion, "repulsion", "an torso_planner.execute.safety.Repulsion")
        pot = CubicPotential(f_max_n=repulsion.f_max_n, d_start_m=repulsion.d_start_m)
        self._fields = {float(m): RepulsionField(torso, Load.carried(torso, float(m)), pot)
                        for m in np.unique(np.asarray(payloads_kg, dtype=float))}
        rng = np.asarray(ctrl_range, dtype=float)
        self._lo, self._hi = rng[:, 0].copy(), rng[:, 1].copy()

    def raw_torque(self, payload_kg: float, q: np.ndarray, dq: np.ndarray, mass: np.ndarray) -> tuple[np.ndarray, float]:
        """(J^T F_rep - D_rep dq as (3,) [N m], d_min [m]) at the measured q (3,) [rad], dq (3,) [rad/s].

        ``mass``: (3, 3) reduced inertia [kg m^2] for the damping design. Zero beyond ``d_start``.
        """
        field = self._fields[float(payload_kg)]
        rep = field.evaluate(q[1:3])
        out = np.zeros(3)
        if not rep.active:
            return out, rep.d_min_m
        jac = field.torso.jacobian(q[1:3])                   # (2, 2): d(x, z)/d(q2, q3)
        out[1:] = jac.T @ rep.force_n
        d_rep, _ = damping_matrix(jac, mass[1:, 1:], rep.direction, rep.stiffness_n_m, self.repulsion.damping_ratio)
        out[1:] -= d_rep @ dq[1:3]
        return out, rep.d_min_m

    def torque(self, payload_kg: float, q: np.ndarray, dq: np.ndarray, mass: np.ndarray,
               tau_track: np.ndarray) -> tuple[np.ndarray, float]:
        """(the torque added to ``tau_track`` (3,) [N m], bounded as in the module docstring; d_min [m])."""
        raw, d_min = self.raw_torque(payload_kg, q, dq, mass)
        if not raw.any():
            return raw, d_min
        return bounded(tau_track, raw, self._lo, self._hi), d_min


__all__ = ["Repulsion", "SafetyLayer", "bounded"]
