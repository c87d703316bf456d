"""OMPL adapter: the TCP state space and a state validity checker built on a ``Workspace``.

State spaces (``ompl.base.RealVectorStateSpace``):

* 2-D ``(x, z)`` [m], bounds the reach box ``|x|, |z| <= l2 + l3`` (every reachable TCP lies in it);
* 3-D ``(q1, x, z)`` [rad, m, m] with ``q1`` bounded by ``torso.q1_range_rad``; OMPL's Euclidean
  metric then weighs 1 rad of q1 like 1 m of TCP motion (q1 is free of the workspace constraints,
  so this only shapes path length, not validity).

The validity checker calls ``Workspace.valid_xz`` on plain Python floats (OMPL calls it 10^3 -
10^5 times per plan; numpy per call would cost ~10x more) and returns a real ``bool`` (OMPL 2.0.1
raises ``std::bad_cast`` on ``np.bool_``). It counts its calls in ``n_checks``. ``clearance``
returns ``Workspace.clearance`` (no OMPL planner uses it in 2.0.1, only path statistics do).

Per docs/implementation-notes.md: callbacks keep no reference to ``si``; states from ``si.allocState()``
are never freed by hand.
"""
from __future__ import annotations


import numpy as np
from ompl import base as ob
from ompl import util as ou

from torso_planner.workspace.workspace import Workspace
from torso_planner.errors import InvalidInputError
from torso_planner.plan.motion_validator import ExactMotionValidator

if ou.getLogLevel() in (ou.LOG_DEBUG, ou.LOG_INFO):   # the wheel defaults to LOG_DEBUG
    ou.setLogLevel(ou.LOG_WARN)

DIM_NAMES_2D = ("x", "z")
DIM_NAMES_3D = ("q1", "x", "z")


def state_dim(with_q1: bool) -> int:
    """2 for (x, z), 3 for (q1, x, z)."""
    return 3 if with_q1 else 2


def reach_bounds(ws: Workspace, with_q1: bool = False) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(low, high) of the state space: the reach box |x|, |z| <= l2 + l3 [m], plus q1's range [rad]."""
    reach = ws.torso.l2_m + ws.torso.l3_m
    lo, hi = (-reach, -reach), (reach, reach)
    if with_q1:
        q1lo, q1hi = ws.torso.q1_range_rad
        return (q1lo,) + lo, (q1hi,) + hi
    return lo, hi


def make_space(ws: Workspace, with_q1: bool = False, bounds=None) -> ob.RealVectorStateSpace:
    """The TCP state space (x, z) or (q1, x, z) with the bounds of ``reach_bounds`` (or ``bounds`` =
    (low, high), each (dim,))."""
    lo, hi = reach_bounds(ws, with_q1) if bounds is None else bounds
    n = len(lo)
    space = ob.RealVectorStateSpace(n)
    b = ob.RealVectorBounds(n)
    b.low = list(lo)
    b.high = list(hi)
    space.setBounds(b)
    for i, name in enumerate(DIM_NAMES_3D if with_q1 else DIM_NAMES_2D):
        space.setDimensionName(i, name)
    return space


def space_information(ws: Workspace, with_q1: bool = False, segments=None):
    """The one OMPL set-up of the TCP planning problem: ``(si, validity_checker, motion_validator)``.

    ``si`` is an ``ob.SpaceInformation`` on ``make_space(ws, with_q1)`` with a
    ``WorkspaceValidityChecker`` and, when ``segments`` (a ``torso_planner.workspace.segments.SegmentChecker`` of
    ``ws``) is given, the exact ``ExactMotionValidator`` (else OMPL's default resolution-based one,
    and ``motion_validator`` is None); ``si.setup()`` has been called. Keep ``si`` alive while
    OMPL uses the checkers (they hold no reference to it: docs/implementation-notes.md).
    """

    si = ob.SpaceInformation(make_space(ws, with_q1))
    checker = WorkspaceValidityChecker(si, ws, with_q1)
    si.setStateValidityChecker(checker)
    mv = None
    if segments is not None:
        mv = ExactMotionValidator(si, segments, with_q1)
        si.setMotionValidator(mv)
    si.setup()
    return si, checker, mv


def state_to_array(state, dim: int) -> np.ndarray:
    """An OMPL RealVector state -> (dim,) float64 array (``s[0:dim]``; never ``np.array(s)``)."""
    return np.array(state[0:dim], dtype=float)


def set_state(state, values) -> None:
    """Write a (dim,) sequence into an allocated OMPL state (plain floats)."""
    vals = [float(v) for v in values]
    state[0:len(vals)] = vals


class WorkspaceValidityChecker(ob.StateValidityChecker):
    """OMPL validity checker: ``Workspace.valid_xz`` plus, for (q1, x, z), the q1 range.

    Args:
        si: the ``SpaceInformation`` (only passed to the base class; no reference is kept).
        ws: the workspace (load case, torque limits, margins).
        with_q1: the state is (q1, x, z) instead of (x, z).

    Attributes:
        n_checks: number of ``isValid`` calls since construction or ``reset_count``.
    """

    def __init__(self, si, ws: Workspace, with_q1: bool = False):
        super().__init__(si)
        if not isinstance(ws, Workspace):
            raise InvalidInputError("ws", f"expected a Workspace, got {type(ws).__name__}")
        self.ws = ws
        self.with_q1 = bool(with_q1)
        self._valid_xz = ws.valid_xz
        self._q1_within = ws.torso.q1_within
        self._ix = 1 if with_q1 else 0
        self.n_checks = 0

    def reset_count(self) -> None:
        self.n_checks = 0

    def isValid(self, state) -> bool:  # noqa: N802 (OMPL name)
        self.n_checks += 1
        if self.with_q1:
            if not self._q1_within(state[0]):
                return False
            return bool(self._valid_xz(state[1], state[2]))
        return bool(self._valid_xz(state[0], state[1]))

    def clearance(self, state) -> float:
        """Signed clearance of the TCP [m] (``Workspace.clearance``; q1 range not included)."""
        i = self._ix
        return float(self.ws.clearance((state[i], state[i + 1])))

    # numpy path for the same decision (used by tests and re-checks)
    def valid_batch(self, states) -> np.ndarray:
        """(N, dim) states -> (N,) bool: the batch ``Workspace.valid`` plus the q1 range."""
        arr = np.asarray(states, dtype=float)
        dim = state_dim(self.with_q1)
        if arr.ndim != 2 or arr.shape[1] != dim:
            raise InvalidInputError("states", f"expected shape (N, {dim}), got shape {arr.shape}")
        ok = np.asarray(self.ws.valid(arr[:, self._ix:self._ix + 2]), dtype=bool)
        if self.with_q1:
            ok &= self.ws.torso.q1_within(arr[:, 0])
        return ok


