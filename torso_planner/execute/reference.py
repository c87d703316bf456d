"""The planned trajectory resampled on the controller's clock: desired state, feedforward torque, inertia.

A trajectory file (``torso_planner.verify.table.TrajectoryTable``: t_s, phase, payload_kg, x_m, z_m, q1..q4,
dq*, ddq*, tau2_nm, tau3_nm) is sampled at about 1 kHz, not necessarily on the controller's grid.
The reference on the control ticks t_k = t_0 + k / rate is:

* q_d, dq_d: cubic Hermite interpolation of (q, dq) and of (dq, ddq) between the samples (exact at
  the samples, error O(h^4) in q: linear interpolation would leave ~h^2 ddq / 8 = 2.5e-5 rad at
  200 rad/s^2, which a stiff PD turns into torque);
* ddq_d: linear; the phase: that of the last sample at or before t_k; the payload: linear between
  two samples of the same phase (a file may ramp the payload, e.g. during the grasp dwell, and the
  ramp is followed tick by tick however coarse the file's samples), held from the last sample at
  or before t_k across a change of phase (so the load steps at the first grasp sample, where the
  planner switches it);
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

Before anything is resampled the file is held to the robot (``check_table``), so that a file
planned for another robot, or edited, is refused with the column, row and time of its first bad
value instead of being simulated into nonsense: every payload in [0, ``MAX_PAYLOAD_KG``], the
joints inside Table I up to ``JOINT_TOLERANCE_RAD``, the speeds within ``SPEED_FACTOR`` times the
robot's speed limits, every cell finite, and the file's TCP columns (x_m, z_m) within
``TCP_TOLERANCE_M`` of the robot's forward kinematics of its q2, q3 (``tcp_mismatch``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.model.torso import Torso
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.errors import InvalidInputError
from torso_planner.verify.table import TrajectoryTable

from torso_planner.execute.mismatch import MAX_PAYLOAD_KG
from torso_planner.validate import bounded_scalar, expect_type, finite_scalar

MAX_TICKS = 2_000_000
"""Most control ticks of one execution (about 33 minutes at 1 kHz; every tick is recorded)."""
MAX_HOLD_S = 10.0
"""Longest hold after the trajectory's end [s]."""
JOINT_TOLERANCE_RAD = math.radians(0.5)
"""How far a file's q1, q2, q3 or q2 + q3 may lie outside Table I [rad] (rounding, not another robot)."""
SPEED_FACTOR = 2.0
"""A file's |dq1..dq3| may reach this multiple of the robot's speed limits (a plan keeps to 1)."""
TCP_TOLERANCE_M = 1e-3
"""Largest distance between a file's x_m, z_m and the robot's forward kinematics of its q2, q3 [m]."""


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
        dt_s: the control period [s].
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


def _rules(table: TrajectoryTable, torso: Torso) -> list:
    """(column, values (K,), bad (K,) bool, message of a bad value) of every per-cell rule, in column order."""
    deg = math.degrees
    col = lambda a, j: np.asarray(a, dtype=float)[:, j]  # noqa: E731
    t, p = np.asarray(table.t_s, dtype=float), np.asarray(table.payload_kg, dtype=float)
    finite = lambda unit: (lambda v: f"{v:g} {unit} is not a finite number")  # noqa: E731

    def pay(v):
        return (finite("kg")(v) if not math.isfinite(v) else f"{v:g} kg is negative" if v < 0 else
                f"{v:g} kg is above {MAX_PAYLOAD_KG:g} kg, the largest payload accepted")

    rules = [("t_s", t, ~np.isfinite(t), finite("s")),
             ("payload_kg", p, ~(np.isfinite(p) & (p >= 0.0) & (p <= MAX_PAYLOAD_KG)), pay),
             ("x_m", col(table.tcp, 0), ~np.isfinite(col(table.tcp, 0)), finite("m")),
             ("z_m", col(table.tcp, 1), ~np.isfinite(col(table.tcp, 1)), finite("m"))]
    q = [col(table.q, j) for j in range(3)]
    ranges = (("q1_rad", q[0], torso.q1_range_rad, "q1"), ("q2_rad", q[1], torso.q2_range_rad, "q2"),
              ("q3_rad", q[2], torso.q3_range_rad, "q3"), ("q2_rad + q3_rad", q[1] + q[2], torso.q23_range_rad, "q2 + q3"))
    tol = JOINT_TOLERANCE_RAD
    for name, v, (lo, hi), what in ranges:
        def joint(x, lo=lo, hi=hi, what=what):
            if not math.isfinite(x):
                return finite("rad")(x)
            return (f"{deg(x):.3f} deg is outside the {what} range [{deg(lo):g}, {deg(hi):g}] deg of the robot "
                    f"{torso.name} by {deg(max(lo - x, x - hi)):.3f} deg (at most {deg(tol):g} deg accepted)")
        rules.append((name, v, ~((v >= lo - tol) & (v <= hi + tol)), joint))
    for j, lim in enumerate(torso.speed_limits_rad_s):
        v = col(table.dq, j)

        def speed(x, lim=lim, j=j):
            if not math.isfinite(x):
                return finite("rad/s")(x)
            return (f"{x:g} rad/s is beyond {SPEED_FACTOR:g} x the q{j + 1} speed limit {lim:.6g} rad/s "
                    f"({deg(lim):g} deg/s) of the robot {torso.name}")
        rules.append((f"dq{j + 1}_rad_s", v, ~(np.abs(v) <= SPEED_FACTOR * lim), speed))
    rules += [(f"ddq{j + 1}_rad_s2", col(table.ddq, j), ~np.isfinite(col(table.ddq, j)), finite("rad/s^2"))
              for j in range(3)]
    rules += [(f"tau{j + 2}_nm", col(table.tau, j), ~np.isfinite(col(table.tau, j)), finite("N m")) for j in range(2)]
    return rules


def table_problem(table: TrajectoryTable, torso: Torso) -> str | None:
    """The first bad value of ``table`` for ``torso`` (see the module docstring): "row N (t = T s), column C:
    what is wrong", the earliest row first (then the column order), or None when every cell is plausible."""
    best = None
    for name, values, bad, message in _rules(table, torso):
        if bad.any():
            k = int(np.argmax(bad))
            if best is None or k < best[0]:
                best = (k, name, message(float(values[k])))
    if best is None:
        return None
    k, name, text = best
    return f"row {k + 1} (t = {float(table.t_s[k]):.6g} s), column {name}: {text}"


def tcp_mismatch(table: TrajectoryTable, torso: Torso) -> str | None:
    """None when the file's x_m, z_m are within ``TCP_TOLERANCE_M`` of the forward kinematics of ``torso``
    at its q2, q3 on every row; else where they differ most, by how much, and both positions."""
    q23 = np.asarray(table.q, dtype=float)[:, 1:3]
    tcp = np.asarray(table.tcp, dtype=float)
    fk = torso.fk(q23)
    err = np.hypot(*(fk - tcp).T)
    k = int(np.argmax(err))
    if not err[k] > TCP_TOLERANCE_M:
        return None
    return (f"the file's TCP (x_m, z_m) is {err[k] * 1e3:.1f} mm from the forward kinematics of the robot "
            f"{torso.name} at row {k + 1} (t = {float(table.t_s[k]):.6g} s): ({tcp[k, 0]:.4f}, {tcp[k, 1]:.4f}) m "
            f"in the file, ({fk[k, 0]:.4f}, {fk[k, 1]:.4f}) m from its q2, q3 (at most {TCP_TOLERANCE_M * 1e3:g} mm "
            f"accepted)")


def check_table(table: TrajectoryTable, torso: Torso) -> None:
    """Hold ``table`` to ``torso`` before it is executed (see the module docstring).

    Raises:
        InvalidInputError("table", ...): the first bad value (``table_problem``) or the TCP columns
            contradicting the robot's kinematics (``tcp_mismatch``).
    """
    problem = table_problem(table, torso)
    if problem is not None:
        raise InvalidInputError("table", problem)
    problem = tcp_mismatch(table, torso)
    if problem is not None:
        raise InvalidInputError("table", problem + ": was it planned for another robot, or edited?")


def _payload_on_ticks(table: TrajectoryTable, ticks: np.ndarray, n_plan: int) -> tuple[np.ndarray, np.ndarray]:
    """(payload (K,), phase (K,)) on the ticks: the phase held, the payload linear within a phase (module docstring)."""
    t = np.asarray(table.t_s, dtype=float)
    p = np.asarray(table.payload_kg, dtype=float)
    phases = np.asarray(table.phase, dtype=object)
    hold_row = np.searchsorted(t, ticks, side="right") - 1
    payload, phase = p[hold_row], phases[hold_row]
    inside = ticks[:n_plan]
    i = np.clip(hold_row[:n_plan], 0, len(t) - 2)
    ramp = (phases[i] == phases[i + 1]) & (p[i] != p[i + 1]) & (inside > t[i]) & (inside < t[i + 1])
    if ramp.any():
        j = i[ramp]
        w = (inside[ramp] - t[j]) / (t[j + 1] - t[j])
        payload[:n_plan][ramp] = p[j] + w * (p[j + 1] - p[j])
    return payload, phase


def build_reference(table: TrajectoryTable, torso: Torso, control_rate_hz: float = 1000.0, *,
                    hold_s: float = 0.0, upper_body_izz_kgm2: float | None = None) -> Reference:
    """Resample ``table`` on the control ticks of ``control_rate_hz`` (see the module docstring).

    Raises:
        InvalidInputError: not a TrajectoryTable, fewer than 2 samples, a cell the robot cannot execute
            or TCP columns of another robot (``check_table``), a rate outside [10, 20000] Hz (``execute``
            accepts only the rates whose period is a whole number of physics steps), a hold outside
            [0, 10] s, or more than ``MAX_TICKS`` ticks.
    """
    expect_type(table, TrajectoryTable, "table", "a torso_planner.verify.table.TrajectoryTable")
    if len(table) < 2:
        raise InvalidInputError("table", f"needs at least 2 samples, has {len(table)}")
    check_table(table, torso)
    for name in ("t_s", "payload_kg", "q", "dq", "ddq", "tau"):
        arr = np.asarray(getattr(table, name), dtype=float)
        if not np.isfinite(arr).all():
            raise InvalidInputError("table", f"column {name} has NaN or inf cells (the torque columns are needed "
                                             f"as the feedforward)")
    if (np.diff(table.t_s) <= 0).any():
        raise InvalidInputError("table", "time is not strictly increasing")
    rate = finite_scalar(control_rate_hz, "control_rate_hz", positive=True)
    if not 10.0 <= rate <= 20000.0:
        raise InvalidInputError("control_rate_hz", f"must be in [10, 20000] Hz, got {rate:g}")
    hold = bounded_scalar(hold_s, "hold_s", MAX_HOLD_S, "s")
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
    payload, phase = _payload_on_ticks(table, ticks, n_plan)
    q1_static = bool(np.all(table.dq[:, 0] == 0.0) and np.all(table.ddq[:, 0] == 0.0)
                     and np.ptp(table.q[:, 0]) == 0.0)
    mass = np.empty((n, 3, 3))
    # the mass matrix and the torques are linear in the payload (a point mass on the chest), so two
    # models give every tick's exactly, however many payloads a load transfer's ramp passes through
    top = float(payload.max())
    dyn0 = TorsoDynamics(torso, 0.0, upper_body_izz_kgm2=upper_body_izz_kgm2)
    dyn1 = TorsoDynamics(torso, top, upper_body_izz_kgm2=upper_body_izz_kgm2) if top > 0 else dyn0
    w = payload / top if top > 0 else np.zeros(n)
    m0 = dyn0.mass_matrix(q).reshape(-1, 3, 3)
    mass[:] = m0 + w[:, None, None] * (dyn1.mass_matrix(q).reshape(-1, 3, 3) - m0)
    if not q1_static:
        t0 = dyn0.inverse_dynamics(q, dq, ddq).reshape(-1, 3)[:, 0]
        tau_ff[:, 0] = t0 + w * (dyn1.inverse_dynamics(q, dq, ddq).reshape(-1, 3)[:, 0] - t0)
    return Reference(t_s=ticks, q=q, dq=dq, ddq=ddq, tau_ff=tau_ff, payload_kg=payload, phase=phase,
                     tcp=torso.fk(q[:, 1:]), mass_matrix=mass, dt_s=dt)


__all__ = ["Reference", "build_reference", "check_table", "table_problem", "tcp_mismatch", "MAX_TICKS",
           "JOINT_TOLERANCE_RAD", "SPEED_FACTOR", "TCP_TOLERANCE_M"]
