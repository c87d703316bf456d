"""The cubic joint spline of a joint path, built once per set of waypoints.

The retimer's path through the waypoints (s_k, q_k) is TOPP-RA's ``SplineInterpolator`` (scipy's
not-a-knot ``CubicSpline`` in s). The re-check of a planned joint path (``joint_path.recheck``) and
the retiming of the same waypoints (``torso_planner.retime.solve``) both need it; building it costs
about 0.3 ms for a 70-waypoint lift phase, so the last few are kept, keyed by the waypoints' bytes.
The splines are shared: treat them as read-only.
"""
from __future__ import annotations

import threading
from collections import OrderedDict

import numpy as np

CACHED_SPLINES = 8
"""Splines kept (the phases of a task, the variants of a scene phase)."""

_CACHE: OrderedDict = OrderedDict()
_LOCK = threading.Lock()


def joint_spline(s, q):
    """TOPP-RA's ``SplineInterpolator`` through the (M,) path parameters ``s`` and (M, D) waypoints ``q``
    (the same object for equal inputs while it is among the last ``CACHED_SPLINES``). Raises what
    toppra raises for inputs it cannot spline."""
    s = np.ascontiguousarray(s, dtype=float)
    q = np.ascontiguousarray(q, dtype=float)
    key = (s.shape, q.shape, s.tobytes(), q.tobytes())
    with _LOCK:
        spline = _CACHE.get(key)
        if spline is not None:
            _CACHE.move_to_end(key)
            return spline
    import toppra as ta                      # heavy (scipy.interpolate): only when a path is splined

    spline = ta.SplineInterpolator(s, q)
    with _LOCK:
        _CACHE[key] = spline
        while len(_CACHE) > CACHED_SPLINES:
            _CACHE.popitem(last=False)
    return spline


__all__ = ["joint_spline", "CACHED_SPLINES"]
