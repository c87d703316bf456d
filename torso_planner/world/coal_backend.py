"""The same robot-obstacle distances computed with coal (the collision library of Pinocchio).

The independent check of ``torso_planner.world.distance`` / ``torso_planner.world.kernel`` (the robot-obstacle pairs and the
payload-self pairs, ``self_table``) and the alternative backend the benchmark
(``benchmarks/bench_collision.py``) measures. One ``coal.ComputeDistance`` functor per
(robot part, obstacle) pair is built once; a state costs one transform per robot part and one GJK
call per pair. coal's capsule and cylinder are along their local z axis and centred; the floor
is a ``coal.Halfspace`` z <= 0. coal returns a signed distance (negative: penetration, an estimate
by EPA), while the analytic backends return 0 for overlapping boxes: compare them where both are
positive.
"""
from __future__ import annotations

import numpy as np

from torso_planner.errors import BackendError

from torso_planner.world.obstacles import Obstacles
from torso_planner.world.robot_model import RobotParts


def _coal():
    try:
        import coal
    except ImportError as exc:      # pragma: no cover - coal comes with pin
        raise BackendError("coal", f"not importable ({exc}); it is installed with the `pin` package") from exc
    return coal


def _rot_z_to(d: np.ndarray) -> np.ndarray:
    """A rotation taking the z axis to the unit vector ``d`` (3,)."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, d)
    c = float(z @ d)
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = v / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


def _rot_yaw(c: float, s: float) -> np.ndarray:
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class CoalDistances:
    """coal distances between the robot's solids and one set of obstacles.

    Args:
        obstacles: packed obstacles (the floor included).
        link_radii_m, link_lengths_m: (2,) capsule radii and lengths (l2, l3).
        chest_half_m, payload_half_m: (3,) half sizes of the robot boxes.
    """

    def __init__(self, obstacles: Obstacles, link_radii_m, link_lengths_m, chest_half_m, payload_half_m):
        coal = _coal()
        self._coal = coal
        self.obstacles = obstacles
        geoms, tfs = [], []
        for b in obstacles.boxes:
            geoms.append(coal.Box(*(2.0 * b[3:6])))
            tfs.append(coal.Transform3s(_rot_yaw(b[6], b[7]), b[:3].copy()))
        for c in obstacles.cylinders:
            geoms.append(coal.Cylinder(float(c[3]), float(2.0 * c[4])))
            tfs.append(coal.Transform3s(np.eye(3), c[:3].copy()))
        geoms.append(coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0))
        tfs.append(coal.Transform3s())
        self._obst_tf = tfs
        self._obst_geoms = geoms         # keep the geometries alive as long as the functors
        self._robot = [coal.Capsule(float(link_radii_m[0]), float(link_lengths_m[0])),
                       coal.Capsule(float(link_radii_m[1]), float(link_lengths_m[1])),
                       coal.Box(*(2.0 * np.asarray(chest_half_m, float))),
                       coal.Box(*(2.0 * np.asarray(payload_half_m, float)))]
        self._fun = [[coal.ComputeDistance(r, g) for g in geoms] for r in self._robot]
        self._self_fun = None            # payload-self functors, built on first use
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()

    @classmethod
    def for_model(cls, model, obstacles: Obstacles) -> "CoalDistances":
        g = model.geometry
        return cls(obstacles, (g.link2_radius_m, g.link3_radius_m), (model.torso.l2_m, model.torso.l3_m),
                   g.chest_half_extents_m, g.payload_half_extents_m)

    def _part_tfs(self, parts: RobotParts, i: int) -> list:
        coal = self._coal
        tfs = []
        for a, b in ((parts.hip[i], parts.elbow[i]), (parts.elbow[i], parts.tcp[i])):
            d = b - a
            tfs.append(coal.Transform3s(_rot_z_to(d / np.linalg.norm(d)), 0.5 * (a + b)))
        c, s = np.cos(parts.yaw_rad[i]), np.sin(parts.yaw_rad[i])
        rot = _rot_yaw(c, s)
        tfs.append(coal.Transform3s(rot, parts.chest_centre[i]))
        if parts.payload_centre is not None:
            tfs.append(coal.Transform3s(rot, parts.payload_centre[i]))
        return tfs

    def distance_table(self, parts: RobotParts) -> np.ndarray:
        """(N, 4, M + K + 1) signed distances [m] in the layout of ``torso_planner.world.distance.distance_table``."""
        out = np.full((parts.n, 4, self.obstacles.count), np.inf)
        req, res = self._req, self._res
        for i in range(parts.n):
            for p, tf in enumerate(self._part_tfs(parts, i)):
                for j, otf in enumerate(self._obst_tf):
                    res.clear()
                    out[i, p, j] = self._fun[p][j](tf, otf, req, res)
        return out

    def self_table(self, parts: RobotParts) -> np.ndarray:
        """(N, 3) signed distances [m] of the held payload to the l2 capsule, the l3 capsule and the
        chest block (``torso_planner.world.distance.self_table``'s layout); +inf when nothing is held."""
        out = np.full((parts.n, 3), np.inf)
        if parts.payload_centre is None:
            return out
        coal = self._coal
        if self._self_fun is None:
            pay = self._robot[3]
            self._self_fun = [coal.ComputeDistance(r, pay) for r in self._robot[:3]]
        req, res = self._req, self._res
        for i in range(parts.n):
            tfs = self._part_tfs(parts, i)
            for k in range(3):
                res.clear()
                out[i, k] = self._self_fun[k](tfs[k], tfs[3], req, res)
        return out

    def clearance(self, parts: RobotParts) -> np.ndarray:
        """(N,) minimum signed distance over all pairs [m]."""
        out = np.empty(parts.n)
        req, res = self._req, self._res
        for i in range(parts.n):
            best = np.inf
            for p, tf in enumerate(self._part_tfs(parts, i)):
                for j, otf in enumerate(self._obst_tf):
                    res.clear()
                    best = min(best, self._fun[p][j](tf, otf, req, res))
            out[i] = best
        return out
