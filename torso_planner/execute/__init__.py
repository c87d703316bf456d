"""Execute planned lifts in a physics engine: MuJoCo model, tracking controller, mismatch, metrics.

"Verified" in ``planner`` means: the trajectory fits the limits of a perfectly known point-mass
model. This package asks whether a torque-controlled robot can *follow* it:

* ``mjcf``: the MJCF generated from the same ``torso_planner.Torso`` (tendon coupling as a fixed
  tendon + equality constraint, saturating ``motor`` actuators, implicitfast, 0.5 ms);
* ``plant``: the compiled MuJoCo model and state (the only ``mujoco`` user);
* ``reference``: the trajectory file resampled on the controller's clock (feedforward, inertia);
* ``controller``: feedforward + inertia-scaled joint PD; ``mismatch``: payload, friction, noise, delay;
* ``safety``: the optional safety layer (the paper's repulsion field from ``control``, near the boundary only);
* ``scene_geoms``: a task's scene and the robot's collision solids as MuJoCo geoms (``ContactScene``);
  ``contacts``: the robot-scene contacts MuJoCo finds during the run (``ContactReport``);
* ``simulate``: ``execute(table, torso, ...) -> ExecutionResult``; ``metrics``, ``verdict``: how well, ok or not;
* ``files``, ``figures``, ``animation``: the executed CSV + metrics JSON, the figure, the GIF;
* the command ``torso execute TRAJ.csv --out DIR`` is in ``torso_planner.cli.execute``.

Data flow: TrajectoryTable + Torso [+ ContactScene] -> reference -> (plant <- mjcf) x controller x
mismatch [x contacts] -> simulate -> metrics -> verdict -> files / figures.
"""
from torso_planner.execute.contacts import ContactReport
from torso_planner.execute.controller import Gains, TrackingController
from torso_planner.execute.metrics import ExecutionMetrics
from torso_planner.execute.mismatch import Friction, Mismatch, SensorNoise
from torso_planner.execute.mjcf import build_mjcf
from torso_planner.execute.plant import TorsoPlant
from torso_planner.execute.safety import Repulsion
from torso_planner.execute.scene_geoms import ContactScene
from torso_planner.execute.simulate import ExecutionResult, execute
from torso_planner.execute.verdict import ExecStatus, Tolerances

__all__ = ["build_mjcf", "TorsoPlant", "execute", "ExecutionResult", "ExecutionMetrics", "ExecStatus", "Tolerances",
           "Gains", "TrackingController", "Friction", "SensorNoise", "Mismatch", "Repulsion", "ContactScene",
           "ContactReport"]
