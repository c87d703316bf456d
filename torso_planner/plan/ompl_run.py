"""Seeding and stopping one OMPL planner run: the seed and iteration-limit arguments of the planners.

Shared by ``torso_planner.plan.tcp_plan.plan_tcp_path`` and ``torso_planner.plan.scene_plan.plan_in_scene``.
"""
from __future__ import annotations

import itertools

import numpy as np
from ompl import base as ob
from ompl import util as ou

from torso_planner.errors import InvalidInputError


def checked_seed(seed) -> int:
    """``seed`` as an int in [0, 2^32 - 1); InvalidInputError otherwise (bools are refused)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2 ** 32 - 1:
        raise InvalidInputError("seed", f"expected an integer in [0, 2^32 - 1), got {seed!r}")
    return int(seed)


def check_max_iterations(max_iterations) -> None:
    """InvalidInputError unless ``max_iterations`` is None or a positive integer."""
    if max_iterations is not None and (not isinstance(max_iterations, (int, np.integer)) or max_iterations < 1):
        raise InvalidInputError("max_iterations", f"expected a positive integer, got {max_iterations!r}")


def set_seed_quietly(seed: int) -> None:
    """``ou.RNG.setSeed`` restarts the sequence but logs an error after the first use; mute it."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(seed)
    finally:
        ou.setLogLevel(level)


def termination_condition(time_limit_s: float, max_iterations: int | None):
    """OMPL's termination after ``time_limit_s``, or also after ``max_iterations`` polls (deterministic)."""
    ptc = ob.timedPlannerTerminationCondition(time_limit_s)
    if max_iterations is not None:
        counter, limit = itertools.count(), int(max_iterations)
        ptc = ob.plannerOrTerminationCondition(ptc, ob.PlannerTerminationCondition(lambda: next(counter) >= limit))
    return ptc
