"""The tracking controller: the plan's feedforward torque plus a joint PD on q1..q3.

    tau_cmd(t_k) = tau_ff(t_k) + M_hat(t_k) [ omega^2 (q_d - q_m) + 2 zeta omega (dq_d - dq_m) ]

* ``tau_ff``: the trajectory file's tau2, tau3 and the model's tau1 (``torso_planner.execute.reference``);
* ``q_m``, ``dq_m``: the measured joint state (with the sensor noise of the mismatch);
* ``M_hat``: the planned reduced inertia of the lumped upper body + payload at the desired pose
  (Pinocchio, ``TorsoDynamics.mass_matrix``): q1 sees izz + m x^2, (q2, q3) see m J^T J. The gain
  matrices K_p = omega^2 M_hat, K_d = 2 zeta omega M_hat make the nominal error dynamics
  e'' + 2 zeta omega e' + omega^2 e = 0 on every joint (decoupled despite the strong q2-q3
  inertia coupling), i.e. critically damped at ``bandwidth_hz`` with the default zeta = 1.

Default gains (``Gains()``): bandwidth 5 Hz (omega = 31.4 rad/s), zeta = 1. For the 10 kg demo
lift (58 kg at |p| = 0.35-0.6 m) that is K_p ~ 0.7-2e4 N m/rad and K_d ~ 450-1300 N m s/rad on q2:
1 mm of TCP error costs ~20-35 N m. The 1 kHz control period and a few ms of delay cost a phase
lag of omega (T/2 + delay) = 0.016 + 0.063 rad at 2 ms, far from instability; the noise gain is
the price (0.01 rad/s of speed noise is ~10 N m of torque noise on q2).

The command is clipped by the actuators (``ctrlrange``); the controller reports the unclipped
command so that saturation can be counted.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.validate import bounded_scalar, expect_type
from torso_planner.execute.reference import Reference

MAX_BANDWIDTH_HZ = 100.0
"""Largest bandwidth accepted [Hz] (beyond it the 1 kHz loop and the delay are no longer negligible)."""


@dataclass(frozen=True)
class Gains:
    """PD design: closed-loop bandwidth and damping ratio of the nominal error dynamics.

    Attributes:
        bandwidth_hz: natural frequency f of e'' + 2 zeta (2 pi f) e' + (2 pi f)^2 e = 0 [Hz], in (0, 100].
        damping_ratio: zeta, in (0, 10]; 1 is critical damping.
    """

    bandwidth_hz: float = 5.0
    damping_ratio: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "bandwidth_hz", bounded_scalar(self.bandwidth_hz, "bandwidth_hz", MAX_BANDWIDTH_HZ,
                                                                "Hz", positive=True))
        object.__setattr__(self, "damping_ratio", bounded_scalar(self.damping_ratio, "damping_ratio", 10.0,
                                                                 positive=True))

    @property
    def omega_rad_s(self) -> float:
        return 2.0 * math.pi * self.bandwidth_hz

    def to_dict(self) -> dict:
        return {"bandwidth_hz": self.bandwidth_hz, "damping_ratio": self.damping_ratio,
                "law": "tau = tau_ff + M_hat(q_d) (omega^2 (q_d - q) + 2 zeta omega (dq_d - dq))"}


class TrackingController:
    """Feedforward + inertia-scaled joint PD on the ticks of a ``Reference``.

    Stateless between ticks (the PD has no integrator), so the tick index is all it needs.
    """

    __slots__ = ("_ref", "_kp", "_kd")

    def __init__(self, reference: Reference, gains: Gains):
        self._ref = expect_type(reference, Reference, "reference")
        expect_type(gains, Gains, "gains")
        w, z = gains.omega_rad_s, gains.damping_ratio
        self._kp = w * w
        self._kd = 2.0 * z * w

    def command(self, k: int, q_meas: np.ndarray, dq_meas: np.ndarray) -> np.ndarray:
        """Unclipped torque command (3,) [N m] at tick ``k`` from the measured q (3,) [rad], dq (3,) [rad/s]."""
        r = self._ref
        acc = self._kp * (r.q[k] - q_meas) + self._kd * (r.dq[k] - dq_meas)
        return r.tau_ff[k] + r.mass_matrix[k] @ acc


__all__ = ["Gains", "TrackingController"]
