"""Alternative retimings of one phase compared by lower bounds: the shortest, verifying only those that can still win.

An option is a ``torso_planner.tasks.phase.PendingPhase`` (retimed up to its dense verification, its
duration so far a lower bound of the final one), the planned phase (``UnsplitOption``: restarted
without the gate's window cap only when it may still win) or an option already verified
(``KnownOption``); ``least_option`` finishes them in the order of their bounds
(``torso_planner.tasks.corner_split``).
"""
from __future__ import annotations

import math

from torso_planner.tasks.phase import PhaseResult


class KnownOption:
    """An option already verified (a split phase): ``lower_bound_s`` is its duration [s]."""

    done = True
    window_s = 0.0
    result = None

    def __init__(self, duration_s: float):
        self.lower_bound_s = float(duration_s)


class UnsplitOption:
    """The planned phase as an option: ``first`` (a ``PendingPhase`` with the gate's window cap) and,
    when that gave up at the cap, the phase again without it (``restart()``, a ``PendingPhase``),
    started only when it may still win; the interface of ``PendingPhase`` that ``least_option`` uses."""

    def __init__(self, first, restart):
        self.first, self._restart, self._again = first, restart, None
        self.restart_allowed = False         # until then a capped first is out of the running

    @property
    def _capped(self) -> bool:
        return self.first.done and self.first.capped

    @property
    def done(self) -> bool:
        return self._again.done if self._again is not None else self.first.done and not self.first.capped

    @property
    def lower_bound_s(self) -> float:
        if self._again is not None:
            return max(self.first.capped_min_duration_s, self._again.lower_bound_s)
        if self._capped:
            return self.first.capped_min_duration_s if self.restart_allowed else math.inf
        return self.first.lower_bound_s

    @property
    def window_s(self) -> float:
        if self._again is not None:
            return self._again.window_s
        return math.inf if self._capped else self.first.window_s

    @property
    def result(self):
        return self._again.result if self._again is not None else self.first.result

    def finish(self) -> PhaseResult:
        r = self.first.finish()
        if not self.first.capped or not self.restart_allowed:
            return r
        if self._again is None:
            self._again = self._restart()
        return self._again.finish()


def least_option(cands):
    """The (order, candidate) of least final duration (ties: least order) among ``cands``, a list of
    (order, ``PendingPhase``, ``UnsplitOption`` or ``KnownOption``); None when none passes.

    Candidates are finished (verified densely) in the order of their lower bounds until the least
    bound is a finished candidate's duration: every other one lasts at least as long, so only the
    candidates that could win are verified.
    """
    while True:
        live = [(c.lower_bound_s, o, c) for o, c in cands if math.isfinite(c.lower_bound_s)]
        if not live:
            return None
        _, o, c = min(live, key=lambda x: x[:2])
        if c.done:
            return o, c
        c.finish()
