"""The workspace constraints, one kind per file, each described once (docs/model.md §1-2).

Every user -- the exact batch test and its compiled copy, the per-state test of the OMPL callback,
the constraint table (clearance, binding), the cell table, the exact segment checker and
``Workspace.explain`` -- reads a constraint's test, zero set and distance from its class here.

==================  ==============================================  ===========================
file                constraint                                       paper
==================  ==============================================  ===========================
``elbow``           the elbow / second link of a TCP point (shared)  eq. (2), IK on q3 >= 0
``q3_range``        q3 range as a radius band                        Table II arcs 2, 5
``joint_sector``    q2 / q2 + q3 bound as a sector test              Table II arcs 1, 4 / 3, 6
``kinematic``       the Table II region (+ clearance margin)         Table I / II
``clearance``       distance >= d from the Table II arcs             margin (docs/model.md §2)
``q3_min``          q3 >= q3_min (singularity margin)                margin
``tau2``            tau2 belt with the load disc                     eq. (8)
``tau3``            tau3 semicircles with the load disc              eq. (9)-(15), Table III
``arc_distance``    exact distance to a clipped arc (helper)
==================  ==============================================  ===========================

The per-point tests (``r2_within``, ``sector_holds``, ``tau2_holds``, ``tau3_holds``) are plain
arithmetic and comparisons, valid on Python floats, numpy arrays and in compiled code alike, so
the numpy reference, the scalar path and the compiled kernel run the very same operations.
``base`` says which methods a constraint offers.
"""
from torso_planner.workspace.constraints.arc_distance import ArcSet, clipped_arc_distance, half_planes
from torso_planner.workspace.constraints.clearance import ArcClearance, too_close_xz
from torso_planner.workspace.constraints.elbow import Elbow, TcpPoints, elbow_arrays, elbow_xz
from torso_planner.workspace.constraints.joint_sector import JointSector, sector_holds
from torso_planner.workspace.constraints.kinematic import KinematicRegion
from torso_planner.workspace.constraints.q3_min import Q3Min
from torso_planner.workspace.constraints.q3_range import Q3Range, r2_within
from torso_planner.workspace.constraints.tau2 import Tau2Limit, tau2_holds
from torso_planner.workspace.constraints.tau3 import Tau3Limit, tau3_holds

__all__ = ["ArcClearance", "ArcSet", "clipped_arc_distance", "Elbow", "JointSector", "KinematicRegion", "Q3Min", "Q3Range",
           "Tau2Limit", "Tau3Limit", "TcpPoints", "elbow_arrays", "elbow_xz", "half_planes", "r2_within",
           "sector_holds", "tau2_holds", "tau3_holds", "too_close_xz"]
