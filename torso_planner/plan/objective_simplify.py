"""Simplifying a scene path under an objective: random shortcuts and vertex reduction that never raise its cost.

OMPL's simplifier shortens by length; these do the same under any edge-additive objective (ompl 2.0.1
binds no objective-aware shortcut), every new edge certified by ``SceneCheck.valid_edge``. Also the
objective's cost of an edge and of a path (``torso_planner.plan.objectives``) as ``plan_in_scene`` uses them.
"""
from __future__ import annotations

import math

import numpy as np

from torso_planner.plan.duration_kernel import edge_cost
from torso_planner.plan.objectives import DurationModel, path_cost
from torso_planner.plan.scene_check import SceneCheck

SHORTCUT_ATTEMPTS = 100
"""Random shortcuts tried under the objective after OMPL's simplifier (``shortcut_under_objective``)."""


def shortcut_under_objective(check: SceneCheck, path: np.ndarray, edge_cost, rng, attempts: int) -> np.ndarray:
    """Random partial shortcuts of a (K, 3) path kept when the new edge is valid (``check.valid_edge``:
    certified) and costs less than the part of the path it replaces (``edge_cost(a, b)`` per edge).

    OMPL's simplifier shortens by length; this is the same idea under any edge-additive objective
    (ompl 2.0.1 binds no objective-aware shortcut). Returns ``path`` itself when nothing improved.
    """
    pts = [np.asarray(p, float) for p in path]
    changed = False
    for _ in range(int(attempts)):
        if len(pts) < 3:
            break
        arr = np.asarray(pts)
        seg = np.linalg.norm(np.diff(arr, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        t1, t2 = np.sort(rng.uniform(0.0, cum[-1], 2))
        i, j = (int(np.clip(np.searchsorted(cum, t, side="right") - 1, 0, len(seg) - 1)) for t in (t1, t2))
        if j <= i:
            continue

        def at(t, k):
            f = 0.0 if seg[k] <= 0.0 else (t - cum[k]) / seg[k]
            if f < 0.05:                       # snap to the vertices near the ends of the edge
                return arr[k], True
            if f > 0.95:
                return arr[k + 1], True
            return arr[k] + f * (arr[k + 1] - arr[k]), False

        (p1, v1), (p2, v2) = at(t1, i), at(t2, j)
        inner = [p1] + pts[i + 1:j + 1] + [p2]
        old = sum(edge_cost(a, b) for a, b in zip(inner[:-1], inner[1:]))
        if edge_cost(p1, p2) >= old * (1.0 - 1e-9) or not check.valid_edge(p1, p2):
            continue
        head = pts[:i + 1] if not (v1 and np.array_equal(p1, pts[i])) else pts[:i]
        tail = pts[j + 1:] if not (v2 and np.array_equal(p2, pts[j + 1])) else pts[j + 2:]
        pts = head + [p1, p2] + tail
        changed = True
    if not changed:
        return path
    out = np.asarray(pts)
    keep = np.concatenate([[True], np.any(np.diff(out, axis=0) != 0.0, axis=1)])
    return out[keep]


def reduce_vertices_under_objective(check: SceneCheck, path: np.ndarray, edge_cost) -> np.ndarray:
    """Drop interior vertices of a (K, 3) path while the edge that replaces one is valid
    (``check.valid_edge``: certified) and not costlier than the two it replaces (``edge_cost(a, b)``),
    the straightest vertices first (least turn), until none can go. Returns ``path`` itself when
    nothing was dropped."""
    pts = [np.asarray(p, float) for p in path]
    changed = True
    dropped = False
    while changed and len(pts) > 2:
        changed = False
        turns = []
        for i in range(1, len(pts) - 1):
            u, w = pts[i] - pts[i - 1], pts[i + 1] - pts[i]
            nu, nw = float(np.linalg.norm(u)), float(np.linalg.norm(w))
            c = 1.0 if nu == 0.0 or nw == 0.0 else float(np.clip(u @ w / (nu * nw), -1.0, 1.0))
            turns.append((math.acos(c), i))
        for _, i in sorted(turns):
            a, v, b = pts[i - 1], pts[i], pts[i + 1]
            if edge_cost(a, b) <= (edge_cost(a, v) + edge_cost(v, b)) * (1.0 + 1e-9) and check.valid_edge(a, b):
                del pts[i]
                changed = dropped = True
                break
    return np.asarray(pts) if dropped else path


def _edge_cost_function(objective: str, check: SceneCheck, start, goal, vertex_cost_s=None):
    """(a, b) -> the objective's cost of the edge (the duration model of the phase start -> goal)."""
    if objective == "duration":
        p = DurationModel.from_workspace(check.ws, vertex_cost_s=vertex_cost_s).between(start, goal).params
        return lambda a, b: edge_cost(float(a[0]), float(a[1]), float(a[2]), float(b[0]), float(b[1]), float(b[2]), p)
    return lambda a, b: float(np.linalg.norm(np.asarray(b) - np.asarray(a)))


def _cost_function(objective: str | None, check: SceneCheck, vertex_cost_s=None):
    """(K, 3) path -> the objective's cost of it (NaN without an objective)."""
    if objective == "duration":
        model = DurationModel.from_workspace(check.ws, vertex_cost_s=vertex_cost_s)
        return lambda p: path_cost(model, p)
    if objective == "length":
        return lambda p: float(np.linalg.norm(np.diff(np.asarray(p, float), axis=0), axis=1).sum())
    return lambda p: math.nan
