"""The outcome of a lift: ``LiftResult`` and how it is put together from its phases (the exported
table, the timings, the result of a failed solve)."""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from torso_planner.model.torso import Torso
from torso_planner.validate import number

from torso_planner.workspace import cache as models
from torso_planner.errors import InvalidInputError
from torso_planner.tasks.grasp import GraspChoice
from torso_planner.tasks.phase import PhaseResult
from torso_planner.status import Status
from torso_planner.verify.table import TrajectoryTable
from torso_planner.verify.report import VerifyReport
from torso_planner.verify.check import check_table
from torso_planner.tasks.lift_task import LiftTask, task_phases
from torso_planner.tasks.load_transfer import carried_mass, ramp, transfer_torques

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LiftResult:
    """Outcome of ``solve_lift``.

    Attributes:
        status, reason: overall status; the reason names the phase and the constraint.
        task: the task solved.
        grasp: the grasp-pose choice (None if the start was invalid).
        phases: the phase results in order (approach, grasp, lift; in a scene approach, grasp,
            lift-off, lift[, carry, set-down, release, return]), as far as they got.
        table: the verified trajectory sampled at ``export_rate_hz`` (None unless ok).
        timings: seconds per step: grasp_s, plan_s, retime_s, verify_s, total_s.
        peak_tau_ratio: (tau2, tau3) peak |tau| / limit over the phases (None unless ok).
        scene_plan: in a scene, the ``torso_planner.tasks.scene_task.SceneTaskResult`` (TCP paths per phase).
        collision: in a scene, the dense collision re-check of the table
            (``torso_planner.verify.scene_verify.CollisionCheck``).
        holds: in a scene, {phase: ``torso_planner.world.payload.PayloadHold``} of the held motion phases.
    """

    status: Status
    reason: str
    task: LiftTask
    grasp: GraspChoice | None
    phases: tuple[PhaseResult, ...]
    table: TrajectoryTable | None
    timings: dict
    peak_tau_ratio: tuple[float, float] | None = None
    scene_plan: object | None = None
    collision: object | None = None
    holds: dict | None = None

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def duration_s(self) -> float:
        return sum(p.duration_s for p in self.phases)

    def check(self, rate_hz: float | None = None) -> VerifyReport:
        """Re-verify the returned trajectory from scratch with ``torso check``'s code (joint limits,
        coupling, speeds, recomputed torques, payload per phase, consistency).

        ``rate_hz``: None checks the returned table; a rate re-samples the retimed phases at that
        rate first (e.g. 5000 Hz for a denser look than the export).
        """
        if self.table is None:
            raise InvalidInputError("result", f"has no trajectory (status {self.status})")
        torso = self.task.torso_model()
        table = self.table
        if rate_hz is not None:
            rate = number(rate_hz, "rate_hz", lo=1.0, hi=1e5, unit="Hz")
            table = assemble_table(torso, self.phases, lambda m: models.dynamics(torso, m), rate)
        return check_table(table, torso, task_payload_kg=float(self.task.payload_kg),
                           min_rate_hz=min(100.0, float(rate_hz or 100.0)), phases=task_phases(self.task),
                           **self.task.robustness().check_kwargs(self.task.payload_kg)).report

    def summary(self) -> dict:
        """A JSON-ready summary: status, reason, durations, peak torque ratio, timings."""
        return {
            "status": str(self.status), "reason": self.reason,
            "object_distance_m": self.task.object_distance_m, "payload_kg": self.task.payload_kg,
            "grasp_tcp_m": None if self.grasp is None else [round(float(v), 4) for v in self.grasp.tcp],
            "phases": [{"name": p.name, "status": str(p.status), "duration_s": round(p.duration_s, 4),
                        "payload_kg": p.payload_kg, "direct": p.planner_direct,
                        "validity_checks": p.n_validity_checks} for p in self.phases],
            "duration_s": round(self.duration_s, 4),
            "peak_tau_ratio": None if self.peak_tau_ratio is None else [round(v, 4) for v in self.peak_tau_ratio],
            "timings_s": {k: round(v, 6) for k, v in self.timings.items()},
        } | ({} if self.task.scene is None else {
            "scene": self.task.scene_obj().name, "place": self.task.place,
            "collision": None if self.collision is None else {
                "ok": self.collision.ok, "min_clearance_m": round(self.collision.min_clearance_m, 6),
                "min_evaluated_m": round(self.collision.min_evaluated_m, 6),
                "required_m": self.collision.required_m, "phase": self.collision.phase,
                "part": self.collision.part, "obstacle": self.collision.obstacle}})


def fail_result(status, reason, task, grasp, phases, timings, t0):
    timings = dict(timings, total_s=time.perf_counter() - t0)
    log.info("lift %s: %s", status, reason)
    return LiftResult(status, reason, task, grasp, tuple(phases), None, timings)


def sum_timings(timings, phases):
    out = dict(timings)
    out["plan_s"] = sum(p.plan_timings.get("total_s", 0.0) for p in phases)
    out["retime_s"] = sum(p.retime_s for p in phases)
    out["verify_s"] = sum((p.verify.elapsed_s if p.verify is not None else 0.0) for p in phases)
    return out


def assemble_table(torso: Torso, phases, dynamics_of, rate_hz: float) -> TrajectoryTable:
    """Concatenate the phases, sampled at ``rate_hz`` (each phase including its end point).

    ``dynamics_of(payload_kg)``: the model carrying a payload (e.g. ``workspace.cache.dynamics``
    bound to the torso); a dwell holds the previous phase's end pose while the payload moves over
    from the previous phase's load to the next's (``torso_planner.tasks.load_transfer``)."""
    parts = []
    t_offset = 0.0
    prev_q = None
    for i, ph in enumerate(phases):
        n = max(2, int(math.ceil(ph.duration_s * rate_hz)) + 1)
        tt = np.linspace(0.0, ph.duration_s, n)
        if ph.trajectory is not None:
            q, qd, qdd = ph.trajectory.sample(tt)
            prev_q = ph.joint_path.q[-1]
            tau = dynamics_of(ph.payload_kg).inverse_dynamics(q, qd, qdd)[:, 1:]
            payload = np.full(tt.shape, ph.payload_kg)
        else:   # the dwell, at the end of the previous motion: the load moves over to the next phase's
            q, qd, qdd = np.tile(prev_q, (n, 1)), np.zeros((n, 3)), np.zeros((n, 3))
            m_from = phases[i - 1].payload_kg if i > 0 else ph.payload_kg
            m_to = phases[i + 1].payload_kg if i + 1 < len(phases) else ph.payload_kg
            lam = ramp(tt / ph.duration_s)
            tau = transfer_torques(dynamics_of(m_from), dynamics_of(m_to), prev_q, lam)[:, 1:]
            payload = carried_mass(tt, ph.duration_s, m_from, m_to)
        part = [tt + t_offset, np.full(tt.shape, ph.name, dtype=object), payload, q, qd, qdd, tau]
        if parts:
            # Two phases meet at rest at one time stamp, where the acceleration jumps (e.g. from the
            # dwell's 0 to the lift's first push). Keep the sample whose acceleration is larger, so
            # that the jump is seen by the step after it; the other value is seen by its own phase's
            # neighbouring samples.
            prev = parts[-1]
            if np.abs(qdd[0]).max() > np.abs(prev[5][-1]).max():
                parts[-1] = [a[:-1] for a in prev]
            else:
                part = [a[1:] for a in part]
        parts.append(part)
        t_offset += ph.duration_s
    t = np.concatenate([p[0] for p in parts])
    q3 = np.vstack([p[3] for p in parts])
    qd3 = np.vstack([p[4] for p in parts])
    qdd3 = np.vstack([p[5] for p in parts])
    full = lambda a: np.column_stack([a, -(a[:, 1] + a[:, 2])])  # noqa: E731
    return TrajectoryTable(t_s=t, phase=np.concatenate([p[1] for p in parts]),
                           payload_kg=np.concatenate([p[2] for p in parts]),
                           tcp=torso.fk(q3[:, 1:]), q=full(q3), dq=full(qd3), ddq=full(qdd3),
                           tau=np.vstack([p[6] for p in parts]))


