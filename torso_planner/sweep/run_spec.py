"""One fully determined run of a sweep: its task, its execution draw (if it executes) and its id.

A ``Run`` crosses process boundaries as ``Run.to_dict()`` (plain JSON types: the worker children and
the Dask tasks rebuild it with ``Run.from_dict``); its id is ``run_id_of`` its task (the engine's
docstring says what is hashed).
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, fields

from torso_planner.tasks.lift import LiftTask


@dataclass(frozen=True)
class Run:
    """One fully determined run of a sweep.

    Attributes:
        run_id: 16 hex digits, a hash of ``task`` (stable across processes and machines).
        index: position in the sweep's run list (the order of tables and logs).
        draw: position index (random draw or grid point).
        repetition: OMPL seed index at this position.
        task: ``LiftTask.to_dict()`` of the run (plain JSON types; workers rebuild the task).
        execution: ``ExecutionDraw.to_dict()`` when the planned lift is also executed in MuJoCo, else None.
        scene: for a run in a scene, ``SceneCase.meta()`` (label, name, source, family, seed, params,
            place, sha, file; ``torso_planner.sweep.scenes``), else None. The task then carries the
            scene as a table (``task["scene"]``) and the place target (``task["place"]``).
    """

    run_id: str
    index: int
    draw: int
    repetition: int
    task: dict
    execution: dict | None = None
    scene: dict | None = None

    def lift_task(self) -> LiftTask:
        return LiftTask.from_dict(self.task)

    def execution_draw(self) -> "ExecutionDraw | None":
        return None if self.execution is None else ExecutionDraw.from_dict(self.execution)

    def to_dict(self) -> dict:
        d = {"run_id": self.run_id, "index": self.index, "draw": self.draw, "repetition": self.repetition,
             "task": self.task}
        if self.execution is not None:
            d["execution"] = self.execution
        if self.scene is not None:
            d["scene"] = self.scene
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Run":
        ex, sc = d.get("execution"), d.get("scene")
        return cls(str(d["run_id"]), int(d["index"]), int(d["draw"]), int(d["repetition"]), dict(d["task"]),
                   None if ex is None else dict(ex), None if sc is None else dict(sc))


@dataclass(frozen=True)
class ExecutionDraw:
    """How one run's planned lift is executed in MuJoCo (``torso_planner.sweep.execute``).

    Attributes:
        payload_error: relative error e of the actual payload (actual = planned * (1 + e)).
        payload_planned_kg: the planned payload [kg]; payload_actual_kg: the mass attached at the grasp [kg].
        payload_tolerance: the relative tolerance of the sweep; ``inside`` is |e| <= it (always for a
            planned payload of 0: the actual one is 0 too).
        delay_s: measurement-to-torque delay [s]; noise_q_rad [rad], noise_dq_rad_s [rad/s]: sensor noise (std).
        seed: seed of the noise.
    """

    payload_error: float
    payload_planned_kg: float
    payload_actual_kg: float
    payload_tolerance: float
    delay_s: float
    noise_q_rad: float
    noise_dq_rad_s: float
    seed: int

    @property
    def inside(self) -> bool:
        """The actual payload is inside the tolerance interval (a relative 1e-12 of slack for the interval's ends)."""
        return self.payload_planned_kg == 0.0 or abs(self.payload_error) <= self.payload_tolerance * (1.0 + 1e-12)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ExecutionDraw":
        return cls(**{f.name: d[f.name] for f in fields(cls)})


def canonical_sha1(obj) -> str:
    """SHA-1 (40 hex digits) of the canonical JSON of ``obj`` (sorted keys, no spaces, no NaN)."""
    return hashlib.sha1(json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()).hexdigest()


def run_id_of(task: dict) -> str:
    """Stable id of a task dict: the first 16 hex digits of ``canonical_sha1``."""
    return canonical_sha1(task)[:16]
