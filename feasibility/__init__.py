"""Exact, vectorized workspace analysis of the tendon-coupled torso of Rollin' Justin.

Implements Dietrich et al., "Workspace Analysis for a Kinematically Coupled Torso of a Torque
Controlled Humanoid Robot" (Sec. II-A to II-C) with load-dependent safety margins. Pure numpy:
no OMPL import; Pinocchio only in ``feasibility.dynamics``; matplotlib only in ``feasibility.plots``.

Data flow: ``Torso`` (model) + ``Load`` + ``Margins`` -> ``Workspace`` (valid / clearance /
binding) built from the primitives in ``geometry`` and ``boundaries``.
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
