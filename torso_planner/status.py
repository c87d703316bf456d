"""Outcome statuses of planning steps (expected failures are statuses with a reason)."""
from __future__ import annotations

from enum import Enum


class Status(str, Enum):
    """Status of a plan, a retiming or a whole task; the value is what CSV/JSON files carry."""

    OK = "ok"
    START_INVALID = "start_invalid"          # the start state violates a constraint (which, by how much)
    GOAL_INVALID = "goal_invalid"            # the goal state violates a constraint
    GOAL_UNREACHABLE = "goal_unreachable"    # no grasp pose / no path to the goal exists
    TIMEOUT = "timeout"                      # the planner ran out of time without an exact solution
    RETIME_INFEASIBLE = "retime_infeasible"  # TOPP-RA found no feasible time law (at which path position)
    VERIFY_FAILED = "verify_failed"          # the dense re-check found a violation (never returned as ok)
    PATH_INVALID = "path_invalid"            # a post-processed path failed its re-check

    def __str__(self) -> str:
        return self.value
