"""OMPL motion validator that decides straight TCP segments exactly (edge checking without a resolution).

The exact segment test itself is ``torso_planner.workspace.segments.SegmentChecker`` (pure numpy; why it is
exact is explained there); this module wraps it for OMPL and re-exports ``SegmentChecker`` under
its old name ``torso_planner.plan.motion_validator.SegmentChecker``.
"""
from __future__ import annotations

from ompl import base as ob

from torso_planner.errors import InvalidInputError
from torso_planner.workspace.segments import SegmentChecker

__all__ = ["ExactMotionValidator", "SegmentChecker"]


class ExactMotionValidator(ob.MotionValidator):
    """OMPL motion validator that decides straight segments exactly with ``SegmentChecker``.

    Only the 2-argument ``checkMotion`` is overridable in OMPL 2.0.1 (the 3-argument form calls it
    and never fills ``lastValid``). Keeps no reference to ``si`` (notes §9: that leaks).

    Args:
        si: the ``SpaceInformation`` (passed to the base class only).
        checker: the segment checker of the workspace.
        with_q1: states are (q1, x, z) instead of (x, z).

    Attributes:
        n_checks: number of ``checkMotion`` calls.
    """

    def __init__(self, si, checker: SegmentChecker, with_q1: bool = False):
        super().__init__(si)
        if not isinstance(checker, SegmentChecker):
            raise InvalidInputError("checker", f"expected a SegmentChecker, got {type(checker).__name__}")
        self.checker = checker
        self.with_q1 = bool(with_q1)
        self._q1_within = checker.ws.torso.q1_within
        self.n_checks = 0

    def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL name)
        self.n_checks += 1
        if self.with_q1:
            if not (self._q1_within(s1[0]) and self._q1_within(s2[0])):   # q1 is linear along the segment
                return False
            a, b = (s1[1], s1[2]), (s2[1], s2[2])
        else:
            a, b = (s1[0], s1[1]), (s2[0], s2[1])
        return self.checker.valid_xz_segment(a[0], a[1], b[0], b[1])
