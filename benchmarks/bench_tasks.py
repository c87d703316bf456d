"""The planner benchmark's seeded lift tasks.

Task k of ``make_tasks(n, base_seed)`` (k = 0 .. n - 1, also its OMPL seed): payload 20 kg with
``margins="none"`` at a distance uniform in ``HEAVY_RANGE_M`` when ``k % 10 == 2``; otherwise
0 kg (k even) or 10 kg (k odd) with the default margins at a distance uniform in the feasible
range of that payload (``feasible_range_m``: found once by bisecting the grasp search
``choose_grasp`` on both sides of 0.5 m), shrunk by ``RANGE_INSET_M`` at both ends. The distance
comes from ``numpy.random.default_rng([base_seed, k])`` and is rounded to 1 um.

``REFERENCE_TASK`` (10 kg at 0.5 m) is the warm-up call, the TOPP-RA reference phase and the
profiled task.
"""
from __future__ import annotations

import numpy as np

from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.tasks.grasp import ReachModel, choose_grasp
from torso_planner.tasks.lift import LiftTask

RANGE_INSET_M = 0.01
"""Distance kept from each end of a payload's feasible range [m]."""
HEAVY_RANGE_M = (0.35, 0.45)
"""Object distances of the 20 kg tasks (margins none) [m]."""
LIGHT_PAYLOADS_KG = (0.0, 10.0)
"""Payloads of the tasks with default margins (k even, k odd) [kg]."""
REFERENCE_TASK = dict(object_distance_m=0.5, payload_kg=10.0)
"""``LiftTask`` fields of the reference task."""


def reference_task() -> LiftTask:
    """The reference task (``REFERENCE_TASK``, every other field at its default)."""
    return LiftTask(**REFERENCE_TASK)


def task_workspaces(task: LiftTask) -> tuple[Torso, Workspace, Workspace]:
    """``(torso, approach workspace, lift workspace)`` of a task: its two load cases, as ``solve_lift`` builds them.

    The approach carries the upper body only; the lift the upper body and the top of the task's
    payload interval (``task.robustness().payload_hi_kg``: the grasp must hold for every payload of
    the interval; ``task.payload_kg`` itself with ``robust=False``); both at the torso's torque
    limits with the task's margins (``LiftTask.load_cases``, the rule ``solve_lift`` uses).
    """
    torso = task.torso_model()
    margins = task.margins_obj()
    tau = torso.tau_limits_nm
    load_a, load_l = task.load_cases()
    return torso, Workspace(torso, load_a, tau, margins), Workspace(torso, load_l, tau, margins)


def feasible_range_m(payload_kg: float, margins: str = "default", *, inside_m: float = 0.5,
                     tol_m: float = 0.005) -> tuple[float, float]:
    """Object distances [m] with a grasp pose valid for both load cases, by bisection about ``inside_m``.

    Assumes the feasible set is an interval containing ``inside_m`` (true for the Justin preset
    at 0 and 10 kg with default margins); the returned ends are feasible, within ``tol_m`` [m].
    Raises ValueError if ``inside_m`` itself is not feasible.
    """
    task = LiftTask(payload_kg=payload_kg, margins=margins)
    _, ws_a, ws_l = task_workspaces(task)
    reach = ReachModel()

    def ok(d: float) -> bool:
        return choose_grasp(reach, d, ws_a, ws_l).feasible

    if not ok(inside_m):
        raise ValueError(f"no grasp at {inside_m} m for {payload_kg} kg, margins {margins!r}")

    def edge(good: float, bad: float) -> float:
        while abs(bad - good) > tol_m:
            mid = 0.5 * (good + bad)
            good, bad = (mid, bad) if ok(mid) else (good, mid)
        return good

    return edge(inside_m, 0.0), edge(inside_m, 1.2)


def feasible_ranges_m() -> dict[float, tuple[float, float]]:
    """``{payload: feasible_range_m(payload)}`` for the ``LIGHT_PAYLOADS_KG`` (what ``make_tasks`` draws from)."""
    return {p: feasible_range_m(p) for p in LIGHT_PAYLOADS_KG}


def make_tasks(n_tasks: int, base_seed: int = 0, ranges: dict | None = None) -> list[LiftTask]:
    """The benchmark's ``n_tasks`` lift tasks (see the module docstring).

    Args:
        n_tasks: number of tasks.
        base_seed: first element of every task's distance seed.
        ranges: ``{payload [kg]: (lo, hi) [m]}`` feasible ranges of the ``LIGHT_PAYLOADS_KG``
            (default: ``feasible_ranges_m()``, a few hundred grasp searches).
    """
    if ranges is None:
        ranges = feasible_ranges_m()
    tasks = []
    for k in range(n_tasks):
        rng = np.random.default_rng([base_seed, k])
        if k % 10 == 2:
            payload, margins, (lo, hi) = 20.0, "none", HEAVY_RANGE_M     # the paper's region, nominal model
        else:
            payload, margins = LIGHT_PAYLOADS_KG[k % 2], "default"
            lo, hi = ranges[payload]
            lo, hi = lo + RANGE_INSET_M, hi - RANGE_INSET_M
        d = float(rng.uniform(lo, hi))
        tasks.append(LiftTask(object_distance_m=round(d, 6), payload_kg=payload, margins=margins, seed=k,
                              robust=margins != "none"))
    return tasks
