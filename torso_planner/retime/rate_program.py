"""One linear program of the near time-optimal rate-limited law (``torso_planner.retime.rate_lp``),
solved by constraint generation with HiGHS (``highspy``).

Starting a program from the previous program's final rows and basis (HiGHS ``setBasis``) was measured
and removed: 932 instead of 2146 simplex iterations on the default lifts, but no shorter in time
(6.11 against 6.05 ms of programs per phase; 43.5 against 42.3 ms per law over the laws of a lift, a
15 kg lift, an in-bin lift and the pick and place, where setting a basis of thousands of rows costs
about 1 ms).

``A``: the program's rows (``rate_lp._RowMatrix``: ``ub`` (R,), ``slack(x)``, ``box_slack(lo, hi)``,
``csr_rows(rows)``) over the interior squared path speeds x_1..x_{N-1} [1/s^2]; slacks in N m.
"""
from __future__ import annotations

import logging
import threading

import highspy
import numpy as np

log = logging.getLogger(__name__)


def solve_active(cost, A, lo_b, hi_b, x0):
    """min cost . x, A x <= ub, lo_b <= x <= hi_b by constraint generation: the program with the rows
    that are near active at ``x0`` (slack below ``ACTIVE_SLACK_NM``), then the rows its solution
    violates added, until it satisfies them all (the full program's optimum: the rows left out are
    inactive there). Rows that hold at every x within the bounds (``box_slack`` >= 0: a torque whose
    static part keeps it far from its limits whatever the speeds in the trust region) never enter:
    the feasible set is the same without them. HiGHS (``highspy``) keeps the model between the
    rounds, so each round starts from the last basis. Returns the (N+1,) x with 0 at the fixed ends
    added, or None."""
    can_bind = A.box_slack(lo_b, hi_b) < 0.0        # the other rows hold for every x in the bounds
    active = (A.slack(np.clip(x0, lo_b, hi_b)) < ACTIVE_SLACK_NM) & can_bind
    h = _highs()
    lp = highspy.HighsLp()
    lp.num_col_ = cost.size
    lp.col_cost_ = np.asarray(cost, dtype=float)
    lp.col_lower_ = np.asarray(lo_b, dtype=float)
    lp.col_upper_ = np.asarray(hi_b, dtype=float)
    h.passModel(lp)
    added = np.zeros(A.ub.size, dtype=bool)
    where = A.cols.max(axis=1)                      # each row's last gridpoint
    for k in range(ACTIVE_ROUNDS):
        if k == ACTIVE_ROUNDS - 1:           # the last round: every row that can bind (the full program)
            active |= can_bind
        new = np.flatnonzero(active & ~added)
        starts, index, value = A.csr_rows(new)
        h.addRows(new.size, np.full(new.size, -highspy.kHighsInf), A.ub[new], value.size, starts, index, value)
        added[new] = True
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            log.debug("rate-limited program: %s", h.modelStatusToString(h.getModelStatus()))
            return None
        x = np.clip(np.asarray(h.getSolution().col_value, dtype=float), lo_b, hi_b)
        slack = A.slack(x)
        violated = (slack < -ACTIVE_TOL_NM) & ~added
        if not violated.any():
            return np.concatenate([[0.0], x, [0.0]])
        active |= ((slack < ACTIVE_SLACK_NM) | (_near(where, violated) & (slack < NEAR_SLACK_NM))) & can_bind
    return None


def _near(where: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(R,) bool: the rows whose gridpoint ``where`` (R,) lies within ``NEAR_GRIDPOINTS`` of a gridpoint of
    one of ``rows`` (R,) bool."""
    k = NEAR_GRIDPOINTS
    m = int(where.max()) + 1
    hit = np.zeros(m + 2 * k + 1)
    hit[where[rows] + k + 1] = 1.0
    c = np.cumsum(hit)
    return ((c[2 * k + 1:] - c[:m]) > 0.0)[where]


def _highs() -> "highspy.Highs":
    """This thread's HiGHS instance with ``HIGHS_OPTIONS`` set, its model and basis cleared (creating
    one and setting its options costs 0.16 ms, about a tenth of a program)."""
    h = getattr(_LOCAL, "highs", None)
    if h is None:
        h = highspy.Highs()
        for key, value in HIGHS_OPTIONS.items():
            h.setOptionValue(key, value)
        _LOCAL.highs = h
    h.clearModel()
    return h


_LOCAL = threading.local()


HIGHS_OPTIONS = {"output_flag": False, "presolve": "off", "threads": 1, "simplex_scale_strategy": 0,
                 "simplex_dual_edge_weight_strategy": 1}
"""HiGHS settings of the programs: single-threaded, no presolve, no scaling, Devex pricing (small
programs solved many times, whose set-up dominates: about 25 % less time than HiGHS's defaults on
the lifts' programs, the same solutions)."""
ACTIVE_SLACK_NM = 15.0
"""Rows with less slack than this [N m] at the previous solution enter a program (the others wait until violated)."""
NEAR_GRIDPOINTS = 6
"""How far along the grid [gridpoints] a violated row's neighbours reach (``NEAR_SLACK_NM``)."""
NEAR_SLACK_NM = 100.0
"""A left-out row that a round's solution violates brings in, for the next round, every row within
``NEAR_GRIDPOINTS`` gridpoints of it with less slack than ``NEAR_SLACK_NM`` [N m] there. Where the
programs ramp a torque at its rate bound, the violated rows crept outward by one or two gridpoints per
round (5-6 rounds for a first program); with the neighbours the 16 programs of the four default lifts
need 2 rounds each instead of 4 on average, 1.7 instead of 2.1 ms per program, and reach the same
optimum (x within 2e-15 relative; within 1e-11 on 17 programs of a 10 kg, a 15 kg and the in-bin lift)."""
ACTIVE_ROUNDS = 12
"""Most rounds of constraint generation per program (the last one takes every row)."""
ACTIVE_TOL_NM = 1e-7
"""A left-out row violated by more than this [N m] enters the program."""
