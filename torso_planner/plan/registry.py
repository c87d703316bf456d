"""OMPL planners by name: a small registry failing with the list of choices.

Registered (ompl 2.0.1 geometric planners that work with Python validity checkers and the exact
Python motion validator, docs/implementation-notes.md):

Feasibility planners (stop at the first solution; an optimization objective does not change them):

* ``RRTConnect`` (default): bidirectional, stops at the first solution; fastest for the lift task.
* ``KPIECE1``: projection-based (the space's default projection); ``BKPIECE1``: its bidirectional
  variant (``torso_planner.plan.scene_plan`` with its Python motion validator; docs/scenes.md §8).

Asymptotically optimal planners (``OPTIMIZING``): ``RRTstar``, ``InformedRRTstar``, ``SORRTstar``,
``BITstar``, ``AORRTC``. They minimise the problem's optimization objective (path length unless
one is set, ``torso_planner.plan.objectives``) and use the whole time limit unless stopped otherwise, so their
result is reproducible only up to the iteration count (``plan_tcp_path(max_iterations=...)`` makes
them exact repeats). AORRTC returns INVALID_GOAL when the straight start-goal segment is valid
("zero-length path"): ``plan_tcp_path`` tests that segment first. AORRTC never calls a Python
objective's ``motionCost`` (measured: 0 calls in a 0.3 s solve), so it optimises path length
whatever the objective: ``PYTHON_OBJECTIVE_UNSUPPORTED``, refused with ``objective="duration"``.
InformedRRTstar and SORRTstar sample with OMPL's rejection sampler under a Python objective (OMPL
warns that it has no cost-to-go heuristic: ``setCostToGoHeuristic`` is not bound in 2.0.1 and a
Python ``costToGo`` override is never called); BIT* uses the objective's ``motionCostHeuristic``.

Excluded, with the reason (asking for them raises ``ExcludedPlannerError``):

* ``PRM`` / ``PRMstar``: their roadmap-construction thread calls the Python validity checker while
  the main thread holds the GIL and waits for PRM's graph mutex, a confirmed deadlock (gdb) with
  Python callbacks; ompl 2.0.1's ``solve()`` never releases the GIL.
* ``BiTRRT``, ``TRRT``, ``LBTRRT``, ``AITstar``, ``EITstar``, ``ABITstar``, ``LazyPRMstar``, ``SST``:
  not in the ompl 2.0.1 Python bindings (``ompl.geometric`` has no such class).
"""
from __future__ import annotations

from collections.abc import Callable

from ompl import geometric as og

from torso_planner.validate import finite_scalar
from torso_planner.errors import UnknownNameError

DEFAULT_PLANNER = "RRTConnect"


def _rrtconnect(si):
    return og.RRTConnect(si)


def _rrtstar(si):
    return og.RRTstar(si)


def _informed(si):
    return og.InformedRRTstar(si)


def _bitstar(si):
    return og.BITstar(si)


def _aorrtc(si):
    return og.AORRTC(si)


def _kpiece(si):
    return og.KPIECE1(si)


def _bkpiece(si):
    return og.BKPIECE1(si)


def _sorrtstar(si):
    return og.SORRTstar(si)


PLANNERS: dict[str, Callable] = {
    "RRTConnect": _rrtconnect,
    "RRTstar": _rrtstar,
    "InformedRRTstar": _informed,
    "BITstar": _bitstar,
    "AORRTC": _aorrtc,
    "KPIECE1": _kpiece,
    "BKPIECE1": _bkpiece,
    "SORRTstar": _sorrtstar,
}
"""Planner name -> factory taking a ``SpaceInformation``."""

EXCLUDED: dict[str, str] = {
    "PRM": "PRM's roadmap thread calls the Python validity checker and deadlocks on the GIL "
           "(ompl 2.0.1 holds the GIL during solve(); docs/implementation-notes.md)",
    "PRMstar": "same deadlock as PRM: its roadmap thread calls the Python validity checker while "
               "the main thread holds the GIL (docs/implementation-notes.md)",
}
"""Planners deliberately not offered, with the reason."""

UNAVAILABLE: dict[str, str] = {
    n: "not in the ompl 2.0.1 Python bindings (ompl.geometric has no such class)"
    for n in ("BiTRRT", "TRRT", "LBTRRT", "AITstar", "EITstar", "ABITstar", "LazyPRMstar", "SST")}
"""Planners of OMPL that this wheel does not expose (asking for them raises ``ExcludedPlannerError``)."""

OPTIMIZING = frozenset({"RRTstar", "InformedRRTstar", "SORRTstar", "BITstar", "AORRTC"})
"""The asymptotically optimal planners: they minimise the objective and use the whole time limit."""
FEASIBILITY = frozenset(PLANNERS) - OPTIMIZING
"""The planners that return their first solution."""
PYTHON_OBJECTIVE_UNSUPPORTED = {
    "AORRTC": "AORRTC never calls a Python objective's motionCost in ompl 2.0.1 (it optimises path length)",
}
"""Optimizing planners that ignore a Python ``OptimizationObjective``, with the reason."""


class ExcludedPlannerError(UnknownNameError):
    """A planner that OMPL has but this project refuses, with the reason and the choices."""

    def __init__(self, name: str, reason: str):
        super().__init__("planner", name, PLANNERS)
        self.reason = reason
        self.detail = f"planner {name!r} is not supported: {reason}; choose one of {', '.join(self.choices)}"
        self.args = (f"{self.argument}: {self.detail}",)


def planner_names() -> tuple[str, ...]:
    """Registered planner names, the default first."""
    return (DEFAULT_PLANNER,) + tuple(n for n in PLANNERS if n != DEFAULT_PLANNER)


def check_planner_name(name: str) -> str:
    """Return ``name`` if registered; raise ``ExcludedPlannerError`` / ``UnknownNameError`` otherwise."""
    if name in PLANNERS:
        return name
    if name in EXCLUDED:
        raise ExcludedPlannerError(name, EXCLUDED[name])
    if name in UNAVAILABLE:
        raise ExcludedPlannerError(name, UNAVAILABLE[name])
    raise UnknownNameError("planner", str(name), PLANNERS)


def make_planner(name: str, si, range_m: float | None = None):
    """A new OMPL planner by name for a ``SpaceInformation``.

    Args:
        name: one of ``planner_names()``.
        si: the OMPL ``SpaceInformation`` (set up with validity checker and motion validator).
        range_m: maximum extension length of tree planners [state-space units: m for (x, z)];
            ``None`` keeps OMPL's default (20 % of the space's extent). Ignored by BITstar, which
            has no range.

    Raises:
        UnknownNameError: unknown name (the message lists the choices).
        ExcludedPlannerError: PRM / PRMstar (with the reason).
        InvalidInputError: ``range_m`` not a positive number.
    """
    check_planner_name(name)
    planner = PLANNERS[name](si)
    if range_m is not None:
        r = finite_scalar(range_m, "range_m", positive=True)
        if hasattr(planner, "setRange"):
            planner.setRange(r)
    return planner
