"""From a TCP path to a joint path: dense resampling, the unique IK, q1 interpolation, re-check.

The TCP polyline (K, 2) is resampled at a fixed arc-length spacing, mapped through the unique
IK (q3 >= 0), and q4 follows from the coupling. q1 moves linearly with TCP arc length (the
workspace does not depend on q1, only its range does). The cubic joint spline that the retimer
builds through these waypoints is re-checked densely against the workspace (``recheck``), since
a spline through IK samples can leave a region that its samples respect.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.model.torso import Torso
from torso_planner.plan.joint_spline import joint_spline
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace.paths import resample_polyline  # noqa: F401 (also re-exported from here)
from torso_planner.validate import finite_scalar

from torso_planner.errors import InvalidInputError


@dataclass(frozen=True)
class JointPath:
    """Waypoints of a joint path.

    Attributes:
        s: (M,) path parameter, TCP arc length normalised to [0, 1] (strictly increasing).
        tcp: (M, 2) TCP (x, z) [m] at the waypoints.
        q: (M, 3) reduced joints (q1, q2, q3) [rad]; q4 = -(q2 + q3).
        length_m: TCP path length [m].
    """

    s: np.ndarray
    tcp: np.ndarray
    q: np.ndarray
    length_m: float

    @classmethod
    def through(cls, torso: Torso, s: np.ndarray, q1: np.ndarray, tcp: np.ndarray, length_m: float, name: str) -> JointPath:
        """The JointPath at the (M,) parameters ``s`` with (M,) ``q1`` [rad] through the (M, 2) TCP points
        ``tcp`` [m] (IK on the q3 >= 0 branch); InvalidInputError naming argument ``name`` if one is out of reach."""
        q23, reach = torso.ik(tcp)
        if not np.all(reach):
            bad = int(np.flatnonzero(~np.asarray(reach))[0])
            raise InvalidInputError(name, f"point {bad} ({tcp[bad, 0]:.3f}, {tcp[bad, 1]:.3f}) m is out of reach")
        return cls(s=s, tcp=np.array(tcp, dtype=float), q=np.column_stack([q1, q23]), length_m=float(length_m))

    @property
    def q_full(self) -> np.ndarray:
        """(M, 4) (q1, q2, q3, q4) [rad]."""
        return np.column_stack([self.q, -(self.q[:, 1] + self.q[:, 2])])


def tcp_to_joint_path(torso: Torso, tcp_path, *, q1_start_rad: float = 0.0, q1_end_rad: float | None = None,
                      spacing_m: float = 0.01) -> JointPath:
    """Map a TCP polyline (K >= 2, 2) [m] to a JointPath (IK on the q3 >= 0 branch).

    Raises InvalidInputError if a point is unreachable or the path has zero length.
    """
    spacing_m = finite_scalar(spacing_m, "spacing_m", positive=True)
    q1a = finite_scalar(q1_start_rad, "q1_start_rad")
    q1b = q1a if q1_end_rad is None else finite_scalar(q1_end_rad, "q1_end_rad")
    pts = resample_polyline(tcp_path, spacing_m)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-12])       # drop repeated points
    pts, seg = pts[keep], seg[seg > 1e-12]
    if pts.shape[0] < 2:
        raise InvalidInputError("tcp_path", "has zero length (start equals goal)")
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = cum / cum[-1]
    return JointPath.through(torso, s, q1a + (q1b - q1a) * s, pts, cum[-1], "tcp_path")


def recheck(ws: Workspace, path: JointPath, *, samples_per_segment: int = 10) -> tuple[bool, float | None]:
    """Check the cubic joint spline the retimer uses (toppra.SplineInterpolator, not-a-knot) densely.

    Returns ``(ok, s_first_violation)``; checks Table I (with q3_min) and the workspace on the TCP.
    """
    spline = joint_spline(path.s, path.q)
    ss = np.linspace(0.0, 1.0, samples_per_segment * (len(path.s) - 1) + 1)
    q = spline(ss)
    ok = ws.valid_joints(q[:, 1:]) & ws.torso.q1_within(q[:, 0])
    if ok.all():
        return True, None
    return False, float(ss[int(np.flatnonzero(~ok)[0])])
