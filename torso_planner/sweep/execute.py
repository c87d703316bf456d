"""Execute one sweep run's planned lift in MuJoCo: the ``ExecutionDraw`` of the run -> the record's execution fields.

A run of a sweep with ``execute = true`` carries an ``ExecutionDraw`` (the module docstring of
``torso_planner.sweep.engine``). After ``solve_lift`` the worker hands the result to
``execution_fields``, which runs ``torso_planner.execute.execute`` on the lift's trajectory table with the
default controller and tolerances (PD 5 Hz critically damped, 1 kHz control, MuJoCo implicitfast
0.5 ms; within tolerance: TCP error <= 5 mm, no saturation, no Table I excursion) and returns the
``sweep_records.EXEC_FIELDS``:

* ``payload_actual_kg``, ``payload_error`` (e), ``payload_error_inside`` (|e| <= the sweep's
  ``payload_tolerance``): the draw;
* ``executed_ok``: the plan succeeded *and* its execution was within tolerance (False when the
  plan failed: a lift that was not planned cannot be executed);
* ``exec_status``: ``torso_planner.execute.ExecStatus`` value, ``not_planned`` when the plan failed, or
  ``error`` when the execution raised (its message is ``exec_reason``; the planned outcome is kept);
* ``exec_reason`` (every failed tolerance with its numbers), ``exec_max_tcp_error_m`` [m],
  ``exec_saturation_s`` [s] (any motor), ``exec_peak_command_ratio`` (largest commanded
  |tau| / limit over the motors), ``exec_table1_excursion_rad`` [rad]: the metrics that decide it. A run in a scene is executed among
its solids (``ContactScene.of_lift``): a contact fails the execution (``exec_status`` collision).

The executed table is the sweep's own (``sweep_worker.SWEEP_TABLE_RATE_HZ``, 200 Hz): the
reference interpolates it to the 1 kHz control clock (cubic Hermite in q, dq; linear torque).
Measured on the robust 10 kg lifts at 0.35 m and 0.5 m, executed with 9, 11 and 12 kg, 2 ms delay
and noise: the 200 Hz and the 1 kHz tables give the same statuses, TCP errors within 0.01 mm and
saturation times within 1 ms.
"""
from __future__ import annotations

import logging
import math
import time

from torso_planner.execute import SensorNoise, execute
from torso_planner.execute.scene_geoms import ContactScene
from torso_planner.sweep.records import EXEC_FIELDS

log = logging.getLogger(__name__)

NOT_PLANNED = "not_planned"
"""``exec_status`` of a run whose plan failed (nothing to execute)."""
EXEC_ERROR = "error"
"""``exec_status`` of a run whose execution raised (a bug or an input the simulation refuses)."""


def execution_fields(run, result) -> dict:
    """The ``EXEC_FIELDS`` and ``execute_s`` of ``run`` (a ``Run`` with an execution draw) planned as ``result``."""
    draw = run.execution_draw()
    out = dict.fromkeys(EXEC_FIELDS + ("execute_s",), math.nan)
    out.update(payload_actual_kg=draw.payload_actual_kg, payload_error=draw.payload_error,
               payload_error_inside=draw.inside, executed_ok=False, exec_reason="")
    if not result.ok:
        out["exec_status"] = NOT_PLANNED
        return out
    t0 = time.perf_counter()
    try:
        ex = execute(result.table, run.lift_task().torso_model(), payload_actual_kg=draw.payload_actual_kg,
                     delay_s=draw.delay_s, noise=SensorNoise(draw.noise_q_rad, draw.noise_dq_rad_s), seed=draw.seed,
                     scene=ContactScene.of_lift(result))
    except Exception as exc:  # noqa: BLE001 -- record it, keep the planned outcome, keep sweeping
        log.exception("execution of run %s raised", run.run_id)
        out.update(exec_status=EXEC_ERROR, exec_reason=f"{type(exc).__name__}: {exc}",
                   execute_s=time.perf_counter() - t0)
        return out
    m = ex.metrics
    out.update(executed_ok=ex.ok, exec_status=str(ex.status), exec_reason=ex.reason,
               exec_max_tcp_error_m=m.max_tcp_error_m, exec_saturation_s=m.saturation_time_any_s,
               exec_peak_command_ratio=float(max(m.peak_commanded_ratio)),
               exec_table1_excursion_rad=m.table1_excursion_rad, execute_s=time.perf_counter() - t0)
    return out


__all__ = ["execution_fields", "NOT_PLANNED", "EXEC_ERROR"]
