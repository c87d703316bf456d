"""The joint path's cubic spline is built once per set of waypoints and is TOPP-RA's spline."""
from __future__ import annotations

import numpy as np
import toppra as ta

from torso_planner.plan import joint_spline as js


def _waypoints(seed: int, m: int = 12):
    rng = np.random.default_rng(seed)
    return np.linspace(0.0, 1.0, m), np.cumsum(rng.normal(size=(m, 3)), axis=0) * 0.1


def test_equal_waypoints_share_one_spline_with_toppras_values():
    s, q = _waypoints(0)
    a = js.joint_spline(s, q)
    assert js.joint_spline(s.copy(), q.copy()) is a                  # equal values, other arrays: a hit
    ref = ta.SplineInterpolator(s, q)
    ss = np.linspace(-0.1, 1.1, 301)
    for order in (0, 1, 2):
        assert np.array_equal(a(ss, order), ref(ss, order))


def test_other_waypoints_get_their_own_spline_and_old_ones_are_dropped():
    s, q = _waypoints(1)
    first = js.joint_spline(s, q)
    q2 = q.copy()
    q2[5, 1] += 1e-12                                                # one bit of one waypoint differs
    assert js.joint_spline(s, q2) is not first
    for seed in range(100, 100 + js.CACHED_SPLINES):
        js.joint_spline(*_waypoints(seed))
    assert js.joint_spline(s, q) is not first                        # evicted, built again
    assert len(js._CACHE) <= js.CACHED_SPLINES
