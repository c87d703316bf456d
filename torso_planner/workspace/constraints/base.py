"""What every constraint kind offers, and the helpers they share.

A constraint is a frozen dataclass of parameters (lengths [m], torques [N m], forces [N]) with
methods on a batch of TCP points. The points come as ``TcpPoints`` (``Elbow.at``: the points and
their elbow quantities, computed once per batch and shared by every constraint); each method
also accepts an (N, 2) array of TCP (x, z) [m] (``points_of``).

* ``holds(p) -> (N,) bool``: the exact sign test (the same test the scalar and compiled paths run).
* ``columns(p) -> (k, N)``: signed distances [m] to its boundary, one row per name in ``names``,
  positive where it holds (rows of ``Workspace.constraint_table``).
* ``zero_circles() -> ((cx, cz, R), ...)``: circles [m] that contain every point where the test
  can change sign (a superset), for the exact segment checker and the cell table.
* ``cell_tests(p) -> [(holds, gap), ...]``: for cell centres p, each sign test's value and a lower
  bound of the distance to its zero set [m] (default: the distance to ``zero_circles``).
* ``message(...) -> str``: the binding constraint in natural units for ``Workspace.explain``
  (its arguments depend on the kind: the torque, the joint angles, ...).
"""
from __future__ import annotations

import numpy as np

from torso_planner.validate import as_points


def points_of(elbow, p):
    """``p`` as TcpPoints: TcpPoints pass through; an (N, 2) / (2,) array [m] is evaluated with ``elbow``."""
    if hasattr(p, "r2"):
        return p
    arr, _ = as_points(p)
    return elbow.at(np.ascontiguousarray(arr[:, 0]), np.ascontiguousarray(arr[:, 1]))


def r2_of(p) -> np.ndarray:
    """|p|^2 [m^2] of TcpPoints or of an (N, 2) / (2,) array of points [m]."""
    if hasattr(p, "r2"):
        return p.r2
    arr, _ = as_points(p)
    return arr[:, 0] * arr[:, 0] + arr[:, 1] * arr[:, 1]


def circle_gap(x: np.ndarray, z: np.ndarray, cx: float, cz: float, radius: float) -> np.ndarray:
    """Distance [m] of points (x, z), each (n,), to the circle of centre (cx, cz) and radius ``radius``."""
    return np.abs(np.hypot(x - cx, z - cz) - radius)


def circles_gap(x: np.ndarray, z: np.ndarray, circles) -> np.ndarray:
    """Distance [m] to the nearest of ``circles`` ((cx, cz, R), ...); +inf for none."""
    gap = np.full(np.shape(x), np.inf)
    for cx, cz, rad in circles:
        np.minimum(gap, circle_gap(x, z, cx, cz, rad), out=gap)
    return gap


def min_rows(t: np.ndarray) -> np.ndarray:
    """Column-wise minimum of a (K, n) array, (n,); K - 1 elementwise passes."""
    best = t[0].copy()
    for k in range(1, t.shape[0]):
        np.minimum(best, t[k], out=best)
    return best


def argmin_rows(t: np.ndarray) -> np.ndarray:
    """Column-wise argmin of a (K, n) array (first index on ties), as (n,) int8; K elementwise passes."""
    best = t[0].copy()
    idx = np.zeros(t.shape[1], dtype=np.int8)
    for k in range(1, t.shape[0]):
        less = t[k] < best
        idx[less] = k
        np.minimum(best, t[k], out=best)
    return idx
