"""The repulsive potential of eq. (24): cubic in the distance, zero beyond ``d_start``.

    V(d) = -f_max / (3 d_start^2) (d - d_start)^3     for d <= d_start,   0 otherwise   [J]
    F(d) = -dV/dd = f_max / d_start^2 (d - d_start)^2                                    [N]
    K(d) = dF/d(-d) = d^2V/dd^2 = 2 f_max / d_start^2 (d_start - d)                      [N/m]

F is the magnitude of the force pushing away from the boundary (along the inward normal), K the
stiffness of the potential along that normal. With f_max = 50 N and d_start = 0.1 m:
F(0) = 50 N, K(0) = 1000 N/m (paper Sec. III-A). For d < 0 (the boundary has been crossed) the
same polynomial is kept, so force and stiffness keep growing and push back.

``JointLimitPotential`` is the same shape on a joint coordinate (torque in N m, stiffness in
N m/rad); the controller uses it as the paper's "additional singularity avoidance" on q3.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from feasibility._validate import finite_scalar


def _cubic(d, peak: float, start: float):
    d = np.asarray(d, dtype=float)
    gap = np.minimum(d - start, 0.0)            # <= 0 inside the field, 0 beyond start
    energy = -peak / (3.0 * start ** 2) * gap ** 3
    force = peak / start ** 2 * gap ** 2
    stiffness = -2.0 * peak / start ** 2 * gap
    return energy, force, stiffness


@dataclass(frozen=True)
class CubicPotential:
    """Eq. (24) on a Cartesian distance.

    Attributes:
        f_max_n: force at d = 0 [N], > 0.
        d_start_m: distance where the field starts [m], > 0.
    Methods take a distance () or (N,) [m] and return the same shape.
    """

    f_max_n: float = 50.0
    d_start_m: float = 0.1

    def __post_init__(self):
        object.__setattr__(self, "f_max_n", finite_scalar(self.f_max_n, "f_max_n", positive=True))
        object.__setattr__(self, "d_start_m", finite_scalar(self.d_start_m, "d_start_m", positive=True))

    def energy_j(self, d_m):
        """V(d) [J]."""
        return _cubic(d_m, self.f_max_n, self.d_start_m)[0]

    def force_n(self, d_m):
        """Repulsive force magnitude F(d) = -dV/dd [N] (>= 0)."""
        return _cubic(d_m, self.f_max_n, self.d_start_m)[1]

    def stiffness_n_m(self, d_m):
        """Stiffness K(d) = d^2 V / dd^2 [N/m] (>= 0)."""
        return _cubic(d_m, self.f_max_n, self.d_start_m)[2]

    @property
    def max_stiffness_n_m(self) -> float:
        """K(0) = 2 f_max / d_start [N/m]."""
        return 2.0 * self.f_max_n / self.d_start_m


@dataclass(frozen=True)
class JointLimitPotential:
    """Eq. (24) on a joint-space distance ``q_index - lower_rad`` (singularity / joint-limit avoidance).

    Attributes:
        index: joint index in the reduced coordinates (q1, q2, q3): 2 is q3.
        lower_rad: the joint value the field repels from [rad] (0 for the stretched singularity).
        tau_max_nm: torque at the lower value [N m].
        start_rad: extent of the field [rad].
    """

    index: int = 2
    lower_rad: float = 0.0
    tau_max_nm: float = 30.0
    start_rad: float = float(np.radians(20.0))

    def __post_init__(self):
        if self.index not in (0, 1, 2):
            from feasibility.errors import InvalidInputError
            raise InvalidInputError("index", f"must be 0, 1 or 2 (q1, q2, q3), got {self.index!r}")
        finite_scalar(self.lower_rad, "lower_rad")
        object.__setattr__(self, "tau_max_nm", finite_scalar(self.tau_max_nm, "tau_max_nm", positive=True))
        object.__setattr__(self, "start_rad", finite_scalar(self.start_rad, "start_rad", positive=True))

    def evaluate(self, q_rad):
        """(energy [J], torque [N m] along +q_index, stiffness [N m/rad]) for joint value(s) ``q_rad``."""
        return _cubic(np.asarray(q_rad, dtype=float) - self.lower_rad, self.tau_max_nm, self.start_rad)
