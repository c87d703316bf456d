"""The tendon-coupled torso: parameters, presets and kinematics (paper Sec. II-A, II-B).

A ``Torso`` is the robot description; its numbers come from a robot file (docs/robot-file.md):
the presets are the shipped ``torso_planner/model/robots/*.toml`` (``Torso.preset``), any other robot a
file (``Torso.load``). ``torso_planner.model.robot_file`` reads and writes the files, ``torso_planner.model.urdf``
converts to and from URDF.

Conventions (paper Fig. 2): the sagittal plane is x (forward) - z (up); joint angles q2, q3 turn
about the y axis and are measured from the vertical, so a unit direction at angle ``t`` is
``u(t) = (sin t, cos t)``. The zero configuration has both links vertical. The passive joint is
``q4 = -(q2 + q3)`` (eq. 1), so the chest stays upright. The TCP (torso centre point) is the
position of q4 (eq. 2). The inverse kinematics is unique on the branch ``q3 >= 0`` (Table I).

Arrays are batch-first: a (2,) joint vector or TCP point in, a scalar-shaped answer out; an
(N, 2) stack in, an (N, ...) stack out. Angles are radians unless a name ends in ``_deg``.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

from pathlib import Path

import numpy as np

from torso_planner.validate import as_points, expect_type, finite_scalar, interval, torque_limits
from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.model.reach import ReachModel
from torso_planner.model.shipped import justin_value, shipped_names, shipped_path
from torso_planner.model.constants import GRAVITY_M_S2
from torso_planner.model.robot_schema import RobotFileError, field_error, resolved_table, show, torso_fields


def _justin_mass_kg() -> float:
    return float(justin_value("mass", "upper_body_weight_n")) / GRAVITY_M_S2


def _justin_izz() -> float:
    return float(justin_value("mass", "upper_body_izz_kgm2"))


@dataclass(frozen=True)
class Torso:
    """The robot description of the coupled torso: geometry, joint ranges, actuator limits, masses,
    and (for the lift task) the arms' reach model and the standing pose.

    A ``Torso`` is what a robot file (docs/robot-file.md) describes; ``Torso.preset(name)`` loads a
    shipped file, ``Torso.load(name_or_path)`` a name or a file, ``torso_planner.model.robot_file`` writes
    one. Every consumer (workspace, dynamics, retiming, verification, check, control, grasp, the
    lift) takes its numbers from the ``Torso`` it is given.

    Joint ranges follow Table I, written as three intervals: ``q2_range_rad``; ``q3_range_rad``
    (the absolute bounds of q3); and ``q23_range_rad``, the bounds of q2 + q3 (Table I's coupled
    bounds ``max(0, -q2) <= q3 <= min(135 deg, 135 deg - q2)`` are q3 in [0, 135 deg] together
    with q2 + q3 in [0, 135 deg]).

    Attributes:
        name: preset name.
        l2_m, l3_m: link lengths [m].
        q1_range_rad: vertical axis range [rad].
        q2_range_rad, q3_range_rad, q23_range_rad: see above [rad].
        tau_limits_nm: ((tau2_min, tau2_max), (tau3_min, tau3_max)) motor torque limits [N m].
        speed_limits_rad_s: (q1, q2, q3) joint speed limits [rad/s].
        upper_body_mass_kg: chest + arms + head lumped at the TCP [kg] (default: Justin's, justin.toml).
        upper_body_izz_kgm2: isotropic rotational inertia of that body about its centre of mass
            [kg m^2] (default: Justin's, justin.toml); used by ``TorsoDynamics`` and the MJCF.
        reach: the arms' reach model of the lift task (None: the robot has none; a lift then needs
            the task's own).
        stand_q_deg: the standing pose (q2, q3) [deg], start and end of a lift (None: none given).
        collision: the collision geometry (``torso_planner.model.collision_geometry.CollisionGeometry``) or None.
        description: free text of the robot file.
    """

    name: str
    l2_m: float
    l3_m: float
    q1_range_rad: tuple[float, float]
    q2_range_rad: tuple[float, float]
    q3_range_rad: tuple[float, float]
    q23_range_rad: tuple[float, float]
    tau_limits_nm: tuple[tuple[float, float], tuple[float, float]]
    speed_limits_rad_s: tuple[float, float, float]
    upper_body_mass_kg: float = field(default_factory=_justin_mass_kg)
    upper_body_izz_kgm2: float = field(default_factory=_justin_izz)
    reach: ReachModel | None = None
    stand_q_deg: tuple[float, float] | None = None
    collision: object | None = None
    description: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise InvalidInputError("name", f"expected a non-empty string, got {self.name!r}")
        finite_scalar(self.l2_m, "l2_m", positive=True)
        finite_scalar(self.l3_m, "l3_m", positive=True)
        for nm in ("q1_range_rad", "q2_range_rad", "q3_range_rad", "q23_range_rad"):
            object.__setattr__(self, nm, interval(getattr(self, nm), nm))
        q3lo, q3hi = self.q3_range_rad
        if q3lo < 0.0 or q3hi >= math.pi:
            raise InvalidInputError(
                "q3_range_rad", f"must lie in [0, 180) deg (the IK branch q3 >= 0), got "
                f"[{math.degrees(q3lo):g}, {math.degrees(q3hi):g}] deg")
        if self.q2_range_rad[1] - self.q2_range_rad[0] > math.pi:
            raise InvalidInputError("q2_range_rad", "a span above 180 deg is not supported")
        if self.q23_range_rad[1] - self.q23_range_rad[0] > math.pi:
            raise InvalidInputError("q23_range_rad", "a span above 180 deg is not supported")
        object.__setattr__(self, "tau_limits_nm", torque_limits(self.tau_limits_nm))
        speeds = tuple(finite_scalar(v, "speed_limits_rad_s", positive=True) for v in self.speed_limits_rad_s)
        if len(speeds) != 3:
            raise InvalidInputError("speed_limits_rad_s", f"expected 3 values (q1, q2, q3), got {len(speeds)}")
        object.__setattr__(self, "speed_limits_rad_s", speeds)
        object.__setattr__(self, "upper_body_mass_kg",
                           finite_scalar(self.upper_body_mass_kg, "upper_body_mass_kg", nonnegative=True))
        object.__setattr__(self, "upper_body_izz_kgm2",
                           finite_scalar(self.upper_body_izz_kgm2, "upper_body_izz_kgm2", nonnegative=True))
        (a0, a1), (b0, b1), (s0, s1) = self.q2_range_rad, self.q3_range_rad, self.q23_range_rad
        if s0 > a1 + b1 or s1 < a0 + b0:
            d = math.degrees
            raise InvalidInputError(
                "q23_range_rad", f"[{d(s0):g}, {d(s1):g}] deg does not meet the sums q2 + q3 of the q2 range "
                f"[{d(a0):g}, {d(a1):g}] deg and the q3 range [{d(b0):g}, {d(b1):g}] deg: no configuration is valid")
        expect_type(self.reach, (ReachModel, type(None)), "reach", "a ReachModel or None")
        if self.stand_q_deg is not None:
            try:
                st = tuple(finite_scalar(v, "stand_q_deg") for v in self.stand_q_deg)
            except TypeError:
                raise InvalidInputError("stand_q_deg", f"expected (q2, q3) [deg], got {self.stand_q_deg!r}") from None
            if len(st) != 2:
                raise InvalidInputError("stand_q_deg", f"expected (q2, q3) [deg], got {len(st)} values")
            if not self.within_joint_limits(np.radians(st)):
                raise InvalidInputError(
                    "stand_q_deg", f"({st[0]:g}, {st[1]:g}) deg is outside the joint ranges (q2, q3 and q2 + q3)")
            object.__setattr__(self, "stand_q_deg", st)
        if not isinstance(self.description, str):
            raise InvalidInputError("description", f"expected a string, got {self.description!r}")

    # ------------------------------------------------------------------ presets
    @classmethod
    def justin(cls, tau_limit_nm: float | None = None) -> "Torso":
        """Rollin' Justin: the shipped ``justin.toml`` with its torque limits, or (``tau_limit_nm`` given)
        with other symmetric torque limits +-``tau_limit_nm`` [N m]."""
        base = cls.preset("justin")
        if tau_limit_nm is None:
            return base
        t = finite_scalar(tau_limit_nm, "tau_limit_nm", positive=True)
        if base.tau_limits_nm == ((-t, t), (-t, t)):
            return base
        return replace(base, name=f"justin-{t:g}nm", tau_limits_nm=((-t, t), (-t, t)))

    @classmethod
    def preset(cls, name: str) -> "Torso":
        """A shipped robot by name (``feasibility/robots/NAME.toml``): ``"justin"`` (+-230 N m) or
        ``"justin-conservative"`` (+-140 N m, Sec. III-A)."""
        return load_shipped(name)

    @classmethod
    def load(cls, source) -> "Torso":
        """A robot from a shipped name or a robot file path (TOML, docs/robot-file.md); a Torso passes through."""
        return load_robot(source)

    def with_tau_limits(self, tau_limits_nm) -> "Torso":
        """A copy with other motor torque limits ((tau2_min, tau2_max), (tau3_min, tau3_max)) [N m]."""
        return replace(self, tau_limits_nm=tau_limits_nm)

    # ------------------------------------------------------------ geometry facts
    def radius_at_q3(self, q3_rad) -> np.ndarray:
        """Distance |p| of the TCP from the q2 axis for a given q3 [m] (law of cosines)."""
        q3 = np.asarray(q3_rad, dtype=float)
        return np.sqrt(self.l2_m ** 2 + self.l3_m ** 2 + 2.0 * self.l2_m * self.l3_m * np.cos(q3))

    # -------------------------------------------------------------- kinematics
    def fk(self, q) -> np.ndarray:
        """TCP position (eq. 2). ``q``: (2,) or (N, 2) of (q2, q3) [rad] -> (2,) or (N, 2) (x, z) [m]."""
        arr, single = as_points(q, "q")
        q2, q23 = arr[:, 0], arr[:, 0] + arr[:, 1]
        p = np.stack([self.l2_m * np.sin(q2) + self.l3_m * np.sin(q23),
                      self.l2_m * np.cos(q2) + self.l3_m * np.cos(q23)], axis=1)
        return p[0] if single else p

    def jacobian(self, q) -> np.ndarray:
        """dp/dq (eq. 3). ``q``: (2,) or (N, 2) [rad] -> (2, 2) or (N, 2, 2) [m/rad]; rows x, z."""
        arr, single = as_points(q, "q")
        q2, q23 = arr[:, 0], arr[:, 0] + arr[:, 1]
        c2, s2, c23, s23 = np.cos(q2), np.sin(q2), np.cos(q23), np.sin(q23)
        j = np.empty((arr.shape[0], 2, 2))
        j[:, 0, 0] = self.l2_m * c2 + self.l3_m * c23
        j[:, 0, 1] = self.l3_m * c23
        j[:, 1, 0] = -self.l2_m * s2 - self.l3_m * s23
        j[:, 1, 1] = -self.l3_m * s23
        return j[0] if single else j

    def ik(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Unique inverse kinematics on the branch q3 in [0, pi].

        ``points``: (2,) or (N, 2) TCP (x, z) [m]. Returns ``(q, reachable)``: q of shape (2,) or
        (N, 2) (q2, q3) [rad], q2 wrapped to (-pi, pi]; NaN where not reachable
        (|l2 - l3| <= |p| <= l2 + l3 fails); ``reachable`` bool () or (N,).
        """
        arr, single = as_points(points, "points")
        l2, l3 = self.l2_m, self.l3_m
        r2 = arr[:, 0] ** 2 + arr[:, 1] ** 2
        c3 = (r2 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
        reachable = (c3 <= 1.0) & (c3 >= -1.0) & (r2 > 0.0)
        q3 = np.arccos(np.clip(c3, -1.0, 1.0))
        beta = np.arctan2(l3 * np.sin(q3), l2 + l3 * np.cos(q3))
        q2 = np.arctan2(arr[:, 0], arr[:, 1]) - beta
        q2 = np.where(q2 <= -np.pi, q2 + 2.0 * np.pi, q2)
        q = np.stack([q2, q3], axis=1)
        q[~reachable] = np.nan
        return (q[0], bool(reachable[0])) if single else (q, reachable)

    @staticmethod
    def q4(q) -> np.ndarray:
        """The passive joint from the tendon coupling, q4 = -(q2 + q3) (eq. 1). (2,)/(N, 2) -> ()/(N,)."""
        arr, single = as_points(q, "q")
        v = -(arr[:, 0] + arr[:, 1])
        return v[0] if single else v

    def q1_within(self, q1_rad, tol_rad: float = 0.0):
        """The q1 range of Table I (closed, widened by ``tol_rad`` >= 0 on each side) [rad].

        The one q1-range test of the project (OMPL states, segments, joint paths, plans). A plain
        Python number -> bool (no numpy: the OMPL callback's path); an array of shape S -> bool
        array of shape S (a 0-d array -> bool). NaN is outside. q1 is free of every workspace
        constraint, and a path interpolates it linearly, so a segment is within the range iff
        both its ends are.
        """
        lo, hi = self.q1_range_rad
        if isinstance(q1_rad, (float, int)) and not isinstance(q1_rad, bool):
            return bool(lo - tol_rad <= q1_rad <= hi + tol_rad)
        q = np.asarray(q1_rad, dtype=float)
        ok = (q >= lo - tol_rad) & (q <= hi + tol_rad)
        return bool(ok) if ok.ndim == 0 else ok

    def within_joint_limits(self, q, *, q3_min_rad: float = 0.0) -> np.ndarray:
        """Table I test on (q2, q3), optionally with a raised lower q3 bound (singularity margin).

        ``q``: (2,) or (N, 2) [rad] -> bool () or (N,). NaN entries (unreachable IK) are False.
        """
        arr, single = as_points(np.nan_to_num(np.asarray(q, dtype=float), nan=1e300), "q")
        q2, q3 = arr[:, 0], arr[:, 1]
        (a0, a1), (b0, b1), (s0, s1) = self.q2_range_rad, self.q3_range_rad, self.q23_range_rad
        b0 = max(b0, q3_min_rad)
        q23 = q2 + q3
        ok = (q2 >= a0) & (q2 <= a1) & (q3 >= b0) & (q3 <= b1) & (q23 >= s0) & (q23 <= s1)
        return bool(ok[0]) if single else ok

    def joint_path_full(self, q1, q23) -> np.ndarray:
        """Full configuration (q1, q2, q3, q4). ``q1``: () or (N,); ``q23``: (2,) or (N, 2) -> (4,) or (N, 4)."""
        arr, single = as_points(q23, "q")
        q1a = np.broadcast_to(np.asarray(q1, dtype=float), (arr.shape[0],))
        full = np.column_stack([q1a, arr[:, 0], arr[:, 1], -(arr[:, 0] + arr[:, 1])])
        return full[0] if single else full


# ---------------------------------------------------------------- loading robot files
def torso_from_dict(d: dict, where: str = "robot") -> Torso:
    """A ``Torso`` from the table of a robot file (no ``extends``). ``where`` names the source in errors."""
    fields_ = torso_fields(d, where)
    try:
        return Torso(**fields_)
    except InvalidInputError as exc:
        raise field_error(exc, where) from None


@functools.lru_cache(maxsize=32)
def _load_file_cached(path: str, version: tuple) -> Torso:
    p = Path(path)
    return torso_from_dict(resolved_table(p), str(p))


def load_robot_file(path) -> Torso:
    """A ``Torso`` from a robot file (its ``extends`` chain resolved). Cached per version of the file
    (inode, size, modification and status-change times; the files it extends are read again only
    when it changes)."""
    p = Path(path)
    if not p.is_file():
        raise RobotFileError(str(p), "", "no such robot file")
    st = p.stat()
    return _load_file_cached(str(p.resolve()), (st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns))


def load_shipped(name: str) -> Torso:
    """A shipped robot by name (``torso_planner/model/robots/NAME.toml``; package data, read once per process)."""
    if not isinstance(name, str) or shipped_path(name) is None:
        raise UnknownNameError("preset", str(name), shipped_names())
    return _load_shipped_cached(name)


@functools.lru_cache(maxsize=16)
def _load_shipped_cached(name: str) -> Torso:
    return load_robot_file(shipped_path(name))


def load_robot(source) -> Torso:
    """A ``Torso`` from a shipped name, a robot file path, or a ``Torso`` (returned as is).

    A string is a shipped name if there is one of that name, else a path. A ``.urdf`` path is
    refused with a pointer to ``torso robot import`` (a URDF needs its coupling sidecar).
    """
    if isinstance(source, Torso):
        return source
    if isinstance(source, Path):
        source = str(source)
    if not isinstance(source, str) or not source.strip():
        raise InvalidInputError("torso", f"expected a robot name ({', '.join(shipped_names())}) or a robot file, "
                                f"got {show(source)}")
    if shipped_path(source) is not None:
        return load_shipped(source)
    p = Path(source)
    if p.suffix.lower() == ".urdf":
        raise InvalidInputError("torso", f"{source} is a URDF: convert it with its coupling sidecar first "
                                "(torso robot import URDF --coupling C.toml -o robot.toml)")
    if not p.is_file():
        raise InvalidInputError("torso", f"unknown robot {source!r}: neither a shipped robot (choose one of "
                                f"{', '.join(shipped_names())}) nor an existing robot file")
    return load_robot_file(p)
