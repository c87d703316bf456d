"""The load transfer at a dwell: the payload the torso carries ramps smoothly between two phases' loads.

A grasp (or a release) is a dwell at rest while the arms take over (or give up) the payload's
weight. Over the dwell of ``dwell_s`` the carried mass goes from the previous phase's to the next
phase's along the smoothstep lambda(u) = 3 u^2 - 2 u^3, u = t / dwell_s: continuous, with zero
rate at both ends and the largest rate 1.5 / dwell_s in the middle. At rest the motor torques of
the lumped model are affine in the carried mass (RNEA is linear in the inertial parameters), so
tau(t) = tau(m_from) + lambda(u) (tau(m_to) - tau(m_from)) exactly, and between two samples with
the payload linear in time the torque is linear too: the finite-difference torque rate of the
sampled ramp is its rate between samples.
"""
from __future__ import annotations

import numpy as np

RAMP_PEAK_SLOPE = 1.5
"""max |d lambda / du| of the smoothstep (at u = 1/2)."""


def ramp(u) -> np.ndarray:
    """lambda(u) (same shape as ``u``): 0 at u <= 0, 1 at u >= 1, smoothstep between."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def carried_mass(t_s, dwell_s: float, m_from_kg: float, m_to_kg: float) -> np.ndarray:
    """(N,) mass carried [kg] at times ``t_s`` (N,) [s] from the start of a dwell of ``dwell_s`` [s]."""
    return m_from_kg + (m_to_kg - m_from_kg) * ramp(np.asarray(t_s, dtype=float) / dwell_s)


def transfer_torques(dyn_from, dyn_to, q: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """(N, 3) motor torques [N m] at rest at the joint pose ``q`` (3,) [rad] with ramp fractions ``lam`` (N,):
    the affine blend of the two load cases' static torques (``dyn_*``: ``TorsoDynamics``)."""
    qq = np.asarray(q, dtype=float).reshape(1, 3)
    z = np.zeros((1, 3))
    t0 = dyn_from.inverse_dynamics(qq, z, z)[0]
    t1 = dyn_to.inverse_dynamics(qq, z, z)[0]
    return t0 + np.asarray(lam, dtype=float)[:, None] * (t1 - t0)


def transfer_rate_nm_s(dyn_from, dyn_to, q, dwell_s: float) -> np.ndarray:
    """(2,) largest |d tau2/dt|, |d tau3/dt| [N m/s] of the ramp between the two load cases at ``q``."""
    step = transfer_torques(dyn_from, dyn_to, q, np.array([0.0, 1.0]))
    return RAMP_PEAK_SLOPE * np.abs(step[1, 1:] - step[0, 1:]) / dwell_s


def transfer_problem(name: str, dyn_from, dyn_to, q, dwell_s: float, limit_nm_s, *,
                     setting: str = "grasp_dwell_s") -> str | None:
    """None when the load transfer of the dwell ``name`` keeps the torque-rate limit [N m/s] (None: no
    limit), else the reason with the amounts and the shortest dwell that would keep it (``setting``:
    the task field that sets the dwell). ``dyn_to``
    (or ``dyn_from``) is the heaviest load of the payload interval: the real payload may be that."""
    if limit_nm_s is None:
        return None
    rate = transfer_rate_nm_s(dyn_from, dyn_to, q, dwell_s)
    j = int(np.argmax(rate))
    if rate[j] <= limit_nm_s:
        return None
    need = dwell_s * rate[j] / limit_nm_s
    return (f"{name}: the load transfer over the {dwell_s:g} s dwell changes tau{j + 2} at {rate[j]:.0f} N m/s, above "
            f"the torque-rate limit {limit_nm_s:g} N m/s; a dwell of at least {need:.3f} s is needed ({setting})")
