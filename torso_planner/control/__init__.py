"""Reactive boundary repulsion for the coupled torso (paper Sec. II-E, III).

A potential-field torque controller that keeps the TCP inside the kinematic and load-dependent
dynamic workspace, a fixed-step simulator of the reduced dynamics, and the paper's experiments.

Data flow: ``CubicPotential`` (eq. 24) -> ``RepulsionField`` (per-boundary distances and normals
from ``torso_planner.Workspace`` primitives, implicit-load fix eq. 18-19, combination eq. 20-23)
-> ``RepulsionController`` (control law eq. 16, damping design eq. 17) -> ``simulate`` ->
``experiments``. Pinocchio is imported only through ``torso_planner.model.dynamics`` (simulator, law).
"""
from torso_planner.control.law import ControlOutput, RepulsionController, damping_matrix
from torso_planner.control.potential import CubicPotential, JointLimitPotential
from torso_planner.control.repulsion import BoundaryTerm, Repulsion, RepulsionField
from torso_planner.control.simulator import SimResult, simulate

__all__ = ["CubicPotential", "JointLimitPotential", "BoundaryTerm", "Repulsion", "RepulsionField",
           "RepulsionController", "ControlOutput", "damping_matrix", "SimResult", "simulate"]
