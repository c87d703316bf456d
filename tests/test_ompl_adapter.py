"""OMPL adapter: state space bounds, per-state checker == batch ``Workspace.valid`` exactly."""
from __future__ import annotations

import math

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.workspace.workspace import Workspace
from torso_planner.errors import InvalidInputError
from torso_planner.plan.ompl_adapter import WorkspaceValidityChecker, make_space, reach_bounds, set_state, space_information, state_to_array


def _si(ws, with_q1=False):
    si, checker, mv = space_information(ws, with_q1)
    assert mv is None and si.getStateValidityChecker() is not None
    return si, checker


CASES = {
    "20kg-default": lambda t: Workspace(t, Load.lift(20.0)),
    "10kg-none": lambda t: Workspace(t, Load.lift(10.0), margins=Margins.none()),
    "ub-140nm-default": lambda t: Workspace(t, Load.upper_body(), tau_limits_nm=((-140, 140), (-140, 140))),
    "oblique-wide-margins": lambda t: Workspace(t, Load(600.0, alpha_deg=70.0), tau_limits_nm=((-230, 200), (-180, 230)),
                                                margins=Margins(0.5, 10.0, 5.0, 0.02, 10.0)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_per_state_checker_equals_batch_on_1e5_states(case, justin):
    ws = CASES[case](justin)
    si, checker = _si(ws)
    rng = np.random.default_rng(7)
    pts = rng.uniform(-0.62, 0.62, (100_000, 2))
    batch = ws.valid(pts)
    state = si.allocState()
    per_state = np.empty(len(pts), dtype=bool)
    for i, (x, z) in enumerate(pts.tolist()):
        state[0] = x
        state[1] = z
        per_state[i] = checker.isValid(state)
    assert checker.n_checks == len(pts)
    assert 0.02 < batch.mean() < 0.9                     # both classes well represented
    mismatch = np.flatnonzero(per_state != batch)
    assert mismatch.size == 0, f"{mismatch.size} mismatches, first at {pts[mismatch[:3]].tolist()}"
    np.testing.assert_array_equal(checker.valid_batch(pts), batch)


def test_q1_checker_adds_the_q1_range(justin):
    ws = CASES["20kg-default"](justin)
    si, checker = _si(ws, with_q1=True)
    lo, hi = justin.q1_range_rad
    rng = np.random.default_rng(3)
    n = 20_000
    q1 = rng.uniform(lo - 1.0, hi + 1.0, n)
    xz = rng.uniform(-0.6, 0.6, (n, 2))
    states = np.column_stack([q1, xz])
    expected = ws.valid(xz) & (q1 >= lo) & (q1 <= hi)
    s = si.allocState()
    got = np.empty(n, dtype=bool)
    for i, row in enumerate(states.tolist()):
        set_state(s, row)
        got[i] = checker.isValid(s)
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(checker.valid_batch(states), expected)
    assert (~expected & ws.valid(xz)).sum() > 300        # q1 alone decides many states


def test_isvalid_returns_python_bool_and_clearance_sign(justin):
    ws = CASES["20kg-default"](justin)
    si, checker = _si(ws)
    s = si.allocState()
    for x, z in [(0.0, 0.55), (0.5, 0.1), (0.3, 0.15), (0.0, 0.0)]:
        set_state(s, (x, z))
        v = checker.isValid(s)
        assert type(v) is bool
        c = checker.clearance(s)
        assert isinstance(c, float)
        assert (c >= 0.0) == v or abs(c) < 1e-12
        assert si.isValid(s) == v                          # through OMPL's C++ side
    np.testing.assert_array_equal(state_to_array(s, 2), [0.0, 0.0])


def test_space_bounds_cover_the_reach(justin):
    ws = CASES["20kg-default"](justin)
    lo, hi = reach_bounds(ws)
    assert lo == (-0.6, -0.6) and hi == (0.6, 0.6)
    lo3, hi3 = reach_bounds(ws, with_q1=True)
    assert (lo3[0], hi3[0]) == justin.q1_range_rad
    space = make_space(ws, with_q1=True)
    b = space.getBounds()
    assert list(b.low) == pytest.approx([math.radians(-140), -0.6, -0.6])
    assert list(b.high) == pytest.approx([math.radians(200), 0.6, 0.6])
    # every valid point of a dense grid lies inside the 2-D bounds
    g = np.linspace(-0.7, 0.7, 281)
    pts = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    inside = ws.valid(pts)
    assert np.all(np.abs(pts[inside]) <= 0.6)


def test_checker_rejects_non_workspace(justin):
    si, _, _ = space_information(CASES["20kg-default"](justin))
    with pytest.raises(InvalidInputError, match="expected a Workspace"):
        WorkspaceValidityChecker(si, "not a workspace")
    ws = CASES["20kg-default"](justin)
    checker = WorkspaceValidityChecker(si, ws)
    with pytest.raises(InvalidInputError, match=r"expected shape \(N, 2\)"):
        checker.valid_batch(np.zeros((4, 3)))


def test_unequal_links_per_state_equals_batch(unequal_torso):
    ws = Workspace(unequal_torso, Load.lift(5.0))
    si, checker = _si(ws)
    pts = np.random.default_rng(11).uniform(-0.61, 0.61, (20_000, 2))
    s = si.allocState()
    got = []
    for x, z in pts.tolist():
        s[0] = x
        s[1] = z
        got.append(checker.isValid(s))
    np.testing.assert_array_equal(np.array(got), ws.valid(pts))
