"""How well an execution followed its plan: tracking errors, saturation, peak torques, excursions.

All metrics are computed on the control ticks (the recorded samples). Definitions:

* joint tracking error: max over ticks of |q_i - q_d,i| for q1..q3 [rad];
* TCP tracking error: the 3-D distance between the executed TCP (MuJoCo's ``tcp`` site) and the
  planned one, R_z(q1_d) (x_d, 0, z_d) [m] (so a q1 error counts too); max, RMS and at the end;
* saturation: a tick where a motor's commanded torque is outside its ``ctrlrange`` (the actuator
  clipped it); time = ticks x control period [s], per motor and for any motor;
* peak commanded / applied torque per motor [N m] (largest magnitude, with its sign) and its ratio
  to the limit on its side (1.0 = at the limit; the applied torque never exceeds 1.0);
* Table I excursion: the largest amount by which the executed q1, q2, q3 or q2 + q3 leaves its
  range [rad] (0 inside), and the time spent outside [s];
* workspace excursion: the signed clearance (``Workspace.clearance``, > 0 inside) of the executed
  TCP in the workspace of the load it really carries at that tick, ``Load.carried(torso, m)``
  (m = 0 before the payload is attached, the actual payload after) with the robot's limits and
  ``Margins.none()`` (the paper's exact region: where the *static* torques fit the motors);
  its minimum [m], the binding constraint there, and the time outside [s]. The planned path's
  minimum clearance in the planned load case is given for comparison;
* coupling: max |q2 + q3 + q4| [rad] (the tendon equality constraint's error).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace import compiled
from torso_planner.workspace.workspace import Workspace

from torso_planner.execute.reference import Reference


@dataclass(frozen=True)
class ExecutionMetrics:
    """Scalar results of one execution (units in the names; per-motor tuples are (q1, q2, q3)).

    Attributes:
        duration_s: simulated time [s]; ticks: control ticks recorded.
        max_joint_error_rad: (3,) max |q - q_d|; max_tcp_error_m, rms_tcp_error_m, final_tcp_error_m.
        saturation_time_s: (3,) per motor; saturation_time_any_s: any motor [s].
        peak_commanded_nm, peak_applied_nm: (3,) signed peaks; *_ratio: (3,) peak / limit on its side.
        planned_peak_ratio: (3,) the feedforward's own peak ratio (the plan's use of the limits).
        table1_excursion_rad, table1_time_s: largest Table I excursion and time outside.
        workspace_min_clearance_m, workspace_binding, workspace_time_outside_s: see the module docstring.
        planned_min_clearance_m: the same for the planned path and the planned payload.
        coupling_max_rad: max |q2 + q3 + q4|.
        payload_planned_kg, payload_actual_kg: the file's and the attached payload [kg].
    """

    duration_s: float
    ticks: int
    max_joint_error_rad: tuple[float, float, float]
    max_tcp_error_m: float
    rms_tcp_error_m: float
    final_tcp_error_m: float
    saturation_time_s: tuple[float, float, float]
    saturation_time_any_s: float
    peak_commanded_nm: tuple[float, float, float]
    peak_commanded_ratio: tuple[float, float, float]
    peak_applied_nm: tuple[float, float, float]
    peak_applied_ratio: tuple[float, float, float]
    planned_peak_ratio: tuple[float, float, float]
    table1_excursion_rad: float
    table1_time_s: float
    workspace_min_clearance_m: float
    workspace_binding: str
    workspace_time_outside_s: float
    planned_min_clearance_m: float
    coupling_max_rad: float
    payload_planned_kg: float
    payload_actual_kg: float

    def to_dict(self) -> dict:
        """JSON-ready (tuples as lists, floats rounded to 9 significant digits)."""
        def r(v):
            if isinstance(v, float):
                return float(f"{v:.9g}") if math.isfinite(v) else None
            if isinstance(v, tuple):
                return [r(x) for x in v]
            return v
        return {k: r(v) for k, v in asdict(self).items()}


def signed_peak(tau: np.ndarray) -> np.ndarray:
    """Per column the entry of largest magnitude, with its sign. (K, n) -> (n,)."""
    k = np.argmax(np.abs(tau), axis=0)
    return tau[k, np.arange(tau.shape[1])]


def limit_ratio(tau: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Max over rows of tau / (the limit on its side), per column. (K, n), (n, 2) -> (n,).

    1.0 means at the limit; a limit of 0 on a side counts as infinitely far (ratio 0).
    """
    lo, hi = limits[:, 0], limits[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(hi > 0, tau / np.where(hi > 0, hi, 1.0), 0.0)
        down = np.where(lo < 0, tau / np.where(lo < 0, lo, -1.0), 0.0)
    return np.maximum(up, down).max(axis=0)


def table1_excursion(torso: Torso, q: np.ndarray) -> np.ndarray:
    """Per row, the largest amount [rad] by which q1, q2, q3 or q2 + q3 is outside Table I (0 inside). (K, 3) -> (K,)."""
    cols = (q[:, 0], q[:, 1], q[:, 2], q[:, 1] + q[:, 2])
    ranges = (torso.q1_range_rad, torso.q2_range_rad, torso.q3_range_rad, torso.q23_range_rad)
    out = np.zeros(q.shape[0])
    for v, (lo, hi) in zip(cols, ranges):
        out = np.maximum(out, np.maximum(lo - v, v - hi))
    return out


WORKSPACE_STEP_KG = 0.25
"""A load transfer passes through many payloads: the workspace clearance of a tick is taken for its
payload rounded to this step [kg] when a file holds more than 8 payloads, so one workspace is built
per step, not per tick (a reported metric of the execution; the file itself is checked exactly by
``torso check``)."""


def carried_workspace(torso: Torso, payload_kg: float) -> Workspace:
    """The workspace of the upper body carrying ``payload_kg`` [kg] at the robot's limits, ``Margins.none()``."""
    return Workspace(torso, Load.carried(torso, float(payload_kg)), torso.tau_limits_nm, Margins.none())


def _clearance_by_payload(torso: Torso, tcp: np.ndarray, payload: np.ndarray) -> np.ndarray:
    """(K,) workspace clearance [m] of the (K, 2) executed TCP points, each in the workspace of its row's
    (K,) payload [kg], in numpy unless the compiled kernel is loaded (``compiled.numpy_unless_loaded``)."""
    c = np.empty(tcp.shape[0])
    values, counts = np.unique(payload, return_counts=True)
    if values.size > 8:
        payload = np.round(payload / WORKSPACE_STEP_KG) * WORKSPACE_STEP_KG
    with compiled.numpy_unless_loaded():
        for m in np.unique(payload):
            sel = payload == m
            c[sel] = carried_workspace(torso, m).clearance(tcp[sel])
    return c


def tcp_3d(q1: np.ndarray, tcp_xz: np.ndarray) -> np.ndarray:
    """(K,), (K, 2) sagittal TCP -> (K, 3) world position R_z(q1) (x, 0, z) [m]."""
    return np.column_stack([np.cos(q1) * tcp_xz[:, 0], np.sin(q1) * tcp_xz[:, 0], tcp_xz[:, 1]])


def compute_metrics(ref: Reference, torso: Torso, *, q: np.ndarray, tcp_xz: np.ndarray, tau_cmd: np.ndarray,
                    tau_applied: np.ndarray, saturated: np.ndarray, payload_actual: np.ndarray,
                    ctrl_range: np.ndarray, payload_planned_kg: float, payload_actual_kg: float) -> ExecutionMetrics:
    """Metrics of K recorded ticks (K <= len(ref): a run that stopped early has fewer).

    Args:
        ref: the reference (its first K ticks are compared).
        torso: joint ranges and torque limits.
        q: (K, 4) executed joints [rad]; tcp_xz: (K, 2) executed TCP (MuJoCo's site) in the chest's
            sagittal plane [m] (the world position is R_z(q1) (x, 0, z)).
        tau_cmd, tau_applied: (K, 3) unclipped command and applied actuator torque [N m].
        saturated: (K, 3) bool, the command was clipped.
        payload_actual: (K,) mass attached at each tick [kg].
        ctrl_range: (3, 2) actuator ranges [N m].
        payload_planned_kg, payload_actual_kg: for the record.
    """
    k = q.shape[0]
    dt = ref.dt_s
    rq = ref.q[:k]
    err_q = np.abs(q[:, :3] - rq).max(axis=0)
    plan_world = tcp_3d(rq[:, 0], ref.tcp[:k])
    e_tcp = np.linalg.norm(tcp_3d(q[:, 0], tcp_xz) - plan_world, axis=1)
    sat_t = saturated.sum(axis=0) * dt
    clear = _clearance_by_payload(torso, tcp_xz, payload_actual)
    i_min = int(np.argmin(clear))
    with compiled.numpy_unless_loaded():
        binding = carried_workspace(torso, payload_actual[i_min]).binding(tcp_xz[i_min])
    planned_clear = _clearance_by_payload(torso, ref.tcp[:k], ref.payload_kg[:k])
    exc = table1_excursion(torso, q[:, :3])
    f = lambda a: tuple(float(v) for v in a)  # noqa: E731
    return ExecutionMetrics(
        duration_s=float((k - 1) * dt), ticks=int(k),
        max_joint_error_rad=f(err_q), max_tcp_error_m=float(e_tcp.max()),
        rms_tcp_error_m=float(np.sqrt(np.mean(e_tcp ** 2))), final_tcp_error_m=float(e_tcp[-1]),
        saturation_time_s=f(sat_t), saturation_time_any_s=float(saturated.any(axis=1).sum() * dt),
        peak_commanded_nm=f(signed_peak(tau_cmd)), peak_commanded_ratio=f(limit_ratio(tau_cmd, ctrl_range)),
        peak_applied_nm=f(signed_peak(tau_applied)), peak_applied_ratio=f(limit_ratio(tau_applied, ctrl_range)),
        planned_peak_ratio=f(limit_ratio(ref.tau_ff[:k], ctrl_range)),
        table1_excursion_rad=float(exc.max()), table1_time_s=float((exc > 0).sum() * dt),
        workspace_min_clearance_m=float(clear[i_min]), workspace_binding=str(binding),
        workspace_time_outside_s=float((clear < 0).sum() * dt),
        planned_min_clearance_m=float(planned_clear.min()),
        coupling_max_rad=float(np.abs(q[:, 1] + q[:, 2] + q[:, 3]).max()),
        payload_planned_kg=float(payload_planned_kg), payload_actual_kg=float(payload_actual_kg))


__all__ = ["ExecutionMetrics", "compute_metrics", "signed_peak", "limit_ratio", "table1_excursion", "tcp_3d"]
