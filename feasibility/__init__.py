"""Exact, vectorized workspace analysis of the tendon-coupled torso of Rollin' Justin.

Implements Dietrich et al., "Workspace Analysis for a Kinematically Coupled Torso of a Torque
Controlled Humanoid Robot" (Sec. II-A to II-C) with load-dependent safety margins. numpy, and
optionally numba for the compiled batch kernel (``feasibility.compiled``; the numpy path is the
reference and is used without it): no OMPL import; Pinocchio only in ``feasibility.dynamics``;
matplotlib only in ``feasibility.plots``.

Data flow: ``Torso`` (model) + ``Load`` + ``Margins`` -> the constraints of
``feasibility.constraints`` (one kind per file, built on the primitives of ``geometry`` and
``boundaries``) -> ``Workspace`` (valid / clearance / binding / explain), with
``feasibility.segments.SegmentChecker`` for exact straight segments. Input validation:
``feasibility.validate``.
"""
from .errors import BackendError, InvalidInputError, TorsoError, UnknownNameError
from .geometry import Arc, Line
from .load import Load
from .margins import Margins
from .torso import GRAVITY_M_S2, Torso
from . import compiled, parallel
from .workspace import Verdict, Workspace

__all__ = ["Torso", "Load", "Margins", "Workspace", "Verdict", "Arc", "Line", "GRAVITY_M_S2",
           "TorsoError", "InvalidInputError", "UnknownNameError", "BackendError"]
__version__ = "0.1.0"
