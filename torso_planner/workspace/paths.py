"""Polylines in the TCP plane: resampling, and the clearance of a workspace along a path."""
from __future__ import annotations

import numpy as np

from torso_planner.validate import as_points, finite_scalar


def resample_polyline(path, spacing_m: float) -> np.ndarray:
    """(K, 2) polyline [m] -> (M, 2) points with at most ``spacing_m`` between neighbours, vertices kept."""
    pts, _ = as_points(path, "path")
    spacing_m = finite_scalar(spacing_m, "spacing_m", positive=True)
    seg = np.diff(pts, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / spacing_m).astype(int))
    out = [pts[:1]]
    for a, d, k in zip(pts[:-1], seg, n):
        out.append(a + (np.arange(1, k + 1)[:, None] / k) * d)
    return np.vstack(out)


def min_clearance_along(ws, path, spacing_m: float) -> float:
    """Smallest ``ws.clearance`` on a (K, 2) polyline sampled every ``spacing_m`` [m], vertices included.

    Sampled, so an upper bound on the true minimum by at most ``spacing_m / 2`` (clearance is
    1-Lipschitz); for a proof that a segment is valid use the exact segment checker instead.
    """
    return float(np.min(ws.clearance(resample_polyline(path, spacing_m))))
