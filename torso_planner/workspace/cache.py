"""Shared, immutable model objects: one cache for the workspaces and Pinocchio models the planner builds.

Workspaces and ``TorsoDynamics`` are immutable; reusing them across solves and checks keeps their
lookup tables, segment checkers and Pinocchio data warm (building a Pinocchio model costs about a
millisecond, a warm workspace much more). Keys are the (frozen, hashable) parameters.
"""
from __future__ import annotations

import functools

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.model.dynamics import TorsoDynamics


@functools.lru_cache(maxsize=64)
def workspace(torso: Torso, load: Load, tau_limits_nm, margins: Margins) -> Workspace:
    """The ``Workspace`` of a load case (cached)."""
    return Workspace(torso, load, tau_limits_nm, margins)


@functools.lru_cache(maxsize=32)
def dynamics(torso: Torso, payload_kg: float) -> TorsoDynamics:
    """The Pinocchio model of ``torso`` carrying ``payload_kg`` [kg] (cached)."""
    return TorsoDynamics(torso, payload_kg=float(payload_kg))
