"""torso_planner: feasibility-aware motion planning for the tendon-coupled torso of DLR's Rollin' Justin.

The subpackages follow the data flow, each importing only the ones before it:

    model -> workspace -> world -> plan -> retime -> verify -> tasks -> control -> execute,  sweep, cli

``errors``, ``status``, ``validate``, ``files`` and ``toml_text`` are the foundation every stage uses.
The names below are the ones a user needs; each is defined once in its subpackage and imported from
there on first use (``execute_trajectory`` is ``execute.simulate.execute``: ``torso_planner.execute``
is the subpackage) (so ``import torso_planner`` stays cheap and ``torso --help`` does not load
OMPL, TOPP-RA or MuJoCo)::

    import torso_planner as tp
    result = tp.solve_lift(tp.LiftTask(object_distance_m=0.5, payload_kg=10.0))
"""
from __future__ import annotations

from torso_planner.lazy import lazy_exports

__version__ = "0.1.0"

_EXPORTS = {
    # model
    "Torso": "torso_planner.model.torso", "GRAVITY_M_S2": "torso_planner.model.torso",
    "Load": "torso_planner.model.load", "Margins": "torso_planner.model.margins",
    "TorsoDynamics": "torso_planner.model.dynamics", "ReachModel": "torso_planner.model.reach",
    "CollisionGeometry": "torso_planner.model.collision_geometry",
    "load_robot": "torso_planner.model.torso",
    # workspace
    "Workspace": "torso_planner.workspace.workspace", "Verdict": "torso_planner.workspace.explain",
    "Arc": "torso_planner.workspace.geometry", "Line": "torso_planner.workspace.geometry",
    # world
    "Scene": "torso_planner.world.scene", "PickObject": "torso_planner.world.scene",
    "PlaceTarget": "torso_planner.world.scene", "Box": "torso_planner.world.solids",
    "Cylinder": "torso_planner.world.solids", "load_scene": "torso_planner.world.files",
    "write_scene": "torso_planner.world.files",
    # verify
    "TrajectoryTable": "torso_planner.verify.table", "check_file": "torso_planner.verify.check",
    "check_table": "torso_planner.verify.check", "CheckResult": "torso_planner.verify.check",
    # tasks
    "LiftTask": "torso_planner.tasks.lift_task", "LiftResult": "torso_planner.tasks.lift_result",
    "solve_lift": "torso_planner.tasks.lift",
    "Task": "torso_planner.tasks.moves", "Move": "torso_planner.tasks.moves", "load_task_file": "torso_planner.tasks.moves",
    "plan_task": "torso_planner.tasks.plan_moves", "plan_move": "torso_planner.tasks.plan_moves",
    "TaskResult": "torso_planner.tasks.plan_moves", "PhaseLoad": "torso_planner.verify.phase_loads",
    "CapabilitySetting": "torso_planner.tasks.capability", "capability_curve": "torso_planner.tasks.capability",
    "capability_map": "torso_planner.tasks.capability",
    # execute
    "execute_trajectory": "torso_planner.execute.simulate:execute", "ExecutionResult": "torso_planner.execute.simulate",
    "Mismatch": "torso_planner.execute.mismatch", "Tolerances": "torso_planner.execute.verdict",
    # foundation
    "Status": "torso_planner.status",
    "TorsoError": "torso_planner.errors", "InvalidInputError": "torso_planner.errors",
    "UnknownNameError": "torso_planner.errors", "BackendError": "torso_planner.errors",
    "PlannerError": "torso_planner.errors", "TrajectoryFileError": "torso_planner.errors",
    "TaskFileError": "torso_planner.errors",
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
