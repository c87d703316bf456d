"""The planned trajectory resampled on the controller's clock: desired state, feedforward torque, inertia.

A trajectory file (``torso_planner.verify.table.TrajectoryTable``: t_s, phase, payload_kg, x_m, z_m, q1..q4,
dq*, ddq*, tau2_nm, tau3_nm) is sampled at about 1 kHz, not necessarily on the controller's grid.
The reference on the control ticks t_k = t_0 + k / rate is:

* q_d, dq_d: cubic Hermite interpolation of (q, dq) and of (dq, ddq) between the samples (exact at
  the samples, error O(h^4) in q: linear interpolation would leave ~h^2 ddq / 8 = 2.5e-5 rad at
  200 rad/s^2, which a stiff PD turns into torque);
* ddq_d: linear; the payload and phase: those of the last sample at or before t_k (a
  zero-order hold, so the load switches at the first grasp sample);
* the feedforward torque: tau2, tau3 linearly interpolated from the file's own torque columns at
  the *middle* of the tick's hold interval, t_k + T/2 (the command is held for one period T, so
  this removes the zero-order hold's T/2 lag; at the plan's rest-to-rest torque steps of ~220 N m
  it halves the tracking error and the exact-payload saturation of the demo lift goes from 46 ms
  to 8 ms); tau1 from the Pinocchio model (``TorsoDynamics`` with the row's payload) at the desired state,
  or exactly 0 when q1 does not move in the file (then the model's tau1 is 0 too);
* the reduced inertia M(q_d) of the planned model (``TorsoDynamics.mass_matrix``, the row's
  payload), from which the controller's gains are made;
* after the file's last sample, ``hold_s`` of holding its final state (settling; the feedforward
  is the final sample's torque).

Only q1..q3 are used: q4 is the coupling's, -(q2 + q3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.model.torso import Torso
from torso_planner.validate import finite_scalar
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.errors import InvalidInputError
from torso_planner.verify.table import TrajectoryTable

MAX_TICKS = 2_000_000
"""Most control ticks of one execution (about 33 minutes at 1 kHz; every tick is recorded)."""
MAX_HOLD_S = 10.0
"""Longest hold after the trajectory's end [s]."""


@dataclass(frozen=True)
class Reference:
    """The desired trajectory on K control ticks.

    Attributes:
        t_s: (K,) tick times [s] (from the file's first time stamp).
        q, dq, ddq: (K, 3) desired q1..q3 [rad, rad/s, rad/s^2].
        tau_ff: (K, 3) feedforward torques tau1..tau3 [N m] for the hold interval [t_k, t_k + T).
        payload_kg: (K,) planned payload [kg]; phase: (K,) phase names.
        tcp: (K, 2) planned TCP (x, z) in the sagittal plane [m] (forward kinematics of q_d).
        mass_matrix: (K, 3, 3) planned reduced inertia M(q_d) [kg m^2].
        dt_s: the control period [s]; end_s: the file's last time stamp [s].
        q1_static: q1 does not move in the file (tau1 feedforward 0).
    """

    t_s: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau_ff: np.ndarray
    payload_kg: np.ndarray
    phase: np.ndarray
    tcp: np.ndarray
    mass_matrix: np.ndarray
    dt_s: float
    end_s: float
    q1_static: bool

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


def _hermite(t: np.ndarray, idx: np.ndarray, s_t: np.ndarray, y: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation of (K, n) samples ``y`` with slopes ``dy`` at the tick positions.

    ``idx``: (M,) left sample of each tick; ``s_t``: (M,) tick times -> (M, n).
    """
    h = (t[idx + 1] - t[idx])[:, None]
    s = (s_t - t[idx])[:, None] / h
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * y[idx] + (s3 - 2 * s2 + s) * h * dy[idx]
            + (-2 * s3 + 3 * s2) * y[idx + 1] + (s3 - s2) * h * dy[idx + 1])


def build_reference(table: TrajectoryTable, torso: Torso, control_rate_hz: float = 1000.0, *,
                    hold_s: float = 0.0, upper_body_izz_kgm2: float | None = None) -> Reference:
    """Resample ``table`` on the control ticks of ``control_rate_hz`` (see the module docstring).

    Raises:
        InvalidInputError: not a TrajectoryTable, non-finite cells, fewer than 2 samples, a rate
            outside [10, 20000] Hz, a hold outside [0, 10] s, or more than ``MAX_TICKS`` ticks.
    """
    if not isinstance(table, TrajectoryTable):
        raise InvalidInputError("table", f"expected a torso_planner.verify.table.TrajectoryTable, got {type(table).__name__}")
    if len(table) < 2:
        raise InvalidInputError("table", f"needs at least 2 samples, has {len(table)}")
    for name in ("t_s", "payload_kg", "q", "dq", "ddq", "tau"):
        arr = np.asarray(getattr(table, name), dtype=float)
        if not np.isfinite(arr).all():
            raise InvalidInputError("table", f"column {name} has NaN or inf cells (the torque columns are needed "
                                             f"as the feedforward)")
    if (np.diff(table.t_s) <= 0).any():
        raise InvalidInputError("table", "time is not strictly increasing")
    if (table.payload_kg < 0).any():
        raise InvalidInputError("table", "negative payload_kg")
    rate = finite_scalar(control_rate_hz, "control_rate_hz", positive=True)
    if not 10.0 <= rate <= 20000.0:
        raise InvalidInputError("control_rate_hz", f"must be in [10, 20000] Hz, got {rate:g}")
    hold = finite_scalar(hold_s, "hold_s", nonnegative=True)
    if hold > MAX_HOLD_S:
        raise InvalidInputError("hold_s", f"must be in [0, {MAX_HOLD_S:g}] s, got {hold:g}")
    dt = 1.0 / rate
    t = np.asarray(table.t_s, dtype=float)
    t0, t_end = float(t[0]), float(t[-1])
    n_plan = int(math.floor((t_end - t0) / dt + 1e-9)) + 1
    n = n_plan + int(math.floor(hold / dt + 1e-9))
    if n > MAX_TICKS:
        raise InvalidInputError("table", f"{t_end - t0 + hold:g} s at {rate:g} Hz is {n} control ticks; at most "
                                         f"{MAX_TICKS} are allowed")
    ticks = t0 + dt * np.arange(n)
    inside = ticks[:n_plan]
    idx = np.clip(np.searchsorted(t, inside, side="right") - 1, 0, len(t) - 2)
    q3, dq3, ddq3 = (np.asarray(a, dtype=float)[:, :3] for a in (table.q, table.dq, table.ddq))
    q = np.empty((n, 3))
    dq = np.zeros((n, 3))
    ddq = np.zeros((n, 3))
    q[:n_plan] = _hermite(t, idx, inside, q3, dq3)
    dq[:n_plan] = _hermite(t, idx, inside, dq3, ddq3)
    w = ((inside - t[idx]) / (t[idx + 1] - t[idx]))[:, None]
    ddq[:n_plan] = (1 - w) * ddq3[idx] + w * ddq3[idx + 1]
    tau = np.asarray(table.tau, dtype=float)
    tau_ff = np.zeros((n, 3))
    # the command is held for one period: sample the feedforward in the middle of its hold interval
    mid = np.minimum(inside + 0.5 * dt, t_end)
    jdx = np.clip(np.searchsorted(t, mid, side="right") - 1, 0, len(t) - 2)
    wm = ((mid - t[jdx]) / (t[jdx + 1] - t[jdx]))[:, None]
    tau_ff[:n_plan, 1:] = (1 - wm) * tau[jdx] + wm * tau[jdx + 1]
    # the hold: the final state at rest, its torque
    q[n_plan:] = q3[-1]
    tau_ff[n_plan:, 1:] = tau[-1]
    hold_row = np.searchsorted(t, ticks, side="right") - 1
    payload = np.asarray(table.payload_kg, dtype=float)[hold_row]
    phase = np.asarray(table.phase, dtype=object)[hold_row]
    q1_static = bool(np.all(table.dq[:, 0] == 0.0) and np.all(table.ddq[:, 0] == 0.0)
                     and np.ptp(table.q[:, 0]) == 0.0)
    mass = np.empty((n, 3, 3))
    for m in np.unique(payload):
        sel = payload == m
        dyn = TorsoDynamics(torso, float(m), upper_body_izz_kgm2=upper_body_izz_kgm2)
        mass[sel] = dyn.mass_matrix(q[sel]).reshape(-1, 3, 3)
        if not q1_static:
            tau_ff[sel, 0] = dyn.inverse_dynamics(q[sel], dq[sel], ddq[sel]).reshape(-1, 3)[:, 0]
    return Reference(t_s=ticks, q=q, dq=dq, ddq=ddq, tau_ff=tau_ff, payload_kg=payload, phase=phase,
                     tcp=torso.fk(q[:, 1:]), mass_matrix=mass, dt_s=dt, end_s=t_end, q1_static=q1_static)


__all__ = ["Reference", "build_reference", "MAX_TICKS"]
