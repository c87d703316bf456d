"""Cheap checks of a sampled time law inside the rate-limited retiming loop (closed-form torques).

The loop in ``torso_planner.tasks.phase`` tries several averaging windows and TOPP-RA limits per phase; each
try is judged here with the closed-form torques of ``torso_planner.retime.lumped`` (one numpy evaluation
for every payload of the interval, tau2 and tau3 being proportional to the lumped mass) instead of
Pinocchio. The same limits and tolerances as ``torso_planner.verify.verify.verify``, so a try that passes here
passes the final Pinocchio verification up to rounding (that verification still runs, and decides).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.retime.lumped import LumpedTorques


@dataclass(frozen=True)
class QuickLimits:
    """What a try must meet.

    Attributes:
        lumped: the closed-form torque model of the torso.
        masses_kg: (k,) lumped masses M = upper body + payload of the models to cover [kg]
            (the ends of the payload interval).
        tau_limits_nm: (2, 2) ((lo2, hi2), (lo3, hi3)) [N m].
        shift_fn: None or a callable (N, 3) q -> (N, 2) non-negative shrink of the limits [N m].
        speed_limits_rad_s: (3,) [rad/s]; accel_limits_rad_s2: None or (3,) [rad/s^2].
        tau_tol_nm, speed_tol_rad_s, accel_tol_rad_s2: the tolerances of ``torso_planner.verify.verify.verify``.
    """

    lumped: LumpedTorques
    masses_kg: tuple
    tau_limits_nm: np.ndarray
    shift_fn: object
    speed_limits_rad_s: np.ndarray
    accel_limits_rad_s2: np.ndarray | None = None
    tau_tol_nm: float = 0.01
    speed_tol_rad_s: float = 1e-3
    accel_tol_rad_s2: float = 1e-2


@dataclass(frozen=True)
class QuickResult:
    """Outcome of one try.

    Attributes:
        peak_rate_nm_s: largest |tau(t_k+1) - tau(t_k)| / (t_k+1 - t_k) over tau2, tau3 and the models [N m/s].
        tau_over_nm: largest amount by which a torque leaves its (shrunk) limits [N m] (<= 0: inside).
        speed_over_rad_s: largest amount by which a joint speed leaves its limit [rad/s] (<= 0: inside).
        accel_over_rad_s2: likewise for accelerations [rad/s^2] (-inf without limits).
    """

    peak_rate_nm_s: float
    tau_over_nm: float
    speed_over_rad_s: float
    accel_over_rad_s2: float

    def limits_ok(self, lim: QuickLimits) -> bool:
        return (self.tau_over_nm <= lim.tau_tol_nm and self.speed_over_rad_s <= lim.speed_tol_rad_s
                and self.accel_over_rad_s2 <= lim.accel_tol_rad_s2)


def peak_rate(t, q, qd, qdd, lumped: LumpedTorques, masses_kg) -> float:
    """Largest finite-difference |d tau / dt| of tau2, tau3 over (K,) samples and the masses [N m/s]."""
    tau = lumped.per_kg(q, qd, qdd)
    r = np.abs(np.diff(tau, axis=0)) / np.diff(t)[:, None]
    return float(r.max() * max(masses_kg)) if r.size else 0.0


def quick_check(t, q, qd, qdd, lim: QuickLimits) -> QuickResult:
    """Judge (K,) samples t [s] with (K, 3) q, qd, qdd against ``lim`` (see ``QuickResult``)."""
    tau1 = lim.lumped.per_kg(q, qd, qdd)                        # (K, 2) per kg
    r = np.abs(np.diff(tau1, axis=0)) / np.diff(t)[:, None]
    m_lo, m_hi = min(lim.masses_kg), max(lim.masses_kg)
    # M > 0: the envelope over the interval is tau1 * m_lo .. tau1 * m_hi (per sign)
    t_hi = np.maximum(tau1 * m_lo, tau1 * m_hi)
    t_lo = np.minimum(tau1 * m_lo, tau1 * m_hi)
    lim2 = np.asarray(lim.tau_limits_nm, dtype=float)
    d = 0.0 if lim.shift_fn is None else np.asarray(lim.shift_fn(q), dtype=float)
    over = np.maximum(t_hi - (lim2[:, 1] - d), (lim2[:, 0] + d) - t_lo)
    speed = (np.abs(qd) - np.asarray(lim.speed_limits_rad_s)).max()
    acc = -np.inf if lim.accel_limits_rad_s2 is None else (np.abs(qdd) - np.asarray(lim.accel_limits_rad_s2)).max()
    return QuickResult(float(r.max() * m_hi) if r.size else 0.0, float(over.max()), float(speed), float(acc))
