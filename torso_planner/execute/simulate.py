"""Execute a planned trajectory in MuJoCo: tracking controller, mismatch, saturation, metrics.

``execute(table, torso, ...)`` builds the MJCF from the same ``Torso`` (``torso_planner.execute.mjcf``), the
reference on the controller's clock (``torso_planner.execute.reference``) and runs the closed loop:

* physics: MuJoCo, ``implicitfast``, ``timestep_s`` = 0.5 ms; the controller runs at
  ``control_rate_hz`` (1 kHz: every 2 physics steps; a whole number of physics steps,
  ``control_substeps``, checked before anything else is built) with a zero-order hold on its command;
* at each control tick k (t_k = k / rate): measure q, dq (+ the seeded Gaussian noise), compute
  tau_ff + PD (``torso_planner.execute.controller``), with ``repulsion`` add the safety layer's bounded
  torque (``torso_planner.execute.safety``: the paper's repulsion field, zero away from the boundary, never
  beyond a torque limit), clip it to the actuator ranges (a saturated tick when clipping changed
  it), and queue it; a command is applied ``delay_s`` later (rounded to whole
  physics steps: 2 ms = 4 steps). Before the first delayed command arrives the motors apply the
  command of tick 0 (the robot was standing still before the execution started);
* the payload: at every tick MuJoCo's payload body gets the file's payload of that time (the
  reference's: linear within a phase, so a ramp is followed tick by tick, a step at a change of
  phase such as the grasp), scaled by actual / planned (``payload_actual_kg``, default the file's
  largest payload = planned), by writing ``model.body_mass`` between two steps;
* the plant's friction is in the MJCF; the start state is the plan's first sample;
* the simulated torso has no end stops (like ``control/``): the run stops early when a joint is
  ``END_STOP_RAD`` (10 deg) beyond Table I after a tick's physics steps, where a real torso would
  be on its end stops (the Table I excursion is then part of the reason; that state is not
  recorded, so no recorded state is past the end stops by more than one tick's motion), and with
  status ``diverged`` when the state becomes non-finite or MuJoCo reports a bad acceleration (a
  numerical failure).

With ``scene`` (a ``torso_planner.execute.scene_geoms.ContactScene``: the task was planned in a scene) the
MJCF has the scene's solids and the robot's collision solids, and a
``torso_planner.execute.contacts.ContactMonitor`` switches the geoms of each tick's phase and tallies
MuJoCo's robot-scene contacts after every physics step (the result's ``contacts``); a penetration
fails the execution (``collision``). Without one there are no contacts.

Recorded at each tick (K ticks): the true state before the tick's first physics step, that
step's acceleration, applied actuator torques and TCP (MuJoCo's ``tcp`` site). The result's
``status`` comes from ``torso_planner.execute.verdict.judge`` with the given tolerances.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from torso_planner.model.torso import Torso
from torso_planner.errors import InvalidInputError
from torso_planner.verify.table import TrajectoryTable

from torso_planner.execute.contacts import ContactMonitor, ContactReport
from torso_planner.execute.controller import Gains, TrackingController
from torso_planner.execute.metrics import ExecutionMetrics, compute_metrics
from torso_planner.execute.mismatch import Friction, Mismatch, SensorNoise
from torso_planner.validate import expect_type, finite_scalar
from torso_planner.execute.mjcf import DEFAULT_TIMESTEP_S, build_mjcf
from torso_planner.execute.plant import TorsoPlant
from torso_planner.execute.reference import Reference, build_reference
from torso_planner.execute.safety import Repulsion, SafetyLayer
from torso_planner.execute.scene_geoms import ContactScene
from torso_planner.execute.verdict import ExecStatus, Tolerances, judge

log = logging.getLogger(__name__)

MIN_CONTROL_RATE_HZ = 10.0
"""Slowest controller accepted [Hz]."""
END_STOP_RAD = math.radians(10.0)
"""A joint this far beyond Table I stops the run (a real torso would be on its end stops) [rad]."""


@dataclass(frozen=True)
class ExecutionResult:
    """One execution of a trajectory (K control ticks; joints q1..q4, motors tau1..tau3).

    Attributes:
        status, reason: ``ExecStatus`` and every failed tolerance with its numbers ("" when ok).
        t_s: (K,) [s]; phase: (K,) planned phase names; payload_kg: (K,) mass attached [kg].
        q, dq, ddq: (K, 4) executed joints [rad, rad/s, rad/s^2] (true state, not the measurement).
        tcp: (K, 2) executed TCP (x, z) in the chest's sagittal plane [m].
        q_plan: (K, 3) desired q1..q3 [rad]; tcp_plan: (K, 2) planned TCP [m].
        tau_ff, tau_cmd, tau_applied: (K, 3) feedforward, unclipped command, applied actuator torque [N m].
        tau_safety: (K, 3) the torque the safety layer added to the command [N m] (zeros without ``repulsion``);
        boundary_distance_m: (K,) d_min of the repulsion field at the measured state [m] (NaN without it).
        saturated: (K, 3) bool, the motor's command was clipped at that tick.
        metrics: ``ExecutionMetrics``.
        mismatch, gains, tolerances: what was executed with; repulsion: the safety layer's
            ``torso_planner.execute.safety.Repulsion`` (None: off).
        ctrl_range: ((lo, hi),) * 3 actuator ranges [N m]; timestep_s, control_rate_hz, delay_steps.
        timings: seconds: reference_s, build_s, loop_s, metrics_s, total_s.
        mjcf: the model's XML text.
        torso: the robot.
        contacts: the robot-scene contact check (``torso_planner.execute.contacts.ContactReport``), None
            without a scene.
    """

    status: ExecStatus
    reason: str
    t_s: np.ndarray
    phase: np.ndarray
    payload_kg: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tcp: np.ndarray
    q_plan: np.ndarray
    tcp_plan: np.ndarray
    tau_ff: np.ndarray
    tau_cmd: np.ndarray
    tau_applied: np.ndarray
    saturated: np.ndarray
    metrics: ExecutionMetrics
    mismatch: Mismatch
    gains: Gains
    tolerances: Tolerances
    ctrl_range: tuple
    timestep_s: float
    control_rate_hz: float
    delay_steps: int
    timings: dict = field(default_factory=dict)
    mjcf: str = ""
    torso: Torso | None = None
    tau_safety: np.ndarray | None = None
    boundary_distance_m: np.ndarray | None = None
    repulsion: Repulsion | None = None
    contacts: ContactReport | None = None

    @property
    def ok(self) -> bool:
        return self.status is ExecStatus.OK

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def safety_summary(self) -> dict:
        """How much the safety layer acted: ticks with a non-zero torque, their time [s], the largest |torque|
        per motor [N m] and the smallest boundary distance [m] ({} without ``repulsion``)."""
        if self.repulsion is None or self.tau_safety is None:
            return {}
        act = np.abs(self.tau_safety).max(axis=1) > 0.0
        d = self.boundary_distance_m
        return {"active_ticks": int(act.sum()), "active_s": float(act.sum() / self.control_rate_hz),
                "max_abs_torque_nm": [float(v) for v in np.abs(self.tau_safety).max(axis=0)],
                "min_boundary_distance_m": float(np.nanmin(d)) if d is not None and np.isfinite(d).any() else None}

    def to_table(self) -> TrajectoryTable:
        """The executed trajectory as a ``TrajectoryTable`` (tau = the applied tau2, tau3; payload = attached)."""
        return TrajectoryTable(t_s=self.t_s, phase=self.phase, payload_kg=self.payload_kg, tcp=self.tcp,
                               q=self.q, dq=self.dq, ddq=self.ddq, tau=self.tau_applied[:, 1:])

    def summary(self) -> dict:
        """JSON-ready: status, reason, metrics, settings, timings."""
        return {"status": str(self.status), "reason": self.reason, "metrics": self.metrics.to_dict(),
                "mismatch": self.mismatch.to_dict(), "gains": self.gains.to_dict(),
                "tolerances": self.tolerances.to_dict(),
                "repulsion": None if self.repulsion is None else dict(self.repulsion.to_dict(),
                                                                      **self.safety_summary()),
                "actuator_limits_nm": [list(r) for r in self.ctrl_range],
                "timestep_s": self.timestep_s, "control_rate_hz": self.control_rate_hz,
                "delay_steps": self.delay_steps, "torso": None if self.torso is None else self.torso.name,
                "contacts": None if self.contacts is None else self.contacts.to_dict(),
                "timings_s": {k: round(v, 6) for k, v in self.timings.items()}}


def control_substeps(control_rate_hz, timestep_s: float = DEFAULT_TIMESTEP_S) -> tuple[int, float]:
    """(n, rate): the physics steps per control period and the rate [Hz] of a controller at
    ``control_rate_hz`` on physics steps of ``timestep_s`` [s].

    Accepted: the rates whose period is a whole number n >= 1 of physics steps, i.e. the physics rate
    / n, down to ``MIN_CONTROL_RATE_HZ`` (2000, 1000, 666.667, 500, 400, ..., 10 Hz at 0.5 ms). A rate
    within 1e-6 of one (666.667 for 2000/3) is taken as that one. Raises ``InvalidInputError``
    ("control_rate_hz") naming the value, the accepted rates and the nearest ones.
    """
    rate = finite_scalar(control_rate_hz, "control_rate_hz", positive=True)
    step = finite_scalar(timestep_s, "timestep_s", positive=True)
    physics = 1.0 / step
    n_max = max(1, int(math.floor(physics / MIN_CONTROL_RATE_HZ + 1e-9)))
    x = physics / rate
    n = int(round(x)) if x < 1e9 else 0
    if 1 <= n <= n_max and abs(n / x - 1.0) <= 1e-6:
        exact = abs(n * step - 1.0 / rate) <= 1e-9 / rate
        return n, (rate if exact else 1.0 / (n * step))
    shown = [physics / k for k in range(1, min(n_max, 5) + 1)]
    listing = ", ".join(f"{v:g}" for v in shown) + (f", ..., {physics / (n_max - 1):g}, {physics / n_max:g}"
                                                    if n_max > 7 else "")
    near = sorted({min(max(k, 1), n_max) for k in (math.floor(x), math.ceil(x))} if x < 1e9 else {n_max})
    nearest = " and ".join(f"{physics / k:g}" for k in near)
    raise InvalidInputError("control_rate_hz", f"{rate:g} Hz: the control period ({1e3 / rate:g} ms) must be a whole "
                                               f"number of physics steps of {step * 1e3:g} ms, so the accepted rates "
                                               f"are {physics:g} Hz / n for n = 1..{n_max}: {listing} Hz "
                                               f"(nearest: {nearest} Hz)")


def _actual_payload(ref: Reference, mismatch: Mismatch) -> tuple[np.ndarray, float, float]:
    planned = float(ref.payload_kg.max())
    actual = planned if mismatch.payload_actual_kg is None else float(mismatch.payload_actual_kg)
    if planned == 0.0:
        if actual > 0.0:
            raise InvalidInputError("payload_actual_kg", f"{actual:g} kg, but the trajectory never carries a payload "
                                                         f"(its payload_kg column is 0): nothing to attach it to")
        return np.zeros(len(ref)), planned, actual
    return ref.payload_kg * (actual / planned), planned, actual


def execute(table: TrajectoryTable, torso: Torso, *, payload_actual_kg: float | None = None,
            friction: Friction | None = None, noise: SensorNoise | None = None, delay_s: float = 0.0, seed: int = 0,
            gains: Gains | None = None, tolerances: Tolerances | None = None, control_rate_hz: float = 1000.0,
            timestep_s: float = DEFAULT_TIMESTEP_S, hold_s: float = 0.0, tau1_limit_nm: float | None = None,
            payload_offset_m=(0.0, 0.0), upper_body_izz_kgm2: float | None = None,
            repulsion: Repulsion | None = None, scene: ContactScene | None = None) -> ExecutionResult:
    """Execute ``table`` on the MuJoCo model of ``torso`` (see the module docstring).

    Args:
        table: the planned trajectory (``TrajectoryTable``, e.g. ``TrajectoryTable.read_csv``); its
            tau2_nm, tau3_nm columns are the feedforward.
        torso: the robot (geometry, upper-body mass, the motor limits the actuators saturate at).
        payload_actual_kg: the mass attached at the grasp [kg] (None: the file's).
        friction: the plant's joint friction (None: none). noise: sensor noise (None: none).
        delay_s: measurement-to-torque delay [s], in [0, 0.1] (rounded to whole physics steps).
        seed: seed of the noise.
        gains: PD design (default ``Gains()``: 5 Hz, critically damped).
        tolerances: acceptance (default ``Tolerances()``: 5 mm, no saturation, no Table I excursion).
        control_rate_hz: controller rate [Hz] (``control_substeps``: 2000 Hz / n, n = 1..200, at 0.5 ms).
        timestep_s: physics step [s] (0.5 ms).
        hold_s: time to hold the final pose after the trajectory's end [s].
        tau1_limit_nm: the q1 motor limit (None: the largest |tau2| limit).
        payload_offset_m: (x, z) of the payload in the chest frame [m] (the TCP by default, as planned).
        upper_body_izz_kgm2: the upper body's inertia [kg m^2] (None: the torso's, ``torso.upper_body_izz_kgm2``,
            as ``TorsoDynamics`` uses it: one model for the planner, the controller and MuJoCo).
        repulsion: the safety layer's parameters (``torso_planner.execute.safety.Repulsion``), None: off.
        scene: the scene the task was planned in with the robot's collision solids and the contexts of
            its phases (``ContactScene``, e.g. ``ContactScene.of_sidecar``), None: no scene, no contacts.

    Returns:
        ``ExecutionResult``; expected failures (saturation, tracking error, Table I, divergence)
        are its status. Raises ``InvalidInputError`` for bad input.
    """
    t0 = time.perf_counter()
    mismatch = Mismatch(payload_actual_kg=payload_actual_kg, friction=Friction() if friction is None else friction,
                        noise=SensorNoise() if noise is None else noise, delay_s=delay_s, seed=seed)
    gains = expect_type(Gains() if gains is None else gains, Gains, "gains")
    tolerances = expect_type(Tolerances() if tolerances is None else tolerances, Tolerances, "tolerances")
    expect_type(repulsion, (Repulsion, type(None)), "repulsion", "an torso_planner.execute.safety.Repulsion or None")
    expect_type(scene, (ContactScene, type(None)), "scene", "a torso_planner.execute.scene_geoms.ContactScene or None")
    n_sub, rate = control_substeps(control_rate_hz, timestep_s)
    ref = build_reference(table, torso, rate, hold_s=hold_s, upper_body_izz_kgm2=upper_body_izz_kgm2)
    actual, planned_kg, actual_kg = _actual_payload(ref, mismatch)
    t1 = time.perf_counter()
    xml = build_mjcf(torso, payload_kg=0.0, upper_body_izz_kgm2=upper_body_izz_kgm2, friction=mismatch.friction,
                     tau1_limit_nm=tau1_limit_nm, payload_offset_m=payload_offset_m, timestep_s=timestep_s,
                     contacts=scene)
    plant = TorsoPlant(xml)
    ctrl = TrackingController(ref, gains)
    layers = _Layers(None if repulsion is None else SafetyLayer(torso, ref.payload_kg, repulsion, plant.ctrl_range),
                     None if scene is None else ContactMonitor(plant, scene, ref.phase, ref.t_s))
    t2 = time.perf_counter()
    rec, stop, diverged = _run(plant, ref, ctrl, actual, mismatch, n_sub, torso, layers)
    contacts = None if layers.contacts is None else layers.contacts.report()
    t3 = time.perf_counter()
    k = rec["q"].shape[0]
    metrics = compute_metrics(ref, torso, q=rec["q"], tcp_xz=rec["tcp"], tau_cmd=rec["cmd"], tau_applied=rec["applied"],
                              saturated=rec["sat"], payload_actual=actual[:k], ctrl_range=plant.ctrl_range,
                              payload_planned_kg=planned_kg, payload_actual_kg=actual_kg)
    status, reason = judge(metrics, tolerances, diverged=diverged, stopped=stop, contacts=contacts)
    t4 = time.perf_counter()
    timings = {"reference_s": t1 - t0, "build_s": t2 - t1, "loop_s": t3 - t2, "metrics_s": t4 - t3, "total_s": t4 - t0}
    log.info("execution %s in %.3f s (%d ticks): %s", status, t4 - t0, k, reason or "within tolerance")
    return ExecutionResult(
        status=status, reason=reason, t_s=ref.t_s[:k], phase=ref.phase[:k], payload_kg=actual[:k], q=rec["q"],
        dq=rec["dq"], ddq=rec["ddq"], tcp=rec["tcp"], q_plan=ref.q[:k], tcp_plan=ref.tcp[:k], tau_ff=ref.tau_ff[:k],
        tau_cmd=rec["cmd"], tau_applied=rec["applied"], saturated=rec["sat"], metrics=metrics, mismatch=mismatch,
        gains=gains, tolerances=tolerances, ctrl_range=tuple(tuple(map(float, r)) for r in plant.ctrl_range),
        timestep_s=float(timestep_s), control_rate_hz=float(1.0 / ref.dt_s), delay_steps=mismatch.delay_steps(timestep_s),
        timings=timings, mjcf=xml, torso=torso, tau_safety=rec["safety"], boundary_distance_m=rec["dist"],
        repulsion=repulsion, contacts=contacts)


class _Layers(NamedTuple):
    """What runs with the loop besides the controller: the safety layer and the contact check (None: off)."""

    safety: SafetyLayer | None
    contacts: ContactMonitor | None


def _run(plant: TorsoPlant, ref: Reference, ctrl: TrackingController, actual: np.ndarray, mismatch: Mismatch,
         n_sub: int, torso: Torso, layers: _Layers) -> tuple[dict, str, str]:
    """The closed loop. Returns the recorded arrays (K' <= K ticks), an end-stop message and a
    numerical-failure message ("" each if the run went through)."""
    import mujoco
    model, data = plant.model, plant.data
    n = len(ref)
    nd = mismatch.delay_steps(plant.timestep_s)
    rng = np.random.default_rng(mismatch.seed)
    noise_q = rng.standard_normal((n, 3)) * mismatch.noise.q_rad
    noise_dq = rng.standard_normal((n, 3)) * mismatch.noise.dq_rad_s
    lo, hi = plant.ctrl_range[:, 0].copy(), plant.ctrl_range[:, 1].copy()
    rec = {"q": np.empty((n, 4)), "dq": np.empty((n, 4)), "ddq": np.empty((n, 4)), "tcp": np.empty((n, 2)),
           "cmd": np.empty((n, 3)), "applied": np.empty((n, 3)), "sat": np.zeros((n, 3), dtype=bool),
           "safety": np.zeros((n, 3)), "dist": np.full(n, np.nan)}
    clipped = np.empty((n, 3))
    plant.reset(ref.q[0], ref.dq[0])
    bad_acc = int(mujoco.mjtWarning.mjWARN_BADQACC)
    warn0 = int(data.warning[bad_acc].number)
    current = 0.0
    qpos, qvel, qacc, force, site = data.qpos, data.qvel, data.qacc, data.actuator_force, data.site_xpos[plant.tcp_site]
    stop, diverged, k = "", "", 0
    (lo1, hi1), (lo2, hi2), (lo3, hi3), (lo23, hi23) = (torso.q1_range_rad, torso.q2_range_rad,
                                                        torso.q3_range_rad, torso.q23_range_rad)
    es = END_STOP_RAD
    safety, contacts = layers
    for k in range(n):
        if actual[k] != current:
            current = float(actual[k])
            model.body_mass[plant.payload_body] = current
        q, dq = qpos.copy(), qvel.copy()
        rec["q"][k], rec["dq"][k] = q, dq
        if contacts is not None:
            contacts.enter(k, q)
        qm, dqm = q[:3] + noise_q[k], dq[:3] + noise_dq[k]
        c = ctrl.command(k, qm, dqm)
        if safety is not None:
            add, rec["dist"][k] = safety.torque(ref.payload_kg[k], qm, dqm, ref.mass_matrix[k], c)
            rec["safety"][k] = add
            c = c + add
        cl = np.minimum(np.maximum(c, lo), hi)
        rec["cmd"][k], clipped[k] = c, cl
        rec["sat"][k] = cl != c
        i0 = k * n_sub
        for j in range(n_sub):
            src = (i0 + j - nd) // n_sub
            data.ctrl[:] = clipped[src if src > 0 else 0]
            mujoco.mj_step(model, data)
            if contacts is not None:
                contacts.after_step(k)
            if j == 0:
                rec["ddq"][k] = qacc
                rec["applied"][k] = force
                cz, sz = math.cos(q[0]), math.sin(q[0])
                rec["tcp"][k] = (cz * site[0] + sz * site[1], site[2])
        if int(data.warning[bad_acc].number) != warn0:
            diverged = f"at t = {ref.t_s[k]:.4f} s MuJoCo reported a bad acceleration (the simulation was reset)"
        elif not (np.isfinite(qpos).all() and np.isfinite(qvel).all()):
            diverged = f"at t = {ref.t_s[k]:.4f} s the state is not finite"
        else:
            q1, q2, q3 = qpos[0], qpos[1], qpos[2]   # the state after the tick's steps: a run stops before
            if (q1 < lo1 - es or q1 > hi1 + es or q2 < lo2 - es or q2 > hi2 + es or q3 < lo3 - es or q3 > hi3 + es
                    or q2 + q3 < lo23 - es or q2 + q3 > hi23 + es):
                stop = (f"stopped at t = {ref.t_s[k] + ref.dt_s:.3f} s of {ref.t_s[-1]:.3f} s with a joint "
                        f"{math.degrees(es):g} deg beyond Table I (a real torso would be on its end stops)")
        if stop or diverged:
            log.info("execution stopped: %s", stop or diverged)
            break
    last = k + 1
    return {key: v[:last] for key, v in rec.items()}, stop, diverged


__all__ = ["execute", "ExecutionResult", "control_substeps", "MIN_CONTROL_RATE_HZ"]
