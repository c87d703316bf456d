"""The OMPL side of planning in a scene: validators of a ``SceneCheck``, the scene planners' settings, the problem set up.

Settings (``make_scene_planner``, ``ROOT_AT_NARROW_END``): RRTConnect's range, a projection of BKPIECE1
onto (x, z), KPIECE1 rooted at the end nearer to the obstacles; the measurements behind them are in
the docstrings of those constants (``python -m benchmarks scene_plan``). ``scene_space`` and
``scene_problem`` build what ``torso_planner.plan.scene_plan.plan_in_scene`` solves.
"""
from __future__ import annotations

import numpy as np
from ompl import base as ob

from torso_planner.validate import finite_scalar

from torso_planner.plan.objectives import make_objective
from torso_planner.plan.ompl_adapter import make_space, reach_bounds
from torso_planner.plan.pipeline import OmplProblem, ompl_path
from torso_planner.plan.registry import make_planner
from torso_planner.plan.scene_check import SceneCheck

__all__ = ["SceneValidityChecker", "SceneMotionValidator", "ROOT_AT_NARROW_END", "SCENE_RANGE_M",
           "SCENE_PROJECTION_CELL_M", "make_scene_planner", "ompl_path", "scene_space", "SceneProblem", "scene_problem"]


class SceneValidityChecker(ob.StateValidityChecker):
    """OMPL validity checker of a ``SceneCheck`` (states (q1, x, z)); keeps no reference to ``si``."""

    def __init__(self, si, check: SceneCheck):
        super().__init__(si)
        self._valid = check.valid_state
        self.n_checks = 0

    def isValid(self, state) -> bool:  # noqa: N802 (OMPL name)
        self.n_checks += 1
        return bool(self._valid(state[0], state[1], state[2]))


class SceneMotionValidator(ob.MotionValidator):
    """OMPL motion validator: exact workspace segment and certified collision clearance of an edge."""

    def __init__(self, si, check: SceneCheck):
        super().__init__(si)
        self._check = check
        self.n_checks = 0

    def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL name)
        # both end states too: OMPL planners (RRTConnect's start tree, for one) rely on the motion
        # validator to test the new state (as OMPL's own DiscreteMotionValidator does)
        self.n_checks += 1
        return bool(self._check.valid_edge((s1[0], s1[1], s1[2]), (s2[0], s2[1], s2[2])))


ROOT_AT_NARROW_END = frozenset({"KPIECE1"})
"""Single-tree planners whose tree is rooted at the end of the phase with the smaller collision clearance
(without an objective; the returned path still runs from the start to the goal). KPIECE1 reaches its goal
only by a straight edge from a vertex its cell selection picks, so a goal in a narrow place (the pose over
a table or in a shelf, a carry phase's goal) is found late or never: rooted there, its tree leaves the
narrow place first and the open end is an easy edge. Measured over the place families' phases (2 seeds,
CPU): place-table p95 412 -> 5 ms and 10 timeouts (1 s) -> 0, place-shelf 72 -> 5 ms, 3 -> 0 timeouts;
in-bin and under-table unchanged. The bidirectional RRTConnect and BKPIECE1 gained nothing."""
SCENE_RANGE_M = {"RRTConnect": 0.15}
"""Extension length (``setRange``, state-space units: rad for q1, m for x and z) of the planners planning
in a scene when ``range_m`` is None; the others keep OMPL's default (20 % of the space's extent, about
0.37 for a phase at one azimuth). The Python motion validator cannot report the valid part of a rejected
edge (ompl 2.0.1 leaves ``lastValid`` empty), so every rejected extension is lost whole: with the default
range RRTConnect needed up to 3300 motion checks under the table (p95 over 96 phases: 31 ms CPU), with
0.15 at most about 200 (5 ms); shorter (0.05, 0.1) or longer (0.2, 0.3) was no better over the in-bin,
under-table and place families. KPIECE1 and BKPIECE1 were slower or failed more with a shorter range."""
SCENE_PROJECTION_CELL_M = {"BKPIECE1": 0.05}
"""Planners given an orthogonal projection of the state onto the TCP plane (x, z) with square cells of this
size [m] instead of OMPL's default (a random linear projection of (q1, x, z) onto 2-D): the obstacles'
structure is in the TCP plane. BKPIECE1 under the table: p95 18 ms CPU instead of 32 (in-bin 10 vs 10,
place-table 15 vs 16 ms); KPIECE1 got worse on the place families with it, so it keeps the default."""


def make_scene_planner(name: str, si, range_m: float | None = None):
    """``registry.make_planner`` with the scene defaults (``SCENE_RANGE_M`` when ``range_m`` is None,
    ``SCENE_PROJECTION_CELL_M``) for a ``SpaceInformation`` over (q1, x, z)."""
    if range_m is None:
        range_m = SCENE_RANGE_M.get(name)
    pl = make_planner(name, si, range_m)
    cell = SCENE_PROJECTION_CELL_M.get(name)
    if cell is not None:
        pl.setProjectionEvaluator(ob.RealVectorOrthogonalProjectionEvaluator(si.getStateSpace(), [cell, cell], [1, 2]))
    return pl


def scene_space(check: SceneCheck, start: np.ndarray, goal: np.ndarray, q1_slack_rad: float | None):
    """(si, validity checker, motion validator): the set-up ``SpaceInformation`` over (q1, x, z) of
    ``check``, q1 bounded to the start's and goal's q1 widened by ``q1_slack_rad`` (None: its range)."""
    lo, hi = (list(v) for v in reach_bounds(check.ws, True))
    if q1_slack_rad is not None:
        slack = finite_scalar(q1_slack_rad, "q1_slack_rad", nonnegative=True)
        lo[0] = max(lo[0], min(start[0], goal[0]) - slack)
        hi[0] = min(hi[0], max(start[0], goal[0]) + slack)
    si = ob.SpaceInformation(make_space(check.ws, True, (lo, hi)))
    vc = SceneValidityChecker(si, check)
    mv = SceneMotionValidator(si, check)
    si.setStateValidityChecker(vc)
    si.setMotionValidator(mv)
    si.setup()
    return si, vc, mv


SceneProblem = OmplProblem
"""One OMPL problem of a phase in a scene (``scene_problem``): ``torso_planner.plan.pipeline.OmplProblem``."""


def scene_problem(space, check: SceneCheck, start: np.ndarray, goal: np.ndarray, planner: str, objective: str | None,
                  range_m: float | None, vertex_cost_s: float | None) -> OmplProblem:
    """The problem start -> goal on ``space`` = (si, validity checker, motion validator) of ``scene_space``
    with ``planner`` set up for ``objective``; a single-tree planner is rooted at the end nearer to the
    obstacles (``ROOT_AT_NARROW_END``)."""
    rooted_at_goal = planner in ROOT_AT_NARROW_END and objective is None and check.collision_clearance(goal) < \
        check.collision_clearance(start)
    obj = make_objective(objective, space[0], check.ws, start, goal, vertex_cost_s=vertex_cost_s)
    return OmplProblem.set_up(space, start, goal, lambda si: make_scene_planner(planner, si, range_m), obj,
                              rooted_at_goal, quiet=obj is not None and objective == "duration")
