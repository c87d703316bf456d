"""The inputs of the paper's experiments (Sec. III-A): robot, start pose, scripted hand, torque pulses, demo margins.

``torso_planner.control.experiments`` runs them; the values are ours where the paper does not give them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso

DEFAULT_ROBOT = "justin-conservative"
"""The robot of the experiments: Justin with the conservative boundary limits +-140 N m (Sec. III-A).
Every run takes its geometry, masses and boundary torque limits from the ``torso`` it is given."""
TAU_LIMITS_NM = Torso.preset(DEFAULT_ROBOT).tau_limits_nm
"""Conservative limits of the experiments (Sec. III-A) [N m], read from justin-conservative.toml."""
ACTUATOR_LIMITS_NM = Torso.justin().tau_limits_nm
"""Where the plant's actuators saturate in every run [N m]: Rollin' Justin's own motor limits (Sec.
III-A), read from justin.toml; the boundaries use the limits of the robot the experiment is given."""

EXP1_START_DEG = (-30.0, 80.0)
"""Start configuration (q2, q3) [deg] of both experiments: TCP at about (0.08, 0.45) m."""

EXP1_WAYPOINTS = ((0.0, (0.08, 0.45)), (4.0, (0.45, 0.40)), (5.0, (0.45, 0.40)),
                  (9.0, (0.05, 0.75)), (10.0, (0.05, 0.75)), (14.0, (-0.45, 0.35)), (15.0, (-0.45, 0.35)),
                  (19.0, (-0.05, 0.05)), (20.0, (-0.05, 0.05)), (24.0, (0.30, 0.02)), (25.0, (0.30, 0.02)),
                  (29.0, (0.08, 0.45)), (30.0, (0.08, 0.45)))
"""Hand target (time [s], (x, z) [m]) of experiment 1; linear in between."""

EXP2_PROFILE = ((0.0, 0.8, (0.0, 7.0, 3.0)), (2.5, 3.5, (0.0, -8.0, 2.0)))
"""Experiment 2 torque pulses (start [s], end [s], (tau1, tau2, tau3) [N m]) added to the control law."""

MARGINS_DEMO = Margins(accel_margin_m_s2=0.5, force_margin_n=20.0, tau_margin_nm=0.0, clearance_margin_m=0.0,
                       q3_min_deg=0.0)
"""Load-disc margin for the comparison run of experiment 1: rho = 47.9 kg * 0.5 m/s^2 + 20 N = 44 N."""


@dataclass(frozen=True)
class HandGuide:
    """A user's hand: spring-damper toward a moving target, force saturated at ``f_max_n``."""

    waypoints: tuple = EXP1_WAYPOINTS
    stiffness_n_m: float = 400.0
    damping_n_s_m: float = 80.0
    f_max_n: float = 45.0

    def target(self, t_s: float) -> np.ndarray:
        ts = np.array([w[0] for w in self.waypoints])
        ps = np.array([w[1] for w in self.waypoints])
        return np.array([np.interp(t_s, ts, ps[:, 0]), np.interp(t_s, ts, ps[:, 1])])

    def __call__(self, t_s: float, tcp_m, tcp_vel_m_s) -> np.ndarray:
        f = self.stiffness_n_m * (self.target(t_s) - tcp_m) - self.damping_n_s_m * np.asarray(tcp_vel_m_s)
        norm = float(np.hypot(*f))
        return f if norm <= self.f_max_n else f * (self.f_max_n / norm)


def torque_profile(profile=EXP2_PROFILE):
    """``t_s -> (3,)`` piecewise-constant joint torque [N m] from (start, end, torque) pulses."""
    def extra(t_s: float) -> np.ndarray:
        for t0, t1, tau in profile:
            if t0 <= t_s < t1:
                return np.asarray(tau, dtype=float)
        return np.zeros(3)
    return extra
